//! The grid of a sweep (scenes x samplers x connections x seeds, every criterion judged on
//! each run) and the deterministic shares of it ([`Shard`]).

use super::criteria_grid::{MAX_GRID_RULES, parse_grids_named};
use crate::Criterion;
use crate::sampling::{Connect, Method};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// The witness seed of `benches/verdict.rs` and of a grid that names none.
pub const DEFAULT_WITNESS_SEED: u64 = 20_050_012;

/// The most runs of a grid (scenes x samplers x connections x seeds), counted before the
/// list of runs is built: every run is a PRM grown to the horizon, and a merge holds one
/// record per run (docs/limits.md).
pub const MAX_GRID_RUNS: u64 = 1_000_000;

/// A criterion of a sweep: the label it is known by (its planner configuration's name in
/// the database) and the rule.
///
/// Labels: `default`, `spec3b[:window=W,eps=E,rho=R]`, `confident[:delta=D,bound=B,
/// tolerance=T]`, `none`, `node_cap:N`, `quiet_nodes:N`, `coverage_at_least:X`.
///
/// ```
/// use roadmap_monitor::{Criterion, sweep::NamedCriterion};
/// let c: NamedCriterion = "node_cap:500".parse()?;
/// assert_eq!((c.label.as_str(), c.criterion), ("node_cap:500", Criterion::node_cap(500)));
/// assert!("node_cap:-1".parse::<NamedCriterion>().is_err());
/// # Ok::<(), roadmap_monitor::BuildError>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct NamedCriterion {
    /// The label as given (trimmed).
    pub label: String,
    /// The rule.
    pub criterion: Criterion,
}

impl FromStr for NamedCriterion {
    type Err = crate::BuildError;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let label = text.trim();
        let bad = |what: &str| crate::BuildError::Criterion(format!("{label}: {what}"));
        let whole = |value: &str| {
            value
                .trim()
                .parse::<u64>()
                .map_err(|_| bad("not a whole number of nodes"))
        };
        let criterion = match label.split_once(':') {
            _ if label == "default" => Criterion::default(),
            Some(("node_cap", n)) => Criterion::node_cap(whole(n)?),
            Some(("quiet_nodes", n)) => Criterion::QuietNodes { nodes: whole(n)? },
            Some(("coverage_at_least", x)) => Criterion::CoverageAtLeast {
                coverage: x.trim().parse().map_err(|_| bad("not a number"))?,
            },
            _ => label.parse()?,
        };
        criterion.validate()?;
        Ok(Self {
            label: label.to_string(),
            criterion,
        })
    }
}

/// A grid as written in a grid file (JSON) or given on the command line: every field a
/// text, checked by [`Grid::new`].
///
/// ```
/// let spec: roadmap_monitor::sweep::GridSpec =
///     serde_json::from_str(r#"{"scenes": ["boxes-2d"], "seeds": "1-3"}"#)?;
/// assert_eq!(spec.samplers.len(), 5);
/// assert_eq!(spec.connections, ["knn:10"]);
/// # Ok::<(), serde_json::Error>(())
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridSpec {
    /// Built-in scene names or scene files.
    pub scenes: Vec<String>,
    /// Sampler names; all five when left out.
    #[serde(default = "all_samplers")]
    pub samplers: Vec<String>,
    /// Connection strategies (`all`, `knn:K`, `radius:R`).
    #[serde(default = "default_connections")]
    pub connections: Vec<String>,
    /// Seeds: `A-B` (both ends included) or `A,B,C`.
    pub seeds: String,
    /// Criterion labels ([`NamedCriterion`]).
    #[serde(default = "default_criteria")]
    pub criteria: Vec<String>,
    /// Criterion grids (docs/criteria-grid.md, e.g. `"window=2,3;eps=0.01,0.02"`): their
    /// rules are judged too, after `criteria`, each labelled by its parameters. Parsed by
    /// [`parse_grids`](super::parse_grids), at most
    /// [`MAX_GRID_RULES`](super::MAX_GRID_RULES) rules in all, counted before any is built.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub criterion_grids: Vec<String>,
    /// Nodes every run grows to.
    #[serde(default = "default_horizon")]
    pub horizon: u64,
    /// Nodes per checkpoint.
    #[serde(default = "default_step")]
    pub step: u64,
    /// Uniform witnesses per run (drawn once per scene from `witness_seed`).
    #[serde(default = "default_witnesses")]
    pub witnesses: usize,
    /// The seed of the witness draw.
    #[serde(default = "default_witness_seed")]
    pub witness_seed: u64,
}

