//! Convergence criteria that compose, like OMPL's planner termination conditions, and the
//! statistics of the confident rule: its test supermartingale ([`QuietMixture`]), the
//! quiet nodes it needs ([`confident_quiet_nodes`]), and what a quiet run has ruled out
//! ([`QuietRun`], [`quiet_evidence`]). [`Criterion`], [`Verdict`] and [`CheckpointStats`]
//! are also at the crate's root.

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
    /// Witnesses that see no node of the roadmap, of any component: free configurations
    /// the planner's sampler has not come near.
    #[serde(default)]
    pub witness_unreached: u64,
}

impl CheckpointStats {
    /// The most coverage or connectivity that the witnesses no node sees could still add:
    /// with `U` of the `W` witnesses unreached, the larger of `U / W` and the share of
    /// witness pairs that hold an unreached one,
    /// `(U (W - 1) - U (U - 1) / 2) / (W (W - 1) / 2)` (0 without witnesses). An unreached
    /// witness is a free configuration, so this gain is there for a sampler that reaches
    /// it. O(1).
    ///
    /// ```
    /// use roadmap_monitor::CheckpointStats;
    /// let s = CheckpointStats { witnesses: 100, witness_unreached: 2, ..Default::default() };
    /// assert!((s.unreached_gain() - 197.0 / 4950.0).abs() < 1e-12);
    /// assert_eq!(CheckpointStats::default().unreached_gain(), 0.0);
    /// ```
    pub fn unreached_gain(&self) -> f64 {
        let (w, u) = (
            self.witnesses as f64,
            self.witness_unreached.min(self.witnesses) as f64,
        );
        if self.witnesses == 0 {
            0.0
        } else if self.witnesses == 1 {
            u
        } else {
            let pairs = u * (w - 1.0) - u * (u - 1.0) / 2.0;
            (u / w).max(pairs / (w * (w - 1.0) / 2.0))
        }
    }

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
/// chance that one more node still changes the roadmap's quality is below 0.0008 (one in
/// 1,250), or when
/// nothing material is left to gain (docs/convergence.md).
///
/// [`Criterion::spec_default`] is the original specification's rule, named `spec3b`: coverage and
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
    /// The second test reads the quiet run: the `n` nodes added since the last
    /// checkpoint that made progress, which came after `P` node insertions in all. It
    /// passes when [`QuietMixture`] (a mixture over start points of the likelihood ratios
    /// `1 / (1 - bound)^(nodes quiet since the start)`, weights fixed in advance) reaches
    /// `1 / delta`. If every node had a chance of at least `bound` to make progress, that
    /// mixture is a nonnegative supermartingale from 1, and by Ville's inequality it ever
    /// reaches `1 / delta` with probability at most `delta`: the rule stays valid although
    /// it is checked at every checkpoint. It needs about
    /// `(ln(1 / delta) + ln 3) / bound + P / 2` quiet nodes ([`confident_quiet_nodes`]).
    /// Because a quiet run speaks only for the planner's sampler, the second test also
    /// needs the witnesses no node sees to hide at most `tolerance`
    /// ([`CheckpointStats::unreached_gain`]).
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
    /// // 50 quiet nodes a checkpoint after progress at 50 nodes: 432 quiet nodes needed.
    /// assert_eq!(roadmap_monitor::criteria::confident_quiet_nodes(50, 0.05, 0.01), 432);
    /// assert_eq!(history.len(), 10);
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
    /// The specification's rule with its defaults `k = 3`, `eps = 0.01`, `rho = 0.05`, named
    /// `spec3b`.
    ///
    /// ```
    /// assert_eq!(roadmap_monitor::Criterion::spec_default(), roadmap_monitor::Criterion::spec(3, 0.01, 0.05));
    /// ```
    pub fn spec_default() -> Self {
        Self::spec(3, 0.01, 0.05)
    }

    /// The specification's rule with a window `k`, a largest change `eps` and a revealing
    /// rate `rho`: coverage stable, connectivity stable and revealing rate, all over the same
    /// window, named `spec3b`.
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
            delta: DEFAULT_DELTA,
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

