//! Writing the binary event log.

use super::format::{
    self, FRAME_BYTES, HeaderBody, LOG_MAGIC, LOG_VERSION, LogHeader, MAX_RECORD_BYTES, TAG_EDGE,
    encode_edges_from, encode_event, encode_node, encode_pair,
};
use super::reader::{LogError, LogReader, ReadLog};
use crate::Monitor;
use crate::config::PortableConfig;
use crate::error::{AddEdgeError, AddNodeError, EventError};
use crate::event::{Event, EventRef, EventSink};
use crate::report::CheckpointReport;
use crate::visibility::Visibility;
use std::fmt;
use std::fs::File;
use std::io::{self, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

/// Events are gathered into one record until it holds this many bytes (or a checkpoint
/// comes): large enough that framing and system calls cost nothing per event, small enough
/// that a crash loses little.
pub const DEFAULT_BATCH_BYTES: usize = 64 << 10;

/// What records a run: the binary log's [`Recorder`] and the MCAP file's
/// [`McapRecorder`](super::McapRecorder) alike. [`RecordingMonitor`] and [`RecorderSink`]
/// record through it, so either format records the same calls.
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

/// A file whose [`flush`](Write::flush) also asks the operating system to put the data on
/// the disk (`File::sync_data`): what a [`Recorder`] does at each checkpoint then survives
/// a power cut, not only a crash of the process.
///
/// ```
/// use std::io::Write;
/// let path = std::env::temp_dir().join("roadmap-monitor-doc-syncfile.bin");
/// let mut file = roadmap_monitor::log::SyncFile::new(std::fs::File::create(&path)?);
/// file.write_all(b"x")?;
/// file.flush()?; // written and synced
/// # std::fs::remove_file(&path)?;
/// # Ok::<(), std::io::Error>(())
/// ```
///
/// On Linux it also starts the disk write of every 8 MiB as soon as they are written
/// (`sync_file_range(SYNC_FILE_RANGE_WRITE)`, which does not wait), so that the sync at a
/// checkpoint finds little left to write and the disk works while the planner does.
#[derive(Debug)]
pub struct SyncFile {
    file: File,
    /// Offset up to which writeback has been started, and bytes written since.
    started: u64,
    pending: u64,
}

/// Bytes after which a [`SyncFile`] starts their writeback.
const WRITEBACK_BYTES: u64 = 8 << 20;

impl SyncFile {
    /// Wraps `file`.
    ///
    /// ```
    /// # let path = std::env::temp_dir().join("roadmap-monitor-doc-syncfile2.bin");
    /// let f = roadmap_monitor::log::SyncFile::new(std::fs::File::create(&path)?);
    /// # drop(f); std::fs::remove_file(&path)?;
    /// # Ok::<(), std::io::Error>(())
    /// ```
    pub fn new(file: File) -> Self {
        let started = file.metadata().map_or(0, |m| m.len());
        Self {
            file,
            started,
            pending: 0,
        }
    }

    /// The file.
    ///
    /// ```
    /// # let path = std::env::temp_dir().join("roadmap-monitor-doc-syncfile3.bin");
    /// let f = roadmap_monitor::log::SyncFile::new(std::fs::File::create(&path)?);
    /// assert_eq!(f.file().metadata()?.len(), 0);
    /// # std::fs::remove_file(&path)?;
    /// # Ok::<(), std::io::Error>(())
    /// ```
    pub fn file(&self) -> &File {
        &self.file
    }

    /// Starts (without waiting) the disk write of what was written since the last start.
    fn start_writeback(&mut self) {
        #[cfg(target_os = "linux")]
        {
            use std::os::fd::AsRawFd;
            // SAFETY: a plain system call on a file descriptor this struct owns; it only
            // schedules writeback of the file's own pages and touches no memory of ours.
            unsafe {
                libc::sync_file_range(
                    self.file.as_raw_fd(),
                    self.started as libc::off64_t,
                    self.pending as libc::off64_t,
                    libc::SYNC_FILE_RANGE_WRITE,
                );
            }
        }
        self.started += self.pending;
        self.pending = 0;
    }
}

/// Seeking moves in the file (the MCAP writer asks for its position).
impl Seek for SyncFile {
    fn seek(&mut self, position: SeekFrom) -> io::Result<u64> {
        self.file.seek(position)
    }
}

impl Write for SyncFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let written = self.file.write(buf)?;
        self.pending += written as u64;
        if self.pending >= WRITEBACK_BYTES {
            self.start_writeback();
        }
        Ok(written)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.file.sync_data()?;
        self.started += self.pending;
        self.pending = 0;
        Ok(())
    }
}

