//! Robots among obstacles: collisions, local planners, built-in scenes, scene files,
//! pictures.
#![cfg(feature = "scene")]

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use roadmap_monitor::Visibility;
use roadmap_monitor::catalogue::{builtin_scene_names, load_scene};
use roadmap_monitor::scene::render::{Picture, Roadmap, render_svg};
use roadmap_monitor::scene::{
    self, Joint, LocalPlanner, Obstacle, Part, PartShape, Robot, SceneSpace,
};
use roadmap_monitor::space::StateSpace;
use std::f64::consts::{FRAC_PI_2, PI};

const SAFE: LocalPlanner = LocalPlanner::Safe { tolerance: 1e-3 };
const DISCRETE: LocalPlanner = LocalPlanner::Discrete { resolution: 0.01 };

fn bar(half: f64) -> Part {
    Part::new(PartShape::Box {
        half_extents: [half, 0.05, 0.05],
    })
}

/// A wall across x at [0.45, 0.55] with a square hole of side 0.3 around y = z = 0.5.
fn holed_wall() -> Vec<Obstacle> {
    let b = |lower: [f64; 3], upper: [f64; 3]| Obstacle::Box { lower, upper };
    vec![
        b([0.45, -1.0, -1.0], [0.55, 0.35, 2.0]),
        b([0.45, 0.65, -1.0], [0.55, 2.0, 2.0]),
        b([0.45, 0.35, -1.0], [0.55, 0.65, 0.35]),
        b([0.45, 0.35, 0.65], [0.55, 0.65, 2.0]),
    ]
}

/// A closed cube mesh [lo, hi]^3, wound outward.
fn cube_mesh(lo: f64, hi: f64) -> Obstacle {
    let mut vertices = Vec::new();
    for &x in &[lo, hi] {
        for &y in &[lo, hi] {
            for &z in &[lo, hi] {
                vertices.push([x, y, z]);
            }
        }
    }
    // Vertex index = 4x + 2y + z (0 or 1 each).
    let quads = [
        [0, 1, 3, 2], // x = lo
        [4, 6, 7, 5], // x = hi
        [0, 4, 5, 1], // y = lo
        [2, 3, 7, 6], // y = hi
        [0, 2, 6, 4], // z = lo
        [1, 5, 7, 3], // z = hi
    ];
    let mut triangles = Vec::new();
    for q in quads {
        triangles.push([q[0], q[1], q[2]]);
        triangles.push([q[0], q[2], q[3]]);
    }
    Obstacle::Mesh {
        vertices,
        triangles,
    }
}

fn rigid(parts: Vec<Part>, obstacles: Vec<Obstacle>, planner: LocalPlanner) -> SceneSpace {
    SceneSpace::new(
        Robot::rigid_body(parts).unwrap(),
        obstacles,
        [0.0; 3],
        [1.0; 3],
        planner,
    )
    .unwrap()
}

#[test]
fn rigid_body_poses_and_edges() {
    let s = rigid(vec![bar(0.2)], holed_wall(), SAFE);
    let free_left = [0.2, 0.5, 0.5, 0.0, 0.0, 0.0];
    let free_right = [0.8, 0.5, 0.5, 0.0, 0.0, 0.0];
    let in_hole = [0.5, 0.5, 0.5, 0.0, 0.0, 0.0];
    let across_hole = [0.5, 0.5, 0.5, 0.0, 0.0, FRAC_PI_2]; // bar along y: 0.4 > 0.3
    let in_wall = [0.5, 0.1, 0.1, 0.0, 0.0, 0.0];
    for q in [free_left, free_right, in_hole] {
        assert!(s.is_valid(&q), "{q:?}");
        assert!(s.clearance(&q).unwrap() > 0.0);
    }
    for q in [across_hole, in_wall] {
        assert!(!s.is_valid(&q), "{q:?}");
        assert!(s.clearance(&q).unwrap() <= 0.0);
    }
    // Straight through the hole, lengthwise: free in both modes.
    for planner in [SAFE, DISCRETE] {
        assert!(s.edge(&free_left, &free_right, planner));
        assert!(s.edge(&free_right, &free_left, planner)); // symmetric
    }
    // Same motion, but turning a quarter turn on the way: the bar hits the hole's rim.
    let turned_right = [0.8, 0.5, 0.5, 0.0, 0.0, FRAC_PI_2];
    assert!(!s.edge(&free_left, &turned_right, SAFE));
    assert!(!s.edge(&free_left, &turned_right, DISCRETE));
    // Through the wall beside the hole.
    let low_left = [0.2, 0.2, 0.2, 0.0, 0.0, 0.0];
    let low_right = [0.8, 0.2, 0.2, 0.0, 0.0, 0.0];
    assert!(!s.visible(&low_left, &low_right));
    // Outside the bounds is not contained and not valid.
    assert!(!s.contains(&[1.5, 0.5, 0.5, 0.0, 0.0, 0.0]));
    assert!(!s.is_valid(&[1.5, 0.5, 0.5, 0.0, 0.0, 0.0]));
}

