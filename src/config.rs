//! The monitor's configuration: immutable once built.

use crate::criteria::Criterion;
use crate::error::{BuildError, ConfigurationError};
use serde::{Deserialize, Serialize};

/// What the usable fraction `x` is a fraction of: a component is usable when it holds at
/// least `x` times this many nodes.
///
/// ```
/// use roadmap_monitor::UsableBasis;
/// assert_eq!(UsableBasis::default(), UsableBasis::Largest);
/// assert_eq!("total".parse::<UsableBasis>(), Ok(UsableBasis::Total));
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum UsableBasis {
    /// The size of the largest component (the paper's definition).
    #[default]
    Largest,
    /// The number of nodes (the paper's experiments).
    Total,
}

impl std::str::FromStr for UsableBasis {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "largest" => Ok(Self::Largest),
            "total" => Ok(Self::Total),
            other => Err(format!("unknown usable basis {other:?} (largest or total)")),
        }
    }
}

impl std::fmt::Display for UsableBasis {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Largest => "largest",
            Self::Total => "total",
        })
    }
}

/// How the monitor finds out what a removed edge split (the figures are the same with
/// each; only the cost differs). See `docs/design.md` for the measurements behind the
/// default.
///
/// ```
/// use roadmap_monitor::SplitSearch;
/// assert_eq!(SplitSearch::default(), SplitSearch::Lockstep);
/// assert_eq!("one-sided".parse::<SplitSearch>(), Ok(SplitSearch::OneSided));
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SplitSearch {
    /// Search from both ends of the removed edge in lockstep: O(smaller part) when the
    /// component splits, and usually a few nodes when it does not (the searches meet).
    #[default]
    Lockstep,
    /// Search from one end until the other end or the whole side is found: the way
    /// OMPL's LazyPRM and PMPL relabel a component. O(that side) when it splits.
    OneSided,
    /// Recompute all components from scratch once per removal call
    /// ([`Monitor::remove_edges`](crate::Monitor::remove_edges) takes a batch):
    /// O(nodes + edges) each time. For comparison.
    Rebuild,
}

impl std::str::FromStr for SplitSearch {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "lockstep" => Ok(Self::Lockstep),
            "one-sided" => Ok(Self::OneSided),
            "rebuild" => Ok(Self::Rebuild),
            other => Err(format!(
                "unknown split search {other:?} (lockstep, one-sided or rebuild)"
            )),
        }
    }
}

/// Checks a configuration's dimension and values.
pub(crate) fn check_configuration(q: &[f64], dimension: usize) -> Result<(), ConfigurationError> {
    if q.len() != dimension {
        return Err(ConfigurationError::WrongDimension {
            expected: dimension,
            got: q.len(),
        });
    }
    match q.iter().position(|x| !x.is_finite()) {
        Some(index) => Err(ConfigurationError::NotFinite { index }),
        None => Ok(()),
    }
}

/// Everything a [`Monitor`](crate::Monitor) is built from: dimension, usable fraction and
/// basis, witnesses, and the convergence criterion. Immutable once built; make one with
/// [`MonitorConfig::builder`].
///
/// # Example
///
/// ```
/// use roadmap_monitor::{Criterion, MonitorConfig, UsableBasis};
///
/// let config = MonitorConfig::builder(2)
///     .usable_fraction(0.05)
///     .usable_basis(UsableBasis::Total)
///     .witnesses(vec![vec![0.1, 0.1], vec![0.9, 0.9]])
///     .criterion(Criterion::spec(4, 0.02, 0.1))
///     .build()?;
/// assert_eq!(config.witness_count(), 2);
/// assert_eq!(config.witness(1), &[0.9, 0.9]);
/// # Ok::<(), roadmap_monitor::BuildError>(())
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MonitorConfig {
    dimension: usize,
    usable_fraction: f64,
    usable_basis: UsableBasis,
    witnesses: Vec<f64>,
    criterion: Criterion,
    #[serde(default)]
    split_search: SplitSearch,
    #[serde(default = "default_confidence")]
    confidence: f64,
}

/// The default confidence level of the intervals.
pub const DEFAULT_CONFIDENCE: f64 = 0.95;

/// The largest confidence level accepted, `1 - 2^-52`: above it `0.5 + level / 2` rounds
/// to 1 in floating point and the intervals' normal quantile is infinite.
///
/// ```
/// assert!(roadmap_monitor::confidence::normal_quantile(roadmap_monitor::MAX_CONFIDENCE).is_finite());
/// ```
pub const MAX_CONFIDENCE: f64 = 1.0 - f64::EPSILON;

fn default_confidence() -> f64 {
    DEFAULT_CONFIDENCE
}

