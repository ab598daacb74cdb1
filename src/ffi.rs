//! The C ABI over the [`Monitor`] (feature `capi`): the functions declared in
//! `clients/c/roadmap_monitor_capi.h`, for planners written in C and C++ (OMPL, MoveIt).
//! A handle holds a monitor in this process ([`rm_monitor_create`]) or, with feature
//! `ipc`, a session with a `roadmap-monitor sidecar` process (`rm_monitor_connect`,
//! `src/ffi/sidecar.rs`); the other calls take either.
//!
//! Rules every function keeps (docs/c-and-cpp.md):
//!
//! - It returns an [`RmStatus`]; [`rm_last_error`] then holds a message naming what was
//!   wrong (empty after a success), per thread.
//! - A refused call changes nothing.
//! - No Rust panic crosses the boundary: a panic is caught and becomes
//!   [`RmStatus::Panic`]; the monitor it happened in is then *poisoned* (every later call
//!   on it but [`rm_monitor_free`] returns [`RmStatus::Poisoned`]), since a half-done call
//!   cannot be trusted.
//! - The visibility callback answers 1 (visible), 0 (not visible) or anything else (an
//!   error). An error aborts the call that asked: [`RmStatus::Callback`]. Only
//!   [`rm_monitor_checkpoint`] and [`rm_monitor_figures`] ask (and [`rm_monitor_create`],
//!   when it samples witnesses); after such a failure the monitor is restored to its state
//!   before the call when it was created with `rollback_on_callback_error` (that costs a
//!   copy of the monitor per asking call), and poisoned otherwise.
//! - A sidecar handle refuses at the call what the in-process monitor would (it mirrors
//!   the roadmap it sent), never waits past its timeouts, and turns a dead sidecar into
//!   [`RmStatus::Disconnected`].
//!
//! Everything here is `unsafe extern "C"`: the caller promises that each non-null pointer
//! points at as many valid values as the call's counts say.

use crate::report::{CheckpointNumbers, STOPPED_BY_LEN, text_field};
use crate::space::{AlignedBox, BoundedVisibility};
use crate::{
    AddEdgeError, AddNodeError, AddNodesError, BuildError, CheckpointReport, ConfigurationError,
    Configurations, Criterion, DEFAULT_CONFIDENCE, Figures, Monitor, MonitorConfig,
    RemoveEdgeError, UsableBasis, Visibility,
};
use std::cell::RefCell;
use std::ffi::{CStr, CString, c_char, c_int, c_void};
use std::panic::{AssertUnwindSafe, catch_unwind, resume_unwind};
use std::sync::atomic::{AtomicI32, Ordering};
use std::sync::{Arc, Mutex};

#[cfg(feature = "ipc")]
mod sidecar;
mod threaded;
#[cfg(feature = "ipc")]
pub use sidecar::{RmConnectOptions, rm_connect_options_default, rm_monitor_connect};

/// The version of this ABI: [`rm_abi_version`] returns it; the header defines
/// `RM_CAPI_VERSION` to the same number. Version 2: the in-process calls and the sidecar
/// handle (`rm_monitor_connect`, statuses 14 to 19). Version 3: the report's numbers end
/// with `ruled_out_chance` and `quiet_nodes` (an `rm_checkpoint` of 312 bytes). Version 4:
/// then `witness_unreached` (320 bytes). Version 5: a checkpoint asked for without waiting
/// (`rm_monitor_request_checkpoint`, `rm_monitor_latest_report`).
pub const RM_CAPI_VERSION: u32 = 5;

/// What a call of the C ABI did.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RmStatus {
    /// Done.
    Ok = 0,
    /// A pointer the call needs is null.
    Null = 1,
    /// The options of `rm_monitor_create` are refused (dimension 0, bounds, witnesses,
    /// usable fraction or basis, criterion, confidence).
    Config = 2,
    /// A configuration has the wrong dimension.
    Dimension = 3,
    /// A configuration holds NaN or an infinity.
    NotFinite = 4,
    /// A configuration lies outside the bounds.
    OutOfBounds = 5,
    /// A node id exists already (or came back with another configuration).
    DuplicateId = 6,
    /// A node id is not a node of the roadmap.
    UnknownNode = 7,
    /// An edge from a node to itself.
    SelfLoop = 8,
    /// Two nodes exist but no edge joins them.
    NoSuchEdge = 9,
    /// The visibility callback reported an error.
    Callback = 10,
    /// An earlier failure left this monitor unusable; free it.
    Poisoned = 11,
    /// A Rust panic was caught (a bug in the library: please report it).
    Panic = 12,
    /// The roadmap holds the most nodes the monitor can index.
    Full = 13,
    /// `rm_monitor_connect`: no sidecar answered, or it refused the session (wrong
    /// dimension or scene, bad witnesses, busy); the message says which.
    Connect = 14,
    /// The sidecar is gone (it died or ended the session): free the handle.
    Disconnected = 15,
    /// The sidecar did not take the events, or send the report, within the timeout.
    Timeout = 16,
    /// The sidecar refused input that only it could judge (a node outside its scene's
    /// bounds when no bounds were given at connect); the report is still filled.
    Rejected = 17,
    /// A sidecar handle is used on a thread other than the one that connected it.
    WrongThread = 18,
    /// The call is not available on this kind of handle (the figures between checkpoints
    /// of a sidecar, the values of its own witnesses).
    Unsupported = 19,
}

/// The visibility callback: `p` and `q` point at `dimension` values each; returns 1 when
/// the local planner connects them, 0 when it does not, anything else for an error.
pub type RmVisibleFn = Option<
    unsafe extern "C" fn(
        user: *mut c_void,
        p: *const f64,
        q: *const f64,
        dimension: usize,
    ) -> c_int,
>;

