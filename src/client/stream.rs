//! A monitor fed by a stream of records: validates, applies, counts what it refuses, and
//! passes every accepted event through one sink.

use super::records::{
    BATCH_ADD, BATCH_REMOVE, BatchHeader, CONTROL_CHECKPOINT, CONTROL_GOODBYE, ControlRecord,
    EdgeRecord, MAX_DIMENSION, NodeWord, REPORT_CHECKPOINT, ReportRecord, STATUS_OK,
    node_batch_words,
};
use crate::event::{EventRef, EventSink, NoSink};
use crate::report::text_field;
use crate::{CheckpointNumbers, CheckpointReport, EventError, Monitor, Visibility};

/// How much input a stream's receiver refused, by kind.
///
/// ```
/// let r = roadmap_monitor::client::RejectedCounts { nodes: 1, edges: 2, removals: 0, messages: 1 };
/// assert_eq!(r.total(), 4);
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RejectedCounts {
    /// Node records refused (duplicate id, bad dimension, value not finite, out of bounds).
    pub nodes: u64,
    /// Edge records refused (unknown node, self-loop).
    pub edges: u64,
    /// Removal records refused.
    pub removals: u64,
    /// Whole messages refused (wrong session, sequence, kind, or record count).
    pub messages: u64,
}

impl RejectedCounts {
    /// All refusals together.
    ///
    /// ```
    /// assert_eq!(roadmap_monitor::client::RejectedCounts::default().total(), 0);
    /// ```
    pub fn total(&self) -> u64 {
        self.nodes + self.edges + self.removals + self.messages
    }
}

/// A checkpoint's report as a streaming client sees it: the monitor's
/// [`CheckpointReport`] plus what the receiver refused so far.
///
/// ```
/// use roadmap_monitor::{client::StreamReport, Monitor, MonitorConfig, space::BoxesSpace};
/// let mut m = Monitor::new(MonitorConfig::builder(2).build()?, BoxesSpace::unit(2))?;
/// let r = StreamReport::from_report(m.checkpoint());
/// assert_eq!((r.report.checkpoint, r.rejected.total()), (1, 0));
/// # Ok::<(), roadmap_monitor::BuildError>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct StreamReport {
    /// The monitor's report.
    pub report: CheckpointReport,
    /// Input refused so far in this session.
    pub rejected: RejectedCounts,
    /// Events applied so far in this session.
    pub accepted_events: u64,
    /// The last refusal's reason, if any.
    pub last_rejection: Option<String>,
}

impl StreamReport {
    /// A report with nothing refused.
    ///
    /// ```
    /// # use roadmap_monitor::{client::StreamReport, Monitor, MonitorConfig, space::BoxesSpace};
    /// # let mut m = Monitor::new(MonitorConfig::builder(2).build()?, BoxesSpace::unit(2))?;
    /// assert!(StreamReport::from_report(m.checkpoint()).last_rejection.is_none());
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn from_report(report: CheckpointReport) -> Self {
        Self {
            report,
            rejected: RejectedCounts::default(),
            accepted_events: 0,
            last_rejection: None,
        }
    }

    /// The wire form, with `kind` [`REPORT_CHECKPOINT`] and `session`; the sidecar node id
    /// fields are left 0. O(1).
    ///
    /// ```
    /// # use roadmap_monitor::{client::StreamReport, Monitor, MonitorConfig, space::BoxesSpace};
    /// # let mut m = Monitor::new(MonitorConfig::builder(2).build()?, BoxesSpace::unit(2))?;
    /// let r = StreamReport::from_report(m.checkpoint());
    /// assert_eq!(StreamReport::from_record(&r.to_record(9, 2)), r);
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn to_record(&self, session: u64, dimension: usize) -> ReportRecord {
        let mut record = ReportRecord {
            session,
            numbers: self.report.numbers,
            accepted_events: self.accepted_events,
            rejected_nodes: self.rejected.nodes,
            rejected_edges: self.rejected.edges,
            rejected_removals: self.rejected.removals,
            rejected_messages: self.rejected.messages,
            kind: REPORT_CHECKPOINT,
            status: STATUS_OK,
            converged: self.report.converged as u32,
            dimension: dimension as u32,
            ..ReportRecord::default()
        };
        record.stopped_by = text_field(self.report.stopped_by.as_deref().unwrap_or(""));
        record.message = text_field(self.last_rejection.as_deref().unwrap_or(""));
        record
    }

