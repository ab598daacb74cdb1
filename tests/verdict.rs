//! The statistical claims of the verdict, tested for what they claim by simulation
//! against a known truth: the coverage and connectivity intervals hold their confidence,
//! the confident rule stops wrongly at most `delta` of the time, and the free-space
//! components of a boxes scene are sound.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use roadmap_monitor::catalogue::load_scene;
use roadmap_monitor::criteria::{CONFIDENT_BOUND, QuietRun, quiet_evidence};
use roadmap_monitor::space::{AlignedBox, BoxesSpace};
use roadmap_monitor::{CheckpointStats, Criterion, Monitor, MonitorConfig, Visibility};

/// A square with a wall across it that has a gap near the top.
fn walled_square() -> BoxesSpace {
    BoxesSpace::new(
        vec![0.0, 0.0],
        vec![1.0, 1.0],
        vec![
            AlignedBox::new(vec![0.45, 0.0], vec![0.55, 0.8]),
            AlignedBox::new(vec![0.2, 0.3], vec![0.3, 0.4]),
        ],
    )
    .unwrap()
}

fn uniform_free(space: &BoxesSpace, rng: &mut ChaCha8Rng) -> Vec<f64> {
    loop {
        let q = vec![rng.random::<f64>(), rng.random::<f64>()];
        if space.is_free(&q) {
            return q;
        }
    }
}

/// A roadmap of two components, each a chain of nodes: its nodes and edges.
struct Roadmap {
    groups: Vec<Vec<Vec<f64>>>,
}

impl Roadmap {
    fn feed<V: Visibility>(&self, monitor: &mut Monitor<V>) {
        let mut id = 0u64;
        for group in &self.groups {
            let first = id;
            for q in group {
                monitor.add_node(id, q).unwrap();
                if id > first {
                    monitor.add_edge(id - 1, id).unwrap();
                }
                id += 1;
            }
        }
    }

    /// Which groups a witness sees, by the definition (some node visible).
    fn seen(&self, space: &BoxesSpace, w: &[f64]) -> Vec<bool> {
        self.groups
            .iter()
            .map(|g| g.iter().any(|n| space.visible(w, n)))
            .collect()
    }

    /// True coverage and connectivity from a very large witness set (both groups are
    /// usable: of equal size).
    fn truth(&self, space: &BoxesSpace, samples: usize) -> (f64, f64) {
        let mut rng = ChaCha8Rng::seed_from_u64(999);
        let (mut a, mut b, mut ab, mut any) = (0f64, 0f64, 0f64, 0f64);
        for _ in 0..samples {
            let w = uniform_free(space, &mut rng);
            let s = self.seen(space, &w);
            a += s[0] as u8 as f64;
            b += s[1] as u8 as f64;
            ab += (s[0] && s[1]) as u8 as f64;
            any += (s[0] || s[1]) as u8 as f64;
        }
        let n = samples as f64;
        let pairs = |k: f64| k * (k - 1.0) / 2.0;
        let all = pairs(n);
        (any / n, (pairs(a) + pairs(b) - pairs(ab)) / all)
    }
}

fn roadmaps() -> Vec<(&'static str, Roadmap)> {
    vec![
        (
            "two rooms, partly seen",
            Roadmap {
                groups: vec![
                    vec![vec![0.1, 0.1], vec![0.1, 0.2], vec![0.15, 0.25]],
                    vec![vec![0.9, 0.1], vec![0.8, 0.15], vec![0.9, 0.2]],
                ],
            },
        ),
        (
            "nearly everything seen",
            Roadmap {
                groups: vec![
                    vec![
                        vec![0.1, 0.9],
                        vec![0.35, 0.9],
                        vec![0.5, 0.9],
                        vec![0.1, 0.1],
                        vec![0.4, 0.1],
                        vec![0.1, 0.5],
                    ],
                    vec![
                        vec![0.7, 0.1],
                        vec![0.9, 0.1],
                        vec![0.9, 0.5],
                        vec![0.7, 0.5],
                        vec![0.9, 0.9],
                        vec![0.6, 0.85],
                    ],
                ],
            },
        ),
    ]
}

