//! The in-process monitor on a thread of its own behind a C handle
//! (`rm_monitor_create_threaded`): the calls are queued for the worker
//! ([`BackgroundMonitor`]), so a refusal comes back at a later call, naming the call it
//! refused.

use super::{
    CVisibility, Handle, Outcome, Refusal, RmCheckpoint, RmFigures, RmStatus, add_edge_refusal,
    add_node_refusal, add_nodes_refusal, refuse, remove_edge_refusal,
};
use crate::error::EventError;
use crate::{BackgroundError, BackgroundMonitor, Configurations, RefusedCall};
use std::sync::Arc;
use std::sync::atomic::Ordering;

/// A monitor on its worker thread, and its callback (to tell a callback failure from a
/// panic).
pub(super) struct Threaded {
    pub(super) monitor: BackgroundMonitor<Arc<CVisibility>>,
    pub(super) visibility: Arc<CVisibility>,
    pub(super) dimension: usize,
    pub(super) witnesses: Vec<Vec<f64>>,
    pub(super) poisoned: Option<String>,
}

/// The refusal of an earlier call, with the status the in-process handle gives it.
fn earlier(refusal: &crate::Refusal) -> Refusal {
    let Refusal(status, message) = match &refusal.error {
        RefusedCall::Event(EventError::Node(e)) => add_node_refusal(e.clone()),
        RefusedCall::Event(EventError::Edge(e)) => add_edge_refusal(e.clone()),
        RefusedCall::Event(EventError::RemoveEdge(e)) => remove_edge_refusal(e.clone()),
        RefusedCall::Event(EventError::RemoveNode(e)) => {
            refuse(RmStatus::UnknownNode, e.to_string())
        }
        RefusedCall::Nodes(e) => add_nodes_refusal(e.clone()),
    };
    refuse(
        status,
        format!(
            "call {} was refused by the monitor's thread (this call was made): {message}",
            refusal.sequence
        ),
    )
}

impl Threaded {
    /// The C form of a background error; a dead worker poisons the handle.
    fn refusal(&mut self, error: BackgroundError) -> Refusal {
        match error {
            BackgroundError::Refused(refusals) => earlier(&refusals[0]),
            BackgroundError::WorkerPanicked(message) => {
                let code = self.visibility.failure.load(Ordering::Relaxed);
                let (status, why) = if code != 0 {
                    (
                        RmStatus::Callback,
                        format!("the visibility callback reported error {code}"),
                    )
                } else {
                    (RmStatus::Panic, format!("panic: {message}"))
                };
                self.poisoned = Some(why.clone());
                refuse(status, format!("{why}; the monitor's thread is gone"))
            }
        }
    }

    fn sent(&mut self, result: Result<(), BackgroundError>) -> Outcome {
        result.map_err(|e| self.refusal(e))
    }
}

impl Handle for Threaded {
    fn poisoned(&self) -> Option<&str> {
        self.poisoned.as_deref()
    }
    fn poison(&mut self, why: String) {
        self.poisoned = Some(why);
    }
    fn dimension(&self) -> usize {
        self.dimension
    }
    fn add_node(&mut self, id: u64, q: &[f64]) -> Outcome {
        let sent = self.monitor.add_node(id, q);
        self.sent(sent)
    }
    fn add_nodes(&mut self, ids: &[u64], qs: &[f64], dimension: usize) -> Outcome {
        let sent = self
            .monitor
            .add_nodes(ids, Configurations::flat(qs, dimension));
        self.sent(sent)
    }
    /// Whether the edge is new is not known when it is queued: 1.
    fn add_edge(&mut self, a: u64, b: u64) -> Result<bool, Refusal> {
        let sent = self.monitor.add_edge(a, b);
        self.sent(sent).map(|()| true)
    }
    /// Not known when queued: the number of edges given.
    fn add_edges(&mut self, a: u64, others: &[u64]) -> Result<u64, Refusal> {
        let sent = self.monitor.add_edges(a, others);
        self.sent(sent).map(|()| others.len() as u64)
    }
    fn remove_edge(&mut self, a: u64, b: u64) -> Outcome {
        let sent = self.monitor.remove_edge(a, b);
        self.sent(sent)
    }
    fn remove_node(&mut self, id: u64) -> Outcome {
        let sent = self.monitor.remove_node(id);
        self.sent(sent)
    }
    fn checkpoint(&mut self) -> Result<(RmCheckpoint, Option<Refusal>), Refusal> {
        match self.monitor.checkpoint() {
            Ok(report) => Ok((RmCheckpoint::from(&report), None)),
            Err(BackgroundError::Refused(refusals)) => {
                let report = self
                    .monitor
                    .last_report()
                    .map(RmCheckpoint::from)
                    .expect("a refused checkpoint still has its report");
                Ok((report, Some(earlier(&refusals[0]))))
            }
            Err(e) => Err(self.refusal(e)),
        }
    }
    fn request_checkpoint(&mut self) -> Outcome {
        let sent = self.monitor.request_checkpoint();
        self.sent(sent)
    }
    /// Whatever arrived; the refusals of earlier calls wait for the next call that sends.
    /// A stopped worker is said here too, or a planner polling for a report would wait
    /// forever.
    fn latest_report(&mut self) -> Result<Option<(RmCheckpoint, Option<Refusal>)>, Refusal> {
        let alive = self.monitor.check_alive();
        self.sent(alive)?;
        // The handle reads the newest only: the queue of reports would grow for the run.
        while self.monitor.next_report().is_some() {}
        Ok(self
            .monitor
            .last_report()
            .map(|report| (RmCheckpoint::from(report), None)))
    }
    fn figures(&mut self) -> Result<RmFigures, Refusal> {
        self.monitor.figures().map_err(|e| self.refusal(e))
    }
    fn counts(&mut self) -> [u64; 3] {
        self.monitor
            .inspect(|m| [m.nodes(), m.edges(), m.oracle_calls()])
            .unwrap_or_default()
    }
    fn converged(&mut self) -> bool {
        self.monitor.converged()
    }
    fn should_stop(&mut self) -> bool {
        self.monitor.should_stop()
    }
    fn witnesses(&self) -> (usize, Option<Vec<&[f64]>>) {
        (
            self.witnesses.len(),
            Some(self.witnesses.iter().map(Vec::as_slice).collect()),
        )
    }
}
