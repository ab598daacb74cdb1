//! Events from a file of either kind: SPEC §5 JSON lines or the binary log.

use super::format::{LogHeader, LOG_MAGIC};
use super::reader::{LogError, LogReader};
use crate::event::Event;
use std::fmt;
use std::fs::File;
use std::io::{self, BufRead, BufReader};
use std::path::{Path, PathBuf};

/// A bad line of a JSON-lines event stream.
#[derive(Debug)]
pub struct JsonlError {
    /// The 1-based line number.
    pub line: u64,
    /// What is wrong with it (serde_json's message, naming the column or field), or the
    /// read error.
    pub message: String,
}

impl fmt::Display for JsonlError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "line {}: {}", self.line, self.message)
    }
}

impl std::error::Error for JsonlError {}

/// The events of a SPEC §5 JSON-lines stream, one per line, read lazily. Blank lines are
/// skipped; a line that is no event is an error naming the line, and ends the stream.
/// Bytes that are not UTF-8 are an error, not a panic. O(line length) memory.
///
/// ```
/// use roadmap_monitor::{log::JsonlEvents, Event};
/// let text = "{\"op\": \"node\", \"id\": 0, \"q\": [0.5]}\n\n{\"op\": \"checkpoint\"}\n{\"op\": 3}\n";
/// let mut events = JsonlEvents::new(text.as_bytes());
/// assert_eq!(events.next().unwrap()?, Event::Node { id: 0, q: vec![0.5] });
/// assert_eq!(events.next().unwrap()?, Event::Checkpoint);
/// assert_eq!(events.next().unwrap().unwrap_err().line, 4);
/// assert!(events.next().is_none());
/// # Ok::<(), roadmap_monitor::log::JsonlError>(())
/// ```
#[derive(Debug)]
pub struct JsonlEvents<R> {
    reader: R,
    line: u64,
    buffer: Vec<u8>,
    done: bool,
}

impl<R: BufRead> JsonlEvents<R> {
    /// Events read from `reader`.
    ///
    /// ```
    /// let mut none = roadmap_monitor::log::JsonlEvents::new(&b""[..]);
    /// assert!(none.next().is_none());
    /// ```
    pub fn new(reader: R) -> Self {
        Self {
            reader,
            line: 0,
            buffer: Vec::new(),
            done: false,
        }
    }

    /// The number of the last line read (1-based; 0 before the first).
    ///
    /// ```
    /// let mut events = roadmap_monitor::log::JsonlEvents::new(&b"{\"op\":\"checkpoint\"}\n"[..]);
    /// events.next();
    /// assert_eq!(events.line(), 1);
    /// ```
    pub fn line(&self) -> u64 {
        self.line
    }
}

impl<R: BufRead> Iterator for JsonlEvents<R> {
    type Item = Result<Event, JsonlError>;

    fn next(&mut self) -> Option<Self::Item> {
        while !self.done {
            self.buffer.clear();
            self.line += 1;
            match self.reader.read_until(b'\n', &mut self.buffer) {
                Ok(0) => {
                    self.done = true;
                    return None;
                }
                Ok(_) => {}
                Err(e) => {
                    self.done = true;
                    return Some(Err(JsonlError {
                        line: self.line,
                        message: format!("read failed: {e}"),
                    }));
                }
            }
            if self.buffer.iter().all(u8::is_ascii_whitespace) {
                continue;
            }
            return Some(serde_json::from_slice(&self.buffer).map_err(|e| {
                self.done = true;
                JsonlError {
                    line: self.line,
                    message: e.to_string(),
                }
            }));
        }
        None
    }
}

/// Which kind of event file a source reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EventFormat {
    /// SPEC §5 JSON lines.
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
    /// A bad line of a JSON-lines file.
    Jsonl {
        /// The file.
        path: PathBuf,
        /// The line and what is wrong.
        error: JsonlError,
    },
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
            Self::Jsonl { path, error } => write!(f, "{}: {error}", path.display()),
            Self::Log { path, error } => write!(f, "{}: {error}", path.display()),
        }
    }
}

impl std::error::Error for EventsError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Open { source, .. } => Some(source),
            Self::Jsonl { error, .. } => Some(error),
            Self::Log { error, .. } => Some(error),
        }
    }
}

#[derive(Debug)]
enum Inner {
    Jsonl(JsonlEvents<BufReader<File>>),
    Binary(LogReader<BufReader<File>>),
}

/// The events of a file of either kind, in order, with the binary log's header when there
/// is one. Made by [`open_events`].
#[derive(Debug)]
pub struct EventSource {
    path: PathBuf,
    header: Option<LogHeader>,
    inner: Inner,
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

    /// Where reading is now: the line number (JSON lines) or byte offset (binary log).
    ///
    /// ```no_run
    /// # use roadmap_monitor::log::open_events;
    /// let mut source = open_events("run.jsonl")?;
    /// source.next();
    /// println!("at {}", source.position());
    /// # Ok::<(), roadmap_monitor::log::EventsError>(())
    /// ```
    pub fn position(&self) -> u64 {
        match &self.inner {
            Inner::Jsonl(j) => j.line(),
            Inner::Binary(b) => b.offset(),
        }
    }
}

impl Iterator for EventSource {
    type Item = Result<Event, EventsError>;

    fn next(&mut self) -> Option<Self::Item> {
        match &mut self.inner {
            Inner::Jsonl(j) => j.next().map(|r| {
                r.map_err(|error| EventsError::Jsonl {
                    path: self.path.clone(),
                    error,
                })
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
        })
    } else {
        Ok(EventSource {
            header: None,
            inner: Inner::Jsonl(JsonlEvents::new(reader)),
            path,
        })
    }
}
