//! The sidecar's loop: one monitor per planner session, fed from shared memory.

use super::services::{
    CONTROL_BUFFER, EDGE_BUFFER, Ipc, Liveness, NODE_BUFFER, Peer, ServiceError, Services,
    SidecarPorts, VERDICT_CONVERGED, VERDICT_REPORT, create_node, join_id, split_id,
};
use crate::catalogue::LoadedScene;
use crate::client::{
    BatchHeader, CONTROL_GOODBYE, Control, ControlRecord, EdgeRecord, EventSink, Hello, NodeWord,
    PROTOCOL_VERSION, REPORT_ACCEPTED, REPORT_CHECKPOINT, REPORT_FINAL, REPORT_REFUSED,
    ReportRecord, STATUS_BAD_WITNESSES, STATUS_BUSY, STATUS_DIMENSION_MISMATCH,
    STATUS_PROTOCOL_MISMATCH, STATUS_SCENE_MISMATCH, StreamMonitor, StreamReport,
};
use crate::report::text_field;
use crate::space::StateSpace;
use crate::{BuildError, Criterion, Monitor, MonitorConfig, UsableBasis};
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;
use std::fmt;
use std::sync::Arc;
use std::time::{Duration, Instant};

type Space = Arc<dyn StateSpace + Send + Sync>;

/// How a sidecar runs.
///
/// ```
/// let scene = roadmap_monitor::catalogue::load_scene("boxes-2d")?;
/// let c = roadmap_monitor::ipc::SidecarConfig::new("demo", scene);
/// assert!(c.witnesses.is_empty() && !c.once);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug)]
pub struct SidecarConfig {
    /// The NAME of `roadmap-monitor/NAME/*`.
    pub service: String,
    /// The scene: its dimension and fingerprint are what a hello must match.
    pub scene: LoadedScene,
    /// Witnesses used when a hello brings none.
    pub witnesses: Vec<Vec<f64>>,
    /// docs/metrics.md §2 `x`.
    pub usable_fraction: f64,
    /// docs/metrics.md §2 basis.
    pub usable_basis: UsableBasis,
    /// The convergence criterion.
    pub criterion: Criterion,
    /// The confidence level of the coverage and connectivity intervals.
    pub confidence: f64,
    /// Exit after the first session ends (goodbye or planner death) instead of waiting for
    /// the next planner.
    pub once: bool,
    /// How often the planner's liveness is checked (only while the sidecar has nothing to
    /// apply, so never between a message and its handling).
    pub liveness_interval: Duration,
    /// How long the sidecar keeps polling the planner's streams after the last message
    /// before it blocks (see `docs/ipc.md`, *Latency*): a message that comes within it is
    /// taken without a wake-up; costs at most this much CPU time per pause in the stream.
    /// Zero: block at once.
    pub idle_spin: Duration,
}

impl SidecarConfig {
    /// Defaults: no witnesses of its own, the defaults of docs/metrics.md, serve sessions until
    /// stopped, liveness every 100 ms, 200 µs of polling before blocking.
    ///
    /// ```
    /// # let scene = roadmap_monitor::catalogue::load_scene("boxes-2d")?;
    /// let c = roadmap_monitor::ipc::SidecarConfig::new("x", scene);
    /// assert_eq!((c.usable_fraction, c.idle_spin.as_micros()), (0.01, 200));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn new(service: &str, scene: LoadedScene) -> Self {
        Self {
            service: service.to_string(),
            scene,
            witnesses: Vec::new(),
            usable_fraction: 0.01,
            usable_basis: UsableBasis::Largest,
            criterion: Criterion::default(),
            confidence: crate::DEFAULT_CONFIDENCE,
            once: false,
            liveness_interval: Duration::from_millis(100),
            idle_spin: IDLE_SPIN,
        }
    }
}

