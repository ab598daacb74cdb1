//! The component layer: which nodes are connected.
//!
//! The metrics see components only through [`ComponentLayer`], so a fully dynamic layer
//! (edge and node removal) can replace the insert-only union-find without touching them.

use serde::{Deserialize, Serialize};

/// Two components joined: `absorbed` is no longer a root, `kept` is the root of both.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Merge {
    pub kept: u32,
    pub absorbed: u32,
}

pub(crate) trait ComponentLayer {
    /// Adds a node with the next index, alone in its component.
    fn push(&mut self);
    /// The root (representative) of `x`'s component.
    fn find(&mut self, x: u32) -> u32;
    /// Joins the components of `a` and `b`; `None` when already one.
    fn union(&mut self, a: u32, b: u32) -> Option<Merge>;
    /// Size of the component whose root is `root`.
    fn size(&self, root: u32) -> u32;
    /// Size of the largest component (0 when empty).
    fn largest(&self) -> u32;
    /// The roots of all components, in no particular order.
    fn roots(&self) -> &[u32];
    /// Takes the singleton `x` out of the components (a removed node keeps its index).
    fn retire(&mut self, x: u32);
    /// Puts the retired singleton `x` back.
    fn revive(&mut self, x: u32);
    /// Builds the layer afresh for `nodes` indices and the given edges.
    fn rebuild(&mut self, nodes: u32, edges: &mut dyn FnMut(&mut dyn FnMut(u32, u32)));
}

/// Union by size with path halving: amortized O(alpha(n)) per operation. The roots are
/// kept in a list (with each root's position) so a checkpoint visits components, not nodes.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub(crate) struct UnionFind {
    pub(crate) parent: Vec<u32>,
    pub(crate) size: Vec<u32>,
    pub(crate) roots: Vec<u32>,
    pub(crate) root_position: Vec<u32>,
    pub(crate) largest: u32,
}

impl ComponentLayer for UnionFind {
    fn push(&mut self) {
        let x = self.parent.len() as u32;
        self.parent.push(x);
        self.size.push(1);
        self.root_position.push(self.roots.len() as u32);
        self.roots.push(x);
        self.largest = self.largest.max(1);
    }

    #[inline]
    fn find(&mut self, mut x: u32) -> u32 {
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
        let at = self.root_position[absorbed as usize] as usize;
        let last = self.roots.pop().expect("a root to remove");
        if last != absorbed {
            self.roots[at] = last;
            self.root_position[last as usize] = at as u32;
        }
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

    fn retire(&mut self, x: u32) {
        debug_assert!(self.parent[x as usize] == x && self.size[x as usize] == 1);
        let at = self.root_position[x as usize] as usize;
        if self.roots.get(at) != Some(&x) {
            return; // already retired
        }
        let last = self.roots.pop().expect("a root to retire");
        if last != x {
            self.roots[at] = last;
            self.root_position[last as usize] = at as u32;
        }
        self.largest = self
            .roots
            .iter()
            .map(|&r| self.size[r as usize])
            .max()
            .unwrap_or(0);
    }

    fn revive(&mut self, x: u32) {
        self.root_position[x as usize] = self.roots.len() as u32;
        self.roots.push(x);
        self.largest = self.largest.max(1);
    }

    fn rebuild(&mut self, nodes: u32, edges: &mut dyn FnMut(&mut dyn FnMut(u32, u32))) {
        *self = UnionFind::default();
        for _ in 0..nodes {
            self.push();
        }
        edges(&mut |a, b| {
            self.union(a, b);
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_roots_largest() {
        let mut uf = UnionFind::default();
        for _ in 0..6 {
            uf.push();
        }
        assert!(uf.union(0, 1).is_some());
        assert!(uf.union(2, 3).is_some());
        assert!(uf.union(1, 0).is_none());
        assert!(uf.union(3, 0).is_some());
        assert_eq!(uf.roots().len(), 3);
        let r = uf.find(2);
        assert_eq!(uf.size(r), 4);
        assert_eq!(uf.largest(), 4);
        let mut roots = uf.roots().to_vec();
        roots.sort();
        assert_eq!(roots, {
            let mut v = vec![r, 4, 5];
            v.sort();
            v
        });
        uf.retire(5);
        assert_eq!(uf.roots().len(), 2);
        uf.rebuild(3, &mut |f| f(0, 2));
        assert_eq!((uf.roots().len(), uf.largest()), (2, 2));
    }
}

impl UnionFind {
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
        super::idmap::prefetch(&self.parent[x as usize]);
    }
}
