//! What the monitor adds to the planner it watches (issue 13).
//!
//! Per scene, the PRM alone (no monitor at all) and the PRM with the monitor at its
//! defaults, in one process: basic sampling, `knn:10`, a checkpoint every 50 nodes,
//! 2,000 nodes, 100 uniform witnesses, the same seed. The two roadmaps are asserted
//! equal. A third variant hands the same calls to the background monitor
//! (`Monitor::spawn`): after each step of the planner, its new nodes and edges as
//! `Prm::add_nodes` gives them, then `request_checkpoint`.
//!
//! The machine's speed drifts, within a run too, so the variants grow their roadmaps in
//! turns of one step (50 nodes), the order rotating from step to step, and each variant's
//! time is the sum of its own steps (and its construction). After its step the threaded
//! variant waits, untimed, until its worker has caught up, so that the worker never runs
//! beside another variant's timed step (it runs beside its own planner's steps, as it
//! would in a real run). Each repeat is one such run; the medians over repeats are
//! reported with every repeat in the `_runs` arrays.
//!
//! `overhead` is the inline variant's wall time over the planner alone;
//! `overhead_threaded` the planner thread's wall time with the background monitor over
//! the planner alone; `threaded_total_s` adds the waits for the worker; `threaded_equal`
//! says whether every report equalled the inline monitor's. For context,
//! `overhead_cpu` is the inline ratio in CPU seconds (the whole process's, so the inline
//! monitor's second core counts) and `overhead_threaded_cpu` the planner thread's CPU
//! seconds over the planner alone. `load_average` is the machine's (1-minute figure, from
//! `/proc/loadavg`) before and after: the machine may be shared.
//!
//! `cargo bench --bench overhead -- --json` prints one JSON object; `--quick` runs 500
//! nodes once (for CI); `--scenes a,b` picks scenes; `--repeats n` sets the repeats (3
//! by default, 1 with `--quick`); `--with-full-checks` adds a fourth
//! variant, taking its turns with the others, in which every question of the monitor
//! takes the full swept check (`visible`, no shortcut: the monitor as it was before the
//! shortcut), reported as `monitored_full_s` and `overhead_full`. `cargo bench` passes
//! `--bench`, which is ignored.

use roadmap_monitor::catalogue::{LoadedScene, load_scene};
use roadmap_monitor::sampling::{Connect, Method, Prm, SamplerSettings, sample_nodes};
use roadmap_monitor::space::StateSpace;
use roadmap_monitor::{BackgroundMonitor, CheckpointReport, Monitor, MonitorConfig, Visibility};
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

/// CPU time of this process (every thread) or of the calling thread, in seconds.
fn cpu_seconds(clock: libc::clockid_t) -> f64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `t` is a valid timespec to write to; both clocks exist on Linux.
    let status = unsafe { libc::clock_gettime(clock, &mut t) };
    assert_eq!(status, 0, "clock_gettime");
    t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
}

fn process_cpu() -> f64 {
    cpu_seconds(libc::CLOCK_PROCESS_CPUTIME_ID)
}

fn thread_cpu() -> f64 {
    cpu_seconds(libc::CLOCK_THREAD_CPUTIME_ID)
}

/// What one run left behind.
struct Run {
    seconds: f64,
    /// CPU seconds: the whole process's for the runs on one thread (alone, and inline,
    /// whose checkpoints may use a second core), the planner thread's for the threaded run.
    cpu_seconds: f64,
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

type Space = dyn StateSpace + Send + Sync;

/// One way of growing the roadmap, advanced a step at a time so that the variants can take
/// turns (the machine's speed drifts within a run too).
#[allow(clippy::large_enum_variant)] // a few values a run, never moved: a box buys nothing
enum Grower<'a> {
    /// The PRM alone, no monitor at all.
    Alone(Prm<'a, Space>),
    /// The PRM with the monitor inline, every checkpoint taken (a stop is not obeyed).
    Inline {
        prm: Prm<'a, Space>,
        monitor: Monitor<&'a Timed<&'a Space>>,
        timed: &'a Timed<&'a Space>,
        reports: Vec<Value>,
        last: Option<Value>,
        oracle_calls: u64,
    },
    /// The PRM handing each step's nodes and edges to the background monitor, in the order
    /// `Prm::add_nodes` gives them (each node, then its edges), then `request_checkpoint`.
    Threaded {
        prm: Prm<'a, Space>,
        monitor: BackgroundMonitor<Arc<Space>>,
        handed: usize,
        neighbours: Vec<u64>,
        reports: Vec<CheckpointReport>,
        /// Wall seconds spent waiting for the worker after the timed steps.
        waited: f64,
    },
}

fn config(space: &Space, witnesses: &[Vec<f64>]) -> MonitorConfig {
    MonitorConfig::builder(space.state_dimension())
        .witnesses(witnesses.to_vec())
        .build()
        .expect("the default config with sampled witnesses is valid")
}

impl<'a> Grower<'a> {
    fn alone(scene: &'a LoadedScene) -> Self {
        Grower::Alone(prm(scene))
    }

