//! Snapshots: a run resumed from one equals the run that went on; bad snapshots are
//! errors, never panics.

use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use roadmap_monitor::log::{Snapshot, SnapshotError};
use roadmap_monitor::space::{AlignedBox, BoxesSpace};
use roadmap_monitor::{CheckpointReport, Criterion, Event, Monitor, MonitorConfig, UsableBasis};

/// A 2-D or 3-D box world with a few obstacles.
fn space(rng: &mut ChaCha8Rng, d: usize) -> BoxesSpace {
    let obstacles = (0..rng.random_range(0..4))
        .map(|_| {
            let lower: Vec<f64> = (0..d).map(|_| rng.random_range(0.0..0.8)).collect();
            let upper = lower
                .iter()
                .map(|l| l + rng.random_range(0.05..0.3))
                .collect();
            AlignedBox::new(lower, upper)
        })
        .collect();
    BoxesSpace::new(vec![0.0; d], vec![1.0; d], obstacles).unwrap()
}

fn point(rng: &mut ChaCha8Rng, d: usize) -> Vec<f64> {
    (0..d).map(|_| rng.random_range(0.0..1.0)).collect()
}

/// A planner-like stream: nodes with random (or counting) ids, edges to random earlier
/// nodes (some late, some repeated), removals of edges and nodes (and removed nodes added
/// back), checkpoints now and then.
fn stream(rng: &mut ChaCha8Rng, d: usize, nodes: usize) -> Vec<Event> {
    let counting_ids = rng.random_range(0..2) == 0;
    let removals = rng.random_range(0..2) == 0;
    let mut alive: Vec<(u64, Vec<f64>)> = Vec::new();
    let mut removed: Vec<(u64, Vec<f64>)> = Vec::new();
    let mut used = std::collections::HashSet::new();
    let mut edges: Vec<(u64, u64)> = Vec::new();
    let mut events = Vec::new();
    let pair = |a: u64, b: u64| (a.min(b), a.max(b));
    for i in 0..nodes {
        let id = if counting_ids && i < nodes / 2 {
            i as u64
        } else {
            rng.random_range(0..u64::MAX)
        };
        if !used.insert(id) {
            continue;
        }
        let q = point(rng, d);
        events.push(Event::Node { id, q: q.clone() });
        alive.push((id, q));
        let mut connect = |a: u64, b: u64, events: &mut Vec<Event>| {
            events.push(Event::Edge { a, b });
            if !edges.contains(&pair(a, b)) {
                edges.push(pair(a, b));
            }
        };
        if alive.len() > 1 {
            for _ in 0..rng.random_range(0..4) {
                let other = alive[rng.random_range(0..alive.len() - 1)].0;
                connect(id, other, &mut events);
            }
            if rng.random_range(0..5) == 0 && alive.len() > 2 {
                // A late edge between two older nodes.
                let a = alive[rng.random_range(0..alive.len() - 1)].0;
                let b = alive[rng.random_range(0..alive.len() - 1)].0;
                if a != b {
                    connect(a, b, &mut events);
                }
            }
        }
        if removals && !edges.is_empty() && rng.random_range(0..6) == 0 {
            let (a, b) = edges.swap_remove(rng.random_range(0..edges.len()));
            events.push(Event::RemoveEdge { a, b });
        }
        if removals && alive.len() > 2 && rng.random_range(0..12) == 0 {
            let gone = alive.swap_remove(rng.random_range(0..alive.len()));
            edges.retain(|&(a, b)| a != gone.0 && b != gone.0);
            events.push(Event::RemoveNode { id: gone.0 });
            removed.push(gone);
        }
        if !removed.is_empty() && rng.random_range(0..10) == 0 {
            let back = removed.swap_remove(rng.random_range(0..removed.len()));
            events.push(Event::Node {
                id: back.0,
                q: back.1.clone(),
            });
            alive.push(back);
        }
        if rng.random_range(0..6) == 0 {
            events.push(Event::Checkpoint);
        }
    }
    events.push(Event::Checkpoint);
    events
}

