//! The planner's end: [`SidecarClient`].

use super::services::{
    Ipc, Liveness, Peer, PlannerPorts, ServiceError, Services, create_node, join_id, split_id,
};
use crate::client::{
    BATCH_ADD, BATCH_REMOVE, BatchHeader, Batcher, Batching, CONTROL_GOODBYE, ControlRecord,
    EdgeRecord, Hello, MonitorClient, NodeWord, PROTOCOL_VERSION, REPORT_ACCEPTED,
    REPORT_CHECKPOINT, REPORT_FINAL, REPORT_REFUSED, SendError, StreamReport, Transport, WaitError,
    WitnessRecord,
};
use iceoryx2::prelude::*;
use std::fmt;
use std::time::{Duration, Instant};

/// How a [`SidecarClient`] opens its session.
///
/// ```
/// let o = roadmap_monitor::ipc::ConnectOptions::new(2);
/// assert_eq!((o.dimension, o.scene_fingerprint, o.witnesses.len()), (2, 0, 0));
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct ConnectOptions {
    /// The dimension of the planner's configurations.
    pub dimension: usize,
    /// `LoadedScene::fingerprint` of the planner's scene; 0 skips the sidecar's check.
    pub scene_fingerprint: u64,
    /// The planner's witnesses; empty: the sidecar uses its own.
    pub witnesses: Vec<Vec<f64>>,
    /// Batch sizes.
    pub batching: Batching,
    /// How long [`SidecarClient::connect`] waits for a sidecar to answer.
    pub connect_timeout: Duration,
    /// How often, at most, the client asks the node list whether the sidecar still lives.
    pub liveness_interval: Duration,
    /// How long [`wait_for_report`](MonitorClient::wait_for_report) polls the `report`
    /// service before it blocks on `verdict` (see `docs/ipc.md`, *Latency*): a report
    /// that comes within it is taken without a wake-up; costs at most this much CPU time
    /// per wait. Zero: block at once.
    pub report_spin: Duration,
}

impl ConnectOptions {
    /// Options for `dimension`-D configurations, no scene check, no witnesses, 10 s to
    /// connect, liveness checked every 100 ms, 200 µs of polling before blocking for a
    /// report.
    ///
    /// ```
    /// let o = roadmap_monitor::ipc::ConnectOptions::new(3);
    /// assert_eq!((o.connect_timeout.as_secs(), o.report_spin.as_micros()), (10, 200));
    /// ```
    pub fn new(dimension: usize) -> Self {
        Self {
            dimension,
            scene_fingerprint: 0,
            witnesses: Vec::new(),
            batching: Batching::default(),
            connect_timeout: Duration::from_secs(10),
            liveness_interval: Duration::from_millis(100),
            report_spin: Duration::from_micros(200),
        }
    }
}

/// Why [`SidecarClient::connect`] failed.
///
/// ```
/// let e = roadmap_monitor::ipc::ConnectError::Refused { status: 2, message: "scene mismatch".into() };
/// assert_eq!(e.to_string(), "the sidecar refused the session (status 2): scene mismatch");
/// ```
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ConnectError {
    /// An iceoryx2 node, service or port could not be made.
    Service(ServiceError),
    /// A witness cannot be sent (more than 32 values).
    Witness {
        /// Its position.
        index: usize,
        /// How many values it has.
        got: usize,
    },
    /// No sidecar took the hello within the timeout.
    NoSidecar {
        /// The service name.
        service: String,
        /// How long the client waited.
        waited: Duration,
    },
    /// A sidecar took the hello but did not answer within the timeout.
    NoAnswer {
        /// How long the client waited.
        waited: Duration,
    },
    /// The sidecar refused: wrong dimension or scene, bad witnesses, busy.
    Refused {
        /// `STATUS_*` code.
        status: u32,
        /// The sidecar's reason.
        message: String,
    },
}

impl fmt::Display for ConnectError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Service(e) => e.fmt(f),
            Self::Witness { index, got } => {
                write!(
                    f,
                    "witness {index}: has {got} values, at most 32 can be sent"
                )
            }
            Self::NoSidecar { service, waited } => {
                write!(
                    f,
                    "no sidecar on {service} took the hello within {waited:?}"
                )
            }
            Self::NoAnswer { waited } => write!(f, "the sidecar did not answer within {waited:?}"),
            Self::Refused { status, message } => {
                write!(
                    f,
                    "the sidecar refused the session (status {status}): {message}"
                )
            }
        }
    }
}