    fn inline(scene: &'a LoadedScene, witnesses: &[Vec<f64>], timed: &'a Timed<&'a Space>) -> Self {
        let monitor = Monitor::new(config(&*scene.space, witnesses), timed)
            .expect("the witnesses lie in the scene");
        Grower::Inline {
            prm: prm(scene),
            monitor,
            timed,
            reports: Vec::new(),
            last: None,
            oracle_calls: 0,
        }
    }

    fn threaded(scene: &'a LoadedScene, witnesses: &[Vec<f64>]) -> Self {
        let space: Arc<Space> = Arc::clone(&scene.space);
        let monitor = Monitor::new(config(&*scene.space, witnesses), space)
            .expect("the witnesses lie in the scene")
            .spawn()
            .expect("a thread for the monitor");
        Grower::Threaded {
            prm: prm(scene),
            monitor,
            handed: 0,
            neighbours: Vec::new(),
            reports: Vec::new(),
            waited: 0.0,
        }
    }

    fn prm(&self) -> &Prm<'a, Space> {
        match self {
            Grower::Alone(prm) | Grower::Inline { prm, .. } | Grower::Threaded { prm, .. } => prm,
        }
    }

    /// Grows `count` nodes: the part of a run that is timed.
    fn step(&mut self, count: u64) {
        match self {
            Grower::Alone(prm) => {
                prm.add_nodes_unwatched(count)
                    .expect("the sampler finds free configurations");
            }
            Grower::Inline {
                prm,
                monitor,
                reports,
                last,
                oracle_calls,
                ..
            } => {
                let record = prm
                    .step(count, monitor)
                    .expect("the sampler finds free configurations");
                reports.push(record.report.to_json());
                *oracle_calls = record.report.oracle_calls;
                *last = Some(record.report.to_json());
            }
            Grower::Threaded {
                prm,
                monitor,
                handed,
                neighbours,
                ..
            } => {
                let first = prm.nodes();
                prm.add_nodes_unwatched(count)
                    .expect("the sampler finds free configurations");
                let edges = &prm.edges()[*handed..];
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
                        .add_edges(id, neighbours)
                        .expect("the monitor takes the edges");
                }
                *handed = prm.edges().len();
                monitor.request_checkpoint().expect("the worker is alive");
            }
        }
    }

    /// Untimed, after a step: the background monitor's worker catches up, so that it never
    /// runs beside another variant's timed step.
    fn settle(&mut self) {
        if let Grower::Threaded {
            monitor,
            reports,
            waited,
            ..
        } = self
        {
            let started = Instant::now();
            reports.extend(monitor.wait_reports().expect("every report"));
            *waited += started.elapsed().as_secs_f64();
        }
    }

    fn finish(self, seconds: f64, cpu_seconds: f64) -> Run {
        let prm = self.prm();
        let (local_planner_calls, roadmap) = (prm.local_planner_calls(), prm.roadmap_json());
        let mut run = Run {
            seconds,
            cpu_seconds,
            local_planner_calls,
            roadmap,
            queries: 0,
            query_seconds: 0.0,
            oracle_calls: 0,
            last: None,
            reports: Vec::new(),
            total_seconds: seconds,
        };
        match self {
            Grower::Alone(_) => {}
            Grower::Inline {
                timed,
                reports,
                last,
                oracle_calls,
                ..
            } => {
                run.queries = timed.calls.load(Ordering::Relaxed);
                run.query_seconds = timed.nanos.load(Ordering::Relaxed) as f64 * 1e-9;
                run.oracle_calls = oracle_calls;
                run.last = last;
                run.reports = reports;
            }
            Grower::Threaded {
                reports, waited, ..
            } => {
                let last = reports.last().expect("at least one step");
                run.oracle_calls = last.oracle_calls;
                run.last = Some(last.to_json());
                run.reports = reports.iter().map(|r| r.to_json()).collect();
                run.total_seconds = seconds + waited;
            }
        }
        run
    }
}

