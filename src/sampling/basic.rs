//! BasicPRM: uniform sampling.

use super::method::{Method, SamplerSettings};
use super::probe::Probe;
use super::skeleton::{Attempt, Prepare, Sampler};
use crate::space::StateSpace;

/// BasicPRM (Kavraki, Svestka, Latombe and Overmars, *Probabilistic roadmaps for path
/// planning in high-dimensional configuration spaces*, IEEE Trans. Robot. Automat.
/// 12(4), 1996): configurations drawn uniformly in the bounds, kept when valid.
///
/// Each attempt costs one validity check. Uniform means uniform in the box of the
/// bounds; for a robot whose orientation is a rotation vector that is not uniform over
/// SO(3) (the paper does not say which measure it used).
///
/// ```
/// use rand::SeedableRng;
/// use roadmap_monitor::sampling::{BasicSampler, NodeSampler, SamplerSettings};
/// use roadmap_monitor::space::{BoxesSpace, StateSpace};
/// let space = BoxesSpace::unit(2);
/// let mut s = BasicSampler::new(&space, &SamplerSettings::default());
/// let mut q = [0.0; 2];
/// s.generate(&mut rand_chacha::ChaCha8Rng::seed_from_u64(0), &mut q)?;
/// assert!(space.is_valid(&q));
/// # Ok::<(), roadmap_monitor::sampling::SampleError>(())
/// ```
pub type BasicSampler<'a, S> = Sampler<'a, S, Uniform>;

/// Uniform sampling: nothing to keep between attempts.
pub struct Uniform;

impl Prepare for Uniform {
    fn prepare(_: usize, _: &SamplerSettings) -> Self {
        Uniform
    }
}

impl Attempt for Uniform {
    const METHOD: Method = Method::Basic;

    fn attempt<S: StateSpace + ?Sized>(&mut self, p: &mut Probe<'_, S>, q: &mut [f64]) -> bool {
        p.uniform(q);
        p.is_valid(q)
    }
}
