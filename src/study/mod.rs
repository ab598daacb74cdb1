//! The paper's study (its Sections 4 and 5) on one scene, as data.
//!
//! For every method and seed, one PRM grows one roadmap, watched by two monitors at once:
//!
//! - **Section 4**: uniform witnesses, a checkpoint every step of the method's size, for
//!   [`StudyConfig::steps`] steps (the evolution of revealing nodes, trapped nodes and
//!   witness queries, the paper's Figures 4-6). The monitor goes on riding the roadmap past
//!   those steps, up to the node cap, until its criterion says converged, so that the step
//!   at which it stopped is known ([`MethodRun::section4_stop`]).
//! - **Section 5**: the mixed witnesses (so many drawn from each method), a checkpoint at
//!   [`StudyConfig::table2_nodes`] (the Table 2 map) and then every step, until the
//!   criterion stops it or the node cap (the Table 3 map). The ten pairs of
//!   [`PAIRS`] are then compared map to map (what each covers and connects of the other) for the same seed.
//!
//! Both sections see the same roadmap the two runs of the paper would grow from the same
//! seed: a PRM's roadmap does not depend on where its checkpoints fall, so sharing the
//! growth halves the collision work and changes no figure.
//!
//! [`run_study`] does the work in parallel (rayon: one job per method and seed, then one
//! per pair and seed); the CLI's `study` command only formats what it returns.

mod stats;

pub use stats::{MeanSd, mean_sd};

use crate::compare::{CompareError, compare};
use crate::sampling::{Connect, Method, Prm, PrmError, SamplerSettings};
use crate::space::StateSpace;
use crate::{
    BuildError, CheckpointReport, Criterion, Monitor, MonitorConfig, Roadmap, UsableBasis,
};
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::fmt;
use std::time::Instant;

/// The paper's ten pairs of Tables 2 and 3, in its order: `(a, b)` compares map `a` with
/// map `b`.
pub const PAIRS: [(Method, Method); 10] = [
    (Method::Bridge, Method::Gauss),
    (Method::Bridge, Method::Maprm),
    (Method::Gauss, Method::Maprm),
    (Method::Obprm, Method::Bridge),
    (Method::Obprm, Method::Gauss),
    (Method::Obprm, Method::Basic),
    (Method::Obprm, Method::Maprm),
    (Method::Basic, Method::Bridge),
    (Method::Basic, Method::Gauss),
    (Method::Basic, Method::Maprm),
];

/// The step size of `method` on the built-in scene `scene`: the paper's Table 1 as printed
/// for `hook`, `maze` and `serial-walls` (MAPRM, which Table 1 lacks, takes GaussPRM's
/// step), and Table 1's Hook column divided by ten for every other scene (MAPRM between
/// GaussPRM and Bridge-Test), so that a run on a small scene shows about ten steps before
/// it converges.
///
/// ```
/// use roadmap_monitor::{sampling::Method, study::table1_step};
/// assert_eq!(table1_step("hook", Method::Basic), 300);
/// assert_eq!(table1_step("serial-walls", Method::Bridge), 50);
/// assert_eq!(table1_step("boxes-2d", Method::Obprm), 10);
/// ```
pub fn table1_step(scene: &str, method: Method) -> u64 {
    let column = match scene {
        "hook" => [300, 50, 200, 150, 200],
        "maze" => [200, 50, 50, 50, 50],
        "serial-walls" => [400, 200, 100, 50, 100],
        _ => [30, 10, 20, 15, 20],
    };
    column[Method::ALL.iter().position(|&m| m == method).unwrap_or(0)]
}