    /// The `(delta, bound)` of the first confident leaf (depth first), if any: what a
    /// report's [`QuietEvidence`] is measured at.
    ///
    /// ```
    /// use roadmap_monitor::Criterion;
    /// let rule = Criterion::node_cap(9000) | Criterion::confident(0.1, 0.01, 0.05)?;
    /// assert_eq!(rule.confident_parameters(), Some((0.1, 0.01)));
    /// assert_eq!(Criterion::spec_default().confident_parameters(), None);
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn confident_parameters(&self) -> Option<(f64, f64)> {
        match self {
            Self::Confident { delta, bound, .. } => Some((*delta, *bound)),
            Self::All(parts) | Self::Any(parts) => {
                parts.iter().find_map(Criterion::confident_parameters)
            }
            Self::Named { criterion, .. } => criterion.confident_parameters(),
            _ => None,
        }
    }

    /// The `(delta, bound)` a report's quiet figures (`ruled_out_chance`, `quiet_nodes`)
    /// are measured at: those of [`confident_parameters`](Self::confident_parameters)
    /// when the criterion has a confident leaf, otherwise the default rule's
    /// (`delta = 0.05`, `bound =` [`CONFIDENT_BOUND`]). O(size of the criterion).
    ///
    /// ```
    /// use roadmap_monitor::{Criterion, criteria::CONFIDENT_BOUND};
    /// assert_eq!(Criterion::confident(0.1, 0.01, 0.05)?.evidence_parameters(), (0.1, 0.01));
    /// assert_eq!(Criterion::spec_default().evidence_parameters(), (0.05, CONFIDENT_BOUND));
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn evidence_parameters(&self) -> (f64, f64) {
        self.confident_parameters()
            .unwrap_or((DEFAULT_DELTA, CONFIDENT_BOUND))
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

/// The default `delta` of [`Criterion::confident_default`] (95% confidence).
const DEFAULT_DELTA: f64 = 0.05;

/// The default `bound` of [`Criterion::confident_default`]: the largest chance per node
/// that one more node still makes progress when the rule stops.
pub const CONFIDENT_BOUND: f64 = 0.0008;

/// The shape `alpha` of the confident rule's prior over start points: the start at the
/// `k`-th node insertion weighs `(1 - r) r^k` with `r = (1 - bound)^alpha`. A start
/// `P` nodes in costs about `alpha P` quiet nodes; the mixture's constant is
/// `ln((1 + alpha) / alpha) / bound` (docs/convergence.md).
pub const MIXTURE_SHAPE: f64 = 0.5;

/// The confident rule's test supermartingale on a quiet run (docs/convergence.md): a
/// mixture, over every start point `s` (counted in node insertions), of the likelihood
/// ratios `1[nodes s+1..t quiet] / (1 - chance)^(t - s)`, with the weights fixed by
/// `bound`. Under "every node makes progress with chance at least `chance`" it is a
/// nonnegative supermartingale from 1, so by Ville's inequality it ever reaches `1 / delta`
/// with probability at most `delta`.
///
/// Its value depends only on `last_progress` (the insertions up to the end of the last
/// checkpoint that made progress) and `quiet` (the nodes since): every start before
/// `last_progress` is worth nothing, every start after it counts in full.
///
/// ```
/// use roadmap_monitor::criteria::QuietMixture;
/// let m = QuietMixture::new(0.002);
/// // Before any quiet node the wealth is the prior's mass not yet spent: at most 1.
/// assert!(m.log_wealth(50, 0, 0.002) <= 0.0);
/// // It grows with the quiet run and with the chance tested.
/// assert!(m.log_wealth(50, 2000, 0.002) > m.log_wealth(50, 1000, 0.002));
/// assert!(m.log_wealth(50, 1000, 0.004) > m.log_wealth(50, 1000, 0.002));
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuietMixture {
    /// `ln r`, r the ratio of the geometric prior over start points.
    log_ratio: f64,
}

impl QuietMixture {
    /// The mixture whose prior is fitted to `bound` (in (0, 1]): `r = (1 - bound)^alpha`,
    /// `alpha = MIXTURE_SHAPE`. For `bound = 1` the prior is all on the first start.
    pub fn new(bound: f64) -> Self {
        let log_ratio = if bound >= 1.0 {
            f64::NEG_INFINITY
        } else {
            MIXTURE_SHAPE * (-bound).ln_1p()
        };
        Self { log_ratio }
    }

    /// `ln M`: the log of the test supermartingale for the hypothesis "every node makes
    /// progress with chance at least `chance`", after `quiet` quiet nodes that follow
    /// `last_progress` insertions. O(1).
    ///
    /// With `r` the prior's ratio, `q = 1 / (1 - chance)` and `rho = r / q`:
    /// `M = r^P ((1 - r) / (1 - rho) q^n (1 - rho^n) + r^n)`.
    pub fn log_wealth(&self, last_progress: u64, quiet: u64, chance: f64) -> f64 {
        let ln_r = self.log_ratio;
        // The prior's mass on the starts at or after `last_progress`, as a log.
        let before = if last_progress == 0 {
            0.0
        } else {
            last_progress as f64 * ln_r
        };
        if quiet == 0 {
            return before;
        }
        let n = quiet as f64;
        if chance <= 0.0 {
            return before; // q = 1: M = r^P (1 - r^n) + r^P r^n
        }
        let ln_q = -(-chance.min(1.0)).ln_1p();
        let ln_rho = ln_r - ln_q;
        if ln_r == f64::NEG_INFINITY {
            // All the prior on the start at 0.
            return if last_progress == 0 {
                n * ln_q
            } else {
                f64::NEG_INFINITY
            };
        }
        let ln_mass = (-ln_r.exp_m1()).ln() - (-ln_rho.exp_m1()).ln();
        let started = ln_mass + n * ln_q + (-(n * ln_rho).exp_m1()).ln();
        let unstarted = n * ln_r;
        before + log_add(started, unstarted)
    }

    /// Whether `quiet` nodes after `last_progress` rule out, at confidence `1 - delta`, a
    /// chance of progress of at least `chance` per node: `M >= 1 / delta`. O(1).
    pub fn rules_out(&self, last_progress: u64, quiet: u64, chance: f64, delta: f64) -> bool {
        self.log_wealth(last_progress, quiet, chance) >= -delta.ln()
    }

    /// The smallest chance per node that `quiet` nodes after `last_progress` rule out at
    /// confidence `1 - delta` (1 when the run rules out nothing, as before any quiet
    /// node). Bisection on a value that grows with the chance; the answer is rounded up,
    /// so it is itself ruled out. O(64).
    pub fn ruled_out_chance(&self, last_progress: u64, quiet: u64, delta: f64) -> f64 {
        if quiet == 0 || !self.rules_out(last_progress, quiet, 1.0, delta) {
            return 1.0;
        }
        let (mut lo, mut hi) = (0.0f64, 1.0f64);
        for _ in 0..64 {
            let mid = 0.5 * (lo + hi);
            if self.rules_out(last_progress, quiet, mid, delta) {
                hi = mid;
            } else {
                lo = mid;
            }
            if hi - lo <= 1e-12 * hi {
                break;
            }
        }
        hi
    }

    /// The least number of quiet nodes after `last_progress` that rules out `chance` at
    /// confidence `1 - delta`. O(log of the answer).
    pub fn quiet_nodes_needed(&self, last_progress: u64, chance: f64, delta: f64) -> u64 {
        if chance <= 0.0 || !self.rules_out(last_progress, u64::MAX / 4, chance, delta) {
            return u64::MAX;
        }
        let mut hi = 1u64;
        while !self.rules_out(last_progress, hi, chance, delta) {
            hi *= 2;
        }
        let mut lo = hi / 2; // does not rule out (or 0)
        while hi - lo > 1 {
            let mid = lo + (hi - lo) / 2;
            if self.rules_out(last_progress, mid, chance, delta) {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        hi
    }
}

/// `ln(e^a + e^b)`.
fn log_add(a: f64, b: f64) -> f64 {
    let (hi, lo) = if a >= b { (a, b) } else { (b, a) };
    if lo == f64::NEG_INFINITY {
        return hi;
    }
    hi + (lo - hi).exp().ln_1p()
}

/// Quiet nodes the confident rule needs after a last progress at `last_progress` node
/// insertions: the least `n` with which [`QuietMixture`] reaches `1 / delta` for `bound`.
/// About `(ln(1 / delta) + ln(3)) / bound + P / 2` for small bounds.
///
/// ```
/// // 95% confidence, at most 1% per node, progress last at the first 50 nodes.
/// let n = roadmap_monitor::criteria::confident_quiet_nodes(50, 0.05, 0.01);
/// assert_eq!(n, 432);
/// ```
pub fn confident_quiet_nodes(last_progress: u64, delta: f64, bound: f64) -> u64 {
    QuietMixture::new(bound).quiet_nodes_needed(last_progress, bound, delta)
}

/// What the quiet run at the end of a checkpoint history has shown: the figures of the
/// confident rule, a pure function of the history.
///
/// ```
/// use roadmap_monitor::{CheckpointStats, criteria::quiet_evidence};
/// let quiet = CheckpointStats { new_nodes: 50, ..Default::default() };
/// let history = vec![CheckpointStats { revealing: 50, ..quiet }, quiet, quiet];
/// let e = quiet_evidence(&history, 0.05, 0.002);
/// assert_eq!((e.last_progress, e.quiet_nodes), (50, 100));
/// assert!(e.ruled_out_chance > 0.02 && e.ruled_out_chance < 0.1);
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuietEvidence {
    /// Node insertions (the sum of `new_nodes`) up to the end of the last checkpoint that
    /// made progress; the first checkpoint always does.
    pub last_progress: u64,
    /// Nodes added since the last checkpoint that made progress.
    pub quiet_nodes: u64,
    /// The smallest chance per node of progress that the run rules out at confidence
    /// `1 - delta`, anytime-valid (1 when it rules out nothing yet): with probability at
    /// least `1 - delta`, at no checkpoint of the whole run is this figure at or below a
    /// chance that every node had.
    pub ruled_out_chance: f64,
}

/// The quiet run of `history` judged by the confident rule's mixture at `delta` and
/// `bound` (the bound fixes the prior over start points): [`QuietEvidence`].
/// O(checkpoints).
pub fn quiet_evidence(history: &[CheckpointStats], delta: f64, bound: f64) -> QuietEvidence {
    let inserted: u64 = history.iter().map(|s| s.new_nodes).sum();
    let quiet = if history.len() < 2 {
        0
    } else {
        quiet_nodes(history)
    };
    let last_progress = inserted - quiet;
    QuietEvidence {
        last_progress,
        quiet_nodes: quiet,
        ruled_out_chance: QuietMixture::new(bound).ruled_out_chance(last_progress, quiet, delta),
    }
}

/// The quiet run of a checkpoint history kept as the checkpoints come: what
/// [`quiet_evidence`] reads off the whole history, at O(1) per checkpoint. The monitor's
/// reports carry its [`evidence`](Self::evidence).
///
/// ```
/// use roadmap_monitor::{CheckpointStats, criteria::quiet_evidence};
/// use roadmap_monitor::criteria::QuietRun;
/// let quiet = CheckpointStats { new_nodes: 50, ..Default::default() };
/// let history = vec![CheckpointStats { revealing: 50, ..quiet }, quiet, quiet];
/// let mut run = QuietRun::default();
/// for (i, stats) in history.iter().enumerate() {
///     run.push(stats);
///     assert_eq!(run.evidence(0.05, 0.002), quiet_evidence(&history[..=i], 0.05, 0.002));
/// }
/// assert_eq!(run, QuietRun::from_history(&history));
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct QuietRun {
    /// Node insertions so far (the sum of `new_nodes`).
    inserted: u64,
    /// Insertions up to the end of the last checkpoint that made progress.
    last_progress: u64,
    /// The last checkpoint's figures, `None` before the first.
    previous: Option<CheckpointStats>,
}

impl QuietRun {
    /// The quiet run after every checkpoint of `history`. O(checkpoints).
    pub fn from_history(history: &[CheckpointStats]) -> Self {
        let mut run = Self::default();
        history.iter().for_each(|stats| run.push(stats));
        run
    }

    /// Takes the next checkpoint's figures. The first checkpoint always makes progress
    /// (against the empty roadmap every node is new ground). O(1).
    pub fn push(&mut self, stats: &CheckpointStats) {
        self.inserted += stats.new_nodes;
        if self
            .previous
            .is_none_or(|previous| stats.progress_since(&previous))
        {
            self.last_progress = self.inserted;
        }
        self.previous = Some(*stats);
    }

    /// What the run so far has shown, judged at `delta` and `bound` as [`quiet_evidence`]
    /// judges the history. O(1) (a bisection of at most 64 steps).
    pub fn evidence(&self, delta: f64, bound: f64) -> QuietEvidence {
        let quiet = self.inserted - self.last_progress;
        QuietEvidence {
            last_progress: self.last_progress,
            quiet_nodes: quiet,
            ruled_out_chance: QuietMixture::new(bound).ruled_out_chance(
                self.last_progress,
                quiet,
                delta,
            ),
        }
    }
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
    // The quiet test speaks for the planner's sampler only: what witnesses it has not
    // come near could still add must be immaterial too.
    if last.unreached_gain() > tolerance {
        return false;
    }
    let inserted: u64 = history.iter().map(|s| s.new_nodes).sum();
    let quiet = quiet_nodes(history);
    QuietMixture::new(bound).rules_out(inserted - quiet, quiet, bound, delta)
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The mixture by its definition: the sum over start points of weight times
    /// likelihood ratio, with the starts before the last progress worth nothing.
    fn brute_force_wealth(bound: f64, last_progress: u64, quiet: u64, chance: f64) -> f64 {
        let r = (1.0 - bound).powf(MIXTURE_SHAPE);
        let t = last_progress + quiet;
        let started: f64 = (last_progress..t)
            .map(|s| (1.0 - r) * r.powi(s as i32) / (1.0 - chance).powi((t - s) as i32))
            .sum();
        started + r.powi(t as i32)
    }

    #[test]
    fn mixture_closed_form_equals_its_definition() {
        for bound in [0.002, 0.01, 0.1] {
            let m = QuietMixture::new(bound);
            for (p, n) in [(0, 0), (0, 1), (50, 0), (50, 7), (50, 400), (333, 1000)] {
                for chance in [0.0005, bound, 0.03, 0.2] {
                    let exact = brute_force_wealth(bound, p, n, chance).ln();
                    let fast = m.log_wealth(p, n, chance);
                    assert!(
                        (exact - fast).abs() <= 1e-9 * exact.abs().max(1.0),
                        "bound {bound} P {p} n {n} chance {chance}: {exact} vs {fast}"
                    );
                }
            }
        }
    }

    #[test]
    fn ruled_out_chance_is_the_boundary_of_the_test() {
        let (delta, bound) = (0.05, 0.002);
        let m = QuietMixture::new(bound);
        assert_eq!(m.ruled_out_chance(50, 0, delta), 1.0);
        let mut last = 1.0;
        for n in [1, 10, 100, 1000, 3000, 10_000] {
            let b = m.ruled_out_chance(50, n, delta);
            assert!(b < last, "falls as the quiet run grows");
            assert!(m.rules_out(50, n, b, delta));
            assert!(!m.rules_out(50, n, b * (1.0 - 1e-9), delta));
            last = b;
        }
        // The rule holds exactly when the bound is ruled out.
        let needed = confident_quiet_nodes(50, delta, bound);
        assert!(m.ruled_out_chance(50, needed, delta) <= bound);
        assert!(m.ruled_out_chance(50, needed - 1, delta) > bound);
        // About (ln 20 + ln 3) / bound + P / 2.
        let approx = ((20f64).ln() + 3f64.ln()) / bound + 25.0;
        assert!(
            (needed as f64 - approx).abs() < 0.02 * approx,
            "{needed} vs {approx}"
        );
    }
}
