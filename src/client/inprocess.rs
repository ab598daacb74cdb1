//! The monitor on a background thread of the planner's own process.

use super::api::{Batcher, Batching, MonitorClient, SendError, Transport, WaitError};
use super::records::{BATCH_ADD, BATCH_REMOVE, BatchHeader, ControlRecord, EdgeRecord, NodeWord};
use super::stream::{Control, StreamMonitor, StreamReport};
use crate::event::{EventSink, NoSink};
use crate::{Monitor, Visibility};
use std::sync::mpsc::{self, Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Options of an [`InProcessClient`].
///
/// ```
/// let o = roadmap_monitor::client::InProcessOptions::default();
/// assert_eq!(o.queue_batches, 64);
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct InProcessOptions {
    /// Batches (and checkpoint markers) the queue to the monitor thread holds.
    pub queue_batches: usize,
    /// Batch sizes.
    pub batching: Batching,
}

impl Default for InProcessOptions {
    fn default() -> Self {
        Self {
            queue_batches: 64,
            batching: Batching::default(),
        }
    }
}

enum Command {
    Nodes(BatchHeader, Vec<NodeWord>),
    Edges(BatchHeader, Vec<EdgeRecord>),
    Control(ControlRecord),
}

#[derive(Default)]
struct Shared {
    latest: Option<StreamReport>,
    finished: bool,
}

struct ThreadTransport {
    commands: Option<SyncSender<Command>>,
    spare_nodes: Receiver<Vec<NodeWord>>,
    spare_edges: Receiver<Vec<EdgeRecord>>,
    /// Words of a full node batch (a new buffer's capacity).
    node_words: usize,
    edges: usize,
}

impl ThreadTransport {
    fn send(&mut self, command: Command, blocking: bool) -> Result<(), (SendError, Command)> {
        let Some(sender) = &self.commands else {
            return Err((SendError::Disconnected, command));
        };
        if blocking {
            sender
                .send(command)
                .map_err(|e| (SendError::Disconnected, e.0))
        } else {
            sender.try_send(command).map_err(|e| match e {
                TrySendError::Full(c) => (SendError::Full, c),
                TrySendError::Disconnected(c) => (SendError::Disconnected, c),
            })
        }
    }
}

impl Transport for ThreadTransport {
    fn send_nodes(
        &mut self,
        header: BatchHeader,
        words: &mut Vec<NodeWord>,
        blocking: bool,
    ) -> Result<(), SendError> {
        // Hand the batch over and take a recycled buffer back in its place.
        let spare = self
            .spare_nodes
            .try_recv()
            .unwrap_or_else(|_| Vec::with_capacity(self.node_words));
        let batch = std::mem::replace(words, spare);
        match self.send(Command::Nodes(header, batch), blocking) {
            Ok(()) => Ok(()),
            Err((e, Command::Nodes(_, batch))) => {
                *words = batch;
                Err(e)
            }
            Err((e, _)) => Err(e),
        }
    }

    fn send_edges(
        &mut self,
        header: BatchHeader,
        records: &mut Vec<EdgeRecord>,
        blocking: bool,
    ) -> Result<(), SendError> {
        let spare = self
            .spare_edges
            .try_recv()
            .unwrap_or_else(|_| Vec::with_capacity(self.edges));
        let batch = std::mem::replace(records, spare);
        match self.send(Command::Edges(header, batch), blocking) {
            Ok(()) => Ok(()),
            Err((e, Command::Edges(_, batch))) => {
                *records = batch;
                Err(e)
            }
            Err((e, _)) => Err(e),
        }
    }

    fn send_control(&mut self, control: ControlRecord, blocking: bool) -> Result<(), SendError> {
        self.send(Command::Control(control), blocking)
            .map_err(|(e, _)| e)
    }

    fn gone(&self) -> bool {
        self.commands.is_none()
    }
}

/// A [`MonitorClient`] whose monitor runs on a background thread: the planner's calls only
/// append to a batch or hand a full batch to a bounded queue, so a checkpoint's visibility
/// queries never stall the planner.
///
/// When the queue ([`InProcessOptions::queue_batches`] batches) is full, the plain forms
/// block until the thread has taken a batch; the `try_` forms return [`SendError::Full`].
/// Dropping the client lets the thread finish what is queued and end; [`close`](Self::close)
/// waits for that and hands the monitor back.
///
/// ```
/// use roadmap_monitor::{client::{InProcessClient, MonitorClient}, Monitor, MonitorConfig, space::BoxesSpace};
/// let monitor = Monitor::new(MonitorConfig::builder(2).build()?, BoxesSpace::unit(2))?;
/// let mut client = InProcessClient::spawn(monitor, Default::default());
/// client.add_node(0, &[0.5, 0.5])?;
/// client.checkpoint()?;
/// let monitor = client.close().expect("the thread ended normally");
/// assert_eq!(monitor.nodes(), 1);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub struct InProcessClient<V: Visibility + Send + 'static> {
    batcher: Batcher,
    transport: ThreadTransport,
    shared: Arc<(Mutex<Shared>, Condvar)>,
    worker: Option<JoinHandle<Monitor<V>>>,
}

