//! Collision-checking speed on the `hook` scene (6-DOF rigid body).
//!
//! `cargo bench --bench bench_scene -- --json` prints one JSON object (times
//! are CPU time of the benchmark thread, per operation):
//! `validity_ns` (mean per validity check of a uniform random configuration, over
//! 1,000,000), `edge_ns_discrete` and `edge_ns_safe` (mean per straight-line check over the
//! same 10,000 random edges, each planner at the scene's default resolution / tolerance),
//! `missed_discrete` and `missed_safe` (edges a dense discrete reference at 1/100 of the
//! default resolution finds colliding but the planner accepts).
//!
//! The edges are those a PRM would try: from a valid uniform sample `p` to a valid `q`
//! drawn uniformly in the C-space ball of radius `RADIUS` around it (translation and
//! weighted rotation vector together: `q = (p_t + v_t, R_p * exp(v_r / w))` with `(v_t,
//! v_r)` uniform in the 6-ball and `w` the robot's rotation weight, so that
//! `distance(p, q) = |v| <= RADIUS`).
//!
//! Options: `--json`, `--validity-checks N` (default 1000000), `--edges N` (default
//! 10000), `--quick` (100000 and 1000), `--validity-only` (only `validity_ns`).

mod common;

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use roadmap_monitor::scene::{self, LocalPlanner};
use roadmap_monitor::space::StateSpace;
use std::time::Instant;

/// Neighbourhood radius, in the scene's C-space distance (the hook is 9 x 4 x 4 and the
/// robot reaches 0.94 from its origin).
const RADIUS: f64 = 1.0;

fn rotation_vector_compose(r: [f64; 3], w: [f64; 3]) -> [f64; 3] {
    use nalgebra::{UnitQuaternion, Vector3};
    let a = UnitQuaternion::from_scaled_axis(Vector3::new(r[0], r[1], r[2]));
    let b = UnitQuaternion::from_scaled_axis(Vector3::new(w[0], w[1], w[2]));
    let v = (a * b).scaled_axis();
    [v.x, v.y, v.z]
}

/// Nanoseconds this thread has run on a CPU (from `/proc/thread-self/schedstat`), so that
/// the figures do not count time the thread waited for a core on a loaded machine; falls
/// back to wall time where the file is missing.
fn cpu_ns(wall: Instant) -> f64 {
    std::fs::read_to_string("/proc/thread-self/schedstat")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse::<f64>().ok())
        .unwrap_or_else(|| wall.elapsed().as_nanos() as f64)
}

fn main() {
    let args = common::Args::from_env(
        "bench_scene",
        &["--validity-only"],
        &["--validity-checks", "--edges"],
    );
    let validity_checks: usize = args
        .value("--validity-checks", args.size(1_000_000, 100_000))
        .max(1);
    let edge_count: usize = args.value("--edges", args.size(10_000, 1_000)).max(1);
    let hook = scene::builtin("hook").expect("built-in");
    let space = hook.space();
    let mut rng = ChaCha8Rng::seed_from_u64(2026);
    let dim = space.state_dimension();

    // Validity checks on uniform samples (valid or not).
    let mut configs = Vec::with_capacity(validity_checks);
    let mut q = vec![0.0; dim];
    let (lo, hi) = (space.lower().to_vec(), space.upper().to_vec());
    for _ in 0..validity_checks {
        space.sample_uniform(&mut rng, &mut q);
        configs.push(q.clone());
    }
    let epoch = Instant::now();
    let started = cpu_ns(epoch);
    let mut valid = 0usize;
    for c in &configs {
        valid += space.is_valid(c) as usize;
    }
    let validity_ns = (cpu_ns(epoch) - started) / validity_checks as f64;
    let valid_fraction = valid as f64 / validity_checks as f64;
    if args.has("--validity-only") {
        args.print(&serde_json::json!({
            "scene": "hook",
            "validity_ns": validity_ns,
            "validity_checks": validity_checks,
            "valid_fraction": valid_fraction,
        }));
        return;
    }

    // Edges between valid samples within RADIUS.
    let w = space.robot().rotation_weight();
    let mut edges = Vec::with_capacity(edge_count);
    let mut p = vec![0.0; dim];
    while edges.len() < edge_count {
        space.sample_uniform(&mut rng, &mut p);
        if !space.is_valid(&p) {
            continue;
        }
        loop {
            let mut v = [0.0f64; 6];
            let mut n2 = 0.0;
            for x in v.iter_mut() {
                // Gaussian by Box-Muller, then normalized: a uniform direction.
                let (u1, u2): (f64, f64) = (rng.random(), rng.random());
                *x = (-2.0 * (1.0 - u1).ln()).sqrt() * (2.0 * std::f64::consts::PI * u2).cos();
                n2 += *x * *x;
            }
            let len = RADIUS * rng.random::<f64>().powf(1.0 / 6.0) / n2.sqrt();
            let mut q = p.clone();
            for i in 0..3 {
                q[i] += v[i] * len;
            }
            let r = rotation_vector_compose(
                [p[3], p[4], p[5]],
                [v[3] * len / w, v[4] * len / w, v[5] * len / w],
            );
            q[3..6].copy_from_slice(&r);
            let inside = q
                .iter()
                .zip(lo.iter().zip(&hi))
                .all(|(x, (a, b))| a <= x && x <= b);
            if inside && space.is_valid(&q) {
                edges.push((p.clone(), q));
                break;
            }
        }
    }

    let time = |planner: LocalPlanner| {
        space.reset_counts();
        let started = cpu_ns(epoch);
        let answers: Vec<bool> = edges
            .iter()
            .map(|(a, b)| space.edge(a, b, planner))
            .collect();
        ((cpu_ns(epoch) - started) / edge_count as f64, answers)
    };
    let (edge_ns_discrete, discrete) = time(hook.discrete());
    let per_edge_discrete = space.counts().validity_checks as f64 / edge_count as f64;
    let (edge_ns_safe, safe) = time(hook.safe());
    let per_edge_safe = space.counts().distance_checks as f64 / edge_count as f64;
    let dense_resolution = hook.resolution() / 100.0;
    let (reference_ns, reference) = time(LocalPlanner::Discrete {
        resolution: dense_resolution,
    });
    let missed = |answers: &[bool]| {
        answers
            .iter()
            .zip(&reference)
            .filter(|(a, r)| **a && !**r)
            .count()
    };
    let missed_discrete = missed(&discrete);
    let missed_safe = missed(&safe);
    let colliding = reference.iter().filter(|r| !**r).count();
    let safe_rejects_free = safe
        .iter()
        .zip(&reference)
        .filter(|(a, r)| !**a && **r)
        .count();
    args.print(&serde_json::json!({
        "scene": "hook",
        "validity_ns": validity_ns,
        "validity_checks": validity_checks,
        "valid_fraction": valid_fraction,
        "edges": edge_count,
        "edge_radius": RADIUS,
        "colliding_edges": colliding,
        "edge_ns_discrete": edge_ns_discrete,
        "edge_ns_safe": edge_ns_safe,
        "edge_ns_reference": reference_ns,
        "validity_checks_per_edge_discrete": per_edge_discrete,
        "distance_checks_per_edge_safe": per_edge_safe,
        "resolution": hook.resolution(),
        "tolerance": hook.tolerance(),
        "reference_resolution": dense_resolution,
        "missed_discrete": missed_discrete,
        "missed_safe": missed_safe,
        "safe_rejects_reference_free": safe_rejects_free,
    }));
}
