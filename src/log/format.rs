//! The bytes of the binary event log (docs/log-format.md), shared by writer and reader.

use crate::config::{MonitorConfig, PortableConfig};
use crate::event::{Event, EventRef};
use serde::{Deserialize, Serialize};

/// The first eight bytes of every binary event log. The leading 0x89 is no ASCII and no
/// UTF-8 start byte, so a log can never be taken for JSON lines; the CR LF catches a
/// transfer that rewrote line ends.
pub const LOG_MAGIC: [u8; 8] = *b"\x89RMLOG\r\n";

/// The format version this crate writes and reads.
pub const LOG_VERSION: u16 = 2;

/// The largest record payload a reader accepts (and the writer ever makes): 16 MiB.
pub const MAX_RECORD_BYTES: u32 = 16 << 20;

/// The largest header payload a reader accepts: 1 GiB (the header holds the witnesses).
pub const MAX_HEADER_BYTES: u32 = 1 << 30;

/// Bytes before the header payload: magic, version, flags, length, CRC32.
pub(crate) const PREAMBLE_BYTES: usize = 8 + 2 + 2 + 4 + 4;

/// Bytes before each record payload: length, CRC32.
pub(crate) const FRAME_BYTES: usize = 8;

/// The bincode configuration of every payload: bincode 2's standard (little endian,
/// variable-length integers) with a limit, so that no length field makes the decoder
/// claim more than a record can hold.
pub(crate) fn bincode_config() -> bincode::config::Configuration<
    bincode::config::LittleEndian,
    bincode::config::Varint,
    bincode::config::Limit<{ MAX_HEADER_BYTES as usize }>,
> {
    bincode::config::standard().with_limit::<{ MAX_HEADER_BYTES as usize }>()
}

/// What a log says about the run before its first event: everything a replay needs but
/// the local planner itself (the scene is named, with its fingerprint, not embedded).
///
/// ```
/// use roadmap_monitor::{log::LogHeader, MonitorConfig};
/// let header = LogHeader::new(MonitorConfig::builder(2).build()?).with_scene("boxes-2d", 42);
/// assert_eq!(header.scene.as_deref(), Some("boxes-2d"));
/// assert_eq!(header.config.dimension(), 2);
/// # Ok::<(), roadmap_monitor::BuildError>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct LogHeader {
    /// The monitor's configuration (dimension, usable fraction and basis, witnesses,
    /// criterion).
    pub config: MonitorConfig,
    /// The scene as it was given (a built-in name or a file path), if known.
    pub scene: Option<String>,
    /// The scene's fingerprint ([`crate::catalogue::LoadedScene::fingerprint`]), if known.
    pub scene_fingerprint: Option<u64>,
}

impl LogHeader {
    /// A header for `config`, with no scene named.
    ///
    /// ```
    /// # use roadmap_monitor::{log::LogHeader, MonitorConfig};
    /// assert!(LogHeader::new(MonitorConfig::builder(1).build()?).scene.is_none());
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn new(config: MonitorConfig) -> Self {
        Self {
            config,
            scene: None,
            scene_fingerprint: None,
        }
    }

    /// The same header naming the scene `name` with `fingerprint`.
    ///
    /// ```
    /// # use roadmap_monitor::{log::LogHeader, MonitorConfig};
    /// let h = LogHeader::new(MonitorConfig::builder(1).build()?).with_scene("s", 7);
    /// assert_eq!(h.scene_fingerprint, Some(7));
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn with_scene(mut self, name: impl Into<String>, fingerprint: u64) -> Self {
        self.scene = Some(name.into());
        self.scene_fingerprint = Some(fingerprint);
        self
    }
}

#[derive(Serialize, Deserialize)]
pub(crate) struct HeaderBody {
    pub(crate) config: PortableConfig,
    pub(crate) scene: Option<String>,
    pub(crate) scene_fingerprint: Option<u64>,
}

/// One event as the payload holds it: bincode's serde encoding of this enum. The writer
/// encodes by hand ([`encode_event`]) to the same bytes; a test holds the two equal.
#[derive(Serialize, Deserialize, Debug, PartialEq)]
pub(crate) enum WireEvent {
    Node {
        id: u64,
        q: Vec<f64>,
    },
    Edge {
        a: u64,
        b: u64,
    },
    RemoveEdge {
        a: u64,
        b: u64,
    },
    RemoveNode {
        id: u64,
    },
    Checkpoint,
    /// Edges from `a` to each of `b`, in order: what a planner adds after connecting a
    /// node, in about half the bytes of one `Edge` per pair. Read back as `Edge` events.
    EdgesFrom {
        a: u64,
        b: Vec<u64>,
    },
}

pub(crate) const TAG_NODE: u8 = 0;
pub(crate) const TAG_EDGE: u8 = 1;
pub(crate) const TAG_REMOVE_EDGE: u8 = 2;
pub(crate) const TAG_REMOVE_NODE: u8 = 3;
pub(crate) const TAG_CHECKPOINT: u8 = 4;
pub(crate) const TAG_EDGES_FROM: u8 = 5;