/// Writes a binary event log (docs/log-format.md) to any [`Write`]: the header at once,
/// then events gathered into CRC-checked records.
///
/// A record is written when it reaches the batch size or at a checkpoint event; at a
/// checkpoint the sink is also flushed (for a [`SyncFile`], synced to disk). So a process
/// killed at any moment leaves a log whose every checkpoint that was flushed reads back
/// whole. Cost per event: a few bytes appended to a buffer (no allocation once the buffer
/// has grown); per record one `write_all` and a CRC32 over the payload.
///
/// The recorder does no I/O between records; [`flush`](Self::flush) writes the pending
/// events as a record at once. Dropping a recorder writes its pending events too (errors
/// are then lost: call `finish` to see them).
///
/// ```
/// use roadmap_monitor::{log::{LogHeader, LogReader, Recorder}, Event, MonitorConfig};
/// let header = LogHeader::new(MonitorConfig::builder(1).build()?);
/// let mut recorder = Recorder::new(Vec::new(), &header)?;
/// recorder.record(&Event::Node { id: 0, q: vec![0.5] })?;
/// recorder.record(&Event::Checkpoint)?; // a record, flushed
/// let bytes = recorder.finish()?;
/// let log = LogReader::new(&bytes[..])?.read_all();
/// assert_eq!(log.events, vec![Event::Node { id: 0, q: vec![0.5] }, Event::Checkpoint]);
/// assert!(log.stop.is_none());
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug)]
pub struct Recorder<W: Write> {
    sink: Option<W>,
    /// The record being filled: the frame's 8 bytes, then the payload.
    buffer: Vec<u8>,
    batch_bytes: usize,
    /// Bytes written to the sink so far.
    offset: u64,
    records: u64,
    events: u64,
}

impl Recorder<SyncFile> {
    /// Creates (or truncates) the log file at `path` and writes the header; every
    /// checkpoint is then synced to disk.
    ///
    /// # Errors
    ///
    /// [`RecordError::Create`] or [`RecordError::Write`] naming the path or offset.
    ///
    /// ```
    /// use roadmap_monitor::{log::{LogHeader, Recorder}, MonitorConfig};
    /// let path = std::env::temp_dir().join("roadmap-monitor-doc-create.rmlog");
    /// let recorder = Recorder::create(&path, &LogHeader::new(MonitorConfig::builder(2).build()?))?;
    /// recorder.finish()?;
    /// # std::fs::remove_file(&path)?;
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn create(path: impl AsRef<Path>, header: &LogHeader) -> Result<Self, RecordError> {
        let path = path.as_ref();
        let file = File::create(path).map_err(|source| RecordError::Create {
            path: path.to_path_buf(),
            source,
        })?;
        Self::new(SyncFile::new(file), header)
    }

    /// Opens the existing log at `path` to go on recording into it: reads it, cuts off
    /// a record torn by a crash, and appends after the last whole record. Returns what the
    /// log held, so that the caller can rebuild its monitor (or restore a snapshot and
    /// skip that far). O(log size).
    ///
    /// # Errors
    ///
    /// [`AppendError::Open`] when the file cannot be opened, [`AppendError::Log`] when its
    /// header is bad or a record is corrupted (appending after it would bury the damage),
    /// [`AppendError::Write`] when cutting the torn tail fails.
    ///
    /// ```
    /// use roadmap_monitor::{log::{LogHeader, LogReader, Recorder}, Event, MonitorConfig};
    /// let path = std::env::temp_dir().join("roadmap-monitor-doc-append.rmlog");
    /// let mut r = Recorder::create(&path, &LogHeader::new(MonitorConfig::builder(1).build()?))?;
    /// r.record(&Event::Node { id: 0, q: vec![0.5] })?;
    /// r.record(&Event::Checkpoint)?;
    /// r.finish()?;
    /// let (mut r, before) = Recorder::append(&path)?;
    /// assert_eq!(before.events.len(), 2);
    /// r.record(&Event::Checkpoint)?;
    /// r.finish()?;
    /// assert_eq!(LogReader::open(&path)?.read_all().events.len(), 3);
    /// # std::fs::remove_file(&path)?;
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn append(path: impl AsRef<Path>) -> Result<(Self, ReadLog), AppendError> {
        let path = path.as_ref();
        let open = |source| AppendError::Open {
            path: path.to_path_buf(),
            source,
        };
        let mut file = File::options()
            .read(true)
            .write(true)
            .open(path)
            .map_err(open)?;
        let log = LogReader::new(io::BufReader::new(&file))
            .map_err(|error| AppendError::Log {
                path: path.to_path_buf(),
                error,
            })?
            .read_all();
        if let Some(error) = &log.stop {
            if !error.is_truncation() {
                let error = log.stop.expect("checked");
                return Err(AppendError::Log {
                    path: path.to_path_buf(),
                    error,
                });
            }
        }
        let offset = log.end_offset;
        let cut = |source| AppendError::Write {
            path: path.to_path_buf(),
            source,
        };
        file.set_len(offset).map_err(cut)?;
        file.seek(SeekFrom::Start(offset)).map_err(cut)?;
        file.sync_data().map_err(cut)?;
        let recorder = Self::resumed(
            SyncFile::new(file),
            offset,
            log.records,
            log.events.len() as u64,
        );
        Ok((recorder, log))
    }
}

