//! GaussPRM: Gaussian sampling.

use super::method::{Method, SamplerSettings};
use super::probe::{GaussianPair, Probe};
use super::skeleton::{Attempt, Prepare, Sampler};
use crate::space::StateSpace;

/// GaussPRM (Boor, Overmars and van der Stappen, *The Gaussian sampling strategy for
/// probabilistic roadmap planners*, ICRA 1999): a uniform configuration and a partner at a
/// Gaussian distance from it; when exactly one of the two is valid, it is the node.
///
/// Where ours differs from the paper: the partner's offset is Gaussian on each axis with
/// standard deviation `gauss_sigma` times the extent of that axis (Boor et al. draw the
/// distance from a normal distribution and the direction uniformly); a partner outside
/// the bounds ends the attempt with no validity check (the bounds are not obstacles).
///
/// Guarantee: the node's partner, at the offset drawn, collides, so the node's clearance
/// is at most the length of that offset.
///
/// Cost per attempt: 2 validity checks (0 when the partner leaves the bounds).
///
/// ```
/// use rand::SeedableRng;
/// use roadmap_monitor::sampling::{GaussianSampler, NodeSampler, SamplerSettings};
/// use roadmap_monitor::space::{AlignedBox, BoxesSpace, StateSpace};
/// let space = BoxesSpace::new(vec![0.0, 0.0], vec![1.0, 1.0],
///     vec![AlignedBox::new(vec![0.4, 0.4], vec![0.6, 0.6])]).unwrap();
/// let mut s = GaussianSampler::new(&space, &SamplerSettings::default());
/// let mut q = [0.0; 2];
/// s.generate(&mut rand_chacha::ChaCha8Rng::seed_from_u64(0), &mut q)?;
/// assert!(space.is_valid(&q));
/// assert_eq!(s.counts().validity_checks % 2, 0);
/// # Ok::<(), roadmap_monitor::sampling::SampleError>(())
/// ```
pub type GaussianSampler<'a, S> = Sampler<'a, S, Gaussian>;

/// Gaussian sampling's spread, a configuration and its partner.
pub struct Gaussian(GaussianPair);

impl Prepare for Gaussian {
    fn prepare(dimension: usize, settings: &SamplerSettings) -> Self {
        Self(GaussianPair::new(settings.gauss_sigma, dimension))
    }
}

impl Attempt for Gaussian {
    const METHOD: Method = Method::Gauss;

    fn attempt<S: StateSpace + ?Sized>(&mut self, p: &mut Probe<'_, S>, q: &mut [f64]) -> bool {
        if !p.gaussian_pair(&mut self.0) {
            return false;
        }
        let GaussianPair { first, second, .. } = &self.0;
        match (p.is_valid(first), p.is_valid(second)) {
            (true, false) => q.copy_from_slice(first),
            (false, true) => q.copy_from_slice(second),
            _ => return false,
        }
        true
    }
}
