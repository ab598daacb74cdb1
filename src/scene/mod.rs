//! Robots among real obstacles (feature `scene`): a free-flying rigid body (6 DOF), a
//! rigid body in the plane (3 DOF) and an articulated chain (free base plus revolute
//! joints), among boxes, convex polyhedra and closed triangle meshes, with collision
//! queries by [parry3d](https://docs.rs/parry3d).
//!
//! A [`SceneSpace`] is the configuration space of one robot among obstacles: it
//! implements [`StateSpace`](crate::space::StateSpace) (validity, distance,
//! interpolation, clearance, and [`sample_uniform`](crate::space::StateSpace::sample_uniform)
//! with rotations uniform over SO(3)) and [`Visibility`](crate::Visibility) (a
//! straight-line local planner, [`LocalPlanner::Safe`] or [`LocalPlanner::Discrete`]),
//! and counts every check.
//!
//! Configuration layouts ([`RobotKind`]):
//!
//! | robot | values |
//! |---|---|
//! | `rigid-body` | `[x, y, z, rx, ry, rz]`: position, rotation vector (axis times angle) |
//! | `planar` | `[x, y, theta]` in the plane z = 0 |
//! | `chain` | `[x, y, z, rx, ry, rz, q1, ..., qn]`: base as a rigid body, joint angles |
//!
//! Scene files extend the `boxes` scene file with these `type`s; the
//! format is in `docs/scene-format.md`, and the `catalogue` module reads them.
//! [`builtin`] gives the scenes modeled on the paper: `hook`, `maze`, `serial-walls` and
//! their planar analogues `hook-2d`, `maze-2d`, `serial-walls-2d`, each with a start, a
//! goal and a hand-made free path between them.
//!
//! Collision queries: boxes and convex obstacles sit in one parry `Compound` (guarded:
//! parry panics on an empty one); closed meshes are kept apart with pseudo-normals, and a
//! part whose inner point lies inside a mesh collides (parry alone treats meshes as
//! hollow). Box parts against box obstacles take a 15-axis separating-axis test with
//! early exit; distances (clearance, safe planner) use GJK on each pair, not parry's
//! cuboid-cuboid distance, which overestimated (see `LocalPlanner::Safe`). parry's
//! nonlinear shape casts are not used: they are not conservative.
//!
//! `benches/bench_scene.rs` measures the speed on `hook`, `examples/prm_probe.rs` how far
//! a basic PRM gets in each built-in scene.
//!
//! ```
//! use roadmap_monitor::scene;
//! use roadmap_monitor::space::StateSpace;
//! use roadmap_monitor::Visibility;
//!
//! let hook = scene::builtin("hook").unwrap();
//! let space = hook.space();
//! assert_eq!(space.state_dimension(), 6);
//! assert!(space.is_valid(hook.start().unwrap()));
//! // The hand-made path is free, waypoint by waypoint, for the safe local planner.
//! assert!(hook.waypoints().windows(2).all(|w| space.visible(&w[0], &w[1])));
//! // But the straight line from start to goal goes through the walls.
//! assert!(!space.visible(hook.start().unwrap(), hook.goal().unwrap()));
//! ```

mod builtin;
mod file;
mod geometry;
pub mod render;
mod robot;
mod space;

pub use file::MAX_MOTION_STEPS;
pub use geometry::Obstacle;
pub use robot::{Joint, PLANAR_HALF_THICKNESS, Part, PartShape, Robot, RobotKind};
pub use space::{Counts, LocalPlanner, SceneSpace};

use crate::space::LoadSceneError;
use std::sync::Arc;

/// A robot scene: its space, with the start, goal and known free path when the file
/// gives them.
///
/// ```
/// let s = roadmap_monitor::scene::builtin("serial-walls").unwrap();
/// assert_eq!(s.start().unwrap().len(), 7);
/// assert!(s.waypoints().len() >= 2);
/// ```
#[derive(Clone, Debug)]
pub struct Scene {
    pub(crate) name: String,
    pub(crate) description: String,
    pub(crate) space: Arc<SceneSpace>,
    pub(crate) start: Option<Vec<f64>>,
    pub(crate) goal: Option<Vec<f64>>,
    pub(crate) waypoints: Vec<Vec<f64>>,
    pub(crate) resolution: f64,
    pub(crate) tolerance: f64,
}

impl Scene {
    /// The built-in name or the file path.
    ///
    /// ```
    /// assert_eq!(roadmap_monitor::scene::builtin("maze").unwrap().name(), "maze");
    /// ```
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The file's `description`, or empty.
    ///
    /// ```
    /// assert!(roadmap_monitor::scene::builtin("maze").unwrap().description().contains("dead ends"));
    /// ```
    pub fn description(&self) -> &str {
        &self.description
    }

    /// The configuration space.
    ///
    /// ```
    /// use roadmap_monitor::space::StateSpace;
    /// assert_eq!(roadmap_monitor::scene::builtin("maze-2d").unwrap().space().state_dimension(), 3);
    /// ```
    pub fn space(&self) -> &Arc<SceneSpace> {
        &self.space
    }

