//! Robots among obstacles: collisions, local planners, built-in scenes, scene files.
#![cfg(feature = "scene")]

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use roadmap_monitor::Visibility;
use roadmap_monitor::sampler::Sampler;
use roadmap_monitor::scene::{
    self, Joint, LocalPlanner, Obstacle, Part, PartShape, Robot, SceneSpace,
};
use roadmap_monitor::space::{StateSpace, load_scene};
use std::f64::consts::{FRAC_PI_2, PI};

const SAFE: LocalPlanner = LocalPlanner::Safe { tolerance: 1e-3 };

fn bar(half: f64) -> Part {
    Part::new(PartShape::Box {
        half_extents: [half, 0.05, 0.05],
    })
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
