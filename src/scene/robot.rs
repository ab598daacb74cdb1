//! Robot models: a free-flying rigid body, a planar rigid body and an articulated chain,
//! their configuration layout, forward kinematics, interpolation, distance and the bound
//! on how far any of their points moves along a straight C-space motion.

use super::geometry::v3;
use crate::error::SceneError;
use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
use parry3d::math::{Pose, Rot3, Vector};
use parry3d::shape::{Shape, SharedShape};
use std::f64::consts::PI;

/// Half-thickness along z given to the parts of a planar robot (they move in the plane
/// z = 0; planar obstacles are extruded over z in [-1, 1]).
///
/// ```
/// assert!(roadmap_monitor::scene::PLANAR_HALF_THICKNESS < 1.0);
/// ```
pub const PLANAR_HALF_THICKNESS: f64 = 0.25;

/// The shape of one robot part, in the part's own frame.
///
/// ```
/// use roadmap_monitor::scene::PartShape;
/// let s = PartShape::Box { half_extents: [1.0, 0.1, 0.1] };
/// assert!((s.radius() - (1.02f64).sqrt()).abs() < 1e-12);
/// ```
#[derive(Clone, Debug, PartialEq)]
pub enum PartShape {
    /// A box centred on the frame's origin.
    Box {
        /// Half the side lengths along x, y, z.
        half_extents: [f64; 3],
    },
    /// A ball centred on the origin.
    Ball {
        /// Its radius.
        radius: f64,
    },
    /// A capsule along x: the segment from -half_length to +half_length, swept by a ball.
    Capsule {
        /// Half the length of the inner segment.
        half_length: f64,
        /// The radius of the swept ball.
        radius: f64,
    },
    /// The convex hull of points (at least 4, not in one plane).
    Convex {
        /// The points, in the part's frame.
        points: Vec<[f64; 3]>,
    },
}

impl PartShape {
    /// The largest distance of a point of the shape from the frame's origin.
    ///
    /// ```
    /// use roadmap_monitor::scene::PartShape;
    /// assert_eq!(PartShape::Capsule { half_length: 1.0, radius: 0.5 }.radius(), 1.5);
    /// ```
    pub fn radius(&self) -> f64 {
        match self {
            PartShape::Box { half_extents: h } => (h[0] * h[0] + h[1] * h[1] + h[2] * h[2]).sqrt(),
            PartShape::Ball { radius } => *radius,
            PartShape::Capsule {
                half_length,
                radius,
            } => half_length + radius,
            PartShape::Convex { points } => points
                .iter()
                .map(|p| (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt())
                .fold(0.0, f64::max),
        }
    }
}

/// A rigid piece of a robot: a shape placed in the frame of one link.
///
/// ```
/// use roadmap_monitor::scene::{Part, PartShape};
/// let p = Part::new(PartShape::Ball { radius: 0.1 }).at([1.0, 0.0, 0.0]).on_link(1);
/// assert_eq!(p.link, 1);
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct Part {
    /// The shape.
    pub shape: PartShape,
    /// Its centre in the link frame.
    pub position: [f64; 3],
    /// Its orientation in the link frame, as a rotation vector (axis times angle, radians).
    pub rotation: [f64; 3],
    /// The link it belongs to: 0 is the base (the only link of a rigid body), `i + 1` is
    /// the link moved by joint `i`.
    pub link: usize,
}

impl Part {
    /// A part at the origin of the base link.
    ///
    /// ```
    /// use roadmap_monitor::scene::{Part, PartShape};
    /// assert_eq!(Part::new(PartShape::Ball { radius: 1.0 }).position, [0.0; 3]);
    /// ```
    pub fn new(shape: PartShape) -> Part {
        Part {
            shape,
            position: [0.0; 3],
            rotation: [0.0; 3],
            link: 0,
        }
    }

    /// The same part moved to `position` in its link frame.
    ///
    /// ```
    /// use roadmap_monitor::scene::{Part, PartShape};
    /// assert_eq!(Part::new(PartShape::Ball { radius: 1.0 }).at([1.0, 2.0, 3.0]).position, [1.0, 2.0, 3.0]);
    /// ```
    pub fn at(mut self, position: [f64; 3]) -> Part {
        self.position = position;
        self
    }