impl MonitorConfig {
    /// A builder for a `dimension`-D monitor with the defaults: `x = 0.01`, basis
    /// largest, no witnesses, [`Criterion::default`], intervals at 95% confidence.
    ///
    /// ```
    /// let c = roadmap_monitor::MonitorConfig::builder(3).build()?;
    /// assert_eq!(c.usable_fraction(), 0.01);
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn builder(dimension: usize) -> MonitorConfigBuilder {
        MonitorConfigBuilder {
            dimension,
            usable_fraction: 0.01,
            usable_basis: UsableBasis::Largest,
            witnesses: Ok(Vec::new()),
            criterion: Criterion::default(),
            split_search: SplitSearch::default(),
            confidence: DEFAULT_CONFIDENCE,
        }
    }

    /// The confidence level of the coverage and connectivity intervals.
    ///
    /// ```
    /// assert_eq!(roadmap_monitor::MonitorConfig::builder(1).build()?.confidence(), 0.95);
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn confidence(&self) -> f64 {
        self.confidence
    }

    /// How removed edges are searched for splits.
    ///
    /// ```
    /// use roadmap_monitor::{MonitorConfig, SplitSearch};
    /// let c = MonitorConfig::builder(2).split_search(SplitSearch::Rebuild).build()?;
    /// assert_eq!(c.split_search(), SplitSearch::Rebuild);
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn split_search(&self) -> SplitSearch {
        self.split_search
    }

    /// The dimension of configurations.
    ///
    /// ```
    /// assert_eq!(roadmap_monitor::MonitorConfig::builder(3).build()?.dimension(), 3);
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn dimension(&self) -> usize {
        self.dimension
    }

    /// The usable fraction `x`.
    ///
    /// ```
    /// assert_eq!(roadmap_monitor::MonitorConfig::builder(1).usable_fraction(0.5).build()?.usable_fraction(), 0.5);
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn usable_fraction(&self) -> f64 {
        self.usable_fraction
    }

    /// What `x` is a fraction of.
    ///
    /// ```
    /// use roadmap_monitor::UsableBasis;
    /// assert_eq!(roadmap_monitor::MonitorConfig::builder(1).build()?.usable_basis(), UsableBasis::Largest);
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn usable_basis(&self) -> UsableBasis {
        self.usable_basis
    }

    /// The number of witnesses `W`.
    ///
    /// ```
    /// assert_eq!(roadmap_monitor::MonitorConfig::builder(1).build()?.witness_count(), 0);
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn witness_count(&self) -> usize {
        self.witnesses.len() / self.dimension
    }

    /// Witness `i` (panics when `i >= witness_count()`).
    ///
    /// ```
    /// let c = roadmap_monitor::MonitorConfig::builder(1).witnesses(vec![vec![0.3]]).build()?;
    /// assert_eq!(c.witness(0), &[0.3]);
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn witness(&self, i: usize) -> &[f64] {
        &self.witnesses[i * self.dimension..(i + 1) * self.dimension]
    }

    /// The witnesses in order.
    ///
    /// ```
    /// let c = roadmap_monitor::MonitorConfig::builder(1).witnesses(vec![vec![0.3], vec![0.4]]).build()?;
    /// assert_eq!(c.witnesses().count(), 2);
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn witnesses(&self) -> impl ExactSizeIterator<Item = &[f64]> + '_ {
        self.witnesses.chunks_exact(self.dimension)
    }

    /// The convergence criterion.
    ///
    /// ```
    /// use roadmap_monitor::Criterion;
    /// assert_eq!(roadmap_monitor::MonitorConfig::builder(1).build()?.criterion(), &Criterion::default());
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn criterion(&self) -> &Criterion {
        &self.criterion
    }

    /// A builder starting from this config, to change some of it.
    ///
    /// ```
    /// let a = roadmap_monitor::MonitorConfig::builder(2).build()?;
    /// let b = a.to_builder().usable_fraction(0.2).build()?;
    /// assert_eq!((a.dimension(), b.usable_fraction()), (2, 0.2));
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn to_builder(&self) -> MonitorConfigBuilder {
        MonitorConfigBuilder {
            dimension: self.dimension,
            usable_fraction: self.usable_fraction,
            usable_basis: self.usable_basis,
            witnesses: Ok(self.witnesses().map(<[f64]>::to_vec).collect()),
            criterion: self.criterion.clone(),
            split_search: self.split_search,
            confidence: self.confidence,
        }
    }
}

/// Builds a [`MonitorConfig`]; see there.
#[derive(Clone, Debug)]
pub struct MonitorConfigBuilder {
    dimension: usize,
    usable_fraction: f64,
    usable_basis: UsableBasis,
    witnesses: Result<Vec<Vec<f64>>, BuildError>,
    criterion: Criterion,
    split_search: SplitSearch,
    confidence: f64,
}

