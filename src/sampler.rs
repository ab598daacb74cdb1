//! Drawing configurations, for witnesses and planners.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Draws configurations from C-space with a seeded portable generator (ChaCha8, so that a
/// seed gives the same samples on every machine and version).
///
/// One call is one attempt: it writes a configuration into `out` and says whether it is
/// valid (in C-free). Callers bound the number of attempts.
///
/// # Example
///
/// ```
/// use roadmap_monitor::space::BoxesSpace;
/// use roadmap_monitor::sampler::{draw, Sampler};
///
/// let space = BoxesSpace::unit(2);
/// let witnesses = draw(&space, 10, 7, 1000).unwrap();
/// assert_eq!(witnesses.len(), 10);
/// assert_eq!(witnesses, draw(&space, 10, 7, 1000).unwrap()); // reproducible
/// ```
pub trait Sampler {
    /// The dimension of the configurations drawn.
    fn dimension(&self) -> usize;

    /// One attempt: writes a configuration into `out` (length [`dimension`](Self::dimension))
    /// and returns whether it is valid.
    fn sample(&self, rng: &mut ChaCha8Rng, out: &mut [f64]) -> bool;
}

/// Draws `count` valid configurations with `seed`, trying at most `max_attempts` times
/// in all; `None` when the attempts run out first.
///
/// ```
/// use roadmap_monitor::space::{AlignedBox, BoxesSpace};
/// // A space that is all obstacle: nothing valid can be drawn.
/// let full = BoxesSpace::new(vec![0.0], vec![1.0], vec![AlignedBox::new(vec![0.0], vec![1.0])]).unwrap();
/// assert!(roadmap_monitor::sampler::draw(&full, 1, 0, 100).is_none());
/// ```
pub fn draw<S: Sampler + ?Sized>(
    sampler: &S,
    count: usize,
    seed: u64,
    max_attempts: u64,
) -> Option<Vec<Vec<f64>>> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::with_capacity(count);
    let mut q = vec![0.0; sampler.dimension()];
    let mut attempts = 0u64;
    while out.len() < count {
        if attempts >= max_attempts {
            return None;
        }
        attempts += 1;
        if sampler.sample(&mut rng, &mut q) {
            out.push(q.clone());
        }
    }
    Some(out)
}
