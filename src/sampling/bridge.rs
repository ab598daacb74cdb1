//! Bridge-Test sampling.

use super::method::{Method, SamplerSettings};
use super::probe::{GaussianPair, Probe};
use super::skeleton::{Attempt, Prepare, Sampler};
use crate::space::StateSpace;

/// Bridge-Test (Hsu, Jiang, Reif and Sun, *The bridge test for sampling narrow passages
/// with probabilistic roadmap planners*, ICRA 2003): two colliding ends a Gaussian
/// distance apart whose midpoint is free; the midpoint is the node.
///
/// Where ours differs from the paper: the pure bridge test only (Hsu et al. mix it with
/// uniform samples in their hybrid sampler); the far end's offset is Gaussian on each
/// axis with standard deviation `bridge_sigma` times the extent; the midpoint is the
/// space's interpolation at one half; a far end outside the bounds ends the attempt.
///
/// Guarantee: both ends collide, so the node's clearance is at most half the bridge.
///
/// Cost per attempt: 1 validity check when the first end is free, 2 when the far end is
/// free, 3 when both collide.
///
/// ```
/// use rand::SeedableRng;
/// use roadmap_monitor::sampling::{BridgeSampler, NodeSampler, SamplerSettings};
/// use roadmap_monitor::space::{AlignedBox, BoxesSpace, StateSpace};
/// // A corridor of width 0.04 between two slabs.
/// let space = BoxesSpace::new(vec![0.0, 0.0], vec![1.0, 1.0], vec![
///     AlignedBox::new(vec![0.0, 0.0], vec![1.0, 0.48]),
///     AlignedBox::new(vec![0.0, 0.52], vec![1.0, 1.0]),
/// ]).unwrap();
/// let mut s = BridgeSampler::new(&space, &SamplerSettings::default());
/// let mut q = [0.0; 2];
/// s.generate(&mut rand_chacha::ChaCha8Rng::seed_from_u64(0), &mut q)?;
/// assert!(space.is_valid(&q) && q[1] > 0.48 && q[1] < 0.52);
/// # Ok::<(), roadmap_monitor::sampling::SampleError>(())
/// ```
pub type BridgeSampler<'a, S> = Sampler<'a, S, BridgeTest>;

/// The bridge test's spread and its two ends.
pub struct BridgeTest(GaussianPair);

impl Prepare for BridgeTest {
    fn prepare(dimension: usize, settings: &SamplerSettings) -> Self {
        Self(GaussianPair::new(settings.bridge_sigma, dimension))
    }
}

impl Attempt for BridgeTest {
    const METHOD: Method = Method::Bridge;

    fn attempt<S: StateSpace + ?Sized>(&mut self, p: &mut Probe<'_, S>, q: &mut [f64]) -> bool {
        if !p.gaussian_pair(&mut self.0) {
            return false;
        }
        let GaussianPair {
            first, second: far, ..
        } = &self.0;
        if p.is_valid(first) || p.is_valid(far) {
            return false;
        }
        p.space.interpolate(first, far, 0.5, q);
        p.in_bounds(q) && p.is_valid(q)
    }
}
