//! Helpers shared by the ipc tests: unique service names, a sidecar child process that is
//! killed when dropped, and a recorded PRM stream in `boxes-2d`.
#![allow(dead_code)]

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use roadmap_monitor::catalogue::load_scene;
use roadmap_monitor::client::{MonitorClient, StreamReport};
use roadmap_monitor::space::BoxesSpace;
use roadmap_monitor::{Event, Monitor, MonitorConfig, Visibility};
use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicU32, Ordering};
use std::sync::mpsc;
use std::time::Duration;

pub const WAIT: Duration = Duration::from_secs(20);

pub fn unique_service(tag: &str) -> String {
    static COUNTER: AtomicU32 = AtomicU32::new(0);
    format!(
        "test-{tag}-{}-{}",
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    )
}

/// A `roadmap-monitor sidecar` child; killed on drop. Its stdout lines arrive on `lines`.
pub struct SidecarProcess {
    pub child: Child,
    pub lines: mpsc::Receiver<String>,
    pub stderr: mpsc::Receiver<String>,
}

impl SidecarProcess {
    pub fn spawn(service: &str, extra: &[&str]) -> Self {
        let mut child = Command::new(env!("CARGO_BIN_EXE_roadmap-monitor"))
            .args([
                "sidecar",
                "--scene",
                "boxes-2d",
                "--service",
                service,
                "--json",
            ])
            .args(extra)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("the sidecar starts");
        let (tx, lines) = mpsc::channel();
        let out = child.stdout.take().expect("stdout is piped");
        std::thread::spawn(move || {
            for line in BufReader::new(out).lines().map_while(Result::ok) {
                let _ = tx.send(line);
            }
        });
        let (tx, stderr) = mpsc::channel();
        let err = child.stderr.take().expect("stderr is piped");
        std::thread::spawn(move || {
            for line in BufReader::new(err).lines().map_while(Result::ok) {
                let _ = tx.send(line);
            }
        });
        Self {
            child,
            lines,
            stderr,
        }
    }

