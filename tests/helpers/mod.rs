//! What the tests that drive the real binary share: running it, reading what it printed,
//! the bad-input contract (exit status 2 and one line on standard error), and scratch
//! directories that remove themselves.

// Each test binary uses its own part of this module.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The `roadmap-monitor` binary, ready for arguments.
pub fn command() -> Command {
    Command::new(env!("CARGO_BIN_EXE_roadmap-monitor"))
}

/// Runs the binary with `args` to its end.
pub fn binary(args: &[&str]) -> Output {
    command().args(args).output().expect("the binary runs")
}

/// What it printed on standard output (UTF-8).
pub fn stdout(output: &Output) -> String {
    String::from_utf8(output.stdout.clone()).expect("UTF-8 on stdout")
}

/// What it printed on standard error (UTF-8).
pub fn stderr(output: &Output) -> String {
    String::from_utf8(output.stderr.clone()).expect("UTF-8 on stderr")
}

/// One JSON value a line of `text`.
pub fn json_lines(text: &str) -> Vec<serde_json::Value> {
    text.lines()
        .map(|line| serde_json::from_str(line).expect("a JSON line"))
        .collect()
}

/// Exit status 2, one line on stderr that contains every needle, and no panic.
#[track_caller]
pub fn assert_bad_input(output: &Output, needles: &[&str]) {
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2), "stderr: {stderr}");
    assert_eq!(stderr.trim_end().lines().count(), 1, "one line: {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    for needle in needles {
        assert!(stderr.contains(needle), "{needle:?} missing from {stderr}");
    }
}

/// [`assert_bad_input`], with nothing on stdout either.
#[track_caller]
pub fn assert_bad_input_quiet(output: &Output, needles: &[&str]) {
    assert!(output.stdout.is_empty(), "stdout: {}", stdout(output));
    assert_bad_input(output, needles);
}

/// A fresh directory under the system's temporary one, named after the test binary, the
/// process and `name`; removed when dropped.
pub struct TempDir(PathBuf);

impl TempDir {
    /// Creates it empty (a leftover of an earlier run is removed first).
    pub fn new(name: &str) -> Self {
        let dir = std::env::temp_dir().join(format!(
            "roadmap-monitor-{}-{}-{name}",
            env!("CARGO_CRATE_NAME"),
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).expect("a temporary directory");
        Self(dir)
    }

    /// The directory.
    pub fn dir(&self) -> &Path {
        &self.0
    }

    /// The path of `name` in it, as a string for the command line.
    pub fn path(&self, name: &str) -> String {
        self.0.join(name).display().to_string()
    }

    /// Writes `text` to `name` in it; its path.
    pub fn write(&self, name: &str, text: &str) -> String {
        let path = self.0.join(name);
        std::fs::write(&path, text).expect("a file in the temporary directory");
        path.display().to_string()
    }
}

/// The directory, for `dir.join(..)` and wherever a `&Path` goes.
impl std::ops::Deref for TempDir {
    type Target = Path;
    fn deref(&self) -> &Path {
        &self.0
    }
}

impl AsRef<Path> for TempDir {
    fn as_ref(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}