/// What a study runs. Every count must be at least 1 ([`StudyError::Zero`] otherwise).
#[derive(Clone, Debug)]
pub struct StudyConfig {
    /// Independent runs (seeds) per method.
    pub runs: u64,
    /// The seed of the first run; run `i` of every method uses `first_seed + i`.
    pub first_seed: u64,
    /// Section 4: the steps each run shows.
    pub steps: u64,
    /// Nodes per step, per method; a method left out takes [`table1_step`]`("", method)`.
    pub step_sizes: BTreeMap<Method, u64>,
    /// Table 2: nodes per map.
    pub table2_nodes: u64,
    /// Table 3 (and Section 4's search for the stop): the node cap.
    pub max_nodes: u64,
    /// The seeds (the first so many) whose Table 3 maps are compared pairwise; Table 2's
    /// are compared for every seed. Comparing two maps of `n` nodes asks up to `n^2`
    /// questions of the local planner, which at 5,000 nodes on a robot scene is the
    /// dearest part of a study by far.
    pub table3_pair_runs: u64,
    /// How the PRM connects a new node.
    pub connect: Connect,
    /// The samplers' knobs.
    pub settings: SamplerSettings,
    /// The usable fraction of every monitor and comparison.
    pub usable_fraction: f64,
    /// The usable basis of every monitor and comparison.
    pub usable_basis: UsableBasis,
    /// The confidence of the monitors' intervals.
    pub confidence: f64,
    /// The convergence criterion of both sections (Section 5 adds the node cap).
    pub criterion: Criterion,
    /// Section 4's witnesses.
    pub uniform_witnesses: Vec<Vec<f64>>,
    /// Section 5's witnesses.
    pub mixed_witnesses: Vec<Vec<f64>>,
}

impl StudyConfig {
    /// The step size of `method`.
    pub fn step_of(&self, method: Method) -> u64 {
        self.step_sizes
            .get(&method)
            .copied()
            .unwrap_or_else(|| table1_step("", method))
    }

    fn monitor_config(
        &self,
        dimension: usize,
        witnesses: &[Vec<f64>],
        criterion: Criterion,
    ) -> Result<MonitorConfig, BuildError> {
        MonitorConfig::builder(dimension)
            .usable_fraction(self.usable_fraction)
            .usable_basis(self.usable_basis)
            .witnesses(witnesses.to_vec())
            .criterion(criterion)
            .confidence(self.confidence)
            .build()
    }

    fn check(&self) -> Result<(), StudyError> {
        for (value, what) in [
            (self.runs, "runs"),
            (self.steps, "steps"),
            (self.table2_nodes, "table2_nodes"),
            (self.max_nodes, "max_nodes"),
            (self.uniform_witnesses.len() as u64, "uniform_witnesses"),
            (self.mixed_witnesses.len() as u64, "mixed_witnesses"),
        ] {
            if value == 0 {
                return Err(StudyError::Zero { what });
            }
        }
        if let Some((&method, _)) = self.step_sizes.iter().find(|(_, n)| **n == 0) {
            return Err(StudyError::ZeroStep { method });
        }
        Ok(())
    }
}

/// A failed study.
#[derive(Debug)]
pub enum StudyError {
    /// A count of the configuration is zero.
    Zero {
        /// The field of [`StudyConfig`].
        what: &'static str,
    },
    /// A method's step size is zero.
    ZeroStep {
        /// The method.
        method: Method,
    },
    /// A monitor could not be built from the configuration (bad witnesses, fraction,
    /// confidence or criterion).
    Monitor(BuildError),
    /// A run failed: its sampler gave up, or the monitor refused what it grew.
    Run {
        /// The method of the run.
        method: Method,
        /// Its seed.
        seed: u64,
        /// Why.
        error: PrmError,
    },
    /// Parts of a sharded study do not make the whole: a seed missing, run twice, or off
    /// the study's seeds.
    Parts {
        /// What is wrong, naming the method and seed.
        message: String,
    },
    /// A pairwise comparison failed.
    Compare {
        /// The pair.
        pair: (Method, Method),
        /// The seed of the two maps.
        seed: u64,
        /// Why.
        error: CompareError,
    },
}

