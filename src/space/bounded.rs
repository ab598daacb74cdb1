//! A local planner with bounds, as a space to draw witnesses in.

use super::StateSpace;
use crate::visibility::Visibility;

/// A local planner's bounds as a space: uniform in `lower..upper` (the draws of a
/// [`BoxesSpace`](super::BoxesSpace) with those bounds), valid where the planner sees `q`
/// from itself, Euclidean distance. What a caller who gives only a visibility callback
/// and bounds (the C ABI, the Python module) draws uniform witnesses in.
///
/// ```
/// use roadmap_monitor::Visibility;
/// use roadmap_monitor::space::{BoundedVisibility, StateSpace};
/// struct LeftHalf;
/// impl Visibility for LeftHalf {
///     fn visible(&self, p: &[f64], q: &[f64]) -> bool {
///         p[0] < 0.5 && q[0] < 0.5
///     }
/// }
/// let space = BoundedVisibility::new(&LeftHalf, &[0.0], &[1.0]);
/// assert!(space.is_valid(&[0.2]) && !space.is_valid(&[0.7]));
/// assert_eq!(space.distance(&[0.0], &[0.5]), 0.5);
/// ```
pub struct BoundedVisibility<'a, V: ?Sized> {
    visibility: &'a V,
    lower: &'a [f64],
    upper: &'a [f64],
}

impl<'a, V: Visibility + ?Sized> BoundedVisibility<'a, V> {
    /// `visibility` within `lower..upper` (one value per axis each). O(1).
    pub fn new(visibility: &'a V, lower: &'a [f64], upper: &'a [f64]) -> Self {
        Self {
            visibility,
            lower,
            upper,
        }
    }
}

impl<V: Visibility + ?Sized> Visibility for BoundedVisibility<'_, V> {
    fn visible(&self, p: &[f64], q: &[f64]) -> bool {
        self.visibility.visible_inside(p, q)
    }
}

impl<V: Visibility + ?Sized> StateSpace for BoundedVisibility<'_, V> {
    fn lower(&self) -> &[f64] {
        self.lower
    }
    fn upper(&self) -> &[f64] {
        self.upper
    }
    fn is_valid(&self, q: &[f64]) -> bool {
        self.visibility.visible_inside(q, q)
    }
    fn distance(&self, p: &[f64], q: &[f64]) -> f64 {
        super::euclidean(p, q)
    }
}
