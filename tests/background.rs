//! The background monitor (`Monitor::spawn`): over random `boxes` spaces and random call
//! streams with refused calls among them, every report equals the inline monitor's bit
//! for bit and every refusal is the inline error of the same call; drop joins the
//! worker after it finished every call; a panic on the worker is never lost.

mod common;

use proptest::prelude::*;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use roadmap_monitor::space::BoxesSpace;
use roadmap_monitor::{
    BackgroundError, CheckpointReport, Configurations, Criterion, EventRef, EventSink, Monitor,
    MonitorConfig, Refusal, RefusedCall, UsableBasis, Visibility,
};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

/// One call of the stream, with what the inline monitor's method takes.
#[derive(Clone, Debug)]
enum Call {
    Node(u64, Vec<f64>),
    /// `add_nodes` with the configurations flat (by the stride) or one vector each.
    Nodes(Vec<u64>, Vec<Vec<f64>>, Option<usize>),
    Edge(u64, u64),
    Edges(u64, Vec<u64>),
    RemoveEdges(Vec<(u64, u64)>),
    RemoveNode(u64),
    /// Waited for (`checkpoint`) or only requested (`request_checkpoint`).
    Checkpoint {
        wait: bool,
    },
}

struct Case {
    space: BoxesSpace,
    config: MonitorConfig,
    calls: Vec<Call>,
}

fn make_case(seed: u64) -> Case {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let d = rng.random_range(1..=4usize);
    let obstacles = rng.random_range(0..5usize);
    let mut unit = || rng.random_range(0.0..1.0);
    let space = common::random_space(d, obstacles, &mut unit);
    let point = |rng: &mut ChaCha8Rng| -> Vec<f64> {
        (0..d).map(|_| rng.random_range(0.0..=1.0)).collect()
    };
    let w = if rng.random_bool(0.1) {
        rng.random_range(60..80usize)
    } else {
        rng.random_range(0..12usize)
    };
    let witnesses: Vec<Vec<f64>> = (0..w).map(|_| point(&mut rng)).collect();
    let config = MonitorConfig::builder(d)
        .witnesses(witnesses)
        .usable_fraction([0.0, 0.2, 0.5, 1.0][rng.random_range(0..4usize)])
        .usable_basis(if rng.random_bool(0.5) {
            UsableBasis::Largest
        } else {
            UsableBasis::Total
        })
        .criterion(Criterion::spec(rng.random_range(1..4usize), 0.05, 0.5))
        .build()
        .unwrap();
    let mut calls = Vec::new();
    let mut ids: Vec<u64> = Vec::new();
    let mut next_id = 0u64;
    let length = rng.random_range(5..300usize);
    while calls.len() < length {
        let roll: f64 = rng.random_range(0.0..1.0);
        let known = |rng: &mut ChaCha8Rng, ids: &[u64]| {
            if ids.is_empty() || rng.random_bool(0.05) {
                u64::MAX - 1 // unknown: refused
            } else {
                ids[rng.random_range(0..ids.len())]
            }
        };
        let call = if roll < 0.3 || ids.len() < 2 {
            let mut q = point(&mut rng);
            let id = if rng.random_bool(0.05) && !ids.is_empty() {
                ids[0] // a duplicate: refused
            } else {
                next_id += 1;
                next_id * 3
            };
            match rng.random_range(0..20u8) {
                0 => q.push(0.5),     // wrong dimension
                1 => q[0] = f64::NAN, // not finite
                2 => q[d - 1] = 1.5,  // out of bounds
                _ => ids.push(id),
            }
            Call::Node(id, q)
        } else if roll < 0.36 {
            let n = rng.random_range(0..5usize);
            let batch: Vec<u64> = (0..n)
                .map(|_| {
                    next_id += 1;
                    next_id * 3
                })
                .collect();
            let mut qs: Vec<Vec<f64>> = batch.iter().map(|_| point(&mut rng)).collect();
            let bad = rng.random_bool(0.2);
            if bad && !qs.is_empty() {
                qs[0].push(0.1);
            } else {
                ids.extend(&batch);
            }
            let stride = rng.random_bool(0.5).then_some(d);
            Call::Nodes(batch, qs, stride)
        } else if roll < 0.65 {
            Call::Edge(known(&mut rng, &ids), known(&mut rng, &ids))
        } else if roll < 0.8 {
            let a = known(&mut rng, &ids);
            let k = rng.random_range(0..6usize);
            Call::Edges(a, (0..k).map(|_| known(&mut rng, &ids)).collect())
        } else if roll < 0.85 {
            let k = rng.random_range(1..3usize);
            Call::RemoveEdges(
                (0..k)
                    .map(|_| (known(&mut rng, &ids), known(&mut rng, &ids)))
                    .collect(),
            )
        } else if roll < 0.88 {
            let id = known(&mut rng, &ids);
            ids.retain(|&i| i != id);
            Call::RemoveNode(id)
        } else {
            Call::Checkpoint {
                wait: rng.random_bool(0.5),
            }
        };
        calls.push(call);
    }
    calls.push(Call::Checkpoint { wait: true });
    Case {
        space,
        config,
        calls,
    }
}

