//! Events from a file of any kind: JSON lines (one event an object), the binary log, or an
//! MCAP recording: the one place event files are told apart and decoded.

use super::format::{LOG_MAGIC, LogHeader};
#[cfg(feature = "mcap")]
use super::mcap_reader::{McapReadError, McapReader};
use super::reader::{LogError, LogReader};
use crate::event::Event;
use crate::io::{EventLines, ReadError};
use std::fmt;
use std::fs::File;
use std::io::{self, BufRead, BufReader};
use std::path::{Path, PathBuf};

/// Which kind of event file a source reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EventFormat {
    /// JSON lines: one event an object (`{"op": "node", "id": 7, "q": [0.2, 0.5]}`).
    Jsonl,
    /// The binary event log of docs/log-format.md.
    Binary,
    /// An MCAP recording (docs/log-format.md, "MCAP recordings").
    Mcap,
}

/// A failed read of an event file, naming the file and the line (JSON lines) or byte
/// offset (binary log).
#[derive(Debug)]
pub enum EventsError {
    /// The file could not be opened or its first bytes read.
    Open {
        /// The file.
        path: PathBuf,
        /// Why.
        source: io::Error,
    },
    /// A bad line of a JSON-lines file (the error names file, line and field).
    Jsonl(ReadError),
    /// A bad or cut binary log.
    Log {
        /// The file.
        path: PathBuf,
        /// The offset and what is wrong.
        error: LogError,
    },
    /// A bad or cut MCAP recording, or an MCAP file with no roadmap channel.
    #[cfg(feature = "mcap")]
    Mcap {
        /// The file.
        path: PathBuf,
        /// The offset (channel, log time) and what is wrong.
        error: McapReadError,
    },
    /// An MCAP file, and this build has no MCAP support (the `mcap` feature is off).
    #[cfg(not(feature = "mcap"))]
    McapUnsupported {
        /// The file.
        path: PathBuf,
    },
}

impl EventsError {
    /// Whether the file was merely cut short (a binary log or MCAP file whose writer was
    /// killed): every event before the cut was read.
    ///
    /// ```no_run
    /// # use roadmap_monitor::log::open_events;
    /// for event in open_events("run.mcap")? {
    ///     if let Err(e) = event {
    ///         println!("{e} (cut short: {})", e.is_truncation());
    ///     }
    /// }
    /// # Ok::<(), roadmap_monitor::log::EventsError>(())
    /// ```
    pub fn is_truncation(&self) -> bool {
        match self {
            Self::Log { error, .. } => error.is_truncation(),
            #[cfg(feature = "mcap")]
            Self::Mcap { error, .. } => error.is_truncation(),
            _ => false,
        }
    }
}

impl fmt::Display for EventsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Open { path, source } => write!(f, "{}: {source}", path.display()),
            Self::Jsonl(error) => error.fmt(f),
            Self::Log { path, error } => write!(f, "{}: {error}", path.display()),
            #[cfg(feature = "mcap")]
            Self::Mcap { path, error } => write!(f, "{}: {error}", path.display()),
            #[cfg(not(feature = "mcap"))]
            Self::McapUnsupported { path } => write!(
                f,
                "{}: an MCAP file, and this build reads none (the `mcap` feature is off)",
                path.display()
            ),
        }
    }
}

impl std::error::Error for EventsError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Open { source, .. } => Some(source),
            Self::Jsonl(error) => Some(error),
            Self::Log { error, .. } => Some(error),
            #[cfg(feature = "mcap")]
            Self::Mcap { error, .. } => Some(error),
            #[cfg(not(feature = "mcap"))]
            Self::McapUnsupported { .. } => None,
        }
    }
}

enum Inner {
    Jsonl(EventLines<BufReader<File>>),
    Binary(LogReader<BufReader<File>>),
    /// Boxed: the linear reader's buffers make it several times the others' size.
    #[cfg(feature = "mcap")]
    Mcap(Box<McapReader<BufReader<File>>>),
}

