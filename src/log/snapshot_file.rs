//! The snapshot file: a monitor's whole state, versioned and CRC-checked. The state and
//! its type are the core's ([`crate::Monitor::snapshot`]); this module frames it as bytes.

use crate::Monitor;
use crate::monitor::{SNAPSHOT_MAGIC, SNAPSHOT_VERSION, Snapshot, SnapshotError};
use crate::visibility::Visibility;
use std::fs::File;
use std::io::{BufReader, BufWriter, Read, Write};
use std::path::Path;

/// Bytes before the payload: magic, version, flags, length (u64), CRC32.
const SNAPSHOT_PREAMBLE: usize = 8 + 2 + 2 + 8 + 4;

impl Snapshot {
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
        writer.write_all(&(self.payload().len() as u64).to_le_bytes())?;
        writer.write_all(&crc32fast::hash(self.payload()).to_le_bytes())?;
        writer.write_all(self.payload())?;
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
        Ok(Self::from_payload(payload))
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

impl<V: Visibility> Monitor<V> {
    /// Writes [`snapshot`](Self::snapshot) as a snapshot file to `writer`.
    ///
    /// # Errors
    ///
    /// [`SnapshotError::Io`].
    ///
    /// ```
    /// # use roadmap_monitor::{log::Snapshot, space::BoxesSpace, Monitor, MonitorConfig};
    /// let m = Monitor::new(MonitorConfig::builder(1).build()?, BoxesSpace::unit(1))?;
    /// let mut bytes = Vec::new();
    /// m.save_snapshot(&mut bytes)?;
    /// assert_eq!(Snapshot::read_from(&bytes[..])?, m.snapshot());
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn save_snapshot<W: std::io::Write>(&self, writer: W) -> Result<(), SnapshotError> {
        self.snapshot().write_to(writer)
    }
}
