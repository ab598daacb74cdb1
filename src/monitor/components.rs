//! The component layer: which nodes are connected, under insertions and removals.
//!
//! The metrics see components only through [`ComponentLayer`]. The one implementation,
//! [`Components`], is a union-find over *groups* of nodes rather than over nodes: while
//! no component has split, every node is its own group (the identity, no indirection on
//! the insert path); when a removal splits a component, the search that found the split
//! (see `split.rs`) hands over the nodes of one part, and those nodes move to one fresh
//! group that becomes the root of the new component. The groups they leave stay in the
//! old tree as plain pointers, so the other part keeps its root without being visited:
//! a split costs O(size of the part that moves), never O(component).

use serde::{Deserialize, Serialize};

/// What [`Components::rebuild`] hands its edge walk: joins the components of two nodes.
pub(crate) type Union<'a> = &'a mut dyn FnMut(u32, u32);

/// Two components joined: `absorbed` is no longer a root, `kept` is the root of both.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Merge {
    pub kept: u32,
    pub absorbed: u32,
}

/// Roots are group indices: `0..groups()`. Node arguments are node indices.
pub(crate) trait ComponentLayer {
    /// Adds a node with the next index, alone in its component.
    fn push(&mut self);
    /// The root of node `x`'s component.
    fn find(&mut self, x: u32) -> u32;
    /// Joins the components of nodes `a` and `b`; `None` when already one.
    fn union(&mut self, a: u32, b: u32) -> Option<Merge>;
    /// Number of live nodes in the component whose root is `root`.
    fn size(&self, root: u32) -> u32;
    /// Size of the largest component (0 when empty).
    fn largest(&self) -> u32;
    /// The roots of all components, in no particular order.
    fn roots(&self) -> &[u32];
    /// Number of groups (roots are below it).
    fn groups(&self) -> u32;
    /// The component with root `root` has lost its connection between `moved` (all of
    /// one part, live nodes) and the rest: `moved` becomes a component of its own, whose
    /// root is returned. O(|moved|), plus O(components) when the largest one split.
    fn split_off(&mut self, root: u32, moved: &[u32]) -> u32;
    /// Takes node `x`, alone in its component, out of the components.
    fn retire(&mut self, x: u32);
    /// Puts the retired node `x` back, alone; returns its new root.
    fn revive(&mut self, x: u32) -> u32;
    /// Builds the layer afresh for `nodes` indices (those with `dead(i)` retired) and the
    /// given edges.
    fn rebuild(&mut self, nodes: u32, dead: &dyn Fn(u32) -> bool, edges: &mut dyn FnMut(Union<'_>));
}

/// Union by size with path halving over groups: amortized O(alpha(n)) per operation.
/// The roots are kept in a list (with each root's position) so a checkpoint visits
/// components, not nodes.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub(crate) struct Components {
    parent: Vec<u32>,
    /// Live nodes under each root.
    size: Vec<u32>,
    roots: Vec<u32>,
    root_position: Vec<u32>,
    largest: u32,
    /// The group of each node; empty while that is the identity (no split yet).
    group_of: Vec<u32>,
    nodes: u32,
}

impl Components {
    #[inline]
    fn group(&self, x: u32) -> u32 {
        if self.group_of.is_empty() {
            x
        } else {
            self.group_of[x as usize]
        }
    }

    #[inline]
    fn find_group(&mut self, mut x: u32) -> u32 {
        loop {
            let p = self.parent[x as usize];
            if p == x {
                return x;
            }
            let grandparent = self.parent[p as usize];
            self.parent[x as usize] = grandparent;
            x = grandparent;
        }
    }

    /// The root of node `x`'s component, without shortening paths (for a `&self` look-up
    /// beside other borrows). Paths are short: unions are by size and `find` halves them.
    pub(crate) fn root_of(&self, x: u32) -> u32 {
        let mut g = self.group(x);
        loop {
            let p = self.parent[g as usize];
            if p == g {
                return g;
            }
            g = p;
        }
    }

    /// A new group, a root of `size` live nodes.
    fn new_root(&mut self, size: u32) -> u32 {
        let g = self.parent.len() as u32;
        self.parent.push(g);
        self.size.push(size);
        self.root_position.push(self.roots.len() as u32);
        self.roots.push(g);
        self.largest = self.largest.max(size);
        g
    }

    fn drop_root(&mut self, root: u32) {
        let at = self.root_position[root as usize] as usize;
        let last = self.roots.pop().expect("a root to drop");
        if last != root {
            self.roots[at] = last;
            self.root_position[last as usize] = at as u32;
        }
    }

