//! Convergence criteria that compose, like OMPL's planner termination conditions.

use crate::error::BuildError;
use serde::{Deserialize, Serialize};
use std::ops::{BitAnd, BitOr};

/// What a criterion looks at for one checkpoint.
///
/// ```
/// use roadmap_monitor::CheckpointStats;
/// let s = CheckpointStats { coverage: 0.5, connectivity: 0.2, revealing: 3, new_nodes: 100, nodes: 400, ..Default::default() };
/// assert_eq!(s.nodes, 400);
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CheckpointStats {
    /// Witness coverage at this checkpoint.
    pub coverage: f64,
    /// Witness connectivity at this checkpoint.
    pub connectivity: f64,
    /// Revealing nodes against the previous checkpoint.
    pub revealing: u64,
    /// Nodes added since the previous checkpoint.
    pub new_nodes: u64,
    /// Nodes in the roadmap.
    pub nodes: u64,
    /// Number of witnesses `W`.
    pub witnesses: u64,
    /// Witnesses that see a usable component (the numerator of coverage).
    pub witness_connectable: u64,
    /// Witness pairs that see one same usable component (the numerator of connectivity).
    pub witness_queries: u64,
    /// Usable components.
    pub usable_components: u64,
    /// Trapped nodes against the previous checkpoint.
    pub trapped: u64,
}

impl CheckpointStats {
    /// Whether the roadmap made progress at this checkpoint against `previous`: a witness
    /// newly sees a usable component or a pair of witnesses newly shares one (the
    /// numerators of coverage and connectivity changed), the usable components were
    /// joined, split or added to, or some new node is revealing. This is what
    /// [`Criterion::Confident`] counts as a change of the roadmap's quality.
    ///
    /// ```
    /// use roadmap_monitor::CheckpointStats;
    /// let a = CheckpointStats { witness_connectable: 5, new_nodes: 50, ..Default::default() };
    /// assert!(!a.progress_since(&a));
    /// assert!(CheckpointStats { usable_components: 2, ..a }.progress_since(&a));
    /// ```
    pub fn progress_since(&self, previous: &CheckpointStats) -> bool {
        self.witness_connectable != previous.witness_connectable
            || self.witness_queries != previous.witness_queries
            || self.usable_components != previous.usable_components
            || self.revealing > 0
    }
}

/// The outcome of a criterion at one checkpoint.
///
/// ```
/// use roadmap_monitor::{CheckpointStats, Criterion};
/// let v = Criterion::node_cap(10).evaluate(&[CheckpointStats { new_nodes: 12, nodes: 12, ..Default::default() }]);
/// assert!(v.holds && !v.converged);
/// assert_eq!(v.stopped_by.as_deref(), Some("node_cap"));
/// ```
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Verdict {
    /// The criterion holds: the run should stop.
    pub holds: bool,
    /// It holds because the roadmap converged (not because of a limit such as a node cap).
    pub converged: bool,
    /// The name of the criterion that holds, or `None`.
    pub stopped_by: Option<String>,
}

