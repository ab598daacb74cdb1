//! The online monitor.

mod background;
mod batch;
mod components;
mod edges;
mod idmap;
mod knowledge;
mod snapshot;
pub use background::{
    BATCH_EVENTS, BackgroundError, BackgroundMonitor, DEFAULT_QUEUE_BATCHES, Refusal, RefusedCall,
    WORKER_NICE, panic_text,
};
pub use batch::{AddNodesError, Configurations};
pub use snapshot::{SNAPSHOT_MAGIC, SNAPSHOT_VERSION, Snapshot, SnapshotError};
mod split;
mod witness;

use crate::config::{MonitorConfig, SplitSearch, UsableBasis, check_configuration};
use crate::criteria::{CheckpointStats, QuietRun};
use crate::error::{
    AddEdgeError, AddNodeError, BuildError, ConfigurationError, EventError, RemoveEdgeError,
    RemoveNodeError,
};
use crate::event::{Event, EventRef, EventSink, NoSink};
use crate::report::{CheckpointDetails, CheckpointNumbers, CheckpointReport, Figures};
use crate::visibility::Visibility;
use components::{ComponentLayer, Components};
use edges::EdgeStore;
use idmap::IdMap;
use knowledge::Knowledge;
use serde::{Deserialize, Serialize};
use split::SplitFinder;
use std::collections::HashSet;
use witness::{Oracle, WitnessState};

/// The most nodes a monitor indexes (indices are `u32`, one value is reserved).
const MAX_NODES: usize = u32::MAX as usize - 1;

#[inline]
fn bit(bits: &[u64], i: u32) -> bool {
    bits[(i / 64) as usize] >> (i % 64) & 1 == 1
}

fn set_bit(bits: &mut [u64], i: u32, on: bool) {
    let mask = 1 << (i % 64);
    let word = &mut bits[(i / 64) as usize];
    *word = if on { *word | mask } else { *word & !mask };
}

/// Whether a component of `size` live nodes is usable at `threshold` (the usable fraction
/// times its basis): at least that many nodes.
fn usable_size(size: u32, threshold: f64) -> bool {
    size >= 1 && size as f64 >= threshold
}

/// The nodes of `start`'s component, by a search over the present edges (adjacency in
/// sync). O(component + its edges).
fn component_nodes(edges: &EdgeStore, start: u32) -> Vec<u32> {
    let mut seen = HashSet::from([start]);
    let mut nodes = vec![start];
    let mut next = 0;
    while let Some(&x) = nodes.get(next) {
        next += 1;
        for m in edges.neighbours(x) {
            if seen.insert(m) {
                nodes.push(m);
            }
        }
    }
    nodes
}

/// What the last checkpoint left for [`Monitor::checkpoint_details`].
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
struct LastCheckpoint {
    report: Option<CheckpointReport>,
    revealing: Vec<u32>,
    trapped: Vec<u32>,
    covered: Vec<u64>,
}

/// Watches a growing roadmap and keeps the paper's metrics up to date.
///
/// A planner calls [`add_node`](Self::add_node) and [`add_edge`](Self::add_edge) as it
/// builds its roadmap, [`checkpoint`](Self::checkpoint) after each batch, and
/// [`converged`](Self::converged) to know whether to stop. Everything is incremental:
///
/// - `add_node` and `add_edge` cost O(1) amortized (a union-find with union by size and
///   path halving; no visibility query is made on this path);
/// - witness queries are deferred to the next read or checkpoint, when a node's edges are
///   known, and grouped by component: a witness is never asked about a node whose
///   component it already sees, and never twice about the same node;
/// - revealing and trapped nodes are decided against the previous checkpoint's roadmap
///   with node-to-node knowledge that persists, so a pair of nodes is asked at most once
///   over the whole run; edges prove visibility for free;
/// - [`remove_edge`](Self::remove_edge) and [`remove_node`](Self::remove_node) split
///   components by a search from both ends of the removed edge, at a cost bounded by the
///   smaller part ([`SplitSearch`](crate::SplitSearch)); what was asked stays known, so
///   removals never make a question worth asking twice.
///
/// Every figure equals a brute-force recomputation from docs/metrics.md's definitions (the
/// property tests in `tests/` hold it to that).
///
/// Rejected calls return a typed error and leave the monitor exactly as before.
///
/// A monitor built [`with_sink`](Self::with_sink) passes every change it accepted, and
/// every checkpoint's report, to that [`EventSink`] (a recorder, such as the log module's
/// `RecorderSink`); without one it pays nothing for it.
///
/// # Example
///
/// ```
/// use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
///
/// let space = BoxesSpace::unit(2);
/// let config = MonitorConfig::builder(2)
///     .witnesses(vec![vec![0.2, 0.2], vec![0.8, 0.8]])
///     .build()?;
/// let mut monitor = Monitor::new(config, &space)?;
/// monitor.add_node(10, &[0.1, 0.1])?;
/// monitor.add_node(11, &[0.9, 0.9])?;
/// monitor.add_edge(10, 11)?;
/// let report = monitor.checkpoint();
/// assert_eq!(report.figures.coverage, 1.0);
/// assert_eq!(report.figures.witness_queries, 1);
/// assert!(!monitor.converged());
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug)]
pub struct Monitor<V, S = NoSink> {
    config: MonitorConfig,
    visibility: V,
    ids: Vec<u64>,
    id_map: IdMap,
    configurations: Vec<f64>,
    components: Components,
    /// Scratch for the searches that find splits.
    finder: SplitFinder,
    edges: EdgeStore,
    witnesses: WitnessState,
    knowledge: Knowledge,
    /// Indices of removed nodes (they keep their index and configuration, since they
    /// still count as nodes of the previous checkpoint's roadmap). Empty in insert-only
    /// runs, so the insert path never looks at it.
    dead: HashSet<u32>,
    dead_at_previous: HashSet<u32>,
    /// Bit per node: in a usable component at the previous checkpoint.
    previous_usable: Vec<u64>,
    previous_nodes: u32,
    /// The live nodes outside usable components at the previous checkpoint, and one node
    /// of each usable one; exact while no node or edge was removed since (then the next
    /// checkpoint visits only what changed, else it scans every node).
    previous_unusable: Vec<u32>,
    previous_representatives: Vec<u32>,
    previous_lists_exact: bool,
    history: Vec<CheckpointStats>,
    /// The quiet run of `history`, kept as it grows.
    quiet: QuietRun,
    oracle_calls: u64,
    last: LastCheckpoint,
    /// Hears every accepted change and every report.
    sink: S,
}