impl std::error::Error for ConnectError {}

impl From<ServiceError> for ConnectError {
    fn from(e: ServiceError) -> Self {
        Self::Service(e)
    }
}

struct ShmTransport {
    node: Node<Ipc>,
    ports: PlannerPorts,
    sidecar: Peer,
    disconnected: bool,
    last_check: Instant,
    interval: Duration,
    report_spin: Duration,
    /// A sample was delivered since the last `wake` notification.
    wake_owed: bool,
}

impl ShmTransport {
    /// Whether the sidecar still lives, asking the node list at most once per interval.
    fn check_alive(&mut self) -> Result<(), SendError> {
        if self.disconnected {
            return Err(SendError::Disconnected);
        }
        if self.last_check.elapsed() >= self.interval {
            self.last_check = Instant::now();
            if self.sidecar.check(self.node.config()) == Liveness::Gone {
                self.disconnected = true;
                return Err(SendError::Disconnected);
            }
        }
        Ok(())
    }

    /// Retries `attempt` (which returns how many subscribers got the sample) until the
    /// sidecar took it; backs off from yielding to 1 ms sleeps so a waiting planner costs
    /// little CPU. A delivered sample only marks `wake` as owed (one notification at the
    /// end of the call); a full buffer notifies at once, so that the sidecar drains it.
    fn deliver(
        &mut self,
        blocking: bool,
        mut attempt: impl FnMut(&PlannerPorts) -> Option<usize>,
    ) -> Result<(), SendError> {
        if self.disconnected {
            return Err(SendError::Disconnected);
        }
        let mut tries: u32 = 0;
        loop {
            if attempt(&self.ports).unwrap_or(0) > 0 {
                self.wake_owed = true;
                return Ok(());
            }
            self.wake_owed = false;
            let _ = self.ports.wake.notify();
            self.check_alive()?;
            if !blocking {
                return Err(SendError::Full);
            }
            if tries < 8 {
                std::thread::yield_now();
            } else {
                let micros = (20u64 << ((tries - 8) / 16).min(6)).min(1000);
                std::thread::sleep(Duration::from_micros(micros));
            }
            tries = tries.saturating_add(1);
        }
    }
}

impl Transport for ShmTransport {
    fn send_nodes(
        &mut self,
        header: BatchHeader,
        words: &mut Vec<NodeWord>,
        blocking: bool,
    ) -> Result<(), SendError> {
        let words: &[NodeWord] = words;
        self.deliver(blocking, |p| {
            let mut sample = p.nodes.loan_slice_uninit(words.len()).ok()?;
            *sample.user_header_mut() = header;
            sample.write_from_slice(words).send().ok()
        })
    }

    fn send_edges(
        &mut self,
        header: BatchHeader,
        records: &mut Vec<EdgeRecord>,
        blocking: bool,
    ) -> Result<(), SendError> {
        let records: &[EdgeRecord] = records;
        self.deliver(blocking, |p| {
            let mut sample = p.edges.loan_slice_uninit(records.len()).ok()?;
            *sample.user_header_mut() = header;
            sample.write_from_slice(records).send().ok()
        })
    }

    fn send_control(&mut self, control: ControlRecord, blocking: bool) -> Result<(), SendError> {
        self.deliver(blocking, |p| p.control.send_copy(control).ok())
    }

    fn gone(&self) -> bool {
        self.disconnected
    }

    fn end_of_call(&mut self) {
        if std::mem::take(&mut self.wake_owed) {
            let _ = self.ports.wake.notify();
        }
    }
}

