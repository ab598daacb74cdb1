//! The sidecar against planners that misbehave or crowd it (issue 18), with real processes:
//! refused planners, a forged sequence number, a hello of session 0, a closed standard
//! output, and recordings that must never be overwritten.

mod ipc_common;

use iceoryx2::prelude::*;
use ipc_common::*;
use roadmap_monitor::client::*;
use roadmap_monitor::ipc::{ConnectError, ConnectOptions, SidecarClient};
use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

type Ipc = ipc::Service;

fn connect(service: &str) -> SidecarClient {
    SidecarClient::connect(service, ConnectOptions::new(2)).expect("connects")
}

/// A stderr line of the sidecar that contains `needle`, waited for at most `WAIT`.
fn stderr_line(sidecar: &SidecarProcess, needle: &str) -> String {
    let start = Instant::now();
    while start.elapsed() < WAIT {
        if let Ok(line) = sidecar.stderr.recv_timeout(Duration::from_millis(100))
            && line.contains(needle)
        {
            return line;
        }
    }
    panic!("no stderr line with {needle:?}");
}

#[test]
fn refused_planners_never_take_a_live_sessions_report() {
    let service = unique_service("refusals");
    let sidecar = SidecarProcess::spawn(&service, &[]);
    let mut live = connect(&service);
    live.add_node(0, &[0.1, 0.1]).unwrap();
    let n = live.checkpoint().unwrap();
    // Let the report be published before the refusals, so that, were they sent to every
    // planner, they would push it out of the live planner's 16 report slots.
    stderr_line(&sidecar, "started");
    std::thread::sleep(Duration::from_millis(300));
    for _ in 0..20 {
        match SidecarClient::connect(&service, ConnectOptions::new(2)) {
            Err(ConnectError::Refused { status, .. }) => assert_eq!(status, STATUS_BUSY),
            Err(e) => panic!("a second planner: {e}"),
            Ok(_) => panic!("a second planner was accepted beside a live one"),
        }
    }
    let report = live.wait_for_report(n, WAIT).unwrap();
    assert_eq!(report.report.figures.nodes, 1);
    // And the next report arrives too.
    live.add_node(1, &[0.2, 0.1]).unwrap();
    let n = live.checkpoint().unwrap();
    assert_eq!(
        live.wait_for_report(n, WAIT).unwrap().report.figures.nodes,
        2
    );
}

#[test]
fn a_forged_sequence_number_is_dropped_and_the_session_goes_on() {
    let service = unique_service("sequence");
    let _sidecar = SidecarProcess::spawn(&service, &[]);
    let mut client = connect(&service);
    client.add_node(0, &[0.1, 0.1]).unwrap();
    let n = client.checkpoint().unwrap();
    client.wait_for_report(n, WAIT).unwrap();
    // A node batch of this session, far ahead of any message in flight.
    let node = NodeBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<Ipc>()
        .unwrap();
    let nodes = RawServices::open(&node, &service).nodes;
    let publisher = nodes
        .publisher_builder()
        .initial_max_slice_len(3)
        .create()
        .unwrap();
    let mut words = Vec::new();
    NodeWord::push_node(&mut words, 77, &[0.5, 0.5]);
    let mut sample = publisher.loan_slice_uninit(words.len()).unwrap();
    *sample.user_header_mut() = BatchHeader {
        session: client.session(),
        sequence: 1_000_000,
        kind: BATCH_ADD,
        count: 1,
    };
    assert_eq!(sample.write_from_slice(&words).send().unwrap(), 1);
    // Longer than the sidecar waits for a missing message before it skips a gap.
    std::thread::sleep(Duration::from_millis(800));
    for i in 1..5u64 {
        client.add_node(i, &[0.1 + 0.1 * i as f64, 0.1]).unwrap();
    }
    let n = client.checkpoint().unwrap();
    let report = client.wait_for_report(n, WAIT).unwrap();
    assert_eq!(report.report.figures.nodes, 5, "the session's own nodes");
    assert_eq!(report.rejected.messages, 1, "the forged batch, counted");
    // The goodbye is heard: a new planner is served before the sidecar's 5 s check of
    // its peer would have noticed a silent one (4 s: room for a loaded machine's connect).
    client.close().unwrap();
    let start = Instant::now();
    let heard = Duration::from_secs(4);
    let next = loop {
        match SidecarClient::connect(&service, ConnectOptions::new(2)) {
            Ok(c) => break c,
            Err(ConnectError::Refused { .. }) if start.elapsed() < heard => {
                std::thread::sleep(Duration::from_millis(20))
            }
            Err(e) => panic!("after a goodbye: {e}"),
        }
    };
    assert!(start.elapsed() < heard);
    drop(next);
}

