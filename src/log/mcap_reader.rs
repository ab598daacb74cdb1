//! Reading a run back from an MCAP file, whole or cut short, with the `mcap` crate's
//! streaming (linear) reader: a file whose recorder was killed has no summary section,
//! and every whole chunk before the cut still reads.

use super::format::{EventCursor, LogHeader, MAX_HEADER_BYTES};
use super::mcap_writer::{
    CHECKPOINTS_TOPIC, EVENTS_ENCODING, EVENTS_SCHEMA, EVENTS_TOPIC, HEADER_METADATA,
};
use crate::config::PortableConfig;
use crate::event::Event;
use mcap::records::{Channel, ChunkHeader, MessageHeader, Record, op};
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};
use std::collections::HashMap;
use std::fmt;
use std::io::{self, Read};

/// Bytes of a record's opcode and length.
const RECORD_PREFIX: u64 = 9;
/// Bytes of a message record's header (channel, sequence, log and publish times).
const MESSAGE_HEADER_BYTES: u64 = 2 + 4 + 8 + 8;
/// The most bytes handed to the linear reader at once: a forged length makes it ask for
/// more, and the buffer then grows only as data arrives.
const READ_BYTES: usize = 1 << 16;

/// What is wrong with an MCAP recording, and where: the byte offset of the record, and
/// for a message its channel and log time.
#[derive(Debug)]
pub enum McapReadError {
    /// Reading the file failed.
    Io {
        /// Offset of the record being read.
        offset: u64,
        /// Why.
        source: io::Error,
    },
    /// The file ends inside a record or before the data section's end: a recording cut
    /// short (a killed recorder, a copy in progress). Every chunk before it is whole.
    Truncated {
        /// Offset of the record that is cut.
        offset: u64,
    },
    /// A record or chunk that is not sound: a bad magic, a chunk checksum mismatch, a
    /// record that does not parse, a compression this build does not read.
    Corrupt {
        /// Offset of the record or chunk.
        offset: u64,
        /// What is wrong.
        message: String,
    },
    /// A roadmap channel whose schema or message encoding is not the one this build
    /// reads.
    WrongSchema {
        /// Offset of the channel record.
        offset: u64,
        /// The channel's topic.
        channel: String,
        /// What was found.
        found: String,
    },
    /// A message of a roadmap channel that does not decode.
    Decode {
        /// Offset of the failing bytes.
        offset: u64,
        /// The channel's topic.
        channel: String,
        /// The message's log time.
        log_time: u64,
        /// What the decoder said.
        message: String,
    },
    /// The run's settings (the `roadmap_monitor.header` metadata) do not decode or
    /// validate.
    Header {
        /// Offset of the metadata record.
        offset: u64,
        /// What is wrong.
        message: String,
    },
    /// The file holds no roadmap event channel: an MCAP file of another tool.
    NoRoadmapChannel,
}

impl McapReadError {
    /// Whether the file was merely cut short (every chunk before the offset is whole).
    ///
    /// ```
    /// use roadmap_monitor::log::McapReadError;
    /// assert!(McapReadError::Truncated { offset: 8 }.is_truncation());
    /// assert!(!McapReadError::NoRoadmapChannel.is_truncation());
    /// ```
    pub fn is_truncation(&self) -> bool {
        matches!(self, Self::Truncated { .. })
    }
}

