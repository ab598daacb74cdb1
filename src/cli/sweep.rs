//! `roadmap-monitor sweep`: `sweep run` records a shard of a grid into an output
//! directory (docs/cluster.md); `sweep merge` writes OMPL's benchmark database and logs.

use super::CliError;
use crate::sweep::{
    Grid, GridSpec, Shard, SweepError, collect, experiments, read_grid, run_shard, write_logs,
};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(clap::Subcommand, Debug)]
#[allow(clippy::large_enum_variant)] // parsed once per process: boxing the arguments saves nothing
pub enum Command {
    /// Record a shard of a grid: every run grown once to the horizon, every criterion
    /// judged on it, one file per finished run in OUT/shard-I-of-N/.
    Run(RunArgs),
    /// Merge an output directory into OMPL's benchmark database and log files; refuses a
    /// missing or duplicated shard.
    Merge(MergeArgs),
}

#[derive(clap::Args, Debug)]
pub struct RunArgs {
    /// The grid as a JSON file (docs/cluster.md); the grid flags below are then refused.
    #[arg(long, conflicts_with_all = ["scenes", "samplers", "seeds", "connect", "criterion", "criterion_grid", "horizon", "step", "witnesses", "witness_seed"])]
    pub grid: Option<PathBuf>,
    /// Scenes, comma-separated (built-in names or scene files).
    #[arg(long)]
    pub scenes: Option<String>,
    /// Samplers, comma-separated [default: all five].
    #[arg(long)]
    pub samplers: Option<String>,
    /// Seeds: A-B or A,B,C.
    #[arg(long)]
    pub seeds: Option<String>,
    /// A connection strategy (all, knn:K, radius:R); may be repeated [default: knn:10].
    #[arg(long)]
    pub connect: Vec<String>,
    /// A criterion judged on every run (default, spec3b[:...], confident[:...], none,
    /// node_cap:N, quiet_nodes:N, coverage_at_least:X); may be repeated [default: default].
    #[arg(long)]
    pub criterion: Vec<String>,
    /// A criterion grid (docs/criteria-grid.md, as `criteria --grid`), its rules judged
    /// after the criteria; may be repeated; at most 100,000 rules in all.
    #[arg(long)]
    pub criterion_grid: Vec<String>,
    /// Nodes every run grows to [default: 1500].
    #[arg(long)]
    pub horizon: Option<u64>,
    /// Nodes per checkpoint [default: 50].
    #[arg(long)]
    pub step: Option<u64>,
    /// Uniform witnesses per run [default: 100].
    #[arg(long)]
    pub witnesses: Option<usize>,
    /// Seed of the witnesses [default: 20050012].
    #[arg(long)]
    pub witness_seed: Option<u64>,
    /// The output directory, shared by every shard.
    #[arg(long)]
    pub out: PathBuf,
    /// This task's share, I/N (0 <= I < N); in a Slurm array job it is read from
    /// SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT when not given; else the whole grid.
    #[arg(long)]
    pub shard: Option<String>,
    /// Threads [default: SLURM_CPUS_PER_TASK, else the machine's cores].
    #[arg(long)]
    pub threads: Option<usize>,
    /// Print each finished run on standard error.
    #[arg(long)]
    pub verbose: bool,
}

#[derive(clap::Args, Debug)]
pub struct MergeArgs {
    /// The sweep's output directory.
    pub dir: PathBuf,
    /// Write the SQLite database here (OMPL's benchmark schema).
    #[arg(long)]
    pub db: Option<PathBuf>,
    /// Write OMPL's benchmark log files (one per scene) into this directory.
    #[arg(long)]
    pub logs: Option<PathBuf>,
}

pub fn run(args: Args) -> Result<(), CliError> {
    match args.command {
        Command::Run(args) => run_grid(args),
        Command::Merge(args) => merge(args),
    }
}

fn sweep_error(error: SweepError) -> CliError {
    match error {
        SweepError::Io { .. } | SweepError::Database { .. } | SweepError::Record { .. } => {
            CliError::failure(error.to_string())
        }
        _ => CliError::bad_input(error.to_string()),
    }
}