/// [`SidecarConfig::idle_spin`] by default (also the CLI's `--idle-spin-us`): long enough
/// that a planner's next message or checkpoint almost always comes while the sidecar still
/// polls (docs/ipc.md, "Measured").
pub(crate) const IDLE_SPIN: Duration = Duration::from_micros(200);

/// How far past the expected sequence number a planner's message can be: the messages in
/// between must wait in the streams' buffers (or be the other streams' heads). A message
/// beyond it cannot come from a planner that follows the protocol: it is counted and
/// dropped, never skipped to (which would refuse every later message of the session).
const IN_FLIGHT_LIMIT: u64 = (NODE_BUFFER + EDGE_BUFFER + CONTROL_BUFFER + 3) as u64;

/// The longest the sidecar blocks without looking at signals and housekeeping.
const MAX_IDLE_WAIT: Duration = Duration::from_millis(50);

/// How a session ended.
///
/// ```
/// assert_eq!(roadmap_monitor::ipc::SessionEnd::PlannerDied.to_string(), "the planner died");
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SessionEnd {
    /// The planner said goodbye.
    Goodbye,
    /// The planner's process died (iceoryx2 dead-node detection) or its node vanished.
    PlannerDied,
    /// The sidecar was asked to terminate (SIGTERM, SIGINT).
    Terminated,
}

impl fmt::Display for SessionEnd {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Goodbye => "the planner said goodbye",
            Self::PlannerDied => "the planner died",
            Self::Terminated => "the sidecar was asked to terminate",
        })
    }
}

/// What a running sidecar tells its owner (the CLI prints it), and where it gets the
/// [`EventSink`] of each session: a recorder (`--record FILE`) returns its sink from
/// [`session_started`](Self::session_started).
///
/// ```
/// use roadmap_monitor::client::{EventSink, Hello, NoSink, StreamReport};
/// use roadmap_monitor::ipc::{SessionEnd, SidecarObserver};
/// use roadmap_monitor::MonitorConfig;
/// struct Count(u64);
/// impl SidecarObserver for Count {
///     fn session_started(&mut self, _: &Hello, _: &MonitorConfig) -> Box<dyn EventSink> { Box::new(NoSink) }
///     fn session_refused(&mut self, _: &Hello, _: &str) {}
///     fn report(&mut self, _: u64, _: u32, _: &StreamReport) { self.0 += 1; }
///     fn session_ended(&mut self, _: u64, _: SessionEnd) {}
/// }
/// let mut c = Count(0);
/// c.session_ended(1, SessionEnd::Goodbye);
/// assert_eq!(c.0, 0);
/// ```
pub trait SidecarObserver {
    /// A hello was accepted and the session's monitor built from `config`; returns the
    /// sink for this session's events (where a recorder hooks in).
    fn session_started(&mut self, hello: &Hello, config: &MonitorConfig) -> Box<dyn EventSink>;
    /// A hello was refused.
    fn session_refused(&mut self, hello: &Hello, reason: &str);
    /// A report was published (`kind`: `REPORT_CHECKPOINT` or `REPORT_FINAL`).
    fn report(&mut self, session: u64, kind: u32, report: &StreamReport);
    /// A session ended.
    fn session_ended(&mut self, session: u64, end: SessionEnd);
}

/// An observer that does nothing and records nothing.
///
/// ```
/// use roadmap_monitor::ipc::{QuietObserver, SidecarObserver};
/// let mut o = QuietObserver;
/// o.session_ended(1, roadmap_monitor::ipc::SessionEnd::Goodbye);
/// ```
#[derive(Clone, Copy, Debug, Default)]
pub struct QuietObserver;

impl SidecarObserver for QuietObserver {
    fn session_started(&mut self, _hello: &Hello, _config: &MonitorConfig) -> Box<dyn EventSink> {
        Box::new(crate::client::NoSink)
    }
    fn session_refused(&mut self, _hello: &Hello, _reason: &str) {}
    fn report(&mut self, _session: u64, _kind: u32, _report: &StreamReport) {}
    fn session_ended(&mut self, _session: u64, _end: SessionEnd) {}
}

