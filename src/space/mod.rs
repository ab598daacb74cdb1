//! The configuration spaces a planner samples in: the [`StateSpace`] trait, the exact
//! reference space [`BoxesSpace`] (so that every metric can be checked
//! by brute force, [`FreeSpaceComponents`] its exact free-space truth), and the one meaning
//! of "uniform" ([`StateSpace::sample_uniform`], docs/samplers.md).
//!
//! A leaf: it names nothing of the crate but the core. Robots among real obstacles live
//! in the `scene` module; scene names and files are read by the `catalogue` module above.

mod bounded;
mod boxes;
mod truth;

pub use bounded::BoundedVisibility;
pub use boxes::{AlignedBox, BoxesSpace};
pub use truth::{FreeSpaceComponents, MAX_CELLS, TooManyCells};

use crate::MonitorConfigBuilder;
use crate::error::BuildError;
use crate::visibility::Visibility;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::fmt;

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
    /// Number of values in a configuration: the number of bounds. O(1).
    fn state_dimension(&self) -> usize {
        self.lower().len()
    }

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

    /// Writes a configuration drawn uniformly from the space into `out` (length
    /// [`state_dimension`](Self::state_dimension)), valid or not: what every sampler and
    /// witness draw of the crate means by "uniform" (docs/samplers.md). The default is
    /// uniform in the box of the bounds ([`uniform_in_bounds`]); the robot scenes
    /// override it so that rotations are uniform over SO(3). Consumes the same random
    /// numbers for the same space on every machine. O(dimension); no validity check.
    ///
    /// ```
    /// use rand::SeedableRng;
    /// use roadmap_monitor::space::{BoxesSpace, StateSpace};
    /// let s = BoxesSpace::new(vec![0.0, 2.0], vec![1.0, 2.0], vec![])?;
    /// let mut q = [0.0; 2];
    /// s.sample_uniform(&mut rand_chacha::ChaCha8Rng::seed_from_u64(1), &mut q);
    /// assert!((0.0..=1.0).contains(&q[0]) && q[1] == 2.0);
    /// # Ok::<(), roadmap_monitor::SceneError>(())
    /// ```
    fn sample_uniform(&self, rng: &mut ChaCha8Rng, out: &mut [f64]) {
        uniform_in_bounds(self.lower(), self.upper(), rng, out);
    }

    /// The space as the exact reference space, when it is one: what can be checked
    /// exactly (segment visibility without tolerance, the free space's components) is
    /// asked through this, not through the scene's type. `None` by default.
    ///
    /// ```
    /// use roadmap_monitor::space::{BoxesSpace, StateSpace};
    /// let s: &dyn StateSpace = &BoxesSpace::unit(2);
    /// assert_eq!(s.as_boxes().map(|b| b.dimension()), Some(2));
    /// ```
    fn as_boxes(&self) -> Option<&BoxesSpace> {
        None
    }
}

/// Writes a configuration uniform in the box `[lower, upper]` into `out`: each value
/// uniform in its closed interval, a degenerate interval giving its one value. The one
/// "uniform in bounds" draw of the crate (the default of
/// [`StateSpace::sample_uniform`]). O(dimension).
///
/// # Panics
///
/// When `lower` or `upper` is shorter than `out`, or an interval is not finite or its
/// width overflows (every space checks its bounds when it is built).
///
/// ```
/// use rand::SeedableRng;
/// let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
/// let mut q = [0.0; 2];
/// roadmap_monitor::space::uniform_in_bounds(&[0.0, 5.0], &[1.0, 5.0], &mut rng, &mut q);
/// assert!((0.0..=1.0).contains(&q[0]) && q[1] == 5.0);
/// ```
pub fn uniform_in_bounds(lower: &[f64], upper: &[f64], rng: &mut ChaCha8Rng, out: &mut [f64]) {
    for (i, x) in out.iter_mut().enumerate() {
        let (lo, hi) = (lower[i], upper[i]);
        *x = if lo < hi {
            rng.random_range(lo..=hi)
        } else {
            lo
        };
    }
}

