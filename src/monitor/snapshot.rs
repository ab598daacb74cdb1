//! Snapshots of a monitor: its whole state but the local planner, and back.

use super::components::Components;
use super::edges::EdgeStore;
use super::idmap::{EMPTY, IdMap};
use super::knowledge::Knowledge;
use super::witness::WitnessState;
use super::{LastCheckpoint, MAX_NODES, Monitor};
use crate::config::SplitSearch;
use crate::config::{PortableConfig, PortableConfigError};
use crate::criteria::{CheckpointStats, QuietRun};
use crate::event::{EventSink, NoSink};
use crate::visibility::Visibility;
use serde::{Deserialize, Serialize};
use std::collections::HashSet;
use std::fmt;
use std::io;

/// The first eight bytes of every snapshot.
pub const SNAPSHOT_MAGIC: [u8; 8] = *b"\x89RMSNAP\n";

/// The snapshot format version this crate writes and reads.
pub const SNAPSHOT_VERSION: u16 = 3;

/// What went wrong saving, loading or restoring a snapshot.
#[derive(Debug)]
pub enum SnapshotError {
    /// Reading or writing failed.
    Io(io::Error),
    /// The bytes do not start with [`SNAPSHOT_MAGIC`].
    NotASnapshot,
    /// A version or flags this build cannot read.
    Unsupported {
        /// The version found.
        version: u16,
        /// The flags found.
        flags: u16,
    },
    /// The snapshot is cut short.
    Truncated {
        /// Bytes it needs.
        needed: u64,
        /// Bytes there were.
        available: u64,
    },
    /// The payload's CRC32 does not match.
    Checksum {
        /// CRC stored.
        stored: u32,
        /// CRC of the bytes.
        computed: u32,
    },
    /// The payload does not decode.
    Decode(String),
    /// The payload decodes but its parts disagree (a forged or buggy snapshot): names the
    /// part.
    Invalid(String),
    /// The visibility given to [`crate::Monitor::restore`] has another dimension than
    /// the snapshot's config.
    VisibilityDimension {
        /// The snapshot's dimension.
        expected: usize,
        /// The visibility's.
        got: usize,
    },
    /// A witness of the snapshot lies outside the given visibility's bounds.
    WitnessOutOfBounds {
        /// Its position in the witness list.
        index: usize,
    },
    /// A node of the snapshot lies outside the given visibility's bounds (the monitor
    /// never asks about such a node: it refuses it when added).
    NodeOutOfBounds {
        /// The node's id.
        id: u64,
    },
}

impl fmt::Display for SnapshotError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Io(e) => write!(f, "snapshot: {e}"),
            Self::NotASnapshot => write!(f, "snapshot: byte 0: not a roadmap-monitor snapshot"),
            Self::Unsupported { version, flags } => write!(
                f,
                "snapshot: byte 8: version {version} flags {flags:#06x}; this build reads version {SNAPSHOT_VERSION}"
            ),
            Self::Truncated { needed, available } => {
                write!(f, "snapshot: cut short ({available} of {needed} bytes)")
            }
            Self::Checksum { stored, computed } => write!(
                f,
                "snapshot: checksum mismatch (stored {stored:08x}, computed {computed:08x})"
            ),
            Self::Decode(why) => write!(f, "snapshot: bad payload: {why}"),
            Self::Invalid(why) => write!(f, "snapshot: inconsistent state: {why}"),
            Self::VisibilityDimension { expected, got } => write!(
                f,
                "snapshot: the visibility has dimension {got}, the snapshot {expected}"
            ),
            Self::WitnessOutOfBounds { index } => {
                write!(
                    f,
                    "snapshot: witness {index} is outside the visibility's bounds"
                )
            }
            Self::NodeOutOfBounds { id } => {
                write!(f, "snapshot: node {id} is outside the visibility's bounds")
            }
        }
    }
}

impl std::error::Error for SnapshotError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Io(e) => Some(e),
            _ => None,
        }
    }
}

impl From<io::Error> for SnapshotError {
    fn from(e: io::Error) -> Self {
        Self::Io(e)
    }
}

