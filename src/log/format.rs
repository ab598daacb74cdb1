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
// The reference that the hand encoder and decoder are tested against.
#[cfg_attr(not(test), allow(dead_code))]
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

/// One encoded event's fields, read without allocating; the states and edge lists stay in
/// the payload until an event is built.
#[derive(Clone, Copy)]
enum Wire {
    Node { id: u64, values: u64, at: usize },
    Pair { tag: u8, a: u64, b: u64 },
    RemoveNode { id: u64 },
    Checkpoint,
    EdgesFrom { a: u64, count: u64, at: usize },
}

/// A failed decode: the byte of the payload where the bad event starts, and what is wrong.
pub(crate) type DecodeFailure = (usize, String);

/// bincode 2's varint as [`put_varint`] writes it (and as bincode reads it: a longer form
/// than needed is accepted; 254 and 255 are no `u64`). `what` names the field.
fn varint(payload: &[u8], at: &mut usize, what: &str, wide: bool) -> Result<u64, String> {
    let Some(&marker) = payload.get(*at) else {
        return Err(format!("is cut short before its {what}"));
    };
    let width = match marker {
        0..=250 => {
            *at += 1;
            return Ok(marker as u64);
        }
        251 => 2,
        252 => 4,
        253 if wide => 8,
        other => {
            return Err(format!(
                "has a {what} starting with byte {other}, which starts no integer of that width"
            ));
        }
    };
    let bytes = payload
        .get(*at + 1..*at + 1 + width)
        .ok_or_else(|| format!("is cut short inside its {what}"))?;
    let mut full = [0u8; 8];
    full[..width].copy_from_slice(bytes);
    *at += 1 + width;
    Ok(u64::from_le_bytes(full))
}

/// Reads the event at `start`: its fields and where it ends. A state or an edge list is
/// checked whole (each edge's varint too), so that an event either decodes or fails
/// before any of it is used.
fn wire_at(payload: &[u8], start: usize) -> Result<(Wire, usize), String> {
    let mut at = start;
    let tag = varint(payload, &mut at, "kind", false)?;
    let wire = match tag {
        t if t == TAG_NODE as u64 => {
            let id = varint(payload, &mut at, "node id", true)?;
            let values = varint(payload, &mut at, "state length", true)?;
            let bytes = values
                .checked_mul(8)
                .filter(|&b| b <= (payload.len() - at) as u64)
                .ok_or_else(|| {
                    format!(
                        "has a state of {values} values, more than the {} bytes left hold",
                        payload.len() - at
                    )
                })?;
            let wire = Wire::Node { id, values, at };
            at += bytes as usize;
            wire
        }
        t if t == TAG_EDGE as u64 || t == TAG_REMOVE_EDGE as u64 => {
            let a = varint(payload, &mut at, "first node id", true)?;
            let b = varint(payload, &mut at, "second node id", true)?;
            Wire::Pair { tag: t as u8, a, b }
        }
        t if t == TAG_REMOVE_NODE as u64 => Wire::RemoveNode {
            id: varint(payload, &mut at, "node id", true)?,
        },
        t if t == TAG_CHECKPOINT as u64 => Wire::Checkpoint,
        t if t == TAG_EDGES_FROM as u64 => {
            let a = varint(payload, &mut at, "node id", true)?;
            let count = varint(payload, &mut at, "edge count", true)?;
            let first = at;
            for i in 0..count {
                varint(payload, &mut at, &format!("edge {i} of {count}"), true)?;
            }
            Wire::EdgesFrom {
                a,
                count,
                at: first,
            }
        }
        other => {
            return Err(format!(
                "is of unknown kind {other} (known: 0 node, 1 edge, 2 remove edge, 3 remove node, 4 checkpoint, 5 edges from one node)"
            ));
        }
    };
    Ok((wire, at))
}

/// The events of one payload, decoded one at a time as they are asked for, so that a
/// payload of millions of small events never lives in memory as events all at once.
/// The payload is passed to each call (it is owned by the reader's buffer).
#[derive(Debug, Default)]
pub(crate) struct EventCursor {
    at: usize,
    /// The edges of an `EdgesFrom` still to yield: from node `a`, `left` of them, the next
    /// at byte `next`.
    edges: Option<(u64, u64, usize)>,
}

impl EventCursor {
    /// A cursor at the start of a payload.
    pub(crate) fn new() -> Self {
        Self::default()
    }

