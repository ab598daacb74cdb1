//! `Monitor`: the roadmap monitor in the planner's process.

use crate::config::MonitorConfig;
use crate::errors::{
    PoisonedError, add_edge_error, add_node_error, build_error, remove_edge_error,
    remove_node_error, snapshot_error, value_error,
};
use crate::input;
use crate::report::{Figures, Report};
use crate::space::{CallbackFailed, Space, space_of, witness_array};
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use roadmap_monitor::log::Snapshot;
use roadmap_monitor::{AddNodesError, Configurations};
use std::panic::{AssertUnwindSafe, catch_unwind};

type Core = roadmap_monitor::Monitor<Space>;

/// The roadmap monitor: keeps the docs/metrics.md figures of a growing (or shrinking)
/// roadmap up to date as the planner adds nodes and edges, and says when it has converged.
///
/// The local planner is either ``scene`` (a built-in name such as ``"boxes-2d"`` or
/// ``"hook"``, a scene file, or a ``Scene``), asked in Rust without the GIL, or
/// ``visible``, a callable ``visible(p, q) -> bool`` taking two 1-D float64 arrays, asked
/// with the GIL for each question; ``lower`` and ``upper`` then bound C-space (nodes and
/// witnesses outside are refused; needed to draw witnesses). An exception raised in
/// ``visible`` reaches the caller of ``checkpoint()`` or ``figures()`` unchanged; with
/// ``rollback=True`` (the default; a copy of the monitor's state per such call) the
/// monitor is then as it was before the call, with ``rollback=False`` it is poisoned
/// (every later call raises ``PoisonedError``).
///
/// Errors: ``ValueError`` (or ``TypeError``) for bad values (NaN, wrong shape, dtype or
/// dimension, out of bounds, a self-loop), a ``MonitorError`` subclass when the state
/// refuses (``DuplicateIdError``, ``UnknownNodeError``, ``NoSuchEdgeError``,
/// ``RoadmapFullError``, ``PoisonedError``). A refused call changes nothing; batch calls
/// are all or none.
///
/// One thread at a time: a call from another thread while one runs raises
/// ``RuntimeError`` (already borrowed).
#[pyclass(module = "roadmap_monitor")]
pub struct Monitor {
    core: Core,
    rollback: bool,
    poisoned: Option<String>,
}

fn panic_text(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "unknown panic payload".to_string()
    }
}

impl Monitor {
    fn usable(&self) -> PyResult<()> {
        match &self.poisoned {
            Some(why) => Err(PoisonedError::new_err(format!(
                "the monitor is unusable after an earlier failure ({why}); build or restore another"
            ))),
            None => Ok(()),
        }
    }

    /// Runs a call that asks no question; a panic (a bug) poisons the monitor.
    fn edit<T>(&mut self, call: impl FnOnce(&mut Core) -> PyResult<T>) -> PyResult<T> {
        self.usable()?;
        match catch_unwind(AssertUnwindSafe(|| call(&mut self.core))) {
            Ok(result) => result,
            Err(payload) => Err(self.poison_after_panic(&*payload)),
        }
    }

    fn poison_after_panic(&mut self, payload: &(dyn std::any::Any + Send)) -> PyErr {
        let why = format!("internal error: {}", panic_text(payload));
        self.poisoned = Some(why.clone());
        PoisonedError::new_err(format!(
            "{why} (a bug in roadmap-monitor: please report it); the monitor is unusable now"
        ))
    }

    /// Runs a call that asks the local planner, without the GIL. A callable that raises
    /// leaves the monitor as it was (rollback) or poisoned.
    fn ask<T: Send>(
        &mut self,
        py: Python<'_>,
        call: impl FnOnce(&mut Core) -> T + Send,
    ) -> PyResult<T> {
        self.usable()?;
        let calls_python = self.core.visibility().callable().is_some();
        let saved = (calls_python && self.rollback).then(|| self.core.clone());
        let core = &mut self.core;
        let outcome = py.detach(|| catch_unwind(AssertUnwindSafe(|| call(core))));
        match outcome {
            Ok(value) => Ok(value),
            Err(payload) if payload.is::<CallbackFailed>() => {
                let error = self
                    .core
                    .visibility()
                    .callable()
                    .and_then(|c| c.take_failure())
                    .unwrap_or_else(|| PyRuntimeError::new_err("the visible callable failed"));
                match saved {
                    Some(before) => self.core = before,
                    None => {
                        self.poisoned = Some(format!(
                            "the visible callable raised {error} with rollback=False"
                        ))
                    }
                }
                Err(error)
            }
            Err(payload) => Err(self.poison_after_panic(&*payload)),
        }
    }