/// Grows the variants in turns of one step each, the order rotating from step to step,
/// timing each variant's construction and steps (wall and CPU) apart: alone, inline,
/// threaded and, with `full`, inline with full checks. Returns their runs in that order.
fn lockstep(
    scene: &LoadedScene,
    witnesses: &[Vec<f64>],
    nodes: u64,
    full: bool,
    turn: usize,
) -> Vec<Run> {
    let space: &Space = &*scene.space;
    let (timed, timed_full) = (Timed::new(space, false), Timed::new(space, true));
    let variants = if full { 4 } else { 3 };
    let mut growers: Vec<Option<Grower<'_>>> = (0..variants).map(|_| None).collect();
    let mut seconds = vec![0.0f64; variants];
    let mut cpu = vec![0.0f64; variants];
    let mut step = 0usize;
    loop {
        let mut grew = false;
        for k in 0..variants {
            let v = (turn + step + k) % variants;
            // CPU time: the process's for the runs on the planner's thread (the inline
            // monitor's checkpoints may use a second core), the planner thread's own
            // with the background monitor.
            let clock: fn() -> f64 = if v == 2 { thread_cpu } else { process_cpu };
            let (started, cpu_before) = (Instant::now(), clock());
            let grower = growers[v].get_or_insert_with(|| match v {
                0 => Grower::alone(scene),
                1 => Grower::inline(scene, witnesses, &timed),
                2 => Grower::threaded(scene, witnesses),
                _ => Grower::inline(scene, witnesses, &timed_full),
            });
            let left = nodes - grower.prm().nodes();
            if left > 0 {
                grower.step(STEP.min(left));
                grew = true;
            }
            cpu[v] += clock() - cpu_before;
            seconds[v] += started.elapsed().as_secs_f64();
            grower.settle();
        }
        step += 1;
        if !grew {
            break;
        }
    }
    growers
        .into_iter()
        .enumerate()
        .map(|(v, g)| g.expect("every variant ran").finish(seconds[v], cpu[v]))
        .collect()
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
    let (mut overhead_cpu, mut overhead_threaded_cpu) = (Vec::new(), Vec::new());
    let mut threaded_equal = true;
    let mut reference: Option<(Run, Run)> = None;
    for repeat in 0..repeats {
        let mut runs = lockstep(&scene, &witnesses, nodes, with_full, repeat).into_iter();
        let (a, m, t, full) = (runs.next(), runs.next(), runs.next(), runs.next());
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
        overhead_threaded_cpu.push(t.cpu_seconds / a.cpu_seconds);
        overhead_cpu.push(m.cpu_seconds / a.cpu_seconds);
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
        "overhead_cpu": round(median(&overhead_cpu), 3),
        "overhead_cpu_runs": overhead_cpu.iter().map(|&x| round(x, 3)).collect::<Vec<_>>(),
        "overhead_threaded_cpu": round(median(&overhead_threaded_cpu), 3),
        "overhead_threaded_cpu_runs": overhead_threaded_cpu.iter().map(|&x| round(x, 3)).collect::<Vec<_>>(),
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
    let (mut overhead_cpu_max, mut overhead_threaded_cpu_max) = (0.0f64, 0.0f64);
    let mut threaded_equal = true;
    let load_before = load_average();
    for name in &scenes {
        let figures = scene_figures(name, nodes, repeats, with_full);
        overhead_max = overhead_max.max(figures["overhead"].as_f64().unwrap_or(0.0));
        overhead_threaded_max =
            overhead_threaded_max.max(figures["overhead_threaded"].as_f64().unwrap_or(0.0));
        overhead_cpu_max = overhead_cpu_max.max(figures["overhead_cpu"].as_f64().unwrap_or(0.0));
        overhead_threaded_cpu_max =
            overhead_threaded_cpu_max.max(figures["overhead_threaded_cpu"].as_f64().unwrap_or(0.0));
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
        "overhead_cpu_max": round(overhead_cpu_max, 3),
        "overhead_threaded_cpu_max": round(overhead_threaded_cpu_max, 3),
        "load_average": [load_before, load_average()],
        "cores": std::thread::available_parallelism().map_or(0, |n| n.get()),
    });
    println!("{out}");
}
