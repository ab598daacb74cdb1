//! The exact connected components of the free space of a [`BoxesSpace`], the ground
//! truth that verdicts are judged by.

use super::BoxesSpace;

/// The most cells [`BoxesSpace::free_space_components`] decomposes into.
pub const MAX_CELLS: usize = 64 << 20;

/// The connected components of the free space of a [`BoxesSpace`], by a cell
/// decomposition on the grid of the obstacles' coordinates.
///
/// Along each axis, the bounds and every obstacle face inside them cut the box into open
/// intervals; their products are cells. Every obstacle is a union of closed cells, so a
/// cell is wholly free or wholly blocked, and two free cells that share a face are joined
/// exactly when the face is free (a wall of zero thickness can close it). Points on the
/// grid's hyperplanes form a set of measure zero: a uniform witness lies there with
/// probability zero, and such a point is given the component of a free cell it touches.
///
/// ```
/// use roadmap_monitor::space::{AlignedBox, BoxesSpace};
/// // A wall across the square: two components.
/// let s = BoxesSpace::new(vec![0.0, 0.0], vec![1.0, 1.0],
///     vec![AlignedBox::new(vec![0.45, 0.0], vec![0.55, 1.0])])?;
/// let free = s.free_space_components().unwrap();
/// assert_eq!(free.count(), 2);
/// assert_ne!(free.component_of(&[0.1, 0.5]), free.component_of(&[0.9, 0.5]));
/// assert_eq!(free.component_of(&[0.5, 0.5]), None); // inside the wall
/// // Two witnesses on each side: 2 of the 6 pairs are connectable.
/// let w = [vec![0.1, 0.1], vec![0.2, 0.2], vec![0.8, 0.8], vec![0.9, 0.9]];
/// assert!((free.connectivity(&w) - 2.0 / 6.0).abs() < 1e-12);
/// # Ok::<(), roadmap_monitor::SceneError>(())
/// ```
#[derive(Clone, Debug)]
pub struct FreeSpaceComponents {
    /// Per axis, the sorted cut coordinates (bounds included).
    cuts: Vec<Vec<f64>>,
    /// Per cell (row-major, the last axis fastest), its component, or `BLOCKED`.
    label: Vec<u32>,
    count: usize,
}

const BLOCKED: u32 = u32::MAX;

/// Why the free space was not decomposed: it would take more than [`MAX_CELLS`] cells.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct TooManyCells {
    /// The number of cells the grid would have (saturated).
    pub cells: usize,
}

impl std::fmt::Display for TooManyCells {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "the free space would need {} cells, more than {MAX_CELLS}",
            self.cells
        )
    }
}

impl std::error::Error for TooManyCells {}