/// How to build a monitor; [`rm_options_default`] fills the defaults.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct RmOptions {
    /// The dimension of C-space (at least 1).
    pub dimension: usize,
    /// The local planner; required.
    pub visible: RmVisibleFn,
    /// Passed to every call of `visible`.
    pub user: *mut c_void,
    /// Nonzero when `visible` may be called from several threads at once; otherwise the
    /// calls are serialized (they may still come from threads other than the caller's).
    pub thread_safe: c_int,
    /// The bounds of C-space, `dimension` values each, or both null for unbounded. Nodes and
    /// witnesses outside them are refused; required to sample witnesses.
    pub lower: *const f64,
    /// See `lower`.
    pub upper: *const f64,
    /// Given witnesses, `witness_count * dimension` values (witness-major), or null.
    pub witnesses: *const f64,
    /// How many given witnesses.
    pub witness_count: usize,
    /// When `witnesses` is null: how many witnesses to sample uniformly within the bounds,
    /// kept where `visible(q, q)` is 1 (at most `1000 * n + 1000` attempts).
    pub sample_witnesses: usize,
    /// The seed of the witness sampler (ChaCha8, as `sample_witnesses` in Rust: the same
    /// seed and bounds give the same witnesses as a `BoxesSpace` with those bounds).
    pub seed: u64,
    /// The usable fraction in [0, 1] (default 0.01).
    pub usable_fraction: f64,
    /// What the fraction is of: 0 the largest component (default), 1 all nodes.
    pub usable_basis: c_int,
    /// The criterion as on the command line (`confident`, `spec3b:window=4`, `none`, ...);
    /// null for the default (`confident`).
    pub criterion: *const c_char,
    /// When nonzero, also stop at this many nodes (`criterion | node_cap`).
    pub node_cap: u64,
    /// The confidence level of the intervals, in (0, 1) (default 0.95).
    pub confidence: f64,
    /// Nonzero: a checkpoint whose callback fails leaves the monitor as it was before the
    /// call, at the cost of one copy of the monitor per checkpoint. Zero: it poisons it.
    pub rollback_on_callback_error: c_int,
}

/// The figures and their intervals: the core's [`Figures`] itself (`rm_figures` in C).
pub type RmFigures = Figures;

/// One checkpoint's report, as [`CheckpointReport`]: its numbers as the core lays them
/// out, embedded by value, and the verdict.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct RmCheckpoint {
    /// Every number of the report: the checkpoint's number, the figures, revealing and
    /// trapped nodes, new nodes, visibility queries.
    pub numbers: CheckpointNumbers,
    /// 1 when the convergence criterion holds.
    pub converged: c_int,
    /// 1 when a criterion (convergence or a limit) says stop; then `stopped_by` names it.
    pub stopped: c_int,
    /// The name of the criterion that holds, or "": always NUL-terminated, a longer name
    /// cut at a character boundary.
    pub stopped_by: [c_char; STOPPED_BY_LEN],
}

impl RmCheckpoint {
    /// Names the criterion that says stop.
    fn stop_by(&mut self, name: &str) {
        self.stopped = 1;
        self.stopped_by = text_field(name).map(|byte: u8| byte as c_char);
    }
}

impl From<&CheckpointReport> for RmCheckpoint {
    fn from(r: &CheckpointReport) -> Self {
        let mut out = Self {
            numbers: r.numbers,
            converged: r.converged as c_int,
            stopped: 0,
            stopped_by: [0; STOPPED_BY_LEN],
        };
        if let Some(name) = &r.stopped_by {
            out.stop_by(name);
        }
        out
    }
}

/// The payload a failing callback unwinds with (through `resume_unwind`, so that no panic
/// message is printed).
struct CallbackFailure(c_int);

/// The planner's local planner behind a C function pointer.
struct CVisibility {
    visible: unsafe extern "C" fn(*mut c_void, *const f64, *const f64, usize) -> c_int,
    user: *mut c_void,
    /// Serializes the calls of a callback that is not thread-safe.
    serial: Option<Mutex<()>>,
    bounds: Option<AlignedBox>,
    dimension: usize,
    /// The first error code the callback returned (0: none yet).
    failure: AtomicI32,
}

// The caller promises (rm_options) that `user` may be used from other threads, one at a
// time unless `thread_safe`; `serial` enforces the one at a time.
unsafe impl Send for CVisibility {}
unsafe impl Sync for CVisibility {}

impl CVisibility {
    fn ask(&self, p: &[f64], q: &[f64]) -> bool {
        if self.failure.load(Ordering::Relaxed) != 0 {
            resume_unwind(Box::new(CallbackFailure(
                self.failure.load(Ordering::Relaxed),
            )));
        }
        let answer = {
            let _turn = self
                .serial
                .as_ref()
                .map(|m| m.lock().unwrap_or_else(|poisoned| poisoned.into_inner()));
            // SAFETY: both slices hold `dimension` values; the caller vouched for `user`.
            unsafe { (self.visible)(self.user, p.as_ptr(), q.as_ptr(), self.dimension) }
        };
        match answer {
            0 => false,
            1 => true,
            code => {
                let code = if code == 0 { -1 } else { code };
                self.failure.store(code, Ordering::Relaxed);
                resume_unwind(Box::new(CallbackFailure(code)));
            }
        }
    }
}

impl Visibility for CVisibility {
    fn visible(&self, p: &[f64], q: &[f64]) -> bool {
        self.contains(p) && self.contains(q) && self.ask(p, q)
    }
    fn visible_inside(&self, p: &[f64], q: &[f64]) -> bool {
        self.ask(p, q)
    }
    fn contains(&self, q: &[f64]) -> bool {
        self.bounds.as_ref().is_none_or(|b| b.contains(q))
    }
    fn dimension(&self) -> Option<usize> {
        Some(self.dimension)
    }
}

/// A monitor behind the C ABI, in this process or a sidecar session: opaque to C.
pub struct RmMonitor {
    handle: Box<dyn Handle>,
}

/// What a handle of either kind does: the in-process monitor ([`Local`]) or a session with
/// a sidecar (`sidecar::Remote`). Each method checks its whole input before it changes
/// anything, and refuses as the in-process monitor would.
trait Handle {
    /// Why the handle is unusable, if it is.
    fn poisoned(&self) -> Option<&str>;
    /// Marks the handle unusable (after a panic inside one of its calls).
    fn poison(&mut self, why: String);
    /// Refuses a call the handle cannot take on this thread or any more (a sidecar gone).
    fn usable_here(&mut self) -> Outcome {
        Ok(())
    }
    /// The dimension of its configurations.
    fn dimension(&self) -> usize;
    fn add_node(&mut self, id: u64, q: &[f64]) -> Outcome;
    /// All or none; `qs` holds `ids.len() * dimension` values.
    fn add_nodes(&mut self, ids: &[u64], qs: &[f64], dimension: usize) -> Outcome;
    fn add_edge(&mut self, a: u64, b: u64) -> Result<bool, Refusal>;
    fn add_edges(&mut self, a: u64, others: &[u64]) -> Result<u64, Refusal>;
    fn remove_edge(&mut self, a: u64, b: u64) -> Outcome;
    fn remove_node(&mut self, id: u64) -> Outcome;
    /// The report, and a refusal to return beside it when the report is still worth
    /// reading (a sidecar that refused input only it could judge).
    fn checkpoint(&mut self) -> Result<(RmCheckpoint, Option<Refusal>), Refusal>;
    /// Asks for a checkpoint without waiting for its report where the work runs elsewhere
    /// (queued for the thread, sent to the sidecar); in process it is taken now.
    fn request_checkpoint(&mut self) -> Outcome;
    /// The newest report that has arrived, never waiting, with a refusal to return beside
    /// it as [`checkpoint`](Self::checkpoint) has.
    fn latest_report(&mut self) -> Result<Option<(RmCheckpoint, Option<Refusal>)>, Refusal>;
    fn figures(&mut self) -> Result<RmFigures, Refusal>;
    /// Nodes, edges, visibility queries.
    fn counts(&mut self) -> [u64; 3];
    fn converged(&mut self) -> bool;
    fn should_stop(&mut self) -> bool;
    /// How many witnesses, and their values when this side knows them.
    fn witnesses(&self) -> (usize, Option<Vec<&[f64]>>);
}