impl fmt::Display for McapReadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Io { offset, source } => write!(f, "byte {offset}: read failed: {source}"),
            Self::Truncated { offset } => write!(
                f,
                "byte {offset}: the MCAP file ends inside a record (a recording cut short; every chunk before it was read)"
            ),
            Self::Corrupt { offset, message } => write!(f, "byte {offset}: {message}"),
            Self::WrongSchema {
                offset,
                channel,
                found,
            } if channel == EVENTS_TOPIC => write!(
                f,
                "channel {channel}: byte {offset}: wrong schema: {found} (this build reads schema {EVENTS_SCHEMA}, encoding {EVENTS_ENCODING})"
            ),
            Self::WrongSchema {
                offset,
                channel,
                found,
            } => write!(
                f,
                "channel {channel}: byte {offset}: wrong schema: {found} (this build reads the checkpoint reports as json)"
            ),
            Self::Decode {
                offset,
                channel,
                log_time,
                message,
            } => write!(
                f,
                "channel {channel}: message at log time {log_time}: byte {offset}: does not decode: {message}"
            ),
            Self::Header { offset, message } => {
                write!(f, "byte {offset}: metadata {HEADER_METADATA}: {message}")
            }
            Self::NoRoadmapChannel => write!(
                f,
                "no roadmap channel: an MCAP file without a {EVENTS_TOPIC} channel is not a roadmap-monitor recording"
            ),
        }
    }
}

impl std::error::Error for McapReadError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Io { source, .. } => Some(source),
            _ => None,
        }
    }
}

/// Where an event came from: its message's byte offset and log time.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct MessagePosition {
    pub(crate) offset: u64,
    pub(crate) log_time: u64,
}

struct ChannelInfo {
    topic: String,
}

/// An event message being decoded: where its data lies in [`Open::bytes`], how far the
/// decoding is, and where it is in the file.
struct OpenMessage {
    data: std::ops::Range<usize>,
    cursor: EventCursor,
    position: MessagePosition,
    /// File offset of the message's data.
    data_at: u64,
    topic: String,
}

/// Bytes being read: a chunk's records, walked one at a time, or one top-level event
/// message. Owned (copied out of the linear reader), so that events can be yielded one
/// at a time: memory stays near twice the largest record, however many events it holds.
struct Open {
    bytes: Vec<u8>,
    /// File offset of `bytes[0]`.
    base: u64,
    /// Offset of the chunk record, when `bytes` are a chunk's records.
    chunk: Option<u64>,
    /// The next record of the chunk.
    at: usize,
    message: Option<OpenMessage>,
}

/// A message of the event channel whose events are to be read: its data within the
/// record body, and where it is.
struct StartMessage {
    data: std::ops::Range<usize>,
    position: MessagePosition,
    data_at: u64,
    topic: String,
}

/// Everything but the byte source: what records have said so far.
#[derive(Default)]
struct State {
    schemas: HashMap<u16, (String, String)>,
    channels: HashMap<u16, ChannelInfo>,
    events_channel: Option<u16>,
    header: Option<LogHeader>,
    open: Option<Open>,
    /// Events decoded from the event channel so far: in a file this crate wrote, each
    /// event message's log time must equal it, so that no damaged record hides a chunk.
    events_decoded: u64,
    /// Offset of the next top-level record.
    offset: u64,
    data_end: bool,
}

/// The name of a record kind, for errors.
fn record_name(opcode: u8) -> String {
    match opcode {
        op::HEADER => "header".into(),
        op::FOOTER => "footer".into(),
        op::SCHEMA => "schema".into(),
        op::CHANNEL => "channel".into(),
        op::MESSAGE => "message".into(),
        op::CHUNK => "chunk".into(),
        op::MESSAGE_INDEX => "message index".into(),
        op::CHUNK_INDEX => "chunk index".into(),
        op::ATTACHMENT => "attachment".into(),
        op::ATTACHMENT_INDEX => "attachment index".into(),
        op::STATISTICS => "statistics".into(),
        op::METADATA => "metadata".into(),
        op::METADATA_INDEX => "metadata index".into(),
        op::SUMMARY_OFFSET => "summary offset".into(),
        op::DATA_END => "data end".into(),
        other => format!("{other:#04x}"),
    }
}