    /// The next event of `payload`, `None` at its end. After an error the cursor stays at
    /// the bad event.
    pub(crate) fn next(&mut self, payload: &[u8]) -> Option<Result<Event, DecodeFailure>> {
        if let Some((a, left, next)) = &mut self.edges {
            let mut at = *next;
            // Checked when the event was read: it cannot fail now.
            let b = varint(payload, &mut at, "edge", true).unwrap_or_default();
            let a = *a;
            *left -= 1;
            *next = at;
            if *left == 0 {
                self.edges = None;
            }
            return Some(Ok(Event::Edge { a, b }));
        }
        loop {
            if self.at >= payload.len() {
                return None;
            }
            let (wire, end) = match wire_at(payload, self.at) {
                Ok(read) => read,
                Err(message) => return Some(Err((self.at, message))),
            };
            self.at = end;
            return Some(Ok(match wire {
                Wire::Node { id, values, at } => Event::Node {
                    id,
                    q: payload[at..at + values as usize * 8]
                        .chunks_exact(8)
                        .map(|b| f64::from_le_bytes(b.try_into().expect("8 bytes")))
                        .collect(),
                },
                Wire::Pair { tag, a, b } if tag == TAG_EDGE => Event::Edge { a, b },
                Wire::Pair { a, b, .. } => Event::RemoveEdge { a, b },
                Wire::RemoveNode { id } => Event::RemoveNode { id },
                Wire::Checkpoint => Event::Checkpoint,
                Wire::EdgesFrom { count: 0, .. } => continue,
                Wire::EdgesFrom { a, count, at } => {
                    self.edges = Some((a, count, at));
                    return self.next(payload);
                }
            }));
        }
    }
}

/// Checks that every event of `payload` decodes, without building any; returns how many
/// events it holds (each edge of an `EdgesFrom` counted).
pub(crate) fn check_events(payload: &[u8]) -> Result<u64, DecodeFailure> {
    let mut at = 0;
    let mut events = 0u64;
    while at < payload.len() {
        let (wire, end) = wire_at(payload, at).map_err(|message| (at, message))?;
        events += match wire {
            Wire::EdgesFrom { count, .. } => count,
            _ => 1,
        };
        at = end;
    }
    Ok(events)
}

/// Decodes every event of one record payload, or says at which byte of it decoding failed.
pub(crate) fn decode_events(payload: &[u8], out: &mut Vec<Event>) -> Result<(), DecodeFailure> {
    let mut cursor = EventCursor::new();
    while let Some(event) = cursor.next(payload) {
        out.push(event?);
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

    /// The hand decoder accepts and rejects exactly what bincode's serde decoding of
    /// [`WireEvent`] does, and yields the same events, on random and mutated payloads.
    #[test]
    fn hand_decoding_is_bincode() {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(26);
        let mut valid = Vec::new();
        encode_node(&mut valid, 300, &[0.5, f64::NAN]);
        encode_edges_from(&mut valid, 70_000, &[1, 251, 1 << 33]);
        encode_pair(&mut valid, TAG_REMOVE_EDGE, 2, 3);
        valid.push(TAG_CHECKPOINT);
        for case in 0..30_000 {
            let mut bytes = if case % 3 == 0 {
                (0..rng.random_range(0..24)).map(|_| rng.random()).collect()
            } else {
                valid.clone()
            };
            for _ in 0..rng.random_range(0..4) {
                if bytes.is_empty() {
                    break;
                }
                let at = rng.random_range(0..bytes.len());
                match rng.random_range(0..3) {
                    0 => {
                        bytes[at] = *[0u8, 4, 5, 250, 251, 252, 253, 254, 255]
                            .get(rng.random_range(0..9))
                            .unwrap()
                    }
                    1 => bytes.truncate(at),
                    _ => bytes[at] ^= 1 << rng.random_range(0..8),
                }
            }
            let mut theirs = Vec::new();
            let mut at = 0;
            let their_result = loop {
                if at >= bytes.len() {
                    break Ok(());
                }
                match bincode::serde::decode_from_slice::<WireEvent, _>(
                    &bytes[at..],
                    bincode_config(),
                ) {
                    Ok((WireEvent::Node { id, q }, used)) => {
                        theirs.push(Event::Node { id, q });
                        at += used;
                    }
                    Ok((WireEvent::Edge { a, b }, used)) => {
                        theirs.push(Event::Edge { a, b });
                        at += used;
                    }
                    Ok((WireEvent::RemoveEdge { a, b }, used)) => {
                        theirs.push(Event::RemoveEdge { a, b });
                        at += used;
                    }
                    Ok((WireEvent::RemoveNode { id }, used)) => {
                        theirs.push(Event::RemoveNode { id });
                        at += used;
                    }
                    Ok((WireEvent::Checkpoint, used)) => {
                        theirs.push(Event::Checkpoint);
                        at += used;
                    }
                    Ok((WireEvent::EdgesFrom { a, b }, used)) => {
                        theirs.extend(b.into_iter().map(|b| Event::Edge { a, b }));
                        at += used;
                    }
                    Err(_) => break Err(at),
                }
            };
            let mut mine = Vec::new();
            let my_result = decode_events(&bytes, &mut mine).map_err(|(at, _)| at);
            assert_eq!(my_result, their_result, "{bytes:?}");
            // NaN != NaN: compare the bits.
            assert_eq!(format!("{mine:?}"), format!("{theirs:?}"), "{bytes:?}");
            assert_eq!(check_events(&bytes).is_ok(), my_result.is_ok());
        }
    }
}
