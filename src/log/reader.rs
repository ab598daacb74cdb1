//! Reading the binary event log, whole or cut short.

use super::format::{
    self, EventCursor, FRAME_BYTES, HeaderBody, LOG_MAGIC, LOG_VERSION, LogHeader,
    MAX_HEADER_BYTES, MAX_RECORD_BYTES, PREAMBLE_BYTES, check_events, decode_events,
};
use crate::event::Event;
use std::fmt;
use std::fs::File;
use std::io::{self, BufReader, Read};
use std::path::Path;

/// What is wrong with a binary event log, and at which byte offset of the file.
#[derive(Debug)]
pub enum LogError {
    /// Reading failed.
    Io {
        /// Offset where the read started.
        offset: u64,
        /// Why.
        source: io::Error,
    },
    /// The file does not start with [`LOG_MAGIC`](super::LOG_MAGIC) (offset 0).
    NotALog {
        /// The first bytes found (fewer when the file is shorter).
        found: Vec<u8>,
    },
    /// A format version or flags this crate cannot read (offset 8).
    Unsupported {
        /// The version in the file.
        version: u16,
        /// The flags in the file.
        flags: u16,
    },
    /// The file ends inside the header or a record: a cut (a crash, a copy in progress).
    Truncated {
        /// Offset where the cut piece starts.
        offset: u64,
        /// `"header"` or `"record"`.
        piece: &'static str,
        /// Bytes the piece needs.
        needed: u64,
        /// Bytes there were.
        available: u64,
    },
    /// A length field larger than the format allows.
    TooLarge {
        /// Offset of the length field.
        offset: u64,
        /// The length read.
        length: u32,
        /// The largest allowed.
        max: u32,
    },
    /// A header or record whose CRC32 does not match its bytes.
    Checksum {
        /// Offset of the header or record.
        offset: u64,
        /// `"header"` or `"record"`.
        piece: &'static str,
        /// CRC stored in the file.
        stored: u32,
        /// CRC of the bytes.
        computed: u32,
    },
    /// Bytes that passed the CRC but do not decode (a writer bug or a forged file).
    Decode {
        /// Offset of the bytes that fail.
        offset: u64,
        /// What the decoder said.
        message: String,
    },
}

impl LogError {
    /// The byte offset the error is about.
    ///
    /// ```
    /// use roadmap_monitor::log::LogReader;
    /// let error = LogReader::new(&b"{\"op\":\"checkpoint\"}"[..]).unwrap_err();
    /// assert_eq!(error.offset(), 0);
    /// ```
    pub fn offset(&self) -> u64 {
        match self {
            Self::Io { offset, .. }
            | Self::Truncated { offset, .. }
            | Self::TooLarge { offset, .. }
            | Self::Checksum { offset, .. }
            | Self::Decode { offset, .. } => *offset,
            Self::NotALog { .. } => 0,
            Self::Unsupported { .. } => 8,
        }
    }

    /// Whether the log was merely cut short (every record before the offset is whole).
    ///
    /// ```
    /// use roadmap_monitor::log::LogReader;
    /// // The first bytes of the magic, and nothing more: a cut, not another format.
    /// assert!(LogReader::new(&b"\x89RMLOG"[..]).unwrap_err().is_truncation());
    /// ```
    pub fn is_truncation(&self) -> bool {
        matches!(self, Self::Truncated { .. })
    }
}

impl fmt::Display for LogError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Io { offset, source } => write!(f, "byte {offset}: read failed: {source}"),
            Self::NotALog { found } => write!(
                f,
                "byte 0: not a roadmap-monitor event log (starts with {found:02x?})"
            ),
            Self::Unsupported { version, flags } => write!(
                f,
                "byte 8: log format version {version} flags {flags:#06x}; this build reads version {LOG_VERSION} flags 0"
            ),
            Self::Truncated {
                offset,
                piece,
                needed,
                available,
            } => write!(
                f,
                "byte {offset}: the file ends inside a {piece} ({available} of {needed} bytes)"
            ),
            Self::TooLarge {
                offset,
                length,
                max,
            } => write!(
                f,
                "byte {offset}: length field {length} exceeds the maximum {max}"
            ),
            Self::Checksum {
                offset,
                piece,
                stored,
                computed,
            } => write!(
                f,
                "byte {offset}: {piece} checksum mismatch (stored {stored:08x}, computed {computed:08x})"
            ),
            Self::Decode { offset, message } => write!(f, "byte {offset}: bad payload: {message}"),
        }
    }
}

impl std::error::Error for LogError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Io { source, .. } => Some(source),
            _ => None,
        }
    }
}

