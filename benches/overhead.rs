//! What the monitor adds to the planner it watches (issue 13).
//!
//! Per scene, the PRM alone (no monitor at all) and the PRM with the monitor at its
//! defaults, in one process: basic sampling, `knn:10`, a checkpoint every 50 nodes,
//! 2,000 nodes, 100 uniform witnesses, the same seed. The two roadmaps are asserted
//! equal. Each pair runs several times, alternating which goes first (the machine's speed
//! drifts), and the medians are reported with every run in the `_runs` arrays.
//!
//! A third run per repeat, interleaved with the others, hands the same calls to the
//! background monitor (`Monitor::spawn`): after each step of the planner, its new nodes
//! and edges as `Prm::add_nodes` gives them, then `request_checkpoint`.
//! `overhead_threaded` is the planner thread's wall time then over the planner alone;
//! `threaded_total_s` adds the wait for the last reports; `threaded_equal` says whether
//! every report equalled the inline monitor's. `load_average` is the machine's (1-minute
//! figure, from `/proc/loadavg`) before and after: the machine may be shared.
//!
//! `cargo bench --bench overhead -- --json` prints one JSON object; `--quick` runs 500
//! nodes once (for CI); `--scenes a,b` picks scenes; `--repeats n` sets the repeats (3
//! by default, 1 with `--quick`); `--with-full-checks` adds a third
//! run per repeat, interleaved with the others, in which every question of the monitor
//! takes the full swept check (`visible`, no shortcut: the monitor as it was before the
//! shortcut), reported as `monitored_full_s` and `overhead_full`. `cargo bench` passes
//! `--bench`, which is ignored.

use roadmap_monitor::catalogue::{LoadedScene, load_scene};
use roadmap_monitor::sampling::{Connect, Method, Prm, SamplerSettings, sample_nodes};
use roadmap_monitor::space::StateSpace;
use roadmap_monitor::{Monitor, MonitorConfig, Visibility};
use serde_json::{Value, json};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

const SCENES: [&str; 4] = ["hook", "maze", "serial-walls", "hook-2d"];
const SEED: u64 = 1;
/// The `run` command's default witness seed.
const WITNESS_SEED: u64 = 20_050_012;
const WITNESSES: usize = 100;
const STEP: u64 = 50;
const NEIGHBOURS: usize = 10;
const TARGET_OVERHEAD_MAX: f64 = 1.15;
const TARGET_OVERHEAD_THREADED_MAX: f64 = 1.05;

/// The monitor's local planner with a stopwatch: counts the questions and the time spent
/// answering them.
struct Timed<V> {
    inner: V,
    /// Answer `visible_inside` by the full check `visible` (no shortcut).
    full: bool,
    calls: AtomicU64,
    nanos: AtomicU64,
}

impl<V: Visibility> Timed<V> {
    fn new(inner: V, full: bool) -> Self {
        Self {
            inner,
            full,
            calls: AtomicU64::new(0),
            nanos: AtomicU64::new(0),
        }
    }

    fn time(&self, answer: impl FnOnce() -> bool) -> bool {
        let started = Instant::now();
        let visible = answer();
        self.nanos
            .fetch_add(started.elapsed().as_nanos() as u64, Ordering::Relaxed);
        self.calls.fetch_add(1, Ordering::Relaxed);
        visible
    }
}

impl<V: Visibility> Visibility for Timed<V> {
    fn visible(&self, p: &[f64], q: &[f64]) -> bool {
        self.time(|| self.inner.visible(p, q))
    }
    fn visible_inside(&self, p: &[f64], q: &[f64]) -> bool {
        if self.full {
            self.time(|| self.inner.visible(p, q))
        } else {
            self.time(|| self.inner.visible_inside(p, q))
        }
    }
    fn contains(&self, q: &[f64]) -> bool {
        self.inner.contains(q)
    }
    fn dimension(&self) -> Option<usize> {
        self.inner.dimension()
    }
}

/// What one run left behind.
struct Run {
    seconds: f64,
    local_planner_calls: u64,
    /// The roadmap, to check that both runs grew the same one.
    roadmap: Value,
    /// Monitored runs only: questions, the time inside them, and the last report.
    queries: u64,
    query_seconds: f64,
    oracle_calls: u64,
    last: Option<Value>,
    /// Every report, in order.
    reports: Vec<Value>,
    /// Threaded runs: the wall time until every report was in.
    total_seconds: f64,
}