fn all_samplers() -> Vec<String> {
    Method::ALL.iter().map(|m| m.name().to_string()).collect()
}
fn default_connections() -> Vec<String> {
    vec!["knn:10".into()]
}
fn default_criteria() -> Vec<String> {
    vec!["default".into()]
}
fn default_horizon() -> u64 {
    1500
}
fn default_step() -> u64 {
    50
}
fn default_witnesses() -> usize {
    100
}
fn default_witness_seed() -> u64 {
    DEFAULT_WITNESS_SEED
}

/// A grid that does not check: the field and what is wrong with it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct GridError {
    /// The field of [`GridSpec`].
    pub field: &'static str,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for GridError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "grid: {}: {}", self.field, self.message)
    }
}

impl std::error::Error for GridError {}

/// One run of a grid: where it is in the grid's order and what it grows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridRun {
    /// Its place in [`Grid::runs`], from 0.
    pub index: usize,
    /// Index into [`Grid::scenes`].
    pub scene: usize,
    /// The sampler.
    pub sampler: Method,
    /// The connection strategy.
    pub connect: Connect,
    /// The PRM's seed.
    pub seed: u64,
}

/// A checked grid, immutable once built. Its runs are every scene x sampler x connection x
/// seed in that order (the seed varies fastest); every criterion is judged on every run.
///
/// ```
/// use roadmap_monitor::sweep::{Grid, GridSpec};
/// let grid = Grid::new(GridSpec {
///     scenes: vec!["boxes-2d".into(), "maze-2d".into()],
///     samplers: vec!["basic".into(), "gauss".into()],
///     seeds: "1-3".into(),
///     ..serde_json::from_str(r#"{"scenes": [], "seeds": ""}"#).unwrap()
/// })?;
/// assert_eq!(grid.runs().len(), 2 * 2 * 3);
/// assert_eq!(grid.runs()[4].seed, 2);
/// # Ok::<(), roadmap_monitor::sweep::GridError>(())
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    spec: GridSpec,
    samplers: Vec<Method>,
    connections: Vec<Connect>,
    seeds: Vec<u64>,
    criteria: Vec<NamedCriterion>,
}

/// Seeds as `A-B` or `A,B,C`, each once.
fn parse_seeds(text: &str) -> Result<Vec<u64>, String> {
    let number = |s: &str| {
        s.trim()
            .parse::<u64>()
            .map_err(|_| format!("{s:?} is not a seed (a whole number)"))
    };
    let seeds: Vec<u64> = match text.split_once('-') {
        Some((a, b)) => {
            let (a, b) = (number(a)?, number(b)?);
            if b < a {
                return Err(format!("{text:?}: the range ends before it starts"));
            }
            if b - a >= 1_000_000 {
                return Err(format!("{text:?}: at most 1000000 seeds"));
            }
            (a..=b).collect()
        }
        None => text.split(',').map(number).collect::<Result<_, _>>()?,
    };
    let mut sorted = seeds.clone();
    sorted.sort_unstable();
    sorted.dedup();
    if sorted.len() != seeds.len() {
        return Err(format!("{text:?} names a seed twice"));
    }
    Ok(seeds)
}

fn no_repeats(field: &'static str, names: &[String]) -> Result<(), GridError> {
    let mut seen = std::collections::BTreeSet::new();
    if let Some(name) = names.iter().find(|name| !seen.insert(name.as_str())) {
        return Err(GridError {
            field,
            message: format!("{name:?} is named twice"),
        });
    }
    if names.is_empty() {
        return Err(GridError {
            field,
            message: "empty".into(),
        });
    }
    Ok(())
}

