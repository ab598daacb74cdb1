//! A batch of nodes for [`Monitor::add_nodes`](super::Monitor::add_nodes): the
//! configurations in either layout, and why a batch is refused.

use crate::error::AddNodeError;
use std::fmt;

/// The configurations of a batch of nodes, one per id, in the layout the caller has.
///
/// ```
/// use roadmap_monitor::Configurations;
/// let flat = [0.1, 0.2, 0.3, 0.4];
/// assert_eq!(Configurations::flat(&flat, 2).get(1), Some(&[0.3, 0.4][..]));
/// let owned = vec![vec![0.1, 0.2], vec![0.3, 0.4]];
/// assert_eq!(Configurations::from(&owned[..]).len(), 2);
/// ```
#[derive(Clone, Copy, Debug)]
pub enum Configurations<'a> {
    /// Back to back, `stride` values per node: node `i` is `values[i * stride..][..stride]`.
    Flat {
        /// All the values, node-major.
        values: &'a [f64],
        /// The values per node (a stride other than the monitor's dimension makes every
        /// node a wrong-dimension refusal).
        stride: usize,
    },
    /// One borrowed slice per node.
    Slices(&'a [&'a [f64]]),
    /// One vector per node.
    Vecs(&'a [Vec<f64>]),
}

impl<'a> Configurations<'a> {
    /// Flat values, `stride` per node.
    ///
    /// ```
    /// let c = roadmap_monitor::Configurations::flat(&[0.5, 0.5, 0.7], 1);
    /// assert_eq!(c.len(), 3);
    /// ```
    pub fn flat(values: &'a [f64], stride: usize) -> Self {
        Self::Flat { values, stride }
    }

    /// How many configurations: for flat values, the whole strides (all of them when the
    /// stride is 0 and there are none).
    ///
    /// ```
    /// assert_eq!(roadmap_monitor::Configurations::flat(&[0.5; 5], 2).len(), 2);
    /// ```
    pub fn len(&self) -> usize {
        match *self {
            Self::Flat { values, stride } => values.len().checked_div(stride).unwrap_or(0),
            Self::Slices(s) => s.len(),
            Self::Vecs(v) => v.len(),
        }
    }

    /// Whether there are none.
    ///
    /// ```
    /// assert!(roadmap_monitor::Configurations::flat(&[], 3).is_empty());
    /// ```
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The configuration of node `i` of the batch, if there is one.
    ///
    /// ```
    /// let c = roadmap_monitor::Configurations::flat(&[0.1, 0.2], 1);
    /// assert_eq!((c.get(1), c.get(2)), (Some(&[0.2][..]), None));
    /// ```
    pub fn get(&self, i: usize) -> Option<&'a [f64]> {
        match *self {
            Self::Flat { values, stride } => values.get(i.checked_mul(stride)?..)?.get(..stride),
            Self::Slices(s) => s.get(i).copied(),
            Self::Vecs(v) => v.get(i).map(Vec::as_slice),
        }
    }

    /// Whether the values are exactly one configuration per id of a batch of `ids`.
    fn fits(&self, ids: usize) -> bool {
        match *self {
            Self::Flat { values, stride } => ids.checked_mul(stride) == Some(values.len()),
            _ => self.len() == ids,
        }
    }
}

impl<'a> From<&'a [&'a [f64]]> for Configurations<'a> {
    fn from(slices: &'a [&'a [f64]]) -> Self {
        Self::Slices(slices)
    }
}

impl<'a> From<&'a [Vec<f64>]> for Configurations<'a> {
    fn from(vecs: &'a [Vec<f64>]) -> Self {
        Self::Vecs(vecs)
    }
}

impl<'a> From<&'a Vec<Vec<f64>>> for Configurations<'a> {
    fn from(vecs: &'a Vec<Vec<f64>>) -> Self {
        Self::Vecs(vecs)
    }
}

/// Why [`Monitor::add_nodes`](crate::Monitor::add_nodes) refused a batch. No node of it
/// was added.
///
/// ```
/// use roadmap_monitor::{AddNodeError, AddNodesError};
/// let e = AddNodesError::Node { position: 3, error: AddNodeError::DuplicateId(9) };
/// assert_eq!(e.to_string(), "node 3 of the batch: node 9 already exists");
/// assert_eq!(e.node_error(), Some(&AddNodeError::DuplicateId(9)));
/// ```
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum AddNodesError {
    /// A node of the batch would be refused by `add_node` (an id repeated within the
    /// batch is a [`AddNodeError::DuplicateId`] at its second place).
    Node {
        /// Its place in the batch, 0-based.
        position: usize,
        /// Why.
        error: AddNodeError,
    },
    /// The configurations are not one per id.
    Count {
        /// How many ids.
        ids: usize,
        /// How many values the configurations hold (flat) or how many configurations.
        values: usize,
    },
}

impl AddNodesError {
    /// The refusal of the node at fault, when one is.
    ///
    /// ```
    /// let e = roadmap_monitor::AddNodesError::Count { ids: 2, values: 3 };
    /// assert!(e.node_error().is_none());
    /// ```
    pub fn node_error(&self) -> Option<&AddNodeError> {
        match self {
            Self::Node { error, .. } => Some(error),
            Self::Count { .. } => None,
        }
    }
}