    fn build(
        config: roadmap_monitor::MonitorConfig,
        space: Space,
        rollback: bool,
        py: Python<'_>,
    ) -> PyResult<Self> {
        let core = Core::new(config, space).map_err(build_error)?;
        let _ = py;
        Ok(Self {
            core,
            rollback,
            poisoned: None,
        })
    }
}

/// Draws witnesses in the callable's bounds with the GIL released (the callable takes it
/// for each question); an exception raised there reaches the caller.
fn resolve_config(
    py: Python<'_>,
    config: &MonitorConfig,
    space: &Space,
) -> PyResult<roadmap_monitor::MonitorConfig> {
    let outcome = py.detach(|| catch_unwind(AssertUnwindSafe(|| config.resolve(space))));
    match outcome {
        Ok(resolved) => resolved,
        Err(payload) if payload.is::<CallbackFailed>() => Err(space
            .callable()
            .and_then(|c| c.take_failure())
            .unwrap_or_else(|| PyRuntimeError::new_err("the visible callable failed"))),
        Err(payload) => Err(PyRuntimeError::new_err(format!(
            "internal error while drawing witnesses: {} (a bug in roadmap-monitor: please report it)",
            panic_text(&*payload)
        ))),
    }
}

#[pymethods]
impl Monitor {
    #[new]
    #[pyo3(signature = (config, scene = None, *, visible = None, lower = None, upper = None, rollback = true))]
    fn new(
        py: Python<'_>,
        config: &Bound<'_, MonitorConfig>,
        scene: Option<&Bound<'_, PyAny>>,
        visible: Option<&Bound<'_, PyAny>>,
        lower: Option<&Bound<'_, PyAny>>,
        upper: Option<&Bound<'_, PyAny>>,
        rollback: bool,
    ) -> PyResult<Self> {
        let space = space_of(scene, visible, lower, upper)?;
        let resolved = resolve_config(py, config.get(), &space)?;
        Self::build(resolved, space, rollback, py)
    }

    /// A monitor in the state of ``snapshot`` (bytes of ``Monitor.snapshot()``), asking
    /// the local planner given as to ``Monitor(...)`` (a snapshot holds no local planner:
    /// pass the same one again). It goes on exactly as the snapshotted monitor would.
    /// Raises ``ValueError`` for bytes that are not a whole, valid snapshot, or a local
    /// planner of another dimension.
    #[staticmethod]
    #[pyo3(signature = (snapshot, scene = None, *, visible = None, lower = None, upper = None, rollback = true))]
    fn restore(
        py: Python<'_>,
        snapshot: &[u8],
        scene: Option<&Bound<'_, PyAny>>,
        visible: Option<&Bound<'_, PyAny>>,
        lower: Option<&Bound<'_, PyAny>>,
        upper: Option<&Bound<'_, PyAny>>,
        rollback: bool,
    ) -> PyResult<Self> {
        let space = space_of(scene, visible, lower, upper)?;
        let snapshot = Snapshot::read_from(snapshot).map_err(snapshot_error)?;
        let core = py
            .detach(|| Core::restore(snapshot, space))
            .map_err(snapshot_error)?;
        Ok(Self {
            core,
            rollback,
            poisoned: None,
        })
    }

    /// Adds node ``id`` (an int in [0, 2^64)) at configuration ``q`` (a 1-D float64 array
    /// or a sequence of floats). O(1) amortized; asks nothing.
    fn add_node(&mut self, id: &Bound<'_, PyAny>, q: &Bound<'_, PyAny>) -> PyResult<()> {
        let id = input::id(id, "id")?;
        let q = input::point(q, "q")?;
        self.edit(|core| core.add_node(id, &q).map_err(add_node_error))
    }