impl<V: Visibility> Monitor<V> {
    /// A monitor for `config` that asks `visibility` (the local planner).
    ///
    /// # Errors
    ///
    /// [`BuildError::VisibilityDimension`] when the visibility knows a dimension other
    /// than the config's; [`BuildError::Witness`] with
    /// [`ConfigurationError::OutOfBounds`] for a witness outside the space's bounds.
    ///
    /// ```
    /// use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// assert!(Monitor::new(MonitorConfig::builder(3).build()?, BoxesSpace::unit(2)).is_err());
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn new(config: MonitorConfig, visibility: V) -> Result<Self, BuildError> {
        if let Some(got) = visibility.dimension()
            && got != config.dimension()
        {
            return Err(BuildError::VisibilityDimension {
                expected: config.dimension(),
                got,
            });
        }
        if let Some(index) = config.witnesses().position(|w| !visibility.contains(w)) {
            return Err(BuildError::Witness {
                index,
                error: ConfigurationError::OutOfBounds,
            });
        }
        let points: Vec<f64> = config.witnesses().flatten().copied().collect();
        let witnesses = WitnessState::new(points, config.dimension());
        Ok(Self {
            visibility,
            ids: Vec::new(),
            id_map: IdMap::new(),
            configurations: Vec::new(),
            components: Components::default(),
            finder: SplitFinder::default(),
            edges: EdgeStore::default(),
            witnesses,
            knowledge: Knowledge::default(),
            dead: HashSet::new(),
            dead_at_previous: HashSet::new(),
            previous_usable: Vec::new(),
            previous_nodes: 0,
            previous_unusable: Vec::new(),
            previous_representatives: Vec::new(),
            previous_lists_exact: true,
            history: Vec::new(),
            quiet: QuietRun::default(),
            oracle_calls: 0,
            last: LastCheckpoint::default(),
            config,
            sink: NoSink,
        })
    }
}