/// Over 1,000 independent witness sets, the intervals hold the truth at least as often
/// as their confidence says, less 2 points.
#[test]
fn intervals_hold_their_confidence() {
    let space = walled_square();
    for (name, roadmap) in roadmaps() {
        let (true_coverage, true_connectivity) = roadmap.truth(&space, 40_000);
        assert!(
            true_coverage > 0.2 && true_connectivity > 0.05,
            "{name}: a degenerate truth {true_coverage} {true_connectivity}"
        );
        for confidence in [0.9, 0.95] {
            let trials = 1000;
            let (mut coverage_hits, mut connectivity_hits) = (0, 0);
            let mut rng = ChaCha8Rng::seed_from_u64(1);
            for _ in 0..trials {
                let witnesses: Vec<Vec<f64>> =
                    (0..100).map(|_| uniform_free(&space, &mut rng)).collect();
                let config = MonitorConfig::builder(2)
                    .witnesses(witnesses)
                    .confidence(confidence)
                    .build()
                    .unwrap();
                let mut monitor = Monitor::new(config, &space).unwrap();
                roadmap.feed(&mut monitor);
                let f = monitor.figures();
                assert_eq!(f.usable_components, 2);
                assert!(f.coverage_low <= f.coverage && f.coverage <= f.coverage_high);
                assert!(
                    f.connectivity_low <= f.connectivity && f.connectivity <= f.connectivity_high
                );
                coverage_hits +=
                    (f.coverage_low <= true_coverage && true_coverage <= f.coverage_high) as u32;
                connectivity_hits += (f.connectivity_low <= true_connectivity
                    && true_connectivity <= f.connectivity_high)
                    as u32;
            }
            let floor = confidence - 0.02;
            eprintln!(
                "{name} at {confidence}: coverage {} connectivity {} of {trials} (truth {true_coverage:.3} {true_connectivity:.3})",
                coverage_hits, connectivity_hits
            );
            let coverage_rate = coverage_hits as f64 / trials as f64;
            let connectivity_rate = connectivity_hits as f64 / trials as f64;
            assert!(
                coverage_rate >= floor,
                "{name} at {confidence}: coverage interval held {coverage_rate} (truth {true_coverage})"
            );
            assert!(
                connectivity_rate >= floor,
                "{name} at {confidence}: connectivity interval held {connectivity_rate} (truth {true_connectivity})"
            );
        }
    }
}

/// Checkpoints of 50 nodes where node `k` (counted from 0) makes progress with chance
/// `chance(k)`.
fn simulated_history(
    chance: impl Fn(u64) -> f64,
    checkpoints: usize,
    rng: &mut ChaCha8Rng,
) -> Vec<CheckpointStats> {
    let quiet = CheckpointStats {
        witnesses: 100,
        witness_connectable: 80,
        coverage: 0.8,
        witness_queries: 1500,
        connectivity: 1500.0 / 4950.0,
        usable_components: 2,
        new_nodes: 50,
        ..Default::default()
    };
    (0..checkpoints as u64)
        .map(|i| {
            let events = (50 * i..50 * (i + 1))
                .filter(|&k| rng.random::<f64>() < chance(k))
                .count() as u64;
            CheckpointStats {
                revealing: if i == 0 { 50 } else { events },
                nodes: 50 * (i + 1),
                ..quiet
            }
        })
        .collect()
}

/// How many of `trials` simulated runs the rule stops in, checked at every checkpoint.
fn false_stops(
    rule: &Criterion,
    chance: impl Fn(u64) -> f64 + Copy,
    checkpoints: usize,
    trials: usize,
    seed: u64,
) -> usize {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..trials)
        .filter(|_| {
            let history = simulated_history(chance, checkpoints, &mut rng);
            (1..=history.len()).any(|i| rule.evaluate(&history[..i]).holds)
        })
        .count()
}

