//! The sidecar client behind the C ABI (feature `ipc`): [`rm_monitor_connect`] makes a
//! handle whose `rm_monitor_*` calls stream to a `roadmap-monitor sidecar` process.
//!
//! The sidecar judges events only when it receives them, long after the call returned;
//! so that a refused call still changes nothing, the handle keeps a mirror of the roadmap
//! it sent: a [`Monitor`] without witnesses (it never asks a local planner) over the
//! bounds given at connect. It refuses here, with the in-process monitor's status and
//! message since it is that monitor, everything the mirror can judge: a wrong dimension,
//! NaN, a value outside the bounds given at connect, a duplicate or unknown id, a
//! self-loop, a missing edge. What only the sidecar can judge (its scene's bounds when none were given) comes
//! back at the next checkpoint as [`RmStatus::Rejected`].
//!
//! Every wait is bounded: sending while the sidecar's buffers are full (`send_timeout`),
//! the checkpoint's report (`report_timeout`), and liveness is checked on every call (at
//! most once per `liveness_interval`), so a dead sidecar is [`RmStatus::Disconnected`]
//! and a stuck one [`RmStatus::Timeout`]; neither hangs nor crashes the planner.

use super::{
    Handle, Outcome, Refusal, RmCheckpoint, RmFigures, RmMonitor, RmStatus, add_edge_refusal,
    add_node_refusal, add_nodes_refusal, bounds, guarded, refuse, remove_edge_refusal, slice,
};
use crate::client::{Batching, MAX_DIMENSION, MonitorClient, SendError, StreamReport, WaitError};
use crate::ipc::{ConnectError, ConnectOptions, SidecarClient};
use crate::space::AlignedBox;
use crate::{Configurations, Monitor, MonitorConfig, RemoveNodeError, Visibility};
use std::ffi::{CStr, c_char};
use std::thread::ThreadId;
use std::time::{Duration, Instant};

/// How to open a sidecar session; [`rm_connect_options_default`] fills the defaults.
/// The criterion, usable fraction, basis and confidence are the sidecar's (its command
/// line), not the planner's.
#[repr(C)]
#[derive(Clone, Copy, Debug)]
pub struct RmConnectOptions {
    /// The dimension of the planner's configurations (1 to 32); the sidecar refuses a
    /// session whose dimension is not its scene's.
    pub dimension: usize,
    /// The scene's fingerprint (`LoadedScene::fingerprint`); 0 skips the sidecar's check.
    pub scene_fingerprint: u64,
    /// Bounds checked at each call, `dimension` values each, or both null (then only the
    /// sidecar checks its scene's bounds, and reports a node outside them as
    /// `RM_ERR_REJECTED` at the next checkpoint).
    pub lower: *const f64,
    /// See `lower`.
    pub upper: *const f64,
    /// The planner's witnesses, `witness_count * dimension` values (witness-major), or
    /// null for the sidecar's own.
    pub witnesses: *const f64,
    /// How many given witnesses.
    pub witness_count: usize,
    /// When nonzero, also stop at this many nodes, as `node_cap` of `rm_options`.
    pub node_cap: u64,
    /// Seconds `rm_monitor_connect` waits for the sidecar's answer (default 10).
    pub connect_timeout: f64,
    /// Seconds a call waits while the sidecar's buffers are full (default 10).
    pub send_timeout: f64,
    /// Seconds `rm_monitor_checkpoint` waits for the sidecar's report (default 60).
    pub report_timeout: f64,
    /// Seconds between two looks at whether the sidecar still lives (default 0.1).
    pub liveness_interval: f64,
    /// Seconds the client polls for a report before it blocks (default 0.0002).
    pub report_spin: f64,
    /// Nodes per batch (default 256).
    pub batch_nodes: usize,
    /// Edges per batch (default 1024).
    pub batch_edges: usize,
}

