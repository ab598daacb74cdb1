//! Writing a run as an MCAP file (docs/log-format.md, "MCAP recordings"): the event
//! stream in the binary log's payload encoding, one JSON message per checkpoint, and the
//! run's settings as a metadata record.

use super::batch::{BatchFormat, BatchedRecorder, EventBatch};
use super::event_recorder::RecordError;
use super::format::LogHeader;
use super::sync_file::{self, SyncFile};
use crate::config::PortableConfig;
use crate::report::{CheckpointReport, FieldKind};
use mcap::records::{MessageHeader, Metadata};
use std::collections::BTreeMap;
use std::fmt;
use std::io::{Cursor, Seek, Write};
use std::path::Path;

/// The first eight bytes of every MCAP file.
pub const MCAP_MAGIC: [u8; 8] = *b"\x89MCAP0\r\n";

/// The topic of the event stream.
pub const EVENTS_TOPIC: &str = "/roadmap/events";
/// The event channel's message encoding (and its schema's encoding): back-to-back events
/// of the binary log's record payload, format version 2.
pub const EVENTS_ENCODING: &str = "roadmap-monitor.events.v2";
/// The event channel's schema name.
pub const EVENTS_SCHEMA: &str = "roadmap_monitor.EventBatch";
/// The topic of the checkpoint reports.
pub const CHECKPOINTS_TOPIC: &str = "/roadmap/checkpoints";
/// The checkpoint channel's schema name (a JSON Schema; messages are JSON).
pub const CHECKPOINTS_SCHEMA: &str = "roadmap_monitor.Checkpoint";
/// The name of the metadata record holding the run's settings.
pub const HEADER_METADATA: &str = "roadmap_monitor.header";

/// The event schema's text: what a reader needs to decode the event channel.
const EVENTS_SCHEMA_TEXT: &str = "\
Back-to-back bincode 2 (standard config: little-endian, varint integers) values of
enum WireEvent {
    Node { id: u64, q: Vec<f64> },       // 0
    Edge { a: u64, b: u64 },             // 1
    RemoveEdge { a: u64, b: u64 },       // 2
    RemoveNode { id: u64 },              // 3
    Checkpoint,                          // 4
    EdgesFrom { a: u64, b: Vec<u64> },   // 5: edges (a, b[0]), (a, b[1]), ...
}
A varint is one byte below 251, else 251/252/253 and the value in 2/4/8 bytes.
The log time of a message is the 0-based index of its first event in the run.
See docs/log-format.md of roadmap-monitor.
";

/// The JSON Schema of a checkpoint message: [`CheckpointReport::to_json`].
pub(crate) fn checkpoint_schema() -> serde_json::Value {
    let mut properties = serde_json::Map::new();
    for field in crate::report::report_fields() {
        let schema = match field.kind {
            FieldKind::Count => serde_json::json!({ "type": "integer", "minimum": 0 }),
            FieldKind::Real => serde_json::json!({ "type": "number" }),
            FieldKind::Flag => serde_json::json!({ "type": "boolean" }),
            FieldKind::Text => serde_json::json!({ "type": ["string", "null"] }),
        };
        properties.insert(field.name, schema);
    }
    let required: Vec<String> = properties.keys().cloned().collect();
    serde_json::json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": CHECKPOINTS_SCHEMA,
        "description": "One roadmap-monitor checkpoint report: the figures of the roadmap, the revealing, trapped and new nodes against the previous checkpoint, the quiet run's evidence and the verdict; the log time is the index of the checkpoint event in the run.",
        "type": "object",
        "properties": properties,
        "required": required,
    })
}

/// The metadata record of `header`: the config as JSON (the binary log's portable form),
/// and the scene and its fingerprint when known.
pub(crate) fn header_metadata(header: &LogHeader) -> Result<BTreeMap<String, String>, String> {
    let mut map = BTreeMap::new();
    let config = PortableConfig::from_config(&header.config);
    map.insert(
        "config".into(),
        serde_json::to_string(&config).map_err(|e| e.to_string())?,
    );
    map.insert("dimension".into(), header.config.dimension().to_string());
    map.insert(
        "witnesses".into(),
        header.config.witness_count().to_string(),
    );
    map.insert(
        "usable_fraction".into(),
        header.config.usable_fraction().to_string(),
    );
    map.insert(
        "criterion".into(),
        serde_json::to_string(header.config.criterion()).map_err(|e| e.to_string())?,
    );
    if let Some(scene) = &header.scene {
        map.insert("scene".into(), scene.clone());
    }
    if let Some(fingerprint) = header.scene_fingerprint {
        map.insert("scene_fingerprint".into(), format!("{fingerprint:016x}"));
    }
    Ok(map)
}

