//! One conformance suite, generic over `MonitorClient`, run against the in-process
//! client (a thread) and the sidecar client (a second process over iceoryx2).

mod ipc_common;

use ipc_common::*;
use roadmap_monitor::client::{InProcessClient, InProcessOptions, MonitorClient};
use roadmap_monitor::ipc::{ConnectOptions, SidecarClient};
use roadmap_monitor::{Monitor, MonitorConfig};

/// Reports equal a monitor fed directly, at every checkpoint.
fn equals_direct_monitor<C: MonitorClient>(client: &mut C, seed: u64) {
    let events = prm_stream(300, 30, 0.2, seed);
    let expected = reference_reports(&events, witnesses(40, 5));
    let got = stream_through(client, &events);
    assert_eq!(got.len(), expected.len());
    for (g, e) in got.iter().zip(&expected) {
        assert_eq!(g.report, e.report, "checkpoint {}", e.report.checkpoint);
        assert_eq!(g.rejected.total(), 0);
    }
    assert_eq!(
        client.latest_report().map(|r| r.report),
        expected.last().map(|r| r.report.clone())
    );
    assert_eq!(
        client.converged(),
        expected.last().is_some_and(|r| r.report.converged)
    );
    assert!(!client.is_disconnected());
}

/// Node removals (ids-only batches) interleaved with additions (packed batches) give the
/// reports of a monitor fed directly.
fn removals_equal_direct_monitor<C: MonitorClient>(client: &mut C) {
    let mut events = prm_stream(150, 50, 0.2, 6);
    let added: Vec<(u64, Vec<f64>)> = events
        .iter()
        .filter_map(|e| match e {
            roadmap_monitor::Event::Node { id, q } => Some((*id, q.clone())),
            _ => None,
        })
        .collect();
    for (id, q) in added.iter().step_by(5) {
        events.push(roadmap_monitor::Event::RemoveNode { id: *id });
        // A node at the same (free) place under a new id, so kinds alternate.
        events.push(roadmap_monitor::Event::Node {
            id: id + 100_000,
            q: q.clone(),
        });
    }
    events.push(roadmap_monitor::Event::Checkpoint);
    let expected = reference_reports(&events, witnesses(30, 7));
    let got = stream_through(client, &events);
    assert_eq!(
        got.iter().map(|r| &r.report).collect::<Vec<_>>(),
        expected.iter().map(|r| &r.report).collect::<Vec<_>>()
    );
    assert_eq!(got.last().map(|r| r.rejected.total()), Some(0));
    assert_eq!(got.last().map(|r| r.report.figures.nodes), Some(150));
}

/// Bad records are refused, counted, and leave the roadmap as it was.
fn counts_rejections<C: MonitorClient>(client: &mut C) {
    client.add_node(1, &[0.1, 0.1]).unwrap();
    client.add_node(2, &[0.2, f64::NAN]).unwrap(); // NaN
    client.add_node(1, &[0.3, 0.3]).unwrap(); // duplicate id
    // Node batches are packed by the session's dimension: refused at once, nothing taken.
    assert_eq!(
        client.add_node(3, &[0.3, 0.3, 0.3]),
        Err(roadmap_monitor::client::SendError::WrongDimension {
            id: 3,
            expected: 2,
            got: 3
        })
    );
    client.add_node(4, &[5.0, 0.3]).unwrap(); // out of bounds
    client.add_edge(1, 99).unwrap(); // unknown node
    client.add_edge(1, 1).unwrap(); // self-loop
    client.remove_node(77).unwrap(); // unknown (or unsupported)
    client.add_node(5, &[0.15, 0.1]).unwrap();
    client.add_edge(1, 5).unwrap();
    let n = client.checkpoint().unwrap();
    let r = client.wait_for_report(n, WAIT).unwrap();
    assert_eq!((r.report.figures.nodes, r.report.figures.edges), (2, 1));
    assert_eq!(
        (r.rejected.nodes, r.rejected.edges, r.rejected.removals),
        (3, 2, 1)
    );
    assert!(r.last_rejection.is_some());
    assert_eq!(
        client.add_node(6, &[0.0; 40]),
        Err(roadmap_monitor::client::SendError::TooManyValues { id: 6, got: 40 })
    );
}

