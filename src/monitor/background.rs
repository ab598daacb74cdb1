//! The monitor on a thread of its own, fed through a bounded queue (docs/background.md).

use super::{AddNodesError, Configurations, Monitor};
use crate::error::EventError;
use crate::event::{EventSink, NoSink};
use crate::report::{CheckpointReport, Figures};
use crate::visibility::Visibility;
use crossbeam_channel::{Receiver, Sender, TryRecvError, bounded, unbounded};
use std::collections::VecDeque;
use std::fmt;
use std::thread::JoinHandle;

/// Events a batch holds before it is handed to the worker.
pub const BATCH_EVENTS: usize = 128;

/// Batches the queue holds by default ([`Monitor::spawn`]): with [`BATCH_EVENTS`] events
/// each, the planner runs at most this many batches ahead of the worker before a call
/// blocks.
pub const DEFAULT_QUEUE_BATCHES: usize = 64;

/// Floats a batch holds before it is handed over early (a batch of high-dimensional nodes).
const BATCH_FLOATS: usize = 16 * 1024;

/// What the worker runs after every event sent before it, with its answer going back.
type Inspection<V, S> = Box<dyn FnOnce(&mut Monitor<V, S>) + Send>;

/// One call, its data in the batch's arrays (so that a recycled batch allocates nothing).
enum Op<V, S> {
    /// `len` values of `floats`.
    Node {
        id: u64,
        len: usize,
    },
    /// `count` of `ids`, then `len` values of `floats`: back to back by `stride`, or
    /// (`Slices`) one slice per configuration, their lengths the next `slices` of `ids`.
    Nodes {
        count: usize,
        len: usize,
        layout: Layout,
    },
    Edge {
        a: u64,
        b: u64,
    },
    /// `count` of `ids`.
    Edges {
        a: u64,
        count: usize,
    },
    /// `2 * count` of `ids`, pair by pair.
    RemoveEdges {
        count: usize,
    },
    RemoveNode {
        id: u64,
    },
    Checkpoint,
    /// Not an event: no sequence number.
    Inspect(Inspection<V, S>),
}

/// How a batch of nodes gave its configurations.
#[derive(Clone, Copy)]
enum Layout {
    Flat { stride: usize },
    Slices { slices: usize },
}

struct Batch<V, S> {
    /// The sequence number of its first event.
    first: u64,
    ops: Vec<Op<V, S>>,
    floats: Vec<f64>,
    ids: Vec<u64>,
}

impl<V, S> Batch<V, S> {
    fn new() -> Self {
        Self {
            first: 0,
            ops: Vec::with_capacity(BATCH_EVENTS),
            floats: Vec::new(),
            ids: Vec::new(),
        }
    }

    fn clear(&mut self) {
        self.ops.clear();
        self.floats.clear();
        self.ids.clear();
    }
}

/// A call the worker refused: which one, and the error the inline monitor gives for it.
#[derive(Clone, Debug, PartialEq)]
pub struct Refusal {
    /// The call's sequence number: the handle numbers its event calls (`add_*`,
    /// `remove_*`, `checkpoint` and `request_checkpoint`) 0, 1, 2, ... in the order made.
    pub sequence: u64,
    /// Why it was refused; the monitor is as if the call had not been made.
    pub error: RefusedCall,
}

/// The error of a refused call, as the inline [`Monitor`]'s method returns it.
#[derive(Clone, Debug, PartialEq)]
pub enum RefusedCall {
    /// `add_node`, `add_edge`, `add_edges`, `remove_edge(s)` or `remove_node`.
    Event(EventError),
    /// `add_nodes`.
    Nodes(AddNodesError),
}

impl fmt::Display for Refusal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.error {
            RefusedCall::Event(e) => write!(f, "call {} refused: {e}", self.sequence),
            RefusedCall::Nodes(e) => write!(f, "call {} refused: {e}", self.sequence),
        }
    }
}

/// Why a call on a [`BackgroundMonitor`] returned an error.
#[derive(Clone, Debug, PartialEq)]
pub enum BackgroundError {
    /// Earlier calls were refused by the worker (oldest first; each is reported once).
    /// The call that returns this still did its own work: its event was sent.
    Refused(Vec<Refusal>),
    /// The worker panicked (in the local planner, most likely) with this message. The
    /// monitor is gone; every later call returns this again.
    WorkerPanicked(String),
}