/// A stopping rule evaluated at each checkpoint.
///
/// Leaves are either *convergence* tests (the roadmap stopped improving) or *limits*
/// ([`NodeCap`](Criterion::NodeCap)), which stop a run without making it converged.
/// They compose with `&` (all must hold) and `|` (any holds), as OMPL's
/// `PlannerTerminationCondition`s do.
///
/// Windowed tests at checkpoint `i` (1-based) need `i >= window + 1` and look at the
/// checkpoints `j` with `i - window < j <= i`; the change at `j` is the figure at `j`
/// minus the figure at `j - 1`.
///
/// The default, [`Criterion::confident_default`], stops when, with 95% confidence, the
/// chance that one more node still changes the roadmap's quality is below 0.002, or when
/// nothing material is left to gain (docs/convergence.md).
///
/// [`Criterion::spec_default`] is docs/metrics.md §3b, named `spec3b`: coverage and
/// connectivity each changed by at most `eps = 0.01` at each of the last `k = 3`
/// checkpoints, and at each of them at most `rho = 0.05` of the new nodes were revealing.
/// On scenes with narrow passages it stops too early (docs/convergence.md). Why these: a change of one
/// hundredth is below what the paper's tables resolve (whole percents); three quiet
/// checkpoints in a row guard against a single lucky step (the paper's Figures 4-6 show
/// plateaus that break after one or two steps); and few revealing nodes means new samples
/// land where the old roadmap already sees, the paper's own sense of "sampling fails to
/// improve results".
///
/// # Example
///
/// ```
/// use roadmap_monitor::Criterion;
/// // Stop at convergence, or at 5000 nodes at the latest.
/// let rule = Criterion::spec_default() | Criterion::node_cap(5000);
/// assert_eq!(rule.name(), "any(spec3b,node_cap)");
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Criterion {
    /// `|coverage_j - coverage_(j-1)| <= eps` over the window.
    CoverageStable {
        /// Number of checkpoints looked at (k >= 1).
        window: usize,
        /// Largest change allowed.
        eps: f64,
    },
    /// `|connectivity_j - connectivity_(j-1)| <= eps` over the window.
    ConnectivityStable {
        /// Number of checkpoints looked at (k >= 1).
        window: usize,
        /// Largest change allowed.
        eps: f64,
    },
    /// `revealing_j <= rho * new_nodes_j` over the window.
    RevealingRate {
        /// Number of checkpoints looked at (k >= 1).
        window: usize,
        /// Largest fraction of revealing new nodes.
        rho: f64,
    },
    /// The confident rule (docs/convergence.md): holds when no material gain is left
    /// (coverage and connectivity both within `tolerance` of 1), or when, with confidence
    /// `1 - delta`, the chance that one more node makes progress
    /// ([`CheckpointStats::progress_since`]) is below `bound`.
    ///
    /// The second test reads the nodes added since the last checkpoint that made
    /// progress: `n` such quiet nodes at checkpoint `i` pass when
    /// `(1 - bound)^n <= delta / (i (i + 1))`. If every node had a chance of at least
    /// `bound` to make progress, the chance of so long a quiet run at checkpoint `i` is at
    /// most `delta / (i (i + 1))`, and summed over all checkpoints at most `delta`: the rule
    /// stays valid although it is checked at every checkpoint.
    ///
    /// ```
    /// use roadmap_monitor::{CheckpointStats, Criterion};
    /// let rule = Criterion::confident(0.05, 0.01, 0.05)?;
    /// let quiet = CheckpointStats { witnesses: 100, witness_connectable: 90, coverage: 0.9,
    ///     witness_queries: 3000, connectivity: 0.6, usable_components: 2, new_nodes: 50,
    ///     ..Default::default() };
    /// let first = CheckpointStats { revealing: 50, ..quiet };
    /// let mut history = vec![first];
    /// while !rule.evaluate(&history).converged {
    ///     history.push(quiet);
    /// }
    /// // 50 quiet nodes a checkpoint; (0.99)^n <= 0.05 / (i (i + 1)) first at i = 19.
    /// assert_eq!(history.len(), 19);
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    Confident {
        /// One minus the confidence, in (0, 1).
        delta: f64,
        /// The largest chance per node of progress that may be left, in (0, 1].
        bound: f64,
        /// A gain of at most this much is not material, in [0, 1].
        tolerance: f64,
    },
    /// Visibility-PRM and SPARS style: holds after at least `nodes` nodes in a row that
    /// made no progress ([`CheckpointStats::progress_since`]), counted at checkpoints.
    ///
    /// ```
    /// use roadmap_monitor::{CheckpointStats, Criterion};
    /// let quiet = CheckpointStats { new_nodes: 50, ..Default::default() };
    /// let history = [CheckpointStats { revealing: 50, ..quiet }, quiet, quiet];
    /// assert!(Criterion::QuietNodes { nodes: 100 }.evaluate(&history).converged);
    /// assert!(!Criterion::QuietNodes { nodes: 101 }.evaluate(&history).converged);
    /// ```
    QuietNodes {
        /// Nodes in a row without progress.
        nodes: u64,
    },
    /// PMPL style: holds once coverage is at least this fraction.
    ///
    /// ```
    /// use roadmap_monitor::{CheckpointStats, Criterion};
    /// let s = CheckpointStats { coverage: 0.96, ..Default::default() };
    /// assert!(Criterion::CoverageAtLeast { coverage: 0.95 }.evaluate(&[s]).converged);
    /// ```
    CoverageAtLeast {
        /// The coverage to reach, in [0, 1].
        coverage: f64,
    },
    /// Never holds: the run goes on until a limit stops it (`--criterion none`).
    Never,
    /// A limit: holds once the roadmap has at least this many nodes. Never converged.
    NodeCap {
        /// The node count.
        nodes: u64,
    },
    /// Holds when every part holds; converged when it holds and some part converged.
    All(Vec<Criterion>),
    /// Holds when any part holds; converged when some part converged.
    Any(Vec<Criterion>),
    /// A criterion reported under a name of its own in `stopped_by`.
    Named {
        /// The name.
        name: String,
        /// The criterion.
        criterion: Box<Criterion>,
    },
}

