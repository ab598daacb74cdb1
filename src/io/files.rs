use crate::event::Event;
use crate::roadmap::Roadmap;
use serde::Deserialize;
use std::fmt;
use std::io::{BufRead, Read};
use std::path::{Path, PathBuf};

/// A file that could not be read: its path, where in it, and what is wrong.
///
/// ```
/// let err = roadmap_monitor::io::parse_witnesses("w.json", r#"{"witnesses": [[0.5, "x"]]}"#).unwrap_err();
/// assert_eq!(err.field.as_deref(), Some("witnesses[0][1]"));
/// assert!(err.to_string().starts_with("w.json: witnesses[0][1]: "));
/// ```
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ReadError {
    /// The file.
    pub path: PathBuf,
    /// The 1-based line, for line-oriented files.
    pub line: Option<usize>,
    /// The field, as a path such as `nodes[3].q[1]`.
    pub field: Option<String>,
    /// What is wrong.
    pub message: String,
}

impl ReadError {
    /// An error at `path` with neither line nor field.
    ///
    /// ```
    /// let e = roadmap_monitor::io::ReadError::new("a.json", "cannot read");
    /// assert_eq!(e.to_string(), "a.json: cannot read");
    /// ```
    pub fn new(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        Self {
            path: path.into(),
            line: None,
            field: None,
            message: message.into(),
        }
    }

    /// The same error at a line.
    ///
    /// ```
    /// let e = roadmap_monitor::io::ReadError::new("e.jsonl", "bad").at_line(3);
    /// assert_eq!(e.to_string(), "e.jsonl: line 3: bad");
    /// ```
    pub fn at_line(mut self, line: usize) -> Self {
        self.line = Some(line);
        self
    }

    /// The same error at a field.
    ///
    /// ```
    /// let e = roadmap_monitor::io::ReadError::new("r.json", "bad").at_field("edges[0]");
    /// assert_eq!(e.to_string(), "r.json: edges[0]: bad");
    /// ```
    pub fn at_field(mut self, field: impl Into<String>) -> Self {
        self.field = Some(field.into());
        self
    }
}

impl fmt::Display for ReadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.path.display())?;
        if let Some(line) = self.line {
            write!(f, ": line {line}")?;
        }
        if let Some(field) = &self.field {
            write!(f, ": {field}")?;
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for ReadError {}

/// A roadmap file is the serialized [`Roadmap`]: nodes with ids and
/// configurations, and edges as id pairs.
///
/// ```
/// let r = roadmap_monitor::io::parse_roadmap("r.json", r#"{"nodes": [{"id": 0, "q": [0.1]}], "edges": []}"#)?;
/// assert_eq!(r.nodes.len(), 1);
/// # Ok::<(), roadmap_monitor::io::ReadError>(())
/// ```
pub type RoadmapFile = Roadmap;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct WitnessFile {
    witnesses: Vec<Vec<f64>>,
}

/// A `serde_json` error at the end of a value: text follows it.
fn trailing_text(error: &serde_json::Error) -> String {
    format!("text after the JSON value at column {}", error.column())
}

fn parse_json<T: for<'de> Deserialize<'de>>(path: &Path, text: &str) -> Result<T, ReadError> {
    let de = &mut serde_json::Deserializer::from_str(text);
    let value = serde_path_to_error::deserialize(&mut *de).map_err(|e| {
        let field = e.path().to_string();
        let inner = e.into_inner();
        let error = ReadError::new(path, inner.to_string());
        if field.is_empty() || field == "." {
            error
        } else {
            error.at_field(field)
        }
    })?;
    // A second value after the first would otherwise be dropped without a word.
    de.end()
        .map_err(|e| ReadError::new(path, trailing_text(&e)).at_line(e.line()))?;
    Ok(value)
}

/// The largest roadmap, witness or GraphML file read: 256 MiB of text (about ten million
/// nodes of a 6-D roadmap); parsing holds the text and the values at once.
pub const MAX_TEXT_FILE_BYTES: u64 = 256 << 20;

/// The longest line of a JSON-lines event file: 16 MiB, as the largest binary record
/// (one event of a state of two million values).
pub const MAX_EVENT_LINE_BYTES: u64 = 16 << 20;

/// Opens `path` for reading if it is a regular file: a device (`/dev/zero`), a FIFO, a
/// socket or a directory is refused, never read (a FIFO is opened without blocking to
/// tell). The error is the message alone, without the path.
pub(crate) fn open_regular(path: &Path) -> Result<std::fs::File, String> {
    let mut options = std::fs::OpenOptions::new();
    options.read(true);
    #[cfg(target_os = "linux")]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NONBLOCK);
    }
    let file = options
        .open(path)
        .map_err(|e| format!("cannot open: {e}"))?;
    let kind = file
        .metadata()
        .map_err(|e| format!("cannot open: {e}"))?
        .file_type();
    if kind.is_file() {
        return Ok(file);
    }
    let what = if kind.is_dir() {
        "a directory"
    } else {
        #[cfg(unix)]
        {
            use std::os::unix::fs::FileTypeExt;
            if kind.is_fifo() {
                "a FIFO"
            } else if kind.is_char_device() || kind.is_block_device() {
                "a device"
            } else if kind.is_socket() {
                "a socket"
            } else {
                "not a regular file"
            }
        }
        #[cfg(not(unix))]
        "not a regular file"
    };
    Err(format!("{what}, not a regular file: refused"))
}

