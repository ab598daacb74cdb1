//! Is the verdict right? Every built-in scene x the five samplers x seeds, each run
//! recorded once to a horizon with no criterion, then every criterion judged offline on
//! the recording (as `roadmap-monitor criteria` does), against the truth:
//!
//! - `boxes` scenes: the exact connectivity of the free space for the run's witnesses
//!   (`BoxesSpace::free_space_components`);
//! - robot scenes: the same run's future up to the horizon.
//!
//! A stop is *false* when, for `boxes`, the true connectivity is above the stop's by more
//! than 0.05, and for a robot scene when the run later gains more than 0.05 of coverage
//! or connectivity. `nodes_over_oracle` is the stop's nodes over those of the first
//! checkpoint within 0.05 of the run's final figures (a rule that never holds stops at the
//! horizon).
//!
//! `cargo bench --bench verdict -- --json [--quick] [--seeds N] [--horizon N]
//! [--scenes a,b] [--svg FILE]`

use roadmap_monitor::catalogue::{LoadedScene, builtin_scene_names, load_scene};
use roadmap_monitor::sampling::{Connect, Method, Prm, SamplerSettings, sample_nodes};
use roadmap_monitor::{CheckpointReport, CheckpointStats, Criterion, Monitor, MonitorConfig};
use serde_json::{Value, json};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

const WITNESSES: usize = 100;
const WITNESS_SEED: u64 = 20_050_012;
const STEP: u64 = 50;
const MATERIAL: f64 = 0.05;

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
                vec!["boxes-2d".into(), "hook-2d".into(), "maze-2d".into()]
            } else {
                builtin_scene_names()
                    .into_iter()
                    .map(String::from)
                    .collect()
            }
        },
        |s| s.split(',').map(String::from).collect(),
    );
    Options {
        json: args.iter().any(|a| a == "--json"),
        seeds: number("--seeds", if quick { 2 } else { 5 }),
        horizon: number("--horizon", if quick { 1500 } else { 5000 }),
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
    reports: Vec<CheckpointReport>,
    history: Vec<CheckpointStats>,
    /// The true connectivity for `boxes` scenes.
    truth: Option<f64>,
    seconds: f64,
}

fn record(scene: &LoadedScene, method: Method, seed: u64, horizon: u64) -> Run {
    let space = &*scene.space;
    let settings = SamplerSettings {
        bounds_as_walls: scene.as_boxes().is_some(),
        local_planner_check: scene.as_boxes().is_none(),
        ..SamplerSettings::default()
    };
    let witnesses = sample_nodes(space, Method::Basic, &settings, WITNESSES, WITNESS_SEED)
        .expect("witnesses of a built-in scene");
    let truth = scene.as_boxes().map(|b| {
        b.free_space_components()
            .expect("a built-in boxes scene decomposes")
            .connectivity(&witnesses)
    });
    let config = MonitorConfig::builder(space.state_dimension())
        .witnesses(witnesses)
        .criterion(Criterion::Never)
        .build()
        .expect("a valid config");
    let mut monitor = Monitor::new(config, space).expect("a monitor");
    let mut prm =
        Prm::new(space, method, &settings, seed, Connect::Nearest(10)).expect("a sampler");
    let started = Instant::now();
    let (steps, _) = prm
        .run(&mut monitor, STEP, horizon, |_| {})
        .expect("the run");
    Run {
        scene: scene.name.clone(),
        method,
        seed,
        reports: steps.into_iter().map(|s| s.report).collect(),
        history: monitor.history().to_vec(),
        truth,
        seconds: started.elapsed().as_secs_f64(),
    }
}

/// Where one rule stopped one run, and whether wrongly.
struct Judged {
    stop_nodes: u64,
    stopped: bool,
    false_stop: bool,
    over_oracle: f64,
}

fn oracle_nodes(run: &Run) -> u64 {
    let end = &run.reports.last().expect("a checkpoint").figures;
    run.reports
        .iter()
        .find(|r| {
            (r.figures.coverage - end.coverage).abs() <= MATERIAL
                && (r.figures.connectivity - end.connectivity).abs() <= MATERIAL
        })
        .map_or(end.nodes, |r| r.figures.nodes)
        .max(1)
}

