//! GaussPRM: Gaussian sampling.

use super::method::{
    Method, NodeSampler, SampleCounts, SampleError, SamplerSettings, attempt_loop,
};
use super::probe::Probe;
use crate::space::StateSpace;
use rand_chacha::ChaCha8Rng;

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
pub struct GaussianSampler<'a, S: ?Sized> {
    probe: Probe<'a, S>,
    max_attempts: u64,
    sigma: f64,
    first: Vec<f64>,
    partner: Vec<f64>,
}

impl<'a, S: StateSpace + ?Sized> GaussianSampler<'a, S> {
    /// A Gaussian sampler over `space`. O(d).
    ///
    /// ```
    /// use roadmap_monitor::sampling::{GaussianSampler, Method, NodeSampler, SamplerSettings};
    /// let space = roadmap_monitor::space::BoxesSpace::unit(2);
    /// let sampler = GaussianSampler::new(&space, &SamplerSettings::default());
    /// assert_eq!((sampler.method(), sampler.counts().nodes), (Method::Gauss, 0));
    /// ```
    pub fn new(space: &'a S, settings: &SamplerSettings) -> Self {
        let probe = Probe::new(space, settings);
        let d = probe.dimension();
        Self {
            probe,
            max_attempts: settings.max_attempts,
            sigma: settings.gauss_sigma,
            first: vec![0.0; d],
            partner: vec![0.0; d],
        }
    }
}

impl<S: StateSpace + ?Sized> NodeSampler for GaussianSampler<'_, S> {
    fn method(&self) -> Method {
        Method::Gauss
    }

    fn generate(&mut self, rng: &mut ChaCha8Rng, out: &mut [f64]) -> Result<(), SampleError> {
        let Self {
            probe,
            max_attempts,
            sigma,
            first,
            partner,
        } = self;
        attempt_loop(Method::Gauss, *max_attempts, probe, out, |p, q| {
            p.uniform(rng, first);
            p.gaussian_offset(rng, first, *sigma, partner);
            if !p.in_bounds(partner) {
                return false;
            }
            match (p.is_valid(first), p.is_valid(partner)) {
                (true, false) => q.copy_from_slice(first),
                (false, true) => q.copy_from_slice(partner),
                _ => return false,
            }
            true
        })
    }

    fn counts(&self) -> SampleCounts {
        self.probe.counts
    }
}
