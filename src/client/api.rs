//! The interface every client offers a planner, its errors, and the batching they share.

use super::records::{
    BATCH_ADD, BATCH_REMOVE, BatchHeader, CONTROL_CHECKPOINT, ControlRecord, EdgeRecord,
    MAX_DIMENSION, NodeWord,
};
use super::stream::StreamReport;
use std::fmt;
use std::time::Duration;

/// Why a client could not take an event.
///
/// ```
/// assert_eq!(roadmap_monitor::client::SendError::Full.to_string(), "the monitor's queue is full");
/// ```
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum SendError {
    /// A `try_` form found the queue to the monitor full; nothing was taken. Try again later
    /// (or use the plain form, which waits).
    Full,
    /// The monitor is gone (the sidecar died or left, the monitor thread ended): nothing
    /// more can be sent.
    Disconnected,
    /// A configuration has more values than records can carry ([`MAX_DIMENSION`]).
    TooManyValues {
        /// The node's id.
        id: u64,
        /// How many values it has.
        got: usize,
    },
    /// A configuration's length is not the session's dimension: node batches are packed
    /// by that dimension, so the node cannot be sent (nothing was taken).
    WrongDimension {
        /// The node's id.
        id: u64,
        /// The session's dimension.
        expected: usize,
        /// How many values it has.
        got: usize,
    },
}

impl fmt::Display for SendError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Full => write!(f, "the monitor's queue is full"),
            Self::Disconnected => write!(f, "the monitor is disconnected"),
            Self::TooManyValues { id, got } => write!(
                f,
                "node {id}: configuration has {got} values, at most {MAX_DIMENSION} can be sent"
            ),
            Self::WrongDimension { id, expected, got } => write!(
                f,
                "node {id}: configuration has {got} values, the session is {expected}-D"
            ),
        }
    }
}

impl std::error::Error for SendError {}

/// Why [`MonitorClient::wait_for_report`] returned without the report.
///
/// ```
/// use std::time::Duration;
/// let e = roadmap_monitor::client::WaitError::Timeout { checkpoint: 3, waited: Duration::from_secs(1) };
/// assert_eq!(e.to_string(), "no report for checkpoint 3 within 1s");
/// ```
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum WaitError {
    /// The report did not come in time.
    Timeout {
        /// The checkpoint waited for.
        checkpoint: u64,
        /// How long.
        waited: Duration,
    },
    /// The monitor is gone.
    Disconnected,
}

impl fmt::Display for WaitError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Timeout { checkpoint, waited } => {
                write!(f, "no report for checkpoint {checkpoint} within {waited:?}")
            }
            Self::Disconnected => write!(f, "the monitor is disconnected"),
        }
    }
}

impl std::error::Error for WaitError {}

/// What a planner calls, whether the monitor runs on a thread of its own process
/// ([`InProcessClient`](super::InProcessClient)) or in a sidecar process over shared memory
/// (`ipc::SidecarClient`).
///
/// Events are batched: `add_node` and `add_edge` only append to a local batch until it is
/// full; a full batch, `flush` and `checkpoint` send. The plain forms then wait while the
/// monitor's queue is full (back-pressure: nothing is ever dropped); the `try_` forms return
/// [`SendError::Full`] at once instead and take nothing. Once the monitor is gone every
/// call returns [`SendError::Disconnected`]; none blocks forever or panics.
///
/// Order: nodes are sent before the edges batched with them, so an edge may reach the
/// monitor after nodes added later than it; removals flush everything pending first.
/// Reports never block: [`latest_report`](Self::latest_report) is the newest one received.
///
/// ```
/// use roadmap_monitor::{client::{InProcessClient, MonitorClient}, Monitor, MonitorConfig, space::BoxesSpace};
/// let monitor = Monitor::new(MonitorConfig::builder(2).build()?, BoxesSpace::unit(2))?;
/// let mut client = InProcessClient::spawn(monitor, Default::default());
/// client.add_node(0, &[0.1, 0.1])?;
/// client.add_node(1, &[0.2, 0.1])?;
/// client.add_edge(0, 1)?;
/// let n = client.checkpoint()?;
/// let report = client.wait_for_report(n, std::time::Duration::from_secs(5))?;
/// assert_eq!((report.report.figures.nodes, report.report.figures.edges), (2, 1));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub trait MonitorClient {
    /// Adds a node (waits while the queue is full).
    fn add_node(&mut self, id: u64, q: &[f64]) -> Result<(), SendError>;
    /// Adds a node, or [`SendError::Full`] at once.
    fn try_add_node(&mut self, id: u64, q: &[f64]) -> Result<(), SendError>;
    /// Adds an edge (waits while the queue is full).
    fn add_edge(&mut self, a: u64, b: u64) -> Result<(), SendError>;
    /// Adds an edge, or [`SendError::Full`] at once.
    fn try_add_edge(&mut self, a: u64, b: u64) -> Result<(), SendError>;
    /// Removes an edge (waits while the queue is full).
    fn remove_edge(&mut self, a: u64, b: u64) -> Result<(), SendError>;
    /// Removes a node and its edges (waits while the queue is full).
    fn remove_node(&mut self, id: u64) -> Result<(), SendError>;
    /// Sends everything pending and a checkpoint marker; returns the checkpoint's number
    /// (1-based). Does not wait for the report.
    fn checkpoint(&mut self) -> Result<u64, SendError>;
    /// [`checkpoint`](Self::checkpoint), or [`SendError::Full`] at once (what was sent
    /// before the queue filled stays sent; call again to send the rest).
    fn try_checkpoint(&mut self) -> Result<u64, SendError>;
    /// Sends everything pending (waits while the queue is full).
    fn flush(&mut self) -> Result<(), SendError>;
    /// Sends everything pending, or [`SendError::Full`] at once.
    fn try_flush(&mut self) -> Result<(), SendError>;
    /// The newest report received, if any. Never blocks.
    fn latest_report(&mut self) -> Option<StreamReport>;
    /// Whether the newest report says converged. Never blocks.
    fn converged(&mut self) -> bool;
    /// Whether the monitor is gone. Never blocks.
    fn is_disconnected(&mut self) -> bool;
    /// Waits, at most `timeout`, for the report of checkpoint `checkpoint` (or a later one).
    fn wait_for_report(
        &mut self,
        checkpoint: u64,
        timeout: Duration,
    ) -> Result<StreamReport, WaitError>;
}

