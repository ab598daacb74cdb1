//! The one parser of criterion grids (docs/criteria-grid.md): `key=values` parts whose
//! cartesian product is a list of rules, counted before any rule is built. `criteria
//! --grid` and a sweep's `criterion_grids` both parse with it, under the same limits
//! (docs/limits.md).

use crate::Criterion;
use std::fmt::Write as _;

/// One rule of a criterion grid: its label and criterion.
#[derive(Clone, Debug, PartialEq)]
pub struct GridRule {
    /// The rule's parameters, e.g. `window=3 eps=0.01 rho=0.05`.
    pub label: String,
    /// The rule.
    pub criterion: Criterion,
}

const KEYS: &str =
    "window, eps, cov_eps, conn_eps, rho, max_nodes; or delta, bound, tolerance, max_nodes";

/// The keys of a grid of confident rules (docs/convergence.md).
const CONFIDENT_KEYS: [&str; 3] = ["delta", "bound", "tolerance"];

/// The most rules of all `--grid`s together: each costs one evaluation per checkpoint
/// prefix, and about 300 bytes, so 100,000 keep a run's table in seconds and megabytes.
pub const MAX_GRID_RULES: u64 = 100_000;

/// The most values of one grid key (a comma list and its ranges together).
pub const MAX_KEY_VALUES: u64 = 10_000;

/// The number of rules the product of these value lists makes, refused above `budget`
/// before any rule is built; `before` rules of earlier grids count against the limit.
fn check_product(lists: &[usize], budget: u64) -> Result<(), String> {
    let product = lists
        .iter()
        .try_fold(1u64, |acc, &n| acc.checked_mul(n as u64))
        .unwrap_or(u64::MAX);
    if product > budget {
        let shown = if product == u64::MAX {
            "more than 2^64".to_string()
        } else {
            product.to_string()
        };
        return Err(if budget == MAX_GRID_RULES {
            format!("{shown} rules: at most {MAX_GRID_RULES}")
        } else {
            format!(
                "{shown} rules, and {} in the grids before it: at most {MAX_GRID_RULES} in all",
                MAX_GRID_RULES - budget
            )
        });
    }
    Ok(())
}

/// The `key=values` parts of a grid, each key once.
fn grid_parts(grid: &str) -> Result<Vec<(&str, &str)>, String> {
    let mut parts: Vec<(&str, &str)> = Vec::new();
    for part in grid.split(';').map(str::trim).filter(|p| !p.is_empty()) {
        let (key, values) = part
            .split_once('=')
            .ok_or_else(|| format!("{part:?} is not key=values (keys: {KEYS})"))?;
        let key = match key.trim() {
            "k" => "window",
            "cap" => "max_nodes",
            k => k,
        };
        if parts.iter().any(|(k, _)| *k == key) {
            return Err(format!("{key} given twice"));
        }
        parts.push((key, values));
    }
    Ok(parts)
}

/// A grid of confident rules: the cartesian product of `delta`, `bound`, `tolerance`
/// (each defaulting to the rule's default) and `max_nodes`.
fn parse_confident_grid(parts: &[(&str, &str)], budget: u64) -> Result<Vec<GridRule>, String> {
    let Criterion::Confident {
        delta,
        bound,
        tolerance,
    } = Criterion::confident_default()
    else {
        unreachable!("the default confident rule is a Confident leaf")
    };
    let mut values = [
        vec![Some(delta)],
        vec![Some(bound)],
        vec![Some(tolerance)],
        vec![None],
    ];
    for (key, text) in parts {
        let slot = match *key {
            "delta" => 0,
            "bound" => 1,
            "tolerance" => 2,
            "max_nodes" => 3,
            other => {
                return Err(format!(
                    "{other}: not a key of a grid of confident rules (delta, bound, tolerance, max_nodes)"
                ));
            }
        };
        values[slot] = parse_values(key, text)?;
    }
    check_product(&values.each_ref().map(Vec::len), budget)?;
    let mut rules = Vec::new();
    for d in &values[0] {
        for b in &values[1] {
            for t in &values[2] {
                for cap in &values[3] {
                    let (d, b, t) = (
                        d.unwrap_or(delta),
                        b.unwrap_or(bound),
                        t.unwrap_or(tolerance),
                    );
                    let mut label = format!("confident delta={d} bound={b} tolerance={t}");
                    let mut criterion =
                        Criterion::confident(d, b, t).map_err(|e| format!("{label}: {e}"))?;
                    if let Some(cap) = cap {
                        if *cap < 0.0 || cap.fract() != 0.0 {
                            return Err(format!("max_nodes: {cap} is not a node count"));
                        }
                        let _ = write!(label, " max_nodes={cap}");
                        criterion = criterion | Criterion::node_cap(*cap as u64);
                    }
                    rules.push(GridRule { label, criterion });
                }
            }
        }
    }
    Ok(rules)
}