/// The in-process monitor behind a handle of `rm_monitor_create`.
struct Local {
    monitor: Monitor<Arc<CVisibility>>,
    visibility: Arc<CVisibility>,
    rollback: bool,
    poisoned: Option<String>,
}

thread_local! {
    static LAST_ERROR: RefCell<CString> = RefCell::new(CString::default());
}

fn set_last_error(message: &str) {
    let text = CString::new(message.replace('\0', " ")).unwrap_or_default();
    LAST_ERROR.with(|slot| *slot.borrow_mut() = text);
}

/// A refusal: a status and what was wrong.
struct Refusal(RmStatus, String);

type Outcome = Result<(), Refusal>;

fn refuse(status: RmStatus, message: impl Into<String>) -> Refusal {
    Refusal(status, message.into())
}

/// Runs `body`, catching any panic; records the message and returns the status.
fn guarded(body: impl FnOnce() -> Outcome) -> RmStatus {
    let outcome = catch_unwind(AssertUnwindSafe(body)).unwrap_or_else(|payload| {
        Err(match payload.downcast_ref::<CallbackFailure>() {
            Some(CallbackFailure(code)) => refuse(
                RmStatus::Callback,
                format!("the visibility callback reported error {code}"),
            ),
            None => refuse(
                RmStatus::Panic,
                format!("panic: {}", crate::monitor::panic_text(&*payload)),
            ),
        })
    });
    match outcome {
        Ok(()) => {
            set_last_error("");
            RmStatus::Ok
        }
        Err(Refusal(status, message)) => {
            set_last_error(&message);
            status
        }
    }
}

/// Writes what `read` gives of the live monitor behind `monitor` into `*out`: the shape
/// of every call that reads one value out. Refuses a null or poisoned monitor and a null
/// `out` before `read` runs.
///
/// # Safety
///
/// `monitor` is null or a live handle; `out` is null or writable.
unsafe fn read_into<T>(
    monitor: *mut RmMonitor,
    out: *mut T,
    read: impl FnOnce(&mut dyn Handle) -> Result<T, Refusal>,
) -> RmStatus {
    guarded(|| {
        // SAFETY: the caller's promise.
        let value = unsafe {
            with_handle(monitor, |h| {
                if out.is_null() {
                    return Err(refuse(RmStatus::Null, "out is null"));
                }
                read(h)
            })?
        };
        // SAFETY: checked non-null; the caller's promise.
        unsafe { out.write(value) };
        Ok(())
    })
}

/// Runs `call` on the handle behind `monitor`, unless it is null, poisoned or unusable
/// here; a panic inside poisons the handle (a half-done call cannot be trusted).
///
/// # Safety
///
/// `monitor` is null or came from `rm_monitor_create` or `rm_monitor_connect` and was
/// not freed.
unsafe fn with_handle<T>(
    monitor: *mut RmMonitor,
    call: impl FnOnce(&mut dyn Handle) -> Result<T, Refusal>,
) -> Result<T, Refusal> {
    // SAFETY: the caller's promise.
    let m = unsafe { monitor.as_mut() }.ok_or_else(|| refuse(RmStatus::Null, "monitor is null"))?;
    let handle = m.handle.as_mut();
    if let Some(why) = handle.poisoned() {
        return Err(refuse(
            RmStatus::Poisoned,
            format!("the monitor is unusable after an earlier failure ({why}); free it"),
        ));
    }
    handle.usable_here()?;
    match catch_unwind(AssertUnwindSafe(|| call(&mut *handle))) {
        Ok(result) => result,
        Err(payload) => {
            let why = format!("panic: {}", crate::monitor::panic_text(&*payload));
            handle.poison(why.clone());
            Err(refuse(RmStatus::Panic, why))
        }
    }
}

/// A slice from a C pointer and a length; null is refused unless the length is 0.
///
/// # Safety
///
/// A non-null `ptr` points at `len` values.
unsafe fn slice<'a, T>(ptr: *const T, len: usize, what: &str) -> Result<&'a [T], Refusal> {
    if len == 0 {
        return Ok(&[]);
    }
    if ptr.is_null() {
        return Err(refuse(RmStatus::Null, format!("{what} is null")));
    }
    // SAFETY: the caller's promise.
    Ok(unsafe { std::slice::from_raw_parts(ptr, len) })
}

fn configuration_refusal(what: String, error: &ConfigurationError) -> Refusal {
    let status = match error {
        ConfigurationError::WrongDimension { .. } => RmStatus::Dimension,
        ConfigurationError::NotFinite { .. } => RmStatus::NotFinite,
        ConfigurationError::OutOfBounds => RmStatus::OutOfBounds,
    };
    refuse(status, format!("{what}: {error}"))
}

fn build_refusal(error: BuildError) -> Refusal {
    match &error {
        BuildError::Witness { index, error } => {
            configuration_refusal(format!("witness {index}"), error)
        }
        _ => refuse(RmStatus::Config, error.to_string()),
    }
}

fn add_node_refusal(error: AddNodeError) -> Refusal {
    match &error {
        AddNodeError::Configuration { id, error } => {
            configuration_refusal(format!("node {id}"), error)
        }
        AddNodeError::DuplicateId(_) | AddNodeError::ChangedConfiguration(_) => {
            refuse(RmStatus::DuplicateId, error.to_string())
        }
        AddNodeError::Full => refuse(RmStatus::Full, error.to_string()),
    }
}