/// Fills `options` with the defaults: no scene check, no bounds, the sidecar's witnesses,
/// no node cap, the timeouts and batch sizes documented on [`RmConnectOptions`].
///
/// # Safety
///
/// `options` is null or points at writable memory for one [`RmConnectOptions`].
#[unsafe(no_mangle)]
pub unsafe extern "C" fn rm_connect_options_default(options: *mut RmConnectOptions) -> RmStatus {
    guarded(|| {
        if options.is_null() {
            return Err(refuse(RmStatus::Null, "options is null"));
        }
        let rust = ConnectOptions::new(0);
        let batching = Batching::default();
        let defaults = RmConnectOptions {
            dimension: 0,
            scene_fingerprint: 0,
            lower: std::ptr::null(),
            upper: std::ptr::null(),
            witnesses: std::ptr::null(),
            witness_count: 0,
            node_cap: 0,
            connect_timeout: rust.connect_timeout.as_secs_f64(),
            send_timeout: 10.0,
            report_timeout: 60.0,
            liveness_interval: rust.liveness_interval.as_secs_f64(),
            report_spin: rust.report_spin.as_secs_f64(),
            batch_nodes: batching.nodes,
            batch_edges: batching.edges,
        };
        // SAFETY: checked non-null; the caller vouched for the memory.
        unsafe { options.write(defaults) };
        Ok(())
    })
}

/// Opens a session with the `roadmap-monitor sidecar` serving `service` (its `--service
/// NAME`) into `*out` (set to null on failure): the same handle type as
/// `rm_monitor_create`'s, taking the same calls. O(witnesses) plus the wait for the
/// sidecar's answer (at most `connect_timeout`).
///
/// Errors: `RM_ERR_NULL` (null `service`, `options` or `out`, or a pointer whose count is
/// not 0), `RM_ERR_CONFIG` (dimension 0 or above 32, a service name that is not UTF-8,
/// only one bound, a lower bound above its upper or not finite, a timeout that is not a
/// finite number >= 0, a batch size of 0), `RM_ERR_DIMENSION` / `RM_ERR_NOT_FINITE` /
/// `RM_ERR_OUT_OF_BOUNDS` for a given witness, `RM_ERR_CONNECT` (no sidecar answered in
/// time, iceoryx2 failed, or the sidecar refused: wrong dimension or scene, bad
/// witnesses, busy with another planner; the message gives its reason).
///
/// # Safety
///
/// `service` is null or NUL-terminated; `options` and `out` are null or valid; the
/// pointers in `options` hold the counts it states.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn rm_monitor_connect(
    service: *const c_char,
    options: *const RmConnectOptions,
    out: *mut *mut RmMonitor,
) -> RmStatus {
    guarded(|| {
        if out.is_null() {
            return Err(refuse(RmStatus::Null, "out is null"));
        }
        // SAFETY: checked non-null.
        unsafe { out.write(std::ptr::null_mut()) };
        if service.is_null() {
            return Err(refuse(RmStatus::Null, "service is null"));
        }
        // SAFETY: the caller's promise: a NUL-terminated string.
        let service = unsafe { CStr::from_ptr(service) }
            .to_str()
            .map_err(|_| refuse(RmStatus::Config, "service is not UTF-8"))?;
        // SAFETY: the caller's promise.
        let o =
            unsafe { options.as_ref() }.ok_or_else(|| refuse(RmStatus::Null, "options is null"))?;
        // SAFETY: the caller's promise about the option's pointers.
        let remote = unsafe { connect(service, o) }?;
        let handle = RmMonitor {
            handle: Box::new(remote),
        };
        // SAFETY: checked non-null.
        unsafe { out.write(Box::into_raw(Box::new(handle))) };
        Ok(())
    })
}

fn seconds(value: f64, what: &str) -> Result<Duration, Refusal> {
    Duration::try_from_secs_f64(value).map_err(|_| {
        refuse(
            RmStatus::Config,
            format!("{what}: {value} is not a finite number of seconds >= 0"),
        )
    })
}

