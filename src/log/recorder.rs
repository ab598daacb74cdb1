//! The binary event log's recorder.

use super::batch::{BatchFormat, BatchedRecorder, EventBatch};
use super::event_recorder::{EventRecorder, RecordError};
use super::format::{self, FRAME_BYTES, HeaderBody, LOG_MAGIC, LOG_VERSION, LogHeader};
use super::reader::{LogError, LogReader, ReadLog};
use super::sync_file::{self, SyncFile};
use crate::config::PortableConfig;
use crate::event::{Event, EventRef};
use std::fmt;
use std::fs::File;
use std::io::{self, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

/// Writes a binary event log (docs/log-format.md) to any [`Write`]: the header at once,
/// then events gathered into CRC-checked records. It records through [`EventRecorder`].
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
///
/// The binary log keeps no reports (a replay computes them again): a checkpoint, with or
/// without its report, is its event, written with its record, and a flush.
///
/// ```
/// # use roadmap_monitor::{log::{EventRecorder, LogHeader, Recorder}, EventRef, MonitorConfig};
/// let mut r = Recorder::new(Vec::new(), &LogHeader::new(MonitorConfig::builder(1).build()?))?;
/// r.record_node(3, &[0.5])?;
/// r.record_edges(3, &[1, 2])?; // stored together, read back as two edge events
/// assert_eq!((r.events(), r.records()), (3, 0));
/// r.record_ref(EventRef::Checkpoint)?;
/// assert_eq!((r.events(), r.records()), (4, 1));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug)]
pub struct Recorder<W: Write> {
    /// The record being filled: room for its frame, then the payload.
    batch: EventBatch,
    out: LogRecords<W>,
}

/// Where a binary log's records go, and how many bytes and records have gone there.
#[derive(Debug)]
pub struct LogRecords<W> {
    sink: Option<W>,
    /// Bytes written to the sink so far.
    offset: u64,
    records: u64,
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
        Self::new(sync_file::create(path.as_ref())?, header)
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
        if let Some(error) = &log.stop
            && !error.is_truncation()
        {
            let error = log.stop.expect("checked");
            return Err(AppendError::Log {
                path: path.to_path_buf(),
                error,
            });
        }
        let offset = log.end_offset;
        let cut = |source| AppendError::Write {
            path: path.to_path_buf(),
            source,
        };
        file.set_len(offset).map_err(cut)?;
        file.seek(SeekFrom::Start(offset)).map_err(cut)?;
        file.sync_data().map_err(cut)?;
        let recorder = Self {
            batch: EventBatch::new(FRAME_BYTES, log.events.len() as u64),
            out: LogRecords {
                sink: Some(SyncFile::new(file)),
                offset,
                records: log.records,
            },
        };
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
        Ok(Self {
            batch: EventBatch::new(FRAME_BYTES, 0),
            out: LogRecords {
                sink: Some(sink),
                offset: bytes.len() as u64,
                records: 0,
            },
        })
    }

    /// The same recorder gathering records of about `bytes` bytes (at least 1, at most
    /// [`MAX_RECORD_BYTES`](super::MAX_RECORD_BYTES) less one event).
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
        self.batch.set_batch_bytes(bytes);
        self
    }

    /// Records `event` ([`EventRecorder::record_ref`] for an owned event): at a
    /// [`Event::Checkpoint`] writes the record and flushes the sink. O(size of the event),
    /// amortized.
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
    /// assert_eq!(r.records(), 1);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    #[inline]
    pub fn record(&mut self, event: &Event) -> Result<(), RecordError> {
        self.record_ref(EventRef::from_event(event))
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
        self.out.offset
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
        self.out.records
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
        Ok(self
            .out
            .sink
            .take()
            .expect("the sink is there until finish"))
    }
}

impl<W: Write> BatchedRecorder for Recorder<W> {
    type Format = LogRecords<W>;

    fn batch(&self) -> &EventBatch {
        &self.batch
    }

    fn parts(&mut self) -> (&mut EventBatch, &mut LogRecords<W>) {
        (&mut self.batch, &mut self.out)
    }
}

/// Each batch is a record: its frame (length, CRC32) and one `write_all`.
impl<W: Write> BatchFormat for LogRecords<W> {
    #[inline]
    fn write_batch(&mut self, record: &mut [u8], _first: u64) -> Result<(), RecordError> {
        let length = record.len() - FRAME_BYTES;
        let crc = crc32fast::hash(&record[FRAME_BYTES..]);
        record[..4].copy_from_slice(&(length as u32).to_le_bytes());
        record[4..8].copy_from_slice(&crc.to_le_bytes());
        if let Some(sink) = self.sink.as_mut() {
            sink.write_all(record)
                .map_err(|source| RecordError::Write {
                    offset: self.offset,
                    source,
                })?;
        }
        self.offset += record.len() as u64;
        self.records += 1;
        Ok(())
    }

    /// Flushes the sink (a [`SyncFile`] syncs).
    fn flush(&mut self, _events: u64) -> Result<(), RecordError> {
        match self.sink.as_mut() {
            Some(sink) => sink.flush().map_err(|source| RecordError::Write {
                offset: self.offset,
                source,
            }),
            None => Ok(()),
        }
    }
}

impl<W: Write> Drop for Recorder<W> {
    fn drop(&mut self) {
        if self.out.sink.is_some() {
            let _ = self.flush();
        }
    }
}
