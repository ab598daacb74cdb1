//! `compare` against a brute force written straight from docs/metrics.md §3, both directions, every
//! field, on random `boxes` cases.

mod common;

use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use roadmap_monitor::compare::{Direction, compare};
use roadmap_monitor::io::{RoadmapFile, RoadmapNode};
use roadmap_monitor::space::BoxesSpace;
use roadmap_monitor::{UsableBasis, Visibility};
use std::collections::VecDeque;

fn has_node(map: &RoadmapFile, n: &RoadmapNode) -> bool {
    map.nodes.iter().any(|m| m.id == n.id && m.q == n.q)
}

fn has_edge(map: &RoadmapFile, u: &RoadmapNode, v: &RoadmapNode) -> bool {
    has_node(map, u)
        && has_node(map, v)
        && map
            .edges
            .iter()
            .any(|&[a, b]| (a == u.id && b == v.id) || (a == v.id && b == u.id))
}

/// docs/metrics.md §1: a node sees itself, an edge (of either map, in compare) proves visibility,
/// else the local planner.
fn sees(
    space: &BoxesSpace,
    a: &RoadmapFile,
    b: &RoadmapFile,
    u: &RoadmapNode,
    v: &RoadmapNode,
) -> bool {
    (u.id == v.id && u.q == v.q)
        || has_edge(a, u, v)
        || has_edge(b, u, v)
        || space.visible(&u.q, &v.q)
}

/// Component label per node, by BFS.
fn components(map: &RoadmapFile) -> Vec<usize> {
    let n = map.nodes.len();
    let pos = |id: u64| map.nodes.iter().position(|m| m.id == id).unwrap();
    let mut adjacency = vec![Vec::new(); n];
    for &[a, b] in &map.edges {
        adjacency[pos(a)].push(pos(b));
        adjacency[pos(b)].push(pos(a));
    }
    let mut label = vec![usize::MAX; n];
    let mut next = 0;
    for s in 0..n {
        if label[s] != usize::MAX {
            continue;
        }
        label[s] = next;
        let mut queue = VecDeque::from([s]);
        while let Some(u) = queue.pop_front() {
            for &v in &adjacency[u] {
                if label[v] == usize::MAX {
                    label[v] = next;
                    queue.push_back(v);
                }
            }
        }
        next += 1;
    }
    label
}

fn usable(map: &RoadmapFile, x: f64, basis: UsableBasis) -> (Vec<usize>, Vec<bool>) {
    let label = components(map);
    let count = label.iter().copied().max().map_or(0, |m| m + 1);
    let mut size = vec![0usize; count];
    for &l in &label {
        size[l] += 1;
    }
    let largest = size.iter().copied().max().unwrap_or(0);
    let base = match basis {
        UsableBasis::Largest => largest,
        UsableBasis::Total => map.nodes.len(),
    };
    (
        label,
        size.iter()
            .map(|&s| s >= 1 && s as f64 >= x * base as f64)
            .collect(),
    )
}

fn efficiency(map: &RoadmapFile, x: f64, basis: UsableBasis) -> f64 {
    let (label, usable) = usable(map, x, basis);
    if map.nodes.is_empty() {
        return 0.0;
    }
    label.iter().filter(|&&l| usable[l]).count() as f64 / map.nodes.len() as f64
}

fn ratio(count: usize, total: usize) -> f64 {
    if total == 0 {
        1.0
    } else {
        count as f64 / total as f64
    }
}

