//! The monitor's benchmark: incremental against recomputation, and raw event throughput.
//!
//! `cargo bench --bench bench_monitor -- --json` prints one JSON object, every
//! figure measured in this one run:
//!
//! - `events_per_s`, `bytes_per_node`: node and edge insertions alone (no witnesses, no
//!   checkpoint) on 1,000,000 7-D nodes with random u64 ids, each followed by its 10 edges
//!   to earlier nodes drawn uniformly at random, the stream generated on the fly;
//! - `incremental_s`, `incremental_oracle_calls`, `recompute_s`, `recompute_oracle_calls`,
//!   `speedup`, `oracle_call_ratio`, `agree`: the `boxes-4d` scene (30 obstacles), 20,000
//!   nodes each connected to its 10 nearest visible earlier nodes, 500 witnesses, a
//!   checkpoint every 400 nodes. The recomputation is the paper's way done as smartly as
//!   the monitor except that it forgets: all figures from scratch at every checkpoint with
//!   the same oracle, the same candidate order (index order) and the same early exits,
//!   using edges and self-visibility, and asking only what the figure needs (witnesses
//!   against usable components only).
//!
//! - `floor_events_per_s`, `events_per_s_over_floor`: the same stream through only what
//!   any component tracker must do (a hash map from ids to dense indices, `rustc-hash`'s
//!   `FxHashMap`, and `petgraph`'s `UnionFind`, both sized up front as the monitor is),
//!   measured against the monitor on it three times each, alternating, medians;
//!   `events_per_s_side_by_side` is the monitor's median of those runs.
//! - `record_overhead`: that bookkeeping run with a binary event log synced at every
//!   checkpoint (one every 100,000 nodes) over the run without (`benches/bench_record.rs`,
//!   fastest of three each).
//!
//! Options: `--json`, `--nodes N` (default 20000), `--events-nodes N` (default 1000000),
//! `--quick` (4000 nodes, 100000 events nodes, recording once), `--verbose` (each
//! checkpoint's report on standard error).

mod common;

use common::{Compared, node_id};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use roadmap_monitor::catalogue::load_scene;
use roadmap_monitor::space::BoxesSpace;
use roadmap_monitor::{Monitor, MonitorConfig, UsableBasis, Visibility};
use std::collections::HashMap;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// Counts every question, for the recomputation (the monitor counts its own).
struct Counting<'a> {
    space: &'a BoxesSpace,
    calls: AtomicU64,
}

impl Visibility for Counting<'_> {
    fn visible(&self, p: &[f64], q: &[f64]) -> bool {
        self.calls.fetch_add(1, Ordering::Relaxed);
        self.space.visible(p, q)
    }
    fn visible_inside(&self, p: &[f64], q: &[f64]) -> bool {
        self.calls.fetch_add(1, Ordering::Relaxed);
        self.space.visible_inside(p, q)
    }
    fn contains(&self, q: &[f64]) -> bool {
        self.space.contains(q)
    }
}

fn resident_kib(field: &str) -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with(field))
                .and_then(|l| l.split_whitespace().nth(1).and_then(|v| v.parse().ok()))
        })
        .unwrap_or(0)
}

/// The insert stream of [`events_throughput`], node by node: node `i` (random id, random
/// 7-D configuration) with its 10 edges to earlier nodes drawn uniformly (none for the
/// first).
fn for_each_node(nodes: u64, mut node: impl FnMut(u64, &[f64], &[u64])) {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut q = [0.0f64; 7];
    let mut others = [0u64; 10];
    for i in 0..nodes {
        for x in q.iter_mut() {
            *x = rng.random_range(0.0..1.0);
        }
        for o in others.iter_mut().filter(|_| i > 0) {
            *o = node_id(rng.random_range(0..i));
        }
        node(node_id(i), &q, if i > 0 { &others } else { &[] });
    }
}

/// Node and edge insertions in the stream.
fn stream_events(nodes: u64) -> u64 {
    nodes + nodes.saturating_sub(1) * 10
}

/// Events per second of the monitor on the stream, and its component count.
fn monitor_events(nodes: u64) -> (f64, u64) {
    let space = BoxesSpace::unit(7);
    let start = Instant::now();
    let mut monitor = Monitor::new(MonitorConfig::builder(7).build().unwrap(), &space).unwrap();
    monitor.reserve(nodes as usize, 10 * nodes as usize);
    for_each_node(nodes, |id, q, others| {
        monitor.add_node(id, q).unwrap();
        if !others.is_empty() {
            monitor.add_edges(id, others).unwrap();
        }
    });
    let seconds = start.elapsed().as_secs_f64();
    (stream_events(nodes) as f64 / seconds, monitor.components())
}

