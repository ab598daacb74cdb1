//! Property tests: over random `boxes` spaces (2-6 D), random event streams with
//! checkpoints, random x and basis, every figure at every checkpoint equals the brute
//! force of `common`, and rejected calls leave no trace.

mod common;

use common::Roadmap;
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use roadmap_monitor::space::BoxesSpace;
use roadmap_monitor::{
    AddEdgeError, AddNodeError, CheckpointReport, Criterion, Event, Monitor, MonitorConfig,
    SplitSearch, UsableBasis, Visibility,
};
use std::collections::HashSet;
use std::sync::Mutex;

/// Records every question asked, to check that none is asked twice.
struct Recording<'a> {
    space: &'a BoxesSpace,
    asked: Mutex<HashSet<(Vec<u64>, Vec<u64>)>>,
    repeated: Mutex<u64>,
}

impl Visibility for Recording<'_> {
    fn visible(&self, p: &[f64], q: &[f64]) -> bool {
        let key = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let (a, b) = (key(p), key(q));
        let pair = if a <= b { (a, b) } else { (b, a) };
        if !self.asked.lock().unwrap().insert(pair) {
            *self.repeated.lock().unwrap() += 1;
        }
        self.space.visible(p, q)
    }
    fn contains(&self, q: &[f64]) -> bool {
        self.space.contains(q)
    }
    fn dimension(&self) -> Option<usize> {
        self.space.dimension_hint()
    }
}

trait Hint {
    fn dimension_hint(&self) -> Option<usize>;
}
impl Hint for BoxesSpace {
    fn dimension_hint(&self) -> Option<usize> {
        Some(self.dimension())
    }
}

struct Case {
    space: BoxesSpace,
    witnesses: Vec<Vec<f64>>,
    x: f64,
    basis: UsableBasis,
    window: usize,
    eps: f64,
    rho: f64,
    events: Vec<Event>,
    /// Events a correct monitor must refuse, with the position they are tried at.
    garbage: Vec<(usize, Event)>,
    removals: bool,
    split_search: SplitSearch,
}

