//! Is the verdict right? Every built-in scene and every scene of the corpus of free
//! spaces in pieces (`benches/scenes/`) x the five samplers x seeds, each run recorded
//! once to a horizon with no criterion, then every criterion judged offline on the
//! recording (as `roadmap-monitor criteria` does), against the truth. The recording, the
//! truth and the judging are the library's sweep code (`sweep::record_grid`,
//! `Recording::judge`), the same as `roadmap-monitor sweep`'s; this bench adds the tables:
//!
//! - `boxes` scenes: the exact connectivity of the free space for the run's witnesses
//!   (`BoxesSpace::free_space_components`);
//! - robot scenes whose pieces are known by construction (`cage-2d`): the connectivity of
//!   the witnesses by the piece each is in;
//! - the other robot scenes: the same run's future up to the horizon.
//!
//! A stop is *false* when the true connectivity is above the stop's by more than 0.05, or,
//! without a truth, when the run later gains more than 0.05 of coverage or connectivity.
//! `nodes_over_oracle` is the stop's nodes over those of the first checkpoint within 0.05
//! of the run's final figures (a rule that never holds stops at the horizon). On scenes
//! whose true connectivity is below 0.95 (*apart*), `nodes_over_limit` is the stop's
//! nodes over the single-test limit `P + ln(1 / delta) / bound`, `P` the nodes at the
//! last checkpoint that made progress before the stop.
//!
//! `cargo bench --bench verdict -- --json [--quick] [--seeds N] [--horizon N]
//! [--scenes a,b] [--svg FILE]`

use roadmap_monitor::Criterion;
use roadmap_monitor::catalogue::builtin_scene_names;
use roadmap_monitor::sampling::Method;
use roadmap_monitor::sweep::{
    DEFAULT_WITNESS_SEED, Grid, GridSpec, MATERIAL, Recording, record_grid,
};
use serde_json::{Value, json};
use std::collections::BTreeMap;
use std::time::Instant;

const WITNESSES: usize = 100;
const STEP: u64 = 50;
/// The least horizon of the corpus scenes under `benches/scenes/` (free spaces in pieces):
/// the default rule needs about 5,100 quiet nodes, so a shorter one could not show where it
/// stops there.
const CORPUS_HORIZON: u64 = 8000;

/// True connectivity below this: the free space is apart.
const APART: f64 = 0.95;

/// The corpus of free spaces in pieces, as scene files under `benches/scenes/`. The truth
/// of `cage-2d` is known by construction (`sweep::Truth::ByConstruction`).
const CORPUS: [&str; 5] = [
    "sealed-2d",
    "sealed-4d",
    "hole-and-sealed-4d",
    "slit-2d",
    "cage-2d",
];

/// What a scene name of `--scenes` is given to the sweep as: a corpus scene's file, or
/// the built-in name.
fn scene_source(name: &str) -> String {
    if CORPUS.contains(&name) {
        format!("{}/benches/scenes/{name}.json", env!("CARGO_MANIFEST_DIR"))
    } else {
        name.to_string()
    }
}

struct Options {
    json: bool,
    seeds: u64,
    horizon: u64,
    scenes: Vec<String>,
    svg: Option<String>,
    quick: bool,
}

fn options() -> Options {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let value = |key: &str| {
        args.iter()
            .position(|a| a == key)
            .and_then(|i| args.get(i + 1).cloned())
    };
    let quick = args.iter().any(|a| a == "--quick");
    let number = |key: &str, default: u64| {
        value(key).map_or(default, |v| {
            v.parse()
                .unwrap_or_else(|_| panic!("{key}: {v:?} is not a number"))
        })
    };
    let scenes = value("--scenes").map_or_else(
        || {
            if quick {
                ["boxes-2d", "hook-2d", "maze-2d"]
                    .map(String::from)
                    .to_vec()
            } else {
                builtin_scene_names()
                    .into_iter()
                    .chain(CORPUS)
                    .map(String::from)
                    .collect()
            }
        },
        |s| s.split(',').map(String::from).collect(),
    );
    Options {
        json: args.iter().any(|a| a == "--json"),
        seeds: number("--seeds", if quick { 2 } else { 5 }),
        horizon: number("--horizon", if quick { 2500 } else { 5000 }),
        scenes,
        svg: value("--svg"),
        quick,
    }
}