/// The inline monitor's reports and refusals (numbered as the background handle numbers
/// its calls).
fn inline(case: &Case) -> (Vec<CheckpointReport>, Vec<Refusal>) {
    let mut m = Monitor::new(case.config.clone(), case.space.clone()).unwrap();
    let (mut reports, mut refusals) = (Vec::new(), Vec::new());
    for (sequence, call) in case.calls.iter().enumerate() {
        let error = match call {
            Call::Node(id, q) => m
                .add_node(*id, q)
                .err()
                .map(|e| RefusedCall::Event(e.into())),
            Call::Nodes(ids, qs, stride) => {
                let flat: Vec<f64> = qs.iter().flatten().copied().collect();
                match stride {
                    Some(s) => m.add_nodes(ids, Configurations::flat(&flat, *s)),
                    None => m.add_nodes(ids, qs),
                }
                .err()
                .map(RefusedCall::Nodes)
            }
            Call::Edge(a, b) => m
                .add_edge(*a, *b)
                .err()
                .map(|e| RefusedCall::Event(e.into())),
            Call::Edges(a, others) => m
                .add_edges(*a, others)
                .err()
                .map(|e| RefusedCall::Event(e.into())),
            Call::RemoveEdges(pairs) => m
                .remove_edges(pairs)
                .err()
                .map(|e| RefusedCall::Event(e.into())),
            Call::RemoveNode(id) => m
                .remove_node(*id)
                .err()
                .map(|e| RefusedCall::Event(e.into())),
            Call::Checkpoint { .. } => {
                reports.push(m.checkpoint());
                None
            }
        };
        if let Some(error) = error {
            refusals.push(Refusal {
                sequence: sequence as u64,
                error,
            });
        }
    }
    (reports, refusals)
}

/// The same calls through the background handle; errors are collected and the stream
/// goes on, as a planner that logs them would.
fn background(case: &Case, queue: usize) -> (Vec<CheckpointReport>, Vec<Refusal>) {
    let m = Monitor::new(case.config.clone(), case.space.clone()).unwrap();
    let mut b = m.spawn_with_queue(queue).unwrap();
    let (mut reports, mut refusals) = (Vec::new(), Vec::new());
    let keep = |result: Result<(), BackgroundError>, refusals: &mut Vec<Refusal>| match result {
        Ok(()) => {}
        Err(BackgroundError::Refused(r)) => refusals.extend(r),
        Err(e) => panic!("{e}"),
    };
    for call in &case.calls {
        let result = match call {
            Call::Node(id, q) => b.add_node(*id, q),
            Call::Nodes(ids, qs, stride) => {
                let flat: Vec<f64> = qs.iter().flatten().copied().collect();
                match stride {
                    Some(s) => b.add_nodes(ids, Configurations::flat(&flat, *s)),
                    None => b.add_nodes(ids, qs),
                }
            }
            Call::Edge(a, c) => b.add_edge(*a, *c),
            Call::Edges(a, others) => b.add_edges(*a, others),
            Call::RemoveEdges(pairs) => b.remove_edges(pairs),
            Call::RemoveNode(id) => b.remove_node(*id),
            Call::Checkpoint { wait: false } => b.request_checkpoint(),
            Call::Checkpoint { wait: true } => {
                // The reports requested before come first.
                // (A refusal may keep them for the next call.)
                let earlier = loop {
                    match b.wait_reports() {
                        Ok(r) => break r,
                        Err(BackgroundError::Refused(r)) => refusals.extend(r),
                        Err(e) => panic!("{e}"),
                    }
                };
                reports.extend(earlier);
                match b.checkpoint() {
                    Ok(report) => reports.push(report),
                    Err(BackgroundError::Refused(r)) => {
                        refusals.extend(r);
                        reports.push(b.last_report().unwrap().clone());
                    }
                    Err(e) => panic!("{e}"),
                }
                Ok(())
            }
        };
        keep(result, &mut refusals);
    }
    let (_, rest) = b.finish().unwrap();
    refusals.extend(rest);
    (reports, refusals)
}