/// The text of the regular file at `path`, refused when it holds more than `cap` bytes
/// (said in the message as `what`'s limit) or is not UTF-8. The error is the message
/// alone, without the path.
pub(crate) fn read_text_capped(path: &Path, cap: u64) -> Result<String, String> {
    use std::io::Read;
    let file = open_regular(path)?;
    let mut text = String::new();
    file.take(cap + 1)
        .read_to_string(&mut text)
        .map_err(|e| format!("cannot read: {e}"))?;
    if text.len() as u64 > cap {
        return Err(format!(
            "larger than {} MiB, the most this reader takes (docs/limits.md)",
            cap >> 20
        ));
    }
    Ok(text)
}

fn read_text(path: &Path) -> Result<String, ReadError> {
    read_text_capped(path, MAX_TEXT_FILE_BYTES).map_err(|e| ReadError::new(path, e))
}

/// The text of a GraphML (or any roadmap) file at `path`, with the limits of the other
/// readers.
///
/// # Errors
///
/// [`ReadError`] naming the file: not a regular file, too large, unreadable.
///
/// ```
/// assert!(roadmap_monitor::io::read_roadmap_text("/dev/zero").is_err());
/// ```
pub fn read_roadmap_text(path: impl AsRef<Path>) -> Result<String, ReadError> {
    read_text(path.as_ref())
}

/// Parses the text of a roadmap file; `path` names it in errors.
///
/// # Errors
///
/// [`ReadError`] naming the first bad field.
///
/// ```
/// let err = roadmap_monitor::io::parse_roadmap("r.json", r#"{"nodes": [{"id": 0}]}"#).unwrap_err();
/// assert_eq!(err.field.as_deref(), Some("nodes[0]"));
/// ```
pub fn parse_roadmap(path: impl AsRef<Path>, text: &str) -> Result<RoadmapFile, ReadError> {
    parse_json(path.as_ref(), text)
}

/// Reads a roadmap file.
///
/// # Errors
///
/// [`ReadError`]: the file cannot be read, or names its first bad field.
///
/// ```
/// assert!(roadmap_monitor::io::read_roadmap("/no/such/file.json").is_err());
/// ```
pub fn read_roadmap(path: impl AsRef<Path>) -> Result<RoadmapFile, ReadError> {
    let path = path.as_ref();
    parse_roadmap(path, &read_text(path)?)
}