fn add_nodes_refusal(error: AddNodesError) -> Refusal {
    match error {
        AddNodesError::Node { error, .. } => add_node_refusal(error),
        // The boundary hands over `count * dimension` values for `count` ids.
        AddNodesError::Count { .. } => refuse(RmStatus::Dimension, error.to_string()),
    }
}

/// The bounds of `rm_options` or `rm_connect_options`: both null (none), or `dimension`
/// values each, finite, with lower <= upper and a finite extent (witnesses are drawn in
/// upper - lower).
///
/// # Safety
///
/// Each pointer is null or points at `dimension` values.
unsafe fn bounds(
    lower: *const f64,
    upper: *const f64,
    dimension: usize,
) -> Result<Option<AlignedBox>, Refusal> {
    let config_error = |m: String| refuse(RmStatus::Config, m);
    match (lower.is_null(), upper.is_null()) {
        (true, true) => Ok(None),
        (false, false) => {
            // SAFETY: the caller's promise.
            let (lower, upper) = unsafe {
                (
                    slice(lower, dimension, "lower")?,
                    slice(upper, dimension, "upper")?,
                )
            };
            for (i, (&lo, &hi)) in lower.iter().zip(upper).enumerate() {
                if !(lo.is_finite() && hi.is_finite() && lo <= hi) {
                    return Err(config_error(format!(
                        "bounds[{i}]: lower {lo} and upper {hi} must be finite with lower <= upper"
                    )));
                }
                if !(hi - lo).is_finite() {
                    return Err(config_error(format!(
                        "bounds[{i}]: upper - lower overflows"
                    )));
                }
            }
            Ok(Some(AlignedBox::new(lower.to_vec(), upper.to_vec())))
        }
        _ => Err(config_error(
            "give both lower and upper bounds, or neither".into(),
        )),
    }
}

fn add_edge_refusal(error: AddEdgeError) -> Refusal {
    let status = match error {
        AddEdgeError::UnknownNode(_) => RmStatus::UnknownNode,
        AddEdgeError::SelfLoop(_) => RmStatus::SelfLoop,
    };
    refuse(status, error.to_string())
}

fn remove_edge_refusal(error: RemoveEdgeError) -> Refusal {
    let status = match error {
        RemoveEdgeError::UnknownNode(_) => RmStatus::UnknownNode,
        RemoveEdgeError::NoSuchEdge(..) => RmStatus::NoSuchEdge,
    };
    refuse(status, error.to_string())
}

/// The ABI version, [`RM_CAPI_VERSION`]. Never fails.
#[unsafe(no_mangle)]
pub extern "C" fn rm_abi_version() -> u32 {
    RM_CAPI_VERSION
}

/// The message of the calling thread's last call: what was wrong, or "" after a success.
/// Valid until the thread's next call into the library; never null.
#[unsafe(no_mangle)]
pub extern "C" fn rm_last_error() -> *const c_char {
    LAST_ERROR.with(|slot| slot.borrow().as_ptr())
}

/// Fills `options` with the defaults: no callback, no bounds, no witnesses, usable
/// fraction 0.01 of the largest component, the default criterion, confidence 0.95.
///
/// # Safety
///
/// `options` is null or points at writable memory for one [`RmOptions`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn rm_options_default(options: *mut RmOptions) -> RmStatus {
    guarded(|| {
        if options.is_null() {
            return Err(refuse(RmStatus::Null, "options is null"));
        }
        let defaults = RmOptions {
            dimension: 0,
            visible: None,
            user: std::ptr::null_mut(),
            thread_safe: 0,
            lower: std::ptr::null(),
            upper: std::ptr::null(),
            witnesses: std::ptr::null(),
            witness_count: 0,
            sample_witnesses: 0,
            seed: 0,
            usable_fraction: 0.01,
            usable_basis: 0,
            criterion: std::ptr::null(),
            node_cap: 0,
            confidence: DEFAULT_CONFIDENCE,
            rollback_on_callback_error: 0,
        };
        // SAFETY: checked non-null; the caller vouched for the memory.
        unsafe { options.write(defaults) };
        Ok(())
    })
}

/// Builds a monitor from `options` into `*out` (set to null on failure). O(witnesses)
/// plus the sampling's callback calls.
///
/// Errors: `RM_ERR_NULL` (null `options`, `out`, `visible`, or a pointer whose count is
/// not 0), `RM_ERR_CONFIG` (dimension 0, only one bound, a lower bound above its upper or
/// not finite, sampling without bounds or with too few valid samples, both witnesses and
/// sampling, a bad fraction, basis, criterion or confidence), `RM_ERR_DIMENSION` /
/// `RM_ERR_NOT_FINITE` / `RM_ERR_OUT_OF_BOUNDS` for a given witness, `RM_ERR_CALLBACK`.
///
/// # Safety
///
/// `options` and `out` are null or valid; the pointers in `options` hold the counts it
/// states.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn rm_monitor_create(
    options: *const RmOptions,
    out: *mut *mut RmMonitor,
) -> RmStatus {
    // SAFETY: the caller's promises, passed on.
    unsafe { create_into(options, out, |local| Ok(Box::new(local))) }
}

/// What both constructors do around the handle `make` builds from the options' monitor:
/// `*out` cleared first, the options read, the handle handed out only when it was built.
///
/// # Safety
///
/// As [`rm_monitor_create`].
unsafe fn create_into(
    options: *const RmOptions,
    out: *mut *mut RmMonitor,
    make: impl FnOnce(Local) -> Result<Box<dyn Handle>, Refusal>,
) -> RmStatus {
    guarded(|| {
        if out.is_null() {
            return Err(refuse(RmStatus::Null, "out is null"));
        }
        // SAFETY: checked non-null.
        unsafe { out.write(std::ptr::null_mut()) };
        // SAFETY: the caller's promise.
        let o =
            unsafe { options.as_ref() }.ok_or_else(|| refuse(RmStatus::Null, "options is null"))?;
        // SAFETY: the caller's promise about the option's pointers.
        let handle = RmMonitor {
            handle: make(unsafe { create(o) }?)?,
        };
        // SAFETY: checked non-null.
        unsafe { out.write(Box::into_raw(Box::new(handle))) };
        Ok(())
    })
}