#[test]
fn rotation_is_interpolated_the_short_way() {
    let s = rigid(vec![bar(0.2)], vec![], SAFE);
    let p = [0.5, 0.5, 0.5, 0.0, 0.0, 3.0];
    let q = [0.5, 0.5, 0.5, 0.0, 0.0, -3.0];
    let mut mid = [0.0; 6];
    s.interpolate(&p, &q, 0.5, &mut mid);
    // The short way from +3 to -3 rad about z passes through pi, not through 0.
    let angle = (mid[3] * mid[3] + mid[4] * mid[4] + mid[5] * mid[5]).sqrt();
    assert!((angle - PI).abs() < 1e-9, "{mid:?}");
    assert!((s.distance(&p, &q) - (2.0 * PI - 6.0) * s.robot().rotation_weight()).abs() < 1e-9);
    assert_eq!(s.distance(&p, &q), s.distance(&q, &p));
    // Ends are reproduced.
    let mut end = [0.0; 6];
    s.interpolate(&p, &q, 1.0, &mut end);
    let d = s.distance(&end, &q);
    assert!(d < 1e-9, "{d}");
}

#[test]
fn planar_poses_and_edges() {
    let robot = Robot::planar(vec![Part::new(PartShape::Box {
        half_extents: [0.2, 0.05, 0.25],
    })])
    .unwrap();
    // A wall across x with a gap of 0.3 at y in [0.35, 0.65], extruded along z.
    let wall = vec![
        Obstacle::extruded(
            &[[0.45, -1.0], [0.55, -1.0], [0.55, 0.35], [0.45, 0.35]],
            -1.0,
            1.0,
        ),
        Obstacle::Box {
            lower: [0.45, 0.65, -1.0],
            upper: [0.55, 2.0, 1.0],
        },
    ];
    let s = SceneSpace::new(robot, wall, [0.0, 0.0], [1.0, 1.0], SAFE).unwrap();
    assert_eq!(s.state_dimension(), 3);
    assert!(s.is_valid(&[0.5, 0.5, 0.0]));
    assert!(!s.is_valid(&[0.5, 0.5, FRAC_PI_2]));
    assert!(!s.is_valid(&[0.5, 0.2, 0.0]));
    assert!(s.visible(&[0.2, 0.5, 0.0], &[0.8, 0.5, 0.0]));
    assert!(s.visible(
        &[0.2, 0.5, 0.0],
        &[0.8, 0.5, 2.0 * PI - 0.01].map(|x| x - if x > PI { 2.0 * PI } else { 0.0 })
    ));
    assert!(!s.visible(&[0.2, 0.5, FRAC_PI_2], &[0.8, 0.5, FRAC_PI_2]));
    assert!(!s.edge(&[0.2, 0.2, 0.0], &[0.8, 0.2, 0.0], DISCRETE));
    // Angles wrap: from 3.1 to -3.1 is a short turn.
    assert!(s.distance(&[0.2, 0.5, 3.1], &[0.2, 0.5, -3.1]) < 0.1);
}

