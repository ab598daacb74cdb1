//! The PRM driver: grows a roadmap with a sampler, connects through the local planner
//! and streams every node and edge into a [`Monitor`].

use super::method::{Method, NodeSampler, SampleCounts, SampleError, SamplerSettings};
use super::neighbours::{NeighbourIndex, index_for};
use crate::error::{AddEdgeError, AddNodeError};
use crate::monitor::Monitor;
use crate::report::CheckpointReport;
use crate::space::StateSpace;
use crate::visibility::Visibility;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::fmt;
use std::str::FromStr;
use std::time::{Duration, Instant};

/// Which earlier nodes a new node tries to connect to.
///
/// ```
/// use roadmap_monitor::sampling::Connect;
/// assert_eq!("knn:10".parse::<Connect>()?, Connect::Nearest(10));
/// assert_eq!("radius:0.25".parse::<Connect>()?, Connect::Radius(0.25));
/// assert_eq!("all".parse::<Connect>()?.to_string(), "all");
/// assert!("knn:0".parse::<Connect>().is_err());
/// # Ok::<(), roadmap_monitor::sampling::ParseConnectError>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Connect {
    /// Every earlier node (the paper's setting). Pairs already in one component are
    /// skipped: the components are exactly those of trying every pair, with far fewer
    /// local-planner calls and edges.
    All,
    /// The `k` nearest earlier nodes (Euclidean distance in the coordinates, by a kiddo
    /// k-d tree up to 16 dimensions), each tried.
    Nearest(usize),
    /// Every earlier node within this Euclidean distance in the coordinates.
    Radius(f64),
}

impl fmt::Display for Connect {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Connect::All => f.write_str("all"),
            Connect::Nearest(k) => write!(f, "knn:{k}"),
            Connect::Radius(r) => write!(f, "radius:{r}"),
        }
    }
}

/// A connection strategy that does not parse: says what is expected.
///
/// ```
/// let e = "nearest".parse::<roadmap_monitor::sampling::Connect>().unwrap_err();
/// assert!(e.to_string().contains("all, knn:K or radius:R"));
/// ```
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ParseConnectError {
    /// The text given.
    pub text: String,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for ParseConnectError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "connection strategy {:?}: {}", self.text, self.message)
    }
}

impl std::error::Error for ParseConnectError {}

impl FromStr for Connect {
    type Err = ParseConnectError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let fail = |message: &str| ParseConnectError {
            text: s.to_string(),
            message: message.to_string(),
        };
        if s == "all" {
            return Ok(Connect::All);
        }
        if let Some(k) = s.strip_prefix("knn:") {
            return match k.parse::<usize>() {
                Ok(k) if k >= 1 => Ok(Connect::Nearest(k)),
                _ => Err(fail("K must be a whole number of at least 1")),
            };
        }
        if let Some(r) = s.strip_prefix("radius:") {
            return match r.parse::<f64>() {
                Ok(r) if r.is_finite() && r > 0.0 => Ok(Connect::Radius(r)),
                _ => Err(fail("R must be a finite number above 0")),
            };
        }
        Err(fail("expected all, knn:K or radius:R"))
    }
}

/// Why the PRM driver stopped short.
///
/// ```
/// use roadmap_monitor::sampling::{Method, PrmError, SampleError};
/// let e = PrmError::Sample(SampleError::GaveUp { method: Method::Basic, attempts: 3 });
/// assert!(e.to_string().starts_with("sampling:"));
/// ```
#[derive(Clone, Debug, PartialEq)]
pub enum PrmError {
    /// The sampler gave up or was set up wrong.
    Sample(SampleError),
    /// The monitor refused a node (it has another dimension or other bounds).
    AddNode(AddNodeError),
    /// The monitor refused an edge.
    AddEdge(AddEdgeError),
    /// The monitor already holds nodes; the driver numbers its nodes from 0.
    MonitorNotEmpty,
    /// A step of 0 nodes.
    ZeroStep,
}

