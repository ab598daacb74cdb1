//! The monitor's shortcuts for the robot scenes' safe local planner
//! ([`SceneSpace::reference_path_blocked`], [`SceneSpace::sampled_motion_collides`]) only
//! ever prove what the full swept check answers: over random pairs on every built-in
//! scene, a proof means the full check refuses the motion, and `visible_inside` (the
//! monitor's question, which takes the shortcuts) agrees with `visible` (the full check)
//! on every pair.
#![cfg(feature = "scene")]

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use roadmap_monitor::Visibility;
use roadmap_monitor::scene::{self, LocalPlanner, Obstacle, Part, PartShape, Robot, SceneSpace};
use roadmap_monitor::space::StateSpace;

/// A configuration the scene's sampler accepts (valid), from `rng`.
fn valid(space: &SceneSpace, rng: &mut ChaCha8Rng) -> Vec<f64> {
    let mut q = vec![0.0; space.state_dimension()];
    loop {
        space.sample_uniform(rng, &mut q);
        if space.is_valid(&q) {
            break;
        }
    }
    q
}

/// `p` moved by up to `scale` in every value, clamped to the bounds.
fn near(space: &SceneSpace, p: &[f64], scale: f64, rng: &mut ChaCha8Rng) -> Vec<f64> {
    p.iter()
        .zip(space.lower().iter().zip(space.upper()))
        .map(|(&x, (&lo, &hi))| (x + rng.random_range(-scale..=scale)).clamp(lo, hi))
        .collect()
}

#[test]
fn the_shortcut_never_disagrees_with_the_full_check_on_any_builtin_scene() {
    for name in scene::builtin_names() {
        let scene = scene::builtin(name).unwrap();
        let space = &**scene.space();
        assert!(
            matches!(space.planner(), LocalPlanner::Safe { .. }),
            "{name}"
        );
        let mut rng = ChaCha8Rng::seed_from_u64(13);
        let (mut blocked, mut sampled, mut refused, mut pairs) = (0, 0, 0, 0);
        for i in 0..1500 {
            let p = valid(space, &mut rng);
            // Far pairs (witness against node), pairs a knn planner would try, and
            // short hops that graze the obstacles.
            let q = match i % 3 {
                0 => valid(space, &mut rng),
                1 => near(space, &p, 1.0, &mut rng),
                _ => near(space, &p, 0.15, &mut rng),
            };
            let full = space.visible(&p, &q);
            let proof = space.reference_path_blocked(&p, &q);
            let sampled_proof = space.sampled_motion_collides(&p, &q);
            assert!(
                !(proof && full),
                "{name}: shortcut refused a motion the planner passes: {p:?} -> {q:?}"
            );
            assert!(
                !(sampled_proof && full),
                "{name}: a sampled configuration collides on a motion the planner passes: {p:?} -> {q:?}"
            );
            assert_eq!(
                space.sampled_motion_collides(&q, &p),
                sampled_proof,
                "{name}"
            );
            assert_eq!(space.visible_inside(&p, &q), full, "{name}: {p:?} -> {q:?}");
            assert_eq!(space.visible_inside(&q, &p), full, "{name}: {q:?} -> {p:?}");
            blocked += proof as u32;
            sampled += (sampled_proof && !proof) as u32;
            refused += !full as u32;
            pairs += 1;
        }
        eprintln!(
            "{name}: {blocked} of {pairs} pairs proved blocked by the reference path, \
             {sampled} more by a sampled configuration, {refused} refused"
        );
        // Not vacuous: in every scene the walls stop many straight paths.
        assert!(
            blocked >= pairs / 20,
            "{name}: only {blocked} of {pairs} pairs blocked"
        );
        // Not vacuous either: the sampled configurations prove motions the reference path
        // does not (when the body swings into a wall its base origin never meets).
        assert!(
            sampled > 0,
            "{name}: no pair proved by a sampled configuration only"
        );
    }
}

#[test]
fn a_base_origin_outside_the_body_proves_nothing() {
    let robot = Robot::rigid_body(vec![
        Part::new(PartShape::Ball { radius: 0.05 }).at([0.2, 0.0, 0.0]),
    ])
    .unwrap();
    let wall = Obstacle::Box {
        lower: [0.45, -1.0, -1.0],
        upper: [0.55, 2.0, 2.0],
    };
    let space = SceneSpace::new(
        robot,
        vec![wall],
        [0.0; 3],
        [1.0; 3],
        LocalPlanner::Safe { tolerance: 1e-3 },
    )
    .unwrap();
    let (a, b) = (
        [0.1, 0.5, 0.5, 0.0, 0.0, 0.0],
        [0.9, 0.5, 0.5, 0.0, 0.0, 0.0],
    );
    assert!(!space.reference_path_blocked(&a, &b));
    assert!(!space.visible_inside(&a, &b) && !space.visible(&a, &b));
}

#[test]
fn the_discrete_planner_takes_no_shortcut() {
    // A wall thinner than the resolution: the discrete planner steps over it, so a
    // blocked reference path must not answer for it.
    let robot = Robot::rigid_body(vec![Part::new(PartShape::Ball { radius: 0.001 })]).unwrap();
    let wall = Obstacle::Box {
        lower: [0.5, -1.0, -1.0],
        upper: [0.5005, 2.0, 2.0],
    };
    let planner = LocalPlanner::Discrete { resolution: 0.3 };
    let space = SceneSpace::new(robot, vec![wall], [0.0; 3], [1.0; 3], planner).unwrap();
    let (a, b) = (
        [0.1, 0.5, 0.5, 0.0, 0.0, 0.0],
        [0.9, 0.5, 0.5, 0.0, 0.0, 0.0],
    );
    assert!(space.reference_path_blocked(&a, &b));
    assert_eq!(space.visible_inside(&a, &b), space.visible(&a, &b));
}
