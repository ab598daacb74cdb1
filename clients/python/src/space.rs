//! What the monitor asks: a built-in scene or a scene file (no Python call per question),
//! or the user's own `visible(p, q) -> bool` callable.

use crate::errors::{scene_error, value_error};
use crate::input;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;
use pyo3::types::PyTuple;
use roadmap_monitor::catalogue::{self, LoadedScene};
use roadmap_monitor::space::{BoundedVisibility, StateSpace};
use roadmap_monitor::{MonitorConfig, Visibility};
use std::panic::resume_unwind;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

/// The payload a monitor call unwinds with when the callable raised (through
/// `resume_unwind`, so that no panic message is printed); the exception waits in
/// [`Callable::failure`].
pub struct CallbackFailed;

/// The user's local planner: a Python callable, asked with the GIL taken for each question.
pub struct Callable {
    visible: Py<PyAny>,
    bounds: Option<(Vec<f64>, Vec<f64>)>,
    /// The first exception the callable raised in the current call; later questions of that
    /// call unwind at once.
    failure: Mutex<Option<PyErr>>,
    failed: AtomicBool,
}

impl Callable {
    fn ask(&self, p: &[f64], q: &[f64]) -> bool {
        if self.failed.load(Ordering::Acquire) {
            resume_unwind(Box::new(CallbackFailed));
        }
        let answer = Python::attach(|py| -> PyResult<bool> {
            let args = PyTuple::new(
                py,
                [PyArray1::from_slice(py, p), PyArray1::from_slice(py, q)],
            )?;
            let result = self.visible.bind(py).call1(args)?;
            result.extract::<bool>().map_err(|_| {
                pyo3::exceptions::PyTypeError::new_err(format!(
                    "visible(p, q) returned {}, not a bool",
                    result
                        .repr()
                        .map(|r| r.to_string())
                        .unwrap_or_else(|_| "?".into())
                ))
            })
        });
        match answer {
            Ok(seen) => seen,
            Err(error) => {
                let mut slot = self.failure.lock().unwrap_or_else(|p| p.into_inner());
                if slot.is_none() {
                    *slot = Some(error);
                }
                self.failed.store(true, Ordering::Release);
                resume_unwind(Box::new(CallbackFailed));
            }
        }
    }

    /// The exception of the failed call, and the callable ready for the next one.
    pub fn take_failure(&self) -> Option<PyErr> {
        self.failed.store(false, Ordering::Release);
        self.failure
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .take()
    }
}

impl Visibility for Callable {
    fn visible(&self, p: &[f64], q: &[f64]) -> bool {
        self.contains(p) && self.contains(q) && self.ask(p, q)
    }
    fn visible_inside(&self, p: &[f64], q: &[f64]) -> bool {
        self.ask(p, q)
    }
    fn contains(&self, q: &[f64]) -> bool {
        match &self.bounds {
            None => true,
            Some((lower, upper)) => q
                .iter()
                .zip(lower.iter().zip(upper))
                .all(|(&x, (&lo, &hi))| lo <= x && x <= hi),
        }
    }
    fn dimension(&self) -> Option<usize> {
        self.bounds.as_ref().map(|(lower, _)| lower.len())
    }
}

/// The local planner of a monitor.
#[derive(Clone)]
pub enum Space {
    Scene(Arc<dyn StateSpace + Send + Sync>),
    Callable(Arc<Callable>),
}

impl Space {
    /// The callable, when the questions go to Python.
    pub fn callable(&self) -> Option<&Callable> {
        match self {
            Space::Scene(_) => None,
            Space::Callable(c) => Some(c),
        }
    }

    /// `config` with `count` witnesses drawn as `MonitorConfigBuilder::sample_witnesses`
    /// does: in the scene's space, or uniformly in the callable's bounds.
    pub fn sample_witnesses(
        &self,
        config: &MonitorConfig,
        count: usize,
        seed: u64,
    ) -> PyResult<Result<MonitorConfig, roadmap_monitor::BuildError>> {
        let builder = config.to_builder();
        Ok(match self {
            Space::Scene(space) => builder.sample_witnesses(&**space, count, seed).build(),
            Space::Callable(c) => {
                let (lower, upper) = c.bounds.as_ref().ok_or_else(|| {
                    value_error("witness_count: sampling witnesses for a callable needs lower and upper bounds")
                })?;
                builder
                    .sample_witnesses(&BoundedVisibility::new(c, lower, upper), count, seed)
                    .build()
            }
        })
    }
}