    /// The report a wire record carries. O(1).
    ///
    /// ```
    /// let r = roadmap_monitor::client::StreamReport::from_record(&Default::default());
    /// assert_eq!(r.report.checkpoint, 0);
    /// ```
    pub fn from_record(record: &ReportRecord) -> Self {
        let message = record.message_text();
        Self {
            report: CheckpointReport {
                numbers: record.numbers,
                converged: record.converged != 0,
                stopped_by: record.stopped_by_name(),
            },
            rejected: RejectedCounts {
                nodes: record.rejected_nodes,
                edges: record.rejected_edges,
                removals: record.rejected_removals,
                messages: record.rejected_messages,
            },
            accepted_events: record.accepted_events,
            last_rejection: (!message.is_empty()).then_some(message),
        }
    }
}

/// What a control record asked of a [`StreamMonitor`], once
/// [`accept_control`](StreamMonitor::accept_control) has done it.
///
/// ```
/// let c = roadmap_monitor::client::Control::Goodbye;
/// assert!(matches!(c, roadmap_monitor::client::Control::Goodbye));
/// ```
#[derive(Clone, Debug, PartialEq)]
pub enum Control {
    /// A checkpoint was made; its report (boxed: the other outcomes carry nothing).
    Checkpoint(Box<StreamReport>),
    /// The planner ends its session: stop reading it.
    Goodbye,
    /// A record of unknown kind, counted as a malformed message.
    Refused,
}

/// A [`Monitor`] fed by a record stream: each event goes through
/// [`accept`](Self::accept), which applies it and counts a refusal by kind (never panics).
/// The monitor's own [`EventSink`] hears what it accepted, as for any monitor.
///
/// ```
/// use roadmap_monitor::{client::{EventRef, StreamMonitor}, Monitor, MonitorConfig, space::BoxesSpace};
/// let monitor = Monitor::new(MonitorConfig::builder(2).build()?, BoxesSpace::unit(2))?;
/// let mut s = StreamMonitor::new(monitor);
/// s.accept(EventRef::Node { id: 0, q: &[0.5, 0.5] });
/// s.accept(EventRef::Node { id: 1, q: &[0.5, f64::NAN] });
/// s.accept(EventRef::Edge { a: 0, b: 9 });
/// let r = s.checkpoint();
/// assert_eq!((r.report.figures.nodes, r.rejected.nodes, r.rejected.edges), (1, 1, 1));
/// # Ok::<(), roadmap_monitor::BuildError>(())
/// ```
pub struct StreamMonitor<V: Visibility, S: EventSink = Box<dyn EventSink>> {
    monitor: Monitor<V, S>,
    rejected: RejectedCounts,
    accepted_events: u64,
    last_rejection: Option<String>,
    events_since_checkpoint: u64,
}

impl<V: Visibility> StreamMonitor<V> {
    /// A stream monitor with no sink.
    ///
    /// ```
    /// # use roadmap_monitor::{client::StreamMonitor, Monitor, MonitorConfig, space::BoxesSpace};
    /// let s = StreamMonitor::new(Monitor::new(MonitorConfig::builder(2).build()?, BoxesSpace::unit(2))?);
    /// assert_eq!(s.monitor().nodes(), 0);
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn new(monitor: Monitor<V>) -> Self {
        Self::with_sink(monitor, Box::new(NoSink))
    }

    /// A stream monitor that passes accepted events and reports to `sink`.
    ///
    /// ```
    /// # use roadmap_monitor::{client::{NoSink, StreamMonitor}, Monitor, MonitorConfig, space::BoxesSpace};
    /// let s = StreamMonitor::with_sink(Monitor::new(MonitorConfig::builder(2).build()?, BoxesSpace::unit(2))?, Box::new(NoSink));
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn with_sink(monitor: Monitor<V>, sink: Box<dyn EventSink>) -> Self {
        Self::from_monitor(monitor.with_sink(sink))
    }
}

