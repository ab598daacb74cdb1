//! Convergence criteria that compose, like OMPL's planner termination conditions.

use crate::error::BuildError;
use serde::{Deserialize, Serialize};
use std::ops::{BitAnd, BitOr};

/// What a criterion looks at for one checkpoint.
///
/// ```
/// use roadmap_monitor::CheckpointStats;
/// let s = CheckpointStats { coverage: 0.5, connectivity: 0.2, revealing: 3, new_nodes: 100, nodes: 400 };
/// assert_eq!(s.nodes, 400);
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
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
}

/// The outcome of a criterion at one checkpoint.
///
/// ```
/// use roadmap_monitor::{CheckpointStats, Criterion};
/// let v = Criterion::node_cap(10).evaluate(&[CheckpointStats { coverage: 0.0, connectivity: 0.0, revealing: 0, new_nodes: 12, nodes: 12 }]);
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
/// The default, [`Criterion::spec_default`], is SPEC §3b: coverage and connectivity each
/// changed by at most `eps = 0.01` at each of the last `k = 3` checkpoints, and at each of
/// them at most `rho = 0.05` of the new nodes were revealing. Why these: a change of one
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
/// assert_eq!(rule.name(), "any(convergence,node_cap)");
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

impl Default for Criterion {
    fn default() -> Self {
        Self::spec_default()
    }
}

impl Criterion {
    /// SPEC §3b with its defaults `k = 3`, `eps = 0.01`, `rho = 0.05`, named
    /// `convergence`.
    ///
    /// ```
    /// assert_eq!(roadmap_monitor::Criterion::spec_default(), roadmap_monitor::Criterion::spec(3, 0.01, 0.05));
    /// ```
    pub fn spec_default() -> Self {
        Self::spec(3, 0.01, 0.05)
    }

    /// SPEC §3b with a window `k`, a largest change `eps` and a revealing rate `rho`:
    /// coverage stable, connectivity stable and revealing rate, all over the same window,
    /// named `convergence`.
    ///
    /// ```
    /// let c = roadmap_monitor::Criterion::spec(5, 0.0, 0.0);
    /// assert_eq!(c.name(), "convergence");
    /// ```
    pub fn spec(window: usize, eps: f64, rho: f64) -> Self {
        Self::All(vec![
            Self::CoverageStable { window, eps },
            Self::ConnectivityStable { window, eps },
            Self::RevealingRate { window, rho },
        ])
        .named("convergence")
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
            Self::NodeCap { .. } => Ok(()),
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
    /// let quiet = CheckpointStats { coverage: 0.9, connectivity: 0.8, revealing: 0, new_nodes: 100, nodes: 0 };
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