/// A failed [`Recorder::append`].
#[derive(Debug)]
pub enum AppendError {
    /// The file could not be opened for reading and writing.
    Open {
        /// The file.
        path: PathBuf,
        /// Why.
        source: io::Error,
    },
    /// The log's header is bad, or a record is corrupted (not merely cut).
    Log {
        /// The file.
        path: PathBuf,
        /// What is wrong, with its offset.
        error: LogError,
    },
    /// Cutting the torn tail off failed.
    Write {
        /// The file.
        path: PathBuf,
        /// Why.
        source: io::Error,
    },
}

impl fmt::Display for AppendError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Open { path, source } => write!(f, "{}: cannot open: {source}", path.display()),
            Self::Log { path, error } => write!(f, "{}: {error}", path.display()),
            Self::Write { path, source } => {
                write!(f, "{}: cannot cut the torn tail: {source}", path.display())
            }
        }
    }
}

impl std::error::Error for AppendError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Open { source, .. } | Self::Write { source, .. } => Some(source),
            Self::Log { error, .. } => Some(error),
        }
    }
}

impl<W: Write> Recorder<W> {
    /// A recorder writing to `sink`; writes the header now.
    ///
    /// # Errors
    ///
    /// [`RecordError::Write`] when the sink fails.
    ///
    /// ```
    /// use roadmap_monitor::{log::{LogHeader, Recorder, LOG_MAGIC}, MonitorConfig};
    /// let r = Recorder::new(Vec::new(), &LogHeader::new(MonitorConfig::builder(2).build()?))?;
    /// assert!(r.finish()?.starts_with(&LOG_MAGIC));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn new(mut sink: W, header: &LogHeader) -> Result<Self, RecordError> {
        let body = HeaderBody {
            config: PortableConfig::from_config(&header.config),
            scene: header.scene.clone(),
            scene_fingerprint: header.scene_fingerprint,
        };
        let payload = bincode::serde::encode_to_vec(&body, format::bincode_config())
            .map_err(|e| RecordError::Header(e.to_string()))?;
        let length = u32::try_from(payload.len())
            .ok()
            .filter(|&l| l <= format::MAX_HEADER_BYTES)
            .ok_or_else(|| RecordError::Header(format!("{} bytes is too long", payload.len())))?;
        let mut bytes = Vec::with_capacity(format::PREAMBLE_BYTES + payload.len());
        bytes.extend_from_slice(&LOG_MAGIC);
        bytes.extend_from_slice(&LOG_VERSION.to_le_bytes());
        bytes.extend_from_slice(&0u16.to_le_bytes());
        bytes.extend_from_slice(&length.to_le_bytes());
        bytes.extend_from_slice(&crc32fast::hash(&payload).to_le_bytes());
        bytes.extend_from_slice(&payload);
        sink.write_all(&bytes)
            .and_then(|()| sink.flush())
            .map_err(|source| RecordError::Write { offset: 0, source })?;
        let mut buffer = Vec::with_capacity(DEFAULT_BATCH_BYTES + 1024);
        buffer.extend_from_slice(&[0; FRAME_BYTES]);
        Ok(Self {
            sink: Some(sink),
            buffer,
            batch_bytes: DEFAULT_BATCH_BYTES,
            offset: bytes.len() as u64,
            records: 0,
            events: 0,
        })
    }

    fn resumed(sink: W, offset: u64, records: u64, events: u64) -> Self {
        let mut buffer = Vec::with_capacity(DEFAULT_BATCH_BYTES + 1024);
        buffer.extend_from_slice(&[0; FRAME_BYTES]);
        Self {
            sink: Some(sink),
            buffer,
            batch_bytes: DEFAULT_BATCH_BYTES,
            offset,
            records,
            events,
        }
    }

    /// The same recorder gathering records of about `bytes` bytes (at least 1, at most
    /// [`MAX_RECORD_BYTES`] less one event).
    ///
    /// ```
    /// use roadmap_monitor::{log::{LogHeader, Recorder}, Event, MonitorConfig};
    /// let header = LogHeader::new(MonitorConfig::builder(1).build()?);
    /// let mut r = Recorder::new(Vec::new(), &header)?.with_batch_bytes(1);
    /// r.record(&Event::Node { id: 0, q: vec![0.0] })?;
    /// r.record(&Event::Node { id: 1, q: vec![1.0] })?;
    /// assert_eq!(r.records(), 2); // one record per event
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn with_batch_bytes(mut self, bytes: usize) -> Self {
        self.batch_bytes = bytes.clamp(1, MAX_RECORD_BYTES as usize / 2);
        self
    }

    #[inline]
    fn payload_len(&self) -> usize {
        self.buffer.len() - FRAME_BYTES
    }

    /// Books the encoded event(s) appended at `start` as `count` events: refuses one too
    /// large for any record, starts a new record when it would make this one too large,
    /// and writes the record once it reaches the batch size.
    #[inline]
    fn after_append(&mut self, start: usize, count: u64) -> Result<(), RecordError> {
        let bytes = self.buffer.len() - start;
        if bytes > MAX_RECORD_BYTES as usize {
            self.buffer.truncate(start);
            return Err(RecordError::TooLarge { bytes });
        }
        if self.payload_len() > MAX_RECORD_BYTES as usize {
            let tail = self.buffer.split_off(start);
            self.write_record()?;
            self.buffer.extend_from_slice(&tail);
        }
        self.events += count;
        if self.payload_len() >= self.batch_bytes {
            self.write_record()?;
        }
        Ok(())
    }

    /// Appends `event`; at a [`Event::Checkpoint`] writes the record and flushes the sink.
    /// O(size of the event), amortized.
    ///
    /// # Errors
    ///
    /// [`RecordError::Write`] when the sink fails; the events of the failed record are
    /// dropped and the log ends before them.
    ///
    /// ```
    /// # use roadmap_monitor::{log::{LogHeader, Recorder}, Event, MonitorConfig};
    /// let mut r = Recorder::new(Vec::new(), &LogHeader::new(MonitorConfig::builder(1).build()?))?;
    /// r.record(&Event::Checkpoint)?;
    /// assert_eq!((r.events(), r.records()), (1, 1));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    #[inline]
    pub fn record(&mut self, event: &Event) -> Result<(), RecordError> {
        self.record_ref(EventRef::from_event(event))
    }

    /// [`record`](Self::record) for a borrowed event. O(size of the event), amortized.
    ///
    /// # Errors
    ///
    /// As [`record`](Self::record).
    ///
    /// ```
    /// # use roadmap_monitor::{log::{LogHeader, Recorder}, EventRef, MonitorConfig};
    /// let mut r = Recorder::new(Vec::new(), &LogHeader::new(MonitorConfig::builder(1).build()?))?;
    /// r.record_ref(EventRef::Node { id: 0, q: &[0.5] })?;
    /// r.record_ref(EventRef::Checkpoint)?;
    /// assert_eq!((r.events(), r.records()), (2, 1));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    #[inline]
    pub fn record_ref(&mut self, event: EventRef<'_>) -> Result<(), RecordError> {
        let start = self.buffer.len();
        encode_event(&mut self.buffer, event);
        self.after_append(start, 1)?;
        if matches!(event, EventRef::Checkpoint) {
            return self.flush();
        }
        Ok(())
    }

    /// Appends a node event without building an [`Event`].
    ///
    /// # Errors
    ///
    /// As [`record`](Self::record).
    ///
    /// ```
    /// # use roadmap_monitor::{log::{LogHeader, Recorder}, Event, MonitorConfig};
    /// let mut r = Recorder::new(Vec::new(), &LogHeader::new(MonitorConfig::builder(1).build()?))?;
    /// r.record_node(3, &[0.5])?;
    /// assert_eq!(r.events(), 1);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    #[inline]
    pub fn record_node(&mut self, id: u64, q: &[f64]) -> Result<(), RecordError> {
        let start = self.buffer.len();
        encode_node(&mut self.buffer, id, q);
        self.after_append(start, 1)
    }

    /// Appends one edge event per element of `others`, from `a` (stored together, in
    /// about half the bytes of separate edge events; read back as separate events).
    ///
    /// # Errors
    ///
    /// As [`record`](Self::record).
    ///
    /// ```
    /// # use roadmap_monitor::{log::{LogHeader, Recorder}, Event, MonitorConfig};
    /// let mut r = Recorder::new(Vec::new(), &LogHeader::new(MonitorConfig::builder(1).build()?))?;
    /// r.record_edges(3, &[1, 2])?;
    /// assert_eq!(r.events(), 2);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    #[inline]
    pub fn record_edges(&mut self, a: u64, others: &[u64]) -> Result<(), RecordError> {
        if let [b] = others {
            let start = self.buffer.len();
            encode_pair(&mut self.buffer, TAG_EDGE, a, *b);
            return self.after_append(start, 1);
        }
        // Chunks of at most 4.5 MB, so that any number of edges fits in records.
        for chunk in others.chunks(500_000) {
            let start = self.buffer.len();
            encode_edges_from(&mut self.buffer, a, chunk);
            self.after_append(start, chunk.len() as u64)?;
        }
        Ok(())
    }

    fn write_record(&mut self) -> Result<(), RecordError> {
        let length = self.payload_len();
        if length == 0 {
            return Ok(());
        }
        let crc = crc32fast::hash(&self.buffer[FRAME_BYTES..]);
        self.buffer[..4].copy_from_slice(&(length as u32).to_le_bytes());
        self.buffer[4..8].copy_from_slice(&crc.to_le_bytes());
        let offset = self.offset;
        let result = match self.sink.as_mut() {
            Some(sink) => sink.write_all(&self.buffer),
            None => Ok(()),
        };
        self.buffer.truncate(FRAME_BYTES);
        result.map_err(|source| RecordError::Write { offset, source })?;
        self.offset += (FRAME_BYTES + length) as u64;
        self.records += 1;
        Ok(())
    }

    /// Writes the pending events as a record and flushes the sink (a [`SyncFile`] syncs).
    ///
    /// # Errors
    ///
    /// [`RecordError::Write`] when writing or flushing fails.
    ///
    /// ```
    /// # use roadmap_monitor::{log::{LogHeader, Recorder}, Event, MonitorConfig};
    /// let mut r = Recorder::new(Vec::new(), &LogHeader::new(MonitorConfig::builder(1).build()?))?;
    /// r.record(&Event::Node { id: 0, q: vec![0.5] })?;
    /// assert_eq!(r.records(), 0);
    /// r.flush()?;
    /// assert_eq!(r.records(), 1);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn flush(&mut self) -> Result<(), RecordError> {
        self.write_record()?;
        let offset = self.offset;
        match self.sink.as_mut() {
            Some(sink) => sink
                .flush()
                .map_err(|source| RecordError::Write { offset, source }),
            None => Ok(()),
        }
    }

    /// Bytes written to the sink so far (header included; pending events not).
    ///
    /// ```
    /// # use roadmap_monitor::{log::{LogHeader, Recorder}, MonitorConfig};
    /// let r = Recorder::new(Vec::new(), &LogHeader::new(MonitorConfig::builder(1).build()?))?;
    /// assert!(r.bytes_written() > 8);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn bytes_written(&self) -> u64 {
        self.offset
    }

    /// Records written so far.
    ///
    /// ```
    /// # use roadmap_monitor::{log::{LogHeader, Recorder}, MonitorConfig};
    /// let r = Recorder::new(Vec::new(), &LogHeader::new(MonitorConfig::builder(1).build()?))?;
    /// assert_eq!(r.records(), 0);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn records(&self) -> u64 {
        self.records
    }

    /// Events recorded so far (pending ones included).
    ///
    /// ```
    /// # use roadmap_monitor::{log::{LogHeader, Recorder}, MonitorConfig};
    /// let r = Recorder::new(Vec::new(), &LogHeader::new(MonitorConfig::builder(1).build()?))?;
    /// assert_eq!(r.events(), 0);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn events(&self) -> u64 {
        self.events
    }

    /// Writes the pending events, flushes, and gives the sink back.
    ///
    /// # Errors
    ///
    /// [`RecordError::Write`] when writing or flushing fails.
    ///
    /// ```
    /// # use roadmap_monitor::{log::{LogHeader, Recorder}, MonitorConfig};
    /// let r = Recorder::new(Vec::new(), &LogHeader::new(MonitorConfig::builder(1).build()?))?;
    /// let bytes: Vec<u8> = r.finish()?;
    /// assert!(!bytes.is_empty());
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn finish(mut self) -> Result<W, RecordError> {
        self.flush()?;
        Ok(self.sink.take().expect("the sink is there until finish"))
    }
}

