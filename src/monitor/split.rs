//! Finding out whether a removed edge split its component, and into what.
//!
//! [`SplitFinder::lockstep`] searches from both ends of the removed edge at once, one node
//! expanded on each side in turn. If the searches meet, the component holds together (a
//! PRM roadmap is full of short cycles, so they usually meet within a few nodes); if one
//! side runs out first, that side is a whole part of the split, and it is the smaller
//! part up to one node's expansion: the cost is O(smaller part + its edges), whatever the
//! size of the other. [`SplitFinder::one_sided`] is the anchors' way (OMPL's LazyPRM,
//! PMPL's component tracker): search from one end until the other is found or that whole
//! side has been seen, relabelling it.

use super::edges::EdgeStore;

/// Reusable scratch for the searches: one stamp per node and two queues.
#[derive(Clone, Debug, Default)]
pub(crate) struct SplitFinder {
    stamp: Vec<u32>,
    generation: u32,
    from_a: Vec<u32>,
    from_b: Vec<u32>,
}

impl SplitFinder {
    /// Fresh stamps for one search: (side a, side b).
    fn begin(&mut self, nodes: usize) -> (u32, u32) {
        if self.stamp.len() < nodes {
            self.stamp.resize(nodes, 0);
        }
        if self.generation >= u32::MAX - 2 {
            self.stamp.iter_mut().for_each(|s| *s = 0);
            self.generation = 0;
        }
        self.generation += 2;
        self.from_a.clear();
        self.from_b.clear();
        (self.generation, self.generation + 1)
    }

    /// After the edge (`a`, `b`) left `edges` (adjacency synced): `None` when `a` and `b`
    /// are still connected, else the nodes of the smaller part (sorted).
    pub(crate) fn lockstep(&mut self, edges: &EdgeStore, a: u32, b: u32) -> Option<Vec<u32>> {
        let (mark_a, mark_b) = self.begin(edges.node_count());
        self.stamp[a as usize] = mark_a;
        self.stamp[b as usize] = mark_b;
        self.from_a.push(a);
        self.from_b.push(b);
        let (mut next_a, mut next_b) = (0, 0);
        loop {
            if next_a == self.from_a.len() {
                return Some(self.finish(true));
            }
            let u = self.from_a[next_a];
            next_a += 1;
            for v in edges.neighbours(u) {
                let s = self.stamp[v as usize];
                if s == mark_b {
                    return None;
                }
                if s != mark_a {
                    self.stamp[v as usize] = mark_a;
                    self.from_a.push(v);
                }
            }
            if next_b == self.from_b.len() {
                return Some(self.finish(false));
            }
            let u = self.from_b[next_b];
            next_b += 1;
            for v in edges.neighbours(u) {
                let s = self.stamp[v as usize];
                if s == mark_a {
                    return None;
                }
                if s != mark_b {
                    self.stamp[v as usize] = mark_b;
                    self.from_b.push(v);
                }
            }
        }
    }

    /// As [`lockstep`](Self::lockstep), searching from `a` only: `None` when `b` is
    /// reached, else the nodes of `a`'s part (sorted), however large.
    pub(crate) fn one_sided(&mut self, edges: &EdgeStore, a: u32, b: u32) -> Option<Vec<u32>> {
        let (mark, _) = self.begin(edges.node_count());
        self.stamp[a as usize] = mark;
        self.from_a.push(a);
        let mut next = 0;
        while next < self.from_a.len() {
            let u = self.from_a[next];
            next += 1;
            for v in edges.neighbours(u) {
                if v == b {
                    return None;
                }
                if self.stamp[v as usize] != mark {
                    self.stamp[v as usize] = mark;
                    self.from_a.push(v);
                }
            }
        }
        Some(self.finish(true))
    }

    fn finish(&mut self, side_a: bool) -> Vec<u32> {
        let mut part = std::mem::take(if side_a {
            &mut self.from_a
        } else {
            &mut self.from_b
        });
        part.sort_unstable();
        part
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 0-1-2 triangle with 2-3, 3-4 a tail.
    fn store(removed: (u32, u32)) -> EdgeStore {
        let mut e = EdgeStore::default();
        for _ in 0..5 {
            e.push_node();
        }
        for (a, b) in [(0, 1), (1, 2), (0, 2), (2, 3), (3, 4)] {
            e.insert(a, b);
        }
        e.sync_adjacency();
        assert!(e.remove(removed.0, removed.1));
        e
    }

    #[test]
    fn a_cycle_edge_splits_nothing() {
        let e = store((0, 1));
        let mut f = SplitFinder::default();
        assert_eq!(f.lockstep(&e, 0, 1), None);
        assert_eq!(f.one_sided(&e, 0, 1), None);
    }

    #[test]
    fn a_bridge_gives_the_smaller_part_or_the_searched_side() {
        let e = store((2, 3));
        let mut f = SplitFinder::default();
        assert_eq!(f.lockstep(&e, 2, 3), Some(vec![3, 4]));
        assert_eq!(f.lockstep(&e, 3, 2), Some(vec![3, 4]));
        assert_eq!(f.one_sided(&e, 2, 3), Some(vec![0, 1, 2]));
    }
}