fn settings(scene: &LoadedScene) -> SamplerSettings {
    SamplerSettings {
        max_attempts: 100_000,
        bounds_as_walls: scene.as_boxes().is_some(),
        local_planner_check: scene.as_boxes().is_none(),
        ..SamplerSettings::default()
    }
}

fn prm<'a>(scene: &'a LoadedScene) -> Prm<'a, dyn StateSpace + Send + Sync> {
    let space: &(dyn StateSpace + Send + Sync) = &*scene.space;
    Prm::new(
        space,
        Method::Basic,
        &settings(scene),
        SEED,
        Connect::Nearest(NEIGHBOURS),
    )
    .expect("basic sampling builds on every built-in scene")
}

fn alone(scene: &LoadedScene, nodes: u64) -> Run {
    let started = Instant::now();
    let mut prm = prm(scene);
    while prm.nodes() < nodes {
        prm.add_nodes_unwatched(STEP.min(nodes - prm.nodes()))
            .expect("the sampler finds free configurations");
    }
    let seconds = started.elapsed().as_secs_f64();
    Run {
        seconds,
        local_planner_calls: prm.local_planner_calls(),
        roadmap: prm.roadmap_json(),
        queries: 0,
        query_seconds: 0.0,
        oracle_calls: 0,
        last: None,
        reports: Vec::new(),
        total_seconds: seconds,
    }
}

fn monitored(scene: &LoadedScene, witnesses: &[Vec<f64>], nodes: u64, full: bool) -> Run {
    let space: &(dyn StateSpace + Send + Sync) = &*scene.space;
    let timed = Timed::new(space, full);
    let started = Instant::now();
    let config = MonitorConfig::builder(space.state_dimension())
        .witnesses(witnesses.to_vec())
        .build()
        .expect("the default config with sampled witnesses is valid");
    let mut monitor = Monitor::new(config, &timed).expect("the witnesses lie in the scene");
    let mut prm = prm(scene);
    let mut last = None;
    let mut reports = Vec::new();
    // Every checkpoint is taken, but a stop is not obeyed: both runs grow `nodes` nodes.
    while prm.nodes() < nodes {
        let record = prm
            .step(STEP.min(nodes - prm.nodes()), &mut monitor)
            .expect("the sampler finds free configurations");
        reports.push(record.report.to_json());
        last = Some(record.report);
    }
    let seconds = started.elapsed().as_secs_f64();
    let last = last.expect("at least one step");
    Run {
        seconds,
        local_planner_calls: prm.local_planner_calls(),
        roadmap: prm.roadmap_json(),
        queries: timed.calls.load(Ordering::Relaxed),
        query_seconds: timed.nanos.load(Ordering::Relaxed) as f64 * 1e-9,
        oracle_calls: last.oracle_calls,
        last: Some(last.to_json()),
        reports,
        total_seconds: seconds,
    }
}

/// The planner with the background monitor: after each step, the step's nodes and edges
/// go to the handle in the order `Prm::add_nodes` gives them (each node, then its edges),
/// and a checkpoint is requested; the planner never waits for a report.
fn threaded(scene: &LoadedScene, witnesses: &[Vec<f64>], nodes: u64) -> Run {
    let space: Arc<dyn StateSpace + Send + Sync> = Arc::clone(&scene.space);
    let started = Instant::now();
    let config = MonitorConfig::builder(space.state_dimension())
        .witnesses(witnesses.to_vec())
        .build()
        .expect("the default config with sampled witnesses is valid");
    let mut monitor = Monitor::new(config, space)
        .expect("the witnesses lie in the scene")
        .spawn()
        .expect("a thread for the monitor");
    let mut prm = prm(scene);
    let (mut handed, mut neighbours) = (0usize, Vec::new());
    while prm.nodes() < nodes {
        let first = prm.nodes();
        prm.add_nodes_unwatched(STEP.min(nodes - prm.nodes()))
            .expect("the sampler finds free configurations");
        let edges = &prm.edges()[handed..];
        let mut k = 0;
        for id in first..prm.nodes() {
            let q = prm.configuration(id).expect("a node of the driver");
            monitor.add_node(id, q).expect("the monitor takes the node");
            neighbours.clear();
            while k < edges.len() && edges[k].1 == id {
                neighbours.push(edges[k].0);
                k += 1;
            }
            monitor
                .add_edges(id, &neighbours)
                .expect("the monitor takes the edges");
        }
        handed = prm.edges().len();
        monitor.request_checkpoint().expect("the worker is alive");
    }
    let seconds = started.elapsed().as_secs_f64();
    let reports = monitor.wait_reports().expect("every report");
    let total_seconds = started.elapsed().as_secs_f64();
    let last = reports.last().expect("at least one step");
    Run {
        seconds,
        local_planner_calls: prm.local_planner_calls(),
        roadmap: prm.roadmap_json(),
        queries: 0,
        query_seconds: 0.0,
        oracle_calls: last.oracle_calls,
        last: Some(last.to_json()),
        reports: reports.iter().map(|r| r.to_json()).collect(),
        total_seconds,
    }
}