impl MonitorConfigBuilder {
    /// The confidence level of the coverage and connectivity intervals, in (0, 1)
    /// (default 0.95; docs/convergence.md).
    ///
    /// ```
    /// use roadmap_monitor::MonitorConfig;
    /// assert_eq!(MonitorConfig::builder(1).confidence(0.9).build()?.confidence(), 0.9);
    /// assert!(MonitorConfig::builder(1).confidence(1.0).build().is_err());
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn confidence(mut self, level: f64) -> Self {
        self.confidence = level;
        self
    }

    /// The usable fraction `x` in [0, 1] (default 0.01).
    ///
    /// ```
    /// assert!(roadmap_monitor::MonitorConfig::builder(1).usable_fraction(f64::NAN).build().is_err());
    /// ```
    pub fn usable_fraction(mut self, x: f64) -> Self {
        self.usable_fraction = x;
        self
    }

    /// What `x` is a fraction of (default [`UsableBasis::Largest`]).
    ///
    /// ```
    /// use roadmap_monitor::{MonitorConfig, UsableBasis};
    /// assert_eq!(MonitorConfig::builder(1).usable_basis(UsableBasis::Total).build()?.usable_basis(), UsableBasis::Total);
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn usable_basis(mut self, basis: UsableBasis) -> Self {
        self.usable_basis = basis;
        self
    }

    /// The witnesses, given.
    ///
    /// ```
    /// let c = roadmap_monitor::MonitorConfig::builder(1).witnesses(vec![vec![0.5]]).build()?;
    /// assert_eq!(c.witness_count(), 1);
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn witnesses(mut self, witnesses: Vec<Vec<f64>>) -> Self {
        self.witnesses = Ok(witnesses);
        self
    }

    /// The dimension the config is built for (witness sampling checks the space's).
    pub(crate) fn configured_dimension(&self) -> usize {
        self.dimension
    }

    /// The witnesses, or why they could not be drawn (reported by `build`).
    pub(crate) fn drawn_witnesses(mut self, witnesses: Result<Vec<Vec<f64>>, BuildError>) -> Self {
        self.witnesses = witnesses;
        self
    }

    /// The convergence criterion (default [`Criterion::spec_default`]).
    ///
    /// ```
    /// use roadmap_monitor::{Criterion, MonitorConfig};
    /// let c = MonitorConfig::builder(1).criterion(Criterion::node_cap(9)).build()?;
    /// assert!(c.criterion().is_limit());
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn criterion(mut self, criterion: Criterion) -> Self {
        self.criterion = criterion;
        self
    }

    /// How removed edges are searched for splits (default [`SplitSearch::Lockstep`]).
    ///
    /// ```
    /// use roadmap_monitor::{MonitorConfig, SplitSearch};
    /// let c = MonitorConfig::builder(1).split_search(SplitSearch::OneSided).build()?;
    /// assert_eq!(c.split_search(), SplitSearch::OneSided);
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn split_search(mut self, search: SplitSearch) -> Self {
        self.split_search = search;
        self
    }

    /// Checks everything and builds the config.
    ///
    /// # Errors
    ///
    /// [`BuildError`]: a dimension of 0, `x` outside [0, 1], a witness of the wrong
    /// dimension or with a value that is not finite, a sampler that found too few valid
    /// witnesses, or a criterion parameter out of range.
    ///
    /// ```
    /// let err = roadmap_monitor::MonitorConfig::builder(2).witnesses(vec![vec![0.0]]).build().unwrap_err();
    /// assert_eq!(err.to_string(), "witness 0: has 1 values, expected 2");
    /// ```
    pub fn build(self) -> Result<MonitorConfig, BuildError> {
        if self.dimension == 0 {
            return Err(BuildError::ZeroDimension);
        }
        if !(0.0..=1.0).contains(&self.usable_fraction) {
            return Err(BuildError::UsableFraction(self.usable_fraction));
        }
        // The interval needs a finite normal quantile: above 1 - 2^-52 it is infinite.
        if !(self.confidence > 0.0
            && self.confidence < 1.0
            && crate::normal_quantile(self.confidence).is_finite())
        {
            return Err(BuildError::Confidence(self.confidence));
        }
        self.criterion.validate()?;
        let witnesses = self.witnesses?;
        let mut flat = Vec::with_capacity(witnesses.len() * self.dimension);
        for (index, w) in witnesses.iter().enumerate() {
            check_configuration(w, self.dimension)
                .map_err(|error| BuildError::Witness { index, error })?;
            flat.extend_from_slice(w);
        }
        Ok(MonitorConfig {
            dimension: self.dimension,
            usable_fraction: self.usable_fraction,
            usable_basis: self.usable_basis,
            witnesses: flat,
            criterion: self.criterion,
            split_search: self.split_search,
            confidence: self.confidence,
        })
    }
}