impl fmt::Display for StudyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Zero { what } => write!(f, "{what} must be at least 1"),
            Self::ZeroStep { method } => write!(f, "the step of {method} must be at least 1"),
            Self::Monitor(error) => write!(f, "monitor: {error}"),
            Self::Run {
                method,
                seed,
                error,
            } => write!(f, "{method} seed {seed}: {error}"),
            Self::Compare {
                pair: (a, b),
                seed,
                error,
            } => write!(f, "compare {a} with {b}, seed {seed}: {error}"),
            Self::Parts { message } => f.write_str(message),
        }
    }
}

impl std::error::Error for StudyError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Monitor(error) => Some(error),
            Self::Run { error, .. } => Some(error),
            Self::Compare { error, .. } => Some(error),
            Self::Zero { .. } | Self::ZeroStep { .. } | Self::Parts { .. } => None,
        }
    }
}

/// One Section 4 checkpoint of one run.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StepPoint {
    /// Nodes of the roadmap.
    pub nodes: u64,
    /// Revealing nodes of the step.
    pub revealing: u64,
    /// Trapped nodes of the step.
    pub trapped: u64,
    /// Witness pairs connected.
    pub witness_queries: u64,
    /// Witness coverage.
    pub coverage: f64,
    /// Witness connectivity.
    pub connectivity: f64,
    /// Whether the criterion said converged here.
    pub converged: bool,
}

impl StepPoint {
    fn of(report: &CheckpointReport) -> Self {
        Self {
            nodes: report.figures.nodes,
            revealing: report.revealing,
            trapped: report.trapped,
            witness_queries: report.figures.witness_queries,
            coverage: report.figures.coverage,
            connectivity: report.figures.connectivity,
            converged: report.converged,
        }
    }
}

/// The single-map figures of a Table 2 or Table 3 row, for one run.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MapRow {
    /// Nodes.
    pub nodes: u64,
    /// Validity checks of node generation (the paper's #CD NodeGen).
    pub validity_checks: u64,
    /// MAPRM's clearance queries, counted apart.
    pub clearance_queries: u64,
    /// Connected components.
    pub components: u64,
    /// Usable components.
    pub usable_components: u64,
    /// Witnesses connectable.
    pub witness_connectable: u64,
    /// Witness pairs connected.
    pub witness_queries: u64,
    /// Witness coverage.
    pub coverage: f64,
    /// Witness connectivity.
    pub connectivity: f64,
    /// Whether the criterion said converged (false at the node cap).
    pub converged: bool,
}

/// What two roadmaps say of each other, both ways.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct PairFigures {
    /// Spanning components of `a` in `b`'s terms.
    pub spanning_a_to_b: u64,
    /// Spanning components of `b` in `a`'s terms.
    pub spanning_b_to_a: u64,
    /// Nodes of `a` that `b` does not see.
    pub revealing_a_to_b: u64,
    /// Nodes of `a` seen only by unusable components of `b`.
    pub trapped_a_to_b: u64,
    /// Nodes of `b` that `a` does not see.
    pub revealing_b_to_a: u64,
    /// Nodes of `b` seen only by unusable components of `a`.
    pub trapped_b_to_a: u64,
}

/// One method's run for one seed.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MethodRun {
    /// The method.
    pub method: Method,
    /// The seed.
    pub seed: u64,
    /// Section 4: the first [`StudyConfig::steps`] checkpoints.
    pub section4: Vec<StepPoint>,
    /// Section 4: the step (1-based) at which the criterion first said converged, followed
    /// past the steps shown up to the node cap; `None` when it never did.
    pub section4_stop: Option<u64>,
    /// The Table 2 map's row.
    pub table2: MapRow,
    /// The Table 3 map's row.
    pub table3: MapRow,
    /// The Table 2 map.
    #[serde(skip)]
    pub table2_map: Roadmap,
    /// The Table 3 map.
    #[serde(skip)]
    pub table3_map: Roadmap,
}