/// The confident rule's claim: if every node still had a chance of at least `bound` to
/// make progress, it stops (anywhere in the run, checked at every checkpoint) at most
/// `delta` of the time. Simulated with the chance exactly `bound`, and with a chance that
/// falls over the run from 0.3 towards `bound`, at the default bound and at 0.01, over
/// runs 100 times longer than `1 / bound`.
#[test]
fn confident_rule_stops_wrongly_at_most_delta_of_the_time() {
    let delta = 0.05;
    let trials = 2000;
    for (bound, checkpoints) in [(0.01, 200), (0.002, 1000)] {
        let rule = Criterion::confident(delta, bound, 0.05).unwrap();
        let exact = false_stops(&rule, |_| bound, checkpoints, trials, 7);
        let falling = false_stops(
            &rule,
            |k| bound + (0.3 - bound) * (-(k as f64) * bound / 2.0).exp(),
            checkpoints,
            trials,
            8,
        );
        eprintln!(
            "bound {bound}: stopped wrongly in {exact} of {trials} runs at the bound, {falling} with a falling chance"
        );
        // delta plus three standard errors of the simulation.
        let ceiling = delta + 3.0 * (delta * (1.0 - delta) / trials as f64).sqrt();
        for (what, wrong) in [("exact", exact), ("falling", falling)] {
            let rate = wrong as f64 / trials as f64;
            assert!(
                rate <= ceiling,
                "bound {bound}, {what}: stopped wrongly in {rate} of the runs"
            );
        }
    }

    // And it does stop once progress has ended: exactly when the quiet run reaches what
    // the bound needs after the last progress (at most one checkpoint later).
    let (delta, bound) = (0.05, 0.01);
    let rule = Criterion::confident(delta, bound, 0.05).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let mut history = simulated_history(|_| 0.2, 10, &mut rng);
    history.extend(simulated_history(|_| 0.0, 60, &mut rng).into_iter().skip(1));
    let stop = (1..=history.len())
        .find(|&i| rule.evaluate(&history[..i]).converged)
        .expect("the rule stops after a long quiet run");
    let quiet = 50 * (stop as u64 - 10);
    let needed = roadmap_monitor::criteria::confident_quiet_nodes(500, delta, bound);
    assert!(
        quiet >= needed && quiet < needed + 50,
        "{quiet} vs {needed}"
    );
}

/// The smallest chance the quiet run rules out, as the monitor reports it (kept checkpoint
/// by checkpoint by `QuietRun`, equal at every checkpoint to `quiet_evidence` recomputed
/// from the history), is anytime-valid: over runs whose every node makes progress with
/// chance `p`, it falls to `p` or below (at some checkpoint of the run) at most `delta` of
/// the time; and once progress ends it falls like `(ln(1 / delta) + ln 3) / quiet nodes`.
#[test]
fn ruled_out_chance_is_anytime_valid() {
    let (delta, bound) = (0.05, 0.002);
    let trials = 2000;
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for p in [0.002, 0.01] {
        let mut wrong = 0;
        for trial in 0..trials {
            let history = simulated_history(|_| p, 400, &mut rng);
            let mut run = QuietRun::default();
            let mut ruled_out = false;
            for (i, stats) in history.iter().enumerate() {
                run.push(stats);
                let reported = run.evidence(delta, bound);
                // The oracle is quadratic in the run: every 50th run is checked by it.
                if trial % 50 == 0 {
                    assert_eq!(reported, quiet_evidence(&history[..=i], delta, bound));
                }
                ruled_out |= reported.ruled_out_chance <= p;
            }
            wrong += ruled_out as u32;
        }
        let rate = f64::from(wrong) / trials as f64;
        eprintln!("chance {p}: ruled out wrongly in {wrong} of {trials} runs");
        let ceiling = delta + 3.0 * (delta * (1.0 - delta) / trials as f64).sqrt();
        assert!(rate <= ceiling, "chance {p}: ruled out wrongly in {rate}");
    }
    let mut history = simulated_history(|_| 0.3, 2, &mut rng);
    history.extend(
        simulated_history(|_| 0.0, 101, &mut rng)
            .into_iter()
            .skip(1),
    );
    let e = QuietRun::from_history(&history).evidence(delta, bound);
    assert_eq!(e, quiet_evidence(&history, delta, bound));
    assert_eq!((e.last_progress, e.quiet_nodes), (100, 5000));
    let approx = ((1.0 / delta).ln() + 3f64.ln()) / 5000.0;
    assert!(
        e.ruled_out_chance < approx && e.ruled_out_chance > 0.5 * approx,
        "{} vs {approx}",
        e.ruled_out_chance
    );
}