fn check(seed: u64) {
    let case = make_case(seed);
    let (inline_reports, inline_refusals) = inline(&case);
    for queue in [1, 64] {
        let (reports, refusals) = background(&case, queue);
        assert_eq!(
            reports.len(),
            inline_reports.len(),
            "seed {seed}: report count"
        );
        for (k, (a, b)) in inline_reports.iter().zip(&reports).enumerate() {
            assert_eq!(a, b, "seed {seed}: report {k}");
            // Bit for bit, not only equal as numbers.
            assert_eq!(
                serde_json::to_string(a).unwrap(),
                serde_json::to_string(b).unwrap(),
                "seed {seed}: report {k} bits"
            );
            for (x, y) in a
                .figures
                .coverage_interval_bits()
                .iter()
                .zip(b.figures.coverage_interval_bits().iter())
            {
                assert_eq!(x, y, "seed {seed}: report {k} interval bits");
            }
        }
        assert_eq!(
            refusals, inline_refusals,
            "seed {seed}: refusals (queue {queue})"
        );
    }
}

/// The figures' floating-point values as bits.
trait Bits {
    fn coverage_interval_bits(&self) -> Vec<u64>;
}

impl Bits for roadmap_monitor::Figures {
    fn coverage_interval_bits(&self) -> Vec<u64> {
        [
            self.coverage,
            self.connectivity,
            self.efficiency,
            self.coverage_low,
            self.coverage_high,
            self.connectivity_low,
            self.connectivity_high,
        ]
        .iter()
        .map(|x| x.to_bits())
        .collect()
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]
    #[test]
    fn every_report_and_refusal_equals_the_inline_monitors(seed in any::<u64>()) {
        check(seed);
    }
}

#[test]
fn the_streams_have_refusals_and_many_reports() {
    // The generator is worth its name: refusals of every kind and non-trivial figures.
    let (mut refusals, mut reports, mut covered) = (0, 0, 0);
    for seed in 0..20 {
        let case = make_case(seed);
        let (r, f) = inline(&case);
        refusals += f.len();
        reports += r.len();
        covered += r.iter().filter(|r| r.figures.coverage > 0.0).count();
    }
    assert!(
        refusals > 40 && reports > 200 && covered > 50,
        "{refusals} {reports} {covered}"
    );
}

/// Hears every event and report, shared with the test.
#[derive(Clone, Default)]
struct Heard(Arc<Mutex<Vec<String>>>);

impl EventSink for Heard {
    fn on_event(&mut self, event: EventRef<'_>) {
        self.0.lock().unwrap().push(format!("{event:?}"));
    }
    fn on_checkpoint(&mut self, report: &CheckpointReport) {
        self.0
            .lock()
            .unwrap()
            .push(format!("report {}", report.checkpoint));
    }
}

/// A local planner that takes its time, so that the worker is behind when the handle goes.
#[derive(Clone)]
struct Slow(BoxesSpace, Arc<AtomicU64>);

impl Visibility for Slow {
    fn visible(&self, p: &[f64], q: &[f64]) -> bool {
        std::thread::sleep(std::time::Duration::from_micros(200));
        self.1.fetch_add(1, Ordering::Relaxed);
        self.0.visible(p, q)
    }
    fn contains(&self, q: &[f64]) -> bool {
        self.0.contains(q)
    }
}