impl<W: Write> EventRecorder for Recorder<W> {
    #[inline]
    fn record_ref(&mut self, event: EventRef<'_>) -> Result<(), RecordError> {
        Recorder::record_ref(self, event)
    }
    #[inline]
    fn record_node(&mut self, id: u64, q: &[f64]) -> Result<(), RecordError> {
        Recorder::record_node(self, id, q)
    }
    #[inline]
    fn record_edges(&mut self, a: u64, others: &[u64]) -> Result<(), RecordError> {
        Recorder::record_edges(self, a, others)
    }
    /// The binary log keeps no reports: a replay computes them again.
    fn record_checkpoint(&mut self, _report: &CheckpointReport) -> Result<(), RecordError> {
        Recorder::record_ref(self, EventRef::Checkpoint)
    }
    fn flush(&mut self) -> Result<(), RecordError> {
        Recorder::flush(self)
    }
    fn events(&self) -> u64 {
        Recorder::events(self)
    }
}

impl<W: Write> Drop for Recorder<W> {
    fn drop(&mut self) {
        if self.sink.is_some() {
            let _ = self.flush();
        }
    }
}

/// A [`Monitor`] whose every accepted change is also written to an [`EventRecorder`] (a
/// binary [`Recorder`] or an [`McapRecorder`](super::McapRecorder)): the in-process way
/// to record a run. Rejected calls are not recorded (they leave the monitor
/// unchanged, so a replay of the log is the same run).
///
/// ```
/// use roadmap_monitor::{log::{LogHeader, Recorder, RecordingMonitor}, space::BoxesSpace, Monitor, MonitorConfig};
/// let config = MonitorConfig::builder(2).build()?;
/// let recorder = Recorder::new(Vec::new(), &LogHeader::new(config.clone()))?;
/// let mut m = RecordingMonitor::new(Monitor::new(config, BoxesSpace::unit(2))?, recorder);
/// m.add_node(0, &[0.1, 0.1])?;
/// m.add_node(1, &[0.2, 0.2])?;
/// m.add_edges(1, &[0])?;
/// assert!(m.add_edge(0, 9).is_err()); // not recorded
/// m.checkpoint()?;
/// assert_eq!(m.recorder().events(), 4);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug)]
pub struct RecordingMonitor<V, R: EventRecorder> {
    monitor: Monitor<V>,
    recorder: R,
}

