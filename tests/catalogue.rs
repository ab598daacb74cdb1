//! The scene catalogue and the one meaning of "uniform" (issue 15, item 2): every scene is
//! loaded in one place and keeps what it loaded; every uniform draw of the crate is the
//! space's `sample_uniform`, uniform over SO(3) for the rotations of the robot scenes;
//! and the sidecar samples witnesses in every scene, with typed refusals.

mod helpers;

use helpers::{assert_bad_input_quiet, binary};

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use roadmap_monitor::catalogue::{
    builtin_scene_json, builtin_scene_names, load_scene, parse_scene,
};
use roadmap_monitor::sampling::{Method, SamplerSettings, sample_nodes};
use roadmap_monitor::space::{StateSpace, sample_valid};
use roadmap_monitor::{BuildError, MonitorConfig};
use std::sync::Arc;

#[test]
fn every_builtin_scene_loads_once_and_keeps_what_it_loaded() {
    let names = builtin_scene_names();
    assert!(
        names.contains(&"boxes-2d") && names.contains(&"hook"),
        "{names:?}"
    );
    for name in names {
        let loaded = load_scene(name).unwrap();
        assert_eq!(loaded.name, name);
        let text = builtin_scene_json(name).expect("a built-in name has a text");
        assert_eq!(
            parse_scene(name, &text).unwrap().fingerprint,
            loaded.fingerprint,
            "{name}: the name and its text are one scene"
        );
        match (loaded.as_boxes(), loaded.robot()) {
            (Some(boxes), None) => {
                assert!(name.starts_with("boxes"), "{name}");
                assert_eq!(boxes.dimension(), loaded.space.state_dimension());
            }
            (None, Some(robot)) => {
                assert_eq!(robot.name(), name);
                // The robot scene is the very space loaded, not a second parse.
                let robot_space: Arc<dyn StateSpace + Send + Sync> = robot.space().clone();
                assert!(Arc::ptr_eq(&robot_space, &loaded.space), "{name}");
                assert!(robot.start().is_some() && robot.goal().is_some(), "{name}");
            }
            _ => panic!("{name}: a scene is boxes or a robot scene"),
        }
    }
}