/// Events per second of the floor on the stream, and its component count: an id map and
/// a union-find, nothing else.
fn floor_events(nodes: u64) -> (f64, u64) {
    let start = Instant::now();
    let mut ids: rustc_hash::FxHashMap<u64, u32> = rustc_hash::FxHashMap::default();
    ids.reserve(nodes as usize);
    let mut sets = petgraph::unionfind::UnionFind::<u32>::new(nodes as usize);
    let mut components = 0u64;
    for_each_node(nodes, |id, _, others| {
        let a = ids.len() as u32;
        assert!(ids.insert(id, a).is_none(), "ids are distinct");
        components += 1;
        for b in others {
            if sets.union(a, ids[b]) {
                components -= 1;
            }
        }
    });
    let seconds = start.elapsed().as_secs_f64();
    (stream_events(nodes) as f64 / seconds, components)
}

fn events_throughput(nodes: u64) -> (f64, f64) {
    let space = BoxesSpace::unit(7);
    let before = resident_kib("VmRSS:");
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let start = Instant::now();
    let mut monitor = Monitor::new(MonitorConfig::builder(7).build().unwrap(), &space).unwrap();
    monitor.reserve(nodes as usize, 10 * nodes as usize);
    let mut q = [0.0f64; 7];
    let mut others = [0u64; 10];
    let mut events = 0u64;
    for i in 0..nodes {
        for x in q.iter_mut() {
            *x = rng.random_range(0.0..1.0);
        }
        let id = node_id(i);
        monitor.add_node(id, &q).unwrap();
        events += 1;
        if i > 0 {
            for o in others.iter_mut() {
                *o = node_id(rng.random_range(0..i));
            }
            monitor.add_edges(id, &others).unwrap();
            events += 10;
        }
    }
    let seconds = start.elapsed().as_secs_f64();
    let peak = resident_kib("VmHWM:");
    if std::env::var_os("BENCH_VERBOSE").is_some() {
        let smaps = std::fs::read_to_string("/proc/self/smaps_rollup").unwrap_or_default();
        eprintln!(
            "{}",
            smaps
                .lines()
                .filter(|l| l.contains("AnonHuge") || l.starts_with("Rss"))
                .collect::<Vec<_>>()
                .join("; ")
        );
        eprintln!("events part: {seconds:.3} s");
    }
    std::hint::black_box(monitor.components());
    let bytes_per_node = (peak.saturating_sub(before) * 1024) as f64 / nodes as f64;
    (events as f64 / seconds, bytes_per_node)
}

enum Step {
    Node(u64, Vec<f64>),
    Edge(u64, u64),
    Checkpoint,
}

/// Uniform valid samples, each connected to its 10 nearest visible earlier nodes (among
/// its 60 nearest), a checkpoint every 400 nodes.
fn workload(space: &BoxesSpace, nodes: usize, seed: u64) -> Vec<Step> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let d = space.dimension();
    let mut points: Vec<Vec<f64>> = Vec::with_capacity(nodes);
    let mut steps = Vec::new();
    let mut order: Vec<(f64, usize)> = Vec::new();
    while points.len() < nodes {
        let q: Vec<f64> = (0..d).map(|_| rng.random_range(0.0..1.0)).collect();
        if !space.is_free(&q) {
            continue;
        }
        let i = points.len();
        steps.push(Step::Node(i as u64, q.clone()));
        order.clear();
        order.extend(points.iter().enumerate().map(|(j, p)| {
            (
                p.iter()
                    .zip(&q)
                    .map(|(a, b)| (a - b) * (a - b))
                    .sum::<f64>(),
                j,
            )
        }));
        let take = order.len().min(60);
        if take > 0 {
            order.select_nth_unstable_by(take - 1, |a, b| a.0.total_cmp(&b.0));
            order[..take].sort_by(|a, b| a.0.total_cmp(&b.0));
        }
        let mut connected = 0;
        for &(_, j) in &order[..take] {
            if connected == 10 {
                break;
            }
            if space.visible(&q, &points[j]) {
                steps.push(Step::Edge(i as u64, j as u64));
                connected += 1;
            }
        }
        points.push(q);
        if points.len().is_multiple_of(400) {
            steps.push(Step::Checkpoint);
        }
    }
    steps
}

