//! `Monitor`: the roadmap monitor in the planner's process, inline or (`threaded=True`) on
//! a thread of its own, the crate's `BackgroundMonitor` (docs/background.md).

use crate::config::MonitorConfig;
use crate::errors::{
    PoisonedError, add_edge_error, add_edge_error_at, add_node_error, add_nodes_error, build_error,
    remove_edge_error, remove_node_error, snapshot_error, value_error,
};
use crate::input;
use crate::report::{Figures, Report};
use crate::space::{CallbackFailed, Space, space_of, witness_array};
use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use roadmap_monitor::log::Snapshot;
use roadmap_monitor::{
    AddEdgeError, BATCH_EVENTS, BackgroundError, BackgroundMonitor, CheckpointReport,
    Configurations, panic_text,
};
use std::cell::RefCell;
use std::collections::{HashMap, VecDeque};
use std::ops::Range;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex, PoisonError};

type Core = roadmap_monitor::Monitor<Space>;

/// The roadmap monitor: keeps the docs/metrics.md figures of a growing (or shrinking)
/// roadmap up to date as the planner adds nodes and edges, and says when it has converged.
///
/// The local planner is either ``scene`` (a built-in name such as ``"boxes-2d"`` or
/// ``"hook"``, a scene file, or a ``Scene``), asked in Rust without the GIL, or
/// ``visible``, a callable ``visible(p, q) -> bool`` taking two 1-D float64 arrays, asked
/// with the GIL for each question; ``lower`` and ``upper`` then bound C-space (nodes and
/// witnesses outside are refused; needed to draw witnesses). An exception raised in
/// ``visible`` reaches the caller of ``checkpoint()`` or ``figures()`` unchanged; with
/// ``rollback=True`` (the default; a copy of the monitor's state per such call) the
/// monitor is then as it was before the call, with ``rollback=False`` it is poisoned
/// (every later call raises ``PoisonedError``).
///
/// Errors: ``ValueError`` (or ``TypeError``) for bad values (NaN, wrong shape, dtype or
/// dimension, out of bounds, a self-loop), a ``MonitorError`` subclass when the state
/// refuses (``DuplicateIdError``, ``UnknownNodeError``, ``NoSuchEdgeError``,
/// ``RoadmapFullError``, ``PoisonedError``). A refused call changes nothing; batch calls
/// are all or none.
///
/// ``threaded=True`` runs the monitor's work on a thread of its own (docs/background.md):
/// ``add_*`` and ``remove_*`` read their arguments and queue the call, so the planner's
/// thread pays little more than reading them; ``checkpoint()``, ``figures()`` and the reads
/// wait for the thread to apply every call made before them. Figures, reports and
/// snapshots are those of ``threaded=False``, bit for bit. ``queue`` bounds how far the
/// planner runs ahead: at most ``queue`` batches of 128 calls wait, and a call that finds
/// the queue full waits (without the GIL) for the thread to take a batch.
///
/// With ``threaded=True``, what is found while reading the arguments (a wrong type, dtype
/// or shape, a negative id, ``ids`` and ``qs`` of different lengths) raises at the call,
/// which then sends nothing; what the monitor refuses (``DuplicateIdError``,
/// ``UnknownNodeError``, ``NoSuchEdgeError``, ``RoadmapFullError``, and the
/// ``ValueError`` of a NaN, a wrong dimension, out of bounds or a self-loop) is found on
/// the thread, which changes nothing, as inline: the exception (same class, same message)
/// is raised by the next ``add_*``, ``remove_*``, ``checkpoint()``,
/// ``request_checkpoint()``, ``wait_reports()``, ``figures()`` or ``close()`` after the
/// thread got to the refused call, with the attribute ``call``: the refused call's number
/// (the monitor's ``add_*``, ``remove_*`` and ``request_checkpoint()`` calls are numbered
/// 0, 1, 2, ... in the order made, raising or not). The call that raises it was made all
/// the same (its own work is done or queued; a ``checkpoint()`` that raises it took its
/// checkpoint: see ``last_report``). Each refusal is raised once, oldest first, one per
/// call; ``checkpoint()``, ``figures()``, ``wait_reports()`` and ``close()`` wait, so
/// every refusal of the calls made before them has arrived (they raise the oldest, the
/// next calls the others). A queued ``add_edge`` returns ``True`` and a queued
/// ``add_edges`` or ``add_nodes`` the number of edges given (whether an edge was new is
/// not known yet).
///
/// ``close()`` (or leaving a ``with`` block) waits for the thread to apply every call,
/// joins it and goes on inline with the same state; dropping the monitor joins the
/// thread too (refusals not yet raised are then lost). A ``visible`` callable works
/// with ``threaded=True``: it is called on the monitor's thread, which takes the GIL
/// for each question, mostly while the planner waits in ``checkpoint()`` or
/// ``figures()`` (a removal that splits a component asks too, queued: inline or
/// threaded, a callable that raises there poisons the monitor).
///
/// ``request_checkpoint()`` queues a checkpoint without waiting for it (inline it is taken
/// at once); ``next_report()`` gives the oldest report that has arrived, or ``None``, and
/// ``wait_reports()`` waits for them all. A planner that checks ``next_report()`` now and
/// then goes on sampling while the thread catches up, and stops on the report's
/// ``stopped_by``.
///
/// One thread at a time: a call from another thread while one runs raises
/// ``RuntimeError`` (already borrowed).
#[pyclass(module = "roadmap_monitor")]
pub struct Monitor {
    /// Behind a mutex only because a pyclass must be `Sync` (the queue's batches are
    /// not): every call holds `&mut self` and reaches it through `get_mut`, which never
    /// locks.
    engine: Mutex<Engine>,
    /// The config the monitor was built with (it never changes).
    config: roadmap_monitor::MonitorConfig,
    rollback: bool,
    poisoned: Option<String>,
    /// `add_*`, `remove_*` and `request_checkpoint()` calls made so far: the number of the
    /// next.
    calls: u64,
    /// Refusals of queued calls that the thread reported and no call raised yet, oldest
    /// first.
    refused: VecDeque<Refused>,
    /// Reports of requested checkpoints that arrived and were not taken, oldest first.
    reports: VecDeque<CheckpointReport>,
}