#[test]
fn drop_joins_the_worker_after_every_call_sent() {
    let heard = Heard::default();
    let asked = Arc::new(AtomicU64::new(0));
    let config = MonitorConfig::builder(2)
        .witnesses(vec![vec![0.5, 0.5], vec![0.1, 0.9], vec![0.9, 0.1]])
        .build()
        .unwrap();
    let m = Monitor::new(config, Slow(BoxesSpace::unit(2), Arc::clone(&asked)))
        .unwrap()
        .with_sink(heard.clone());
    let mut b = m.spawn_with_queue(1).unwrap();
    for id in 0..300u64 {
        let x = (id as f64 + 0.5) / 300.0;
        b.add_node(id, &[x, 1.0 - x]).unwrap();
        if id % 50 == 49 {
            b.request_checkpoint().unwrap();
        }
    }
    drop(b);
    let heard = heard.0.lock().unwrap();
    assert_eq!(heard.iter().filter(|e| e.starts_with("Node")).count(), 300);
    assert_eq!(heard.last().map(String::as_str), Some("report 6"));
    // Every witness was asked about the first node at the first checkpoint.
    assert!(asked.load(Ordering::Relaxed) >= 3);
}

/// A local planner that panics.
struct Panics;

impl Visibility for Panics {
    fn visible(&self, _: &[f64], _: &[f64]) -> bool {
        panic!("the local planner broke")
    }
}

fn panicking_monitor() -> Monitor<Panics> {
    let config = MonitorConfig::builder(1)
        .witnesses(vec![vec![0.5]])
        .build()
        .unwrap();
    Monitor::new(config, Panics).unwrap()
}

#[test]
fn a_panic_on_the_worker_reaches_the_next_call_and_every_one_after() {
    let mut b = panicking_monitor().spawn().unwrap();
    b.add_node(0, &[0.25]).unwrap();
    let expected = BackgroundError::WorkerPanicked("the local planner broke".into());
    assert_eq!(b.checkpoint(), Err(expected.clone()));
    assert_eq!(b.add_node(1, &[0.5]), Err(expected.clone()));
    assert_eq!(b.figures(), Err(expected.clone()));
    assert_eq!(b.finish().map(|_| ()), Err(expected));
}

#[test]
fn a_panic_no_call_reported_makes_drop_panic() {
    let mut b = panicking_monitor().spawn().unwrap();
    b.add_node(0, &[0.25]).unwrap();
    b.request_checkpoint().unwrap();
    let dropped = std::panic::catch_unwind(std::panic::AssertUnwindSafe(move || drop(b)));
    let payload = dropped.expect_err("drop panics with the worker's panic");
    let message = payload
        .downcast_ref::<String>()
        .cloned()
        .unwrap_or_default();
    assert!(message.contains("the local planner broke"), "{message}");
}

#[test]
fn a_full_queue_blocks_and_loses_nothing() {
    let asked = Arc::new(AtomicU64::new(0));
    let config = MonitorConfig::builder(2)
        .witnesses(vec![vec![0.5, 0.5]])
        .build()
        .unwrap();
    let m = Monitor::new(config, Slow(BoxesSpace::unit(2), Arc::clone(&asked))).unwrap();
    let mut inline = m.clone();
    let mut b = m.spawn_with_queue(1).unwrap();
    let mut max_backlog = 0;
    for id in 0..2000u64 {
        let q = [(id % 97) as f64 / 97.0, (id % 89) as f64 / 89.0];
        b.add_node(id, &q).unwrap();
        inline.add_node(id, &q).unwrap();
        if id % 100 == 99 {
            b.request_checkpoint().unwrap();
            inline.checkpoint();
        }
        max_backlog = max_backlog.max(b.backlog());
    }
    assert!(max_backlog <= 1, "the queue holds one batch: {max_backlog}");
    let reports = b.wait_reports().unwrap();
    assert_eq!(reports.len(), 20);
    assert_eq!(reports.last(), inline.last_report());
}

mod c_abi {
    //! `rm_monitor_create_threaded`: the same reports as `rm_monitor_create`, a refusal
    //! at a later call naming the refused call.
    use roadmap_monitor::ffi::*;
    use std::ffi::{CStr, c_int, c_void};
    use std::mem::MaybeUninit;
    use std::sync::atomic::{AtomicBool, Ordering};

    /// The unit square with a wall at x = 0.5 (a door below y = 0.3).
    unsafe extern "C" fn visible(_: *mut c_void, p: *const f64, q: *const f64, d: usize) -> c_int {
        // SAFETY: the library hands over `d` values each.
        let (p, q) = unsafe {
            (
                std::slice::from_raw_parts(p, d),
                std::slice::from_raw_parts(q, d),
            )
        };
        let crosses = (p[0] - 0.5) * (q[0] - 0.5) < 0.0;
        c_int::from(!crosses || (p[1] < 0.3 && q[1] < 0.3))
    }

