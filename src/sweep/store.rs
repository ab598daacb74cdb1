//! A sweep's output directory: `grid.json`, then one directory per shard
//! (`shard-I-of-N/`) holding one file per finished run (`run-000042.json`), each written
//! whole (a temporary file, then a rename), so that a task killed midway leaves only
//! finished runs and its rerun redoes the others.

use super::grid::{Grid, GridRun, GridSpec, Shard};
use super::record::{RecordError, RecordSettings, Recording, record_run};
use crate::catalogue::{LoadSceneError, LoadedScene, load_scene};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::{Instant, SystemTime, UNIX_EPOCH};

/// The first field of every run file.
pub const RUN_FORMAT: &str = "roadmap-monitor sweep run 1";

/// One checkpoint of a run file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CheckpointRow {
    /// Nodes.
    pub nodes: u64,
    /// Edges.
    pub edges: u64,
    /// Connected components.
    pub components: u64,
    /// Usable components.
    pub usable_components: u64,
    /// Revealing nodes against the previous checkpoint.
    pub revealing: u64,
    /// Trapped nodes against the previous checkpoint.
    pub trapped: u64,
    /// Witness coverage and its interval.
    pub coverage: f64,
    /// Lower end of the coverage interval.
    pub coverage_low: f64,
    /// Upper end of the coverage interval.
    pub coverage_high: f64,
    /// Witness connectivity.
    pub connectivity: f64,
    /// Lower end of the connectivity interval.
    pub connectivity_low: f64,
    /// Upper end of the connectivity interval.
    pub connectivity_high: f64,
    /// The monitor's visibility queries so far.
    pub oracle_calls: u64,
    /// The sampler's validity checks so far.
    pub validity_checks: u64,
    /// The PRM's local-planner calls so far.
    pub local_planner_calls: u64,
    /// Seconds since the run started.
    pub seconds: f64,
}

/// What one criterion did on a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VerdictRow {
    /// The criterion's label.
    pub criterion: String,
    /// The checkpoint (0-based) where it first held; `None` when it never did.
    pub stop: Option<usize>,
    /// The checkpoint the run ends at under it.
    pub at: usize,
    /// Whether it said converged there.
    pub converged: bool,
    /// Whether the stop was false against the truth.
    pub false_stop: bool,
    /// Stop nodes over the oracle's.
    pub nodes_over_oracle: f64,
}

/// A finished run as written to its file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunRecord {
    /// [`RUN_FORMAT`].
    pub format: String,
    /// The grid's [`Grid::fingerprint`].
    pub grid: String,
    /// The run's index in the grid.
    pub run: usize,
    /// The shard that wrote it (`I/N`).
    pub shard: String,
    /// The scene.
    pub scene: String,
    /// The scene's fingerprint (the same scene file on every machine).
    pub scene_fingerprint: String,
    /// The sampler.
    pub sampler: String,
    /// The connection strategy.
    pub connect: String,
    /// The PRM's seed.
    pub seed: u64,
    /// `exact`, `by_construction` or `future` (`sweep::Truth::name`).
    pub truth: String,
    /// The true connectivity, when known.
    pub true_connectivity: Option<f64>,
    /// The first checkpoint within the material gain of the end: its nodes.
    pub oracle_nodes: u64,
    /// The host that ran it.
    pub host: String,
    /// When it started, seconds since the Unix epoch.
    pub started_unix: u64,
    /// Seconds it took.
    pub seconds: f64,
    /// Every checkpoint.
    pub checkpoints: Vec<CheckpointRow>,
    /// Every criterion of the grid, in its order.
    pub verdicts: Vec<VerdictRow>,
}