/// The crate's default: [`Criterion::confident_default`].
impl Default for Criterion {
    fn default() -> Self {
        Self::confident_default()
    }
}

impl Criterion {
    /// docs/metrics.md §3b with its defaults `k = 3`, `eps = 0.01`, `rho = 0.05`, named
    /// `convergence`.
    ///
    /// ```
    /// assert_eq!(roadmap_monitor::Criterion::spec_default(), roadmap_monitor::Criterion::spec(3, 0.01, 0.05));
    /// ```
    pub fn spec_default() -> Self {
        Self::spec(3, 0.01, 0.05)
    }

    /// docs/metrics.md §3b with a window `k`, a largest change `eps` and a revealing rate `rho`:
    /// coverage stable, connectivity stable and revealing rate, all over the same window,
    /// named `convergence`.
    ///
    /// ```
    /// let c = roadmap_monitor::Criterion::spec(5, 0.0, 0.0);
    /// assert_eq!(c.name(), "spec3b");
    /// ```
    pub fn spec(window: usize, eps: f64, rho: f64) -> Self {
        Self::All(vec![
            Self::CoverageStable { window, eps },
            Self::ConnectivityStable { window, eps },
            Self::RevealingRate { window, rho },
        ])
        .named("spec3b")
    }

    /// The confident rule ([`Criterion::Confident`]) with one minus the confidence
    /// `delta`, the bound on the chance of progress per node `bound`, and the
    /// gain that is not material `tolerance`, checked.
    ///
    /// # Errors
    ///
    /// [`BuildError::Criterion`] when `delta` is not in (0, 1), `bound` not in (0, 1] or
    /// `tolerance` not in [0, 1].
    ///
    /// ```
    /// use roadmap_monitor::Criterion;
    /// assert_eq!(Criterion::confident(0.05, 0.01, 0.05)?.name(), "confident");
    /// assert!(Criterion::confident(1.0, 0.01, 0.05).is_err());
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn confident(delta: f64, bound: f64, tolerance: f64) -> Result<Self, BuildError> {
        let rule = Self::Confident {
            delta,
            bound,
            tolerance,
        };
        rule.validate()?;
        Ok(rule)
    }

    /// The confident rule at its defaults: `delta = 0.05` (95% confidence),
    /// `bound = CONFIDENT_BOUND`, `tolerance = 0.05`.
    ///
    /// ```
    /// assert_eq!(roadmap_monitor::Criterion::confident_default().name(), "confident");
    /// ```
    pub fn confident_default() -> Self {
        Self::Confident {
            delta: 0.05,
            bound: CONFIDENT_BOUND,
            tolerance: 0.05,
        }
    }