    /// The same part turned by a rotation vector (axis times angle) in its link frame.
    ///
    /// ```
    /// use roadmap_monitor::scene::{Part, PartShape};
    /// let p = Part::new(PartShape::Ball { radius: 1.0 }).turned([0.0, 0.0, 1.5]);
    /// assert_eq!(p.rotation, [0.0, 0.0, 1.5]);
    /// ```
    pub fn turned(mut self, rotation: [f64; 3]) -> Part {
        self.rotation = rotation;
        self
    }

    /// The same part on another link.
    ///
    /// ```
    /// use roadmap_monitor::scene::{Part, PartShape};
    /// assert_eq!(Part::new(PartShape::Ball { radius: 1.0 }).on_link(2).link, 2);
    /// ```
    pub fn on_link(mut self, link: usize) -> Part {
        self.link = link;
        self
    }
}

/// A revolute joint of an articulated chain: it turns link `i + 1` (for joint `i`)
/// about `axis` through `position`, both in the frame of link `parent`.
///
/// ```
/// use roadmap_monitor::scene::Joint;
/// let j = Joint { parent: 0, position: [0.5, 0.0, 0.0], axis: [0.0, 0.0, 1.0], lower: -1.0, upper: 1.0 };
/// assert_eq!(j.parent, 0);
/// ```
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// The link it is mounted on (0 is the base); must be a link before the one it moves.
    pub parent: usize,
    /// The joint's origin in the parent link's frame; it is the moved link's origin.
    pub position: [f64; 3],
    /// The rotation axis in the parent link's frame (need not be unit length).
    pub axis: [f64; 3],
    /// The lowest joint angle (radians).
    pub lower: f64,
    /// The highest joint angle (radians).
    pub upper: f64,
}

/// Which kind of robot, and so the configuration layout.
///
/// ```
/// use roadmap_monitor::scene::RobotKind;
/// assert_eq!(RobotKind::RigidBody.name(), "rigid-body");
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RobotKind {
    /// A free-flying rigid body: `[x, y, z, rx, ry, rz]`, the position of the body
    /// frame's origin and its orientation as a rotation vector (axis times angle, radians;
    /// any vector is a valid rotation, the sampling bounds are `[-pi, pi]` per value).
    RigidBody,
    /// A rigid body in the plane z = 0: `[x, y, theta]` (theta about z, in [-pi, pi]).
    Planar,
    /// A free-flying base and revolute joints: `[x, y, z, rx, ry, rz, q1, ..., qn]`.
    Chain,
}

impl RobotKind {
    /// The scene file `type` of this kind.
    ///
    /// ```
    /// use roadmap_monitor::scene::RobotKind;
    /// assert_eq!(RobotKind::Chain.name(), "chain");
    /// ```
    pub fn name(self) -> &'static str {
        match self {
            RobotKind::RigidBody => "rigid-body",
            RobotKind::Planar => "planar",
            RobotKind::Chain => "chain",
        }
    }
}

/// A part ready for queries.
pub(crate) struct CompiledPart {
    pub(crate) link: usize,
    pub(crate) shape: SharedShape,
    /// The part's pose in its link frame, in parry's types.
    pub(crate) local_f32: Pose,
    /// Whether `local` is the identity.
    pub(crate) local_identity: bool,
    /// A point inside the shape, in the part's frame.
    pub(crate) inner_f32: Vector,
    /// reach[0]: bound on the distance of the part's points from the base origin over all
    /// joint angles; reach[j + 1]: from joint j's origin (0 when j does not move it).
    pub(crate) reach: Vec<f64>,
}

