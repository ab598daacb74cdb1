//! What every recorder does ([`EventRecorder`]), how it fails ([`RecordError`]), and the
//! one way a monitor records a run: a [`RecorderSink`] as its event sink.

use super::format::MAX_RECORD_BYTES;
use crate::event::{EventRef, EventSink};
use crate::report::CheckpointReport;
use std::fmt;
use std::io;
use std::path::PathBuf;

/// Events are gathered into one record until it holds this many bytes (or a checkpoint
/// comes): large enough that framing and system calls cost nothing per event, small enough
/// that a crash loses little.
pub const DEFAULT_BATCH_BYTES: usize = 64 << 10;

/// What records a run: the binary log's [`Recorder`](super::Recorder) and the MCAP file's
/// [`McapRecorder`](super::McapRecorder) alike. A [`RecorderSink`] on a monitor records
/// through it, so either format records the same calls.
///
/// ```
/// use roadmap_monitor::log::{EventRecorder, LogHeader, LogReader, Recorder};
/// use roadmap_monitor::{EventRef, MonitorConfig};
/// fn two_nodes(r: &mut impl EventRecorder) -> Result<(), roadmap_monitor::log::RecordError> {
///     r.record_node(0, &[0.25])?;
///     r.record_node(1, &[0.75])?;
///     r.record_edges(1, &[0])
/// }
/// let mut r = Recorder::new(Vec::new(), &LogHeader::new(MonitorConfig::builder(1).build()?))?;
/// two_nodes(&mut r)?;
/// assert_eq!(EventRecorder::events(&r), 3);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub trait EventRecorder {
    /// Records `event`. A checkpoint recorded this way carries no report; prefer
    /// [`record_checkpoint`](Self::record_checkpoint). O(size of the event), amortized.
    ///
    /// # Errors
    ///
    /// [`RecordError`] when the sink fails or the event is too large.
    fn record_ref(&mut self, event: EventRef<'_>) -> Result<(), RecordError>;

    /// Records a node event. O(dimension), amortized.
    ///
    /// # Errors
    ///
    /// As [`record_ref`](Self::record_ref).
    fn record_node(&mut self, id: u64, q: &[f64]) -> Result<(), RecordError> {
        self.record_ref(EventRef::Node { id, q })
    }

    /// Records one edge event from `a` to each of `others`. O(`others.len()`), amortized.
    ///
    /// # Errors
    ///
    /// As [`record_ref`](Self::record_ref).
    fn record_edges(&mut self, a: u64, others: &[u64]) -> Result<(), RecordError>;

    /// Records a checkpoint event with the report the monitor gave for it, and flushes
    /// (a recorder that keeps no reports records the event alone). O(report + pending
    /// events).
    ///
    /// # Errors
    ///
    /// As [`record_ref`](Self::record_ref).
    fn record_checkpoint(&mut self, report: &CheckpointReport) -> Result<(), RecordError>;

    /// Writes the pending events and flushes the sink.
    ///
    /// # Errors
    ///
    /// [`RecordError`] when writing or flushing fails.
    fn flush(&mut self) -> Result<(), RecordError>;

    /// Events recorded so far (pending ones included). O(1).
    fn events(&self) -> u64;
}

/// A failed write of the event log.
#[derive(Debug)]
pub enum RecordError {
    /// Creating the log file failed.
    Create {
        /// The file.
        path: PathBuf,
        /// Why.
        source: io::Error,
    },
    /// Writing (or flushing, or syncing) failed at this byte offset of the log.
    Write {
        /// Offset of the record being written.
        offset: u64,
        /// Why.
        source: io::Error,
    },
    /// One event is larger than a record may be ([`MAX_RECORD_BYTES`]): a configuration
    /// of some two million values. It was not recorded.
    TooLarge {
        /// Its encoded size.
        bytes: usize,
    },
    /// The header could not be encoded.
    Header(String),
    /// The MCAP writer failed (an I/O error or a refused record) at this log time.
    Mcap {
        /// The log time (event index) of what was being written.
        log_time: u64,
        /// What the writer said.
        message: String,
    },
}

