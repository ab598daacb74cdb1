//! What the monitor reports.

use serde::{Deserialize, Serialize};

/// The figures of one roadmap (docs/metrics.md §2).
///
/// ```
/// use roadmap_monitor::{Monitor, MonitorConfig, space::BoxesSpace};
/// let mut m = Monitor::new(MonitorConfig::builder(2).witnesses(vec![vec![0.5, 0.5]]).build()?, BoxesSpace::unit(2))?;
/// m.add_node(0, &[0.1, 0.1])?;
/// let f = m.figures();
/// assert_eq!((f.nodes, f.components, f.witness_connectable, f.coverage), (1, 1, 1, 1.0));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Figures {
    /// Number of nodes.
    pub nodes: u64,
    /// Number of distinct edges.
    pub edges: u64,
    /// Number of connected components.
    pub components: u64,
    /// Number of usable components.
    pub usable_components: u64,
    /// Size of the largest component (0 when empty).
    pub largest_component: u64,
    /// Number of witnesses `W`.
    pub witnesses: u64,
    /// Witnesses that see at least one usable component.
    pub witness_connectable: u64,
    /// `witness_connectable / W` (0 when `W = 0`).
    pub coverage: f64,
    /// Unordered pairs of distinct witnesses that both see one same usable component.
    pub witness_queries: u64,
    /// `witness_queries / (W (W - 1) / 2)` (0 when `W < 2`).
    pub connectivity: f64,
    /// Nodes in usable components over nodes (0 when empty).
    pub efficiency: f64,
    /// Lower end of the Wilson interval of coverage at the config's confidence
    /// ([`MonitorConfig::confidence`](crate::MonitorConfig::confidence)): the roadmap's
    /// coverage of the whole free space, of which `coverage` is the witnesses' estimate.
    /// `[0, 1]` when `W = 0`.
    #[serde(default)]
    pub coverage_low: f64,
    /// Upper end of the coverage interval.
    #[serde(default = "one")]
    pub coverage_high: f64,
    /// Lower end of the interval of connectivity (a U-statistic over witness pairs;
    /// [`connectivity_interval`](crate::connectivity_interval)). `[0, 1]` when `W < 2`.
    #[serde(default)]
    pub connectivity_low: f64,
    /// Upper end of the connectivity interval.
    #[serde(default = "one")]
    pub connectivity_high: f64,
}

fn one() -> f64 {
    1.0
}

impl Figures {
    /// The figures as a JSON object with the docs/metrics.md §2 names.
    ///
    /// ```
    /// let v = roadmap_monitor::Figures::default().to_json();
    /// assert_eq!(v["usable_components"], 0);
    /// ```
    pub fn to_json(&self) -> serde_json::Map<String, serde_json::Value> {
        match serde_json::to_value(self) {
            Ok(serde_json::Value::Object(map)) => map,
            _ => unreachable!("Figures serializes to an object"),
        }
    }
}

/// What a checkpoint reports: the docs/metrics.md §6 `replay` figures.
///
/// ```
/// use roadmap_monitor::{Monitor, MonitorConfig, space::BoxesSpace};
/// let mut m = Monitor::new(MonitorConfig::builder(2).build()?, BoxesSpace::unit(2))?;
/// m.add_node(0, &[0.1, 0.1])?;
/// let r = m.checkpoint();
/// assert_eq!((r.checkpoint, r.revealing, r.trapped, r.new_nodes), (1, 1, 0, 1));
/// assert_eq!(r.to_json()["checkpoint"], 1);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CheckpointReport {
    /// The checkpoint's number, 1-based.
    pub checkpoint: u64,
    /// The figures of the roadmap now.
    pub figures: Figures,
    /// Revealing nodes of the roadmap now against the roadmap at the previous checkpoint.
    pub revealing: u64,
    /// Trapped nodes of the roadmap now against the roadmap at the previous checkpoint.
    pub trapped: u64,
    /// Nodes added since the previous checkpoint.
    pub new_nodes: u64,
    /// Visibility queries the monitor has made so far.
    pub oracle_calls: u64,
    /// Whether the convergence criterion says converged (docs/metrics.md §3b by default).
    pub converged: bool,
    /// The name of the criterion that holds, or `None`.
    pub stopped_by: Option<String>,
}

impl CheckpointReport {
    /// One flat JSON object with the docs/metrics.md §6 `replay` names.
    ///
    /// ```
    /// # use roadmap_monitor::{Monitor, MonitorConfig, space::BoxesSpace};
    /// # let mut m = Monitor::new(MonitorConfig::builder(2).build()?, BoxesSpace::unit(2))?;
    /// let line = m.checkpoint().to_json();
    /// assert!(line["stopped_by"].is_null() && line["nodes"] == 0);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn to_json(&self) -> serde_json::Value {
        let mut map = serde_json::Map::new();
        map.insert("checkpoint".into(), self.checkpoint.into());
        map.extend(self.figures.to_json());
        map.insert("revealing".into(), self.revealing.into());
        map.insert("trapped".into(), self.trapped.into());
        map.insert("new_nodes".into(), self.new_nodes.into());
        map.insert("oracle_calls".into(), self.oracle_calls.into());
        map.insert("converged".into(), self.converged.into());
        map.insert(
            "stopped_by".into(),
            self.stopped_by
                .clone()
                .map_or(serde_json::Value::Null, Into::into),
        );
        serde_json::Value::Object(map)
    }
}

/// The ids behind the last checkpoint's counts, for plots and debugging; see
/// [`Monitor::checkpoint_details`](crate::Monitor::checkpoint_details).
///
/// ```
/// let d = roadmap_monitor::CheckpointDetails::default();
/// assert!(d.revealing.is_empty() && d.trapped.is_empty() && d.uncovered_witnesses.is_empty());
/// ```
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct CheckpointDetails {
    /// Ids of the revealing nodes, in insertion order.
    pub revealing: Vec<u64>,
    /// Ids of the trapped nodes, in insertion order.
    pub trapped: Vec<u64>,
    /// Positions of the witnesses that see no usable component.
    pub uncovered_witnesses: Vec<usize>,
}
