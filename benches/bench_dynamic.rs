//! Removal's benchmark: the monitor's split search against recomputation and against the
//! anchors' one-sided search, on one stream.
//!
//! `cargo bench --bench bench_dynamic -- --json` prints one JSON object, every
//! figure measured in this one run:
//!
//! - the stream: 200,000 nodes in the `boxes-4d` scene, each connected to its 10 nearest
//!   visible earlier nodes (about 2,000,000 edges), a checkpoint every 4,000 nodes, 200
//!   witnesses, and about 20,000 edge removals in batches of 100, interleaved with the
//!   insertions: every 2,000 nodes a batch of random present edges (with all the edges of
//!   one random node among them, which splits that node off), and every 20,000 nodes a
//!   "new obstacle": every edge that leaves a ball around a random node (its 150 nearest
//!   nodes) goes, which splits the ball off unless it hangs on by other paths, several
//!   batches in a row;
//! - `dynamic_s`: the monitor with [`SplitSearch::Lockstep`] (the default);
//! - `bfs_s`: the same with [`SplitSearch::OneSided`], the anchors' way (OMPL's LazyPRM,
//!   PMPL): a search from one end of the removed edge until the other end, or the whole of
//!   that side, is found;
//! - `rebuild_s`: the same with [`SplitSearch::Rebuild`]: all components recomputed from
//!   scratch once per removal batch of 100;
//! - `dynamic_removal_s`, `bfs_removal_s`, `rebuild_removal_s`: the part of each run
//!   spent inside `remove_edges` (the split searches, moving parts, recomputing the parts'
//!   witness sets and asking the witnesses that lost their backing nodes). The witness
//!   questions about nodes added since the last read, which every strategy asks anyway,
//!   are asked just before each removal batch in all three runs, so that they are not
//!   charged to the removal;
//! - `agree`: the three gave identical figures at every checkpoint; `splits` (components
//!   gained by removal batches), `largest_split_off` (per batch, the nodes of all the
//!   parts that split off but the largest part; the maximum over batches, measured outside
//!   the timing), `removals`, `edges`, and each run's oracle calls.
//!
//! Each of the three runs `--repeats R` (3) times in rotating order; the `_s` figures are
//! the medians (the machine's speed drifts, and the work all three share is most of each
//! run), the `_s_runs` arrays every run; `agree` covers every run.
//!
//! The stream is generated before any timing. Options: `--json`, `--nodes N` (default
//! 200000), `--repeats R` (default 3), `--quick` (40000 nodes, 1 repeat), and
//! `--profile dynamic|bfs|rebuild` (one run alone, for a profiler). With fewer than
//! 20,000 nodes no "new obstacle" comes.

use kiddo::SquaredEuclidean;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
mod common;

use common::Compared;
use roadmap_monitor::catalogue::load_scene;
use roadmap_monitor::space::BoxesSpace;
use roadmap_monitor::{Monitor, MonitorConfig, SplitSearch, Visibility};
use std::collections::HashMap;
use std::time::Instant;

enum Step {
    Node(u64, [f64; 4]),
    Edges(u64, Vec<u64>),
    Remove(Vec<(u64, u64)>),
    Checkpoint,
}

/// The present edges, with O(1) removal of any of them.
#[derive(Default)]
struct EdgeSet {
    list: Vec<(u64, u64)>,
    at: HashMap<(u64, u64), usize>,
    by_node: HashMap<u64, Vec<u64>>,
}

impl EdgeSet {
    fn insert(&mut self, a: u64, b: u64) {
        let key = (a.min(b), a.max(b));
        if self.at.contains_key(&key) {
            return;
        }
        self.at.insert(key, self.list.len());
        self.list.push(key);
        self.by_node.entry(a).or_default().push(b);
        self.by_node.entry(b).or_default().push(a);
    }

    fn remove(&mut self, a: u64, b: u64) -> bool {
        let key = (a.min(b), a.max(b));
        let Some(i) = self.at.remove(&key) else {
            return false;
        };
        self.list.swap_remove(i);
        if i < self.list.len() {
            self.at.insert(self.list[i], i);
        }
        for (x, y) in [(a, b), (b, a)] {
            let list = self.by_node.get_mut(&x).expect("an endpoint");
            let k = list.iter().position(|&z| z == y).expect("a listed edge");
            list.swap_remove(k);
        }
        true
    }
}

struct Stream {
    steps: Vec<Step>,
    edges: u64,
    removals: u64,
}

