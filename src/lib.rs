//! # roadmap-monitor
//!
//! Tells a sampling-based motion planner when its roadmap has stopped getting better.
//!
//! The metrics are those of Morales, Pearce, Vargas and Amato, *Metrics for Comparing
//! C-Space Roadmaps* (TR05-012), kept up to date online and incrementally as a planner
//! streams node and edge insertions.
#![deny(missing_docs)]

pub mod error;
pub mod event;
pub mod sampler;
#[cfg(feature = "scene")]
pub mod scene;
pub mod space;
mod visibility;

pub use error::*;
pub use event::Event;
pub use visibility::Visibility;

#[cfg(feature = "cli")]
#[doc(hidden)]
pub mod cli;
