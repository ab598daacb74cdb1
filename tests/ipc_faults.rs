//! Faults between two real processes: a sidecar killed under a planner, a planner killed
//! under a sidecar, and malformed messages sent straight over iceoryx2.

mod ipc_common;

use iceoryx2::prelude::*;
use ipc_common::*;
use roadmap_monitor::client::*;
use roadmap_monitor::ipc::{ConnectOptions, SidecarClient};
use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const CHILD_ENV: &str = "ROADMAP_MONITOR_TEST_PLANNER_SERVICE";

fn connect(service: &str) -> SidecarClient {
    SidecarClient::connect(service, ConnectOptions::new(2)).expect("connects")
}

#[test]
fn killed_sidecar_leaves_the_client_disconnected_not_blocked() {
    let service = unique_service("kill-sidecar");
    let mut sidecar = SidecarProcess::spawn(&service, &[]);
    let mut client = connect(&service);
    client.add_node(0, &[0.1, 0.1]).unwrap();
    let n = client.checkpoint().unwrap();
    client.wait_for_report(n, WAIT).unwrap();
    sidecar.kill(); // SIGKILL
    let start = Instant::now();
    let mut id = 1;
    let error = loop {
        // Enough nodes to fill every buffer of the dead sidecar.
        match client.add_node(id, &[0.5, 0.5]) {
            Ok(()) => id += 1,
            Err(e) => break e,
        }
        assert!(
            start.elapsed() < WAIT,
            "the client never noticed the dead sidecar"
        );
    };
    assert_eq!(error, SendError::Disconnected);
    assert!(client.is_disconnected());
    assert_eq!(client.checkpoint(), Err(SendError::Disconnected));
    assert_eq!(client.try_add_edge(0, 1), Err(SendError::Disconnected));
    assert_eq!(
        client.wait_for_report(n + 1, Duration::from_secs(5)),
        Err(WaitError::Disconnected)
    );
}

/// Run as a child process by the planner-death tests: connects, streams, then waits to be
/// killed.
#[test]
fn planner_child() {
    let Ok(service) = std::env::var(CHILD_ENV) else {
        return; // only meaningful as the child of the tests below
    };
    let mut client = connect(&service);
    for i in 0..50u64 {
        client.add_node(i, &[0.01 + 0.004 * i as f64, 0.1]).unwrap();
    }
    let n = client.checkpoint().unwrap();
    client.wait_for_report(n, WAIT).unwrap();
    for i in 50..60u64 {
        client.add_node(i, &[0.01 + 0.004 * i as f64, 0.2]).unwrap();
    }
    client.flush().unwrap();
    println!("READY");
    std::thread::sleep(Duration::from_secs(60));
}

fn spawn_planner_child(service: &str) -> std::process::Child {
    let mut child = Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "planner_child",
            "--nocapture",
            "--test-threads=1",
        ])
        .env(CHILD_ENV, service)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .expect("the planner child starts");
    let out = child.stdout.take().unwrap();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(out).lines().map_while(Result::ok) {
            let _ = tx.send(line);
        }
    });
    let start = Instant::now();
    loop {
        let left = WAIT.saturating_sub(start.elapsed());
        match rx.recv_timeout(left) {
            Ok(line) if line.contains("READY") => break,
            Ok(_) => continue,
            Err(_) => panic!("the planner child never got ready"),
        }
    }
    child
}

fn json_lines(
    sidecar: &SidecarProcess,
    until: impl Fn(&serde_json::Value) -> bool,
) -> Vec<serde_json::Value> {
    let start = Instant::now();
    let mut lines = Vec::new();
    while start.elapsed() < WAIT {
        if let Ok(line) = sidecar.lines.recv_timeout(Duration::from_millis(100)) {
            let value: serde_json::Value = serde_json::from_str(&line).expect("a JSON line");
            let done = until(&value);
            lines.push(value);
            if done {
                return lines;
            }
        }
    }
    panic!("the sidecar did not print the line waited for; got {lines:?}");
}

#[test]
fn killed_planner_is_noticed_and_the_once_sidecar_exits_after_a_final_report() {
    let service = unique_service("kill-planner-once");
    let mut sidecar = SidecarProcess::spawn(&service, &["--once"]);
    let mut planner = spawn_planner_child(&service);
    planner.kill().unwrap(); // SIGKILL
    let _ = planner.wait();
    let lines = json_lines(&sidecar, |v| v["kind"] == "final");
    let last = lines.last().unwrap();
    assert_eq!(
        (last["nodes"].as_u64(), last["checkpoint"].as_u64()),
        (Some(60), Some(2))
    );
    let status = sidecar.wait_exit(WAIT).expect("the sidecar exits");
    assert!(status.success(), "{status:?}");
    // Every line: the process is gone, so its reader ends at the end of the stream.
    let stderr: Vec<String> = sidecar.stderr.iter().collect();
    assert!(
        stderr.iter().any(|l| l.contains("the planner died")),
        "{stderr:?}"
    );
}

