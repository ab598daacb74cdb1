//! MCAP files built byte by byte (the MCAP specification's record layouts), for files no
//! writer would make: records in chunks that do not belong there, huge messages, forged
//! lengths. Events are encoded with bincode's serde encoding of the wire enum that
//! docs/log-format.md describes, independently of the crate's own encoder.
#![allow(dead_code)]

use roadmap_monitor::Event;
use roadmap_monitor::log::{EVENTS_ENCODING, EVENTS_SCHEMA, EVENTS_TOPIC};

pub const MAGIC: &[u8] = b"\x89MCAP0\r\n";
pub const OP_HEADER: u8 = 0x01;
pub const OP_FOOTER: u8 = 0x02;
pub const OP_SCHEMA: u8 = 0x03;
pub const OP_CHANNEL: u8 = 0x04;
pub const OP_MESSAGE: u8 = 0x05;
pub const OP_CHUNK: u8 = 0x06;
pub const OP_METADATA: u8 = 0x0C;
pub const OP_DATA_END: u8 = 0x0F;

/// The wire enum of docs/log-format.md.
#[derive(serde::Serialize)]
pub enum Wire {
    Node { id: u64, q: Vec<f64> },
    Edge { a: u64, b: u64 },
    RemoveEdge { a: u64, b: u64 },
    RemoveNode { id: u64 },
    Checkpoint,
    EdgesFrom { a: u64, b: Vec<u64> },
}

pub fn encode(events: &[Event]) -> Vec<u8> {
    let mut out = Vec::new();
    for e in events {
        let wire = match e.clone() {
            Event::Node { id, q } => Wire::Node { id, q },
            Event::Edge { a, b } => Wire::Edge { a, b },
            Event::RemoveEdge { a, b } => Wire::RemoveEdge { a, b },
            Event::RemoveNode { id } => Wire::RemoveNode { id },
            Event::Checkpoint => Wire::Checkpoint,
        };
        out.extend(bincode::serde::encode_to_vec(&wire, bincode::config::standard()).unwrap());
    }
    out
}

pub fn record(opcode: u8, body: &[u8]) -> Vec<u8> {
    let mut out = vec![opcode];
    out.extend((body.len() as u64).to_le_bytes());
    out.extend(body);
    out
}

pub fn string(s: &str) -> Vec<u8> {
    let mut out = (s.len() as u32).to_le_bytes().to_vec();
    out.extend(s.as_bytes());
    out
}

pub fn header() -> Vec<u8> {
    let mut body = string("");
    body.extend(string("crafted"));
    record(OP_HEADER, &body)
}

pub fn schema(id: u16, name: &str, encoding: &str) -> Vec<u8> {
    let mut body = id.to_le_bytes().to_vec();
    body.extend(string(name));
    body.extend(string(encoding));
    body.extend(0u32.to_le_bytes());
    record(OP_SCHEMA, &body)
}

pub fn channel(id: u16, schema_id: u16, topic: &str, encoding: &str) -> Vec<u8> {
    let mut body = id.to_le_bytes().to_vec();
    body.extend(schema_id.to_le_bytes());
    body.extend(string(topic));
    body.extend(string(encoding));
    body.extend(0u32.to_le_bytes());
    record(OP_CHANNEL, &body)
}

/// The schema and channel (id 1) of the roadmap event stream.
pub fn event_channel() -> Vec<u8> {
    let mut out = schema(1, EVENTS_SCHEMA, EVENTS_ENCODING);
    out.extend(channel(1, 1, EVENTS_TOPIC, EVENTS_ENCODING));
    out
}

pub fn message(channel: u16, log_time: u64, data: &[u8]) -> Vec<u8> {
    let mut body = channel.to_le_bytes().to_vec();
    body.extend(0u32.to_le_bytes());
    body.extend(log_time.to_le_bytes());
    body.extend(log_time.to_le_bytes());
    body.extend(data);
    record(OP_MESSAGE, &body)
}

/// An uncompressed chunk of `records`, with their CRC when `crc`.
pub fn chunk(records: &[u8], crc: bool) -> Vec<u8> {
    let mut body = 0u64.to_le_bytes().to_vec();
    body.extend(0u64.to_le_bytes());
    body.extend((records.len() as u64).to_le_bytes());
    body.extend(if crc { crc32fast::hash(records) } else { 0 }.to_le_bytes());
    body.extend(string(""));
    body.extend((records.len() as u64).to_le_bytes());
    body.extend(records);
    record(OP_CHUNK, &body)
}

/// A data end record with no CRC (0: not checked).
pub fn data_end() -> Vec<u8> {
    record(OP_DATA_END, &0u32.to_le_bytes())
}

/// A whole file: magic, header, `data` records, data end, footer, magic.
pub fn file(data: &[u8]) -> Vec<u8> {
    let mut out = MAGIC.to_vec();
    out.extend(header());
    out.extend(data);
    out.extend(data_end());
    let mut footer = 0u64.to_le_bytes().to_vec();
    footer.extend(0u64.to_le_bytes());
    footer.extend(0u32.to_le_bytes());
    out.extend(record(OP_FOOTER, &footer));
    out.extend(MAGIC);
    out
}
