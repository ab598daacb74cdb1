//! The Python module `roadmap_monitor`: the roadmap monitor in the planner's own process
//! (docs/python.md). A small crate of its own among the clients; everything it computes is
//! the main crate's.

use pyo3::prelude::*;

mod bench;
mod config;
mod errors;
mod input;
mod monitor;
mod report;
mod space;

/// Online roadmap-quality metrics and convergence verdicts for sampling-based motion
/// planners, in process (docs/python.md).
///
/// ``MonitorConfig`` and ``Monitor`` keep the figures of Morales et al., *Metrics for
/// Comparing C-Space Roadmaps*, up to date while a planner adds nodes and edges;
/// ``Monitor.checkpoint()`` returns a ``Report`` with the verdict. ``Scene`` loads the
/// built-in scenes and scene files the monitor can ask without calling back into Python.
#[pymodule]
#[pyo3(name = "roadmap_monitor")]
fn python_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<config::MonitorConfig>()?;
    m.add_class::<monitor::Monitor>()?;
    m.add_class::<report::Report>()?;
    m.add_class::<report::Figures>()?;
    m.add_class::<space::Scene>()?;
    errors::register(m)?;
    m.add_function(wrap_pyfunction!(bench::_rust_inserts, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("DEFAULT_CONFIDENCE", ::roadmap_monitor::DEFAULT_CONFIDENCE)?;
    Ok(())
}