    /// A node cap (a limit, never converged).
    ///
    /// ```
    /// assert!(roadmap_monitor::Criterion::node_cap(3).is_limit());
    /// ```
    pub fn node_cap(nodes: u64) -> Self {
        Self::NodeCap { nodes }
    }

    /// This criterion under a name of its own.
    ///
    /// ```
    /// let c = roadmap_monitor::Criterion::node_cap(3).named("budget");
    /// assert_eq!(c.name(), "budget");
    /// ```
    pub fn named(self, name: impl Into<String>) -> Self {
        Self::Named {
            name: name.into(),
            criterion: Box::new(self),
        }
    }

    /// Both must hold (same as `self & other`).
    ///
    /// ```
    /// use roadmap_monitor::Criterion;
    /// assert_eq!(Criterion::node_cap(1).and(Criterion::node_cap(2)), Criterion::node_cap(1) & Criterion::node_cap(2));
    /// ```
    pub fn and(self, other: Criterion) -> Self {
        match self {
            Self::All(mut parts) => {
                parts.push(other);
                Self::All(parts)
            }
            first => Self::All(vec![first, other]),
        }
    }

    /// Either may hold (same as `self | other`).
    ///
    /// ```
    /// use roadmap_monitor::Criterion;
    /// assert_eq!(Criterion::node_cap(1).or(Criterion::node_cap(2)), Criterion::node_cap(1) | Criterion::node_cap(2));
    /// ```
    pub fn or(self, other: Criterion) -> Self {
        match self {
            Self::Any(mut parts) => {
                parts.push(other);
                Self::Any(parts)
            }
            first => Self::Any(vec![first, other]),
        }
    }

    /// Whether this is a limit only: it can stop a run but never make it converged.
    ///
    /// ```
    /// assert!(!roadmap_monitor::Criterion::spec_default().is_limit());
    /// ```
    pub fn is_limit(&self) -> bool {
        match self {
            Self::NodeCap { .. } => true,
            Self::Confident { .. }
            | Self::QuietNodes { .. }
            | Self::CoverageAtLeast { .. }
            | Self::Never => false,
            Self::CoverageStable { .. }
            | Self::ConnectivityStable { .. }
            | Self::RevealingRate { .. } => false,
            Self::All(parts) | Self::Any(parts) => parts.iter().all(Criterion::is_limit),
            Self::Named { criterion, .. } => criterion.is_limit(),
        }
    }

    /// The name reported in `stopped_by` for this criterion as a whole.
    ///
    /// ```
    /// use roadmap_monitor::Criterion;
    /// let c = Criterion::CoverageStable { window: 2, eps: 0.1 } & Criterion::node_cap(10);
    /// assert_eq!(c.name(), "all(coverage_stable,node_cap)");
    /// ```
    pub fn name(&self) -> String {
        match self {
            Self::CoverageStable { .. } => "coverage_stable".into(),
            Self::ConnectivityStable { .. } => "connectivity_stable".into(),
            Self::RevealingRate { .. } => "revealing_rate".into(),
            Self::NodeCap { .. } => "node_cap".into(),
            Self::Confident { .. } => "confident".into(),
            Self::QuietNodes { .. } => "quiet_nodes".into(),
            Self::CoverageAtLeast { .. } => "coverage_at_least".into(),
            Self::Never => "none".into(),
            Self::All(parts) => format!("all({})", join_names(parts)),
            Self::Any(parts) => format!("any({})", join_names(parts)),
            Self::Named { name, .. } => name.clone(),
        }
    }