impl State {
    /// Takes in one record at `offset`; a chunk becomes [`State::open`], and a message
    /// of the event channel is returned to be read event by event.
    fn record(
        &mut self,
        offset: u64,
        opcode: u8,
        body: &[u8],
    ) -> Result<Option<StartMessage>, McapReadError> {
        let record = mcap::parse_record(opcode, body).map_err(|e| McapReadError::Corrupt {
            offset,
            message: format!("{} record does not parse: {e}", record_name(opcode)),
        })?;
        match record {
            Record::Schema { header, .. } => {
                self.schemas
                    .insert(header.id, (header.name, header.encoding));
            }
            Record::Channel(channel) => self.channel(offset, channel)?,
            Record::Message { header, data } => {
                let start = body.len() - data.len();
                return self.message(offset, &header, &data, start..body.len());
            }
            Record::Chunk { header, data } => {
                let records_at = offset + RECORD_PREFIX + (body.len() - data.len()) as u64;
                self.chunk(offset, records_at, &header, &data)?;
            }
            Record::Metadata(metadata) if metadata.name == HEADER_METADATA => {
                let header = parse_header(&metadata.metadata)
                    .map_err(|message| McapReadError::Header { offset, message })?;
                self.header = Some(header);
            }
            Record::DataEnd(_) => self.data_end = true,
            _ => {}
        }
        Ok(None)
    }

    fn channel(&mut self, offset: u64, channel: Channel) -> Result<(), McapReadError> {
        let wrong = |found: String| McapReadError::WrongSchema {
            offset,
            channel: channel.topic.clone(),
            found,
        };
        if channel.topic == EVENTS_TOPIC {
            let schema = self.schemas.get(&channel.schema_id);
            let schema_name = schema.map_or("(none)", |(name, _)| name.as_str());
            if channel.message_encoding != EVENTS_ENCODING || schema_name != EVENTS_SCHEMA {
                return Err(wrong(format!(
                    "schema {schema_name}, message encoding {}",
                    channel.message_encoding
                )));
            }
            match self.events_channel {
                Some(id) if id != channel.id => {
                    return Err(wrong(format!("a second event channel (id {})", channel.id)));
                }
                _ => self.events_channel = Some(channel.id),
            }
        } else if channel.topic == CHECKPOINTS_TOPIC && channel.message_encoding != "json" {
            return Err(wrong(format!(
                "message encoding {}, not json",
                channel.message_encoding
            )));
        }
        self.channels.insert(
            channel.id,
            ChannelInfo {
                topic: channel.topic,
            },
        );
        Ok(())
    }

    fn message(
        &mut self,
        offset: u64,
        header: &MessageHeader,
        data: &[u8],
        within: std::ops::Range<usize>,
    ) -> Result<Option<StartMessage>, McapReadError> {
        let Some(channel) = self.channels.get(&header.channel_id) else {
            // A message of a channel never announced cannot be a roadmap one.
            return Ok(None);
        };
        let topic = channel.topic.clone();
        let data_at = offset + RECORD_PREFIX + MESSAGE_HEADER_BYTES;
        let decode_error = |at: usize, message: String| McapReadError::Decode {
            offset: data_at + at as u64,
            channel: topic.clone(),
            log_time: header.log_time,
            message,
        };
        if Some(header.channel_id) == self.events_channel {
            if self.header.is_some() && header.log_time != self.events_decoded {
                return Err(decode_error(
                    0,
                    format!(
                        "it starts at event {} but {} events came before it: a damaged record hides messages",
                        header.log_time, self.events_decoded
                    ),
                ));
            }
            return Ok(Some(StartMessage {
                data: within,
                position: MessagePosition {
                    offset,
                    log_time: header.log_time,
                },
                data_at,
                topic,
            }));
        } else if topic == CHECKPOINTS_TOPIC {
            // Checked without building the JSON values: a report of any size costs no
            // memory beyond its bytes.
            let object = data
                .iter()
                .find(|b| !b.is_ascii_whitespace())
                .is_some_and(|&b| b == b'{');
            match serde_json::from_slice::<serde::de::IgnoredAny>(data) {
                Ok(_) if object => {}
                Ok(_) => return Err(decode_error(0, "not a JSON object".into())),
                Err(e) => return Err(decode_error(0, e.to_string())),
            }
        }
        Ok(None)
    }