impl fmt::Display for PrmError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PrmError::Sample(e) => write!(f, "sampling: {e}"),
            PrmError::AddNode(e) => write!(f, "monitor refused a node: {e}"),
            PrmError::AddEdge(e) => write!(f, "monitor refused an edge: {e}"),
            PrmError::MonitorNotEmpty => f.write_str("the monitor must start empty"),
            PrmError::ZeroStep => f.write_str("step: must be at least 1 node"),
        }
    }
}

impl std::error::Error for PrmError {}

impl From<SampleError> for PrmError {
    fn from(e: SampleError) -> Self {
        PrmError::Sample(e)
    }
}

/// Why [`Prm::run`] ended.
///
/// ```
/// use roadmap_monitor::sampling::Stop;
/// assert_eq!(Stop::MaxNodes.to_string(), "max-nodes");
/// ```
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Stop {
    /// The monitor's criterion said converged.
    Converged,
    /// Another criterion held (a limit such as a node cap); its name.
    Criterion(String),
    /// The node budget of the run was spent.
    MaxNodes,
}

impl fmt::Display for Stop {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Stop::Converged => f.write_str("converged"),
            Stop::Criterion(name) => f.write_str(name),
            Stop::MaxNodes => f.write_str("max-nodes"),
        }
    }
}

/// One step of a run: the monitor's report and what the driver spent.
///
/// ```
/// # use roadmap_monitor::{sampling::*, space::BoxesSpace, Monitor, MonitorConfig};
/// let space = BoxesSpace::unit(2);
/// let mut prm = Prm::new(&space, Method::Basic, &SamplerSettings::default(), 1, Connect::All)?;
/// let mut monitor = Monitor::new(MonitorConfig::builder(2).build().unwrap(), &space).unwrap();
/// let step = prm.step(5, &mut monitor)?;
/// assert_eq!((step.report.figures.nodes, step.sampler.nodes), (5, 5));
/// # Ok::<(), PrmError>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct StepRecord {
    /// The monitor's checkpoint report.
    pub report: CheckpointReport,
    /// The sampler's counts so far.
    pub sampler: SampleCounts,
    /// Local-planner calls the driver made so far to connect nodes.
    pub local_planner_calls: u64,
}

/// A PRM that grows step by step and tells a [`Monitor`] everything it does, as a
/// planner would: each new node is sampled, connected to earlier nodes through the
/// scene's local planner ([`Visibility::visible`]), then given to the monitor with
/// [`Monitor::add_node`] and its edges with [`Monitor::add_edges`]; each step ends with
/// [`Monitor::checkpoint`]. Node ids are 0, 1, 2, ... in order.
///
/// Cost of a node: the sampler's attempts, plus the local-planner calls of the
/// strategy (all earlier components for [`Connect::All`], `k` for
/// [`Connect::Nearest`] with an O(log n) expected tree query).
///
/// ```
/// use roadmap_monitor::sampling::{sample_nodes, Connect, Method, Prm, SamplerSettings};
/// use roadmap_monitor::{catalogue::load_scene, Criterion, Monitor, MonitorConfig};
///
/// let scene = load_scene("boxes-2d")?;
/// let space = &*scene.space;
/// let settings = SamplerSettings::default();
/// let config = MonitorConfig::builder(2)
///     .witnesses(sample_nodes(space, Method::Basic, &settings, 50, 7)?)
///     .criterion(Criterion::spec_default() | Criterion::node_cap(2000))
///     .build()?;
/// let mut monitor = Monitor::new(config, space)?;
/// let mut prm = Prm::new(space, Method::Basic, &settings, 1, Connect::Nearest(10))?;
/// let (steps, stop) = prm.run(&mut monitor, 50, 2000, |_| {})?;
/// assert!(monitor.should_stop() || prm.nodes() == 2000);
/// assert_eq!(steps.last().unwrap().report.figures.nodes, prm.nodes());
/// println!("stopped: {stop}");
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub struct Prm<'a, S: ?Sized> {
    space: &'a S,
    sampler: Box<dyn NodeSampler + 'a>,
    rng: ChaCha8Rng,
    connect: Connect,
    dimension: usize,
    configurations: Vec<f64>,
    edges: Vec<(u64, u64)>,
    index: Option<Box<dyn NeighbourIndex + Send + Sync>>,
    /// Union-find over the driver's nodes, for skipping connected pairs with `All`.
    parent: Vec<u32>,
    local_planner_calls: u64,
    /// Time spent inside the monitor's calls (add_node, add_edges, checkpoint).
    monitor_time: Duration,
}