/// Records a run as an MCAP file (docs/log-format.md): what a [`Recorder`](super::Recorder)
/// does for the binary log, in the container Foxglove, Rerun and the `mcap` libraries
/// read.
///
/// Events are gathered into one message of the event channel (the same bytes a binary
/// log record's payload holds) until it holds 64 KiB or a checkpoint comes; a checkpoint
/// also writes its report to the checkpoint channel, closes the MCAP chunk and flushes
/// the sink (for a [`SyncFile`], syncs it). So a process killed at any moment leaves a
/// file whose every flushed checkpoint reads back: chunks are written whole (the writer
/// does not seek back into them). [`finish`](Self::finish), or dropping the recorder,
/// writes the summary section and the closing magic.
///
/// ```
/// use roadmap_monitor::log::{open_events, EventRecorder, LogHeader, McapRecorder};
/// use roadmap_monitor::{space::BoxesSpace, Event, Monitor, MonitorConfig};
/// let config = MonitorConfig::builder(1).build()?;
/// let mut monitor = Monitor::new(config.clone(), BoxesSpace::unit(1))?;
/// let mut r = McapRecorder::new(std::io::Cursor::new(Vec::new()), &LogHeader::new(config))?;
/// monitor.add_node(0, &[0.5])?;
/// r.record_node(0, &[0.5])?;
/// r.record_checkpoint(&monitor.checkpoint())?;
/// let bytes = r.finish()?.into_inner();
/// assert!(bytes.starts_with(b"\x89MCAP0\r\n"));
/// # let path = std::env::temp_dir().join("roadmap-monitor-doc-mcap.mcap");
/// # std::fs::write(&path, &bytes)?;
/// let events: Vec<Event> = open_events(&path)?.collect::<Result<_, _>>()?;
/// assert_eq!(events, vec![Event::Node { id: 0, q: vec![0.5] }, Event::Checkpoint]);
/// # std::fs::remove_file(&path)?;
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub struct McapRecorder<W: Write + Seek> {
    /// The events message being filled.
    batch: EventBatch,
    out: McapChannels<W>,
}

/// The MCAP writer and its two channels, with the messages written to each.
pub struct McapChannels<W: Write + Seek> {
    writer: Option<mcap::Writer<W>>,
    events_channel: u16,
    checkpoints_channel: u16,
    event_messages: u32,
    checkpoint_messages: u32,
}

impl<W: Write + Seek> fmt::Debug for McapRecorder<W> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("McapRecorder")
            .field("events", &self.batch.events())
            .field("event_messages", &self.out.event_messages)
            .field("checkpoint_messages", &self.out.checkpoint_messages)
            .finish()
    }
}

impl McapRecorder<SyncFile> {
    /// Creates (or truncates) the MCAP file at `path` and writes its header and metadata;
    /// every checkpoint is then synced to disk.
    ///
    /// # Errors
    ///
    /// [`RecordError::Create`] or [`RecordError::Mcap`].
    ///
    /// ```
    /// use roadmap_monitor::{log::{LogHeader, McapRecorder}, MonitorConfig};
    /// let path = std::env::temp_dir().join("roadmap-monitor-doc-mcap-create.mcap");
    /// let r = McapRecorder::create(&path, &LogHeader::new(MonitorConfig::builder(2).build()?))?;
    /// r.finish()?;
    /// # std::fs::remove_file(&path)?;
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn create(path: impl AsRef<Path>, header: &LogHeader) -> Result<Self, RecordError> {
        Self::new(sync_file::create(path.as_ref())?, header)
    }
}