impl<V: Visibility, S: EventSink> StreamMonitor<V, S> {
    /// A stream monitor over `monitor`, whose sink hears the accepted events and reports.
    ///
    /// ```
    /// # use roadmap_monitor::{client::{NoSink, StreamMonitor}, Monitor, MonitorConfig, space::BoxesSpace};
    /// let m = Monitor::new(MonitorConfig::builder(2).build()?, BoxesSpace::unit(2))?.with_sink(NoSink);
    /// let s = StreamMonitor::from_monitor(m);
    /// assert_eq!(s.monitor().nodes(), 0);
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn from_monitor(monitor: Monitor<V, S>) -> Self {
        Self {
            monitor,
            rejected: RejectedCounts::default(),
            accepted_events: 0,
            last_rejection: None,
            events_since_checkpoint: 0,
        }
    }

    /// The monitor.
    ///
    /// ```
    /// # use roadmap_monitor::{client::StreamMonitor, Monitor, MonitorConfig, space::BoxesSpace};
    /// # let s = StreamMonitor::new(Monitor::new(MonitorConfig::builder(2).build()?, BoxesSpace::unit(2))?);
    /// assert_eq!(s.monitor().config().dimension(), 2);
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn monitor(&self) -> &Monitor<V, S> {
        &self.monitor
    }

    /// The monitor, taken back without its sink (which is dropped).
    ///
    /// ```
    /// # use roadmap_monitor::{client::StreamMonitor, Monitor, MonitorConfig, space::BoxesSpace};
    /// # let s = StreamMonitor::new(Monitor::new(MonitorConfig::builder(2).build()?, BoxesSpace::unit(2))?);
    /// assert_eq!(s.into_monitor().nodes(), 0);
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn into_monitor(self) -> Monitor<V> {
        self.monitor.into_parts().0
    }

    /// Refusals so far.
    ///
    /// ```
    /// # use roadmap_monitor::{client::StreamMonitor, Monitor, MonitorConfig, space::BoxesSpace};
    /// # let s = StreamMonitor::new(Monitor::new(MonitorConfig::builder(2).build()?, BoxesSpace::unit(2))?);
    /// assert_eq!(s.rejected().total(), 0);
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn rejected(&self) -> RejectedCounts {
        self.rejected
    }

    /// Whether any event was applied since the last checkpoint (so that a final report
    /// would say something new).
    ///
    /// ```
    /// # use roadmap_monitor::{client::{EventRef, StreamMonitor}, Monitor, MonitorConfig, space::BoxesSpace};
    /// # let mut s = StreamMonitor::new(Monitor::new(MonitorConfig::builder(2).build()?, BoxesSpace::unit(2))?);
    /// s.accept(EventRef::Node { id: 0, q: &[0.5, 0.5] });
    /// assert!(s.has_events_since_checkpoint());
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn has_events_since_checkpoint(&self) -> bool {
        self.events_since_checkpoint > 0
    }

    /// Applies one event: THE path every streamed event takes. A refused event is counted
    /// by kind and its reason kept; the monitor's sink hears an accepted one, and a
    /// checkpoint's report after it. O(the monitor's cost for the event).
    ///
    /// ```
    /// # use roadmap_monitor::{client::{EventRef, StreamMonitor}, Monitor, MonitorConfig, space::BoxesSpace};
    /// # let mut s = StreamMonitor::new(Monitor::new(MonitorConfig::builder(2).build()?, BoxesSpace::unit(2))?);
    /// assert!(s.accept(EventRef::Checkpoint).is_some());
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn accept(&mut self, event: EventRef<'_>) -> Option<StreamReport> {
        let result = self.monitor.apply_ref(event);
        match result {
            Ok(report) => {
                self.accepted_events += 1;
                match report {
                    Some(report) => {
                        self.events_since_checkpoint = 0;
                        Some(self.stream_report(report))
                    }
                    None => {
                        self.events_since_checkpoint += 1;
                        None
                    }
                }
            }
            Err(error) => {
                match error {
                    EventError::Node(_) => self.rejected.nodes += 1,
                    EventError::Edge(_) => self.rejected.edges += 1,
                    EventError::RemoveEdge(_) | EventError::RemoveNode(_) => {
                        self.rejected.removals += 1
                    }
                }
                self.last_rejection = Some(error.to_string());
                None
            }
        }
    }

