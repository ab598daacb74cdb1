//! One run grown once to its horizon with no criterion, every criterion then judged
//! offline on the recording against the truth (the loop of `benches/verdict.rs`).

use crate::catalogue::LoadedScene;
use crate::sampling::{Connect, Method, Prm, PrmError, SampleError, SamplerSettings, sample_nodes};
use crate::{BuildError, CheckpointReport, CheckpointStats, Criterion, Monitor, MonitorConfig};
use std::fmt;
use std::time::Instant;

/// A gain above this (coverage or connectivity) makes a stop false.
pub const MATERIAL: f64 = 0.05;

/// What a run grows: checkpoint step, horizon, witnesses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RecordSettings {
    /// Nodes per checkpoint.
    pub step: u64,
    /// Nodes the run grows to.
    pub horizon: u64,
    /// Uniform witnesses.
    pub witnesses: usize,
    /// The seed of the witness draw (the same witnesses for every run of a scene).
    pub witness_seed: u64,
}

/// What the connectivity a stop should have reached is known from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Truth {
    /// Exact: the free space's connectivity for the run's witnesses (`boxes` scenes,
    /// `BoxesSpace::free_space_components`).
    Exact {
        /// The true witness connectivity.
        connectivity: f64,
    },
    /// By construction: a robot scene whose pieces of free space are known from how it
    /// was built (`cage-2d` of `benches/scenes/`, recognised by its fingerprint); two
    /// witnesses are connectable exactly when they are in one piece.
    ByConstruction {
        /// The true witness connectivity.
        connectivity: f64,
    },
    /// Unknown: the run's own future up to the horizon stands for it.
    Future,
}

impl Truth {
    /// Its name in the database's `truth` enum.
    ///
    /// ```
    /// use roadmap_monitor::sweep::Truth;
    /// assert_eq!(Truth::ByConstruction { connectivity: 0.5 }.name(), "by_construction");
    /// ```
    pub fn name(&self) -> &'static str {
        match self {
            Truth::Exact { .. } => "exact",
            Truth::ByConstruction { .. } => "by_construction",
            Truth::Future => "future",
        }
    }

    /// The true witness connectivity, when it is known (not [`Truth::Future`]).
    ///
    /// ```
    /// use roadmap_monitor::sweep::Truth;
    /// assert_eq!(Truth::Exact { connectivity: 0.25 }.connectivity(), Some(0.25));
    /// assert_eq!(Truth::Future.connectivity(), None);
    /// ```
    pub fn connectivity(&self) -> Option<f64> {
        match self {
            Truth::Exact { connectivity } | Truth::ByConstruction { connectivity } => {
                Some(*connectivity)
            }
            Truth::Future => None,
        }
    }
}

/// A robot scene whose pieces of free space are known by construction.
struct KnownPieces {
    /// The scene's `LoadedScene::fingerprint` (its canonical JSON): an edited scene is
    /// another scene, whose pieces are not known.
    fingerprint: u64,
    /// The piece a free configuration is in.
    piece: fn(&[f64]) -> usize,
}

/// `benches/scenes/cage-2d.json`: the bar's centre is left of the wall (the cage) or
/// right of it; it is never in the wall, whose door is narrower than the bar
/// (docs/convergence.md, *Why `cage-2d`'s truth holds*).
const CAGE_2D: KnownPieces = KnownPieces {
    fingerprint: 0x826d_4729_62e4_7e10,
    piece: |q| usize::from(q[0] > 2.0),
};

/// The scenes whose pieces are known by construction.
const BY_CONSTRUCTION: [KnownPieces; 1] = [CAGE_2D];

/// The piece function of `scene`, when its pieces are known by construction.
fn known_pieces(scene: &LoadedScene) -> Option<fn(&[f64]) -> usize> {
    BY_CONSTRUCTION
        .iter()
        .find(|k| k.fingerprint == scene.fingerprint)
        .map(|k| k.piece)
}

/// The connectivity of `witnesses` when two are connectable exactly when they are in
/// one piece: the pairs within a piece over all pairs. O(witnesses).
fn connectivity_by_piece(witnesses: &[Vec<f64>], piece: fn(&[f64]) -> usize) -> f64 {
    let mut counts = std::collections::BTreeMap::new();
    for w in witnesses {
        *counts.entry(piece(w)).or_insert(0u64) += 1;
    }
    let pairs = |k: u64| (k * k.saturating_sub(1) / 2) as f64;
    let all = pairs(witnesses.len() as u64);
    counts.values().map(|&k| pairs(k)).sum::<f64>() / all.max(1.0)
}