impl Grid {
    /// Checks `spec` and normalises its names (samplers and connections as they print).
    ///
    /// # Errors
    ///
    /// [`GridError`] naming the field: an empty list, a name given twice, an unknown
    /// sampler, a bad connection, seed list, criterion or criterion grid, more than
    /// [`MAX_GRID_RUNS`] runs or [`MAX_GRID_RULES`] criteria, a zero horizon, step or
    /// witness count (fewer than 2 witnesses leave connectivity undefined).
    ///
    /// ```
    /// use roadmap_monitor::sweep::{Grid, GridSpec};
    /// let spec = |grids: &[&str]| GridSpec {
    ///     scenes: vec!["boxes-2d".into()],
    ///     seeds: "1".into(),
    ///     criterion_grids: grids.iter().map(|g| g.to_string()).collect(),
    ///     ..serde_json::from_str(r#"{"scenes": [], "seeds": ""}"#).unwrap()
    /// };
    /// let grid = Grid::new(spec(&["window=2,3;eps=0.01"]))?;
    /// let labels: Vec<&str> = grid.criteria().iter().map(|c| c.label.as_str()).collect();
    /// assert_eq!(labels, ["default", "window=2 eps=0.01 rho=0.05", "window=3 eps=0.01 rho=0.05"]);
    /// let e = Grid::new(spec(&["window=1:100:1;eps=0.0001:1:0.0001"])).unwrap_err();
    /// assert_eq!(e.to_string(), "grid: criterion_grids: grid #1: 1000000 rules: at most 100000");
    /// # Ok::<(), roadmap_monitor::sweep::GridError>(())
    /// ```
    pub fn new(mut spec: GridSpec) -> Result<Self, GridError> {
        let fail = |field, message: String| GridError { field, message };
        no_repeats("scenes", &spec.scenes)?;
        let samplers = spec
            .samplers
            .iter()
            .map(|s| s.trim().parse::<Method>())
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| fail("samplers", e.to_string()))?;
        spec.samplers = samplers.iter().map(|m| m.name().to_string()).collect();
        no_repeats("samplers", &spec.samplers)?;
        let connections = spec
            .connections
            .iter()
            .map(|s| s.trim().parse::<Connect>())
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| fail("connections", e.to_string()))?;
        spec.connections = connections.iter().map(Connect::to_string).collect();
        no_repeats("connections", &spec.connections)?;
        let seeds = parse_seeds(&spec.seeds).map_err(|m| fail("seeds", m))?;
        let runs = [
            spec.scenes.len(),
            samplers.len(),
            connections.len(),
            seeds.len(),
        ]
        .iter()
        .try_fold(1u64, |acc, &n| acc.checked_mul(n as u64))
        .filter(|&n| n <= MAX_GRID_RUNS);
        if runs.is_none() {
            return Err(fail(
                "seeds",
                format!(
                    "scenes x samplers x connections x seeds is more than {MAX_GRID_RUNS} runs"
                ),
            ));
        }
        if spec.criteria.len() as u64 > MAX_GRID_RULES {
            return Err(fail(
                "criteria",
                format!("more than {MAX_GRID_RULES} criteria"),
            ));
        }
        let mut criteria = spec
            .criteria
            .iter()
            .map(|s| s.parse::<NamedCriterion>())
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| fail("criteria", e.to_string()))?;
        spec.criteria = criteria.iter().map(|c| c.label.clone()).collect();
        let rules = parse_grids_named(&spec.criterion_grids, "grid")
            .map_err(|m| fail("criterion_grids", m))?;
        if (criteria.len() + rules.len()) as u64 > MAX_GRID_RULES {
            return Err(fail(
                "criterion_grids",
                format!(
                    "{} rules and {} criteria: at most {MAX_GRID_RULES} in all",
                    rules.len(),
                    criteria.len()
                ),
            ));
        }
        criteria.extend(rules.into_iter().map(|r| NamedCriterion {
            label: r.label,
            criterion: r.criterion,
        }));
        let labels: Vec<String> = criteria.iter().map(|c| c.label.clone()).collect();
        no_repeats("criteria", &labels)?;
        if spec.horizon == 0 {
            return Err(fail("horizon", "must be at least 1 node".into()));
        }
        if spec.step == 0 {
            return Err(fail("step", "must be at least 1 node".into()));
        }
        if spec.witnesses < 2 {
            return Err(fail("witnesses", "must be at least 2".into()));
        }
        Ok(Self {
            spec,
            samplers,
            connections,
            seeds,
            criteria,
        })
    }

    /// The grid as written (normalised), for the output directory's `grid.json`.
    pub fn spec(&self) -> &GridSpec {
        &self.spec
    }

    /// The scenes.
    pub fn scenes(&self) -> &[String] {
        &self.spec.scenes
    }

    /// The samplers.
    pub fn samplers(&self) -> &[Method] {
        &self.samplers
    }

    /// The connection strategies.
    pub fn connections(&self) -> &[Connect] {
        &self.connections
    }

    /// The seeds, in the order given.
    pub fn seeds(&self) -> &[u64] {
        &self.seeds
    }

    /// The criteria, each judged on every run.
    pub fn criteria(&self) -> &[NamedCriterion] {
        &self.criteria
    }

    /// Nodes every run grows to.
    pub fn horizon(&self) -> u64 {
        self.spec.horizon
    }

    /// Nodes per checkpoint.
    pub fn step(&self) -> u64 {
        self.spec.step
    }

    /// Witnesses per run.
    pub fn witnesses(&self) -> usize {
        self.spec.witnesses
    }

    /// The seed of the witness draw.
    pub fn witness_seed(&self) -> u64 {
        self.spec.witness_seed
    }

    /// Every run, scene-major, the seed varying fastest. O(runs).
    pub fn runs(&self) -> Vec<GridRun> {
        let mut runs = Vec::new();
        for scene in 0..self.spec.scenes.len() {
            for &sampler in &self.samplers {
                for &connect in &self.connections {
                    for &seed in &self.seeds {
                        runs.push(GridRun {
                            index: runs.len(),
                            scene,
                            sampler,
                            connect,
                            seed,
                        });
                    }
                }
            }
        }
        runs
    }

    /// A run's name for messages: scene, sampler, connection and seed.
    pub fn describe(&self, run: &GridRun) -> String {
        format!(
            "run {} ({} {} {} seed {})",
            run.index, self.spec.scenes[run.scene], run.sampler, run.connect, run.seed
        )
    }

    /// FNV-1a of the normalised grid's JSON: every run file carries it, so that a merge
    /// refuses runs of another grid.
    pub fn fingerprint(&self) -> String {
        let text = serde_json::to_string(&self.spec).expect("a grid serialises");
        format!("{:016x}", crate::catalogue::fnv1a(text.as_bytes()))
    }
}