fn make_case(seed: u64) -> Case {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let d = rng.random_range(2..=6usize);
    let obstacles = rng.random_range(0..6usize);
    let mut unit = || rng.random_range(0.0..1.0);
    let space = common::random_space(d, obstacles, &mut unit);
    let point = |rng: &mut ChaCha8Rng| {
        (0..d)
            .map(|_| rng.random_range(0.0..=1.0))
            .collect::<Vec<f64>>()
    };
    // Sometimes more than one 64-witness column.
    let w = if rng.random_bool(0.1) {
        rng.random_range(60..80usize)
    } else {
        rng.random_range(0..10usize)
    };
    let witnesses = (0..w).map(|_| point(&mut rng)).collect();
    let x =
        [0.0, 0.01, 0.2, 0.35, 0.5, 1.0, rng.random_range(0.0..1.0)][rng.random_range(0..7usize)];
    let basis = if rng.random_bool(0.5) {
        UsableBasis::Largest
    } else {
        UsableBasis::Total
    };
    let window = rng.random_range(1..4usize);
    let eps = [0.0, 0.01, 0.1, 0.5][rng.random_range(0..4usize)];
    let rho = [0.0, 0.05, 0.5, 1.0][rng.random_range(0..4usize)];
    let mut events = Vec::new();
    let mut garbage = Vec::new();
    let mut ids: Vec<(u64, Vec<f64>)> = Vec::new();
    let length = rng.random_range(5..70usize);
    let id_style = rng.random_range(0..3u8);
    let removals = rng.random_bool(0.4);
    let split_search = [
        SplitSearch::Lockstep,
        SplitSearch::OneSided,
        SplitSearch::Rebuild,
    ][rng.random_range(0..3usize)];
    let mut edges: Vec<(u64, u64)> = Vec::new();
    let mut removed: Vec<(u64, Vec<f64>)> = Vec::new();
    while events.len() < length {
        let roll: f64 = rng.random_range(0.0..1.0);
        if removals && roll < 0.08 && !edges.is_empty() {
            let (a, b) = edges.swap_remove(rng.random_range(0..edges.len()));
            events.push(Event::RemoveEdge { a: b, b: a });
            continue;
        }
        if removals && roll < 0.12 && ids.len() > 2 {
            let (id, q) = ids.swap_remove(rng.random_range(0..ids.len()));
            edges.retain(|&(a, b)| a != id && b != id);
            events.push(Event::RemoveNode { id });
            removed.push((id, q));
            continue;
        }
        if removals && roll < 0.14 && !removed.is_empty() {
            let (id, q) = removed.swap_remove(rng.random_range(0..removed.len()));
            ids.push((id, q.clone()));
            events.push(Event::Node { id, q });
            continue;
        }
        if roll < 0.35 || ids.len() < 2 {
            let id = match id_style {
                0 => ids.len() as u64,
                1 => rng.random_range(0..u64::MAX),
                _ => ids.len() as u64 * 3 + 7,
            };
            if ids.iter().chain(&removed).any(|(i, _)| *i == id) {
                continue;
            }
            let q = point(&mut rng);
            ids.push((id, q.clone()));
            events.push(Event::Node { id, q });
        } else if roll < 0.8 {
            // Edges as a planner makes them (mostly between visible nodes), and some not.
            let a = rng.random_range(0..ids.len());
            let b = rng.random_range(0..ids.len());
            if a == b {
                continue;
            }
            if rng.random_bool(0.8) && !space.visible(&ids[a].1, &ids[b].1) {
                continue;
            }
            events.push(Event::Edge {
                a: ids[a].0,
                b: ids[b].0,
            });
        } else {
            events.push(Event::Checkpoint);
        }
        if rng.random_bool(0.15) {
            let known = ids[rng.random_range(0..ids.len())].clone();
            let bad = match rng.random_range(0..9u8) {
                6 => Event::RemoveNode { id: u64::MAX - 5 },
                7 => Event::RemoveEdge {
                    a: known.0,
                    b: known.0,
                },
                8 if !removed.is_empty() => {
                    let (id, q) = removed[0].clone();
                    Event::Node {
                        id,
                        q: q.iter().map(|x| x * 0.5).collect(),
                    }
                }
                0 => Event::Node {
                    id: known.0,
                    q: point(&mut rng),
                },
                1 => Event::Edge {
                    a: known.0,
                    b: u64::MAX - 1,
                },
                2 => Event::Edge {
                    a: known.0,
                    b: known.0,
                },
                3 => Event::Node {
                    id: u64::MAX - 2,
                    q: vec![0.5; d + 1],
                },
                4 => {
                    let mut q = point(&mut rng);
                    q[d - 1] = f64::NAN;
                    Event::Node {
                        id: u64::MAX - 3,
                        q,
                    }
                }
                _ => {
                    let mut q = point(&mut rng);
                    q[0] = 1.5;
                    Event::Node {
                        id: u64::MAX - 4,
                        q,
                    }
                }
            };
            garbage.push((events.len(), bad));
        }
    }
    events.push(Event::Checkpoint);
    Case {
        space,
        witnesses,
        x,
        basis,
        window,
        eps,
        rho,
        events,
        garbage,
        removals,
        split_search,
    }
}

fn config(case: &Case) -> MonitorConfig {
    MonitorConfig::builder(case.space.dimension())
        .witnesses(case.witnesses.clone())
        .usable_fraction(case.x)
        .usable_basis(case.basis)
        .criterion(Criterion::spec(case.window, case.eps, case.rho))
        .split_search(case.split_search)
        .build()
        .unwrap()
}