/// Reads up to `want` bytes (all of them unless the input ends), growing `buf` only as
/// data actually arrives, so a forged length allocates nothing the input does not hold.
fn read_up_to<R: Read>(reader: &mut R, want: u64, buf: &mut Vec<u8>) -> io::Result<()> {
    buf.clear();
    reader.take(want).read_to_end(buf).map(|_| ())
}

/// Everything a log held up to where it stopped.
#[derive(Debug)]
pub struct ReadLog {
    /// The header.
    pub header: LogHeader,
    /// Every event of every whole record, in order.
    pub events: Vec<Event>,
    /// Number of whole records read.
    pub records: u64,
    /// Offset just past the last whole record: a cut log can be truncated here and
    /// appended to.
    pub end_offset: u64,
    /// Why reading stopped before the end of the file, if it did: a
    /// [`LogError::Truncated`] for a cut, or the corruption met.
    pub stop: Option<LogError>,
}

/// Reads a binary event log (docs/log-format.md) from any [`Read`]: the header when
/// created, then record after record.
///
/// No length field makes it allocate more than the input holds (reads grow the buffer as
/// bytes arrive, and lengths above [`MAX_RECORD_BYTES`] are refused at once); bad input is
/// an error naming its byte offset, never a panic. After an error the reader yields
/// nothing more: the records before it stand. O(file size).
///
/// ```
/// use roadmap_monitor::{log::{LogHeader, LogReader, Recorder}, Event, MonitorConfig};
/// let mut r = Recorder::new(Vec::new(), &LogHeader::new(MonitorConfig::builder(1).build()?))?;
/// r.record(&Event::Node { id: 0, q: vec![0.5] })?;
/// r.record(&Event::Checkpoint)?;
/// r.record(&Event::Node { id: 1, q: vec![0.7] })?;
/// let bytes = r.finish()?;
/// // A crash in the middle of the last record:
/// let cut = &bytes[..bytes.len() - 3];
/// let log = LogReader::new(cut)?.read_all();
/// assert_eq!(log.events.len(), 2);
/// assert!(log.stop.unwrap().is_truncation());
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug)]
pub struct LogReader<R> {
    reader: R,
    header: LogHeader,
    offset: u64,
    records: u64,
    payload: Vec<u8>,
    /// The record the iterator is yielding events of (checked whole), and where it is.
    record: Vec<u8>,
    cursor: EventCursor,
    /// Offset of the record the iterator's last event came from.
    current: u64,
    done: bool,
}

impl LogReader<BufReader<File>> {
    /// Opens the log file at `path` and reads its header.
    ///
    /// # Errors
    ///
    /// [`LogError::Io`] when the file cannot be opened, else as [`LogReader::new`].
    ///
    /// ```
    /// use roadmap_monitor::log::LogReader;
    /// assert!(LogReader::open("/nonexistent/run.rmlog").is_err());
    /// ```
    pub fn open(path: impl AsRef<Path>) -> Result<Self, LogError> {
        let file =
            File::open(path.as_ref()).map_err(|source| LogError::Io { offset: 0, source })?;
        Self::new(BufReader::with_capacity(1 << 16, file))
    }
}