/// Why a sidecar could not start or run.
///
/// ```
/// use roadmap_monitor::{BuildError, ipc::SidecarError};
/// let e = SidecarError::Config(BuildError::UsableFraction(2.0));
/// assert_eq!(e.to_string(), "the sidecar's config: the usable fraction must be a number in [0, 1], got 2");
/// ```
#[derive(Clone, Debug, PartialEq)]
pub enum SidecarError {
    /// iceoryx2 failed.
    Service(ServiceError),
    /// The sidecar's own witnesses or options are unusable: what the monitor's config
    /// builder (or [`Monitor::new`], for a witness outside the scene) refused.
    Config(BuildError),
    /// Another live sidecar already serves this name.
    Busy(String),
}

impl fmt::Display for SidecarError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Service(e) => e.fmt(f),
            Self::Config(e) => write!(f, "the sidecar's config: {e}"),
            Self::Busy(name) => write!(f, "another sidecar already serves roadmap-monitor/{name}/"),
        }
    }
}

impl std::error::Error for SidecarError {}

impl From<ServiceError> for SidecarError {
    fn from(e: ServiceError) -> Self {
        Self::Service(e)
    }
}

struct Session {
    id: u64,
    planner: Peer,
    stream: StreamMonitor<Space>,
    expected: u64,
    stalled_since: Option<Instant>,
}

/// A sidecar: serves planner sessions on `roadmap-monitor/NAME/*` until stopped.
///
/// ```no_run
/// use roadmap_monitor::ipc::{QuietObserver, Sidecar, SidecarConfig};
/// let scene = roadmap_monitor::catalogue::load_scene("boxes-2d")?;
/// let mut sidecar = Sidecar::new(SidecarConfig::new("demo", scene))?;
/// sidecar.run(&mut QuietObserver)?;
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub struct Sidecar {
    config: SidecarConfig,
    node: Node<Ipc>,
    ports: SidecarPorts,
    _services: Services,
    session: Option<Session>,
    nodes_head: Option<Sample<Ipc, [NodeWord], BatchHeader>>,
    edges_head: Option<Sample<Ipc, [EdgeRecord], BatchHeader>>,
    control_head: Option<Sample<Ipc, ControlRecord, ()>>,
    node_id: (u64, u64),
    ended: u64,
}

enum Head {
    Nodes,
    Edges,
    Control,
}

impl Sidecar {
    /// Opens the services and checks the sidecar's own witnesses against the scene.
    ///
    /// # Errors
    ///
    /// [`SidecarError::Config`] for an unusable witness or option; [`SidecarError::Busy`]
    /// when another live sidecar already serves the name; [`SidecarError::Service`] when
    /// iceoryx2 fails to create the node, the services or the ports.
    ///
    /// ```no_run
    /// # let scene = roadmap_monitor::catalogue::load_scene("boxes-2d")?;
    /// let sidecar = roadmap_monitor::ipc::Sidecar::new(roadmap_monitor::ipc::SidecarConfig::new("demo", scene))?;
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn new(config: SidecarConfig) -> Result<Self, SidecarError> {
        build_monitor(&config, config.witnesses.clone()).map_err(SidecarError::Config)?;
        let node = create_node("roadmap-monitor-sidecar", true)?;
        // A killed sidecar's ports linger until someone removes them.
        node.try_cleanup_dead_nodes();
        let services = Services::open(&node, &config.service)?;
        if services.nodes.dynamic_config().number_of_subscribers() > 0 {
            return Err(SidecarError::Busy(config.service.clone()));
        }
        let ports = SidecarPorts::create(&services)?;
        let node_id = split_id(node.id().value());
        Ok(Self {
            config,
            node,
            ports,
            _services: services,
            session: None,
            nodes_head: None,
            edges_head: None,
            control_head: None,
            node_id,
            ended: 0,
        })
    }