impl fmt::Display for RecordError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Create { path, source } => {
                write!(
                    f,
                    "{}: cannot create the event log: {source}",
                    path.display()
                )
            }
            Self::Write { offset, source } => {
                write!(f, "event log: write failed at byte {offset}: {source}")
            }
            Self::TooLarge { bytes } => write!(
                f,
                "event log: an event of {bytes} bytes exceeds the record maximum {MAX_RECORD_BYTES}"
            ),
            Self::Header(why) => write!(f, "event log: cannot encode the header: {why}"),
            Self::Mcap { log_time, message } => {
                write!(
                    f,
                    "MCAP recording: write failed at log time {log_time}: {message}"
                )
            }
        }
    }
}

impl std::error::Error for RecordError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Create { source, .. } | Self::Write { source, .. } => Some(source),
            Self::Header(_) | Self::TooLarge { .. } | Self::Mcap { .. } => None,
        }
    }
}

/// An [`EventRecorder`] as an [`EventSink`]: the way to record a run. Give it to a
/// monitor ([`Monitor::with_sink`](crate::Monitor::with_sink)), the in-process client or
/// the sidecar, and every change the monitor accepts, and every checkpoint with its report,
/// is recorded; a refused change is not (it left the monitor unchanged, so a replay of the
/// recording is the same run).
///
/// A write failure stops the recording, never the run: it is passed once to the failure
/// hook and kept ([`failure`](Self::failure)); nothing more is written, so the recording
/// ends with the last whole record before it.
///
/// ```
/// use roadmap_monitor::log::{EventRecorder, LogHeader, LogReader, Recorder, RecorderSink};
/// use roadmap_monitor::{space::BoxesSpace, Event, Monitor, MonitorConfig};
/// let config = MonitorConfig::builder(2).build()?;
/// let recorder = Recorder::new(Vec::new(), &LogHeader::new(config.clone()))?;
/// let mut m = Monitor::new(config, BoxesSpace::unit(2))?
///     .with_sink(RecorderSink::new(recorder, |e| eprintln!("recording stopped: {e}")));
/// m.add_node(0, &[0.1, 0.1])?;
/// m.add_node(1, &[0.2, 0.2])?;
/// m.add_edges(1, &[0])?;
/// assert!(m.add_edge(0, 9).is_err()); // not recorded
/// m.checkpoint();
/// assert_eq!(m.sink().recorder().events(), 4);
/// let (_, sink) = m.into_parts();
/// let log = LogReader::new(&sink.finish()?.finish()?[..])?.read_all();
/// assert_eq!(log.events.len(), 4);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// The same sink records what the in-process client's monitor thread accepts:
///
/// ```
/// use roadmap_monitor::client::{InProcessClient, MonitorClient};
/// use roadmap_monitor::log::{LogHeader, LogReader, Recorder, RecorderSink};
/// use roadmap_monitor::{space::BoxesSpace, Event, Monitor, MonitorConfig};
/// use std::sync::{Arc, Mutex};
///
/// #[derive(Clone, Default)]
/// struct Shared(Arc<Mutex<Vec<u8>>>);
/// impl std::io::Write for Shared {
///     fn write(&mut self, b: &[u8]) -> std::io::Result<usize> { self.0.lock().unwrap().write(b) }
///     fn flush(&mut self) -> std::io::Result<()> { Ok(()) }
/// }
/// let config = MonitorConfig::builder(1).build()?;
/// let bytes = Shared::default();
/// let recorder = Recorder::new(bytes.clone(), &LogHeader::new(config.clone()))?;
/// let sink = RecorderSink::new(recorder, |e| panic!("{e}"));
/// let monitor = Monitor::new(config, BoxesSpace::unit(1))?;
/// let mut client = InProcessClient::spawn_with_sink(monitor, Default::default(), Box::new(sink));
/// client.add_node(0, &[0.5])?;
/// client.add_edge(0, 7)?; // refused by the monitor: not recorded
/// client.checkpoint()?;
/// client.close();
/// let log = LogReader::new(&bytes.0.lock().unwrap()[..])?.read_all();
/// assert_eq!(log.events, vec![Event::Node { id: 0, q: vec![0.5] }, Event::Checkpoint]);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub struct RecorderSink<R: EventRecorder> {
    recorder: R,
    failure: Option<RecordError>,
    on_failure: Box<dyn FnMut(&RecordError) + Send>,
}

