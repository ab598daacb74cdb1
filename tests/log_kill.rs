//! A recording process killed with SIGKILL mid-run keeps every checkpoint it had flushed.
//!
//! The test runs itself again as the recording process (the code of
//! `examples/record_stream.rs`), reads its output until it says `checkpoint N flushed`,
//! kills it, and reads the log.

#[path = "../examples/record_stream.rs"]
mod record_stream;

use roadmap_monitor::Event;
use roadmap_monitor::log::LogReader;
use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};
use std::time::Duration;

const CHILD: &str = "ROADMAP_MONITOR_RECORD_CHILD";
const NODES: u64 = 20_000;
const EVERY: u64 = 200;

#[test]
fn sigkill_keeps_every_flushed_checkpoint() {
    if let Ok(out) = std::env::var(CHILD) {
        // The recording process.
        record_stream::record(out.as_ref(), NODES, EVERY, Duration::from_millis(5)).unwrap();
        return;
    }
    let dir = std::env::temp_dir().join(format!("rm-kill-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let expected = record_stream::stream(NODES, EVERY);
    for kill_after in [1u64, 4, 9] {
        let log_path = dir.join(format!("run-{kill_after}.rmlog"));
        let mut child = Command::new(std::env::current_exe().unwrap())
            .args([
                "--exact",
                "sigkill_keeps_every_flushed_checkpoint",
                "--nocapture",
                "--test-threads=1",
            ])
            .env(CHILD, &log_path)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let stdout = child.stdout.take().unwrap();
        let mut flushed = 0u64;
        for line in BufReader::new(stdout).lines() {
            let line = line.unwrap();
            if let Some(n) = line
                .strip_prefix("checkpoint ")
                .and_then(|rest| rest.strip_suffix(" flushed"))
            {
                flushed = n.parse().unwrap();
                if flushed >= kill_after {
                    child.kill().unwrap(); // SIGKILL on Unix
                    break;
                }
            }
        }
        let status = child.wait().unwrap();
        assert!(
            !status.success(),
            "the recorder ran to its end before the kill"
        );
        assert!(flushed >= kill_after);

        let log = LogReader::open(&log_path).unwrap().read_all();
        if let Some(stop) = &log.stop {
            assert!(stop.is_truncation(), "a kill may only cut the log: {stop}");
        }
        let checkpoints = log
            .events
            .iter()
            .filter(|e| **e == Event::Checkpoint)
            .count() as u64;
        assert!(
            checkpoints >= flushed,
            "{checkpoints} checkpoints in the log, {flushed} were flushed"
        );
        assert_eq!(log.events, expected[..log.events.len()]);
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