    /// Applies a node batch (packed [`NodeWord`]s, see [`node_batch_words`]): the path of
    /// every node from either client. A batch of unknown kind, or whose slice length is not
    /// what `header.count` nodes of the monitor's dimension take, is refused whole as a
    /// malformed message; otherwise each node goes through [`accept`](Self::accept).
    /// O(words + the monitor's cost).
    ///
    /// ```
    /// # use roadmap_monitor::{client::{BatchHeader, NodeWord, StreamMonitor, BATCH_ADD}, Monitor, MonitorConfig, space::BoxesSpace};
    /// # let mut s = StreamMonitor::new(Monitor::new(MonitorConfig::builder(2).build()?, BoxesSpace::unit(2))?);
    /// let mut words = Vec::new();
    /// NodeWord::push_node(&mut words, 1, &[0.5, 0.5]);
    /// let header = BatchHeader { session: 1, sequence: 0, kind: BATCH_ADD, count: 1 };
    /// s.accept_node_batch(&header, &words);
    /// s.accept_node_batch(&header, &words[..2]); // one word short: malformed
    /// assert_eq!((s.monitor().nodes(), s.rejected().messages), (1, 1));
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn accept_node_batch(&mut self, header: &BatchHeader, words: &[NodeWord]) {
        let dimension = self.monitor.config().dimension();
        let count = header.count as usize;
        let Some(expected) = node_batch_words(header.kind, count, dimension) else {
            return self.reject_message(format!(
                "node batch {}: unknown kind {}",
                header.sequence, header.kind
            ));
        };
        if words.len() != expected {
            return self.reject_message(format!(
                "node batch {}: count {count} needs {expected} words, got {}",
                header.sequence,
                words.len()
            ));
        }
        if header.kind == BATCH_REMOVE {
            for word in words {
                self.accept(EventRef::RemoveNode { id: word.as_id() });
            }
            return;
        }
        if dimension > MAX_DIMENSION {
            // No client sends more values (SendError::TooManyValues); keeps `q` on the stack.
            return self.reject_message(format!(
                "node batch {}: dimension {dimension} is above {MAX_DIMENSION}",
                header.sequence
            ));
        }
        let mut q = [0.0; MAX_DIMENSION];
        for node in words.chunks_exact(1 + dimension) {
            for (value, word) in q.iter_mut().zip(&node[1..]) {
                *value = word.as_value();
            }
            self.accept(EventRef::Node {
                id: node[0].as_id(),
                q: &q[..dimension],
            });
        }
    }

    /// Applies an edge batch: the path of every edge from either client. A batch whose
    /// `header.count` is not its number of records, or of unknown kind, is refused whole
    /// as a malformed message; otherwise each edge goes through [`accept`](Self::accept).
    /// O(records + the monitor's cost).
    ///
    /// ```
    /// # use roadmap_monitor::{client::{BatchHeader, EdgeRecord, EventRef, StreamMonitor, BATCH_ADD}, Monitor, MonitorConfig, space::BoxesSpace};
    /// # let mut s = StreamMonitor::new(Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?);
    /// s.accept(EventRef::Node { id: 0, q: &[0.2] });
    /// s.accept(EventRef::Node { id: 1, q: &[0.4] });
    /// let edges = [EdgeRecord { a: 0, b: 1 }];
    /// let header = BatchHeader { session: 1, sequence: 2, kind: BATCH_ADD, count: 1 };
    /// s.accept_edge_batch(&header, &edges);
    /// s.accept_edge_batch(&BatchHeader { count: 2, ..header }, &edges); // count disagrees
    /// s.accept_edge_batch(&BatchHeader { kind: 9, ..header }, &edges); // unknown kind
    /// assert_eq!((s.monitor().edges(), s.rejected().messages), (1, 2));
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn accept_edge_batch(&mut self, header: &BatchHeader, records: &[EdgeRecord]) {
        if header.count as usize != records.len() {
            return self.reject_message(format!(
                "edge batch {}: count {} but {} records",
                header.sequence,
                header.count,
                records.len()
            ));
        }
        match header.kind {
            BATCH_ADD => records.iter().for_each(|r| {
                self.accept(EventRef::Edge { a: r.a, b: r.b });
            }),
            BATCH_REMOVE => records.iter().for_each(|r| {
                self.accept(EventRef::RemoveEdge { a: r.a, b: r.b });
            }),
            kind => self.reject_message(format!(
                "edge batch {}: unknown kind {kind}",
                header.sequence
            )),
        }
    }