fn two_link() -> Robot {
    let link = |half: f64| PartShape::Box {
        half_extents: [half, 0.05, 0.05],
    };
    Robot::chain(
        vec![
            Part::new(link(0.15)),
            Part::new(link(0.15)).at([0.15, 0.0, 0.0]).on_link(1),
        ],
        vec![Joint {
            parent: 0,
            position: [0.15, 0.0, 0.0],
            axis: [0.0, 0.0, 1.0],
            lower: -FRAC_PI_2,
            upper: FRAC_PI_2,
        }],
    )
    .unwrap()
}

#[test]
fn chain_poses_and_edges() {
    let s = SceneSpace::new(two_link(), holed_wall(), [0.0; 3], [1.0; 3], SAFE).unwrap();
    assert_eq!(s.state_dimension(), 7);
    // Base left of the wall, straight: the second link reaches into the hole (x up to
    // 0.2 + 0.45 = 0.65 > 0.45) and fits.
    let straight = [0.2, 0.5, 0.5, 0.0, 0.0, 0.0, 0.0];
    assert!(s.is_valid(&straight));
    // Bent a quarter turn: the second link lies along y at x = 0.35..0.45, free.
    let bent = [0.2, 0.5, 0.5, 0.0, 0.0, 0.0, FRAC_PI_2];
    assert!(s.is_valid(&bent));
    // Further right and bent: the second link lies across the wall.
    let bent_in_wall = [0.35, 0.5, 0.5, 0.0, 0.0, 0.0, FRAC_PI_2];
    assert!(!s.is_valid(&bent_in_wall));
    // Unbending while the elbow is in the hole sweeps the link through the rim.
    let elbow_in_hole = [0.35, 0.5, 0.5, 0.0, 0.0, 0.0, 0.0];
    assert!(s.is_valid(&elbow_in_hole));
    assert!(!s.edge(&bent_in_wall, &elbow_in_hole, SAFE));
    // Straight through the hole.
    let through = [0.75, 0.5, 0.5, 0.0, 0.0, 0.0, 0.0];
    assert!(s.is_valid(&through));
    for planner in [SAFE, DISCRETE] {
        assert!(s.edge(&straight, &through, planner));
        // Crossing bent: the second link hits the rim.
        let bent_left = [0.1, 0.5, 0.5, 0.0, 0.0, 0.0, 1.2];
        let bent_right = [0.75, 0.5, 0.5, 0.0, 0.0, 0.0, 1.2];
        assert!(s.is_valid(&bent_left) && s.is_valid(&bent_right));
        assert!(!s.edge(&bent_left, &bent_right, planner));
    }
    // Joint limits are bounds.
    assert!(!s.contains(&[0.2, 0.5, 0.5, 0.0, 0.0, 0.0, 2.0]));
}

#[test]
fn a_robot_inside_a_closed_mesh_collides() {
    let ball = Part::new(PartShape::Ball { radius: 0.05 });
    let s = rigid(vec![ball], vec![cube_mesh(0.3, 0.7)], SAFE);
    let inside = [0.5, 0.5, 0.5, 0.0, 0.0, 0.0];
    let outside = [0.1, 0.1, 0.1, 0.0, 0.0, 0.0];
    let on_surface = [0.3, 0.5, 0.5, 0.0, 0.0, 0.0];
    assert!(!s.is_valid(&inside), "wholly inside the mesh");
    assert!(s.clearance(&inside).unwrap() < 0.0);
    assert!(!s.is_valid(&on_surface));
    assert!(s.is_valid(&outside));
    assert!((s.clearance(&outside).unwrap() - (0.2f64 * 0.2 * 3.0).sqrt() + 0.05).abs() < 1e-3);
    assert!(!s.visible(&outside, &[0.9, 0.9, 0.9, 0.0, 0.0, 0.0]));
    assert!(!s.edge(&outside, &[0.9, 0.9, 0.9, 0.0, 0.0, 0.0], DISCRETE));
    // Wound the other way round: still solid.
    let Obstacle::Mesh {
        vertices,
        triangles,
    } = cube_mesh(0.3, 0.7)
    else {
        unreachable!()
    };
    let flipped = Obstacle::Mesh {
        vertices,
        triangles: triangles.iter().map(|t| [t[0], t[2], t[1]]).collect(),
    };
    let s = rigid(
        vec![Part::new(PartShape::Ball { radius: 0.05 })],
        vec![flipped],
        SAFE,
    );
    assert!(!s.is_valid(&inside));
    assert!(s.is_valid(&outside));
    // A box part inside a convex obstacle collides too (convex shapes are solid).
    let hull = Obstacle::Convex {
        points: vec![
            [0.2, 0.2, 0.2],
            [0.8, 0.2, 0.2],
            [0.2, 0.8, 0.2],
            [0.2, 0.2, 0.8],
            [0.8, 0.8, 0.8],
        ],
    };
    let s = rigid(vec![bar(0.05)], vec![hull], SAFE);
    assert!(!s.is_valid(&[0.35, 0.35, 0.35, 0.0, 0.0, 0.0]));
    assert!(s.is_valid(&[0.9, 0.1, 0.1, 0.0, 0.0, 0.0]));
}