/// The events of a file of any kind, in order, with the run's settings (the binary log's
/// header, an MCAP recording's metadata) when there are some. Made by [`open_events`].
pub struct EventSource {
    path: PathBuf,
    header: Option<LogHeader>,
    inner: Inner,
    /// The line of the last JSON event yielded.
    line: u64,
}

/// Where an event is in its file: a line of JSON lines, the byte offset of the binary
/// record that holds it, or the byte offset and log time of the MCAP message.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EventPosition {
    /// The 1-based line.
    Line(u64),
    /// The offset of the record.
    Byte(u64),
    /// The MCAP message: its offset and log time.
    Message {
        /// Offset of the message record.
        offset: u64,
        /// Its log time.
        log_time: u64,
    },
}

impl fmt::Display for EventPosition {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Line(line) => write!(f, "line {line}"),
            Self::Byte(offset) => write!(f, "record at byte {offset}"),
            Self::Message { offset, log_time } => {
                write!(f, "message at byte {offset} (log time {log_time})")
            }
        }
    }
}

impl EventSource {
    /// The file's kind.
    ///
    /// ```no_run
    /// # use roadmap_monitor::log::{open_events, EventFormat};
    /// assert_eq!(open_events("run.jsonl")?.format(), EventFormat::Jsonl);
    /// # Ok::<(), roadmap_monitor::log::EventsError>(())
    /// ```
    pub fn format(&self) -> EventFormat {
        match self.inner {
            Inner::Jsonl(_) => EventFormat::Jsonl,
            Inner::Binary(_) => EventFormat::Binary,
            #[cfg(feature = "mcap")]
            Inner::Mcap(_) => EventFormat::Mcap,
        }
    }

    /// The run's settings (config, witnesses, scene) from the binary log's header or the
    /// MCAP file's metadata; `None` for JSON lines.
    ///
    /// ```no_run
    /// # use roadmap_monitor::log::open_events;
    /// let source = open_events("run.rmlog")?;
    /// let dimension = source.header().map(|h| h.config.dimension());
    /// # Ok::<(), roadmap_monitor::log::EventsError>(())
    /// ```
    pub fn header(&self) -> Option<&LogHeader> {
        self.header.as_ref()
    }

    /// The file.
    ///
    /// ```no_run
    /// # use roadmap_monitor::log::open_events;
    /// assert!(open_events("run.rmlog")?.path().ends_with("run.rmlog"));
    /// # Ok::<(), roadmap_monitor::log::EventsError>(())
    /// ```
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Where the last event yielded is: its line (JSON lines) or its record's byte offset
    /// (binary log), for error messages.
    ///
    /// ```no_run
    /// # use roadmap_monitor::log::open_events;
    /// let mut source = open_events("run.jsonl")?;
    /// source.next();
    /// println!("at {}", source.position());
    /// # Ok::<(), roadmap_monitor::log::EventsError>(())
    /// ```
    pub fn position(&self) -> EventPosition {
        match &self.inner {
            Inner::Jsonl(_) => EventPosition::Line(self.line),
            Inner::Binary(b) => EventPosition::Byte(b.current_record_offset()),
            #[cfg(feature = "mcap")]
            Inner::Mcap(m) => {
                let at = m.message_position();
                EventPosition::Message {
                    offset: at.offset,
                    log_time: at.log_time,
                }
            }
        }
    }
}

impl fmt::Debug for EventSource {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("EventSource")
            .field("path", &self.path)
            .field("format", &self.format())
            .field("header", &self.header)
            .field("position", &self.position())
            .finish()
    }
}

impl Iterator for EventSource {
    type Item = Result<Event, EventsError>;

