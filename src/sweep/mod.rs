//! Sweeps: a grid of scenes x samplers x connections x seeds, each run grown once to a
//! horizon and judged offline by every criterion against the truth, sharded across the
//! tasks of any engine (a Slurm array, a shell loop), merged into OMPL's benchmark
//! database and log files (docs/cluster.md).
//!
//! - [`record_run`] and [`Recording::judge`]: one run and the verdict of one criterion on
//!   it, the loop of `benches/verdict.rs` as library code.
//! - [`Grid`] (from a [`GridSpec`]) and [`Shard`]: which runs, and a deterministic share;
//!   [`parse_grids`]: the one parser of criterion grids (`criteria --grid` and a grid's
//!   `criterion_grids`), with its limits;
//!   [`record_grid`]: every run of a grid in memory, on some threads.
//! - [`run_shard`]: a shard's runs into an output directory, each run file written whole,
//!   so that a killed task's rerun redoes only what it had not finished.
//! - [`collect`], [`experiments`], [`write_logs`] and (feature `sqlite`)
//!   [`write_database`]: the merge, which refuses a missing or a duplicated shard.
//!
//! ```
//! use roadmap_monitor::sweep::{Grid, GridSpec, Shard, collect, run_shard};
//! let dir = std::env::temp_dir().join(format!("sweep-doc-{}", std::process::id()));
//! let grid = Grid::new(GridSpec {
//!     scenes: vec!["boxes-2d".into()],
//!     samplers: vec!["basic".into()],
//!     seeds: "1-2".into(),
//!     horizon: 200,
//!     witnesses: 20,
//!     ..serde_json::from_str(r#"{"scenes": [], "seeds": ""}"#).unwrap()
//! })?;
//! for i in 0..2 {
//!     run_shard(&grid, Shard::new(i, 2)?, &dir, 1, &|_| {})?;
//! }
//! let merged = collect(&dir)?;
//! assert_eq!(merged.runs.len(), 2);
//! assert_eq!(merged.runs[1].seed, 2);
//! # std::fs::remove_dir_all(&dir).ok();
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod criteria_grid;
mod grid;
mod ompl;
mod record;
mod store;

pub use criteria_grid::{
    GridRule, MAX_GRID_RULES, MAX_KEY_VALUES, parse_grid, parse_grids, parse_grids_named,
};
pub use grid::{
    DEFAULT_WITNESS_SEED, Grid, GridError, GridRun, GridSpec, MAX_GRID_RUNS, NamedCriterion, Shard,
    ShardError,
};
#[cfg(feature = "sqlite")]
pub use ompl::write_database;
pub use ompl::{
    ENUMS, Experiment, PROGRESS_PROPERTIES, PlannerRuns, Property, RUN_PROPERTIES, Value,
    experiments, log_text, write_logs,
};
pub use record::{
    Checkpoint, Judged, MATERIAL, RecordError, RecordSettings, Recording, Truth, record_run,
    sweep_sampler_settings,
};
pub use store::{
    CheckpointRow, Collected, RUN_FORMAT, RunRecord, ShardSummary, SweepError, VerdictRow, collect,
    read_grid, record_grid, run_file_name, run_shard, write_atomically,
};
