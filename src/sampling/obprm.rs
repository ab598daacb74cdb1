//! OBPRM: obstacle-based sampling.

use super::method::{Method, SamplerSettings};
use super::probe::Probe;
use super::skeleton::{Attempt, Sampler};
use crate::space::StateSpace;
use rand_chacha::ChaCha8Rng;

/// OBPRM (Amato, Bayazit, Dale, Jones and Vallejo, *OBPRM: An obstacle-based PRM for 3D
/// workspaces*, WAFR 1998): from a colliding configuration, step along a random
/// direction until the configuration is free, then bisect between the last colliding and
/// the first free step; the free end, near the boundary of C-obstacle, is the node.
///
/// Where ours differs from the paper: one node per colliding seed (Amato et al. shoot
/// several rays from each seed and pick seeds on obstacle surfaces in the workspace);
/// directions are uniform in C-space with each axis scaled by the extent of the bounds.
/// A free seed, or a ray that leaves the bounds before reaching C-free, ends the attempt.
///
/// Guarantee: the node lies within one step (`obprm_step` times the extents) of a
/// colliding configuration, so its clearance is at most that far.
///
/// Cost per attempt: 1 validity check for the seed, 1 per step, `obprm_bisections` more.
///
/// ```
/// use rand::SeedableRng;
/// use roadmap_monitor::sampling::{NodeSampler, ObstacleSampler, SamplerSettings};
/// use roadmap_monitor::space::{AlignedBox, BoxesSpace, StateSpace};
/// let space = BoxesSpace::new(vec![0.0, 0.0], vec![1.0, 1.0],
///     vec![AlignedBox::new(vec![0.4, 0.4], vec![0.6, 0.6])]).unwrap();
/// let mut s = ObstacleSampler::new(&space, &SamplerSettings::default());
/// let mut q = [0.0; 2];
/// s.generate(&mut rand_chacha::ChaCha8Rng::seed_from_u64(0), &mut q)?;
/// assert!(space.is_valid(&q) && space.signed_clearance(&q) <= 0.01 * 2f64.sqrt());
/// # Ok::<(), roadmap_monitor::sampling::SampleError>(())
/// ```
pub type ObstacleSampler<'a, S> = Sampler<'a, S, ObstacleBased>;

/// Obstacle-based sampling's step, bisections and ray length, and its scratch.
pub struct ObstacleBased {
    step: f64,
    bisections: u32,
    max_steps: u32,
    seed: Vec<f64>,
    direction: Vec<f64>,
    last_colliding: Vec<f64>,
    middle: Vec<f64>,
}

impl<'a, S: StateSpace + ?Sized> ObstacleSampler<'a, S> {
    /// An OBPRM sampler over `space`. O(d).
    ///
    /// ```
    /// use roadmap_monitor::sampling::{ObstacleSampler, Method, NodeSampler, SamplerSettings};
    /// let space = roadmap_monitor::space::BoxesSpace::unit(2);
    /// let sampler = ObstacleSampler::new(&space, &SamplerSettings::default());
    /// assert_eq!((sampler.method(), sampler.counts().nodes), (Method::Obprm, 0));
    /// ```
    pub fn new(space: &'a S, settings: &SamplerSettings) -> Self {
        Sampler::build(space, settings, |d| ObstacleBased {
            step: settings.obprm_step,
            bisections: settings.obprm_bisections,
            // A ray of unit length in extent units leaves the bounds within sqrt(d) of them.
            max_steps: ((d as f64).sqrt() / settings.obprm_step).ceil() as u32 + 1,
            seed: vec![0.0; d],
            direction: vec![0.0; d],
            last_colliding: vec![0.0; d],
            middle: vec![0.0; d],
        })
    }
}

/// Walks from the colliding `seed` along `direction` in steps of `step` until a valid
/// configuration, written to `out`; `last_colliding` gets the step before it. False when
/// the ray leaves the bounds or runs out of steps first.
pub(crate) fn step_out<S: StateSpace + ?Sized>(
    p: &mut Probe<'_, S>,
    seed: &[f64],
    direction: &[f64],
    step: f64,
    max_steps: u32,
    last_colliding: &mut [f64],
    out: &mut [f64],
) -> bool {
    last_colliding.copy_from_slice(seed);
    for k in 1..=max_steps {
        let t = k as f64 * step;
        for i in 0..out.len() {
            out[i] = seed[i] + t * direction[i];
        }
        if !p.in_bounds(out) {
            return false;
        }
        if p.is_valid(out) {
            return true;
        }
        last_colliding.copy_from_slice(out);
    }
    false
}

impl Attempt for ObstacleBased {
    const METHOD: Method = Method::Obprm;

    fn attempt<S: StateSpace + ?Sized>(
        &mut self,
        p: &mut Probe<'_, S>,
        rng: &mut ChaCha8Rng,
        q: &mut [f64],
    ) -> bool {
        let Self {
            step,
            bisections,
            max_steps,
            seed,
            direction,
            last_colliding,
            middle,
        } = self;
        p.uniform(rng, seed);
        if p.is_valid(seed) {
            return false;
        }
        p.direction(rng, direction);
        if !step_out(p, seed, direction, *step, *max_steps, last_colliding, q) {
            return false;
        }
        // Bisect the last step: `q` stays free, `last_colliding` stays colliding.
        for _ in 0..*bisections {
            for i in 0..q.len() {
                middle[i] = 0.5 * (q[i] + last_colliding[i]);
            }
            if p.is_valid(middle) {
                q.copy_from_slice(middle);
            } else {
                last_colliding.copy_from_slice(middle);
            }
        }
        true
    }
}
