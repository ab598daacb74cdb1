//! The edge store: each edge once, under its newer endpoint.
//!
//! A planner connects the node it just added to older ones, so edges are appended to the
//! newest node's block of one flat array (CSR without a rebuild). An edge whose newer end
//! is no longer the newest node (it arrived late) goes to a hash set beside it. Duplicates
//! are found by scanning a short block, or, for long blocks, with a stamp array (the newest
//! node) or a lazily sorted block (older nodes), so all-pairs connection stays linear.
//!
//! Adjacency in both directions, which only checkpoints need, is appended at each
//! checkpoint for the edges that arrived since the previous one.

use serde::{Deserialize, Serialize};
use std::collections::HashSet;
use std::hash::{BuildHasherDefault, Hasher};

/// Blocks up to this long are scanned; longer ones use the stamp or a sorted block.
const SCAN_LIMIT: usize = 24;

/// A multiplicative hasher for keys that are already well spread (packed index pairs).
#[derive(Default, Clone, Copy)]
pub(crate) struct PairHasher(u64);

impl Hasher for PairHasher {
    fn finish(&self) -> u64 {
        self.0
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 ^ b as u64).wrapping_mul(0x100_0000_01b3);
        }
    }
    fn write_u64(&mut self, n: u64) {
        self.0 = (n ^ (n >> 29)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        self.0 ^= self.0 >> 32;
    }
}

pub(crate) type PairSet = HashSet<u64, BuildHasherDefault<PairHasher>>;

#[inline]
fn pack(lo: u32, hi: u32) -> u64 {
    (hi as u64) << 32 | lo as u64
}

#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub(crate) struct EdgeStore {
    /// Start of each node's block in `older`.
    pub(crate) start: Vec<u32>,
    /// The older endpoint of each edge, grouped by newer endpoint.
    pub(crate) older: Vec<u32>,
    /// Edges that arrived after their newer end stopped being the newest node.
    pub(crate) late: PairSet,
    pub(crate) late_list: Vec<(u32, u32)>,
    /// `stamp[lo] == hi + 1` iff edge (lo, hi) is in the block of `stamp_owner = hi`.
    pub(crate) stamp: Vec<u32>,
    pub(crate) stamp_owner: u32,
    /// Frozen blocks longer than `SCAN_LIMIT` that have been sorted for binary search.
    pub(crate) sorted: PairSet,
    /// Stored edges that have been removed (and not added again); empty in insert-only runs.
    pub(crate) removed: PairSet,
    pub(crate) count: u64,
    /// Neighbours not in a node's own block, appended by `sync_adjacency`.
    pub(crate) extra: Vec<Vec<u32>>,
    pub(crate) synced_older: usize,
    pub(crate) synced_late: usize,
    pub(crate) synced_owner: u32,
}

impl EdgeStore {
    /// Room for `nodes` more nodes and `edges` more edges.
    pub(crate) fn reserve(&mut self, nodes: usize, edges: usize) {
        super::idmap::reserve_huge(&mut self.start, nodes);
        super::idmap::reserve_huge(&mut self.older, edges);
    }

    pub(crate) fn push_node(&mut self) {
        self.start.push(self.older.len() as u32);
    }

    pub(crate) fn count(&self) -> u64 {
        self.count
    }

    pub(crate) fn node_count(&self) -> usize {
        self.start.len()
    }

    fn nodes(&self) -> u32 {
        self.start.len() as u32
    }

    fn block_end(&self, node: u32) -> usize {
        match self.start.get(node as usize + 1) {
            Some(&end) => end as usize,
            None => self.older.len(),
        }
    }

    fn block(&self, node: u32) -> &[u32] {
        &self.older[self.start[node as usize] as usize..self.block_end(node)]
    }

    /// Whether the edge (`a`, `b`), `a != b`, is present.
    pub(crate) fn contains(&mut self, a: u32, b: u32) -> bool {
        let (lo, hi) = if a < b { (a, b) } else { (b, a) };
        self.stored(lo, hi) && (self.removed.is_empty() || !self.removed.contains(&pack(lo, hi)))
    }

    /// Whether (`lo`, `hi`), `lo < hi`, is in the store (present or removed).
    fn stored(&mut self, lo: u32, hi: u32) -> bool {
        if hi + 1 == self.nodes() {
            let block = self.block(hi);
            if block.len() <= SCAN_LIMIT {
                return block.contains(&lo);
            }
            self.stamp_block(hi);
            return self.stamp[lo as usize] == hi + 1;
        }
        self.in_frozen_block(lo, hi) || self.late.contains(&pack(lo, hi))
    }

    /// Adds the edge (`a`, `b`), `a != b`, both existing; `false` when already present.
    #[inline]
    pub(crate) fn insert(&mut self, a: u32, b: u32) -> bool {
        let (lo, hi) = if a < b { (a, b) } else { (b, a) };
        if !self.removed.is_empty() && self.removed.remove(&pack(lo, hi)) {
            self.count += 1;
            return true;
        }
        if hi + 1 == self.nodes() {
            let begin = self.start[hi as usize] as usize;
            if self.older.len() - begin < SCAN_LIMIT {
                if self.older[begin..].contains(&lo) {
                    return false;
                }
            } else {
                self.stamp_block(hi);
                if self.stamp[lo as usize] == hi + 1 {
                    return false;
                }
                self.stamp[lo as usize] = hi + 1;
            }
            self.older.push(lo);
        } else {
            if self.in_frozen_block(lo, hi) || !self.late.insert(pack(lo, hi)) {
                return false;
            }
            self.late_list.push((lo, hi));
        }
        self.count += 1;
        true
    }

