//! The iceoryx2 services of one sidecar, all under `roadmap-monitor/NAME/`, opened with the
//! same quality of service on both sides.

use crate::client::{
    BatchHeader, ControlRecord, EdgeRecord, Hello, NodeWord, ReportRecord, WitnessRecord,
};
use iceoryx2::node::NodeView;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory;

/// Subscriber buffer of `hello` (messages).
///
/// ```
/// assert_eq!(roadmap_monitor::ipc::HELLO_BUFFER, 4);
/// ```
pub const HELLO_BUFFER: usize = 4;
/// Subscriber buffer of `nodes` (batches).
///
/// ```
/// assert_eq!(roadmap_monitor::ipc::NODE_BUFFER, 16);
/// ```
pub const NODE_BUFFER: usize = 16;
/// Subscriber buffer of `edges` (batches).
///
/// ```
/// assert_eq!(roadmap_monitor::ipc::EDGE_BUFFER, 32);
/// ```
pub const EDGE_BUFFER: usize = 32;
/// Subscriber buffer of `control` (records).
///
/// ```
/// assert_eq!(roadmap_monitor::ipc::CONTROL_BUFFER, 64);
/// ```
pub const CONTROL_BUFFER: usize = 64;
/// Subscriber buffer of `report` (reports; the oldest is overwritten when full).
///
/// ```
/// assert_eq!(roadmap_monitor::ipc::REPORT_BUFFER, 16);
/// ```
pub const REPORT_BUFFER: usize = 16;
/// Subscriber buffer of `answer` (the sidecar's answers to hellos: accepted or refused;
/// the oldest is overwritten when full). Only planners still waiting for their answer
/// subscribe, so a refusal never takes a slot of a live session's reports.
///
/// ```
/// assert_eq!(roadmap_monitor::ipc::ANSWER_BUFFER, 16);
/// ```
pub const ANSWER_BUFFER: usize = 16;
/// Publishers and subscribers a stream service admits (a live planner and stale ones
/// waiting for dead-node cleanup).
///
/// ```
/// assert_eq!(roadmap_monitor::ipc::MAX_PORTS, 4);
/// ```
pub const MAX_PORTS: usize = 4;
/// Subscribers the `report` service admits.
///
/// ```
/// assert_eq!(roadmap_monitor::ipc::MAX_REPORT_SUBSCRIBERS, 16);
/// ```
pub const MAX_REPORT_SUBSCRIBERS: usize = 16;

/// [`EventId`] on `verdict`: a report was published.
///
/// ```
/// assert_eq!(roadmap_monitor::ipc::VERDICT_REPORT, 1);
/// ```
pub const VERDICT_REPORT: usize = 1;
/// [`EventId`] on `verdict`: the monitor says converged.
///
/// ```
/// assert_eq!(roadmap_monitor::ipc::VERDICT_CONVERGED, 2);
/// ```
pub const VERDICT_CONVERGED: usize = 2;

/// Why a service could not be opened: names the service and what iceoryx2 said.
///
/// ```
/// let e = roadmap_monitor::ipc::ServiceError { service: "roadmap-monitor/x/nodes".into(), message: "boom".into() };
/// assert_eq!(e.to_string(), "roadmap-monitor/x/nodes: boom");
/// ```
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ServiceError {
    /// The full service name (or the node, for node errors).
    pub service: String,
    /// What went wrong.
    pub message: String,
}

impl std::fmt::Display for ServiceError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.service, self.message)
    }
}

impl std::error::Error for ServiceError {}

/// The full iceoryx2 service name of `part` (`hello`, `nodes`, ...) for sidecar `name`.
///
/// ```
/// assert_eq!(roadmap_monitor::ipc::service_name("demo", "nodes"), "roadmap-monitor/demo/nodes");
/// ```
pub fn service_name(name: &str, part: &str) -> String {
    format!("roadmap-monitor/{name}/{part}")
}

pub(crate) type Ipc = ipc::Service;

