//! Which components each witness sees.
//!
//! Invariant: for every witness `w` and evaluated node `n`, either `w` was asked about `n`
//! or `w` already saw `n`'s component when `n` was evaluated. Components only grow, so `w`
//! sees a component iff the component's witness set has `w`. Sets are bitsets, stored one
//! 64-witness word column at a time so that columns can be evaluated on different cores.

use super::components::{ComponentLayer, Merge};
use crate::visibility::Visibility;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

const NO_SLOT: u32 = u32::MAX;

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub(crate) struct WitnessState {
    count: usize,
    dimension: usize,
    /// Flat witness configurations.
    points: Vec<f64>,
    /// Per node index (meaningful at roots): its bitset slot, or `NO_SLOT`.
    slot_of: Vec<u32>,
    /// `columns[word][slot]`: witnesses `64 word ..` seen by the slot's component.
    columns: Vec<Vec<u64>>,
    free_slots: Vec<u32>,
    /// Nodes added since the last evaluation.
    pending: Vec<u32>,
}

/// The witness figures at one read.
pub(crate) struct WitnessFigures {
    pub connectable: u64,
    pub queries: u64,
    /// Bit `w` set iff witness `w` sees a usable component.
    pub covered: Vec<u64>,
}

impl WitnessState {
    pub(crate) fn new(points: Vec<f64>, dimension: usize) -> Self {
        let count = points.len() / dimension;
        Self {
            count,
            dimension,
            points,
            columns: vec![Vec::new(); count.div_ceil(64)],
            ..Self::default()
        }
    }

    pub(crate) fn count(&self) -> usize {
        self.count
    }

    #[inline]
    pub(crate) fn push_node(&mut self, index: u32) {
        if self.count > 0 {
            self.slot_of.push(NO_SLOT);
            self.pending.push(index);
        }
    }

    /// Forgets every sighting: the nodes in `alive` are evaluated again at the next read.
    /// Used when a removal may have split components, whose sets cannot be split.
    pub(crate) fn reset(&mut self, alive: impl Iterator<Item = u32>) {
        if self.count == 0 {
            return;
        }
        self.slot_of.iter_mut().for_each(|s| *s = NO_SLOT);
        self.columns.iter_mut().for_each(Vec::clear);
        self.free_slots.clear();
        self.pending.clear();
        self.pending.extend(alive);
    }

    /// Queues an existing index (a removed node added again) for evaluation.
    pub(crate) fn revive_node(&mut self, index: u32) {
        if self.count > 0 {
            self.pending.push(index);
        }
    }

    /// Carries the absorbed component's witnesses over to the kept one.
    #[inline]
    pub(crate) fn merge(&mut self, merge: Merge) {
        if self.count == 0 {
            return;
        }
        let gone = std::mem::replace(&mut self.slot_of[merge.absorbed as usize], NO_SLOT);
        if gone == NO_SLOT {
            return;
        }
        let kept = self.slot_of[merge.kept as usize];
        if kept == NO_SLOT {
            self.slot_of[merge.kept as usize] = gone;
            return;
        }
        for column in &mut self.columns {
            column[kept as usize] |= column[gone as usize];
            column[gone as usize] = 0;
        }
        self.free_slots.push(gone);
    }

    fn slot_for(&mut self, root: u32) -> u32 {
        let slot = self.slot_of[root as usize];
        if slot != NO_SLOT {
            return slot;
        }
        let slot = match self.free_slots.pop() {
            Some(s) => s,
            None => {
                let s = self.columns.first().map_or(0, Vec::len) as u32;
                for column in &mut self.columns {
                    column.push(0);
                }
                s
            }
        };
        self.slot_of[root as usize] = slot;
        slot
    }

    /// Whether there are nodes not yet evaluated.
    pub(crate) fn has_pending(&self) -> bool {
        !self.pending.is_empty()
    }