/// A [`MonitorClient`] whose monitor is a `roadmap-monitor sidecar` process, reached over
/// iceoryx2 shared memory (services `roadmap-monitor/NAME/*`, see `docs/ipc.md`).
///
/// Full batches are written into shared memory and handed over without a copy on the
/// sidecar's side. When the sidecar's buffers are full the plain forms wait (yielding,
/// then sleeping up to 1 ms between tries; nothing is ever dropped), the `try_` forms
/// return [`SendError::Full`]. While waiting, and at most every
/// [`ConnectOptions::liveness_interval`] on any call, the client asks iceoryx2's node list
/// whether the sidecar still lives; once it is dead every call returns
/// [`SendError::Disconnected`] (and [`is_disconnected`](MonitorClient::is_disconnected) is
/// true). [`wait_for_report`](MonitorClient::wait_for_report) polls the `report` service
/// for [`ConnectOptions::report_spin`], then blocks on the sidecar's `verdict` event (no
/// sleep). Dropping the client flushes and ends the session.
///
/// Not `Send`: keep it on the planner's thread.
///
/// ```no_run
/// use roadmap_monitor::{client::MonitorClient, ipc::{ConnectOptions, SidecarClient}};
/// // With `roadmap-monitor sidecar --scene boxes-2d --service demo` running:
/// let mut client = SidecarClient::connect("demo", ConnectOptions::new(2))?;
/// client.add_node(0, &[0.1, 0.1])?;
/// let n = client.checkpoint()?;
/// let report = client.wait_for_report(n, std::time::Duration::from_secs(5))?;
/// println!("coverage {}", report.report.figures.coverage);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub struct SidecarClient {
    batcher: Batcher,
    transport: ShmTransport,
    latest: Option<StreamReport>,
    final_seen: bool,
    accepted: StreamReport,
    _services: Services,
}

impl SidecarClient {
    /// Opens a session with the sidecar serving `service`: sends the hello and waits (at
    /// most `options.connect_timeout`) for its answer.
    ///
    /// # Errors
    ///
    /// [`ConnectError`]: iceoryx2 failures, an unsendable witness, no sidecar or no answer
    /// in time, or the sidecar's refusal (its reason included).
    ///
    /// ```no_run
    /// # use roadmap_monitor::ipc::{ConnectOptions, SidecarClient, ConnectError};
    /// match SidecarClient::connect("demo", ConnectOptions::new(7)) {
    ///     Err(ConnectError::Refused { message, .. }) => eprintln!("{message}"),
    ///     _ => {}
    /// }
    /// ```
    pub fn connect(service: &str, options: ConnectOptions) -> Result<Self, ConnectError> {
        let mut witnesses = Vec::with_capacity(options.witnesses.len());
        for (index, w) in options.witnesses.iter().enumerate() {
            witnesses.push(WitnessRecord::new(w).ok_or(ConnectError::Witness {
                index,
                got: w.len(),
            })?);
        }
        let node = create_node("roadmap-monitor-planner", false)?;
        let services = Services::open(&node, service)?;
        let mut ports = PlannerPorts::create(
            &services,
            witnesses.len(),
            options.batching.node_words(options.dimension),
            options.batching.edges,
        )?;
        let session = new_session_id();
        let (high, low) = split_id(node.id().value());
        let hello = Hello {
            session,
            scene_fingerprint: options.scene_fingerprint,
            planner_node_high: high,
            planner_node_low: low,
            protocol_version: PROTOCOL_VERSION,
            dimension: options.dimension as u32,
            witness_count: witnesses.len() as u32,
            flags: 0,
        };
        let start = Instant::now();
        let timeout = options.connect_timeout;
        loop {
            let sent = ports
                .hello
                .loan_slice_uninit(witnesses.len())
                .ok()
                .and_then(|mut s| {
                    *s.user_header_mut() = hello;
                    s.write_from_slice(&witnesses).send().ok()
                })
                .unwrap_or(0);
            let _ = ports.wake.notify();
            if sent > 0 {
                break;
            }
            if start.elapsed() >= timeout {
                return Err(ConnectError::NoSidecar {
                    service: super::service_name(service, "hello"),
                    waited: timeout,
                });
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        let answers = ports
            .answer
            .take()
            .expect("a fresh planner holds its answer port");
        let answer = loop {
            let mut found = None;
            while let Ok(Some(sample)) = answers.receive() {
                let r = *sample.payload();
                if r.session == session && (r.kind == REPORT_ACCEPTED || r.kind == REPORT_REFUSED) {
                    found = Some(r);
                }
            }
            if let Some(r) = found {
                break r;
            }
            let left = timeout.saturating_sub(start.elapsed());
            if left.is_zero() {
                return Err(ConnectError::NoAnswer { waited: timeout });
            }
            let _ = ports
                .verdict
                .timed_wait(|_| {}, left.min(Duration::from_millis(20)));
        };
        // Answers to other planners' hellos are none of a live session's business.
        drop(answers);
        if answer.kind == REPORT_REFUSED {
            return Err(ConnectError::Refused {
                status: answer.status,
                message: answer.message_text(),
            });
        }
        let sidecar = Peer::new(
            node.config(),
            join_id(answer.sidecar_node_high, answer.sidecar_node_low),
        );
        Ok(Self {
            batcher: Batcher::new(session, options.dimension, options.batching),
            transport: ShmTransport {
                node,
                ports,
                sidecar,
                disconnected: false,
                last_check: Instant::now(),
                interval: options.liveness_interval,
                report_spin: options.report_spin,
                wake_owed: false,
            },
            latest: None,
            final_seen: false,
            accepted: StreamReport::from_record(&answer),
            _services: services,
        })
    }

    /// The session id this client picked.
    ///
    /// ```no_run
    /// # let c = roadmap_monitor::ipc::SidecarClient::connect("demo", roadmap_monitor::ipc::ConnectOptions::new(2))?;
    /// assert_ne!(c.session(), 0);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn session(&self) -> u64 {
        self.batcher.session
    }

    /// The sidecar's answer to the hello: the figures of the empty roadmap with the
    /// witnesses it uses (`report.figures.witnesses`).
    ///
    /// ```no_run
    /// # let c = roadmap_monitor::ipc::SidecarClient::connect("demo", roadmap_monitor::ipc::ConnectOptions::new(2))?;
    /// println!("{} witnesses", c.accepted().report.figures.witnesses);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn accepted(&self) -> &StreamReport {
        &self.accepted
    }