/// Values of one grid key: a comma list of numbers or `start:stop:step` ranges
/// (inclusive), `none` for no node cap.
fn parse_values(key: &str, text: &str) -> Result<Vec<Option<f64>>, String> {
    let mut values = Vec::new();
    for item in text.split(',').map(str::trim) {
        if values.len() as u64 >= MAX_KEY_VALUES {
            return Err(format!("{key}: more than {MAX_KEY_VALUES} values"));
        }
        if item.eq_ignore_ascii_case("none") && key == "max_nodes" {
            values.push(None);
            continue;
        }
        let number = |s: &str| {
            s.trim()
                .parse::<f64>()
                .ok()
                .filter(|x| x.is_finite())
                .ok_or_else(|| format!("{key}: {s:?} is not a number"))
        };
        let parts: Vec<&str> = item.split(':').collect();
        match parts.as_slice() {
            [one] => values.push(Some(number(one)?)),
            [start, stop, step] => {
                let (start, stop, step) = (number(start)?, number(stop)?, number(step)?);
                if step <= 0.0 || stop < start {
                    return Err(format!(
                        "{key}: range {item:?} needs start <= stop and a positive step"
                    ));
                }
                // Counted in floating point: a count beyond 64 bits must not wrap to none.
                let span = ((stop - start) / step + 1e-9).floor();
                if span.is_nan() || span >= (MAX_KEY_VALUES - values.len() as u64) as f64 {
                    return Err(format!(
                        "{key}: range {item:?} has more than {MAX_KEY_VALUES} values"
                    ));
                }
                let count = span as u64 + 1;
                // Rounded to 12 significant digits so 0.1 + 0.2 prints as 0.3.
                values.extend((0..count).map(|i| {
                    Some(
                        format!("{:.12e}", start + i as f64 * step)
                            .parse()
                            .unwrap_or(start),
                    )
                }));
            }
            _ => {
                return Err(format!(
                    "{key}: {item:?} is neither a number nor start:stop:step"
                ));
            }
        }
    }
    Ok(values)
}

fn as_window(x: f64) -> Result<usize, String> {
    if x >= 1.0 && x.fract() == 0.0 && x <= 1e6 {
        Ok(x as usize)
    } else {
        Err(format!("window: {x} is not a whole number >= 1"))
    }
}

/// The rules of one grid, in the order of the cartesian product (the last key varies
/// fastest as written: window, then the eps, rho, max_nodes). At most [`MAX_GRID_RULES`].
pub fn parse_grid(grid: &str) -> Result<Vec<GridRule>, String> {
    parse_grid_within(grid, MAX_GRID_RULES)
}

/// The rules of every grid, in order, at most [`MAX_GRID_RULES`] in all, counted before
/// any is built; an error names the grid (`--grid #2: ...`).
///
/// ```
/// use roadmap_monitor::sweep::parse_grids;
/// let rules = parse_grids(&["window=2,3".into(), "eps=0.01,0.02".into()])?;
/// assert_eq!(rules.len(), 4);
/// assert_eq!(rules[0].label, "window=2 eps=0.01 rho=0.05");
/// let sixty = "window=1:60:1;eps=0.001:1:0.001".to_string();
/// let refused = parse_grids(&[sixty.clone(), sixty]).unwrap_err();
/// assert!(refused.starts_with("--grid #2: 60000 rules, and 60000 in the grids before it"));
/// # Ok::<(), String>(())
/// ```
pub fn parse_grids(grids: &[String]) -> Result<Vec<GridRule>, String> {
    parse_grids_named(grids, "--grid")
}

/// [`parse_grids`], an error naming the grid as `NAME #N`.
pub fn parse_grids_named(grids: &[String], name: &str) -> Result<Vec<GridRule>, String> {
    let mut rules = Vec::new();
    for (i, grid) in grids.iter().enumerate() {
        let budget = MAX_GRID_RULES - rules.len() as u64;
        rules.extend(
            parse_grid_within(grid, budget).map_err(|e| format!("{name} #{}: {e}", i + 1))?,
        );
    }
    Ok(rules)
}