/// A monitor's whole state at one moment (everything but the local planner, which the
/// caller passes again to [`crate::Monitor::restore`]): made by
/// [`crate::Monitor::snapshot`], saved and loaded as a versioned, CRC-checked file.
///
/// A run resumed from a snapshot gives exactly the reports of the run that went on,
/// `oracle_calls` included: the snapshot keeps what the monitor had learned (which
/// witness saw which component, which node pairs were asked).
///
/// ```
/// use roadmap_monitor::{log::Snapshot, space::BoxesSpace, Monitor, MonitorConfig};
/// let space = BoxesSpace::unit(2);
/// let mut monitor = Monitor::new(MonitorConfig::builder(2).build()?, &space)?;
/// monitor.add_node(0, &[0.5, 0.5])?;
/// let mut file = Vec::new();
/// monitor.snapshot().write_to(&mut file)?;
/// let restored = Monitor::restore(Snapshot::read_from(&file[..])?, &space)?;
/// assert_eq!(restored.nodes(), 1);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Snapshot {
    payload: Vec<u8>,
}

impl Snapshot {
    pub(crate) fn from_payload(payload: Vec<u8>) -> Self {
        Self { payload }
    }

    pub(crate) fn payload(&self) -> &[u8] {
        &self.payload
    }

    /// Size of the encoded state in bytes.
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let m = Monitor::new(MonitorConfig::builder(2).build()?, BoxesSpace::unit(2))?;
    /// assert!(m.snapshot().len() > 0);
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn len(&self) -> usize {
        self.payload.len()
    }

    /// Whether the encoded state is empty (never, for a snapshot of a monitor).
    ///
    /// ```
    /// # use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let m = Monitor::new(MonitorConfig::builder(2).build()?, BoxesSpace::unit(2))?;
    /// assert!(!m.snapshot().is_empty());
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn is_empty(&self) -> bool {
        self.payload.is_empty()
    }
}

/// The state as written: the monitor's fields in order, the config in its portable form.
#[derive(Serialize)]
struct StateRef<'a> {
    config: PortableConfig,
    ids: &'a [u64],
    id_map: &'a IdMap,
    configurations: &'a [f64],
    components: &'a Components,
    edges: &'a EdgeStore,
    witnesses: &'a WitnessState,
    knowledge: &'a Knowledge,
    dead: Vec<u32>,
    dead_at_previous: Vec<u32>,
    previous_usable: &'a [u64],
    previous_nodes: u32,
    history: &'a [CheckpointStats],
    oracle_calls: u64,
    last: &'a LastCheckpoint,
    /// Not part of the portable config (it changes costs, never figures).
    split_search: SplitSearch,
}

/// The state as read back; same fields, same order.
#[derive(Deserialize)]
struct State {
    config: PortableConfig,
    ids: Vec<u64>,
    id_map: IdMap,
    configurations: Vec<f64>,
    components: Components,
    edges: EdgeStore,
    witnesses: WitnessState,
    knowledge: Knowledge,
    dead: Vec<u32>,
    dead_at_previous: Vec<u32>,
    previous_usable: Vec<u64>,
    previous_nodes: u32,
    history: Vec<CheckpointStats>,
    oracle_calls: u64,
    last: LastCheckpoint,
    split_search: SplitSearch,
}

fn sorted(set: &HashSet<u32>) -> Vec<u32> {
    let mut items: Vec<u32> = set.iter().copied().collect();
    items.sort_unstable();
    items
}

fn invalid(what: impl Into<String>) -> SnapshotError {
    SnapshotError::Invalid(what.into())
}

fn ensure(ok: bool, what: &str) -> Result<(), SnapshotError> {
    if ok { Ok(()) } else { Err(invalid(what)) }
}