/// Where the monitor's work runs.
#[allow(clippy::large_enum_variant)] // one a monitor: a box would save nothing
enum Engine {
    Inline(Core),
    Threaded(Threaded),
    /// The thread stopped without giving the monitor back (a bug); `poisoned` says why.
    Gone,
}

/// The monitor on its thread, and the calls gathered for it.
struct Threaded {
    worker: BackgroundMonitor<Space>,
    replies: Arc<Replies>,
    /// The queue's capacity in chunks.
    queue: usize,
    chunk: Chunk,
}

/// Calls gathered on the planner's thread and handed to the monitor's thread together:
/// their configurations in one array, so that a one-event call hands the worker no
/// memory of its own to free (a free on another thread is slow for the allocator).
#[derive(Default)]
struct Chunk {
    calls: Vec<(u64, Queued)>,
    floats: Vec<f64>,
}

/// A call gathered for the monitor's thread.
enum Queued {
    Edit(Edit<Range<usize>>),
    /// `request_checkpoint()`: its report goes to the replies.
    Checkpoint,
}

/// Floats a chunk holds before it is handed over early (batches of many nodes).
const CHUNK_FLOATS: usize = 16 * 1024;

impl Threaded {
    /// Gathers call number `call`; hands the chunk over when full.
    fn gather(
        &mut self,
        py: Python<'_>,
        call: u64,
        edit: Edit<&[f64]>,
    ) -> Result<(), BackgroundError> {
        let edit = edit.into_chunk(&mut self.chunk.floats);
        self.chunk.calls.push((call, Queued::Edit(edit)));
        if self.chunk.calls.len() >= BATCH_EVENTS || self.chunk.floats.len() >= CHUNK_FLOATS {
            self.hand_over(Some(py))?;
        }
        Ok(())
    }

    /// Hands the gathered calls to the monitor's thread: blocks while the queue is full,
    /// then without the GIL (when `py` is given: the thread may be asking a callable).
    fn hand_over(&mut self, py: Option<Python<'_>>) -> Result<(), BackgroundError> {
        if self.chunk.calls.is_empty() {
            return Ok(());
        }
        let chunk = std::mem::replace(
            &mut self.chunk,
            Chunk {
                calls: Vec::with_capacity(BATCH_EVENTS),
                floats: Vec::new(),
            },
        );
        let full = self.worker.backlog() >= self.queue;
        let worker = &mut self.worker;
        let send = move || {
            worker.submit(move |core| apply_chunk(core, chunk))?;
            worker.flush()
        };
        match py {
            Some(py) if full => py.detach(send),
            _ => send(),
        }
    }
}

/// What the queued calls send back from the monitor's thread.
#[derive(Default)]
struct Replies {
    refused: Mutex<Vec<Refused>>,
    /// Whether `refused` holds any (changed under its lock): the planner's thread reads
    /// this, not the lock, at each call.
    arrived: AtomicBool,
    /// The reports of requested checkpoints, oldest first.
    reports: Mutex<Vec<CheckpointReport>>,
    /// Whether `reports` holds any (changed under its lock), as `arrived`.
    reported: AtomicBool,
}

impl Replies {
    fn push(&self, refused: Refused) {
        push_flagged(&self.refused, &self.arrived, refused);
    }

    /// Moves what arrived to `into`, oldest first.
    fn take(&self, into: &mut VecDeque<Refused>) {
        drain_flagged(&self.refused, &self.arrived, into);
    }

    fn report(&self, report: CheckpointReport) {
        push_flagged(&self.reports, &self.reported, report);
    }

    /// Moves the reports that arrived to `into`, oldest first.
    fn take_reports(&self, into: &mut VecDeque<CheckpointReport>) {
        drain_flagged(&self.reports, &self.reported, into);
    }
}

fn push_flagged<T>(waiting: &Mutex<Vec<T>>, flag: &AtomicBool, value: T) {
    let mut waiting = waiting.lock().unwrap_or_else(PoisonError::into_inner);
    waiting.push(value);
    flag.store(true, Ordering::Release);
}

/// Moves what `waiting` holds to `into` when `flag` says it holds any.
fn drain_flagged<T>(waiting: &Mutex<Vec<T>>, flag: &AtomicBool, into: &mut VecDeque<T>) {
    if !flag.load(Ordering::Acquire) {
        return;
    }
    let mut waiting = waiting.lock().unwrap_or_else(PoisonError::into_inner);
    into.extend(waiting.drain(..));
    flag.store(false, Ordering::Release);
}

/// The monitor's thread's own side of its replies, so that a queued call touches no
/// memory that the planner's thread writes (a shared reference count would move between
/// the cores at every call).
struct WorkerSide {
    replies: Arc<Replies>,
    /// The monitor's `rollback`, for a queued checkpoint whose callable raises.
    rollback: bool,
    /// A queued call left the monitor unusable (it panicked, or a callable raised with
    /// `rollback=False`): the calls queued after it are skipped.
    broken: bool,
}

thread_local! {
    /// Set on a monitor's thread by the first call it runs.
    static WORKER_SIDE: RefCell<Option<WorkerSide>> = const { RefCell::new(None) };
}

/// Whether a call queued before left the monitor unusable (on the monitor's thread; false
/// elsewhere): what comes after it is not run on its half-done state.
fn worker_broken() -> bool {
    WORKER_SIDE.with_borrow(|side| side.as_ref().is_some_and(|side| side.broken))
}