impl fmt::Display for BackgroundError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Refused(refusals) => {
                write!(f, "{} earlier call(s) refused", refusals.len())?;
                if let Some(first) = refusals.first() {
                    write!(f, " (first: {first})")?;
                }
                Ok(())
            }
            Self::WorkerPanicked(message) => write!(f, "the monitor's thread panicked: {message}"),
        }
    }
}

impl std::error::Error for BackgroundError {}

/// What the worker sends back.
enum Reply {
    Refused(Refusal),
    Report(Box<CheckpointReport>),
}

/// A [`Monitor`] whose work runs on a thread of its own ([`Monitor::spawn`]): the
/// planner's thread pays for putting each call in a batch, and a batch of
/// [`BATCH_EVENTS`] calls into a bounded queue (`crossbeam-channel`); the worker applies
/// them in order, to the same monitor, so every report equals the inline monitor's for
/// the same calls, bit for bit.
///
/// - **Blocking.** A call blocks only when its batch is full and the queue holds its
///   capacity of batches already (the planner is that far ahead of the worker);
///   [`backlog`](Self::backlog) tells how many batches wait. [`checkpoint`](Self::checkpoint),
///   [`figures`](Self::figures) and [`inspect`](Self::inspect) wait for the worker to
///   reach them; [`request_checkpoint`](Self::request_checkpoint) does not: its report
///   arrives later ([`next_report`](Self::next_report), [`wait_reports`](Self::wait_reports)).
/// - **Refusals.** A call the inline monitor would refuse is refused by the worker,
///   which changes nothing, as inline. Its [`Refusal`] (the call's sequence number and
///   the inline error) is returned by the first call on the handle after the worker got
///   to it; `checkpoint`, `figures`, `inspect` and `wait_reports` return every refusal of
///   the calls before them. A call that returns [`BackgroundError::Refused`] still did its
///   own work, so a stream applies exactly as inline whatever the caller does with errors.
/// - **Panics.** A panic on the worker is returned as
///   [`BackgroundError::WorkerPanicked`] by the next call; if no call reported it, dropping
///   the handle panics with it (unless the thread is already panicking).
/// - **Drop** hands over the last batch and joins the worker (which first finishes every
///   call sent); [`finish`](Self::finish) does the same and returns the monitor.
///
/// The worker runs the checkpoint's parallel parts on its own thread only, leaving the
/// other cores to the planner, and (on Linux) at niceness [`WORKER_NICE`], so that on a
/// machine short of cores the planner's thread is served first.
///
/// # Example
///
/// ```
/// use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
///
/// let config = MonitorConfig::builder(2)
///     .witnesses(vec![vec![0.2, 0.2], vec![0.8, 0.8]])
///     .build()?;
/// let mut monitor = Monitor::new(config, BoxesSpace::unit(2))?.spawn()?;
/// monitor.add_node(10, &[0.1, 0.1])?;
/// monitor.add_node(11, &[0.9, 0.9])?;
/// monitor.add_edge(10, 11)?;
/// let report = monitor.checkpoint()?;
/// assert_eq!(report.figures.coverage, 1.0);
/// monitor.add_edge(10, 99)?; // sent; the worker refuses it...
/// let refused = monitor.checkpoint().unwrap_err(); // ...and the checkpoint says so
/// assert!(refused.to_string().contains("call 4 refused"));
/// assert_eq!(monitor.last_report().unwrap().checkpoint, 2);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub struct BackgroundMonitor<V: Visibility + Send + 'static, S: EventSink + 'static = NoSink> {
    batch: Batch<V, S>,
    /// Batches to the worker; `None` once the worker is gone or being joined.
    to_worker: Option<Sender<Batch<V, S>>>,
    spare: Receiver<Batch<V, S>>,
    replies: Receiver<Reply>,
    worker: Option<JoinHandle<Monitor<V, S>>>,
    /// Event calls made so far (the next sequence number).
    sent: u64,
    requested: u64,
    received: u64,
    refusals: Vec<Refusal>,
    reports: VecDeque<CheckpointReport>,
    last: Option<CheckpointReport>,
    failure: Option<String>,
    /// Whether the failure was returned to the caller (else drop panics with it).
    failure_reported: bool,
}