/// A failed call of a [`RecordingMonitor`]: the monitor refused it, or the log failed.
#[derive(Debug)]
pub enum RecordingError {
    /// The monitor rejected the change (nothing was recorded).
    Rejected(EventError),
    /// The monitor took the change but the log could not be written.
    Log(RecordError),
}

impl fmt::Display for RecordingError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Rejected(e) => write!(f, "rejected: {e}"),
            Self::Log(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for RecordingError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Rejected(e) => Some(e),
            Self::Log(e) => Some(e),
        }
    }
}

impl From<RecordError> for RecordingError {
    fn from(e: RecordError) -> Self {
        Self::Log(e)
    }
}

impl From<AddNodeError> for RecordingError {
    fn from(e: AddNodeError) -> Self {
        Self::Rejected(e.into())
    }
}

impl From<AddEdgeError> for RecordingError {
    fn from(e: AddEdgeError) -> Self {
        Self::Rejected(e.into())
    }
}

impl<V: Visibility, R: EventRecorder> RecordingMonitor<V, R> {
    /// Records what `monitor` is given from now on into `recorder`.
    ///
    /// ```
    /// # use roadmap_monitor::{log::{LogHeader, Recorder, RecordingMonitor}, space::BoxesSpace, Monitor, MonitorConfig};
    /// # let config = MonitorConfig::builder(2).build()?;
    /// let r = Recorder::new(Vec::new(), &LogHeader::new(config.clone()))?;
    /// let m = RecordingMonitor::new(Monitor::new(config, BoxesSpace::unit(2))?, r);
    /// assert_eq!(m.monitor().nodes(), 0);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn new(monitor: Monitor<V>, recorder: R) -> Self {
        Self { monitor, recorder }
    }

    /// The monitor (read-only: changes must go through the recording methods).
    ///
    /// ```
    /// # use roadmap_monitor::{log::{LogHeader, Recorder, RecordingMonitor}, space::BoxesSpace, Monitor, MonitorConfig};
    /// # let config = MonitorConfig::builder(2).build()?;
    /// # let r = Recorder::new(Vec::new(), &LogHeader::new(config.clone()))?;
    /// let m = RecordingMonitor::new(Monitor::new(config, BoxesSpace::unit(2))?, r);
    /// assert!(!m.monitor().converged());
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn monitor(&self) -> &Monitor<V> {
        &self.monitor
    }

    /// The recorder.
    ///
    /// ```
    /// # use roadmap_monitor::{log::{LogHeader, Recorder, RecordingMonitor}, space::BoxesSpace, Monitor, MonitorConfig};
    /// # let config = MonitorConfig::builder(2).build()?;
    /// # let r = Recorder::new(Vec::new(), &LogHeader::new(config.clone()))?;
    /// let m = RecordingMonitor::new(Monitor::new(config, BoxesSpace::unit(2))?, r);
    /// assert_eq!(m.recorder().records(), 0);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn recorder(&self) -> &R {
        &self.recorder
    }

    /// [`Monitor::add_node`], recorded.
    ///
    /// # Errors
    ///
    /// [`RecordingError::Rejected`] as the monitor's; [`RecordingError::Log`].
    ///
    /// ```
    /// # use roadmap_monitor::{log::{LogHeader, Recorder, RecordingMonitor}, space::BoxesSpace, Monitor, MonitorConfig};
    /// # let config = MonitorConfig::builder(2).build()?;
    /// # let r = Recorder::new(Vec::new(), &LogHeader::new(config.clone()))?;
    /// let mut m = RecordingMonitor::new(Monitor::new(config, BoxesSpace::unit(2))?, r);
    /// m.add_node(5, &[0.5, 0.5])?;
    /// assert!(m.add_node(5, &[0.5, 0.5]).is_err());
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    #[inline]
    pub fn add_node(&mut self, id: u64, q: &[f64]) -> Result<(), RecordingError> {
        self.monitor.add_node(id, q)?;
        Ok(self.recorder.record_node(id, q)?)
    }

    /// [`Monitor::add_edge`], recorded (a repeated edge too: it changes nothing on replay).
    ///
    /// # Errors
    ///
    /// [`RecordingError::Rejected`] as the monitor's; [`RecordingError::Log`].
    ///
    /// ```
    /// # use roadmap_monitor::{log::{LogHeader, Recorder, RecordingMonitor}, space::BoxesSpace, Monitor, MonitorConfig};
    /// # let config = MonitorConfig::builder(2).build()?;
    /// # let r = Recorder::new(Vec::new(), &LogHeader::new(config.clone()))?;
    /// let mut m = RecordingMonitor::new(Monitor::new(config, BoxesSpace::unit(2))?, r);
    /// m.add_node(0, &[0.1, 0.1])?;
    /// m.add_node(1, &[0.2, 0.1])?;
    /// assert!(m.add_edge(0, 1)?);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    #[inline]
    pub fn add_edge(&mut self, a: u64, b: u64) -> Result<bool, RecordingError> {
        let new = self.monitor.add_edge(a, b)?;
        self.recorder.record_edges(a, &[b])?;
        Ok(new)
    }

    /// [`Monitor::add_edges`], recorded as one edge event per element of `others`.
    ///
    /// # Errors
    ///
    /// [`RecordingError::Rejected`] as the monitor's; [`RecordingError::Log`].
    ///
    /// ```
    /// # use roadmap_monitor::{log::{LogHeader, Recorder, RecordingMonitor}, space::BoxesSpace, Monitor, MonitorConfig};
    /// # let config = MonitorConfig::builder(1).build()?;
    /// # let r = Recorder::new(Vec::new(), &LogHeader::new(config.clone()))?;
    /// let mut m = RecordingMonitor::new(Monitor::new(config, BoxesSpace::unit(1))?, r);
    /// for id in 0..3 { m.add_node(id, &[id as f64 / 3.0])?; }
    /// assert_eq!(m.add_edges(2, &[0, 1])?, 2);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    #[inline]
    pub fn add_edges(&mut self, a: u64, others: &[u64]) -> Result<u64, RecordingError> {
        let added = self.monitor.add_edges(a, others)?;
        self.recorder.record_edges(a, others)?;
        Ok(added)
    }

    /// [`Monitor::apply`], recorded.
    ///
    /// # Errors
    ///
    /// [`RecordingError::Rejected`] as the monitor's; [`RecordingError::Log`].
    ///
    /// ```
    /// # use roadmap_monitor::{log::{LogHeader, Recorder, RecordingMonitor}, space::BoxesSpace, Event, Monitor, MonitorConfig};
    /// # let config = MonitorConfig::builder(1).build()?;
    /// # let r = Recorder::new(Vec::new(), &LogHeader::new(config.clone()))?;
    /// let mut m = RecordingMonitor::new(Monitor::new(config, BoxesSpace::unit(1))?, r);
    /// assert!(m.apply(&Event::Checkpoint)?.is_some());
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn apply(&mut self, event: &Event) -> Result<Option<CheckpointReport>, RecordingError> {
        let report = self
            .monitor
            .apply(event)
            .map_err(RecordingError::Rejected)?;
        match &report {
            Some(report) => self.recorder.record_checkpoint(report)?,
            None => self.recorder.record_ref(EventRef::from_event(event))?,
        }
        Ok(report)
    }

    /// [`Monitor::checkpoint`], recorded; the log is flushed.
    ///
    /// # Errors
    ///
    /// [`RecordingError::Log`].
    ///
    /// ```
    /// # use roadmap_monitor::{log::{LogHeader, Recorder, RecordingMonitor}, space::BoxesSpace, Monitor, MonitorConfig};
    /// # let config = MonitorConfig::builder(1).build()?;
    /// # let r = Recorder::new(Vec::new(), &LogHeader::new(config.clone()))?;
    /// let mut m = RecordingMonitor::new(Monitor::new(config, BoxesSpace::unit(1))?, r);
    /// assert_eq!(m.checkpoint()?.checkpoint, 1);
    /// assert_eq!(m.recorder().records(), 1);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn checkpoint(&mut self) -> Result<CheckpointReport, RecordingError> {
        let report = self.monitor.checkpoint();
        self.recorder.record_checkpoint(&report)?;
        Ok(report)
    }

    /// [`Monitor::figures`] (reads only: nothing to record).
    ///
    /// ```
    /// # use roadmap_monitor::{log::{LogHeader, Recorder, RecordingMonitor}, space::BoxesSpace, Monitor, MonitorConfig};
    /// # let config = MonitorConfig::builder(1).build()?;
    /// # let r = Recorder::new(Vec::new(), &LogHeader::new(config.clone()))?;
    /// let mut m = RecordingMonitor::new(Monitor::new(config, BoxesSpace::unit(1))?, r);
    /// m.add_node(0, &[0.5])?;
    /// assert_eq!(m.figures().nodes, 1);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn figures(&mut self) -> crate::report::Figures {
        self.monitor.figures()
    }

    /// [`Recorder::flush`]: the events so far reach the sink (and the disk, for a
    /// [`SyncFile`]) without a checkpoint.
    ///
    /// # Errors
    ///
    /// [`RecordError::Write`].
    ///
    /// ```
    /// # use roadmap_monitor::{log::{LogHeader, Recorder, RecordingMonitor}, space::BoxesSpace, Monitor, MonitorConfig};
    /// # let config = MonitorConfig::builder(1).build()?;
    /// # let r = Recorder::new(Vec::new(), &LogHeader::new(config.clone()))?;
    /// let mut m = RecordingMonitor::new(Monitor::new(config, BoxesSpace::unit(1))?, r);
    /// m.add_node(0, &[0.5])?;
    /// m.flush()?;
    /// assert_eq!(m.recorder().records(), 1);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn flush(&mut self) -> Result<(), RecordError> {
        self.recorder.flush()
    }

    /// The monitor and the recorder, apart.
    ///
    /// ```
    /// # use roadmap_monitor::{log::{LogHeader, Recorder, RecordingMonitor}, space::BoxesSpace, Monitor, MonitorConfig};
    /// # let config = MonitorConfig::builder(1).build()?;
    /// # let r = Recorder::new(Vec::new(), &LogHeader::new(config.clone()))?;
    /// let m = RecordingMonitor::new(Monitor::new(config, BoxesSpace::unit(1))?, r);
    /// let (monitor, recorder) = m.into_parts();
    /// let _bytes = recorder.finish()?;
    /// # let _ = monitor;
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn into_parts(self) -> (Monitor<V>, R) {
        (self.monitor, self.recorder)
    }
}