    /// Checks the parameters: windows at least 1, `eps` and `rho` finite and not negative,
    /// no empty `All`/`Any`.
    ///
    /// # Errors
    ///
    /// [`BuildError::Criterion`] naming the part at fault.
    ///
    /// ```
    /// use roadmap_monitor::Criterion;
    /// assert!(Criterion::spec(0, 0.01, 0.05).validate().is_err());
    /// assert!(Criterion::spec_default().validate().is_ok());
    /// ```
    pub fn validate(&self) -> Result<(), BuildError> {
        let bad = |what: String| Err(BuildError::Criterion(what));
        let check_window = |name: &str, window: usize| {
            if window == 0 {
                bad(format!("{name}: the window must be at least 1"))
            } else {
                Ok(())
            }
        };
        let check_bound = |name: &str, what: &str, v: f64| {
            if !(v.is_finite() && v >= 0.0) {
                bad(format!(
                    "{name}: {what} must be a finite number >= 0, got {v}"
                ))
            } else {
                Ok(())
            }
        };
        match self {
            Self::CoverageStable { window, eps } | Self::ConnectivityStable { window, eps } => {
                check_window(&self.name(), *window)?;
                check_bound(&self.name(), "eps", *eps)
            }
            Self::RevealingRate { window, rho } => {
                check_window(&self.name(), *window)?;
                check_bound(&self.name(), "rho", *rho)
            }
            Self::NodeCap { .. } | Self::QuietNodes { .. } | Self::Never => Ok(()),
            Self::CoverageAtLeast { coverage } => {
                if (0.0..=1.0).contains(coverage) {
                    Ok(())
                } else {
                    bad(format!(
                        "{}: coverage must be in [0, 1], got {coverage}",
                        self.name()
                    ))
                }
            }
            Self::Confident {
                delta,
                bound,
                tolerance,
            } => {
                let name = self.name();
                if !(*delta > 0.0 && *delta < 1.0) {
                    return bad(format!("{name}: delta must be in (0, 1), got {delta}"));
                }
                if !(*bound > 0.0 && *bound <= 1.0) {
                    return bad(format!("{name}: bound must be in (0, 1], got {bound}"));
                }
                if !(0.0..=1.0).contains(tolerance) {
                    return bad(format!(
                        "{name}: tolerance must be in [0, 1], got {tolerance}"
                    ));
                }
                Ok(())
            }
            Self::All(parts) | Self::Any(parts) => {
                if parts.is_empty() {
                    return bad(format!("{}: has no parts", self.name()));
                }
                parts.iter().try_for_each(Criterion::validate)
            }
            Self::Named { criterion, .. } => criterion.validate(),
        }
    }

    /// Evaluates the criterion at the last checkpoint of `history` (checkpoint 1 first).
    ///
    /// ```
    /// use roadmap_monitor::{CheckpointStats, Criterion};
    /// let quiet = CheckpointStats { coverage: 0.9, connectivity: 0.8, new_nodes: 100, ..Default::default() };
    /// let history = vec![quiet; 4];
    /// assert!(Criterion::spec_default().evaluate(&history).converged);
    /// assert!(!Criterion::spec_default().evaluate(&history[..3]).converged); // needs k + 1 checkpoints
    /// ```
    pub fn evaluate(&self, history: &[CheckpointStats]) -> Verdict {
        let (holds, converged) = self.judge(history);
        Verdict {
            holds,
            converged,
            stopped_by: if holds {
                self.stopped_by(history)
            } else {
                None
            },
        }
    }