/// Applies a chunk of calls on the monitor's thread; refusals go to the replies.
fn apply_chunk(core: &mut Core, chunk: Chunk) {
    WORKER_SIDE.with_borrow_mut(|side| {
        let Some(side) = side.as_mut() else {
            return;
        };
        for (call, queued) in &chunk.calls {
            if side.broken {
                return;
            }
            let edit = match queued {
                Queued::Edit(edit) => edit,
                Queued::Checkpoint => {
                    match guarded(core, side.rollback, |core| core.checkpoint()) {
                        Ok(report) => side.replies.report(report),
                        Err(failure) => {
                            let (error, poisons) = failure.raised();
                            side.broken = poisons.is_some();
                            side.replies.push(Refused {
                                call: *call,
                                error,
                                poisons,
                            });
                        }
                    }
                    continue;
                }
            };
            match edit.apply_unwinding(core, &chunk.floats) {
                Ok(Ok(_)) => {}
                Ok(Err(error)) => side.replies.push(Refused {
                    call: *call,
                    error,
                    poisons: None,
                }),
                Err((error, why)) => {
                    side.broken = true;
                    side.replies.push(Refused {
                        call: *call,
                        error,
                        poisons: Some(why),
                    });
                }
            }
        }
    });
}

/// A queued call the thread refused: its number and the exception it raises inline.
struct Refused {
    call: u64,
    error: PyErr,
    /// Set when the call left the monitor unusable (a panic, or a callable that raised
    /// with `rollback=False`): raising it poisons the monitor, saying why.
    poisons: Option<String>,
}

fn engine_of(engine: &mut Mutex<Engine>) -> &mut Engine {
    engine.get_mut().unwrap_or_else(PoisonError::into_inner)
}

/// A call that changes the monitor, as the inline monitor applies it. Its configurations
/// are `Q`: a slice (inline: read in place from a C-ordered array), or (gathered for the
/// monitor's thread) a range of the chunk's floats.
enum Edit<Q> {
    Node {
        id: u64,
        q: Q,
    },
    Nodes {
        ids: Vec<u64>,
        /// `ids.len()` configurations of `stride` values, back to back.
        values: Q,
        stride: usize,
        pairs: Vec<(u64, u64)>,
    },
    Edge {
        a: u64,
        b: u64,
    },
    Edges {
        pairs: Vec<(u64, u64)>,
    },
    RemoveEdge {
        a: u64,
        b: u64,
    },
    RemoveNode {
        id: u64,
    },
}

/// Where an [`Edit`]'s configurations are.
trait Floats {
    fn floats<'a>(&'a self, pool: &'a [f64]) -> &'a [f64];
}

impl Floats for &[f64] {
    fn floats<'a>(&'a self, _: &'a [f64]) -> &'a [f64] {
        self
    }
}

impl Floats for Range<usize> {
    fn floats<'a>(&'a self, pool: &'a [f64]) -> &'a [f64] {
        &pool[self.clone()]
    }
}

impl<Q: Floats> Edit<Q> {
    /// Applies the call (its configurations in `pool` when gathered); returns how many
    /// edges were new. A refused call changes nothing.
    fn apply(&self, core: &mut Core, pool: &[f64]) -> PyResult<u64> {
        match self {
            Edit::Node { id, q } => core
                .add_node(*id, q.floats(pool))
                .map(|()| 0)
                .map_err(add_node_error),
            Edit::Nodes {
                ids,
                values,
                stride,
                pairs,
            } => add_nodes(core, ids, values.floats(pool), *stride, pairs),
            Edit::Edge { a, b } => core.add_edge(*a, *b).map(u64::from).map_err(add_edge_error),
            Edit::Edges { pairs } => add_edges(core, pairs),
            Edit::RemoveEdge { a, b } => core
                .remove_edge(*a, *b)
                .map(|()| 0)
                .map_err(remove_edge_error),
            Edit::RemoveNode { id } => core.remove_node(*id).map(|()| 0).map_err(remove_node_error),
        }
    }

    /// [`apply`](Self::apply), and when it unwinds, the exception to raise and why the
    /// monitor is poisoned now: a removal may ask the local planner (a split asks the
    /// witnesses again), and a callable that raises there leaves it half done; any other
    /// panic is a bug.
    fn apply_unwinding(
        &self,
        core: &mut Core,
        pool: &[f64],
    ) -> Result<PyResult<u64>, (PyErr, String)> {
        catch_unwind(AssertUnwindSafe(|| self.apply(core, pool))).map_err(|payload| {
            let raised = payload
                .is::<CallbackFailed>()
                .then(|| core.visibility().callable().and_then(|c| c.take_failure()))
                .flatten();
            match raised {
                Some(error) => (
                    error,
                    "the visible callable raised while a removal asked it".to_string(),
                ),
                None => {
                    let why = format!("internal error: {}", panic_text(&*payload));
                    (internal_error(&why), why)
                }
            }
        })
    }

    /// What a queued call returns: every edge given counts as new.
    fn queued_answer(&self) -> u64 {
        match self {
            Edit::Edge { .. } => 1,
            Edit::Edges { pairs } | Edit::Nodes { pairs, .. } => pairs.len() as u64,
            Edit::Node { .. } | Edit::RemoveEdge { .. } | Edit::RemoveNode { .. } => 0,
        }
    }
}

impl Edit<&[f64]> {
    /// The call with its configurations copied to the end of `pool`.
    fn into_chunk(self, pool: &mut Vec<f64>) -> Edit<Range<usize>> {
        let mut copy = |q: &[f64]| {
            pool.extend_from_slice(q);
            pool.len() - q.len()..pool.len()
        };
        match self {
            Edit::Node { id, q } => Edit::Node { id, q: copy(q) },
            Edit::Nodes {
                ids,
                values,
                stride,
                pairs,
            } => Edit::Nodes {
                ids,
                values: copy(values),
                stride,
                pairs,
            },
            Edit::Edge { a, b } => Edit::Edge { a, b },
            Edit::Edges { pairs } => Edit::Edges { pairs },
            Edit::RemoveEdge { a, b } => Edit::RemoveEdge { a, b },
            Edit::RemoveNode { id } => Edit::RemoveNode { id },
        }
    }
}

