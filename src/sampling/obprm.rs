//! OBPRM: obstacle-based sampling.

use super::method::{Method, SamplerSettings};
use super::probe::Probe;
use super::skeleton::{Attempt, Prepare, Sampler};
use crate::space::StateSpace;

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

impl Prepare for ObstacleBased {
    fn prepare(d: usize, settings: &SamplerSettings) -> Self {
        Self {
            step: settings.obprm_step,
            bisections: settings.obprm_bisections,
            max_steps: ray_steps(d, settings.obprm_step),
            seed: vec![0.0; d],
            direction: vec![0.0; d],
            last_colliding: vec![0.0; d],
            middle: vec![0.0; d],
        }
    }
}

/// Steps of length `step` that take a ray of unit length in extent units out of the
/// bounds, from anywhere in them (within `sqrt(d)`), and one more.
pub(crate) fn ray_steps(d: usize, step: f64) -> u32 {
    ((d as f64).sqrt() / step).ceil() as u32 + 1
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

    fn attempt<S: StateSpace + ?Sized>(&mut self, p: &mut Probe<'_, S>, q: &mut [f64]) -> bool {
        p.uniform(&mut self.seed);
        if p.is_valid(&self.seed) {
            return false;
        }
        p.direction(&mut self.direction);
        let (seed, direction, last) = (&self.seed, &self.direction, &mut self.last_colliding);
        if !step_out(p, seed, direction, self.step, self.max_steps, last, q) {
            return false;
        }
        // Bisect the last step: `q` stays free, `last` stays colliding.
        let middle = &mut self.middle;
        for _ in 0..self.bisections {
            for i in 0..q.len() {
                middle[i] = 0.5 * (q[i] + last[i]);
            }
            if p.is_valid(middle) {
                q.copy_from_slice(middle);
            } else {
                last.copy_from_slice(middle);
            }
        }
        true
    }
}