/// The samplers' settings of a scene in a sweep (those of `benches/verdict.rs`): the
/// bounds are walls in a `boxes` scene, whose straight-line planner needs no check; a
/// robot scene's local planner checks its edges.
pub fn sweep_sampler_settings(scene: &LoadedScene) -> SamplerSettings {
    SamplerSettings {
        bounds_as_walls: scene.as_boxes().is_some(),
        local_planner_check: scene.as_boxes().is_none(),
        ..SamplerSettings::default()
    }
}

/// One checkpoint of a recording: the monitor's report and what the run had spent.
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint {
    /// The monitor's report.
    pub report: CheckpointReport,
    /// The sampler's validity checks so far.
    pub validity_checks: u64,
    /// The PRM's local-planner calls so far.
    pub local_planner_calls: u64,
    /// Seconds since the run started.
    pub seconds: f64,
}

/// A run grown to its horizon: every checkpoint and the criteria's view of each.
#[derive(Clone, Debug)]
pub struct Recording {
    /// The checkpoints, in order.
    pub checkpoints: Vec<Checkpoint>,
    /// What a criterion sees at each checkpoint (as many as `checkpoints`).
    pub history: Vec<CheckpointStats>,
    /// The truth of the run.
    pub truth: Truth,
    /// Seconds the run took.
    pub seconds: f64,
}

/// Where one criterion stopped one recorded run, and whether wrongly.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Judged {
    /// The checkpoint (0-based) where the criterion first held, `None` when it never did.
    pub stop: Option<usize>,
    /// The checkpoint the run ends at under this criterion: `stop`, or the last.
    pub at: usize,
    /// Whether the criterion said converged there (not a limit such as a node cap).
    pub converged: bool,
    /// Nodes at `at`.
    pub stop_nodes: u64,
    /// Nodes at the last checkpoint up to `at` that made progress
    /// ([`CheckpointStats::progress_since`]; the first checkpoint when none did): the `P`
    /// of the single-test limit `P + ln(1 / delta) / bound` (docs/convergence.md).
    pub progress_nodes: u64,
    /// A stop short of the truth by more than [`MATERIAL`]: for [`Truth::Exact`] and
    /// [`Truth::ByConstruction`], the true connectivity is above the stop's by more; for
    /// [`Truth::Future`], the run later gains more coverage or connectivity.
    pub false_stop: bool,
    /// `stop_nodes` over [`Recording::oracle_nodes`].
    pub nodes_over_oracle: f64,
}

/// A run that could not be recorded.
#[derive(Debug)]
pub enum RecordError {
    /// The witnesses could not be drawn.
    Witnesses(SampleError),
    /// The monitor could not be built.
    Monitor(BuildError),
    /// The exact truth of a `boxes` scene could not be computed.
    Truth(String),
    /// The PRM failed (its sampler gave up).
    Run(PrmError),
    /// The horizon was reached with no checkpoint (a zero step or horizon).
    Empty,
}

impl fmt::Display for RecordError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Witnesses(e) => write!(f, "witnesses: {e}"),
            Self::Monitor(e) => write!(f, "monitor: {e}"),
            Self::Truth(e) => write!(f, "truth: {e}"),
            Self::Run(e) => write!(f, "run: {e}"),
            Self::Empty => f.write_str("the run took no checkpoint (step and horizon >= 1)"),
        }
    }
}

impl std::error::Error for RecordError {}

/// The uniform witnesses of a scene and the run's truth.
fn witnesses_and_truth(
    scene: &LoadedScene,
    settings: &RecordSettings,
) -> Result<(Vec<Vec<f64>>, Truth), RecordError> {
    let space = &*scene.space;
    let sampler = sweep_sampler_settings(scene);
    let witnesses = sample_nodes(
        space,
        Method::Basic,
        &sampler,
        settings.witnesses,
        settings.witness_seed,
    )
    .map_err(RecordError::Witnesses)?;
    let truth = match (scene.as_boxes(), known_pieces(scene)) {
        (Some(boxes), _) => Truth::Exact {
            connectivity: boxes
                .free_space_components()
                .map_err(|e| RecordError::Truth(e.to_string()))?
                .connectivity(&witnesses),
        },
        (None, Some(piece)) => Truth::ByConstruction {
            connectivity: connectivity_by_piece(&witnesses, piece),
        },
        (None, None) => Truth::Future,
    };
    Ok((witnesses, truth))
}