    /// A chunk is checked whole (length, CRC) before any of its records is read; its
    /// records are then read one at a time ([`State::chunk_record`]).
    fn chunk(
        &mut self,
        offset: u64,
        records_at: u64,
        header: &ChunkHeader,
        data: &[u8],
    ) -> Result<(), McapReadError> {
        let corrupt = |message: String| McapReadError::Corrupt { offset, message };
        if !header.compression.is_empty() {
            return Err(corrupt(format!(
                "chunk compressed with {}, which this build does not read (roadmap-monitor writes uncompressed chunks)",
                header.compression
            )));
        }
        if data.len() as u64 != header.uncompressed_size {
            return Err(corrupt(format!(
                "chunk of {} bytes says it holds {}",
                data.len(),
                header.uncompressed_size
            )));
        }
        if header.uncompressed_crc != 0 {
            let computed = crc32fast::hash(data);
            if computed != header.uncompressed_crc {
                return Err(corrupt(format!(
                    "chunk checksum mismatch (stored {:08x}, computed {computed:08x})",
                    header.uncompressed_crc
                )));
            }
        }
        self.open = Some(Open {
            bytes: data.to_vec(),
            base: records_at,
            chunk: Some(offset),
            at: 0,
            message: None,
        });
        Ok(())
    }

    /// Reads the next record of the open chunk `open`. A chunk holds only schemas,
    /// channels and messages (the MCAP specification): any other record in one is an
    /// error, so that no data end or chunk inside a chunk ends or hides the reading.
    fn chunk_record(&mut self, open: &mut Open) -> Result<(), McapReadError> {
        let chunk_offset = open.chunk.expect("a chunk");
        let corrupt = |message: String| McapReadError::Corrupt {
            offset: chunk_offset,
            message,
        };
        let record_offset = open.base + open.at as u64;
        let rest = &open.bytes[open.at..];
        if rest.len() < RECORD_PREFIX as usize {
            return Err(corrupt(format!(
                "a record cut at byte {record_offset} inside the chunk"
            )));
        }
        let opcode = rest[0];
        let length = u64::from_le_bytes(rest[1..9].try_into().expect("8 bytes"));
        if length > (rest.len() - RECORD_PREFIX as usize) as u64 {
            return Err(corrupt(format!(
                "a record at byte {record_offset} of {length} bytes overruns the chunk"
            )));
        }
        if ![op::SCHEMA, op::CHANNEL, op::MESSAGE].contains(&opcode) {
            return Err(corrupt(format!(
                "a {} record inside the chunk at byte {record_offset} (a chunk holds only schemas, channels and messages)",
                record_name(opcode)
            )));
        }
        let body_at = open.at + RECORD_PREFIX as usize;
        let end = body_at + length as usize;
        open.at = end;
        if let Some(start) = self.record(record_offset, opcode, &open.bytes[body_at..end])? {
            open.message = Some(OpenMessage {
                data: body_at + start.data.start..body_at + start.data.end,
                cursor: EventCursor::new(),
                position: start.position,
                data_at: start.data_at,
                topic: start.topic,
            });
        }
        Ok(())
    }
}

/// The run's settings back from the metadata record (see `header_metadata`).
fn parse_header(map: &std::collections::BTreeMap<String, String>) -> Result<LogHeader, String> {
    let config = map.get("config").ok_or("no \"config\" entry")?;
    let portable: PortableConfig =
        serde_json::from_str(config).map_err(|e| format!("config: {e}"))?;
    let config = portable.into_config().map_err(|e| format!("config: {e}"))?;
    let mut header = LogHeader::new(config);
    header.scene = map.get("scene").cloned();
    header.scene_fingerprint = match map.get("scene_fingerprint") {
        Some(hex) => Some(
            u64::from_str_radix(hex, 16).map_err(|e| format!("scene_fingerprint {hex:?}: {e}"))?,
        ),
        None => None,
    };
    Ok(header)
}