fn check_case(seed: u64) {
    let case = make_case(seed);
    // Debugging aid: SHOW_CASE=1 ONLY_SEED=N prints the case and checks that the state
    // after every event passes the snapshot validation.
    if std::env::var_os("SHOW_CASE").is_some() {
        eprintln!(
            "{:?} x {} {:?} w {:?}\n{:#?}",
            case.split_search, case.x, case.basis, case.witnesses, case.events
        );
    }
    let recording = Recording {
        space: &case.space,
        asked: Mutex::new(HashSet::new()),
        repeated: Mutex::new(0),
    };
    let mut monitor = Monitor::new(config(&case), &recording).unwrap();
    let mut dirty = Monitor::new(config(&case), &case.space).unwrap();
    let mut model = Roadmap::default();
    let mut previous = Roadmap::default();
    let mut history = Vec::new();
    let mut garbage = case.garbage.iter().peekable();
    for (at, event) in case.events.iter().enumerate() {
        while let Some((_, bad)) = garbage.next_if(|(g, _)| *g == at) {
            assert!(
                dirty.apply(bad).is_err(),
                "seed {seed}: accepted bad event {bad:?}"
            );
        }
        // The clean monitor takes single edges as one-edge batches now and then (their
        // unions are deferred); the dirty one goes through a snapshot now and then.
        let clean_report = match event {
            Event::Edge { a, b } if (seed ^ at as u64).is_multiple_of(3) => {
                monitor.add_edges(*a, &[*b]).unwrap();
                None
            }
            _ => monitor.apply(event).unwrap(),
        };
        if (seed ^ at as u64).is_multiple_of(11) {
            dirty = Monitor::restore(dirty.snapshot(), &case.space).unwrap();
        }
        if std::env::var_os("SHOW_CASE").is_some()
            && let Err(e) = Monitor::restore(monitor.snapshot(), &case.space)
        {
            panic!("after event {at} {event:?}: {e}");
        }
        let dirty_report = dirty.apply(event).unwrap();
        match event {
            Event::Node { id, q } => model.nodes.push((*id, q.clone())),
            Event::Edge { a, b } => model.add_edge(*a, *b),
            Event::RemoveEdge { a, b } => model.remove_edge(*a, *b),
            Event::RemoveNode { id } => model.remove_node(*id),
            Event::Checkpoint => {}
        }
        let labels = model.components();
        let mut sizes = std::collections::HashMap::new();
        for l in &labels {
            *sizes.entry(*l).or_insert(0u64) += 1;
        }
        assert_eq!(
            (monitor.components(), monitor.largest_component()),
            (
                sizes.len() as u64,
                sizes.values().copied().max().unwrap_or(0)
            ),
            "seed {seed}: accessors after event {at}"
        );
        let Some(report): Option<CheckpointReport> = clean_report else {
            continue;
        };
        let dirty_report = dirty_report.unwrap();
        let mut dirty_cmp = dirty_report.clone();
        dirty_cmp.oracle_calls = report.oracle_calls;
        assert_eq!(
            report, dirty_report,
            "seed {seed}: a rejected event left a trace"
        );
        let expected = common::figures(&case.space, &model, &case.witnesses, case.x, case.basis);
        let f = &report.figures;
        let got = common::Expected {
            nodes: f.nodes,
            edges: f.edges,
            components: f.components,
            usable_components: f.usable_components,
            largest_component: f.largest_component,
            witness_connectable: f.witness_connectable,
            coverage: f.coverage,
            witness_queries: f.witness_queries,
            connectivity: f.connectivity,
            efficiency: f.efficiency,
            witness_unreached: monitor.history().last().unwrap().witness_unreached,
        };
        assert_eq!(
            got, expected,
            "seed {seed}: checkpoint {}",
            report.checkpoint
        );
        let (revealing, trapped) =
            common::revealing_trapped(&case.space, &model, &previous, case.x, case.basis);
        assert_eq!(
            (report.revealing, report.trapped),
            (revealing, trapped),
            "seed {seed}: checkpoint {} revealing/trapped",
            report.checkpoint
        );
        let new_nodes = model
            .nodes
            .iter()
            .filter(|n| !previous.nodes.contains(n))
            .count() as u64;
        assert_eq!(report.new_nodes, new_nodes, "seed {seed}: new nodes");
        history.push((
            expected.coverage,
            expected.connectivity,
            revealing,
            report.new_nodes,
        ));
        let converged = common::converged(&history, case.window, case.eps, case.rho);
        assert_eq!(
            report.converged, converged,
            "seed {seed}: converged at {}",
            report.checkpoint
        );
        assert_eq!(report.stopped_by.as_deref(), converged.then_some("spec3b"));
        assert_eq!(report.checkpoint as usize, history.len());
        previous = model.clone();
    }
    // Visibility never changes: not even removals make a question worth asking twice.
    assert_eq!(
        *recording.repeated.lock().unwrap(),
        0,
        "seed {seed}: a question was asked twice ({:?}, removals {})",
        case.split_search,
        case.removals
    );
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, .. ProptestConfig::default() })]
    #[test]
    fn every_figure_equals_the_brute_force(seed in any::<u64>()) {
        check_case(seed);
    }
}

#[test]
fn fixed_seeds() {
    let only: Option<u64> = std::env::var("ONLY_SEED").ok().and_then(|s| s.parse().ok());
    for seed in only.map_or(0..200, |s| s..s + 1) {
        check_case(seed);
    }
}

