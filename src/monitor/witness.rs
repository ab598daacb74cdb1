//! Which components each witness sees.
//!
//! Facts and sets. Visibility never changes, so what was asked is kept as facts: per node,
//! which witnesses were asked about it (`asked`) and which of those see it (`seen`), and
//! per witness the nodes found to see it (`backers`). A pair is never asked twice. Each
//! component (at its root) has a witness set; the invariants are
//!
//! 1. `w` is in the set of `C` iff some live node of `C` is a backer of `w`;
//! 2. for every evaluated node `n` of `C` and witness `w`, `w` was asked about `n` or `w`
//!    is in the set of `C`.
//!
//! So `w` sees `C` iff `w` is in its set. A merge takes the union of the two sets (both
//! invariants survive). A split recomputes the two parts' sets from the backers they
//! contain; a witness that loses its last backer in a part is asked about that part's
//! nodes it was never asked about, until one sees it (invariant 2 again).
//!
//! Sets and facts are bitsets stored one 64-witness word column at a time, so that
//! columns can be evaluated on different cores.

use super::components::{ComponentLayer, Merge};
use crate::visibility::Visibility;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

pub(crate) const NO_SLOT: u32 = u32::MAX;

/// Everything about witnesses `64 word .. 64 word + 64`.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub(crate) struct Column {
    /// Per slot: the witnesses the slot's component sees.
    sets: Vec<u64>,
    /// Per node: the witnesses asked about it.
    asked: Vec<u64>,
    /// Per node: the witnesses that see it (a subset of `asked`).
    seen: Vec<u64>,
    /// Per witness: the nodes that see it (removed ones included: they are facts).
    backers: Vec<Vec<u32>>,
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub(crate) struct WitnessState {
    count: usize,
    dimension: usize,
    /// Flat witness configurations.
    points: Vec<f64>,
    /// Per group (meaningful at roots): its bitset slot, or `NO_SLOT`.
    slot_of: Vec<u32>,
    columns: Vec<Column>,
    slots: u32,
    free_slots: Vec<u32>,
    /// Nodes added since the last evaluation.
    pending: Vec<u32>,
}

/// The witness figures at one read.
pub(crate) struct WitnessFigures {
    pub connectable: u64,
    pub queries: u64,
    /// The sum over witnesses of `d (d - 1)`, `d` the witnesses sharing a usable
    /// component with it (for the connectivity interval).
    pub partner_pairs: u64,
    /// Bit `w` set iff witness `w` sees a usable component.
    pub covered: Vec<u64>,
}

/// Where the questions of one call go: the witness points, the nodes' configurations and
/// the local planner.
pub(crate) struct Oracle<'a, V> {
    pub configurations: &'a [f64],
    pub dimension: usize,
    pub visibility: &'a V,
}

/// Asks witnesses `todo` of `column` about `nodes` (in order) for the component in
/// `slot`, skipping pairs asked before; a witness stops at the first node that sees it.
fn ask<V: Visibility>(
    column: &mut Column,
    word: usize,
    points: &[f64],
    slot: u32,
    todo: u64,
    nodes: &[u32],
    oracle: &Oracle<'_, V>,
) -> u64 {
    let (mut todo, mut calls) = (todo, 0u64);
    let d = oracle.dimension;
    while todo != 0 {
        let bit = todo.trailing_zeros() as usize;
        todo &= todo - 1;
        let mask = 1u64 << bit;
        let w = 64 * word + bit;
        let witness = &points[w * d..(w + 1) * d];
        for &n in nodes {
            let asked = &mut column.asked[n as usize];
            if *asked & mask != 0 {
                continue;
            }
            *asked |= mask;
            calls += 1;
            let q = &oracle.configurations[n as usize * d..(n as usize + 1) * d];
            if oracle.visibility.visible_inside(witness, q) {
                column.seen[n as usize] |= mask;
                column.backers[bit].push(n);
                column.sets[slot as usize] |= mask;
                break;
            }
        }
    }
    calls
}

