//! Built-in configuration spaces.
//!
//! [`BoxesSpace`] is the reference space of docs/metrics.md §4: exact, so that every metric can be
//! checked by brute force. Robots among real obstacles live in the `scene` module.

mod boxes;
mod truth;

pub use boxes::{AlignedBox, BoxesSpace};
pub use truth::{FreeSpaceComponents, MAX_CELLS, TooManyCells};

use crate::visibility::Visibility;

/// A configuration space as a sampling-based planner sees it: bounds to sample in, a
/// validity checker (OMPL's `StateValidityChecker`), a distance, interpolation, and the
/// local planner it inherits from [`Visibility`] (OMPL's `MotionValidator`).
///
/// Implemented by [`BoxesSpace`] and by the robot scenes of the `scene` feature; the
/// samplers and the PRM driver are written against it.
///
/// # Example
///
/// ```
/// use roadmap_monitor::space::{BoxesSpace, StateSpace};
///
/// let s = BoxesSpace::unit(2);
/// let mut mid = [0.0; 2];
/// s.interpolate(&[0.0, 0.0], &[1.0, 1.0], 0.5, &mut mid);
/// assert_eq!(mid, [0.5, 0.5]);
/// assert!(s.is_valid(&mid));
/// assert!((s.distance(&[0.0, 0.0], &[1.0, 0.0]) - 1.0).abs() < 1e-12);
/// ```
pub trait StateSpace: Visibility {
    /// Number of values in a configuration.
    fn state_dimension(&self) -> usize;

    /// Lower sampling bound of each value.
    fn lower(&self) -> &[f64];

    /// Upper sampling bound of each value.
    fn upper(&self) -> &[f64];

    /// Whether `q` is a valid configuration (in C-free). One call is one validity check
    /// (the paper's collision detection call).
    fn is_valid(&self, q: &[f64]) -> bool;

    /// The distance between two configurations.
    fn distance(&self, p: &[f64], q: &[f64]) -> f64;

    /// Writes the configuration at fraction `t` in [0, 1] of the way from `p` to `q`
    /// along the local planner's path into `out`.
    fn interpolate(&self, p: &[f64], q: &[f64], t: f64, out: &mut [f64]) {
        for i in 0..out.len() {
            out[i] = p[i] + t * (q[i] - p[i]);
        }
    }

    /// Clearance of `q`: the distance from the robot to the nearest obstacle, negative
    /// (a penetration depth) or zero when colliding. `None` when the space cannot tell.
    fn clearance(&self, q: &[f64]) -> Option<f64> {
        let _ = q;
        None
    }
}

impl StateSpace for BoxesSpace {
    fn state_dimension(&self) -> usize {
        self.dimension()
    }
    fn lower(&self) -> &[f64] {
        &self.bounds().lower
    }
    fn upper(&self) -> &[f64] {
        &self.bounds().upper
    }
    fn is_valid(&self, q: &[f64]) -> bool {
        self.is_free(q)
    }
    fn distance(&self, p: &[f64], q: &[f64]) -> f64 {
        p.iter()
            .zip(q)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
            .sqrt()
    }
    fn clearance(&self, q: &[f64]) -> Option<f64> {
        Some(self.signed_clearance(q))
    }
}

mod load;
pub use load::{
    LoadSceneError, LoadedScene, builtin_scene_json, builtin_scene_names, load_scene, parse_scene,
};