/// A deterministic share of a grid: shard `index` of `count` takes the runs whose index
/// is `index` modulo `count` (round robin, so that every shard gets its share of each
/// scene and sampler). `0/1` is the whole grid.
///
/// ```
/// use roadmap_monitor::sweep::Shard;
/// let s: Shard = "1/4".parse()?;
/// assert!(s.contains(5) && !s.contains(4));
/// assert_eq!(s.to_string(), "1/4");
/// assert!("4/4".parse::<Shard>().is_err());
/// # Ok::<(), roadmap_monitor::sweep::ShardError>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Shard {
    index: u32,
    count: u32,
}

/// A shard that does not parse or is out of range, or a Slurm environment that gives none.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ShardError {
    /// What was read (`--shard`'s text or the Slurm variables).
    pub source: String,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for ShardError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "shard {}: {}", self.source, self.message)
    }
}

impl std::error::Error for ShardError {}

impl Shard {
    /// The whole grid in one shard.
    pub const WHOLE: Shard = Shard { index: 0, count: 1 };

    /// Shard `index` of `count`.
    ///
    /// # Errors
    ///
    /// [`ShardError`] when `count` is 0 or `index >= count`.
    pub fn new(index: u32, count: u32) -> Result<Self, ShardError> {
        if count == 0 || index >= count {
            return Err(ShardError {
                source: format!("{index}/{count}"),
                message: "needs 0 <= I < N".into(),
            });
        }
        Ok(Self { index, count })
    }