/// One recorded run.
struct Run {
    scene: String,
    method: Method,
    seed: u64,
    recording: Recording,
}

impl Run {
    /// The true connectivity, when it is known.
    fn truth(&self) -> Option<f64> {
        self.recording.truth.connectivity()
    }
}

/// Every run of `options`, scene by scene in the order given, then sampler, then seed:
/// one sweep grid per horizon (the corpus scenes grow to at least [`CORPUS_HORIZON`]),
/// recorded by `sweep::record_grid` on every core.
fn record_all(options: &Options) -> Vec<Run> {
    let horizon_of = |name: &str| {
        if CORPUS.contains(&name) {
            options.horizon.max(CORPUS_HORIZON)
        } else {
            options.horizon
        }
    };
    let mut horizons: Vec<u64> = options.scenes.iter().map(|s| horizon_of(s)).collect();
    horizons.sort_unstable();
    horizons.dedup();
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get());
    let mut recorded = BTreeMap::new();
    for horizon in horizons {
        let names: Vec<&String> = options
            .scenes
            .iter()
            .filter(|s| horizon_of(s) == horizon)
            .collect();
        let grid = Grid::new(GridSpec {
            scenes: names.iter().map(|s| scene_source(s)).collect(),
            samplers: Method::ALL.iter().map(|m| m.name().to_string()).collect(),
            connections: vec!["knn:10".into()],
            seeds: format!("1-{}", options.seeds),
            criteria: vec!["none".into()],
            criterion_grids: Vec::new(),
            horizon,
            step: STEP,
            witnesses: WITNESSES,
            witness_seed: DEFAULT_WITNESS_SEED,
        })
        .unwrap_or_else(|e| panic!("--scenes: {e}"));
        for (run, recording) in record_grid(&grid, threads).unwrap_or_else(|e| panic!("{e}")) {
            let scene = names[run.scene].clone();
            recorded.insert(
                (scene, run.sampler.name(), run.seed),
                (run.sampler, recording),
            );
        }
    }
    let mut runs = Vec::new();
    for scene in &options.scenes {
        for method in Method::ALL {
            for seed in 1..=options.seeds {
                if let Some((method, recording)) =
                    recorded.remove(&(scene.clone(), method.name(), seed))
                {
                    runs.push(Run {
                        scene: scene.clone(),
                        method,
                        seed,
                        recording,
                    });
                }
            }
        }
    }
    runs
}

/// Where one rule stopped one run, and whether wrongly.
#[derive(Clone, Copy)]
struct Judged {
    stop_nodes: u64,
    stopped: bool,
    false_stop: bool,
    over_oracle: f64,
    /// Nodes since the last checkpoint that made progress, at the stop.
    quiet_at_stop: u64,
    /// The stop's nodes over `P + ln(1 / delta) / bound`.
    over_limit: f64,
}

/// Judges `rule` on `run` (`Recording::judge`); the limit is taken at `delta` and `bound`.
fn judge(rule: &Criterion, run: &Run, (delta, bound): (f64, f64)) -> Judged {
    let judged = run.recording.judge(rule);
    let stopped = judged.stop.is_some();
    Judged {
        stop_nodes: judged.stop_nodes,
        stopped,
        false_stop: judged.false_stop,
        over_oracle: judged.nodes_over_oracle,
        quiet_at_stop: judged.stop_nodes - judged.progress_nodes,
        // A run that never stopped is censored at the horizon: its ratio is unknown but
        // larger than any stop's, so it counts as infinite rather than flattering the median.
        over_limit: if stopped {
            judged.stop_nodes as f64 / (judged.progress_nodes as f64 + (1.0 / delta).ln() / bound)
        } else {
            f64::INFINITY
        },
    }
}