/// # Safety
///
/// The pointers in `o` hold the counts it states.
unsafe fn connect(service: &str, o: &RmConnectOptions) -> Result<Remote, Refusal> {
    let config_error = |m: String| refuse(RmStatus::Config, m);
    let d = o.dimension;
    if d == 0 || d > MAX_DIMENSION {
        return Err(config_error(format!(
            "dimension {d}: a sidecar session takes 1 to {MAX_DIMENSION}"
        )));
    }
    // SAFETY: the caller's promise: `dimension` values each, or null.
    let bounds = unsafe { bounds(o.lower, o.upper, d) }?;
    if o.batch_nodes == 0 || o.batch_edges == 0 {
        return Err(config_error(format!(
            "batch_nodes {} and batch_edges {} must be at least 1",
            o.batch_nodes, o.batch_edges
        )));
    }
    let count = o
        .witness_count
        .checked_mul(d)
        .ok_or_else(|| config_error("witness_count * dimension overflows".into()))?;
    // SAFETY: the caller's promise.
    let flat = unsafe { slice(o.witnesses, count, "witnesses") }?;
    let witnesses: Vec<Vec<f64>> = flat.chunks_exact(d).map(<[f64]>::to_vec).collect();
    let space = MirrorSpace {
        dimension: d,
        bounds,
    };
    // The witnesses are refused as `rm_monitor_create` refuses them; the mirror itself has
    // none, so that it never asks anything.
    MonitorConfig::builder(d)
        .witnesses(witnesses.clone())
        .build()
        .and_then(|config| Monitor::new(config, &space).map(drop))
        .map_err(super::build_refusal)?;
    let mirror = Monitor::new(
        MonitorConfig::builder(d)
            .build()
            .map_err(super::build_refusal)?,
        space,
    )
    .map_err(super::build_refusal)?;
    let mut options = ConnectOptions::new(d);
    options.scene_fingerprint = o.scene_fingerprint;
    options.witnesses = witnesses;
    options.batching = Batching {
        nodes: o.batch_nodes,
        edges: o.batch_edges,
    };
    options.connect_timeout = seconds(o.connect_timeout, "connect_timeout")?;
    options.liveness_interval = seconds(o.liveness_interval, "liveness_interval")?;
    options.report_spin = seconds(o.report_spin, "report_spin")?;
    let send_timeout = seconds(o.send_timeout, "send_timeout")?;
    let report_timeout = seconds(o.report_timeout, "report_timeout")?;
    let client = SidecarClient::connect(service, options).map_err(|e| {
        refuse(
            RmStatus::Connect,
            match e {
                ConnectError::NoSidecar { .. } => {
                    format!("{e} (is `roadmap-monitor sidecar --service {service}` running?)")
                }
                _ => format!("service {service}: {e}"),
            },
        )
    })?;
    let accepted = &client.accepted().report;
    Ok(Remote {
        witness_count: accepted.figures.witnesses as usize,
        oracle_calls: accepted.oracle_calls,
        client: Some(client),
        service: service.to_string(),
        mirror,
        witnesses: flat.to_vec(),
        node_cap: o.node_cap,
        send_timeout,
        report_timeout,
        last: None,
        rejected_seen: 0,
        thread: std::thread::current().id(),
        poisoned: None,
    })
}

/// The space of the mirror: the bounds given at connect, and no local planner (a monitor
/// without witnesses never asks one).
struct MirrorSpace {
    dimension: usize,
    bounds: Option<AlignedBox>,
}

impl Visibility for MirrorSpace {
    fn visible(&self, _p: &[f64], _q: &[f64]) -> bool {
        false
    }
    fn contains(&self, q: &[f64]) -> bool {
        self.bounds.as_ref().is_none_or(|b| b.contains(q))
    }
    fn dimension(&self) -> Option<usize> {
        Some(self.dimension)
    }
}

/// A sidecar session behind a handle of `rm_monitor_connect`.
struct Remote {
    /// `None` only while dropping.
    client: Option<SidecarClient>,
    service: String,
    /// The roadmap as sent, to refuse at the call what the sidecar would refuse later.
    mirror: Monitor<MirrorSpace>,
    /// The witnesses given at connect (flat), empty when the sidecar uses its own.
    witnesses: Vec<f64>,
    witness_count: usize,
    node_cap: u64,
    send_timeout: Duration,
    report_timeout: Duration,
    /// The report of the last checkpoint, as the handle returned it.
    last: Option<RmCheckpoint>,
    oracle_calls: u64,
    /// Refusals the sidecar reported so far (each one reported once).
    rejected_seen: u64,
    /// The thread that connected: iceoryx2's ports stay on it.
    thread: ThreadId,
    poisoned: Option<String>,
}

impl Remote {
    fn client(&mut self) -> &mut SidecarClient {
        self.client
            .as_mut()
            .expect("the client lives until the handle is dropped")
    }