/// Parses the text of a witness file; `path` names it in errors.
///
/// # Errors
///
/// [`ReadError`] naming the first bad field.
///
/// ```
/// let w = roadmap_monitor::io::parse_witnesses("w.json", r#"{"witnesses": [[0.5, 0.05]]}"#)?;
/// assert_eq!(w, vec![vec![0.5, 0.05]]);
/// # Ok::<(), roadmap_monitor::io::ReadError>(())
/// ```
pub fn parse_witnesses(path: impl AsRef<Path>, text: &str) -> Result<Vec<Vec<f64>>, ReadError> {
    parse_json::<WitnessFile>(path.as_ref(), text).map(|f| f.witnesses)
}

/// Reads a witness file.
///
/// # Errors
///
/// [`ReadError`]: the file cannot be read, or names its first bad field.
///
/// ```
/// assert!(roadmap_monitor::io::read_witnesses("/no/such/file.json").is_err());
/// ```
pub fn read_witnesses(path: impl AsRef<Path>) -> Result<Vec<Vec<f64>>, ReadError> {
    let path = path.as_ref();
    parse_witnesses(path, &read_text(path)?)
}

/// The fields any event line may have; which are required depends on `op`.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawEvent {
    op: String,
    id: Option<u64>,
    q: Option<Vec<f64>>,
    a: Option<u64>,
    b: Option<u64>,
}

/// Parses one line of a JSON-lines event stream: one [`Event`](crate::Event) as JSON.
///
/// # Errors
///
/// `(field, message)` for the first bad field (`None` for malformed JSON).
///
/// ```
/// use roadmap_monitor::{io::parse_event_line, Event};
/// assert_eq!(parse_event_line(r#"{"op": "edge", "a": 0, "b": 7}"#), Ok(Event::Edge { a: 0, b: 7 }));
/// let (field, _) = parse_event_line(r#"{"op": "edge", "a": 0}"#).unwrap_err();
/// assert_eq!(field.as_deref(), Some("b"));
/// ```
pub fn parse_event_line(line: &str) -> Result<Event, (Option<String>, String)> {
    let de = &mut serde_json::Deserializer::from_str(line);
    let raw: RawEvent = serde_path_to_error::deserialize(&mut *de).map_err(|e| {
        let field = e.path().to_string();
        let message = e.into_inner().to_string();
        (
            (!field.is_empty() && field != ".").then_some(field),
            message,
        )
    })?;
    // One event a line: a second object on the line would be lost.
    de.end().map_err(|e| (None, trailing_text(&e)))?;
    let need = |value: Option<u64>, name: &str| {
        value.ok_or((Some(name.to_string()), "missing".to_string()))
    };
    let extra = |present: bool, name: &str| -> Result<(), (Option<String>, String)> {
        if present {
            Err((
                Some(name.to_string()),
                format!("not a field of a {:?} event", raw.op),
            ))
        } else {
            Ok(())
        }
    };
    match raw.op.as_str() {
        "node" => {
            extra(raw.a.is_some(), "a")?;
            extra(raw.b.is_some(), "b")?;
            let id = need(raw.id, "id")?;
            let q = raw
                .q
                .clone()
                .ok_or((Some("q".to_string()), "missing".to_string()))?;
            Ok(Event::Node { id, q })
        }
        "edge" | "remove_edge" => {
            extra(raw.id.is_some(), "id")?;
            extra(raw.q.is_some(), "q")?;
            let (a, b) = (need(raw.a, "a")?, need(raw.b, "b")?);
            Ok(if raw.op == "edge" {
                Event::Edge { a, b }
            } else {
                Event::RemoveEdge { a, b }
            })
        }
        "remove_node" => {
            extra(raw.q.is_some(), "q")?;
            extra(raw.a.is_some(), "a")?;
            extra(raw.b.is_some(), "b")?;
            Ok(Event::RemoveNode {
                id: need(raw.id, "id")?,
            })
        }
        "checkpoint" => {
            extra(raw.id.is_some(), "id")?;
            extra(raw.q.is_some(), "q")?;
            extra(raw.a.is_some(), "a")?;
            extra(raw.b.is_some(), "b")?;
            Ok(Event::Checkpoint)
        }
        other => Err((
            Some("op".to_string()),
            format!("unknown op {other:?} (node, edge, remove_edge, remove_node, checkpoint)"),
        )),
    }
}

