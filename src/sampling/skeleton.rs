//! The sampler every node generation method shares: the attempt budget, the counts, the
//! local planner's check. A method states only what one attempt does.

use super::method::{Method, NodeSampler, SampleCounts, SampleError, SamplerSettings};
use super::probe::{Probe, extent};
use crate::space::StateSpace;
use rand_chacha::ChaCha8Rng;

/// A node sampler over a space `S` by the method `M`: each call of
/// [`generate`](NodeSampler::generate) makes attempts of `M` until one gives a node the
/// local planner accepts (when [`SamplerSettings::local_planner_check`] asks for it), at
/// most [`SamplerSettings::max_attempts`] of them, counting every validity check and
/// clearance query. [`BasicSampler`](super::BasicSampler),
/// [`ObstacleSampler`](super::ObstacleSampler), [`GaussianSampler`](super::GaussianSampler),
/// [`BridgeSampler`](super::BridgeSampler) and [`MedialAxisSampler`](super::MedialAxisSampler)
/// name it for each method.
///
/// ```
/// use rand::SeedableRng;
/// use roadmap_monitor::sampling::{BasicSampler, NodeSampler, SampleError, SamplerSettings};
/// let space = roadmap_monitor::space::BoxesSpace::unit(2);
/// let mut s = BasicSampler::new(&space, &SamplerSettings::default());
/// let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
/// assert_eq!(s.generate(&mut rng, &mut [0.0; 3]), Err(SampleError::WrongLength { expected: 2, got: 3 }));
/// s.generate(&mut rng, &mut [0.0; 2])?;
/// assert_eq!((s.counts().nodes, s.counts().attempts), (1, 1));
/// # Ok::<(), SampleError>(())
/// ```
pub struct Sampler<'a, S: ?Sized, M> {
    space: &'a S,
    counts: SampleCounts,
    /// Extent `upper - lower` of each axis: offsets are drawn in units of it.
    extent: Vec<f64>,
    local_planner_check: bool,
    max_attempts: u64,
    method: M,
}

/// What one method does: its name, and one attempt from its own settings and scratch.
pub trait Attempt {
    /// The method.
    const METHOD: Method;

    /// One attempt: true when it wrote a node to `q` (the local planner's check comes
    /// after). Every query and draw goes through `p`, which counts the queries.
    fn attempt<S: StateSpace + ?Sized>(&mut self, p: &mut Probe<'_, S>, q: &mut [f64]) -> bool;
}

/// A method whose sampler cannot fail to build: its settings and scratch for a dimension.
pub trait Prepare: Attempt {
    /// The method's state for configurations of `dimension` values under `settings`. O(d).
    fn prepare(dimension: usize, settings: &SamplerSettings) -> Self;
}

impl<'a, S: StateSpace + ?Sized, M: Attempt> Sampler<'a, S, M> {
    /// A sampler over `space` whose method `method` builds for the space's dimension.
    /// O(what `method` costs).
    pub(super) fn build(
        space: &'a S,
        settings: &SamplerSettings,
        method: impl FnOnce(usize) -> M,
    ) -> Self {
        let extent = extent(space);
        let method = method(extent.len());
        Self {
            space,
            counts: SampleCounts::default(),
            extent,
            local_planner_check: settings.local_planner_check,
            max_attempts: settings.max_attempts,
            method,
        }
    }
}

impl<'a, S: StateSpace + ?Sized, M: Prepare> Sampler<'a, S, M> {
    /// A sampler over `space` by the method `M`, with the method's settings from
    /// `settings`; no query is made. O(d). (MAPRM's
    /// [`MedialAxisSampler::new`](super::MedialAxisSampler) can fail: it needs a space
    /// that answers clearance queries.)
    ///
    /// ```
    /// use roadmap_monitor::sampling::{BridgeSampler, GaussianSampler, Method, NodeSampler, SamplerSettings};
    /// let space = roadmap_monitor::space::BoxesSpace::unit(2);
    /// let settings = SamplerSettings::default();
    /// let bridge = BridgeSampler::new(&space, &settings);
    /// assert_eq!((bridge.method(), bridge.counts().nodes), (Method::Bridge, 0));
    /// assert_eq!(GaussianSampler::new(&space, &settings).method(), Method::Gauss);
    /// ```
    pub fn new(space: &'a S, settings: &SamplerSettings) -> Self {
        Self::build(space, settings, |d| M::prepare(d, settings))
    }
}

impl<S: StateSpace + ?Sized, M: Attempt> NodeSampler for Sampler<'_, S, M> {
    fn method(&self) -> Method {
        M::METHOD
    }

    fn generate(&mut self, rng: &mut ChaCha8Rng, out: &mut [f64]) -> Result<(), SampleError> {
        if out.len() != self.extent.len() {
            return Err(SampleError::WrongLength {
                expected: self.extent.len(),
                got: out.len(),
            });
        }
        let mut probe = Probe {
            space: self.space,
            rng,
            counts: &mut self.counts,
            extent: &self.extent,
            local_planner_check: self.local_planner_check,
        };
        for _ in 0..self.max_attempts {
            probe.counts.attempts += 1;
            if self.method.attempt(&mut probe, out) && probe.accepts(out) {
                probe.counts.nodes += 1;
                return Ok(());
            }
        }
        Err(SampleError::GaveUp {
            method: M::METHOD,
            attempts: self.max_attempts,
        })
    }

    fn counts(&self) -> SampleCounts {
        self.counts
    }
}
