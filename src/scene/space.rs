//! The validity checker and straight-line local planners of a robot among obstacles.

use super::geometry::{Obstacle, World};
use super::robot::Robot;
use crate::error::SceneError;
use crate::space::StateSpace;
use crate::visibility::Visibility;
use parry3d::math::{Pose, Vector};
use rand_chacha::ChaCha8Rng;
use std::cell::RefCell;
use std::sync::atomic::{AtomicU64, Ordering};

/// How a straight-line motion is checked.
///
/// ```
/// use roadmap_monitor::scene::LocalPlanner;
/// assert_eq!(LocalPlanner::Discrete { resolution: 0.02 }.name(), "discrete");
/// ```
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LocalPlanner {
    /// Check configurations spaced so that no point of the robot moves more than
    /// `resolution` (scene length units) between two checks; the displacement is bounded
    /// from the translation, the rotation angle times each part's reach from the base
    /// origin, and each joint's angle change times the part's reach from that joint.
    /// Checks run in bisection order (midpoint first), so that colliding edges stop early.
    /// It can miss an obstacle thinner than the resolution, or a corner clipped between
    /// two checks.
    Discrete {
        /// Largest displacement of any robot point between two checks.
        resolution: f64,
    },
    /// Conservative advancement: at each step, the distance `d` from every part to the
    /// obstacles (GJK on each part-obstacle pair near it: parry's dispatcher takes box-box
    /// distances from the best separating axis, which overestimated, 0.20 for boxes 0.015
    /// apart, and let an earlier version step over a collision) and a bound `m` on how far that part's points
    /// travel over the whole motion give a stretch `(d - tolerance / 2) / m` of the path
    /// parameter over which that part cannot touch anything; the motion advances by the
    /// shortest such stretch. A part closer than `tolerance` to an obstacle counts as a
    /// collision. It cannot miss a collision (up to the f32 rounding of parry, which the
    /// margin of `tolerance / 2` covers), and it may reject motions that pass closer than
    /// `tolerance` to an obstacle.
    Safe {
        /// Closest approach accepted (scene length units).
        tolerance: f64,
    },
}

/// The smallest `resolution` or `tolerance` accepted, as a fraction of the scene's scale
/// (the largest extent of the translation bounds or the robot's reach): finer settings are
/// lost to f32 rounding in parry (a tolerance of 1e-50 is 0) or make each motion take
/// millions of steps.
pub const MIN_STEP_FRACTION: f64 = 1e-5;

/// The scene's scale for [`MIN_STEP_FRACTION`]: the largest extent of the translation bounds
/// or the robot's largest reach from its base.
pub(crate) fn scene_scale(robot: &Robot, lower: &[f64], upper: &[f64]) -> f64 {
    lower
        .iter()
        .zip(upper)
        .map(|(lo, hi)| hi - lo)
        .fold(robot.rotation_weight(), f64::max)
}

/// Checks a planner parameter (`resolution` or `tolerance`, named `name`) against the
/// scene's scale.
pub(crate) fn check_step(name: &str, value: f64, scale: f64) -> Result<(), SceneError> {
    if !(value > 0.0 && value.is_finite()) {
        return Err(SceneError::new(name, "must be positive and finite"));
    }
    let least = (scale * MIN_STEP_FRACTION).max(f32::MIN_POSITIVE as f64);
    if value < least {
        return Err(SceneError::new(
            name,
            format!(
                "{value:e} is too fine for a scene of scale {scale}: at least {least:e} \
                 ({MIN_STEP_FRACTION:e} of the largest extent or reach)"
            ),
        ));
    }
    Ok(())
}

impl LocalPlanner {
    /// `"discrete"` or `"safe"`, as in scene files.
    ///
    /// ```
    /// use roadmap_monitor::scene::LocalPlanner;
    /// assert_eq!(LocalPlanner::Safe { tolerance: 1e-3 }.name(), "safe");
    /// ```
    pub fn name(&self) -> &'static str {
        match self {
            LocalPlanner::Discrete { .. } => "discrete",
            LocalPlanner::Safe { .. } => "safe",
        }
    }
}