    /// Flushes and ends the session; the sidecar publishes a final report when events
    /// came after the last checkpoint.
    ///
    /// # Errors
    ///
    /// [`SendError::Disconnected`] when the sidecar is gone.
    ///
    /// ```no_run
    /// # let c = roadmap_monitor::ipc::SidecarClient::connect("demo", roadmap_monitor::ipc::ConnectOptions::new(2))?;
    /// c.close()?;
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn close(mut self) -> Result<(), SendError> {
        let result = self.batcher.call(&mut self.transport, |batches, t| {
            batches.send_control(t, CONTROL_GOODBYE, true)
        });
        self.transport.disconnected = true;
        result
    }

    /// [`close`](Self::close) without waiting: sends what is pending and the goodbye if
    /// the sidecar's buffers have room for them, and gives up otherwise (the sidecar then
    /// sees this planner's node go, as when it dies). Never blocks.
    ///
    /// # Errors
    ///
    /// [`SendError::Full`] when something could not be sent; [`SendError::Disconnected`]
    /// when the sidecar is gone.
    ///
    /// ```no_run
    /// # let c = roadmap_monitor::ipc::SidecarClient::connect("demo", roadmap_monitor::ipc::ConnectOptions::new(2))?;
    /// c.close_now()?;
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn close_now(mut self) -> Result<(), SendError> {
        let result = self.batcher.call(&mut self.transport, |batches, t| {
            batches.send_control(t, CONTROL_GOODBYE, false)
        });
        self.transport.disconnected = true;
        result
    }

    /// [`remove_edge`](MonitorClient::remove_edge) without waiting: [`SendError::Full`]
    /// when what was pending before it cannot be sent now, and then the removal is not
    /// taken (call again). A removal that is taken but finds no room itself stays
    /// pending and goes first with the next send, as a batched add does.
    ///
    /// # Errors
    ///
    /// [`SendError::Full`] (not taken), [`SendError::Disconnected`].
    ///
    /// ```no_run
    /// # use roadmap_monitor::client::MonitorClient;
    /// # let mut c = roadmap_monitor::ipc::SidecarClient::connect("demo", roadmap_monitor::ipc::ConnectOptions::new(1))?;
    /// c.add_node(0, &[0.1])?;
    /// c.add_node(1, &[0.2])?;
    /// c.add_edge(0, 1)?;
    /// c.try_remove_edge(0, 1)?;
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn try_remove_edge(&mut self, a: u64, b: u64) -> Result<(), SendError> {
        self.batcher.call(&mut self.transport, |batches, t| {
            batches.send_pending(t, false)
        })?;
        // Nothing is pending now, so a full buffer can only have refused the removal's
        // own batch, which stays queued.
        match self.batcher.call(&mut self.transport, |batches, t| {
            batches.push_edge(t, BATCH_REMOVE, a, b, false)
        }) {
            Err(SendError::Full) => Ok(()),
            other => other,
        }
    }