/// The `try_` forms take events while there is room.
fn try_forms_take_events<C: MonitorClient>(client: &mut C) {
    client.try_add_node(1, &[0.1, 0.1]).unwrap();
    client.try_add_node(2, &[0.12, 0.1]).unwrap();
    client.try_add_edge(1, 2).unwrap();
    client.try_flush().unwrap();
    let n = loop {
        match client.try_checkpoint() {
            Ok(n) => break n,
            Err(roadmap_monitor::client::SendError::Full) => std::thread::yield_now(),
            Err(e) => panic!("{e}"),
        }
    };
    let r = client.wait_for_report(n, WAIT).unwrap();
    assert_eq!((r.report.figures.nodes, r.report.figures.edges), (2, 1));
}

fn in_process(witness_list: Vec<Vec<f64>>) -> InProcessClient<roadmap_monitor::space::BoxesSpace> {
    let config = MonitorConfig::builder(2)
        .witnesses(witness_list)
        .build()
        .unwrap();
    InProcessClient::spawn(
        Monitor::new(config, scene_space()).unwrap(),
        InProcessOptions::default(),
    )
}

fn sidecar_client(service: &str, witness_list: Vec<Vec<f64>>) -> SidecarClient {
    let scene = roadmap_monitor::catalogue::load_scene("boxes-2d").unwrap();
    let mut options = ConnectOptions::new(2);
    options.scene_fingerprint = scene.fingerprint;
    options.witnesses = witness_list;
    SidecarClient::connect(service, options).expect("connects")
}

#[test]
fn in_process_equals_direct_monitor() {
    equals_direct_monitor(&mut in_process(witnesses(40, 5)), 1);
}

#[test]
fn sidecar_equals_direct_monitor() {
    let service = unique_service("equal");
    let _sidecar = SidecarProcess::spawn(&service, &["--once"]);
    equals_direct_monitor(&mut sidecar_client(&service, witnesses(40, 5)), 1);
}

#[test]
fn in_process_removals_equal_direct_monitor() {
    removals_equal_direct_monitor(&mut in_process(witnesses(30, 7)));
}

#[test]
fn sidecar_removals_equal_direct_monitor() {
    let service = unique_service("removals");
    let _sidecar = SidecarProcess::spawn(&service, &["--once"]);
    removals_equal_direct_monitor(&mut sidecar_client(&service, witnesses(30, 7)));
}

#[test]
fn in_process_counts_rejections() {
    counts_rejections(&mut in_process(Vec::new()));
}

#[test]
fn sidecar_counts_rejections() {
    let service = unique_service("reject");
    let _sidecar = SidecarProcess::spawn(&service, &["--once"]);
    counts_rejections(&mut sidecar_client(&service, Vec::new()));
}

#[test]
fn in_process_try_forms() {
    try_forms_take_events(&mut in_process(Vec::new()));
}

#[test]
fn sidecar_try_forms() {
    let service = unique_service("try");
    let _sidecar = SidecarProcess::spawn(&service, &["--once"]);
    try_forms_take_events(&mut sidecar_client(&service, Vec::new()));
}

#[test]
fn two_sidecars_side_by_side_without_crosstalk() {
    let (a, b) = (unique_service("pair-a"), unique_service("pair-b"));
    let _sa = SidecarProcess::spawn(&a, &["--once"]);
    let _sb = SidecarProcess::spawn(&b, &["--once"]);
    let mut ca = sidecar_client(&a, witnesses(20, 1));
    let mut cb = sidecar_client(&b, witnesses(25, 2));
    let ea = prm_stream(120, 40, 0.2, 3);
    let eb = prm_stream(90, 30, 0.25, 4);
    let ra = stream_through(&mut ca, &ea);
    let rb = stream_through(&mut cb, &eb);
    let xa: Vec<_> = reference_reports(&ea, witnesses(20, 1))
        .into_iter()
        .map(|r| r.report)
        .collect();
    let xb: Vec<_> = reference_reports(&eb, witnesses(25, 2))
        .into_iter()
        .map(|r| r.report)
        .collect();
    assert_eq!(ra.into_iter().map(|r| r.report).collect::<Vec<_>>(), xa);
    assert_eq!(rb.into_iter().map(|r| r.report).collect::<Vec<_>>(), xb);
}