/// The figures of one rule over some runs.
fn summarize(judged: &[Judged], apart: bool) -> Value {
    let false_stops = judged.iter().filter(|j| j.false_stop).count();
    let mut stops: Vec<f64> = judged.iter().map(|j| j.stop_nodes as f64).collect();
    let mut ratios: Vec<f64> = judged.iter().map(|j| j.over_oracle).collect();
    let mut quiet: Vec<f64> = judged
        .iter()
        .filter(|j| j.stopped)
        .map(|j| j.quiet_at_stop as f64)
        .collect();
    let mut row = json!({
        "runs": judged.len(),
        "stopped_runs": judged.iter().filter(|j| j.stopped).count(),
        "false_stops": false_stops,
        "false_stop_rate": false_stops as f64 / judged.len().max(1) as f64,
        "median_stop_nodes": finite(median(&mut stops)),
        "median_nodes_over_oracle": finite(median(&mut ratios)),
        "median_quiet_nodes_at_stop": finite(median(&mut quiet)),
    });
    if apart {
        let mut limits: Vec<f64> = judged.iter().map(|j| j.over_limit).collect();
        row["median_nodes_over_limit"] = finite(median(&mut limits));
    }
    row
}

/// A number, or `null` for NaN (JSON has no NaN).
fn finite(x: f64) -> Value {
    if x.is_finite() { json!(x) } else { Value::Null }
}

/// The `(delta, bound)` a rule's limit is measured at: its own for a confident rule, the
/// default's for the others.
fn limit_parameters(rule: &Criterion) -> (f64, f64) {
    match rule {
        Criterion::Confident { delta, bound, .. } => (*delta, *bound),
        _ => match Criterion::default() {
            Criterion::Confident { delta, bound, .. } => (delta, bound),
            _ => (0.05, roadmap_monitor::criteria::CONFIDENT_BOUND),
        },
    }
}

fn median(values: &mut [f64]) -> f64 {
    values.sort_by(f64::total_cmp);
    match values.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => values[n / 2],
        n => 0.5 * (values[n / 2 - 1] + values[n / 2]),
    }
}

/// The rules compared: the default first, then the new rule at other settings, then the
/// baselines.
fn rules() -> Vec<(String, Criterion, bool)> {
    let mut rules = vec![("default".to_string(), Criterion::default(), false)];
    for bound in [0.001, 0.002, 0.005, 0.01] {
        rules.push((
            format!("confident:bound={bound}"),
            Criterion::confident(0.05, bound, MATERIAL).expect("valid"),
            false,
        ));
    }
    rules.push(("spec3b".into(), Criterion::spec_default(), true));
    for cap in [500, 1000, 2000] {
        rules.push((format!("node_cap:{cap}"), Criterion::node_cap(cap), true));
    }
    for nodes in [100, 250, 500, 1000] {
        rules.push((
            format!("quiet_nodes:{nodes}"),
            Criterion::QuietNodes { nodes },
            true,
        ));
    }
    for coverage in [0.9, 0.95, 0.99] {
        rules.push((
            format!("coverage_at_least:{coverage}"),
            Criterion::CoverageAtLeast { coverage },
            true,
        ));
    }
    rules
}

