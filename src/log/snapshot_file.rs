//! The snapshot file: a monitor's whole state, versioned and CRC-checked.

use std::fmt;
use std::fs::File;
use std::io::{self, BufReader, BufWriter, Read, Write};
use std::path::Path;

/// The first eight bytes of every snapshot.
pub const SNAPSHOT_MAGIC: [u8; 8] = *b"\x89RMSNAP\n";

/// The snapshot format version this crate writes and reads.
pub const SNAPSHOT_VERSION: u16 = 2;

/// Bytes before the payload: magic, version, flags, length (u64), CRC32.
const SNAPSHOT_PREAMBLE: usize = 8 + 2 + 2 + 8 + 4;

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

    /// Writes the snapshot file: magic, version, length, CRC32, payload. O(size).
    ///
    /// # Errors
    ///
    /// [`SnapshotError::Io`].
    ///
    /// ```
    /// # use roadmap_monitor::{log::SNAPSHOT_MAGIC, space::BoxesSpace, Monitor, MonitorConfig};
    /// let m = Monitor::new(MonitorConfig::builder(2).build()?, BoxesSpace::unit(2))?;
    /// let mut bytes = Vec::new();
    /// m.snapshot().write_to(&mut bytes)?;
    /// assert!(bytes.starts_with(&SNAPSHOT_MAGIC));
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn write_to<W: Write>(&self, mut writer: W) -> Result<(), SnapshotError> {
        writer.write_all(&SNAPSHOT_MAGIC)?;
        writer.write_all(&SNAPSHOT_VERSION.to_le_bytes())?;
        writer.write_all(&0u16.to_le_bytes())?;
        writer.write_all(&(self.payload.len() as u64).to_le_bytes())?;
        writer.write_all(&crc32fast::hash(&self.payload).to_le_bytes())?;
        writer.write_all(&self.payload)?;
        writer.flush()?;
        Ok(())
    }

    /// Reads a snapshot file and checks magic, version, length and CRC (the state itself
    /// is checked by [`crate::Monitor::restore`]). Allocates no more than the input holds.
    ///
    /// # Errors
    ///
    /// [`SnapshotError`] naming what is wrong.
    ///
    /// ```
    /// use roadmap_monitor::log::{Snapshot, SnapshotError};
    /// assert!(matches!(Snapshot::read_from(&b"nope"[..]), Err(SnapshotError::NotASnapshot)));
    /// ```
    pub fn read_from<R: Read>(mut reader: R) -> Result<Self, SnapshotError> {
        let mut preamble = Vec::new();
        (&mut reader)
            .take(SNAPSHOT_PREAMBLE as u64)
            .read_to_end(&mut preamble)?;
        let seen = preamble.len().min(8);
        if preamble.is_empty() || preamble[..seen] != SNAPSHOT_MAGIC[..seen] {
            return Err(SnapshotError::NotASnapshot);
        }
        if preamble.len() < SNAPSHOT_PREAMBLE {
            return Err(SnapshotError::Truncated {
                needed: SNAPSHOT_PREAMBLE as u64,
                available: preamble.len() as u64,
            });
        }
        let version = u16::from_le_bytes([preamble[8], preamble[9]]);
        let flags = u16::from_le_bytes([preamble[10], preamble[11]]);
        if version != SNAPSHOT_VERSION || flags != 0 {
            return Err(SnapshotError::Unsupported { version, flags });
        }
        let length = u64::from_le_bytes(preamble[12..20].try_into().expect("8 bytes"));
        let stored = u32::from_le_bytes(preamble[20..24].try_into().expect("4 bytes"));
        let mut payload = Vec::new();
        reader.take(length).read_to_end(&mut payload)?;
        if (payload.len() as u64) < length {
            return Err(SnapshotError::Truncated {
                needed: length.saturating_add(SNAPSHOT_PREAMBLE as u64),
                available: (SNAPSHOT_PREAMBLE + payload.len()) as u64,
            });
        }
        let computed = crc32fast::hash(&payload);
        if computed != stored {
            return Err(SnapshotError::Checksum { stored, computed });
        }
        Ok(Self { payload })
    }

    /// Writes the snapshot to the file at `path` and syncs it to disk.
    ///
    /// # Errors
    ///
    /// [`SnapshotError::Io`].
    ///
    /// ```
    /// # use roadmap_monitor::{log::Snapshot, space::BoxesSpace, Monitor, MonitorConfig};
    /// let m = Monitor::new(MonitorConfig::builder(2).build()?, BoxesSpace::unit(2))?;
    /// let path = std::env::temp_dir().join("roadmap-monitor-doc.rmsnap");
    /// m.snapshot().save(&path)?;
    /// assert_eq!(Snapshot::load(&path)?, m.snapshot());
    /// # std::fs::remove_file(&path)?;
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn save(&self, path: impl AsRef<Path>) -> Result<(), SnapshotError> {
        let file = File::create(path)?;
        let mut writer = BufWriter::new(file);
        self.write_to(&mut writer)?;
        writer
            .into_inner()
            .map_err(|e| SnapshotError::Io(e.into_error()))?
            .sync_all()?;
        Ok(())
    }

    /// Reads the snapshot file at `path`.
    ///
    /// # Errors
    ///
    /// As [`read_from`](Self::read_from).
    ///
    /// ```
    /// assert!(roadmap_monitor::log::Snapshot::load("/no/such.rmsnap").is_err());
    /// ```
    pub fn load(path: impl AsRef<Path>) -> Result<Self, SnapshotError> {
        Self::read_from(BufReader::new(File::open(path)?))
    }
}