impl<V: Visibility, S: EventSink> Monitor<V, S> {
    /// The same monitor, passing every change it accepts from now on, and every
    /// checkpoint's report, to `sink`. O(1).
    ///
    /// ```
    /// use roadmap_monitor::{log::{LogHeader, LogReader, Recorder, RecorderSink}, space::BoxesSpace, Event, Monitor, MonitorConfig};
    /// let config = MonitorConfig::builder(1).build()?;
    /// let recorder = Recorder::new(Vec::new(), &LogHeader::new(config.clone()))?;
    /// let mut m = Monitor::new(config, BoxesSpace::unit(1))?.with_sink(RecorderSink::new(recorder, |_| {}));
    /// m.add_node(0, &[0.5])?;
    /// m.checkpoint();
    /// let (_, sink) = m.into_parts();
    /// let log = LogReader::new(&sink.finish()?.finish()?[..])?.read_all();
    /// assert_eq!(log.events, vec![Event::Node { id: 0, q: vec![0.5] }, Event::Checkpoint]);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn with_sink<T: EventSink>(self, sink: T) -> Monitor<V, T> {
        self.replace_sink(sink).0
    }

    /// The monitor without its sink, and the sink. O(1).
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig, NoSink};
    /// let m = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?.with_sink(NoSink);
    /// let (monitor, NoSink) = m.into_parts();
    /// assert_eq!(monitor.nodes(), 0);
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn into_parts(self) -> (Monitor<V>, S) {
        self.replace_sink(NoSink)
    }

    /// The sink. O(1).
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig, NoSink};
    /// let m = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?;
    /// let NoSink = m.sink();
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn sink(&self) -> &S {
        &self.sink
    }

    fn replace_sink<T>(self, sink: T) -> (Monitor<V, T>, S) {
        let monitor = Monitor {
            config: self.config,
            visibility: self.visibility,
            ids: self.ids,
            id_map: self.id_map,
            configurations: self.configurations,
            components: self.components,
            finder: self.finder,
            edges: self.edges,
            witnesses: self.witnesses,
            knowledge: self.knowledge,
            dead: self.dead,
            dead_at_previous: self.dead_at_previous,
            previous_usable: self.previous_usable,
            previous_nodes: self.previous_nodes,
            previous_unusable: self.previous_unusable,
            previous_representatives: self.previous_representatives,
            previous_lists_exact: self.previous_lists_exact,
            history: self.history,
            quiet: self.quiet,
            oracle_calls: self.oracle_calls,
            last: self.last,
            sink,
        };
        (monitor, self.sink)
    }

    /// The configuration the monitor was built from.
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let m = Monitor::new(MonitorConfig::builder(2).build()?, BoxesSpace::unit(2))?;
    /// assert_eq!(m.config().dimension(), 2);
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn config(&self) -> &MonitorConfig {
        &self.config
    }

    /// The local planner.
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let m = Monitor::new(MonitorConfig::builder(2).build()?, BoxesSpace::unit(2))?;
    /// assert!(m.visibility().is_free(&[0.5, 0.5]));
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn visibility(&self) -> &V {
        &self.visibility
    }

    /// Adds node `id` at configuration `q`. O(1) amortized; no visibility query.
    ///
    /// # Errors
    ///
    /// [`AddNodeError`]: the id exists already, `q` has the wrong dimension, a value that
    /// is not finite, or lies outside the space's bounds. The monitor is unchanged.
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig, AddNodeError, ConfigurationError};
    /// let mut m = Monitor::new(MonitorConfig::builder(2).build()?, BoxesSpace::unit(2))?;
    /// m.add_node(7, &[0.5, 0.5])?;
    /// assert_eq!(
    ///     m.add_node(8, &[0.5, f64::NAN]),
    ///     Err(AddNodeError::Configuration { id: 8, error: ConfigurationError::NotFinite { index: 1 } })
    /// );
    /// assert_eq!(m.nodes(), 1);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn add_node(&mut self, id: u64, q: &[f64]) -> Result<(), AddNodeError> {
        let revived = self.admit(id, q, 0)?;
        self.insert_node(id, q, revived);
        Ok(())
    }

    /// Adds a batch of nodes, `ids[i]` at the `i`-th configuration: all of them, or none
    /// when any would be refused. The same as one [`add_node`](Self::add_node) per node
    /// in order, except that the whole batch is checked first. O(batch) amortized (one
    /// hash-set insertion per id to catch ids repeated within the batch); no visibility
    /// query.
    ///
    /// # Errors
    ///
    /// [`AddNodesError::Node`] for the first node that `add_node` would refuse after the
    /// ones before it (an id repeated within the batch is a duplicate, and the batch is
    /// [`AddNodeError::Full`] at the first node past the capacity);
    /// [`AddNodesError::Count`] when the configurations are not one per id. A refused
    /// call changes nothing.
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, AddNodeError, AddNodesError, Configurations, Monitor, MonitorConfig};
    /// let mut m = Monitor::new(MonitorConfig::builder(2).build()?, BoxesSpace::unit(2))?;
    /// m.add_nodes(&[1, 2], Configurations::flat(&[0.1, 0.1, 0.2, 0.2], 2))?;
    /// let refused = m.add_nodes(&[3, 3], &vec![vec![0.3, 0.3], vec![0.4, 0.4]]);
    /// assert_eq!(refused, Err(AddNodesError::Node { position: 1, error: AddNodeError::DuplicateId(3) }));
    /// assert_eq!(m.nodes(), 2);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn add_nodes<'q>(
        &mut self,
        ids: &[u64],
        configurations: impl Into<Configurations<'q>>,
    ) -> Result<(), AddNodesError> {
        let configurations = configurations.into();
        let revived = self.admit_batch(ids, configurations)?;
        for (position, (&id, back)) in ids.iter().zip(revived).enumerate() {
            let q = configurations.get(position).unwrap_or_default();
            self.insert_node(id, q, back);
        }
        Ok(())
    }

    /// Whether [`add_nodes`](Self::add_nodes) would accept this batch now, without adding
    /// it. O(batch).
    ///
    /// # Errors
    ///
    /// The [`AddNodesError`] that `add_nodes` would return.
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, AddNodesError, Configurations, Monitor, MonitorConfig};
    /// let m = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?;
    /// assert!(m.check_nodes(&[1, 2], Configurations::flat(&[0.1, 0.2], 1)).is_ok());
    /// assert_eq!(
    ///     m.check_nodes(&[1, 2], Configurations::flat(&[0.1], 1)),
    ///     Err(AddNodesError::Count { ids: 2, values: 1 })
    /// );
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn check_nodes<'q>(
        &self,
        ids: &[u64],
        configurations: impl Into<Configurations<'q>>,
    ) -> Result<(), AddNodesError> {
        self.admit_batch(ids, configurations.into()).map(|_| ())
    }

    /// Checks a batch as one `add_node` per node in order would; for each node, whether it
    /// is a removed node coming back (its index).
    fn admit_batch(
        &self,
        ids: &[u64],
        configurations: Configurations<'_>,
    ) -> Result<Vec<Option<u32>>, AddNodesError> {
        if let Some(error) = configurations.count_error(ids.len()) {
            return Err(error);
        }
        let mut revived = Vec::with_capacity(ids.len());
        let mut fresh = 0;
        let mut batch = HashSet::with_capacity(if ids.len() > 1 { ids.len() } else { 0 });
        for (position, &id) in ids.iter().enumerate() {
            let refused = |error| AddNodesError::Node { position, error };
            let q = configurations.get(position).unwrap_or_default();
            let back = self.admit(id, q, fresh).map_err(refused)?;
            if ids.len() > 1 && !batch.insert(id) {
                return Err(refused(AddNodeError::DuplicateId(id)));
            }
            fresh += back.is_none() as usize;
            revived.push(back);
        }
        Ok(revived)
    }

    /// Whether [`add_node`](Self::add_node) would accept node `id` at `q` now, without
    /// adding it: the check every boundary (the C ABI, the sidecar handle, the clients)
    /// makes before it lets a call through. O(dimension).
    ///
    /// # Errors
    ///
    /// The [`AddNodeError`] that `add_node(id, q)` would return.
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, AddNodeError, ConfigurationError, Monitor, MonitorConfig};
    /// let mut m = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?;
    /// m.add_node(0, &[0.5])?;
    /// assert_eq!(m.check_node(0, &[0.2]), Err(AddNodeError::DuplicateId(0)));
    /// assert_eq!(
    ///     m.check_node(1, &[2.0]),
    ///     Err(AddNodeError::Configuration { id: 1, error: ConfigurationError::OutOfBounds })
    /// );
    /// assert_eq!((m.check_node(1, &[0.2]), m.nodes()), (Ok(()), 1));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn check_node(&self, id: u64, q: &[f64]) -> Result<(), AddNodeError> {
        self.admit(id, q, 0).map(|_| ())
    }

    /// Whether [`add_edge`](Self::add_edge) would accept the edge `a`-`b` now (both ends
    /// are nodes, and they differ), without adding it. O(1).
    ///
    /// # Errors
    ///
    /// The [`AddEdgeError`] that `add_edge(a, b)` would return.
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, AddEdgeError, Monitor, MonitorConfig};
    /// let mut m = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?;
    /// m.add_node(0, &[0.5])?;
    /// assert_eq!(m.check_edge(0, 0), Err(AddEdgeError::SelfLoop(0)));
    /// assert_eq!(m.check_edge(0, 4), Err(AddEdgeError::UnknownNode(4)));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn check_edge(&self, a: u64, b: u64) -> Result<(), AddEdgeError> {
        self.edge_ends(a, b).map(|_| ())
    }

    /// Checks a new node, with `pending` new indices already promised to the nodes before
    /// it in a batch; `Some(index)` when it is a removed node coming back.
    fn admit(&self, id: u64, q: &[f64], pending: usize) -> Result<Option<u32>, AddNodeError> {
        let configuration = |error| AddNodeError::Configuration { id, error };
        check_configuration(q, self.config.dimension()).map_err(configuration)?;
        if !self.visibility.contains(q) {
            return Err(configuration(ConfigurationError::OutOfBounds));
        }
        if let Some(index) = self.id_map.get(id) {
            if !self.is_dead(index) {
                return Err(AddNodeError::DuplicateId(id));
            }
            if self.configuration_at(index) != q {
                return Err(AddNodeError::ChangedConfiguration(id));
            }
            return Ok(Some(index));
        }
        if self.ids.len() + pending >= MAX_NODES {
            return Err(AddNodeError::Full);
        }
        Ok(None)
    }

    /// Adds a node that [`admit`](Self::admit) accepted (`revived` is its answer).
    fn insert_node(&mut self, id: u64, q: &[f64], revived: Option<u32>) {
        if let Some(index) = revived {
            self.dead.remove(&index);
            let root = self.components.revive(index);
            self.witnesses.revive(index, root);
        } else {
            let index = self.ids.len() as u32;
            self.id_map.push(id);
            self.ids.push(id);
            self.configurations.extend_from_slice(q);
            self.components.push();
            self.edges.push_node();
            self.witnesses.push_node(index);
        }
        self.sink.on_event(EventRef::Node { id, q });
    }

    #[inline]
    fn is_dead(&self, index: u32) -> bool {
        !self.dead.is_empty() && self.dead.contains(&index)
    }

    fn configuration_at(&self, index: u32) -> &[f64] {
        let d = self.config.dimension();
        &self.configurations[index as usize * d..(index as usize + 1) * d]
    }

    /// The index of a node that exists now.
    #[inline]
    fn live_index(&self, id: u64) -> Option<u32> {
        self.id_map.get(id).filter(|&i| !self.is_dead(i))
    }

    /// Makes room for `nodes` more nodes and `edges` more edges, as `Vec::reserve` does,
    /// so that the insert path never reallocates or rehashes; on Linux the large arrays
    /// are backed by transparent huge pages. Optional: a planner that knows its budget
    /// calls it once.
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let mut m = Monitor::new(MonitorConfig::builder(2).build()?, BoxesSpace::unit(2))?;
    /// m.reserve(1000, 10_000);
    /// m.add_node(7, &[0.5, 0.5])?;
    /// assert_eq!(m.nodes(), 1);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn reserve(&mut self, nodes: usize, edges: usize) {
        idmap::reserve_huge(&mut self.ids, nodes);
        idmap::reserve_huge(&mut self.configurations, nodes * self.config.dimension());
        self.id_map.reserve(self.ids.len() + nodes);
        self.components.reserve(nodes);
        self.edges.reserve(nodes, edges);
    }

    /// Adds the undirected edge between nodes `a` and `b`. Returns `false` when the edge
    /// was already there (a repeated edge changes nothing). O(1) amortized; no visibility
    /// query.
    ///
    /// # Errors
    ///
    /// [`AddEdgeError`]: an unknown endpoint or a self-loop. The monitor is unchanged.
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let mut m = Monitor::new(MonitorConfig::builder(2).build()?, BoxesSpace::unit(2))?;
    /// m.add_node(0, &[0.1, 0.1])?;
    /// m.add_node(1, &[0.2, 0.2])?;
    /// assert!(m.add_edge(0, 1)?);
    /// assert!(!m.add_edge(1, 0)?);
    /// assert_eq!((m.edges(), m.components()), (1, 1));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    #[inline]
    pub fn add_edge(&mut self, a: u64, b: u64) -> Result<bool, AddEdgeError> {
        let (ia, ib) = self.edge_ends(a, b)?;
        self.sink.on_event(EventRef::Edge { a, b });
        Ok(self.insert_edge(ia, ib))
    }

    /// The indices of the ends of a new edge `a`-`b`, or why it is refused.
    #[inline]
    fn edge_ends(&self, a: u64, b: u64) -> Result<(u32, u32), AddEdgeError> {
        let ia = self.live_index(a).ok_or(AddEdgeError::UnknownNode(a))?;
        let ib = self.live_index(b).ok_or(AddEdgeError::UnknownNode(b))?;
        if ia == ib {
            return Err(AddEdgeError::SelfLoop(a));
        }
        Ok((ia, ib))
    }

    #[inline]
    fn insert_edge(&mut self, ia: u32, ib: u32) -> bool {
        if !self.edges.insert(ia, ib) {
            return false;
        }
        self.union(ia, ib);
        true
    }

    #[inline]
    fn union(&mut self, ia: u32, ib: u32) {
        if let Some(merge) = self.components.union(ia, ib) {
            self.witnesses.merge(merge);
        }
    }

    /// Adds the edges from node `a` to each of `others`, as a planner does after
    /// connecting a new node: faster than one call per edge (the lookups are prefetched).
    /// Returns the number of edges that were new.
    ///
    /// # Errors
    ///
    /// [`AddEdgeError`] for the first bad endpoint; then no edge of the batch is added.
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let mut m = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?;
    /// for id in 0..4 { m.add_node(id, &[id as f64 / 4.0])?; }
    /// assert_eq!(m.add_edges(3, &[0, 1, 1])?, 2);
    /// assert!(m.add_edges(3, &[2, 9]).is_err());
    /// assert_eq!(m.edges(), 2);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn add_edges(&mut self, a: u64, others: &[u64]) -> Result<u64, AddEdgeError> {
        let ia = self.live_index(a).ok_or(AddEdgeError::UnknownNode(a))?;
        for &b in others {
            self.id_map.prefetch(b);
        }
        let mut resolved = [0u32; 32];
        let mut added = 0;
        for chunk_start in (0..others.len()).step_by(resolved.len()) {
            let chunk = &others[chunk_start..(chunk_start + resolved.len()).min(others.len())];
            for (slot, &b) in resolved.iter_mut().zip(chunk) {
                let ib = self.live_index(b).ok_or(AddEdgeError::UnknownNode(b))?;
                if ib == ia {
                    return Err(AddEdgeError::SelfLoop(a));
                }
                *slot = ib;
            }
            if chunk_start == 0 && others.len() > resolved.len() {
                // Validate the whole batch before the first effect.
                for &b in &others[resolved.len()..] {
                    let ib = self.live_index(b).ok_or(AddEdgeError::UnknownNode(b))?;
                    if ib == ia {
                        return Err(AddEdgeError::SelfLoop(a));
                    }
                }
            }
            for &ib in &resolved[..chunk.len()] {
                self.components.prefetch(ib);
            }
            for &ib in &resolved[..chunk.len()] {
                added += self.insert_edge(ia, ib) as u64;
            }
        }
        self.sink.on_edges(a, others);
        Ok(added)
    }

    /// Removes the edge between `a` and `b` (a lazy PRM dropping an edge it found
    /// invalid). Only present edges prove visibility: the pair becomes an ordinary question
    /// for the local planner again, in every comparison.
    ///
    /// Cost: with the default [`SplitSearch::Lockstep`], a search from both ends that
    /// stops when they meet (usually within a few nodes in a roadmap) or when one side is
    /// exhausted, which is then the smaller part of a split: O(smaller part + its edges).
    /// A split moves that part to a component of its own, and the witness sets of both
    /// parts are recomputed from the nodes that back them; a witness left without a
    /// backing node in a part is asked about that part's nodes it was never asked about.
    ///
    /// # Errors
    ///
    /// [`RemoveEdgeError::UnknownNode`] or [`RemoveEdgeError::NoSuchEdge`]; the monitor is
    /// unchanged.
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig, RemoveEdgeError};
    /// let mut m = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?;
    /// m.add_node(0, &[0.0])?;
    /// m.add_node(1, &[1.0])?;
    /// m.add_edge(0, 1)?;
    /// m.remove_edge(1, 0)?;
    /// assert_eq!((m.edges(), m.components()), (0, 2));
    /// assert_eq!(m.remove_edge(0, 1), Err(RemoveEdgeError::NoSuchEdge(0, 1)));
    /// assert_eq!(m.remove_edge(0, 7), Err(RemoveEdgeError::UnknownNode(7)));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn remove_edge(&mut self, a: u64, b: u64) -> Result<(), RemoveEdgeError> {
        self.remove_edges(&[(a, b)]).map(|_| ())
    }

    /// Removes a batch of edges, as a lazy PRM does after checking a path: the same as one
    /// [`remove_edge`](Self::remove_edge) per pair, except that with
    /// [`SplitSearch::Rebuild`] the components are rebuilt once for the whole batch.
    /// Returns the number of edges removed.
    ///
    /// # Errors
    ///
    /// [`RemoveEdgeError`] for the first pair that is not a present edge (or repeats one
    /// of the batch); then no edge is removed.
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig, RemoveEdgeError};
    /// let mut m = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?;
    /// for id in 0..3 { m.add_node(id, &[id as f64 / 2.0])?; }
    /// m.add_edges(0, &[1, 2])?;
    /// assert_eq!(m.remove_edges(&[(0, 1), (1, 0)]), Err(RemoveEdgeError::NoSuchEdge(1, 0)));
    /// assert_eq!(m.remove_edges(&[(0, 1), (2, 0)])?, 2);
    /// assert_eq!((m.edges(), m.components()), (0, 3));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn remove_edges(&mut self, pairs: &[(u64, u64)]) -> Result<usize, RemoveEdgeError> {
        let mut batch = HashSet::with_capacity(pairs.len());
        let mut resolved = Vec::with_capacity(pairs.len());
        for &(a, b) in pairs {
            let ia = self.live_index(a).ok_or(RemoveEdgeError::UnknownNode(a))?;
            let ib = self.live_index(b).ok_or(RemoveEdgeError::UnknownNode(b))?;
            let fresh = batch.insert((ia.min(ib), ia.max(ib)));
            if ia == ib || !fresh || !self.edges.contains(ia, ib) {
                return Err(RemoveEdgeError::NoSuchEdge(a, b));
            }
            resolved.push((ia, ib));
        }
        self.remove_present_edges(&resolved);
        for &(a, b) in pairs {
            self.sink.on_event(EventRef::RemoveEdge { a, b });
        }
        Ok(resolved.len())
    }

    /// Removes node `id` and its edges (a planner pruning its roadmap). The id may come
    /// back later with the same configuration (it is the same node again, without its
    /// edges, and what was asked about it is still known); with another configuration it
    /// is refused ([`AddNodeError::ChangedConfiguration`]). A removed node still counts as
    /// a node of the previous checkpoint's roadmap for revealing and trapped nodes.
    ///
    /// Cost: one [`remove_edge`](Self::remove_edge) per edge of the node.
    ///
    /// # Errors
    ///
    /// [`RemoveNodeError::UnknownNode`] for a node that does not exist; the monitor is
    /// unchanged.
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, AddNodeError, Monitor, MonitorConfig, RemoveNodeError};
    /// let mut m = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?;
    /// m.add_node(0, &[0.0])?;
    /// m.add_node(1, &[1.0])?;
    /// m.add_edge(0, 1)?;
    /// m.remove_node(1)?;
    /// assert_eq!((m.nodes(), m.edges()), (1, 0));
    /// assert_eq!(m.remove_node(1), Err(RemoveNodeError::UnknownNode(1)));
    /// assert_eq!(m.add_node(1, &[0.5]), Err(AddNodeError::ChangedConfiguration(1)));
    /// m.add_node(1, &[1.0])?; // back, alone
    /// assert_eq!((m.nodes(), m.components()), (2, 2));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn remove_node(&mut self, id: u64) -> Result<(), RemoveNodeError> {
        let index = self
            .live_index(id)
            .ok_or(RemoveNodeError::UnknownNode(id))?;
        self.witnesses.forget_pending(index);
        self.edges.sync_adjacency();
        let removed: Vec<(u32, u32)> = self.edges.neighbours(index).map(|m| (index, m)).collect();
        // Dead from now on, so that it backs no witness sighting while its edges go.
        self.dead.insert(index);
        self.previous_lists_exact = false;
        self.remove_present_edges(&removed);
        if self.config.split_search() != SplitSearch::Rebuild {
            let root = self.components.find(index);
            self.witnesses.retire(root);
            self.components.retire(index);
        }
        self.sink.on_event(EventRef::RemoveNode { id });
        Ok(())
    }

    /// Removes the present edges `removed`, keeping components and witness sets exact.
    fn remove_present_edges(&mut self, removed: &[(u32, u32)]) {
        if !removed.is_empty() {
            self.previous_lists_exact = false;
        }
        let search = self.config.split_search();
        if search != SplitSearch::Rebuild {
            self.edges.sync_adjacency();
        }
        // One at a time: a search is exact only when the components were before the edge
        // went (with two edges gone, the rest of a split need not be connected).
        for &(a, b) in removed {
            self.edges.remove(a, b);
            self.knowledge.edge_removed(a, b);
            let part = match search {
                SplitSearch::Lockstep => self.finder.lockstep(&self.edges, a, b),
                SplitSearch::OneSided => self.finder.one_sided(&self.edges, a, b),
                SplitSearch::Rebuild => None,
            };
            if let Some(moved) = part {
                self.split(a, b, &moved);
            }
        }
        if search == SplitSearch::Rebuild {
            self.rebuild_components();
        }
    }

    /// `moved` (one part of the component of `a` and `b`, the ends of an edge just
    /// removed, sorted) becomes a component of its own.
    fn split(&mut self, a: u32, b: u32, moved: &[u32]) {
        self.evaluate_witnesses(); // with the components as they were
        let root = self.components.find(a);
        let moved_root = self.components.split_off(root, moved);
        let oracle = Oracle {
            configurations: &self.configurations,
            dimension: self.config.dimension(),
            visibility: &self.visibility,
        };
        let dead = &self.dead;
        let is_dead = |n: u32| !dead.is_empty() && dead.contains(&n);
        let nodes = self.ids.len() as u32;
        let in_rest = if moved.binary_search(&a).is_ok() {
            b
        } else {
            a
        };
        let edges = &self.edges;
        // The rest, in index order, only when a witness lost all its backers there: a
        // search over its edges when it is small next to the roadmap, else one scan.
        let rest = |c: &mut Components| {
            if u64::from(c.size(root)) * 32 < u64::from(nodes) {
                let mut part = component_nodes(edges, in_rest);
                part.sort_unstable();
                part
            } else {
                (0..nodes).filter(|&n| c.find(n) == root).collect()
            }
        };
        self.oracle_calls += self.witnesses.split(
            root,
            moved_root,
            moved,
            &is_dead,
            &mut self.components,
            rest,
            &oracle,
        );
    }

    /// Recomputes the components from the edges ([`SplitSearch::Rebuild`]).
    fn rebuild_components(&mut self) {
        self.evaluate_witnesses();
        let nodes = self.ids.len() as u32;
        let dead = &self.dead;
        let is_dead = |n: u32| dead.contains(&n);
        let old_slot = self
            .witnesses
            .slots_of_nodes(nodes, &is_dead, &mut self.components);
        let edges = &self.edges;
        self.components
            .rebuild(nodes, &is_dead, &mut |union| edges.for_each(&mut *union));
        let oracle = Oracle {
            configurations: &self.configurations,
            dimension: self.config.dimension(),
            visibility: &self.visibility,
        };
        self.oracle_calls +=
            self.witnesses
                .regroup(&old_slot, &is_dead, &mut self.components, &oracle);
    }

    /// Applies one event; a `checkpoint` event returns its report.
    ///
    /// # Errors
    ///
    /// [`EventError`] as the corresponding method; the monitor is unchanged.
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Event, Monitor, MonitorConfig};
    /// let mut m = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?;
    /// assert!(m.apply(&Event::Node { id: 0, q: vec![0.5] })?.is_none());
    /// assert_eq!(m.apply(&Event::Checkpoint)?.unwrap().checkpoint, 1);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn apply(&mut self, event: &Event) -> Result<Option<CheckpointReport>, EventError> {
        self.apply_ref(EventRef::from_event(event))
    }

    /// [`apply`](Self::apply) for a borrowed event: the one place an event becomes a call
    /// (the stream receiver, the recorder and replay all come through here). O(the cost of
    /// the method it calls).
    ///
    /// # Errors
    ///
    /// [`EventError`] as the corresponding method; the monitor is unchanged.
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, EventRef, Monitor, MonitorConfig};
    /// let mut m = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?;
    /// assert!(m.apply_ref(EventRef::Node { id: 0, q: &[0.5] })?.is_none());
    /// assert!(m.apply_ref(EventRef::Edge { a: 0, b: 9 }).is_err());
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn apply_ref(
        &mut self,
        event: EventRef<'_>,
    ) -> Result<Option<CheckpointReport>, EventError> {
        match event {
            EventRef::Node { id, q } => self.add_node(id, q)?,
            EventRef::Edge { a, b } => {
                self.add_edge(a, b)?;
            }
            EventRef::RemoveEdge { a, b } => self.remove_edge(a, b)?,
            EventRef::RemoveNode { id } => self.remove_node(id)?,
            EventRef::Checkpoint => return Ok(Some(self.checkpoint())),
        }
        Ok(None)
    }

    /// Number of nodes. O(1).
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let m = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?;
    /// assert_eq!(m.nodes(), 0);
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn nodes(&self) -> u64 {
        (self.ids.len() - self.dead.len()) as u64
    }

    /// Number of distinct edges. O(1).
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let m = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?;
    /// assert_eq!(m.edges(), 0);
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn edges(&self) -> u64 {
        self.edges.count()
    }

    /// Number of connected components. O(1).
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let mut m = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?;
    /// m.add_node(0, &[0.0])?;
    /// m.add_node(1, &[1.0])?;
    /// assert_eq!(m.components(), 2);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn components(&self) -> u64 {
        self.components.roots().len() as u64
    }

    /// Size of the largest component (0 when empty). O(1).
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let mut m = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?;
    /// m.add_node(0, &[0.0])?;
    /// assert_eq!(m.largest_component(), 1);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn largest_component(&self) -> u64 {
        self.components.largest() as u64
    }

    /// The size of every component, largest first. O(components log components); for
    /// plots and debugging, not the hot path.
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let mut m = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?;
    /// for id in 0..3 { m.add_node(id, &[id as f64 / 2.0])?; }
    /// m.add_edge(0, 2)?;
    /// assert_eq!(m.component_sizes(), vec![2, 1]);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn component_sizes(&self) -> Vec<u64> {
        let components = &self.components;
        let mut sizes: Vec<u64> = components
            .roots()
            .iter()
            .map(|&r| components.size(r) as u64)
            .collect();
        sizes.sort_unstable_by(|a, b| b.cmp(a));
        sizes
    }

    /// Whether node `id` exists. O(1).
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let mut m = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?;
    /// m.add_node(4, &[0.0])?;
    /// assert!(m.contains_node(4) && !m.contains_node(5));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn contains_node(&self, id: u64) -> bool {
        self.live_index(id).is_some()
    }

    /// The configuration of node `id`, if it exists. O(1).
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let mut m = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?;
    /// m.add_node(4, &[0.25])?;
    /// assert_eq!(m.configuration(4), Some(&[0.25][..]));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn configuration(&self, id: u64) -> Option<&[f64]> {
        self.live_index(id).map(|i| self.configuration_at(i))
    }

    /// Visibility queries made so far. O(1).
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let m = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?;
    /// assert_eq!(m.oracle_calls(), 0);
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn oracle_calls(&self) -> u64 {
        self.oracle_calls
    }

    /// Whether the criterion said converged at the last checkpoint. O(1): this is the
    /// "converged yet?" a planner loop asks.
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let m = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?;
    /// assert!(!m.converged());
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn converged(&self) -> bool {
        self.last.report.as_ref().is_some_and(|r| r.converged)
    }

    /// Whether the criterion held at the last checkpoint (converged, or a limit such as a
    /// node cap): the planner should stop. O(1).
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Criterion, Monitor, MonitorConfig};
    /// let config = MonitorConfig::builder(1).criterion(Criterion::node_cap(1)).build()?;
    /// let mut m = Monitor::new(config, BoxesSpace::unit(1))?;
    /// m.add_node(0, &[0.0])?;
    /// m.checkpoint();
    /// assert!(m.should_stop() && !m.converged());
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn should_stop(&self) -> bool {
        self.last
            .report
            .as_ref()
            .is_some_and(|r| r.stopped_by.is_some())
    }

    /// The last checkpoint's report, if any. O(1).
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let mut m = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?;
    /// assert!(m.last_report().is_none());
    /// m.checkpoint();
    /// assert_eq!(m.last_report().unwrap().checkpoint, 1);
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn last_report(&self) -> Option<&CheckpointReport> {
        self.last.report.as_ref()
    }

    /// The figures each checkpoint so far gave the criterion, checkpoint 1 first.
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let mut m = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?;
    /// m.checkpoint();
    /// assert_eq!(m.history().len(), 1);
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn history(&self) -> &[CheckpointStats] {
        &self.history
    }

    fn usable_threshold(&self) -> f64 {
        let basis = match self.config.usable_basis() {
            UsableBasis::Largest => self.components.largest() as u64,
            UsableBasis::Total => self.nodes(),
        };
        self.config.usable_fraction() * basis as f64
    }

    fn evaluate_witnesses(&mut self) {
        if self.witnesses.has_pending() {
            let oracle = Oracle {
                configurations: &self.configurations,
                dimension: self.config.dimension(),
                visibility: &self.visibility,
            };
            self.oracle_calls += self.witnesses.evaluate(&mut self.components, &oracle);
        }
    }

    /// The figures of the roadmap now (coverage, connectivity, components...). Asks the witnesses about the nodes added
    /// since the last read (each (witness, node) pair at most once over the run), then
    /// costs O(components + usable components x witnesses / 64).
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let mut m = Monitor::new(MonitorConfig::builder(1).usable_fraction(1.0).build()?, BoxesSpace::unit(1))?;
    /// m.add_node(0, &[0.0])?;
    /// m.add_node(1, &[0.5])?;
    /// m.add_node(2, &[1.0])?;
    /// m.add_edge(0, 1)?;
    /// let f = m.figures();
    /// assert_eq!((f.usable_components, f.largest_component), (1, 2));
    /// assert!((f.efficiency - 2.0 / 3.0).abs() < 1e-12);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn figures(&mut self) -> Figures {
        self.figures_and_coverage().0
    }

    fn figures_and_coverage(&mut self) -> (Figures, Vec<u64>) {
        self.evaluate_witnesses();
        let threshold = self.usable_threshold();
        let components = &self.components;
        let usable = |root: &u32| {
            let size = components.size(*root);
            usable_size(size, threshold)
        };
        let roots = components.roots();
        let (mut usable_components, mut usable_nodes) = (0u64, 0u64);
        for root in roots.iter().filter(|r| usable(r)) {
            usable_components += 1;
            usable_nodes += components.size(*root) as u64;
        }
        let w = self.witnesses.count() as u64;
        let witness = if w > 0 {
            Some(
                self.witnesses
                    .figures(roots.iter().copied().filter(|r| usable(r))),
            )
        } else {
            None
        };
        let nodes = self.nodes();
        let (connectable, queries, partner_pairs, covered) = match witness {
            Some(f) => (f.connectable, f.queries, f.partner_pairs, f.covered),
            None => (0, 0, 0, Vec::new()),
        };
        let z = crate::normal_quantile(self.config.confidence());
        let coverage_interval = if w == 0 {
            (0.0, 1.0)
        } else {
            crate::wilson_interval(connectable as f64 / w as f64, w as f64, z)
        };
        let connectivity_interval = crate::connectivity_interval(queries, w, partner_pairs, z);
        let figures = Figures {
            nodes,
            edges: self.edges(),
            components: roots.len() as u64,
            usable_components,
            largest_component: components.largest() as u64,
            witnesses: w,
            witness_connectable: connectable,
            coverage: if w == 0 {
                0.0
            } else {
                connectable as f64 / w as f64
            },
            witness_queries: queries,
            connectivity: if w < 2 {
                0.0
            } else {
                queries as f64 / (w * (w - 1) / 2) as f64
            },
            efficiency: if nodes == 0 {
                0.0
            } else {
                usable_nodes as f64 / nodes as f64
            },
            coverage_low: coverage_interval.0,
            coverage_high: coverage_interval.1,
            connectivity_low: connectivity_interval.0,
            connectivity_high: connectivity_interval.1,
        };
        (figures, covered)
    }

    /// Closes a checkpoint: the figures now, revealing and trapped nodes against the
    /// roadmap at the previous checkpoint, and the criterion's verdict.
    ///
    /// Cost: the deferred witness queries; bookkeeping in O(components) for the figures,
    /// plus O(k log k) for the k nodes judged (the new ones and those outside the
    /// previous usable components) and a walk over each component that fell below the
    /// threshold, while nothing was removed since the previous checkpoint (O(nodes)
    /// after removals or a restore); and node-to-node
    /// queries only for pairs never asked before (each pair at most once per run).
    ///
    /// ```
    /// # use roadmap_monitor::{space::{AlignedBox, BoxesSpace}, Monitor, MonitorConfig};
    /// // A wall splits the square; x = 1 makes only the largest component usable.
    /// let space = BoxesSpace::new(vec![0.0, 0.0], vec![1.0, 1.0],
    ///     vec![AlignedBox::new(vec![0.45, 0.0], vec![0.55, 1.0])])?;
    /// let mut m = Monitor::new(MonitorConfig::builder(2).usable_fraction(1.0).build()?, space)?;
    /// m.add_node(0, &[0.1, 0.5])?;
    /// m.add_node(1, &[0.2, 0.5])?;
    /// m.add_edge(0, 1)?;
    /// m.add_node(2, &[0.9, 0.5])?; // alone behind the wall, sees no usable component
    /// let r = m.checkpoint();
    /// assert_eq!((r.revealing, r.trapped), (2, 1));
    /// assert_eq!(m.checkpoint_details().trapped, vec![2]);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn checkpoint(&mut self) -> CheckpointReport {
        let (figures, covered) = self.figures_and_coverage();
        let witness_unreached = self
            .witnesses
            .unreached(self.components.roots().iter().copied());
        let n = self.ids.len() as u32;
        let nb = self.previous_nodes;
        self.edges.sync_adjacency();
        self.knowledge.grow(n as usize);
        let threshold = self.usable_threshold();
        let usable = |size: u32| usable_size(size, threshold);
        let (dead, dead_at_previous) = (&self.dead, &self.dead_at_previous);
        let is_dead = |i: u32| !dead.is_empty() && dead.contains(&i);
        // Only nodes outside the previous checkpoint's usable components can be revealing
        // or trapped: the new ones, those that came back, and those that were not usable.
        let revived = dead_at_previous.iter().copied().filter(|&i| !is_dead(i));
        let new_nodes = ((nb..n).filter(|&i| !is_dead(i)).count() + revived.clone().count()) as u64;
        // Cleared until the lists are whole again, so that a visibility that panics
        // (and is caught) cannot leave a checkpoint trusting half-taken lists.
        let incremental = std::mem::replace(&mut self.previous_lists_exact, false);
        let mut judged: Vec<u32> = if incremental {
            let mut judged = std::mem::take(&mut self.previous_unusable);
            judged.extend((nb..n).filter(|&i| !is_dead(i)));
            judged.extend(revived);
            judged.sort_unstable();
            judged
        } else {
            let previous = &self.previous_usable;
            (0..n)
                .filter(|&i| !(is_dead(i) || i < nb && bit(previous, i)))
                .collect()
        };
        let previous = &self.previous_usable;
        let in_previous = |m: u32| m < nb && bit(previous, m);
        let components = &self.components;
        let usable_now = |m: u32| !is_dead(m) && usable(components.size(components.root_of(m)));
        let (mut revealing, mut trapped) = (Vec::new(), Vec::new());
        let dimension = self.config.dimension();
        let mut calls = 0u64;
        let mut now_usable = Vec::new();
        judged.retain(|&i| {
            if usable_now(i) {
                if !self.knowledge.sees(
                    i,
                    nb,
                    in_previous,
                    &self.edges,
                    &self.configurations,
                    dimension,
                    &self.visibility,
                    &mut calls,
                ) {
                    revealing.push(i);
                }
                now_usable.push(i);
                false
            } else {
                let target = |m: u32| usable_now(m) || in_previous(m);
                if !self.knowledge.sees(
                    i,
                    n,
                    target,
                    &self.edges,
                    &self.configurations,
                    dimension,
                    &self.visibility,
                    &mut calls,
                ) {
                    trapped.push(i);
                }
                true
            }
        });
        self.oracle_calls += calls;
        // `judged` now holds the judged nodes outside usable components.
        self.carry_usable_to_next(incremental, n, threshold, judged, &now_usable);
        self.previous_nodes = n;
        self.dead_at_previous = self.dead.clone();
        let stats = CheckpointStats {
            coverage: figures.coverage,
            connectivity: figures.connectivity,
            revealing: revealing.len() as u64,
            new_nodes,
            nodes: self.nodes(),
            witnesses: figures.witnesses,
            witness_connectable: figures.witness_connectable,
            witness_queries: figures.witness_queries,
            usable_components: figures.usable_components,
            trapped: trapped.len() as u64,
            witness_unreached,
        };
        self.history.push(stats);
        self.quiet.push(&stats);
        let (delta, bound) = self.config.criterion().evidence_parameters();
        let evidence = self.quiet.evidence(delta, bound);
        let verdict = self.config.criterion().evaluate(&self.history);
        let report = CheckpointReport {
            numbers: CheckpointNumbers {
                checkpoint: self.history.len() as u64,
                figures,
                revealing: revealing.len() as u64,
                trapped: trapped.len() as u64,
                new_nodes,
                oracle_calls: self.oracle_calls,
                ruled_out_chance: evidence.ruled_out_chance,
                quiet_nodes: evidence.quiet_nodes,
                witness_unreached,
            },
            converged: verdict.converged,
            stopped_by: verdict.stopped_by,
        };
        self.last = LastCheckpoint {
            report: Some(report.clone()),
            revealing,
            trapped,
            covered,
        };
        self.sink.on_event(EventRef::Checkpoint);
        self.sink.on_checkpoint(&report);
        report
    }

    /// Leaves for the next checkpoint which nodes are in usable components now, given the
    /// judged nodes (every live node outside the previous usable components) split into
    /// `unusable` and `now_usable`. `incremental`: nothing was removed since the previous
    /// checkpoint, whose lists were whole. Then components only merged, so a component
    /// usable then is inside one component now, which either is usable or fell below a
    /// risen threshold: only the latter are visited. Cost: O(judged + previous usable
    /// components + nodes of those that fell), else O(nodes).
    fn carry_usable_to_next(
        &mut self,
        incremental: bool,
        n: u32,
        threshold: f64,
        mut unusable: Vec<u32>,
        now_usable: &[u32],
    ) {
        let usable = |size: u32| usable_size(size, threshold);
        let words = (n as usize).div_ceil(64);
        let mut bits = std::mem::take(&mut self.previous_usable);
        let mut representatives = Vec::new();
        let mut roots_seen = HashSet::new();
        if incremental {
            let nb = self.previous_nodes;
            bits.resize(words, 0);
            let mut fallen = HashSet::new();
            for &r in &self.previous_representatives {
                let root = self.components.find(r);
                if usable(self.components.size(root)) {
                    if roots_seen.insert(root) {
                        representatives.push(r);
                    }
                } else if fallen.insert(root) {
                    for m in component_nodes(&self.edges, r) {
                        if m < nb && bit(&bits, m) {
                            set_bit(&mut bits, m, false);
                            unusable.push(m);
                        }
                    }
                }
            }
            for &i in now_usable {
                set_bit(&mut bits, i, true);
                if roots_seen.insert(self.components.find(i)) {
                    representatives.push(i);
                }
            }
        } else {
            bits.clear();
            bits.resize(words, 0);
            unusable.clear();
            for i in 0..n {
                if self.is_dead(i) {
                    continue;
                }
                let root = self.components.find(i);
                if usable(self.components.size(root)) {
                    set_bit(&mut bits, i, true);
                    if roots_seen.insert(root) {
                        representatives.push(i);
                    }
                } else {
                    unusable.push(i);
                }
            }
        }
        self.previous_usable = bits;
        self.previous_unusable = unusable;
        self.previous_representatives = representatives;
        self.previous_lists_exact = true;
    }

    /// The ids behind the last checkpoint's counts: revealing nodes, trapped nodes, and the
    /// witnesses that see no usable component. Empty before the first checkpoint. Costs
    /// O(revealing + trapped + witnesses); not for the hot path.
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let config = MonitorConfig::builder(1).witnesses(vec![vec![0.5]]).build()?;
    /// let mut m = Monitor::new(config, BoxesSpace::unit(1))?;
    /// m.checkpoint();
    /// assert_eq!(m.checkpoint_details().uncovered_witnesses, vec![0]);
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn checkpoint_details(&self) -> CheckpointDetails {
        if self.last.report.is_none() {
            return CheckpointDetails::default();
        }
        let ids = |indices: &[u32]| indices.iter().map(|&i| self.ids[i as usize]).collect();
        CheckpointDetails {
            revealing: ids(&self.last.revealing),
            trapped: ids(&self.last.trapped),
            uncovered_witnesses: (0..self.witnesses.count())
                .filter(|&w| {
                    self.last
                        .covered
                        .get(w / 64)
                        .is_none_or(|word| word >> (w % 64) & 1 == 0)
                })
                .collect(),
        }
    }
}