impl<V: Visibility + Send + 'static, S: EventSink + 'static> Monitor<V, S> {
    /// This monitor, moved to a thread of its own behind a [`BackgroundMonitor`], with a
    /// queue of [`DEFAULT_QUEUE_BATCHES`] batches. O(1).
    ///
    /// # Errors
    ///
    /// The operating system's, when it cannot start a thread (the monitor is dropped).
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let m = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?;
    /// let back = m.spawn()?.finish()?;
    /// assert_eq!(back.0.nodes(), 0);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn spawn(self) -> std::io::Result<BackgroundMonitor<V, S>> {
        self.spawn_with_queue(DEFAULT_QUEUE_BATCHES)
    }

    /// [`spawn`](Self::spawn) with a queue of `batches` batches (at least 1). O(1).
    ///
    /// # Errors
    ///
    /// As [`spawn`](Self::spawn).
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let m = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?;
    /// let mut b = m.spawn_with_queue(1)?;
    /// for id in 0..1000 { b.add_node(id, &[0.5])?; }
    /// assert_eq!(b.checkpoint()?.figures.nodes, 1000);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn spawn_with_queue(self, batches: usize) -> std::io::Result<BackgroundMonitor<V, S>> {
        let (to_worker, from_planner) = bounded::<Batch<V, S>>(batches.max(1));
        let (give_back, spare) = bounded::<Batch<V, S>>(batches.max(1) + 1);
        let (reply, replies) = unbounded::<Reply>();
        let worker = std::thread::Builder::new()
            .name("roadmap-monitor".into())
            .spawn(move || {
                yield_to_the_planner();
                // The checkpoint's parallel parts on this thread only: the planner keeps
                // the other cores.
                match rayon::ThreadPoolBuilder::new()
                    .num_threads(1)
                    .use_current_thread()
                    .build()
                {
                    Ok(pool) => pool.install(|| work(self, &from_planner, &give_back, &reply)),
                    Err(_) => work(self, &from_planner, &give_back, &reply),
                }
            })?;
        Ok(BackgroundMonitor {
            batch: Batch::new(),
            to_worker: Some(to_worker),
            spare,
            replies,
            worker: Some(worker),
            sent: 0,
            requested: 0,
            received: 0,
            refusals: Vec::new(),
            reports: VecDeque::new(),
            last: None,
            failure: None,
            failure_reported: false,
        })
    }
}

/// The worker's niceness (Linux): when cores are short, the planner's thread comes first.
pub const WORKER_NICE: i32 = 10;

/// Lowers this thread's priority to [`WORKER_NICE`] (Linux; elsewhere nothing). A
/// refusal (a sandbox) leaves it as it was.
fn yield_to_the_planner() {
    #[cfg(target_os = "linux")]
    // SAFETY: plain system calls on this thread's own id, no memory is passed.
    unsafe {
        let thread = libc::gettid();
        libc::setpriority(libc::PRIO_PROCESS as _, thread as libc::id_t, WORKER_NICE);
    }
}