impl RunRecord {
    /// The record of `recording`, run `run` of `grid`, judged by every criterion.
    pub fn new(
        grid: &Grid,
        run: &GridRun,
        shard: Shard,
        scene: &LoadedScene,
        recording: &Recording,
        started_unix: u64,
    ) -> Self {
        let checkpoints = recording
            .checkpoints
            .iter()
            .map(|c| {
                let f = &c.report.figures;
                CheckpointRow {
                    nodes: f.nodes,
                    edges: f.edges,
                    components: f.components,
                    usable_components: f.usable_components,
                    revealing: c.report.revealing,
                    trapped: c.report.trapped,
                    coverage: f.coverage,
                    coverage_low: f.coverage_low,
                    coverage_high: f.coverage_high,
                    connectivity: f.connectivity,
                    connectivity_low: f.connectivity_low,
                    connectivity_high: f.connectivity_high,
                    oracle_calls: c.report.oracle_calls,
                    validity_checks: c.validity_checks,
                    local_planner_calls: c.local_planner_calls,
                    seconds: c.seconds,
                }
            })
            .collect();
        let verdicts = grid
            .criteria()
            .iter()
            .map(|named| {
                let j = recording.judge(&named.criterion);
                VerdictRow {
                    criterion: named.label.clone(),
                    stop: j.stop,
                    at: j.at,
                    converged: j.converged,
                    false_stop: j.false_stop,
                    nodes_over_oracle: j.nodes_over_oracle,
                }
            })
            .collect();
        Self {
            format: RUN_FORMAT.into(),
            grid: grid.fingerprint(),
            run: run.index,
            shard: shard.to_string(),
            scene: scene.name.clone(),
            scene_fingerprint: format!("{:016x}", scene.fingerprint),
            sampler: run.sampler.name().into(),
            connect: run.connect.to_string(),
            seed: run.seed,
            truth: recording.truth.name().into(),
            true_connectivity: recording.truth.connectivity(),
            oracle_nodes: recording.oracle_nodes(),
            host: host_name(),
            started_unix,
            seconds: recording.seconds,
            checkpoints,
            verdicts,
        }
    }
}

/// The host's name (`/proc/sys/kernel/hostname`, then `$HOSTNAME`), or `unknown`.
fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .ok()
        .or_else(|| std::env::var("HOSTNAME").ok())
        .map(|h| h.trim().to_string())
        .filter(|h| !h.is_empty())
        .unwrap_or_else(|| "unknown".into())
}

/// A sweep or a merge that failed: what, and the path or run it is about.
#[derive(Debug)]
pub enum SweepError {
    /// A file or directory could not be read or written.
    Io {
        /// The path.
        path: PathBuf,
        /// Why.
        error: std::io::Error,
    },
    /// A file is not what it should be (bad JSON, another grid, a run of another shard).
    Invalid {
        /// The path.
        path: PathBuf,
        /// What is wrong (with the line and column for JSON).
        message: String,
    },
    /// A scene of the grid does not load.
    Scene(LoadSceneError),
    /// A run could not be recorded.
    Record {
        /// The run, described.
        run: String,
        /// Why.
        error: RecordError,
    },
    /// A merge found runs with no result.
    Missing {
        /// Which shard (or run) is missing, and what of it.
        message: String,
    },
    /// A merge found a run written by two shards.
    Duplicate {
        /// The run, described, and the two files.
        message: String,
    },
    /// The database could not be written.
    Database {
        /// The path.
        path: PathBuf,
        /// Why.
        message: String,
    },
}

impl fmt::Display for SweepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Io { path, error } => write!(f, "{}: {error}", path.display()),
            Self::Invalid { path, message } => write!(f, "{}: {message}", path.display()),
            Self::Scene(e) => write!(f, "scene: {e}"),
            Self::Record { run, error } => write!(f, "{run}: {error}"),
            Self::Missing { message } | Self::Duplicate { message } => f.write_str(message),
            Self::Database { path, message } => write!(f, "{}: {message}", path.display()),
        }
    }
}

impl std::error::Error for SweepError {}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> SweepError + '_ {
    move |error| SweepError::Io {
        path: path.to_path_buf(),
        error,
    }
}

/// Reads a JSON file with the line and column of what is wrong.
fn read_json<T: serde::de::DeserializeOwned>(path: &Path) -> Result<T, SweepError> {
    let text = std::fs::read_to_string(path).map_err(io(path))?;
    let mut de = serde_json::Deserializer::from_str(&text);
    serde_path_to_error::deserialize(&mut de).map_err(|e| SweepError::Invalid {
        path: path.to_path_buf(),
        // serde_json's message ends with the line and column.
        message: match e.path().to_string().as_str() {
            "." => e.inner().to_string(),
            field => format!("{field}: {}", e.inner()),
        },
    })
}