impl<'a, S: StateSpace + ?Sized> Prm<'a, S> {
    /// A PRM over `space` sampling with `method`, its generator seeded with `seed`.
    ///
    /// # Errors
    ///
    /// [`PrmError::Sample`] when the sampler cannot be built (bad settings; MAPRM on a
    /// space without clearance).
    ///
    /// ```
    /// # use roadmap_monitor::{sampling::*, space::BoxesSpace};
    /// let space = BoxesSpace::unit(2);
    /// let prm = Prm::new(&space, Method::Gauss, &SamplerSettings::default(), 0, Connect::All)?;
    /// assert_eq!(prm.nodes(), 0);
    /// # Ok::<(), PrmError>(())
    /// ```
    pub fn new(
        space: &'a S,
        method: Method,
        settings: &SamplerSettings,
        seed: u64,
        connect: Connect,
    ) -> Result<Self, PrmError> {
        let sampler = method.sampler(space, settings)?;
        Ok(Self::with_sampler(space, sampler, seed, connect))
    }

    /// A PRM with a sampler of your own.
    ///
    /// ```
    /// # use roadmap_monitor::{sampling::*, space::BoxesSpace};
    /// let space = BoxesSpace::unit(2);
    /// let sampler = Box::new(BasicSampler::new(&space, &SamplerSettings::default()));
    /// let prm = Prm::with_sampler(&space, sampler, 0, Connect::Nearest(5));
    /// assert_eq!(prm.connect(), Connect::Nearest(5));
    /// ```
    pub fn with_sampler(
        space: &'a S,
        sampler: Box<dyn NodeSampler + 'a>,
        seed: u64,
        connect: Connect,
    ) -> Self {
        let dimension = space.state_dimension();
        let index = match connect {
            Connect::All => None,
            _ => Some(index_for(dimension)),
        };
        Self {
            space,
            sampler,
            rng: ChaCha8Rng::seed_from_u64(seed),
            connect,
            dimension,
            configurations: Vec::new(),
            edges: Vec::new(),
            index,
            parent: Vec::new(),
            local_planner_calls: 0,
            monitor_time: Duration::ZERO,
        }
    }

    /// The connection strategy.
    ///
    /// ```
    /// # use roadmap_monitor::{sampling::*, space::BoxesSpace};
    /// # let space = BoxesSpace::unit(1);
    /// let prm = Prm::new(&space, Method::Basic, &SamplerSettings::default(), 0, Connect::All)?;
    /// assert_eq!(prm.connect(), Connect::All);
    /// # Ok::<(), PrmError>(())
    /// ```
    pub fn connect(&self) -> Connect {
        self.connect
    }

    /// The sampling method.
    ///
    /// ```
    /// # use roadmap_monitor::{sampling::*, space::BoxesSpace};
    /// # let space = BoxesSpace::unit(1);
    /// let prm = Prm::new(&space, Method::Bridge, &SamplerSettings::default(), 0, Connect::All)?;
    /// assert_eq!(prm.method(), Method::Bridge);
    /// # Ok::<(), PrmError>(())
    /// ```
    pub fn method(&self) -> Method {
        self.sampler.method()
    }

    /// Nodes so far. O(1).
    ///
    /// ```
    /// # use roadmap_monitor::{sampling::*, space::BoxesSpace};
    /// # let space = BoxesSpace::unit(1);
    /// let prm = Prm::new(&space, Method::Basic, &SamplerSettings::default(), 0, Connect::All)?;
    /// assert_eq!(prm.nodes(), 0);
    /// # Ok::<(), PrmError>(())
    /// ```
    pub fn nodes(&self) -> u64 {
        (self.configurations.len() / self.dimension.max(1)) as u64
    }