#[test]
fn sidecar_serves_a_new_planner_after_one_dies() {
    let service = unique_service("kill-planner-again");
    let sidecar = SidecarProcess::spawn(&service, &[]);
    let mut planner = spawn_planner_child(&service);
    planner.kill().unwrap();
    let _ = planner.wait();
    json_lines(&sidecar, |v| v["kind"] == "final");
    let mut client = connect(&service);
    client.add_node(7, &[0.5, 0.5]).unwrap();
    let n = client.checkpoint().unwrap();
    let r = client.wait_for_report(n, WAIT).unwrap();
    // A fresh monitor: only this planner's node.
    assert_eq!((r.report.checkpoint, r.report.figures.nodes), (1, 1));
}

type Ipc = ipc::Service;

/// Sends malformed messages with raw iceoryx2 ports, opened with the documented QoS.
#[test]
fn malformed_messages_are_counted_never_fatal() {
    let service = unique_service("malformed");
    let _sidecar = SidecarProcess::spawn(&service, &["--once"]);
    let node = NodeBuilder::new()
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<Ipc>()
        .unwrap();
    let RawServices {
        hello,
        nodes,
        control,
        report,
        answer,
        ..
    } = RawServices::open(&node, &service);
    let answers = answer
        .subscriber_builder()
        .buffer_size(roadmap_monitor::ipc::ANSWER_BUFFER)
        .create()
        .unwrap();
    let hello_pub = hello
        .publisher_builder()
        .initial_max_slice_len(1)
        .create()
        .unwrap();
    let nodes_pub = nodes
        .publisher_builder()
        .initial_max_slice_len(8)
        .create()
        .unwrap();
    let control_pub = control.publisher_builder().create().unwrap();
    let reports = report
        .subscriber_builder()
        .buffer_size(roadmap_monitor::ipc::REPORT_BUFFER)
        .create()
        .unwrap();
    let session = 4242;
    let id = node.id().value();
    let header = Hello {
        session,
        scene_fingerprint: 0,
        planner_node_high: (id >> 64) as u64,
        planner_node_low: id as u64,
        protocol_version: PROTOCOL_VERSION,
        dimension: 2,
        witness_count: 0,
        flags: 0,
    };
    let start = Instant::now();
    loop {
        let mut s = hello_pub.loan_slice_uninit(0).unwrap();
        *s.user_header_mut() = header;
        if s.write_from_fn(|_| WitnessRecord::new(&[]).unwrap())
            .send()
            .unwrap()
            > 0
        {
            break;
        }
        assert!(start.elapsed() < WAIT, "no sidecar");
        std::thread::sleep(Duration::from_millis(5));
    }
    let wait_report = |kind: u32| -> ReportRecord {
        let start = Instant::now();
        let from = if kind == REPORT_ACCEPTED {
            &answers
        } else {
            &reports
        };
        loop {
            while let Some(s) = from.receive().unwrap() {
                if s.payload().session == session && s.payload().kind == kind {
                    return *s.payload();
                }
            }
            assert!(start.elapsed() < WAIT, "no report of kind {kind}");
            std::thread::sleep(Duration::from_millis(2));
        }
    };
    wait_report(REPORT_ACCEPTED);
    // 2-D session: an added node is 3 words (id, x, y), a removed one 1 word (id).
    let node = |id: u64, q: [f64; 2]| {
        let mut words = Vec::new();
        NodeWord::push_node(&mut words, id, &q);
        words
    };
    let good = node(1, [0.1, 0.1]);
    let good_and_nan = [good.clone(), node(3, [f64::NAN, 0.2])].concat();
    let send = |seq: u64, session: u64, kind: u32, count: u32, words: &[NodeWord]| {
        let mut s = nodes_pub.loan_slice_uninit(words.len()).unwrap();
        *s.user_header_mut() = BatchHeader {
            session,
            sequence: seq,
            kind,
            count,
        };
        assert_eq!(s.write_from_slice(words).send().unwrap(), 1);
    };
    send(0, session, BATCH_ADD, 2, &good_and_nan); // 1 bad node
    send(1, session, BATCH_ADD, 9, &good); // count out of range
    send(2, session, BATCH_ADD, 1, &good[..2]); // slice not count * (1 + d) words
    send(3, session, 77, 1, &good); // unknown kind
    send(4, session + 1, BATCH_ADD, 1, &good); // another session
    send(4, session, BATCH_ADD, 0, &[]); // empty: fine
    send(5, session, BATCH_REMOVE, 1, &good); // a removal is ids only, not 1 + d words
    send(6, session, BATCH_REMOVE, 1, &[NodeWord::id(99)]); // well formed, unknown node
    control_pub
        .send_copy(ControlRecord {
            session,
            sequence: 7,
            number: 1,
            kind: CONTROL_CHECKPOINT,
            reserved: 0,
        })
        .unwrap();
    let r = wait_report(REPORT_CHECKPOINT);
    assert_eq!(r.numbers.figures.nodes, 1);
    assert_eq!(
        (r.rejected_nodes, r.rejected_removals, r.rejected_messages),
        (1, 1, 5),
        "{}",
        r.message_text()
    );
    // A control record of unknown kind, then a sequence gap, then a checkpoint.
    control_pub
        .send_copy(ControlRecord {
            session,
            sequence: 8,
            number: 0,
            kind: 99,
            reserved: 0,
        })
        .unwrap();
    control_pub
        .send_copy(ControlRecord {
            session,
            sequence: 12,
            number: 2,
            kind: CONTROL_CHECKPOINT,
            reserved: 0,
        })
        .unwrap();
    let r = wait_report(REPORT_CHECKPOINT);
    assert_eq!(r.numbers.checkpoint, 2);
    assert_eq!(r.rejected_messages, 7, "{}", r.message_text());
}

