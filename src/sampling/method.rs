//! The sampler interface shared by the five node generation methods.

use super::{BasicSampler, BridgeSampler, GaussianSampler, MedialAxisSampler, ObstacleSampler};
use crate::space::StateSpace;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// The five node generation methods of the paper's study.
///
/// ```
/// use roadmap_monitor::sampling::Method;
/// let m: Method = "gauss".parse()?;
/// assert_eq!(m, Method::Gauss);
/// assert_eq!(m.paper_name(), "GaussPRM");
/// assert!("uniform".parse::<Method>().unwrap_err().to_string().contains("basic, obprm"));
/// # Ok::<(), roadmap_monitor::sampling::UnknownMethodError>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// BasicPRM: uniform sampling (Kavraki, Svestka, Latombe, Overmars 1996).
    Basic,
    /// OBPRM: obstacle-based sampling (Amato, Bayazit, Dale, Jones, Vallejo 1998).
    Obprm,
    /// GaussPRM: Gaussian sampling (Boor, Overmars, van der Stappen 1999).
    Gauss,
    /// Bridge-Test (Hsu, Jiang, Reif, Sun 2003).
    Bridge,
    /// MAPRM: medial-axis sampling (Wilmarth, Amato, Stiller 1999).
    Maprm,
}

impl Method {
    /// All five, in the paper's order of Table 2.
    ///
    /// ```
    /// assert_eq!(roadmap_monitor::sampling::Method::ALL.len(), 5);
    /// ```
    pub const ALL: [Method; 5] = [
        Method::Basic,
        Method::Obprm,
        Method::Gauss,
        Method::Bridge,
        Method::Maprm,
    ];

    /// The command-line name (`basic`, `obprm`, `gauss`, `bridge`, `maprm`).
    ///
    /// ```
    /// assert_eq!(roadmap_monitor::sampling::Method::Bridge.name(), "bridge");
    /// ```
    pub fn name(self) -> &'static str {
        match self {
            Method::Basic => "basic",
            Method::Obprm => "obprm",
            Method::Gauss => "gauss",
            Method::Bridge => "bridge",
            Method::Maprm => "maprm",
        }
    }

    /// The name the paper prints (`BasicPRM`, `OBPRM`, `GaussPRM`, `Bridge-Test`, `MAPRM`).
    ///
    /// ```
    /// assert_eq!(roadmap_monitor::sampling::Method::Maprm.paper_name(), "MAPRM");
    /// ```
    pub fn paper_name(self) -> &'static str {
        match self {
            Method::Basic => "BasicPRM",
            Method::Obprm => "OBPRM",
            Method::Gauss => "GaussPRM",
            Method::Bridge => "Bridge-Test",
            Method::Maprm => "MAPRM",
        }
    }

    /// A sampler of this method over `space`.
    ///
    /// # Errors
    ///
    /// [`SampleError::InvalidSettings`] for settings out of range;
    /// [`SampleError::NoClearance`] for MAPRM on a space without clearance queries.
    ///
    /// ```
    /// use rand::SeedableRng;
    /// use roadmap_monitor::sampling::{Method, SamplerSettings};
    /// use roadmap_monitor::space::BoxesSpace;
    /// let space = BoxesSpace::unit(2);
    /// let mut s = Method::Basic.sampler(&space, &SamplerSettings::default())?;
    /// let mut q = [0.0; 2];
    /// s.generate(&mut rand_chacha::ChaCha8Rng::seed_from_u64(1), &mut q)?;
    /// assert_eq!(s.counts().validity_checks, 1);
    /// # Ok::<(), roadmap_monitor::sampling::SampleError>(())
    /// ```
    pub fn sampler<'a, S: StateSpace + ?Sized>(
        self,
        space: &'a S,
        settings: &SamplerSettings,
    ) -> Result<Box<dyn NodeSampler + 'a>, SampleError> {
        settings.validate()?;
        Ok(match self {
            Method::Basic => Box::new(BasicSampler::new(space, settings)),
            Method::Obprm => Box::new(ObstacleSampler::new(space, settings)),
            Method::Gauss => Box::new(GaussianSampler::new(space, settings)),
            Method::Bridge => Box::new(BridgeSampler::new(space, settings)),
            Method::Maprm => Box::new(MedialAxisSampler::new(space, settings)?),
        })
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A sampler name that is none of the five; lists the valid ones.
///
/// ```
/// let e = "rrt".parse::<roadmap_monitor::sampling::Method>().unwrap_err();
/// assert_eq!(e.name, "rrt");
/// ```
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnknownMethodError {
    /// The name given.
    pub name: String,
}