    /// The shard of a Slurm array task, from the variables `get` returns
    /// (`SLURM_ARRAY_TASK_ID`, `_COUNT`, `_MIN`, `_STEP`): task `MIN + i * STEP` is shard
    /// `i` of `COUNT`. `None` outside an array job. The array must be a range
    /// (`--array=0-7`, `--array=1-8:1`), not a list.
    ///
    /// ```
    /// use roadmap_monitor::sweep::Shard;
    /// let env = |name: &str| match name {
    ///     "SLURM_ARRAY_TASK_ID" => Some("6".to_string()),
    ///     "SLURM_ARRAY_TASK_COUNT" => Some("4".to_string()),
    ///     "SLURM_ARRAY_TASK_MIN" => Some("0".to_string()),
    ///     "SLURM_ARRAY_TASK_STEP" => Some("2".to_string()),
    ///     _ => None,
    /// };
    /// assert_eq!(Shard::from_slurm(env)?, Some(Shard::new(3, 4)?));
    /// assert_eq!(Shard::from_slurm(|_| None)?, None);
    /// # Ok::<(), roadmap_monitor::sweep::ShardError>(())
    /// ```
    ///
    /// # Errors
    ///
    /// [`ShardError`] when a variable is not a number or the task is off the range.
    pub fn from_slurm(get: impl Fn(&str) -> Option<String>) -> Result<Option<Self>, ShardError> {
        let Some(id) = get("SLURM_ARRAY_TASK_ID") else {
            return Ok(None);
        };
        let source = || {
            format!(
                "SLURM_ARRAY_TASK_ID={id} SLURM_ARRAY_TASK_COUNT={} SLURM_ARRAY_TASK_MIN={} SLURM_ARRAY_TASK_STEP={}",
                get("SLURM_ARRAY_TASK_COUNT").unwrap_or_default(),
                get("SLURM_ARRAY_TASK_MIN").unwrap_or_default(),
                get("SLURM_ARRAY_TASK_STEP").unwrap_or_default()
            )
        };
        let fail = |message: &str| ShardError {
            source: source(),
            message: message.to_string(),
        };
        let number = |name: &str, default: Option<u64>| -> Result<u64, ShardError> {
            match get(name) {
                Some(v) => v
                    .trim()
                    .parse()
                    .map_err(|_| fail(&format!("{name} is not a number"))),
                None => default.ok_or_else(|| fail(&format!("{name} is not set"))),
            }
        };
        let id = number("SLURM_ARRAY_TASK_ID", None)?;
        let count = number("SLURM_ARRAY_TASK_COUNT", None)?;
        let min = number("SLURM_ARRAY_TASK_MIN", Some(0))?;
        let step = number("SLURM_ARRAY_TASK_STEP", Some(1))?.max(1);
        if id < min || (id - min) % step != 0 {
            return Err(fail(
                "the task is not on the array's range (use --array=A-B)",
            ));
        }
        let index = (id - min) / step;
        if index >= count || count > u32::MAX as u64 {
            return Err(fail("the task is past the array's count (use --array=A-B)"));
        }
        Self::new(index as u32, count as u32).map(Some)
    }

    /// This shard's number, from 0.
    pub fn index(&self) -> u32 {
        self.index
    }

    /// The number of shards.
    pub fn count(&self) -> u32 {
        self.count
    }

    /// Whether run `run` (its index in the grid) is this shard's. O(1).
    pub fn contains(&self, run: usize) -> bool {
        run % self.count as usize == self.index as usize
    }

    /// The shard's directory name in a sweep's output directory: `shard-I-of-N`.
    pub fn dir_name(&self) -> String {
        format!("shard-{}-of-{}", self.index, self.count)
    }

    /// The shard of a directory named by [`dir_name`](Self::dir_name).
    pub fn from_dir_name(name: &str) -> Option<Self> {
        let (i, n) = name.strip_prefix("shard-")?.split_once("-of-")?;
        Self::new(i.parse().ok()?, n.parse().ok()?).ok()
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl FromStr for Shard {
    type Err = ShardError;
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let fail = |message: &str| ShardError {
            source: text.to_string(),
            message: message.to_string(),
        };
        let (i, n) = text
            .split_once('/')
            .ok_or_else(|| fail("is not I/N (shard I of N, 0 <= I < N)"))?;
        let i = i.trim().parse().map_err(|_| fail("I is not a number"))?;
        let n = n.trim().parse().map_err(|_| fail("N is not a number"))?;
        Self::new(i, n).map_err(|_| fail("needs 0 <= I < N"))
    }
}