/// The counts of collision work done by a [`SceneSpace`] (the paper's #CD column is
/// [`collision_checks`](Counts::collision_checks)).
///
/// ```
/// use roadmap_monitor::scene::Counts;
/// let c = Counts { validity_checks: 3, distance_checks: 2, edge_checks: 1 };
/// assert_eq!(c.collision_checks(), 5);
/// ```
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counts {
    /// Configurations tested for collision (each [`StateSpace::is_valid`] call and each
    /// configuration tested inside a discrete or safe edge check).
    pub validity_checks: u64,
    /// Configurations whose distance to the obstacles was computed (each
    /// [`StateSpace::clearance`] call and each step of a safe edge check).
    pub distance_checks: u64,
    /// Straight-line motions checked ([`Visibility::visible`] and the `edge_*` methods).
    pub edge_checks: u64,
}

impl Counts {
    /// All collision queries: validity plus distance checks.
    ///
    /// ```
    /// assert_eq!(roadmap_monitor::scene::Counts::default().collision_checks(), 0);
    /// ```
    pub fn collision_checks(&self) -> u64 {
        self.validity_checks + self.distance_checks
    }
}

#[derive(Default)]
struct Scratch {
    links: Vec<Pose>,
    poses: Vec<(Pose, Vector)>,
    bounds: Vec<f64>,
    q: Vec<f64>,
    safe_until: Vec<f64>,
}

thread_local! {
    static SCRATCH: RefCell<Scratch> = RefCell::new(Scratch::default());
}

/// A robot among obstacles: the configuration space of a scene, with a validity
/// checker, a straight-line local planner (its [`Visibility`]), the C-space distance of
/// [`Robot::distance`], interpolation ([`Robot::interpolate`]), clearance and uniform
/// sampling. Thread-safe; every query is counted ([`counts`](SceneSpace::counts)).
///
/// ```
/// use roadmap_monitor::scene::{LocalPlanner, Obstacle, Part, PartShape, Robot, SceneSpace};
/// use roadmap_monitor::{space::StateSpace, Visibility};
///
/// let robot = Robot::rigid_body(vec![Part::new(PartShape::Ball { radius: 0.1 })])?;
/// let wall = Obstacle::Box { lower: [0.45, -1.0, -1.0], upper: [0.55, 2.0, 2.0] };
/// let space = SceneSpace::new(robot, vec![wall], [0.0; 3], [1.0; 3], LocalPlanner::Safe { tolerance: 1e-3 })?;
/// let a = [0.2, 0.5, 0.5, 0.0, 0.0, 0.0];
/// let b = [0.8, 0.5, 0.5, 0.0, 0.0, 0.0];
/// assert!(space.is_valid(&a) && space.is_valid(&b));
/// assert!(!space.visible(&a, &b)); // the wall is in the way
/// assert_eq!(space.counts().edge_checks, 1);
/// # Ok::<(), roadmap_monitor::SceneError>(())
/// ```
pub struct SceneSpace {
    robot: Robot,
    world: World,
    translation_lower: Vec<f64>,
    translation_upper: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    planner: LocalPlanner,
    /// The radius of a ball around the base origin inside the robot's body, when the
    /// origin lies in it: its straight path can prove a collision
    /// ([`reference_path_blocked`](SceneSpace::reference_path_blocked)).
    reference_radius: Option<f32>,
    validity: AtomicU64,
    distance: AtomicU64,
    edges: AtomicU64,
}

impl std::fmt::Debug for SceneSpace {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SceneSpace")
            .field("robot", &self.robot)
            .field("obstacles", &self.world.obstacles.len())
            .field("lower", &self.lower)
            .field("upper", &self.upper)
            .field("planner", &self.planner)
            .finish()
    }
}