impl<R: Read> LogReader<R> {
    /// Reads and checks the header: magic, version, length, CRC, and the config (rebuilt
    /// through the validating builder).
    ///
    /// # Errors
    ///
    /// [`LogError`] with the offset of what is wrong.
    ///
    /// ```
    /// use roadmap_monitor::log::{LogError, LogReader};
    /// assert!(matches!(LogReader::new(&b"not a log at all"[..]), Err(LogError::NotALog { .. })));
    /// ```
    pub fn new(mut reader: R) -> Result<Self, LogError> {
        let mut preamble = Vec::new();
        read_up_to(&mut reader, PREAMBLE_BYTES as u64, &mut preamble)
            .map_err(|source| LogError::Io { offset: 0, source })?;
        let magic_seen = preamble.len().min(LOG_MAGIC.len());
        if preamble[..magic_seen] != LOG_MAGIC[..magic_seen] || preamble.is_empty() {
            return Err(LogError::NotALog {
                found: preamble[..magic_seen].to_vec(),
            });
        }
        if preamble.len() < PREAMBLE_BYTES {
            if preamble.len() >= 12 {
                check_version(&preamble)?;
            }
            return Err(LogError::Truncated {
                offset: 0,
                piece: "header",
                needed: PREAMBLE_BYTES as u64,
                available: preamble.len() as u64,
            });
        }
        check_version(&preamble)?;
        let length = u32::from_le_bytes(preamble[12..16].try_into().expect("4 bytes"));
        let stored = u32::from_le_bytes(preamble[16..20].try_into().expect("4 bytes"));
        if length > MAX_HEADER_BYTES {
            return Err(LogError::TooLarge {
                offset: 12,
                length,
                max: MAX_HEADER_BYTES,
            });
        }
        let mut payload = Vec::new();
        read_up_to(&mut reader, length as u64, &mut payload).map_err(|source| LogError::Io {
            offset: PREAMBLE_BYTES as u64,
            source,
        })?;
        if payload.len() < length as usize {
            return Err(LogError::Truncated {
                offset: 0,
                piece: "header",
                needed: (PREAMBLE_BYTES + length as usize) as u64,
                available: (PREAMBLE_BYTES + payload.len()) as u64,
            });
        }
        let computed = crc32fast::hash(&payload);
        if computed != stored {
            return Err(LogError::Checksum {
                offset: 0,
                piece: "header",
                stored,
                computed,
            });
        }
        let decode_error = |message: String| LogError::Decode {
            offset: PREAMBLE_BYTES as u64,
            message,
        };
        let (body, used): (HeaderBody, usize) =
            bincode::serde::decode_from_slice(&payload, format::bincode_config())
                .map_err(|e| decode_error(format!("header: {e}")))?;
        if used != payload.len() {
            return Err(decode_error(format!(
                "header: {} trailing bytes",
                payload.len() - used
            )));
        }
        let config = body
            .config
            .into_config()
            .map_err(|e| decode_error(format!("header config: {e}")))?;
        Ok(Self {
            reader,
            header: LogHeader {
                config,
                scene: body.scene,
                scene_fingerprint: body.scene_fingerprint,
            },
            offset: (PREAMBLE_BYTES + payload.len()) as u64,
            records: 0,
            payload: Vec::new(),
            record: Vec::new(),
            cursor: EventCursor::new(),
            current: (PREAMBLE_BYTES + payload.len()) as u64,
            done: false,
        })
    }