fn main() {
    let options = options();
    let started = Instant::now();
    let runs = record_all(&options);
    let record_s = started.elapsed().as_secs_f64();

    let judging = Instant::now();
    let rules = rules();
    // judged[rule][run]
    let judged: Vec<Vec<Judged>> = rules
        .iter()
        .map(|(_, rule, _)| {
            let at = limit_parameters(rule);
            runs.iter().map(|r| judge(rule, r, at)).collect()
        })
        .collect();
    let apart_scene = |scene: &str| {
        let mut truths: Vec<f64> = runs
            .iter()
            .filter(|r| r.scene == scene)
            .filter_map(Run::truth)
            .collect();
        !truths.is_empty() && median(&mut truths) < APART
    };
    let apart: Vec<bool> = runs.iter().map(|r| apart_scene(&r.scene)).collect();
    let mut table = Vec::new();
    let mut summary = std::collections::BTreeMap::new();
    for ((label, rule, baseline), judged) in rules.iter().zip(&judged) {
        let mut row = summarize(judged, false);
        let apart_runs: Vec<&Judged> = judged
            .iter()
            .zip(&apart)
            .filter(|(_, a)| **a)
            .map(|(j, _)| j)
            .collect();
        let mut limits: Vec<f64> = apart_runs.iter().map(|j| j.over_limit).collect();
        let mut apart_quiet: Vec<f64> = apart_runs
            .iter()
            .filter(|j| j.stopped)
            .map(|j| j.quiet_at_stop as f64)
            .collect();
        row["criterion"] = json!(label);
        row["rule"] = json!(rule.name());
        row["baseline"] = json!(baseline);
        row["apart_runs"] = json!(apart_runs.len());
        row["apart_stopped_runs"] = json!(apart_runs.iter().filter(|j| j.stopped).count());
        row["apart_median_nodes_over_limit"] = finite(median(&mut limits));
        row["apart_median_quiet_nodes_at_stop"] = finite(median(&mut apart_quiet));
        summary.insert(
            label.clone(),
            (
                row["false_stop_rate"].as_f64().unwrap_or(f64::NAN),
                row["median_nodes_over_oracle"].as_f64().unwrap_or(f64::NAN),
                *baseline,
                row["apart_median_nodes_over_limit"]
                    .as_f64()
                    .unwrap_or(f64::NAN),
            ),
        );
        table.push(row);
    }
    let (default_false, default_ratio, _, apart_over_limit) = summary["default"];
    let dominated_by: Vec<&String> = summary
        .iter()
        .filter(|(_, (f, r, baseline, _))| *baseline && *f <= default_false && *r <= default_ratio)
        .map(|(label, _)| label)
        .collect();
    let mut per_scene = serde_json::Map::new();
    let mut per_scene_default = Vec::new();
    let mut worst_scene_false_stop_rate = 0.0f64;
    for scene in &options.scenes {
        let mine: Vec<usize> = (0..runs.len())
            .filter(|&i| &runs[i].scene == scene)
            .collect();
        let is_apart = apart_scene(scene);
        let mut criteria = serde_json::Map::new();
        for ((label, _, _), judged) in rules.iter().zip(&judged) {
            let picked: Vec<Judged> = mine.iter().map(|&i| judged[i]).collect();
            criteria.insert(label.clone(), summarize(&picked, is_apart));
        }
        let default = &criteria["default"];
        let rate = default["false_stop_rate"].as_f64().unwrap_or(0.0);
        worst_scene_false_stop_rate = worst_scene_false_stop_rate.max(rate);
        let mut truths: Vec<f64> = mine.iter().filter_map(|&i| runs[i].truth()).collect();
        let record_s: f64 = mine.iter().map(|&i| runs[i].recording.seconds).sum();
        per_scene_default.push(json!({
            "scene": scene,
            "runs": mine.len(),
            "default_false_stops": default["false_stops"],
            "default_stopped": default["stopped_runs"],
            "default_median_nodes_over_oracle": default["median_nodes_over_oracle"],
            "spec3b_false_stops": criteria["spec3b"]["false_stops"],
            "record_s": record_s,
        }));
        per_scene.insert(
            scene.clone(),
            json!({
                "runs": mine.len(),
                "true_connectivity_median": finite(median(&mut truths)),
                "apart": is_apart,
                "record_s": record_s,
                "criteria": criteria,
            }),
        );
    }
    if let Some(path) = &options.svg {
        plot(path, &runs).unwrap_or_else(|e| panic!("--svg {path}: {e}"));
    }
    let spec3b_false = summary["spec3b"].0;
    let out = json!({
        "default_criterion": Criterion::default().name(),
        "default_false_stop_rate": default_false,
        "spec3b_false_stop_rate": spec3b_false,
        "default_median_nodes_over_oracle": default_ratio,
        "dominated_by": dominated_by,
        "apart_median_nodes_over_limit": finite(apart_over_limit),
        "worst_scene_false_stop_rate": worst_scene_false_stop_rate,
        "targets": {
            "default_false_stop_rate": 0.05,
            "worst_scene_false_stop_rate": 0.05,
            "default_median_nodes_over_oracle": 4.0,
            "apart_median_nodes_over_limit": 2.0,
            "dominated_by": "empty",
        },
        "meets_targets": default_false <= 0.05
            && worst_scene_false_stop_rate <= 0.05
            && default_ratio <= 4.0
            && (apart_over_limit.is_nan() || apart_over_limit <= 2.0)
            && dominated_by.is_empty(),
        "corpus": {
            "scenes": options.scenes,
            "samplers": Method::ALL.iter().map(|m| m.name()).collect::<Vec<_>>(),
            "seeds": options.seeds,
            "runs": runs.len(),
            "horizon_nodes": options.horizon,
            "step": STEP,
            "witnesses": WITNESSES,
            "connect": "knn:10",
            "quick": options.quick,
        },
        "criteria": table,
        "per_scene": per_scene,
        "per_scene_default": per_scene_default,
        "record_s": record_s,
        "judge_s": judging.elapsed().as_secs_f64(),
    });
    if options.json {
        println!("{out}");
    } else {
        println!("{}", serde_json::to_string_pretty(&out).expect("JSON"));
    }
}