impl SceneSpace {
    /// A space from a robot, obstacles, the bounds of the robot's translation (3 values
    /// each; 2 for a planar robot) and the local planner used by
    /// [`visible`](Visibility::visible).
    ///
    /// # Errors
    ///
    /// [`SceneError`] naming `lower`, `upper`, `obstacles[i]` or the planner's parameter.
    ///
    /// ```
    /// use roadmap_monitor::scene::{LocalPlanner, Part, PartShape, Robot, SceneSpace};
    /// let robot = Robot::planar(vec![Part::new(PartShape::Ball { radius: 0.1 })])?;
    /// let err = SceneSpace::new(robot, vec![], [0.0, 0.0], [1.0], LocalPlanner::Discrete { resolution: 0.01 }).unwrap_err();
    /// assert_eq!(err.field(), "upper");
    /// # Ok::<(), roadmap_monitor::SceneError>(())
    /// ```
    pub fn new(
        robot: Robot,
        obstacles: Vec<Obstacle>,
        lower: impl Into<Vec<f64>>,
        upper: impl Into<Vec<f64>>,
        planner: LocalPlanner,
    ) -> Result<SceneSpace, SceneError> {
        let (lower, upper) = (lower.into(), upper.into());
        let n = if robot.kind() == super::RobotKind::Planar {
            2
        } else {
            3
        };
        for (name, v) in [("lower", &lower), ("upper", &upper)] {
            if v.len() != n {
                return Err(SceneError::new(
                    name,
                    format!(
                        "has {} values, a {} robot needs {n}",
                        v.len(),
                        robot.kind().name()
                    ),
                ));
            }
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return Err(SceneError::new(format!("{name}[{i}]"), "is not finite"));
            }
        }
        if let Some(i) = (0..n).find(|&i| lower[i] > upper[i]) {
            return Err(SceneError::new(
                format!("lower[{i}]"),
                "exceeds the upper bound",
            ));
        }
        let scale = scene_scale(&robot, &lower, &upper);
        match planner {
            LocalPlanner::Discrete { resolution } => check_step("resolution", resolution, scale)?,
            LocalPlanner::Safe { tolerance } => check_step("tolerance", tolerance, scale)?,
        }
        let world = World::new(obstacles)
            .map_err(|(i, m)| SceneError::new(format!("obstacles[{i}]"), m))?;
        let (lo, hi) = robot.bounds(&lower, &upper);
        // Sampling draws in upper - lower on every axis (joints too): it must not overflow.
        let angles = lo.len() - n - robot.joints().len();
        if let Some(i) = (0..lo.len()).find(|&i| !(hi[i] - lo[i]).is_finite()) {
            let field = match i.checked_sub(n + angles) {
                Some(j) => format!("robot.joints[{j}].upper"),
                None => format!("upper[{i}]"),
            };
            return Err(SceneError::new(
                field,
                "upper - lower overflows (the extent must be a finite number)",
            ));
        }
        Ok(SceneSpace {
            reference_radius: robot.base_origin_clearance(),
            robot,
            world,
            translation_lower: lower,
            translation_upper: upper,
            lower: lo,
            upper: hi,
            planner,
            validity: AtomicU64::new(0),
            distance: AtomicU64::new(0),
            edges: AtomicU64::new(0),
        })
    }

    /// The robot.
    ///
    /// ```
    /// let s = roadmap_monitor::scene::builtin("hook-2d").unwrap();
    /// assert_eq!(s.space().robot().dimension(), 3);
    /// ```
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// The obstacles.
    ///
    /// ```
    /// let s = roadmap_monitor::scene::builtin("hook").unwrap();
    /// assert!(!s.space().obstacles().is_empty());
    /// ```
    pub fn obstacles(&self) -> &[Obstacle] {
        &self.world.obstacles
    }

    /// The bounds of the robot's translation, as (lower, upper).
    ///
    /// ```
    /// let s = roadmap_monitor::scene::builtin("hook-2d").unwrap();
    /// assert_eq!(s.space().translation_bounds().0.len(), 2);
    /// ```
    pub fn translation_bounds(&self) -> (&[f64], &[f64]) {
        (&self.translation_lower, &self.translation_upper)
    }

    /// The local planner used by [`visible`](Visibility::visible).
    ///
    /// ```
    /// let s = roadmap_monitor::scene::builtin("hook").unwrap();
    /// assert_eq!(s.space().planner().name(), "safe");
    /// ```
    pub fn planner(&self) -> LocalPlanner {
        self.planner
    }

    /// The same space with another local planner (the counters start at zero).
    ///
    /// # Errors
    ///
    /// [`SceneError`] naming `resolution` or `tolerance` when it is not positive.
    ///
    /// ```
    /// use roadmap_monitor::scene::LocalPlanner;
    /// let s = roadmap_monitor::scene::builtin("hook").unwrap();
    /// let d = s.space().with_planner(LocalPlanner::Discrete { resolution: 0.01 })?;
    /// assert_eq!(d.planner().name(), "discrete");
    /// # Ok::<(), roadmap_monitor::SceneError>(())
    /// ```
    pub fn with_planner(&self, planner: LocalPlanner) -> Result<SceneSpace, SceneError> {
        let robot = Robot::clone_from(&self.robot)?;
        SceneSpace::new(
            robot,
            self.world.obstacles.clone(),
            self.translation_lower.clone(),
            self.translation_upper.clone(),
            planner,
        )
    }

    /// The counts so far.
    ///
    /// ```
    /// use roadmap_monitor::space::StateSpace;
    /// let s = roadmap_monitor::scene::builtin("hook-2d").unwrap();
    /// s.space().is_valid(s.start().unwrap());
    /// assert_eq!(s.space().counts().validity_checks, 1);
    /// ```
    pub fn counts(&self) -> Counts {
        Counts {
            validity_checks: self.validity.load(Ordering::Relaxed),
            distance_checks: self.distance.load(Ordering::Relaxed),
            edge_checks: self.edges.load(Ordering::Relaxed),
        }
    }

    /// Sets every count back to zero.
    ///
    /// ```
    /// use roadmap_monitor::space::StateSpace;
    /// let s = roadmap_monitor::scene::builtin("hook-2d").unwrap();
    /// s.space().is_valid(s.start().unwrap());
    /// s.space().reset_counts();
    /// assert_eq!(s.space().counts().validity_checks, 0);
    /// ```
    pub fn reset_counts(&self) {
        self.validity.store(0, Ordering::Relaxed);
        self.distance.store(0, Ordering::Relaxed);
        self.edges.store(0, Ordering::Relaxed);
    }

    fn in_bounds(&self, q: &[f64]) -> bool {
        q.len() == self.lower.len()
            && q.iter()
                .zip(self.lower.iter().zip(&self.upper))
                .all(|(x, (lo, hi))| lo <= x && x <= hi)
    }

    /// Collision test of one configuration, not counted.
    fn hits(&self, s: &mut Scratch, q: &[f64]) -> bool {
        let Scratch { links, poses, .. } = s;
        self.robot.part_poses(q, links, poses);
        poses.iter().enumerate().any(|(i, (pose, inner))| {
            self.world.intersects(
                pose,
                self.robot.shape(i),
                *inner,
                self.robot.half_extents(i),
            )
        })
    }

    /// Whether the robot at `q` meets an obstacle (bounds are not checked). Counted as a
    /// validity check.
    ///
    /// ```
    /// let s = roadmap_monitor::scene::builtin("maze-2d").unwrap();
    /// assert!(!s.space().collides(s.start().unwrap()));
    /// ```
    pub fn collides(&self, q: &[f64]) -> bool {
        self.validity.fetch_add(1, Ordering::Relaxed);
        SCRATCH.with(|s| self.hits(&mut s.borrow_mut(), q))
    }

    /// Checks the straight motion from `p` to `q` with the discrete planner at
    /// `resolution` (see [`LocalPlanner::Discrete`]); both ends must be valid. Symmetric:
    /// the motion is always checked from the lexicographically smaller end. Counted as
    /// one edge check and one validity check per configuration tested.
    ///
    /// ```
    /// let s = roadmap_monitor::scene::builtin("hook-2d").unwrap();
    /// let w = s.waypoints();
    /// assert!(s.space().edge_discrete(&w[0], &w[1], 0.01));
    /// ```
    pub fn edge_discrete(&self, p: &[f64], q: &[f64], resolution: f64) -> bool {
        self.edges.fetch_add(1, Ordering::Relaxed);
        let (p, q) = canonical(p, q);
        if !(self.in_bounds(p) && self.in_bounds(q)) {
            return false;
        }
        SCRATCH.with(|s| {
            let s = &mut *s.borrow_mut();
            let mut checks = 2u64;
            let ok = 'check: {
                if self.hits(s, p) || self.hits(s, q) {
                    break 'check false;
                }
                self.robot.sweep_bounds(p, q, &mut s.bounds);
                let m = s.bounds.iter().cloned().fold(0.0, f64::max);
                let n = (m / resolution).ceil().max(1.0);
                if n > 1e9 {
                    break 'check false;
                }
                let n = n as u64;
                let mut qt = std::mem::take(&mut s.q);
                qt.resize(p.len(), 0.0);
                let mut step = n.next_power_of_two();
                let mut ok = true;
                'outer: while step > 1 {
                    let half = step / 2;
                    let mut i = half;
                    while i < n {
                        self.robot.interpolate(p, q, i as f64 / n as f64, &mut qt);
                        checks += 1;
                        if self.hits(s, &qt) {
                            ok = false;
                            break 'outer;
                        }
                        i += step;
                    }
                    step = half;
                }
                s.q = qt;
                ok
            };
            self.validity.fetch_add(checks, Ordering::Relaxed);
            ok
        })
    }

    /// Checks the straight motion from `p` to `q` by conservative advancement with
    /// `tolerance` (see [`LocalPlanner::Safe`]); both ends must be valid. Symmetric: the
    /// motion is always advanced from the lexicographically smaller end. Counted as one
    /// edge check, two validity checks (the ends) and one distance check per step.
    ///
    /// ```
    /// let s = roadmap_monitor::scene::builtin("hook-2d").unwrap();
    /// let w = s.waypoints();
    /// assert!(s.space().edge_safe(&w[0], &w[1], 1e-3));
    /// ```
    pub fn edge_safe(&self, p: &[f64], q: &[f64], tolerance: f64) -> bool {
        self.edges.fetch_add(1, Ordering::Relaxed);
        let (p, q) = canonical(p, q);
        if !(self.in_bounds(p) && self.in_bounds(q)) {
            return false;
        }
        SCRATCH.with(|s| {
            let s = &mut *s.borrow_mut();
            self.validity.fetch_add(2, Ordering::Relaxed);
            if self.hits(s, p) || self.hits(s, q) {
                return false;
            }
            self.robot.sweep_bounds(p, q, &mut s.bounds);
            let parts = s.bounds.len();
            let mut safe_until = std::mem::take(&mut s.safe_until);
            safe_until.clear();
            safe_until.resize(parts, 0.0);
            let mut qt = std::mem::take(&mut s.q);
            qt.resize(p.len(), 0.0);
            let tol = tolerance as f32;
            // Each evaluation of part i moves its next evaluation on by at least
            // tol / (2 m_i), and each step evaluates a part: so a motion needs at most
            // sum_i (2 m_i / tol + 1) steps. Twice that guards against rounding; the hard cap
            // stops a tolerance below f32 precision (never one a scene accepts).
            let bound: f64 = s
                .bounds
                .iter()
                .map(|&m| {
                    if m > 0.0 {
                        2.0 * m / tol as f64 + 1.0
                    } else {
                        1.0
                    }
                })
                .sum();
            let limit = (2.0 * bound + 16.0).min(1e9);
            let mut t = 0.0f64;
            let mut steps = 0u64;
            let ok = loop {
                if t >= 1.0 {
                    break true;
                }
                if steps as f64 > limit {
                    break false;
                }
                steps += 1;
                self.robot.interpolate(p, q, t, &mut qt);
                self.robot.part_poses(&qt, &mut s.links, &mut s.poses);
                let mut hit = false;
                for (i, safe) in safe_until.iter_mut().enumerate().take(parts) {
                    if *safe > t {
                        continue;
                    }
                    let (pose, inner) = &s.poses[i];
                    let d = self.world.distance(pose, self.robot.shape(i), *inner);
                    if d < tol {
                        hit = true;
                        break;
                    }
                    let m = s.bounds[i];
                    *safe = if m <= 0.0 {
                        f64::INFINITY
                    } else {
                        t + (d - tol / 2.0) as f64 / m
                    };
                }
                if hit {
                    break false;
                }
                t = safe_until.iter().cloned().fold(f64::INFINITY, f64::min);
            };
            self.distance.fetch_add(steps, Ordering::Relaxed);
            s.q = qt;
            s.safe_until = safe_until;
            ok
        })
    }

    /// A cheap proof that the safe local planner refuses the motion from `p` to `q`. The
    /// origin of the robot's base, when it lies in a part fixed to the base, moves on a
    /// straight segment along the motion ([`Robot::interpolate`] interpolates the
    /// translation linearly), carrying with it the largest ball around it that fits in
    /// that part, whatever the rotation does. So if the segment meets an obstacle (a ray
    /// cast against the obstacles' trees), or the capsule that ball sweeps does (GJK
    /// against the obstacles near it), a part of the robot touches an obstacle at some
    /// point of the motion, which [`edge_safe`](Self::edge_safe) never passes: it refuses
    /// any part closer than its tolerance, and between its steps no part comes closer
    /// than half of it.
    ///
    /// `true` only where [`edge_safe`](Self::edge_safe) answers `false`; `false` means
    /// "no proof" (always for a robot whose base origin is outside its body). Not
    /// counted. Cost: one ray cast, O(log obstacles), and one capsule test, against the
    /// tens to thousands of distance queries of a swept check.
    ///
    /// ```
    /// use roadmap_monitor::scene::builtin;
    /// let s = builtin("hook-2d").unwrap();
    /// let (left, right) = ([1.2, 2.0, 0.0], [7.8, 2.0, 0.0]); // two rooms apart
    /// assert!(s.space().reference_path_blocked(&left, &right));
    /// assert!(!s.space().edge_safe(&left, &right, 1e-3));
    /// ```
    pub fn reference_path_blocked(&self, p: &[f64], q: &[f64]) -> bool {
        let Some(radius) = self.reference_radius else {
            return false;
        };
        let (a, b) = (self.robot.base_origin(p), self.robot.base_origin(q));
        self.world.segment_meets(a, b) || (radius > 0.0 && self.world.capsule_meets(a, b, radius))
    }

    /// A second cheap proof that the safe local planner refuses the motion from `p` to
    /// `q`: the robot meets an obstacle at one of the configurations the motion passes
    /// through at `t = k / 16`, `k = 1..16`, tested in bisection order (`1/2`, `1/4`,
    /// `3/4`, `1/8`, ...) and stopping at the first that collides. The configurations are
    /// those [`edge_safe`](Self::edge_safe) interpolates (from the same end), and it never
    /// passes a configuration where a part touches an obstacle: that part is closer than
    /// the tolerance there, and between its steps no part comes closer than half of it.
    ///
    /// `true` only where [`edge_safe`](Self::edge_safe) answers `false`; `false` means "no
    /// proof". Counted as one validity check per configuration tested. Cost: at most 15
    /// collision tests, usually one or two for a motion that crosses a wall, against the
    /// tens to thousands of distance queries of a swept check.
    ///
    /// ```
    /// use roadmap_monitor::scene::builtin;
    /// let s = builtin("hook-2d").unwrap();
    /// let (left, right) = ([1.2, 2.0, 0.0], [7.8, 2.0, 0.0]); // two rooms apart
    /// assert!(s.space().sampled_motion_collides(&left, &right));
    /// assert!(!s.space().edge_safe(&left, &right, 1e-3));
    /// ```
    pub fn sampled_motion_collides(&self, p: &[f64], q: &[f64]) -> bool {
        const LEVELS: u32 = 4;
        let (p, q) = canonical(p, q);
        SCRATCH.with(|s| {
            let s = &mut *s.borrow_mut();
            let mut qt = std::mem::take(&mut s.q);
            qt.resize(p.len(), 0.0);
            let mut checks = 0u64;
            let hit = (1..=LEVELS).any(|level| {
                let n = 1u32 << level;
                (1..n).step_by(2).any(|k| {
                    self.robot
                        .interpolate(p, q, f64::from(k) / f64::from(n), &mut qt);
                    checks += 1;
                    self.hits(s, &qt)
                })
            });
            self.validity.fetch_add(checks, Ordering::Relaxed);
            s.q = qt;
            hit
        })
    }

    /// Checks the straight motion from `p` to `q` with `planner`.
    ///
    /// ```
    /// use roadmap_monitor::scene::LocalPlanner;
    /// let s = roadmap_monitor::scene::builtin("maze-2d").unwrap();
    /// let w = s.waypoints();
    /// assert!(s.space().edge(&w[0], &w[1], LocalPlanner::Safe { tolerance: 1e-3 }));
    /// ```
    pub fn edge(&self, p: &[f64], q: &[f64], planner: LocalPlanner) -> bool {
        match planner {
            LocalPlanner::Discrete { resolution } => self.edge_discrete(p, q, resolution),
            LocalPlanner::Safe { tolerance } => self.edge_safe(p, q, tolerance),
        }
    }
}