impl BoxesSpace {
    /// The exact connected components of the free space ([`FreeSpaceComponents`]).
    ///
    /// Cost: O(cells x (d + obstacles)) time and O(cells) memory, where `cells` is the
    /// product over the axes of the number of distinct obstacle coordinates inside the
    /// bounds, plus one.
    ///
    /// # Errors
    ///
    /// [`TooManyCells`] when that product exceeds [`MAX_CELLS`].
    pub fn free_space_components(&self) -> Result<FreeSpaceComponents, TooManyCells> {
        let d = self.dimension();
        let bounds = self.bounds();
        let cuts: Vec<Vec<f64>> = (0..d)
            .map(|k| {
                let (lo, hi) = (bounds.lower[k], bounds.upper[k]);
                let mut c = vec![lo, hi];
                for o in self.obstacles() {
                    for x in [o.lower[k], o.upper[k]] {
                        if x > lo && x < hi {
                            c.push(x);
                        }
                    }
                }
                c.sort_by(f64::total_cmp);
                c.dedup();
                c
            })
            .collect();
        let sizes: Vec<usize> = cuts
            .iter()
            .map(|c| c.len().saturating_sub(1).max(1))
            .collect();
        let cells = sizes.iter().try_fold(1usize, |acc, &s| acc.checked_mul(s));
        let cells = match cells {
            Some(n) if n <= MAX_CELLS => n,
            other => {
                return Err(TooManyCells {
                    cells: other.unwrap_or(usize::MAX),
                });
            }
        };
        let strides: Vec<usize> = (0..d)
            .map(|k| sizes[k + 1..].iter().product::<usize>())
            .collect();
        let mut point = vec![0.0; d];
        let mut index = vec![0usize; d];
        let cell_point = |cell: usize, index: &mut [usize], point: &mut [f64]| {
            for k in 0..d {
                index[k] = (cell / strides[k]) % sizes[k];
                let c = &cuts[k];
                point[k] = if c.len() >= 2 {
                    0.5 * (c[index[k]] + c[index[k] + 1])
                } else {
                    c[0]
                };
            }
        };
        let blocked = |q: &[f64]| self.obstacles().iter().any(|o| o.contains(q));
        let mut parent: Vec<u32> = vec![BLOCKED; cells];
        for (cell, p) in parent.iter_mut().enumerate() {
            cell_point(cell, &mut index, &mut point);
            if !blocked(&point) {
                *p = cell as u32;
            }
        }
        fn find(parent: &mut [u32], mut x: u32) -> u32 {
            while parent[x as usize] != x {
                let up = parent[parent[x as usize] as usize];
                parent[x as usize] = up;
                x = up;
            }
            x
        }
        for cell in 0..cells {
            if parent[cell] == BLOCKED {
                continue;
            }
            cell_point(cell, &mut index, &mut point);
            for k in 0..d {
                if index[k] + 1 >= sizes[k] {
                    continue;
                }
                let next = cell + strides[k];
                if parent[next] == BLOCKED {
                    continue;
                }
                // The shared face is free unless a wall of zero thickness lies on it.
                let centre = point[k];
                point[k] = cuts[k][index[k] + 1];
                let open = !blocked(&point);
                point[k] = centre;
                if open {
                    let (a, b) = (
                        find(&mut parent, cell as u32),
                        find(&mut parent, next as u32),
                    );
                    if a != b {
                        parent[a.max(b) as usize] = a.min(b);
                    }
                }
            }
        }
        let mut label = vec![BLOCKED; cells];
        let mut names: std::collections::HashMap<u32, u32> = std::collections::HashMap::new();
        for cell in 0..cells {
            if parent[cell] != BLOCKED {
                let root = find(&mut parent, cell as u32);
                let next = names.len() as u32;
                label[cell] = *names.entry(root).or_insert(next);
            }
        }
        Ok(FreeSpaceComponents {
            cuts,
            label,
            count: names.len(),
        })
    }
}

impl FreeSpaceComponents {
    /// The number of connected components of the free space.
    pub fn count(&self) -> usize {
        self.count
    }

    /// The component of a configuration, or `None` when it is outside the bounds, of the
    /// wrong dimension, or blocked. O(d log obstacles + 2^t) for a point on `t` cut
    /// planes.
    pub fn component_of(&self, q: &[f64]) -> Option<u32> {
        let d = self.cuts.len();
        if q.len() != d {
            return None;
        }
        let mut choices: Vec<[usize; 2]> = Vec::with_capacity(d);
        for (k, &x) in q.iter().enumerate() {
            let c = &self.cuts[k];
            if !(x >= c[0] && x <= c[c.len() - 1]) {
                return None;
            }
            let cells = c.len().saturating_sub(1).max(1);
            let j = c
                .partition_point(|&v| v <= x)
                .saturating_sub(1)
                .min(cells - 1);
            // On a cut plane the point touches the cells on both sides.
            let other = if x == c[j] && j > 0 { j - 1 } else { j };
            choices.push([j, other]);
        }
        let sizes: Vec<usize> = self
            .cuts
            .iter()
            .map(|c| c.len().saturating_sub(1).max(1))
            .collect();
        let ties: Vec<usize> = (0..d).filter(|&k| choices[k][0] != choices[k][1]).collect();
        for pick in 0..(1usize << ties.len().min(20)) {
            let mut cell = 0usize;
            for k in 0..d {
                let side = ties
                    .iter()
                    .position(|&t| t == k)
                    .map_or(0, |bit| (pick >> bit) & 1);
                cell = cell * sizes[k] + choices[k][side];
            }
            if self.label[cell] != BLOCKED {
                return Some(self.label[cell]);
            }
        }
        None
    }

    /// The true connectable fraction of a witness set: unordered pairs of distinct
    /// witnesses in one same free component, over all `W (W - 1) / 2` pairs (0 when
    /// `W < 2`). Witnesses that are blocked or outside the bounds are in no component.
    pub fn connectivity(&self, witnesses: &[Vec<f64>]) -> f64 {
        let w = witnesses.len() as f64;
        if witnesses.len() < 2 {
            return 0.0;
        }
        let mut per = vec![0u64; self.count];
        for q in witnesses {
            if let Some(c) = self.component_of(q) {
                per[c as usize] += 1;
            }
        }
        let pairs: u64 = per.iter().map(|&n| n * n.saturating_sub(1) / 2).sum();
        pairs as f64 / (w * (w - 1.0) / 2.0)
    }
}