/// Connectivity over nodes of a few runs, with where the default, SPEC §3b and a node
/// cap of 1,000 stopped.
fn plot(path: &str, runs: &[Run]) -> Result<(), Box<dyn std::error::Error>> {
    use plotters::prelude::*;
    let wanted = [
        ("hook", Method::Bridge),
        ("serial-walls", Method::Gauss),
        ("hook", Method::Basic),
        ("boxes-4d", Method::Bridge),
    ];
    let chosen: Vec<&Run> = wanted
        .iter()
        .filter_map(|(scene, method)| {
            runs.iter()
                .find(|r| r.scene == *scene && r.method == *method && r.seed == 1)
        })
        .collect();
    if chosen.is_empty() {
        return Err("none of the runs to plot is in the corpus".into());
    }
    let root = SVGBackend::new(path, (900, 260 * chosen.len() as u32)).into_drawing_area();
    root.fill(&WHITE)?;
    let panels = root.split_evenly((chosen.len(), 1));
    let marks = [
        ("default", Criterion::default(), RED),
        ("spec3b", Criterion::spec_default(), BLUE),
        ("node cap 1000", Criterion::node_cap(1000), GREEN),
    ];
    for (panel, run) in panels.iter().zip(&chosen) {
        let checkpoints = &run.recording.checkpoints;
        let horizon = checkpoints.last().map_or(1, |c| c.report.figures.nodes) as f64;
        let mut chart = ChartBuilder::on(panel)
            .caption(
                format!("{} / {} / seed {}", run.scene, run.method.name(), run.seed),
                ("sans-serif", 16),
            )
            .margin(8)
            .x_label_area_size(28)
            .y_label_area_size(40)
            .build_cartesian_2d(0.0..horizon, 0.0..1.05)?;
        chart
            .configure_mesh()
            .x_desc("nodes")
            .y_desc("connectivity")
            .draw()?;
        chart
            .draw_series(LineSeries::new(
                checkpoints
                    .iter()
                    .map(|c| (c.report.figures.nodes as f64, c.report.figures.connectivity)),
                BLACK,
            ))?
            .label("connectivity")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], BLACK));
        for (label, rule, colour) in &marks {
            if let Some(stop) = run.recording.judge(rule).stop {
                let x = checkpoints[stop].report.figures.nodes as f64;
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        vec![(x, 0.0), (x, 1.05)],
                        colour.stroke_width(2),
                    )))?
                    .label(format!("{label} stops"))
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 16, y)], colour.stroke_width(2))
                    });
            }
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .position(SeriesLabelPosition::LowerRight)
            .draw()?;
    }
    root.present()?;
    Ok(())
}
