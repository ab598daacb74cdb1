//! The sidecar over iceoryx2 shared memory (feature `ipc`): a planner in any process (Rust,
//! C, C++, Python) streams its roadmap to a `roadmap-monitor sidecar` and reads the
//! verdict back. The services, their buffers and the overflow policy are described in
//! `docs/ipc.md`; the record layouts are those of [`crate::client`].

mod client;
mod services;
mod sidecar;

pub use client::{ConnectError, ConnectOptions, SidecarClient};
pub use services::{
    ANSWER_BUFFER, CONTROL_BUFFER, EDGE_BUFFER, HELLO_BUFFER, MAX_PORTS, MAX_REPORT_SUBSCRIBERS,
    NODE_BUFFER, REPORT_BUFFER, ServiceError, VERDICT_CONVERGED, VERDICT_REPORT, service_name,
};
pub(crate) use sidecar::IDLE_SPIN;
pub use sidecar::{
    QuietObserver, SessionEnd, Sidecar, SidecarConfig, SidecarError, SidecarObserver,
};