/// The opened services of one sidecar name.
pub(crate) struct Services {
    pub name: String,
    pub hello: PortFactory<Ipc, [WitnessRecord], Hello>,
    pub nodes: PortFactory<Ipc, [NodeWord], BatchHeader>,
    pub edges: PortFactory<Ipc, [EdgeRecord], BatchHeader>,
    pub control: PortFactory<Ipc, ControlRecord, ()>,
    pub report: PortFactory<Ipc, ReportRecord, ()>,
    pub answer: PortFactory<Ipc, ReportRecord, ()>,
    pub wake: iceoryx2::service::port_factory::event::PortFactory<Ipc>,
    pub verdict: iceoryx2::service::port_factory::event::PortFactory<Ipc>,
}

fn fail(service: &str, e: impl std::fmt::Debug) -> ServiceError {
    ServiceError {
        service: service.to_string(),
        message: format!("{e:?}"),
    }
}

fn service(name: &str, part: &str) -> Result<(String, ServiceName), ServiceError> {
    let full = service_name(name, part);
    let parsed: ServiceName = full.as_str().try_into().map_err(|e| fail(&full, e))?;
    Ok((full, parsed))
}

/// Creates an iceoryx2 node named `node_name`; the planner side handles no signals.
pub(crate) fn create_node(
    node_name: &str,
    handle_signals: bool,
) -> Result<Node<Ipc>, ServiceError> {
    // iceoryx2 warns on stderr when no config file exists; planners should not see that.
    set_log_level_from_env_or(LogLevel::Error);
    let name: NodeName = node_name.try_into().map_err(|e| fail(node_name, e))?;
    NodeBuilder::new()
        .name(&name)
        .signal_handling_mode(if handle_signals {
            SignalHandlingMode::HandleTerminationRequests
        } else {
            SignalHandlingMode::Disabled
        })
        .create::<Ipc>()
        .map_err(|e| fail(node_name, e))
}

impl Services {
    /// Opens (or creates) every service of sidecar `name`.
    pub(crate) fn open(node: &Node<Ipc>, name: &str) -> Result<Self, ServiceError> {
        let (full, s) = service(name, "hello")?;
        let hello = node
            .service_builder(&s)
            .publish_subscribe::<[WitnessRecord]>()
            .user_header::<Hello>()
            .enable_safe_overflow(false)
            .subscriber_max_buffer_size(HELLO_BUFFER)
            .history_size(0)
            .max_publishers(MAX_PORTS)
            .max_subscribers(MAX_PORTS)
            .open_or_create()
            .map_err(|e| fail(&full, e))?;
        let (full, s) = service(name, "nodes")?;
        let nodes = node
            .service_builder(&s)
            .publish_subscribe::<[NodeWord]>()
            .user_header::<BatchHeader>()
            .enable_safe_overflow(false)
            .subscriber_max_buffer_size(NODE_BUFFER)
            .history_size(0)
            .max_publishers(MAX_PORTS)
            .max_subscribers(MAX_PORTS)
            .open_or_create()
            .map_err(|e| fail(&full, e))?;
        let (full, s) = service(name, "edges")?;
        let edges = node
            .service_builder(&s)
            .publish_subscribe::<[EdgeRecord]>()
            .user_header::<BatchHeader>()
            .enable_safe_overflow(false)
            .subscriber_max_buffer_size(EDGE_BUFFER)
            .history_size(0)
            .max_publishers(MAX_PORTS)
            .max_subscribers(MAX_PORTS)
            .open_or_create()
            .map_err(|e| fail(&full, e))?;
        let (full, s) = service(name, "control")?;
        let control = node
            .service_builder(&s)
            .publish_subscribe::<ControlRecord>()
            .enable_safe_overflow(false)
            .subscriber_max_buffer_size(CONTROL_BUFFER)
            .history_size(0)
            .max_publishers(MAX_PORTS)
            .max_subscribers(MAX_PORTS)
            .open_or_create()
            .map_err(|e| fail(&full, e))?;
        let (full, s) = service(name, "report")?;
        let report = node
            .service_builder(&s)
            .publish_subscribe::<ReportRecord>()
            .enable_safe_overflow(true)
            .subscriber_max_buffer_size(REPORT_BUFFER)
            .history_size(1)
            .max_publishers(MAX_PORTS)
            .max_subscribers(MAX_REPORT_SUBSCRIBERS)
            .open_or_create()
            .map_err(|e| fail(&full, e))?;
        let (full, s) = service(name, "answer")?;
        let answer = node
            .service_builder(&s)
            .publish_subscribe::<ReportRecord>()
            .enable_safe_overflow(true)
            .subscriber_max_buffer_size(ANSWER_BUFFER)
            .history_size(0)
            .max_publishers(MAX_PORTS)
            .max_subscribers(MAX_REPORT_SUBSCRIBERS)
            .open_or_create()
            .map_err(|e| fail(&full, e))?;
        let (full, s) = service(name, "wake")?;
        let wake = node
            .service_builder(&s)
            .event()
            .open_or_create()
            .map_err(|e| fail(&full, e))?;
        let (full, s) = service(name, "verdict")?;
        let verdict = node
            .service_builder(&s)
            .event()
            .open_or_create()
            .map_err(|e| fail(&full, e))?;
        Ok(Self {
            name: name.to_string(),
            hello,
            nodes,
            edges,
            control,
            report,
            answer,
            wake,
            verdict,
        })
    }