    /// [`remove_node`](MonitorClient::remove_node) without waiting, as
    /// [`try_remove_edge`](Self::try_remove_edge).
    ///
    /// # Errors
    ///
    /// [`SendError::Full`] (not taken), [`SendError::Disconnected`].
    ///
    /// ```no_run
    /// # use roadmap_monitor::client::MonitorClient;
    /// # let mut c = roadmap_monitor::ipc::SidecarClient::connect("demo", roadmap_monitor::ipc::ConnectOptions::new(1))?;
    /// c.add_node(0, &[0.1])?;
    /// c.try_remove_node(0)?;
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn try_remove_node(&mut self, id: u64) -> Result<(), SendError> {
        self.batcher.call(&mut self.transport, |batches, t| {
            batches.send_pending(t, false)
        })?;
        match self.batcher.call(&mut self.transport, |batches, t| {
            batches.push_node(t, BATCH_REMOVE, id, &[], false)
        }) {
            Err(SendError::Full) => Ok(()),
            other => other,
        }
    }

    fn poll(&mut self) {
        let _ = self.transport.ports.verdict.try_wait(|_| {});
        self.receive_reports();
    }

    /// Takes every report waiting in shared memory.
    fn receive_reports(&mut self) {
        while let Ok(Some(sample)) = self.transport.ports.report.receive() {
            let r = *sample.payload();
            if r.session != self.batcher.session {
                continue;
            }
            if r.kind == REPORT_CHECKPOINT || r.kind == REPORT_FINAL {
                self.final_seen |= r.kind == REPORT_FINAL;
                self.latest = Some(StreamReport::from_record(&r));
            }
        }
    }
}

impl Drop for SidecarClient {
    fn drop(&mut self) {
        if !self.transport.disconnected {
            let _ = self.batcher.call(&mut self.transport, |batches, t| {
                batches.send_control(t, CONTROL_GOODBYE, true)
            });
        }
    }
}

fn new_session_id() -> u64 {
    use std::time::{SystemTime, UNIX_EPOCH};
    let nanos = SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_nanos() as u64)
        .unwrap_or(0);
    let mixed = (nanos ^ ((std::process::id() as u64) << 40)).wrapping_mul(0x9e37_79b9_7f4a_7c15);
    mixed.max(1)
}

impl MonitorClient for SidecarClient {
    crate::client::forward_to_batcher!();
    fn latest_report(&mut self) -> Option<StreamReport> {
        self.poll();
        let _ = self.transport.check_alive();
        self.latest.clone()
    }
    fn converged(&mut self) -> bool {
        self.poll();
        let _ = self.transport.check_alive();
        self.latest.as_ref().is_some_and(|r| r.report.converged)
    }
    fn is_disconnected(&mut self) -> bool {
        self.transport.check_alive().is_err()
    }
    fn wait_for_report(
        &mut self,
        checkpoint: u64,
        timeout: Duration,
    ) -> Result<StreamReport, WaitError> {
        let start = Instant::now();
        // Poll shared memory first (yielding between looks): a report that comes within
        // `report_spin` costs no wake-up.
        while start.elapsed() < self.transport.report_spin {
            self.receive_reports();
            if let Some(r) = &self.latest
                && r.report.checkpoint >= checkpoint
            {
                return Ok(r.clone());
            }
            // Hands the CPU over if the sidecar waits for it on this one.
            std::thread::yield_now();
        }
        loop {
            self.poll();
            if let Some(r) = &self.latest
                && r.report.checkpoint >= checkpoint
            {
                return Ok(r.clone());
            }
            // Rate-limited inside: at most one /proc probe per liveness interval.
            if self.transport.check_alive().is_err() {
                return Err(WaitError::Disconnected);
            }
            let left = timeout.saturating_sub(start.elapsed());
            if left.is_zero() {
                return Err(WaitError::Timeout {
                    checkpoint,
                    waited: timeout,
                });
            }
            // Wake on the sidecar's `verdict` notification (it follows every report);
            // the timeout only bounds how long a dead sidecar goes unnoticed.
            let _ = self
                .transport
                .ports
                .verdict
                .timed_wait(|_| {}, left.min(self.transport.interval));
        }
    }
}