/// A robot: its kind, parts and joints.
///
/// ```
/// use roadmap_monitor::scene::{Part, PartShape, Robot};
/// let r = Robot::rigid_body(vec![Part::new(PartShape::Box { half_extents: [0.5, 0.1, 0.1] })])?;
/// assert_eq!(r.dimension(), 6);
/// # Ok::<(), roadmap_monitor::SceneError>(())
/// ```
pub struct Robot {
    kind: RobotKind,
    parts: Vec<Part>,
    joints: Vec<Joint>,
    compiled: Vec<CompiledPart>,
    axes: Vec<Unit<Vector3<f64>>>,
    /// Weight of the rotation angle in the distance (largest reach from the base).
    base_weight: f64,
    /// Weight of each joint angle in the distance (largest reach from the joint).
    joint_weights: Vec<f64>,
}

impl std::fmt::Debug for Robot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Robot")
            .field("kind", &self.kind)
            .field("parts", &self.parts)
            .field("joints", &self.joints)
            .finish()
    }
}

pub(crate) fn quat(q: &UnitQuaternion<f64>) -> Rot3 {
    let c = q.coords;
    Rot3::from_xyzw(c.x as f32, c.y as f32, c.z as f32, c.w as f32)
}

pub(crate) fn pose(iso: &Isometry3<f64>) -> Pose {
    let t = iso.translation.vector;
    Pose::from_parts(v3([t.x, t.y, t.z]), quat(&iso.rotation))
}

/// Wraps an angle to [-pi, pi].
pub(crate) fn wrap(a: f64) -> f64 {
    let mut a = (a + PI).rem_euclid(2.0 * PI) - PI;
    if a < -PI {
        a += 2.0 * PI;
    }
    a
}

fn finite3(v: &[f64; 3]) -> bool {
    v.iter().all(|x| x.is_finite())
}

impl Robot {
    /// A free-flying rigid body made of `parts` (all on link 0).
    ///
    /// # Errors
    ///
    /// [`SceneError`] naming the part when there is none, a value is not finite, a size
    /// is not positive, or a convex hull is degenerate.
    ///
    /// ```
    /// use roadmap_monitor::scene::{Part, PartShape, Robot};
    /// let err = Robot::rigid_body(vec![]).unwrap_err();
    /// assert_eq!(err.field(), "parts");
    /// ```
    pub fn rigid_body(parts: Vec<Part>) -> Result<Robot, SceneError> {
        Robot::build(RobotKind::RigidBody, parts, Vec::new())
    }

    /// A rigid body moving in the plane z = 0 (x, y, theta). Parts are given in 3-D; keep
    /// them within z in [-1, 1] so that they stay inside the extruded planar obstacles.
    ///
    /// # Errors
    ///
    /// As for [`Robot::rigid_body`].
    ///
    /// ```
    /// use roadmap_monitor::scene::{Part, PartShape, Robot};
    /// let r = Robot::planar(vec![Part::new(PartShape::Box { half_extents: [0.5, 0.1, 0.25] })])?;
    /// assert_eq!(r.dimension(), 3);
    /// # Ok::<(), roadmap_monitor::SceneError>(())
    /// ```
    pub fn planar(parts: Vec<Part>) -> Result<Robot, SceneError> {
        Robot::build(RobotKind::Planar, parts, Vec::new())
    }

    /// An articulated chain: a free-flying base (link 0) and revolute `joints`; joint `i`
    /// moves link `i + 1`.
    ///
    /// # Errors
    ///
    /// As for [`Robot::rigid_body`], and naming the joint when its parent is not an
    /// earlier link, its axis is zero or its limits are out of order; naming the part when
    /// its link does not exist.
    ///
    /// ```
    /// use roadmap_monitor::scene::{Joint, Part, PartShape, Robot};
    /// let bar = PartShape::Box { half_extents: [0.5, 0.1, 0.1] };
    /// let r = Robot::chain(
    ///     vec![Part::new(bar.clone()), Part::new(bar).at([0.5, 0.0, 0.0]).on_link(1)],
    ///     vec![Joint { parent: 0, position: [0.5, 0.0, 0.0], axis: [0.0, 0.0, 1.0], lower: -2.0, upper: 2.0 }],
    /// )?;
    /// assert_eq!(r.dimension(), 7);
    /// # Ok::<(), roadmap_monitor::SceneError>(())
    /// ```
    pub fn chain(parts: Vec<Part>, joints: Vec<Joint>) -> Result<Robot, SceneError> {
        Robot::build(RobotKind::Chain, parts, joints)
    }