fn brute(
    space: &BoxesSpace,
    a: &RoadmapFile,
    b: &RoadmapFile,
    x_map: &RoadmapFile,
    y_map: &RoadmapFile,
    x: f64,
    basis: UsableBasis,
) -> Direction {
    let (lx, ux) = usable(x_map, x, basis);
    let (ly, uy) = usable(y_map, x, basis);
    let cy = ly.iter().copied().max().map_or(0, |m| m + 1);
    let cx = lx.iter().copied().max().map_or(0, |m| m + 1);
    let node_sees_comp = |n: &RoadmapNode, map: &RoadmapFile, label: &[usize], c: usize| {
        map.nodes
            .iter()
            .zip(label)
            .any(|(m, &l)| l == c && sees(space, a, b, n, m))
    };
    let sees_usable = |n: &RoadmapNode, map: &RoadmapFile, label: &[usize], usable: &[bool]| {
        (0..usable.len()).any(|c| usable[c] && node_sees_comp(n, map, label, c))
    };
    let revealing = x_map
        .nodes
        .iter()
        .zip(&lx)
        .filter(|(n, l)| ux[**l] && !sees_usable(n, y_map, &ly, &uy))
        .count();
    let trapped = x_map
        .nodes
        .iter()
        .filter(|n| !sees_usable(n, x_map, &lx, &ux) && !sees_usable(n, y_map, &ly, &uy))
        .count();
    let spanning = (0..cx)
        .filter(|&c| ux[c])
        .filter(|&c| {
            (0..cy)
                .filter(|&d| {
                    uy[d]
                        && x_map
                            .nodes
                            .iter()
                            .zip(&lx)
                            .any(|(n, &l)| l == c && node_sees_comp(n, y_map, &ly, d))
                })
                .count()
                >= 2
        })
        .count();
    let ey = efficiency(y_map, x, basis);
    let node_similar = x_map
        .nodes
        .iter()
        .filter(|n| y_map.nodes.iter().any(|m| sees(space, a, b, n, m)))
        .count();
    let node_of = |id: u64| x_map.nodes.iter().find(|n| n.id == id).unwrap();
    let mut distinct_edges: Vec<[u64; 2]> = x_map
        .edges
        .iter()
        .map(|&[p, q]| [p.min(q), p.max(q)])
        .collect();
    distinct_edges.sort();
    distinct_edges.dedup();
    let edge_similar = distinct_edges
        .iter()
        .filter(|&&[u, v]| {
            (0..cy).any(|d| {
                node_sees_comp(node_of(u), y_map, &ly, d)
                    && node_sees_comp(node_of(v), y_map, &ly, d)
            })
        })
        .count();
    let (mut pairs, mut similar) = (0, 0);
    for i in 0..x_map.nodes.len() {
        for j in i + 1..x_map.nodes.len() {
            if lx[i] != lx[j] {
                continue;
            }
            pairs += 1;
            let (u, v) = (&x_map.nodes[i], &x_map.nodes[j]);
            if (0..cy).any(|d| {
                uy[d] && node_sees_comp(u, y_map, &ly, d) && node_sees_comp(v, y_map, &ly, d)
            }) {
                similar += 1;
            }
        }
    }
    Direction {
        revealing: revealing as u64,
        trapped: trapped as u64,
        spanning: spanning as u64,
        efficiency_ratio: (ey != 0.0).then(|| efficiency(x_map, x, basis) / ey),
        node_similarity: ratio(node_similar, x_map.nodes.len()),
        edge_similarity: ratio(edge_similar, distinct_edges.len()),
        path_similarity: ratio(similar, pairs),
    }
}

fn random_map(
    space: &BoxesSpace,
    rng: &mut ChaCha8Rng,
    nodes: usize,
    id_base: u64,
    shared: &[RoadmapNode],
) -> RoadmapFile {
    let d = space.dimension();
    let mut map = RoadmapFile::default();
    for s in shared {
        if rng.random_bool(0.5) {
            map.nodes.push(s.clone());
        }
    }
    for i in 0..nodes {
        let q = (0..d).map(|_| rng.random_range(0.0..=1.0)).collect();
        map.nodes.push(RoadmapNode {
            id: id_base + i as u64,
            q,
        });
    }
    let n = map.nodes.len();
    for _ in 0..(n * 2) {
        if n < 2 {
            break;
        }
        let (i, j) = (rng.random_range(0..n), rng.random_range(0..n));
        if i != j && (rng.random_bool(0.2) || space.visible(&map.nodes[i].q, &map.nodes[j].q)) {
            map.edges.push([map.nodes[i].id, map.nodes[j].id]);
        }
    }
    map
}

fn check(seed: u64) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let d = rng.random_range(2..=4usize);
    let obstacles = rng.random_range(0..5usize);
    let space = {
        let mut unit = || rng.random_range(0.0..1.0);
        common::random_space(d, obstacles, &mut unit)
    };
    let shared: Vec<RoadmapNode> = (0..rng.random_range(0..4usize))
        .map(|i| RoadmapNode {
            id: 1000 + i as u64,
            q: (0..d).map(|_| rng.random_range(0.0..1.0)).collect(),
        })
        .collect();
    let na = rng.random_range(0..14usize);
    let nb = rng.random_range(0..14usize);
    let a = random_map(&space, &mut rng, na, 0, &shared);
    let b_ids = if rng.random_bool(0.5) { 0 } else { 500 };
    let b = random_map(&space, &mut rng, nb, b_ids, &shared);
    let x = [0.0, 0.01, 0.3, 0.5, 1.0][rng.random_range(0..5usize)];
    let basis = if rng.random_bool(0.5) {
        UsableBasis::Largest
    } else {
        UsableBasis::Total
    };
    let c = compare(&space, &a, &b, &[], x, basis).unwrap();
    assert_eq!(
        c.a_to_b,
        brute(&space, &a, &b, &a, &b, x, basis),
        "seed {seed}: a -> b"
    );
    assert_eq!(
        c.b_to_a,
        brute(&space, &a, &b, &b, &a, x, basis),
        "seed {seed}: b -> a"
    );
    let similar = [
        c.a_to_b.node_similarity,
        c.a_to_b.path_similarity,
        c.b_to_a.node_similarity,
        c.b_to_a.path_similarity,
    ]
    .iter()
    .all(|&v| v == 1.0);
    assert_eq!(c.similar, similar);
}

#[test]
fn fixed_seeds() {
    for seed in 0..300 {
        check(seed);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, .. ProptestConfig::default() })]
    #[test]
    fn compare_equals_the_brute_force(seed in any::<u64>()) {
        check(seed);
    }
}