/// A [`Recorder`] as an [`EventSink`]: what the sidecar and the in-process client hand
/// every accepted event and report to record a run. A write failure is passed once to
/// the failure hook, and recording stops; the run goes on.
///
/// ```
/// use roadmap_monitor::client::{EventSink, InProcessClient, MonitorClient};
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
    recorder: Option<R>,
    on_failure: Box<dyn FnMut(&RecordError) + Send>,
}

impl<R: EventRecorder> fmt::Debug for RecorderSink<R> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("RecorderSink")
            .field("recording", &self.is_recording())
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
            recorder: Some(recorder),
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
        self.recorder.is_some()
    }

    fn record(&mut self, write: impl FnOnce(&mut R) -> Result<(), RecordError>) {
        let Some(recorder) = self.recorder.as_mut() else {
            return;
        };
        if let Err(error) = write(recorder) {
            (self.on_failure)(&error);
            self.recorder = None;
        }
    }
}

impl<R: EventRecorder + Send> EventSink for RecorderSink<R> {
    fn on_event(&mut self, event: EventRef<'_>) {
        // A checkpoint is recorded with its report, which flushes the log.
        if event != EventRef::Checkpoint {
            self.record(|r| r.record_ref(event));
        }
    }

    fn on_checkpoint(&mut self, report: &CheckpointReport) {
        self.record(|r| r.record_checkpoint(report));
    }
}