    /// The header.
    ///
    /// ```
    /// # use roadmap_monitor::{log::{LogHeader, LogReader, Recorder}, MonitorConfig};
    /// let bytes = Recorder::new(Vec::new(), &LogHeader::new(MonitorConfig::builder(3).build()?))?.finish()?;
    /// assert_eq!(LogReader::new(&bytes[..])?.header().config.dimension(), 3);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn header(&self) -> &LogHeader {
        &self.header
    }

    /// Offset just past the last whole record read (or the header).
    ///
    /// ```
    /// # use roadmap_monitor::{log::{LogHeader, LogReader, Recorder}, MonitorConfig};
    /// let bytes = Recorder::new(Vec::new(), &LogHeader::new(MonitorConfig::builder(3).build()?))?.finish()?;
    /// assert_eq!(LogReader::new(&bytes[..])?.offset(), bytes.len() as u64);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn offset(&self) -> u64 {
        self.offset
    }

    /// Offset of the record that the last event yielded by the iterator came from.
    ///
    /// ```
    /// # use roadmap_monitor::{log::{LogHeader, LogReader, Recorder}, Event, MonitorConfig};
    /// let mut r = Recorder::new(Vec::new(), &LogHeader::new(MonitorConfig::builder(1).build()?))?;
    /// r.record(&Event::Checkpoint)?;
    /// let bytes = r.finish()?;
    /// let mut reader = LogReader::new(&bytes[..])?;
    /// let header_end = reader.offset();
    /// reader.next();
    /// assert_eq!(reader.current_record_offset(), header_end);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn current_record_offset(&self) -> u64 {
        self.current
    }

    /// Whole records read so far.
    ///
    /// ```
    /// # use roadmap_monitor::{log::{LogHeader, LogReader, Recorder}, MonitorConfig};
    /// let bytes = Recorder::new(Vec::new(), &LogHeader::new(MonitorConfig::builder(3).build()?))?.finish()?;
    /// assert_eq!(LogReader::new(&bytes[..])?.records(), 0);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn records(&self) -> u64 {
        self.records
    }

    /// The events of the next record, `None` at the clean end of the file.
    ///
    /// # Errors
    ///
    /// [`LogError`] with the record's offset; after it the reader yields `None`.
    ///
    /// ```
    /// # use roadmap_monitor::{log::{LogHeader, LogReader, Recorder}, Event, MonitorConfig};
    /// let mut r = Recorder::new(Vec::new(), &LogHeader::new(MonitorConfig::builder(1).build()?))?;
    /// r.record(&Event::Checkpoint)?;
    /// let bytes = r.finish()?;
    /// let mut reader = LogReader::new(&bytes[..])?;
    /// assert_eq!(reader.next_record()?, Some(vec![Event::Checkpoint]));
    /// assert_eq!(reader.next_record()?, None);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn next_record(&mut self) -> Result<Option<Vec<Event>>, LogError> {
        if !self.next_payload()? {
            return Ok(None);
        }
        let mut events = Vec::new();
        decode_events(&self.payload, &mut events).expect("checked by next_payload");
        Ok(Some(events))
    }

    /// Reads the next record into `payload`, checked whole (CRC, every event decodes);
    /// `false` at the clean end. After an error, always `false`.
    fn next_payload(&mut self) -> Result<bool, LogError> {
        if self.done {
            return Ok(false);
        }
        let result = self.read_record();
        if !matches!(result, Ok(true)) {
            self.done = true;
        }
        result
    }

    fn read_record(&mut self) -> Result<bool, LogError> {
        let offset = self.offset;
        let io = |source| LogError::Io { offset, source };
        read_up_to(&mut self.reader, FRAME_BYTES as u64, &mut self.payload).map_err(io)?;
        if self.payload.is_empty() {
            return Ok(false);
        }
        let truncated = |needed: usize, available: usize| LogError::Truncated {
            offset,
            piece: "record",
            needed: needed as u64,
            available: available as u64,
        };
        if self.payload.len() < FRAME_BYTES {
            return Err(truncated(FRAME_BYTES, self.payload.len()));
        }
        let length = u32::from_le_bytes(self.payload[..4].try_into().expect("4 bytes"));
        let stored = u32::from_le_bytes(self.payload[4..8].try_into().expect("4 bytes"));
        if length > MAX_RECORD_BYTES {
            return Err(LogError::TooLarge {
                offset,
                length,
                max: MAX_RECORD_BYTES,
            });
        }
        if length == 0 {
            return Err(LogError::Decode {
                offset,
                message: "empty record".into(),
            });
        }
        read_up_to(&mut self.reader, length as u64, &mut self.payload).map_err(io)?;
        if self.payload.len() < length as usize {
            return Err(truncated(
                FRAME_BYTES + length as usize,
                FRAME_BYTES + self.payload.len(),
            ));
        }
        let computed = crc32fast::hash(&self.payload);
        if computed != stored {
            return Err(LogError::Checksum {
                offset,
                piece: "record",
                stored,
                computed,
            });
        }
        check_events(&self.payload).map_err(|(at, message)| LogError::Decode {
            offset: offset + (FRAME_BYTES + at) as u64,
            message: format!("the event here {message}"),
        })?;
        self.offset += (FRAME_BYTES + length as usize) as u64;
        self.records += 1;
        Ok(true)
    }

    /// Reads every whole record to the end, or to the first error, which is kept in
    /// [`ReadLog::stop`].
    ///
    /// ```
    /// # use roadmap_monitor::{log::{LogHeader, LogReader, Recorder}, Event, MonitorConfig};
    /// let mut r = Recorder::new(Vec::new(), &LogHeader::new(MonitorConfig::builder(1).build()?))?;
    /// r.record(&Event::Checkpoint)?;
    /// let mut bytes = r.finish()?;
    /// let last = bytes.len() - 1;
    /// bytes[last] ^= 0xff; // corrupt the only record
    /// let log = LogReader::new(&bytes[..])?.read_all();
    /// assert!(log.events.is_empty());
    /// assert_eq!(log.stop.unwrap().offset(), log.end_offset);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn read_all(mut self) -> ReadLog {
        let mut events: Vec<Event> = Vec::new();
        while let Some(Ok(event)) = self.cursor.next(&self.record) {
            events.push(event);
        }
        let stop = loop {
            match self.next_record() {
                Ok(Some(record)) => events.extend(record),
                Ok(None) => break None,
                Err(e) => break Some(e),
            }
        };
        ReadLog {
            header: self.header,
            events,
            records: self.records,
            end_offset: self.offset,
            stop,
        }
    }
}

fn check_version(preamble: &[u8]) -> Result<(), LogError> {
    let version = u16::from_le_bytes([preamble[8], preamble[9]]);
    let flags = u16::from_le_bytes([preamble[10], preamble[11]]);
    if version != LOG_VERSION || flags != 0 {
        return Err(LogError::Unsupported { version, flags });
    }
    Ok(())
}

/// Event by event; a record is checked whole before its first event is yielded, so a
/// corrupted record yields none of its events, and its events are then built one at a
/// time (memory stays near the record's size, however many small events it holds).
/// After an error, `None`.
impl<R: Read> Iterator for LogReader<R> {
    type Item = Result<Event, LogError>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if let Some(event) = self.cursor.next(&self.record) {
                return Some(Ok(event.expect("checked by next_payload")));
            }
            let offset = self.offset;
            match self.next_payload() {
                Ok(true) => {
                    self.current = offset;
                    std::mem::swap(&mut self.record, &mut self.payload);
                    self.cursor = EventCursor::new();
                }
                Ok(false) => return None,
                Err(e) => return Some(Err(e)),
            }
        }
    }
}