impl fmt::Display for AddNodesError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Node { position, error } => write!(f, "node {position} of the batch: {error}"),
            Self::Count { ids, values } => write!(
                f,
                "{ids} ids but the configurations hold {values} (one configuration per id)"
            ),
        }
    }
}

impl std::error::Error for AddNodesError {}

impl<'a> Configurations<'a> {
    /// What the refusal of a batch of `ids` names when the values do not fit it.
    pub(super) fn count_error(&self, ids: usize) -> Option<AddNodesError> {
        (!self.fits(ids)).then(|| AddNodesError::Count {
            ids,
            values: match *self {
                Self::Flat { values, .. } => values.len(),
                _ => self.len(),
            },
        })
    }
}

#[cfg(test)]
mod tests {
    use crate::{AddNodesError, Configurations, Monitor, MonitorConfig, Visibility};

    /// The empty unit square (the core's tests name no outer module).
    #[derive(Clone)]
    struct UnitSquare;

    impl Visibility for UnitSquare {
        fn visible(&self, p: &[f64], q: &[f64]) -> bool {
            self.contains(p) && self.contains(q)
        }

        fn contains(&self, q: &[f64]) -> bool {
            q.iter().all(|x| (0.0..=1.0).contains(x))
        }

        fn dimension(&self) -> Option<usize> {
            Some(2)
        }
    }
    use proptest::prelude::*;

    /// A node of a batch: an id among a few (so that repeats and clashes happen) and a
    /// configuration that may be bad (NaN, out of bounds, another dimension).
    fn node() -> impl Strategy<Value = (u64, Vec<f64>)> {
        let value = prop_oneof![8 => 0.0..=1.0f64, 1 => Just(f64::NAN), 1 => Just(1.5)];
        (0u64..12, prop::collection::vec(value, 1..=3))
    }

    proptest! {
        /// `add_nodes` is one `add_node` per node when all are accepted, and changes
        /// nothing (the whole state, by snapshot) when one is refused, naming the first.
        #[test]
        fn add_nodes_is_all_or_none(
            before in prop::collection::vec(node(), 0..8),
            removed in prop::collection::vec(0u64..12, 0..4),
            batch in prop::collection::vec(node(), 0..6),
            flat in any::<bool>(),
        ) {
            let config = MonitorConfig::builder(2).witnesses(vec![vec![0.5, 0.5]]).build().unwrap();
            let mut monitor = Monitor::new(config, UnitSquare).unwrap();
            for (id, q) in &before {
                let _ = monitor.add_node(*id, q);
            }
            for id in &removed {
                let _ = monitor.remove_node(*id);
            }
            monitor.checkpoint();
            let ids: Vec<u64> = batch.iter().map(|(id, _)| *id).collect();
            let qs: Vec<Vec<f64>> = batch.iter().map(|(_, q)| q.clone()).collect();
            let values: Vec<f64> = qs.concat();
            // Flat needs one stride: keep the batch flat only when every node has 2 values.
            let as_flat = flat && qs.iter().all(|q| q.len() == 2);
            let configurations = if as_flat {
                Configurations::flat(&values, 2)
            } else {
                Configurations::from(&qs)
            };
            let mut one_by_one = monitor.clone();
            let expected = ids.iter().zip(&qs).enumerate().try_for_each(|(position, (&id, q))| {
                one_by_one
                    .add_node(id, q)
                    .map_err(|error| AddNodesError::Node { position, error })
            });
            let snapshot = monitor.snapshot();
            prop_assert_eq!(monitor.check_nodes(&ids, configurations), expected.clone());
            let got = monitor.add_nodes(&ids, configurations);
            prop_assert_eq!(&got, &expected);
            match got {
                Ok(()) => prop_assert_eq!(monitor.snapshot(), one_by_one.snapshot()),
                Err(_) => prop_assert_eq!(monitor.snapshot(), snapshot),
            }
        }
    }

    #[test]
    fn counts_that_do_not_fit_are_refused() {
        let mut m = Monitor::new(MonitorConfig::builder(2).build().unwrap(), UnitSquare).unwrap();
        let refused = m.add_nodes(&[1, 2], Configurations::flat(&[0.1, 0.1, 0.2], 2));
        assert_eq!(refused, Err(AddNodesError::Count { ids: 2, values: 3 }));
        let one = vec![vec![0.1, 0.1]];
        assert_eq!(
            m.add_nodes(&[1, 2], &one),
            Err(AddNodesError::Count { ids: 2, values: 1 })
        );
        assert_eq!(m.nodes(), 0);
        // Stride 0: every node has no values, the first one is refused for it.
        let zero = m.add_nodes(&[1], Configurations::flat(&[], 0)).unwrap_err();
        assert_eq!(
            zero.to_string(),
            "node 0 of the batch: node 1: configuration has 0 values, expected 2"
        );
    }
}