/// bincode 2's variable-length integer: below 251 one byte, else a marker byte and the
/// value in 2, 4 or 8 little-endian bytes.
#[inline]
pub(crate) fn put_varint(out: &mut Vec<u8>, value: u64) {
    if value < 251 {
        out.push(value as u8);
    } else if value <= u16::MAX as u64 {
        out.push(251);
        out.extend_from_slice(&(value as u16).to_le_bytes());
    } else if value <= u32::MAX as u64 {
        out.push(252);
        out.extend_from_slice(&(value as u32).to_le_bytes());
    } else {
        out.push(253);
        out.extend_from_slice(&value.to_le_bytes());
    }
}

#[inline]
pub(crate) fn encode_node(out: &mut Vec<u8>, id: u64, q: &[f64]) {
    out.push(TAG_NODE);
    put_varint(out, id);
    put_varint(out, q.len() as u64);
    for x in q {
        out.extend_from_slice(&x.to_le_bytes());
    }
}

#[inline]
pub(crate) fn encode_pair(out: &mut Vec<u8>, tag: u8, a: u64, b: u64) {
    out.push(tag);
    put_varint(out, a);
    put_varint(out, b);
}

/// Appends the edges from `a` to each of `others` as one `EdgesFrom`.
#[inline]
pub(crate) fn encode_edges_from(out: &mut Vec<u8>, a: u64, others: &[u64]) {
    out.push(TAG_EDGES_FROM);
    put_varint(out, a);
    put_varint(out, others.len() as u64);
    for &b in others {
        put_varint(out, b);
    }
}

/// Appends `event` to `out` exactly as `bincode::serde::encode_to_vec(WireEvent)` would.
#[inline]
pub(crate) fn encode_event(out: &mut Vec<u8>, event: EventRef<'_>) {
    match event {
        EventRef::Node { id, q } => encode_node(out, id, q),
        EventRef::Edge { a, b } => encode_pair(out, TAG_EDGE, a, b),
        EventRef::RemoveEdge { a, b } => encode_pair(out, TAG_REMOVE_EDGE, a, b),
        EventRef::RemoveNode { id } => {
            out.push(TAG_REMOVE_NODE);
            put_varint(out, id);
        }
        EventRef::Checkpoint => out.push(TAG_CHECKPOINT),
    }
}

/// Decodes every event of one record payload, or says at which byte of it decoding failed.
pub(crate) fn decode_events(payload: &[u8], out: &mut Vec<Event>) -> Result<(), (usize, String)> {
    let mut at = 0;
    while at < payload.len() {
        match bincode::serde::decode_from_slice::<WireEvent, _>(&payload[at..], bincode_config()) {
            Ok((event, used)) => {
                match event {
                    WireEvent::Node { id, q } => out.push(Event::Node { id, q }),
                    WireEvent::Edge { a, b } => out.push(Event::Edge { a, b }),
                    WireEvent::RemoveEdge { a, b } => out.push(Event::RemoveEdge { a, b }),
                    WireEvent::RemoveNode { id } => out.push(Event::RemoveNode { id }),
                    WireEvent::Checkpoint => out.push(Event::Checkpoint),
                    WireEvent::EdgesFrom { a, b } => {
                        out.extend(b.into_iter().map(|b| Event::Edge { a, b }))
                    }
                }
                at += used;
            }
            Err(e) => return Err((at, e.to_string())),
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_encoding_is_bincode() {
        let ids = [
            0u64,
            1,
            250,
            251,
            65_535,
            65_536,
            u32::MAX as u64,
            1 << 40,
            u64::MAX,
        ];
        for &id in &ids {
            let cases = [
                (
                    Event::Node {
                        id,
                        q: vec![0.5, -1.0, f64::MAX],
                    },
                    WireEvent::Node {
                        id,
                        q: vec![0.5, -1.0, f64::MAX],
                    },
                ),
                (Event::Edge { a: id, b: 7 }, WireEvent::Edge { a: id, b: 7 }),
                (
                    Event::RemoveEdge { a: 3, b: id },
                    WireEvent::RemoveEdge { a: 3, b: id },
                ),
                (Event::RemoveNode { id }, WireEvent::RemoveNode { id }),
                (Event::Checkpoint, WireEvent::Checkpoint),
            ];
            for (event, wire) in cases {
                let mut mine = Vec::new();
                encode_event(&mut mine, EventRef::from_event(&event));
                let theirs = bincode::serde::encode_to_vec(&wire, bincode_config()).unwrap();
                assert_eq!(mine, theirs, "{event:?}");
                let mut back = Vec::new();
                decode_events(&mine, &mut back).unwrap();
                assert_eq!(back, vec![event]);
            }
        }
    }

    #[test]
    fn edges_from_is_bincode_and_reads_as_edges() {
        for others in [vec![], vec![1u64], vec![3, 1 << 20, u64::MAX, 250, 251]] {
            let mut mine = Vec::new();
            encode_edges_from(&mut mine, 1 << 40, &others);
            let wire = WireEvent::EdgesFrom {
                a: 1 << 40,
                b: others.clone(),
            };
            assert_eq!(
                mine,
                bincode::serde::encode_to_vec(&wire, bincode_config()).unwrap()
            );
            let mut back = Vec::new();
            decode_events(&mine, &mut back).unwrap();
            let expected: Vec<Event> = others
                .iter()
                .map(|&b| Event::Edge { a: 1 << 40, b })
                .collect();
            assert_eq!(back, expected);
        }
    }
}