    /// Serves sessions: returns after the first one with `once`, else when asked to
    /// terminate (SIGINT, SIGTERM).
    ///
    /// # Errors
    ///
    /// None today; kept for iceoryx2 failures that cannot be worked around.
    ///
    /// ```no_run
    /// # let scene = roadmap_monitor::catalogue::load_scene("boxes-2d")?;
    /// # let mut sidecar = roadmap_monitor::ipc::Sidecar::new(roadmap_monitor::ipc::SidecarConfig::new("demo", scene))?;
    /// sidecar.run(&mut roadmap_monitor::ipc::QuietObserver)?;
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn run(&mut self, observer: &mut dyn SidecarObserver) -> Result<(), SidecarError> {
        let mut last_liveness = Instant::now();
        loop {
            // Apply whatever is there; loop at once while messages keep coming, and keep
            // looking a little longer before going to sleep.
            if self.drain(observer) || self.spin(observer) {
                continue;
            }
            self.poll_hello(observer);
            if self.config.once && self.ended > 0 {
                return Ok(());
            }
            // Idle: housekeeping now, when it cannot delay a message already received.
            if last_liveness.elapsed() >= self.config.liveness_interval {
                last_liveness = Instant::now();
                self.check_planner(observer);
                if self.config.once && self.ended > 0 {
                    return Ok(());
                }
            }
            // Block until the planner notifies `wake` (once per client call that sent
            // something), or until the next housekeeping is due.
            let until_housekeeping = self
                .config
                .liveness_interval
                .saturating_sub(last_liveness.elapsed())
                .clamp(Duration::from_millis(1), MAX_IDLE_WAIT);
            let _ = self.ports.wake.timed_wait(|_| {}, until_housekeeping);
            if self.node.wait(Duration::ZERO).is_err() {
                self.end_session(observer, SessionEnd::Terminated);
                return Ok(());
            }
        }
    }

    /// Polls the streams (shared memory; the CPU is yielded between looks) for up to
    /// `idle_spin`; true as soon as something was applied.
    fn spin(&mut self, observer: &mut dyn SidecarObserver) -> bool {
        if self.config.idle_spin.is_zero() {
            return false;
        }
        let start = Instant::now();
        while start.elapsed() < self.config.idle_spin {
            // Hands the CPU over if the planner waits for it on this one.
            std::thread::yield_now();
            if self.drain(observer) {
                return true;
            }
        }
        false
    }

    /// Ends the session if its planner died, after applying what it sent before dying.
    fn check_planner(&mut self, observer: &mut dyn SidecarObserver) {
        let config = self.node.config().clone();
        let Some(session) = self.session.as_mut() else {
            return;
        };
        if session.planner.check(&config) == Liveness::Gone {
            // What it sent before dying is still in shared memory: apply it.
            while self.drain(observer) {}
            self.flush_stalled();
            while self.drain(observer) {}
            self.end_session(observer, SessionEnd::PlannerDied);
        }
    }

