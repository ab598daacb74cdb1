//! The events a planner streams into a monitor.

use serde::{Deserialize, Serialize};

/// One roadmap change, as a planner makes it; the JSON-lines event stream of SPEC §5 is
/// one of these per line.
///
/// # Example
///
/// ```
/// use roadmap_monitor::Event;
///
/// let e: Event = serde_json::from_str(r#"{"op": "node", "id": 0, "q": [0.1, 0.1]}"#)?;
/// assert_eq!(e, Event::Node { id: 0, q: vec![0.1, 0.1] });
/// assert_eq!(serde_json::to_string(&Event::Checkpoint)?, r#"{"op":"checkpoint"}"#);
/// # Ok::<(), serde_json::Error>(())
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "op", rename_all = "snake_case", deny_unknown_fields)]
pub enum Event {
    /// A node with its configuration.
    Node {
        /// The planner's id for the node.
        id: u64,
        /// Its configuration.
        q: Vec<f64>,
    },
    /// An undirected edge between two existing nodes.
    Edge {
        /// One endpoint.
        a: u64,
        /// The other endpoint.
        b: u64,
    },
    /// The removal of an edge.
    RemoveEdge {
        /// One endpoint.
        a: u64,
        /// The other endpoint.
        b: u64,
    },
    /// The removal of a node and its edges.
    RemoveNode {
        /// The node's id.
        id: u64,
    },
    /// A checkpoint: compute the figures now.
    Checkpoint,
}