    /// Asks every witness about the pending nodes it does not already see through their
    /// component; returns the number of visibility queries made. Nodes of one component
    /// are asked in index order, and a witness stops at the first visible one.
    pub(crate) fn evaluate<V: Visibility, C: ComponentLayer>(
        &mut self,
        components: &mut C,
        configurations: &[f64],
        node_dimension: usize,
        visibility: &V,
    ) -> u64 {
        if self.pending.is_empty() {
            return 0;
        }
        let mut by_root: Vec<(u32, u32)> = self
            .pending
            .drain(..)
            .map(|n| (components.find(n), n))
            .collect();
        by_root.sort_unstable();
        // (slot, nodes) per component.
        let mut groups: Vec<(u32, Vec<u32>)> = Vec::new();
        let mut i = 0;
        while i < by_root.len() {
            let root = by_root[i].0;
            let mut nodes = Vec::new();
            while i < by_root.len() && by_root[i].0 == root {
                nodes.push(by_root[i].1);
                i += 1;
            }
            groups.push((self.slot_for(root), nodes));
        }
        let (points, dimension, count) = (&self.points, self.dimension, self.count);
        let work = |(word, column): (usize, &mut Vec<u64>)| -> u64 {
            let in_word = (count - 64 * word).min(64);
            let all = if in_word == 64 {
                u64::MAX
            } else {
                (1u64 << in_word) - 1
            };
            let mut calls = 0u64;
            for (slot, nodes) in &groups {
                let mut seen = column[*slot as usize];
                let mut todo = all & !seen;
                while todo != 0 {
                    let bit = todo.trailing_zeros() as usize;
                    todo &= todo - 1;
                    let w = 64 * word + bit;
                    let witness = &points[w * dimension..(w + 1) * dimension];
                    for &n in nodes {
                        calls += 1;
                        let q = &configurations
                            [n as usize * node_dimension..(n as usize + 1) * node_dimension];
                        if visibility.visible(witness, q) {
                            seen |= 1 << bit;
                            break;
                        }
                    }
                }
                column[*slot as usize] = seen;
            }
            calls
        };
        let total_nodes: usize = groups.iter().map(|g| g.1.len()).sum();
        if self.columns.len() > 1 && total_nodes * count >= 4096 {
            self.columns.par_iter_mut().enumerate().map(work).sum()
        } else {
            self.columns.iter_mut().enumerate().map(work).sum()
        }
    }

    /// Coverage and connectivity counts, given which roots are usable. All nodes must be
    /// evaluated.
    pub(crate) fn figures(&self, usable_roots: impl Iterator<Item = u32>) -> WitnessFigures {
        let words = self.columns.len();
        let usable_slots: Vec<u32> = usable_roots
            .map(|r| self.slot_of[r as usize])
            .filter(|&s| s != NO_SLOT)
            .collect();
        let mut covered = vec![0u64; words];
        for &s in &usable_slots {
            for (word, column) in self.columns.iter().enumerate() {
                covered[word] |= column[s as usize];
            }
        }
        let connectable: u64 = covered.iter().map(|w| w.count_ones() as u64).sum();
        // reach[w] = union of the witness sets of the usable components w sees.
        let mut reach = vec![0u64; words * self.count];
        let mut set = vec![0u64; words];
        for &s in &usable_slots {
            for (word, column) in self.columns.iter().enumerate() {
                set[word] = column[s as usize];
            }
            for word in 0..words {
                let mut bits = set[word];
                while bits != 0 {
                    let w = 64 * word + bits.trailing_zeros() as usize;
                    bits &= bits - 1;
                    for (r, s) in reach[w * words..(w + 1) * words].iter_mut().zip(&set) {
                        *r |= s;
                    }
                }
            }
        }
        let ordered: u64 = reach.iter().map(|w| w.count_ones() as u64).sum();
        WitnessFigures {
            connectable,
            queries: (ordered - connectable) / 2,
            covered,
        }
    }
}