    /// The edges so far, each once, as `(earlier id, later id)`.
    ///
    /// ```
    /// # use roadmap_monitor::{sampling::*, space::BoxesSpace, Monitor, MonitorConfig};
    /// let space = BoxesSpace::unit(2);
    /// let mut prm = Prm::new(&space, Method::Basic, &SamplerSettings::default(), 0, Connect::All)?;
    /// let mut m = Monitor::new(MonitorConfig::builder(2).build().unwrap(), &space).unwrap();
    /// prm.step(3, &mut m)?;
    /// assert_eq!(prm.edges(), &[(0, 1), (0, 2)]); // the empty square: all see node 0
    /// # Ok::<(), PrmError>(())
    /// ```
    pub fn edges(&self) -> &[(u64, u64)] {
        &self.edges
    }

    /// The configuration of node `id`, if it exists. O(1).
    ///
    /// ```
    /// # use roadmap_monitor::{sampling::*, space::BoxesSpace};
    /// # let space = BoxesSpace::unit(1);
    /// let prm = Prm::new(&space, Method::Basic, &SamplerSettings::default(), 0, Connect::All)?;
    /// assert!(prm.configuration(0).is_none());
    /// # Ok::<(), PrmError>(())
    /// ```
    pub fn configuration(&self, id: u64) -> Option<&[f64]> {
        let d = self.dimension;
        let start = (id as usize).checked_mul(d)?;
        self.configurations.get(start..start + d)
    }

    /// What the sampler has spent so far.
    ///
    /// ```
    /// # use roadmap_monitor::{sampling::*, space::BoxesSpace};
    /// # let space = BoxesSpace::unit(1);
    /// let prm = Prm::new(&space, Method::Basic, &SamplerSettings::default(), 0, Connect::All)?;
    /// assert_eq!(prm.sampler_counts().validity_checks, 0);
    /// # Ok::<(), PrmError>(())
    /// ```
    pub fn sampler_counts(&self) -> SampleCounts {
        self.sampler.counts()
    }

    /// Local-planner calls made to connect nodes so far.
    ///
    /// ```
    /// # use roadmap_monitor::{sampling::*, space::BoxesSpace};
    /// # let space = BoxesSpace::unit(1);
    /// let prm = Prm::new(&space, Method::Basic, &SamplerSettings::default(), 0, Connect::All)?;
    /// assert_eq!(prm.local_planner_calls(), 0);
    /// # Ok::<(), PrmError>(())
    /// ```
    pub fn local_planner_calls(&self) -> u64 {
        self.local_planner_calls
    }

    /// Seconds spent inside the monitor's calls so far ([`Monitor::add_node`],
    /// [`Monitor::add_edges`] and [`Monitor::checkpoint`], timed around each call): what
    /// watching cost this run. O(1).
    ///
    /// ```
    /// # use roadmap_monitor::{sampling::*, space::BoxesSpace, Monitor, MonitorConfig};
    /// let space = BoxesSpace::unit(2);
    /// let mut prm = Prm::new(&space, Method::Basic, &SamplerSettings::default(), 0, Connect::All)?;
    /// assert_eq!(prm.monitor_seconds(), 0.0);
    /// let mut m = Monitor::new(MonitorConfig::builder(2).build().unwrap(), &space).unwrap();
    /// prm.step(10, &mut m)?;
    /// assert!(prm.monitor_seconds() > 0.0);
    /// # Ok::<(), PrmError>(())
    /// ```
    pub fn monitor_seconds(&self) -> f64 {
        self.monitor_time.as_secs_f64()
    }

    fn find(&mut self, mut i: u32) -> u32 {
        while self.parent[i as usize] != i {
            let grand = self.parent[self.parent[i as usize] as usize];
            self.parent[i as usize] = grand;
            i = grand;
        }
        i
    }

