//! # roadmap-monitor
//!
//! Tells a sampling-based motion planner when its roadmap has stopped getting better.
//!
//! The metrics are those of Morales, Pearce, Vargas and Amato, *Metrics for Comparing
//! C-Space Roadmaps* (TR05-012), kept up to date online and incrementally as a planner
//! streams node and edge insertions.
#![deny(missing_docs)]

pub mod client;
mod config;
mod criteria;
pub mod error;
pub mod event;
#[cfg(feature = "ipc")]
pub mod ipc;
mod monitor;
mod report;
pub mod sampler;
pub mod space;
mod visibility;

pub use config::{MonitorConfig, MonitorConfigBuilder, UsableBasis};
pub use criteria::{CheckpointStats, Criterion, Verdict};
pub use error::*;
pub use event::Event;
pub use monitor::Monitor;
pub use report::{CheckpointDetails, CheckpointReport, Figures};
pub use visibility::Visibility;

#[cfg(feature = "cli")]
#[doc(hidden)]
pub mod cli;