    pub(crate) fn err(&self, part: &str, e: impl std::fmt::Debug) -> ServiceError {
        fail(&service_name(&self.name, part), e)
    }
}

/// The planner's ports.
pub(crate) struct PlannerPorts {
    pub hello: Publisher<Ipc, [WitnessRecord], Hello>,
    pub nodes: Publisher<Ipc, [NodeWord], BatchHeader>,
    pub edges: Publisher<Ipc, [EdgeRecord], BatchHeader>,
    pub control: Publisher<Ipc, ControlRecord, ()>,
    pub report: Subscriber<Ipc, ReportRecord, ()>,
    /// Held only until the hello is answered.
    pub answer: Option<Subscriber<Ipc, ReportRecord, ()>>,
    pub wake: Notifier<Ipc>,
    pub verdict: Listener<Ipc>,
}

impl PlannerPorts {
    pub(crate) fn create(
        s: &Services,
        witnesses: usize,
        node_batch_words: usize,
        edge_batch: usize,
    ) -> Result<Self, ServiceError> {
        Ok(Self {
            hello: s
                .hello
                .publisher_builder()
                .initial_max_slice_len(witnesses.max(1))
                .backpressure_strategy(BackpressureStrategy::DiscardData)
                .create()
                .map_err(|e| s.err("hello", e))?,
            nodes: s
                .nodes
                .publisher_builder()
                .initial_max_slice_len(node_batch_words.max(1))
                .backpressure_strategy(BackpressureStrategy::DiscardData)
                .create()
                .map_err(|e| s.err("nodes", e))?,
            edges: s
                .edges
                .publisher_builder()
                .initial_max_slice_len(edge_batch.max(1))
                .backpressure_strategy(BackpressureStrategy::DiscardData)
                .create()
                .map_err(|e| s.err("edges", e))?,
            control: s
                .control
                .publisher_builder()
                .backpressure_strategy(BackpressureStrategy::DiscardData)
                .create()
                .map_err(|e| s.err("control", e))?,
            report: s
                .report
                .subscriber_builder()
                .buffer_size(REPORT_BUFFER)
                .create()
                .map_err(|e| s.err("report", e))?,
            answer: Some(
                s.answer
                    .subscriber_builder()
                    .buffer_size(ANSWER_BUFFER)
                    .create()
                    .map_err(|e| s.err("answer", e))?,
            ),
            wake: s
                .wake
                .notifier_builder()
                .create()
                .map_err(|e| s.err("wake", e))?,
            verdict: s
                .verdict
                .listener_builder()
                .create()
                .map_err(|e| s.err("verdict", e))?,
        })
    }
}

/// The sidecar's ports.
pub(crate) struct SidecarPorts {
    pub hello: Subscriber<Ipc, [WitnessRecord], Hello>,
    pub nodes: Subscriber<Ipc, [NodeWord], BatchHeader>,
    pub edges: Subscriber<Ipc, [EdgeRecord], BatchHeader>,
    pub control: Subscriber<Ipc, ControlRecord, ()>,
    pub report: Publisher<Ipc, ReportRecord, ()>,
    pub answer: Publisher<Ipc, ReportRecord, ()>,
    pub wake: Listener<Ipc>,
    pub verdict: Notifier<Ipc>,
}

