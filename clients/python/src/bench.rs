//! The Rust side of `benches/bench_inserts.py`: the same insertions through the core's
//! own calls in this process, timed here, so that the script sets them beside the Python
//! calls in one run.

use crate::space::{Scene, Space};
use numpy::{PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use roadmap_monitor::Configurations;
use std::time::Instant;

/// Nanoseconds that a fresh monitor on `scene` with `witnesses` takes to add the nodes
/// `ids`/`qs` (one `add_node` each, or one `add_nodes` per block) and the edges `pairs` (sorted by their second end; one
/// `add_edge` each) in blocks of `block` nodes, each block's nodes followed by the edges
/// whose second end is one of them (ids ascending): with `block` 1 as a planner adds a node and its
/// connections, with 1,000 in the order of `add_nodes`/`add_edges` batches of 1,000.
/// Timed without the GIL. For benchmarks only.
#[pyfunction]
pub fn _rust_inserts(
    py: Python<'_>,
    scene: &Scene,
    witnesses: PyReadonlyArray2<'_, f64>,
    ids: PyReadonlyArray1<'_, u64>,
    qs: PyReadonlyArray2<'_, f64>,
    pairs: PyReadonlyArray2<'_, u64>,
    block: usize,
) -> PyResult<u64> {
    let block = block.max(1);
    let d = qs.shape()[1];
    let witnesses: Vec<Vec<f64>> = witnesses
        .as_array()
        .rows()
        .into_iter()
        .map(|r| r.to_vec())
        .collect();
    let ids = ids.as_array().to_vec();
    let qs: Vec<f64> = qs.as_array().iter().copied().collect();
    let pairs: Vec<(u64, u64)> = pairs
        .as_array()
        .rows()
        .into_iter()
        .map(|r| (r[0], r[1]))
        .collect();
    let config = roadmap_monitor::MonitorConfig::builder(d)
        .witnesses(witnesses)
        .build()
        .map_err(crate::errors::build_error)?;
    let mut monitor =
        roadmap_monitor::Monitor::new(config, Space::Scene(scene.loaded.space.clone()))
            .map_err(crate::errors::build_error)?;
    let elapsed = py.detach(|| -> Result<u64, String> {
        let start = Instant::now();
        let mut next = 0;
        for (b, chunk) in ids.chunks(block).enumerate() {
            let values = &qs[b * block * d..(b * block + chunk.len()) * d];
            if block == 1 {
                monitor
                    .add_node(chunk[0], values)
                    .map_err(|e| e.to_string())?;
            } else {
                monitor
                    .add_nodes(chunk, Configurations::flat(values, d))
                    .map_err(|e| e.to_string())?;
            }
            let last = *chunk.last().expect("chunks are not empty");
            while next < pairs.len() && pairs[next].1 <= last {
                let (a, b) = pairs[next];
                monitor.add_edge(a, b).map_err(|e| e.to_string())?;
                next += 1;
            }
        }
        if next != pairs.len() {
            return Err(format!("pair {next} is not sorted by its second end"));
        }
        Ok(start.elapsed().as_nanos() as u64)
    });
    elapsed.map_err(crate::errors::value_error)
}
