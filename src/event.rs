//! The events a planner streams into a monitor, and the sink accepted events pass through.

use crate::report::CheckpointReport;
use serde::{Deserialize, Serialize};

/// One roadmap change, as a planner makes it; a JSON-lines event stream holds one a line
/// (`{"op": "node", "id": 0, "q": [..]}`, `{"op": "edge", "a": 0, "b": 7}`, ...).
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

/// A borrowed [`Event`]: what the stream monitor of the clients hands its sink, so
/// that passing events on costs no allocation.
///
/// ```
/// use roadmap_monitor::{client::EventRef, Event};
/// let e = EventRef::Node { id: 1, q: &[0.5] };
/// assert_eq!(e.to_event(), Event::Node { id: 1, q: vec![0.5] });
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EventRef<'a> {
    /// A node with its configuration.
    Node {
        /// The planner's id.
        id: u64,
        /// The configuration.
        q: &'a [f64],
    },
    /// An edge.
    Edge {
        /// One endpoint.
        a: u64,
        /// The other endpoint.
        b: u64,
    },
    /// An edge removal.
    RemoveEdge {
        /// One endpoint.
        a: u64,
        /// The other endpoint.
        b: u64,
    },
    /// A node removal.
    RemoveNode {
        /// The node.
        id: u64,
    },
    /// A checkpoint.
    Checkpoint,
}

impl EventRef<'_> {
    /// The owned [`Event`]. O(d).
    ///
    /// ```
    /// assert_eq!(roadmap_monitor::client::EventRef::Checkpoint.to_event(), roadmap_monitor::Event::Checkpoint);
    /// ```
    pub fn to_event(&self) -> Event {
        match *self {
            Self::Node { id, q } => Event::Node { id, q: q.to_vec() },
            Self::Edge { a, b } => Event::Edge { a, b },
            Self::RemoveEdge { a, b } => Event::RemoveEdge { a, b },
            Self::RemoveNode { id } => Event::RemoveNode { id },
            Self::Checkpoint => Event::Checkpoint,
        }
    }

    /// The borrowed form of `event`.
    ///
    /// ```
    /// use roadmap_monitor::{client::EventRef, Event};
    /// let e = Event::Edge { a: 1, b: 2 };
    /// assert_eq!(EventRef::from_event(&e), EventRef::Edge { a: 1, b: 2 });
    /// ```
    pub fn from_event(event: &Event) -> EventRef<'_> {
        match event {
            Event::Node { id, q } => EventRef::Node { id: *id, q },
            Event::Edge { a, b } => EventRef::Edge { a: *a, b: *b },
            Event::RemoveEdge { a, b } => EventRef::RemoveEdge { a: *a, b: *b },
            Event::RemoveNode { id } => EventRef::RemoveNode { id: *id },
            Event::Checkpoint => EventRef::Checkpoint,
        }
    }
}

/// Where accepted changes and checkpoint reports go after the monitor took them: a
/// recorder, a logger. A [`Monitor`](crate::Monitor) built
/// [`with_sink`](crate::Monitor::with_sink) calls it for every change it accepted, in
/// order, and for every report right after its checkpoint event; a refused change never
/// reaches it. The sidecar and the in-process client hand their sinks the same calls.
///
/// ```
/// use roadmap_monitor::{client::{EventRef, EventSink}, space::BoxesSpace, CheckpointReport, Event, Monitor, MonitorConfig};
/// #[derive(Default)]
/// struct Kept(Vec<Event>);
/// impl EventSink for Kept {
///     fn on_event(&mut self, event: EventRef<'_>) { self.0.push(event.to_event()); }
///     fn on_checkpoint(&mut self, _report: &CheckpointReport) {}
/// }
/// let mut monitor = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?
///     .with_sink(Kept::default());
/// monitor.add_node(0, &[0.5])?;
/// assert!(monitor.add_node(0, &[0.5]).is_err()); // refused: not passed on
/// monitor.checkpoint();
/// assert_eq!(monitor.sink().0, vec![Event::Node { id: 0, q: vec![0.5] }, Event::Checkpoint]);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub trait EventSink: Send {
    /// An event the monitor accepted.
    fn on_event(&mut self, event: EventRef<'_>);

    /// The report of the checkpoint event just passed to [`on_event`](Self::on_event).
    fn on_checkpoint(&mut self, report: &CheckpointReport);

    /// One accepted edge from `a` to each of `others`, in order: what
    /// [`Monitor::add_edges`](crate::Monitor::add_edges) took. By default one
    /// [`on_event`](Self::on_event) per edge; a recorder stores them together.
    fn on_edges(&mut self, a: u64, others: &[u64]) {
        for &b in others {
            self.on_event(EventRef::Edge { a, b });
        }
    }
}

/// A boxed sink is a sink: one chosen at run time (the sidecar's recorder of either kind).
impl<S: EventSink + ?Sized> EventSink for Box<S> {
    #[inline]
    fn on_event(&mut self, event: EventRef<'_>) {
        (**self).on_event(event);
    }
    fn on_checkpoint(&mut self, report: &CheckpointReport) {
        (**self).on_checkpoint(report);
    }
    #[inline]
    fn on_edges(&mut self, a: u64, others: &[u64]) {
        (**self).on_edges(a, others);
    }
}

/// The sink that keeps nothing: a monitor's sink until one is given, at no cost.
///
/// ```
/// use roadmap_monitor::client::{EventRef, EventSink, NoSink};
/// NoSink.on_event(EventRef::Checkpoint);
/// ```
#[derive(Clone, Copy, Debug, Default)]
pub struct NoSink;

impl EventSink for NoSink {
    #[inline]
    fn on_event(&mut self, _event: EventRef<'_>) {}
    #[inline]
    fn on_checkpoint(&mut self, _report: &CheckpointReport) {}
    #[inline]
    fn on_edges(&mut self, _a: u64, _others: &[u64]) {}
}
