//! What recording costs: the monitor's bookkeeping run with and without a binary event log
//! or an MCAP recording.
//!
//! `cargo bench --bench bench_record -- --json` prints one JSON object.
//!
//! The run: 1,000,000 7-D nodes with random u64 ids, each with 10 edges to random earlier
//! nodes, no witnesses, a checkpoint every 100,000 nodes. It is timed three ways, side by
//! side, each repeated and the fastest kept: without recording; recording to a file that
//! is synced to disk at every checkpoint (`Recorder::create`, the default); recording to
//! a file that is only written to the OS (no sync). `record_overhead` is the synced time
//! over the time without (the target is <= 1.3). `mcap_record_overhead` is the same for an
//! MCAP recording (`McapRecorder::create`, synced at every checkpoint), timed in the same
//! interleaved rounds (target <= 1.3). The measurement itself is
//! `benches/common/record.rs`, which `bench_monitor` reports too.
//!
//! Options: `--json`, `--nodes N` (default 1000000), `--repeat R` (default 3), `--quick`
//! (100000 nodes, 1 repeat).

mod common;

fn main() {
    let args = common::Args::from_env("bench_record", &[], &["--nodes", "--repeat"]);
    let nodes = args.value("--nodes", args.size(1_000_000, 100_000));
    let repeat = args.value("--repeat", args.size(3, 1)).max(1);
    args.print(&common::record::measure(nodes, repeat));
}