/// The worker: applies every batch in order, answers and recycles it.
fn work<V: Visibility, S: EventSink>(
    mut monitor: Monitor<V, S>,
    batches: &Receiver<Batch<V, S>>,
    give_back: &Sender<Batch<V, S>>,
    reply: &Sender<Reply>,
) -> Monitor<V, S> {
    while let Ok(mut batch) = batches.recv() {
        let (mut f, mut i) = (0usize, 0usize);
        let mut sequence = batch.first;
        for op in batch.ops.drain(..) {
            let refused = match op {
                Op::Node { id, len } => {
                    let q = &batch.floats[f..f + len];
                    f += len;
                    monitor
                        .add_node(id, q)
                        .err()
                        .map(|e| RefusedCall::Event(e.into()))
                }
                Op::Nodes { count, len, layout } => {
                    let ids = &batch.ids[i..i + count];
                    let values = &batch.floats[f..f + len];
                    i += count;
                    f += len;
                    let refused = match layout {
                        Layout::Flat { stride } => {
                            monitor.add_nodes(ids, Configurations::flat(values, stride))
                        }
                        Layout::Slices { slices } => {
                            let mut parts = Vec::with_capacity(slices);
                            let mut at = 0;
                            for &length in &batch.ids[i..i + slices] {
                                parts.push(&values[at..at + length as usize]);
                                at += length as usize;
                            }
                            i += slices;
                            monitor.add_nodes(ids, Configurations::Slices(&parts))
                        }
                    };
                    refused.err().map(RefusedCall::Nodes)
                }
                Op::Edge { a, b } => monitor
                    .add_edge(a, b)
                    .err()
                    .map(|e| RefusedCall::Event(e.into())),
                Op::Edges { a, count } => {
                    let others = &batch.ids[i..i + count];
                    i += count;
                    monitor
                        .add_edges(a, others)
                        .err()
                        .map(|e| RefusedCall::Event(e.into()))
                }
                Op::RemoveEdges { count } => {
                    let pairs: Vec<(u64, u64)> = batch.ids[i..i + 2 * count]
                        .chunks_exact(2)
                        .map(|p| (p[0], p[1]))
                        .collect();
                    i += 2 * count;
                    monitor
                        .remove_edges(&pairs)
                        .err()
                        .map(|e| RefusedCall::Event(e.into()))
                }
                Op::RemoveNode { id } => monitor
                    .remove_node(id)
                    .err()
                    .map(|e| RefusedCall::Event(e.into())),
                Op::Checkpoint => {
                    let report = monitor.checkpoint();
                    // A handle gone away wants no answer.
                    let _ = reply.send(Reply::Report(Box::new(report)));
                    None
                }
                Op::Inspect(inspection) => {
                    inspection(&mut monitor);
                    continue;
                }
            };
            if let Some(error) = refused {
                let _ = reply.send(Reply::Refused(Refusal { sequence, error }));
            }
            sequence += 1;
        }
        batch.clear();
        let _ = give_back.try_send(batch);
    }
    monitor
}

impl<V: Visibility + Send + 'static, S: EventSink + 'static> BackgroundMonitor<V, S> {
    /// Queues `op` (an event unless an inspection), handing the batch over when full.
    fn push(&mut self, op: Op<V, S>) -> Result<(), BackgroundError> {
        self.alive()?;
        if !matches!(op, Op::Inspect(_)) {
            self.sent += 1;
        }
        self.batch.ops.push(op);
        if self.batch.ops.len() >= BATCH_EVENTS || self.batch.floats.len() >= BATCH_FLOATS {
            self.flush()?;
        }
        self.take_refusals()
    }

    fn alive(&mut self) -> Result<(), BackgroundError> {
        match &self.failure {
            Some(message) => {
                self.failure_reported = true;
                Err(BackgroundError::WorkerPanicked(message.clone()))
            }
            None => Ok(()),
        }
    }

    /// Hands the current batch to the worker (blocking while the queue is full). Calls
    /// that wait for the worker do this themselves; call it to let the worker start on a
    /// part-filled batch. O(1).
    ///
    /// # Errors
    ///
    /// [`BackgroundError::WorkerPanicked`].
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let mut b = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?.spawn()?;
    /// b.add_node(0, &[0.5])?;
    /// b.flush()?;
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn flush(&mut self) -> Result<(), BackgroundError> {
        self.alive()?;
        if self.batch.ops.is_empty() {
            return Ok(());
        }
        let mut next = self.spare.try_recv().unwrap_or_else(|_| Batch::new());
        next.first = self.sent;
        let full = std::mem::replace(&mut self.batch, next);
        let sent = match &self.to_worker {
            Some(queue) => queue.send(full).is_ok(),
            None => false,
        };
        if !sent {
            self.worker_died();
            return self.alive();
        }
        Ok(())
    }

