//! The five samplers on the 2-D reference scene: valid samples, near obstacles where
//! their papers say so, reproducible, bounded.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use roadmap_monitor::Visibility;
use roadmap_monitor::catalogue::load_scene;
use roadmap_monitor::sampling::{Method, NodeSampler, SampleError, SamplerSettings};
use roadmap_monitor::space::{AlignedBox, BoxesSpace, StateSpace};

const SAMPLES: usize = 300;

fn boxes_2d() -> BoxesSpace {
    let scene = load_scene("boxes-2d").expect("built-in scene");
    scene.as_boxes().expect("a boxes scene").clone()
}

fn draw(
    space: &BoxesSpace,
    method: Method,
    seed: u64,
) -> (Vec<Vec<f64>>, Box<dyn NodeSampler + '_>) {
    let mut sampler = method.sampler(space, &SamplerSettings::default()).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::new();
    for _ in 0..SAMPLES {
        let mut q = vec![0.0; 2];
        sampler.generate(&mut rng, &mut q).unwrap();
        out.push(q);
    }
    (out, sampler)
}

/// Clearance with the bounds as walls, as MAPRM sees it.
fn walled_clearance(space: &BoxesSpace, q: &[f64]) -> f64 {
    let walls = q
        .iter()
        .map(|&x| x.min(1.0 - x))
        .fold(f64::INFINITY, f64::min);
    space.signed_clearance(q).min(walls)
}

fn mean(values: impl Iterator<Item = f64>) -> f64 {
    let v: Vec<f64> = values.collect();
    v.iter().sum::<f64>() / v.len() as f64
}

#[test]
fn every_sample_of_every_method_is_valid() {
    let space = boxes_2d();
    for method in Method::ALL {
        let (samples, sampler) = draw(&space, method, 1);
        for q in &samples {
            assert!(space.is_valid(q), "{method}: {q:?} is not valid");
        }
        let counts = sampler.counts();
        assert_eq!(counts.nodes, SAMPLES as u64, "{method}");
        assert!(
            counts.validity_checks >= SAMPLES as u64,
            "{method}: {counts:?}"
        );
        assert!(counts.attempts >= SAMPLES as u64, "{method}: {counts:?}");
    }
}

#[test]
fn basic_spends_one_check_per_attempt_and_no_clearance() {
    let space = boxes_2d();
    let (_, sampler) = draw(&space, Method::Basic, 2);
    let c = sampler.counts();
    assert_eq!(c.validity_checks, c.attempts);
    assert_eq!(c.clearance_queries, 0);
    assert!(
        c.attempts > SAMPLES as u64,
        "boxes-2d has obstacles, some draws collide"
    );
}

#[test]
fn obprm_samples_lie_within_one_step_of_an_obstacle() {
    let space = boxes_2d();
    let step = SamplerSettings::default().obprm_step;
    let (samples, _) = draw(&space, Method::Obprm, 3);
    for q in &samples {
        let c = space.signed_clearance(q);
        assert!(c > 0.0 && c <= step + 1e-12, "clearance {c} of {q:?}");
    }
}

#[test]
fn gauss_and_bridge_samples_lie_near_obstacles() {
    let space = boxes_2d();
    let (uniform, _) = draw(&space, Method::Basic, 4);
    let uniform_mean = mean(uniform.iter().map(|q| space.signed_clearance(q)));
    let settings = SamplerSettings::default();
    // The bridge test also finds the wide gaps between the obstacles of boxes-2d, whose
    // midpoints have more clearance than Gaussian pairs: a looser mean bound for it.
    for (method, sigma, share, mean_factor) in [
        (Method::Gauss, settings.gauss_sigma, 1.0, 0.5),
        // The node is the midpoint: at most half the bridge from either colliding end.
        (Method::Bridge, settings.bridge_sigma, 0.5, 0.75),
    ] {
        let (samples, _) = draw(&space, method, 4);
        // Six standard deviations on each of two axes bound every offset drawn here.
        let bound = share * 6.0 * sigma * 2f64.sqrt();
        for q in &samples {
            let c = space.signed_clearance(q);
            assert!(c <= bound, "{method}: clearance {c} of {q:?} above {bound}");
        }
        let m = mean(samples.iter().map(|q| space.signed_clearance(q)));
        assert!(
            m < mean_factor * uniform_mean,
            "{method}: mean clearance {m} vs uniform {uniform_mean}"
        );
    }
}