impl<R: EventRecorder> fmt::Debug for RecorderSink<R> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("RecorderSink")
            .field("events", &self.recorder.events())
            .field("failure", &self.failure)
            .finish()
    }
}

impl<R: EventRecorder> RecorderSink<R> {
    /// A sink recording into `recorder`; `on_failure` hears the first write failure.
    ///
    /// ```
    /// # use roadmap_monitor::{log::{LogHeader, Recorder, RecorderSink}, MonitorConfig};
    /// let r = Recorder::new(Vec::new(), &LogHeader::new(MonitorConfig::builder(1).build()?))?;
    /// assert!(RecorderSink::new(r, |_| {}).is_recording());
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn new(recorder: R, on_failure: impl FnMut(&RecordError) + Send + 'static) -> Self {
        Self {
            recorder,
            failure: None,
            on_failure: Box::new(on_failure),
        }
    }

    /// Whether it still records (no write has failed). O(1).
    ///
    /// ```
    /// # use roadmap_monitor::{log::{LogHeader, Recorder, RecorderSink}, MonitorConfig};
    /// # let r = Recorder::new(Vec::new(), &LogHeader::new(MonitorConfig::builder(1).build()?))?;
    /// let sink = RecorderSink::new(r, |_| {});
    /// assert!(sink.is_recording());
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn is_recording(&self) -> bool {
        self.failure.is_none()
    }

    /// The write failure that stopped the recording, if one did. O(1).
    ///
    /// ```
    /// # use roadmap_monitor::{log::{LogHeader, Recorder, RecorderSink}, MonitorConfig};
    /// # let r = Recorder::new(Vec::new(), &LogHeader::new(MonitorConfig::builder(1).build()?))?;
    /// assert!(RecorderSink::new(r, |_| {}).failure().is_none());
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn failure(&self) -> Option<&RecordError> {
        self.failure.as_ref()
    }

    /// The recorder. O(1).
    ///
    /// ```
    /// # use roadmap_monitor::{log::{LogHeader, Recorder, RecorderSink}, MonitorConfig};
    /// # let r = Recorder::new(Vec::new(), &LogHeader::new(MonitorConfig::builder(1).build()?))?;
    /// assert_eq!(RecorderSink::new(r, |_| {}).recorder().records(), 0);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn recorder(&self) -> &R {
        &self.recorder
    }

    /// The recorder back, to finish it, when no write failed.
    ///
    /// # Errors
    ///
    /// The [`RecordError`] that stopped the recording (the recorder is then dropped).
    ///
    /// ```
    /// # use roadmap_monitor::{log::{LogHeader, Recorder, RecorderSink}, MonitorConfig};
    /// # let r = Recorder::new(Vec::new(), &LogHeader::new(MonitorConfig::builder(1).build()?))?;
    /// let bytes = RecorderSink::new(r, |_| {}).finish()?.finish()?;
    /// assert!(!bytes.is_empty());
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn finish(self) -> Result<R, RecordError> {
        match self.failure {
            Some(error) => Err(error),
            None => Ok(self.recorder),
        }
    }

    fn record(&mut self, write: impl FnOnce(&mut R) -> Result<(), RecordError>) {
        if self.failure.is_some() {
            return;
        }
        if let Err(error) = write(&mut self.recorder) {
            (self.on_failure)(&error);
            self.failure = Some(error);
        }
    }
}

impl<R: EventRecorder + Send> EventSink for RecorderSink<R> {
    #[inline]
    fn on_event(&mut self, event: EventRef<'_>) {
        // A checkpoint is recorded with its report, which flushes the log.
        if event != EventRef::Checkpoint {
            self.record(|r| r.record_ref(event));
        }
    }

    fn on_checkpoint(&mut self, report: &CheckpointReport) {
        self.record(|r| r.record_checkpoint(report));
    }

    #[inline]
    fn on_edges(&mut self, a: u64, others: &[u64]) {
        self.record(|r| r.record_edges(a, others));
    }
}
