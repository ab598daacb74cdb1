//! The checkpoint figures the benchmarks compare between two ways of computing them.

use roadmap_monitor::CheckpointReport;

/// nodes, edges, components, usable components, largest component, witness-connectable,
/// witness queries, revealing, trapped.
pub type Compared = (u64, u64, u64, u64, u64, u64, u64, u64, u64);

/// The compared figures of a report.
pub fn compared(r: &CheckpointReport) -> Compared {
    let f = &r.figures;
    (
        f.nodes,
        f.edges,
        f.components,
        f.usable_components,
        f.largest_component,
        f.witness_connectable,
        f.witness_queries,
        r.revealing,
        r.trapped,
    )
}