/// The rules of one grid when at most `budget` are allowed.
fn parse_grid_within(grid: &str, budget: u64) -> Result<Vec<GridRule>, String> {
    let parts = grid_parts(grid)?;
    if parts.iter().any(|(k, _)| CONFIDENT_KEYS.contains(k)) {
        return parse_confident_grid(&parts, budget);
    }
    let mut window = vec![Some(3.0)];
    let mut eps = vec![Some(0.01)];
    let (mut cov_eps, mut conn_eps) = (None, None);
    let mut rho = vec![Some(0.05)];
    let mut max_nodes = vec![None];
    for (key, values) in parts {
        let parsed = parse_values(key, values)?;
        match key {
            "window" => window = parsed,
            "eps" => eps = parsed,
            "cov_eps" => cov_eps = Some(parsed),
            "conn_eps" => conn_eps = Some(parsed),
            "rho" => rho = parsed,
            "max_nodes" => max_nodes = parsed,
            other => return Err(format!("unknown key {other:?} (keys: {KEYS})")),
        }
        if key != "max_nodes" {
            for v in match key {
                "window" => &window,
                "eps" => &eps,
                "rho" => &rho,
                "cov_eps" => cov_eps.as_ref().expect("just set"),
                _ => conn_eps.as_ref().expect("just set"),
            } {
                if v.is_some_and(|x| x < 0.0) {
                    return Err(format!("{key}: values must not be negative"));
                }
            }
        }
    }
    let split = cov_eps.is_some() || conn_eps.is_some();
    let cov = cov_eps.unwrap_or_else(|| eps.clone());
    let conn = conn_eps.unwrap_or_else(|| eps.clone());
    let eps_count = if split {
        cov.len() * conn.len()
    } else {
        eps.len()
    };
    check_product(
        &[window.len(), eps_count, rho.len(), max_nodes.len()],
        budget,
    )?;
    // With separate eps keys, `eps` itself only fills in the missing one.
    let eps_pairs: Vec<(f64, f64)> = if split {
        cov.iter()
            .flat_map(|c| {
                conn.iter()
                    .map(move |n| (c.unwrap_or(0.01), n.unwrap_or(0.01)))
            })
            .collect()
    } else {
        eps.iter()
            .map(|e| (e.unwrap_or(0.01), e.unwrap_or(0.01)))
            .collect()
    };
    let mut rules = Vec::new();
    for w in &window {
        let w = as_window(w.unwrap_or(3.0))?;
        for &(ce, ne) in &eps_pairs {
            for r in &rho {
                let r = r.unwrap_or(0.05);
                for cap in &max_nodes {
                    let mut label = if split {
                        format!("window={w} cov_eps={ce} conn_eps={ne} rho={r}")
                    } else {
                        format!("window={w} eps={ce} rho={r}")
                    };
                    let mut criterion = Criterion::All(vec![
                        Criterion::CoverageStable { window: w, eps: ce },
                        Criterion::ConnectivityStable { window: w, eps: ne },
                        Criterion::RevealingRate { window: w, rho: r },
                    ])
                    .named("spec3b");
                    if let Some(cap) = cap {
                        if *cap < 0.0 || cap.fract() != 0.0 {
                            return Err(format!("max_nodes: {cap} is not a node count"));
                        }
                        let _ = write!(label, " max_nodes={cap}");
                        criterion = criterion | Criterion::node_cap(*cap as u64);
                    }
                    criterion.validate().map_err(|e| format!("{label}: {e}"))?;
                    rules.push(GridRule { label, criterion });
                }
            }
        }
    }
    Ok(rules)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn confident_grid_is_the_cartesian_product() {
        let rules = parse_grid("bound=0.001,0.002;delta=0.05,0.1;cap=none,3000").unwrap();
        assert_eq!(rules.len(), 8);
        assert_eq!(
            rules[0].label,
            "confident delta=0.05 bound=0.001 tolerance=0.05"
        );
        assert_eq!(
            rules[0].criterion,
            Criterion::confident(0.05, 0.001, 0.05).unwrap()
        );
        assert_eq!(
            rules[7].criterion,
            Criterion::confident(0.1, 0.002, 0.05).unwrap() | Criterion::node_cap(3000)
        );
        assert!(
            parse_grid("bound=0.001;window=3")
                .unwrap_err()
                .contains("window")
        );
        assert!(parse_grid("bound=0").unwrap_err().contains("bound"));
    }

    #[test]
    fn grid_is_the_cartesian_product() {
        let rules = parse_grid("window=2,3,4;eps=0.005,0.01,0.02;rho=0.02,0.05,0.1").unwrap();
        assert_eq!(rules.len(), 27);
        assert_eq!(rules[0].label, "window=2 eps=0.005 rho=0.02");
        assert_eq!(rules[26].label, "window=4 eps=0.02 rho=0.1");
        let same = Criterion::spec(3, 0.01, 0.05);
        let default = &parse_grid("").unwrap()[0];
        let history = [crate::CheckpointStats {
            coverage: 0.5,
            connectivity: 0.5,
            revealing: 0,
            new_nodes: 10,
            nodes: 10,
            ..Default::default()
        }; 5];
        for i in 1..=5 {
            assert_eq!(
                default.criterion.evaluate(&history[..i]).holds,
                same.evaluate(&history[..i]).holds
            );
        }
    }

    #[test]
    fn ranges_caps_and_errors() {
        let rules = parse_grid("eps=0.01:0.03:0.01; max_nodes=none,500").unwrap();
        let labels: Vec<&str> = rules.iter().map(|r| r.label.as_str()).collect();
        assert_eq!(
            labels,
            [
                "window=3 eps=0.01 rho=0.05",
                "window=3 eps=0.01 rho=0.05 max_nodes=500",
                "window=3 eps=0.02 rho=0.05",
                "window=3 eps=0.02 rho=0.05 max_nodes=500",
                "window=3 eps=0.03 rho=0.05",
                "window=3 eps=0.03 rho=0.05 max_nodes=500",
            ]
        );
        assert_eq!(parse_grid("cov_eps=0.1;conn_eps=0.2,0.3").unwrap().len(), 2);
        for bad in [
            "window=0",
            "window=1.5",
            "eps=x",
            "foo=1",
            "eps=1;eps=2",
            "rho=-1",
            "eps=3:1:1",
            "window",
        ] {
            assert!(parse_grid(bad).is_err(), "{bad}");
        }
    }
}
