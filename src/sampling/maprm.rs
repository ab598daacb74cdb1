//! MAPRM: medial-axis sampling by clearance hill climbing.

use super::method::{Method, SampleError, SamplerSettings};
use super::obprm::{ray_steps, step_out};
use super::probe::Probe;
use super::skeleton::{Attempt, Sampler};
use crate::space::StateSpace;

/// MAPRM (Wilmarth, Amato and Stiller, *MAPRM: A probabilistic roadmap planner with
/// sampling on the medial axis of the free space*, ICRA 1999): uniform samples, free or
/// not, retracted onto the medial axis of C-free, where the clearance is locally largest.
///
/// Where ours differs from the paper: Wilmarth et al. retract exactly (for a point robot
/// in the plane, along the direction away from the nearest boundary point). We retract
/// approximately, as the later approximate MAPRM variants do: a colliding sample is first
/// pushed out along a random direction (as in OBPRM), then the sample climbs the clearance
/// ([`StateSpace::clearance`]: exact in the boxes space, parry distance or penetration in
/// the robot scenes) along its gradient, estimated by central finite differences with the
/// step `maprm_step` (times the extents), one step of that length at a time, until the
/// clearance stops increasing; it then lies within about one step of the medial axis.
/// With `bounds_as_walls` the faces of the bounds count as obstacles in the clearance
/// (the environment's bounding box; without it the clearance of an open region grows
/// without end and the climb ends on the bounds).
///
/// Cost: validity checks for the start, the push out, and 1 for the final node; clearance
/// queries `2 d + 1` per climbing step, counted apart in [`SampleCounts::clearance_queries`].
///
/// ```
/// use rand::SeedableRng;
/// use roadmap_monitor::sampling::{MedialAxisSampler, NodeSampler, SamplerSettings};
/// use roadmap_monitor::space::{AlignedBox, BoxesSpace, StateSpace};
/// // A corridor 0.2 wide: its medial axis is the line y = 0.5.
/// let space = BoxesSpace::new(vec![0.0, 0.0], vec![1.0, 1.0], vec![
///     AlignedBox::new(vec![0.0, 0.0], vec![1.0, 0.4]),
///     AlignedBox::new(vec![0.0, 0.6], vec![1.0, 1.0]),
/// ]).unwrap();
/// let mut s = MedialAxisSampler::new(&space, &SamplerSettings::default())?;
/// let mut q = [0.0; 2];
/// s.generate(&mut rand_chacha::ChaCha8Rng::seed_from_u64(0), &mut q)?;
/// assert!(space.is_valid(&q) && (q[1] - 0.5).abs() <= 0.02);
/// assert!(s.counts().clearance_queries > 0);
/// # Ok::<(), roadmap_monitor::sampling::SampleError>(())
/// ```
pub type MedialAxisSampler<'a, S> = Sampler<'a, S, MedialAxis>;

/// Medial-axis sampling's step, push and climb lengths, walls, and its scratch.
pub struct MedialAxis {
    step: f64,
    push_steps: u32,
    max_climb: u32,
    walls: bool,
    start: Vec<f64>,
    direction: Vec<f64>,
    scratch: Vec<f64>,
    gradient: Vec<f64>,
}

impl<'a, S: StateSpace + ?Sized> MedialAxisSampler<'a, S> {
    /// A MAPRM sampler over `space`. O(d) and one uncounted clearance query, to check
    /// that the space answers them.
    ///
    /// # Errors
    ///
    /// [`SampleError::NoClearance`] when the space's clearance is `None`.
    ///
    /// ```
    /// use roadmap_monitor::sampling::{MedialAxisSampler, Method, NodeSampler, SamplerSettings};
    /// let space = roadmap_monitor::space::BoxesSpace::unit(2);
    /// let sampler = MedialAxisSampler::new(&space, &SamplerSettings::default())?;
    /// assert_eq!(sampler.method(), Method::Maprm);
    /// # Ok::<(), roadmap_monitor::sampling::SampleError>(())
    /// ```
    pub fn new(space: &'a S, settings: &SamplerSettings) -> Result<Self, SampleError> {
        let centre: Vec<f64> = space
            .lower()
            .iter()
            .zip(space.upper())
            .map(|(lo, hi)| 0.5 * (lo + hi))
            .collect();
        if space.clearance(&centre).is_none() {
            return Err(SampleError::NoClearance);
        }
        Ok(Sampler::build(space, settings, |d| MedialAxis {
            step: settings.maprm_step,
            push_steps: ray_steps(d, settings.maprm_step),
            max_climb: settings.maprm_max_steps,
            walls: settings.bounds_as_walls,
            start: vec![0.0; d],
            direction: vec![0.0; d],
            scratch: vec![0.0; d],
            gradient: vec![0.0; d],
        }))
    }
}

/// The clearance the climb maximises: the space's, and with walls also the distance to
/// the faces of the bounds. A space that stops answering counts as no clearance.
fn clearance<S: StateSpace + ?Sized>(p: &mut Probe<'_, S>, q: &[f64], walls: bool) -> f64 {
    let c = p.clearance(q).unwrap_or(f64::NEG_INFINITY);
    if walls {
        c.min(p.bounds_distance(q))
    } else {
        c
    }
}

impl Attempt for MedialAxis {
    const METHOD: Method = Method::Maprm;

    fn attempt<S: StateSpace + ?Sized>(&mut self, p: &mut Probe<'_, S>, q: &mut [f64]) -> bool {
        let (h, walls, scratch, gradient) =
            (self.step, self.walls, &mut self.scratch, &mut self.gradient);
        p.uniform(q);
        if !p.is_valid(q) {
            self.start.copy_from_slice(q);
            p.direction(&mut self.direction);
            let (start, direction) = (&self.start, &self.direction);
            if !step_out(p, start, direction, h, self.push_steps, scratch, q) {
                return false;
            }
        }
        let mut here = clearance(p, q, walls);
        for _ in 0..self.max_climb {
            // Central differences, in extent units so that every axis weighs alike.
            let mut norm = 0.0;
            for i in 0..q.len() {
                let e = h * p.extent(i);
                scratch.copy_from_slice(q);
                scratch[i] = q[i] + e;
                let up = clearance(p, scratch, walls);
                scratch[i] = q[i] - e;
                let down = clearance(p, scratch, walls);
                gradient[i] = (up - down) / (2.0 * h);
                norm += gradient[i] * gradient[i];
            }
            let norm = norm.sqrt();
            if norm.partial_cmp(&1e-12) != Some(std::cmp::Ordering::Greater) {
                break;
            }
            for i in 0..q.len() {
                scratch[i] = q[i] + h * p.extent(i) * gradient[i] / norm;
            }
            if !p.in_bounds(scratch) {
                break;
            }
            let next = clearance(p, scratch, walls);
            if next.partial_cmp(&here) != Some(std::cmp::Ordering::Greater) {
                break;
            }
            q.copy_from_slice(scratch);
            here = next;
        }
        p.is_valid(q)
    }
}