#[test]
fn an_open_mesh_is_refused() {
    let Obstacle::Mesh {
        vertices,
        mut triangles,
    } = cube_mesh(0.3, 0.7)
    else {
        unreachable!()
    };
    triangles.pop();
    let err = SceneSpace::new(
        Robot::rigid_body(vec![bar(0.1)]).unwrap(),
        vec![Obstacle::Mesh {
            vertices,
            triangles,
        }],
        [0.0; 3],
        [1.0; 3],
        SAFE,
    )
    .unwrap_err();
    assert_eq!(err.field(), "obstacles[0]");
    assert!(err.message().contains("not closed"), "{err}");
}

/// Random edges as a PRM would try them: valid ends within `radius` (per value; angles
/// scaled by the rotation weight) of each other. With `near`, the first end lies closer
/// than that to an obstacle, so that many edges graze or hit something.
fn random_edges(
    space: &SceneSpace,
    count: usize,
    radius: f64,
    near: Option<f64>,
    seed: u64,
) -> Vec<(Vec<f64>, Vec<f64>)> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let d = space.state_dimension();
    let (lo, hi) = (space.lower().to_vec(), space.upper().to_vec());
    let translations = if d == 3 { 2 } else { 3 };
    let mut p = vec![0.0; d];
    let mut out = Vec::new();
    while out.len() < count {
        space.sample_uniform(&mut rng, &mut p);
        if !space.is_valid(&p) {
            continue;
        }
        if let Some(near) = near
            && space.clearance(&p).unwrap() > near
        {
            continue;
        }
        for _ in 0..20 {
            let q: Vec<f64> = (0..d)
                .map(|i| {
                    let scale = if i < translations {
                        1.0
                    } else {
                        1.0 / space.robot().rotation_weight().max(0.1)
                    };
                    (p[i] + rng.random_range(-radius..radius) * scale).clamp(lo[i], hi[i])
                })
                .collect();
            if space.is_valid(&q) {
                out.push((p.clone(), q));
                break;
            }
        }
    }
    out
}

/// Safe mode finds every collision a dense discrete reference (100 times finer than the
/// scene's discrete default) finds; returns (edges the reference finds colliding,
/// edges the default discrete planner misses).
fn safe_misses_nothing(name: &str, count: usize, radius: f64, near: Option<f64>) -> (usize, usize) {
    let s = scene::builtin(name).unwrap();
    safe_misses_nothing_in(
        name,
        s.space(),
        s.resolution(),
        s.tolerance(),
        count,
        radius,
        near,
    )
}

