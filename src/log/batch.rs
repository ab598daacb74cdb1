//! The pending events of a recorder, encoded and gathered until they are written as one
//! record (binary log) or one message (MCAP): the batching both recorders share, and the
//! one [`EventRecorder`] over it.

use super::event_recorder::{DEFAULT_BATCH_BYTES, EventRecorder, RecordError};
use super::format::{
    MAX_RECORD_BYTES, TAG_EDGE, encode_edges_from, encode_event, encode_node, encode_pair,
};
use crate::event::EventRef;
use crate::report::CheckpointReport;

/// How a format writes what a batched recorder gathers: a batch of events, its sink's
/// flush, and what it keeps of a checkpoint's report.
pub trait BatchFormat {
    /// Writes one batch: its bytes (frame room first) and the index of its first event.
    fn write_batch(&mut self, batch: &mut [u8], first: u64) -> Result<(), RecordError>;

    /// Flushes the sink, `events` events recorded so far (the pending ones written).
    fn flush(&mut self, events: u64) -> Result<(), RecordError>;

    /// Writes what the format keeps of the report of the checkpoint event at `log_time`,
    /// once that event is written. Nothing by default (a replay computes reports again).
    fn write_report(
        &mut self,
        log_time: u64,
        report: &CheckpointReport,
    ) -> Result<(), RecordError> {
        let _ = (log_time, report);
        Ok(())
    }
}

/// A recorder that gathers its events in an [`EventBatch`] and writes them in its
/// [`BatchFormat`]: it records through the one [`EventRecorder`] implementation below.
pub trait BatchedRecorder {
    /// What writes the batches.
    type Format: BatchFormat;

    /// The pending events.
    fn batch(&self) -> &EventBatch;

    /// The pending events and what writes them.
    fn parts(&mut self) -> (&mut EventBatch, &mut Self::Format);

    /// Writes the pending events as one batch (nothing when there are none).
    fn write_pending(&mut self) -> Result<(), RecordError> {
        let (batch, format) = self.parts();
        batch.write(format)
    }
}

/// Events go into batches of about the batch size; a checkpoint event writes its batch and
/// flushes the sink, after the format's record of the report when it comes with one.
impl<R: BatchedRecorder> EventRecorder for R {
    #[inline]
    fn record_ref(&mut self, event: EventRef<'_>) -> Result<(), RecordError> {
        let (batch, format) = self.parts();
        batch.event(event, format)?;
        if event == EventRef::Checkpoint {
            return self.flush();
        }
        Ok(())
    }

    #[inline]
    fn record_node(&mut self, id: u64, q: &[f64]) -> Result<(), RecordError> {
        let (batch, format) = self.parts();
        batch.node(id, q, format)
    }

    #[inline]
    fn record_edges(&mut self, a: u64, others: &[u64]) -> Result<(), RecordError> {
        let (batch, format) = self.parts();
        batch.edges(a, others, format)
    }

    fn record_checkpoint(&mut self, report: &CheckpointReport) -> Result<(), RecordError> {
        let (batch, format) = self.parts();
        let log_time = batch.events();
        batch.event(EventRef::Checkpoint, format)?;
        batch.write(format)?;
        format.write_report(log_time, report)?;
        format.flush(batch.events())
    }

    fn flush(&mut self) -> Result<(), RecordError> {
        let (batch, format) = self.parts();
        batch.write(format)?;
        format.flush(batch.events())
    }

    fn events(&self) -> u64 {
        self.batch().events()
    }
}

/// Edges from one node encoded together at most: 4.5 MB, so that any number of edges
/// fits in records.
const EDGES_PER_PIECE: usize = 500_000;

/// Encoded events waiting to be written, behind room for the record's frame.
///
/// Each recording call books its event(s) here; a batch is handed to the recorder's
/// [`BatchFormat`] once it reaches the batch size, before an event would make it larger
/// than a record may be, and when the recorder flushes. A batch is dropped after its
/// write whether the write succeeded or not, so a failed write loses only its own events.
#[derive(Debug)]
pub struct EventBatch {
    /// `frame` bytes of room, then the encoded events.
    buffer: Vec<u8>,
    frame: usize,
    batch_bytes: usize,
    /// Events booked so far, written or pending.
    events: u64,
    /// Index of the first pending event.
    first: u64,
}

