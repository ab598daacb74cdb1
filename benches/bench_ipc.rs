//! One stream of 1,000,000 events (7-D nodes, each followed by 4 edges to random earlier
//! nodes) sent three ways with the same batching: over iceoryx2 to a sidecar in a second
//! process, over a Unix domain socket with bincode frames to an equivalent receiver in a
//! second process, and in process to a monitor thread. Each path runs 5 times in rotating
//! order, each time to a fresh receiver. The machine's speed drifts, so iceoryx2 /
//! in-process is taken within each repetition and the three events/s figures reported are
//! those of the repetition with the median ratio; `planner_ns_per_event` is the median;
//! the `_runs` arrays hold every repetition. Then 400 checkpoint round trips for the
//! verdict latency. Prints one JSON object:
//!
//!     cargo bench --bench bench_ipc -- --json
//!
//! Options: `--json`, `--events N` (default 1000000), `--repeats R` (default 5),
//! `--latency-rounds N` (default 400), `--quick` (100000 events, 1 repeat, 100 rounds).
//! The receivers are this same program started again with `BENCH_IPC_ROLE` set.

mod common;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use roadmap_monitor::catalogue::parse_scene;
use roadmap_monitor::client::{
    Batching, InProcessClient, InProcessOptions, MonitorClient, StreamReport,
};
use roadmap_monitor::ipc::{ConnectOptions, QuietObserver, Sidecar, SidecarClient, SidecarConfig};
use roadmap_monitor::space::BoxesSpace;
use roadmap_monitor::{Monitor, MonitorConfig};
use serde::{Deserialize, Serialize};
use std::io::{BufReader, BufWriter, Read, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::process::{Child, Command};
use std::time::{Duration, Instant};

const DIMENSION: usize = 7;
const EDGES_PER_NODE: usize = 4;
const ROLE: &str = "BENCH_IPC_ROLE";

/// How long each side polls before blocking (`BENCH_IPC_SPIN_US`: both; unset: the
/// defaults of `SidecarConfig` and `ConnectOptions`; 0: block at once).
fn spin() -> Option<Duration> {
    std::env::var("BENCH_IPC_SPIN_US")
        .ok()
        .map(|us| Duration::from_micros(us.parse().unwrap()))
}

fn scene_json() -> String {
    format!(
        "{{\"type\": \"boxes\", \"lower\": {:?}, \"upper\": {:?}}}",
        vec![0; DIMENSION],
        vec![1; DIMENSION]
    )
}

enum Ev {
    Node(u64, [f64; DIMENSION]),
    Edge(u64, u64),
}

/// `count` events: each node followed by its edges to random earlier nodes.
fn stream(count: usize) -> Vec<Ev> {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut events = Vec::with_capacity(count);
    let mut nodes = 0u64;
    while events.len() < count {
        let mut q = [0.0; DIMENSION];
        q.iter_mut().for_each(|v| *v = rng.random_range(0.0..1.0));
        events.push(Ev::Node(nodes, q));
        if nodes > 0 {
            for _ in 0..EDGES_PER_NODE {
                if events.len() < count {
                    events.push(Ev::Edge(rng.random_range(0..nodes), nodes));
                }
            }
        }
        nodes += 1;
    }
    events
}

/// Sends the stream and a final checkpoint; returns (events/s, process CPU ns per event).
fn send_all<C: MonitorClient>(client: &mut C, events: &[Ev]) -> (f64, f64, StreamReport) {
    let cpu0 = cpu_ns();
    let start = Instant::now();
    for e in events {
        match e {
            Ev::Node(id, q) => client.add_node(*id, q).unwrap(),
            Ev::Edge(a, b) => client.add_edge(*a, *b).unwrap(),
        }
    }
    let n = client.checkpoint().unwrap();
    let cpu = cpu_ns() - cpu0;
    let report = client.wait_for_report(n, Duration::from_secs(300)).unwrap();
    let seconds = start.elapsed().as_secs_f64();
    (
        events.len() as f64 / seconds,
        cpu as f64 / events.len() as f64,
        report,
    )
}

/// `rounds` checkpoint round trips on a small growing roadmap: microseconds from the
/// checkpoint call (nodes already flushed) to its report.
fn latencies<C: MonitorClient>(client: &mut C, rounds: usize) -> Vec<f64> {
    let mut out = Vec::with_capacity(rounds);
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let base = 10_000_000u64;
    for round in 0..rounds as u64 {
        for k in 0..4u64 {
            let id = base + round * 4 + k;
            let mut q = [0.0; DIMENSION];
            q.iter_mut().for_each(|v| *v = rng.random_range(0.0..1.0));
            client.add_node(id, &q).unwrap();
            if id > base {
                client.add_edge(id - 1, id).unwrap();
            }
        }
        client.flush().unwrap();
        let start = Instant::now();
        let n = client.checkpoint().unwrap();
        client.wait_for_report(n, Duration::from_secs(30)).unwrap();
        out.push(start.elapsed().as_secs_f64() * 1e6);
    }
    out
}

/// With `BENCH_IPC_DEBUG` set: the rounds slower than 300 µs, on standard error.
fn print_slow_rounds(path: &str, rounds: &[f64]) {
    if std::env::var("BENCH_IPC_DEBUG").is_ok() {
        for (i, l) in rounds.iter().enumerate() {
            if *l > 300.0 {
                eprintln!("{path}: slow round {i}: {l:.1} us");
            }
        }
    }
}

/// The events/s of each run, rounded.
fn rates<R>(runs: &[(f64, R)]) -> Vec<f64> {
    runs.iter().map(|r| r.0.round()).collect()
}

fn percentile(values: &mut [f64], p: f64) -> f64 {
    values.sort_by(|a, b| a.total_cmp(b));
    let index = ((values.len() as f64 - 1.0) * p).round() as usize;
    values[index]
}

/// User + system CPU time of this process, in ns.
///
/// Panics if `getrusage` fails, which it does only for a bad `who`.
fn cpu_ns() -> u64 {
    // SAFETY: `rusage` is plain integers, for which all zero bits are a valid value.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: getrusage writes one `struct rusage` into the pointed-to value, which lives
    // for the call.
    let status = unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut usage) };
    assert_eq!(status, 0, "getrusage(RUSAGE_SELF) fails");
    let us = |t: &libc::timeval| t.tv_sec as u64 * 1_000_000 + t.tv_usec as u64;
    (us(&usage.ru_utime) + us(&usage.ru_stime)) * 1000
}