#[test]
fn sidecar_refuses_a_mismatched_dimension_and_scene() {
    let service = unique_service("refuse");
    let _sidecar = SidecarProcess::spawn(&service, &[]);
    match SidecarClient::connect(&service, ConnectOptions::new(3)) {
        Err(roadmap_monitor::ipc::ConnectError::Refused { status, message }) => {
            assert_eq!(status, roadmap_monitor::client::STATUS_DIMENSION_MISMATCH);
            assert!(message.contains("dimension 3"), "{message}");
        }
        other => panic!("expected a refusal, got {:?}", other.err()),
    }
    let mut options = ConnectOptions::new(2);
    options.scene_fingerprint = 12345;
    match SidecarClient::connect(&service, options) {
        Err(roadmap_monitor::ipc::ConnectError::Refused { status, message }) => {
            assert_eq!(status, roadmap_monitor::client::STATUS_SCENE_MISMATCH);
            assert!(message.contains("fingerprint"), "{message}");
        }
        other => panic!("expected a refusal, got {:?}", other.err()),
    }
}

/// A local planner that answers only once the test opens the gate.
struct Gated(std::sync::Arc<(std::sync::Mutex<bool>, std::sync::Condvar)>);

impl roadmap_monitor::Visibility for Gated {
    fn visible(&self, _p: &[f64], _q: &[f64]) -> bool {
        let (lock, open) = &*self.0;
        let mut is_open = lock.lock().unwrap();
        while !*is_open {
            is_open = open.wait(is_open).unwrap();
        }
        true
    }
}

#[test]
fn in_process_checkpoint_never_waits_for_visibility_queries() {
    let gate = std::sync::Arc::new((std::sync::Mutex::new(false), std::sync::Condvar::new()));
    let config = MonitorConfig::builder(2)
        .witnesses(vec![vec![0.5, 0.5]])
        .build()
        .unwrap();
    let monitor = Monitor::new(config, Gated(gate.clone())).unwrap();
    let mut client = InProcessClient::spawn(monitor, InProcessOptions::default());
    client.add_node(1, &[0.1, 0.1]).unwrap();
    // The monitor thread blocks in its first visibility query; the planner does not.
    let n = client.checkpoint().unwrap();
    assert!(client.latest_report().is_none());
    assert!(!client.converged());
    client.add_node(2, &[0.2, 0.2]).unwrap();
    let second = client.checkpoint().unwrap();
    assert!(client.latest_report().is_none());
    *gate.0.lock().unwrap() = true;
    gate.1.notify_all();
    assert_eq!(
        client
            .wait_for_report(n, WAIT)
            .unwrap()
            .report
            .figures
            .witness_connectable,
        1
    );
    assert_eq!(
        client
            .wait_for_report(second, WAIT)
            .unwrap()
            .report
            .figures
            .nodes,
        2
    );
}

#[test]
fn in_process_try_forms_say_full_when_the_queue_is_full() {
    let gate = std::sync::Arc::new((std::sync::Mutex::new(false), std::sync::Condvar::new()));
    let config = MonitorConfig::builder(2)
        .witnesses(vec![vec![0.5, 0.5]])
        .build()
        .unwrap();
    let monitor = Monitor::new(config, Gated(gate.clone())).unwrap();
    let options = InProcessOptions {
        queue_batches: 2,
        batching: roadmap_monitor::client::Batching { nodes: 1, edges: 1 },
    };
    let mut client = InProcessClient::spawn(monitor, options);
    client.add_node(1, &[0.1, 0.1]).unwrap();
    client.checkpoint().unwrap(); // the thread now waits at the gate
    let mut taken = 0;
    let full = loop {
        match client.try_add_node(10 + taken, &[0.3, 0.3]) {
            Ok(()) => taken += 1,
            Err(e) => break e,
        }
        assert!(taken < 100, "the queue never filled");
    };
    assert_eq!(full, roadmap_monitor::client::SendError::Full);
    *gate.0.lock().unwrap() = true;
    gate.1.notify_all();
    let n = client.checkpoint().unwrap(); // the plain form waits for room instead
    assert_eq!(
        client
            .wait_for_report(n, WAIT)
            .unwrap()
            .report
            .figures
            .nodes,
        1 + taken
    );
}

#[test]
fn a_second_sidecar_on_the_same_name_refuses_to_start() {
    let service = unique_service("twice");
    let _first = SidecarProcess::spawn(&service, &[]);
    // The first one is up once it answers a planner.
    drop(sidecar_client(&service, Vec::new()));
    let mut second = SidecarProcess::spawn(&service, &[]);
    let status = second.wait_exit(WAIT).expect("the second sidecar exits");
    assert_eq!(status.code(), Some(1));
    let stderr: Vec<String> = second.stderr.iter().take(1).collect();
    assert!(
        stderr[0].contains("another sidecar already serves"),
        "{stderr:?}"
    );
}
