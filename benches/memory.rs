//! What witnesses cost in memory: the monitor's peak heap with `W` witnesses against the
//! same run with none, side by side in one process, per witness.
//!
//! `cargo bench --bench memory -- --json [--quick] [--witnesses N] [--nodes N]`
//!
//! The workload: the built-in `boxes-2d` scene, a PRM of uniform samples each connected to
//! its 10 nearest visible earlier nodes, a checkpoint every 200 nodes. Target:
//! `bytes_per_witness` <= 2,000 at 100,000 witnesses.

mod common;

use common::Args;
use roadmap_monitor::catalogue::load_scene;
use roadmap_monitor::sampling::{Connect, Method, Prm, SamplerSettings, sample_nodes};
use roadmap_monitor::{Criterion, Monitor, MonitorConfig};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// The system allocator, counting the bytes in use and their peak.
struct Counting;

static IN_USE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: the caller's contract is passed on to the system allocator unchanged.
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            let now = IN_USE.fetch_add(layout.size(), Ordering::Relaxed) + layout.size();
            PEAK.fetch_max(now, Ordering::Relaxed);
        }
        p
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `alloc` above with this layout.
        unsafe { System.dealloc(ptr, layout) };
        IN_USE.fetch_sub(layout.size(), Ordering::Relaxed);
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// Peak heap bytes above what was in use before, of one monitored run.
fn peak_of_run(witnesses: &[Vec<f64>], nodes: u64) -> (usize, f64, f64) {
    let scene = load_scene("boxes-2d").expect("a built-in scene");
    let space = &*scene.space;
    let settings = SamplerSettings {
        bounds_as_walls: true,
        ..SamplerSettings::default()
    };
    let before = IN_USE.load(Ordering::Relaxed);
    PEAK.store(before, Ordering::Relaxed);
    let started = Instant::now();
    let config = MonitorConfig::builder(2)
        .witnesses(witnesses.to_vec())
        .criterion(Criterion::Never)
        .build()
        .expect("a config");
    let mut monitor = Monitor::new(config, space).expect("a monitor");
    let mut prm =
        Prm::new(space, Method::Basic, &settings, 1, Connect::Nearest(10)).expect("a PRM");
    prm.run(&mut monitor, 200, nodes, |_| {}).expect("the run");
    let connectivity = monitor.figures().connectivity;
    let seconds = started.elapsed().as_secs_f64();
    (PEAK.load(Ordering::Relaxed) - before, seconds, connectivity)
}

fn main() {
    let args = Args::from_env("memory", &[], &["--witnesses", "--nodes"]);
    let count: usize = args.value("--witnesses", args.size(100_000, 20_000));
    let nodes: u64 = args.value("--nodes", args.size(2_000, 500));
    let scene = load_scene("boxes-2d").expect("a built-in scene");
    let settings = SamplerSettings {
        bounds_as_walls: true,
        ..SamplerSettings::default()
    };
    let witnesses = sample_nodes(&*scene.space, Method::Basic, &settings, count, 20_050_012)
        .expect("witnesses");
    let (bare, bare_s, _) = peak_of_run(&[], nodes);
    let (watched, watched_s, connectivity) = peak_of_run(&witnesses, nodes);
    let per_witness = (watched.saturating_sub(bare)) as f64 / count as f64;
    let out = serde_json::json!({
        "scene": "boxes-2d",
        "nodes": nodes,
        "witnesses": count,
        "peak_bytes_without_witnesses": bare,
        "peak_bytes_with_witnesses": watched,
        "bytes_per_witness": per_witness,
        "target_bytes_per_witness": 2000,
        "seconds_without_witnesses": bare_s,
        "seconds_with_witnesses": watched_s,
        "connectivity": connectivity,
    });
    args.print(&out);
}
