//! The Rust side of `benches/bench_inserts.py`: the same insertions through the core's
//! own calls in this process, timed here, so that the script sets them beside the Python
//! calls in one run.

use crate::space::{Scene, Space};
use numpy::{PyReadonlyArray1, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use std::time::Instant;

/// Nanoseconds that a fresh monitor on `scene` with `witnesses` takes to add the nodes
/// `ids`/`qs` one `add_node` each, each followed by its edges (the `pairs`, sorted by their
/// second end, whose second end it is; one `add_edge` each), as a planner adds a node and
/// its connections. Timed without the GIL. For benchmarks only.
#[pyfunction]
pub fn _rust_inserts(
    py: Python<'_>,
    scene: &Scene,
    witnesses: PyReadonlyArray2<'_, f64>,
    ids: PyReadonlyArray1<'_, u64>,
    qs: PyReadonlyArray2<'_, f64>,
    pairs: PyReadonlyArray2<'_, u64>,
) -> PyResult<u64> {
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
        for (i, &id) in ids.iter().enumerate() {
            monitor
                .add_node(id, &qs[i * d..(i + 1) * d])
                .map_err(|e| e.to_string())?;
            while next < pairs.len() && pairs[next].1 == id {
                monitor
                    .add_edge(pairs[next].0, id)
                    .map_err(|e| e.to_string())?;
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