/// Decodes a snapshot's state with a limit on the bytes bincode may claim for what it
/// reads, as the log reader does: a forged length fails instead of asking for exabytes.
/// The limit is the first of a few powers of two at least 8 times the payload (a value
/// takes at most 8 times its varint encoding in memory). O(payload).
fn decode_state(bytes: &[u8]) -> Result<(State, usize), bincode::error::DecodeError> {
    let need = (bytes.len() as u64).saturating_mul(8);
    macro_rules! tiers {
        ($($shift:literal)*) => {
            $(
                if need <= 1u64 << $shift {
                    let config = bincode::config::standard().with_limit::<{ 1usize << $shift }>();
                    return bincode::serde::decode_from_slice(bytes, config);
                }
            )*
        };
    }
    tiers!(24 28 32 36 40 44);
    let config = bincode::config::standard().with_limit::<{ 1usize << 48 }>();
    bincode::serde::decode_from_slice(bytes, config)
}

impl<V: Visibility, S: EventSink> Monitor<V, S> {
    /// The whole state of the monitor but its local planner, encoded (bincode 2, the
    /// config in a portable form). O(state size): the roadmap, the witness bitsets and the
    /// node-pair knowledge.
    ///
    /// ```
    /// use roadmap_monitor::{space::BoxesSpace, Monitor, MonitorConfig};
    /// let space = BoxesSpace::unit(1);
    /// let mut m = Monitor::new(MonitorConfig::builder(1).build()?, &space)?;
    /// m.add_node(0, &[0.5])?;
    /// let copy = Monitor::restore(m.snapshot(), &space)?;
    /// assert_eq!(copy.configuration(0), Some(&[0.5][..]));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn snapshot(&self) -> Snapshot {
        let (components, witnesses) = (&self.components, &self.witnesses);
        let state = StateRef {
            config: PortableConfig::from_config(&self.config),
            ids: &self.ids,
            id_map: &self.id_map,
            configurations: &self.configurations,
            components,
            edges: &self.edges,
            witnesses,
            knowledge: &self.knowledge,
            // Sorted, so that equal monitors give equal snapshots.
            dead: sorted(&self.dead),
            dead_at_previous: sorted(&self.dead_at_previous),
            previous_usable: &self.previous_usable,
            previous_nodes: self.previous_nodes,
            history: &self.history,
            oracle_calls: self.oracle_calls,
            last: &self.last,
            split_search: self.config.split_search(),
        };
        let payload = bincode::serde::encode_to_vec(&state, bincode::config::standard())
            .expect("the monitor's state encodes");
        Snapshot::from_payload(payload)
    }
}