    /// Removes the present edge (`a`, `b`); `false` when it is not present.
    pub(crate) fn remove(&mut self, a: u32, b: u32) -> bool {
        if !self.contains(a, b) {
            return false;
        }
        self.removed.insert(pack(a.min(b), a.max(b)));
        self.count -= 1;
        true
    }

    /// Calls `f(lo, hi)` for every present edge.
    pub(crate) fn for_each(&self, mut f: impl FnMut(u32, u32)) {
        let present =
            |lo: u32, hi: u32| self.removed.is_empty() || !self.removed.contains(&pack(lo, hi));
        for hi in 0..self.nodes() {
            for &lo in self.block(hi) {
                if present(lo, hi) {
                    f(lo, hi);
                }
            }
        }
        for &(lo, hi) in &self.late_list {
            if present(lo, hi) {
                f(lo, hi);
            }
        }
    }

    fn stamp_block(&mut self, hi: u32) {
        if self.stamp_owner == hi + 1 && self.stamp.len() >= self.nodes() as usize {
            return;
        }
        self.stamp.resize(self.nodes() as usize, 0);
        let begin = self.start[hi as usize] as usize;
        for &lo in &self.older[begin..] {
            self.stamp[lo as usize] = hi + 1;
        }
        self.stamp_owner = hi + 1;
    }

    fn in_frozen_block(&mut self, lo: u32, hi: u32) -> bool {
        let (begin, end) = (self.start[hi as usize] as usize, self.block_end(hi));
        // A block half synced into the adjacency must keep its order.
        let half_synced = begin < self.synced_older && self.synced_older < end;
        if end - begin <= SCAN_LIMIT || half_synced {
            return self.older[begin..end].contains(&lo);
        }
        if self.sorted.insert(hi as u64) {
            self.older[begin..end].sort_unstable();
        }
        self.older[begin..end].binary_search(&lo).is_ok()
    }

    /// Brings the both-ways adjacency up to date with the edges added since the last call.
    pub(crate) fn sync_adjacency(&mut self) {
        let n = self.nodes() as usize;
        if self.extra.len() < n {
            self.extra.resize_with(n, Vec::new);
        }
        if self.synced_older < self.older.len() {
            let mut owner = self.synced_owner;
            while (owner as usize) < n {
                let (begin, end) = (self.start[owner as usize] as usize, self.block_end(owner));
                for at in begin.max(self.synced_older)..end {
                    let lo = self.older[at];
                    self.extra[lo as usize].push(owner);
                }
                owner += 1;
            }
            self.synced_older = self.older.len();
            self.synced_owner = (n as u32).saturating_sub(1);
        }
        for &(lo, hi) in &self.late_list[self.synced_late..] {
            self.extra[lo as usize].push(hi);
            self.extra[hi as usize].push(lo);
        }
        self.synced_late = self.late_list.len();
    }

    /// Every present neighbour of `node` (after `sync_adjacency`).
    pub(crate) fn neighbours(&self, node: u32) -> impl Iterator<Item = u32> + '_ {
        self.block(node)
            .iter()
            .chain(self.extra[node as usize].iter())
            .copied()
            .filter(move |&m| {
                self.removed.is_empty() || !self.removed.contains(&pack(node.min(m), node.max(m)))
            })
    }
}

#[cfg(test)]
mod tests {
    use super::EdgeStore;

    #[test]
    fn dedup_in_every_path() {
        let mut e = EdgeStore::default();
        for _ in 0..100 {
            e.push_node();
        }
        // The newest node, with a long block.
        for lo in 0..99 {
            assert!(e.insert(lo, 99));
        }
        for lo in 0..99 {
            assert!(!e.insert(99, lo));
            assert!(e.contains(lo, 99));
        }
        e.push_node(); // 100: node 99's block is frozen now
        assert!(!e.insert(5, 99));
        assert!(e.insert(1, 2)); // late
        assert!(!e.insert(2, 1));
        assert!(e.contains(2, 1));
        assert!(!e.contains(3, 1));
        assert_eq!(e.count(), 100);
        e.sync_adjacency();
        let mut n: Vec<u32> = e.neighbours(1).collect();
        n.sort();
        assert_eq!(n, vec![2, 99]);
        assert_eq!(e.neighbours(99).count(), 99);
        // Removal, then the same edge again.
        assert!(e.remove(99, 1));
        assert!(!e.remove(1, 99));
        assert!(!e.contains(1, 99));
        assert_eq!(e.neighbours(1).collect::<Vec<_>>(), vec![2]);
        let mut present = 0;
        e.for_each(|_, _| present += 1);
        assert_eq!((present, e.count()), (99, 99));
        assert!(e.insert(1, 99));
        assert!(!e.insert(99, 1));
        assert_eq!(e.count(), 100);
    }
}