fn config(rng: &mut ChaCha8Rng, space: &BoxesSpace, d: usize) -> MonitorConfig {
    let count = [0, 1, 5, 70][rng.random_range(0..4)];
    let mut witnesses = Vec::new();
    while witnesses.len() < count {
        let p = point(rng, d);
        if space.is_free(&p) {
            witnesses.push(p);
        }
    }
    MonitorConfig::builder(d)
        .usable_fraction([0.0, 0.01, 0.3, 1.0][rng.random_range(0..4)])
        .usable_basis(if rng.random_range(0..2) == 0 {
            UsableBasis::Largest
        } else {
            UsableBasis::Total
        })
        .witnesses(witnesses)
        .criterion(Criterion::spec(2, 0.05, 0.2) | Criterion::node_cap(10_000))
        .build()
        .unwrap()
}

fn apply_all(monitor: &mut Monitor<&BoxesSpace>, events: &[Event]) -> Vec<CheckpointReport> {
    events
        .iter()
        .filter_map(|e| monitor.apply(e).unwrap())
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn resumed_equals_uninterrupted(seed in any::<u64>(), nodes in 1usize..120, cut in 0.0f64..1.0, d in 2usize..4) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let space = space(&mut rng, d);
        let config = config(&mut rng, &space, d);
        let events = stream(&mut rng, d, nodes);
        let split = (cut * events.len() as f64) as usize;

        let mut whole = Monitor::new(config.clone(), &space).unwrap();
        let expected = apply_all(&mut whole, &events);

        let mut first = Monitor::new(config, &space).unwrap();
        let mut reports = apply_all(&mut first, &events[..split]);
        let mut file = Vec::new();
        first.save_snapshot(&mut file).unwrap();
        drop(first);
        let mut resumed = Monitor::restore(Snapshot::read_from(&file[..]).unwrap(), &space).unwrap();
        reports.extend(apply_all(&mut resumed, &events[split..]));

        prop_assert_eq!(&reports, &expected);
        prop_assert_eq!(resumed.oracle_calls(), whole.oracle_calls());
        prop_assert_eq!(resumed.figures(), whole.figures());
        prop_assert_eq!(resumed.checkpoint_details(), whole.checkpoint_details());
        prop_assert_eq!(resumed.history(), whole.history());
    }

    /// Any byte flipped: an error (the CRC, or the checks after it), never a panic.
    #[test]
    fn a_flipped_snapshot_byte_is_an_error(seed in any::<u64>(), at in any::<prop::sample::Index>(), mask in 1u8..=255) {
        let (space, bytes) = sample_snapshot(seed);
        let mut bad = bytes.clone();
        let i = at.index(bad.len());
        bad[i] ^= mask;
        let restored = Snapshot::read_from(&bad[..]).and_then(|s| Monitor::restore(s, &space));
        prop_assert!(restored.is_err());
    }

    /// A payload changed and its CRC fixed up (a forged or buggy snapshot): restore
    /// either refuses it or gives a monitor that keeps working without a panic.
    #[test]
    fn a_forged_payload_never_panics(seed in any::<u64>(), edits in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..4)) {
        let (space, bytes) = sample_snapshot(seed);
        let mut payload = bytes[24..].to_vec();
        for (at, value) in &edits {
            let i = at.index(payload.len());
            payload[i] = *value;
        }
        let mut forged = bytes[..24].to_vec();
        forged[12..20].copy_from_slice(&(payload.len() as u64).to_le_bytes());
        forged[20..24].copy_from_slice(&crc32fast::hash(&payload).to_le_bytes());
        forged.extend_from_slice(&payload);
        if let Ok(mut monitor) = Snapshot::read_from(&forged[..]).and_then(|s| Monitor::restore(s, &space)) {
            let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 1);
            let d = monitor.config().dimension();
            let events = stream(&mut rng, d, 20);
            for e in &events {
                let _ = monitor.apply(e);
            }
            let _ = monitor.checkpoint_details();
            let _ = monitor.figures();
        }
    }
}

