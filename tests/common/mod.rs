//! The brute force: every figure straight from docs/metrics.md's definitions, with no cleverness.
//! Components by a fresh BFS, every figure by nested loops over the oracle.
#![allow(dead_code)]

use roadmap_monitor::space::{AlignedBox, BoxesSpace};
use roadmap_monitor::{UsableBasis, Visibility};
use std::collections::{BTreeSet, HashMap, VecDeque};

/// A roadmap as plain data.
#[derive(Clone, Debug, Default)]
pub struct Roadmap {
    pub nodes: Vec<(u64, Vec<f64>)>,
    pub edges: BTreeSet<(u64, u64)>,
}

impl Roadmap {
    pub fn add_edge(&mut self, a: u64, b: u64) {
        self.edges.insert((a.min(b), a.max(b)));
    }
    pub fn has_edge(&self, a: u64, b: u64) -> bool {
        self.edges.contains(&(a.min(b), a.max(b)))
    }
    fn position(&self) -> HashMap<u64, usize> {
        self.nodes
            .iter()
            .enumerate()
            .map(|(i, (id, _))| (*id, i))
            .collect()
    }
    /// Component label of each node, by BFS.
    pub fn components(&self) -> Vec<usize> {
        let pos = self.position();
        let mut adjacency = vec![Vec::new(); self.nodes.len()];
        for &(a, b) in &self.edges {
            adjacency[pos[&a]].push(pos[&b]);
            adjacency[pos[&b]].push(pos[&a]);
        }
        let mut label = vec![usize::MAX; self.nodes.len()];
        let mut next = 0;
        for s in 0..self.nodes.len() {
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
    /// For each node: is it in a usable component?
    pub fn usable_nodes(&self, x: f64, basis: UsableBasis) -> Vec<bool> {
        let label = self.components();
        let count = label.iter().copied().max().map_or(0, |m| m + 1);
        let mut size = vec![0usize; count];
        for &l in &label {
            size[l] += 1;
        }
        let largest = size.iter().copied().max().unwrap_or(0);
        let basis = match basis {
            UsableBasis::Largest => largest,
            UsableBasis::Total => self.nodes.len(),
        };
        label
            .iter()
            .map(|&l| size[l] >= 1 && size[l] as f64 >= x * basis as f64)
            .collect()
    }
}

/// The docs/metrics.md §2 figures and the §6 replay figures, computed by brute force.
#[derive(Clone, Debug, PartialEq)]
pub struct Expected {
    pub nodes: u64,
    pub edges: u64,
    pub components: u64,
    pub usable_components: u64,
    pub largest_component: u64,
    pub witness_connectable: u64,
    pub coverage: f64,
    pub witness_queries: u64,
    pub connectivity: f64,
    pub efficiency: f64,
    /// Witnesses that see no node at all.
    pub witness_unreached: u64,
}

pub fn figures<V: Visibility>(
    space: &V,
    map: &Roadmap,
    witnesses: &[Vec<f64>],
    x: f64,
    basis: UsableBasis,
) -> Expected {
    let label = map.components();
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
    let usable: Vec<bool> = size
        .iter()
        .map(|&s| s >= 1 && s as f64 >= x * base as f64)
        .collect();
    // sees[w][c]: witness w sees component c.
    let sees: Vec<Vec<bool>> = witnesses
        .iter()
        .map(|w| {
            (0..count)
                .map(|c| {
                    map.nodes
                        .iter()
                        .enumerate()
                        .any(|(i, (_, q))| label[i] == c && space.visible(w, q))
                })
                .collect()
        })
        .collect();
    let covers = |w: usize| (0..count).any(|c| usable[c] && sees[w][c]);
    let wn = witnesses.len();
    let connectable = (0..wn).filter(|&w| covers(w)).count() as u64;
    let mut queries = 0u64;
    for i in 0..wn {
        for j in i + 1..wn {
            if (0..count).any(|c| usable[c] && sees[i][c] && sees[j][c]) {
                queries += 1;
            }
        }
    }
    let usable_nodes = label.iter().filter(|&&l| usable[l]).count();
    let n = map.nodes.len();
    let unreached = (0..wn).filter(|&w| !sees[w].iter().any(|&s| s)).count() as u64;
    Expected {
        witness_unreached: unreached,
        nodes: n as u64,
        edges: map.edges.len() as u64,
        components: count as u64,
        usable_components: usable.iter().filter(|&&u| u).count() as u64,
        largest_component: largest as u64,
        witness_connectable: connectable,
        coverage: if wn == 0 {
            0.0
        } else {
            connectable as f64 / wn as f64
        },
        witness_queries: queries,
        connectivity: if wn < 2 {
            0.0
        } else {
            queries as f64 / (wn * (wn - 1) / 2) as f64
        },
        efficiency: if n == 0 {
            0.0
        } else {
            usable_nodes as f64 / n as f64
        },
    }
}

/// Node-to-node visibility between a node of `a` (the roadmap now) and a node of `b` (the
/// roadmap at the previous checkpoint): the same node sees itself, an edge present now
/// proves visibility (docs/metrics.md §1: a removed edge proves nothing), else the oracle.
fn nodes_see<V: Visibility>(
    space: &V,
    a: &Roadmap,
    n: &(u64, Vec<f64>),
    m: &(u64, Vec<f64>),
) -> bool {
    let in_a = |x: &(u64, Vec<f64>)| a.nodes.iter().any(|y| y == x);
    (n.0 == m.0 && n.1 == m.1)
        || (a.has_edge(n.0, m.0) && in_a(n) && in_a(m))
        || space.visible(&n.1, &m.1)
}

impl Roadmap {
    pub fn remove_edge(&mut self, a: u64, b: u64) {
        self.edges.remove(&(a.min(b), a.max(b)));
    }
    pub fn remove_node(&mut self, id: u64) {
        self.nodes.retain(|(n, _)| *n != id);
        self.edges.retain(|&(a, b)| a != id && b != id);
    }
}

/// `(revealing_a_to_b, trapped_a_to_b)` by brute force.
pub fn revealing_trapped<V: Visibility>(
    space: &V,
    a: &Roadmap,
    b: &Roadmap,
    x: f64,
    basis: UsableBasis,
) -> (u64, u64) {
    let ua = a.usable_nodes(x, basis);
    let ub = b.usable_nodes(x, basis);
    let sees_usable_of = |n: &(u64, Vec<f64>), map: &Roadmap, usable: &[bool]| {
        map.nodes
            .iter()
            .zip(usable)
            .any(|(m, &u)| u && nodes_see(space, a, n, m))
    };
    let mut revealing = 0;
    let mut trapped = 0;
    for (i, n) in a.nodes.iter().enumerate() {
        if ua[i] && !sees_usable_of(n, b, &ub) {
            revealing += 1;
        }
        if !sees_usable_of(n, a, &ua) && !sees_usable_of(n, b, &ub) {
            trapped += 1;
        }
    }
    (revealing, trapped)
}

/// docs/metrics.md §3b, straight from the text.
pub fn converged(history: &[(f64, f64, u64, u64)], k: usize, eps: f64, rho: f64) -> bool {
    let i = history.len(); // checkpoint i, 1-based
    if i < k + 1 {
        return false;
    }
    ((i - k + 1)..=i).all(|j| {
        let (cov, conn, rev, new) = history[j - 1];
        let (pcov, pconn, _, _) = history[j - 2];
        (cov - pcov).abs() <= eps && (conn - pconn).abs() <= eps && rev as f64 <= rho * new as f64
    })
}

/// A random boxes space of dimension `d` from a seed.
pub fn random_space(d: usize, obstacles: usize, rng: &mut impl FnMut() -> f64) -> BoxesSpace {
    let mut boxes = Vec::new();
    for _ in 0..obstacles {
        let mut lower = Vec::new();
        let mut upper = Vec::new();
        for _ in 0..d {
            let c = rng();
            let h = 0.05 + 0.25 * rng();
            lower.push((c - h).max(0.0));
            upper.push((c + h).min(1.0));
        }
        boxes.push(AlignedBox::new(lower, upper));
    }
    BoxesSpace::new(vec![0.0; d], vec![1.0; d], boxes).unwrap()
}