    /// The C form of a report received: `node_cap` applied as in process, and the refusal
    /// of what the sidecar rejected since the report before.
    fn received(&mut self, report: &StreamReport) -> (RmCheckpoint, Option<Refusal>) {
        let mut out = RmCheckpoint::from(&report.report);
        // `criterion | node_cap` in process: the criterion's name when both hold.
        if out.stopped == 0 && self.node_cap > 0 && out.numbers.figures.nodes >= self.node_cap {
            out.stop_by("node_cap");
        }
        self.oracle_calls = report.report.oracle_calls;
        self.last = Some(out);
        let rejected = report.rejected.total();
        let refusal = (rejected > self.rejected_seen).then(|| {
            let fresh = rejected - self.rejected_seen;
            refuse(
                RmStatus::Rejected,
                format!(
                    "the sidecar refused {fresh} record(s) since the previous checkpoint (last: {}); the report is of the roadmap it accepted",
                    report.last_rejection.as_deref().unwrap_or("no reason given")
                ),
            )
        });
        self.rejected_seen = rejected;
        (out, refusal)
    }

    fn gone(&self) -> Refusal {
        refuse(
            RmStatus::Disconnected,
            format!(
                "the sidecar on service {} is gone (it died or ended the session); free this monitor",
                self.service
            ),
        )
    }

    /// Sends the edge `a`-`b`, just added to the mirror; when it cannot be sent, the mirror
    /// drops it again.
    fn send_edge_or_undo(&mut self, a: u64, b: u64) -> Outcome {
        let sent = self.sending(|c| c.try_add_edge(a, b));
        if sent.is_err() {
            let _ = self.mirror.remove_edge(a, b);
        }
        sent
    }

    /// Runs `attempt` (a `try_` form of the client, which takes nothing when the sidecar's
    /// buffers are full) until it goes through, for at most `send_timeout`.
    fn sending<T>(
        &mut self,
        mut attempt: impl FnMut(&mut SidecarClient) -> Result<T, SendError>,
    ) -> Result<T, Refusal> {
        let start = Instant::now();
        let mut pause = Duration::from_micros(20);
        loop {
            match attempt(self.client()) {
                Ok(value) => return Ok(value),
                Err(SendError::Full) if start.elapsed() < self.send_timeout => {
                    std::thread::sleep(pause);
                    pause = (pause * 2).min(Duration::from_millis(1));
                }
                Err(SendError::Full) => {
                    return Err(refuse(
                        RmStatus::Timeout,
                        format!(
                            "the sidecar on service {} took nothing within {:?} (its buffers stay full: is it stopped?)",
                            self.service, self.send_timeout
                        ),
                    ));
                }
                Err(SendError::Disconnected) => return Err(self.gone()),
                // The mirror refuses these before anything is sent.
                Err(e) => return Err(refuse(RmStatus::Dimension, e.to_string())),
            }
        }
    }
}

