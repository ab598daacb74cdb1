//! The fixed-layout records a planner streams: shared by the in-process client and, with
//! the `ipc` feature, the iceoryx2 wire (where they carry `ZeroCopySend` and a stable type
//! name so that C, C++ and Python can match them).

use crate::report::{CheckpointNumbers, STOPPED_BY_LEN, field_text};
#[cfg(feature = "ipc")]
use iceoryx2::prelude::ZeroCopySend;

// SAFETY: `#[repr(C)]` of `u64` and `f64` fields only: no pointers, no padding, and any
// bytes are a valid value.
#[cfg(feature = "ipc")]
unsafe impl ZeroCopySend for CheckpointNumbers {}

/// The most values a configuration can have on the shared-memory path.
///
/// ```
/// assert_eq!(roadmap_monitor::client::MAX_DIMENSION, 32);
/// ```
pub const MAX_DIMENSION: usize = 32;

/// Version of the record layouts and service set; a [`Hello`] of another version is
/// refused. Version 2 packs node batches into [`NodeWord`]s (version 1 sent fixed
/// 272-byte node records); version 3 embeds the core's report numbers in the
/// [`ReportRecord`]; version 4 adds `ruled_out_chance` and `quiet_nodes` to them;
/// version 5 gives `stopped_by` the C ABI's room ([`STOPPED_BY_LEN`], 128 bytes) and
/// terminates every text field, and the numbers gain `witness_unreached` (a 648-byte
/// record).
///
/// ```
/// assert_eq!(roadmap_monitor::client::PROTOCOL_VERSION, 5);
/// ```
pub const PROTOCOL_VERSION: u32 = 5;

/// One 8-byte word of a node batch: a node id, or the bits of one configuration value
/// (`f64::to_bits`). The `nodes` stream's payload is a slice of these.
///
/// An add batch ([`BATCH_ADD`]) holds each node as `1 + d` words, its id then its `d`
/// values, `d` being the session's dimension (fixed by the [`Hello`]): 72 bytes for a 7-D
/// node where a fixed 32-value record would take 272. A removal batch ([`BATCH_REMOVE`])
/// holds ids only, one word per node. See [`node_batch_words`].
///
/// ```
/// use roadmap_monitor::client::NodeWord;
/// let mut batch = Vec::new();
/// NodeWord::push_node(&mut batch, 7, &[0.25, 0.5]);
/// assert_eq!(batch, [NodeWord::id(7), NodeWord::value(0.25), NodeWord::value(0.5)]);
/// assert_eq!((batch[0].as_id(), batch[2].as_value()), (7, 0.5));
/// ```
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(
    feature = "ipc",
    derive(ZeroCopySend),
    type_name("roadmap_monitor::NodeWord")
)]
pub struct NodeWord {
    /// The id, or the value's bits.
    pub bits: u64,
}

impl NodeWord {
    /// The word of a node id.
    ///
    /// ```
    /// assert_eq!(roadmap_monitor::client::NodeWord::id(3).bits, 3);
    /// ```
    pub fn id(id: u64) -> Self {
        Self { bits: id }
    }

    /// The word of a configuration value (its bits, NaN included).
    ///
    /// ```
    /// assert!(roadmap_monitor::client::NodeWord::value(f64::NAN).as_value().is_nan());
    /// ```
    pub fn value(value: f64) -> Self {
        Self {
            bits: value.to_bits(),
        }
    }

    /// The word read as a node id.
    ///
    /// ```
    /// assert_eq!(roadmap_monitor::client::NodeWord { bits: 9 }.as_id(), 9);
    /// ```
    pub fn as_id(self) -> u64 {
        self.bits
    }

    /// The word read as a configuration value.
    ///
    /// ```
    /// assert_eq!(roadmap_monitor::client::NodeWord::value(-1.5).as_value(), -1.5);
    /// ```
    pub fn as_value(self) -> f64 {
        f64::from_bits(self.bits)
    }

    /// Appends node `id` at `q` to an add batch: `1 + q.len()` words. O(d).
    ///
    /// ```
    /// let mut batch = Vec::new();
    /// roadmap_monitor::client::NodeWord::push_node(&mut batch, 1, &[0.5; 7]);
    /// assert_eq!(batch.len(), 8);
    /// ```
    pub fn push_node(batch: &mut Vec<Self>, id: u64, q: &[f64]) {
        batch.push(Self::id(id));
        batch.extend(q.iter().map(|&v| Self::value(v)));
    }
}