impl<V: Visibility> Monitor<V> {
    /// A monitor in the state of `snapshot`, asking `visibility` (which is not part of a
    /// snapshot: pass the same local planner again). It goes on exactly as the monitor
    /// that was snapshotted would. O(state size), including checks that every index in
    /// the state is in range and the parts agree, so that a forged or corrupted snapshot
    /// is an error here and never a panic later.
    ///
    /// # Errors
    ///
    /// [`SnapshotError::Decode`], [`SnapshotError::Invalid`] (naming the part),
    /// [`SnapshotError::VisibilityDimension`], [`SnapshotError::WitnessOutOfBounds`],
    /// [`SnapshotError::NodeOutOfBounds`].
    ///
    /// ```
    /// use roadmap_monitor::{log::SnapshotError, space::BoxesSpace, Monitor, MonitorConfig};
    /// let m = Monitor::new(MonitorConfig::builder(2).build()?, BoxesSpace::unit(2))?;
    /// let wrong = Monitor::restore(m.snapshot(), BoxesSpace::unit(3));
    /// assert!(matches!(wrong, Err(SnapshotError::VisibilityDimension { expected: 2, got: 3 })));
    /// # Ok::<(), roadmap_monitor::BuildError>(())
    /// ```
    pub fn restore(snapshot: Snapshot, visibility: V) -> Result<Self, SnapshotError> {
        let (state, used): (State, usize) =
            decode_state(snapshot.payload()).map_err(|e| SnapshotError::Decode(e.to_string()))?;
        if used != snapshot.len() {
            return Err(SnapshotError::Decode(format!(
                "{} trailing bytes",
                snapshot.len() - used
            )));
        }
        let config = state
            .config
            .into_config()
            .and_then(|c| {
                c.to_builder()
                    .split_search(state.split_search)
                    .build()
                    .map_err(PortableConfigError::Build)
            })
            .map_err(|e| invalid(format!("config: {e}")))?;
        if let Some(got) = visibility.dimension()
            && got != config.dimension()
        {
            return Err(SnapshotError::VisibilityDimension {
                expected: config.dimension(),
                got,
            });
        }
        if let Some(index) = config.witnesses().position(|w| !visibility.contains(w)) {
            return Err(SnapshotError::WitnessOutOfBounds { index });
        }
        let n = state.ids.len();
        ensure(n <= MAX_NODES, "too many nodes")?;
        ensure(
            n.checked_mul(config.dimension()) == Some(state.configurations.len()),
            "configurations: length is not nodes x dimension",
        )?;
        ensure(
            state.configurations.iter().all(|x| x.is_finite()),
            "configurations: a value is not finite",
        )?;
        check_id_map(&state.id_map, &state.ids)?;
        // Every question assumes accepted configurations (`Visibility::visible_inside`).
        if let Some(i) = state
            .configurations
            .chunks_exact(config.dimension().max(1))
            .position(|q| !visibility.contains(q))
        {
            return Err(SnapshotError::NodeOutOfBounds { id: state.ids[i] });
        }
        let dead: HashSet<u32> = state.dead.iter().copied().collect();
        ensure(
            dead.len() == state.dead.len() && state.dead.iter().all(|&i| (i as usize) < n),
            "removed nodes: an index is repeated or out of range",
        )?;
        let dead_at_previous: HashSet<u32> = state.dead_at_previous.iter().copied().collect();
        ensure(
            dead_at_previous.len() == state.dead_at_previous.len()
                && state
                    .dead_at_previous
                    .iter()
                    .all(|&i| (i as usize) < state.previous_nodes as usize),
            "removed nodes at the previous checkpoint: an index is repeated or out of range",
        )?;
        let roots = state
            .components
            .validate(n, &|x| dead.contains(&x))
            .map_err(invalid)?;
        check_edges(&state.edges, n)?;
        state
            .witnesses
            .validate(&config, n, &roots)
            .map_err(invalid)?;
        let nb = state.previous_nodes as usize;
        ensure(nb <= n, "previous_nodes exceeds the nodes")?;
        ensure(
            state.previous_usable.len() == nb.div_ceil(64),
            "previous_usable: length does not match previous_nodes",
        )?;
        let k = &state.knowledge;
        ensure(
            k.watermark.len() == nb
                && k.found.len() == nb
                && k.reask.len() == nb
                && k.through_edge.len() == nb,
            "knowledge: length does not match previous_nodes",
        )?;
        ensure(
            k.reask
                .iter()
                .chain(&k.through_edge)
                .flatten()
                .all(|&m| (m as usize) < nb),
            "knowledge: a node to ask again is out of range",
        )?;
        ensure(
            k.watermark.iter().all(|&w| w as usize <= n),
            "knowledge: a watermark is past the nodes",
        )?;
        ensure(
            k.found.iter().flatten().all(|&m| (m as usize) < nb),
            "knowledge: a node index is out of range",
        )?;
        let last = &state.last;
        ensure(
            last.report.as_ref().map(|r| r.checkpoint)
                == (!state.history.is_empty()).then_some(state.history.len() as u64),
            "last report does not match the history",
        )?;
        ensure(
            last.revealing
                .iter()
                .chain(&last.trapped)
                .all(|&i| (i as usize) < nb),
            "last checkpoint: a node index is out of range",
        )?;
        Ok(Self {
            config,
            visibility,
            ids: state.ids,
            id_map: state.id_map,
            configurations: state.configurations,
            components: state.components,
            finder: Default::default(),
            edges: state.edges,
            witnesses: state.witnesses,
            knowledge: state.knowledge,
            dead,
            dead_at_previous,
            previous_usable: state.previous_usable,
            previous_nodes: state.previous_nodes,
            // Not in snapshots: the next checkpoint scans every node once.
            previous_unusable: Vec::new(),
            previous_representatives: Vec::new(),
            previous_lists_exact: false,
            quiet: QuietRun::from_history(&state.history),
            history: state.history,
            oracle_calls: state.oracle_calls,
            last: state.last,
            sink: NoSink,
        })
    }
}