impl Robot {
    /// A copy of a robot, rebuilt from its parts and joints.
    fn clone_from(r: &Robot) -> Result<Robot, SceneError> {
        match r.kind() {
            super::RobotKind::RigidBody => Robot::rigid_body(r.parts().to_vec()),
            super::RobotKind::Planar => Robot::planar(r.parts().to_vec()),
            super::RobotKind::Chain => Robot::chain(r.parts().to_vec(), r.joints().to_vec()),
        }
    }
}

/// The two ends in a fixed order (lexicographic), so that an edge check gives the same
/// answer both ways round, as visibility must be (symmetric), whatever the rounding along the path.
fn canonical<'a>(p: &'a [f64], q: &'a [f64]) -> (&'a [f64], &'a [f64]) {
    match p.partial_cmp(q) {
        Some(std::cmp::Ordering::Greater) => (q, p),
        _ => (p, q),
    }
}

impl Visibility for SceneSpace {
    fn visible(&self, p: &[f64], q: &[f64]) -> bool {
        self.edge(p, q, self.planner)
    }
    /// The monitor's questions: for the safe planner, a motion that one of the two cheap
    /// proofs refuses ([`reference_path_blocked`](SceneSpace::reference_path_blocked), a
    /// ray cast, then [`sampled_motion_collides`](SceneSpace::sampled_motion_collides), a
    /// few collision tests) is answered `false` (counted as an edge check, without the
    /// distance checks it spares); everything else as [`visible`](Visibility::visible).
    fn visible_inside(&self, p: &[f64], q: &[f64]) -> bool {
        if matches!(self.planner, LocalPlanner::Safe { .. })
            && (self.reference_path_blocked(p, q) || self.sampled_motion_collides(p, q))
        {
            self.edges.fetch_add(1, Ordering::Relaxed);
            return false;
        }
        self.visible(p, q)
    }
    fn contains(&self, q: &[f64]) -> bool {
        self.in_bounds(q)
    }
    fn dimension(&self) -> Option<usize> {
        Some(self.lower.len())
    }
}