impl WitnessState {
    pub(crate) fn new(points: Vec<f64>, dimension: usize) -> Self {
        let count = points.len() / dimension;
        let columns = (0..count.div_ceil(64))
            .map(|word| Column {
                backers: vec![Vec::new(); (count - 64 * word).min(64)],
                ..Column::default()
            })
            .collect();
        Self {
            count,
            dimension,
            points,
            columns,
            ..Self::default()
        }
    }

    pub(crate) fn count(&self) -> usize {
        self.count
    }

    /// All witnesses of word `word`.
    fn all(&self, word: usize) -> u64 {
        let in_word = (self.count - 64 * word).min(64);
        if in_word == 64 {
            u64::MAX
        } else {
            (1u64 << in_word) - 1
        }
    }

    #[inline]
    pub(crate) fn push_node(&mut self, index: u32) {
        if self.count > 0 {
            self.slot_of.push(NO_SLOT);
            for column in &mut self.columns {
                column.asked.push(0);
                column.seen.push(0);
            }
            self.pending.push(index);
        }
    }

    /// Room for slots of `groups` groups.
    pub(crate) fn fit(&mut self, groups: u32) {
        if self.count > 0 && self.slot_of.len() < groups as usize {
            self.slot_of.resize(groups as usize, NO_SLOT);
        }
    }

    /// Node `x` is being removed: it need not be evaluated.
    pub(crate) fn forget_pending(&mut self, x: u32) {
        self.pending.retain(|&p| p != x);
    }

    /// The component under `root` (a removed node, alone) is gone: its set is dropped.
    pub(crate) fn retire(&mut self, root: u32) {
        if self.count == 0 {
            return;
        }
        let slot = std::mem::replace(&mut self.slot_of[root as usize], NO_SLOT);
        if slot != NO_SLOT {
            for column in &mut self.columns {
                column.sets[slot as usize] = 0;
            }
            self.free_slots.push(slot);
        }
    }

