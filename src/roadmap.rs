//! The domain roadmap: a frozen graph of configurations, as planners hand it over and
//! `compare` reads it. Its serde form is the roadmap file of
//! `docs/scene-format.md`.

use serde::{Deserialize, Serialize};

/// One node of a roadmap: the planner's id and its configuration.
///
/// ```
/// let n = roadmap_monitor::RoadmapNode { id: 7, q: vec![0.9, 0.1] };
/// assert_eq!(n.id, 7);
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoadmapNode {
    /// The node's id.
    pub id: u64,
    /// Its configuration.
    pub q: Vec<f64>,
}

/// A roadmap: nodes with ids and configurations, and undirected edges as id pairs.
///
/// ```
/// use roadmap_monitor::{Roadmap, RoadmapNode};
/// let r = Roadmap {
///     nodes: vec![RoadmapNode { id: 0, q: vec![0.1] }, RoadmapNode { id: 1, q: vec![0.2] }],
///     edges: vec![[0, 1]],
/// };
/// assert_eq!((r.nodes.len(), r.edges.len()), (2, 1));
/// ```
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Roadmap {
    /// The nodes.
    pub nodes: Vec<RoadmapNode>,
    /// The edges.
    #[serde(default)]
    pub edges: Vec<[u64; 2]>,
}