impl StateSpace for SceneSpace {
    fn lower(&self) -> &[f64] {
        &self.lower
    }
    fn upper(&self) -> &[f64] {
        &self.upper
    }
    fn is_valid(&self, q: &[f64]) -> bool {
        self.validity.fetch_add(1, Ordering::Relaxed);
        self.in_bounds(q) && SCRATCH.with(|s| !self.hits(&mut s.borrow_mut(), q))
    }
    fn distance(&self, p: &[f64], q: &[f64]) -> f64 {
        self.robot.distance(p, q)
    }
    fn interpolate(&self, p: &[f64], q: &[f64], t: f64, out: &mut [f64]) {
        self.robot.interpolate(p, q, t, out)
    }
    fn clearance(&self, q: &[f64]) -> Option<f64> {
        self.distance.fetch_add(1, Ordering::Relaxed);
        SCRATCH.with(|s| {
            let s = &mut *s.borrow_mut();
            self.robot.part_poses(q, &mut s.links, &mut s.poses);
            let mut best = f32::MAX;
            for (i, (pose, inner)) in s.poses.iter().enumerate() {
                best = best.min(
                    self.world
                        .signed_distance(pose, self.robot.shape(i), *inner),
                );
            }
            Some(best as f64)
        })
    }
    /// Translations and joint angles uniform in the bounds, the rotation uniform over
    /// SO(3) (a planar robot's angle uniform in its bounds).
    fn sample_uniform(&self, rng: &mut ChaCha8Rng, out: &mut [f64]) {
        self.robot.sample(rng, &self.lower, &self.upper, out);
    }
}