/// A monitor's reports carry the quiet figures of its own history, at its criterion's
/// parameters.
#[test]
fn the_monitor_reports_the_evidence_of_its_history() {
    let space = walled_square();
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    for (criterion, (delta, bound)) in [
        (Criterion::confident(0.1, 0.02, 0.0).unwrap(), (0.1, 0.02)),
        (Criterion::spec_default(), (0.05, CONFIDENT_BOUND)),
    ] {
        let config = MonitorConfig::builder(2)
            .sample_witnesses(&space, 40, 3)
            .criterion(criterion)
            .build()
            .unwrap();
        let mut monitor = Monitor::new(config, &space).unwrap();
        let (mut went_quiet, mut nodes) = (false, Vec::<Vec<f64>>::new());
        for id in 0..600u64 {
            let q = uniform_free(&space, &mut rng);
            monitor.add_node(id, &q).unwrap();
            for (j, p) in nodes.iter().enumerate() {
                let near = p.iter().zip(&q).map(|(a, b)| (a - b).powi(2)).sum::<f64>() < 0.04;
                if near && space.visible(p, &q) {
                    monitor.add_edge(j as u64, id).unwrap();
                }
            }
            nodes.push(q);
            if id % 20 == 19 {
                let report = monitor.checkpoint();
                let e = quiet_evidence(monitor.history(), delta, bound);
                assert_eq!(
                    (report.ruled_out_chance, report.quiet_nodes),
                    (e.ruled_out_chance, e.quiet_nodes)
                );
                went_quiet |= e.quiet_nodes > 0;
            }
        }
        assert!(went_quiet);
    }
}

/// Nothing is left to gain: coverage and connectivity within the tolerance of 1.
#[test]
fn confident_rule_stops_when_no_material_gain_is_left() {
    let rule = Criterion::confident_default();
    let full = CheckpointStats {
        witnesses: 100,
        witness_connectable: 100,
        coverage: 1.0,
        witness_queries: 4800,
        connectivity: 4800.0 / 4950.0,
        usable_components: 1,
        revealing: 3,
        new_nodes: 50,
        nodes: 50,
        ..Default::default()
    };
    assert!(
        !rule.evaluate(&[full]).holds,
        "one checkpoint is not enough"
    );
    assert!(rule.evaluate(&[full, full]).converged);
    let short = CheckpointStats {
        witness_queries: 4000,
        connectivity: 4000.0 / 4950.0,
        ..full
    };
    assert!(!rule.evaluate(&[short, short]).holds);
}

/// The quiet test speaks for the planner's sampler: while witnesses that no node sees
/// could still add more than the tolerance, a quiet run does not stop the rule, however
/// long; at most the tolerance, it stops where it would with every witness reached.
#[test]
fn confident_rule_waits_while_unreached_witnesses_hide_a_material_gain() {
    let rule = Criterion::confident_default();
    let quiet = CheckpointStats {
        witnesses: 100,
        witness_connectable: 96,
        coverage: 0.96,
        witness_queries: 2300,
        connectivity: 2300.0 / 4950.0,
        usable_components: 2,
        new_nodes: 50,
        ..Default::default()
    };
    let stop_at = |unreached: u64| {
        let quiet = CheckpointStats {
            witness_unreached: unreached,
            ..quiet
        };
        let mut history = vec![CheckpointStats {
            revealing: 50,
            ..quiet
        }];
        for _ in 0..400 {
            if rule.evaluate(&history).converged {
                return Some(history.len());
            }
            history.push(quiet);
        }
        None
    };
    let reached = stop_at(0).expect("a long quiet run stops the rule");
    // Two of 100 unreached could add 197 / 4950 = 0.040 of connectivity: immaterial.
    assert_eq!(stop_at(2), Some(reached));
    // Three could add 294 / 4950 = 0.059.
    assert_eq!(stop_at(3), None);
    let gain = |u| {
        CheckpointStats {
            witness_unreached: u,
            ..quiet
        }
        .unreached_gain()
    };
    assert!((gain(3) - 294.0 / 4950.0).abs() < 1e-12 && gain(100) == 1.0);
}