/// One pair's comparison for one seed.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct PairRun {
    /// Map `a`'s method.
    pub a: Method,
    /// Map `b`'s method.
    pub b: Method,
    /// The seed of both maps.
    pub seed: u64,
    /// The Table 2 maps compared.
    pub table2: PairFigures,
    /// The Table 3 maps compared; `None` for seeds past [`StudyConfig::table3_pair_runs`].
    pub table3: Option<PairFigures>,
}

/// What a study found: every run, every pair, and the wall-clock time.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Study {
    /// The runs, method by method in [`Method::ALL`]'s order, seeds in order.
    pub runs: Vec<MethodRun>,
    /// The pairs, in [`PAIRS`]' order, seeds in order.
    pub pairs: Vec<PairRun>,
    /// Seconds of wall clock the study took.
    pub seconds: f64,
}

impl Study {
    /// The study of `config` from its parts ([`run_study_seeds`] over shards of its
    /// seeds): runs method by method and pairs in [`PAIRS`]' order, seeds in order, as
    /// [`run_study`] returns them; `seconds` is the parts' sum. O(runs log runs).
    ///
    /// # Errors
    ///
    /// [`StudyError::Parts`] naming the method (or pair) and seed that is missing, given
    /// twice, or off the study's seeds.
    pub fn merge(config: &StudyConfig, parts: Vec<Study>) -> Result<Study, StudyError> {
        let mut runs = Vec::new();
        let mut pairs = Vec::new();
        let mut seconds = 0.0;
        for part in parts {
            runs.extend(part.runs);
            pairs.extend(part.pairs);
            seconds += part.seconds;
        }
        let order = |m: Method| Method::ALL.iter().position(|&x| x == m).unwrap_or(0);
        runs.sort_by_key(|r: &MethodRun| (order(r.method), r.seed));
        pairs.sort_by_key(|p: &PairRun| {
            (
                PAIRS
                    .iter()
                    .position(|&x| x == (p.a, p.b))
                    .unwrap_or(PAIRS.len()),
                p.seed,
            )
        });
        let fail = |message: String| Err(StudyError::Parts { message });
        let seeds: Vec<u64> = (0..config.runs).map(|r| config.first_seed + r).collect();
        let want_runs: Vec<(Method, u64)> = Method::ALL
            .iter()
            .flat_map(|&m| seeds.iter().map(move |&s| (m, s)))
            .collect();
        let got_runs: Vec<(Method, u64)> = runs.iter().map(|r| (r.method, r.seed)).collect();
        if let Some(w) = got_runs.windows(2).find(|w| w[0] == w[1]) {
            return fail(format!("{} seed {} is in two parts", w[0].0, w[0].1));
        }
        if let Some((m, s)) = got_runs.iter().find(|r| !want_runs.contains(r)) {
            return fail(format!("{m} seed {s} is not one of the study's seeds"));
        }
        if let Some((m, s)) = want_runs.iter().find(|r| !got_runs.contains(r)) {
            return fail(format!("{m} seed {s} is in no part"));
        }
        let want_pairs: Vec<((Method, Method), u64)> = PAIRS
            .iter()
            .flat_map(|&p| seeds.iter().map(move |&s| (p, s)))
            .collect();
        let got_pairs: Vec<((Method, Method), u64)> =
            pairs.iter().map(|p| ((p.a, p.b), p.seed)).collect();
        if want_pairs != got_pairs {
            return fail(format!(
                "the parts hold {} pair comparisons, the study {}",
                got_pairs.len(),
                want_pairs.len()
            ));
        }
        Ok(Study {
            runs,
            pairs,
            seconds,
        })
    }

    /// The runs of `method`, seeds in order.
    pub fn runs_of(&self, method: Method) -> impl Iterator<Item = &MethodRun> {
        self.runs.iter().filter(move |r| r.method == method)
    }