    /// Batches waiting in the queue for the worker: the back-pressure (a call blocks when
    /// this is the queue's capacity and its own batch is full). O(1).
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let b = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?.spawn()?;
    /// assert_eq!(b.backlog(), 0);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn backlog(&self) -> usize {
        self.to_worker.as_ref().map_or(0, Sender::len)
    }

    /// Joins the dead worker and keeps its panic message.
    fn worker_died(&mut self) {
        self.to_worker = None;
        let message = match self.worker.take().map(JoinHandle::join) {
            Some(Err(payload)) => panic_text(&*payload),
            _ => "the worker stopped".to_string(),
        };
        self.failure.get_or_insert(message);
    }

    /// Takes what the worker sent back without waiting.
    fn drain_replies(&mut self) {
        loop {
            match self.replies.try_recv() {
                Ok(reply) => self.keep(reply),
                Err(TryRecvError::Empty) => return,
                Err(TryRecvError::Disconnected) => {
                    self.worker_died();
                    return;
                }
            }
        }
    }

    fn keep(&mut self, reply: Reply) {
        match reply {
            Reply::Refused(refusal) => self.refusals.push(refusal),
            Reply::Report(report) => {
                self.received += 1;
                self.last = Some((*report).clone());
                self.reports.push_back(*report);
            }
        }
    }

    fn take_refusals(&mut self) -> Result<(), BackgroundError> {
        self.drain_replies();
        if !self.refusals.is_empty() {
            return Err(BackgroundError::Refused(std::mem::take(&mut self.refusals)));
        }
        self.alive()
    }

    /// Waits for every report requested so far (and so for every refusal before them).
    fn wait_for_reports(&mut self) -> Result<(), BackgroundError> {
        self.flush()?;
        while self.received < self.requested {
            match self.replies.recv() {
                Ok(reply) => self.keep(reply),
                Err(_) => {
                    self.worker_died();
                    return self.alive();
                }
            }
        }
        Ok(())
    }

    /// Sends `add_node(id, q)` ([`Monitor::add_node`]). O(dimension) amortized.
    ///
    /// # Errors
    ///
    /// [`BackgroundError`]: earlier calls refused, or the worker gone. A refusal of this
    /// call comes later.
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let mut b = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?.spawn()?;
    /// b.add_node(0, &[0.5])?;
    /// assert_eq!(b.checkpoint()?.figures.nodes, 1);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn add_node(&mut self, id: u64, q: &[f64]) -> Result<(), BackgroundError> {
        self.batch.floats.extend_from_slice(q);
        self.push(Op::Node { id, len: q.len() })
    }

    /// Sends `add_nodes(ids, configurations)` ([`Monitor::add_nodes`]: all or none).
    /// O(batch).
    ///
    /// # Errors
    ///
    /// As [`add_node`](Self::add_node).
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Configurations, Monitor, MonitorConfig};
    /// let mut b = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?.spawn()?;
    /// b.add_nodes(&[0, 1], Configurations::flat(&[0.1, 0.2], 1))?;
    /// assert_eq!(b.checkpoint()?.figures.nodes, 2);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn add_nodes<'q>(
        &mut self,
        ids: &[u64],
        configurations: impl Into<Configurations<'q>>,
    ) -> Result<(), BackgroundError> {
        // The layout goes along, so that the worker refuses exactly what inline would.
        let configurations = configurations.into();
        let start = self.batch.floats.len();
        self.batch.ids.extend_from_slice(ids);
        let layout = match configurations {
            Configurations::Flat { values, stride } => {
                self.batch.floats.extend_from_slice(values);
                Layout::Flat { stride }
            }
            _ => {
                let slices = configurations.len();
                for q in (0..slices).filter_map(|k| configurations.get(k)) {
                    self.batch.floats.extend_from_slice(q);
                    self.batch.ids.push(q.len() as u64);
                }
                Layout::Slices { slices }
            }
        };
        let len = self.batch.floats.len() - start;
        self.push(Op::Nodes {
            count: ids.len(),
            len,
            layout,
        })
    }

    /// Sends `add_edge(a, b)` ([`Monitor::add_edge`]). O(1) amortized.
    ///
    /// # Errors
    ///
    /// As [`add_node`](Self::add_node).
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let mut b = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?.spawn()?;
    /// b.add_node(0, &[0.1])?;
    /// b.add_node(1, &[0.2])?;
    /// b.add_edge(0, 1)?;
    /// assert_eq!(b.checkpoint()?.figures.components, 1);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn add_edge(&mut self, a: u64, b: u64) -> Result<(), BackgroundError> {
        self.push(Op::Edge { a, b })
    }

    /// Sends `add_edges(a, others)` ([`Monitor::add_edges`]). O(others) amortized.
    ///
    /// # Errors
    ///
    /// As [`add_node`](Self::add_node).
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let mut b = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?.spawn()?;
    /// for id in 0..3 { b.add_node(id, &[id as f64 / 2.0])?; }
    /// b.add_edges(2, &[0, 1])?;
    /// assert_eq!(b.checkpoint()?.figures.edges, 2);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn add_edges(&mut self, a: u64, others: &[u64]) -> Result<(), BackgroundError> {
        self.batch.ids.extend_from_slice(others);
        self.push(Op::Edges {
            a,
            count: others.len(),
        })
    }

    /// Sends `remove_edge(a, b)` ([`Monitor::remove_edge`]). O(1) here.
    ///
    /// # Errors
    ///
    /// As [`add_node`](Self::add_node).
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let mut b = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?.spawn()?;
    /// b.add_node(0, &[0.1])?;
    /// b.add_node(1, &[0.2])?;
    /// b.add_edge(0, 1)?;
    /// b.remove_edge(1, 0)?;
    /// assert_eq!(b.checkpoint()?.figures.components, 2);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn remove_edge(&mut self, a: u64, b: u64) -> Result<(), BackgroundError> {
        self.remove_edges(&[(a, b)])
    }

    /// Sends `remove_edges(pairs)` ([`Monitor::remove_edges`]: all or none). O(pairs) here.
    ///
    /// # Errors
    ///
    /// As [`add_node`](Self::add_node).
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let mut b = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?.spawn()?;
    /// for id in 0..3 { b.add_node(id, &[id as f64 / 2.0])?; }
    /// b.add_edges(0, &[1, 2])?;
    /// b.remove_edges(&[(0, 1), (2, 0)])?;
    /// assert_eq!(b.checkpoint()?.figures.edges, 0);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn remove_edges(&mut self, pairs: &[(u64, u64)]) -> Result<(), BackgroundError> {
        self.batch
            .ids
            .extend(pairs.iter().flat_map(|&(a, b)| [a, b]));
        self.push(Op::RemoveEdges { count: pairs.len() })
    }

    /// Sends `remove_node(id)` ([`Monitor::remove_node`]). O(1) here.
    ///
    /// # Errors
    ///
    /// As [`add_node`](Self::add_node).
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let mut b = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?.spawn()?;
    /// b.add_node(0, &[0.1])?;
    /// b.remove_node(0)?;
    /// assert_eq!(b.checkpoint()?.figures.nodes, 0);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn remove_node(&mut self, id: u64) -> Result<(), BackgroundError> {
        self.push(Op::RemoveNode { id })
    }

    /// Closes a checkpoint after every call sent before it and waits for its report
    /// ([`Monitor::checkpoint`]; the same report, bit for bit). Waits for the worker.
    ///
    /// # Errors
    ///
    /// [`BackgroundError::Refused`] with every refusal of the calls before it not yet
    /// reported: the checkpoint was still taken, and its report is
    /// [`last_report`](Self::last_report); [`BackgroundError::WorkerPanicked`].
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let mut b = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?.spawn()?;
    /// assert_eq!(b.checkpoint()?.checkpoint, 1);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn checkpoint(&mut self) -> Result<CheckpointReport, BackgroundError> {
        self.request_checkpoint_quietly()?;
        self.wait_for_reports()?;
        let report = self.reports.pop_back().expect("the report it waited for");
        self.take_refusals()?;
        Ok(report)
    }

    fn request_checkpoint_quietly(&mut self) -> Result<(), BackgroundError> {
        self.alive()?;
        self.requested += 1;
        self.sent += 1;
        self.batch.ops.push(Op::Checkpoint);
        self.flush()
    }

    /// Asks for a checkpoint after every call sent before it, without waiting: the
    /// planner goes on while the worker takes it. Its report comes through
    /// [`next_report`](Self::next_report) or [`wait_reports`](Self::wait_reports), and
    /// becomes [`last_report`](Self::last_report) when it arrives. O(1), blocking only
    /// while the queue is full.
    ///
    /// # Errors
    ///
    /// As [`add_node`](Self::add_node).
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let mut b = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?.spawn()?;
    /// b.request_checkpoint()?;
    /// b.request_checkpoint()?;
    /// let reports = b.wait_reports()?;
    /// assert_eq!(reports.iter().map(|r| r.checkpoint).collect::<Vec<_>>(), [1, 2]);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn request_checkpoint(&mut self) -> Result<(), BackgroundError> {
        self.request_checkpoint_quietly()?;
        self.take_refusals()
    }

    /// Whether the worker still runs, without waiting: what it sent back is taken first,
    /// so its reports stay readable after it stopped. O(replies arrived).
    ///
    /// # Errors
    ///
    /// [`BackgroundError::WorkerPanicked`] once the worker has stopped (it panicked).
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let mut b = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?.spawn()?;
    /// assert!(b.check_alive().is_ok());
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn check_alive(&mut self) -> Result<(), BackgroundError> {
        self.drain_replies();
        self.alive()
    }

    /// The oldest report of a requested checkpoint that has arrived and was not taken,
    /// without waiting. O(1).
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let mut b = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?.spawn()?;
    /// b.request_checkpoint()?;
    /// b.figures()?; // waits for the worker, so the report is in
    /// assert_eq!(b.next_report().map(|r| r.checkpoint), Some(1));
    /// assert!(b.next_report().is_none());
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn next_report(&mut self) -> Option<CheckpointReport> {
        self.drain_replies();
        self.reports.pop_front()
    }

    /// Waits for every requested checkpoint and returns the reports not yet taken, oldest
    /// first.
    ///
    /// # Errors
    ///
    /// As [`checkpoint`](Self::checkpoint) (the reports stay for the next call then).
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let mut b = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?.spawn()?;
    /// assert!(b.wait_reports()?.is_empty());
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn wait_reports(&mut self) -> Result<Vec<CheckpointReport>, BackgroundError> {
        self.wait_for_reports()?;
        self.take_refusals()?;
        Ok(self.reports.drain(..).collect())
    }

    /// The newest report that has arrived (of a checkpoint waited for or requested).
    /// O(1); does not wait.
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let mut b = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?.spawn()?;
    /// assert!(b.last_report().is_none());
    /// b.checkpoint()?;
    /// assert_eq!(b.last_report().unwrap().checkpoint, 1);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn last_report(&mut self) -> Option<&CheckpointReport> {
        self.drain_replies();
        self.last.as_ref()
    }

    /// Whether the criterion said converged at the newest report that has arrived
    /// ([`Monitor::converged`]). O(1); does not wait.
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let mut b = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?.spawn()?;
    /// assert!(!b.converged());
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn converged(&mut self) -> bool {
        self.last_report().is_some_and(|r| r.converged)
    }

    /// Whether a criterion said stop at the newest report that has arrived
    /// ([`Monitor::should_stop`]). O(1); does not wait.
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Criterion, Monitor, MonitorConfig};
    /// let config = MonitorConfig::builder(1).criterion(Criterion::node_cap(1)).build()?;
    /// let mut b = Monitor::new(config, BoxesSpace::unit(1))?.spawn()?;
    /// b.add_node(0, &[0.5])?;
    /// b.checkpoint()?;
    /// assert!(b.should_stop());
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn should_stop(&mut self) -> bool {
        self.last_report().is_some_and(|r| r.stopped_by.is_some())
    }

    /// Runs `look` on the monitor after every call sent before it, and returns what it
    /// returns. Waits for the worker.
    ///
    /// # Errors
    ///
    /// As [`checkpoint`](Self::checkpoint) (with a refusal, the answer is lost: ask again).
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let mut b = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?.spawn()?;
    /// b.add_node(3, &[0.5])?;
    /// assert_eq!(b.inspect(|m| (m.nodes(), m.contains_node(3)))?, (1, true));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn inspect<T: Send + 'static>(
        &mut self,
        look: impl FnOnce(&mut Monitor<V, S>) -> T + Send + 'static,
    ) -> Result<T, BackgroundError> {
        self.alive()?;
        let (answer, answered) = bounded(1);
        self.batch.ops.push(Op::Inspect(Box::new(move |m| {
            let _ = answer.send(look(m));
        })));
        self.flush()?;
        let replies = self.replies.clone();
        let value = loop {
            crossbeam_channel::select! {
                recv(answered) -> value => match value {
                    Ok(value) => break value,
                    Err(_) => {
                        self.worker_died();
                        self.alive()?;
                        unreachable!("a dead worker is a failure");
                    }
                },
                recv(replies) -> reply => match reply {
                    Ok(reply) => self.keep(reply),
                    Err(_) => {
                        self.worker_died();
                        self.alive()?;
                    }
                },
            }
        };
        self.take_refusals()?;
        Ok(value)
    }

    /// Queues `call` to run on the monitor after every call sent before it, and returns
    /// without waiting (blocking only while the queue is full, as an event call does): a
    /// binding's own compound call (all or none over several of the monitor's calls),
    /// applied in order with the others. It is not an event call (it takes no sequence
    /// number) and the worker sends nothing back for it: `call` sends what it finds to
    /// where its caller reads it. A panic in `call` ends the worker, as a panic in the
    /// local planner does. O(1).
    ///
    /// # Errors
    ///
    /// As [`add_node`](Self::add_node).
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let mut b = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?.spawn()?;
    /// let (found, answers) = std::sync::mpsc::channel();
    /// b.submit(move |m| {
    ///     let added = m.add_node(0, &[0.5]).and_then(|()| m.add_node(1, &[0.7]));
    ///     let _ = found.send(added.is_ok());
    /// })?;
    /// assert_eq!(b.figures()?.nodes, 2);
    /// assert_eq!(answers.try_recv(), Ok(true));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn submit(
        &mut self,
        call: impl FnOnce(&mut Monitor<V, S>) + Send + 'static,
    ) -> Result<(), BackgroundError> {
        self.push(Op::Inspect(Box::new(call)))
    }

    /// The figures after every call sent before ([`Monitor::figures`]). Waits for the
    /// worker.
    ///
    /// # Errors
    ///
    /// As [`inspect`](Self::inspect).
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let mut b = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?.spawn()?;
    /// b.add_node(0, &[0.5])?;
    /// assert_eq!(b.figures()?.nodes, 1);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn figures(&mut self) -> Result<Figures, BackgroundError> {
        self.inspect(|m| m.figures())
    }

    /// Hands over the last batch, waits for the worker to apply every call, and returns
    /// the monitor with the refusals not yet reported.
    ///
    /// # Errors
    ///
    /// The worker's panic message, when it panicked (the monitor is gone).
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let mut b = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?.spawn()?;
    /// b.add_node(0, &[0.5])?;
    /// b.add_node(0, &[0.5])?; // a duplicate: refused
    /// let (monitor, refusals) = b.finish()?;
    /// assert_eq!((monitor.nodes(), refusals[0].sequence), (1, 1));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn finish(mut self) -> Result<(Monitor<V, S>, Vec<Refusal>), BackgroundError> {
        let _ = self.flush();
        self.alive()?;
        self.to_worker = None;
        let joined = self.worker.take().map(JoinHandle::join);
        match joined {
            Some(Ok(monitor)) => {
                self.drain_replies();
                Ok((monitor, std::mem::take(&mut self.refusals)))
            }
            Some(Err(payload)) => {
                let message = panic_text(&*payload);
                self.failure = Some(message.clone());
                self.failure_reported = true;
                Err(BackgroundError::WorkerPanicked(message))
            }
            None => {
                self.failure_reported = true;
                Err(BackgroundError::WorkerPanicked(
                    "the worker stopped".to_string(),
                ))
            }
        }
    }
}