/// A witness behind a sealed wall that no node sees is unreached; one node beside it
/// reaches it, though that node's component is too small to be usable.
#[test]
fn the_monitor_counts_unreached_witnesses() {
    let space = BoxesSpace::new(
        vec![0.0, 0.0],
        vec![1.0, 1.0],
        vec![AlignedBox::new(vec![0.45, 0.0], vec![0.55, 1.0])],
    )
    .unwrap();
    let config = MonitorConfig::builder(2)
        .witnesses(vec![vec![0.2, 0.5], vec![0.8, 0.5]])
        .usable_fraction(0.5)
        .build()
        .unwrap();
    let mut m = Monitor::new(config, &space).unwrap();
    for (id, y) in (0..4).zip([0.2, 0.4, 0.6, 0.8]) {
        m.add_node(id, &[0.2, y]).unwrap();
        if id > 0 {
            m.add_edge(id - 1, id).unwrap();
        }
    }
    m.checkpoint();
    assert_eq!(m.history().last().unwrap().witness_unreached, 1);
    m.add_node(9, &[0.8, 0.2]).unwrap();
    let r = m.checkpoint();
    assert_eq!(
        r.figures.witness_connectable, 1,
        "the lone node is not usable"
    );
    assert_eq!(m.history().last().unwrap().witness_unreached, 0);
}

/// Two free points that see each other are in one free-space component; the built-in
/// boxes scenes are connected; a wall of zero thickness splits a square.
#[test]
fn free_space_components_are_sound() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for scene in 0..40 {
        let d = 2 + scene % 2;
        let obstacles: Vec<AlignedBox> = (0..6)
            .map(|_| {
                let lo: Vec<f64> = (0..d).map(|_| rng.random::<f64>() * 0.8).collect();
                let hi: Vec<f64> = lo
                    .iter()
                    .map(|l| l + 0.05 + rng.random::<f64>() * 0.3)
                    .collect();
                AlignedBox::new(lo, hi)
            })
            .collect();
        let space = BoxesSpace::new(vec![0.0; d], vec![1.0; d], obstacles).unwrap();
        let free = space.free_space_components().unwrap();
        for _ in 0..300 {
            let p: Vec<f64> = (0..d).map(|_| rng.random()).collect();
            let q: Vec<f64> = (0..d).map(|_| rng.random()).collect();
            if !space.is_free(&p) || !space.is_free(&q) {
                assert!(space.is_free(&p) != free.component_of(&p).is_none());
                continue;
            }
            let (a, b) = (free.component_of(&p), free.component_of(&q));
            assert!(a.is_some() && b.is_some());
            if space.visible(&p, &q) {
                assert_eq!(a, b, "scene {scene}: visible points in two components");
            }
        }
    }
    for name in ["boxes-2d", "boxes-4d"] {
        let scene = load_scene(name).unwrap();
        let boxes = scene.as_boxes().expect("a boxes scene");
        assert_eq!(boxes.free_space_components().unwrap().count(), 1, "{name}");
    }
    let split = BoxesSpace::new(
        vec![0.0, 0.0],
        vec![1.0, 1.0],
        vec![AlignedBox::new(vec![0.5, 0.0], vec![0.5, 1.0])],
    )
    .unwrap();
    let free = split.free_space_components().unwrap();
    assert_eq!(free.count(), 2);
    let with_gap = BoxesSpace::new(
        vec![0.0, 0.0],
        vec![1.0, 1.0],
        vec![AlignedBox::new(vec![0.5, 0.0], vec![0.5, 0.9])],
    )
    .unwrap();
    assert_eq!(with_gap.free_space_components().unwrap().count(), 1);
}