    fn next(&mut self) -> Option<Self::Item> {
        match &mut self.inner {
            Inner::Jsonl(j) => j.next().map(|r| match r {
                Ok((line, event)) => {
                    self.line = line as u64;
                    Ok(event)
                }
                Err(error) => Err(EventsError::Jsonl(error)),
            }),
            Inner::Binary(b) => b.next().map(|r| {
                r.map_err(|error| EventsError::Log {
                    path: self.path.clone(),
                    error,
                })
            }),
            #[cfg(feature = "mcap")]
            Inner::Mcap(m) => m.next().map(|r| {
                r.map_err(|error| EventsError::Mcap {
                    path: self.path.clone(),
                    error,
                })
            }),
        }
    }
}

/// Opens an event file and tells its kind by its first bytes: 0x89 (which no JSON text
/// starts with) then `M` means MCAP (`\x89MCAP0\r\n`), 0x89 otherwise the binary log
/// ([`LOG_MAGIC`]), anything else JSON lines. The binary header, or the MCAP file's
/// settings metadata, is read and checked now; events are read lazily as the source is
/// iterated.
///
/// # Errors
///
/// [`EventsError::Open`] when the file cannot be read, [`EventsError::Log`] for a bad
/// binary header, `EventsError::Mcap` for a bad start of an MCAP file or one with no
/// roadmap channel. Bad events come from the iterator.
///
/// ```
/// use roadmap_monitor::{log::{open_events, EventFormat}, Event};
/// let path = std::env::temp_dir().join("roadmap-monitor-doc-open.jsonl");
/// std::fs::write(&path, "{\"op\": \"checkpoint\"}\n")?;
/// let source = open_events(&path)?;
/// assert_eq!(source.format(), EventFormat::Jsonl);
/// let events: Vec<Event> = source.collect::<Result<_, _>>()?;
/// assert_eq!(events, vec![Event::Checkpoint]);
/// # std::fs::remove_file(&path)?;
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn open_events(path: impl AsRef<Path>) -> Result<EventSource, EventsError> {
    let path = path.as_ref().to_path_buf();
    let open_error = |source| EventsError::Open {
        path: path.clone(),
        source,
    };
    let file = crate::io::open_regular(&path).map_err(|message| EventsError::Open {
        path: path.clone(),
        source: io::Error::other(message),
    })?;
    let mut reader = BufReader::with_capacity(1 << 16, file);
    let start = reader.fill_buf().map_err(open_error)?;
    let first = start.first().copied();
    let is_mcap = first == Some(LOG_MAGIC[0]) && start.get(1) == Some(&b'M');
    if !is_mcap && path.extension().is_some_and(|e| e == "mcap") {
        // A name that promises MCAP is not read as (empty) JSON lines.
        return Err(open_error(io::Error::new(
            io::ErrorKind::InvalidData,
            if start.is_empty() {
                "an empty file, not an MCAP recording (it has no MCAP magic)"
            } else {
                "not an MCAP recording (it does not start with the MCAP magic)"
            },
        )));
    }
    if is_mcap {
        #[cfg(feature = "mcap")]
        {
            let mcap = McapReader::new(reader).map_err(|error| EventsError::Mcap {
                path: path.clone(),
                error,
            })?;
            return Ok(EventSource {
                header: mcap.header().cloned(),
                inner: Inner::Mcap(Box::new(mcap)),
                path,
                line: 0,
            });
        }
        #[cfg(not(feature = "mcap"))]
        return Err(EventsError::McapUnsupported { path });
    }
    if first == Some(LOG_MAGIC[0]) {
        let log = LogReader::new(reader).map_err(|error| EventsError::Log {
            path: path.clone(),
            error,
        })?;
        Ok(EventSource {
            header: Some(log.header().clone()),
            inner: Inner::Binary(log),
            path,
            line: 0,
        })
    } else {
        Ok(EventSource {
            header: None,
            inner: Inner::Jsonl(EventLines::new(path.clone(), reader)),
            path,
            line: 0,
        })
    }
}