/// The slice length, in [`NodeWord`]s, of a node batch of `count` nodes of kind `kind` in a
/// `dimension`-D session: `count * (1 + dimension)` for [`BATCH_ADD`], `count` for
/// [`BATCH_REMOVE`] (ids only); `None` for an unknown kind or a length that overflows.
///
/// ```
/// use roadmap_monitor::client::{node_batch_words, BATCH_ADD, BATCH_REMOVE};
/// assert_eq!(node_batch_words(BATCH_ADD, 256, 7), Some(2048));
/// assert_eq!(node_batch_words(BATCH_REMOVE, 1, 7), Some(1));
/// assert_eq!(node_batch_words(77, 1, 7), None);
/// ```
pub fn node_batch_words(kind: u32, count: usize, dimension: usize) -> Option<usize> {
    match kind {
        BATCH_ADD => count.checked_mul(dimension.checked_add(1)?),
        BATCH_REMOVE => Some(count),
        _ => None,
    }
}

/// An undirected edge between nodes `a` and `b`. 16 bytes.
///
/// ```
/// let e = roadmap_monitor::client::EdgeRecord { a: 1, b: 2 };
/// assert_eq!(std::mem::size_of_val(&e), 16);
/// ```
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(
    feature = "ipc",
    derive(ZeroCopySend),
    type_name("roadmap_monitor::EdgeRecord")
)]
pub struct EdgeRecord {
    /// One endpoint.
    pub a: u64,
    /// The other endpoint.
    pub b: u64,
}

/// [`BatchHeader::kind`]: the records are insertions.
///
/// ```
/// assert_eq!(roadmap_monitor::client::BATCH_ADD, 1);
/// ```
pub const BATCH_ADD: u32 = 1;
/// [`BatchHeader::kind`]: the records are removals (`remove_node` / `remove_edge`).
///
/// ```
/// assert_eq!(roadmap_monitor::client::BATCH_REMOVE, 2);
/// ```
pub const BATCH_REMOVE: u32 = 2;

/// The header of a batch of nodes ([`NodeWord`]s) or edges ([`EdgeRecord`]s). 24 bytes.
///
/// `sequence` numbers every batch and control record of a session, over the node, edge
/// and control streams together, from 0: the receiver applies them in that order.
///
/// ```
/// let h = roadmap_monitor::client::BatchHeader { session: 1, sequence: 0, kind: roadmap_monitor::client::BATCH_ADD, count: 3 };
/// assert_eq!(std::mem::size_of_val(&h), 24);
/// ```
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(
    feature = "ipc",
    derive(ZeroCopySend),
    type_name("roadmap_monitor::BatchHeader")
)]
pub struct BatchHeader {
    /// The session the batch belongs to (from the [`Hello`]).
    pub session: u64,
    /// Position in the session's stream of batches and control records.
    pub sequence: u64,
    /// [`BATCH_ADD`] or [`BATCH_REMOVE`].
    pub kind: u32,
    /// The number of records (nodes or edges); the slice length must be
    /// [`node_batch_words`] of it for a node batch, and equal it for an edge batch.
    pub count: u32,
}

/// [`ControlRecord::kind`]: a checkpoint marker.
///
/// ```
/// assert_eq!(roadmap_monitor::client::CONTROL_CHECKPOINT, 1);
/// ```
pub const CONTROL_CHECKPOINT: u32 = 1;
/// [`ControlRecord::kind`]: the planner ends the session.
///
/// ```
/// assert_eq!(roadmap_monitor::client::CONTROL_GOODBYE, 2);
/// ```
pub const CONTROL_GOODBYE: u32 = 2;

/// A checkpoint marker, or the end of a session. 32 bytes.
///
/// ```
/// let c = roadmap_monitor::client::ControlRecord { session: 1, sequence: 4, number: 1, kind: roadmap_monitor::client::CONTROL_CHECKPOINT, reserved: 0 };
/// assert_eq!(std::mem::size_of_val(&c), 32);
/// ```
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(
    feature = "ipc",
    derive(ZeroCopySend),
    type_name("roadmap_monitor::ControlRecord")
)]
pub struct ControlRecord {
    /// The session.
    pub session: u64,
    /// Position in the session's stream (see [`BatchHeader::sequence`]).
    pub sequence: u64,
    /// For a checkpoint: its 1-based number as the planner counts them.
    pub number: u64,
    /// [`CONTROL_CHECKPOINT`] or [`CONTROL_GOODBYE`].
    pub kind: u32,
    /// Always 0.
    pub reserved: u32,
}

/// A witness configuration sent by the planner in its hello. 264 bytes.
///
/// ```
/// let w = roadmap_monitor::client::WitnessRecord::new(&[0.5, 0.5]).unwrap();
/// assert_eq!(w.configuration(), &[0.5, 0.5]);
/// ```
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(
    feature = "ipc",
    derive(ZeroCopySend),
    type_name("roadmap_monitor::WitnessRecord")
)]
pub struct WitnessRecord {
    /// How many of `values` are used.
    pub dimension: u32,
    /// Always 0.
    pub reserved: u32,
    /// The configuration, padded with zeros.
    pub values: [f64; MAX_DIMENSION],
}

