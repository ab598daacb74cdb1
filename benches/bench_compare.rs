//! `compare` on roadmaps of many small components (issue 27, item 4): two identical
//! roadmaps of `n` isolated nodes in `boxes-2d`, for doubling `n`. Every pair of distinct
//! nodes is a question (n (n - 1) of them over both directions, each asked once); the
//! figure of merit is the time per question, against `eval`'s (the monitor's checkpoint
//! over one of those roadmaps, with 100 witnesses, time over its questions).
//!
//! `cargo bench --bench bench_compare -- --json` prints one JSON object: per `n`,
//! `compare_s`, `compare_questions`, `compare_ns_per_question`, `eval_s`,
//! `eval_questions`, `eval_ns_per_question` and `compare_over_eval` (per question);
//! `growth` is the time ratio of each doubling (4 for n^2). `--quick` stops at 1,000
//! nodes; `--nodes a,b,c` picks the sizes.

mod common;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use roadmap_monitor::catalogue::load_scene;
use roadmap_monitor::compare::compare;
use roadmap_monitor::space::BoxesSpace;
use roadmap_monitor::{Monitor, MonitorConfig, Roadmap, RoadmapNode, UsableBasis};
use std::time::Instant;

fn isolated(space: &BoxesSpace, n: usize, seed: u64) -> Roadmap {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let d = space.dimension();
    let mut nodes = Vec::with_capacity(n);
    while nodes.len() < n {
        let q: Vec<f64> = (0..d).map(|_| rng.random_range(0.0..1.0)).collect();
        if space.is_free(&q) {
            nodes.push(RoadmapNode {
                id: nodes.len() as u64,
                q,
            });
        }
    }
    Roadmap {
        nodes,
        edges: Vec::new(),
    }
}

fn main() {
    let args = common::Args::from_env("bench_compare", &[], &["--nodes"]);
    let sizes: Vec<usize> = match args.text("--nodes") {
        Some(list) => list
            .split(',')
            .map(|s| s.parse().expect("--nodes takes sizes such as 500,1000"))
            .collect(),
        None => args.size(vec![500, 1000, 2000, 4000], vec![250, 500, 1000]),
    };
    let scene = load_scene("boxes-2d").expect("built-in scene");
    let space: &BoxesSpace = scene.as_boxes().expect("a boxes scene");
    let witnesses: Vec<Vec<f64>> = isolated(space, 100, 99)
        .nodes
        .into_iter()
        .map(|n| n.q)
        .collect();
    let mut rows = Vec::new();
    let mut previous: Option<f64> = None;
    let mut growth = Vec::new();
    for &n in &sizes {
        let map = isolated(space, n, 7);
        let started = Instant::now();
        let c = compare(space, &map, &map, &[], 0.01, UsableBasis::Largest)
            .expect("two valid roadmaps");
        let compare_s = started.elapsed().as_secs_f64();
        assert_eq!(c.a_to_b.node_similarity, 1.0, "each node sees its twin");
        let started = Instant::now();
        let config = MonitorConfig::builder(2)
            .witnesses(witnesses.clone())
            .usable_fraction(0.01)
            .build()
            .expect("a valid config");
        let mut monitor = Monitor::new(config, space).expect("the witnesses lie in the scene");
        for node in &map.nodes {
            monitor.add_node(node.id, &node.q).expect("a valid node");
        }
        let report = monitor.checkpoint();
        let eval_s = started.elapsed().as_secs_f64();
        let (cq, eq) = (c.oracle_calls.max(1), report.oracle_calls.max(1));
        if let Some(p) = previous {
            growth.push(compare_s / p);
        }
        previous = Some(compare_s);
        rows.push(serde_json::json!({
            "nodes": n,
            "compare_s": compare_s,
            "compare_questions": c.oracle_calls,
            "compare_ns_per_question": compare_s * 1e9 / cq as f64,
            "eval_s": eval_s,
            "eval_questions": report.oracle_calls,
            "eval_ns_per_question": eval_s * 1e9 / eq as f64,
            "compare_over_eval": (compare_s / cq as f64) / (eval_s / eq as f64),
        }));
    }
    let out = serde_json::json!({
        "bench": "bench_compare",
        "scene": "boxes-2d",
        "roadmaps": "two identical roadmaps of isolated nodes",
        "sizes": rows,
        "growth": growth,
    });
    args.print(&out);
}
