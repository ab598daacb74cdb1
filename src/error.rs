//! One error type per operation, each naming what is wrong.

use std::fmt;

/// A scene description that cannot be used: names the field and what is wrong.
///
/// ```
/// use roadmap_monitor::space::BoxesSpace;
/// let err = BoxesSpace::new(vec![0.0], vec![0.0, 1.0], vec![]).unwrap_err();
/// assert_eq!(err.field(), "upper");
/// ```
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SceneError {
    field: String,
    message: String,
}

impl SceneError {
    /// An error about `field`.
    ///
    /// ```
    /// let e = roadmap_monitor::SceneError::new("lower", "is empty");
    /// assert_eq!(e.to_string(), "lower: is empty");
    /// ```
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            field: field.into(),
            message: message.into(),
        }
    }

    /// The field at fault, as a path such as `obstacles[2].lower[0]`.
    ///
    /// ```
    /// assert_eq!(roadmap_monitor::SceneError::new("a", "b").field(), "a");
    /// ```
    pub fn field(&self) -> &str {
        &self.field
    }

    /// What is wrong with it.
    ///
    /// ```
    /// assert_eq!(roadmap_monitor::SceneError::new("a", "b").message(), "b");
    /// ```
    pub fn message(&self) -> &str {
        &self.message
    }
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.field, self.message)
    }
}

impl std::error::Error for SceneError {}

/// What is wrong with a configuration (a point of C-space) handed to the monitor.
///
/// ```
/// use roadmap_monitor::ConfigurationError;
/// let e = ConfigurationError::NotFinite { index: 1 };
/// assert_eq!(e.to_string(), "value 1 is not finite");
/// ```
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum ConfigurationError {
    /// It has the wrong number of values.
    WrongDimension {
        /// The monitor's dimension.
        expected: usize,
        /// The number of values given.
        got: usize,
    },
    /// A value is NaN or infinite.
    NotFinite {
        /// The position of the first such value.
        index: usize,
    },
    /// It lies outside the bounds of the space.
    OutOfBounds,
}

impl fmt::Display for ConfigurationError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::WrongDimension { expected, got } => {
                write!(f, "has {got} values, expected {expected}")
            }
            Self::NotFinite { index } => write!(f, "value {index} is not finite"),
            Self::OutOfBounds => write!(f, "lies outside the bounds of the space"),
        }
    }
}

impl std::error::Error for ConfigurationError {}

/// Why a [`MonitorConfig`](crate::MonitorConfig) or a [`Monitor`](crate::Monitor) could
/// not be built.
///
/// ```
/// use roadmap_monitor::MonitorConfig;
/// let err = MonitorConfig::builder(2).usable_fraction(1.5).build().unwrap_err();
/// assert!(err.to_string().contains("usable fraction"));
/// ```
#[derive(Clone, Debug, PartialEq)]
pub enum BuildError {
    /// The dimension is 0.
    ZeroDimension,
    /// The usable fraction is not a number in [0, 1].
    UsableFraction(f64),
    /// A witness is not a valid configuration.
    Witness {
        /// Its position in the witness list.
        index: usize,
        /// What is wrong with it.
        error: ConfigurationError,
    },
    /// Witnesses were to be sampled but the sampler found too few valid ones.
    WitnessSampling {
        /// How many were asked for.
        requested: usize,
        /// How many attempts were made.
        attempts: u64,
    },
    /// The sampler's dimension is not the config's.
    SamplerDimension {
        /// The config's dimension.
        expected: usize,
        /// The sampler's.
        got: usize,
    },
    /// The visibility's dimension is not the config's.
    VisibilityDimension {
        /// The config's dimension.
        expected: usize,
        /// The visibility's.
        got: usize,
    },
    /// A convergence criterion has a parameter out of range.
    Criterion(String),
    /// The confidence level of the intervals is not in (0, 1).
    Confidence(f64),
}

impl fmt::Display for BuildError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::ZeroDimension => write!(f, "the dimension must be at least 1"),
            Self::Confidence(c) if *c > 0.0 && *c < 1.0 => write!(
                f,
                "the confidence {c} is too close to 1: its normal quantile is infinite (at most {})",
                crate::MAX_CONFIDENCE
            ),
            Self::Confidence(c) => write!(f, "the confidence {c} is not in (0, 1)"),
            Self::UsableFraction(x) => {
                write!(f, "the usable fraction must be a number in [0, 1], got {x}")
            }
            Self::Witness { index, error } => write!(f, "witness {index}: {error}"),
            Self::WitnessSampling {
                requested,
                attempts,
            } => write!(
                f,
                "could not sample {requested} valid witnesses in {attempts} attempts"
            ),
            Self::SamplerDimension { expected, got } => {
                write!(
                    f,
                    "the sampler draws {got}-D configurations, the config is {expected}-D"
                )
            }
            Self::VisibilityDimension { expected, got } => {
                write!(f, "the visibility is {got}-D, the config is {expected}-D")
            }
            Self::Criterion(message) => write!(f, "criterion: {message}"),
        }
    }
}

impl std::error::Error for BuildError {}