    fn build(kind: RobotKind, parts: Vec<Part>, joints: Vec<Joint>) -> Result<Robot, SceneError> {
        if parts.is_empty() {
            return Err(SceneError::new("parts", "a robot needs at least one part"));
        }
        let mut axes = Vec::new();
        for (i, j) in joints.iter().enumerate() {
            let f = |m: &str| SceneError::new(format!("joints[{i}]"), m.to_string());
            if j.parent > i {
                return Err(SceneError::new(
                    format!("joints[{i}].parent"),
                    format!("must be a link before the one it moves (at most {i})"),
                ));
            }
            if !finite3(&j.position) || !finite3(&j.axis) {
                return Err(f("a value is not finite"));
            }
            let axis = Vector3::new(j.axis[0], j.axis[1], j.axis[2]);
            if axis.norm() < 1e-12 {
                return Err(SceneError::new(format!("joints[{i}].axis"), "is zero"));
            }
            if !(j.lower.is_finite() && j.upper.is_finite() && j.lower <= j.upper) {
                return Err(SceneError::new(
                    format!("joints[{i}].lower"),
                    "lower and upper must be finite with lower <= upper",
                ));
            }
            axes.push(Unit::new_normalize(axis));
        }
        let links = joints.len() + 1;
        // Parent of each link, for reach bounds.
        let parent_of = |link: usize| joints[link - 1].parent;
        let offset = |link: usize| {
            let p = joints[link - 1].position;
            (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt()
        };
        let mut compiled = Vec::new();
        for (i, p) in parts.iter().enumerate() {
            let fail = |m: String| SceneError::new(format!("parts[{i}]"), m);
            if p.link >= links {
                return Err(SceneError::new(
                    format!("parts[{i}].link"),
                    format!("there is no link {} (the robot has {links})", p.link),
                ));
            }
            if !finite3(&p.position) || !finite3(&p.rotation) {
                return Err(fail("a value is not finite".into()));
            }
            let (shape, inner) = match &p.shape {
                PartShape::Box { half_extents: h } => {
                    if !h.iter().all(|x| x.is_finite() && *x > 0.0) {
                        return Err(SceneError::new(
                            format!("parts[{i}].half_extents"),
                            "must be positive and finite",
                        ));
                    }
                    (
                        SharedShape::cuboid(h[0] as f32, h[1] as f32, h[2] as f32),
                        Vector3::zeros(),
                    )
                }
                PartShape::Ball { radius } => {
                    if !(radius.is_finite() && *radius > 0.0) {
                        return Err(SceneError::new(
                            format!("parts[{i}].radius"),
                            "must be positive and finite",
                        ));
                    }
                    (SharedShape::ball(*radius as f32), Vector3::zeros())
                }
                PartShape::Capsule {
                    half_length,
                    radius,
                } => {
                    if !(radius.is_finite() && *radius > 0.0) {
                        return Err(SceneError::new(
                            format!("parts[{i}].radius"),
                            "must be positive and finite",
                        ));
                    }
                    if !(half_length.is_finite() && *half_length >= 0.0) {
                        return Err(SceneError::new(
                            format!("parts[{i}].half_length"),
                            "must be non-negative and finite",
                        ));
                    }
                    (
                        SharedShape::capsule_x(*half_length as f32, *radius as f32),
                        Vector3::zeros(),
                    )
                }
                PartShape::Convex { points } => {
                    if points.iter().any(|p| !finite3(p)) {
                        return Err(SceneError::new(
                            format!("parts[{i}].points"),
                            "a value is not finite",
                        ));
                    }
                    let pts: Vec<Vector> = points.iter().map(|p| v3(*p)).collect();
                    let hull = SharedShape::convex_hull(&pts).ok_or_else(|| {
                        SceneError::new(
                            format!("parts[{i}].points"),
                            "the hull is degenerate (need 4 points not in one plane)",
                        )
                    })?;
                    let n = points.len() as f64;
                    let mut c = Vector3::zeros();
                    for q in points {
                        c += Vector3::new(q[0], q[1], q[2]) / n;
                    }
                    (hull, c)
                }
            };
            let local = Isometry3::from_parts(
                Translation3::new(p.position[0], p.position[1], p.position[2]),
                UnitQuaternion::from_scaled_axis(Vector3::new(
                    p.rotation[0],
                    p.rotation[1],
                    p.rotation[2],
                )),
            );
            let own = local.translation.vector.norm() + p.shape.radius();
            // Walk up the chain: reach from each ancestor joint, then from the base.
            let mut reach = vec![0.0; links];
            let mut link = p.link;
            let mut acc = own;
            while link > 0 {
                reach[link] = acc;
                acc += offset(link);
                link = parent_of(link);
            }
            reach[0] = acc;
            compiled.push(CompiledPart {
                link: p.link,
                local_f32: pose(&local),
                local_identity: p.position == [0.0; 3] && p.rotation == [0.0; 3],
                shape,
                inner_f32: v3([inner.x, inner.y, inner.z]),
                reach,
            });
        }
        let base_weight = compiled.iter().map(|c| c.reach[0]).fold(0.0, f64::max);
        let joint_weights = (0..joints.len())
            .map(|j| compiled.iter().map(|c| c.reach[j + 1]).fold(0.0, f64::max))
            .collect();
        Ok(Robot {
            kind,
            parts,
            joints,
            compiled,
            axes,
            base_weight,
            joint_weights,
        })
    }

    /// The kind of robot.
    ///
    /// ```
    /// use roadmap_monitor::scene::{Part, PartShape, Robot, RobotKind};
    /// let r = Robot::planar(vec![Part::new(PartShape::Ball { radius: 0.1 })])?;
    /// assert_eq!(r.kind(), RobotKind::Planar);
    /// # Ok::<(), roadmap_monitor::SceneError>(())
    /// ```
    pub fn kind(&self) -> RobotKind {
        self.kind
    }

    /// The parts as given.
    ///
    /// ```
    /// use roadmap_monitor::scene::{Part, PartShape, Robot};
    /// let r = Robot::rigid_body(vec![Part::new(PartShape::Ball { radius: 0.1 })])?;
    /// assert_eq!(r.parts().len(), 1);
    /// # Ok::<(), roadmap_monitor::SceneError>(())
    /// ```
    pub fn parts(&self) -> &[Part] {
        &self.parts
    }

    /// The joints as given (none for rigid bodies).
    ///
    /// ```
    /// use roadmap_monitor::scene::{Part, PartShape, Robot};
    /// let r = Robot::rigid_body(vec![Part::new(PartShape::Ball { radius: 0.1 })])?;
    /// assert!(r.joints().is_empty());
    /// # Ok::<(), roadmap_monitor::SceneError>(())
    /// ```
    pub fn joints(&self) -> &[Joint] {
        &self.joints
    }

    /// Number of values in a configuration: 6 (rigid body), 3 (planar), 6 + joints (chain).
    ///
    /// ```
    /// use roadmap_monitor::scene::{Part, PartShape, Robot};
    /// let r = Robot::rigid_body(vec![Part::new(PartShape::Ball { radius: 0.1 })])?;
    /// assert_eq!(r.dimension(), 6);
    /// # Ok::<(), roadmap_monitor::SceneError>(())
    /// ```
    pub fn dimension(&self) -> usize {
        match self.kind {
            RobotKind::Planar => 3,
            _ => 6 + self.joints.len(),
        }
    }

    /// Weight of the rotation angle of the base in [`distance`](Robot::distance): the
    /// largest distance of a robot point from the base origin (so that the weighted angle
    /// is the arc length that point travels).
    ///
    /// ```
    /// use roadmap_monitor::scene::{Part, PartShape, Robot};
    /// let r = Robot::rigid_body(vec![Part::new(PartShape::Ball { radius: 0.5 }).at([1.0, 0.0, 0.0])])?;
    /// assert_eq!(r.rotation_weight(), 1.5);
    /// # Ok::<(), roadmap_monitor::SceneError>(())
    /// ```
    pub fn rotation_weight(&self) -> f64 {
        self.base_weight
    }

    /// Sampling bounds of each configuration value, given translation bounds.
    pub(crate) fn bounds(&self, lower: &[f64], upper: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let mut lo = lower.to_vec();
        let mut hi = upper.to_vec();
        match self.kind {
            RobotKind::Planar => {
                lo.push(-PI);
                hi.push(PI);
            }
            _ => {
                lo.extend([-PI; 3]);
                hi.extend([PI; 3]);
                for j in &self.joints {
                    lo.push(j.lower);
                    hi.push(j.upper);
                }
            }
        }
        (lo, hi)
    }

    fn base_rotation(&self, q: &[f64]) -> UnitQuaternion<f64> {
        match self.kind {
            RobotKind::Planar => UnitQuaternion::from_axis_angle(&Vector3::z_axis(), q[2]),
            _ => UnitQuaternion::from_scaled_axis(Vector3::new(q[3], q[4], q[5])),
        }
    }

    fn base(&self, q: &[f64]) -> Isometry3<f64> {
        let z = if self.kind == RobotKind::Planar {
            0.0
        } else {
            q[2]
        };
        Isometry3::from_parts(Translation3::new(q[0], q[1], z), self.base_rotation(q))
    }

    /// The pose of every link (base first) at `q`, into `out`.
    pub(crate) fn link_poses(&self, q: &[f64], out: &mut Vec<Isometry3<f64>>) {
        out.clear();
        out.push(self.base(q));
        for (i, j) in self.joints.iter().enumerate() {
            let parent = out[j.parent];
            let local = Isometry3::from_parts(
                Translation3::new(j.position[0], j.position[1], j.position[2]),
                UnitQuaternion::from_axis_angle(&self.axes[i], q[6 + i]),
            );
            out.push(parent * local);
        }
    }

    /// The world pose of each part at `q` with a point inside it, in part order.
    ///
    /// In f32 with glam, parry's own types: this is the hot path of every check (one
    /// sine and cosine in f32 for the base, one per joint).
    pub(crate) fn part_poses(
        &self,
        q: &[f64],
        links: &mut Vec<Pose>,
        out: &mut Vec<(Pose, Vector)>,
    ) {
        links.clear();
        let base = match self.kind {
            RobotKind::Planar => Pose::from_parts(
                Vector::new(q[0] as f32, q[1] as f32, 0.0),
                Rot3::from_rotation_z(q[2] as f32),
            ),
            _ => Pose::from_parts(
                Vector::new(q[0] as f32, q[1] as f32, q[2] as f32),
                Rot3::from_scaled_axis(Vector::new(q[3] as f32, q[4] as f32, q[5] as f32)),
            ),
        };
        links.push(base);
        for (i, j) in self.joints.iter().enumerate() {
            let a = self.axes[i];
            let local = Pose::from_parts(
                v3(j.position),
                Rot3::from_axis_angle(v3([a.x, a.y, a.z]).normalize(), q[6 + i] as f32),
            );
            let parent = links[j.parent];
            links.push(parent * local);
        }
        out.clear();
        for c in &self.compiled {
            let link = links[c.link];
            let part = if c.local_identity {
                link
            } else {
                link * c.local_f32
            };
            out.push((part, part * c.inner_f32));
        }
    }

    /// The angle of the base rotation from `p` to `q` (the short way).
    fn rotation_angle(&self, p: &[f64], q: &[f64]) -> f64 {
        match self.kind {
            RobotKind::Planar => wrap(q[2] - p[2]).abs(),
            _ => {
                let a = self.base_rotation(p);
                let b = self.base_rotation(q);
                let d = a.coords.dot(&b.coords).abs().min(1.0);
                2.0 * d.acos()
            }
        }
    }

    fn translation_delta(&self, p: &[f64], q: &[f64]) -> f64 {
        let n = if self.kind == RobotKind::Planar { 2 } else { 3 };
        (0..n).map(|i| (q[i] - p[i]).powi(2)).sum::<f64>().sqrt()
    }

    /// For each part, the largest [`sweep_bounds`](Self::sweep_bounds) of any motion
    /// between configurations whose translation lies in `lower..=upper` (the diagonal, a
    /// half turn of the base, every joint across its range); and the same summed over the
    /// parts for each term: translation, base rotation, then each joint.
    pub(crate) fn largest_sweeps(&self, lower: &[f64], upper: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let dt = lower
            .iter()
            .zip(upper)
            .map(|(lo, hi)| (hi - lo).powi(2))
            .sum::<f64>()
            .sqrt();
        let th = std::f64::consts::PI;
        let mut terms = vec![0.0; 2 + self.joints.len()];
        let mut parts = Vec::with_capacity(self.compiled.len());
        for c in &self.compiled {
            let mut m = dt + th * c.reach[0];
            terms[0] += dt;
            terms[1] += th * c.reach[0];
            for (j, joint) in self.joints.iter().enumerate() {
                if c.reach[j + 1] > 0.0 {
                    let t = (joint.upper - joint.lower).abs() * c.reach[j + 1];
                    m += t;
                    terms[2 + j] += t;
                }
            }
            parts.push(m);
        }
        (parts, terms)
    }

    /// For each part, a bound on the distance any of its points travels along the local
    /// planner's path from `p` to `q` (the path is parametrised so that this bound is also
    /// a bound on the point speed per unit of the path parameter).
    pub(crate) fn sweep_bounds(&self, p: &[f64], q: &[f64], out: &mut Vec<f64>) {
        let dt = self.translation_delta(p, q);
        let th = self.rotation_angle(p, q);
        out.clear();
        for c in &self.compiled {
            let mut m = dt + th * c.reach[0];
            for j in 0..self.joints.len() {
                if c.reach[j + 1] > 0.0 {
                    m += (q[6 + j] - p[6 + j]).abs() * c.reach[j + 1];
                }
            }
            out.push(m);
        }
    }

    /// The C-space distance: `sqrt(|dt|^2 + (w0 * angle)^2 + sum_j (wj * dq_j)^2)`, with
    /// `dt` the translation, `angle` the rotation angle between the base orientations
    /// (the short way), `w0` the [`rotation_weight`](Robot::rotation_weight) and `wj` the
    /// largest distance of a point moved by joint `j` from its axis origin.
    ///
    /// ```
    /// use roadmap_monitor::scene::{Part, PartShape, Robot};
    /// let r = Robot::planar(vec![Part::new(PartShape::Box { half_extents: [1.0, 0.0001, 0.0001] })])?;
    /// let d = r.distance(&[0.0, 0.0, 0.0], &[0.0, 0.0, 1.0]);
    /// assert!((d - 1.0).abs() < 1e-3); // one radian at reach 1
    /// assert!((r.distance(&[0.0, 0.0, 3.1], &[0.0, 0.0, -3.1]) - 0.0832).abs() < 1e-3); // the short way
    /// # Ok::<(), roadmap_monitor::SceneError>(())
    /// ```
    pub fn distance(&self, p: &[f64], q: &[f64]) -> f64 {
        let dt = self.translation_delta(p, q);
        let th = self.rotation_angle(p, q) * self.base_weight;
        let mut s = dt * dt + th * th;
        for (j, w) in self.joint_weights.iter().enumerate() {
            let d = (q[6 + j] - p[6 + j]) * w;
            s += d * d;
        }
        s.sqrt()
    }

    /// The configuration at fraction `t` along the straight local path from `p` to `q`:
    /// translation by linear interpolation, the base rotation by spherical linear
    /// interpolation the short way (its rotation vector is written with angle at most pi;
    /// the planar angle is wrapped to [-pi, pi]), joint angles linearly.
    ///
    /// ```
    /// use roadmap_monitor::scene::{Part, PartShape, Robot};
    /// let r = Robot::rigid_body(vec![Part::new(PartShape::Ball { radius: 0.1 })])?;
    /// let mut m = [0.0; 6];
    /// r.interpolate(&[0.0; 6], &[2.0, 0.0, 0.0, 0.0, 0.0, 1.0], 0.5, &mut m);
    /// assert!((m[0] - 1.0).abs() < 1e-12 && (m[5] - 0.5).abs() < 1e-12);
    /// # Ok::<(), roadmap_monitor::SceneError>(())
    /// ```
    pub fn interpolate(&self, p: &[f64], q: &[f64], t: f64, out: &mut [f64]) {
        match self.kind {
            RobotKind::Planar => {
                out[0] = p[0] + t * (q[0] - p[0]);
                out[1] = p[1] + t * (q[1] - p[1]);
                out[2] = wrap(p[2] + t * wrap(q[2] - p[2]));
            }
            _ => {
                for i in 0..3 {
                    out[i] = p[i] + t * (q[i] - p[i]);
                }
                let a = self.base_rotation(p);
                let mut b = self.base_rotation(q);
                if a.coords.dot(&b.coords) < 0.0 {
                    b = UnitQuaternion::new_unchecked(-b.into_inner());
                }
                let r = a.try_slerp(&b, t, 1e-9).unwrap_or(a);
                let v = r.scaled_axis();
                out[3] = v.x;
                out[4] = v.y;
                out[5] = v.z;
                for i in 6..out.len() {
                    out[i] = p[i] + t * (q[i] - p[i]);
                }
            }
        }
    }

    /// A uniformly random configuration (uniform translation in the bounds, uniform
    /// rotation over SO(3) or uniform angle, uniform joint angles in their limits).
    pub(crate) fn sample(
        &self,
        rng: &mut rand_chacha::ChaCha8Rng,
        lower: &[f64],
        upper: &[f64],
        out: &mut [f64],
    ) {
        use rand::RngExt;
        crate::space::uniform_in_bounds(lower, upper, rng, out);
        if self.kind != RobotKind::Planar {
            // Shoemake's uniform unit quaternion.
            let (u1, u2, u3): (f64, f64, f64) = (rng.random(), rng.random(), rng.random());
            let (a, b) = ((1.0 - u1).sqrt(), u1.sqrt());
            let quat = nalgebra::Quaternion::new(
                b * (2.0 * PI * u3).cos(),
                a * (2.0 * PI * u2).sin(),
                a * (2.0 * PI * u2).cos(),
                b * (2.0 * PI * u3).sin(),
            );
            let v = UnitQuaternion::from_quaternion(quat).scaled_axis();
            out[3] = v.x;
            out[4] = v.y;
            out[5] = v.z;
        }
    }

    /// The radius of the largest ball around the origin of the base link that lies in one
    /// part fixed to the base (0 for an origin on a part's surface), or `None` when the
    /// origin lies in no such part. Along the local planner's path
    /// ([`interpolate`](Robot::interpolate)) that origin moves on the straight segment
    /// between the two translations, and the ball, whatever the rotations and joints do,
    /// stays in the body: a capsule of this radius around the segment that meets an
    /// obstacle proves that the motion collides. O(parts).
    pub(crate) fn base_origin_clearance(&self) -> Option<f32> {
        self.compiled
            .iter()
            .filter(|c| c.link == 0)
            .filter_map(|c| {
                let origin = c.local_f32.inverse_transform_point(Vector::ZERO);
                let boundary = c.shape.project_local_point(origin, false);
                (boundary.is_inside || boundary.point == origin)
                    .then(|| (boundary.point - origin).length())
            })
            .reduce(f32::max)
    }

    /// The base origin at `q` (z = 0 for a planar robot), in parry's types.
    pub(crate) fn base_origin(&self, q: &[f64]) -> Vector {
        match self.kind {
            RobotKind::Planar => Vector::new(q[0] as f32, q[1] as f32, 0.0),
            _ => Vector::new(q[0] as f32, q[1] as f32, q[2] as f32),
        }
    }

    /// The half extents of a part when it is a box.
    #[inline]
    pub(crate) fn half_extents(&self, i: usize) -> Option<Vector> {
        self.compiled[i].shape.as_cuboid().map(|c| c.half_extents)
    }

    /// The shape of a compiled part, for rendering and queries.
    pub(crate) fn shape(&self, i: usize) -> &dyn Shape {
        &*self.compiled[i].shape
    }
}