fn stream(space: &BoxesSpace, nodes: usize, seed: u64) -> Stream {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut tree: kiddo::KdTree<f64, 4> = kiddo::KdTree::new();
    let mut points: Vec<[f64; 4]> = Vec::with_capacity(nodes);
    let mut present = EdgeSet::default();
    let mut steps = Vec::new();
    let (mut edges, mut removals) = (0u64, 0u64);
    let push_removals = |steps: &mut Vec<Step>, pairs: Vec<(u64, u64)>, count: &mut u64| {
        for batch in pairs.chunks(100) {
            *count += batch.len() as u64;
            steps.push(Step::Remove(batch.to_vec()));
        }
    };
    while points.len() < nodes {
        let q: [f64; 4] = std::array::from_fn(|_| rng.random_range(0.0..1.0));
        if !space.is_free(&q) {
            continue;
        }
        let i = points.len() as u64;
        steps.push(Step::Node(i, q));
        let mut linked = Vec::new();
        if i > 0 {
            for near in tree.nearest_n::<SquaredEuclidean>(&q, 30) {
                if linked.len() == 10 {
                    break;
                }
                if space.visible(&q, &points[near.item as usize]) {
                    linked.push(near.item);
                }
            }
        }
        for &j in &linked {
            present.insert(i, j);
        }
        edges += linked.len() as u64;
        steps.push(Step::Edges(i, linked));
        tree.add(&q, i);
        points.push(q);
        let n = points.len();
        if n.is_multiple_of(2_000) {
            // Random present edges, and all the edges of one node.
            let victim = rng.random_range(0..n as u64);
            let mut batch: Vec<(u64, u64)> = present
                .by_node
                .get(&victim)
                .map(|l| l.iter().map(|&m| (victim, m)).collect())
                .unwrap_or_default();
            for &(a, b) in &batch {
                present.remove(a, b);
            }
            while batch.len() < 100 && !present.list.is_empty() {
                let (a, b) = present.list[rng.random_range(0..present.list.len())];
                present.remove(a, b);
                batch.push((a, b));
            }
            push_removals(&mut steps, batch, &mut removals);
        }
        if n.is_multiple_of(20_000) {
            // A new obstacle: cut every edge leaving a ball of nodes.
            let centre = points[rng.random_range(0..n)];
            let ball: std::collections::HashSet<u64> = tree
                .nearest_n::<SquaredEuclidean>(&centre, 150)
                .into_iter()
                .map(|nn| nn.item)
                .collect();
            let mut cut = Vec::new();
            for &a in &ball {
                for &b in present.by_node.get(&a).map_or(&[][..], |l| &l[..]) {
                    if !ball.contains(&b) {
                        cut.push((a, b));
                    }
                }
            }
            cut.sort_unstable();
            for &(a, b) in &cut {
                present.remove(a, b);
            }
            push_removals(&mut steps, cut, &mut removals);
        }
        if n.is_multiple_of(4_000) {
            steps.push(Step::Checkpoint);
        }
    }
    Stream {
        steps,
        edges,
        removals,
    }
}

struct Run {
    seconds: f64,
    keys: Vec<Compared>,
    oracle_calls: u64,
    removal_seconds: f64,
    splits: u64,
    largest_split_off: u64,
}

/// Nodes in the parts that appeared (all but the largest of them), from the component
/// sizes before and after a batch (both sorted, largest first).
fn split_off(before: &[u64], after: &[u64]) -> u64 {
    let mut remaining: HashMap<u64, usize> = HashMap::new();
    for &s in before {
        *remaining.entry(s).or_default() += 1;
    }
    let mut new_parts = Vec::new();
    for &s in after {
        match remaining.get_mut(&s) {
            Some(c) if *c > 0 => *c -= 1,
            _ => new_parts.push(s),
        }
    }
    new_parts.iter().sum::<u64>() - new_parts.iter().max().copied().unwrap_or(0)
}

fn run(space: &BoxesSpace, config: MonitorConfig, stream: &Stream) -> Run {
    let mut monitor = Monitor::new(config, space).expect("a valid config");
    let mut keys = Vec::new();
    let (mut splits, mut largest_split_off) = (0u64, 0u64);
    let mut untimed = std::time::Duration::ZERO;
    let mut removing = std::time::Duration::ZERO;
    let start = Instant::now();
    for step in &stream.steps {
        match step {
            Step::Node(id, q) => monitor.add_node(*id, q).expect("a new node"),
            Step::Edges(id, others) => {
                monitor
                    .add_edges(*id, others)
                    .expect("edges to known nodes");
            }
            Step::Remove(pairs) => {
                let aside = Instant::now();
                let before = monitor.component_sizes();
                untimed += aside.elapsed();
                monitor.figures(); // the pending witness questions, asked in every run
                let removal = Instant::now();
                monitor.remove_edges(pairs).expect("present edges");
                removing += removal.elapsed();
                let aside = Instant::now();
                let after = monitor.component_sizes();
                splits += (after.len() as u64).saturating_sub(before.len() as u64);
                largest_split_off = largest_split_off.max(split_off(&before, &after));
                untimed += aside.elapsed();
            }
            Step::Checkpoint => keys.push(Compared::of(&monitor.checkpoint())),
        }
    }
    let seconds = (start.elapsed() - untimed).as_secs_f64();
    Run {
        seconds,
        keys,
        oracle_calls: monitor.oracle_calls(),
        removal_seconds: removing.as_secs_f64(),
        splits,
        largest_split_off,
    }
}