impl<V: Visibility + Send + 'static, S: EventSink + 'static> Drop for BackgroundMonitor<V, S> {
    /// Hands over the last batch and joins the worker; panics with the worker's panic
    /// when no call reported it.
    fn drop(&mut self) {
        let _ = self.flush();
        self.to_worker = None;
        if let Some(Err(payload)) = self.worker.take().map(JoinHandle::join) {
            self.failure.get_or_insert(panic_text(&*payload));
        }
        if let Some(message) = &self.failure
            && !self.failure_reported
            && !std::thread::panicking()
        {
            panic!("the monitor's thread panicked: {message}");
        }
    }
}

/// The message of a panic's payload (as `std::panic::catch_unwind` gives it): its text when
/// it is a `&str` or a `String`, a fixed sentence otherwise. For bindings that turn a caught
/// panic into an error of their own. O(message length).
///
/// ```
/// let caught = std::panic::catch_unwind(|| panic!("no {}", "luck")).unwrap_err();
/// assert_eq!(roadmap_monitor::panic_text(&*caught), "no luck");
/// ```
pub fn panic_text(payload: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = payload.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = payload.downcast_ref::<String>() {
        s.clone()
    } else {
        "a panic without a message".to_string()
    }
}

impl<V: Visibility + Send + 'static, S: EventSink + 'static> fmt::Debug
    for BackgroundMonitor<V, S>
{
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("BackgroundMonitor")
            .field("sent", &self.sent)
            .field("requested", &self.requested)
            .field("received", &self.received)
            .field("failure", &self.failure)
            .finish_non_exhaustive()
    }
}
