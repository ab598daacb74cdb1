use crate::error::SceneError;
use crate::visibility::Visibility;
use serde::{Deserialize, Serialize};

/// A closed axis-aligned box `[lower, upper]` of R^d.
///
/// # Example
///
/// ```
/// use roadmap_monitor::space::AlignedBox;
///
/// let b = AlignedBox::new(vec![0.0, 0.0], vec![1.0, 2.0]);
/// assert!(b.contains(&[1.0, 2.0])); // closed: the faces belong to it
/// assert!(!b.contains(&[1.5, 0.0]));
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AlignedBox {
    /// The lower corner.
    pub lower: Vec<f64>,
    /// The upper corner.
    pub upper: Vec<f64>,
}

impl AlignedBox {
    /// A box from its two corners (not checked; [`BoxesSpace::new`] checks).
    ///
    /// ```
    /// let b = roadmap_monitor::space::AlignedBox::new(vec![0.0], vec![1.0]);
    /// assert_eq!(b.upper, vec![1.0]);
    /// ```
    pub fn new(lower: Vec<f64>, upper: Vec<f64>) -> Self {
        Self { lower, upper }
    }

    /// Whether `q` lies in the closed box.
    ///
    /// ```
    /// let b = roadmap_monitor::space::AlignedBox::new(vec![0.0], vec![1.0]);
    /// assert!(b.contains(&[0.0]));
    /// ```
    pub fn contains(&self, q: &[f64]) -> bool {
        q.iter()
            .zip(self.lower.iter().zip(&self.upper))
            .all(|(&x, (&lo, &hi))| lo <= x && x <= hi)
    }

    /// Whether the closed segment from `p` to `q` meets the closed box (touching a face
    /// counts). Exact up to the rounding of one division per axis; no step size.
    ///
    /// ```
    /// let b = roadmap_monitor::space::AlignedBox::new(vec![0.4, 0.4], vec![0.6, 0.6]);
    /// assert!(b.meets_segment(&[0.0, 0.5], &[1.0, 0.5]));
    /// assert!(!b.meets_segment(&[0.0, 0.0], &[1.0, 0.0]));
    /// assert!(b.meets_segment(&[0.0, 0.4], &[1.0, 0.4])); // grazing the face
    /// ```
    pub fn meets_segment(&self, p: &[f64], q: &[f64]) -> bool {
        let (mut t_enter, mut t_exit) = (0.0f64, 1.0f64);
        for i in 0..p.len() {
            let (lo, hi, start) = (self.lower[i], self.upper[i], p[i]);
            let delta = q[i] - start;
            if delta == 0.0 {
                if start < lo || start > hi {
                    return false;
                }
                continue;
            }
            let (mut t0, mut t1) = ((lo - start) / delta, (hi - start) / delta);
            if t0 > t1 {
                std::mem::swap(&mut t0, &mut t1);
            }
            t_enter = t_enter.max(t0);
            t_exit = t_exit.min(t1);
            if t_enter > t_exit {
                return false;
            }
        }
        true
    }
}

/// The reference space `boxes`: the closed box `[lower, upper]` of R^d minus
/// the union of closed axis-aligned obstacle boxes, with the exact straight-line local
/// planner: `visible(p, q)` iff both ends lie in the bounds and the closed segment meets no
/// obstacle (touching a face counts as meeting it).
///
/// # Example
///
/// ```
/// use roadmap_monitor::space::{AlignedBox, BoxesSpace};
/// use roadmap_monitor::Visibility;
///
/// let space = BoxesSpace::new(
///     vec![0.0, 0.0],
///     vec![1.0, 1.0],
///     vec![AlignedBox::new(vec![0.2, 0.2], vec![0.4, 0.9])],
/// )?;
/// assert!(space.visible(&[0.1, 0.1], &[0.9, 0.1]));
/// assert!(!space.visible(&[0.1, 0.5], &[0.9, 0.5]));
/// assert!(!space.is_free(&[0.3, 0.5]));
/// # Ok::<(), roadmap_monitor::SceneError>(())
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BoxesSpace {
    bounds: AlignedBox,
    obstacles: Vec<AlignedBox>,
}

impl BoxesSpace {
    /// A space from its bounds and obstacles.
    ///
    /// # Errors
    ///
    /// [`SceneError`] when a corner has the wrong dimension, a value is not finite, the
    /// dimension is 0, or a lower corner exceeds its upper corner.
    ///
    /// ```
    /// use roadmap_monitor::space::BoxesSpace;
    /// assert!(BoxesSpace::new(vec![0.0], vec![1.0], vec![]).is_ok());
    /// assert!(BoxesSpace::new(vec![1.0], vec![0.0], vec![]).is_err());
    /// ```
    pub fn new(
        lower: Vec<f64>,
        upper: Vec<f64>,
        obstacles: Vec<AlignedBox>,
    ) -> Result<Self, SceneError> {
        let dimension = lower.len();
        if dimension == 0 {
            return Err(SceneError::new("lower", "the dimension must be at least 1"));
        }
        check_box(&lower, &upper, dimension, "")?;
        for (i, b) in obstacles.iter().enumerate() {
            check_box(&b.lower, &b.upper, dimension, &format!("obstacles[{i}]."))?;
        }
        Ok(Self {
            bounds: AlignedBox { lower, upper },
            obstacles,
        })
    }