    /// Samples `count` nodes, connects each and hands nodes and edges to `monitor`,
    /// without a checkpoint.
    ///
    /// # Errors
    ///
    /// [`PrmError::Sample`] when the sampler gives up (the nodes before stay);
    /// [`PrmError::AddNode`]/[`PrmError::AddEdge`] when the monitor refuses one;
    /// [`PrmError::MonitorNotEmpty`] when the monitor holds nodes the driver did not add.
    ///
    /// ```
    /// # use roadmap_monitor::{sampling::*, space::BoxesSpace, Monitor, MonitorConfig};
    /// let space = BoxesSpace::unit(2);
    /// let mut prm = Prm::new(&space, Method::Basic, &SamplerSettings::default(), 0, Connect::Nearest(2))?;
    /// let mut m = Monitor::new(MonitorConfig::builder(2).build().unwrap(), &space).unwrap();
    /// prm.add_nodes(4, &mut m)?;
    /// assert_eq!((m.nodes(), m.edges()), (4, 5)); // 0 + 1 + 2 + 2 edges
    /// # Ok::<(), PrmError>(())
    /// ```
    pub fn add_nodes<V: Visibility>(
        &mut self,
        count: u64,
        monitor: &mut Monitor<V>,
    ) -> Result<(), PrmError> {
        self.add_nodes_to_each(count, &mut [monitor])
    }

    /// Samples and connects `count` nodes as [`add_nodes`](Self::add_nodes) does, handing
    /// each node and its edges to every monitor of `monitors` in turn: one roadmap watched
    /// by monitors of different witnesses or criteria, for the collision work of one.
    ///
    /// # Errors
    ///
    /// As [`add_nodes`](Self::add_nodes); [`PrmError::MonitorNotEmpty`] (before any node)
    /// when a monitor does not hold exactly the driver's nodes. When a monitor refuses a
    /// node, the monitors before it in `monitors` keep that node and the driver does not.
    ///
    /// ```
    /// # use roadmap_monitor::{sampling::*, space::BoxesSpace, Monitor, MonitorConfig};
    /// let space = BoxesSpace::unit(2);
    /// let mut prm = Prm::new(&space, Method::Basic, &SamplerSettings::default(), 0, Connect::All)?;
    /// let mut a = Monitor::new(MonitorConfig::builder(2).build().unwrap(), &space).unwrap();
    /// let mut b = Monitor::new(MonitorConfig::builder(2).build().unwrap(), &space).unwrap();
    /// prm.add_nodes_to_each(4, &mut [&mut a, &mut b])?;
    /// assert_eq!((a.nodes(), b.nodes(), a.edges()), (4, 4, b.edges()));
    /// # Ok::<(), PrmError>(())
    /// ```
    pub fn add_nodes_to_each<V: Visibility>(
        &mut self,
        count: u64,
        monitors: &mut [&mut Monitor<V>],
    ) -> Result<(), PrmError> {
        if monitors.iter().any(|m| m.nodes() != self.nodes()) {
            return Err(PrmError::MonitorNotEmpty);
        }
        self.grow(count, |id, q, neighbours| {
            let started = Instant::now();
            for monitor in monitors.iter_mut() {
                monitor.add_node(id, q).map_err(PrmError::AddNode)?;
                monitor
                    .add_edges(id, neighbours)
                    .map_err(PrmError::AddEdge)?;
            }
            Ok(started.elapsed())
        })
    }

    /// Samples and connects `count` nodes as [`add_nodes`](Self::add_nodes) does, with no
    /// monitor watching: the planner's own cost, for measuring what a monitor adds. The
    /// roadmap grown is the one `add_nodes` grows from the same state.
    ///
    /// # Errors
    ///
    /// [`PrmError::Sample`] when the sampler gives up (the nodes before stay).
    ///
    /// ```
    /// # use roadmap_monitor::{sampling::*, space::BoxesSpace};
    /// let space = BoxesSpace::unit(2);
    /// let mut prm = Prm::new(&space, Method::Basic, &SamplerSettings::default(), 0, Connect::Nearest(2))?;
    /// prm.add_nodes_unwatched(4)?;
    /// assert_eq!((prm.nodes(), prm.edges().len()), (4, 5));
    /// # Ok::<(), PrmError>(())
    /// ```
    pub fn add_nodes_unwatched(&mut self, count: u64) -> Result<(), PrmError> {
        self.grow(count, |_, _, _| Ok(std::time::Duration::ZERO))
    }