impl Visibility for Space {
    #[inline]
    fn visible(&self, p: &[f64], q: &[f64]) -> bool {
        match self {
            Space::Scene(s) => s.visible(p, q),
            Space::Callable(c) => c.visible(p, q),
        }
    }
    #[inline]
    fn visible_inside(&self, p: &[f64], q: &[f64]) -> bool {
        match self {
            Space::Scene(s) => s.visible_inside(p, q),
            Space::Callable(c) => c.visible_inside(p, q),
        }
    }
    #[inline]
    fn contains(&self, q: &[f64]) -> bool {
        match self {
            Space::Scene(s) => s.contains(q),
            Space::Callable(c) => c.contains(q),
        }
    }
    fn dimension(&self) -> Option<usize> {
        match self {
            Space::Scene(s) => Some(s.state_dimension()),
            Space::Callable(c) => c.dimension(),
        }
    }
}

/// A scene the monitor asks in Rust, without the GIL: a built-in name or a scene file.
///
/// ``Scene("boxes-2d")``, ``Scene("hook")``, ``Scene("path/to/scene.json")``, or
/// ``Scene.from_json(text)``. The built-in names are ``Scene.builtin_names()``; the file
/// formats are those of ``roadmap-monitor --scene`` (docs/scene-format.md). A bad name or
/// file raises ``ValueError`` naming the path and the field.
#[pyclass(frozen, module = "roadmap_monitor")]
pub struct Scene {
    pub(crate) loaded: LoadedScene,
}

#[pymethods]
impl Scene {
    #[new]
    #[pyo3(signature = (scene, /))]
    fn new(scene: &str) -> PyResult<Self> {
        Ok(Self {
            loaded: catalogue::load_scene(scene).map_err(scene_error)?,
        })
    }

    /// The scene of a JSON text; `name` names it in errors.
    #[staticmethod]
    #[pyo3(signature = (text, name = "inline"))]
    fn from_json(text: &str, name: &str) -> PyResult<Self> {
        Ok(Self {
            loaded: catalogue::parse_scene(name, text).map_err(scene_error)?,
        })
    }

    /// The names of the built-in scenes.
    #[staticmethod]
    fn builtin_names() -> Vec<&'static str> {
        catalogue::builtin_scene_names()
    }

    /// The built-in name, or the path the scene was read from.
    #[getter]
    fn name(&self) -> &str {
        &self.loaded.name
    }

    /// The number of values of a configuration.
    #[getter]
    fn dimension(&self) -> usize {
        self.loaded.space.state_dimension()
    }

    /// The lower bounds of C-space.
    #[getter]
    fn lower<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.loaded.space.lower())
    }

    /// The upper bounds of C-space.
    #[getter]
    fn upper<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        PyArray1::from_slice(py, self.loaded.space.upper())
    }

    /// FNV-1a of the scene's canonical JSON: the sidecar's scene check.
    #[getter]
    fn fingerprint(&self) -> u64 {
        self.loaded.fingerprint
    }

    /// Whether `q` is a valid configuration (in C-free).
    fn is_valid(&self, q: &Bound<'_, PyAny>) -> PyResult<bool> {
        let q = self.checked(q, "q")?;
        Ok(self.loaded.space.is_valid(&q))
    }

    /// Whether the scene's local planner connects `p` and `q` (the monitor's question).
    fn visible(&self, p: &Bound<'_, PyAny>, q: &Bound<'_, PyAny>) -> PyResult<bool> {
        let (p, q) = (self.checked(p, "p")?, self.checked(q, "q")?);
        Ok(self.loaded.space.visible(&p, &q))
    }

    /// `count` valid configurations drawn uniformly with the seed, as a `(count, dimension)`
    /// array: the witnesses `roadmap-monitor sidecar --witness-count COUNT --seed SEED` samples.
    #[pyo3(signature = (count, seed = 0))]
    fn sample_witnesses<'py>(
        &self,
        py: Python<'py>,
        count: usize,
        seed: u64,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let space = &*self.loaded.space;
        let config = py
            .detach(|| {
                MonitorConfig::builder(space.state_dimension())
                    .sample_witnesses(space, count, seed)
                    .build()
            })
            .map_err(|e| value_error(format!("witness_count: {e}")))?;
        let rows: Vec<Vec<f64>> = config.witnesses().map(<[f64]>::to_vec).collect();
        witness_array(py, &rows, space.state_dimension())
    }

    fn __repr__(&self) -> String {
        format!(
            "Scene({:?}, dimension={})",
            self.loaded.name,
            self.loaded.space.state_dimension()
        )
    }
}