impl fmt::Display for UnknownMethodError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let names: Vec<_> = Method::ALL.iter().map(|m| m.name()).collect();
        write!(
            f,
            "unknown sampler {:?} (valid: {})",
            self.name,
            names.join(", ")
        )
    }
}

impl std::error::Error for UnknownMethodError {}

impl FromStr for Method {
    type Err = UnknownMethodError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Method::ALL
            .iter()
            .copied()
            .find(|m| m.name() == s)
            .ok_or_else(|| UnknownMethodError {
                name: s.to_string(),
            })
    }
}

/// What a sampler has spent so far.
///
/// ```
/// let c = roadmap_monitor::sampling::SampleCounts::default();
/// assert_eq!((c.validity_checks, c.clearance_queries, c.nodes, c.attempts), (0, 0, 0, 0));
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SampleCounts {
    /// Validity checks (`StateSpace::is_valid` calls): the paper's #CD NodeGen.
    pub validity_checks: u64,
    /// Clearance queries (`StateSpace::clearance` calls), counted apart.
    pub clearance_queries: u64,
    /// Nodes produced.
    pub nodes: u64,
    /// Attempts made (an attempt draws a fresh start configuration).
    pub attempts: u64,
}

/// The knobs of the samplers. Lengths are fractions of the extent of each axis of the
/// bounds (`upper - lower`), so that one setting suits scenes of any size.
///
/// ```
/// let s = roadmap_monitor::sampling::SamplerSettings::default();
/// assert_eq!(s.max_attempts, 100_000);
/// assert!(s.validate().is_ok());
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SamplerSettings {
    /// Attempts per node before [`SampleError::GaveUp`].
    pub max_attempts: u64,
    /// GaussPRM: standard deviation of the partner's offset on each axis.
    pub gauss_sigma: f64,
    /// Bridge-Test: standard deviation of the far end's offset on each axis.
    pub bridge_sigma: f64,
    /// OBPRM: step along the random direction out of the obstacle.
    pub obprm_step: f64,
    /// OBPRM: bisections between the last colliding and the first free step.
    pub obprm_bisections: u32,
    /// MAPRM: step of the clearance hill climb (and of its finite differences).
    pub maprm_step: f64,
    /// MAPRM: most hill-climb steps per sample.
    pub maprm_max_steps: u32,
    /// MAPRM: count the faces of the bounds as walls in the clearance (else the
    /// clearance of the reference space grows without end away from its obstacles).
    pub bounds_as_walls: bool,
    /// Keep a node only if the local planner accepts the motion from it to itself
    /// (one more validity check per candidate node). A local planner with a safety
    /// margin (the robot scenes' `safe` planner) refuses valid configurations closer than
    /// its margin to an obstacle; without this check OBPRM's bisection puts nodes there,
    /// and no edge can ever leave them.
    pub local_planner_check: bool,
}

impl Default for SamplerSettings {
    fn default() -> Self {
        Self {
            max_attempts: 100_000,
            gauss_sigma: 0.05,
            bridge_sigma: 0.1,
            obprm_step: 0.01,
            obprm_bisections: 4,
            maprm_step: 0.01,
            maprm_max_steps: 2000,
            bounds_as_walls: true,
            local_planner_check: false,
        }
    }
}

impl SamplerSettings {
    /// Checks every field.
    ///
    /// # Errors
    ///
    /// [`SampleError::InvalidSettings`] naming the field: `max_attempts` 0, a length that
    /// is not finite and positive, or `maprm_max_steps` 0.
    ///
    /// ```
    /// let mut s = roadmap_monitor::sampling::SamplerSettings::default();
    /// s.gauss_sigma = -1.0;
    /// assert!(s.validate().unwrap_err().to_string().contains("gauss_sigma"));
    /// ```
    pub fn validate(&self) -> Result<(), SampleError> {
        let bad = |field: &'static str, message: &str| {
            Err(SampleError::InvalidSettings {
                field,
                message: message.to_string(),
            })
        };
        if self.max_attempts == 0 {
            return bad("max_attempts", "must be at least 1");
        }
        for (field, v) in [
            ("gauss_sigma", self.gauss_sigma),
            ("bridge_sigma", self.bridge_sigma),
            ("obprm_step", self.obprm_step),
            ("maprm_step", self.maprm_step),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(field, "must be a finite number above 0");
            }
        }
        if self.maprm_max_steps == 0 {
            return bad("maprm_max_steps", "must be at least 1");
        }
        Ok(())
    }
}