fn grid_of(args: &RunArgs) -> Result<Grid, CliError> {
    if let Some(path) = &args.grid {
        return read_grid(path).map_err(|e| CliError::bad_input(format!("--grid {e}")));
    }
    let (Some(scenes), Some(seeds)) = (&args.scenes, &args.seeds) else {
        return Err(CliError::bad_input(
            "sweep run: give --grid FILE, or --scenes and --seeds",
        ));
    };
    let mut spec: GridSpec = serde_json::from_value(serde_json::json!({
        "scenes": scenes.split(',').map(str::trim).collect::<Vec<_>>(),
        "seeds": seeds,
    }))
    .expect("a grid of two fields");
    if let Some(samplers) = &args.samplers {
        spec.samplers = samplers.split(',').map(|s| s.trim().to_string()).collect();
    }
    if !args.connect.is_empty() {
        spec.connections = args.connect.clone();
    }
    if !args.criterion.is_empty() {
        spec.criteria = args.criterion.clone();
    }
    spec.criterion_grids = args.criterion_grid.clone();
    spec.horizon = args.horizon.unwrap_or(spec.horizon);
    spec.step = args.step.unwrap_or(spec.step);
    spec.witnesses = args.witnesses.unwrap_or(spec.witnesses);
    spec.witness_seed = args.witness_seed.unwrap_or(spec.witness_seed);
    Grid::new(spec).map_err(|e| CliError::bad_input(e.to_string()))
}

/// `--shard`, else the Slurm array task's, else the whole grid.
pub fn shard_of(given: Option<&str>) -> Result<Shard, CliError> {
    if let Some(text) = given {
        return text
            .parse()
            .map_err(|e| CliError::bad_input(format!("--{e}")));
    }
    Shard::from_slurm(|name| std::env::var(name).ok())
        .map(|s| s.unwrap_or(Shard::WHOLE))
        .map_err(|e| CliError::bad_input(e.to_string()))
}

/// `--threads`, else `SLURM_CPUS_PER_TASK`, else the machine's cores.
pub fn threads_of(given: Option<usize>) -> Result<usize, CliError> {
    match given {
        Some(0) => Err(CliError::bad_input("--threads: must be at least 1")),
        Some(n) => Ok(n),
        None => Ok(std::env::var("SLURM_CPUS_PER_TASK")
            .ok()
            .and_then(|v| v.trim().parse().ok())
            .filter(|&n: &usize| n >= 1)
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))),
    }
}

fn run_grid(args: RunArgs) -> Result<(), CliError> {
    let grid = grid_of(&args)?;
    let shard = shard_of(args.shard.as_deref())?;
    let threads = threads_of(args.threads)?;
    let verbose = args.verbose;
    let summary = run_shard(&grid, shard, &args.out, threads, &|run| {
        if verbose {
            eprintln!("roadmap-monitor: sweep: {run} done");
        }
    })
    .map_err(sweep_error)?;
    let mut value = serde_json::to_value(&summary).expect("a summary serialises");
    value["out"] = serde_json::json!(args.out.display().to_string());
    value["threads"] = serde_json::json!(threads);
    super::common::print_json(&value);
    Ok(())
}

fn merge(args: MergeArgs) -> Result<(), CliError> {
    if args.db.is_none() && args.logs.is_none() {
        return Err(CliError::bad_input(
            "sweep merge: give --db FILE, --logs DIR or both",
        ));
    }
    let started = std::time::Instant::now();
    let collected = collect(&args.dir).map_err(sweep_error)?;
    let read_s = started.elapsed().as_secs_f64();
    let experiments = experiments(&collected);
    let mut out = serde_json::json!({
        "runs": collected.runs.len(),
        "experiments": experiments.len(),
        "planner_configs": experiments.first().map_or(0, |e| e.planners.len()),
        "read_s": read_s,
    });
    if let Some(dir) = &args.logs {
        let paths = write_logs(&experiments, dir).map_err(sweep_error)?;
        out["logs"] = serde_json::json!(
            paths
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
        );
    }
    if let Some(path) = &args.db {
        #[cfg(feature = "sqlite")]
        {
            crate::sweep::write_database(&experiments, path).map_err(sweep_error)?;
            out["db"] = serde_json::json!(path.display().to_string());
        }
        #[cfg(not(feature = "sqlite"))]
        return Err(CliError::bad_input(format!(
            "--db {}: this build has no feature sqlite; use --logs and ompl_benchmark_statistics",
            path.display()
        )));
    }
    out["seconds"] = serde_json::json!(started.elapsed().as_secs_f64());
    super::common::print_json(&out);
    Ok(())
}