fn judge(rule: &Criterion, run: &Run) -> Judged {
    let stop = (1..=run.history.len()).find(|&i| rule.evaluate(&run.history[..i]).holds);
    let end = run.reports.len();
    let at = stop.unwrap_or(end) - 1;
    let figures = &run.reports[at].figures;
    let false_stop = stop.is_some()
        && match run.truth {
            Some(truth) => truth - figures.connectivity > MATERIAL,
            None => run.reports[at..].iter().any(|r| {
                r.figures.connectivity - figures.connectivity > MATERIAL
                    || r.figures.coverage - figures.coverage > MATERIAL
            }),
        };
    Judged {
        stop_nodes: figures.nodes,
        stopped: stop.is_some(),
        false_stop,
        over_oracle: figures.nodes as f64 / oracle_nodes(run) as f64,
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
    let scenes: Vec<LoadedScene> = options
        .scenes
        .iter()
        .map(|name| load_scene(name).unwrap_or_else(|e| panic!("--scenes: {e}")))
        .collect();
    let jobs: Vec<(usize, Method, u64)> = (0..scenes.len())
        .flat_map(|s| Method::ALL.into_iter().map(move |m| (s, m)))
        .flat_map(|(s, m)| (1..=options.seeds).map(move |seed| (s, m, seed)))
        .collect();
    let started = Instant::now();
    let next = AtomicUsize::new(0);
    let runs = Mutex::new(Vec::new());
    let threads = std::thread::available_parallelism().map_or(2, |n| n.get());
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(&(s, method, seed)) = jobs.get(i) else {
                        break;
                    };
                    let run = record(&scenes[s], method, seed, options.horizon);
                    runs.lock().expect("no panic while held").push((i, run));
                }
            });
        }
    });
    let mut runs = runs.into_inner().expect("no panic while held");
    runs.sort_by_key(|(i, _)| *i);
    let runs: Vec<Run> = runs.into_iter().map(|(_, r)| r).collect();
    let record_s = started.elapsed().as_secs_f64();

    let judging = Instant::now();
    let mut table = Vec::new();
    let mut summary = std::collections::BTreeMap::new();
    for (label, rule, baseline) in rules() {
        let judged: Vec<Judged> = runs.iter().map(|r| judge(&rule, r)).collect();
        let false_stops = judged.iter().filter(|j| j.false_stop).count();
        let stopped = judged.iter().filter(|j| j.stopped).count();
        let false_stop_rate = false_stops as f64 / runs.len().max(1) as f64;
        let mut stops: Vec<f64> = judged.iter().map(|j| j.stop_nodes as f64).collect();
        let mut ratios: Vec<f64> = judged.iter().map(|j| j.over_oracle).collect();
        let row = json!({
            "criterion": label,
            "rule": rule.name(),
            "baseline": baseline,
            "runs": runs.len(),
            "stopped_runs": stopped,
            "false_stops": false_stops,
            "false_stop_rate": false_stop_rate,
            "median_stop_nodes": median(&mut stops),
            "median_nodes_over_oracle": median(&mut ratios),
        });
        summary.insert(
            label.clone(),
            (
                false_stop_rate,
                row["median_nodes_over_oracle"].as_f64().unwrap_or(f64::NAN),
                baseline,
            ),
        );
        table.push(row);
    }
    let (default_false, default_ratio, _) = summary["default"];
    let dominated_by: Vec<&String> = summary
        .iter()
        .filter(|(_, (f, r, baseline))| *baseline && *f <= default_false && *r <= default_ratio)
        .map(|(label, _)| label)
        .collect();
    let per_scene: Vec<Value> = options
        .scenes
        .iter()
        .map(|scene| {
            let mine: Vec<&Run> = runs.iter().filter(|r| &r.scene == scene).collect();
            let judged: Vec<Judged> = mine
                .iter()
                .map(|r| judge(&Criterion::default(), r))
                .collect();
            let spec: Vec<Judged> = mine
                .iter()
                .map(|r| judge(&Criterion::spec_default(), r))
                .collect();
            let mut ratios: Vec<f64> = judged.iter().map(|j| j.over_oracle).collect();
            json!({
                "scene": scene,
                "runs": mine.len(),
                "default_false_stops": judged.iter().filter(|j| j.false_stop).count(),
                "default_stopped": judged.iter().filter(|j| j.stopped).count(),
                "default_median_nodes_over_oracle": median(&mut ratios),
                "spec3b_false_stops": spec.iter().filter(|j| j.false_stop).count(),
                "record_s": mine.iter().map(|r| r.seconds).sum::<f64>(),
            })
        })
        .collect();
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
        "targets": {"default_false_stop_rate": 0.10, "default_median_nodes_over_oracle": 4.0, "dominated_by": "empty"},
        "meets_targets": default_false <= 0.10 && default_ratio <= 4.0 && dominated_by.is_empty(),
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
        "per_scene_default": per_scene,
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
        let horizon = run.reports.last().map_or(1, |r| r.figures.nodes) as f64;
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
                run.reports
                    .iter()
                    .map(|r| (r.figures.nodes as f64, r.figures.connectivity)),
                BLACK,
            ))?
            .label("connectivity")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], BLACK));
        for (label, rule, colour) in &marks {
            if let Some(i) =
                (1..=run.history.len()).find(|&i| rule.evaluate(&run.history[..i]).holds)
            {
                let x = run.reports[i - 1].figures.nodes as f64;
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