    /// The removed node `x` is back, alone under `root`: it sees what it was found to see,
    /// and is asked about the rest at the next evaluation.
    pub(crate) fn revive(&mut self, x: u32, root: u32) {
        if self.count == 0 {
            return;
        }
        self.fit(root + 1);
        let slot = self.slot_for(root);
        for column in &mut self.columns {
            column.sets[slot as usize] = column.seen[x as usize];
        }
        self.pending.push(x);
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
            column.sets[kept as usize] |= column.sets[gone as usize];
            column.sets[gone as usize] = 0;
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
                self.slots += 1;
                for column in &mut self.columns {
                    column.sets.push(0);
                }
                self.slots - 1
            }
        };
        self.slot_of[root as usize] = slot;
        slot
    }

    /// Whether there are nodes not yet evaluated.
    pub(crate) fn has_pending(&self) -> bool {
        !self.pending.is_empty()
    }

    /// Runs `work(word, column)` over all columns, on both cores when `size` is large.
    fn each_column(
        &mut self,
        size: usize,
        work: impl Fn(usize, &mut Column, &[f64]) -> u64 + Sync + Send,
    ) -> u64 {
        let points = &self.points;
        if self.columns.len() > 1 && size >= 4096 {
            self.columns
                .par_iter_mut()
                .enumerate()
                .map(|(word, column)| work(word, column, points))
                .sum()
        } else {
            self.columns
                .iter_mut()
                .enumerate()
                .map(|(word, column)| work(word, column, points))
                .sum()
        }
    }

    /// Asks every witness about the pending nodes it does not already see through their
    /// component; returns the number of visibility queries made. Nodes of one component
    /// are asked in index order, and a witness stops at the first visible one.
    pub(crate) fn evaluate<V: Visibility, C: ComponentLayer>(
        &mut self,
        components: &mut C,
        oracle: &Oracle<'_, V>,
    ) -> u64 {
        if self.pending.is_empty() {
            return 0;
        }
        self.fit(components.groups());
        let mut by_root: Vec<(u32, u32)> = self
            .pending
            .drain(..)
            .map(|n| (components.find(n), n))
            .collect();
        by_root.sort_unstable();
        // (slot, nodes) per component.
        let mut groups: Vec<(u32, Vec<u32>)> = Vec::new();
        for chunk in by_root.chunk_by(|x, y| x.0 == y.0) {
            let nodes = chunk.iter().map(|&(_, n)| n).collect();
            groups.push((self.slot_for(chunk[0].0), nodes));
        }
        let full: Vec<u64> = (0..self.columns.len()).map(|w| self.all(w)).collect();
        let size = by_root.len() * self.count;
        self.each_column(size, |word, column, points| {
            let mut calls = 0;
            for (slot, nodes) in &groups {
                let todo = full[word] & !column.sets[*slot as usize];
                calls += ask(column, word, points, *slot, todo, nodes, oracle);
            }
            calls
        })
    }

    /// The component under `kept` lost its connection between `moved` (sorted, now under
    /// `moved_root`) and the rest: both parts get the sets their backers give, and a
    /// witness that lost its last backer in a part is asked about that part's nodes
    /// (`rest` lists the other part's, in order, only then). All nodes must be evaluated.
    /// Returns the queries made.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn split<V: Visibility, C: ComponentLayer>(
        &mut self,
        kept: u32,
        moved_root: u32,
        moved: &[u32],
        dead: &dyn Fn(u32) -> bool,
        components: &mut C,
        rest: impl FnOnce(&mut C) -> Vec<u32>,
        oracle: &Oracle<'_, V>,
    ) -> u64 {
        if self.count == 0 {
            return 0;
        }
        debug_assert!(self.pending.is_empty());
        self.fit(components.groups());
        let new = self.slot_for(moved_root);
        let old = self.slot_of[kept as usize];
        if old == NO_SLOT {
            return 0; // the component saw no witness: neither part does
        }
        // A node being removed still has its edges for a while: it backs nothing.
        let moved: Vec<u32> = moved.iter().copied().filter(|&n| !dead(n)).collect();
        let words = self.columns.len();
        let (mut lost_moved, mut lost_rest) = (vec![0u64; words], vec![0u64; words]);
        for (word, column) in self.columns.iter_mut().enumerate() {
            let before = column.sets[old as usize];
            let backed_moved = moved
                .iter()
                .fold(0u64, |acc, &n| acc | column.seen[n as usize])
                & before;
            let mut backed_rest = 0u64;
            let mut bits = before;
            while bits != 0 {
                let bit = bits.trailing_zeros() as usize;
                bits &= bits - 1;
                let backers = &mut column.backers[bit];
                let mut backs_rest = |b: u32| !dead(b) && components.find(b) == kept;
                if let Some(at) = backers.iter().position(|&b| backs_rest(b)) {
                    backers.swap(0, at); // likely the one to ask about next time
                    backed_rest |= 1 << bit;
                }
            }
            column.sets[new as usize] = backed_moved;
            column.sets[old as usize] = backed_rest;
            lost_moved[word] = before & !backed_moved;
            lost_rest[word] = before & !backed_rest;
        }
        let mut calls = self.ask_over(new, &lost_moved, &moved, oracle);
        if lost_rest.iter().any(|&w| w != 0) {
            let mut nodes = rest(components);
            nodes.retain(|&n| !dead(n));
            calls += self.ask_over(old, &lost_rest, &nodes, oracle);
        }
        calls
    }

    /// Asks witnesses `lost` (one word per column) about `nodes` for the component in
    /// `slot`.
    fn ask_over<V: Visibility>(
        &mut self,
        slot: u32,
        lost: &[u64],
        nodes: &[u32],
        oracle: &Oracle<'_, V>,
    ) -> u64 {
        let lost_count: usize = lost.iter().map(|w| w.count_ones() as usize).sum();
        if lost_count == 0 {
            return 0;
        }
        self.each_column(lost_count * nodes.len(), |word, column, points| {
            ask(column, word, points, slot, lost[word], nodes, oracle)
        })
    }

    /// The components were rebuilt from scratch (removals only: every new component lies
    /// inside one old one). `old_slot[n]` is the slot of node `n`'s old component
    /// (`NO_SLOT` for removed nodes). Each new component gets the set its backers give,
    /// and the witnesses its old component saw but its backers do not are asked about its
    /// nodes. All nodes must be evaluated. Returns the queries made.
    pub(crate) fn regroup<V: Visibility, C: ComponentLayer>(
        &mut self,
        old_slot: &[u32],
        dead: &dyn Fn(u32) -> bool,
        components: &mut C,
        oracle: &Oracle<'_, V>,
    ) -> u64 {
        if self.count == 0 {
            return 0;
        }
        debug_assert!(self.pending.is_empty());
        let old_sets: Vec<Vec<u64>> = self
            .columns
            .iter_mut()
            .map(|c| std::mem::take(&mut c.sets))
            .collect();
        self.slot_of.clear();
        self.fit(components.groups());
        self.free_slots.clear();
        self.slots = 0;
        let mut by_root: Vec<(u32, u32)> = (0..old_slot.len() as u32)
            .filter(|&n| !dead(n))
            .map(|n| (components.find(n), n))
            .collect();
        by_root.sort_unstable();
        let mut calls = 0;
        let mut lost = vec![0u64; self.columns.len()];
        for chunk in by_root.chunk_by(|x, y| x.0 == y.0) {
            let nodes: Vec<u32> = chunk.iter().map(|&(_, n)| n).collect();
            let before_slot = old_slot[nodes[0] as usize];
            let slot = self.slot_for(chunk[0].0);
            for (word, column) in self.columns.iter_mut().enumerate() {
                let before = old_sets[word]
                    .get(before_slot as usize)
                    .copied()
                    .unwrap_or(0);
                let backed = nodes
                    .iter()
                    .fold(0u64, |acc, &n| acc | column.seen[n as usize])
                    & before;
                column.sets[slot as usize] = backed;
                lost[word] = before & !backed;
            }
            calls += self.ask_over(slot, &lost, &nodes, oracle);
        }
        calls
    }

    /// The slot of every node's component, for [`regroup`](Self::regroup).
    pub(crate) fn slots_of_nodes<C: ComponentLayer>(
        &self,
        nodes: u32,
        dead: &dyn Fn(u32) -> bool,
        components: &mut C,
    ) -> Vec<u32> {
        if self.count == 0 {
            return Vec::new();
        }
        (0..nodes)
            .map(|n| {
                if dead(n) {
                    NO_SLOT
                } else {
                    self.slot_of[components.find(n) as usize]
                }
            })
            .collect()
    }

    /// Witnesses that see no node of the roadmap at all, usable or not, given every root.
    /// All nodes must be evaluated. O(roots + slots x W / 64).
    pub(crate) fn unreached(&self, roots: impl Iterator<Item = u32>) -> u64 {
        if self.count == 0 {
            return 0;
        }
        let mut reached = vec![0u64; self.columns.len()];
        for slot in roots
            .map(|r| self.slot_of[r as usize])
            .filter(|&s| s != NO_SLOT)
        {
            for (word, column) in self.columns.iter().enumerate() {
                reached[word] |= column.sets[slot as usize];
            }
        }
        let reached: u64 = reached.iter().map(|w| w.count_ones() as u64).sum();
        self.count as u64 - reached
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
                covered[word] |= column.sets[s as usize];
            }
        }
        let connectable: u64 = covered.iter().map(|w| w.count_ones() as u64).sum();
        // Per covered witness, its reach: the union of the witness sets of the usable
        // components it sees, one row at a time (memory O(W / 64), not O(W^2 / 64)).
        let sets: Vec<Vec<u64>> = usable_slots
            .iter()
            .map(|&s| self.columns.iter().map(|c| c.sets[s as usize]).collect())
            .collect();
        let sizes: Vec<u64> = sets
            .iter()
            .map(|set| set.iter().map(|w| w.count_ones() as u64).sum())
            .collect();
        let mut row = vec![0u64; words];
        let mut seen: Vec<usize> = Vec::new();
        let (mut ordered, mut partner_pairs) = (0u64, 0u64);
        for w in (0..self.count).filter(|&w| covered[w / 64] >> (w % 64) & 1 == 1) {
            seen.clear();
            seen.extend((0..sets.len()).filter(|&i| sets[i][w / 64] >> (w % 64) & 1 == 1));
            // The reach holds the witness itself and its `reach - 1` partners; a witness
            // that sees one usable component reaches exactly that component's witnesses.
            let reach = if let [only] = seen[..] {
                sizes[only]
            } else {
                row.fill(0);
                for &i in &seen {
                    row.iter_mut().zip(&sets[i]).for_each(|(r, s)| *r |= s);
                }
                row.iter().map(|w| w.count_ones() as u64).sum()
            };
            ordered += reach;
            partner_pairs += (reach - 1) * reach.saturating_sub(2);
        }
        WitnessFigures {
            connectable,
            queries: (ordered - connectable) / 2,
            partner_pairs,
            covered,
        }
    }

    /// Checks a restored state against its config, `n` nodes and the root of every group.
    pub(crate) fn validate(
        &self,
        config: &crate::MonitorConfig,
        n: usize,
        root_of: &[u32],
    ) -> Result<(), &'static str> {
        let count = config.witness_count();
        if self.count != count
            || self.dimension != config.dimension()
            || !self.points.iter().eq(config.witnesses().flatten())
        {
            return Err("witnesses: do not match the config");
        }
        if count == 0 {
            let empty = self.slot_of.is_empty() && self.pending.is_empty();
            return if empty && self.columns.is_empty() {
                Ok(())
            } else {
                Err("witnesses: state without witnesses")
            };
        }
        if self.slot_of.len() != root_of.len() {
            return Err("witnesses: slots do not match the groups");
        }
        if self.pending.iter().any(|&i| i as usize >= n) {
            return Err("witnesses: a pending node is out of range");
        }
        if self.columns.len() != count.div_ceil(64) {
            return Err("witnesses: column count does not match the witnesses");
        }
        let slots = self.slots as usize;
        for (word, column) in self.columns.iter().enumerate() {
            let all = self.all(word);
            if column.sets.len() != slots || column.asked.len() != n || column.seen.len() != n {
                return Err("witnesses: a column does not match the slots or nodes");
            }
            let stray = column
                .sets
                .iter()
                .chain(&column.asked)
                .any(|b| b & !all != 0);
            if stray
                || column
                    .seen
                    .iter()
                    .zip(&column.asked)
                    .any(|(s, a)| s & !a != 0)
            {
                return Err("witnesses: bits set past the last witness or never asked");
            }
            if column.backers.len() != all.count_ones() as usize
                || column.backers.iter().flatten().any(|&b| b as usize >= n)
            {
                return Err("witnesses: a backer is out of range");
            }
        }
        let mut owner = vec![false; slots];
        for (g, &slot) in self.slot_of.iter().enumerate() {
            if slot == NO_SLOT {
                continue;
            }
            if root_of[g] as usize != g {
                return Err("witnesses: a group that is no root holds a slot");
            }
            if slot as usize >= slots || std::mem::replace(&mut owner[slot as usize], true) {
                return Err("witnesses: a slot is out of range or shared");
            }
        }
        for &slot in &self.free_slots {
            if slot as usize >= slots || std::mem::replace(&mut owner[slot as usize], true) {
                return Err("witnesses: a free slot is out of range or in use");
            }
        }
        Ok(())
    }
}
