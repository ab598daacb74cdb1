//! A small PRM that links the monitor into its loop and stops when it says converged.
//!
//! `cargo run --release --example planner_loop`
//!
//! Uniform samples in the built-in `boxes-2d` scene, each connected to its 8 nearest
//! visible earlier nodes; a checkpoint every 100 nodes; 200 witnesses. The monitor's
//! default criterion (docs/metrics.md §3b) decides when to stop; 20,000 nodes is the budget.

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use roadmap_monitor::catalogue::load_scene;
use roadmap_monitor::space::BoxesSpace;
use roadmap_monitor::{Criterion, Monitor, MonitorConfig, Visibility};

/// Connection radius: a PRM tries only nearby nodes.
const RADIUS: f64 = 0.15;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let scene = load_scene("boxes-2d")?;
    let space: &BoxesSpace = scene.as_boxes().expect("boxes-2d is a boxes scene");
    let config = MonitorConfig::builder(2)
        .sample_witnesses(space, 200, 1)
        .criterion(Criterion::spec_default() | Criterion::node_cap(20_000))
        .build()?;
    let mut monitor = Monitor::new(config, space)?;

    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let mut nodes: Vec<[f64; 2]> = Vec::new();
    let mut by_distance: Vec<(f64, usize)> = Vec::new();
    while !monitor.should_stop() {
        let q = [rng.random_range(0.0..1.0), rng.random_range(0.0..1.0)];
        if !space.is_free(&q) {
            continue;
        }
        let id = nodes.len() as u64;
        monitor.add_node(id, &q)?;
        by_distance.clear();
        by_distance.extend(
            nodes
                .iter()
                .enumerate()
                .map(|(j, p)| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2), j)),
        );
        by_distance.sort_by(|a, b| a.0.total_cmp(&b.0));
        let neighbours: Vec<u64> = by_distance
            .iter()
            .take_while(|(d2, _)| *d2 <= RADIUS * RADIUS)
            .filter(|(_, j)| space.visible(&q, &nodes[*j]))
            .take(8)
            .map(|(_, j)| *j as u64)
            .collect();
        monitor.add_edges(id, &neighbours)?;
        nodes.push(q);
        if nodes.len().is_multiple_of(100) {
            let r = monitor.checkpoint();
            println!(
                "checkpoint {:>3}: {:>5} nodes, {:>3} components ({} usable), coverage {:.3}, connectivity {:.3}, revealing {:>3}, trapped {:>2}{}",
                r.checkpoint,
                r.figures.nodes,
                r.figures.components,
                r.figures.usable_components,
                r.figures.coverage,
                r.figures.connectivity,
                r.revealing,
                r.trapped,
                r.stopped_by
                    .as_deref()
                    .map(|s| format!("  -> stop ({s})"))
                    .unwrap_or_default()
            );
        }
    }
    println!(
        "{} after {} nodes, {} visibility queries by the monitor",
        if monitor.converged() {
            "converged"
        } else {
            "stopped at the node cap"
        },
        monitor.nodes(),
        monitor.oracle_calls()
    );
    Ok(())
}