/// Batch sizes shared by both clients.
///
/// ```
/// let b = roadmap_monitor::client::Batching::default();
/// assert_eq!((b.nodes, b.edges), (256, 1024));
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Batching {
    /// Node records per batch.
    pub nodes: usize,
    /// Edge records per batch.
    pub edges: usize,
}

impl Default for Batching {
    fn default() -> Self {
        Self {
            nodes: 256,
            edges: 1024,
        }
    }
}

impl Batching {
    /// The [`NodeWord`]s a full node batch of `dimension`-D nodes takes (what a node
    /// publisher's slice and a batch buffer are sized for). No client sends more than
    /// [`MAX_DIMENSION`] values, so a larger `dimension` counts as that.
    pub(crate) fn node_words(&self, dimension: usize) -> usize {
        self.nodes
            .max(1)
            .saturating_mul(1 + dimension.min(MAX_DIMENSION))
    }
}

/// How a batcher hands batches to the monitor.
pub(crate) trait Transport {
    /// Sends a node batch (`header.count` nodes packed into `words`). `blocking`: wait
    /// while full; else `Err(Full)`.
    fn send_nodes(
        &mut self,
        header: BatchHeader,
        words: &mut Vec<NodeWord>,
        blocking: bool,
    ) -> Result<(), SendError>;
    /// Sends edge records.
    fn send_edges(
        &mut self,
        header: BatchHeader,
        records: &mut Vec<EdgeRecord>,
        blocking: bool,
    ) -> Result<(), SendError>;
    /// Sends a control record.
    fn send_control(&mut self, control: ControlRecord, blocking: bool) -> Result<(), SendError>;
    /// Whether the monitor is known to be gone (cheap; no look-up).
    fn gone(&self) -> bool;
    /// Called once at the end of every client call that may have sent something: a
    /// transport that must wake its receiver does it here, once per call rather than once
    /// per message (a checkpoint sends nodes, edges and a control record in one go).
    fn end_of_call(&mut self) {}
}

/// The local batches and the stream's sequence numbering; identical for both clients.
#[derive(Debug)]
pub(crate) struct Batcher {
    pub(crate) session: u64,
    sequence: u64,
    checkpoints: u64,
    batching: Batching,
    /// The session's dimension: every added node is `1 + dimension` words.
    dimension: usize,
    node_kind: u32,
    /// The pending node batch, packed as it goes on the wire.
    node_words: Vec<NodeWord>,
    node_count: usize,
    edge_kind: u32,
    edges: Vec<EdgeRecord>,
}

impl Batcher {
    pub(crate) fn new(session: u64, dimension: usize, batching: Batching) -> Self {
        let batching = Batching {
            nodes: batching.nodes.max(1),
            edges: batching.edges.max(1),
        };
        Self {
            session,
            sequence: 0,
            checkpoints: 0,
            batching,
            dimension,
            node_kind: BATCH_ADD,
            node_words: Vec::with_capacity(batching.node_words(dimension)),
            node_count: 0,
            edge_kind: BATCH_ADD,
            edges: Vec::with_capacity(batching.edges),
        }
    }

    fn header(&self, kind: u32, count: usize) -> BatchHeader {
        BatchHeader {
            session: self.session,
            sequence: self.sequence,
            kind,
            count: count as u32,
        }
    }