    fn judge(&self, history: &[CheckpointStats]) -> (bool, bool) {
        match self {
            Self::CoverageStable { window, eps } => {
                let ok = windowed(history, *window, |prev, cur| {
                    (cur.coverage - prev.coverage).abs() <= *eps
                });
                (ok, ok)
            }
            Self::ConnectivityStable { window, eps } => {
                let ok = windowed(history, *window, |prev, cur| {
                    (cur.connectivity - prev.connectivity).abs() <= *eps
                });
                (ok, ok)
            }
            Self::RevealingRate { window, rho } => {
                let ok = windowed(history, *window, |_, cur| {
                    cur.revealing as f64 <= rho * cur.new_nodes as f64
                });
                (ok, ok)
            }
            Self::NodeCap { nodes } => (history.last().is_some_and(|s| s.nodes >= *nodes), false),
            Self::Confident {
                delta,
                bound,
                tolerance,
            } => {
                let ok = confident(history, *delta, *bound, *tolerance);
                (ok, ok)
            }
            Self::QuietNodes { nodes } => {
                let ok = history.len() >= 2 && quiet_nodes(history) >= *nodes;
                (ok, ok)
            }
            Self::CoverageAtLeast { coverage } => {
                let ok = history.last().is_some_and(|s| s.coverage >= *coverage);
                (ok, ok)
            }
            Self::Never => (false, false),
            Self::All(parts) => {
                let verdicts: Vec<_> = parts.iter().map(|p| p.judge(history)).collect();
                let holds = verdicts.iter().all(|v| v.0);
                (holds, holds && verdicts.iter().any(|v| v.1))
            }
            Self::Any(parts) => {
                let verdicts: Vec<_> = parts.iter().map(|p| p.judge(history)).collect();
                (verdicts.iter().any(|v| v.0), verdicts.iter().any(|v| v.1))
            }
            Self::Named { criterion, .. } => criterion.judge(history),
        }
    }

    fn stopped_by(&self, history: &[CheckpointStats]) -> Option<String> {
        match self {
            // The first part that holds, preferring one that converged.
            Self::Any(parts) => parts
                .iter()
                .find(|p| p.judge(history) == (true, true))
                .or_else(|| parts.iter().find(|p| p.judge(history).0))
                .and_then(|p| p.stopped_by(history)),
            _ => Some(self.name()),
        }
    }
}

/// The default `bound` of [`Criterion::confident_default`]: the largest chance per node
/// that one more node still makes progress when the rule stops.
pub const CONFIDENT_BOUND: f64 = 0.002;

/// Quiet nodes the confident rule needs at checkpoint `i` (1-based): the least `n` with
/// `(1 - bound)^n <= delta / (i (i + 1))`.
///
/// ```
/// // 95% confidence, at most 1% per node, at the first checkpoint: ln(40) / -ln(0.99).
/// assert_eq!(roadmap_monitor::confident_quiet_nodes(1, 0.05, 0.01), 368);
/// ```
pub fn confident_quiet_nodes(checkpoint: usize, delta: f64, bound: f64) -> u64 {
    let i = checkpoint.max(1) as f64;
    let level = delta / (i * (i + 1.0));
    if bound >= 1.0 {
        return 1;
    }
    (level.ln() / (-bound).ln_1p()).ceil().max(1.0) as u64
}

fn confident(history: &[CheckpointStats], delta: f64, bound: f64, tolerance: f64) -> bool {
    let Some(last) = history.last() else {
        return false;
    };
    if history.len() < 2 {
        return false;
    }
    let gain_left = (1.0 - last.coverage).max(1.0 - last.connectivity);
    if last.witnesses >= 2 && gain_left <= tolerance {
        return true;
    }
    quiet_nodes(history) >= confident_quiet_nodes(history.len(), delta, bound)
}

/// Nodes added since the last checkpoint that made progress (the first always does:
/// against the empty roadmap every node is new ground). O(quiet checkpoints).
fn quiet_nodes(history: &[CheckpointStats]) -> u64 {
    history
        .windows(2)
        .rev()
        .take_while(|pair| !pair[1].progress_since(&pair[0]))
        .map(|pair| pair[1].new_nodes)
        .sum()
}

fn join_names(parts: &[Criterion]) -> String {
    parts
        .iter()
        .map(Criterion::name)
        .collect::<Vec<_>>()
        .join(",")
}

/// Whether `test(previous, current)` holds at each of the last `window` checkpoints, with
/// at least `window + 1` checkpoints in all.
fn windowed(
    history: &[CheckpointStats],
    window: usize,
    test: impl Fn(&CheckpointStats, &CheckpointStats) -> bool,
) -> bool {
    let i = history.len();
    i > window && (i - window..i).all(|j| test(&history[j - 1], &history[j]))
}