    /// Applies everything that can be applied in sequence order; true if anything was.
    fn drain(&mut self, observer: &mut dyn SidecarObserver) -> bool {
        let mut progressed = false;
        loop {
            if self.nodes_head.is_none() {
                self.nodes_head = self.ports.nodes.receive().ok().flatten();
            }
            if self.edges_head.is_none() {
                self.edges_head = self.ports.edges.receive().ok().flatten();
            }
            if self.control_head.is_none() {
                self.control_head = self.ports.control.receive().ok().flatten();
            }
            let heads = [
                self.nodes_head.as_ref().map(|s| {
                    (
                        Head::Nodes,
                        s.user_header().session,
                        s.user_header().sequence,
                    )
                }),
                self.edges_head.as_ref().map(|s| {
                    (
                        Head::Edges,
                        s.user_header().session,
                        s.user_header().sequence,
                    )
                }),
                self.control_head
                    .as_ref()
                    .map(|s| (Head::Control, s.payload().session, s.payload().sequence)),
            ];
            if heads.iter().all(Option::is_none) {
                return progressed;
            }
            progressed = true;
            let Some(session) = self.session.as_mut() else {
                // No session: nothing can be applied; free the planner's buffers.
                self.nodes_head = None;
                self.edges_head = None;
                self.control_head = None;
                continue;
            };
            let expected = session.expected;
            let mut next = None;
            let mut stale = None;
            let mut goodbye = false;
            for (head, s, seq) in heads.iter().flatten() {
                let late_goodbye = matches!(head, Head::Control)
                    && *s == session.id
                    && *seq < expected
                    && self
                        .control_head
                        .as_ref()
                        .is_some_and(|c| c.payload().kind == CONTROL_GOODBYE);
                if late_goodbye {
                    // A goodbye is honoured even out of order: the session can always end.
                    goodbye = true;
                } else if *s != session.id || *seq < expected || *seq > expected + IN_FLIGHT_LIMIT {
                    stale = Some((
                        match head {
                            Head::Nodes => Head::Nodes,
                            Head::Edges => Head::Edges,
                            Head::Control => Head::Control,
                        },
                        *s,
                        *seq,
                    ));
                } else if *seq == expected {
                    next = Some(match head {
                        Head::Nodes => Head::Nodes,
                        Head::Edges => Head::Edges,
                        Head::Control => Head::Control,
                    });
                }
            }
            if goodbye {
                self.control_head = None;
                self.end_session(observer, SessionEnd::Goodbye);
                return progressed;
            }
            if let Some((head, s, seq)) = stale {
                session.stream.reject_message(if s != session.id {
                    format!("message of session {s}, not {}", session.id)
                } else if seq > expected {
                    format!("message {seq} is beyond any message in flight (expected {expected})")
                } else {
                    format!(
                        "message {seq} repeats or comes after a later one (expected {expected})"
                    )
                });
                self.take(head);
                continue;
            }
            let Some(head) = next else {
                if heads.iter().all(Option::is_some) {
                    // Every stream's next message is later than expected: one was lost
                    // or never sent. Skip the gap.
                    let min = heads
                        .iter()
                        .flatten()
                        .map(|h| h.2)
                        .min()
                        .unwrap_or(expected);
                    session
                        .stream
                        .reject_message(format!("messages {expected}..{min} never arrived"));
                    session.expected = min;
                    continue;
                }
                // Wait for the other streams, but not forever.
                let since = *session.stalled_since.get_or_insert_with(Instant::now);
                if since.elapsed() > Duration::from_millis(500) {
                    self.flush_stalled();
                    continue;
                }
                return progressed;
            };
            session.stalled_since = None;
            session.expected += 1;
            match head {
                Head::Nodes => {
                    if let Some(sample) = self.nodes_head.take() {
                        session
                            .stream
                            .accept_node_batch(sample.user_header(), sample.payload());
                    }
                }
                Head::Edges => {
                    if let Some(sample) = self.edges_head.take() {
                        session
                            .stream
                            .accept_edge_batch(sample.user_header(), sample.payload());
                    }
                }
                Head::Control => {
                    if let Some(sample) = self.control_head.take() {
                        let control = *sample.payload();
                        drop(sample);
                        match session.stream.accept_control(&control) {
                            Control::Checkpoint(report) => {
                                let id = session.id;
                                self.publish(observer, id, REPORT_CHECKPOINT, &report);
                            }
                            Control::Goodbye => {
                                self.end_session(observer, SessionEnd::Goodbye);
                                return progressed;
                            }
                            Control::Refused => {}
                        }
                    }
                }
            }
        }
    }