    fn create(threaded: bool) -> *mut RmMonitor {
        create_with(threaded, Some(visible))
    }

    /// While set, [`held`] waits before it answers.
    static HOLD: AtomicBool = AtomicBool::new(false);

    /// [`visible`], once [`HOLD`] is clear.
    unsafe extern "C" fn held(user: *mut c_void, p: *const f64, q: *const f64, d: usize) -> c_int {
        while HOLD.load(Ordering::Acquire) {
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        // SAFETY: as the library called this one.
        unsafe { visible(user, p, q, d) }
    }

    fn create_with(threaded: bool, visible: RmVisibleFn) -> *mut RmMonitor {
        let witnesses = [0.2, 0.2, 0.8, 0.8, 0.8, 0.1];
        let mut options = MaybeUninit::<RmOptions>::uninit();
        // SAFETY: a writable options struct; then every pointer in it is valid.
        unsafe {
            assert_eq!(rm_options_default(options.as_mut_ptr()), RmStatus::Ok);
            let mut options = options.assume_init();
            options.dimension = 2;
            options.visible = visible;
            options.witnesses = witnesses.as_ptr();
            options.witness_count = 3;
            let mut out = std::ptr::null_mut();
            let status = if threaded {
                rm_monitor_create_threaded(&options, &mut out)
            } else {
                rm_monitor_create(&options, &mut out)
            };
            assert_eq!(status, RmStatus::Ok);
            out
        }
    }

    fn last_error() -> String {
        // SAFETY: never null, valid until the next call on this thread.
        unsafe { CStr::from_ptr(rm_last_error()) }
            .to_string_lossy()
            .into_owned()
    }

    #[test]
    fn the_threaded_handle_reports_as_the_inline_one() {
        let (inline, threaded) = (create(false), create(true));
        let mut reports = Vec::new();
        for m in [inline, threaded] {
            let mut statuses = Vec::new();
            // SAFETY: live handles; valid pointers.
            unsafe {
                for id in 0..20u64 {
                    let q = [(id % 5) as f64 / 5.0 + 0.05, (id / 5) as f64 / 4.0 + 0.05];
                    statuses.push(rm_monitor_add_node(m, id, q.as_ptr(), 2));
                    if id > 0 {
                        statuses.push(rm_monitor_add_edge(m, id - 1, id, std::ptr::null_mut()));
                    }
                }
                // Call 39 is refused: node 99 does not exist.
                statuses.push(rm_monitor_add_edge(m, 3, 99, std::ptr::null_mut()));
                let mut report = MaybeUninit::<RmCheckpoint>::uninit();
                let status = rm_monitor_checkpoint(m, report.as_mut_ptr());
                statuses.push(status);
                let message = last_error();
                reports.push((statuses, report.assume_init().numbers, message));
                rm_monitor_free(m);
            }
        }
        let (inline, threaded) = (&reports[0], &reports[1]);
        assert_eq!(inline.1, threaded.1, "the same report");
        assert!(inline.1.figures.nodes == 20 && inline.1.oracle_calls > 0);
        // Inline, the bad edge is refused at its call; threaded, beside the report.
        assert_eq!(inline.0[39], RmStatus::UnknownNode);
        assert_eq!(threaded.0[39], RmStatus::Ok);
        assert_eq!(*threaded.0.last().unwrap(), RmStatus::UnknownNode);
        assert!(threaded.2.contains("call 39 was refused"), "{}", threaded.2);
    }

    /// The newest report that has arrived, if any (`rm_monitor_latest_report`).
    fn latest(m: *mut RmMonitor) -> Option<RmCheckpoint> {
        let mut report = MaybeUninit::<RmCheckpoint>::uninit();
        let mut arrived: c_int = 7;
        // SAFETY: a live handle; writable out-parameters.
        let status = unsafe { rm_monitor_latest_report(m, report.as_mut_ptr(), &mut arrived) };
        assert_eq!(status, RmStatus::Ok, "{}", last_error());
        assert!(arrived == 0 || arrived == 1);
        // SAFETY: written when it arrived.
        (arrived == 1).then(|| unsafe { report.assume_init() })
    }

    #[test]
    fn a_requested_checkpoint_does_not_wait_and_its_report_arrives() {
        let (inline, threaded) = (create(false), create_with(true, Some(held)));
        let mut expected = Vec::new();
        // SAFETY: live handles; valid pointers.
        unsafe {
            assert!(latest(threaded).is_none() && latest(inline).is_none());
            HOLD.store(true, Ordering::Release);
            for m in [inline, threaded] {
                for id in 0..12u64 {
                    let q = [(id % 4) as f64 / 4.0 + 0.05, (id / 4) as f64 / 3.0 + 0.05];
                    assert_eq!(rm_monitor_add_node(m, id, q.as_ptr(), 2), RmStatus::Ok);
                    if id > 0 {
                        let edge = rm_monitor_add_edge(m, id - 1, id, std::ptr::null_mut());
                        assert_eq!(edge, RmStatus::Ok);
                    }
                    if id == 5 || id == 11 {
                        assert_eq!(rm_monitor_request_checkpoint(m), RmStatus::Ok);
                        if m == inline {
                            // Its callback is not held: taken at once.
                            expected.push(latest(m).expect("taken at once in process").numbers);
                        }
                    }
                }
            }
            // The worker is held at its first question: nothing has arrived.
            assert!(latest(threaded).is_none());
            let mut stop: c_int = 7;
            assert_eq!(rm_monitor_should_stop(threaded, &mut stop), RmStatus::Ok);
            assert_eq!(stop, 0);
            HOLD.store(false, Ordering::Release);
            let start = std::time::Instant::now();
            let mut seen = Vec::new();
            while seen
                .last()
                .is_none_or(|r: &RmCheckpoint| r.numbers.checkpoint < 2)
            {
                assert!(start.elapsed().as_secs() < 20, "the reports did not arrive");
                if let Some(r) = latest(threaded)
                    && seen
                        .last()
                        .is_none_or(|l: &RmCheckpoint| l.numbers.checkpoint < r.numbers.checkpoint)
                {
                    seen.push(r);
                }
                std::thread::sleep(std::time::Duration::from_millis(1));
            }
            assert_eq!(
                seen.last().unwrap().numbers,
                expected[1],
                "the inline handle's report"
            );
            if seen.len() == 2 {
                assert_eq!(seen[0].numbers, expected[0]);
            }
            assert!(expected[1].oracle_calls > 0 && expected[1].figures.nodes == 12);
            assert_eq!(
                rm_monitor_request_checkpoint(std::ptr::null_mut()),
                RmStatus::Null
            );
            rm_monitor_free(inline);
            rm_monitor_free(threaded);
        }
    }

    /// A local planner that always fails.
    unsafe extern "C" fn failing(_: *mut c_void, _: *const f64, _: *const f64, _: usize) -> c_int {
        -3
    }

    #[test]
    fn polling_for_a_report_learns_that_the_thread_stopped() {
        let m = create_with(true, Some(failing));
        // SAFETY: a live handle; valid pointers.
        unsafe {
            for id in 0..3u64 {
                let q = [0.1 + 0.1 * id as f64, 0.1];
                assert_eq!(rm_monitor_add_node(m, id, q.as_ptr(), 2), RmStatus::Ok);
            }
            assert_eq!(rm_monitor_request_checkpoint(m), RmStatus::Ok);
            let start = std::time::Instant::now();
            let status = loop {
                let mut report = MaybeUninit::<RmCheckpoint>::uninit();
                let mut arrived: c_int = 7;
                match rm_monitor_latest_report(m, report.as_mut_ptr(), &mut arrived) {
                    RmStatus::Ok => assert_eq!(arrived, 0, "no report of a failed checkpoint"),
                    status => break status,
                }
                assert!(start.elapsed().as_secs() < 20, "the failure was never told");
                std::thread::sleep(std::time::Duration::from_millis(1));
            };
            assert_eq!(status, RmStatus::Callback, "{}", last_error());
            assert!(last_error().contains("error -3"), "{}", last_error());
            let mut arrived: c_int = 7;
            let mut report = MaybeUninit::<RmCheckpoint>::uninit();
            let again = rm_monitor_latest_report(m, report.as_mut_ptr(), &mut arrived);
            assert_eq!((again, arrived), (RmStatus::Poisoned, 7));
            rm_monitor_free(m);
        }
    }
}