    pub fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }

    /// Waits at most `timeout` for the process to exit.
    pub fn wait_exit(&mut self, timeout: Duration) -> Option<std::process::ExitStatus> {
        let start = std::time::Instant::now();
        while start.elapsed() < timeout {
            if let Ok(Some(status)) = self.child.try_wait() {
                return Some(status);
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        None
    }
}

impl Drop for SidecarProcess {
    fn drop(&mut self) {
        self.kill();
    }
}

pub fn scene_space() -> BoxesSpace {
    let scene = load_scene("boxes-2d").expect("built-in scene");
    scene.as_boxes().expect("a boxes scene").clone()
}

pub fn witnesses(count: usize, seed: u64) -> Vec<Vec<f64>> {
    let config = MonitorConfig::builder(2)
        .sample_witnesses(&scene_space(), count, seed)
        .build()
        .expect("witnesses");
    config.witnesses().map(<[f64]>::to_vec).collect()
}

/// A PRM in boxes-2d: valid uniform samples, edges to visible earlier nodes within
/// `radius`, a checkpoint every `every` nodes.
pub fn prm_stream(nodes: usize, every: usize, radius: f64, seed: u64) -> Vec<Event> {
    let space = scene_space();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut points: Vec<[f64; 2]> = Vec::new();
    let mut events = Vec::new();
    let mut id = 0u64;
    while points.len() < nodes {
        let q = [rng.random_range(0.0..1.0), rng.random_range(0.0..1.0)];
        if !space.is_free(&q) {
            continue;
        }
        let this = id * 3 + 11; // sparse planner ids
        events.push(Event::Node {
            id: this,
            q: q.to_vec(),
        });
        for (j, p) in points.iter().enumerate() {
            let d = ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt();
            if d < radius && space.visible(p, &q) {
                events.push(Event::Edge {
                    a: j as u64 * 3 + 11,
                    b: this,
                });
            }
        }
        points.push(q);
        id += 1;
        if points.len().is_multiple_of(every) {
            events.push(Event::Checkpoint);
        }
    }
    events
}

/// The reports a monitor made straight from the events.
pub fn reference_reports(events: &[Event], witnesses: Vec<Vec<f64>>) -> Vec<StreamReport> {
    let config = MonitorConfig::builder(2)
        .witnesses(witnesses)
        .build()
        .expect("config");
    let mut monitor = Monitor::new(config, scene_space()).expect("monitor");
    events
        .iter()
        .filter_map(|e| monitor.apply(e).ok().flatten())
        .map(StreamReport::from_report)
        .collect()
}

/// Streams `events` through `client`, waiting for each checkpoint's report.
pub fn stream_through<C: MonitorClient>(client: &mut C, events: &[Event]) -> Vec<StreamReport> {
    let mut reports = Vec::new();
    for event in events {
        match event {
            Event::Node { id, q } => client.add_node(*id, q).expect("add_node"),
            Event::Edge { a, b } => client.add_edge(*a, *b).expect("add_edge"),
            Event::RemoveEdge { a, b } => client.remove_edge(*a, *b).expect("remove_edge"),
            Event::RemoveNode { id } => client.remove_node(*id).expect("remove_node"),
            Event::Checkpoint => {
                let n = client.checkpoint().expect("checkpoint");
                reports.push(client.wait_for_report(n, WAIT).expect("report"));
            }
        }
    }
    reports
}

type Ipc = iceoryx2::prelude::ipc::Service;
type PubSub<P, H> = iceoryx2::service::port_factory::publish_subscribe::PortFactory<Ipc, P, H>;

/// A sidecar's services opened by hand with its settings (docs/ipc.md, *Services*), for
/// tests that speak the protocol, or break it, without the client.
pub struct RawServices {
    pub hello: PubSub<[roadmap_monitor::client::WitnessRecord], roadmap_monitor::client::Hello>,
    pub nodes: PubSub<[roadmap_monitor::client::NodeWord], roadmap_monitor::client::BatchHeader>,
    pub control: PubSub<roadmap_monitor::client::ControlRecord, ()>,
    pub report: PubSub<roadmap_monitor::client::ReportRecord, ()>,
    pub answer: PubSub<roadmap_monitor::client::ReportRecord, ()>,
    pub wake: iceoryx2::service::port_factory::event::PortFactory<Ipc>,
}

impl RawServices {
    pub fn open(node: &iceoryx2::prelude::Node<Ipc>, service: &str) -> Self {
        use roadmap_monitor::ipc::{
            ANSWER_BUFFER, CONTROL_BUFFER, HELLO_BUFFER, MAX_PORTS, MAX_REPORT_SUBSCRIBERS,
            NODE_BUFFER, REPORT_BUFFER,
        };
        let name = |part: &str| -> iceoryx2::prelude::ServiceName {
            roadmap_monitor::ipc::service_name(service, part)
                .as_str()
                .try_into()
                .unwrap()
        };
        Self {
            hello: node
                .service_builder(&name("hello"))
                .publish_subscribe::<[roadmap_monitor::client::WitnessRecord]>()
                .user_header::<roadmap_monitor::client::Hello>()
                .enable_safe_overflow(false)
                .subscriber_max_buffer_size(HELLO_BUFFER)
                .history_size(0)
                .max_publishers(MAX_PORTS)
                .max_subscribers(MAX_PORTS)
                .open_or_create()
                .unwrap(),
            nodes: node
                .service_builder(&name("nodes"))
                .publish_subscribe::<[roadmap_monitor::client::NodeWord]>()
                .user_header::<roadmap_monitor::client::BatchHeader>()
                .enable_safe_overflow(false)
                .subscriber_max_buffer_size(NODE_BUFFER)
                .history_size(0)
                .max_publishers(MAX_PORTS)
                .max_subscribers(MAX_PORTS)
                .open_or_create()
                .unwrap(),
            control: node
                .service_builder(&name("control"))
                .publish_subscribe::<roadmap_monitor::client::ControlRecord>()
                .enable_safe_overflow(false)
                .subscriber_max_buffer_size(CONTROL_BUFFER)
                .history_size(0)
                .max_publishers(MAX_PORTS)
                .max_subscribers(MAX_PORTS)
                .open_or_create()
                .unwrap(),
            report: node
                .service_builder(&name("report"))
                .publish_subscribe::<roadmap_monitor::client::ReportRecord>()
                .enable_safe_overflow(true)
                .subscriber_max_buffer_size(REPORT_BUFFER)
                .history_size(1)
                .max_publishers(MAX_PORTS)
                .max_subscribers(MAX_REPORT_SUBSCRIBERS)
                .open_or_create()
                .unwrap(),
            answer: node
                .service_builder(&name("answer"))
                .publish_subscribe::<roadmap_monitor::client::ReportRecord>()
                .enable_safe_overflow(true)
                .subscriber_max_buffer_size(ANSWER_BUFFER)
                .history_size(0)
                .max_publishers(MAX_PORTS)
                .max_subscribers(MAX_REPORT_SUBSCRIBERS)
                .open_or_create()
                .unwrap(),
            wake: node
                .service_builder(&name("wake"))
                .event()
                .open_or_create()
                .unwrap(),
        }
    }
}
