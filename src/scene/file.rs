//! Scene files of the robot types (`rigid-body`, `planar`, `chain`); see
//! `docs/scene-format.md`.

use super::Scene;
use super::geometry::Obstacle;
use super::robot::{Joint, PLANAR_HALF_THICKNESS, Part, PartShape, Robot, RobotKind};
use super::space::{LocalPlanner, SceneSpace};
use crate::space::{LoadSceneError, StateSpace};
use serde::Deserialize;
use serde::de::DeserializeOwned;
use serde_json::Value;
use std::sync::Arc;

/// The `type`s of robot scenes.
pub(crate) const TYPES: [&str; 3] = ["rigid-body", "planar", "chain"];

/// Half-height of the slab over which planar obstacles are extruded.
const PLANAR_SLAB: f64 = 1.0;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SceneFile {
    #[serde(rename = "type")]
    _kind: String,
    #[serde(default)]
    description: Option<String>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    robot: Value,
    #[serde(default)]
    obstacles: Vec<Value>,
    #[serde(default)]
    local_planner: Option<String>,
    #[serde(default)]
    resolution: Option<f64>,
    #[serde(default)]
    tolerance: Option<f64>,
    #[serde(default)]
    start: Option<Vec<f64>>,
    #[serde(default)]
    goal: Option<Vec<f64>>,
    #[serde(default)]
    waypoints: Vec<Vec<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RobotFile {
    parts: Vec<Value>,
    #[serde(default)]
    joints: Vec<Value>,
}

#[derive(Deserialize)]
#[serde(untagged)]
enum RotationFile {
    Angle(f64),
    Vector(Vec<f64>),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct PartFile {
    shape: String,
    #[serde(default)]
    half_extents: Option<Vec<f64>>,
    #[serde(default)]
    radius: Option<f64>,
    #[serde(default)]
    half_length: Option<f64>,
    #[serde(default)]
    points: Option<Vec<Vec<f64>>>,
    #[serde(default)]
    position: Option<Vec<f64>>,
    #[serde(default)]
    rotation: Option<RotationFile>,
    #[serde(default)]
    link: Option<usize>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct JointFile {
    parent: usize,
    position: Vec<f64>,
    axis: Vec<f64>,
    lower: f64,
    upper: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ObstacleFile {
    shape: String,
    #[serde(default)]
    lower: Option<Vec<f64>>,
    #[serde(default)]
    upper: Option<Vec<f64>>,
    #[serde(default)]
    points: Option<Vec<Vec<f64>>>,
    #[serde(default)]
    vertices: Option<Vec<Vec<f64>>>,
    #[serde(default)]
    triangles: Option<Vec<[u32; 3]>>,
}

type Fail = Box<dyn Fn(String) -> LoadSceneError>;

fn from<T: DeserializeOwned>(value: Value, path: &str, fail: &Fail) -> Result<T, LoadSceneError> {
    serde_json::from_value(value).map_err(|e| {
        if path.is_empty() {
            fail(e.to_string())
        } else {
            fail(format!("{path}: {e}"))
        }
    })
}

fn need<T>(v: Option<T>, path: &str, fail: &Fail) -> Result<T, LoadSceneError> {
    v.ok_or_else(|| fail(format!("{path}: missing")))
}

fn fixed<const N: usize>(v: &[f64], path: &str, fail: &Fail) -> Result<[f64; N], LoadSceneError> {
    if v.len() != N {
        return Err(fail(format!(
            "{path}: has {} values, expected {N}",
            v.len()
        )));
    }
    let mut out = [0.0; N];
    out.copy_from_slice(v);
    Ok(out)
}

/// Refuses a convex hull of fewer than 4 points or of points in one plane (relative to the
/// points' spread, so that rounding does not decide). O(n).
fn check_solid(points: &[[f64; 3]], path: &str, fail: &Fail) -> Result<(), LoadSceneError> {
    if points.len() < 4 {
        return Err(fail(format!(
            "{path}: a convex shape needs at least 4 points not in one plane, got {}",
            points.len()
        )));
    }
    let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let p0 = points[0];
    let spread = points
        .iter()
        .map(|&p| dot(sub(p, p0), sub(p, p0)).sqrt())
        .fold(0.0, f64::max);
    let eps = 1e-9 * spread;
    // The farthest point from p0, then the farthest from that line, then from that plane.
    let p1 = points
        .iter()
        .copied()
        .max_by(|a, b| dot(sub(*a, p0), sub(*a, p0)).total_cmp(&dot(sub(*b, p0), sub(*b, p0))))
        .unwrap_or(p0);
    let axis = sub(p1, p0);
    let off_line = |p: [f64; 3]| dot(cross(axis, sub(p, p0)), cross(axis, sub(p, p0))).sqrt();
    let p2 = points
        .iter()
        .copied()
        .max_by(|a, b| off_line(*a).total_cmp(&off_line(*b)))
        .unwrap_or(p0);
    let normal = cross(axis, sub(p2, p0));
    let normal_length = dot(normal, normal).sqrt();
    let off_plane = |p: [f64; 3]| dot(normal, sub(p, p0)).abs() / normal_length;
    if spread == 0.0 || off_line(p2) <= eps * spread || points.iter().all(|&p| off_plane(p) <= eps)
    {
        return Err(fail(format!(
            "{path}: the points lie in one plane (a convex shape needs volume)"
        )));
    }
    Ok(())
}

/// Refuses a polygon that is not convex in the order given: fewer than 3 points, no area
/// (collinear), a reflex corner, or a boundary that winds round more than once. O(n).
fn check_polygon(points: &[[f64; 2]], path: &str, fail: &Fail) -> Result<(), LoadSceneError> {
    if points.len() < 3 {
        return Err(fail(format!("{path}: a polygon needs at least 3 points")));
    }
    let n = points.len();
    let edge = |i: usize| {
        let (a, b) = (points[i], points[(i + 1) % n]);
        [b[0] - a[0], b[1] - a[1]]
    };
    let spread = points
        .iter()
        .map(|p| (p[0] - points[0][0]).hypot(p[1] - points[0][1]))
        .fold(0.0, f64::max);
    let area2: f64 = (0..n)
        .map(|i| {
            let (a, b) = (points[i], points[(i + 1) % n]);
            a[0] * b[1] - a[1] * b[0]
        })
        .sum();
    // NaN (from huge coordinates) counts as no area.
    let has_area = area2.abs() > 1e-12 * spread * spread;
    if !has_area {
        return Err(fail(format!(
            "{path}: the points are collinear (a polygon needs area)"
        )));
    }
    let mut turning = 0.0;
    for i in 0..n {
        let (u, v) = (edge(i), edge((i + 1) % n));
        let turn = u[0] * v[1] - u[1] * v[0];
        let size = u[0].hypot(u[1]) * v[0].hypot(v[1]);
        if size == 0.0 {
            return Err(fail(format!(
                "{path}[{}]: repeats the point before it",
                (i + 1) % n
            )));
        }
        if turn * area2.signum() < -1e-12 * size {
            return Err(fail(format!(
                "{path}[{}]: a reflex corner (the polygon must be convex, its points in order)",
                (i + 1) % n
            )));
        }
        turning += turn.atan2(u[0] * v[0] + u[1] * v[1]);
    }
    if turning.abs() > 3.0 * std::f64::consts::PI {
        return Err(fail(format!(
            "{path}: the boundary crosses itself (the polygon must be convex, its points in order)"
        )));
    }
    Ok(())
}

/// Refuses a convex polygon robot part whose extrusion (between `-half` and `half`) the
/// collision geometry cannot build as one hull, as happens with many nearly collinear
/// points, with a message about the polygon rather than about 3-D hulls. A part is one
/// convex solid (its support map is what the planners query); an obstacle is not held to
/// this ([`check_obstacle_extrusion`]).
fn check_part_extrusion(
    polygon: &[[f64; 2]],
    half: f64,
    path: &str,
    fail: &Fail,
) -> Result<(), LoadSceneError> {
    let points: Vec<parry3d::math::Vector> = polygon
        .iter()
        .flat_map(|p| {
            [-half, half].map(|z| parry3d::math::Vector::new(p[0] as f32, p[1] as f32, z as f32))
        })
        .collect();
    if parry3d::shape::SharedShape::convex_hull(&points).is_none() {
        return Err(fail(format!(
            "{path}: a robot part's convex polygon must build as one solid, and the collision geometry cannot build it from its {} points (in single precision, neighbouring points are too nearly in line; docs/limits.md): give fewer points (an obstacle polygon may have any number)",
            polygon.len()
        )));
    }
    Ok(())
}

/// Refuses a convex polygon obstacle the collision geometry cannot build, even as the
/// pieces of `geometry::extruded_polygon_solids` (a polygon too thin for single
/// precision), with a message about the polygon.
fn check_obstacle_extrusion(
    polygon: &[[f64; 2]],
    half: f64,
    path: &str,
    fail: &Fail,
) -> Result<(), LoadSceneError> {
    if super::geometry::extruded_polygon_solids(polygon, -half, half).is_none() {
        return Err(fail(format!(
            "{path}: a convex polygon the collision geometry cannot build from its {} points (in single precision it is too thin): widen it",
            polygon.len()
        )));
    }
    Ok(())
}

fn lift(p: [f64; 2]) -> [f64; 3] {
    [p[0], p[1], 0.0]
}

fn part(value: Value, path: &str, planar: bool, fail: &Fail) -> Result<Part, LoadSceneError> {
    let f: PartFile = from(value, path, fail)?;
    let pts = |p: &str| -> Result<Vec<[f64; 3]>, LoadSceneError> {
        let points = need(f.points.as_ref(), &format!("{path}.{p}"), fail)?;
        points
            .iter()
            .enumerate()
            .map(|(i, q)| {
                let at = format!("{path}.{p}[{i}]");
                if planar {
                    Ok(lift(fixed::<2>(q, &at, fail)?))
                } else {
                    fixed::<3>(q, &at, fail)
                }
            })
            .collect()
    };
    let shape = match f.shape.as_str() {
        "box" => {
            let h = need(
                f.half_extents.as_ref(),
                &format!("{path}.half_extents"),
                fail,
            )?;
            let at = format!("{path}.half_extents");
            let h = if planar {
                let h = fixed::<2>(h, &at, fail)?;
                [h[0], h[1], PLANAR_HALF_THICKNESS]
            } else {
                fixed::<3>(h, &at, fail)?
            };
            PartShape::Box { half_extents: h }
        }
        "ball" => PartShape::Ball {
            radius: need(f.radius, &format!("{path}.radius"), fail)?,
        },
        "capsule" => PartShape::Capsule {
            half_length: need(f.half_length, &format!("{path}.half_length"), fail)?,
            radius: need(f.radius, &format!("{path}.radius"), fail)?,
        },
        "convex" if !planar => {
            let points = pts("points")?;
            check_solid(&points, &format!("{path}.points"), fail)?;
            PartShape::Convex { points }
        }
        "polygon" if planar => {
            let polygon = pts("points")?;
            let flat: Vec<[f64; 2]> = polygon.iter().map(|p| [p[0], p[1]]).collect();
            check_polygon(&flat, &format!("{path}.points"), fail)?;
            check_part_extrusion(
                &flat,
                PLANAR_HALF_THICKNESS,
                &format!("{path}.points"),
                fail,
            )?;
            let mut points = Vec::new();
            for p in polygon {
                points.push([p[0], p[1], -PLANAR_HALF_THICKNESS]);
                points.push([p[0], p[1], PLANAR_HALF_THICKNESS]);
            }
            PartShape::Convex { points }
        }
        other => {
            let known = if planar {
                "box, ball, capsule, polygon"
            } else {
                "box, ball, capsule, convex"
            };
            return Err(fail(format!(
                "{path}.shape: unknown shape {other:?} (known: {known})"
            )));
        }
    };
    let position = match &f.position {
        None => [0.0; 3],
        Some(p) if planar => lift(fixed::<2>(p, &format!("{path}.position"), fail)?),
        Some(p) => fixed::<3>(p, &format!("{path}.position"), fail)?,
    };
    let rotation = match (&f.rotation, planar) {
        (None, _) => [0.0; 3],
        (Some(RotationFile::Angle(a)), true) => [0.0, 0.0, *a],
        (Some(RotationFile::Vector(v)), false) => fixed::<3>(v, &format!("{path}.rotation"), fail)?,
        (Some(_), true) => {
            return Err(fail(format!(
                "{path}.rotation: a planar part's rotation is one angle (radians)"
            )));
        }
        (Some(_), false) => {
            return Err(fail(format!(
                "{path}.rotation: a rotation vector of 3 values (axis times angle, radians)"
            )));
        }
    };
    Ok(Part {
        shape,
        position,
        rotation,
        link: f.link.unwrap_or(0),
    })
}

fn obstacle(
    value: Value,
    path: &str,
    planar: bool,
    fail: &Fail,
) -> Result<Obstacle, LoadSceneError> {
    let f: ObstacleFile = from(value, path, fail)?;
    match (f.shape.as_str(), planar) {
        ("box", false) => Ok(Obstacle::Box {
            lower: fixed::<3>(
                need(f.lower.as_ref(), &format!("{path}.lower"), fail)?,
                &format!("{path}.lower"),
                fail,
            )?,
            upper: fixed::<3>(
                need(f.upper.as_ref(), &format!("{path}.upper"), fail)?,
                &format!("{path}.upper"),
                fail,
            )?,
        }),
        ("box", true) => {
            let lo = fixed::<2>(
                need(f.lower.as_ref(), &format!("{path}.lower"), fail)?,
                &format!("{path}.lower"),
                fail,
            )?;
            let hi = fixed::<2>(
                need(f.upper.as_ref(), &format!("{path}.upper"), fail)?,
                &format!("{path}.upper"),
                fail,
            )?;
            Ok(Obstacle::Box {
                lower: [lo[0], lo[1], -PLANAR_SLAB],
                upper: [hi[0], hi[1], PLANAR_SLAB],
            })
        }
        ("convex", false) => {
            let pts = need(f.points.as_ref(), &format!("{path}.points"), fail)?;
            let points: Vec<[f64; 3]> = pts
                .iter()
                .enumerate()
                .map(|(i, p)| fixed::<3>(p, &format!("{path}.points[{i}]"), fail))
                .collect::<Result<_, _>>()?;
            check_solid(&points, &format!("{path}.points"), fail)?;
            Ok(Obstacle::Convex { points })
        }
        ("polygon", true) => {
            let pts = need(f.points.as_ref(), &format!("{path}.points"), fail)?;
            let polygon: Vec<[f64; 2]> = pts
                .iter()
                .enumerate()
                .map(|(i, p)| fixed::<2>(p, &format!("{path}.points[{i}]"), fail))
                .collect::<Result<_, _>>()?;
            check_polygon(&polygon, &format!("{path}.points"), fail)?;
            check_obstacle_extrusion(&polygon, PLANAR_SLAB, &format!("{path}.points"), fail)?;
            Ok(Obstacle::extruded(&polygon, -PLANAR_SLAB, PLANAR_SLAB))
        }
        ("mesh", false) => {
            let vs = need(f.vertices.as_ref(), &format!("{path}.vertices"), fail)?;
            let vertices = vs
                .iter()
                .enumerate()
                .map(|(i, p)| fixed::<3>(p, &format!("{path}.vertices[{i}]"), fail))
                .collect::<Result<_, _>>()?;
            let triangles = need(f.triangles.clone(), &format!("{path}.triangles"), fail)?;
            Ok(Obstacle::Mesh {
                vertices,
                triangles,
            })
        }
        (other, _) => {
            let known = if planar {
                "box, polygon"
            } else {
                "box, convex, mesh"
            };
            Err(fail(format!(
                "{path}.shape: unknown obstacle shape {other:?} (known: {known})"
            )))
        }
    }
}

/// The most steps (distance or collision queries) the local planner may need for one
/// motion across the scene: about ten seconds of queries. The safe planner needs
/// `sum over parts (2 m / tolerance + 1)` for parts that move at most `m`, the discrete one
/// `max m / resolution`; wide joint ranges or bounds make `m` large.
pub const MAX_MOTION_STEPS: f64 = 1e7;

/// Refuses bounds, joint ranges and planner settings under which one motion across the
/// scene (corner to corner, a half turn, every joint across its range) could need more
/// than [`MAX_MOTION_STEPS`] steps, naming the term that contributes most.
fn check_motion_steps(
    robot: &Robot,
    lower: &[f64],
    upper: &[f64],
    planner: &LocalPlanner,
    fail: &Fail,
) -> Result<(), LoadSceneError> {
    let overflows = robot
        .joints()
        .iter()
        .any(|j| !(j.upper - j.lower).is_finite());
    if lower.len() != upper.len() || lower.iter().chain(upper).any(|x| !x.is_finite()) || overflows
    {
        // SceneSpace::new says what is wrong with the bounds.
        return Ok(());
    }
    let (parts, terms) = robot.largest_sweeps(lower, upper);
    let (steps, setting, name) = match *planner {
        LocalPlanner::Safe { tolerance } => (
            parts.iter().map(|m| 2.0 * m / tolerance + 1.0).sum::<f64>(),
            tolerance,
            "tolerance",
        ),
        LocalPlanner::Discrete { resolution } => (
            parts.iter().fold(0.0, |a: f64, m| a.max(m / resolution)),
            resolution,
            "resolution",
        ),
    };
    // NaN (from infinite ranges) is refused too.
    if steps <= MAX_MOTION_STEPS {
        return Ok(());
    }
    let largest = (0..terms.len())
        .max_by(|&a, &b| terms[a].total_cmp(&terms[b]))
        .unwrap_or(0);
    let field = match largest {
        0 => "lower/upper".to_string(),
        1 => name.to_string(),
        j => format!("robot.joints[{}].lower/upper", j - 2),
    };
    Err(fail(format!(
        "{field}: a motion across the scene could need {steps:.3e} steps of the {} planner ({name} {setting}), more than {MAX_MOTION_STEPS:e} (docs/limits.md): narrow the range or coarsen the {name}",
        planner.name()
    )))
}

/// Parses a robot scene (`type` one of [`TYPES`]) from its JSON value.
pub(crate) fn parse_value(source: &str, value: Value) -> Result<Scene, LoadSceneError> {
    let src = source.to_string();
    let fail: Fail = Box::new(move |message| LoadSceneError {
        source: src.clone(),
        message,
    });
    let kind = match value.get("type").and_then(|t| t.as_str()) {
        Some("rigid-body") => RobotKind::RigidBody,
        Some("planar") => RobotKind::Planar,
        Some("chain") => RobotKind::Chain,
        _ => return Err(fail(format!("type: must be one of {}", TYPES.join(", ")))),
    };
    let planar = kind == RobotKind::Planar;
    let file: SceneFile = from(value, "", &fail)?;
    let robot_file: RobotFile = from(file.robot, "robot", &fail)?;
    let parts = robot_file
        .parts
        .into_iter()
        .enumerate()
        .map(|(i, v)| part(v, &format!("robot.parts[{i}]"), planar, &fail))
        .collect::<Result<Vec<_>, _>>()?;
    if kind != RobotKind::Chain && !robot_file.joints.is_empty() {
        return Err(fail(format!(
            "robot.joints: only a chain has joints (type is {:?})",
            kind.name()
        )));
    }
    let mut joints = Vec::new();
    for (i, v) in robot_file.joints.into_iter().enumerate() {
        let path = format!("robot.joints[{i}]");
        let j: JointFile = from(v, &path, &fail)?;
        joints.push(Joint {
            parent: j.parent,
            position: fixed::<3>(&j.position, &format!("{path}.position"), &fail)?,
            axis: fixed::<3>(&j.axis, &format!("{path}.axis"), &fail)?,
            lower: j.lower,
            upper: j.upper,
        });
    }
    let robot = match kind {
        RobotKind::RigidBody => Robot::rigid_body(parts),
        RobotKind::Planar => Robot::planar(parts),
        RobotKind::Chain => Robot::chain(parts, joints),
    }
    .map_err(|e| fail(format!("robot.{e}")))?;
    let obstacles = file
        .obstacles
        .into_iter()
        .enumerate()
        .map(|(i, v)| obstacle(v, &format!("obstacles[{i}]"), planar, &fail))
        .collect::<Result<Vec<_>, _>>()?;
    let extent = file
        .lower
        .iter()
        .zip(&file.upper)
        .map(|(a, b)| (b - a).abs())
        .fold(0.0, f64::max);
    let resolution = file
        .resolution
        .unwrap_or(if extent > 0.0 { extent / 500.0 } else { 0.01 });
    let tolerance = file.tolerance.unwrap_or(resolution / 20.0);
    let planner = match file.local_planner.as_deref() {
        None | Some("safe") => LocalPlanner::Safe { tolerance },
        Some("discrete") => LocalPlanner::Discrete { resolution },
        Some(other) => {
            return Err(fail(format!(
                "local_planner: unknown planner {other:?} (known: safe, discrete)"
            )));
        }
    };
    // Check both parameters even when only one is used.
    let scale = super::space::scene_scale(&robot, &file.lower, &file.upper);
    super::space::check_step("resolution", resolution, scale).map_err(|e| fail(e.to_string()))?;
    super::space::check_step("tolerance", tolerance, scale).map_err(|e| fail(e.to_string()))?;
    check_motion_steps(&robot, &file.lower, &file.upper, &planner, &fail)?;
    let space = SceneSpace::new(robot, obstacles, file.lower, file.upper, planner)
        .map_err(|e| fail(e.to_string()))?;
    let dim = space.state_dimension();
    let check = |q: &Vec<f64>, path: String| -> Result<(), LoadSceneError> {
        if q.len() != dim {
            return Err(fail(format!(
                "{path}: has {} values, expected {dim}",
                q.len()
            )));
        }
        if !crate::Visibility::contains(&space, q) {
            return Err(fail(format!("{path}: lies outside the bounds")));
        }
        Ok(())
    };
    for (i, w) in file.waypoints.iter().enumerate() {
        check(w, format!("waypoints[{i}]"))?;
    }
    let start = file.start.or_else(|| file.waypoints.first().cloned());
    let goal = file.goal.or_else(|| file.waypoints.last().cloned());
    if let Some(s) = &start {
        check(s, "start".into())?;
    }
    if let Some(g) = &goal {
        check(g, "goal".into())?;
    }
    Ok(Scene {
        name: source.to_string(),
        description: file.description.unwrap_or_default(),
        space: Arc::new(space),
        start,
        goal,
        waypoints: file.waypoints,
        resolution,
        tolerance,
    })
}