    /// Leaves the identity: from now on each node names its group.
    fn materialize_groups(&mut self) {
        if self.group_of.is_empty() {
            self.group_of = (0..self.nodes).collect();
        }
    }

    fn recompute_largest(&mut self) {
        self.largest = self
            .roots
            .iter()
            .map(|&r| self.size[r as usize])
            .max()
            .unwrap_or(0);
    }

    /// Room for `additional` more nodes.
    pub(crate) fn reserve(&mut self, additional: usize) {
        use super::idmap::reserve_huge;
        reserve_huge(&mut self.parent, additional);
        reserve_huge(&mut self.size, additional);
        reserve_huge(&mut self.roots, additional);
        reserve_huge(&mut self.root_position, additional);
    }

    /// Hints the cache about a coming `find(x)`.
    #[inline]
    pub(crate) fn prefetch(&self, x: u32) {
        if self.group_of.is_empty() {
            super::idmap::prefetch(&self.parent[x as usize]);
        } else {
            super::idmap::prefetch(&self.group_of[x as usize]);
        }
    }

    /// Checks a restored layer for `n` nodes (those in `dead` retired); returns the root
    /// of every group, or what is wrong.
    pub(crate) fn validate(
        &self,
        n: usize,
        dead: &dyn Fn(u32) -> bool,
    ) -> Result<Vec<u32>, &'static str> {
        let groups = self.parent.len();
        if self.size.len() != groups || self.root_position.len() != groups {
            return Err("components: group arrays of different lengths");
        }
        if self.nodes as usize != n {
            return Err("components: node count does not match the nodes");
        }
        if self.group_of.is_empty() {
            if groups != n {
                return Err("components: groups do not match the nodes");
            }
        } else if self.group_of.len() != n || self.group_of.iter().any(|&g| g as usize >= groups) {
            return Err("components: a node's group is out of range");
        }
        if self.parent.iter().any(|&p| p as usize >= groups) {
            return Err("components: a parent is out of range");
        }
        // Roots of every group, following parents; a cycle would make `find` loop forever.
        const UNKNOWN: u32 = u32::MAX;
        let mut root_of = vec![UNKNOWN; groups];
        let mut path = Vec::new();
        for start in 0..groups {
            let mut x = start;
            while root_of[x] == UNKNOWN {
                let p = self.parent[x] as usize;
                if p == x {
                    root_of[x] = x as u32;
                    break;
                }
                path.push(x);
                if path.len() > groups {
                    return Err("components: the parents form a cycle");
                }
                x = p;
            }
            let root = root_of[x];
            for y in path.drain(..) {
                root_of[y] = root;
            }
        }
        let mut listed = vec![false; groups];
        for (k, &r) in self.roots.iter().enumerate() {
            let ok = (r as usize) < groups
                && self.parent[r as usize] == r
                && self.root_position[r as usize] as usize == k
                && !std::mem::replace(&mut listed[r as usize], true);
            if !ok {
                return Err("components: a bad root entry");
            }
        }
        let mut members = vec![0u32; groups];
        for x in 0..n as u32 {
            let root = root_of[self.group(x) as usize] as usize;
            if dead(x) {
                if listed[root] {
                    return Err("components: a removed node is still in a component");
                }
                continue;
            }
            if !listed[root] {
                return Err("components: a node's component is not in the root list");
            }
            members[root] += 1;
        }
        for g in 0..groups {
            if root_of[g] as usize == g && members[g] != self.size[g] {
                return Err("components: a size does not match its members");
            }
            if listed[g] && self.size[g] == 0 {
                return Err("components: an empty component is listed");
            }
            if root_of[g] as usize == g && !listed[g] && self.size[g] != 0 {
                return Err("components: a retired root still counts nodes");
            }
        }
        let largest = self
            .roots
            .iter()
            .map(|&r| self.size[r as usize])
            .max()
            .unwrap_or(0);
        if self.largest != largest {
            return Err("components: the largest size is wrong");
        }
        Ok(root_of)
    }
}

impl ComponentLayer for Components {
    fn push(&mut self) {
        if !self.group_of.is_empty() {
            self.group_of.push(self.parent.len() as u32);
        }
        self.new_root(1);
        self.nodes += 1;
    }

    #[inline]
    fn find(&mut self, x: u32) -> u32 {
        self.find_group(self.group(x))
    }

    #[inline]
    fn union(&mut self, a: u32, b: u32) -> Option<Merge> {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra == rb {
            return None;
        }
        let (kept, absorbed) = if self.size[ra as usize] >= self.size[rb as usize] {
            (ra, rb)
        } else {
            (rb, ra)
        };
        self.parent[absorbed as usize] = kept;
        let size = self.size[kept as usize] + self.size[absorbed as usize];
        self.size[kept as usize] = size;
        self.largest = self.largest.max(size);
        self.drop_root(absorbed);
        Some(Merge { kept, absorbed })
    }