/// Everything from scratch at one checkpoint.
struct Recompute<'a> {
    oracle: &'a Counting<'a>,
    witnesses: &'a [Vec<f64>],
    x: f64,
    points: Vec<Vec<f64>>,
    edges: Vec<(usize, usize)>,
    /// Usable-at-previous-checkpoint per node, and the node count then.
    previous_usable: Vec<bool>,
}

fn find(parent: &mut [usize], mut x: usize) -> usize {
    while parent[x] != x {
        parent[x] = parent[parent[x]];
        x = parent[x];
    }
    x
}

impl Recompute<'_> {
    fn checkpoint(&mut self) -> Compared {
        let n = self.points.len();
        let mut parent: Vec<usize> = (0..n).collect();
        let mut size = vec![1usize; n];
        let mut adjacency = vec![Vec::new(); n];
        for &(a, b) in &self.edges {
            adjacency[a].push(b);
            adjacency[b].push(a);
            let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
            if ra != rb {
                let (big, small) = if size[ra] >= size[rb] {
                    (ra, rb)
                } else {
                    (rb, ra)
                };
                parent[small] = big;
                size[big] += size[small];
            }
        }
        let root: Vec<usize> = (0..n).map(|i| find(&mut parent, i)).collect();
        let largest = root.iter().map(|&r| size[r]).max().unwrap_or(0);
        let threshold = self.x * largest as f64;
        let usable: Vec<bool> = root.iter().map(|&r| size[r] as f64 >= threshold).collect();
        let mut members: HashMap<usize, Vec<usize>> = HashMap::new();
        for i in 0..n {
            if usable[i] {
                members.entry(root[i]).or_default().push(i);
            }
        }
        let mut usable_roots: Vec<usize> = members.keys().copied().collect();
        usable_roots.sort_unstable();
        // Witnesses against usable components, nodes in index order, first visible wins.
        let w = self.witnesses.len();
        let mut sees: Vec<Vec<usize>> = vec![Vec::new(); w];
        for (wi, witness) in self.witnesses.iter().enumerate() {
            for (ci, r) in usable_roots.iter().enumerate() {
                if members[r]
                    .iter()
                    .any(|&m| self.oracle.visible_inside(witness, &self.points[m]))
                {
                    sees[wi].push(ci);
                }
            }
        }
        let connectable = sees.iter().filter(|s| !s.is_empty()).count() as u64;
        let mut queries = 0u64;
        for i in 0..w {
            for j in i + 1..w {
                if sees[i].iter().any(|c| sees[j].binary_search(c).is_ok()) {
                    queries += 1;
                }
            }
        }
        let nb = self.previous_usable.len();
        let previous = &self.previous_usable;
        let in_b = |m: usize| m < nb && previous[m];
        let sees_target = |i: usize, target: &dyn Fn(usize) -> bool, end: usize| {
            adjacency[i].iter().any(|&m| target(m))
                || (0..end).any(|m| {
                    m != i
                        && target(m)
                        && !adjacency[i].contains(&m)
                        && self.oracle.visible_inside(&self.points[i], &self.points[m])
                })
        };
        let (mut revealing, mut trapped) = (0u64, 0u64);
        for i in 0..n {
            if usable[i] && !in_b(i) {
                if !sees_target(i, &in_b, nb) {
                    revealing += 1;
                }
            } else if !usable[i] && !in_b(i) && !sees_target(i, &|m| usable[m] || in_b(m), n) {
                trapped += 1;
            }
        }
        self.previous_usable = usable.clone();
        Compared {
            nodes: n as u64,
            edges: self.edges.len() as u64,
            components: root.iter().enumerate().filter(|(i, r)| *i == **r).count() as u64,
            usable_components: usable_roots.len() as u64,
            largest_component: largest as u64,
            witness_connectable: connectable,
            witness_queries: queries,
            revealing,
            trapped,
        }
    }
}