/// Draws `count` valid configurations of `space` with `seed` (ChaCha8, so that a seed gives
/// the same configurations on every machine and version): [`StateSpace::sample_uniform`]
/// kept when [`StateSpace::is_valid`], at most `max_attempts` draws in all. O(attempts)
/// validity checks.
///
/// # Errors
///
/// [`SampleValidError`] when the attempts run out first.
///
/// ```
/// use roadmap_monitor::space::{AlignedBox, BoxesSpace, sample_valid};
/// let space = BoxesSpace::unit(2);
/// let witnesses = sample_valid(&space, 10, 7, 1000)?;
/// assert_eq!(witnesses.len(), 10);
/// assert_eq!(witnesses, sample_valid(&space, 10, 7, 1000)?); // reproducible
/// // A space that is all obstacle: nothing valid can be drawn.
/// let full = BoxesSpace::new(vec![0.0], vec![1.0], vec![AlignedBox::new(vec![0.0], vec![1.0])])?;
/// assert!(sample_valid(&full, 1, 0, 100).is_err());
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn sample_valid<S: StateSpace + ?Sized>(
    space: &S,
    count: usize,
    seed: u64,
    max_attempts: u64,
) -> Result<Vec<Vec<f64>>, SampleValidError> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // An absurd count runs out of attempts; it must not reserve memory first.
    let mut out = Vec::with_capacity(count.min(1 << 16));
    let mut q = vec![0.0; space.state_dimension()];
    let mut attempts = 0u64;
    while out.len() < count {
        if attempts >= max_attempts {
            return Err(SampleValidError {
                requested: count,
                found: out.len(),
                attempts,
            });
        }
        attempts += 1;
        space.sample_uniform(&mut rng, &mut q);
        if space.is_valid(&q) {
            out.push(q.clone());
        }
    }
    Ok(out)
}

/// [`sample_valid`] ran out of attempts before it found enough valid configurations.
///
/// ```
/// let e = roadmap_monitor::space::SampleValidError { requested: 5, found: 2, attempts: 100 };
/// assert_eq!(e.to_string(), "found 2 of 5 valid configurations in 100 attempts");
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SampleValidError {
    /// How many were asked for.
    pub requested: usize,
    /// How many valid ones were found.
    pub found: usize,
    /// How many draws were made.
    pub attempts: u64,
}

impl fmt::Display for SampleValidError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "found {} of {} valid configurations in {} attempts",
            self.found, self.requested, self.attempts
        )
    }
}

impl std::error::Error for SampleValidError {}

/// Witness sampling on the config builder. It is written here, not in `config.rs`,
/// because it draws through a [`StateSpace`], which the core does not know.
impl MonitorConfigBuilder {
    /// The witnesses, drawn now: `count` valid configurations of `space` with `seed`
    /// ([`sample_valid`]: [`StateSpace::sample_uniform`], kept when valid; ChaCha8,
    /// reproducible), with at most `1000 * count + 1000` attempts.
    ///
    /// The error, if any, comes at [`build`](MonitorConfigBuilder::build):
    /// [`BuildError::SamplerDimension`] when the space's dimension is not the config's,
    /// [`BuildError::WitnessSampling`] when the attempts run out.
    ///
    /// ```
    /// use roadmap_monitor::{MonitorConfig, space::BoxesSpace};
    /// let c = MonitorConfig::builder(2).sample_witnesses(&BoxesSpace::unit(2), 50, 1).build()?;
    /// assert_eq!(c.witness_count(), 50);
    /// assert!(MonitorConfig::builder(3).sample_witnesses(&BoxesSpace::unit(2), 5, 1).build().is_err());
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn sample_witnesses<S: StateSpace + ?Sized>(
        self,
        space: &S,
        count: usize,
        seed: u64,
    ) -> Self {
        let attempts = (count as u64).saturating_mul(1000).saturating_add(1000);
        let expected = self.configured_dimension();
        let drawn = if space.state_dimension() != expected {
            Err(BuildError::SamplerDimension {
                expected,
                got: space.state_dimension(),
            })
        } else {
            sample_valid(space, count, seed, attempts).map_err(|e| BuildError::WitnessSampling {
                requested: e.requested,
                attempts: e.attempts,
            })
        };
        self.drawn_witnesses(drawn)
    }
}

/// The Euclidean distance between `p` and `q`. O(d).
pub(crate) fn euclidean(p: &[f64], q: &[f64]) -> f64 {
    p.iter()
        .zip(q)
        .map(|(a, b)| (a - b) * (a - b))
        .sum::<f64>()
        .sqrt()
}

impl StateSpace for BoxesSpace {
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
        euclidean(p, q)
    }
    fn clearance(&self, q: &[f64]) -> Option<f64> {
        Some(self.signed_clearance(q))
    }
    fn as_boxes(&self) -> Option<&BoxesSpace> {
        Some(self)
    }
}

/// Why a scene could not be loaded: names the file (or built-in name), the field and what
/// is wrong. Made by the `catalogue` module and by the robot scene parser.
///
/// ```
/// let err = roadmap_monitor::catalogue::load_scene("no-such-scene").unwrap_err();
/// assert!(err.to_string().contains("boxes-2d")); // lists the built-in names
/// ```
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LoadSceneError {
    /// The file path or the name given.
    pub source: String,
    /// What is wrong, starting with the field when there is one.
    pub message: String,
}

impl fmt::Display for LoadSceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.source, self.message)
    }
}

impl std::error::Error for LoadSceneError {}