    fn size(&self, root: u32) -> u32 {
        self.size[root as usize]
    }

    fn largest(&self) -> u32 {
        self.largest
    }

    fn roots(&self) -> &[u32] {
        &self.roots
    }

    fn groups(&self) -> u32 {
        self.parent.len() as u32
    }

    fn split_off(&mut self, root: u32, moved: &[u32]) -> u32 {
        debug_assert!(moved.iter().all(|&x| self.find(x) == root));
        let was_largest = self.size[root as usize] == self.largest;
        self.materialize_groups();
        let count = moved.len() as u32;
        self.size[root as usize] -= count;
        let new_root = self.new_root(count);
        for &x in moved {
            self.group_of[x as usize] = new_root;
        }
        if was_largest {
            self.recompute_largest();
        }
        new_root
    }

    fn retire(&mut self, x: u32) {
        let root = self.find(x);
        debug_assert_eq!(self.size[root as usize], 1);
        self.size[root as usize] = 0;
        self.drop_root(root);
        if self.largest <= 1 {
            self.largest = (!self.roots.is_empty()) as u32;
        }
    }

    fn revive(&mut self, x: u32) -> u32 {
        self.materialize_groups();
        let root = self.new_root(1);
        self.group_of[x as usize] = root;
        root
    }

    fn rebuild(
        &mut self,
        nodes: u32,
        dead: &dyn Fn(u32) -> bool,
        edges: &mut dyn FnMut(&mut dyn FnMut(u32, u32)),
    ) {
        *self = Components::default();
        for _ in 0..nodes {
            self.push();
        }
        for x in 0..nodes {
            if dead(x) {
                self.retire(x);
            }
        }
        edges(&mut |a, b| {
            self.union(a, b);
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sorted(mut v: Vec<u32>) -> Vec<u32> {
        v.sort();
        v
    }

    #[test]
    fn sizes_roots_largest() {
        let mut c = Components::default();
        for _ in 0..6 {
            c.push();
        }
        assert!(c.union(0, 1).is_some());
        assert!(c.union(2, 3).is_some());
        assert!(c.union(1, 0).is_none());
        assert!(c.union(3, 0).is_some());
        assert_eq!(c.roots().len(), 3);
        let r = c.find(2);
        assert_eq!(c.size(r), 4);
        assert_eq!(c.largest(), 4);
        assert_eq!(sorted(c.roots().to_vec()), sorted(vec![r, 4, 5]));
        c.retire(5);
        assert_eq!(c.roots().len(), 2);
        c.rebuild(3, &|x| x == 1, &mut |f| f(0, 2));
        assert_eq!((c.roots().len(), c.largest()), (1, 2));
        assert!(c.validate(3, &|x| x == 1).is_ok());
    }

    #[test]
    fn split_moves_one_part_and_keeps_the_other_root() {
        let mut c = Components::default();
        for _ in 0..5 {
            c.push();
        }
        for (a, b) in [(0, 1), (1, 2), (2, 3), (3, 4)] {
            c.union(a, b);
        }
        let root = c.find(0);
        let moved_root = c.split_off(root, &[3, 4]);
        assert_ne!(moved_root, root);
        assert_eq!([0, 1, 2].map(|x| c.find(x)), [root; 3]);
        assert_eq!([3, 4].map(|x| c.find(x)), [moved_root; 2]);
        assert_eq!((c.size(root), c.size(moved_root), c.largest()), (3, 2, 3));
        // The part that moved splits again, then everything joins up.
        let single = c.split_off(moved_root, &[4]);
        assert_eq!((c.roots().len(), c.size(single), c.largest()), (3, 1, 3));
        c.retire(4);
        assert_eq!(c.roots().len(), 2);
        let back = c.revive(4);
        assert_eq!(c.find(4), back);
        c.push(); // node 5
        c.union(5, 4);
        c.union(4, 0);
        c.union(3, 2);
        assert_eq!((c.roots().len(), c.largest()), (1, 6));
        assert!(c.validate(6, &|_| false).is_ok());
    }

    #[test]
    fn validate_names_a_bad_size() {
        let mut c = Components::default();
        c.push();
        c.push();
        c.union(0, 1);
        c.size[c.roots[0] as usize] = 3;
        assert_eq!(
            c.validate(2, &|_| false).err(),
            Some("components: a size does not match its members")
        );
    }
}