fn main() {
    let args = common::Args::from_env(
        "bench_monitor",
        &["--verbose"],
        &["--nodes", "--events-nodes"],
    );
    let verbose = args.has("--verbose");
    let nodes: usize = args.value("--nodes", args.size(20_000, 4_000));
    let event_nodes: u64 = args.value("--events-nodes", args.size(1_000_000, 100_000));

    // First, while the process is small, so that the peak is the monitor's own.
    let (events_per_s, bytes_per_node) = events_throughput(event_nodes);
    // The floor, side by side with the monitor: alternating, three runs each.
    let (mut floor_runs, mut monitor_runs) = (Vec::new(), Vec::new());
    for repeat in 0..3 {
        for k in 0..2 {
            if (repeat + k) % 2 == 0 {
                let (rate, components) = floor_events(event_nodes);
                floor_runs.push((rate, components));
            } else {
                monitor_runs.push(monitor_events(event_nodes));
            }
        }
    }
    assert!(
        floor_runs
            .iter()
            .chain(&monitor_runs)
            .all(|r| r.1 == floor_runs[0].1),
        "the floor and the monitor count the same components"
    );
    let median = |runs: &[(f64, u64)]| {
        let mut rates: Vec<f64> = runs.iter().map(|r| r.0).collect();
        rates.sort_by(f64::total_cmp);
        rates[rates.len() / 2]
    };
    let (floor_rate, monitor_rate) = (median(&floor_runs), median(&monitor_runs));
    // Recording's cost on the same kind of stream (benches/bench_record.rs).
    let record = common::record::measure(event_nodes, args.size(3, 1));

    let scene = load_scene("boxes-4d").expect("built-in scene");
    let space: &BoxesSpace = scene.as_boxes().expect("a boxes scene");
    let steps = workload(space, nodes, 11);
    let config = MonitorConfig::builder(4)
        .sample_witnesses(space, 500, 5)
        .usable_basis(UsableBasis::Largest)
        .build()
        .unwrap();
    let witnesses: Vec<Vec<f64>> = config.witnesses().map(|w| w.to_vec()).collect();

    let start = Instant::now();
    let mut monitor = Monitor::new(config.clone(), space).unwrap();
    let mut incremental = Vec::new();
    for step in &steps {
        match step {
            Step::Node(id, q) => monitor.add_node(*id, q).unwrap(),
            Step::Edge(a, b) => {
                monitor.add_edge(*a, *b).unwrap();
            }
            Step::Checkpoint => {
                let report = monitor.checkpoint();
                if verbose {
                    eprintln!("{}", report.to_json());
                }
                incremental.push(Compared::of(&report));
            }
        }
    }
    let incremental_s = start.elapsed().as_secs_f64();
    let incremental_calls = monitor.oracle_calls();

    let oracle = Counting {
        space,
        calls: AtomicU64::new(0),
    };
    let start = Instant::now();
    let mut recompute = Recompute {
        oracle: &oracle,
        witnesses: &witnesses,
        x: config.usable_fraction(),
        points: Vec::new(),
        edges: Vec::new(),
        previous_usable: Vec::new(),
    };
    let mut recomputed = Vec::new();
    for step in &steps {
        match step {
            Step::Node(_, q) => recompute.points.push(q.clone()),
            Step::Edge(a, b) => recompute.edges.push((*a as usize, *b as usize)),
            Step::Checkpoint => recomputed.push(recompute.checkpoint()),
        }
    }
    let recompute_s = start.elapsed().as_secs_f64();
    let recompute_calls = oracle.calls.load(Ordering::Relaxed);

    let out = serde_json::json!({
        "workload": {
            "scene": "boxes-4d", "nodes": nodes, "witnesses": 500, "checkpoint_every": 400,
            "checkpoints": incremental.len(), "edges": monitor.edges(),
        },
        "incremental_s": incremental_s,
        "incremental_oracle_calls": incremental_calls,
        "recompute_s": recompute_s,
        "recompute_oracle_calls": recompute_calls,
        "speedup": recompute_s / incremental_s,
        "oracle_call_ratio": recompute_calls as f64 / incremental_calls.max(1) as f64,
        "agree": incremental == recomputed,
        "events_nodes": event_nodes,
        "events_per_s": events_per_s,
        "events_per_s_side_by_side": monitor_rate,
        "floor_events_per_s": floor_rate,
        "events_per_s_over_floor": monitor_rate / floor_rate,
        "floor_runs_events_per_s": floor_runs.iter().map(|r| r.0).collect::<Vec<_>>(),
        "monitor_runs_events_per_s": monitor_runs.iter().map(|r| r.0).collect::<Vec<_>>(),
        "bytes_per_node": bytes_per_node,
        "record_overhead": record["record_overhead"],
        "record": record,
    });
    args.print(&out);
}
