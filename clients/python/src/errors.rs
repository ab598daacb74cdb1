//! The library's errors as Python exceptions: `ValueError` (or `TypeError`) for bad values,
//! a `MonitorError` subclass when the monitor's state refuses the call. Every message is the
//! library's own.

use pyo3::exceptions::{PyException, PyValueError};
use pyo3::prelude::*;
use roadmap_monitor::catalogue::LoadSceneError;
use roadmap_monitor::log::SnapshotError;
use roadmap_monitor::{
    AddEdgeError, AddNodeError, AddNodesError, BuildError, RemoveEdgeError, RemoveNodeError,
};

pyo3::create_exception!(
    roadmap_monitor,
    MonitorError,
    PyException,
    "The monitor's state refuses the call (the base of the module's own exceptions). The \
     monitor is unchanged."
);
pyo3::create_exception!(
    roadmap_monitor,
    DuplicateIdError,
    MonitorError,
    "A node id exists already, or a removed node came back with another configuration."
);
pyo3::create_exception!(
    roadmap_monitor,
    UnknownNodeError,
    MonitorError,
    "A node id is not a node of the roadmap."
);
pyo3::create_exception!(
    roadmap_monitor,
    NoSuchEdgeError,
    MonitorError,
    "Both nodes exist but no edge joins them."
);
pyo3::create_exception!(
    roadmap_monitor,
    RoadmapFullError,
    MonitorError,
    "The roadmap holds the most nodes the monitor can index (2^32 - 2)."
);
pyo3::create_exception!(
    roadmap_monitor,
    PoisonedError,
    MonitorError,
    "An earlier failure left this monitor unusable (a visibility callable raised with \
     rollback=False, or an internal error); build or restore another."
);

pub fn value_error(message: impl Into<String>) -> PyErr {
    PyValueError::new_err(message.into())
}

pub fn build_error(error: BuildError) -> PyErr {
    value_error(error.to_string())
}

pub fn scene_error(error: LoadSceneError) -> PyErr {
    value_error(error.to_string())
}

pub fn snapshot_error(error: SnapshotError) -> PyErr {
    value_error(format!("snapshot: {error}"))
}

pub fn add_node_error(error: AddNodeError) -> PyErr {
    let message = error.to_string();
    add_node_error_saying(&error, message)
}

/// The exception of `error` with another message. Built without the GIL (the monitor's
/// thread makes them), as every error here.
fn add_node_error_saying(error: &AddNodeError, message: String) -> PyErr {
    match error {
        AddNodeError::Configuration { .. } => value_error(message),
        AddNodeError::DuplicateId(_) | AddNodeError::ChangedConfiguration(_) => {
            DuplicateIdError::new_err(message)
        }
        AddNodeError::Full => RoadmapFullError::new_err(message),
    }
}

/// A refused batch: the node's exception, with the batch position in the message.
pub fn add_nodes_error(error: AddNodesError) -> PyErr {
    match &error {
        AddNodesError::Node { error: node, .. } => add_node_error_saying(node, error.to_string()),
        AddNodesError::Count { .. } => value_error(error.to_string()),
    }
}

pub fn add_edge_error(error: AddEdgeError) -> PyErr {
    let message = error.to_string();
    add_edge_error_saying(&error, message)
}

/// A refused edge of a batch, its message after `at` (the argument and position).
pub fn add_edge_error_at(error: AddEdgeError, at: &str) -> PyErr {
    let message = format!("{at}: {error}");
    add_edge_error_saying(&error, message)
}

fn add_edge_error_saying(error: &AddEdgeError, message: String) -> PyErr {
    match error {
        AddEdgeError::UnknownNode(_) => UnknownNodeError::new_err(message),
        AddEdgeError::SelfLoop(_) => value_error(message),
    }
}

pub fn remove_edge_error(error: RemoveEdgeError) -> PyErr {
    let message = error.to_string();
    match error {
        RemoveEdgeError::UnknownNode(_) => UnknownNodeError::new_err(message),
        RemoveEdgeError::NoSuchEdge(..) => NoSuchEdgeError::new_err(message),
    }
}

pub fn remove_node_error(error: RemoveNodeError) -> PyErr {
    UnknownNodeError::new_err(error.to_string())
}

/// Registers the exception types on the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("MonitorError", py.get_type::<MonitorError>())?;
    m.add("DuplicateIdError", py.get_type::<DuplicateIdError>())?;
    m.add("UnknownNodeError", py.get_type::<UnknownNodeError>())?;
    m.add("NoSuchEdgeError", py.get_type::<NoSuchEdgeError>())?;
    m.add("RoadmapFullError", py.get_type::<RoadmapFullError>())?;
    m.add("PoisonedError", py.get_type::<PoisonedError>())?;
    Ok(())
}
