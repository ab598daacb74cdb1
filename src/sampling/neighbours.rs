//! Nearest-neighbour search for the PRM driver: kiddo k-d trees (dimension a const
//! generic, so one tree type per dimension up to 16) and a linear scan above.

use kiddo::SquaredEuclidean;

/// A growing set of points with k-nearest and radius queries, by Euclidean distance in
/// the coordinates.
pub(crate) trait NeighbourIndex {
    fn add(&mut self, q: &[f64], id: u64);
    /// Ids of the `k` points nearest `q`, nearest first.
    fn nearest(&self, q: &[f64], k: usize) -> Vec<u64>;
    /// Ids of the points within `radius` of `q` (inclusive), in no order.
    fn within(&self, q: &[f64], radius: f64) -> Vec<u64>;
}

struct Tree<const K: usize> {
    tree: kiddo::KdTree<f64, K>,
}

impl<const K: usize> NeighbourIndex for Tree<K> {
    fn add(&mut self, q: &[f64], id: u64) {
        let point: [f64; K] = q.try_into().expect("the dimension of the index");
        // kiddo v5 cannot split a bucket of more than 32 identical points: a point equal
        // to one already there is left out (its twin answers for it).
        if self.tree.size() > 0 {
            let nearest = self.tree.nearest_one::<SquaredEuclidean>(&point);
            if nearest.distance == 0.0 {
                return;
            }
        }
        self.tree.add(&point, id);
    }

    fn nearest(&self, q: &[f64], k: usize) -> Vec<u64> {
        let point: [f64; K] = q.try_into().expect("the dimension of the index");
        if k == 0 || self.tree.size() == 0 {
            return Vec::new();
        }
        // kiddo allocates k results up front: a K far beyond the points held must not
        // become an absurd allocation.
        let k = k.min(self.tree.size() as usize);
        self.tree
            .nearest_n::<SquaredEuclidean>(&point, k)
            .into_iter()
            .map(|n| n.item)
            .collect()
    }

    fn within(&self, q: &[f64], radius: f64) -> Vec<u64> {
        let point: [f64; K] = q.try_into().expect("the dimension of the index");
        if self.tree.size() == 0 {
            return Vec::new();
        }
        self.tree
            .within_unsorted::<SquaredEuclidean>(&point, radius * radius)
            .into_iter()
            .map(|n| n.item)
            .collect()
    }
}

/// Above 16 dimensions a k-d tree prunes little: scan.
struct Linear {
    dimension: usize,
    points: Vec<f64>,
    ids: Vec<u64>,
}

impl Linear {
    fn squared_distances(&self, q: &[f64]) -> impl Iterator<Item = (f64, u64)> + '_ {
        let q = q.to_vec();
        self.points
            .chunks_exact(self.dimension)
            .zip(&self.ids)
            .map(move |(p, &id)| {
                let d: f64 = p.iter().zip(&q).map(|(a, b)| (a - b) * (a - b)).sum();
                (d, id)
            })
    }
}

impl NeighbourIndex for Linear {
    fn add(&mut self, q: &[f64], id: u64) {
        self.points.extend_from_slice(q);
        self.ids.push(id);
    }

    fn nearest(&self, q: &[f64], k: usize) -> Vec<u64> {
        let mut all: Vec<(f64, u64)> = self.squared_distances(q).collect();
        all.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        all.into_iter().take(k).map(|(_, id)| id).collect()
    }

    fn within(&self, q: &[f64], radius: f64) -> Vec<u64> {
        let r2 = radius * radius;
        self.squared_distances(q)
            .filter(|&(d, _)| d <= r2)
            .map(|(_, id)| id)
            .collect()
    }
}

/// An empty index for points of `dimension` values.
pub(crate) fn index_for(dimension: usize) -> Box<dyn NeighbourIndex + Send + Sync> {
    macro_rules! trees {
        ($($k:literal)*) => {
            match dimension {
                $($k => Box::new(Tree::<$k> { tree: kiddo::KdTree::new() }),)*
                _ => Box::new(Linear { dimension, points: Vec::new(), ids: Vec::new() }),
            }
        };
    }
    trees!(1 2 3 4 5 6 7 8 9 10 11 12 13 14 15 16)
}
