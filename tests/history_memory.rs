//! The monitor keeps one `CheckpointStats` per checkpoint for its criterion, so its memory
//! grows with the checkpoints (docs/limits.md, *Memory per checkpoint*): measured here with
//! a counting allocator, against the figure the page states.

use roadmap_monitor::space::BoxesSpace;
use roadmap_monitor::{CheckpointStats, Criterion, Monitor, MonitorConfig};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicIsize, Ordering};

/// Bytes live on the heap, over every thread of this test binary.
static LIVE: AtomicIsize = AtomicIsize::new(0);

struct Counting;

// SAFETY: every call is forwarded to the system allocator unchanged; only counted.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        LIVE.fetch_add(layout.size() as isize, Ordering::Relaxed);
        // SAFETY: the caller's layout, passed on.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        LIVE.fetch_sub(layout.size() as isize, Ordering::Relaxed);
        // SAFETY: `ptr` came from `alloc` with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        LIVE.fetch_add(
            new_size as isize - layout.size() as isize,
            Ordering::Relaxed,
        );
        // SAFETY: as for `alloc` and `dealloc`.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOCATOR: Counting = Counting;

/// The figure of docs/limits.md: bytes per checkpoint kept by the monitor.
const BYTES_PER_CHECKPOINT: usize = 88;

#[test]
fn each_checkpoint_keeps_88_bytes_and_nothing_else_grows() {
    assert_eq!(std::mem::size_of::<CheckpointStats>(), BYTES_PER_CHECKPOINT);
    let witnesses: Vec<Vec<f64>> = (0..20)
        .map(|i| vec![0.025 + 0.05 * i as f64, 0.5])
        .collect();
    let config = MonitorConfig::builder(2)
        .witnesses(witnesses)
        .criterion(Criterion::Never)
        .build()
        .unwrap();
    let mut monitor = Monitor::new(config, BoxesSpace::unit(2)).unwrap();
    for i in 0..50u64 {
        monitor.add_node(i, &[0.02 * i as f64, 0.5]).unwrap();
    }
    monitor.checkpoint();
    let before = LIVE.load(Ordering::Relaxed);
    let checkpoints = 200_000usize;
    for _ in 0..checkpoints {
        monitor.checkpoint();
    }
    let grown = (LIVE.load(Ordering::Relaxed) - before) as f64;
    assert_eq!(monitor.history().len(), checkpoints + 1);
    let per_checkpoint = grown / checkpoints as f64;
    // The history is a vector: its capacity is at most twice its length.
    assert!(
        per_checkpoint >= BYTES_PER_CHECKPOINT as f64 * 0.99
            && per_checkpoint <= 2.0 * BYTES_PER_CHECKPOINT as f64 * 1.01,
        "{per_checkpoint} bytes per checkpoint"
    );
}