fn sample_snapshot(seed: u64) -> (BoxesSpace, Vec<u8>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let space = space(&mut rng, 2);
    let config = MonitorConfig::builder(2)
        .witnesses(
            (0..70)
                .map(|i| vec![(i as f64 + 0.5) / 70.0, 0.999])
                .collect(),
        )
        .build()
        .unwrap();
    let mut monitor = Monitor::new(config, &space).unwrap();
    apply_all(&mut monitor, &stream(&mut rng, 2, 30));
    // Nodes since the last checkpoint: pending witness work is part of the state too.
    monitor.add_node(u64::MAX, &[0.5, 0.999]).unwrap();
    let mut bytes = Vec::new();
    monitor.save_snapshot(&mut bytes).unwrap();
    drop(monitor);
    (space, bytes)
}

#[test]
fn cut_and_foreign_snapshots_are_errors() {
    let (space, bytes) = sample_snapshot(7);
    for cut in 0..bytes.len() {
        let result = Snapshot::read_from(&bytes[..cut]);
        match result {
            Err(SnapshotError::Truncated { .. }) => assert!(cut > 0),
            Err(SnapshotError::NotASnapshot) => assert_eq!(cut, 0),
            other => panic!("cut {cut}: {other:?}"),
        }
    }
    assert!(Monitor::restore(Snapshot::read_from(&bytes[..]).unwrap(), &space).is_ok());
    assert!(matches!(
        Monitor::restore(
            Snapshot::read_from(&bytes[..]).unwrap(),
            BoxesSpace::unit(3)
        ),
        Err(SnapshotError::VisibilityDimension {
            expected: 2,
            got: 3
        })
    ));
    // A space whose bounds leave a witness out.
    let small = BoxesSpace::new(vec![0.0, 0.0], vec![1.0, 0.5], vec![]).unwrap();
    assert!(matches!(
        Monitor::restore(Snapshot::read_from(&bytes[..]).unwrap(), &small),
        Err(SnapshotError::WitnessOutOfBounds { index: 0 })
    ));
    let mut v2 = bytes.clone();
    v2[8] = 9;
    assert!(matches!(
        Snapshot::read_from(&v2[..]),
        Err(SnapshotError::Unsupported { version: 9, .. })
    ));
    // A length field far beyond the file allocates nothing: a cut.
    let mut huge = bytes[..24].to_vec();
    huge[12..20].copy_from_slice(&u64::MAX.to_le_bytes());
    assert!(matches!(
        Snapshot::read_from(&huge[..]),
        Err(SnapshotError::Truncated { .. })
    ));
}

/// The monitor asks only about configurations inside the bounds (`visible_inside`), so a
/// restore into a space that leaves a node out is refused, naming the node.
#[test]
fn restore_refuses_a_node_outside_the_new_bounds() {
    let config = MonitorConfig::builder(2)
        .witnesses(vec![vec![0.25, 0.25]])
        .build()
        .unwrap();
    let unit = BoxesSpace::unit(2);
    let mut monitor = Monitor::new(config, &unit).unwrap();
    monitor.add_node(3, &[0.25, 0.1]).unwrap();
    monitor.add_node(7, &[0.25, 0.9]).unwrap();
    let small = BoxesSpace::new(vec![0.0, 0.0], vec![1.0, 0.5], vec![]).unwrap();
    let refused = Monitor::restore(monitor.snapshot(), &small);
    assert!(matches!(
        refused,
        Err(SnapshotError::NodeOutOfBounds { id: 7 })
    ));
    assert_eq!(
        refused.err().unwrap().to_string(),
        "snapshot: node 7 is outside the visibility's bounds"
    );
    assert!(Monitor::restore(monitor.snapshot(), &unit).is_ok());
}
