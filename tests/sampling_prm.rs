//! The PRM driver against brute force: its edges are visible pairs, all-pairs components
//! are those of the whole visibility graph, k-nearest candidates are the true nearest.

use roadmap_monitor::catalogue::load_scene;
use roadmap_monitor::sampling::{
    Connect, Method, Prm, PrmError, SamplerSettings, Stop, sample_nodes,
};
use roadmap_monitor::space::StateSpace;
use roadmap_monitor::{Criterion, Monitor, MonitorConfig};

fn components(n: usize, edges: &[(usize, usize)]) -> Vec<usize> {
    let mut label: Vec<usize> = (0..n).collect();
    // Relabel to the least reachable index until nothing changes: slow and obvious.
    loop {
        let mut changed = false;
        for &(a, b) in edges {
            let m = label[a].min(label[b]);
            for x in [a, b] {
                if label[x] != m {
                    label[x] = m;
                    changed = true;
                }
            }
        }
        if !changed {
            return label;
        }
    }
}

#[test]
fn all_pairs_gives_the_components_of_the_whole_visibility_graph() {
    let scene = load_scene("boxes-2d").unwrap();
    let space: &dyn StateSpace = &*scene.space;
    for method in Method::ALL {
        let mut prm =
            Prm::new(space, method, &SamplerSettings::default(), 3, Connect::All).unwrap();
        let mut monitor = Monitor::new(MonitorConfig::builder(2).build().unwrap(), space).unwrap();
        prm.step(120, &mut monitor).unwrap();
        let n = prm.nodes() as usize;
        let q = |i: usize| prm.configuration(i as u64).unwrap();
        for &(a, b) in prm.edges() {
            assert!(
                space.visible(q(a as usize), q(b as usize)),
                "{method}: edge {a}-{b}"
            );
        }
        let mut every = Vec::new();
        for i in 0..n {
            for j in 0..i {
                if space.visible(q(i), q(j)) {
                    every.push((i, j));
                }
            }
        }
        let driver: Vec<(usize, usize)> = prm
            .edges()
            .iter()
            .map(|&(a, b)| (a as usize, b as usize))
            .collect();
        assert_eq!(components(n, &driver), components(n, &every), "{method}");
        assert_eq!(monitor.nodes(), n as u64);
        assert_eq!(monitor.edges(), prm.edges().len() as u64);
        let distinct: std::collections::HashSet<usize> =
            components(n, &every).into_iter().collect();
        assert_eq!(monitor.components(), distinct.len() as u64, "{method}");
    }
}

#[test]
fn nearest_neighbour_connection_tries_the_true_nearest() {
    let scene = load_scene("boxes-2d").unwrap();
    let space: &dyn StateSpace = &*scene.space;
    let k = 6;
    let mut prm = Prm::new(
        space,
        Method::Basic,
        &SamplerSettings::default(),
        5,
        Connect::Nearest(k),
    )
    .unwrap();
    let mut monitor = Monitor::new(MonitorConfig::builder(2).build().unwrap(), space).unwrap();
    prm.step(200, &mut monitor).unwrap();
    let q = |i: u64| prm.configuration(i).unwrap();
    // Each edge (a, b) with a < b: a is among the k nearest of b's predecessors, and every
    // visible one of those is an edge.
    let edges: std::collections::HashSet<(u64, u64)> = prm.edges().iter().copied().collect();
    for b in 1..prm.nodes() {
        let mut earlier: Vec<(f64, u64)> =
            (0..b).map(|a| (space.distance(q(a), q(b)), a)).collect();
        earlier.sort_by(|x, y| x.0.total_cmp(&y.0));
        let nearest: Vec<u64> = earlier.iter().take(k).map(|&(_, a)| a).collect();
        for &a in &nearest {
            assert_eq!(
                edges.contains(&(a, b)),
                space.visible(q(a), q(b)),
                "{a}-{b}"
            );
        }
        let degree = edges.iter().filter(|&&(_, y)| y == b).count();
        assert!(degree <= k);
    }
    assert_eq!(
        prm.local_planner_calls(),
        (1..200u64).map(|b| b.min(k as u64)).sum::<u64>()
    );
}

#[test]
fn radius_connection_tries_exactly_the_nodes_within_the_radius() {
    let scene = load_scene("boxes-2d").unwrap();
    let space: &dyn StateSpace = &*scene.space;
    let r = 0.15;
    let mut prm = Prm::new(
        space,
        Method::Gauss,
        &SamplerSettings::default(),
        6,
        Connect::Radius(r),
    )
    .unwrap();
    let mut monitor = Monitor::new(MonitorConfig::builder(2).build().unwrap(), space).unwrap();
    prm.step(150, &mut monitor).unwrap();
    let q = |i: u64| prm.configuration(i).unwrap();
    let edges: std::collections::HashSet<(u64, u64)> = prm.edges().iter().copied().collect();
    let mut tried = 0;
    for b in 1..prm.nodes() {
        for a in 0..b {
            let near = space.distance(q(a), q(b)) <= r;
            tried += near as u64;
            assert_eq!(
                edges.contains(&(a, b)),
                near && space.visible(q(a), q(b)),
                "{a}-{b}"
            );
        }
    }
    assert_eq!(prm.local_planner_calls(), tried);
}

#[test]
fn run_stops_when_the_monitor_says_so_and_refuses_a_used_monitor() {
    let scene = load_scene("boxes-2d").unwrap();
    let space: &dyn StateSpace = &*scene.space;
    let settings = SamplerSettings::default();
    let witnesses = sample_nodes(space, Method::Basic, &settings, 50, 1).unwrap();
    let config = MonitorConfig::builder(2)
        .witnesses(witnesses)
        .criterion(Criterion::spec_default() | Criterion::node_cap(100_000))
        .build()
        .unwrap();
    let mut monitor = Monitor::new(config, space).unwrap();
    let mut prm = Prm::new(space, Method::Maprm, &settings, 2, Connect::Nearest(10)).unwrap();
    let (steps, stop) = prm.run(&mut monitor, 25, 100_000, |_| {}).unwrap();
    assert_eq!(stop, Stop::Converged);
    assert!(monitor.converged());
    assert!(steps.iter().rev().skip(1).all(|s| !s.report.converged));
    assert_eq!(steps.len() as u64 * 25, prm.nodes());

    let mut fresh = Prm::new(space, Method::Basic, &settings, 2, Connect::All).unwrap();
    assert_eq!(
        fresh.step(5, &mut monitor).unwrap_err(),
        PrmError::MonitorNotEmpty
    );
}