/// # Safety
///
/// The pointers in `o` hold the counts it states.
unsafe fn create(o: &RmOptions) -> Result<Local, Refusal> {
    let config_error = |m: &str| refuse(RmStatus::Config, m.to_string());
    let d = o.dimension;
    if d == 0 {
        return Err(config_error("the dimension must be at least 1"));
    }
    let visible = o
        .visible
        .ok_or_else(|| refuse(RmStatus::Null, "options.visible is null"))?;
    // SAFETY: the caller's promise: `dimension` values each, or null.
    let bounds = unsafe { bounds(o.lower, o.upper, d) }?;
    let usable_basis = match o.usable_basis {
        0 => UsableBasis::Largest,
        1 => UsableBasis::Total,
        other => {
            return Err(config_error(&format!(
                "usable_basis {other} is neither 0 (largest) nor 1 (total)"
            )));
        }
    };
    let mut criterion = if o.criterion.is_null() {
        Criterion::default()
    } else {
        // SAFETY: the caller's promise: a NUL-terminated string.
        let text = unsafe { CStr::from_ptr(o.criterion) }
            .to_str()
            .map_err(|_| config_error("criterion is not UTF-8"))?;
        text.parse::<Criterion>().map_err(build_refusal)?
    };
    if o.node_cap > 0 {
        criterion = criterion | Criterion::node_cap(o.node_cap);
    }
    let visibility = Arc::new(CVisibility {
        visible,
        user: o.user,
        serial: (o.thread_safe == 0).then(|| Mutex::new(())),
        bounds,
        dimension: d,
        failure: AtomicI32::new(0),
    });
    let mut builder = MonitorConfig::builder(d)
        .usable_fraction(o.usable_fraction)
        .usable_basis(usable_basis)
        .criterion(criterion)
        .confidence(o.confidence);
    if !o.witnesses.is_null() || o.witness_count > 0 {
        if o.sample_witnesses > 0 {
            return Err(config_error("give witnesses or sample_witnesses, not both"));
        }
        let count = o
            .witness_count
            .checked_mul(d)
            .ok_or_else(|| config_error("witness_count * dimension overflows"))?;
        // SAFETY: the caller's promise.
        let flat = unsafe { slice(o.witnesses, count, "witnesses") }?;
        builder = builder.witnesses(flat.chunks_exact(d).map(<[f64]>::to_vec).collect());
    } else if o.sample_witnesses > 0 {
        let bounds = visibility
            .bounds
            .as_ref()
            .ok_or_else(|| config_error("sample_witnesses needs lower and upper bounds"))?;
        let sampler = BoundedVisibility::new(&visibility, &bounds.lower, &bounds.upper);
        builder = builder.sample_witnesses(&sampler, o.sample_witnesses, o.seed);
    }
    let config = builder.build().map_err(build_refusal)?;
    let monitor = Monitor::new(config, Arc::clone(&visibility)).map_err(build_refusal)?;
    Ok(Local {
        monitor,
        visibility,
        rollback: o.rollback_on_callback_error != 0,
        poisoned: None,
    })
}

/// As [`rm_monitor_create`], with the monitor's work on a thread of its own
/// (docs/background.md): each call is queued for that thread (blocking only while the
/// queue is full), and `rm_monitor_checkpoint`, `rm_monitor_figures` and
/// `rm_monitor_counts` wait for it. The calls that add or remove report a refusal at a
/// later call on the handle, as that call's status, its message naming the refused call
/// by number (the handle numbers its add, remove and checkpoint calls from 0), while the
/// later call itself was made; `rm_monitor_checkpoint` reports one beside its report.
/// `*added` of the edge calls is the number of edges given (whether each is new is not
/// known when it is queued). The callback is called on that thread: `thread_safe` is
/// still honoured (the calls are serialized). A callback failure ends the thread and
/// poisons the handle (`rollback_on_callback_error` does not apply). Freeing the handle
/// waits for the thread to finish every queued call.
///
/// Errors: those of [`rm_monitor_create`]; `RM_ERR_PANIC` when no thread can be started.
///
/// # Safety
///
/// As [`rm_monitor_create`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn rm_monitor_create_threaded(
    options: *const RmOptions,
    out: *mut *mut RmMonitor,
) -> RmStatus {
    // SAFETY: the caller's promises, passed on.
    unsafe {
        create_into(options, out, |local| {
            let witnesses = local
                .monitor
                .config()
                .witnesses()
                .map(<[f64]>::to_vec)
                .collect();
            let dimension = local.visibility.dimension;
            let monitor = local
                .monitor
                .spawn()
                .map_err(|e| refuse(RmStatus::Panic, format!("no thread for the monitor: {e}")))?;
            Ok(Box::new(threaded::Threaded {
                monitor,
                visibility: local.visibility,
                dimension,
                witnesses,
                poisoned: None,
            }) as Box<dyn Handle>)
        })
    }
}

/// Frees a monitor; null is a no-op. Never fails; the handle is invalid afterwards.
///
/// # Safety
///
/// `monitor` is null or came from `rm_monitor_create` and was not freed.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn rm_monitor_free(monitor: *mut RmMonitor) {
    if monitor.is_null() {
        return;
    }
    // A panic while dropping must not unwind into C either.
    let _ = catch_unwind(AssertUnwindSafe(|| {
        // SAFETY: the caller's promise: a live handle, given back once.
        drop(unsafe { Box::from_raw(monitor) });
    }));
}

impl Local {
    /// Runs a call that asks the callback: on a callback failure, restores the copy taken
    /// before (rollback) or poisons the monitor; on a panic, poisons it.
    fn asking<T>(
        &mut self,
        call: impl FnOnce(&mut Monitor<Arc<CVisibility>>) -> T,
    ) -> Result<T, Refusal> {
        let saved = self.rollback.then(|| self.monitor.clone());
        match catch_unwind(AssertUnwindSafe(|| call(&mut self.monitor))) {
            Ok(value) => Ok(value),
            Err(payload) => {
                let failure = payload.downcast_ref::<CallbackFailure>().map(|f| f.0);
                self.visibility.failure.store(0, Ordering::Relaxed);
                match (failure, saved) {
                    (Some(code), Some(saved)) => {
                        self.monitor = saved;
                        Err(refuse(
                            RmStatus::Callback,
                            format!(
                                "the visibility callback reported error {code}; the monitor is as before the call"
                            ),
                        ))
                    }
                    (Some(code), None) => {
                        let why = format!("the visibility callback reported error {code}");
                        self.poisoned = Some(why.clone());
                        Err(refuse(
                            RmStatus::Callback,
                            format!("{why}; the monitor is poisoned"),
                        ))
                    }
                    (None, _) => {
                        let why = format!("panic: {}", crate::monitor::panic_text(&*payload));
                        self.poisoned = Some(why.clone());
                        Err(refuse(RmStatus::Panic, why))
                    }
                }
            }
        }
    }
}

