//! Records a planner-like event stream to a binary log, printing `checkpoint N flushed`
//! after each checkpoint has been written and synced: a process to kill mid-run and check
//! that its log keeps every checkpoint it had flushed.
//!
//! ```text
//! cargo run --example record_stream -- OUT.rmlog [NODES] [CHECKPOINT_EVERY] [PAUSE_MS]
//! ```

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use roadmap_monitor::log::{LogHeader, Recorder, RecorderSink};
use roadmap_monitor::space::BoxesSpace;
use roadmap_monitor::{Event, Monitor, MonitorConfig};
use std::io::Write;
use std::path::Path;
use std::time::Duration;

/// The stream: `nodes` 3-D nodes with random ids, each joined to up to 4 random earlier
/// nodes, a checkpoint every `every` nodes. Deterministic (seed 7), so a reader can
/// compare a log with it.
pub fn stream(nodes: u64, every: u64) -> Vec<Event> {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut ids: Vec<u64> = Vec::new();
    let mut events = Vec::new();
    for i in 0..nodes {
        let id = rng.random_range(0..u64::MAX);
        let q = (0..3).map(|_| rng.random_range(0.0..1.0)).collect();
        events.push(Event::Node { id, q });
        for _ in 0..rng.random_range(0..5u32).min(ids.len() as u32) {
            let b = ids[rng.random_range(0..ids.len())];
            events.push(Event::Edge { a: id, b });
        }
        ids.push(id);
        if (i + 1) % every == 0 {
            events.push(Event::Checkpoint);
        }
    }
    events
}

/// The monitor's config for the stream: 3-D, 20 witnesses.
pub fn config() -> MonitorConfig {
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    MonitorConfig::builder(3)
        .witnesses(
            (0..20)
                .map(|_| (0..3).map(|_| rng.random_range(0.0..1.0)).collect())
                .collect(),
        )
        .build()
        .expect("a valid config")
}

/// Records the stream through a monitor into `out`, printing a line after each flushed
/// checkpoint and pausing `pause` there.
pub fn record(
    out: &Path,
    nodes: u64,
    every: u64,
    pause: Duration,
) -> Result<(), Box<dyn std::error::Error>> {
    let space = BoxesSpace::unit(3);
    let recorder = Recorder::create(out, &LogHeader::new(config()))?.with_batch_bytes(512);
    let mut run = Monitor::new(config(), &space)?.with_sink(RecorderSink::new(recorder, |_| {}));
    let stdout = std::io::stdout();
    for event in stream(nodes, every) {
        if let Some(report) = run.apply(&event)? {
            if let Some(error) = run.sink().failure() {
                return Err(error.to_string().into());
            }
            // The sink has written and synced the checkpoint's record.
            let mut lock = stdout.lock();
            writeln!(lock, "checkpoint {} flushed", report.checkpoint)?;
            lock.flush()?;
            std::thread::sleep(pause);
        }
    }
    let (_, sink) = run.into_parts();
    sink.finish()?.finish()?;
    println!("done");
    Ok(())
}

#[allow(dead_code)]
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(out) = args.first() else {
        eprintln!("usage: record_stream OUT.rmlog [NODES] [CHECKPOINT_EVERY] [PAUSE_MS]");
        std::process::exit(2);
    };
    let number = |i: usize, default: u64| -> u64 {
        args.get(i).and_then(|s| s.parse().ok()).unwrap_or(default)
    };
    record(
        Path::new(out),
        number(1, 20_000),
        number(2, 500).max(1),
        Duration::from_millis(number(3, 10)),
    )
}
