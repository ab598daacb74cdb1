//! Recording and replaying runs: the binary event log, MCAP recordings, snapshots, and
//! event files of any kind.
//!
//! A run is recorded by giving its monitor a [`RecorderSink`] around a recorder
//! ([`EventRecorder`]): a binary [`Recorder`] or, with the `mcap` feature (on by default),
//! an [`McapRecorder`], whose file Foxglove, Rerun and the `mcap` libraries open (the
//! event stream, one JSON message per checkpoint report, and the settings as metadata).
//! The sidecar and the in-process client record through the same sink.
//!
//! A binary log holds a versioned header (the monitor's config and witnesses), then framed
//! records (length, CRC32, bincode 2 payload of one or more events); `docs/log-format.md`
//! gives the bytes. Cut at any byte by a crash, every whole record still reads back; a
//! corrupted record is an error naming its byte offset, and the records before it stand.
//!
//! [`open_events`] reads JSON-lines event files, binary logs and MCAP recordings alike,
//! telling them apart by their first bytes.
//!
//! [`Snapshot`]s of a monitor ([`crate::Monitor::snapshot`], [`crate::Monitor::restore`])
//! let a run stop and resume with exactly the figures it would have had.
//!
//! The core stays free of I/O: this module only wraps it.
//!
//! ```
//! use roadmap_monitor::{log::{LogHeader, LogReader, Recorder, RecorderSink}, space::BoxesSpace, Monitor, MonitorConfig};
//!
//! let config = MonitorConfig::builder(2).witnesses(vec![vec![0.5, 0.5]]).build()?;
//! let recorder = Recorder::new(Vec::new(), &LogHeader::new(config.clone()))?;
//! let mut run = Monitor::new(config, BoxesSpace::unit(2))?
//!     .with_sink(RecorderSink::new(recorder, |e| eprintln!("recording stopped: {e}")));
//! run.add_node(0, &[0.4, 0.4])?;
//! let live = run.checkpoint();
//! let (_, sink) = run.into_parts();
//! let bytes = sink.finish()?.finish()?;
//!
//! // Replay needs nothing but the log (and the local planner).
//! let log = LogReader::new(&bytes[..])?.read_all();
//! let mut monitor = Monitor::new(log.header.config.clone(), BoxesSpace::unit(2))?;
//! let mut replayed = None;
//! for event in &log.events {
//!     replayed = monitor.apply(event)?.or(replayed);
//! }
//! assert_eq!(replayed, Some(live));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod batch;
mod event_recorder;
mod format;
#[cfg(feature = "mcap")]
mod mcap_reader;
#[cfg(feature = "mcap")]
mod mcap_writer;
mod reader;
mod recorder;
mod snapshot_file;
mod source;
mod sync_file;

pub use crate::monitor::{SNAPSHOT_MAGIC, SNAPSHOT_VERSION, Snapshot, SnapshotError};
pub use event_recorder::{DEFAULT_BATCH_BYTES, EventRecorder, RecordError, RecorderSink};
pub use format::{LOG_MAGIC, LOG_VERSION, LogHeader, MAX_HEADER_BYTES, MAX_RECORD_BYTES};
#[cfg(feature = "mcap")]
pub use mcap_reader::{McapReadError, McapReader};
#[cfg(feature = "mcap")]
pub use mcap_writer::{
    CHECKPOINTS_SCHEMA, CHECKPOINTS_TOPIC, EVENTS_ENCODING, EVENTS_SCHEMA, EVENTS_TOPIC,
    HEADER_METADATA, MCAP_MAGIC, McapRecorder,
};
pub use reader::{LogError, LogReader, ReadLog};
pub use recorder::{AppendError, Recorder};
pub use source::{EventFormat, EventPosition, EventSource, EventsError, open_events};
pub use sync_file::SyncFile;