impl Handle for Remote {
    fn poisoned(&self) -> Option<&str> {
        self.poisoned.as_deref()
    }
    fn poison(&mut self, why: String) {
        self.poisoned = Some(why);
    }
    fn usable_here(&mut self) -> Outcome {
        if std::thread::current().id() != self.thread {
            return Err(refuse(
                RmStatus::WrongThread,
                "a sidecar monitor is used on the thread that connected it only",
            ));
        }
        if self.client().is_disconnected() {
            return Err(self.gone());
        }
        Ok(())
    }
    fn dimension(&self) -> usize {
        self.mirror.config().dimension()
    }
    fn add_node(&mut self, id: u64, q: &[f64]) -> Outcome {
        self.mirror.check_node(id, q).map_err(add_node_refusal)?;
        self.sending(|c| c.try_add_node(id, q))?;
        self.mirror.add_node(id, q).map_err(add_node_refusal)
    }
    fn add_nodes(&mut self, ids: &[u64], qs: &[f64], dimension: usize) -> Outcome {
        let batch = Configurations::flat(qs, dimension);
        self.mirror
            .check_nodes(ids, batch)
            .map_err(add_nodes_refusal)?;
        for (i, &id) in ids.iter().enumerate() {
            let q = batch.get(i).unwrap_or_default();
            self.sending(|c| c.try_add_node(id, q))
                .map_err(|Refusal(status, message)| {
                    Refusal(
                        status,
                        format!(
                            "{message}; {i} of the batch's {} nodes were sent",
                            ids.len()
                        ),
                    )
                })?;
            self.mirror.add_node(id, q).map_err(add_node_refusal)?;
        }
        Ok(())
    }
    fn add_edge(&mut self, a: u64, b: u64) -> Result<bool, Refusal> {
        if !self.mirror.add_edge(a, b).map_err(add_edge_refusal)? {
            return Ok(false);
        }
        self.send_edge_or_undo(a, b)?;
        Ok(true)
    }
    fn add_edges(&mut self, a: u64, others: &[u64]) -> Result<u64, Refusal> {
        for &b in others {
            self.mirror.check_edge(a, b).map_err(add_edge_refusal)?;
        }
        let mut added = 0;
        for &b in others {
            // A repeat within the batch is an edge that is there by now.
            if self.mirror.add_edge(a, b).map_err(add_edge_refusal)? {
                self.send_edge_or_undo(a, b)
                    .map_err(|Refusal(status, message)| {
                        Refusal(
                            status,
                            format!("{message}; {added} of the batch's edges were sent"),
                        )
                    })?;
                added += 1;
            }
        }
        Ok(added)
    }
    fn remove_edge(&mut self, a: u64, b: u64) -> Outcome {
        self.mirror.remove_edge(a, b).map_err(remove_edge_refusal)?;
        if let Err(refusal) = self.sending(|c| c.try_remove_edge(a, b)) {
            // Not sent: the mirror takes the edge back (it was there a moment ago).
            let _ = self.mirror.add_edge(a, b);
            return Err(refusal);
        }
        Ok(())
    }
    fn remove_node(&mut self, id: u64) -> Outcome {
        if !self.mirror.contains_node(id) {
            return Err(refuse(
                RmStatus::UnknownNode,
                RemoveNodeError::UnknownNode(id).to_string(),
            ));
        }
        self.sending(|c| c.try_remove_node(id))?;
        self.mirror
            .remove_node(id)
            .map_err(|e| refuse(RmStatus::UnknownNode, e.to_string()))
    }
    fn checkpoint(&mut self) -> Result<(RmCheckpoint, Option<Refusal>), Refusal> {
        let number = self.sending(|c| c.try_checkpoint())?;
        let timeout = self.report_timeout;
        let report = match self.client().wait_for_report(number, timeout) {
            Ok(report) => report,
            Err(WaitError::Disconnected) => return Err(self.gone()),
            Err(WaitError::Timeout { .. }) => {
                return Err(refuse(
                    RmStatus::Timeout,
                    format!(
                        "no report of checkpoint {number} from the sidecar on service {} within {timeout:?} (the checkpoint was sent; the next one's report follows it)",
                        self.service
                    ),
                ));
            }
        };
        Ok(self.received(&report))
    }
    fn request_checkpoint(&mut self) -> Outcome {
        self.sending(|c| c.try_checkpoint()).map(drop)
    }
    fn latest_report(&mut self) -> Result<Option<(RmCheckpoint, Option<Refusal>)>, Refusal> {
        let latest = self.client().latest_report();
        Ok(latest.map(|report| self.received(&report)))
    }
    fn figures(&mut self) -> Result<RmFigures, Refusal> {
        Err(refuse(
            RmStatus::Unsupported,
            "a sidecar computes the figures at checkpoints only: call rm_monitor_checkpoint",
        ))
    }
    fn counts(&mut self) -> [u64; 3] {
        [self.mirror.nodes(), self.mirror.edges(), self.oracle_calls]
    }
    fn converged(&mut self) -> bool {
        self.last.is_some_and(|r| r.converged != 0)
    }
    fn should_stop(&mut self) -> bool {
        self.last.is_some_and(|r| r.stopped != 0)
    }
    fn witnesses(&self) -> (usize, Option<Vec<&[f64]>>) {
        if self.witnesses.is_empty() {
            return (self.witness_count, None);
        }
        let values = self.witnesses.chunks_exact(self.dimension()).collect();
        (self.witness_count, Some(values))
    }
}

impl Drop for Remote {
    fn drop(&mut self) {
        let here = std::thread::current().id() == self.thread;
        if here && self.poisoned.is_none() {
            // What is pending, within `send_timeout`; the session ends either way.
            let _ = self.sending(|c| c.try_flush());
        }
        let client = self.client.take();
        if here {
            // Ends the session without waiting on a stuck sidecar: the goodbye if it has
            // room, else the sidecar sees this planner's node go.
            if let Some(client) = client {
                let _ = client.close_now();
            }
        } else {
            // iceoryx2's ports are not to be touched from another thread: leak them; the
            // sidecar ends the session when this process exits.
            std::mem::forget(client);
        }
    }
}