#[test]
fn bridge_samples_crowd_into_the_door() {
    // The doors of boxes-2d: x in [0.30, 0.36], y in (0.60, 0.63) and x in [0.64, 0.70],
    // y in (0.20, 0.225). Uniform sampling puts about 0.3% of its samples there; the
    // bridge test many more.
    let space = boxes_2d();
    let in_door = |q: &Vec<f64>| {
        ((0.30..=0.36).contains(&q[0]) && q[1] > 0.60 && q[1] < 0.63)
            || ((0.64..=0.70).contains(&q[0]) && q[1] > 0.20 && q[1] < 0.225)
    };
    let (bridge, _) = draw(&space, Method::Bridge, 5);
    let (basic, _) = draw(&space, Method::Basic, 5);
    let (b, u) = (
        bridge.iter().filter(|q| in_door(q)).count(),
        basic.iter().filter(|q| in_door(q)).count(),
    );
    assert!(b >= 5 * u.max(1), "bridge {b} vs uniform {u} in the door");
}

#[test]
fn maprm_samples_have_more_clearance_than_uniform_ones_and_are_local_maxima() {
    let space = boxes_2d();
    let h = SamplerSettings::default().maprm_step;
    let (medial, sampler) = draw(&space, Method::Maprm, 6);
    let (uniform, _) = draw(&space, Method::Basic, 6);
    let m = mean(medial.iter().map(|q| walled_clearance(&space, q)));
    let u = mean(uniform.iter().map(|q| walled_clearance(&space, q)));
    assert!(m > 1.3 * u, "MAPRM mean clearance {m} vs uniform {u}");
    assert!(sampler.counts().clearance_queries > SAMPLES as u64);
    // Near a local maximum: no point two steps away along an axis gains more than a step.
    for q in &medial {
        let here = walled_clearance(&space, q);
        for axis in 0..2 {
            for sign in [-2.0, 2.0] {
                let mut p = q.clone();
                p[axis] += sign * h;
                assert!(
                    walled_clearance(&space, &p) <= here + h + 1e-9,
                    "{q:?} climbs on"
                );
            }
        }
    }
}

#[test]
fn a_seed_gives_the_same_samples() {
    let space = boxes_2d();
    for method in Method::ALL {
        assert_eq!(
            draw(&space, method, 9).0,
            draw(&space, method, 9).0,
            "{method}"
        );
        assert_ne!(
            draw(&space, method, 9).0,
            draw(&space, method, 10).0,
            "{method}"
        );
    }
}