#[test]
fn a_closed_stdout_leaves_the_sidecar_serving() {
    let service = unique_service("closed-stdout");
    let mut child = Command::new(env!("CARGO_BIN_EXE_roadmap-monitor"))
        .args([
            "sidecar",
            "--scene",
            "boxes-2d",
            "--service",
            &service,
            "--json",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let stderr = child.stderr.take().unwrap();
    let (tx, errors) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stderr).lines().map_while(Result::ok) {
            let _ = tx.send(line);
        }
    });
    let mut client = connect(&service);
    client.add_node(0, &[0.1, 0.1]).unwrap();
    let n = client.checkpoint().unwrap();
    client.wait_for_report(n, WAIT).unwrap();
    let mut first = String::new();
    let mut out = BufReader::new(child.stdout.take().unwrap());
    out.read_line(&mut first).unwrap();
    assert!(first.contains("\"checkpoint\":1"), "{first}");
    drop(out); // as `| head -1` does
    for i in 1..6u64 {
        client.add_node(i, &[0.1 + 0.1 * i as f64, 0.1]).unwrap();
        let n = client.checkpoint().unwrap();
        let report = client
            .wait_for_report(n, WAIT)
            .expect("the sidecar still serves");
        assert_eq!(report.report.figures.nodes, i + 1);
    }
    assert!(!client.is_disconnected());
    assert!(child.try_wait().unwrap().is_none(), "the sidecar exited");
    client.close().unwrap();
    let _ = child.kill();
    let _ = child.wait();
    let lines: Vec<String> = errors.try_iter().collect();
    assert!(lines.iter().all(|l| !l.contains("panicked")), "{lines:?}");
}