    /// The comparisons of pair `(a, b)`, seeds in order.
    pub fn pairs_of(&self, a: Method, b: Method) -> impl Iterator<Item = &PairRun> {
        self.pairs.iter().filter(move |p| (p.a, p.b) == (a, b))
    }

    /// Section 4: the mean and sample standard deviation over `method`'s runs of `pick` at
    /// each step shown.
    pub fn section4_series(&self, method: Method, pick: fn(&StepPoint) -> f64) -> Vec<MeanSd> {
        let runs: Vec<&MethodRun> = self.runs_of(method).collect();
        let steps = runs.iter().map(|r| r.section4.len()).min().unwrap_or(0);
        (0..steps)
            .map(|s| {
                mean_sd(
                    &runs
                        .iter()
                        .map(|r| pick(&r.section4[s]))
                        .collect::<Vec<_>>(),
                )
            })
            .collect()
    }
}

/// Runs the study of `config` over `space`, calling `progress` once per finished job
/// (there are `5 runs + 10 runs` jobs).
///
/// Cost: per method and seed, one PRM to the larger of the Section 4 length, the Section
/// 5 stop and the Section 4 stop (at most [`StudyConfig::max_nodes`] nodes, unless the
/// Section 4 steps alone go further), watched by two monitors; then per pair and seed two
/// comparisons of O(|a| |b|) visibility queries at worst.
///
/// # Errors
///
/// [`StudyError`]: a zero count, a monitor that cannot be built, a sampler that gives up,
/// a comparison that fails. The first error ends the study.
///
/// ```
/// use roadmap_monitor::catalogue::load_scene;
/// use roadmap_monitor::sampling::{sample_nodes, Connect, Method, SamplerSettings};
/// use roadmap_monitor::study::{run_study, StudyConfig};
/// use roadmap_monitor::{Criterion, UsableBasis};
///
/// let scene = load_scene("boxes-2d")?;
/// let space = &*scene.space;
/// let settings = SamplerSettings { bounds_as_walls: true, ..SamplerSettings::default() };
/// let config = StudyConfig {
///     runs: 2,
///     first_seed: 1,
///     steps: 3,
///     step_sizes: Default::default(),
///     table2_nodes: 20,
///     max_nodes: 200,
///     table3_pair_runs: 1,
///     connect: Connect::All,
///     settings: settings.clone(),
///     usable_fraction: 0.01,
///     usable_basis: UsableBasis::Largest,
///     confidence: 0.95,
///     criterion: Criterion::default(),
///     uniform_witnesses: sample_nodes(space, Method::Basic, &settings, 20, 7)?,
///     mixed_witnesses: sample_nodes(space, Method::Basic, &settings, 25, 8)?,
/// };
/// let study = run_study(space, &config, &|| {})?;
/// assert_eq!((study.runs.len(), study.pairs.len()), (10, 20));
/// assert!(study.runs.iter().all(|r| r.section4.len() == 3 && r.table2.nodes == 20));
/// assert_eq!(study.pairs.iter().filter(|p| p.table3.is_some()).count(), 10);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn run_study<S>(
    space: &S,
    config: &StudyConfig,
    progress: &(dyn Fn() + Sync),
) -> Result<Study, StudyError>
where
    S: StateSpace + Sync + ?Sized,
{
    let seeds: Vec<u64> = (0..config.runs).map(|r| config.first_seed + r).collect();
    run_study_seeds(space, config, &seeds, progress)
}

/// The seeds of shard `index` of `count` of a study: its `i`-th seed (from
/// [`StudyConfig::first_seed`]) when `i` is `index` modulo `count`. Every method and
/// every pair of a seed stay in one shard, so the shard compares its own maps.
///
/// ```
/// # use roadmap_monitor::study::shard_seeds;
/// assert_eq!(shard_seeds(1, 10, 1, 4), [2, 6, 10]);
/// ```
pub fn shard_seeds(first_seed: u64, runs: u64, index: u64, count: u64) -> Vec<u64> {
    (0..runs)
        .filter(|r| count > 0 && r % count == index)
        .map(|r| first_seed + r)
        .collect()
}