impl Handle for Local {
    fn poisoned(&self) -> Option<&str> {
        self.poisoned.as_deref()
    }
    fn poison(&mut self, why: String) {
        self.poisoned = Some(why);
    }
    fn dimension(&self) -> usize {
        self.visibility.dimension
    }
    fn add_node(&mut self, id: u64, q: &[f64]) -> Outcome {
        self.monitor.add_node(id, q).map_err(add_node_refusal)
    }
    fn add_nodes(&mut self, ids: &[u64], qs: &[f64], dimension: usize) -> Outcome {
        self.monitor
            .add_nodes(ids, Configurations::flat(qs, dimension))
            .map_err(add_nodes_refusal)
    }
    fn add_edge(&mut self, a: u64, b: u64) -> Result<bool, Refusal> {
        self.monitor.add_edge(a, b).map_err(add_edge_refusal)
    }
    fn add_edges(&mut self, a: u64, others: &[u64]) -> Result<u64, Refusal> {
        self.monitor.add_edges(a, others).map_err(add_edge_refusal)
    }
    fn remove_edge(&mut self, a: u64, b: u64) -> Outcome {
        self.monitor.remove_edge(a, b).map_err(remove_edge_refusal)
    }
    fn remove_node(&mut self, id: u64) -> Outcome {
        self.monitor
            .remove_node(id)
            .map_err(|e| refuse(RmStatus::UnknownNode, e.to_string()))
    }
    fn checkpoint(&mut self) -> Result<(RmCheckpoint, Option<Refusal>), Refusal> {
        let report = self.asking(|monitor| monitor.checkpoint())?;
        Ok((RmCheckpoint::from(&report), None))
    }
    fn request_checkpoint(&mut self) -> Outcome {
        self.asking(|monitor| monitor.checkpoint()).map(drop)
    }
    fn latest_report(&mut self) -> Result<Option<(RmCheckpoint, Option<Refusal>)>, Refusal> {
        Ok(self
            .monitor
            .last_report()
            .map(|report| (RmCheckpoint::from(report), None)))
    }
    fn figures(&mut self) -> Result<RmFigures, Refusal> {
        self.asking(|monitor| monitor.figures())
    }
    fn counts(&mut self) -> [u64; 3] {
        [
            self.monitor.nodes(),
            self.monitor.edges(),
            self.monitor.oracle_calls(),
        ]
    }
    fn converged(&mut self) -> bool {
        self.monitor.converged()
    }
    fn should_stop(&mut self) -> bool {
        self.monitor.should_stop()
    }
    fn witnesses(&self) -> (usize, Option<Vec<&[f64]>>) {
        let config = self.monitor.config();
        (config.witness_count(), Some(config.witnesses().collect()))
    }
}

/// Adds node `id` at `q` (`dimension` values, which must equal the monitor's). O(1)
/// amortized; no callback. On a sidecar handle the node is batched (sent when the batch
/// is full, or at the next checkpoint).
///
/// Errors: `RM_ERR_NULL`, `RM_ERR_POISONED`, `RM_ERR_DIMENSION`, `RM_ERR_NOT_FINITE`,
/// `RM_ERR_OUT_OF_BOUNDS`, `RM_ERR_DUPLICATE_ID`, `RM_ERR_FULL`; on a sidecar handle also
/// `RM_ERR_DISCONNECTED`, `RM_ERR_TIMEOUT`, `RM_ERR_WRONG_THREAD`.
///
/// # Safety
///
/// `monitor` is a live handle or null; `q` is null or holds `dimension` values.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn rm_monitor_add_node(
    monitor: *mut RmMonitor,
    id: u64,
    q: *const f64,
    dimension: usize,
) -> RmStatus {
    guarded(|| {
        // SAFETY: the caller's promise.
        unsafe {
            with_handle(monitor, |h| {
                if q.is_null() {
                    return Err(refuse(RmStatus::Null, "q is null"));
                }
                // SAFETY: non-null, and the caller's promise: `dimension` values.
                let q = std::slice::from_raw_parts(q, dimension);
                h.add_node(id, q)
            })
        }
    })
}

/// Adds `count` nodes: `ids[i]` at `qs[i * dimension ..]`. The whole batch is checked
/// before any node is added (ids repeated within it included): a refusal adds none.
/// O(count) amortized; no callback.
///
/// Errors: as [`rm_monitor_add_node`], naming the first bad node.
///
/// # Safety
///
/// `monitor` is a live handle or null; `ids` and `qs` are null or hold `count` and
/// `count * dimension` values.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn rm_monitor_add_nodes(
    monitor: *mut RmMonitor,
    ids: *const u64,
    qs: *const f64,
    count: usize,
    dimension: usize,
) -> RmStatus {
    guarded(|| {
        // SAFETY: the caller's promise.
        unsafe {
            with_handle(monitor, |h| {
                let values = count
                    .checked_mul(dimension)
                    .ok_or_else(|| refuse(RmStatus::Dimension, "count * dimension overflows"))?;
                // SAFETY: the caller's promises.
                let (ids, qs) = (slice(ids, count, "ids")?, slice(qs, values, "qs")?);
                h.add_nodes(ids, qs, dimension)
            })
        }
    })
}

/// Adds the undirected edge `a`-`b`; `*added` (when not null) is 1 if it was new, 0 if it
/// was there. O(1) amortized; no callback.
///
/// Errors: `RM_ERR_NULL` (monitor), `RM_ERR_POISONED`, `RM_ERR_UNKNOWN_NODE`,
/// `RM_ERR_SELF_LOOP`; on a sidecar handle also `RM_ERR_DISCONNECTED`, `RM_ERR_TIMEOUT`,
/// `RM_ERR_WRONG_THREAD`.
///
/// # Safety
///
/// `monitor` is a live handle or null; `added` is null or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn rm_monitor_add_edge(
    monitor: *mut RmMonitor,
    a: u64,
    b: u64,
    added: *mut c_int,
) -> RmStatus {
    guarded(|| {
        // SAFETY: the caller's promise.
        let new = unsafe { with_handle(monitor, |h| h.add_edge(a, b))? };
        if !added.is_null() {
            // SAFETY: checked non-null; the caller's promise.
            unsafe { added.write(new as c_int) };
        }
        Ok(())
    })
}

