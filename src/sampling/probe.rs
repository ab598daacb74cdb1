//! The counting view of a space that every sampler works through.

use super::method::SampleCounts;
use crate::space::StateSpace;
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

/// A sampler's view of its space during one call: counts every validity check and
/// clearance query, draws from the call's rng, and offers the small geometric moves the
/// samplers share (the space's uniform draw, Gaussian and directional offsets scaled per axis
/// by the extent of the bounds).
pub struct Probe<'p, S: ?Sized> {
    pub(super) space: &'p S,
    pub(super) rng: &'p mut ChaCha8Rng,
    pub(super) counts: &'p mut SampleCounts,
    /// Extent `upper - lower` of each axis: offsets are drawn in units of it.
    pub(super) extent: &'p [f64],
    /// Keep only nodes the local planner accepts standing still at.
    pub(super) local_planner_check: bool,
}

/// The extent `upper - lower` of each axis of `space`. O(d).
pub(super) fn extent<S: StateSpace + ?Sized>(space: &S) -> Vec<f64> {
    space
        .lower()
        .iter()
        .zip(space.upper())
        .map(|(lo, hi)| hi - lo)
        .collect()
}

impl<S: StateSpace + ?Sized> Probe<'_, S> {
    /// One collision-detection call (the paper's #CD NodeGen).
    pub(crate) fn is_valid(&mut self, q: &[f64]) -> bool {
        self.counts.validity_checks += 1;
        self.space.is_valid(q)
    }

    /// With `local_planner_check`, whether the local planner accepts the motion from `q`
    /// to itself (a planner with a safety margin refuses a valid configuration closer
    /// than the margin to an obstacle: no edge could ever leave it). Counted as one
    /// validity check. Always true without the setting.
    pub(crate) fn accepts(&mut self, q: &[f64]) -> bool {
        if !self.local_planner_check {
            return true;
        }
        self.counts.validity_checks += 1;
        self.space.visible(q, q)
    }

    /// One clearance query, counted apart from validity checks.
    pub(crate) fn clearance(&mut self, q: &[f64]) -> Option<f64> {
        self.counts.clearance_queries += 1;
        self.space.clearance(q)
    }

    /// Whether `q` lies in the closed bounds (no collision call: a comparison of numbers).
    pub(crate) fn in_bounds(&self, q: &[f64]) -> bool {
        q.iter()
            .zip(self.space.lower().iter().zip(self.space.upper()))
            .all(|(&x, (&lo, &hi))| lo <= x && x <= hi)
    }

    /// Distance from `q` to the faces of the bounds, in the units of the coordinates.
    pub(crate) fn bounds_distance(&self, q: &[f64]) -> f64 {
        q.iter()
            .zip(self.space.lower().iter().zip(self.space.upper()))
            .map(|(&x, (&lo, &hi))| (x - lo).min(hi - x))
            .fold(f64::INFINITY, f64::min)
    }

    /// A configuration drawn uniformly from the space: the space's own
    /// [`sample_uniform`](StateSpace::sample_uniform) (rotations uniform over SO(3) in the
    /// robot scenes). No validity check.
    pub(crate) fn uniform(&mut self, out: &mut [f64]) {
        self.space.sample_uniform(self.rng, out);
    }

    /// `out = q + N(0, (sigma * extent_i)^2)` on each axis.
    pub(crate) fn gaussian_offset(&mut self, q: &[f64], sigma: f64, out: &mut [f64]) {
        for i in 0..q.len() {
            out[i] = q[i] + standard_normal(self.rng) * sigma * self.extent[i];
        }
    }

    /// Draws `pair.first` uniformly and `pair.second` at a Gaussian offset from it (the
    /// first half of both Gaussian sampling and the bridge test); false when the second
    /// leaves the bounds. No validity check.
    pub(crate) fn gaussian_pair(&mut self, pair: &mut GaussianPair) -> bool {
        self.uniform(&mut pair.first);
        self.gaussian_offset(&pair.first, pair.sigma, &mut pair.second);
        self.in_bounds(&pair.second)
    }

    /// A random direction, uniform on the unit sphere, then stretched by the extents so
    /// that a step of `t` moves about `t` of the bounds on each axis.
    pub(crate) fn direction(&mut self, out: &mut [f64]) {
        loop {
            let mut norm = 0.0;
            for x in out.iter_mut() {
                *x = standard_normal(self.rng);
                norm += *x * *x;
            }
            let norm = norm.sqrt();
            if norm > 1e-12 {
                for (x, e) in out.iter_mut().zip(self.extent) {
                    *x *= e / norm;
                }
                return;
            }
        }
    }

    pub(crate) fn extent(&self, axis: usize) -> f64 {
        self.extent[axis]
    }
}

/// A standard normal value by the Box-Muller transform (rand 0.10 has no `rand_distr`
/// here, and two uniforms per value are cheap next to a collision check).
pub(crate) fn standard_normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = rng.random_range(f64::MIN_POSITIVE..1.0);
    let u2: f64 = rng.random_range(0.0..1.0);
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// A configuration, a partner at a Gaussian offset from it, and the offset's spread in
/// extent units: what Gaussian sampling and the bridge test draw.
pub(crate) struct GaussianPair {
    pub(crate) sigma: f64,
    pub(crate) first: Vec<f64>,
    pub(crate) second: Vec<f64>,
}

impl GaussianPair {
    pub(crate) fn new(sigma: f64, dimension: usize) -> Self {
        Self {
            sigma,
            first: vec![0.0; dimension],
            second: vec![0.0; dimension],
        }
    }
}