    /// Applies a control record: the path of every checkpoint and goodbye from either
    /// client. A record of unknown kind is refused as a malformed message. O(a checkpoint)
    /// for a checkpoint, O(1) otherwise.
    ///
    /// ```
    /// # use roadmap_monitor::client::{Control, ControlRecord, StreamMonitor, CONTROL_CHECKPOINT, CONTROL_GOODBYE};
    /// # use roadmap_monitor::{Monitor, MonitorConfig, space::BoxesSpace};
    /// # let mut s = StreamMonitor::new(Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?);
    /// let record = ControlRecord { session: 1, sequence: 0, number: 1, kind: CONTROL_CHECKPOINT, reserved: 0 };
    /// assert!(matches!(s.accept_control(&record), Control::Checkpoint(_)));
    /// assert!(matches!(s.accept_control(&ControlRecord { kind: 7, ..record }), Control::Refused));
    /// assert!(matches!(s.accept_control(&ControlRecord { kind: CONTROL_GOODBYE, ..record }), Control::Goodbye));
    /// assert_eq!(s.rejected().messages, 1);
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn accept_control(&mut self, record: &ControlRecord) -> Control {
        match record.kind {
            CONTROL_CHECKPOINT => Control::Checkpoint(Box::new(self.checkpoint())),
            CONTROL_GOODBYE => Control::Goodbye,
            kind => {
                self.reject_message(format!("control record of unknown kind {kind}"));
                Control::Refused
            }
        }
    }

    /// Counts a whole message refused (wrong session, sequence, kind, record count).
    ///
    /// ```
    /// # use roadmap_monitor::{client::StreamMonitor, Monitor, MonitorConfig, space::BoxesSpace};
    /// # let mut s = StreamMonitor::new(Monitor::new(MonitorConfig::builder(2).build()?, BoxesSpace::unit(2))?);
    /// s.reject_message("batch 4: count 9 but 3 records".into());
    /// assert_eq!(s.rejected().messages, 1);
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn reject_message(&mut self, reason: String) {
        self.rejected.messages += 1;
        self.last_rejection = Some(reason);
    }

    /// A checkpoint, through [`accept`](Self::accept).
    ///
    /// ```
    /// # use roadmap_monitor::{client::StreamMonitor, Monitor, MonitorConfig, space::BoxesSpace};
    /// # let mut s = StreamMonitor::new(Monitor::new(MonitorConfig::builder(2).build()?, BoxesSpace::unit(2))?);
    /// assert_eq!(s.checkpoint().report.checkpoint, 1);
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn checkpoint(&mut self) -> StreamReport {
        match self.accept(EventRef::Checkpoint) {
            Some(report) => report,
            None => unreachable!("a checkpoint is never refused"),
        }
    }

    /// The report of the empty roadmap (checkpoint 0), without making a checkpoint: what a
    /// receiver answers to a hello. O(W).
    ///
    /// ```
    /// # use roadmap_monitor::{client::StreamMonitor, Monitor, MonitorConfig, space::BoxesSpace};
    /// # let mut s = StreamMonitor::new(Monitor::new(MonitorConfig::builder(2).witnesses(vec![vec![0.5, 0.5]]).build()?, BoxesSpace::unit(2))?);
    /// let r = s.current_figures_report();
    /// assert_eq!((r.report.checkpoint, r.report.figures.witnesses), (0, 1));
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn current_figures_report(&mut self) -> StreamReport {
        let figures = self.monitor.figures();
        let last = self.monitor.last_report().cloned();
        // What the run has ruled out is the last checkpoint's: no checkpoint, no evidence.
        let since = last
            .as_ref()
            .map_or_else(CheckpointNumbers::default, |r| r.numbers);
        let report = CheckpointReport {
            numbers: CheckpointNumbers {
                checkpoint: since.checkpoint,
                figures,
                oracle_calls: self.monitor.oracle_calls(),
                ruled_out_chance: since.ruled_out_chance,
                quiet_nodes: since.quiet_nodes,
                ..CheckpointNumbers::default()
            },
            converged: self.monitor.converged(),
            stopped_by: last.and_then(|r| r.stopped_by),
        };
        self.stream_report(report)
    }

    fn stream_report(&self, report: CheckpointReport) -> StreamReport {
        StreamReport {
            report,
            rejected: self.rejected,
            accepted_events: self.accepted_events,
            last_rejection: self.last_rejection.clone(),
        }
    }
}