struct KillOnDrop(Child);

impl Drop for KillOnDrop {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

impl KillOnDrop {
    /// Waits (at most 30 s, then kills) for the process to exit by itself: a sidecar with
    /// `once` does after the goodbye. Its exit (freeing a million-event monitor) would
    /// otherwise run beside the next measurement.
    fn wait_exit(mut self) {
        let start = Instant::now();
        while matches!(self.0.try_wait(), Ok(None)) && start.elapsed() < Duration::from_secs(30) {
            std::thread::sleep(Duration::from_millis(1));
        }
    }
}

fn spawn_role(role: &str, arg: &str) -> KillOnDrop {
    KillOnDrop(
        Command::new(std::env::current_exe().unwrap())
            .env(ROLE, role)
            .arg(arg)
            .spawn()
            .expect("the receiver process starts"),
    )
}

fn run_sidecar(service: &str) {
    let scene = parse_scene("bench", &scene_json()).unwrap();
    let mut config = SidecarConfig::new(service, scene);
    config.once = true;
    if let Some(spin) = spin() {
        config.idle_spin = spin;
    }
    if let Ok(ms) = std::env::var("BENCH_IPC_LIVENESS_MS") {
        config.liveness_interval = Duration::from_millis(ms.parse().unwrap());
    }
    Sidecar::new(config)
        .unwrap()
        .run(&mut QuietObserver)
        .unwrap();
}

// ---- the socket path: the same batches, bincode frames with a u32 length prefix ----

#[derive(Serialize, Deserialize)]
enum Frame {
    Nodes { ids: Vec<u64>, values: Vec<f64> },
    Edges(Vec<(u64, u64)>),
    Checkpoint(u64),
    Goodbye,
}

#[derive(Serialize, Deserialize)]
struct SocketReport {
    checkpoint: u64,
    nodes: u64,
    edges: u64,
    converged: bool,
}

fn write_frame<T: Serialize>(w: &mut impl Write, value: &T) {
    let bytes = bincode::serde::encode_to_vec(value, bincode::config::standard()).unwrap();
    w.write_all(&(bytes.len() as u32).to_le_bytes()).unwrap();
    w.write_all(&bytes).unwrap();
}

fn read_frame<T: for<'de> Deserialize<'de>>(r: &mut impl Read, buf: &mut Vec<u8>) -> Option<T> {
    let mut len = [0u8; 4];
    r.read_exact(&mut len).ok()?;
    buf.resize(u32::from_le_bytes(len) as usize, 0);
    r.read_exact(buf).ok()?;
    bincode::serde::decode_from_slice(buf, bincode::config::standard())
        .ok()
        .map(|(v, _)| v)
}

/// A socket read that first polls (`recv` with `MSG_DONTWAIT`) for as long as the
/// iceoryx2 side polls before blocking, so that both transports wait alike.
struct SpinRead {
    stream: UnixStream,
    spin: Duration,
}

impl SpinRead {
    fn new(stream: UnixStream, spin: Duration) -> Self {
        Self { stream, spin }
    }
}

impl Read for SpinRead {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        use std::os::fd::AsRawFd;
        let start = Instant::now();
        while start.elapsed() < self.spin {
            // SAFETY: recv writes at most `buf.len()` bytes into `buf`.
            let n = unsafe {
                libc::recv(
                    self.stream.as_raw_fd(),
                    buf.as_mut_ptr().cast(),
                    buf.len(),
                    libc::MSG_DONTWAIT,
                )
            };
            if n >= 0 {
                return Ok(n as usize);
            }
            let e = std::io::Error::last_os_error();
            if e.kind() != std::io::ErrorKind::WouldBlock
                && e.kind() != std::io::ErrorKind::Interrupted
            {
                return Err(e);
            }
            std::thread::yield_now();
        }
        self.stream.read(buf)
    }
}