/// Reads a grid file (JSON, [`GridSpec`]).
///
/// # Errors
///
/// [`SweepError::Io`] or [`SweepError::Invalid`] naming the path (and the line, column
/// and field, or the grid's field that does not check).
pub fn read_grid(path: &Path) -> Result<Grid, SweepError> {
    let spec: GridSpec = read_json(path)?;
    Grid::new(spec).map_err(|e| SweepError::Invalid {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// Writes `bytes` to `path` whole: a temporary file beside it, synced, then renamed over
/// it, so a reader (or a rerun) sees the old file, the new one, or none, never a part.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), SweepError> {
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("file");
    let tmp = path.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
    let mut file = std::fs::File::create(&tmp).map_err(io(&tmp))?;
    file.write_all(bytes).map_err(io(&tmp))?;
    file.sync_all().map_err(io(&tmp))?;
    drop(file);
    std::fs::rename(&tmp, path).map_err(io(path))
}

/// The file of run `run` in a shard's directory.
pub fn run_file_name(run: usize) -> String {
    format!("run-{run:06}.json")
}

fn run_of_file_name(name: &str) -> Option<usize> {
    name.strip_prefix("run-")?
        .strip_suffix(".json")?
        .parse()
        .ok()
}

/// Writes `grid.json` into `dir`, or checks that the one there is the same grid.
fn claim_dir(dir: &Path, grid: &Grid) -> Result<(), SweepError> {
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let path = dir.join("grid.json");
    if path.exists() {
        let there = read_grid(&path)?;
        if there.fingerprint() != grid.fingerprint() {
            return Err(SweepError::Invalid {
                path,
                message: "holds another grid: give another output directory".into(),
            });
        }
        return Ok(());
    }
    let text = serde_json::to_string_pretty(grid.spec()).expect("a grid serialises");
    write_atomically(&path, format!("{text}\n").as_bytes())
}

/// What [`run_shard`] did.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ShardSummary {
    /// The shard.
    pub shard: String,
    /// Runs of the grid in the shard.
    pub runs: usize,
    /// Runs already finished by an earlier task (skipped).
    pub already_done: usize,
    /// Runs recorded now.
    pub recorded: usize,
    /// Seconds of wall clock.
    pub seconds: f64,
}

/// Reads a run file and checks it belongs where it lies: the grid's fingerprint, the run
/// its name says, a run of the shard of its directory.
fn read_run(path: &Path, grid: &Grid, shard: Shard, run: usize) -> Result<RunRecord, SweepError> {
    let record: RunRecord = read_json(path)?;
    let invalid = |message: String| SweepError::Invalid {
        path: path.to_path_buf(),
        message,
    };
    if record.format != RUN_FORMAT {
        return Err(invalid(format!(
            "format {:?}, expected {RUN_FORMAT:?}",
            record.format
        )));
    }
    if record.grid != grid.fingerprint() {
        return Err(invalid(format!(
            "a run of grid {}, not of this directory's grid {}",
            record.grid,
            grid.fingerprint()
        )));
    }
    if record.run != run || record.shard != shard.to_string() {
        return Err(invalid(format!(
            "holds run {} of shard {}, not run {run} of shard {shard}",
            record.run, record.shard
        )));
    }
    if !shard.contains(run) || run >= grid.runs().len() {
        return Err(invalid(format!("run {run} is not one of shard {shard}'s")));
    }
    if record.verdicts.len() != grid.criteria().len() || record.checkpoints.is_empty() {
        return Err(invalid(
            "its verdicts or checkpoints do not match the grid".into(),
        ));
    }
    Ok(record)
}

/// Runs shard `shard` of `grid` into `dir` on `threads` threads: every run of the shard
/// whose file is not there yet is recorded, judged by every criterion and written
/// atomically. `progress` is called once per run recorded. A rerun after a kill skips
/// the finished runs.
///
/// Cost: the shard's runs (see [`record_run`]), on `threads` threads at once.
///
/// # Errors
///
/// [`SweepError`]: the directory holds another grid or cannot be written, a scene does
/// not load, a run fails. Runs finished before the error stay written.
pub fn run_shard(
    grid: &Grid,
    shard: Shard,
    dir: &Path,
    threads: usize,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<ShardSummary, SweepError> {
    let started = Instant::now();
    claim_dir(dir, grid)?;
    let shard_dir = dir.join(shard.dir_name());
    std::fs::create_dir_all(&shard_dir).map_err(io(&shard_dir))?;
    // Temporary files of a killed task: never renamed, so never a finished run.
    for entry in std::fs::read_dir(&shard_dir).map_err(io(&shard_dir))? {
        let path = entry.map_err(io(&shard_dir))?.path();
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if name.starts_with('.') && name.ends_with(".tmp") {
            std::fs::remove_file(&path).map_err(io(&path))?;
        }
    }
    let mine: Vec<GridRun> = grid
        .runs()
        .into_iter()
        .filter(|r| shard.contains(r.index))
        .collect();
    let mut todo = Vec::new();
    for run in &mine {
        let path = shard_dir.join(run_file_name(run.index));
        if !path.exists() || read_run(&path, grid, shard, run.index).is_err() {
            todo.push(*run);
        }
    }
    let scenes = load_scenes(grid, &todo)?;
    let settings = record_settings(grid);
    in_parallel(&todo, threads, |run| {
        let started_unix = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.as_secs());
        let scene = &scenes[&run.scene];
        let recording = record(grid, run, scene, &settings)?;
        let record = RunRecord::new(grid, run, shard, scene, &recording, started_unix);
        let path = shard_dir.join(run_file_name(run.index));
        let text = serde_json::to_string(&record).expect("a run serialises");
        write_atomically(&path, text.as_bytes())?;
        progress(&grid.describe(run));
        Ok(())
    })?;
    Ok(ShardSummary {
        shard: shard.to_string(),
        runs: mine.len(),
        already_done: mine.len() - todo.len(),
        recorded: todo.len(),
        seconds: started.elapsed().as_secs_f64(),
    })
}

/// The scenes the runs need, each loaded once.
fn load_scenes(grid: &Grid, runs: &[GridRun]) -> Result<BTreeMap<usize, LoadedScene>, SweepError> {
    let mut scenes = BTreeMap::new();
    for run in runs {
        if let std::collections::btree_map::Entry::Vacant(e) = scenes.entry(run.scene) {
            e.insert(load_scene(&grid.scenes()[run.scene]).map_err(SweepError::Scene)?);
        }
    }
    Ok(scenes)
}

fn record_settings(grid: &Grid) -> RecordSettings {
    RecordSettings {
        step: grid.step(),
        horizon: grid.horizon(),
        witnesses: grid.witnesses(),
        witness_seed: grid.witness_seed(),
    }
}

fn record(
    grid: &Grid,
    run: &GridRun,
    scene: &LoadedScene,
    settings: &RecordSettings,
) -> Result<Recording, SweepError> {
    record_run(scene, run.sampler, run.connect, run.seed, settings).map_err(|error| {
        SweepError::Record {
            run: grid.describe(run),
            error,
        }
    })
}

/// `job` on every item, on `threads` threads taking the next item as they finish; the
/// first error stops the others from starting new items and is returned.
fn in_parallel<T: Sync>(
    items: &[T],
    threads: usize,
    job: impl Fn(&T) -> Result<(), SweepError> + Sync,
) -> Result<(), SweepError> {
    let next = std::sync::atomic::AtomicUsize::new(0);
    let first_error: Mutex<Option<SweepError>> = Mutex::new(None);
    std::thread::scope(|scope| {
        for _ in 0..threads.max(1).min(items.len().max(1)) {
            scope.spawn(|| {
                while first_error.lock().is_ok_and(|e| e.is_none()) {
                    let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    let Some(item) = items.get(i) else { break };
                    if let Err(e) = job(item) {
                        if let Ok(mut slot) = first_error.lock() {
                            slot.get_or_insert(e);
                        }
                        break;
                    }
                }
            });
        }
    });
    match first_error.into_inner().ok().flatten() {
        Some(e) => Err(e),
        None => Ok(()),
    }
}

/// Every run of `grid` recorded in memory on `threads` threads, in the grid's order, with
/// no files: what `benches/verdict.rs` judges its rules on.
///
/// Cost: the grid's runs ([`record_run`]), `threads` at once.
///
/// # Errors
///
/// [`SweepError::Scene`] for a scene that does not load, [`SweepError::Record`] for a run
/// that fails.
///
/// ```
/// use roadmap_monitor::sweep::{Grid, GridSpec, record_grid};
/// let grid = Grid::new(GridSpec {
///     scenes: vec!["boxes-2d".into()],
///     samplers: vec!["basic".into(), "gauss".into()],
///     seeds: "1-2".into(),
///     horizon: 100,
///     witnesses: 20,
///     ..serde_json::from_str(r#"{"scenes": [], "seeds": ""}"#).unwrap()
/// })?;
/// let runs = record_grid(&grid, 2)?;
/// assert_eq!(runs.len(), 4);
/// assert_eq!((runs[3].0.sampler.name(), runs[3].0.seed), ("gauss", 2));
/// assert_eq!(runs[3].1.checkpoints.len(), 2);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn record_grid(grid: &Grid, threads: usize) -> Result<Vec<(GridRun, Recording)>, SweepError> {
    let runs = grid.runs();
    let scenes = load_scenes(grid, &runs)?;
    let settings = record_settings(grid);
    let slots: Vec<Mutex<Option<Recording>>> = runs.iter().map(|_| Mutex::new(None)).collect();
    in_parallel(&runs, threads, |run| {
        let recording = record(grid, run, &scenes[&run.scene], &settings)?;
        if let Ok(mut slot) = slots[run.index].lock() {
            *slot = Some(recording);
        }
        Ok(())
    })?;
    Ok(runs
        .into_iter()
        .zip(slots)
        .map(|(run, slot)| {
            let recording = slot
                .into_inner()
                .ok()
                .flatten()
                .expect("every run recorded or an error returned");
            (run, recording)
        })
        .collect())
}

