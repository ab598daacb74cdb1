//! The figures and the checkpoint report as Python objects. Their fields are those of the
//! core's serde form (`Figures::to_json`, `CheckpointReport::to_json`): a figure the core
//! adds reaches Python with no change here.

use pyo3::exceptions::PyAttributeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use serde_json::Value;

/// A JSON value as the Python value `json.loads` would give.
pub fn to_python<'py>(py: Python<'py>, value: &Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match value {
        Value::Null => py.None().into_bound(py),
        Value::Bool(b) => b.into_pyobject(py)?.to_owned().into_any(),
        Value::Number(n) => {
            if let Some(u) = n.as_u64() {
                u.into_pyobject(py)?.into_any()
            } else if let Some(i) = n.as_i64() {
                i.into_pyobject(py)?.into_any()
            } else {
                n.as_f64().unwrap_or(f64::NAN).into_pyobject(py)?.into_any()
            }
        }
        Value::String(s) => s.into_pyobject(py)?.into_any(),
        Value::Array(items) => {
            let list = PyList::empty(py);
            for item in items {
                list.append(to_python(py, item)?)?;
            }
            list.into_any()
        }
        Value::Object(map) => object(py, map)?.into_any(),
    })
}

fn object<'py>(
    py: Python<'py>,
    map: &serde_json::Map<String, Value>,
) -> PyResult<Bound<'py, PyDict>> {
    let dict = PyDict::new(py);
    for (k, v) in map {
        dict.set_item(k, to_python(py, v)?)?;
    }
    Ok(dict)
}

/// Fields in the core's order, read as attributes.
struct Fields {
    dict: Py<PyDict>,
}

impl Fields {
    fn new(py: Python<'_>, map: &serde_json::Map<String, Value>) -> PyResult<Self> {
        Ok(Self {
            dict: object(py, map)?.unbind(),
        })
    }

    fn get<'py>(&self, py: Python<'py>, name: &str, class: &str) -> PyResult<Bound<'py, PyAny>> {
        self.dict
            .bind(py)
            .get_item(name)?
            .ok_or_else(|| PyAttributeError::new_err(format!("{class} has no field {name:?}")))
    }

    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        self.dict.bind(py).copy()
    }

    fn repr(&self, py: Python<'_>, class: &str) -> PyResult<String> {
        let mut parts = Vec::new();
        for (k, v) in self.dict.bind(py).iter() {
            parts.push(format!("{}={}", k.str()?, v.repr()?));
        }
        Ok(format!("{class}({})", parts.join(", ")))
    }

    fn interval<'py>(
        &self,
        py: Python<'py>,
        low: &str,
        high: &str,
        class: &str,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        Ok((self.get(py, low, class)?, self.get(py, high, class)?))
    }

    fn dir(&self, py: Python<'_>, extra: &[&str]) -> Vec<String> {
        let mut names: Vec<String> = self
            .dict
            .bind(py)
            .keys()
            .iter()
            .map(|k| k.to_string())
            .collect();
        names.extend(extra.iter().map(|s| s.to_string()));
        names
    }
}

/// The methods `Figures` and `Report` share: fields as attributes, `to_dict()`, the
/// intervals, equality, `dir()` and `repr()`.
macro_rules! field_methods {
    ($class:ident, $name:literal, [$($extra:literal),*], { $($more:tt)* }) => {
        #[pymethods]
        impl $class {
            fn __getattr__<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyAny>> {
                self.fields.get(py, name, $name)
            }

            /// Every field, as a dict with the names of docs/metrics.md (§2 for the
            /// figures, §6 for a report: one line of ``roadmap-monitor replay --json``).
            fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
                self.fields.to_dict(py)
            }

            /// ``(coverage_low, coverage_high)``.
            #[getter]
            fn coverage_interval<'py>(
                &self,
                py: Python<'py>,
            ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
                self.fields.interval(py, "coverage_low", "coverage_high", $name)
            }

            /// ``(connectivity_low, connectivity_high)``.
            #[getter]
            fn connectivity_interval<'py>(
                &self,
                py: Python<'py>,
            ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
                self.fields.interval(py, "connectivity_low", "connectivity_high", $name)
            }

            fn __eq__(&self, py: Python<'_>, other: &Bound<'_, PyAny>) -> PyResult<bool> {
                match other.cast::<$class>() {
                    Ok(o) => self.fields.dict.bind(py).eq(o.get().fields.dict.bind(py)),
                    Err(_) => Ok(false),
                }
            }

            fn __dir__(&self, py: Python<'_>) -> Vec<String> {
                self.fields.dir(
                    py,
                    &["to_dict", "coverage_interval", "connectivity_interval" $(, $extra)*],
                )
            }

            fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
                self.fields.repr(py, $name)
            }

            $($more)*
        }
    };
}

/// The docs/metrics.md §2 figures of the roadmap now, as ``Monitor.figures()`` gives them.
///
/// Fields: ``nodes``, ``edges``, ``components``, ``usable_components``,
/// ``largest_component``, ``witnesses``, ``witness_connectable``, ``coverage``,
/// ``witness_queries``, ``connectivity``, ``efficiency``, ``coverage_low``,
/// ``coverage_high``, ``connectivity_low``, ``connectivity_high`` (the intervals at the
/// config's confidence); ``to_dict()`` gives them all.
#[pyclass(frozen, module = "roadmap_monitor")]
pub struct Figures {
    fields: Fields,
}

impl Figures {
    pub fn new(py: Python<'_>, figures: &roadmap_monitor::Figures) -> PyResult<Self> {
        Ok(Self {
            fields: Fields::new(py, &figures.to_json())?,
        })
    }
}

field_methods!(Figures, "Figures", [], {});

/// What ``Monitor.checkpoint()`` reports: the docs/metrics.md §6 ``replay`` figures.
///
/// Fields: ``checkpoint`` (1-based), every field of ``Figures`` (``nodes`` ...
/// ``connectivity_high``), ``revealing`` and ``trapped`` (against the previous checkpoint),
/// ``new_nodes``, ``oracle_calls``, ``ruled_out_chance`` (the smallest chance per node of
/// progress the quiet run rules out, 1 when none yet), ``quiet_nodes`` (nodes since the
/// last checkpoint that made progress), ``converged`` and ``stopped_by`` (the name of the
/// criterion that holds, or ``None``). ``to_dict()`` is one line of ``roadmap-monitor
/// replay --json``; ``figures`` the ``Figures`` part.
#[pyclass(frozen, module = "roadmap_monitor")]
pub struct Report {
    fields: Fields,
    figures: Py<Figures>,
}

impl Report {
    pub fn new(py: Python<'_>, report: &roadmap_monitor::CheckpointReport) -> PyResult<Self> {
        let Value::Object(map) = report.to_json() else {
            unreachable!("a report serializes to an object");
        };
        Ok(Self {
            fields: Fields::new(py, &map)?,
            figures: Py::new(py, Figures::new(py, &report.figures)?)?,
        })
    }
}

field_methods!(Report, "Report", ["figures"], {
    /// The figures of the roadmap at this checkpoint.
    #[getter]
    fn figures(&self, py: Python<'_>) -> Py<Figures> {
        self.figures.clone_ref(py)
    }
});