fn safe_misses_nothing_in(
    name: &str,
    space: &SceneSpace,
    resolution: f64,
    tolerance: f64,
    count: usize,
    radius: f64,
    near: Option<f64>,
) -> (usize, usize) {
    struct Planners {
        safe: LocalPlanner,
        discrete: LocalPlanner,
    }
    let s = Planners {
        safe: LocalPlanner::Safe { tolerance },
        discrete: LocalPlanner::Discrete { resolution },
    };
    let dense = LocalPlanner::Discrete {
        resolution: resolution / 100.0,
    };
    let mut colliding = 0;
    let mut discrete_missed = 0;
    for (i, (p, q)) in random_edges(space, count, radius, near, 7)
        .iter()
        .enumerate()
    {
        let safe = space.edge(p, q, s.safe);
        if safe {
            // Only an edge the safe planner accepts can be a miss.
            assert!(
                space.edge(p, q, dense),
                "{name}: edge {i} {p:?} -> {q:?}: safe accepts a colliding edge"
            );
        } else if !space.edge(p, q, dense) {
            colliding += 1;
            discrete_missed += space.edge(p, q, s.discrete) as usize;
        }
    }
    (colliding, discrete_missed)
}

#[test]
fn safe_mode_misses_no_collision_2d() {
    // Edges from near an obstacle: most graze or hit something.
    // Small enough for a debug build; the #[ignore]d heavy test runs thousands per scene.
    let (colliding, _) = safe_misses_nothing("hook-2d", 250, 0.5, Some(0.05));
    assert!(
        colliding >= 5,
        "too few colliding edges to mean anything: {colliding}"
    );
}

#[test]
fn safe_mode_misses_no_collision_chain() {
    let s = SceneSpace::new(two_link(), holed_wall(), [0.0; 3], [1.0; 3], SAFE).unwrap();
    let (colliding, _) = safe_misses_nothing_in("two-link", &s, 0.02, 1e-3, 150, 0.2, Some(0.03));
    assert!(
        colliding >= 5,
        "too few colliding edges to mean anything: {colliding}"
    );
}

#[test]
#[ignore = "heavy: run with --release -- --ignored"]
fn safe_mode_misses_no_collision_heavy() {
    for name in scene::builtin_names() {
        for (near, radius) in [(None, 0.8), (Some(0.05), 0.4)] {
            let (colliding, missed) = safe_misses_nothing(name, 3000, radius, near);
            eprintln!(
                "{name} (near {near:?}): {colliding} colliding edges, discrete default missed {missed}"
            );
            assert!(colliding >= 5, "{name}: {colliding}");
        }
    }
}

#[test]
fn builtin_paths_pass_the_safe_planner() {
    for name in scene::builtin_names() {
        let s = scene::builtin(name).unwrap();
        let space = s.space();
        let w = s.waypoints();
        assert!(w.len() >= 2, "{name}");
        assert_eq!(w[0].as_slice(), s.start().unwrap());
        assert_eq!(w[w.len() - 1].as_slice(), s.goal().unwrap());
        for (i, q) in w.iter().enumerate() {
            let c = space.clearance(q).unwrap();
            assert!(space.is_valid(q), "{name}: waypoint {i} {q:?} collides");
            assert!(c > 1e-3, "{name}: waypoint {i} clearance {c}");
        }
        for (i, p) in w.windows(2).enumerate() {
            assert!(
                space.edge(&p[0], &p[1], s.safe()),
                "{name}: segment {i} {:?} -> {:?} fails the safe planner",
                p[0],
                p[1]
            );
        }
        // The straight line from start to goal is blocked in every built-in scene.
        assert!(
            !space.edge(s.start().unwrap(), s.goal().unwrap(), s.safe()),
            "{name}"
        );
    }
}