    /// Adds ``len(ids)`` nodes: ``ids[i]`` (a 1-D integer array or list) at ``qs[i]`` (a
    /// ``(n, dimension)`` float64 array, read in place, or a list of configurations). One
    /// call, all or none: the whole batch is checked first (ids repeated within it
    /// included), and a refusal names the first bad node and adds none. O(n) amortized.
    fn add_nodes(&mut self, ids: &Bound<'_, PyAny>, qs: &Bound<'_, PyAny>) -> PyResult<()> {
        let ids = input::ids(ids, "ids")?;
        let mut qs = input::points(qs, "qs")?;
        if qs.rows() != ids.len() {
            return Err(value_error(format!(
                "ids has {} entries but qs has {} rows",
                ids.len(),
                qs.rows()
            )));
        }
        if ids.is_empty() {
            return self.usable();
        }
        let stride = qs.columns();
        let values = qs.flat();
        self.edit(|core| {
            core.add_nodes(&ids, Configurations::flat(values, stride))
                .map_err(|error| match &error {
                    AddNodesError::Node { error: node, .. } => {
                        add_node_error(node.clone()).with_message(error.to_string())
                    }
                    AddNodesError::Count { .. } => value_error(error.to_string()),
                })
        })
    }

    /// Adds the undirected edge ``a``-``b``; returns whether it was new (a repeated edge
    /// changes nothing). O(1) amortized; asks nothing.
    fn add_edge(&mut self, a: &Bound<'_, PyAny>, b: &Bound<'_, PyAny>) -> PyResult<bool> {
        let (a, b) = (input::id(a, "a")?, input::id(b, "b")?);
        self.edit(|core| core.add_edge(a, b).map_err(add_edge_error))
    }

    /// Adds the edges of ``pairs`` (an ``(n, 2)`` integer array or a list of id pairs);
    /// returns how many were new. All or none: a bad pair (an unknown node, a self-loop)
    /// adds no edge. O(n) amortized; asks nothing.
    fn add_edges(&mut self, pairs: &Bound<'_, PyAny>) -> PyResult<u64> {
        let pairs = input::pairs(pairs, "pairs")?;
        self.edit(|core| {
            for (i, &(a, b)) in pairs.iter().enumerate() {
                core.check_edge(a, b)
                    .map_err(|e| add_edge_error(e).with_prefix(&format!("pairs[{i}]")))?;
            }
            let mut added = 0;
            for &(a, b) in &pairs {
                added += core.add_edge(a, b).map_err(add_edge_error)? as u64;
            }
            Ok(added)
        })
    }

    /// Removes the edge ``a``-``b`` (a lazy planner dropping an edge it found invalid).
    /// Every figure stays exact; the cost is a split search bounded by the smaller part.
    fn remove_edge(&mut self, a: &Bound<'_, PyAny>, b: &Bound<'_, PyAny>) -> PyResult<()> {
        let (a, b) = (input::id(a, "a")?, input::id(b, "b")?);
        self.edit(|core| core.remove_edge(a, b).map_err(remove_edge_error))
    }

    /// Removes node ``id`` and its edges. It may come back later only with the same
    /// configuration.
    fn remove_node(&mut self, id: &Bound<'_, PyAny>) -> PyResult<()> {
        let id = input::id(id, "id")?;
        self.edit(|core| core.remove_node(id).map_err(remove_node_error))
    }

    /// Closes a checkpoint: the figures now, revealing and trapped nodes against the
    /// previous checkpoint, and the criterion's verdict, as a ``Report``. Asks the local
    /// planner (each pair at most once per run), without the GIL.
    fn checkpoint(&mut self, py: Python<'_>) -> PyResult<Report> {
        let report = self.ask(py, |core| core.checkpoint())?;
        Report::new(py, &report)
    }

    /// The figures of the roadmap now, without closing a checkpoint. Asks the witnesses
    /// about the nodes added since the last read, without the GIL.
    fn figures(&mut self, py: Python<'_>) -> PyResult<Figures> {
        let figures = self.ask(py, |core| core.figures())?;
        Figures::new(py, &figures)
    }

    /// Whether the convergence criterion held at the last checkpoint. O(1).
    fn converged(&self) -> PyResult<bool> {
        self.usable()?;
        Ok(self.core.converged())
    }