/// Grows one PRM on `scene` with `method`, `connect` and `seed` to `settings.horizon`
/// nodes, a checkpoint every `settings.step` nodes, watched by a monitor with no criterion
/// ([`Criterion::Never`]) over the scene's uniform witnesses. The truth is exact for a
/// `boxes` scene, by construction for a scene whose pieces are known (`cage-2d`), else
/// the run's future.
///
/// Cost: one PRM run to the horizon (the sampler's work and the connection strategy's
/// local-planner calls) plus the monitor's; for a `boxes` scene, one exact decomposition
/// of the free space.
///
/// # Errors
///
/// [`RecordError`]: the witnesses, the monitor, the truth or the run failed.
///
/// ```
/// use roadmap_monitor::catalogue::load_scene;
/// use roadmap_monitor::sampling::{Connect, Method};
/// use roadmap_monitor::sweep::{RecordSettings, Truth, record_run};
/// use roadmap_monitor::Criterion;
///
/// let scene = load_scene("boxes-2d")?;
/// let settings = RecordSettings { step: 50, horizon: 300, witnesses: 30, witness_seed: 7 };
/// let run = record_run(&scene, Method::Basic, Connect::Nearest(10), 1, &settings)?;
/// assert_eq!(run.checkpoints.len(), 6);
/// assert!(matches!(run.truth, Truth::Exact { .. }));
/// let never = run.judge(&Criterion::Never);
/// assert_eq!((never.stop, never.at, never.stop_nodes), (None, 5, 300));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub fn record_run(
    scene: &LoadedScene,
    method: Method,
    connect: Connect,
    seed: u64,
    settings: &RecordSettings,
) -> Result<Recording, RecordError> {
    let space = &*scene.space;
    let (witnesses, truth) = witnesses_and_truth(scene, settings)?;
    let config = MonitorConfig::builder(space.state_dimension())
        .witnesses(witnesses)
        .criterion(Criterion::Never)
        .build()
        .map_err(RecordError::Monitor)?;
    let mut monitor = Monitor::new(config, space).map_err(RecordError::Monitor)?;
    let sampler = sweep_sampler_settings(scene);
    let mut prm = Prm::new(space, method, &sampler, seed, connect).map_err(RecordError::Run)?;
    let started = Instant::now();
    let mut seconds = Vec::new();
    let (steps, _) = prm
        .run(&mut monitor, settings.step, settings.horizon, |_| {
            seconds.push(started.elapsed().as_secs_f64())
        })
        .map_err(RecordError::Run)?;
    if steps.is_empty() {
        return Err(RecordError::Empty);
    }
    let checkpoints = steps
        .into_iter()
        .zip(seconds)
        .map(|(step, seconds)| Checkpoint {
            report: step.report,
            validity_checks: step.sampler.validity_checks,
            local_planner_calls: step.local_planner_calls,
            seconds,
        })
        .collect();
    Ok(Recording {
        checkpoints,
        history: monitor.history().to_vec(),
        truth,
        seconds: started.elapsed().as_secs_f64(),
    })
}

impl Recording {
    /// The nodes of the first checkpoint within [`MATERIAL`] of the run's final coverage
    /// and connectivity (at least 1): what an oracle that knew the end would have grown.
    /// O(checkpoints).
    pub fn oracle_nodes(&self) -> u64 {
        let end = &self
            .checkpoints
            .last()
            .expect("a recording has a checkpoint")
            .report
            .figures;
        self.checkpoints
            .iter()
            .map(|c| &c.report.figures)
            .find(|f| {
                (f.coverage - end.coverage).abs() <= MATERIAL
                    && (f.connectivity - end.connectivity).abs() <= MATERIAL
            })
            .map_or(end.nodes, |f| f.nodes)
            .max(1)
    }

    /// Where `rule` would have stopped this run: the first prefix of the history on which
    /// it holds. O(checkpoints x the rule's window).
    pub fn judge(&self, rule: &Criterion) -> Judged {
        let stop = (1..=self.history.len())
            .map(|i| (i, rule.evaluate(&self.history[..i])))
            .find(|(_, v)| v.holds);
        let at = stop.as_ref().map_or(self.checkpoints.len(), |(i, _)| *i) - 1;
        let figures = &self.checkpoints[at].report.figures;
        let false_stop = stop.is_some()
            && match self.truth.connectivity() {
                Some(connectivity) => connectivity - figures.connectivity > MATERIAL,
                None => self.checkpoints[at..].iter().any(|c| {
                    c.report.figures.connectivity - figures.connectivity > MATERIAL
                        || c.report.figures.coverage - figures.coverage > MATERIAL
                }),
            };
        let last_progress = (1..=at)
            .rev()
            .find(|&i| self.history[i].progress_since(&self.history[i - 1]))
            .unwrap_or(0);
        Judged {
            stop: stop.as_ref().map(|(i, _)| i - 1),
            at,
            converged: stop.as_ref().is_some_and(|(_, v)| v.converged),
            stop_nodes: figures.nodes,
            progress_nodes: self.checkpoints[last_progress].report.figures.nodes,
            false_stop,
            nodes_over_oracle: figures.nodes as f64 / self.oracle_nodes() as f64,
        }
    }
}