#[test]
fn a_scene_file_is_read_and_refused_in_one_place() {
    let dir =
        std::env::temp_dir().join(format!("roadmap-monitor-catalogue-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("maze.json");
    std::fs::write(&path, builtin_scene_json("maze").unwrap()).unwrap();
    let from_file = load_scene(path.to_str().unwrap()).unwrap();
    assert_eq!(
        from_file.fingerprint,
        load_scene("maze").unwrap().fingerprint
    );
    assert!(from_file.robot().is_some());
    let unknown = parse_scene("odd.json", r#"{"type": "torus"}"#).unwrap_err();
    assert_eq!(unknown.source, "odd.json");
    assert!(
        unknown.message.contains("\"torus\"") && unknown.message.contains("planar"),
        "{unknown}"
    );
    let missing = load_scene("no-such-scene").unwrap_err().to_string();
    assert!(
        missing.contains("no-such-scene") && missing.contains("hook"),
        "{missing}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The rotation angle and its cosine of `draws` rotation vectors drawn by the space.
fn rotation_angles(space: &dyn StateSpace, draws: usize) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(15);
    let mut q = vec![0.0; space.state_dimension()];
    (0..draws)
        .map(|_| {
            space.sample_uniform(&mut rng, &mut q);
            for (i, x) in q.iter().enumerate() {
                assert!(
                    space.lower()[i] <= *x && *x <= space.upper()[i],
                    "value {i} = {x} outside the bounds"
                );
            }
            (q[3] * q[3] + q[4] * q[4] + q[5] * q[5]).sqrt()
        })
        .collect()
}

#[test]
fn robot_rotations_are_uniform_over_so3() {
    // Over SO(3) (the Haar measure) the rotation angle has density (1 - cos t) / pi on
    // [0, pi]: mean pi/2 + 2/pi, standard deviation 0.646; its cosine has mean -1/2 and
    // standard deviation 1/2 (the trace of a uniform rotation has mean 0). With 20,000
    // draws the tolerances are about six standard errors.
    for name in ["hook", "maze", "serial-walls"] {
        let loaded = load_scene(name).unwrap();
        let angles = rotation_angles(&*loaded.space, 20_000);
        let n = angles.len() as f64;
        assert!(
            angles.iter().all(|&t| t <= std::f64::consts::PI + 1e-9),
            "{name}"
        );
        let mean = angles.iter().sum::<f64>() / n;
        let mean_cos = angles.iter().map(|t| t.cos()).sum::<f64>() / n;
        let haar_mean = std::f64::consts::FRAC_PI_2 + 2.0 / std::f64::consts::PI;
        assert!((mean - haar_mean).abs() < 0.03, "{name}: mean angle {mean}");
        assert!(
            (mean_cos + 0.5).abs() < 0.02,
            "{name}: mean cosine {mean_cos}"
        );
    }
    // Uniform over the box of rotation vectors, as the samplers once drew, is far from it:
    // the check above tells the two apart.
    let mut rng = ChaCha8Rng::seed_from_u64(15);
    let mut v = [0.0; 3];
    let pi = std::f64::consts::PI;
    let box_mean = (0..20_000)
        .map(|_| {
            roadmap_monitor::space::uniform_in_bounds(&[-pi; 3], &[pi; 3], &mut rng, &mut v);
            let t = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt() % (2.0 * pi);
            if t > pi { 2.0 * pi - t } else { t }
        })
        .sum::<f64>()
        / 20_000.0;
    let haar_mean = std::f64::consts::FRAC_PI_2 + 2.0 / std::f64::consts::PI;
    assert!((box_mean - haar_mean).abs() > 0.1, "box mean {box_mean}");
}

#[test]
fn the_samplers_and_the_witnesses_draw_the_same_uniform() {
    // `basic` keeps each valid uniform draw; so do the witnesses. With the same seed
    // both give the same configurations, in the boxes scenes and the robot scenes alike.
    for name in ["boxes-2d", "hook", "hook-2d"] {
        let loaded = load_scene(name).unwrap();
        let settings = SamplerSettings {
            local_planner_check: false,
            ..SamplerSettings::default()
        };
        let nodes = sample_nodes(&*loaded.space, Method::Basic, &settings, 40, 9).unwrap();
        let witnesses = sample_valid(&*loaded.space, 40, 9, 1_000_000).unwrap();
        assert_eq!(nodes, witnesses, "{name}");
        let config = MonitorConfig::builder(loaded.space.state_dimension())
            .sample_witnesses(&*loaded.space, 40, 9)
            .build()
            .unwrap();
        let from_config: Vec<Vec<f64>> = config.witnesses().map(<[f64]>::to_vec).collect();
        assert_eq!(from_config, witnesses, "{name}");
    }
}

#[test]
fn witness_sampling_refusals_are_typed() {
    let hook = load_scene("hook").unwrap();
    let wrong = MonitorConfig::builder(2)
        .sample_witnesses(&*hook.space, 5, 1)
        .build()
        .unwrap_err();
    assert_eq!(
        wrong,
        BuildError::SamplerDimension {
            expected: 2,
            got: 6
        }
    );
    let full = parse_scene(
        "full",
        r#"{"type": "boxes", "lower": [0], "upper": [1], "obstacles": [{"lower": [0], "upper": [1]}]}"#,
    )
    .unwrap();
    let none = MonitorConfig::builder(1)
        .sample_witnesses(&*full.space, 3, 1)
        .build()
        .unwrap_err();
    assert_eq!(
        none,
        BuildError::WitnessSampling {
            requested: 3,
            attempts: 4000
        }
    );
    let err = sample_valid(&*full.space, 3, 1, 10).unwrap_err();
    assert_eq!((err.requested, err.found, err.attempts), (3, 0, 10));
}

#[test]
fn the_sidecar_samples_witnesses_in_a_robot_scene_and_names_the_flag_it_refuses() {
    // The witnesses of `hook` are drawn (a robot scene was refused here before); the
    // config is then refused for its fraction, before any shared memory is opened.
    let out = binary(&[
        "sidecar",
        "--scene",
        "hook",
        "--service",
        "catalogue-robot-witnesses",
        "--witness-count",
        "5",
        "--usable-fraction",
        "2",
    ]);
    assert_bad_input_quiet(&out, &["--usable-fraction", "[0, 1]"]);
    // A witness file whose witness lies outside the scene is named with the witness.
    let dir = std::env::temp_dir().join(format!(
        "roadmap-monitor-catalogue-w-{}",
        std::process::id()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("outside.json");
    std::fs::write(&path, r#"{"witnesses": [[0.5, 0.5], [2.0, 0.5]]}"#).unwrap();
    let file = path.to_str().unwrap();
    let out = binary(&[
        "sidecar",
        "--scene",
        "boxes-2d",
        "--service",
        "catalogue-outside-witness",
        "--witnesses",
        file,
    ]);
    assert_bad_input_quiet(&out, &[file, "witness 1"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[cfg(feature = "ipc")]
#[test]
fn a_sidecar_config_is_refused_with_the_builders_error() {
    use roadmap_monitor::ipc::{Sidecar, SidecarConfig, SidecarError};
    let mut config = SidecarConfig::new("catalogue-typed", load_scene("boxes-2d").unwrap());
    config.witnesses = vec![vec![0.5]];
    match Sidecar::new(config) {
        Err(SidecarError::Config(BuildError::Witness { index: 0, .. })) => {}
        Err(other) => panic!("{other}"),
        Ok(_) => panic!("a 1-D witness in a 2-D scene is refused"),
    }
}