    fn send_nodes<T: Transport>(&mut self, t: &mut T, blocking: bool) -> Result<(), SendError> {
        if self.node_count == 0 {
            return Ok(());
        }
        let header = self.header(self.node_kind, self.node_count);
        t.send_nodes(header, &mut self.node_words, blocking)?;
        self.node_words.clear();
        self.node_count = 0;
        self.sequence += 1;
        Ok(())
    }

    fn send_edges<T: Transport>(&mut self, t: &mut T, blocking: bool) -> Result<(), SendError> {
        if self.edges.is_empty() {
            return Ok(());
        }
        // The edges' nodes go first.
        self.send_nodes(t, blocking)?;
        let header = self.header(self.edge_kind, self.edges.len());
        t.send_edges(header, &mut self.edges, blocking)?;
        self.edges.clear();
        self.sequence += 1;
        Ok(())
    }

    /// One client call: `send` on the batches, then the transport's end of the call (a
    /// wake-up at most, once per call), whatever `send` returned.
    pub(crate) fn call<T: Transport, R>(
        &mut self,
        t: &mut T,
        send: impl FnOnce(&mut Self, &mut T) -> Result<R, SendError>,
    ) -> Result<R, SendError> {
        let result = send(self, t);
        t.end_of_call();
        result
    }

    pub(crate) fn send_pending<T: Transport>(
        &mut self,
        t: &mut T,
        blocking: bool,
    ) -> Result<(), SendError> {
        if t.gone() {
            return Err(SendError::Disconnected);
        }
        // Removals are sent on their own right after everything before them, so sending
        // nodes then edges keeps the order that matters.
        self.send_nodes(t, blocking)?;
        self.send_edges(t, blocking)
    }

    pub(crate) fn push_node<T: Transport>(
        &mut self,
        t: &mut T,
        kind: u32,
        id: u64,
        q: &[f64],
        blocking: bool,
    ) -> Result<(), SendError> {
        if t.gone() {
            return Err(SendError::Disconnected);
        }
        if q.len() > MAX_DIMENSION {
            return Err(SendError::TooManyValues { id, got: q.len() });
        }
        if kind == BATCH_ADD && q.len() != self.dimension {
            return Err(SendError::WrongDimension {
                id,
                expected: self.dimension,
                got: q.len(),
            });
        }
        if kind != self.node_kind || kind == BATCH_REMOVE || self.edge_kind == BATCH_REMOVE {
            self.send_pending(t, blocking)?;
            self.node_kind = kind;
            self.edge_kind = BATCH_ADD;
        }
        if self.node_count >= self.batching.nodes {
            self.send_nodes(t, blocking)?;
        }
        if kind == BATCH_REMOVE {
            // Removal batches carry ids only (`node_batch_words`).
            self.node_words.push(NodeWord::id(id));
        } else {
            NodeWord::push_node(&mut self.node_words, id, q);
        }
        self.node_count += 1;
        if kind == BATCH_REMOVE {
            self.send_nodes(t, blocking)?;
        }
        Ok(())
    }

    pub(crate) fn push_edge<T: Transport>(
        &mut self,
        t: &mut T,
        kind: u32,
        a: u64,
        b: u64,
        blocking: bool,
    ) -> Result<(), SendError> {
        if t.gone() {
            return Err(SendError::Disconnected);
        }
        if kind != self.edge_kind || kind == BATCH_REMOVE || self.node_kind == BATCH_REMOVE {
            self.send_pending(t, blocking)?;
            self.edge_kind = kind;
            self.node_kind = BATCH_ADD;
        }
        if self.edges.len() >= self.batching.edges {
            self.send_edges(t, blocking)?;
        }
        self.edges.push(EdgeRecord { a, b });
        if kind == BATCH_REMOVE {
            self.send_edges(t, blocking)?;
        }
        Ok(())
    }

    pub(crate) fn send_checkpoint<T: Transport>(
        &mut self,
        t: &mut T,
        blocking: bool,
    ) -> Result<u64, SendError> {
        self.send_pending(t, blocking)?;
        let number = self.checkpoints + 1;
        let control = ControlRecord {
            session: self.session,
            sequence: self.sequence,
            number,
            kind: CONTROL_CHECKPOINT,
            reserved: 0,
        };
        t.send_control(control, blocking)?;
        self.sequence += 1;
        self.checkpoints = number;
        Ok(number)
    }

    #[cfg_attr(not(feature = "ipc"), allow(dead_code))]
    pub(crate) fn send_control<T: Transport>(
        &mut self,
        t: &mut T,
        kind: u32,
        blocking: bool,
    ) -> Result<(), SendError> {
        self.send_pending(t, blocking)?;
        let control = ControlRecord {
            session: self.session,
            sequence: self.sequence,
            number: self.checkpoints,
            kind,
            reserved: 0,
        };
        t.send_control(control, blocking)?;
        self.sequence += 1;
        Ok(())
    }
}