/// `add_nodes(ids, qs, edges=pairs)`: all or none over the nodes and the edges.
fn add_nodes(
    core: &mut Core,
    ids: &[u64],
    values: &[f64],
    stride: usize,
    pairs: &[(u64, u64)],
) -> PyResult<u64> {
    if pairs.is_empty() {
        return core
            .add_nodes(ids, Configurations::flat(values, stride))
            .map(|()| 0)
            .map_err(add_nodes_error);
    }
    core.check_nodes(ids, Configurations::flat(values, stride))
        .map_err(add_nodes_error)?;
    // Each edge goes in right after the later of its ends within the batch. Ids that
    // count up by one (as planners number their nodes) need no map.
    let first = ids.first().copied().unwrap_or(0);
    let consecutive = ids
        .iter()
        .enumerate()
        .all(|(i, &id)| id.wrapping_sub(first) == i as u64);
    let position: HashMap<u64, usize> = if consecutive {
        HashMap::new()
    } else {
        ids.iter().enumerate().map(|(i, &id)| (id, i)).collect()
    };
    let in_batch = |id: u64| {
        if consecutive {
            let offset = id.wrapping_sub(first);
            (offset < ids.len() as u64).then_some(offset as usize)
        } else {
            position.get(&id).copied()
        }
    };
    let mut due = Vec::with_capacity(pairs.len());
    for (k, &(a, b)) in pairs.iter().enumerate() {
        let end = |id: u64| match in_batch(id) {
            Some(i) => Ok(i + 1),
            None if core.contains_node(id) => Ok(0),
            None => Err(AddEdgeError::UnknownNode(id)),
        };
        let at = if a == b {
            Err(AddEdgeError::SelfLoop(a))
        } else {
            end(a).and_then(|x| end(b).map(|y| x.max(y)))
        };
        due.push((
            at.map_err(|e| add_edge_error_at(e, &format!("edges[{k}]")))?,
            k,
        ));
    }
    if !due.is_sorted() {
        due.sort_unstable();
    }
    let mut added = 0;
    let mut next = 0;
    for step in 0..=ids.len() {
        if step > 0 {
            let i = step - 1;
            core.add_node(ids[i], &values[i * stride..(i + 1) * stride])
                .map_err(add_node_error)?;
        }
        while next < due.len() && due[next].0 == step {
            let (a, b) = pairs[due[next].1];
            added += core.add_edge(a, b).map_err(add_edge_error)? as u64;
            next += 1;
        }
    }
    Ok(added)
}

/// `add_edges(pairs)`: all or none.
fn add_edges(core: &mut Core, pairs: &[(u64, u64)]) -> PyResult<u64> {
    for (i, &(a, b)) in pairs.iter().enumerate() {
        core.check_edge(a, b)
            .map_err(|e| add_edge_error_at(e, &format!("pairs[{i}]")))?;
    }
    let mut added = 0;
    for &(a, b) in pairs {
        added += core.add_edge(a, b).map_err(add_edge_error)? as u64;
    }
    Ok(added)
}

/// How a call that asks the local planner failed.
enum Failure {
    /// The callable raised `error`; the monitor is as before the call unless `poisoned`
    /// (`rollback=False`).
    Raised { error: PyErr, poisoned: bool },
    /// A panic (a bug), with its message.
    Panicked(String),
}

impl Failure {
    /// The exception to raise, and why the monitor is poisoned when it is.
    fn raised(self) -> (PyErr, Option<String>) {
        match self {
            Failure::Raised { error, poisoned } => {
                let why = poisoned
                    .then(|| format!("the visible callable raised {error} with rollback=False"));
                (error, why)
            }
            Failure::Panicked(text) => {
                let why = format!("internal error: {text}");
                (internal_error(&why), Some(why))
            }
        }
    }
}

/// Runs `call`, which may ask a Python callable; when the callable raises, the monitor
/// goes back to as it was before (`rollback`) or is left for the caller to poison.
fn guarded<T>(
    core: &mut Core,
    rollback: bool,
    call: impl FnOnce(&mut Core) -> T,
) -> Result<T, Failure> {
    let calls_python = core.visibility().callable().is_some();
    let saved = (calls_python && rollback).then(|| core.clone());
    match catch_unwind(AssertUnwindSafe(|| call(core))) {
        Ok(value) => Ok(value),
        Err(payload) if payload.is::<CallbackFailed>() => {
            let error = core
                .visibility()
                .callable()
                .and_then(|c| c.take_failure())
                .unwrap_or_else(|| PyRuntimeError::new_err("the visible callable failed"));
            let poisoned = match saved {
                Some(before) => {
                    *core = before;
                    false
                }
                None => true,
            };
            Err(Failure::Raised { error, poisoned })
        }
        Err(payload) => Err(Failure::Panicked(panic_text(&*payload))),
    }
}

fn unusable(why: &str) -> PyErr {
    PoisonedError::new_err(format!(
        "the monitor is unusable after an earlier failure ({why}); build or restore another"
    ))
}

fn internal_error(why: &str) -> PyErr {
    PoisonedError::new_err(format!(
        "{why} (a bug in roadmap-monitor: please report it); the monitor is unusable now"
    ))
}

impl Monitor {
    fn usable(&self) -> PyResult<()> {
        match &self.poisoned {
            Some(why) => Err(unusable(why)),
            None => Ok(()),
        }
    }

    fn start(core: Core, rollback: bool, threaded: bool, queue: usize) -> PyResult<Self> {
        let config = core.config().clone();
        let engine = if threaded {
            let mut worker = core.spawn_with_queue(queue)?;
            let replies = Arc::<Replies>::default();
            let side = WorkerSide {
                replies: Arc::clone(&replies),
                rollback,
                broken: false,
            };
            worker
                .submit(move |_| WORKER_SIDE.set(Some(side)))
                .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
            Engine::Threaded(Threaded {
                worker,
                replies,
                queue,
                chunk: Chunk::default(),
            })
        } else {
            Engine::Inline(core)
        };
        Ok(Self {
            engine: Mutex::new(engine),
            config,
            rollback,
            poisoned: None,
            calls: 0,
            refused: VecDeque::new(),
            reports: VecDeque::new(),
        })
    }

