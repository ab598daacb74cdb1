//! # roadmap-monitor
//!
//! Tells a sampling-based motion planner when its roadmap has stopped getting better.
//!
//! The metrics are those of Morales, Pearce, Vargas and Amato, *Metrics for Comparing
//! C-Space Roadmaps* (TR05-012): witness **coverage** and **connectivity**, **usable**
//! components, **revealing** and **trapped** nodes, **efficiency**, and **convergence**.
//! The paper recomputes them after each batch; a [`Monitor`] keeps them up to date online
//! and incrementally as a planner streams node and edge insertions, at a cost
//! proportional to what changed, and equal to a recomputation from the definitions.
//!
//! Roadmaps may also shrink: [`Monitor::remove_edge`], [`Monitor::remove_edges`] and
//! [`Monitor::remove_node`] (a lazy PRM dropping edges it found invalid, a planner
//! pruning) keep every figure exact. Components split by a search from both ends of the
//! removed edge in lockstep, whose cost is bounded by the smaller part
//! ([`SplitSearch`]); witness sightings are kept as facts, so no question is ever asked
//! twice, with or without removals.
//!
//! The vocabulary is a planner engineer's: the user implements [`Visibility`] (the local
//! planner, OMPL's `MotionValidator`), builds an immutable [`MonitorConfig`], and composes
//! stopping rules from [`Criterion`]s with `&` and `|` (OMPL's termination conditions).
//!
//! # Example
//!
//! ```
//! use roadmap_monitor::space::{AlignedBox, BoxesSpace};
//! use roadmap_monitor::{Criterion, Monitor, MonitorConfig};
//!
//! // The exact reference space `boxes`: a square with a wall that has a door.
//! let space = BoxesSpace::new(
//!     vec![0.0, 0.0],
//!     vec![1.0, 1.0],
//!     vec![
//!         AlignedBox::new(vec![0.45, 0.0], vec![0.55, 0.4]),
//!         AlignedBox::new(vec![0.45, 0.6], vec![0.55, 1.0]),
//!     ],
//! )?;
//! let config = MonitorConfig::builder(2)
//!     .sample_witnesses(&space, 50, 7)
//!     .criterion(Criterion::default() | Criterion::node_cap(10_000))
//!     .build()?;
//! let mut monitor = Monitor::new(config, &space)?;
//!
//! // A planner adds nodes and the edges its local planner found...
//! monitor.add_node(1, &[0.2, 0.5])?;
//! monitor.add_node(2, &[0.5, 0.5])?;
//! monitor.add_node(3, &[0.8, 0.5])?;
//! monitor.add_edge(1, 2)?;
//! monitor.add_edge(2, 3)?;
//! // ...and asks after each batch.
//! let report = monitor.checkpoint();
//! assert_eq!(report.figures.components, 1);
//! assert_eq!(report.revealing, 3); // against the empty roadmap before it
//! assert!(!monitor.converged()); // the default criterion needs two checkpoints at least
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! # Features
//!
//! - `scene` (default): rigid and articulated robots among parry3d obstacles.
//! - `ipc` (default): the iceoryx2 sidecar and its clients.
//! - `cli` (default): the `roadmap-monitor` command.
//! - `capi` (default): the C ABI of [`ffi`] (`clients/c/roadmap_monitor_capi.h`), built
//!   into the `cdylib` and `staticlib`.
//! - `sqlite` (default): [`sweep::write_database`], a merged sweep in OMPL's benchmark
//!   database (rusqlite with its bundled SQLite).
//!
//! # Choices the definitions (docs/metrics.md) leave open
//!
//! - Witnesses are compared by position; a witness equal to a node is still a witness
//!   (it sees the node only if the local planner says so).
//! - In [`compare`](compare::compare), a node of one roadmap and a node of the other are
//!   the same node when they share id *and* configuration.
//! - `add_edge` returns whether the edge was new; a repeated edge changes nothing.
#![deny(missing_docs)]

pub mod catalogue;
pub mod client;
pub mod compare;
pub mod confidence;
mod config;
pub mod criteria;
pub mod error;
pub mod event;
#[cfg(feature = "capi")]
pub mod ffi;
pub mod io;
#[cfg(feature = "ipc")]
pub mod ipc;
pub mod log;
mod monitor;
mod report;
mod roadmap;
pub mod sampling;
#[cfg(feature = "scene")]
pub mod scene;
pub mod space;
pub mod study;
pub mod sweep;
mod visibility;

// The monitor's intervals; the statistics themselves are public under `confidence`.
pub(crate) use confidence::{connectivity_interval, normal_quantile, wilson_interval};
pub use config::{
    DEFAULT_CONFIDENCE, MAX_CONFIDENCE, MonitorConfig, MonitorConfigBuilder, SplitSearch,
    UsableBasis,
};
// The criteria and what they read; their statistics stay under `criteria`.
pub use criteria::{CheckpointStats, Criterion, Verdict};
pub use error::{
    AddEdgeError, AddNodeError, BuildError, ConfigurationError, EventError, RemoveEdgeError,
    RemoveNodeError, SceneError,
};
pub use event::{Event, EventRef, EventSink, NoSink};
pub use monitor::{AddNodesError, Configurations};
pub use monitor::{
    BATCH_EVENTS, BackgroundError, BackgroundMonitor, DEFAULT_QUEUE_BATCHES, Refusal, RefusedCall,
    WORKER_NICE, panic_text,
};
pub use monitor::{Monitor, Snapshot, SnapshotError};
pub use report::{CheckpointDetails, CheckpointReport, Figures};
pub use report::{CheckpointNumbers, FieldKind, ReportField, report_fields};
pub use roadmap::{Roadmap, RoadmapNode};
pub use visibility::Visibility;

#[cfg(feature = "cli")]
#[doc(hidden)]
pub mod cli;