impl<V: Visibility + Send + 'static> InProcessClient<V> {
    /// Starts the monitor thread.
    ///
    /// # Panics
    ///
    /// When the operating system cannot start a thread.
    ///
    /// ```
    /// # use roadmap_monitor::{client::{InProcessClient, MonitorClient}, Monitor, MonitorConfig, space::BoxesSpace};
    /// let mut c = InProcessClient::spawn(Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?, Default::default());
    /// assert!(!c.is_disconnected());
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn spawn(monitor: Monitor<V>, options: InProcessOptions) -> Self {
        Self::spawn_with_sink(monitor, options, Box::new(NoSink))
    }

    /// Starts the monitor thread with an [`EventSink`] that sees every accepted event.
    ///
    /// # Panics
    ///
    /// When the operating system cannot start a thread.
    ///
    /// ```
    /// # use roadmap_monitor::{client::{InProcessClient, NoSink}, Monitor, MonitorConfig, space::BoxesSpace};
    /// let c = InProcessClient::spawn_with_sink(Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?, Default::default(), Box::new(NoSink));
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn spawn_with_sink(
        monitor: Monitor<V>,
        options: InProcessOptions,
        sink: Box<dyn EventSink>,
    ) -> Self {
        let dimension = monitor.config().dimension();
        let (commands, inbox) = mpsc::sync_channel(options.queue_batches.max(1));
        let (spare_nodes_tx, spare_nodes) = mpsc::channel();
        let (spare_edges_tx, spare_edges) = mpsc::channel();
        let shared = Arc::new((Mutex::new(Shared::default()), Condvar::new()));
        let worker_shared = shared.clone();
        let worker = std::thread::Builder::new()
            .name("roadmap-monitor".into())
            .spawn(move || {
                let mut stream = StreamMonitor::with_sink(monitor, sink);
                let publish = |report: StreamReport| {
                    let (lock, wake) = &*worker_shared;
                    if let Ok(mut shared) = lock.lock() {
                        shared.latest = Some(report);
                    }
                    wake.notify_all();
                };
                while let Ok(command) = inbox.recv() {
                    match command {
                        Command::Nodes(header, mut words) => {
                            stream.accept_node_batch(&header, &words);
                            words.clear();
                            let _ = spare_nodes_tx.send(words);
                        }
                        Command::Edges(header, mut records) => {
                            stream.accept_edge_batch(&header, &records);
                            records.clear();
                            let _ = spare_edges_tx.send(records);
                        }
                        Command::Control(control) => match stream.accept_control(&control) {
                            Control::Checkpoint(report) => publish(*report),
                            Control::Goodbye => break,
                            Control::Refused => {}
                        },
                    }
                }
                let (lock, wake) = &*worker_shared;
                if let Ok(mut shared) = lock.lock() {
                    shared.finished = true;
                }
                wake.notify_all();
                stream.into_monitor()
            })
            .expect("the monitor thread starts");
        Self {
            batcher: Batcher::new(1, dimension, options.batching),
            transport: ThreadTransport {
                commands: Some(commands),
                spare_nodes,
                spare_edges,
                node_words: options.batching.node_words(dimension),
                edges: options.batching.edges,
            },
            shared,
            worker: Some(worker),
        }
    }

    /// Sends what is pending, lets the thread finish the queue, and returns the monitor
    /// (`None` if the thread panicked). Blocks until the queued work is done.
    ///
    /// ```
    /// # use roadmap_monitor::{client::{InProcessClient, MonitorClient}, Monitor, MonitorConfig, space::BoxesSpace};
    /// let mut c = InProcessClient::spawn(Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?, Default::default());
    /// c.add_node(4, &[0.5])?;
    /// assert_eq!(c.close().unwrap().nodes(), 1);
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn close(mut self) -> Option<Monitor<V>> {
        let _ = self.batcher.call(&mut self.transport, |batches, t| {
            batches.send_pending(t, true)
        });
        self.transport.commands = None;
        self.worker.take()?.join().ok()
    }
}

impl<V: Visibility + Send + 'static> Drop for InProcessClient<V> {
    fn drop(&mut self) {
        let _ = self.batcher.call(&mut self.transport, |batches, t| {
            batches.send_pending(t, true)
        });
        // Closing the channel ends the thread once it has drained the queue.
        self.transport.commands = None;
    }
}

impl<V: Visibility + Send + 'static> MonitorClient for InProcessClient<V> {
    crate::client::forward_to_batcher!();
    fn latest_report(&mut self) -> Option<StreamReport> {
        self.shared.0.lock().ok()?.latest.clone()
    }
    fn converged(&mut self) -> bool {
        self.shared
            .0
            .lock()
            .ok()
            .and_then(|s| s.latest.as_ref().map(|r| r.report.converged))
            .unwrap_or(false)
    }
    fn is_disconnected(&mut self) -> bool {
        self.shared.0.lock().map(|s| s.finished).unwrap_or(true)
    }
    fn wait_for_report(
        &mut self,
        checkpoint: u64,
        timeout: Duration,
    ) -> Result<StreamReport, WaitError> {
        let start = Instant::now();
        let (lock, wake) = &*self.shared;
        let mut shared = lock.lock().map_err(|_| WaitError::Disconnected)?;
        loop {
            if let Some(r) = &shared.latest
                && r.report.checkpoint >= checkpoint
            {
                return Ok(r.clone());
            }
            if shared.finished {
                return Err(WaitError::Disconnected);
            }
            let left = timeout.saturating_sub(start.elapsed());
            if left.is_zero() {
                return Err(WaitError::Timeout {
                    checkpoint,
                    waited: timeout,
                });
            }
            shared = wake
                .wait_timeout(shared, left)
                .map_err(|_| WaitError::Disconnected)?
                .0;
        }
    }
}