    /// Skips to the earliest message present after waiting too long for a missing one.
    fn flush_stalled(&mut self) {
        let Some(session) = self.session.as_mut() else {
            return;
        };
        let min = [
            self.nodes_head.as_ref().map(|s| s.user_header().sequence),
            self.edges_head.as_ref().map(|s| s.user_header().sequence),
            self.control_head.as_ref().map(|s| s.payload().sequence),
        ]
        .into_iter()
        .flatten()
        .min();
        if let Some(min) = min
            && min > session.expected
        {
            session.stream.reject_message(format!(
                "messages {}..{min} never arrived",
                session.expected
            ));
            session.expected = min;
        }
        session.stalled_since = None;
    }

    fn take(&mut self, head: Head) {
        match head {
            Head::Nodes => self.nodes_head = None,
            Head::Edges => self.edges_head = None,
            Head::Control => self.control_head = None,
        }
    }

    fn publish(
        &mut self,
        observer: &mut dyn SidecarObserver,
        session: u64,
        kind: u32,
        report: &StreamReport,
    ) {
        let mut record = report.to_record(session, self.config.scene.space.state_dimension());
        record.kind = kind;
        record.sidecar_node_high = self.node_id.0;
        record.sidecar_node_low = self.node_id.1;
        let _ = self.ports.report.send_copy(record);
        let _ = self
            .ports
            .verdict
            .notify_with_custom_event_id(EventId::new(VERDICT_REPORT));
        if report.report.converged {
            let _ = self
                .ports
                .verdict
                .notify_with_custom_event_id(EventId::new(VERDICT_CONVERGED));
        }
        observer.report(session, kind, report);
    }

    fn end_session(&mut self, observer: &mut dyn SidecarObserver, end: SessionEnd) {
        let Some(mut session) = self.session.take() else {
            return;
        };
        if session.stream.has_events_since_checkpoint() {
            let report = session.stream.checkpoint();
            self.publish(observer, session.id, REPORT_FINAL, &report);
        }
        self.nodes_head = None;
        self.edges_head = None;
        self.control_head = None;
        self.ended += 1;
        observer.session_ended(session.id, end);
    }

    fn refuse(
        &mut self,
        observer: &mut dyn SidecarObserver,
        hello: &Hello,
        status: u32,
        why: &str,
    ) {
        let mut record = ReportRecord {
            session: hello.session,
            kind: REPORT_REFUSED,
            status,
            dimension: self.config.scene.space.state_dimension() as u32,
            sidecar_node_high: self.node_id.0,
            sidecar_node_low: self.node_id.1,
            ..ReportRecord::default()
        };
        record.message = text_field(why);
        let _ = self.ports.answer.send_copy(record);
        let _ = self
            .ports
            .verdict
            .notify_with_custom_event_id(EventId::new(VERDICT_REPORT));
        observer.session_refused(hello, why);
    }