    /// The dimension of the space.
    ///
    /// ```
    /// let s = roadmap_monitor::space::BoxesSpace::unit(3);
    /// assert_eq!(s.dimension(), 3);
    /// ```
    pub fn dimension(&self) -> usize {
        self.bounds.lower.len()
    }

    /// The empty unit cube `[0, 1]^d` (panics if `d == 0`).
    ///
    /// ```
    /// let s = roadmap_monitor::space::BoxesSpace::unit(2);
    /// assert!(s.is_free(&[0.5, 0.5]));
    /// ```
    pub fn unit(dimension: usize) -> Self {
        Self::new(vec![0.0; dimension], vec![1.0; dimension], vec![])
            .expect("the dimension must be at least 1")
    }

    /// The bounds of the space.
    ///
    /// ```
    /// let s = roadmap_monitor::space::BoxesSpace::unit(1);
    /// assert_eq!(s.bounds().upper, vec![1.0]);
    /// ```
    pub fn bounds(&self) -> &AlignedBox {
        &self.bounds
    }

    /// The obstacles.
    ///
    /// ```
    /// let s = roadmap_monitor::space::BoxesSpace::unit(1);
    /// assert!(s.obstacles().is_empty());
    /// ```
    pub fn obstacles(&self) -> &[AlignedBox] {
        &self.obstacles
    }

    /// Whether `q` is in C-free: inside the bounds and in no obstacle.
    ///
    /// ```
    /// let s = roadmap_monitor::space::BoxesSpace::unit(1);
    /// assert!(s.is_free(&[0.0]) && !s.is_free(&[2.0]));
    /// ```
    pub fn is_free(&self, q: &[f64]) -> bool {
        self.bounds.contains(q) && !self.obstacles.iter().any(|b| b.contains(q))
    }

    /// Euclidean distance from `q` to the nearest obstacle box, or minus the depth to
    /// which it lies inside one (0 on a face); infinite with no obstacles. The bounds
    /// are not an obstacle.
    ///
    /// ```
    /// use roadmap_monitor::space::{AlignedBox, BoxesSpace};
    /// let s = BoxesSpace::new(vec![0.0], vec![1.0], vec![AlignedBox::new(vec![0.5], vec![0.6])]).unwrap();
    /// assert!((s.signed_clearance(&[0.2]) - 0.3).abs() < 1e-12);
    /// assert!((s.signed_clearance(&[0.58]) + 0.02).abs() < 1e-12);
    /// ```
    pub fn signed_clearance(&self, q: &[f64]) -> f64 {
        let mut best = f64::INFINITY;
        for b in &self.obstacles {
            let (mut outside, mut inside) = (0.0f64, f64::INFINITY);
            for (i, &qi) in q.iter().enumerate() {
                let below = b.lower[i] - qi;
                let above = qi - b.upper[i];
                let gap = below.max(above);
                if gap > 0.0 {
                    outside += gap * gap;
                }
                inside = inside.min(-gap);
            }
            let d = if outside > 0.0 {
                outside.sqrt()
            } else {
                -inside
            };
            best = best.min(d);
        }
        best
    }
}

fn check_box(lower: &[f64], upper: &[f64], dimension: usize, at: &str) -> Result<(), SceneError> {
    if lower.len() != dimension {
        return Err(SceneError::new(
            format!("{at}lower"),
            format!("has {} values, expected {dimension}", lower.len()),
        ));
    }
    if upper.len() != dimension {
        return Err(SceneError::new(
            format!("{at}upper"),
            format!("has {} values, expected {dimension}", upper.len()),
        ));
    }
    for i in 0..dimension {
        if !lower[i].is_finite() {
            return Err(SceneError::new(format!("{at}lower[{i}]"), "is not finite"));
        }
        if !upper[i].is_finite() {
            return Err(SceneError::new(format!("{at}upper[{i}]"), "is not finite"));
        }
        if lower[i] > upper[i] {
            return Err(SceneError::new(
                format!("{at}lower[{i}]"),
                "exceeds the upper corner",
            ));
        }
        // Sampling draws in upper - lower: it must be a finite number too.
        if !(upper[i] - lower[i]).is_finite() {
            return Err(SceneError::new(
                format!("{at}upper[{i}]"),
                "upper - lower overflows (the extent must be a finite number)",
            ));
        }
    }
    Ok(())
}

impl Visibility for BoxesSpace {
    fn visible(&self, p: &[f64], q: &[f64]) -> bool {
        self.bounds.contains(p) && self.bounds.contains(q) && self.visible_inside(p, q)
    }

    fn visible_inside(&self, p: &[f64], q: &[f64]) -> bool {
        !self.obstacles.iter().any(|b| b.meets_segment(p, q))
    }

    fn contains(&self, q: &[f64]) -> bool {
        self.bounds.contains(q)
    }

    fn dimension(&self) -> Option<usize> {
        Some(self.dimension())
    }
}