/// Random garbage thrown at the monitor: never a panic, and a refusal leaves no trace.
#[test]
fn garbage_never_panics() {
    let space = BoxesSpace::unit(3);
    let mut rng = ChaCha8Rng::seed_from_u64(99);
    let config = MonitorConfig::builder(3)
        .witnesses(vec![vec![0.5; 3]])
        .build()
        .unwrap();
    let mut m = Monitor::new(config, &space).unwrap();
    for _ in 0..20_000 {
        let id = rng.random_range(0..40u64);
        let len = rng.random_range(0..5usize);
        let value = |rng: &mut ChaCha8Rng| match rng.random_range(0..6u8) {
            0 => f64::NAN,
            1 => f64::INFINITY,
            2 => -1.0,
            _ => rng.random_range(0.0..1.0),
        };
        let event = match rng.random_range(0..6u8) {
            0 | 1 => Event::Node {
                id,
                q: (0..len).map(|_| value(&mut rng)).collect(),
            },
            2 | 3 => Event::Edge {
                a: id,
                b: rng.random_range(0..40u64),
            },
            4 => Event::RemoveEdge {
                a: id,
                b: rng.random_range(0..40u64),
            },
            _ => Event::Checkpoint,
        };
        let before = (m.nodes(), m.edges(), m.components());
        if m.apply(&event).is_err() {
            assert_eq!(before, (m.nodes(), m.edges(), m.components()));
        }
    }
    assert!(m.nodes() > 0);
}

#[test]
fn typed_errors_name_the_problem() {
    let space = BoxesSpace::unit(2);
    let mut m = Monitor::new(MonitorConfig::builder(2).build().unwrap(), &space).unwrap();
    m.add_node(1, &[0.5, 0.5]).unwrap();
    assert_eq!(
        m.add_node(1, &[0.1, 0.1]),
        Err(AddNodeError::DuplicateId(1))
    );
    assert_eq!(m.add_edge(1, 2), Err(AddEdgeError::UnknownNode(2)));
    assert_eq!(m.add_edge(1, 1), Err(AddEdgeError::SelfLoop(1)));
    let e = m.add_node(3, &[2.0, 0.5]).unwrap_err();
    assert_eq!(
        e.to_string(),
        "node 3: configuration lies outside the bounds of the space"
    );
    let e = m.add_node(3, &[0.5]).unwrap_err();
    assert_eq!(
        e.to_string(),
        "node 3: configuration has 1 values, expected 2"
    );
    assert!(
        MonitorConfig::builder(2)
            .usable_fraction(-0.1)
            .build()
            .is_err()
    );
    let out = MonitorConfig::builder(2)
        .witnesses(vec![vec![3.0, 0.0]])
        .build()
        .unwrap();
    assert!(Monitor::new(out, &space).is_err());
}

/// A pair known only through an edge is asked again once the edge is gone: node 0 was
/// checked (trapped) while its edge to node 1 stood, so the pair was never asked; after the
/// edge is removed and node 1 joins the usable component, node 0 sees it, so it is not
/// trapped.
#[test]
fn knowledge_from_a_removed_edge_is_asked_again() {
    use roadmap_monitor::space::AlignedBox;
    let wall = AlignedBox::new(vec![0.45, 0.0], vec![0.55, 1.0]);
    let space = BoxesSpace::new(vec![0.0, 0.0], vec![1.0, 1.0], vec![wall]).unwrap();
    let config = MonitorConfig::builder(2)
        .usable_fraction(1.0)
        .build()
        .unwrap();
    let mut m = Monitor::new(config, &space).unwrap();
    for (id, q) in [
        (0, [0.1, 0.1]),
        (1, [0.2, 0.2]),
        (2, [0.8, 0.1]),
        (3, [0.8, 0.5]),
        (4, [0.8, 0.9]),
    ] {
        m.add_node(id, &q).unwrap();
    }
    for (a, b) in [(0, 1), (2, 3), (3, 4)] {
        m.add_edge(a, b).unwrap();
    }
    assert_eq!(m.checkpoint().trapped, 2);
    m.remove_edge(0, 1).unwrap();
    m.add_edge(1, 2).unwrap(); // the planner claims it: an edge proves visibility
    let report = m.checkpoint();
    assert_eq!((report.trapped, report.figures.usable_components), (0, 1));
}