/// Every run of a sweep's output directory, read and checked, in the grid's order.
#[derive(Clone, Debug)]
pub struct Collected {
    /// The grid of `grid.json`.
    pub grid: Grid,
    /// One record per run of the grid, in its order.
    pub runs: Vec<RunRecord>,
}

/// Reads every shard directory of `dir` and returns each run of the grid once.
///
/// Cost: one read of each run file.
///
/// # Errors
///
/// [`SweepError::Missing`] naming the shard (and its first missing run) when a run has no
/// file; [`SweepError::Duplicate`] naming the run and both files when two shards wrote the
/// same run (two arrays of different sizes into one directory); [`SweepError::Invalid`]
/// for a file of another grid, another shard or bad JSON.
pub fn collect(dir: &Path) -> Result<Collected, SweepError> {
    let grid = read_grid(&dir.join("grid.json"))?;
    let runs = grid.runs();
    let mut found: Vec<Option<(PathBuf, RunRecord)>> = vec![None; runs.len()];
    let mut counts = std::collections::BTreeSet::new();
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(io(dir))?
        .map(|e| e.map(|e| e.path()).map_err(io(dir)))
        .collect::<Result<_, _>>()?;
    entries.sort();
    for shard_dir in entries {
        let Some(shard) = shard_dir
            .file_name()
            .and_then(|n| n.to_str())
            .and_then(Shard::from_dir_name)
        else {
            continue;
        };
        counts.insert(shard.count());
        let mut files: Vec<PathBuf> = std::fs::read_dir(&shard_dir)
            .map_err(io(&shard_dir))?
            .map(|e| e.map(|e| e.path()).map_err(io(&shard_dir)))
            .collect::<Result<_, _>>()?;
        files.sort();
        for path in files {
            let Some(run) = path
                .file_name()
                .and_then(|n| n.to_str())
                .and_then(run_of_file_name)
            else {
                continue;
            };
            let record = read_run(&path, &grid, shard, run)?;
            if let Some((first, _)) = &found[run] {
                return Err(SweepError::Duplicate {
                    message: format!(
                        "{} is in {} and in {}: a shard written twice (two array sizes into one directory?)",
                        grid.describe(&runs[run]),
                        first.display(),
                        path.display()
                    ),
                });
            }
            found[run] = Some((path, record));
        }
    }
    let missing: Vec<&GridRun> = runs.iter().filter(|r| found[r.index].is_none()).collect();
    if let Some(first) = missing.first() {
        let message = match counts.iter().collect::<Vec<_>>().as_slice() {
            [] => format!(
                "{}: no shard has written here (none of the grid's {} runs has a result)",
                dir.display(),
                runs.len()
            ),
            [count] => {
                let shard = Shard::new((first.index % **count as usize) as u32, **count)
                    .expect("index modulo count");
                let of_shard = missing.iter().filter(|r| shard.contains(r.index)).count();
                let total = runs.iter().filter(|r| shard.contains(r.index)).count();
                format!(
                    "shard {shard} is missing: {of_shard} of its {total} runs have no result in {} (first: {}); rerun it",
                    dir.join(shard.dir_name()).display(),
                    grid.describe(first)
                )
            }
            _ => format!(
                "{} has no result ({} runs missing; shards of several array sizes in {})",
                grid.describe(first),
                missing.len(),
                dir.display()
            ),
        };
        return Err(SweepError::Missing { message });
    }
    Ok(Collected {
        grid,
        runs: found
            .into_iter()
            .map(|f| f.expect("none missing").1)
            .collect(),
    })
}
