//! The one wire receiver ([`StreamMonitor`]) that the sidecar and the in-process client
//! share: malformed batches and control records are refused whole and leave the monitor as
//! if they had never come; the recorder sink logs exactly the accepted events, so a replay
//! of its log gives the live run's reports.

use roadmap_monitor::client::{
    BATCH_ADD, BATCH_REMOVE, BatchHeader, CONTROL_CHECKPOINT, CONTROL_GOODBYE, Control,
    ControlRecord, EdgeRecord, InProcessClient, MonitorClient, NodeWord, StreamMonitor,
};
use roadmap_monitor::log::{LogHeader, LogReader, Recorder, RecorderSink};
use roadmap_monitor::space::{AlignedBox, BoxesSpace};
use roadmap_monitor::{CheckpointReport, Event, EventRef, Monitor, MonitorConfig};
use std::sync::{Arc, Mutex};
use std::time::Duration;

fn space() -> BoxesSpace {
    BoxesSpace::new(
        vec![0.0, 0.0],
        vec![1.0, 1.0],
        vec![AlignedBox::new(vec![0.45, 0.0], vec![0.55, 0.7])],
    )
    .unwrap()
}

fn config() -> MonitorConfig {
    MonitorConfig::builder(2)
        .sample_witnesses(&space(), 40, 3)
        .build()
        .unwrap()
}

fn header(sequence: u64, kind: u32, count: u32) -> BatchHeader {
    BatchHeader {
        session: 1,
        sequence,
        kind,
        count,
    }
}

fn control(sequence: u64, kind: u32) -> ControlRecord {
    ControlRecord {
        session: 1,
        sequence,
        number: sequence,
        kind,
        reserved: 0,
    }
}

/// A small grid of nodes and the edges between horizontal neighbours.
fn grid() -> (Vec<(u64, [f64; 2])>, Vec<EdgeRecord>) {
    let mut nodes = Vec::new();
    let mut edges = Vec::new();
    for i in 0..6u64 {
        for j in 0..6u64 {
            let id = i * 6 + j;
            nodes.push((id, [0.05 + 0.18 * i as f64, 0.05 + 0.18 * j as f64]));
            if i > 0 {
                edges.push(EdgeRecord { a: id, b: id - 6 });
            }
        }
    }
    (nodes, edges)
}

#[test]
fn malformed_messages_are_refused_whole_and_change_nothing() {
    let (nodes, edges) = grid();
    let mut words = Vec::new();
    for (id, q) in &nodes {
        NodeWord::push_node(&mut words, *id, q);
    }
    let node_header = header(0, BATCH_ADD, nodes.len() as u32);

    let mut clean = StreamMonitor::new(Monitor::new(config(), space()).unwrap());
    clean.accept_node_batch(&node_header, &words);
    clean.accept_edge_batch(&header(1, BATCH_ADD, edges.len() as u32), &edges);
    clean.accept_edge_batch(&header(2, BATCH_REMOVE, 1), &edges[..1]);
    let Control::Checkpoint(want) = clean.accept_control(&control(3, CONTROL_CHECKPOINT)) else {
        panic!("a checkpoint record makes a checkpoint");
    };

    let mut noisy = StreamMonitor::new(Monitor::new(config(), space()).unwrap());
    noisy.accept_node_batch(&node_header, &words);
    // Count above, count below, and an unknown kind: each refused as one message.
    noisy.accept_edge_batch(&header(1, BATCH_ADD, edges.len() as u32 + 1), &edges);
    noisy.accept_edge_batch(&header(1, BATCH_ADD, 1), &edges);
    noisy.accept_edge_batch(&header(1, 7, edges.len() as u32), &edges);
    noisy.accept_edge_batch(&header(1, BATCH_ADD, edges.len() as u32), &edges);
    noisy.accept_edge_batch(&header(2, BATCH_REMOVE, 1), &edges[..1]);
    // An unknown control kind is neither a checkpoint nor a goodbye.
    assert_eq!(noisy.accept_control(&control(3, 0)), Control::Refused);
    assert_eq!(noisy.accept_control(&control(3, 99)), Control::Refused);
    assert_eq!(
        noisy.accept_control(&control(3, CONTROL_GOODBYE)),
        Control::Goodbye
    );
    let Control::Checkpoint(got) = noisy.accept_control(&control(3, CONTROL_CHECKPOINT)) else {
        panic!("a checkpoint record makes a checkpoint");
    };

    assert_eq!(got.report, want.report);
    assert_eq!(got.accepted_events, want.accepted_events);
    assert_eq!(got.rejected.messages, 5);
    assert_eq!(want.rejected.total(), 0);
    assert!(
        got.last_rejection
            .as_deref()
            .is_some_and(|r| r.contains("unknown kind 99"))
    );
    assert_eq!(want.report.figures.nodes, nodes.len() as u64);
    assert_eq!(want.report.figures.edges, edges.len() as u64 - 1);
}