    /// The start configuration: the file's `start`, else its first waypoint.
    ///
    /// ```
    /// assert!(roadmap_monitor::scene::builtin("hook").unwrap().start().is_some());
    /// ```
    pub fn start(&self) -> Option<&[f64]> {
        self.start.as_deref()
    }

    /// The goal configuration: the file's `goal`, else its last waypoint.
    ///
    /// ```
    /// assert!(roadmap_monitor::scene::builtin("hook").unwrap().goal().is_some());
    /// ```
    pub fn goal(&self) -> Option<&[f64]> {
        self.goal.as_deref()
    }

    /// A path known to be free, as waypoints joined by straight motions (may be empty).
    ///
    /// ```
    /// let s = roadmap_monitor::scene::builtin("hook-2d").unwrap();
    /// assert_eq!(s.waypoints().first().map(|w| w.as_slice()), s.start());
    /// ```
    pub fn waypoints(&self) -> &[Vec<f64>] {
        &self.waypoints
    }

    /// The discrete planner's resolution (the file's `resolution`, or its default).
    ///
    /// ```
    /// assert_eq!(roadmap_monitor::scene::builtin("hook").unwrap().resolution(), 0.02);
    /// ```
    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    /// The safe planner's tolerance (the file's `tolerance`, or its default).
    ///
    /// ```
    /// assert_eq!(roadmap_monitor::scene::builtin("hook").unwrap().tolerance(), 0.001);
    /// ```
    pub fn tolerance(&self) -> f64 {
        self.tolerance
    }

    /// The discrete local planner at this scene's resolution.
    ///
    /// ```
    /// use roadmap_monitor::scene::LocalPlanner;
    /// let s = roadmap_monitor::scene::builtin("hook").unwrap();
    /// assert_eq!(s.discrete(), LocalPlanner::Discrete { resolution: 0.02 });
    /// ```
    pub fn discrete(&self) -> LocalPlanner {
        LocalPlanner::Discrete {
            resolution: self.resolution,
        }
    }

    /// The safe local planner at this scene's tolerance.
    ///
    /// ```
    /// use roadmap_monitor::scene::LocalPlanner;
    /// let s = roadmap_monitor::scene::builtin("hook").unwrap();
    /// assert_eq!(s.safe(), LocalPlanner::Safe { tolerance: 0.001 });
    /// ```
    pub fn safe(&self) -> LocalPlanner {
        LocalPlanner::Safe {
            tolerance: self.tolerance,
        }
    }
}

/// The names of the built-in robot scenes (the whole list, with the boxes scenes, is
/// `catalogue::builtin_scene_names`).
///
/// ```
/// assert!(roadmap_monitor::scene::builtin_names().contains(&"serial-walls-2d"));
/// ```
pub fn builtin_names() -> Vec<&'static str> {
    builtin::NAMES.to_vec()
}

/// The scene-file JSON text of a built-in robot scene, or `None`.
///
/// ```
/// assert!(roadmap_monitor::scene::builtin_json("hook").unwrap().contains("rigid-body"));
/// ```
pub fn builtin_json(name: &str) -> Option<String> {
    builtin::json(name).map(|v| serde_json::to_string_pretty(&v).expect("JSON serializes"))
}

/// A built-in robot scene by name, or `None` (any scene, boxes too:
/// `catalogue::load_scene`).
///
/// ```
/// let s = roadmap_monitor::scene::builtin("hook").unwrap();
/// assert_eq!(s.space().robot().kind(), roadmap_monitor::scene::RobotKind::RigidBody);
/// assert!(roadmap_monitor::scene::builtin("boxes-2d").is_none()); // not a robot scene
/// ```
pub fn builtin(name: &str) -> Option<Scene> {
    let value = builtin::json(name)?;
    Some(file::parse_value(name, value).expect("the built-in scenes are valid"))
}

/// Parses the JSON text of a robot scene (`type` `rigid-body`, `planar` or `chain`);
/// `source` names it in errors. A scene of any type, from a name or a file:
/// `catalogue::load_scene`.
///
/// # Errors
///
/// [`LoadSceneError`] naming the field and what is wrong.
///
/// ```
/// let text = r#"{"type": "planar", "lower": [0, 0], "upper": [1, 1],
///   "robot": {"parts": [{"shape": "ball", "radius": 0.1}]},
///   "obstacles": [{"shape": "box", "lower": [0.4, 0.4], "upper": [0.6, 0.6]}]}"#;
/// let s = roadmap_monitor::scene::parse("inline", text)?;
/// assert_eq!(s.space().obstacles().len(), 1);
/// let bad = text.replace("\"radius\": 0.1", "\"radius\": -1");
/// let err = roadmap_monitor::scene::parse("inline", &bad).unwrap_err();
/// assert!(err.to_string().contains("robot.parts[0].radius"), "{err}");
/// # Ok::<(), roadmap_monitor::space::LoadSceneError>(())
/// ```
pub fn parse(source: &str, text: &str) -> Result<Scene, LoadSceneError> {
    let value: serde_json::Value = serde_json::from_str(text).map_err(|e| LoadSceneError {
        source: source.to_string(),
        message: format!("malformed JSON: {e}"),
    })?;
    file::parse_value(source, value)
}

pub(crate) use file::{TYPES, parse_value};
