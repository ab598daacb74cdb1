//! What the benchmarks share: their command line, the checkpoint figures two ways of
//! computing them must agree on, the recording measurement, and random-looking node ids.
//!
//! Each benchmark includes this module with `mod common;` and uses a part of it.
#![allow(dead_code)] // each benchmark uses only some of these items

pub mod args;
pub mod record;

pub use args::Args;

use roadmap_monitor::CheckpointReport;

/// The checkpoint figures the benchmarks compare between two ways of computing them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Compared {
    /// Nodes of the roadmap.
    pub nodes: u64,
    /// Distinct edges.
    pub edges: u64,
    /// Connected components.
    pub components: u64,
    /// Components at or above the usable threshold.
    pub usable_components: u64,
    /// Size of the largest component.
    pub largest_component: u64,
    /// Witnesses that see at least one usable component.
    pub witness_connectable: u64,
    /// Pairs of witnesses that see one same usable component.
    pub witness_queries: u64,
    /// Revealing nodes against the previous checkpoint.
    pub revealing: u64,
    /// Trapped nodes against the previous checkpoint.
    pub trapped: u64,
}

impl Compared {
    /// The compared figures of a report. O(1).
    pub fn of(report: &CheckpointReport) -> Self {
        let f = &report.figures;
        Self {
            nodes: f.nodes,
            edges: f.edges,
            components: f.components,
            usable_components: f.usable_components,
            largest_component: f.largest_component,
            witness_connectable: f.witness_connectable,
            witness_queries: f.witness_queries,
            revealing: report.revealing,
            trapped: report.trapped,
        }
    }
}

/// A bijection on u64 (splitmix64's finalizer): random-looking node ids without storing
/// them. O(1).
pub fn node_id(index: u64) -> u64 {
    let mut z = index.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}