/// A [`MonitorConfig`] in a form that is safe to decode from untrusted bytes: the
/// criterion travels as JSON (serde_json bounds its nesting, bincode would recurse without
/// bound), and the whole is rebuilt through the validating builder.
#[derive(Serialize, Deserialize)]
pub(crate) struct PortableConfig {
    dimension: u64,
    usable_fraction: f64,
    usable_basis_total: bool,
    witnesses: Vec<f64>,
    criterion_json: String,
    confidence: f64,
}

impl PortableConfig {
    pub(crate) fn from_config(config: &MonitorConfig) -> Self {
        Self {
            dimension: config.dimension() as u64,
            usable_fraction: config.usable_fraction(),
            usable_basis_total: config.usable_basis() == UsableBasis::Total,
            witnesses: config.witnesses().flatten().copied().collect(),
            criterion_json: serde_json::to_string(config.criterion())
                .unwrap_or_else(|_| String::from("null")),
            confidence: config.confidence(),
        }
    }

    /// The config back, validated.
    ///
    /// # Errors
    ///
    /// [`PortableConfigError`] naming the part that is wrong. O(witness values).
    pub(crate) fn into_config(self) -> Result<MonitorConfig, PortableConfigError> {
        let dimension = usize::try_from(self.dimension)
            .ok()
            .filter(|&d| d >= 1)
            .ok_or(PortableConfigError::Dimension(self.dimension))?;
        if !self.witnesses.len().is_multiple_of(dimension) {
            return Err(PortableConfigError::WitnessValues {
                values: self.witnesses.len(),
                dimension,
            });
        }
        let criterion: Criterion = serde_json::from_str(&self.criterion_json)
            .map_err(|e| PortableConfigError::Criterion(e.to_string()))?;
        let witnesses = self
            .witnesses
            .chunks_exact(dimension)
            .map(<[f64]>::to_vec)
            .collect();
        MonitorConfig::builder(dimension)
            .usable_fraction(self.usable_fraction)
            .usable_basis(if self.usable_basis_total {
                UsableBasis::Total
            } else {
                UsableBasis::Largest
            })
            .witnesses(witnesses)
            .criterion(criterion)
            .confidence(self.confidence)
            .build()
            .map_err(PortableConfigError::Build)
    }
}

/// Why a [`PortableConfig`] (from a log header or a snapshot) is not a config.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum PortableConfigError {
    /// The dimension is 0 or does not fit a `usize`.
    Dimension(u64),
    /// The witness values do not make whole witnesses of the dimension.
    WitnessValues {
        /// How many values there are.
        values: usize,
        /// The dimension.
        dimension: usize,
    },
    /// The criterion's JSON does not decode (serde_json's message).
    Criterion(String),
    /// The builder refuses the parts (a witness, the fraction, the criterion's values...).
    Build(BuildError),
}

impl std::fmt::Display for PortableConfigError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Dimension(d) => write!(f, "dimension {d} is not a positive size"),
            Self::WitnessValues { values, dimension } => write!(
                f,
                "{values} witness values do not make whole {dimension}-D witnesses"
            ),
            Self::Criterion(message) => write!(f, "criterion: {message}"),
            Self::Build(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for PortableConfigError {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn portable_config_round_trip() {
        let config = MonitorConfig::builder(2)
            .usable_fraction(0.25)
            .usable_basis(UsableBasis::Total)
            .witnesses(vec![vec![0.1, 0.2], vec![0.3, 0.4]])
            .criterion(Criterion::spec(2, 0.02, 0.1) | Criterion::node_cap(10))
            .build()
            .unwrap();
        let back = PortableConfig::from_config(&config).into_config().unwrap();
        assert_eq!(back, config);
    }

    #[test]
    fn a_bad_portable_config_says_which_part_is_wrong() {
        let good = || PortableConfig::from_config(&MonitorConfig::builder(2).build().unwrap());
        let zero = PortableConfig {
            dimension: 0,
            ..good()
        };
        assert_eq!(
            zero.into_config().unwrap_err(),
            PortableConfigError::Dimension(0)
        );
        let ragged = PortableConfig {
            witnesses: vec![0.5; 3],
            ..good()
        };
        let err = ragged.into_config().unwrap_err();
        assert_eq!(
            err,
            PortableConfigError::WitnessValues {
                values: 3,
                dimension: 2
            }
        );
        assert_eq!(
            err.to_string(),
            "3 witness values do not make whole 2-D witnesses"
        );
        let criterion = PortableConfig {
            criterion_json: "{".into(),
            ..good()
        };
        assert!(matches!(
            criterion.into_config(),
            Err(PortableConfigError::Criterion(_))
        ));
        let fraction = PortableConfig {
            usable_fraction: 2.0,
            ..good()
        };
        assert_eq!(
            fraction.into_config().unwrap_err(),
            PortableConfigError::Build(BuildError::UsableFraction(2.0))
        );
    }
}