impl EventBatch {
    /// An empty batch behind `frame` bytes of room, `events` events already recorded.
    pub(super) fn new(frame: usize, events: u64) -> Self {
        let mut buffer = Vec::with_capacity(frame + DEFAULT_BATCH_BYTES + 1024);
        buffer.resize(frame, 0);
        Self {
            buffer,
            frame,
            batch_bytes: DEFAULT_BATCH_BYTES,
            events,
            first: events,
        }
    }

    /// Batches of about `bytes` bytes (at least 1, at most [`MAX_RECORD_BYTES`] less one
    /// event).
    pub(super) fn set_batch_bytes(&mut self, bytes: usize) {
        self.batch_bytes = bytes.clamp(1, MAX_RECORD_BYTES as usize / 2);
    }

    /// Events booked so far (pending ones included). O(1).
    pub(super) fn events(&self) -> u64 {
        self.events
    }

    #[inline]
    fn payload_len(&self) -> usize {
        self.buffer.len() - self.frame
    }

    /// Books `event`. O(size of the event), amortized.
    #[inline]
    pub(super) fn event(
        &mut self,
        event: EventRef<'_>,
        format: &mut impl BatchFormat,
    ) -> Result<(), RecordError> {
        let start = self.buffer.len();
        encode_event(&mut self.buffer, event);
        self.book(start, 1, format)
    }

    /// Books a node event without building an [`EventRef`]. O(dimension), amortized.
    #[inline]
    pub(super) fn node(
        &mut self,
        id: u64,
        q: &[f64],
        format: &mut impl BatchFormat,
    ) -> Result<(), RecordError> {
        let start = self.buffer.len();
        encode_node(&mut self.buffer, id, q);
        self.book(start, 1, format)
    }

    /// Books one edge event from `a` to each of `others`, stored together (in about half
    /// the bytes of separate edge events; read back as separate events).
    /// O(`others.len()`), amortized.
    #[inline]
    pub(super) fn edges(
        &mut self,
        a: u64,
        others: &[u64],
        format: &mut impl BatchFormat,
    ) -> Result<(), RecordError> {
        if let [b] = others {
            let start = self.buffer.len();
            encode_pair(&mut self.buffer, TAG_EDGE, a, *b);
            return self.book(start, 1, format);
        }
        for piece in others.chunks(EDGES_PER_PIECE) {
            let start = self.buffer.len();
            encode_edges_from(&mut self.buffer, a, piece);
            self.book(start, piece.len() as u64, format)?;
        }
        Ok(())
    }

    /// Hands the pending events to `format` (nothing when there are none) and empties the
    /// batch.
    pub(super) fn write(&mut self, format: &mut impl BatchFormat) -> Result<(), RecordError> {
        if self.payload_len() == 0 {
            return Ok(());
        }
        let result = format.write_batch(&mut self.buffer, self.first);
        self.buffer.truncate(self.frame);
        self.first = self.events;
        result
    }

    /// Books the encoded event(s) appended at `start` as `count` events: refuses one too
    /// large for any record, writes the batch first when the event would make it too
    /// large, and writes it once it reaches the batch size.
    #[inline]
    fn book(
        &mut self,
        start: usize,
        count: u64,
        format: &mut impl BatchFormat,
    ) -> Result<(), RecordError> {
        let bytes = self.buffer.len() - start;
        if bytes > MAX_RECORD_BYTES as usize {
            self.buffer.truncate(start);
            return Err(RecordError::TooLarge { bytes });
        }
        if self.payload_len() > MAX_RECORD_BYTES as usize {
            let tail = self.buffer.split_off(start);
            self.write(format)?;
            self.buffer.extend_from_slice(&tail);
        }
        self.events += count;
        if self.payload_len() >= self.batch_bytes {
            self.write(format)?;
        }
        Ok(())
    }
}