fn signal(pid: u32, name: &str) {
    let status = Command::new("kill")
        .args([name, &pid.to_string()])
        .status()
        .unwrap();
    assert!(status.success());
}

/// A stopped sidecar fills up: the `try_` forms say `Full`, the plain forms wait, and once
/// it runs again every node arrives (back-pressure, nothing dropped).
#[test]
fn a_stalled_sidecar_pushes_back_and_loses_nothing() {
    let service = unique_service("stall");
    let sidecar = SidecarProcess::spawn(&service, &["--once"]);
    let mut client = connect(&service);
    let pid = sidecar.child.id();
    signal(pid, "-STOP");
    let mut taken = 0u64;
    let full = loop {
        match client.try_add_node(taken, &[0.5, 0.5]) {
            Ok(()) => taken += 1,
            Err(e) => break e,
        }
        assert!(taken < 1_000_000, "the sidecar's buffers never filled");
    };
    assert_eq!(full, SendError::Full);
    let resume = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(300));
        signal(pid, "-CONT");
    });
    let n = client.checkpoint().unwrap(); // waits until the sidecar has room again
    let report = client.wait_for_report(n, WAIT).unwrap();
    resume.join().unwrap();
    assert_eq!(report.report.figures.nodes, taken);
    // All at one configuration, yet distinct ids: nothing refused.
    assert_eq!(report.rejected.total(), 0);
}

#[test]
fn a_sidecar_restarted_after_sigkill_takes_over_the_name() {
    let service = unique_service("restart");
    let mut first = SidecarProcess::spawn(&service, &[]);
    drop(connect(&service));
    first.kill(); // SIGKILL: its ports stay behind until cleaned up
    let _second = SidecarProcess::spawn(&service, &["--once"]);
    let mut client = connect(&service);
    client.add_node(1, &[0.5, 0.5]).unwrap();
    let n = client.checkpoint().unwrap();
    assert_eq!(
        client
            .wait_for_report(n, WAIT)
            .unwrap()
            .report
            .figures
            .nodes,
        1
    );
}

/// `sidecar --record FILE` killed with SIGKILL mid-run keeps every checkpoint it had
/// flushed: the log read back replays to the same reports the sidecar published.
#[test]
fn a_recording_sidecar_killed_mid_run_keeps_every_flushed_checkpoint() {
    let service = unique_service("record-kill");
    let dir = std::env::temp_dir().join(format!("rm-record-{service}"));
    std::fs::create_dir_all(&dir).unwrap();
    let log = dir.join("run.rmlog");
    let log_arg = log.to_str().unwrap().to_string();
    let mut sidecar = SidecarProcess::spawn(&service, &["--record", &log_arg]);
    let mut client = connect(&service);
    let mut published = Vec::new();
    let mut id = 0u64;
    for step in 0..4u64 {
        for _ in 0..25 {
            let q = [0.02 + 0.0095 * (id % 100) as f64, 0.05 + 0.2 * step as f64];
            client.add_node(id, &q).unwrap();
            if !id.is_multiple_of(25) {
                client.add_edge(id - 1, id).unwrap();
            }
            id += 1;
        }
        let n = client.checkpoint().unwrap();
        published.push(client.wait_for_report(n, WAIT).unwrap());
    }
    // More events after the last checkpoint, not flushed as a checkpoint: may be lost.
    for extra in 0..10 {
        client.add_node(id + extra, &[0.9, 0.95]).unwrap();
    }
    client.flush().unwrap();
    sidecar.kill(); // SIGKILL
    let read = roadmap_monitor::log::LogReader::open(&log)
        .unwrap()
        .read_all();
    let checkpoints = read
        .events
        .iter()
        .filter(|e| **e == roadmap_monitor::Event::Checkpoint)
        .count();
    assert!(
        checkpoints >= published.len(),
        "{checkpoints} checkpoints in the log, {} published",
        published.len()
    );
    // Replaying the log gives the figures the sidecar published.
    let scene = roadmap_monitor::catalogue::load_scene("boxes-2d").unwrap();
    let config = read.header.config.clone();
    let mut monitor = roadmap_monitor::Monitor::new(config, scene.space.clone()).unwrap();
    let mut replayed = Vec::new();
    for event in &read.events {
        if let Some(report) = monitor.apply(event).unwrap() {
            replayed.push(report);
        }
    }
    for (sent, again) in published.iter().zip(&replayed) {
        assert_eq!(sent.report.figures, again.figures);
        assert_eq!(
            (sent.report.revealing, sent.report.trapped),
            (again.revealing, again.trapped)
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}
