//! Clients for planners: one interface ([`MonitorClient`]) whether the monitor runs on a
//! thread of the planner's process ([`InProcessClient`]) or in a sidecar process over
//! iceoryx2 shared memory (`ipc::SidecarClient`, feature `ipc`), and the fixed-layout
//! records both stream.

mod api;
mod inprocess;
mod records;
mod sink;
mod stream;

#[cfg(feature = "ipc")]
pub(crate) use api::{Batcher, Transport};
pub use api::{Batching, MonitorClient, SendError, WaitError};
pub use inprocess::{InProcessClient, InProcessOptions};
#[cfg(feature = "ipc")]
pub(crate) use records::write_text;
pub use records::*;
pub use sink::{EventRef, EventSink, NoSink};
pub use stream::{RejectedCounts, StreamMonitor, StreamReport};