/// The events of a JSON-lines stream, one per non-blank line, each with its 1-based line
/// number. Reads lazily, so a stream of any length takes constant memory.
///
/// ```
/// use roadmap_monitor::{io::EventLines, Event};
/// let text = "{\"op\": \"node\", \"id\": 0, \"q\": [0.1]}\n\n{\"op\": \"checkpoint\"}\n";
/// let events: Vec<_> = EventLines::new("e.jsonl", text.as_bytes()).collect::<Result<_, _>>()?;
/// assert_eq!(events[1], (3, Event::Checkpoint));
/// # Ok::<(), roadmap_monitor::io::ReadError>(())
/// ```
pub struct EventLines<R> {
    path: PathBuf,
    reader: R,
    line: usize,
    buffer: String,
    failed: bool,
}

impl EventLines<std::io::BufReader<std::fs::File>> {
    /// Opens a JSON-lines event file.
    ///
    /// # Errors
    ///
    /// [`ReadError`] when the file cannot be opened.
    ///
    /// ```
    /// assert!(roadmap_monitor::io::EventLines::open("/no/such/events.jsonl").is_err());
    /// ```
    pub fn open(path: impl AsRef<Path>) -> Result<Self, ReadError> {
        let path = path.as_ref();
        let file = open_regular(path).map_err(|e| ReadError::new(path, e))?;
        Ok(Self::new(path, std::io::BufReader::new(file)))
    }
}

impl<R: BufRead> EventLines<R> {
    /// Events from any buffered reader; `path` names it in errors.
    ///
    /// ```
    /// let mut lines = roadmap_monitor::io::EventLines::new("x", &b"{\"op\": \"nope\"}"[..]);
    /// assert!(lines.next().unwrap().is_err());
    /// ```
    pub fn new(path: impl Into<PathBuf>, reader: R) -> Self {
        Self {
            path: path.into(),
            reader,
            line: 0,
            buffer: String::new(),
            failed: false,
        }
    }
}

impl<R: BufRead> Iterator for EventLines<R> {
    type Item = Result<(usize, Event), ReadError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.failed {
            return None;
        }
        loop {
            self.buffer.clear();
            self.line += 1;
            match (&mut self.reader)
                .take(MAX_EVENT_LINE_BYTES + 1)
                .read_line(&mut self.buffer)
            {
                Ok(0) => return None,
                Ok(n) if n as u64 > MAX_EVENT_LINE_BYTES => {
                    self.failed = true;
                    return Some(Err(ReadError::new(
                        &self.path,
                        format!(
                            "longer than {} MiB, the longest event line this reader takes (docs/limits.md)",
                            MAX_EVENT_LINE_BYTES >> 20
                        ),
                    )
                    .at_line(self.line)));
                }
                Ok(_) => {}
                Err(e) => {
                    self.failed = true;
                    return Some(Err(
                        ReadError::new(&self.path, format!("cannot read: {e}")).at_line(self.line)
                    ));
                }
            }
            let text = self.buffer.trim();
            if text.is_empty() {
                continue;
            }
            return Some(parse_event_line(text).map(|e| (self.line, e)).map_err(
                |(field, message)| {
                    self.failed = true;
                    let error = ReadError::new(&self.path, message).at_line(self.line);
                    match field {
                        Some(f) => error.at_field(f),
                        None => error,
                    }
                },
            ));
        }
    }
}
