//! Stand-ins for the core's `Monitor::add_nodes` and `Monitor::check_edge` until they land.

use roadmap_monitor::{AddEdgeError, AddNodeError, ConfigurationError, Monitor, Visibility};
use std::collections::HashSet;

/// Node `position` of the batch and why it is refused.
pub struct BatchRefusal {
    pub position: usize,
    pub error: AddNodeError,
}

pub fn add_nodes<V: Visibility>(
    monitor: &mut Monitor<V>,
    ids: &[u64],
    values: &[f64],
    stride: usize,
) -> Result<(), BatchRefusal> {
    let d = monitor.config().dimension();
    let mut seen = HashSet::with_capacity(ids.len());
    for (position, &id) in ids.iter().enumerate() {
        let q = &values[position * stride..(position + 1) * stride];
        let refuse = |error| Err(BatchRefusal { position, error });
        let configuration = |error| AddNodeError::Configuration { id, error };
        if stride != d {
            return refuse(configuration(ConfigurationError::WrongDimension {
                expected: d,
                got: stride,
            }));
        }
        if let Some(index) = q.iter().position(|x| !x.is_finite()) {
            return refuse(configuration(ConfigurationError::NotFinite { index }));
        }
        if !monitor.visibility().contains(q) {
            return refuse(configuration(ConfigurationError::OutOfBounds));
        }
        if monitor.contains_node(id) || !seen.insert(id) {
            return refuse(AddNodeError::DuplicateId(id));
        }
    }
    for (position, &id) in ids.iter().enumerate() {
        monitor
            .add_node(id, &values[position * stride..(position + 1) * stride])
            .map_err(|error| BatchRefusal { position, error })?;
    }
    Ok(())
}

pub fn check_edge<V: Visibility>(monitor: &Monitor<V>, a: u64, b: u64) -> Result<(), AddEdgeError> {
    if !monitor.contains_node(a) {
        return Err(AddEdgeError::UnknownNode(a));
    }
    if !monitor.contains_node(b) {
        return Err(AddEdgeError::UnknownNode(b));
    }
    if a == b {
        return Err(AddEdgeError::SelfLoop(a));
    }
    Ok(())
}