/// Adds the edges from `a` to each of `others[0..count]`, as a planner does after
/// connecting a new node; `*added` (when not null) is how many were new. All or none: a
/// bad endpoint adds no edge. O(count) amortized; no callback.
///
/// Errors: as [`rm_monitor_add_edge`]; `RM_ERR_NULL` for a null `others` with `count > 0`.
///
/// # Safety
///
/// `monitor` is a live handle or null; `others` is null or holds `count` ids; `added`
/// is null or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn rm_monitor_add_edges(
    monitor: *mut RmMonitor,
    a: u64,
    others: *const u64,
    count: usize,
    added: *mut u64,
) -> RmStatus {
    guarded(|| {
        // SAFETY: the caller's promises.
        let new = unsafe {
            with_handle(monitor, |h| {
                let others = slice(others, count, "others")?;
                h.add_edges(a, others)
            })?
        };
        if !added.is_null() {
            // SAFETY: checked non-null; the caller's promise.
            unsafe { added.write(new) };
        }
        Ok(())
    })
}

/// Removes the edge `a`-`b`. Cost as `Monitor::remove_edge`: a split search bounded by
/// the smaller part; no callback.
///
/// Errors: `RM_ERR_NULL`, `RM_ERR_POISONED`, `RM_ERR_UNKNOWN_NODE`, `RM_ERR_NO_SUCH_EDGE`;
/// on a sidecar handle also `RM_ERR_DISCONNECTED`, `RM_ERR_TIMEOUT`, `RM_ERR_WRONG_THREAD`.
///
/// # Safety
///
/// `monitor` is a live handle or null.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn rm_monitor_remove_edge(
    monitor: *mut RmMonitor,
    a: u64,
    b: u64,
) -> RmStatus {
    // SAFETY: the caller's promise.
    guarded(|| unsafe { with_handle(monitor, |h| h.remove_edge(a, b)) })
}

/// Removes node `id` and its edges. It may come back later only with the same
/// configuration. No callback.
///
/// Errors: `RM_ERR_NULL`, `RM_ERR_POISONED`, `RM_ERR_UNKNOWN_NODE`; on a sidecar handle
/// also `RM_ERR_DISCONNECTED`, `RM_ERR_TIMEOUT`, `RM_ERR_WRONG_THREAD`.
///
/// # Safety
///
/// `monitor` is a live handle or null.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn rm_monitor_remove_node(monitor: *mut RmMonitor, id: u64) -> RmStatus {
    // SAFETY: the caller's promise.
    guarded(|| unsafe { with_handle(monitor, |h| h.remove_node(id)) })
}

/// Closes a checkpoint into `*out`: the figures, revealing and trapped nodes against the
/// previous checkpoint, and the verdict. In process it asks the callback (each pair at
/// most once per run; cost as `Monitor::checkpoint`); on a sidecar handle it sends what is
/// pending and waits for the sidecar's report (at most the connect options'
/// `report_timeout`).
///
/// Errors: `RM_ERR_NULL`, `RM_ERR_POISONED`, `RM_ERR_CALLBACK` (then the monitor is as
/// before the call with `rollback_on_callback_error`, poisoned without), `RM_ERR_PANIC`;
/// on a sidecar handle `RM_ERR_DISCONNECTED`, `RM_ERR_TIMEOUT`, `RM_ERR_WRONG_THREAD`, and
/// `RM_ERR_REJECTED` with `*out` filled (the sidecar refused input since the previous
/// checkpoint that only it could judge; the report is of the roadmap it accepted).
///
/// # Safety
///
/// `monitor` is a live handle or null; `out` is null or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn rm_monitor_checkpoint(
    monitor: *mut RmMonitor,
    out: *mut RmCheckpoint,
) -> RmStatus {
    guarded(|| {
        // SAFETY: the caller's promise.
        let (report, refusal) = unsafe {
            with_handle(monitor, |h| {
                if out.is_null() {
                    return Err(refuse(RmStatus::Null, "out is null"));
                }
                h.checkpoint()
            })?
        };
        // SAFETY: checked non-null; the caller's promise.
        unsafe { out.write(report) };
        refusal.map_or(Ok(()), Err)
    })
}

/// Asks for a checkpoint after every call made before it, without waiting for its report
/// where the monitor's work runs elsewhere: on a threaded handle it is queued and the
/// planner goes on while the thread takes it (O(1), blocking only while the queue is full);
/// on a sidecar handle it is sent (waiting at most `send_timeout` for room); in process it
/// is taken now, as [`rm_monitor_checkpoint`]. Its report comes through
/// [`rm_monitor_latest_report`]; [`rm_monitor_should_stop`] and [`rm_monitor_converged`]
/// then read it.
///
/// Errors: as [`rm_monitor_checkpoint`] except `RM_ERR_REJECTED`; on a threaded handle
/// also the status of an earlier call's refusal (the request queued all the same), and a
/// callback failure on the thread comes back at a later call, poisoning the handle.
///
/// # Safety
///
/// `monitor` is a live handle or null.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn rm_monitor_request_checkpoint(monitor: *mut RmMonitor) -> RmStatus {
    // SAFETY: the caller's promise.
    guarded(|| unsafe { with_handle(monitor, |h| h.request_checkpoint()) })
}

/// The newest report that has arrived (of a checkpoint waited for or requested) into
/// `*out`, and `*arrived` = 1; `*arrived` = 0 and `*out` untouched when none has. Never
/// waits. O(reports arrived since the call before).
///
/// Errors: `RM_ERR_NULL`, `RM_ERR_POISONED`, `RM_ERR_PANIC`; on a threaded handle
/// `RM_ERR_CALLBACK` or `RM_ERR_PANIC` once its thread has stopped (the handle is then
/// poisoned); on a sidecar handle `RM_ERR_DISCONNECTED`, `RM_ERR_WRONG_THREAD`, and
/// `RM_ERR_REJECTED` with `*out` and `*arrived` written (as [`rm_monitor_checkpoint`]). On
/// any other error nothing is written, so a planner polling for a report learns of a dead
/// monitor.
///
/// # Safety
///
/// `monitor` is a live handle or null; `out` and `arrived` are null or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn rm_monitor_latest_report(
    monitor: *mut RmMonitor,
    out: *mut RmCheckpoint,
    arrived: *mut c_int,
) -> RmStatus {
    guarded(|| {
        // SAFETY: the caller's promise.
        let latest = unsafe {
            with_handle(monitor, |h| {
                if out.is_null() || arrived.is_null() {
                    return Err(refuse(RmStatus::Null, "out or arrived is null"));
                }
                h.latest_report()
            })?
        };
        let Some((report, refusal)) = latest else {
            // SAFETY: checked non-null; the caller's promise.
            unsafe { arrived.write(0) };
            return Ok(());
        };
        // SAFETY: checked non-null; the caller's promise.
        unsafe {
            out.write(report);
            arrived.write(1);
        }
        refusal.map_or(Ok(()), Err)
    })
}