/// [`run_study`] for some of the study's seeds only (a shard, [`shard_seeds`]): every
/// method and every pair of those seeds. [`Study::merge`] puts the parts back together
/// into what [`run_study`] returns.
///
/// # Errors
///
/// As [`run_study`], and [`StudyError::Parts`] for a seed off the study's seeds or given
/// twice.
pub fn run_study_seeds<S>(
    space: &S,
    config: &StudyConfig,
    seeds: &[u64],
    progress: &(dyn Fn() + Sync),
) -> Result<Study, StudyError>
where
    S: StateSpace + Sync + ?Sized,
{
    config.check()?;
    for (i, &seed) in seeds.iter().enumerate() {
        if seed < config.first_seed || seed - config.first_seed >= config.runs {
            return Err(StudyError::Parts {
                message: format!(
                    "seed {seed} is not one of the study's (seeds {}..={})",
                    config.first_seed,
                    config.first_seed + config.runs - 1
                ),
            });
        }
        if seeds[..i].contains(&seed) {
            return Err(StudyError::Parts {
                message: format!("seed {seed} is given twice"),
            });
        }
    }
    let started = Instant::now();
    let jobs: Vec<(Method, u64)> = Method::ALL
        .iter()
        .flat_map(|&m| seeds.iter().map(move |&seed| (m, seed)))
        .collect();
    let runs: Vec<MethodRun> = jobs
        .par_iter()
        .map(|&(method, seed)| {
            let out = run_method(space, config, method, seed);
            progress();
            out
        })
        .collect::<Result<_, _>>()?;
    let run_of = |method: Method, seed: u64| {
        runs.iter()
            .find(|run| (run.method, run.seed) == (method, seed))
            .expect("every method ran for every seed")
    };
    let pair_jobs: Vec<((Method, Method), u64)> = PAIRS
        .iter()
        .flat_map(|&p| seeds.iter().map(move |&seed| (p, seed)))
        .collect();
    let pairs: Vec<PairRun> = pair_jobs
        .par_iter()
        .map(|&((a, b), seed)| {
            let (run_a, run_b) = (run_of(a, seed), run_of(b, seed));
            let fail = |error| StudyError::Compare {
                pair: (a, b),
                seed,
                error,
            };
            let table2 =
                pairwise(space, &run_a.table2_map, &run_b.table2_map, config).map_err(fail)?;
            let table3 = if seed - config.first_seed < config.table3_pair_runs {
                Some(pairwise(space, &run_a.table3_map, &run_b.table3_map, config).map_err(fail)?)
            } else {
                None
            };
            progress();
            Ok(PairRun {
                a,
                b,
                seed,
                table2,
                table3,
            })
        })
        .collect::<Result<_, StudyError>>()?;
    Ok(Study {
        runs,
        pairs,
        seconds: started.elapsed().as_secs_f64(),
    })
}