impl BitAnd for Criterion {
    type Output = Criterion;
    fn bitand(self, rhs: Criterion) -> Criterion {
        self.and(rhs)
    }
}

impl BitOr for Criterion {
    type Output = Criterion;
    fn bitor(self, rhs: Criterion) -> Criterion {
        self.or(rhs)
    }
}

impl std::str::FromStr for Criterion {
    type Err = BuildError;

    /// A criterion by name, as the command line takes it: `spec3b`, `confident` or
    /// `none`, optionally followed by `:key=value,...` for the rule's parameters
    /// (`spec3b`: `window`, `eps`, `rho`; `confident`: `delta`, `bound`, `tolerance`).
    /// Parameters not given take their defaults.
    ///
    /// ```
    /// use roadmap_monitor::Criterion;
    /// assert_eq!("spec3b".parse::<Criterion>()?, Criterion::spec_default());
    /// assert_eq!("spec3b:window=4".parse::<Criterion>()?, Criterion::spec(4, 0.01, 0.05));
    /// assert_eq!("confident:bound=0.01".parse::<Criterion>()?, Criterion::confident(0.05, 0.01, 0.05)?);
    /// assert_eq!("none".parse::<Criterion>()?, Criterion::Never);
    /// assert!("confident:delta=2".parse::<Criterion>().is_err());
    /// assert!("fastest".parse::<Criterion>().is_err());
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let bad = |what: String| BuildError::Criterion(what);
        let (name, params) = match text.split_once(':') {
            Some((name, params)) => (name.trim(), params),
            None => (text.trim(), ""),
        };
        let mut values = Vec::new();
        for part in params.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let (key, value) = part
                .split_once('=')
                .ok_or_else(|| bad(format!("{name}: {part:?} is not key=value")))?;
            let number: f64 = value
                .trim()
                .parse()
                .map_err(|_| bad(format!("{name}: {key}: {value:?} is not a number")))?;
            if values.iter().any(|(k, _)| k == key.trim()) {
                return Err(bad(format!("{name}: {} given twice", key.trim())));
            }
            values.push((key.trim().to_string(), number));
        }
        let take = |keys: &[&str]| -> Result<Vec<Option<f64>>, BuildError> {
            if let Some((key, _)) = values.iter().find(|(k, _)| !keys.contains(&k.as_str())) {
                return Err(bad(format!(
                    "{name}: unknown parameter {key:?} (it takes {})",
                    if keys.is_empty() {
                        "none".to_string()
                    } else {
                        keys.join(", ")
                    }
                )));
            }
            Ok(keys
                .iter()
                .map(|key| values.iter().rev().find(|(k, _)| k == key).map(|(_, v)| *v))
                .collect())
        };
        let rule = match name {
            "spec3b" => {
                let got = take(&["window", "eps", "rho"])?;
                let window = match got[0] {
                    None => 3,
                    Some(w) if w >= 1.0 && w.fract() == 0.0 && w <= 1e9 => w as usize,
                    Some(w) => {
                        return Err(bad(format!(
                            "spec3b: window {w} is not a whole number >= 1"
                        )));
                    }
                };
                Self::spec(window, got[1].unwrap_or(0.01), got[2].unwrap_or(0.05))
            }
            "confident" => {
                let got = take(&["delta", "bound", "tolerance"])?;
                let Self::Confident {
                    delta,
                    bound,
                    tolerance,
                } = Self::confident_default()
                else {
                    unreachable!("the default confident rule is a Confident leaf")
                };
                Self::Confident {
                    delta: got[0].unwrap_or(delta),
                    bound: got[1].unwrap_or(bound),
                    tolerance: got[2].unwrap_or(tolerance),
                }
            }
            "none" => {
                take(&[])?;
                Self::Never
            }
            other => {
                return Err(bad(format!(
                    "unknown criterion {other:?} (one of spec3b, confident, none)"
                )));
            }
        };
        rule.validate()?;
        Ok(rule)
    }
}