impl Scene {
    fn checked(&self, q: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<f64>> {
        let q = input::point(q, what)?;
        let d = self.loaded.space.state_dimension();
        if q.len() != d {
            return Err(value_error(format!(
                "{what}: has {} values, expected {d}",
                q.len()
            )));
        }
        Ok(q)
    }
}

/// Rows of `dimension` values as a 2-D array (shape `(0, dimension)` when empty).
pub fn witness_array<'py>(
    py: Python<'py>,
    rows: &[Vec<f64>],
    dimension: usize,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    if rows.is_empty() {
        return Ok(PyArray2::zeros(py, [0, dimension], false));
    }
    PyArray2::from_vec2(py, rows).map_err(|e| value_error(e.to_string()))
}

/// The local planner of `Monitor(...)` or `Monitor.restore(...)`: a scene, or a callable
/// with optional bounds.
pub fn space_of(
    scene: Option<&Bound<'_, PyAny>>,
    visible: Option<&Bound<'_, PyAny>>,
    lower: Option<&Bound<'_, PyAny>>,
    upper: Option<&Bound<'_, PyAny>>,
) -> PyResult<Space> {
    match (scene, visible) {
        (Some(_), Some(_)) => Err(value_error("give scene or visible, not both")),
        (None, None) => Err(value_error(
            "give scene (a built-in name, a scene file or a Scene) or visible (a callable visible(p, q) -> bool)",
        )),
        (Some(scene), None) => {
            if lower.is_some() || upper.is_some() {
                return Err(value_error(
                    "lower and upper are for a visible callable; a scene has its own bounds",
                ));
            }
            if let Ok(s) = scene.cast::<Scene>() {
                return Ok(Space::Scene(s.get().loaded.space.clone()));
            }
            let name: String = scene.extract().map_err(|_| {
                pyo3::exceptions::PyTypeError::new_err(
                    "scene: expected a str (a built-in name or a file) or a Scene",
                )
            })?;
            let loaded = catalogue::load_scene(&name).map_err(scene_error)?;
            Ok(Space::Scene(loaded.space))
        }
        (None, Some(visible)) => {
            if !visible.is_callable() {
                return Err(pyo3::exceptions::PyTypeError::new_err(
                    "visible: expected a callable visible(p, q) -> bool",
                ));
            }
            let bounds = match (lower, upper) {
                (None, None) => None,
                (Some(lower), Some(upper)) => {
                    let (lower, upper) =
                        (input::point(lower, "lower")?, input::point(upper, "upper")?);
                    if lower.len() != upper.len() {
                        return Err(value_error(format!(
                            "lower has {} values, upper {}",
                            lower.len(),
                            upper.len()
                        )));
                    }
                    for (i, (lo, hi)) in lower.iter().zip(&upper).enumerate() {
                        if !(lo.is_finite() && hi.is_finite() && lo <= hi && (hi - lo).is_finite())
                        {
                            return Err(value_error(format!(
                                "bounds[{i}]: lower {lo} and upper {hi} must be finite with lower <= upper"
                            )));
                        }
                    }
                    Some((lower, upper))
                }
                _ => return Err(value_error("give both lower and upper bounds, or neither")),
            };
            Ok(Space::Callable(Arc::new(Callable {
                visible: visible.clone().unbind(),
                bounds,
                failure: Mutex::new(None),
                failed: AtomicBool::new(false),
            })))
        }
    }
}