fn main() {
    let args = common::Args::from_env("bench_dynamic", &[], &["--nodes", "--repeats", "--profile"]);
    let nodes: usize = args.value("--nodes", args.size(200_000, 40_000));
    let repeats: usize = args.value("--repeats", args.size(3, 1)).max(1);
    let profile = args.text("--profile").map(|only| {
        let search = match only {
            "dynamic" => SplitSearch::Lockstep,
            "bfs" => SplitSearch::OneSided,
            "rebuild" => SplitSearch::Rebuild,
            _ => common::args::refuse(
                "bench_dynamic",
                &format!("--profile: `{only}` is not dynamic, bfs or rebuild"),
            ),
        };
        (only, search)
    });
    let scene = load_scene("boxes-4d").expect("the built-in scene");
    let space = std::sync::Arc::new(scene.as_boxes().expect("a boxes scene").clone());
    let generated = Instant::now();
    let stream = stream(&space, nodes, 11);
    let generate_s = generated.elapsed().as_secs_f64();
    let config = |search| {
        MonitorConfig::builder(4)
            .sample_witnesses(&*space, 200, 12)
            .split_search(search)
            .build()
            .expect("witnesses")
    };
    if let Some((only, search)) = profile {
        // One run alone, for a profiler: no comparison, no JSON.
        let alone = run(&space, config(search), &stream);
        println!(
            "{only}: {} s, {} s removing",
            alone.seconds, alone.removal_seconds
        );
        return;
    }
    // Each strategy `repeats` times, in rotating order: the machine's speed drifts, and
    // the shared work (insertions, witness questions) is most of each run. The medians
    // are reported, every run in the `_runs` arrays.
    let searches = [
        SplitSearch::Lockstep,
        SplitSearch::OneSided,
        SplitSearch::Rebuild,
    ];
    let mut runs: [Vec<Run>; 3] = Default::default();
    for repeat in 0..repeats {
        for k in 0..3 {
            let which = (k + repeat) % 3;
            runs[which].push(run(&space, config(searches[which]), &stream));
        }
    }
    let agree = runs
        .iter()
        .flatten()
        .all(|r| r.keys == runs[0][0].keys && r.oracle_calls == runs[0][0].oracle_calls);
    let median = |runs: &[Run], of: fn(&Run) -> f64| {
        let mut values: Vec<f64> = runs.iter().map(of).collect();
        values.sort_by(f64::total_cmp);
        values[values.len() / 2]
    };
    let seconds = |r: &Run| r.seconds;
    let removal = |r: &Run| r.removal_seconds;
    let all = |runs: &[Run], of: fn(&Run) -> f64| runs.iter().map(of).collect::<Vec<f64>>();
    let [dynamic_runs, bfs_runs, rebuild_runs] = &runs;
    let (dynamic, bfs, rebuild) = (&dynamic_runs[0], &bfs_runs[0], &rebuild_runs[0]);
    let (dynamic_s, bfs_s, rebuild_s) = (
        median(dynamic_runs, seconds),
        median(bfs_runs, seconds),
        median(rebuild_runs, seconds),
    );
    let (dynamic_removal_s, bfs_removal_s, rebuild_removal_s) = (
        median(dynamic_runs, removal),
        median(bfs_runs, removal),
        median(rebuild_runs, removal),
    );
    let out = serde_json::json!({
        "nodes": nodes,
        "edges": stream.edges,
        "removals": stream.removals,
        "checkpoints": dynamic.keys.len(),
        "witnesses": 200,
        "repeats": repeats,
        "dynamic_s": dynamic_s,
        "bfs_s": bfs_s,
        "rebuild_s": rebuild_s,
        "rebuild_over_dynamic": rebuild_s / dynamic_s,
        "bfs_over_dynamic": bfs_s / dynamic_s,
        "dynamic_removal_s": dynamic_removal_s,
        "bfs_removal_s": bfs_removal_s,
        "rebuild_removal_s": rebuild_removal_s,
        "rebuild_over_dynamic_removal": rebuild_removal_s / dynamic_removal_s,
        "bfs_over_dynamic_removal": bfs_removal_s / dynamic_removal_s,
        "dynamic_s_runs": all(dynamic_runs, seconds),
        "bfs_s_runs": all(bfs_runs, seconds),
        "rebuild_s_runs": all(rebuild_runs, seconds),
        "agree": agree,
        "splits": dynamic.splits,
        "largest_split_off": dynamic.largest_split_off,
        "dynamic_oracle_calls": dynamic.oracle_calls,
        "bfs_oracle_calls": bfs.oracle_calls,
        "rebuild_oracle_calls": rebuild.oracle_calls,
        "generate_s": generate_s,
    });
    args.print(&out);
    if !agree {
        eprintln!("bench_dynamic: the three runs disagree");
        std::process::exit(1);
    }
}
