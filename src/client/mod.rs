//! Clients for planners: one interface ([`MonitorClient`]) whether the monitor runs on a
//! thread of the planner's process ([`InProcessClient`]) or in a sidecar process over
//! iceoryx2 shared memory (`ipc::SidecarClient`, feature `ipc`), and the fixed-layout
//! records both stream.

/// The sending half of [`MonitorClient`], the same for every client made of a `batcher`
/// and a `transport`: the plain forms wait while the queue is full, the `try_` forms
/// return at once.
macro_rules! forward_to_batcher {
    () => {
        fn add_node(&mut self, id: u64, q: &[f64]) -> Result<(), SendError> {
            self.batcher.call(&mut self.transport, |batches, t| {
                batches.push_node(t, BATCH_ADD, id, q, true)
            })
        }
        fn try_add_node(&mut self, id: u64, q: &[f64]) -> Result<(), SendError> {
            self.batcher.call(&mut self.transport, |batches, t| {
                batches.push_node(t, BATCH_ADD, id, q, false)
            })
        }
        fn add_edge(&mut self, a: u64, b: u64) -> Result<(), SendError> {
            self.batcher.call(&mut self.transport, |batches, t| {
                batches.push_edge(t, BATCH_ADD, a, b, true)
            })
        }
        fn try_add_edge(&mut self, a: u64, b: u64) -> Result<(), SendError> {
            self.batcher.call(&mut self.transport, |batches, t| {
                batches.push_edge(t, BATCH_ADD, a, b, false)
            })
        }
        fn remove_edge(&mut self, a: u64, b: u64) -> Result<(), SendError> {
            self.batcher.call(&mut self.transport, |batches, t| {
                batches.push_edge(t, BATCH_REMOVE, a, b, true)
            })
        }
        fn remove_node(&mut self, id: u64) -> Result<(), SendError> {
            self.batcher.call(&mut self.transport, |batches, t| {
                batches.push_node(t, BATCH_REMOVE, id, &[], true)
            })
        }
        fn checkpoint(&mut self) -> Result<u64, SendError> {
            self.batcher.call(&mut self.transport, |batches, t| {
                batches.send_checkpoint(t, true)
            })
        }
        fn try_checkpoint(&mut self) -> Result<u64, SendError> {
            self.batcher.call(&mut self.transport, |batches, t| {
                batches.send_checkpoint(t, false)
            })
        }
        fn flush(&mut self) -> Result<(), SendError> {
            self.batcher.call(&mut self.transport, |batches, t| {
                batches.send_pending(t, true)
            })
        }
        fn try_flush(&mut self) -> Result<(), SendError> {
            self.batcher.call(&mut self.transport, |batches, t| {
                batches.send_pending(t, false)
            })
        }
    };
}
pub(crate) use forward_to_batcher;

mod api;
mod inprocess;
mod records;
mod stream;

pub use crate::event::{EventRef, EventSink, NoSink};
pub use crate::report::STOPPED_BY_LEN;
#[cfg(feature = "ipc")]
pub(crate) use api::{Batcher, Transport};
pub use api::{Batching, MonitorClient, SendError, WaitError};
pub use inprocess::{InProcessClient, InProcessOptions};
pub use records::{
    BATCH_ADD, BATCH_REMOVE, BatchHeader, CONTROL_CHECKPOINT, CONTROL_GOODBYE, ControlRecord,
    EdgeRecord, Hello, MAX_DIMENSION, MESSAGE_LEN, NodeWord, PROTOCOL_VERSION, REPORT_ACCEPTED,
    REPORT_CHECKPOINT, REPORT_FINAL, REPORT_REFUSED, ReportRecord, STATUS_BAD_WITNESSES,
    STATUS_BUSY, STATUS_DIMENSION_MISMATCH, STATUS_OK, STATUS_PROTOCOL_MISMATCH,
    STATUS_SCENE_MISMATCH, WitnessRecord, node_batch_words,
};
pub use stream::{Control, RejectedCounts, StreamMonitor, StreamReport};
