//! What the monitor knows about node-to-node visibility, for revealing and trapped nodes.
//!
//! Visibility is static and symmetric, so a pair is asked at most once over a run. Each
//! node `n` has a watermark `w_n`: every node with index below `w_n` has been compared
//! with `n` (asked, or known visible by an edge, or known from the other side). Every
//! visible answer is written on both nodes' lists. The pair `(n, m)` is known iff
//! `m < w_n` or `n < w_m` or an edge joins them; it is visible iff an edge joins them or
//! `m` is on `n`'s list. A scan that passes a pair without asking because an edge joins
//! it writes the pair down (`through_edge`): if that edge is removed, the pair is asked
//! then, and only then (a pair asked before its edge came is known already).

use super::edges::EdgeStore;
use crate::visibility::Visibility;
use serde::{Deserialize, Serialize};

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub(crate) struct Knowledge {
    pub(crate) watermark: Vec<u32>,
    pub(crate) found: Vec<Vec<u32>>,
    /// Pairs known only through an edge that has been removed since: asked, once.
    pub(crate) reask: Vec<Vec<u32>>,
    /// Per node `n`: the nodes `n`'s scan passed without asking because an edge joined them.
    pub(crate) through_edge: Vec<Vec<u32>>,
    /// Scratch: `mark[m] == generation` iff `m` neighbours the node being scanned.
    #[serde(skip)]
    mark: Vec<u32>,
    #[serde(skip)]
    generation: u32,
}

impl Knowledge {
    pub(crate) fn grow(&mut self, nodes: usize) {
        self.watermark.resize(nodes, 0);
        self.found.resize_with(nodes, Vec::new);
        self.reask.resize_with(nodes, Vec::new);
        self.through_edge.resize_with(nodes, Vec::new);
        self.mark.resize(nodes, 0);
    }

    /// The edge (`a`, `b`) was removed: if the pair was known through it alone, it becomes
    /// a question again.
    pub(crate) fn edge_removed(&mut self, a: u32, b: u32) {
        let (ia, ib) = (a as usize, b as usize);
        if ia >= self.watermark.len() || ib >= self.watermark.len() {
            return; // never compared: the scan will ask it
        }
        let mut take = |n: usize, m: u32| match self.through_edge[n].iter().position(|&x| x == m) {
            Some(at) => {
                self.through_edge[n].swap_remove(at);
                true
            }
            None => false,
        };
        let passed = take(ia, b) | take(ib, a); // `|`: off both lists
        if passed && !self.found[ia].contains(&b) {
            self.reask[ia].push(b);
            self.reask[ib].push(a);
        }
    }

    /// Asks the pairs of `n` that lost their edge, recording the visible ones.
    fn settle_reasks<V: Visibility>(
        &mut self,
        n: u32,
        configurations: &[f64],
        dimension: usize,
        visibility: &V,
        calls: &mut u64,
    ) {
        let pending = std::mem::take(&mut self.reask[n as usize]);
        let at = |i: u32| &configurations[i as usize * dimension..(i as usize + 1) * dimension];
        for m in pending {
            let other = &mut self.reask[m as usize];
            if let Some(k) = other.iter().position(|&x| x == n) {
                other.swap_remove(k);
            }
            if self.found[n as usize].contains(&m) {
                continue;
            }
            *calls += 1;
            if visibility.visible_inside(at(n), at(m)) {
                self.found[n as usize].push(m);
                self.found[m as usize].push(n);
            }
        }
    }

    /// Whether `n` sees a node `m < end` with `target(m)`; asks the local planner only
    /// about pairs not known yet, in index order, and stops at the first visible target.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn sees<V: Visibility>(
        &mut self,
        n: u32,
        end: u32,
        target: impl Fn(u32) -> bool,
        edges: &EdgeStore,
        configurations: &[f64],
        dimension: usize,
        visibility: &V,
        calls: &mut u64,
    ) -> bool {
        if !self.reask[n as usize].is_empty() {
            self.settle_reasks(n, configurations, dimension, visibility, calls);
        }
        if edges.neighbours(n).any(&target) || self.found[n as usize].iter().any(|&m| target(m)) {
            return true;
        }
        let start = self.watermark[n as usize];
        if start >= end {
            return false;
        }
        self.generation = self.generation.wrapping_add(1);
        if self.generation == 0 {
            self.mark.iter_mut().for_each(|m| *m = 0);
            self.generation = 1;
        }
        for m in edges.neighbours(n) {
            self.mark[m as usize] = self.generation;
        }
        let at = |i: u32| &configurations[i as usize * dimension..(i as usize + 1) * dimension];
        for m in start..end {
            if m == n || n < self.watermark[m as usize] {
                continue;
            }
            if self.mark[m as usize] == self.generation {
                self.through_edge[n as usize].push(m);
                continue;
            }
            *calls += 1;
            if visibility.visible_inside(at(n), at(m)) {
                self.found[n as usize].push(m);
                self.found[m as usize].push(n);
                if target(m) {
                    self.watermark[n as usize] = m + 1;
                    return true;
                }
            }
        }
        self.watermark[n as usize] = end;
        false
    }
}