/// The 1-minute load average of the machine.
fn load_average() -> f64 {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|s| s.split_whitespace().next().and_then(|v| v.parse().ok()))
        .unwrap_or(f64::NAN)
}

fn median(values: &[f64]) -> f64 {
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let n = sorted.len();
    if n % 2 == 1 {
        sorted[n / 2]
    } else {
        (sorted[n / 2 - 1] + sorted[n / 2]) / 2.0
    }
}

fn round(x: f64, digits: i32) -> f64 {
    let scale = 10f64.powi(digits);
    (x * scale).round() / scale
}

fn scene_figures(name: &str, nodes: u64, repeats: usize, with_full: bool) -> Value {
    let scene = load_scene(name).unwrap_or_else(|e| panic!("built-in scene {name}: {e}"));
    let space: &(dyn StateSpace + Send + Sync) = &*scene.space;
    let witnesses = sample_nodes(
        space,
        Method::Basic,
        &settings(&scene),
        WITNESSES,
        WITNESS_SEED,
    )
    .expect("the witnesses can be sampled");
    let (mut alone_s, mut monitored_s, mut overhead, mut query_s) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut full_s, mut overhead_full) = (Vec::new(), Vec::new());
    let (mut threaded_s, mut threaded_total_s, mut overhead_threaded) =
        (Vec::new(), Vec::new(), Vec::new());
    let mut threaded_equal = true;
    let mut reference: Option<(Run, Run)> = None;
    for repeat in 0..repeats {
        // Alone, monitored, threaded and (optionally) monitored with full checks, in an
        // order that rotates from one repeat to the next.
        let variants = if with_full { 4 } else { 3 };
        let (mut a, mut m, mut t, mut full) = (None, None, None, None);
        for k in 0..variants {
            match (repeat + k) % variants {
                0 => a = Some(alone(&scene, nodes)),
                1 => m = Some(monitored(&scene, &witnesses, nodes, false)),
                2 => t = Some(threaded(&scene, &witnesses, nodes)),
                _ => full = Some(monitored(&scene, &witnesses, nodes, true)),
            }
        }
        let (a, m, t) = (
            a.expect("ran alone"),
            m.expect("ran monitored"),
            t.expect("ran threaded"),
        );
        assert_eq!(t.roadmap, m.roadmap, "{name}: the roadmaps differ");
        threaded_equal &= t.reports == m.reports;
        threaded_s.push(t.seconds);
        threaded_total_s.push(t.total_seconds);
        overhead_threaded.push(t.seconds / a.seconds);
        if let Some(f) = full {
            assert_eq!(f.roadmap, m.roadmap, "{name}: the roadmaps differ");
            assert_eq!(f.last, m.last, "{name}: the shortcut changed a figure");
            full_s.push(f.seconds);
            overhead_full.push(f.seconds / a.seconds);
        }
        assert_eq!(
            a.roadmap, m.roadmap,
            "{name}: the monitor changed the roadmap"
        );
        assert_eq!(a.local_planner_calls, m.local_planner_calls);
        if let Some((a0, m0)) = &reference {
            assert_eq!(
                a0.roadmap, a.roadmap,
                "{name}: the roadmap is not deterministic"
            );
            assert_eq!(m0.last, m.last, "{name}: the figures are not deterministic");
        }
        alone_s.push(a.seconds);
        monitored_s.push(m.seconds);
        overhead.push(m.seconds / a.seconds);
        query_s.push(m.query_seconds);
        if reference.is_none() {
            reference = Some((a, m));
        }
    }
    let (a, m) = reference.expect("at least one repeat");
    let last = m.last.clone().expect("a monitored run has a report");
    let r = |v: &[f64]| v.iter().map(|&x| round(x, 4)).collect::<Vec<_>>();
    let mut out = json!({
        "alone_s": round(median(&alone_s), 4),
        "monitored_s": round(median(&monitored_s), 4),
        "overhead": round(median(&overhead), 3),
        "planner_local_planner_calls": a.local_planner_calls,
        "monitor_queries": m.queries,
        "monitor_query_s": round(median(&query_s), 4),
        "oracle_calls": m.oracle_calls,
        "alone_s_runs": r(&alone_s),
        "monitored_s_runs": r(&monitored_s),
        "overhead_runs": overhead.iter().map(|&x| round(x, 3)).collect::<Vec<_>>(),
        "monitor_query_s_runs": r(&query_s),
        "threaded_s": round(median(&threaded_s), 4),
        "threaded_total_s": round(median(&threaded_total_s), 4),
        "overhead_threaded": round(median(&overhead_threaded), 3),
        "threaded_s_runs": r(&threaded_s),
        "overhead_threaded_runs": overhead_threaded.iter().map(|&x| round(x, 3)).collect::<Vec<_>>(),
        "threaded_equal": threaded_equal,
        "figures": {
            "nodes": last["nodes"], "edges": last["edges"], "components": last["components"],
            "coverage": last["coverage"], "connectivity": last["connectivity"],
            "revealing": last["revealing"], "trapped": last["trapped"],
        },
    });
    if with_full {
        out["monitored_full_s"] = round(median(&full_s), 4).into();
        out["overhead_full"] = round(median(&overhead_full), 3).into();
        out["monitored_full_s_runs"] = r(&full_s).into();
        out["overhead_full_runs"] = overhead_full
            .iter()
            .map(|&x| round(x, 3))
            .collect::<Vec<_>>()
            .into();
    }
    out
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (mut json_out, mut quick, mut with_full) = (false, false, false);
    let mut scenes = SCENES.map(String::from).to_vec();
    let mut repeats_arg: Option<usize> = None;
    let mut i = 0;
    while i < args.len() {
        match args[i].as_str() {
            "--json" => json_out = true,
            "--quick" => quick = true,
            "--with-full-checks" => with_full = true,
            "--bench" => {}
            "--scenes" if i + 1 < args.len() => {
                i += 1;
                scenes = args[i].split(',').map(String::from).collect();
            }
            "--repeats" if i + 1 < args.len() => {
                i += 1;
                match args[i].parse() {
                    Ok(n) if n > 0 => repeats_arg = Some(n),
                    _ => {
                        eprintln!(
                            "overhead: --repeats wants a positive count, not {:?}",
                            args[i]
                        );
                        std::process::exit(2);
                    }
                }
            }
            other => {
                eprintln!(
                    "overhead: unknown argument {other:?} (known: --json, --quick, --with-full-checks, --scenes a,b, --repeats n)"
                );
                std::process::exit(2);
            }
        }
        i += 1;
    }
    let (nodes, repeats) = if quick { (500, 1) } else { (2000, 3) };
    let repeats = repeats_arg.unwrap_or(repeats);
    let mut per_scene = serde_json::Map::new();
    let mut overhead_max = 0.0f64;
    let mut overhead_threaded_max = 0.0f64;
    let mut threaded_equal = true;
    let load_before = load_average();
    for name in &scenes {
        let figures = scene_figures(name, nodes, repeats, with_full);
        overhead_max = overhead_max.max(figures["overhead"].as_f64().unwrap_or(0.0));
        overhead_threaded_max =
            overhead_threaded_max.max(figures["overhead_threaded"].as_f64().unwrap_or(0.0));
        threaded_equal &= figures["threaded_equal"].as_bool().unwrap_or(false);
        if !json_out {
            eprintln!("{name}: {figures}");
        }
        per_scene.insert(name.clone(), figures);
    }
    let out = json!({
        "bench": "overhead",
        "nodes": nodes,
        "step": STEP,
        "connect": format!("knn:{NEIGHBOURS}"),
        "witnesses": WITNESSES,
        "repeats": repeats,
        "scenes": per_scene,
        "overhead_max": round(overhead_max, 3),
        "target_overhead_max": TARGET_OVERHEAD_MAX,
        "overhead_threaded_max": round(overhead_threaded_max, 3),
        "target_overhead_threaded_max": TARGET_OVERHEAD_THREADED_MAX,
        "threaded_equal": threaded_equal,
        "load_average": [load_before, load_average()],
        "cores": std::thread::available_parallelism().map_or(0, |n| n.get()),
    });
    println!("{out}");
}