#[test]
fn builtin_scenes_load_through_every_scene_option() {
    for name in scene::builtin_names() {
        assert!(builtin_scene_names().contains(&name));
        let loaded = load_scene(name).unwrap();
        assert!(loaded.as_boxes().is_none());
        let s = scene::builtin(name).unwrap();
        assert_eq!(loaded.space.state_dimension(), s.space().state_dimension());
        assert!(loaded.space.is_valid(s.start().unwrap()));
        assert_eq!(loaded.fingerprint, load_scene(name).unwrap().fingerprint);
    }
    assert_ne!(
        load_scene("hook").unwrap().fingerprint,
        load_scene("maze").unwrap().fingerprint
    );
    // And from a file.
    let dir = std::env::temp_dir().join(format!("scene-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("hook.json");
    std::fs::write(&path, scene::builtin_json("hook").unwrap()).unwrap();
    let from_file = load_scene(path.to_str().unwrap()).unwrap();
    assert_eq!(
        from_file.fingerprint,
        load_scene("hook").unwrap().fingerprint
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn counters_count_every_check() {
    let s = scene::builtin("hook-2d").unwrap();
    let space = s.space();
    space.reset_counts();
    let w = s.waypoints();
    space.is_valid(&w[0]);
    assert_eq!(space.counts().validity_checks, 1);
    space.clearance(&w[0]);
    assert_eq!(space.counts().distance_checks, 1);
    assert!(space.edge(&w[0], &w[1], s.discrete()));
    let c = space.counts();
    assert_eq!(c.edge_checks, 1);
    assert!(c.validity_checks > 3, "{c:?}");
    assert!(space.edge(&w[0], &w[1], s.safe()));
    let d = space.counts();
    assert_eq!(d.edge_checks, 2);
    assert_eq!(d.validity_checks, c.validity_checks + 2);
    assert!(d.distance_checks > c.distance_checks);
    assert_eq!(d.collision_checks(), d.validity_checks + d.distance_checks);
}

#[test]
fn uniform_samples_are_valid_and_in_bounds() {
    let s = scene::builtin("maze").unwrap();
    let space = s.space();
    let w = roadmap_monitor::space::sample_valid(&**space, 200, 3, 100_000).unwrap();
    for q in &w {
        assert!(space.contains(q) && space.is_valid(q));
        let angle = (q[3] * q[3] + q[4] * q[4] + q[5] * q[5]).sqrt();
        assert!(angle <= PI + 1e-9);
    }
}

fn parse_err(text: &str) -> String {
    scene::parse("bad.json", text).unwrap_err().to_string()
}

#[test]
fn bad_scene_files_name_the_field() {
    let good = r#"{"type": "rigid-body", "lower": [0, 0, 0], "upper": [1, 1, 1],
      "robot": {"parts": [{"shape": "box", "half_extents": [0.1, 0.1, 0.1]}]},
      "obstacles": [{"shape": "box", "lower": [0.4, 0.4, 0.4], "upper": [0.6, 0.6, 0.6]}]}"#;
    assert!(scene::parse("good.json", good).is_ok());
    let with = |extra: &str| {
        format!(
            "{}, {extra}}}",
            &good.trim_end()[..good.trim_end().len() - 1]
        )
    };
    let cases = [
        (good.replace("[0.1, 0.1, 0.1]", "[0.1, 0.1]"), "robot.parts[0].half_extents"),
        (good.replace("\"box\", \"half", "\"cone\", \"half"), "robot.parts[0].shape"),
        (good.replace("\"upper\": [0.6, 0.6, 0.6]", "\"upper\": [0.6, 0.6, 0.3]"), "obstacles[0]"),
        (good.replace("\"lower\": [0.4", "\"lowr\": [0.4"), "obstacles[0]"),
        (good.replace("\"upper\": [1, 1, 1]", "\"upper\": [1, 1]"), "upper"),
        (good.replace("\"robot\"", "\"robt\""), "robt"),
        (with("\"start\": [2, 0, 0, 0, 0, 0]"), "start"),
        (with("\"local_planner\": \"fast\""), "local_planner"),
        (with("\"tolerance\": -1"), "tolerance"),
        (with("\"waypoints\": [[0, 0, 0]]"), "waypoints[0]"),
        (good.replace("0.6, 0.6]}]", "0.6, 0.6]}, {\"shape\": \"mesh\", \"vertices\": [[0, 0, 0], [1, 0, 0], [0, 1, 0]], \"triangles\": [[0, 1, 2]]}]"), "obstacles[1]"),
        (good.replace("\"rigid-body\"", "\"chain\"").replace("]}]},", "]}], \"joints\": [{\"parent\": 3, \"position\": [0, 0, 0], \"axis\": [0, 0, 1], \"lower\": -1, \"upper\": 1}]},"), "robot.joints[0].parent"),
        (good.replace("]}]},", "]}], \"joints\": [{\"parent\": 0, \"position\": [0, 0, 0], \"axis\": [0, 0, 1], \"lower\": -1, \"upper\": 1}]},"), "robot.joints"),
    ];
    for (text, field) in cases {
        let err = parse_err(&text);
        assert!(err.starts_with("bad.json: "), "{err}");
        assert!(err.contains(field), "expected {field:?} in {err:?}");
    }
    // Planar files take 2-D values.
    let planar = r#"{"type": "planar", "lower": [0, 0], "upper": [1, 1],
      "robot": {"parts": [{"shape": "polygon", "points": [[0, 0], [0.1, 0], [0, 0.1]], "rotation": 0.5}]},
      "obstacles": [{"shape": "polygon", "points": [[0.4, 0.4], [0.6, 0.4], [0.5, 0.6]]}]}"#;
    assert!(scene::parse("p.json", planar).is_ok());
    let err = parse_err(&planar.replace("\"rotation\": 0.5", "\"rotation\": [0, 0, 0.5]"));
    assert!(err.contains("robot.parts[0].rotation"), "{err}");
    let err = parse_err(&planar.replace(
        "[[0.4, 0.4], [0.6, 0.4], [0.5, 0.6]]",
        "[[0.4, 0.4], [0.6, 0.4]]",
    ));
    assert!(err.contains("obstacles[0].points"), "{err}");
    // A missing file names the path; through load_scene too.
    let err = load_scene("/no/such/scene.json").unwrap_err().to_string();
    assert!(err.contains("/no/such/scene.json"), "{err}");
    let err = roadmap_monitor::catalogue::parse_scene(
        "f.json",
        &good.replace("\"box\", \"half", "\"cone\", \"half"),
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("f.json") && err.contains("robot.parts[0].shape"),
        "{err}"
    );
}

#[test]
fn render_draws_scenes_and_roadmaps() {
    let s = scene::builtin("hook").unwrap();
    let w = s.waypoints();
    let roadmap = Roadmap {
        nodes: w
            .iter()
            .enumerate()
            .map(|(i, q)| (i as u64 * 10, q.clone()))
            .collect(),
        edges: vec![(0, 10), (20, 30)],
    };
    assert_eq!(roadmap.components()[..4], [0, 0, 1, 1]);
    let svg = render_svg(Picture::Robot(&s), Some(&roadmap)).unwrap();
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    assert!(
        svg.matches("<circle").count() >= 2 * w.len(),
        "a dot per node in each view"
    );
    assert!(svg.contains("components"));
    let bad = Roadmap {
        nodes: vec![(0, w[0].clone())],
        edges: vec![(0, 5)],
    };
    assert_eq!(
        render_svg(Picture::Robot(&s), Some(&bad))
            .unwrap_err()
            .field,
        "edges[0]"
    );
    for name in scene::builtin_names() {
        let s = scene::builtin(name).unwrap();
        assert!(
            render_svg(Picture::Robot(&s), None)
                .unwrap()
                .contains("<polygon")
        );
    }
    let loaded = load_scene("boxes-4d").unwrap();
    let boxes = loaded.as_boxes().unwrap();
    assert!(
        render_svg(Picture::Boxes(boxes), None)
            .unwrap()
            .contains("<polygon")
    );
}

#[cfg(feature = "cli")]
#[test]
fn render_command_writes_svg_and_refuses_bad_roadmaps() {
    use std::process::Command;
    let exe = env!("CARGO_BIN_EXE_roadmap-monitor");
    let dir = std::env::temp_dir().join(format!("render-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join("maze.svg");
    let map = dir.join("map.json");
    std::fs::write(&map, r#"{"nodes": [{"id": 0, "q": [0.5, 6.5, 0]}, {"id": 7, "q": [1.5, 6.5, 0]}], "edges": [[0, 7]]}"#).unwrap();
    let status = Command::new(exe)
        .args(["render", "--scene", "maze-2d", "--out"])
        .arg(&out)
        .arg("--roadmap")
        .arg(&map)
        .status()
        .unwrap();
    assert!(status.success());
    assert!(std::fs::read_to_string(&out).unwrap().contains("<circle"));
    std::fs::write(
        &map,
        r#"{"nodes": [{"id": 0, "q": [0.5, 6.5]}], "edges": []}"#,
    )
    .unwrap();
    let o = Command::new(exe)
        .args(["render", "--scene", "maze-2d", "--out"])
        .arg(&out)
        .arg("--roadmap")
        .arg(&map)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("map.json") && err.contains("nodes[0].q"),
        "{err}"
    );
    assert_eq!(err.trim_end().lines().count(), 1);
    std::fs::write(&map, r#"{"nodes": [{"id": 0, "x": [0.5, 6.5, 0]}]}"#).unwrap();
    let o = Command::new(exe)
        .args(["render", "--scene", "maze-2d", "--out"])
        .arg(&out)
        .arg("--roadmap")
        .arg(&map)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("nodes[0]"));
    let o = Command::new(exe)
        .args(["render", "--scene", "no-such", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_documented_example_is_a_valid_scene() {
    let doc = include_str!("../docs/scene-format.md");
    let start = doc.find("```json").unwrap() + "```json".len();
    let end = start + doc[start..].find("```").unwrap();
    let s = scene::parse("docs/scene-format.md", &doc[start..end]).unwrap();
    assert_eq!(s.space().state_dimension(), 7);
    assert!(s.space().is_valid(s.start().unwrap()));
    assert!(s.space().is_valid(s.goal().unwrap()));
}

/// Clearance agrees with the validity checker, and never overestimates: moving the robot
/// by less than its clearance (a pure translation) cannot make it collide. The safe
/// planner relies on this.
#[test]
fn clearance_agrees_with_validity_and_is_a_lower_bound() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for name in ["hook", "serial-walls", "hook-2d", "maze"] {
        let s = scene::builtin(name).unwrap();
        let space = s.space();
        let d = space.state_dimension();
        let translations = if d == 3 { 2 } else { 3 };
        let mut q = vec![0.0; d];
        let (mut valid, mut invalid) = (0, 0);
        for _ in 0..400 {
            space.sample_uniform(&mut rng, &mut q);
            let ok = space.is_valid(&q);
            let c = space.clearance(&q).unwrap();
            if ok {
                valid += 1;
                assert!(c > -1e-4, "{name}: valid {q:?} has clearance {c}");
                // Push the robot 0.95 c in a random direction.
                let mut dir: Vec<f64> = (0..translations)
                    .map(|_| rng.random_range(-1.0..1.0))
                    .collect();
                let n = dir.iter().map(|x| x * x).sum::<f64>().sqrt().max(1e-12);
                dir.iter_mut().for_each(|x| *x *= 0.95 * c / n);
                let mut moved = q.clone();
                for i in 0..translations {
                    moved[i] += dir[i];
                }
                assert!(
                    !space.collides(&moved),
                    "{name}: {q:?} moved by {dir:?} (clearance {c}) collides"
                );
            } else {
                invalid += 1;
                assert!(c < 1e-4, "{name}: colliding {q:?} has clearance {c}");
            }
        }
        assert!(
            valid >= 10 && invalid >= 10,
            "{name}: {valid} valid, {invalid} invalid"
        );
    }
}

#[test]
fn edge_checks_are_symmetric() {
    let s = scene::builtin("hook-2d").unwrap();
    let space = s.space();
    for (p, q) in random_edges(space, 300, 0.5, Some(0.05), 3) {
        for planner in [s.safe(), s.discrete()] {
            assert_eq!(
                space.edge(&p, &q, planner),
                space.edge(&q, &p, planner),
                "{p:?} {q:?}"
            );
        }
    }
}