impl SidecarPorts {
    pub(crate) fn create(s: &Services) -> Result<Self, ServiceError> {
        Ok(Self {
            hello: s
                .hello
                .subscriber_builder()
                .buffer_size(HELLO_BUFFER)
                .create()
                .map_err(|e| s.err("hello", e))?,
            nodes: s
                .nodes
                .subscriber_builder()
                .buffer_size(NODE_BUFFER)
                .create()
                .map_err(|e| s.err("nodes", e))?,
            edges: s
                .edges
                .subscriber_builder()
                .buffer_size(EDGE_BUFFER)
                .create()
                .map_err(|e| s.err("edges", e))?,
            control: s
                .control
                .subscriber_builder()
                .buffer_size(CONTROL_BUFFER)
                .create()
                .map_err(|e| s.err("control", e))?,
            report: s
                .report
                .publisher_builder()
                .create()
                .map_err(|e| s.err("report", e))?,
            answer: s
                .answer
                .publisher_builder()
                .create()
                .map_err(|e| s.err("answer", e))?,
            wake: s
                .wake
                .listener_builder()
                .create()
                .map_err(|e| s.err("wake", e))?,
            verdict: s
                .verdict
                .notifier_builder()
                .create()
                .map_err(|e| s.err("verdict", e))?,
        })
    }
}

/// What the node list says of a node.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Liveness {
    Alive,
    /// Dead (its stale resources were removed now) or gone.
    Gone,
    /// Cannot tell (no permission, undefined state): treated as alive.
    Unknown,
}

/// Looks up node `id` (the raw 128-bit value) and removes its stale resources when dead.
/// O(nodes on the machine).
pub(crate) fn liveness(config: &Config, id: u128) -> Liveness {
    let mut result = Liveness::Gone;
    let listed = Node::<Ipc>::list(config, |state| {
        if state.node_id().value() != id {
            return CallbackProgression::Continue;
        }
        result = match state {
            NodeState::Alive(_) => Liveness::Alive,
            NodeState::Dead(dead) => {
                let _ = dead.try_remove_stale_resources();
                Liveness::Gone
            }
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => Liveness::Unknown,
        };
        CallbackProgression::Stop
    });
    if listed.is_err() {
        return Liveness::Unknown;
    }
    result
}

/// The process id of node `id`, from one look at the node list.
fn process_of(config: &Config, id: u128) -> Option<u32> {
    let mut pid = None;
    let _ = Node::<Ipc>::list(config, |state| {
        if state.node_id().value() != id {
            return CallbackProgression::Continue;
        }
        if let NodeState::Alive(view) = &state {
            pid = view
                .details()
                .as_ref()
                .map(|d| d.process_id().value() as u32);
        }
        CallbackProgression::Stop
    });
    pid
}

/// Whether process `pid` runs (not a zombie), from `/proc`; false when unknown.
fn process_running(pid: u32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Ok(stat) => stat
            .rsplit_once(')')
            .and_then(|(_, rest)| rest.trim_start().chars().next())
            .is_some_and(|state| state != 'Z' && state != 'X'),
        Err(_) => false,
    }
}

/// The other side of a session, watched for death.
///
/// iceoryx2's node list is the authority (and the only way to clean up a dead node's
/// resources), but one listing costs milliseconds; so between listings the peer's process
/// is probed in `/proc` (microseconds), and the node list is asked only when that probe
/// says the process is gone, or every `FULL_CHECK` anyway.
pub(crate) struct Peer {
    id: u128,
    pid: Option<u32>,
    last_full: std::time::Instant,
}

const FULL_CHECK: std::time::Duration = std::time::Duration::from_secs(5);

impl Peer {
    pub(crate) fn new(config: &Config, id: u128) -> Self {
        Self {
            id,
            pid: process_of(config, id),
            last_full: std::time::Instant::now(),
        }
    }

    pub(crate) fn check(&mut self, config: &Config) -> Liveness {
        if let Some(pid) = self.pid
            && process_running(pid)
            && self.last_full.elapsed() < FULL_CHECK
        {
            return Liveness::Alive;
        }
        self.last_full = std::time::Instant::now();
        liveness(config, self.id)
    }
}

pub(crate) fn split_id(id: u128) -> (u64, u64) {
    ((id >> 64) as u64, id as u64)
}

pub(crate) fn join_id(high: u64, low: u64) -> u128 {
    ((high as u128) << 64) | low as u128
}