    /// The number of an `add_*`, `remove_*` or `request_checkpoint()` call being made.
    fn number(&mut self) -> u64 {
        self.calls += 1;
        self.calls - 1
    }

    fn poison(&mut self, why: String) -> PyErr {
        let error = internal_error(&why);
        self.poisoned = Some(why);
        error
    }

    /// The monitor's thread is gone (it panicked: a bug).
    fn worker_gone(&mut self, error: BackgroundError) -> PyErr {
        self.poison(format!("internal error: {error}"))
    }

    fn failed(&mut self, failure: Failure) -> PyErr {
        let (error, poisons) = failure.raised();
        if poisons.is_some() {
            self.poisoned = poisons;
        }
        error
    }

    /// The monitor's thread skips every call after one that left the monitor unusable: the
    /// refusals up to that one, oldest first (raising it poisons the monitor).
    fn raise_broken(&mut self, py: Python<'_>) -> PyErr {
        match self.raise_refused(py) {
            Err(error) => error,
            Ok(()) => self
                .poison("internal error: the monitor's thread stopped without saying why".into()),
        }
    }

    /// Raises the oldest refusal of a queued call that no call raised yet, if any.
    fn raise_refused(&mut self, py: Python<'_>) -> PyResult<()> {
        let Some(refused) = self.refused.pop_front() else {
            return Ok(());
        };
        if let Some(why) = refused.poisons {
            self.poisoned = Some(why);
        }
        let _ = refused.error.value(py).setattr("call", refused.call);
        Err(refused.error)
    }

    /// Applies `edit`, call number `call`, or (threaded) queues it: a refusal then waits
    /// for a later call. Asks no question.
    fn edit(&mut self, py: Python<'_>, call: u64, edit: Edit<&[f64]>) -> PyResult<u64> {
        self.usable()?;
        match engine_of(&mut self.engine) {
            Engine::Inline(core) => {
                match edit.apply_unwinding(core, &[]) {
                    Ok(result) => {
                        let added = result?;
                        // Refusals left from before a `close()`.
                        self.raise_refused(py)?;
                        Ok(added)
                    }
                    Err((error, why)) => {
                        self.poisoned = Some(why);
                        Err(error)
                    }
                }
            }
            Engine::Threaded(threaded) => {
                // What arrived before this call (never its own refusal).
                threaded.replies.take(&mut self.refused);
                let answer = edit.queued_answer();
                if let Err(error) = threaded.gather(py, call, edit) {
                    return Err(self.worker_gone(error));
                }
                self.raise_refused(py)?;
                Ok(answer)
            }
            Engine::Gone => Err(PoisonedError::new_err("the monitor's thread is gone")),
        }
    }

    /// Runs a call that may ask the local planner, without the GIL (threaded: on the
    /// monitor's thread, after every call made before, waiting for it). A callable that
    /// raises leaves the monitor as it was (rollback) or poisoned.
    fn ask<T: Send + 'static>(
        &mut self,
        py: Python<'_>,
        call: impl FnOnce(&mut Core) -> T + Send + 'static,
    ) -> PyResult<T> {
        self.usable()?;
        let rollback = self.rollback;
        let outcome = match engine_of(&mut self.engine) {
            Engine::Inline(core) => py.detach(|| guarded(core, rollback, call)),
            Engine::Threaded(threaded) => {
                let asked = py.detach(|| {
                    threaded.hand_over(None)?;
                    threaded.worker.inspect(move |core| {
                        (!worker_broken()).then(|| guarded(core, rollback, call))
                    })
                });
                threaded.replies.take(&mut self.refused);
                match asked {
                    Ok(Some(outcome)) => outcome,
                    Ok(None) => return Err(self.raise_broken(py)),
                    Err(error) => return Err(self.worker_gone(error)),
                }
            }
            Engine::Gone => return Err(PoisonedError::new_err("the monitor's thread is gone")),
        };
        let value = outcome.map_err(|failure| self.failed(failure))?;
        self.raise_refused(py)?;
        Ok(value)
    }

    /// Reads the monitor (threaded: after every call made before, waiting for the
    /// thread, without the GIL). Raises no refusal, but the one that left the monitor's
    /// thread unusable (its state is not read then).
    fn read<T: Send + 'static>(
        &mut self,
        py: Python<'_>,
        look: impl FnOnce(&Core) -> T + Send + 'static,
    ) -> PyResult<T> {
        match engine_of(&mut self.engine) {
            Engine::Inline(core) => Ok(look(core)),
            Engine::Threaded(threaded) => {
                let read = py.detach(|| {
                    threaded.hand_over(None)?;
                    threaded
                        .worker
                        .inspect(move |core| (!worker_broken()).then(|| look(core)))
                });
                threaded.replies.take(&mut self.refused);
                match read {
                    Ok(Some(value)) => Ok(value),
                    Ok(None) => Err(self.raise_broken(py)),
                    Err(error) => Err(self.worker_gone(error)),
                }
            }
            Engine::Gone => Err(PoisonedError::new_err("the monitor's thread is gone")),
        }
    }
}

impl Drop for Monitor {
    /// Hands over the calls gathered for the monitor's thread and joins it once it has
    /// applied every call, without the GIL: a queued removal may be asking a callable.
    fn drop(&mut self) {
        let Engine::Threaded(threaded) =
            std::mem::replace(engine_of(&mut self.engine), Engine::Gone)
        else {
            return;
        };
        let mut threaded = Some(threaded);
        let mut stop = || {
            if let Some(mut threaded) = threaded.take() {
                let _ = threaded.hand_over(None);
            } // dropping the worker joins it
        };
        // At the interpreter's shutdown: joined with the GIL held.
        Python::try_attach(|py| py.detach(&mut stop));
        stop();
    }
}

