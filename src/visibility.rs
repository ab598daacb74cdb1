//! The local planner seen by the monitor.

/// The deterministic local planner: can the planner move in a straight (or its own)
/// path between two configurations?
///
/// This is what OMPL calls a `MotionValidator`. The monitor never assumes more than
/// [`visible`](Visibility::visible) being deterministic and symmetric
/// (`visible(p, q) == visible(q, p)`); it may ask in either order and asks each pair at
/// most once when it can.
///
/// `Sync` so that checkpoint work can be spread over cores.
///
/// # Example
///
/// ```
/// use roadmap_monitor::Visibility;
///
/// /// The open plane minus the vertical line x = 0: two points see each other when
/// /// they lie strictly on the same side.
/// struct Split;
///
/// impl Visibility for Split {
///     fn visible(&self, p: &[f64], q: &[f64]) -> bool {
///         (p[0] < 0.0 && q[0] < 0.0) || (p[0] > 0.0 && q[0] > 0.0)
///     }
/// }
///
/// assert!(Split.visible(&[1.0, 0.0], &[2.0, 5.0]));
/// assert!(!Split.visible(&[-1.0, 0.0], &[2.0, 5.0]));
/// assert!(Split.contains(&[0.0, 0.0])); // no bounds by default
/// ```
pub trait Visibility: Sync {
    /// Whether the local planner connects `p` and `q`. Both slices have the monitor's
    /// dimension.
    fn visible(&self, p: &[f64], q: &[f64]) -> bool;

    /// [`visible`](Self::visible) for two configurations that [`contains`](Self::contains)
    /// accepted; the monitor asks only about such pairs (it refuses nodes and witnesses
    /// outside the bounds), so an implementation may skip its bounds checks here. It must
    /// answer as `visible` does for such pairs. The default calls `visible`.
    ///
    /// ```
    /// use roadmap_monitor::{space::BoxesSpace, Visibility};
    /// let space = BoxesSpace::unit(2);
    /// assert!(space.visible_inside(&[0.1, 0.1], &[0.9, 0.9]));
    /// ```
    fn visible_inside(&self, p: &[f64], q: &[f64]) -> bool {
        self.visible(p, q)
    }

    /// Whether `q` lies within the bounds of the space. A node or witness outside them
    /// is bad input. Unbounded spaces keep the default, which accepts every point.
    fn contains(&self, q: &[f64]) -> bool {
        let _ = q;
        true
    }

    /// The dimension this space expects, when it knows one. The monitor refuses a
    /// configuration whose dimension differs from its own, and a config whose dimension
    /// differs from this.
    fn dimension(&self) -> Option<usize> {
        None
    }
}

impl<V: Visibility + ?Sized> Visibility for &V {
    fn visible(&self, p: &[f64], q: &[f64]) -> bool {
        (**self).visible(p, q)
    }
    fn visible_inside(&self, p: &[f64], q: &[f64]) -> bool {
        (**self).visible_inside(p, q)
    }
    fn contains(&self, q: &[f64]) -> bool {
        (**self).contains(q)
    }
    fn dimension(&self) -> Option<usize> {
        (**self).dimension()
    }
}

impl<V: Visibility + ?Sized + Send> Visibility for Box<V> {
    fn visible(&self, p: &[f64], q: &[f64]) -> bool {
        (**self).visible(p, q)
    }
    fn visible_inside(&self, p: &[f64], q: &[f64]) -> bool {
        (**self).visible_inside(p, q)
    }
    fn contains(&self, q: &[f64]) -> bool {
        (**self).contains(q)
    }
    fn dimension(&self) -> Option<usize> {
        (**self).dimension()
    }
}

impl<V: Visibility + ?Sized + Send> Visibility for std::sync::Arc<V> {
    fn visible(&self, p: &[f64], q: &[f64]) -> bool {
        (**self).visible(p, q)
    }
    fn visible_inside(&self, p: &[f64], q: &[f64]) -> bool {
        (**self).visible_inside(p, q)
    }
    fn contains(&self, q: &[f64]) -> bool {
        (**self).contains(q)
    }
    fn dimension(&self) -> Option<usize> {
        (**self).dimension()
    }
}
