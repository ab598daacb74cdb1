//! Recording and replaying runs: the binary event log, and event files of either kind.
//!
//! A run recorded with a [`Recorder`] (or a [`RecordingMonitor`], which records what it
//! is given) can be replayed, cut at any byte by a crash, and every whole record still
//! reads back; a corrupted record is an error naming its byte offset and the records
//! before it stand. The format is in `docs/log-format.md`: a versioned header holding the
//! monitor's config and witnesses, then framed records (length, CRC32, bincode 2
//! payload of one or more events).
//!
//! [`open_events`] reads docs/metrics.md §5 JSON lines, the binary log and MCAP
//! recordings alike, telling them apart by their first bytes.
//!
//! With the `mcap` feature (on by default), an [`McapRecorder`] records a run as an MCAP
//! file that Foxglove, Rerun and the `mcap` libraries open: the event stream, one JSON
//! message per checkpoint report, and the settings as metadata. [`RecordingMonitor`] and
//! [`RecorderSink`] record through either recorder ([`EventRecorder`]).
//!
//! [`Snapshot`]s of a monitor ([`crate::Monitor::snapshot`], [`crate::Monitor::restore`])
//! let a run stop and resume with exactly the figures it would have had.
//!
//! The core stays free of I/O: this module only wraps it.
//!
//! ```
//! use roadmap_monitor::{log::{LogHeader, LogReader, Recorder, RecordingMonitor}, space::BoxesSpace, Monitor, MonitorConfig};
//!
//! let config = MonitorConfig::builder(2).witnesses(vec![vec![0.5, 0.5]]).build()?;
//! let recorder = Recorder::new(Vec::new(), &LogHeader::new(config.clone()))?;
//! let mut run = RecordingMonitor::new(Monitor::new(config, BoxesSpace::unit(2))?, recorder);
//! run.add_node(0, &[0.4, 0.4])?;
//! let live = run.checkpoint()?;
//! let (_, recorder) = run.into_parts();
//! let bytes = recorder.finish()?;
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

mod format;
#[cfg(feature = "mcap")]
mod mcap_reader;
#[cfg(feature = "mcap")]
mod mcap_writer;
mod reader;
mod snapshot_file;
mod source;
mod writer;

pub use crate::monitor::{SNAPSHOT_MAGIC, SNAPSHOT_VERSION, Snapshot, SnapshotError};
pub use format::{LOG_MAGIC, LOG_VERSION, LogHeader, MAX_HEADER_BYTES, MAX_RECORD_BYTES};
#[cfg(feature = "mcap")]
pub use mcap_reader::{McapReadError, McapReader};
#[cfg(feature = "mcap")]
pub use mcap_writer::{
    CHECKPOINTS_SCHEMA, CHECKPOINTS_TOPIC, EVENTS_ENCODING, EVENTS_SCHEMA, EVENTS_TOPIC,
    HEADER_METADATA, MCAP_MAGIC, McapRecorder,
};
pub use reader::{LogError, LogReader, ReadLog};
pub use source::{EventFormat, EventPosition, EventSource, EventsError, open_events};
pub use writer::{
    AppendError, DEFAULT_BATCH_BYTES, EventRecorder, RecordError, Recorder, RecorderSink,
    RecordingError, RecordingMonitor, SyncFile,
};