/// Why a sampler produced no node.
///
/// ```
/// use roadmap_monitor::sampling::{Method, SampleError};
/// let e = SampleError::GaveUp { method: Method::Bridge, attempts: 10 };
/// assert!(e.to_string().contains("10 attempts"));
/// ```
#[derive(Clone, Debug, PartialEq)]
pub enum SampleError {
    /// No valid node after the bounded number of attempts.
    GaveUp {
        /// The method.
        method: Method,
        /// Attempts made for this node.
        attempts: u64,
    },
    /// MAPRM needs [`StateSpace::clearance`] and the space answers `None`.
    NoClearance,
    /// The output slice does not have the space's dimension.
    WrongLength {
        /// The space's dimension.
        expected: usize,
        /// The length given.
        got: usize,
    },
    /// A setting out of range.
    InvalidSettings {
        /// The field of [`SamplerSettings`].
        field: &'static str,
        /// What is wrong.
        message: String,
    },
}

impl fmt::Display for SampleError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SampleError::GaveUp { method, attempts } => write!(
                f,
                "{} found no valid node in {attempts} attempts (raise max_attempts, or the scene has almost no free space of the kind this method looks for)",
                method.paper_name()
            ),
            SampleError::NoClearance => {
                f.write_str("MAPRM needs clearance queries, and this space does not answer them")
            }
            SampleError::WrongLength { expected, got } => {
                write!(f, "output has {got} values, expected {expected}")
            }
            SampleError::InvalidSettings { field, message } => write!(f, "{field}: {message}"),
        }
    }
}

impl std::error::Error for SampleError {}

/// A node generation method: produces valid configurations one at a time, counting the
/// collision checks it spends.
///
/// ```
/// use rand::SeedableRng;
/// use roadmap_monitor::sampling::{Method, NodeSampler, SamplerSettings};
/// use roadmap_monitor::space::{BoxesSpace, StateSpace};
/// let space = BoxesSpace::unit(2);
/// let mut sampler = Method::Obprm.sampler(&space, &SamplerSettings::default())?;
/// let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
/// let mut q = [0.0; 2];
/// // No obstacle: OBPRM finds no colliding start and gives up after its attempts.
/// assert!(sampler.generate(&mut rng, &mut q).is_err());
/// # Ok::<(), roadmap_monitor::sampling::SampleError>(())
/// ```
pub trait NodeSampler {
    /// The method.
    fn method(&self) -> Method;

    /// Writes one valid configuration into `out`.
    ///
    /// # Errors
    ///
    /// [`SampleError::GaveUp`] after [`SamplerSettings::max_attempts`] attempts;
    /// [`SampleError::WrongLength`] when `out` does not have the space's dimension.
    fn generate(&mut self, rng: &mut ChaCha8Rng, out: &mut [f64]) -> Result<(), SampleError>;

    /// What the sampler has spent so far.
    fn counts(&self) -> SampleCounts;
}

/// Draws `count` nodes with `method` and a generator seeded with `seed`: witnesses (with
/// [`Method::Basic`], uniform in C-free) or the paper's Section 5 witness mix.
///
/// # Errors
///
/// As [`Method::sampler`] and [`NodeSampler::generate`]: [`SampleError::GaveUp`] when
/// one node takes more than `settings.max_attempts` attempts.
///
/// ```
/// use roadmap_monitor::sampling::{sample_nodes, Method, SamplerSettings};
/// use roadmap_monitor::space::BoxesSpace;
/// let space = BoxesSpace::unit(2);
/// let w = sample_nodes(&space, Method::Basic, &SamplerSettings::default(), 10, 7)?;
/// assert_eq!(w.len(), 10);
/// assert_eq!(w, sample_nodes(&space, Method::Basic, &SamplerSettings::default(), 10, 7)?);
/// # Ok::<(), roadmap_monitor::sampling::SampleError>(())
/// ```
pub fn sample_nodes<S: StateSpace + ?Sized>(
    space: &S,
    method: Method,
    settings: &SamplerSettings,
    count: usize,
    seed: u64,
) -> Result<Vec<Vec<f64>>, SampleError> {
    use rand::SeedableRng;
    let mut sampler = method.sampler(space, settings)?;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // Grown as states arrive: a count the space cannot fill must not reserve memory first.
    let mut out = Vec::with_capacity(count.min(1 << 12));
    for _ in 0..count {
        let mut q = vec![0.0; space.state_dimension()];
        sampler.generate(&mut rng, &mut q)?;
        out.push(q);
    }
    Ok(out)
}