impl WitnessRecord {
    /// A record for `q`, or `None` when it has more than [`MAX_DIMENSION`] values.
    ///
    /// ```
    /// assert!(roadmap_monitor::client::WitnessRecord::new(&[0.0; 40]).is_none());
    /// ```
    pub fn new(q: &[f64]) -> Option<Self> {
        if q.len() > MAX_DIMENSION {
            return None;
        }
        let mut values = [0.0; MAX_DIMENSION];
        values[..q.len()].copy_from_slice(q);
        Some(Self {
            dimension: q.len() as u32,
            reserved: 0,
            values,
        })
    }

    /// The configuration; empty when `dimension` is out of range.
    ///
    /// ```
    /// let mut w = roadmap_monitor::client::WitnessRecord::new(&[0.5]).unwrap();
    /// w.dimension = 40;
    /// assert!(w.configuration().is_empty());
    /// ```
    pub fn configuration(&self) -> &[f64] {
        self.values.get(..self.dimension as usize).unwrap_or(&[])
    }
}

/// Opens a session: the header of the hello message, whose payload is the planner's
/// witness records (possibly none). 48 bytes.
///
/// ```
/// let h = roadmap_monitor::client::Hello::default();
/// assert_eq!(std::mem::size_of_val(&h), 48);
/// ```
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
#[cfg_attr(
    feature = "ipc",
    derive(ZeroCopySend),
    type_name("roadmap_monitor::Hello")
)]
pub struct Hello {
    /// A number the planner picks for this session (nonzero), echoed in every report.
    pub session: u64,
    /// `LoadedScene::fingerprint` of the scene the planner plans in (0: do not check).
    pub scene_fingerprint: u64,
    /// High 64 bits of the planner's iceoryx2 node id (for dead-node detection).
    pub planner_node_high: u64,
    /// Low 64 bits of the planner's iceoryx2 node id.
    pub planner_node_low: u64,
    /// [`PROTOCOL_VERSION`].
    pub protocol_version: u32,
    /// The dimension `d` of the planner's configurations (1..=32): every node of the
    /// session is sent as `1 + d` [`NodeWord`]s.
    pub dimension: u32,
    /// The number of witness records that follow (0: the sidecar uses its own).
    pub witness_count: u32,
    /// Always 0.
    pub flags: u32,
}

/// [`ReportRecord::kind`]: the hello was accepted (checkpoint 0, figures of the empty roadmap).
///
/// ```
/// assert_eq!(roadmap_monitor::client::REPORT_ACCEPTED, 1);
/// ```
pub const REPORT_ACCEPTED: u32 = 1;
/// [`ReportRecord::kind`]: the hello was refused; `status` and `message` say why.
///
/// ```
/// assert_eq!(roadmap_monitor::client::REPORT_REFUSED, 2);
/// ```
pub const REPORT_REFUSED: u32 = 2;
/// [`ReportRecord::kind`]: the report of a checkpoint.
///
/// ```
/// assert_eq!(roadmap_monitor::client::REPORT_CHECKPOINT, 3);
/// ```
pub const REPORT_CHECKPOINT: u32 = 3;
/// [`ReportRecord::kind`]: the last report of a session whose planner left or died.
///
/// ```
/// assert_eq!(roadmap_monitor::client::REPORT_FINAL, 4);
/// ```
pub const REPORT_FINAL: u32 = 4;

/// [`ReportRecord::status`]: all is well.
///
/// ```
/// assert_eq!(roadmap_monitor::client::STATUS_OK, 0);
/// ```
pub const STATUS_OK: u32 = 0;
/// [`ReportRecord::status`]: the hello's dimension is not the sidecar scene's.
///
/// ```
/// assert_eq!(roadmap_monitor::client::STATUS_DIMENSION_MISMATCH, 1);
/// ```
pub const STATUS_DIMENSION_MISMATCH: u32 = 1;
/// [`ReportRecord::status`]: the hello's scene fingerprint is not the sidecar scene's.
///
/// ```
/// assert_eq!(roadmap_monitor::client::STATUS_SCENE_MISMATCH, 2);
/// ```
pub const STATUS_SCENE_MISMATCH: u32 = 2;
/// [`ReportRecord::status`]: the hello's protocol version is not [`PROTOCOL_VERSION`].
///
/// ```
/// assert_eq!(roadmap_monitor::client::STATUS_PROTOCOL_MISMATCH, 3);
/// ```
pub const STATUS_PROTOCOL_MISMATCH: u32 = 3;
/// [`ReportRecord::status`]: the hello's witnesses cannot be used.
///
/// ```
/// assert_eq!(roadmap_monitor::client::STATUS_BAD_WITNESSES, 4);
/// ```
pub const STATUS_BAD_WITNESSES: u32 = 4;
/// [`ReportRecord::status`]: the sidecar serves another session now.
///
/// ```
/// assert_eq!(roadmap_monitor::client::STATUS_BUSY, 5);
/// ```
pub const STATUS_BUSY: u32 = 5;