#[derive(Clone, Default)]
struct SharedBytes(Arc<Mutex<Vec<u8>>>);

impl std::io::Write for SharedBytes {
    fn write(&mut self, bytes: &[u8]) -> std::io::Result<usize> {
        self.0.lock().unwrap().extend_from_slice(bytes);
        Ok(bytes.len())
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

#[test]
fn the_recorder_sink_logs_what_the_in_process_client_applied() {
    let (nodes, edges) = grid();
    let bytes = SharedBytes::default();
    let recorder = Recorder::new(bytes.clone(), &LogHeader::new(config())).unwrap();
    let sink = RecorderSink::new(recorder, |e| panic!("recording failed: {e}"));
    let monitor = Monitor::new(config(), space()).unwrap();
    let mut client = InProcessClient::spawn_with_sink(monitor, Default::default(), Box::new(sink));
    let mut live: Vec<CheckpointReport> = Vec::new();
    for (chunk, (node_chunk, edge_chunk)) in nodes.chunks(9).zip(edges.chunks(8)).enumerate() {
        for (id, q) in node_chunk {
            client.add_node(*id, q).unwrap();
        }
        client.add_node(node_chunk[0].0, &[0.5, 0.5]).unwrap(); // a duplicate: refused
        client.add_node(1000, &[0.5, f64::NAN]).unwrap(); // not finite: refused
        for e in edge_chunk {
            client.add_edge(e.a, e.b).unwrap();
        }
        if chunk == 2 {
            client
                .remove_edge(edge_chunk[0].a, edge_chunk[0].b)
                .unwrap();
            client.remove_node(node_chunk[1].0).unwrap();
        }
        let number = client.checkpoint().unwrap();
        let report = client
            .wait_for_report(number, Duration::from_secs(30))
            .unwrap();
        assert!(report.rejected.nodes >= 2 * (chunk as u64 + 1));
        live.push(report.report);
    }
    client.close().expect("the monitor thread ends");

    let log = LogReader::new(&bytes.0.lock().unwrap()[..])
        .unwrap()
        .read_all();
    assert!(log.stop.is_none(), "{:?}", log.stop);
    assert!(
        log.events
            .iter()
            .all(|e| !matches!(e, Event::Node { id: 1000, .. }))
    );
    let mut replay = Monitor::new(log.header.config.clone(), space()).unwrap();
    let replayed: Vec<CheckpointReport> = log
        .events
        .iter()
        .filter_map(|e| replay.apply(e).expect("a logged event was accepted"))
        .collect();
    assert_eq!(replayed, live);

    let mut direct = Monitor::new(config(), space()).unwrap();
    let by_ref: Vec<CheckpointReport> = log
        .events
        .iter()
        .filter_map(|e| direct.apply_ref(EventRef::from_event(e)).unwrap())
        .collect();
    assert_eq!(by_ref, live);
}