/// The receiver polls as long as the sidecar does (`SidecarConfig::idle_spin`).
fn receiver_spin() -> Duration {
    spin().unwrap_or_else(|| {
        let scene = parse_scene("bench", &scene_json()).unwrap();
        SidecarConfig::new("bench", scene).idle_spin
    })
}

/// The socket client polls as long as `SidecarClient` does (`ConnectOptions::report_spin`).
fn client_spin() -> Duration {
    spin().unwrap_or_else(|| ConnectOptions::new(DIMENSION).report_spin)
}

fn run_socket_receiver(path: &str) {
    let listener = UnixListener::bind(path).unwrap();
    let (socket, _) = listener.accept().unwrap();
    let mut reader = BufReader::with_capacity(
        1 << 20,
        SpinRead::new(socket.try_clone().unwrap(), receiver_spin()),
    );
    let mut writer = socket;
    let config = MonitorConfig::builder(DIMENSION).build().unwrap();
    let mut monitor = Monitor::new(config, BoxesSpace::unit(DIMENSION)).unwrap();
    let mut buf = Vec::new();
    while let Some(frame) = read_frame::<Frame>(&mut reader, &mut buf) {
        match frame {
            Frame::Nodes { ids, values } => {
                for (id, q) in ids.iter().zip(values.chunks_exact(DIMENSION)) {
                    let _ = monitor.add_node(*id, q);
                }
            }
            Frame::Edges(edges) => {
                for (a, b) in edges {
                    let _ = monitor.add_edge(a, b);
                }
            }
            Frame::Checkpoint(_) => {
                let r = monitor.checkpoint();
                write_frame(
                    &mut writer,
                    &SocketReport {
                        checkpoint: r.checkpoint,
                        nodes: r.figures.nodes,
                        edges: r.figures.edges,
                        converged: r.converged,
                    },
                );
            }
            Frame::Goodbye => break,
        }
    }
}