/// The figures now into `*out`, without closing a checkpoint. Asks the callback about the
/// witnesses of nodes added since the last read. In process only: a sidecar computes
/// figures at checkpoints.
///
/// Errors: as [`rm_monitor_checkpoint`]; `RM_ERR_UNSUPPORTED` on a sidecar handle.
///
/// # Safety
///
/// `monitor` is a live handle or null; `out` is null or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn rm_monitor_figures(
    monitor: *mut RmMonitor,
    out: *mut RmFigures,
) -> RmStatus {
    // SAFETY: the caller's promise.
    unsafe { read_into(monitor, out, |h| h.figures()) }
}

/// The live nodes, edges and visibility queries so far, each into its pointer when not
/// null. O(1); no callback. On a sidecar handle the nodes and edges are those sent (or
/// batched), the visibility queries those of the last report.
///
/// Errors: `RM_ERR_NULL` (monitor), `RM_ERR_POISONED`; on a sidecar handle also
/// `RM_ERR_DISCONNECTED`, `RM_ERR_WRONG_THREAD`.
///
/// # Safety
///
/// `monitor` is a live handle or null; each out pointer is null or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn rm_monitor_counts(
    monitor: *mut RmMonitor,
    nodes: *mut u64,
    edges: *mut u64,
    oracle_calls: *mut u64,
) -> RmStatus {
    guarded(|| {
        // SAFETY: the caller's promise.
        let counts = unsafe { with_handle(monitor, |h| Ok(h.counts()))? };
        for (ptr, value) in [nodes, edges, oracle_calls].into_iter().zip(counts) {
            if !ptr.is_null() {
                // SAFETY: checked non-null; the caller's promise.
                unsafe { ptr.write(value) };
            }
        }
        Ok(())
    })
}

/// `*out` = 1 when the convergence criterion held at the last checkpoint, else 0. O(1).
///
/// Errors: `RM_ERR_NULL`, `RM_ERR_POISONED`; on a sidecar handle also
/// `RM_ERR_DISCONNECTED`, `RM_ERR_WRONG_THREAD`.
///
/// # Safety
///
/// `monitor` is a live handle or null; `out` is null or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn rm_monitor_converged(
    monitor: *mut RmMonitor,
    out: *mut c_int,
) -> RmStatus {
    // SAFETY: the caller's promise.
    unsafe { read_into(monitor, out, |h| Ok(h.converged() as c_int)) }
}

/// `*out` = 1 when the planner should stop (converged, or a limit such as `node_cap`
/// reached) at the last checkpoint, else 0. O(1).
///
/// Errors: as [`rm_monitor_converged`].
///
/// # Safety
///
/// `monitor` is a live handle or null; `out` is null or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn rm_monitor_should_stop(
    monitor: *mut RmMonitor,
    out: *mut c_int,
) -> RmStatus {
    // SAFETY: the caller's promise.
    unsafe { read_into(monitor, out, |h| Ok(h.should_stop() as c_int)) }
}

/// The witnesses of the monitor (sampled or given): writes up to `capacity` of them
/// (`capacity * dimension` values) into `out` and their number into `*count`. With
/// `out` null or `capacity` 0 it only counts. No callback.
///
/// Errors: `RM_ERR_NULL` (monitor or count), `RM_ERR_POISONED`; on a sidecar handle
/// `RM_ERR_UNSUPPORTED` when asked for the values of the sidecar's own witnesses (only
/// their number reaches the planner), `RM_ERR_DISCONNECTED`, `RM_ERR_WRONG_THREAD`.
///
/// # Safety
///
/// `monitor` is a live handle or null; `out` is null or holds room for
/// `capacity * dimension` values; `count` is null or writable.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn rm_monitor_witnesses(
    monitor: *mut RmMonitor,
    out: *mut f64,
    capacity: usize,
    count: *mut usize,
) -> RmStatus {
    guarded(|| {
        // SAFETY: the caller's promise.
        let total = unsafe {
            with_handle(monitor, |h| {
                if count.is_null() {
                    return Err(refuse(RmStatus::Null, "count is null"));
                }
                let d = h.dimension();
                let (total, values) = h.witnesses();
                if !out.is_null() && capacity > 0 {
                    let values = values.ok_or_else(|| {
                        refuse(
                            RmStatus::Unsupported,
                            "the sidecar's own witnesses do not reach the planner (only their number): give witnesses at connect to know them",
                        )
                    })?;
                    for (i, w) in values.into_iter().take(capacity).enumerate() {
                        // SAFETY: the caller's promise: room for `capacity * d` values.
                        std::ptr::copy_nonoverlapping(w.as_ptr(), out.add(i * d), d);
                    }
                }
                Ok(total)
            })?
        };
        // SAFETY: checked non-null; the caller's promise.
        unsafe { count.write(total) };
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::mem::{offset_of, size_of};

    /// The ABI's layout is its version's: a struct that changes (a field added to the
    /// report's numbers) needs `RM_CAPI_VERSION` bumped, in the header too, and then this
    /// pin updated.
    #[test]
    fn the_layout_is_pinned_to_the_abi_version() {
        let layout = (
            size_of::<RmCheckpoint>(),
            offset_of!(RmCheckpoint, converged),
            size_of::<RmFigures>(),
        );
        assert_eq!((RM_CAPI_VERSION, layout), (5, (320, 184, 120)));
    }

    #[test]
    fn stopped_by_is_cut_at_a_character_boundary_and_terminated() {
        let name = "é".repeat(100); // 200 bytes
        let report = CheckpointReport {
            stopped_by: Some(name),
            ..CheckpointReport::default()
        };
        let c = RmCheckpoint::from(&report);
        let text = unsafe { CStr::from_ptr(c.stopped_by.as_ptr()) };
        assert_eq!(text.to_str().unwrap(), "é".repeat(63));
        assert_eq!(c.stopped, 1);
    }
}