/// Removal in batches (one rebuild per batch with `SplitSearch::Rebuild`) gives the same
/// figures as one edge at a time, with every split search, and no question twice.
fn batches_agree(seed: u64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let space = common::random_space(2, 3, &mut || rng.random_range(0.0..1.0));
    let point = |rng: &mut ChaCha8Rng| vec![rng.random_range(0.0..1.0), rng.random_range(0.0..1.0)];
    let witnesses: Vec<Vec<f64>> = (0..rng.random_range(0..70))
        .map(|_| point(&mut rng))
        .collect();
    // A stream of node, edge (any pair: lazy PRM edges need not be visible), batch and
    // checkpoint steps.
    // (kind, edges, configuration): 0 a node, 1 an edge, 2 a batch of edges, 3 a checkpoint.
    type Step = (u8, Vec<(u64, u64)>, Vec<f64>);
    let mut steps: Vec<Step> = Vec::new();
    let mut present: Vec<(u64, u64)> = Vec::new();
    let mut nodes = 0u64;
    for _ in 0..rng.random_range(20..120) {
        let roll: f64 = rng.random_range(0.0..1.0);
        if roll < 0.3 || nodes < 2 {
            steps.push((0, Vec::new(), point(&mut rng)));
            nodes += 1;
        } else if roll < 0.75 {
            let (a, b) = (rng.random_range(0..nodes), rng.random_range(0..nodes));
            if a != b && !present.contains(&(a.min(b), a.max(b))) {
                present.push((a.min(b), a.max(b)));
                steps.push((1, vec![(a, b)], Vec::new()));
            }
        } else if roll < 0.9 && !present.is_empty() {
            let k = rng.random_range(1..=present.len().min(6));
            let batch: Vec<(u64, u64)> = (0..k)
                .map(|_| present.swap_remove(rng.random_range(0..present.len())))
                .collect();
            steps.push((2, batch, Vec::new()));
        } else {
            steps.push((3, Vec::new(), Vec::new()));
        }
    }
    steps.push((3, Vec::new(), Vec::new()));
    let mut outcomes = Vec::new();
    for search in [
        SplitSearch::Lockstep,
        SplitSearch::OneSided,
        SplitSearch::Rebuild,
    ] {
        for batched in [false, true] {
            let recording = Recording {
                space: &space,
                asked: Mutex::new(HashSet::new()),
                repeated: Mutex::new(0),
            };
            let config = MonitorConfig::builder(2)
                .witnesses(witnesses.clone())
                .usable_fraction(0.3)
                .split_search(search)
                .build()
                .unwrap();
            let mut m = Monitor::new(config, &recording).unwrap();
            let mut figures = Vec::new();
            let mut next_id = 0u64;
            for (kind, pairs, q) in &steps {
                match kind {
                    0 => {
                        m.add_node(next_id, q).unwrap();
                        next_id += 1;
                    }
                    1 => {
                        m.add_edge(pairs[0].0, pairs[0].1).unwrap();
                    }
                    2 if batched => {
                        assert_eq!(m.remove_edges(pairs).unwrap(), pairs.len());
                    }
                    2 => {
                        for &(a, b) in pairs {
                            m.remove_edge(b, a).unwrap();
                        }
                    }
                    _ => {
                        let r = m.checkpoint();
                        figures.push((r.figures, r.revealing, r.trapped, m.component_sizes()));
                    }
                }
            }
            assert_eq!(
                *recording.repeated.lock().unwrap(),
                0,
                "seed {seed}: {search:?} batched {batched} asked twice"
            );
            outcomes.push(((search, batched), figures));
        }
    }
    for (what, figures) in &outcomes[1..] {
        assert_eq!(figures, &outcomes[0].1, "seed {seed}: {what:?} differs");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 60, .. ProptestConfig::default() })]
    #[test]
    fn removal_batches_and_split_searches_agree(seed in any::<u64>()) {
        batches_agree(seed);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, .. ProptestConfig::default() })]
    /// The monitor asks `visible_inside` (no bounds checks) about nodes and witnesses it
    /// accepted; for such pairs it must answer as `visible` does.
    #[test]
    fn visible_inside_answers_as_visible_for_contained_pairs(seed in any::<u64>()) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let d = rng.random_range(1..=6usize);
        let obstacles = rng.random_range(0..8usize);
        let mut unit = || rng.random_range(0.0..1.0);
        let space = common::random_space(d, obstacles, &mut unit);
        let mut point = || {
            (0..d)
                .map(|_| [0.0, 1.0, rng.random_range(0.0..=1.0)][rng.random_range(0..3usize)])
                .collect::<Vec<f64>>()
        };
        for _ in 0..50 {
            let (p, q) = (point(), point());
            prop_assert!(space.contains(&p) && space.contains(&q));
            prop_assert_eq!(space.visible(&p, &q), space.visible_inside(&p, &q));
        }
    }
}
