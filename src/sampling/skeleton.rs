//! The sampler every node generation method shares: the attempt budget, the counts, the
//! local planner's check. A method states only what one attempt does.

use super::method::{Method, NodeSampler, SampleCounts, SampleError, SamplerSettings};
use super::probe::Probe;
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
    probe: Probe<'a, S>,
    max_attempts: u64,
    method: M,
}

/// What one method does: its name, and one attempt from its own settings and scratch.
pub trait Attempt {
    /// The method.
    const METHOD: Method;

    /// One attempt: true when it wrote a node to `q` (the local planner's check comes
    /// after). Every query goes through `probe`, which counts it.
    fn attempt<S: StateSpace + ?Sized>(
        &mut self,
        probe: &mut Probe<'_, S>,
        rng: &mut ChaCha8Rng,
        q: &mut [f64],
    ) -> bool;
}

impl<'a, S: StateSpace + ?Sized, M: Attempt> Sampler<'a, S, M> {
    /// A sampler over `space` whose method `method` builds for the space's dimension.
    /// O(what `method` costs).
    pub(super) fn build(
        space: &'a S,
        settings: &SamplerSettings,
        method: impl FnOnce(usize) -> M,
    ) -> Self {
        let probe = Probe::new(space, settings);
        let method = method(probe.dimension());
        Self {
            probe,
            max_attempts: settings.max_attempts,
            method,
        }
    }
}

impl<S: StateSpace + ?Sized, M: Attempt> NodeSampler for Sampler<'_, S, M> {
    fn method(&self) -> Method {
        M::METHOD
    }

    fn generate(&mut self, rng: &mut ChaCha8Rng, out: &mut [f64]) -> Result<(), SampleError> {
        let Self {
            probe,
            max_attempts,
            method,
        } = self;
        if out.len() != probe.dimension() {
            return Err(SampleError::WrongLength {
                expected: probe.dimension(),
                got: out.len(),
            });
        }
        for _ in 0..*max_attempts {
            probe.counts.attempts += 1;
            if method.attempt(probe, rng, out) && probe.accepts(out) {
                probe.counts.nodes += 1;
                return Ok(());
            }
        }
        Err(SampleError::GaveUp {
            method: M::METHOD,
            attempts: *max_attempts,
        })
    }

    fn counts(&self) -> SampleCounts {
        self.probe.counts
    }
}
