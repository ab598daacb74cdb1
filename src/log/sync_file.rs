//! The synced file recorders write to.

use super::event_recorder::RecordError;
use std::fs::File;
use std::io::{self, Seek, SeekFrom, Write};
use std::path::Path;

/// A file whose [`flush`](Write::flush) also asks the operating system to put the data on
/// the disk (`File::sync_data`): what a recorder does at each checkpoint then survives
/// a power cut, not only a crash of the process.
///
/// ```
/// use std::io::Write;
/// let path = std::env::temp_dir().join("roadmap-monitor-doc-syncfile.bin");
/// let mut file = roadmap_monitor::log::SyncFile::new(std::fs::File::create(&path)?);
/// file.write_all(b"x")?;
/// file.flush()?; // written and synced
/// # std::fs::remove_file(&path)?;
/// # Ok::<(), std::io::Error>(())
/// ```
///
/// On Linux it also starts the disk write of every 8 MiB as soon as they are written
/// (`sync_file_range(SYNC_FILE_RANGE_WRITE)`, which does not wait), so that the sync at a
/// checkpoint finds little left to write and the disk works while the planner does.
#[derive(Debug)]
pub struct SyncFile {
    file: File,
    /// Offset up to which writeback has been started, and bytes written since.
    started: u64,
    pending: u64,
}

/// Bytes after which a [`SyncFile`] starts their writeback.
const WRITEBACK_BYTES: u64 = 8 << 20;

impl SyncFile {
    /// Wraps `file`.
    ///
    /// ```
    /// # let path = std::env::temp_dir().join("roadmap-monitor-doc-syncfile2.bin");
    /// let f = roadmap_monitor::log::SyncFile::new(std::fs::File::create(&path)?);
    /// # drop(f); std::fs::remove_file(&path)?;
    /// # Ok::<(), std::io::Error>(())
    /// ```
    pub fn new(file: File) -> Self {
        let started = file.metadata().map_or(0, |m| m.len());
        Self {
            file,
            started,
            pending: 0,
        }
    }

    /// The file.
    ///
    /// ```
    /// # let path = std::env::temp_dir().join("roadmap-monitor-doc-syncfile3.bin");
    /// let f = roadmap_monitor::log::SyncFile::new(std::fs::File::create(&path)?);
    /// assert_eq!(f.file().metadata()?.len(), 0);
    /// # std::fs::remove_file(&path)?;
    /// # Ok::<(), std::io::Error>(())
    /// ```
    pub fn file(&self) -> &File {
        &self.file
    }

    /// Starts (without waiting) the disk write of what was written since the last start.
    fn start_writeback(&mut self) {
        #[cfg(target_os = "linux")]
        {
            use std::os::fd::AsRawFd;
            // SAFETY: a plain system call on a file descriptor this struct owns; it only
            // schedules writeback of the file's own pages and touches no memory of ours.
            unsafe {
                libc::sync_file_range(
                    self.file.as_raw_fd(),
                    self.started as libc::off64_t,
                    self.pending as libc::off64_t,
                    libc::SYNC_FILE_RANGE_WRITE,
                );
            }
        }
        self.started += self.pending;
        self.pending = 0;
    }
}

/// Seeking moves in the file (the MCAP writer asks for its position).
impl Seek for SyncFile {
    fn seek(&mut self, position: SeekFrom) -> io::Result<u64> {
        self.file.seek(position)
    }
}

impl Write for SyncFile {
    fn write(&mut self, buf: &[u8]) -> io::Result<usize> {
        let written = self.file.write(buf)?;
        self.pending += written as u64;
        if self.pending >= WRITEBACK_BYTES {
            self.start_writeback();
        }
        Ok(written)
    }
    fn flush(&mut self) -> io::Result<()> {
        self.file.sync_data()?;
        self.started += self.pending;
        self.pending = 0;
        Ok(())
    }
}

/// Creates (or truncates) the file at `path` for a recorder. O(1).
///
/// # Errors
///
/// [`RecordError::Create`] naming the path.
pub(super) fn create(path: &Path) -> Result<SyncFile, RecordError> {
    File::create(path)
        .map(SyncFile::new)
        .map_err(|source| RecordError::Create {
            path: path.to_path_buf(),
            source,
        })
}
