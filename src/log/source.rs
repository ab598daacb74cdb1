//! Events from a file of either kind: docs/metrics.md §5 JSON lines or the binary log.

use super::format::{LOG_MAGIC, LogHeader};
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
    /// docs/metrics.md §5 JSON lines.
    Jsonl,
    /// The binary event log of docs/log-format.md.
    Binary,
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
}

impl fmt::Display for EventsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Open { path, source } => write!(f, "{}: {source}", path.display()),
            Self::Jsonl(error) => error.fmt(f),
            Self::Log { path, error } => write!(f, "{}: {error}", path.display()),
        }
    }
}

impl std::error::Error for EventsError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Open { source, .. } => Some(source),
            Self::Jsonl(error) => Some(error),
            Self::Log { error, .. } => Some(error),
        }
    }
}

enum Inner {
    Jsonl(EventLines<BufReader<File>>),
    Binary(LogReader<BufReader<File>>),
}

/// The events of a file of either kind, in order, with the binary log's header when there
/// is one. Made by [`open_events`].
pub struct EventSource {
    path: PathBuf,
    header: Option<LogHeader>,
    inner: Inner,
    /// The line of the last JSON event yielded.
    line: u64,
}

/// Where an event is in its file: a line of JSON lines, or the byte offset of the binary
/// record that holds it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EventPosition {
    /// The 1-based line.
    Line(u64),
    /// The offset of the record.
    Byte(u64),
}

impl fmt::Display for EventPosition {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Line(line) => write!(f, "line {line}"),
            Self::Byte(offset) => write!(f, "record at byte {offset}"),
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
        }
    }

    /// The binary log's header (config, witnesses, scene); `None` for JSON lines.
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
        }
    }
}

/// Opens an event file and tells its kind by its first byte: [`LOG_MAGIC`]'s 0x89 (which
/// no JSON text starts with) means the binary log, anything else JSON lines. The binary
/// header is read and checked now; events are read lazily as the source is iterated.
///
/// # Errors
///
/// [`EventsError::Open`] when the file cannot be read, [`EventsError::Log`] for a bad
/// binary header. Bad events come from the iterator.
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
    let file = File::open(&path).map_err(open_error)?;
    let mut reader = BufReader::with_capacity(1 << 16, file);
    let first = reader.fill_buf().map_err(open_error)?.first().copied();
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