fn check_id_map(map: &IdMap, ids: &[u64]) -> Result<(), SnapshotError> {
    let n = ids.len();
    ensure(
        map.len as usize == n,
        "id map: length does not match the nodes",
    )?;
    if map.identity {
        return ensure(
            ids.iter().enumerate().all(|(i, &id)| id == i as u64),
            "id map: identity map over ids that are not 0, 1, 2, ...",
        );
    }
    let slots = map.slots.len();
    // Lookups loop until an empty slot: the table must be a power of two, at most half
    // full, and the shift must make hashes fall inside it.
    ensure(
        slots >= 2 && slots.is_power_of_two() && n * 2 <= slots,
        "id map: bad table size",
    )?;
    ensure(
        map.shift == 64 - slots.trailing_zeros(),
        "id map: shift does not match the table size",
    )?;
    let used = map.slots.iter().filter(|s| s.index != EMPTY).count();
    ensure(used == n, "id map: entry count does not match the nodes")?;
    ensure(
        map.slots
            .iter()
            .all(|s| s.index == EMPTY || (s.index as usize) < n),
        "id map: an index is out of range",
    )?;
    ensure(
        ids.iter()
            .enumerate()
            .all(|(i, &id)| map.get(id) == Some(i as u32)),
        "id map: does not map the ids to their nodes",
    )
}

fn check_edges(e: &EdgeStore, n: usize) -> Result<(), SnapshotError> {
    ensure(e.start.len() == n, "edges: start does not match the nodes")?;
    ensure(
        e.start.windows(2).all(|w| w[0] <= w[1])
            && e.start.last().is_none_or(|&s| s as usize <= e.older.len()),
        "edges: blocks are not in order",
    )?;
    ensure(n > 0 || e.older.is_empty(), "edges: edges without nodes")?;
    for hi in 0..n {
        let begin = e.start[hi] as usize;
        let end = e.start.get(hi + 1).map_or(e.older.len(), |&s| s as usize);
        ensure(
            e.older[begin..end].iter().all(|&lo| (lo as usize) < hi),
            "edges: an edge's endpoint is not older than its block's node",
        )?;
    }
    ensure(
        e.late_list
            .iter()
            .all(|&(lo, hi)| lo < hi && (hi as usize) < n),
        "edges: a late edge is out of range",
    )?;
    ensure(
        e.late.len() == e.late_list.len()
            && e.late_list
                .iter()
                .all(|&(lo, hi)| e.late.contains(&((hi as u64) << 32 | lo as u64))),
        "edges: the late set does not match its list",
    )?;
    ensure(
        e.sorted.iter().all(|&hi| (hi as usize) < n),
        "edges: a sorted block is out of range",
    )?;
    let stored = |lo: u32, hi: u32| {
        let begin = e.start[hi as usize] as usize;
        let end = e
            .start
            .get(hi as usize + 1)
            .map_or(e.older.len(), |&s| s as usize);
        e.older[begin..end].contains(&lo) || e.late.contains(&((hi as u64) << 32 | lo as u64))
    };
    ensure(
        e.removed.iter().all(|&packed| {
            let (lo, hi) = (packed as u32, (packed >> 32) as u32);
            lo < hi && (hi as usize) < n && stored(lo, hi)
        }),
        "edges: a removed edge was never stored",
    )?;
    ensure(
        (e.older.len() + e.late_list.len()).checked_sub(e.removed.len()) == Some(e.count as usize),
        "edges: the count does not match the edges",
    )?;
    ensure(
        e.extra.len() <= n && e.extra.iter().flatten().all(|&m| (m as usize) < n),
        "edges: adjacency is out of range",
    )?;
    ensure(
        e.synced_older <= e.older.len()
            && e.synced_late <= e.late_list.len()
            && e.synced_owner as usize <= n
            && e.stamp_owner as usize <= n,
        "edges: sync marks are out of range",
    )?;
    Ok(())
}
