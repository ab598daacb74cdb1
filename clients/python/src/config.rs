//! `MonitorConfig`: the settings of a monitor, checked when it is made.

use crate::errors::{build_error, value_error};
use crate::input;
use crate::space::{Space, witness_array};
use numpy::PyArray2;
use pyo3::prelude::*;
use roadmap_monitor::{Criterion, DEFAULT_CONFIDENCE, UsableBasis};

/// How to build a monitor; immutable once made, checked at once (``ValueError`` naming the
/// setting).
///
/// - ``witnesses``: a ``(W, dimension)`` float64 array or a list of configurations; or
///   ``witness_count`` witnesses drawn with ``seed`` from the monitor's scene (or uniformly
///   within a callable's bounds, kept where ``visible(q, q)``), the draws of
///   ``roadmap-monitor sidecar --witness-count N --seed S``.
/// - ``usable_fraction`` in [0, 1] of the ``usable_basis``: ``"largest"`` component or
///   ``"total"`` nodes (docs/metrics.md §2).
/// - ``criterion``: as the command line's ``--criterion``: ``"confident"``, ``"spec3b"``,
///   ``"none"``, with parameters as ``"NAME:key=value,..."`` (docs/convergence.md);
///   ``node_cap`` also stops at that many nodes (``criterion | node_cap``).
/// - ``confidence`` in (0, 1): the level of the coverage and connectivity intervals.
#[pyclass(frozen, module = "roadmap_monitor")]
#[derive(Clone)]
pub struct MonitorConfig {
    pub(crate) inner: roadmap_monitor::MonitorConfig,
    /// Witnesses to draw from the monitor's space: (count, seed).
    pub(crate) sample: Option<(usize, u64)>,
}

impl MonitorConfig {
    /// The Rust config for `space`, with the witnesses drawn when they are to be.
    pub fn resolve(&self, space: &Space) -> PyResult<roadmap_monitor::MonitorConfig> {
        match self.sample {
            None => Ok(self.inner.clone()),
            Some((count, seed)) => space
                .sample_witnesses(&self.inner, count, seed)?
                .map_err(|e| value_error(format!("witness_count: {e}"))),
        }
    }
}

#[pymethods]
impl MonitorConfig {
    #[new]
    #[pyo3(signature = (dimension, witnesses = None, *, witness_count = None, seed = 0,
        usable_fraction = 0.01, usable_basis = "largest", criterion = "confident",
        node_cap = None, confidence = DEFAULT_CONFIDENCE))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        dimension: usize,
        witnesses: Option<&Bound<'_, PyAny>>,
        witness_count: Option<usize>,
        seed: u64,
        usable_fraction: f64,
        usable_basis: &str,
        criterion: &str,
        node_cap: Option<u64>,
        confidence: f64,
    ) -> PyResult<Self> {
        let basis: UsableBasis = usable_basis
            .parse()
            .map_err(|e: String| value_error(format!("usable_basis: {e}")))?;
        let mut rule: Criterion = criterion.parse().map_err(build_error)?;
        if let Some(cap) = node_cap {
            rule = rule | Criterion::node_cap(cap);
        }
        let mut builder = roadmap_monitor::MonitorConfig::builder(dimension)
            .usable_fraction(usable_fraction)
            .usable_basis(basis)
            .criterion(rule)
            .confidence(confidence);
        if let Some(given) = witnesses {
            if witness_count.is_some() {
                return Err(value_error("give witnesses or witness_count, not both"));
            }
            let mut points = input::points(given, "witnesses")?;
            let (rows, columns) = (points.rows(), points.columns());
            if rows > 0 && columns != dimension {
                return Err(value_error(format!(
                    "witnesses: witness 0: has {columns} values, expected {dimension}"
                )));
            }
            let flat = points.flat();
            builder = builder.witnesses(
                (0..rows)
                    .map(|i| flat[i * columns..(i + 1) * columns].to_vec())
                    .collect(),
            );
        }
        let inner = builder.build().map_err(build_error)?;
        Ok(Self {
            inner,
            sample: witness_count.map(|count| (count, seed)),
        })
    }

    /// The number of values of a configuration.
    #[getter]
    fn dimension(&self) -> usize {
        self.inner.dimension()
    }

    /// The given witnesses as a ``(W, dimension)`` array (empty when they are to be drawn:
    /// ``Monitor.config`` holds the drawn ones).
    #[getter]
    fn witnesses<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let rows: Vec<Vec<f64>> = self.inner.witnesses().map(<[f64]>::to_vec).collect();
        witness_array(py, &rows, self.inner.dimension())
    }

    /// How many witnesses to draw, or ``None`` when they are given.
    #[getter]
    fn witness_count(&self) -> Option<usize> {
        self.sample.map(|(count, _)| count)
    }

    /// The usable fraction.
    #[getter]
    fn usable_fraction(&self) -> f64 {
        self.inner.usable_fraction()
    }

    /// ``"largest"`` or ``"total"``.
    #[getter]
    fn usable_basis(&self) -> String {
        self.inner.usable_basis().to_string()
    }

    /// The criterion's name, as reports' ``stopped_by`` gives it.
    #[getter]
    fn criterion(&self) -> String {
        self.inner.criterion().name()
    }

    /// The confidence level of the intervals.
    #[getter]
    fn confidence(&self) -> f64 {
        self.inner.confidence()
    }

    fn __repr__(&self) -> String {
        let witnesses = match self.sample {
            Some((count, seed)) => format!("witness_count={count}, seed={seed}"),
            None => format!("witnesses={}", self.inner.witness_count()),
        };
        format!(
            "MonitorConfig(dimension={}, {witnesses}, usable_fraction={}, usable_basis={:?}, criterion={:?}, confidence={})",
            self.inner.dimension(),
            self.inner.usable_fraction(),
            self.inner.usable_basis().to_string(),
            self.inner.criterion().name(),
            self.inner.confidence()
        )
    }
}