/// Draws witnesses in the callable's bounds with the GIL released (the callable takes it
/// for each question); an exception raised there reaches the caller.
fn resolve_config(
    py: Python<'_>,
    config: &MonitorConfig,
    space: &Space,
) -> PyResult<roadmap_monitor::MonitorConfig> {
    let outcome = py.detach(|| catch_unwind(AssertUnwindSafe(|| config.resolve(space))));
    match outcome {
        Ok(resolved) => resolved,
        Err(payload) if payload.is::<CallbackFailed>() => Err(space
            .callable()
            .and_then(|c| c.take_failure())
            .unwrap_or_else(|| PyRuntimeError::new_err("the visible callable failed"))),
        Err(payload) => Err(PyRuntimeError::new_err(format!(
            "internal error while drawing witnesses: {} (a bug in roadmap-monitor: please report it)",
            panic_text(&*payload)
        ))),
    }
}

fn check_queue(queue: usize) -> PyResult<()> {
    if queue == 0 {
        return Err(value_error(
            "queue: 0 batches; the queue holds at least 1 batch",
        ));
    }
    Ok(())
}

#[pymethods]
impl Monitor {
    #[new]
    #[pyo3(signature = (config, scene = None, *, visible = None, lower = None, upper = None, rollback = true, threaded = false, queue = 64))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        config: &Bound<'_, MonitorConfig>,
        scene: Option<&Bound<'_, PyAny>>,
        visible: Option<&Bound<'_, PyAny>>,
        lower: Option<&Bound<'_, PyAny>>,
        upper: Option<&Bound<'_, PyAny>>,
        rollback: bool,
        threaded: bool,
        queue: usize,
    ) -> PyResult<Self> {
        check_queue(queue)?;
        let space = space_of(scene, visible, lower, upper)?;
        let resolved = resolve_config(py, config.get(), &space)?;
        let core = Core::new(resolved, space).map_err(build_error)?;
        Self::start(core, rollback, threaded, queue)
    }

    /// A monitor in the state of ``snapshot`` (bytes of ``Monitor.snapshot()``), asking
    /// the local planner given as to ``Monitor(...)`` (a snapshot holds no local planner:
    /// pass the same one again), inline or ``threaded`` as ``Monitor(...)``. It goes on
    /// exactly as the snapshotted monitor would. Raises ``ValueError`` for bytes that are
    /// not a whole, valid snapshot, or a local planner of another dimension.
    #[staticmethod]
    #[pyo3(signature = (snapshot, scene = None, *, visible = None, lower = None, upper = None, rollback = true, threaded = false, queue = 64))]
    #[allow(clippy::too_many_arguments)]
    fn restore(
        py: Python<'_>,
        snapshot: &[u8],
        scene: Option<&Bound<'_, PyAny>>,
        visible: Option<&Bound<'_, PyAny>>,
        lower: Option<&Bound<'_, PyAny>>,
        upper: Option<&Bound<'_, PyAny>>,
        rollback: bool,
        threaded: bool,
        queue: usize,
    ) -> PyResult<Self> {
        check_queue(queue)?;
        let space = space_of(scene, visible, lower, upper)?;
        let snapshot = Snapshot::read_from(snapshot).map_err(snapshot_error)?;
        let core = py
            .detach(|| Core::restore(snapshot, space))
            .map_err(snapshot_error)?;
        Self::start(core, rollback, threaded, queue)
    }

    /// Adds node ``id`` (an int in [0, 2^64)) at configuration ``q`` (a 1-D float64 array
    /// or a sequence of floats). O(1) amortized; asks nothing.
    fn add_node(
        &mut self,
        py: Python<'_>,
        id: &Bound<'_, PyAny>,
        q: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let call = self.number();
        let id = input::id(id, "id")?;
        let q = input::point(q, "q")?;
        self.edit(py, call, Edit::Node { id, q: &q }).map(drop)
    }

    /// Adds ``len(ids)`` nodes: ``ids[i]`` (a 1-D integer array or list) at ``qs[i]`` (a
    /// ``(n, dimension)`` float64 array, read in place, or a list of configurations), and
    /// with ``edges`` (an ``(m, 2)`` id array or list of pairs) the edges among them and to
    /// earlier nodes; returns how many edges were new (queued: how many were given). One
    /// call, all or none: the whole batch is checked first (ids repeated within it
    /// included), and a refusal names the first bad node or edge and adds nothing. O(n +
    /// m) amortized.
    ///
    /// Give a batch's edges here rather than in a later ``add_edges``: each node then goes
    /// in with its edges, as a planner connects the node it just added, which is the
    /// monitor's fast path (an edge whose newer end is not the newest node is kept aside,
    /// several times slower).
    #[pyo3(signature = (ids, qs, edges = None))]
    fn add_nodes(
        &mut self,
        py: Python<'_>,
        ids: &Bound<'_, PyAny>,
        qs: &Bound<'_, PyAny>,
        edges: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<u64> {
        let call = self.number();
        let ids = input::ids(ids, "ids")?;
        let mut qs = input::points(qs, "qs")?;
        if qs.rows() != ids.len() {
            return Err(value_error(format!(
                "ids has {} entries but qs has {} rows",
                ids.len(),
                qs.rows()
            )));
        }
        let pairs = match edges {
            Some(edges) => input::pairs(edges, "edges")?,
            None => Vec::new(),
        };
        let stride = qs.columns();
        let edit = Edit::Nodes {
            ids,
            values: qs.flat(),
            stride,
            pairs,
        };
        self.edit(py, call, edit)
    }

    /// Adds the undirected edge ``a``-``b``; returns whether it was new (a repeated edge
    /// changes nothing; queued: ``True``). O(1) amortized; asks nothing.
    fn add_edge(
        &mut self,
        py: Python<'_>,
        a: &Bound<'_, PyAny>,
        b: &Bound<'_, PyAny>,
    ) -> PyResult<bool> {
        let call = self.number();
        let (a, b) = (input::id(a, "a")?, input::id(b, "b")?);
        Ok(self.edit(py, call, Edit::Edge { a, b })? != 0)
    }

    /// Adds the edges of ``pairs`` (an ``(n, 2)`` integer array or a list of id pairs);
    /// returns how many were new (queued: how many were given). All or none: a bad pair
    /// (an unknown node, a self-loop) adds no edge. O(n) amortized; asks nothing.
    fn add_edges(&mut self, py: Python<'_>, pairs: &Bound<'_, PyAny>) -> PyResult<u64> {
        let call = self.number();
        let pairs = input::pairs(pairs, "pairs")?;
        self.edit(py, call, Edit::Edges { pairs })
    }

    /// Removes the edge ``a``-``b`` (a lazy planner dropping an edge it found invalid).
    /// Every figure stays exact; the cost is a split search bounded by the smaller part.
    fn remove_edge(
        &mut self,
        py: Python<'_>,
        a: &Bound<'_, PyAny>,
        b: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let call = self.number();
        let (a, b) = (input::id(a, "a")?, input::id(b, "b")?);
        self.edit(py, call, Edit::RemoveEdge { a, b }).map(drop)
    }

    /// Removes node ``id`` and its edges. It may come back later only with the same
    /// configuration.
    fn remove_node(&mut self, py: Python<'_>, id: &Bound<'_, PyAny>) -> PyResult<()> {
        let call = self.number();
        let id = input::id(id, "id")?;
        self.edit(py, call, Edit::RemoveNode { id }).map(drop)
    }

    /// Closes a checkpoint: the figures now, revealing and trapped nodes against the
    /// previous checkpoint, and the criterion's verdict, as a ``Report``. Asks the local
    /// planner (each pair at most once per run), without the GIL. Threaded: waits for
    /// the monitor's thread; when it raises the refusal of an earlier call, the
    /// checkpoint was taken all the same (``last_report``).
    fn checkpoint(&mut self, py: Python<'_>) -> PyResult<Report> {
        let report = self.ask(py, |core| core.checkpoint())?;
        Report::new(py, &report)
    }

    /// Asks for a checkpoint after every call made before it. Threaded, without waiting:
    /// the call is queued and the planner goes on while the monitor's thread takes it
    /// (a callable that raises there, or the refusal of an earlier call, is raised by a
    /// later call, as a refused ``add_*``). Inline, the checkpoint is taken now, as
    /// ``checkpoint()``. Either way its report comes through ``next_report()`` or
    /// ``wait_reports()``. Numbered as the ``add_*`` and ``remove_*`` calls are.
    fn request_checkpoint(&mut self, py: Python<'_>) -> PyResult<()> {
        self.usable()?;
        let call = self.number();
        let rollback = self.rollback;
        match engine_of(&mut self.engine) {
            Engine::Inline(core) => {
                let taken = py.detach(|| guarded(core, rollback, |core| core.checkpoint()));
                let report = taken.map_err(|failure| self.failed(failure))?;
                self.reports.push_back(report);
            }
            Engine::Threaded(threaded) => {
                threaded.replies.take(&mut self.refused);
                threaded.chunk.calls.push((call, Queued::Checkpoint));
                if let Err(error) = threaded.hand_over(Some(py)) {
                    return Err(self.worker_gone(error));
                }
            }
            Engine::Gone => return Err(PoisonedError::new_err("the monitor's thread is gone")),
        }
        self.raise_refused(py)
    }

    /// The oldest report of a ``request_checkpoint()`` that has arrived and was not taken,
    /// or ``None``; never waits. Reports that arrived before a failure poisoned the monitor
    /// stay readable. O(size of a report).
    fn next_report(&mut self, py: Python<'_>) -> PyResult<Option<Report>> {
        if let Engine::Threaded(threaded) = engine_of(&mut self.engine) {
            threaded.replies.take_reports(&mut self.reports);
        }
        self.reports
            .pop_front()
            .map(|report| Report::new(py, &report))
            .transpose()
    }

    /// Waits for every requested checkpoint (threaded: for the monitor's thread to apply
    /// every call made before) and returns the reports not taken yet, oldest first. Raises
    /// the oldest refusal not raised yet instead, as ``checkpoint()``; the reports then
    /// wait for the next call.
    fn wait_reports(&mut self, py: Python<'_>) -> PyResult<Vec<Report>> {
        self.usable()?;
        self.read(py, |_| ())?;
        if let Engine::Threaded(threaded) = engine_of(&mut self.engine) {
            threaded.replies.take_reports(&mut self.reports);
        }
        self.raise_refused(py)?;
        self.reports
            .drain(..)
            .map(|report| Report::new(py, &report))
            .collect()
    }

    /// The figures of the roadmap now, without closing a checkpoint. Asks the witnesses
    /// about the nodes added since the last read, without the GIL (threaded: waits for
    /// the monitor's thread).
    fn figures(&mut self, py: Python<'_>) -> PyResult<Figures> {
        let figures = self.ask(py, |core| core.figures())?;
        Figures::new(py, &figures)
    }

    /// Whether the convergence criterion held at the last checkpoint. O(1) (threaded:
    /// waits for the thread).
    fn converged(&mut self, py: Python<'_>) -> PyResult<bool> {
        self.usable()?;
        self.read(py, |core| core.converged())
    }

    /// Whether the planner should stop: converged, or a limit such as ``node_cap``
    /// reached, at the last checkpoint. O(1) (threaded: waits for the thread).
    fn should_stop(&mut self, py: Python<'_>) -> PyResult<bool> {
        self.usable()?;
        self.read(py, |core| core.should_stop())
    }

    /// The whole state of the monitor but its local planner, as bytes (the versioned,
    /// CRC-checked snapshot file of ``roadmap-monitor``). O(state size).
    fn snapshot<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyBytes>> {
        self.usable()?;
        let bytes = self.read(py, |core| {
            let mut bytes = Vec::new();
            core.snapshot().write_to(&mut bytes).map(|()| bytes)
        })?;
        Ok(PyBytes::new(py, &bytes.map_err(snapshot_error)?))
    }

    /// The last checkpoint's report, or ``None`` before the first.
    #[getter]
    fn last_report(&mut self, py: Python<'_>) -> PyResult<Option<Report>> {
        self.usable()?;
        self.read(py, |core| core.last_report().cloned())?
            .map(|r| Report::new(py, &r))
            .transpose()
    }

    /// Whether ``id`` is a node now.
    fn contains_node(&mut self, py: Python<'_>, id: &Bound<'_, PyAny>) -> PyResult<bool> {
        self.usable()?;
        let id = input::id(id, "id")?;
        self.read(py, move |core| core.contains_node(id))
    }

    /// The configuration of node ``id`` as a 1-D array, or ``None`` when it is not a node.
    fn configuration<'py>(
        &mut self,
        py: Python<'py>,
        id: &Bound<'_, PyAny>,
    ) -> PyResult<Option<Bound<'py, PyArray1<f64>>>> {
        self.usable()?;
        let id = input::id(id, "id")?;
        let q = self.read(py, move |core| core.configuration(id).map(<[f64]>::to_vec))?;
        Ok(q.map(|q| PyArray1::from_vec(py, q)))
    }

    /// Waits for the monitor's thread (``threaded=True``) to apply every call made, joins
    /// it, and goes on inline, with the same state; raises the oldest refusal not raised
    /// yet (call ``close()`` again for the next). With ``threaded=False``, only the
    /// latter. ``with Monitor(...) as m:`` closes at the end of the block.
    fn close(&mut self, py: Python<'_>) -> PyResult<()> {
        let engine = engine_of(&mut self.engine);
        if let Engine::Threaded(_) = engine {
            let Engine::Threaded(mut threaded) = std::mem::replace(engine, Engine::Gone) else {
                unreachable!("matched above")
            };
            let finished = py.detach(|| {
                threaded.hand_over(None)?;
                threaded
                    .worker
                    .finish()
                    .map(|(core, _)| (core, threaded.replies))
            });
            match finished {
                Ok((core, replies)) => {
                    replies.take(&mut self.refused);
                    replies.take_reports(&mut self.reports);
                    *engine_of(&mut self.engine) = Engine::Inline(core);
                }
                Err(error) => return Err(self.worker_gone(error)),
            }
        }
        self.raise_refused(py)
    }

    fn __enter__(slf: Bound<'_, Self>) -> Bound<'_, Self> {
        slf
    }

    /// Closes; an exception leaving the block takes precedence over a refusal.
    #[pyo3(signature = (exc_type = None, _exc_value = None, _traceback = None))]
    fn __exit__(
        &mut self,
        py: Python<'_>,
        exc_type: Option<&Bound<'_, PyAny>>,
        _exc_value: Option<&Bound<'_, PyAny>>,
        _traceback: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<bool> {
        let closed = self.close(py);
        if exc_type.is_none_or(|t| t.is_none()) {
            closed?;
        }
        Ok(false)
    }

    /// Whether the monitor's work runs on a thread of its own now (``threaded=True``,
    /// until ``close()``).
    #[getter]
    fn threaded(&mut self) -> bool {
        matches!(engine_of(&mut self.engine), Engine::Threaded(_))
    }

    /// The config the monitor was built with (its witnesses drawn, when they were to be).
    #[getter]
    fn config(&self) -> MonitorConfig {
        MonitorConfig {
            inner: self.config.clone(),
            sample: None,
        }
    }

    /// The witnesses as a ``(W, dimension)`` array.
    #[getter]
    fn witnesses<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let rows: Vec<Vec<f64>> = self.config.witnesses().map(<[f64]>::to_vec).collect();
        witness_array(py, &rows, self.config.dimension())
    }

    /// The number of values of a configuration.
    #[getter]
    fn dimension(&self) -> usize {
        self.config.dimension()
    }

    /// Live nodes. O(1) (threaded: waits for the thread).
    #[getter]
    fn nodes(&mut self, py: Python<'_>) -> PyResult<u64> {
        self.read(py, |core| core.nodes())
    }

    /// Distinct edges. O(1) (threaded: waits for the thread).
    #[getter]
    fn edges(&mut self, py: Python<'_>) -> PyResult<u64> {
        self.read(py, |core| core.edges())
    }

    /// Connected components. O(1) (threaded: waits for the thread).
    #[getter]
    fn components(&mut self, py: Python<'_>) -> PyResult<u64> {
        self.read(py, |core| core.components())
    }

    /// Visibility questions asked so far. O(1) (threaded: waits for the thread).
    #[getter]
    fn oracle_calls(&mut self, py: Python<'_>) -> PyResult<u64> {
        self.read(py, |core| core.oracle_calls())
    }

    /// Whether an earlier failure left the monitor unusable.
    #[getter]
    fn poisoned(&self) -> bool {
        self.poisoned.is_some()
    }

    fn __len__(&mut self, py: Python<'_>) -> PyResult<usize> {
        Ok(self.nodes(py)? as usize)
    }

    fn __repr__(&mut self, py: Python<'_>) -> String {
        let threaded = self.threaded();
        let counts = self
            .read(py, |core| {
                format!(
                    "nodes={}, edges={}, components={}",
                    core.nodes(),
                    core.edges(),
                    core.components()
                )
            })
            .unwrap_or_else(|_| "gone".to_string());
        format!(
            "Monitor(dimension={}, {counts}, witnesses={}, criterion={:?}{}{})",
            self.config.dimension(),
            self.config.witness_count(),
            self.config.criterion().name(),
            if threaded { ", threaded" } else { "" },
            if self.poisoned.is_some() {
                ", poisoned"
            } else {
                ""
            }
        )
    }
}