struct SocketClient {
    writer: BufWriter<UnixStream>,
    reader: SpinRead,
    ids: Vec<u64>,
    values: Vec<f64>,
    edges: Vec<(u64, u64)>,
    batching: Batching,
    checkpoints: u64,
    buf: Vec<u8>,
}

impl SocketClient {
    fn connect(path: &str) -> Self {
        let start = Instant::now();
        let stream = loop {
            match UnixStream::connect(path) {
                Ok(s) => break s,
                Err(_) if start.elapsed() < Duration::from_secs(10) => {
                    std::thread::sleep(Duration::from_millis(5))
                }
                Err(e) => panic!("{path}: {e}"),
            }
        };
        Self {
            writer: BufWriter::with_capacity(1 << 16, stream.try_clone().unwrap()),
            reader: SpinRead::new(stream, client_spin()),
            ids: Vec::new(),
            values: Vec::new(),
            edges: Vec::new(),
            batching: Batching::default(),
            checkpoints: 0,
            buf: Vec::new(),
        }
    }
    fn send_nodes(&mut self) {
        if !self.ids.is_empty() {
            let frame = Frame::Nodes {
                ids: std::mem::take(&mut self.ids),
                values: std::mem::take(&mut self.values),
            };
            write_frame(&mut self.writer, &frame);
        }
    }
    fn send_edges(&mut self) {
        if !self.edges.is_empty() {
            self.send_nodes();
            write_frame(
                &mut self.writer,
                &Frame::Edges(std::mem::take(&mut self.edges)),
            );
        }
    }
    fn add_node(&mut self, id: u64, q: &[f64]) {
        if self.ids.len() >= self.batching.nodes {
            self.send_nodes();
        }
        self.ids.push(id);
        self.values.extend_from_slice(q);
    }
    fn add_edge(&mut self, a: u64, b: u64) {
        if self.edges.len() >= self.batching.edges {
            self.send_edges();
        }
        self.edges.push((a, b));
    }
    fn checkpoint_and_wait(&mut self) -> SocketReport {
        self.send_nodes();
        self.send_edges();
        self.checkpoints += 1;
        write_frame(&mut self.writer, &Frame::Checkpoint(self.checkpoints));
        self.writer.flush().unwrap();
        read_frame(&mut self.reader, &mut self.buf).expect("a report")
    }
}

/// The client options of every iceoryx2 run: a generous connect timeout, and the polling
/// of `BENCH_IPC_SPIN_US` when set.
fn bench_options() -> ConnectOptions {
    let mut options = ConnectOptions::new(DIMENSION);
    options.connect_timeout = Duration::from_secs(30);
    if let Some(spin) = spin() {
        options.report_spin = spin;
    }
    options
}

/// The stream over iceoryx2 to a fresh sidecar process: events/s, the planner's CPU ns per
/// event, and the final report. Returns once the sidecar has exited, so that freeing its
/// monitor does not run beside the next measurement.
fn iceoryx2_throughput(events: &[Ev], tag: u32, repeat: usize) -> (f64, f64, StreamReport) {
    let service = format!("bench-{tag}-{repeat}");
    let sidecar = spawn_role("sidecar", &service);
    let mut client = SidecarClient::connect(&service, bench_options()).unwrap();
    let result = send_all(&mut client, events);
    drop(client);
    sidecar.wait_exit();
    result
}