#[test]
fn samplers_give_up_after_their_attempts() {
    // No obstacle: OBPRM and the bridge test never find a colliding start; all obstacle:
    // nothing is valid.
    let empty = BoxesSpace::unit(2);
    let full = BoxesSpace::new(
        vec![0.0; 2],
        vec![1.0; 2],
        vec![AlignedBox::new(vec![0.0; 2], vec![1.0; 2])],
    )
    .unwrap();
    let settings = SamplerSettings {
        max_attempts: 500,
        ..SamplerSettings::default()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let cases = [
        (&empty, Method::Obprm),
        (&empty, Method::Bridge),
        (&empty, Method::Gauss),
        (&full, Method::Basic),
        (&full, Method::Gauss),
        (&full, Method::Maprm),
    ];
    for (space, method) in cases {
        let mut sampler = method.sampler(space, &settings).unwrap();
        let mut q = [0.0; 2];
        assert_eq!(
            sampler.generate(&mut rng, &mut q),
            Err(SampleError::GaveUp {
                method,
                attempts: 500
            })
        );
        assert_eq!(sampler.counts().attempts, 500);
    }
}

#[test]
fn wrong_output_length_and_bad_settings_are_errors() {
    let space = boxes_2d();
    let mut sampler = Method::Basic
        .sampler(&space, &SamplerSettings::default())
        .unwrap();
    let mut q = [0.0; 3];
    assert_eq!(
        sampler.generate(&mut ChaCha8Rng::seed_from_u64(0), &mut q),
        Err(SampleError::WrongLength {
            expected: 2,
            got: 3
        })
    );
    let bad = SamplerSettings {
        max_attempts: 0,
        ..SamplerSettings::default()
    };
    assert!(matches!(
        Method::Gauss.sampler(&space, &bad),
        Err(SampleError::InvalidSettings {
            field: "max_attempts",
            ..
        })
    ));
}

/// A real space without clearance queries: the unit disc, the straight-line planner.
struct Disc {
    lower: Vec<f64>,
    upper: Vec<f64>,
}

impl Visibility for Disc {
    fn visible(&self, p: &[f64], q: &[f64]) -> bool {
        self.is_valid(p) && self.is_valid(q) // the disc is convex
    }
}

impl StateSpace for Disc {
    fn state_dimension(&self) -> usize {
        2
    }
    fn lower(&self) -> &[f64] {
        &self.lower
    }
    fn upper(&self) -> &[f64] {
        &self.upper
    }
    fn is_valid(&self, q: &[f64]) -> bool {
        q[0] * q[0] + q[1] * q[1] <= 1.0
    }
    fn distance(&self, p: &[f64], q: &[f64]) -> f64 {
        ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt()
    }
}

#[test]
fn maprm_needs_clearance_and_the_others_work_on_any_space() {
    let disc = Disc {
        lower: vec![-1.0; 2],
        upper: vec![1.0; 2],
    };
    assert!(matches!(
        Method::Maprm.sampler(&disc, &SamplerSettings::default()),
        Err(SampleError::NoClearance)
    ));
    let space: &dyn StateSpace = &disc;
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    for method in [Method::Basic, Method::Obprm, Method::Gauss, Method::Bridge] {
        let mut sampler = method.sampler(space, &SamplerSettings::default()).unwrap();
        let mut q = [0.0; 2];
        sampler.generate(&mut rng, &mut q).unwrap();
        assert!(disc.is_valid(&q), "{method}");
    }
}

#[cfg(feature = "scene")]
#[test]
fn every_method_samples_valid_configurations_of_the_planar_hook() {
    // The parry3d robot scene: an L-shaped body among walls, C-space (x, y, theta).
    let scene = load_scene("hook-2d").expect("built-in robot scene");
    let space: &dyn StateSpace = &*scene.space;
    let settings = SamplerSettings {
        bounds_as_walls: false,
        ..SamplerSettings::default()
    };
    let mut mean_clearance = std::collections::HashMap::new();
    for method in Method::ALL {
        let mut sampler = method.sampler(space, &settings).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut clearances = Vec::new();
        for _ in 0..40 {
            let mut q = vec![0.0; 3];
            sampler.generate(&mut rng, &mut q).unwrap();
            assert!(space.is_valid(&q), "{method}: {q:?}");
            clearances.push(space.clearance(&q).unwrap());
        }
        if method == Method::Obprm {
            // One step (1% of the 9 x 4 rooms and of the turn) from a collision.
            for c in &clearances {
                assert!(*c < 0.2, "OBPRM clearance {c}");
            }
        }
        mean_clearance.insert(method, mean(clearances.into_iter()));
        let counts = sampler.counts();
        assert!(counts.validity_checks >= 40, "{method}: {counts:?}");
        assert_eq!(
            counts.clearance_queries > 0,
            method == Method::Maprm,
            "{method}"
        );
    }
    let uniform = mean_clearance[&Method::Basic];
    for method in [Method::Obprm, Method::Gauss, Method::Bridge] {
        assert!(
            mean_clearance[&method] < uniform,
            "{method}: {mean_clearance:?}"
        );
    }
    assert!(
        mean_clearance[&Method::Maprm] > uniform,
        "{mean_clearance:?}"
    );
}

#[cfg(feature = "scene")]
#[test]
fn with_the_local_planner_check_every_obprm_node_can_be_left() {
    // hook-2d's `safe` local planner refuses motions closer than 0.001 to an obstacle;
    // OBPRM's bisection lands nodes that close unless the check is on.
    let scene = load_scene("hook-2d").expect("built-in robot scene");
    let space: &dyn StateSpace = &*scene.space;
    let checked = SamplerSettings {
        bounds_as_walls: false,
        local_planner_check: true,
        ..SamplerSettings::default()
    };
    let mut sampler = Method::Obprm.sampler(space, &checked).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    for _ in 0..60 {
        let mut q = vec![0.0; 3];
        sampler.generate(&mut rng, &mut q).unwrap();
        assert!(space.is_valid(&q) && space.visible(&q, &q), "{q:?}");
    }
    // Without it, some valid OBPRM nodes are ones the planner cannot leave.
    let unchecked = SamplerSettings {
        local_planner_check: false,
        ..checked
    };
    let mut sampler = Method::Obprm.sampler(space, &unchecked).unwrap();
    let mut stuck = 0;
    for _ in 0..200 {
        let mut q = vec![0.0; 3];
        sampler.generate(&mut rng, &mut q).unwrap();
        stuck += !space.visible(&q, &q) as usize;
    }
    assert!(
        stuck > 0,
        "no OBPRM node closer than the planner's margin in 200"
    );
}