#[test]
fn recordings_are_numbered_and_an_existing_one_is_never_overwritten() {
    let service = unique_service("record-numbers");
    let dir = std::env::temp_dir().join(format!("rm-harden-{service}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let base = dir.join("run.rmlog");
    let taken = dir.join("run.rmlog.2");
    std::fs::write(&taken, b"a crashed sidecar's second log").unwrap();
    let sidecar = SidecarProcess::spawn(&service, &["--record", base.to_str().unwrap()]);
    stderr_line(&sidecar, "serving roadmap-monitor/");
    let mut paths = Vec::new();
    for session in 0..2u64 {
        let mut client = connect(&service);
        client.add_node(session, &[0.1, 0.1]).unwrap();
        let n = client.checkpoint().unwrap();
        client.wait_for_report(n, WAIT).unwrap();
        let line = stderr_line(&sidecar, "records to ");
        paths.push(line.split("records to ").nth(1).unwrap().to_string());
        client.close().unwrap();
        stderr_line(&sidecar, "ended");
    }
    assert_eq!(
        paths,
        [
            base.display().to_string(),
            dir.join("run.rmlog.3").display().to_string()
        ]
    );
    assert_eq!(
        std::fs::read(&taken).unwrap(),
        b"a crashed sidecar's second log"
    );
    for path in &paths {
        let read = roadmap_monitor::log::LogReader::open(path)
            .unwrap()
            .read_all();
        assert!(read.stop.is_none(), "{path}");
        assert_eq!(read.events.len(), 2, "{path}: a node and a checkpoint");
    }
    drop(sidecar);
    std::fs::remove_dir_all(&dir).ok();
}

/// A planner written by hand against the protocol: only the `hello` publisher and the
/// `answer` subscriber, opened with the sidecar's settings.
struct HandWrittenPeer {
    _node: Node<Ipc>,
    hello: iceoryx2::port::publisher::Publisher<Ipc, [WitnessRecord], Hello>,
    answer: iceoryx2::port::subscriber::Subscriber<Ipc, ReportRecord, ()>,
    wake: iceoryx2::port::notifier::Notifier<Ipc>,
}

impl HandWrittenPeer {
    fn open(service: &str) -> Self {
        let node = NodeBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<Ipc>()
            .unwrap();
        let services = RawServices::open(&node, service);
        let hello = services
            .hello
            .publisher_builder()
            .initial_max_slice_len(1)
            .create()
            .unwrap();
        let answer = services
            .answer
            .subscriber_builder()
            .buffer_size(roadmap_monitor::ipc::ANSWER_BUFFER)
            .create()
            .unwrap();
        let wake = services.wake.notifier_builder().create().unwrap();
        Self {
            _node: node,
            hello,
            answer,
            wake,
        }
    }

    /// Sends a hello of `session` (2-D, no witnesses) and returns the sidecar's answer.
    fn hello(&self, session: u64) -> ReportRecord {
        let hello = Hello {
            session,
            protocol_version: PROTOCOL_VERSION,
            dimension: 2,
            ..Hello::default()
        };
        let mut sample = self.hello.loan_slice_uninit(0).unwrap();
        *sample.user_header_mut() = hello;
        assert_eq!(sample.write_from_slice(&[]).send().unwrap(), 1);
        self.wake.notify().unwrap();
        let start = Instant::now();
        while start.elapsed() < WAIT {
            while let Some(s) = self.answer.receive().unwrap() {
                if s.payload().session == session {
                    return *s.payload();
                }
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        panic!("no answer to the hello of session {session}");
    }
}

#[test]
fn a_hello_of_session_0_is_refused_as_the_protocol_says() {
    let service = unique_service("session-zero");
    let sidecar = SidecarProcess::spawn(&service, &[]);
    let mut live = connect(&service);
    live.add_node(0, &[0.1, 0.1]).unwrap();
    let n = live.checkpoint().unwrap();
    live.wait_for_report(n, WAIT).unwrap();
    stderr_line(&sidecar, "started");
    let peer = HandWrittenPeer::open(&service);
    // While a session is live: refused as invalid, not as busy.
    let answer = peer.hello(0);
    assert_eq!(answer.kind, REPORT_REFUSED);
    assert_eq!(answer.status, STATUS_PROTOCOL_MISMATCH);
    assert_eq!(
        answer.message_text(),
        "session 0 is invalid: a hello must carry a nonzero session"
    );
    assert!(stderr_line(&sidecar, "refused session 0").contains("nonzero session"));
    // The live session goes on, as before.
    live.add_node(1, &[0.2, 0.1]).unwrap();
    let n = live.checkpoint().unwrap();
    let report = live.wait_for_report(n, WAIT).unwrap();
    assert_eq!(report.report.figures.nodes, 2);
    assert_eq!(report.rejected.messages, 0);
    live.close().unwrap();
    stderr_line(&sidecar, "ended");
    // With no session live: refused all the same, and no session starts.
    let answer = peer.hello(0);
    assert_eq!(
        (answer.kind, answer.status),
        (REPORT_REFUSED, STATUS_PROTOCOL_MISMATCH)
    );
    // The same peer with a nonzero session is served.
    let answer = peer.hello(7);
    assert_eq!((answer.kind, answer.status), (REPORT_ACCEPTED, STATUS_OK));
    assert!(stderr_line(&sidecar, "session 7 started").contains("started"));
}