/// The stream over a Unix domain socket to a fresh receiver process: events/s and the
/// receiver's final report.
fn socket_throughput(events: &[Ev], tag: u32) -> (f64, SocketReport) {
    let path = std::env::temp_dir().join(format!("bench-ipc-{tag}.sock"));
    let _ = std::fs::remove_file(&path);
    let path_text = path.to_string_lossy().to_string();
    let receiver = spawn_role("socket", &path_text);
    let mut socket = SocketClient::connect(&path_text);
    let start = Instant::now();
    for e in events {
        match e {
            Ev::Node(id, q) => socket.add_node(*id, q),
            Ev::Edge(a, b) => socket.add_edge(*a, *b),
        }
    }
    let report = socket.checkpoint_and_wait();
    let eps = events.len() as f64 / start.elapsed().as_secs_f64();
    write_frame(&mut socket.writer, &Frame::Goodbye);
    let _ = socket.writer.flush();
    receiver.wait_exit();
    let _ = std::fs::remove_file(&path);
    (eps, report)
}

/// The stream in process, to a monitor thread: events/s and the final report.
fn inprocess_throughput(events: &[Ev]) -> (f64, StreamReport) {
    let config = MonitorConfig::builder(DIMENSION).build().unwrap();
    let monitor = Monitor::new(config, BoxesSpace::unit(DIMENSION)).unwrap();
    let mut inprocess = InProcessClient::spawn(monitor, InProcessOptions::default());
    let (eps, _, report) = send_all(&mut inprocess, events);
    drop(inprocess);
    (eps, report)
}