/// Length of [`ReportRecord::message`].
///
/// ```
/// assert_eq!(roadmap_monitor::client::MESSAGE_LEN, 256);
/// ```
pub const MESSAGE_LEN: usize = 256;

/// What the monitor says back: the report's numbers, `converged`, the criterion
/// that stopped it, and counts of rejected input. 648 bytes.
///
/// Text fields are UTF-8, cut at a character boundary and always NUL-terminated (a field
/// a peer sends without a NUL reads whole).
///
/// ```
/// let r = roadmap_monitor::client::ReportRecord::default();
/// assert_eq!(r.stopped_by_name(), None);
/// ```
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(
    feature = "ipc",
    derive(ZeroCopySend),
    type_name("roadmap_monitor::ReportRecord")
)]
pub struct ReportRecord {
    /// The session of the hello this answers.
    pub session: u64,
    /// Every number of the report, laid out as the core lays them out (its `checkpoint`
    /// is 0 for the hello's answer).
    pub numbers: CheckpointNumbers,
    /// Events applied so far in this session.
    pub accepted_events: u64,
    /// Node records refused (duplicate id, bad dimension, NaN, out of bounds).
    pub rejected_nodes: u64,
    /// Edge records refused (unknown node, self-loop).
    pub rejected_edges: u64,
    /// Removal records refused.
    pub rejected_removals: u64,
    /// Whole messages refused (wrong session, sequence, kind, or count).
    pub rejected_messages: u64,
    /// High 64 bits of the sidecar's iceoryx2 node id.
    pub sidecar_node_high: u64,
    /// Low 64 bits of the sidecar's iceoryx2 node id.
    pub sidecar_node_low: u64,
    /// [`REPORT_ACCEPTED`], [`REPORT_REFUSED`], [`REPORT_CHECKPOINT`] or [`REPORT_FINAL`].
    pub kind: u32,
    /// [`STATUS_OK`] or why the hello was refused.
    pub status: u32,
    /// 1 when converged, else 0.
    pub converged: u32,
    /// The monitor's dimension.
    pub dimension: u32,
    /// Name of the criterion that holds (empty: none).
    pub stopped_by: [u8; STOPPED_BY_LEN],
    /// Why a hello was refused, or the last rejection of this session.
    pub message: [u8; MESSAGE_LEN],
}

impl Default for ReportRecord {
    fn default() -> Self {
        Self {
            session: 0,
            numbers: CheckpointNumbers::default(),
            accepted_events: 0,
            rejected_nodes: 0,
            rejected_edges: 0,
            rejected_removals: 0,
            rejected_messages: 0,
            sidecar_node_high: 0,
            sidecar_node_low: 0,
            kind: 0,
            status: STATUS_OK,
            converged: 0,
            dimension: 0,
            stopped_by: [0; STOPPED_BY_LEN],
            message: [0; MESSAGE_LEN],
        }
    }
}

impl ReportRecord {
    /// The name of the criterion that holds, or `None`.
    ///
    /// ```
    /// let r = roadmap_monitor::client::ReportRecord::default();
    /// assert!(r.stopped_by_name().is_none());
    /// ```
    pub fn stopped_by_name(&self) -> Option<String> {
        let name = field_text(&self.stopped_by);
        (!name.is_empty()).then_some(name)
    }

    /// The message text (empty when there is none).
    ///
    /// ```
    /// assert_eq!(roadmap_monitor::client::ReportRecord::default().message_text(), "");
    /// ```
    pub fn message_text(&self) -> String {
        field_text(&self.message)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::{offset_of, size_of};

    /// The wire's layout is its protocol version's: a record that changes (a field added to
    /// the report's numbers) needs `PROTOCOL_VERSION` bumped, with the Python client's and
    /// docs/ipc.md, and then this pin updated.
    #[test]
    fn the_record_layout_is_pinned_to_the_protocol_version() {
        let layout = (
            size_of::<ReportRecord>(),
            offset_of!(ReportRecord, numbers),
            offset_of!(ReportRecord, accepted_events),
            offset_of!(ReportRecord, stopped_by),
        );
        assert_eq!((PROTOCOL_VERSION, layout), (5, (648, 8, 192, 264)));
    }
}