/// One method and seed: one PRM watched by the Section 4 and the Section 5 monitor.
fn run_method<S>(
    space: &S,
    config: &StudyConfig,
    method: Method,
    seed: u64,
) -> Result<MethodRun, StudyError>
where
    S: StateSpace + Sync + ?Sized,
{
    let dimension = space.state_dimension();
    let build = |witnesses: &[Vec<f64>], criterion: Criterion| {
        config
            .monitor_config(dimension, witnesses, criterion)
            .and_then(|c| Monitor::new(c, space))
            .map_err(StudyError::Monitor)
    };
    let mut section4 = build(&config.uniform_witnesses, config.criterion.clone())?;
    let mut section5 = build(
        &config.mixed_witnesses,
        config.criterion.clone() | Criterion::node_cap(config.max_nodes),
    )?;
    let fail = |error| StudyError::Run {
        method,
        seed,
        error,
    };
    let mut prm = Prm::new(space, method, &config.settings, seed, config.connect).map_err(fail)?;
    let step = config.step_of(method);

    let mut points = Vec::new();
    let mut stop4 = None;
    let mut checkpoints4 = 0u64;
    let mut next4 = Some(step);
    let mut next5 = Some(config.table2_nodes.min(config.max_nodes));
    let mut table2: Option<(MapRow, Roadmap)> = None;
    let mut table3: Option<(MapRow, Roadmap)> = None;
    while let Some(target) = next4.into_iter().chain(next5).min() {
        let count = target - prm.nodes();
        // A monitor still in use sees every node; one that is done sees no more.
        match (next4.is_some(), next5.is_some()) {
            (true, true) => prm.add_nodes_to_each(count, &mut [&mut section4, &mut section5]),
            (true, false) => prm.add_nodes_to_each(count, &mut [&mut section4]),
            (false, _) => prm.add_nodes_to_each(count, &mut [&mut section5]),
        }
        .map_err(fail)?;
        if next4 == Some(target) {
            let report = section4.checkpoint();
            checkpoints4 += 1;
            if stop4.is_none() && report.converged {
                stop4 = Some(checkpoints4);
            }
            if checkpoints4 <= config.steps {
                points.push(StepPoint::of(&report));
            }
            let following = target + step;
            next4 = (checkpoints4 < config.steps
                || (stop4.is_none() && following <= config.max_nodes))
                .then_some(following);
        }
        if next5 == Some(target) {
            let report = section5.checkpoint();
            let row = map_row(&report, &prm);
            if table2.is_none() {
                table2 = Some((row.clone(), prm.roadmap()));
            }
            if section5.should_stop() || prm.nodes() >= config.max_nodes {
                table3 = Some((row, prm.roadmap()));
                next5 = None;
            } else {
                next5 = Some((target + step).min(config.max_nodes));
            }
        }
    }
    let (table2, table2_map) = table2.expect("the first Section 5 checkpoint is taken");
    let (table3, table3_map) = table3.expect("Section 5 ends at a checkpoint");
    Ok(MethodRun {
        method,
        seed,
        section4: points,
        section4_stop: stop4,
        table2,
        table3,
        table2_map,
        table3_map,
    })
}

fn map_row<S: StateSpace + ?Sized>(report: &CheckpointReport, prm: &Prm<'_, S>) -> MapRow {
    let counts = prm.sampler_counts();
    MapRow {
        nodes: report.figures.nodes,
        validity_checks: counts.validity_checks,
        clearance_queries: counts.clearance_queries,
        components: report.figures.components,
        usable_components: report.figures.usable_components,
        witness_connectable: report.figures.witness_connectable,
        witness_queries: report.figures.witness_queries,
        coverage: report.figures.coverage,
        connectivity: report.figures.connectivity,
        converged: report.converged,
    }
}

/// The pairwise figures of maps `a` and `b` (no witnesses: the tables' witness figures
/// come from the monitors).
fn pairwise<S: StateSpace + ?Sized>(
    space: &S,
    a: &Roadmap,
    b: &Roadmap,
    config: &StudyConfig,
) -> Result<PairFigures, CompareError> {
    let c = compare(
        &space,
        a,
        b,
        &[],
        config.usable_fraction,
        config.usable_basis,
    )?;
    Ok(PairFigures {
        spanning_a_to_b: c.a_to_b.spanning,
        spanning_b_to_a: c.b_to_a.spanning,
        revealing_a_to_b: c.a_to_b.revealing,
        trapped_a_to_b: c.a_to_b.trapped,
        revealing_b_to_a: c.b_to_a.revealing,
        trapped_b_to_a: c.b_to_a.trapped,
    })
}