impl McapRecorder<Cursor<Vec<u8>>> {
    /// A recorder into memory (for tests and for sending a recording elsewhere).
    ///
    /// # Errors
    ///
    /// [`RecordError::Mcap`] when the header cannot be encoded.
    ///
    /// ```
    /// use roadmap_monitor::{log::{LogHeader, McapRecorder}, MonitorConfig};
    /// let r = McapRecorder::in_memory(&LogHeader::new(MonitorConfig::builder(2).build()?))?;
    /// assert!(r.finish()?.into_inner().ends_with(b"\x89MCAP0\r\n"));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn in_memory(header: &LogHeader) -> Result<Self, RecordError> {
        Self::new(Cursor::new(Vec::new()), header)
    }
}

fn mcap_error(log_time: u64) -> impl Fn(mcap::McapError) -> RecordError {
    move |e| RecordError::Mcap {
        log_time,
        // The crate's own wording of an I/O error drops its cause (a full disk).
        message: match &e {
            mcap::McapError::Io(io) => io.to_string(),
            other => other.to_string(),
        },
    }
}

impl<W: Write + Seek> McapRecorder<W> {
    /// A recorder writing to `sink`: writes the MCAP header, the metadata record, the two
    /// schemas and channels now, and flushes.
    ///
    /// # Errors
    ///
    /// [`RecordError::Mcap`] when the sink fails or the header cannot be encoded.
    ///
    /// ```
    /// use roadmap_monitor::{log::{LogHeader, McapRecorder}, MonitorConfig};
    /// let sink = std::io::Cursor::new(Vec::new());
    /// let r = McapRecorder::new(sink, &LogHeader::new(MonitorConfig::builder(2).build()?))?;
    /// assert!(r.finish()?.into_inner().starts_with(b"\x89MCAP0\r\n"));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn new(sink: W, header: &LogHeader) -> Result<Self, RecordError> {
        let metadata = header_metadata(header).map_err(RecordError::Header)?;
        let error = mcap_error(0);
        let options = mcap::WriteOptions::new()
            .compression(None)
            .profile("")
            .library(concat!("roadmap-monitor ", env!("CARGO_PKG_VERSION")))
            // Chunks are built in memory and written whole: a crash never leaves a chunk
            // whose length and CRC were still to be filled in.
            .disable_seeking(true);
        let mut writer = options.create(sink).map_err(&error)?;
        writer
            .write_metadata(&Metadata {
                name: HEADER_METADATA.into(),
                metadata,
            })
            .map_err(&error)?;
        let events_schema = writer
            .add_schema(
                EVENTS_SCHEMA,
                EVENTS_ENCODING,
                EVENTS_SCHEMA_TEXT.as_bytes(),
            )
            .map_err(&error)?;
        let events_channel = writer
            .add_channel(
                events_schema,
                EVENTS_TOPIC,
                EVENTS_ENCODING,
                &BTreeMap::new(),
            )
            .map_err(&error)?;
        let schema = serde_json::to_vec_pretty(&checkpoint_schema()).expect("a JSON value");
        let checkpoints_schema = writer
            .add_schema(CHECKPOINTS_SCHEMA, "jsonschema", &schema)
            .map_err(&error)?;
        let checkpoints_channel = writer
            .add_channel(
                checkpoints_schema,
                CHECKPOINTS_TOPIC,
                "json",
                &BTreeMap::new(),
            )
            .map_err(&error)?;
        writer.flush().map_err(&error)?;
        Ok(Self {
            batch: EventBatch::new(0, 0),
            out: McapChannels {
                writer: Some(writer),
                events_channel,
                checkpoints_channel,
                event_messages: 0,
                checkpoint_messages: 0,
            },
        })
    }

    /// The same recorder gathering event messages of about `bytes` bytes (at least 1, at
    /// most [`MAX_RECORD_BYTES`](super::MAX_RECORD_BYTES) less one event).
    ///
    /// ```
    /// use roadmap_monitor::{log::{EventRecorder, LogHeader, McapRecorder}, MonitorConfig};
    /// let header = LogHeader::new(MonitorConfig::builder(1).build()?);
    /// let mut r = McapRecorder::in_memory(&header)?.with_batch_bytes(1);
    /// r.record_node(0, &[0.0])?;
    /// r.record_node(1, &[1.0])?;
    /// assert_eq!(r.event_messages(), 2);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn with_batch_bytes(mut self, bytes: usize) -> Self {
        self.batch.set_batch_bytes(bytes);
        self
    }

    /// Messages written to the event channel so far. O(1).
    ///
    /// ```
    /// # use roadmap_monitor::{log::{LogHeader, McapRecorder}, MonitorConfig};
    /// let r = McapRecorder::in_memory(&LogHeader::new(MonitorConfig::builder(1).build()?))?;
    /// assert_eq!(r.event_messages(), 0);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn event_messages(&self) -> u32 {
        self.out.event_messages
    }

    /// Messages written to the checkpoint channel so far. O(1).
    ///
    /// ```
    /// # use roadmap_monitor::{log::{LogHeader, McapRecorder}, MonitorConfig};
    /// let r = McapRecorder::in_memory(&LogHeader::new(MonitorConfig::builder(1).build()?))?;
    /// assert_eq!(r.checkpoint_messages(), 0);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn checkpoint_messages(&self) -> u32 {
        self.out.checkpoint_messages
    }

    /// Writes the summary section and the closing magic, and gives the sink back.
    ///
    /// # Errors
    ///
    /// [`RecordError::Mcap`] when writing fails.
    ///
    /// ```
    /// # use roadmap_monitor::{log::{LogHeader, McapRecorder}, MonitorConfig};
    /// let r = McapRecorder::in_memory(&LogHeader::new(MonitorConfig::builder(1).build()?))?;
    /// let bytes = r.finish()?.into_inner();
    /// assert!(bytes.ends_with(b"\x89MCAP0\r\n"));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn finish(mut self) -> Result<W, RecordError> {
        self.write_pending()?;
        let mut writer = self
            .out
            .writer
            .take()
            .expect("the writer is there until finish");
        let events = self.batch.events();
        writer.finish().map_err(mcap_error(events))?;
        let mut sink = writer.into_inner();
        sink.flush().map_err(|e| mcap_error(events)(e.into()))?;
        Ok(sink)
    }
}