fn main() {
    if let Ok(role) = std::env::var(ROLE) {
        let arg = std::env::args().nth(1).unwrap_or_default();
        match role.as_str() {
            "sidecar" => run_sidecar(&arg),
            "socket" => run_socket_receiver(&arg),
            _ => {}
        }
        return;
    }
    let args = common::Args::from_env(
        "bench_ipc",
        &[],
        &["--events", "--repeats", "--latency-rounds"],
    );
    let events = stream(args.value("--events", args.size(1_000_000, 100_000)).max(1));
    let throughput_repeats: usize = args.value("--repeats", args.size(5, 1)).max(1);
    let latency_rounds: usize = args.value("--latency-rounds", args.size(400, 100)).max(1);
    let tag = std::process::id();

    // Throughput: each path several times, in rotating order, so that a slow moment of
    // the machine does not decide a ratio.
    let (mut iceoryx2_runs, mut planner_runs, mut socket_runs, mut inprocess_runs) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for repeat in 0..throughput_repeats {
        for path in 0..3 {
            match (path + repeat) % 3 {
                0 => {
                    let (eps, planner_ns, report) = iceoryx2_throughput(&events, tag, repeat);
                    iceoryx2_runs.push((eps, report));
                    planner_runs.push(planner_ns);
                }
                1 => socket_runs.push(socket_throughput(&events, tag)),
                _ => inprocess_runs.push(inprocess_throughput(&events)),
            }
        }
    }
    for ((_, iceoryx2), (_, inprocess)) in iceoryx2_runs.iter().zip(&inprocess_runs) {
        assert_eq!(iceoryx2.report, inprocess.report);
    }
    for ((_, socket), (_, inprocess)) in socket_runs.iter().zip(&inprocess_runs) {
        assert_eq!(
            (socket.nodes, socket.edges),
            (
                inprocess.report.figures.nodes,
                inprocess.report.figures.edges
            )
        );
    }
    let (iceoryx2_rates, socket_rates, inprocess_rates) = (
        rates(&iceoryx2_runs),
        rates(&socket_runs),
        rates(&inprocess_runs),
    );
    // The machine's speed drifts within a run, so the ratio is taken within each
    // repetition (its two runs are close in time) and the repetition with the median
    // ratio gives the three reported rates.
    let ratios: Vec<f64> = iceoryx2_rates
        .iter()
        .zip(&inprocess_rates)
        .map(|(i, p)| i / p)
        .collect();
    let mut order: Vec<usize> = (0..ratios.len()).collect();
    order.sort_by(|&a, &b| ratios[a].total_cmp(&ratios[b]));
    let median = order[order.len() / 2];
    let (iceoryx2_eps, socket_eps, inprocess_eps) = (
        iceoryx2_rates[median],
        socket_rates[median],
        inprocess_rates[median],
    );
    let planner_ns = percentile(&mut planner_runs.clone(), 0.5);

    // Latency on a fresh, small roadmap.
    let latency_service = format!("bench-latency-{tag}");
    let _latency_sidecar = spawn_role("sidecar", &latency_service);
    let mut options = bench_options();
    if let Ok(ms) = std::env::var("BENCH_IPC_LIVENESS_MS") {
        options.liveness_interval = Duration::from_millis(ms.parse().unwrap());
    }
    let mut client = SidecarClient::connect(&latency_service, options).unwrap();
    let mut iceoryx2_latency = latencies(&mut client, latency_rounds);
    print_slow_rounds("iceoryx2", &iceoryx2_latency);
    drop(client);

    // Socket latency on a fresh receiver, the same rounds as over iceoryx2.
    let path = std::env::temp_dir().join(format!("bench-ipc-{tag}.sock"));
    let _ = std::fs::remove_file(&path);
    let path_text = path.to_string_lossy().to_string();
    let receiver = spawn_role("socket", &path_text);
    let mut socket = SocketClient::connect(&path_text);
    let mut socket_latency = Vec::with_capacity(latency_rounds);
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let base = 10_000_000u64;
    for round in 0..latency_rounds as u64 {
        for k in 0..4u64 {
            let id = base + round * 4 + k;
            let mut q = [0.0; DIMENSION];
            q.iter_mut().for_each(|v| *v = rng.random_range(0.0..1.0));
            socket.add_node(id, &q);
            if id > base {
                socket.add_edge(id - 1, id);
            }
        }
        socket.send_nodes();
        socket.send_edges();
        socket.writer.flush().unwrap();
        let t = Instant::now();
        socket.checkpoint_and_wait();
        socket_latency.push(t.elapsed().as_secs_f64() * 1e6);
    }
    print_slow_rounds("socket", &socket_latency);
    write_frame(&mut socket.writer, &Frame::Goodbye);
    let _ = socket.writer.flush();
    drop(receiver);
    let _ = std::fs::remove_file(&path);

    let result = serde_json::json!({
        "events": events.len(),
        "dimension": DIMENSION,
        "batching": {"nodes": Batching::default().nodes, "edges": Batching::default().edges},
        "iceoryx2_events_per_s": iceoryx2_eps.round(),
        "socket_events_per_s": socket_eps.round(),
        "inprocess_events_per_s": inprocess_eps.round(),
        "iceoryx2_over_inprocess": (iceoryx2_eps / inprocess_eps * 1000.0).round() / 1000.0,
        "planner_ns_per_event": (planner_ns * 10.0).round() / 10.0,
        "verdict_latency_us_p50": (percentile(&mut iceoryx2_latency, 0.5) * 10.0).round() / 10.0,
        "verdict_latency_us_p99": (percentile(&mut iceoryx2_latency, 0.99) * 10.0).round() / 10.0,
        "socket_verdict_latency_us_p50": (percentile(&mut socket_latency, 0.5) * 10.0).round() / 10.0,
        "socket_verdict_latency_us_p99": (percentile(&mut socket_latency, 0.99) * 10.0).round() / 10.0,
        "latency_rounds": latency_rounds,
        "throughput_repeats": throughput_repeats,
        "iceoryx2_events_per_s_runs": iceoryx2_rates,
        "socket_events_per_s_runs": socket_rates,
        "inprocess_events_per_s_runs": inprocess_rates,
        "planner_ns_per_event_runs": planner_runs.iter().map(|v| (v * 10.0).round() / 10.0).collect::<Vec<f64>>(),
    });
    args.print(&result);
}