    /// Whether the planner should stop: converged, or a limit such as ``node_cap``
    /// reached, at the last checkpoint. O(1).
    fn should_stop(&self) -> PyResult<bool> {
        self.usable()?;
        Ok(self.core.should_stop())
    }

    /// The whole state of the monitor but its local planner, as bytes (the versioned,
    /// CRC-checked snapshot file of ``roadmap-monitor``). O(state size).
    fn snapshot<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        self.usable()?;
        let mut bytes = Vec::new();
        self.core
            .snapshot()
            .write_to(&mut bytes)
            .map_err(snapshot_error)?;
        Ok(PyBytes::new(py, &bytes))
    }

    /// The last checkpoint's report, or ``None`` before the first.
    #[getter]
    fn last_report(&self, py: Python<'_>) -> PyResult<Option<Report>> {
        self.usable()?;
        self.core
            .last_report()
            .map(|r| Report::new(py, r))
            .transpose()
    }

    /// Whether ``id`` is a node now.
    fn contains_node(&self, id: &Bound<'_, PyAny>) -> PyResult<bool> {
        self.usable()?;
        Ok(self.core.contains_node(input::id(id, "id")?))
    }

    /// The configuration of node ``id`` as a 1-D array, or ``None`` when it is not a node.
    fn configuration<'py>(
        &self,
        py: Python<'py>,
        id: &Bound<'_, PyAny>,
    ) -> PyResult<Option<Bound<'py, PyArray1<f64>>>> {
        self.usable()?;
        let id = input::id(id, "id")?;
        Ok(self
            .core
            .configuration(id)
            .map(|q| PyArray1::from_slice(py, q)))
    }

    /// The config the monitor was built with (its witnesses drawn, when they were to be).
    #[getter]
    fn config(&self) -> MonitorConfig {
        MonitorConfig {
            inner: self.core.config().clone(),
            sample: None,
        }
    }

    /// The witnesses as a ``(W, dimension)`` array.
    #[getter]
    fn witnesses<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let config = self.core.config();
        let rows: Vec<Vec<f64>> = config.witnesses().map(<[f64]>::to_vec).collect();
        witness_array(py, &rows, config.dimension())
    }

    /// The number of values of a configuration.
    #[getter]
    fn dimension(&self) -> usize {
        self.core.config().dimension()
    }

    /// Live nodes. O(1).
    #[getter]
    fn nodes(&self) -> u64 {
        self.core.nodes()
    }

    /// Distinct edges. O(1).
    #[getter]
    fn edges(&self) -> u64 {
        self.core.edges()
    }

    /// Connected components. O(1).
    #[getter]
    fn components(&self) -> u64 {
        self.core.components()
    }

    /// Visibility questions asked so far. O(1).
    #[getter]
    fn oracle_calls(&self) -> u64 {
        self.core.oracle_calls()
    }

    /// Whether an earlier failure left the monitor unusable.
    #[getter]
    fn poisoned(&self) -> bool {
        self.poisoned.is_some()
    }

    fn __len__(&self) -> usize {
        self.core.nodes() as usize
    }

    fn __repr__(&self) -> String {
        format!(
            "Monitor(dimension={}, nodes={}, edges={}, components={}, witnesses={}, criterion={:?}{})",
            self.core.config().dimension(),
            self.core.nodes(),
            self.core.edges(),
            self.core.components(),
            self.core.config().witness_count(),
            self.core.config().criterion().name(),
            if self.poisoned.is_some() {
                ", poisoned"
            } else {
                ""
            }
        )
    }
}

/// The same exception type with another message.
trait Reword {
    fn with_message(self, message: String) -> PyErr;
    fn with_prefix(self, prefix: &str) -> PyErr;
}

impl Reword for PyErr {
    fn with_message(self, message: String) -> PyErr {
        Python::attach(|py| match self.get_type(py).call1((message,)) {
            Ok(value) => PyErr::from_value(value),
            Err(_) => self,
        })
    }
    fn with_prefix(self, prefix: &str) -> PyErr {
        let message = Python::attach(|py| format!("{prefix}: {}", self.value(py)));
        self.with_message(message)
    }
}