    /// Samples, connects and keeps `count` nodes, telling `watch` of each one (its id,
    /// configuration and edges) before it is kept; `watch` returns the time it took, which
    /// counts as the monitor's. A node `watch` refuses is not kept.
    fn grow(
        &mut self,
        count: u64,
        mut watch: impl FnMut(u64, &[f64], &[u64]) -> Result<std::time::Duration, PrmError>,
    ) -> Result<(), PrmError> {
        let mut q = vec![0.0; self.dimension];
        let mut neighbours = Vec::new();
        for _ in 0..count {
            self.sampler.generate(&mut self.rng, &mut q)?;
            let id = self.nodes();
            neighbours.clear();
            self.connect_node(id, &q, &mut neighbours);
            self.monitor_time += watch(id, &q, &neighbours)?;
            self.keep_node(id, &q, &neighbours);
        }
        Ok(())
    }

    /// Records node `id` at `q` with edges to `neighbours` in the driver's own roadmap.
    fn keep_node(&mut self, id: u64, q: &[f64], neighbours: &[u64]) {
        self.configurations.extend_from_slice(q);
        self.edges.extend(neighbours.iter().map(|&n| (n, id)));
        if let Some(index) = &mut self.index {
            index.add(q, id);
        }
    }

    /// Tries the strategy's candidates for the new node `id` at `q`; pushes the visible ones.
    fn connect_node(&mut self, id: u64, q: &[f64], visible: &mut Vec<u64>) {
        let d = self.dimension;
        let candidates: Vec<u64> = match (self.connect, &self.index) {
            (Connect::All, _) => (0..id).collect(),
            (Connect::Nearest(k), Some(index)) => index.nearest(q, k),
            (Connect::Radius(r), Some(index)) => index.within(q, r),
            (_, None) => Vec::new(),
        };
        let new = id as u32;
        self.parent.push(new);
        for other in candidates {
            let o = other as usize;
            if self.connect == Connect::All {
                let (a, b) = (self.find(new), self.find(other as u32));
                if a == b {
                    continue;
                }
            }
            self.local_planner_calls += 1;
            if self
                .space
                .visible(q, &self.configurations[o * d..(o + 1) * d])
            {
                visible.push(other);
                let (a, b) = (self.find(new), self.find(other as u32));
                self.parent[a as usize] = b;
            }
        }
    }

    /// One step: [`add_nodes`](Self::add_nodes) then [`Monitor::checkpoint`].
    ///
    /// # Errors
    ///
    /// As [`add_nodes`](Self::add_nodes), and [`PrmError::ZeroStep`] for `count == 0`.
    ///
    /// ```
    /// # use roadmap_monitor::{sampling::*, space::BoxesSpace, Monitor, MonitorConfig};
    /// let space = BoxesSpace::unit(2);
    /// let mut prm = Prm::new(&space, Method::Basic, &SamplerSettings::default(), 0, Connect::All)?;
    /// let mut m = Monitor::new(MonitorConfig::builder(2).build().unwrap(), &space).unwrap();
    /// assert_eq!(prm.step(10, &mut m)?.report.checkpoint, 1);
    /// assert_eq!(prm.step(0, &mut m), Err(PrmError::ZeroStep));
    /// # Ok::<(), PrmError>(())
    /// ```
    pub fn step<V: Visibility>(
        &mut self,
        count: u64,
        monitor: &mut Monitor<V>,
    ) -> Result<StepRecord, PrmError> {
        if count == 0 {
            return Err(PrmError::ZeroStep);
        }
        self.add_nodes(count, monitor)?;
        let started = Instant::now();
        let report = monitor.checkpoint();
        self.monitor_time += started.elapsed();
        Ok(StepRecord {
            report,
            sampler: self.sampler.counts(),
            local_planner_calls: self.local_planner_calls,
        })
    }

