//! What recording costs: the monitor's bookkeeping run with and without a binary event
//! log (`bench_record` prints this measurement, `bench_monitor` includes it).
//!
//! The run: `nodes` 7-D nodes with random u64 ids, each with 10 edges to random earlier
//! nodes, no witnesses, a checkpoint every 100,000 nodes. It is timed three ways, side by
//! side, each repeated and the fastest kept: without recording; recording to a file that
//! is synced to disk at every checkpoint (`Recorder::create`, the default); recording to
//! a file that is only written to the OS (no sync). `record_overhead` is the synced time
//! over the time without (the target is <= 1.3); `mcap_record_overhead` the same for an
//! MCAP recording synced at every checkpoint (`McapRecorder::create`), timed in the same
//! rounds (target <= 1.3 too).

use super::node_id;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
#[cfg(feature = "mcap")]
use roadmap_monitor::log::McapRecorder;
use roadmap_monitor::log::{EventRecorder, LogHeader, Recorder, RecorderSink};
use roadmap_monitor::space::BoxesSpace;
use roadmap_monitor::{Monitor, MonitorConfig};
use std::io::Write;
use std::time::Instant;

const EDGES: usize = 10;
const CHECKPOINT_EVERY: u64 = 100_000;

/// The planner's side of the run: what to add next, identical for every variant.
fn drive(nodes: u64, mut add: impl FnMut(u64, &[f64], &[u64]), mut checkpoint: impl FnMut()) {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut q = [0.0f64; 7];
    let mut others = [0u64; EDGES];
    for i in 0..nodes {
        for x in q.iter_mut() {
            *x = rng.random_range(0.0..1.0);
        }
        let edges = if i == 0 {
            &others[..0]
        } else {
            for o in others.iter_mut() {
                *o = node_id(rng.random_range(0..i));
            }
            &others[..]
        };
        add(node_id(i), &q, edges);
        if (i + 1) % CHECKPOINT_EVERY == 0 {
            checkpoint();
        }
    }
}

fn without(space: &BoxesSpace, config: &MonitorConfig, nodes: u64) -> f64 {
    let start = Instant::now();
    let monitor = std::cell::RefCell::new(Monitor::new(config.clone(), space).unwrap());
    drive(
        nodes,
        |id, q, edges| {
            let mut m = monitor.borrow_mut();
            m.add_node(id, q).unwrap();
            if !edges.is_empty() {
                m.add_edges(id, edges).unwrap();
            }
        },
        || {
            monitor.borrow_mut().checkpoint();
        },
    );
    std::hint::black_box(monitor.borrow().components());
    start.elapsed().as_secs_f64()
}

/// The run recorded into `recorder`; `finish` closes the recording (inside the timing)
/// and says how many bytes it holds.
fn with<R: EventRecorder + Send>(
    space: &BoxesSpace,
    config: &MonitorConfig,
    nodes: u64,
    recorder: R,
    finish: impl FnOnce(R) -> u64,
) -> (f64, u64) {
    let start = Instant::now();
    let run = std::cell::RefCell::new(
        Monitor::new(config.clone(), space)
            .unwrap()
            .with_sink(RecorderSink::new(recorder, |e| panic!("{e}"))),
    );
    drive(
        nodes,
        |id, q, edges| {
            let mut r = run.borrow_mut();
            r.add_node(id, q).unwrap();
            if !edges.is_empty() {
                r.add_edges(id, edges).unwrap();
            }
        },
        || {
            run.borrow_mut().checkpoint();
        },
    );
    let (monitor, sink) = run.into_inner().into_parts();
    std::hint::black_box(monitor.components());
    let bytes = finish(sink.finish().unwrap());
    (start.elapsed().as_secs_f64(), bytes)
}

/// Closes a binary log: its bytes.
fn finish_binary<W: Write>(recorder: Recorder<W>) -> u64 {
    let bytes = recorder.bytes_written();
    recorder.finish().unwrap();
    bytes
}

/// The recording measurement on `nodes` nodes, the fastest of `repeat` runs of each
/// variant: one JSON object (bench_monitor reports it too).
pub fn measure(nodes: u64, repeat: u64) -> serde_json::Value {
    let space = BoxesSpace::unit(7);
    let config = MonitorConfig::builder(7).build().unwrap();
    let path = std::env::temp_dir().join(format!("bench_record-{}.rmlog", std::process::id()));
    let mcap_path = path.with_extension("mcap");
    let header = LogHeader::new(config.clone());

    let (mut plain, mut synced, mut flushed) = (f64::MAX, f64::MAX, f64::MAX);
    // Without the `mcap` feature these stay as they are and the MCAP fields are null.
    #[cfg_attr(not(feature = "mcap"), allow(unused_mut))]
    let (mut mcap_synced, mut mcap_bytes) = (f64::MAX, 0);
    let mut log_bytes = 0;
    // The variants interleaved, so that a drift of the machine's speed touches all.
    for _ in 0..repeat {
        plain = plain.min(without(&space, &config, nodes));
        let (t, bytes) = with(
            &space,
            &config,
            nodes,
            Recorder::create(&path, &header).unwrap(),
            finish_binary,
        );
        synced = synced.min(t);
        log_bytes = bytes;
        #[cfg(feature = "mcap")]
        {
            let (t, _) = with(
                &space,
                &config,
                nodes,
                McapRecorder::create(&mcap_path, &header).unwrap(),
                |r| {
                    r.finish().unwrap();
                    std::fs::metadata(&mcap_path).unwrap().len()
                },
            );
            mcap_synced = mcap_synced.min(t);
            mcap_bytes = std::fs::metadata(&mcap_path).unwrap().len();
        }
        let file = std::fs::File::create(&path).unwrap();
        let (t, _) = with(
            &space,
            &config,
            nodes,
            Recorder::new(file, &header).unwrap(),
            finish_binary,
        );
        flushed = flushed.min(t);
    }
    let _ = std::fs::remove_file(&path);
    let _ = std::fs::remove_file(&mcap_path);
    let events = nodes + nodes.saturating_sub(1) * EDGES as u64 + nodes / CHECKPOINT_EVERY;
    serde_json::json!({
        "nodes": nodes,
        "dimension": 7,
        "edges_per_node": EDGES,
        "checkpoint_every": CHECKPOINT_EVERY,
        "repeat": repeat,
        "seconds_without": plain,
        "seconds_with_record_synced": synced,
        "seconds_with_record_unsynced": flushed,
        "record_overhead": synced / plain,
        "record_overhead_unsynced": flushed / plain,
        "log_bytes": log_bytes,
        "bytes_per_event": log_bytes as f64 / events as f64,
        "target_record_overhead": 1.3,
        // The same run recorded as MCAP (synced at every checkpoint, like the binary log).
        "seconds_with_mcap_synced": if mcap_bytes > 0 { serde_json::json!(mcap_synced) } else { serde_json::Value::Null },
        "mcap_record_overhead": if mcap_bytes > 0 { serde_json::json!(mcap_synced / plain) } else { serde_json::Value::Null },
        "mcap_bytes": mcap_bytes,
        "mcap_bytes_per_event": mcap_bytes as f64 / events as f64,
    })
}