    /// Takes a waiting hello, if any.
    fn poll_hello(&mut self, observer: &mut dyn SidecarObserver) {
        let Some(sample) = self.ports.hello.receive().ok().flatten() else {
            return;
        };
        let hello = *sample.user_header();
        let witnesses: Vec<Vec<f64>> = sample
            .payload()
            .iter()
            .map(|w| w.values.get(..w.dimension as usize).map(<[f64]>::to_vec))
            .collect::<Option<_>>()
            .unwrap_or_default();
        let bad_witness_dimension = sample
            .payload()
            .iter()
            .position(|w| w.dimension as usize > crate::client::MAX_DIMENSION);
        let payload_len = sample.payload().len();
        drop(sample);
        if hello.session == 0 {
            // Session 0 is no session (a default record, a planner that forgot to pick
            // one): it does not follow the protocol, whatever the sidecar is doing.
            self.refuse(
                observer,
                &hello,
                STATUS_PROTOCOL_MISMATCH,
                "session 0 is invalid: a hello must carry a nonzero session",
            );
            return;
        }
        if self.session.as_ref().is_some_and(|s| s.id == hello.session) {
            return;
        }
        let config = self.node.config().clone();
        if let Some(session) = self.session.as_mut() {
            if session.planner.check(&config) != Liveness::Gone {
                let why = format!(
                    "the sidecar serves session {} of a live planner",
                    session.id
                );
                self.refuse(observer, &hello, STATUS_BUSY, &why);
                return;
            }
            self.end_session(observer, SessionEnd::PlannerDied);
        }
        let dimension = self.config.scene.space.state_dimension();
        let refusal = if hello.protocol_version != PROTOCOL_VERSION {
            Some((
                STATUS_PROTOCOL_MISMATCH,
                format!(
                    "protocol version {} but the sidecar speaks {PROTOCOL_VERSION}",
                    hello.protocol_version
                ),
            ))
        } else if hello.dimension as usize != dimension {
            Some((
                STATUS_DIMENSION_MISMATCH,
                format!(
                    "dimension {} but scene {} is {dimension}-D",
                    hello.dimension, self.config.scene.name
                ),
            ))
        } else if hello.scene_fingerprint != 0
            && hello.scene_fingerprint != self.config.scene.fingerprint
        {
            Some((
                STATUS_SCENE_MISMATCH,
                format!(
                    "scene fingerprint {:#018x} but scene {} has {:#018x}",
                    hello.scene_fingerprint, self.config.scene.name, self.config.scene.fingerprint
                ),
            ))
        } else if hello.witness_count as usize != payload_len {
            Some((
                STATUS_BAD_WITNESSES,
                format!(
                    "witness_count {} but {payload_len} witness records",
                    hello.witness_count
                ),
            ))
        } else {
            bad_witness_dimension.map(|index| {
                (
                    STATUS_BAD_WITNESSES,
                    format!("witness {index}: dimension above 32"),
                )
            })
        };
        if let Some((status, why)) = refusal {
            self.refuse(observer, &hello, status, &why);
            return;
        }
        let witnesses = if hello.witness_count > 0 {
            witnesses
        } else {
            self.config.witnesses.clone()
        };
        let monitor = match build_monitor(&self.config, witnesses) {
            Ok(m) => m,
            Err(why) => {
                self.refuse(observer, &hello, STATUS_BAD_WITNESSES, &why.to_string());
                return;
            }
        };
        let sink = observer.session_started(&hello, monitor.config());
        let mut stream = StreamMonitor::with_sink(monitor, sink);
        let mut answer = stream.current_figures_report();
        answer.report.checkpoint = 0;
        self.nodes_head = None;
        self.edges_head = None;
        self.control_head = None;
        self.session = Some(Session {
            id: hello.session,
            planner: Peer::new(
                self.node.config(),
                join_id(hello.planner_node_high, hello.planner_node_low),
            ),
            stream,
            expected: 0,
            stalled_since: None,
        });
        let mut record = answer.to_record(hello.session, dimension);
        record.kind = REPORT_ACCEPTED;
        record.sidecar_node_high = self.node_id.0;
        record.sidecar_node_low = self.node_id.1;
        let _ = self.ports.answer.send_copy(record);
        let _ = self
            .ports
            .verdict
            .notify_with_custom_event_id(EventId::new(VERDICT_REPORT));
    }
}

/// The monitor of a session: the scene's space, these witnesses, the sidecar's options.
///
/// # Errors
///
/// The [`BuildError`] of the config builder or of [`Monitor::new`] (a witness outside
/// the scene's bounds). O(witnesses).
fn build_monitor(
    config: &SidecarConfig,
    witnesses: Vec<Vec<f64>>,
) -> Result<Monitor<Space>, BuildError> {
    let monitor_config = MonitorConfig::builder(config.scene.space.state_dimension())
        .usable_fraction(config.usable_fraction)
        .usable_basis(config.usable_basis)
        .criterion(config.criterion.clone())
        .confidence(config.confidence)
        .witnesses(witnesses)
        .build()?;
    Monitor::new(monitor_config, config.scene.space.clone())
}