/// Reads the roadmap events of an MCAP recording (docs/log-format.md) from any [`Read`],
/// in order, lazily: the header (the settings metadata) when created, then chunk after
/// chunk.
///
/// A chunk is checked whole (its CRC) before any of its events is yielded. A file cut
/// short (no data end record) yields every event of every whole chunk, then
/// [`McapReadError::Truncated`]; a corrupt chunk, a wrong schema or an undecodable message
/// yields what came before, then the error naming the byte offset (and the channel and
/// log time). No length field makes it allocate more than the input holds, and events are
/// built one at a time: memory stays near twice the largest record, however many events
/// it holds. O(file size).
///
/// ```
/// use roadmap_monitor::log::{EventRecorder, LogHeader, McapReader, McapRecorder};
/// use roadmap_monitor::{Event, MonitorConfig};
/// let mut r = McapRecorder::in_memory(&LogHeader::new(MonitorConfig::builder(1).build()?))?;
/// r.record_node(0, &[0.5])?;
/// r.flush()?;
/// let bytes = r.finish()?.into_inner();
/// let events: Vec<Event> = McapReader::new(&bytes[..])?.collect::<Result<_, _>>()?;
/// assert_eq!(events, vec![Event::Node { id: 0, q: vec![0.5] }]);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub struct McapReader<R> {
    input: R,
    linear: LinearReader,
    state: State,
    current: MessagePosition,
    /// The first event of a file without settings, read when it was opened.
    peeked: Option<Event>,
    done: bool,
}

impl<R> fmt::Debug for McapReader<R> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("McapReader")
            .field("offset", &self.state.offset)
            .field("header", &self.state.header)
            .finish()
    }
}

impl<R: Read> McapReader<R> {
    /// Reads up to the run's settings (or, in a file of another writer, the event
    /// channel).
    ///
    /// # Errors
    ///
    /// [`McapReadError`] when the start of the file is bad;
    /// [`McapReadError::NoRoadmapChannel`] for a whole file with no roadmap channel.
    ///
    /// ```
    /// use roadmap_monitor::log::McapReader;
    /// assert!(McapReader::new(&b"\x89MCAP0\r\n"[..]).unwrap_err().is_truncation());
    /// ```
    pub fn new(input: R) -> Result<Self, McapReadError> {
        let options = LinearReaderOptions::default()
            .with_emit_chunks(true)
            // The data end's CRC covers every record: a damaged one that parses as
            // something else is caught there at the latest.
            .with_validate_data_section_crc(true)
            .with_record_length_limit(MAX_HEADER_BYTES as usize + (1 << 20));
        let mut reader = Self {
            input,
            linear: LinearReader::new_with_options(options),
            state: State {
                offset: 8,
                ..State::default()
            },
            current: MessagePosition::default(),
            peeked: None,
            done: false,
        };
        // A file of another writer has no settings: read on to its first event, so that
        // a file that cannot be replayed says so when opened.
        while reader.state.header.is_none() {
            if let Some(event) = reader.message_event() {
                reader.peeked = Some(event?);
                break;
            }
            match reader.step() {
                Ok(true) => {}
                Ok(false) if reader.state.events_channel.is_none() => {
                    return Err(McapReadError::NoRoadmapChannel);
                }
                Ok(false) => break,
                Err(error) => return Err(error),
            }
        }
        Ok(reader)
    }