impl<W: Write + Seek> BatchedRecorder for McapRecorder<W> {
    type Format = McapChannels<W>;

    fn batch(&self) -> &EventBatch {
        &self.batch
    }

    fn parts(&mut self) -> (&mut EventBatch, &mut McapChannels<W>) {
        (&mut self.batch, &mut self.out)
    }
}

/// Each batch is one message of the event channel, at the log time of its first event; a
/// checkpoint's report is one message of the checkpoint channel, at its event's, and a
/// flush closes the MCAP chunk.
impl<W: Write + Seek> BatchFormat for McapChannels<W> {
    #[inline]
    fn write_batch(&mut self, message: &mut [u8], first: u64) -> Result<(), RecordError> {
        let header = MessageHeader {
            channel_id: self.events_channel,
            sequence: self.event_messages,
            log_time: first,
            publish_time: first,
        };
        if let Some(writer) = self.writer.as_mut() {
            writer
                .write_to_known_channel(&header, message)
                .map_err(mcap_error(first))?;
        }
        self.event_messages += 1;
        Ok(())
    }

    fn flush(&mut self, events: u64) -> Result<(), RecordError> {
        match self.writer.as_mut() {
            Some(writer) => writer.flush().map_err(mcap_error(events)),
            None => Ok(()),
        }
    }

    fn write_report(
        &mut self,
        log_time: u64,
        report: &CheckpointReport,
    ) -> Result<(), RecordError> {
        let json = report.to_json().to_string();
        let header = MessageHeader {
            channel_id: self.checkpoints_channel,
            sequence: self.checkpoint_messages,
            log_time,
            publish_time: log_time,
        };
        if let Some(writer) = self.writer.as_mut() {
            writer
                .write_to_known_channel(&header, json.as_bytes())
                .map_err(mcap_error(log_time))?;
        }
        self.checkpoint_messages += 1;
        Ok(())
    }
}

impl<W: Write + Seek> Drop for McapRecorder<W> {
    fn drop(&mut self) {
        if self.out.writer.is_some() {
            // The mcap writer's own drop then writes the summary.
            let _ = self.write_pending();
        }
    }
}