    /// Steps of `step` nodes until the monitor says stop ([`Monitor::should_stop`]) or
    /// the roadmap has `max_nodes` nodes (the last step is cut to fit). `observe` sees
    /// each step as it ends (for a progress bar). Returns every step and why it ended.
    ///
    /// # Errors
    ///
    /// As [`step`](Self::step).
    ///
    /// ```
    /// # use roadmap_monitor::{sampling::*, space::BoxesSpace, Monitor, MonitorConfig};
    /// let space = BoxesSpace::unit(2);
    /// let mut prm = Prm::new(&space, Method::Basic, &SamplerSettings::default(), 0, Connect::All)?;
    /// let config = MonitorConfig::builder(2).sample_witnesses(&space, 20, 1).build().unwrap();
    /// let mut m = Monitor::new(config, &space).unwrap();
    /// let (steps, stop) = prm.run(&mut m, 10, 1000, |_| {})?;
    /// // The empty square is covered and connected at once: nothing is left to gain,
    /// // which the default criterion sees at its second checkpoint.
    /// assert_eq!((steps.len(), stop), (2, Stop::Converged));
    /// # Ok::<(), PrmError>(())
    /// ```
    pub fn run<V: Visibility>(
        &mut self,
        monitor: &mut Monitor<V>,
        step: u64,
        max_nodes: u64,
        mut observe: impl FnMut(&StepRecord),
    ) -> Result<(Vec<StepRecord>, Stop), PrmError> {
        if step == 0 {
            return Err(PrmError::ZeroStep);
        }
        let mut steps = Vec::new();
        while self.nodes() < max_nodes {
            let record = self.step(step.min(max_nodes - self.nodes()), monitor)?;
            observe(&record);
            let stop = match &record.report.stopped_by {
                Some(_) if record.report.converged => Some(Stop::Converged),
                Some(name) => Some(Stop::Criterion(name.clone())),
                None => None,
            };
            steps.push(record);
            if let Some(stop) = stop {
                return Ok((steps, stop));
            }
        }
        Ok((steps, Stop::MaxNodes))
    }

    /// The roadmap now, frozen, as a domain [`Roadmap`](crate::Roadmap) (for `compare`).
    ///
    /// ```
    /// # use roadmap_monitor::{sampling::*, space::BoxesSpace, Monitor, MonitorConfig};
    /// let space = BoxesSpace::unit(2);
    /// let mut prm = Prm::new(&space, Method::Basic, &SamplerSettings::default(), 0, Connect::All)?;
    /// let mut m = Monitor::new(MonitorConfig::builder(2).build().unwrap(), &space).unwrap();
    /// prm.step(3, &mut m)?;
    /// let roadmap = prm.roadmap();
    /// assert_eq!((roadmap.nodes.len(), roadmap.edges.len()), (3, 2));
    /// # Ok::<(), PrmError>(())
    /// ```
    pub fn roadmap(&self) -> crate::Roadmap {
        crate::Roadmap {
            nodes: self
                .configurations
                .chunks_exact(self.dimension.max(1))
                .enumerate()
                .map(|(id, q)| crate::RoadmapNode {
                    id: id as u64,
                    q: q.to_vec(),
                })
                .collect(),
            edges: self.edges.iter().map(|&(a, b)| [a, b]).collect(),
        }
    }

    /// The roadmap as a roadmap file holds it (nodes with ids, edges as id pairs).
    ///
    /// ```
    /// # use roadmap_monitor::{sampling::*, space::BoxesSpace, Monitor, MonitorConfig};
    /// let space = BoxesSpace::unit(2);
    /// let mut prm = Prm::new(&space, Method::Basic, &SamplerSettings::default(), 0, Connect::All)?;
    /// let mut m = Monitor::new(MonitorConfig::builder(2).build().unwrap(), &space).unwrap();
    /// prm.step(2, &mut m)?;
    /// let json = prm.roadmap_json();
    /// assert_eq!(json["nodes"][1]["id"], 1);
    /// assert_eq!(json["edges"][0], serde_json::json!([0, 1]));
    /// # Ok::<(), PrmError>(())
    /// ```
    pub fn roadmap_json(&self) -> serde_json::Value {
        let nodes: Vec<serde_json::Value> = self
            .configurations
            .chunks_exact(self.dimension.max(1))
            .enumerate()
            .map(|(id, q)| serde_json::json!({"id": id, "q": q}))
            .collect();
        let edges: Vec<[u64; 2]> = self.edges.iter().map(|&(a, b)| [a, b]).collect();
        serde_json::json!({"nodes": nodes, "edges": edges})
    }
}