    /// The run's settings, when the file holds them (every file this crate writes does).
    ///
    /// ```
    /// use roadmap_monitor::log::{LogHeader, McapReader, McapRecorder};
    /// use roadmap_monitor::MonitorConfig;
    /// let r = McapRecorder::in_memory(&LogHeader::new(MonitorConfig::builder(3).build()?))?;
    /// let bytes = r.finish()?.into_inner();
    /// let reader = McapReader::new(&bytes[..])?;
    /// assert_eq!(reader.header().map(|h| h.config.dimension()), Some(3));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn header(&self) -> Option<&LogHeader> {
        self.state.header.as_ref()
    }

    pub(crate) fn message_position(&self) -> MessagePosition {
        self.current
    }

    /// The next event of the open event message, if one is open and has one left.
    fn message_event(&mut self) -> Option<Result<Event, McapReadError>> {
        let open = self.state.open.as_mut()?;
        let message = open.message.as_mut()?;
        match message.cursor.next(&open.bytes[message.data.clone()]) {
            Some(Ok(event)) => {
                self.state.events_decoded += 1;
                self.current = message.position;
                Some(Ok(event))
            }
            Some(Err((at, text))) => Some(Err(McapReadError::Decode {
                offset: message.data_at + at as u64,
                channel: message.topic.clone(),
                log_time: message.position.log_time,
                message: format!("the event at this byte {text}"),
            })),
            None => {
                open.message = None;
                None
            }
        }
    }

    /// Reads one record: the next of the open chunk, else the next top-level one;
    /// `false` at the end of the data section. Never called while an event message is
    /// open.
    fn step(&mut self) -> Result<bool, McapReadError> {
        if let Some(mut open) = self.state.open.take()
            && open.chunk.is_some()
            && open.at < open.bytes.len()
        {
            let read = self.state.chunk_record(&mut open);
            self.state.open = Some(open);
            read?;
            return Ok(true);
        }
        // Done with: its memory goes now.
        if self.state.data_end {
            return Ok(false);
        }
        loop {
            let offset = self.state.offset;
            match self.linear.next_event() {
                None => return Ok(false),
                Some(Ok(LinearReadEvent::ReadRequest(want))) => {
                    let buffer = self.linear.insert(want.clamp(1, READ_BYTES));
                    let got = loop {
                        match self.input.read(buffer) {
                            Err(e) if e.kind() == io::ErrorKind::Interrupted => continue,
                            other => break other,
                        }
                    };
                    let got = got.map_err(|source| McapReadError::Io { offset, source })?;
                    self.linear.notify_read(got);
                }
                Some(Ok(LinearReadEvent::Record { opcode, data })) => {
                    self.state.offset += RECORD_PREFIX + data.len() as u64;
                    if let Some(start) = self.state.record(offset, opcode, data)? {
                        let bytes = data[start.data].to_vec();
                        self.state.open = Some(Open {
                            base: start.data_at,
                            chunk: None,
                            at: bytes.len(),
                            message: Some(OpenMessage {
                                data: 0..bytes.len(),
                                cursor: EventCursor::new(),
                                position: start.position,
                                data_at: start.data_at,
                                topic: start.topic,
                            }),
                            bytes,
                        });
                    }
                    return Ok(!self.state.data_end);
                }
                Some(Err(mcap::McapError::UnexpectedEof)) => {
                    return Err(McapReadError::Truncated { offset });
                }
                Some(Err(e)) => {
                    return Err(McapReadError::Corrupt {
                        offset,
                        message: e.to_string(),
                    });
                }
            }
        }
    }
}

impl<R: Read> Iterator for McapReader<R> {
    type Item = Result<Event, McapReadError>;

    fn next(&mut self) -> Option<Self::Item> {
        if let Some(event) = self.peeked.take() {
            return Some(Ok(event));
        }
        loop {
            if self.done {
                return None;
            }
            if let Some(event) = self.message_event() {
                if event.is_err() {
                    self.done = true;
                }
                return Some(event);
            }
            match self.step() {
                Ok(true) => {}
                Ok(false) => {
                    self.done = true;
                    if self.state.events_channel.is_none() {
                        return Some(Err(McapReadError::NoRoadmapChannel));
                    }
                }
                Err(error) => {
                    self.done = true;
                    return Some(Err(error));
                }
            }
        }
    }
}