/// Why [`Monitor::add_node`](crate::Monitor::add_node) refused a node. The monitor is
/// unchanged.
///
/// ```
/// use roadmap_monitor::{AddNodeError, Monitor, MonitorConfig, space::BoxesSpace};
/// let mut m = Monitor::new(MonitorConfig::builder(2).build()?, BoxesSpace::unit(2))?;
/// m.add_node(1, &[0.5, 0.5])?;
/// assert_eq!(m.add_node(1, &[0.2, 0.2]), Err(AddNodeError::DuplicateId(1)));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum AddNodeError {
    /// The id is already a node of the roadmap.
    DuplicateId(u64),
    /// The configuration is not valid input.
    Configuration {
        /// The node's id.
        id: u64,
        /// What is wrong.
        error: ConfigurationError,
    },
    /// The id belongs to a removed node, which may come back only with its configuration.
    ChangedConfiguration(u64),
    /// The roadmap holds the most nodes the monitor can index (2^32 - 2).
    Full,
}

impl fmt::Display for AddNodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::DuplicateId(id) => write!(f, "node {id} already exists"),
            Self::Configuration { id, error } => write!(f, "node {id}: configuration {error}"),
            Self::ChangedConfiguration(id) => write!(
                f,
                "node {id} was removed and may come back only with its configuration"
            ),
            Self::Full => write!(f, "the roadmap is full (2^32 - 2 nodes)"),
        }
    }
}

impl std::error::Error for AddNodeError {}

/// Why [`Monitor::add_edge`](crate::Monitor::add_edge) refused an edge. The monitor is
/// unchanged.
///
/// ```
/// use roadmap_monitor::{AddEdgeError, Monitor, MonitorConfig, space::BoxesSpace};
/// let mut m = Monitor::new(MonitorConfig::builder(2).build()?, BoxesSpace::unit(2))?;
/// m.add_node(1, &[0.5, 0.5])?;
/// assert_eq!(m.add_edge(1, 1), Err(AddEdgeError::SelfLoop(1)));
/// assert_eq!(m.add_edge(1, 2), Err(AddEdgeError::UnknownNode(2)));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum AddEdgeError {
    /// An endpoint is not a node of the roadmap.
    UnknownNode(u64),
    /// Both endpoints are the same node.
    SelfLoop(u64),
}

impl fmt::Display for AddEdgeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::UnknownNode(id) => write!(f, "edge endpoint {id} is not a node"),
            Self::SelfLoop(id) => write!(f, "edge from node {id} to itself"),
        }
    }
}

impl std::error::Error for AddEdgeError {}

/// Why an [`Event`](crate::Event) was refused by [`Monitor::apply`](crate::Monitor::apply).
///
/// ```
/// use roadmap_monitor::{AddEdgeError, EventError};
/// let e = EventError::Edge(AddEdgeError::SelfLoop(3));
/// assert_eq!(e.to_string(), "edge from node 3 to itself");
/// ```
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum EventError {
    /// A `node` event was refused.
    Node(AddNodeError),
    /// An `edge` event was refused.
    Edge(AddEdgeError),
    /// A `remove_edge` event was refused.
    RemoveEdge(RemoveEdgeError),
    /// A `remove_node` event was refused.
    RemoveNode(RemoveNodeError),
}

impl fmt::Display for EventError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Node(e) => e.fmt(f),
            Self::Edge(e) => e.fmt(f),
            Self::RemoveEdge(e) => e.fmt(f),
            Self::RemoveNode(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for EventError {}

impl From<AddNodeError> for EventError {
    fn from(e: AddNodeError) -> Self {
        Self::Node(e)
    }
}

impl From<AddEdgeError> for EventError {
    fn from(e: AddEdgeError) -> Self {
        Self::Edge(e)
    }
}

impl From<RemoveEdgeError> for EventError {
    fn from(e: RemoveEdgeError) -> Self {
        Self::RemoveEdge(e)
    }
}

impl From<RemoveNodeError> for EventError {
    fn from(e: RemoveNodeError) -> Self {
        Self::RemoveNode(e)
    }
}

/// Why [`Monitor::remove_edge`](crate::Monitor::remove_edge) refused. The monitor is
/// unchanged.
///
/// ```
/// use roadmap_monitor::RemoveEdgeError;
/// assert_eq!(RemoveEdgeError::NoSuchEdge(1, 2).to_string(), "there is no edge 1-2");
/// ```
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum RemoveEdgeError {
    /// The two nodes exist but no edge joins them.
    NoSuchEdge(u64, u64),
    /// An endpoint is not a node of the roadmap.
    UnknownNode(u64),
}

impl fmt::Display for RemoveEdgeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NoSuchEdge(a, b) => write!(f, "there is no edge {a}-{b}"),
            Self::UnknownNode(id) => write!(f, "edge endpoint {id} is not a node"),
        }
    }
}

impl std::error::Error for RemoveEdgeError {}

/// Why [`Monitor::remove_node`](crate::Monitor::remove_node) refused. The monitor is
/// unchanged.
///
/// ```
/// use roadmap_monitor::RemoveNodeError;
/// assert_eq!(RemoveNodeError::UnknownNode(4).to_string(), "node 4 does not exist");
/// ```
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum RemoveNodeError {
    /// The node does not exist.
    UnknownNode(u64),
}

impl fmt::Display for RemoveNodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::UnknownNode(id) => write!(f, "node {id} does not exist"),
        }
    }
}

impl std::error::Error for RemoveNodeError {}
