//! Issue 26, through the real binary: inputs that once took gigabytes, hung, panicked or
//! lost data. Every command here runs under a 1 GiB address-space limit (`RLIMIT_AS`, set
//! in the child before it starts) and a 30 s clock: a refusal must come as exit status 2
//! and one line naming the file or flag, within both.

mod helpers;

use helpers::{TempDir, assert_bad_input};

mod mcap_craft;

use mcap_craft::{OP_METADATA, chunk, data_end, event_channel, file, message, record};
use roadmap_monitor::log::{
    EventRecorder, LogHeader, LogReader, McapReader, McapRecorder, Recorder,
};
use roadmap_monitor::{Event, MonitorConfig};
use std::io::Read;
use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

const MEMORY_CAP: u64 = 1 << 30;
const TIME_CAP: Duration = Duration::from_secs(30);

fn limit_memory(command: &mut Command) {
    // SAFETY: only setrlimit, async-signal-safe, runs between fork and exec.
    unsafe {
        command.pre_exec(|| {
            let limit = libc::rlimit {
                rlim_cur: MEMORY_CAP,
                rlim_max: MEMORY_CAP,
            };
            if libc::setrlimit(libc::RLIMIT_AS, &limit) != 0 {
                return Err(std::io::Error::last_os_error());
            }
            Ok(())
        });
    }
}

/// Runs `command` under the memory cap; kills it and fails the test past the time cap.
fn run_capped(mut command: Command) -> Output {
    limit_memory(&mut command);
    let mut child = command
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the command starts");
    let mut out = child.stdout.take().unwrap();
    let mut err = child.stderr.take().unwrap();
    let out_thread = std::thread::spawn(move || {
        let mut v = Vec::new();
        let _ = out.read_to_end(&mut v);
        v
    });
    let err_thread = std::thread::spawn(move || {
        let mut v = Vec::new();
        let _ = err.read_to_end(&mut v);
        v
    });
    let started = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if started.elapsed() > TIME_CAP {
            let _ = child.kill();
            let _ = child.wait();
            panic!("still running after {TIME_CAP:?}: {command:?}");
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    Output {
        status,
        stdout: out_thread.join().unwrap(),
        stderr: err_thread.join().unwrap(),
    }
}

fn binary(args: &[&str]) -> Output {
    let mut command = Command::new(env!("CARGO_BIN_EXE_roadmap-monitor"));
    command.args(args);
    run_capped(command)
}

#[track_caller]
fn assert_success(output: &Output) -> String {
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    String::from_utf8_lossy(&output.stdout).into_owned()
}

fn text(path: &Path) -> &str {
    path.to_str().unwrap()
}

/// A binary log of a small run on the unit square, whose header names `scene`.
fn small_log(path: &Path, scene: &str) {
    let config = MonitorConfig::builder(2).build().unwrap();
    let fingerprint = roadmap_monitor::catalogue::load_scene(scene).map_or(0, |s| s.fingerprint);
    let header = LogHeader::new(config).with_scene(scene, fingerprint);
    let mut r = Recorder::create(path, &header).unwrap();
    r.record(&Event::Node {
        id: 0,
        q: vec![0.2, 0.2],
    })
    .unwrap();
    r.record(&Event::Node {
        id: 1,
        q: vec![0.8, 0.2],
    })
    .unwrap();
    r.record(&Event::Edge { a: 0, b: 1 }).unwrap();
    r.record(&Event::Checkpoint).unwrap();
    r.finish().unwrap();
}

fn mkfifo(path: &Path) {
    let c = std::ffi::CString::new(text(path)).unwrap();
    // SAFETY: a valid C string.
    assert_eq!(unsafe { libc::mkfifo(c.as_ptr(), 0o600) }, 0);
}

#[test]
fn grids_are_counted_before_any_rule_is_built_and_across_grids() {
    let dir = TempDir::new("grid");
    let log = dir.join("run.rmlog");
    small_log(&log, "boxes-2d");
    let events = text(&log);
    let criteria = |grids: &[&str]| {
        let mut args = vec!["criteria", "--events", events];
        for g in grids {
            args.extend(["--grid", g]);
        }
        binary(&args)
    };
    // 10^10 rules, and 10^10 confident rules: refused at once.
    let out = criteria(&["window=1:100:1;eps=0.0001:1:0.0001;rho=0.0001:1:0.0001"]);
    assert_bad_input(&out, &["--grid #1", "10000000000 rules", "at most 100000"]);
    let out =
        criteria(&["delta=0.0001:0.9:0.0001;bound=0.0001:0.9:0.0001;tolerance=0.01:0.5:0.01"]);
    assert_bad_input(&out, &["--grid #1", "rules", "at most 100000"]);
    // Two grids of 60,000 each: 120,000 in all.
    let sixty = "window=1:60:1;eps=0.001:1:0.001";
    let out = criteria(&[sixty, sixty]);
    assert_bad_input(
        &out,
        &[
            "--grid #2",
            "60000 rules, and 60000 in the grids before it",
            "in all",
        ],
    );
    // More values than 64 bits count: refused, not wrapped to an empty grid.
    let out = criteria(&["eps=0:1:1e-20"]);
    assert_bad_input(&out, &["--grid #1", "eps", "more than 10000 values"]);
    let out = criteria(&["eps=0:1e300:1e-300"]);
    assert_bad_input(&out, &["--grid #1", "eps", "more than 10000 values"]);
    // Two small grids: every rule of both, in order.
    let out = criteria(&["window=2,3", "eps=0.01,0.02,0.05", "--json"][..2]);
    let table = assert_success(&out);
    assert!(table.contains("window=2 eps=0.01 rho=0.05") && table.contains("window=3 eps=0.01"));
    let out = binary(&[
        "criteria",
        "--events",
        events,
        "--grid",
        "window=2,3",
        "--grid",
        "eps=0.01,0.02,0.05",
        "--json",
    ]);
    let rows = assert_success(&out);
    assert_eq!(rows.lines().count(), 5, "{rows}");
}

#[test]
fn scene_files_and_logged_scene_names_must_be_regular_files() {
    let dir = TempDir::new("scenes");
    let fifo = dir.join("fifo");
    mkfifo(&fifo);
    let events_fifo = dir.join("events-fifo");
    mkfifo(&events_fifo);
    let good = dir.join("good.rmlog");
    small_log(&good, "boxes-2d");
    for bad in ["/dev/zero", text(&fifo)] {
        // Named on the command line.
        for command in [
            vec!["replay", "--events", text(&good), "--scene", bad],
            vec!["criteria", "--events", text(&good), "--scene", bad],
            vec!["run", "--scene", bad, "--max-nodes", "10"],
            vec!["eval", "--scene", bad, "--roadmap", text(&good)],
        ] {
            assert_bad_input(&binary(&command), &["--scene", bad, "not a regular file"]);
        }
        // Named by a recording's header.
        let log = dir.join("names-bad.rmlog");
        let _ = std::fs::remove_file(&log);
        small_log(&log, bad);
        let mcap = dir.join("names-bad.mcap");
        let _ = std::fs::remove_file(&mcap);
        {
            let config = MonitorConfig::builder(2).build().unwrap();
            let header = LogHeader::new(config).with_scene(bad, 0);
            let mut r = McapRecorder::create(&mcap, &header).unwrap();
            r.record_node(0, &[0.5, 0.5]).unwrap();
            r.finish().unwrap();
        }
        for recording in [&log, &mcap] {
            let out_file = dir.join("out.mcap");
            for command in [
                vec!["replay", "--events", text(recording)],
                vec!["criteria", "--events", text(recording)],
                vec![
                    "convert",
                    "--events",
                    text(recording),
                    "--out",
                    text(&out_file),
                ],
            ] {
                assert_bad_input(&binary(&command), &[bad, "not a regular file"]);
            }
        }
    }
    // Witness and event files likewise.
    let out = binary(&[
        "replay",
        "--events",
        text(&good),
        "--witnesses",
        "/dev/zero",
    ]);
    assert_bad_input(&out, &["/dev/zero", "not a regular file"]);
    let out = binary(&[
        "replay",
        "--events",
        text(&events_fifo),
        "--scene",
        "boxes-2d",
    ]);
    assert_bad_input(&out, &[text(&events_fifo), "a FIFO"]);
    let out = binary(&["eval", "--scene", "boxes-2d", "--roadmap", "/dev/zero"]);
    assert_bad_input(&out, &["/dev/zero", "not a regular file"]);
    // A scene file above the size cap, however valid its start.
    let big = dir.join("big.json");
    let mut body = String::from(
        "{\"type\": \"boxes\", \"lower\": [0, 0], \"upper\": [1, 1], \"description\": \"",
    );
    body.push_str(&"x".repeat(17 << 20));
    body.push_str("\"}");
    std::fs::write(&big, body).unwrap();
    let out = binary(&["replay", "--events", text(&good), "--scene", text(&big)]);
    assert_bad_input(&out, &[text(&big), "larger than 16 MiB"]);
    // An event line above the line cap.
    let long = dir.join("long.jsonl");
    std::fs::write(&long, vec![b' '; (16 << 20) + 10]).unwrap();
    let out = binary(&["replay", "--events", text(&long), "--scene", "boxes-2d"]);
    assert_bad_input(&out, &[text(&long), "line 1", "longer than 16 MiB"]);
    // A zero-byte file named .mcap is no empty run.
    let empty = dir.join("empty.mcap");
    std::fs::write(&empty, b"").unwrap();
    let out = binary(&["replay", "--events", text(&empty), "--scene", "boxes-2d"]);
    assert_bad_input(&out, &[text(&empty), "not an MCAP recording"]);
}

const CHAIN: &str = r#"{"type": "chain",
 "lower": [0, 0, 0], "upper": [4, 2, 2],
 "robot": {
   "parts": [
     {"shape": "box", "half_extents": [0.4, 0.1, 0.1]},
     {"shape": "capsule", "half_length": 0.3, "radius": 0.1, "position": [0.3, 0, 0], "link": 1}
   ],
   "joints": [
     {"parent": 0, "position": [0.4, 0, 0], "axis": [0, 0, 1], "lower": -1.57, "upper": 1.57}
   ]
 },
 "obstacles": [
   {"shape": "box", "lower": [1.9, -1, -1], "upper": [2.1, 0.8, 3]}
 ],
 "local_planner": "safe", "tolerance": 0.001}"#;

#[test]
fn joint_ranges_that_make_motions_endless_are_refused_at_load() {
    let dir = TempDir::new("chain");
    let wide = dir.join("wide.json");
    std::fs::write(
        &wide,
        CHAIN.replace("-1.57, \"upper\": 1.57", "-1e7, \"upper\": 1e7"),
    )
    .unwrap();
    let huge = dir.join("huge.json");
    let no_obstacle = CHAIN.replace(
        r#"{"shape": "box", "lower": [1.9, -1, -1], "upper": [2.1, 0.8, 3]}"#,
        "",
    );
    std::fs::write(
        &huge,
        no_obstacle.replace("-1.57, \"upper\": 1.57", "-1e46, \"upper\": 1e46"),
    )
    .unwrap();
    for scene in [&wide, &huge] {
        let out = binary(&[
            "run",
            "--scene",
            text(scene),
            "--max-nodes",
            "100",
            "--witness-count",
            "10",
        ]);
        assert_bad_input(
            &out,
            &[text(scene), "robot.joints[0].lower/upper", "steps", "1e7"],
        );
    }
    // A tolerance far finer than the scene needs is named as the cause.
    let fine = dir.join("fine.json");
    // 40 parts at the finest tolerance the scale allows: 4e5 steps each.
    let parts: Vec<String> = (0..40)
        .map(|i| {
            format!(
                "{{\"shape\": \"ball\", \"radius\": 1, \"position\": [{}, 0, 0]}}",
                2 * i
            )
        })
        .collect();
    let many = format!(
        "{{\"type\": \"rigid-body\", \"lower\": [0, 0, 0], \"upper\": [1000, 1000, 1000], \"robot\": {{\"parts\": [{}]}}, \"local_planner\": \"safe\", \"tolerance\": 0.01}}",
        parts.join(", ")
    );
    std::fs::write(&fine, many).unwrap();
    let out = binary(&["run", "--scene", text(&fine), "--max-nodes", "10"]);
    assert_bad_input(
        &out,
        &[text(&fine), "lower/upper", "steps of the safe planner"],
    );
    // The same chain with its sensible range runs to the end.
    let sane = dir.join("sane.json");
    std::fs::write(&sane, CHAIN).unwrap();
    let out = binary(&[
        "run",
        "--scene",
        text(&sane),
        "--max-nodes",
        "100",
        "--witness-count",
        "10",
        "--json",
    ]);
    assert_success(&out);
}

#[test]
fn counts_are_checked_before_anything_is_allocated() {
    for (args, needles) in [
        (
            vec![
                "study",
                "--runs",
                "100000000",
                "--steps",
                "1",
                "--max-nodes",
                "10",
            ],
            vec!["--runs", "100000000", "10000"],
        ),
        (
            vec![
                "study",
                "--runs",
                "18446744073709551615",
                "--steps",
                "1",
                "--max-nodes",
                "10",
            ],
            vec!["--runs"],
        ),
        (
            vec!["study", "--steps", "18446744073709551615", "--runs", "1"],
            vec!["--steps"],
        ),
        (
            vec!["study", "--witness-count", "0"],
            vec!["--witness-count", "at least 1"],
        ),
        (
            vec!["study", "--table3-pair-runs", "0"],
            vec!["--table3-pair-runs", "at least 1"],
        ),
        (
            vec!["study", "--witnesses-per-method", "100000000"],
            vec!["--witnesses-per-method"],
        ),
        (
            vec!["run", "--witness-count", "1000000000000"],
            vec!["--witness-count", "1000000"],
        ),
        (
            vec!["run", "--witness-count", "18446744073709551615"],
            vec!["--witness-count"],
        ),
        (
            vec![
                "sidecar",
                "--scene",
                "boxes-2d",
                "--service",
                "bounds-count",
                "--witness-count",
                "100000000",
            ],
            vec!["--witness-count"],
        ),
    ] {
        assert_bad_input(&binary(&args), &needles);
    }
}

#[test]
fn sidecar_service_names_are_checked_as_options() {
    let long = "a".repeat(300);
    for (name, needle) in [
        (long.as_str(), "300 bytes"),
        ("héllo", "'é'"),
        ("a/b", "'/'"),
        ("a b", "' '"),
        ("", "empty"),
    ] {
        let out = binary(&[
            "sidecar",
            "--scene",
            "boxes-2d",
            "--service",
            name,
            "--once",
        ]);
        assert_bad_input(&out, &["--service", needle]);
    }
}

/// One MCAP message holding `count` copies of the encoded event `event`, on the event
/// channel of a file with no settings metadata.
fn one_huge_message(event: &[u8], count: usize) -> Vec<u8> {
    let mut records = event_channel();
    records.extend(message(1, 0, &event.repeat(count)));
    file(&chunk(&records, false))
}

#[test]
fn a_huge_message_is_streamed_not_inflated() {
    let dir = TempDir::new("huge-message");
    // 32 Mi remove-node events (2 bytes each): the first fails at once, without the rest
    // ever being built.
    let path = dir.join("removes.mcap");
    std::fs::write(&path, one_huge_message(&[3, 1], 32 << 20)).unwrap();
    let out = binary(&["replay", "--scene", "boxes-2d", "--events", text(&path)]);
    assert_bad_input(&out, &[text(&path), "log time 0"]);
    let out = binary(&["eval", "--scene", "boxes-2d", "--roadmap", text(&path)]);
    assert_bad_input(&out, &[text(&path), "log time 0"]);
    // Whole reads of 64 Mi checkpoint events, in a child under the memory cap.
    let mut command = Command::new(std::env::current_exe().unwrap());
    command
        .args([
            "--exact",
            "child_reads_huge_payloads",
            "--ignored",
            "--nocapture",
            "--test-threads=1",
        ])
        .env("ROADMAP_MONITOR_BOUNDS_CHILD", "1");
    let out = run_capped(command);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("mcap: 67108864 events"), "{stdout}");
    assert!(stdout.contains("binary: 16777216 events"), "{stdout}");
}

/// Run by [`a_huge_message_is_streamed_not_inflated`] under the memory cap: reads one
/// MCAP message of 64 Mi checkpoints and one binary record of 16 Mi, event by event.
#[test]
#[ignore = "run by a_huge_message_is_streamed_not_inflated in a capped child"]
fn child_reads_huge_payloads() {
    let bytes = one_huge_message(&[4], 64 << 20);
    let mut count = 0u64;
    for event in McapReader::new(&bytes[..]).unwrap() {
        assert_eq!(event.unwrap(), Event::Checkpoint);
        count += 1;
    }
    println!("mcap: {count} events");
    drop(bytes);
    let config = MonitorConfig::builder(1).build().unwrap();
    let mut log = Recorder::new(Vec::new(), &LogHeader::new(config))
        .unwrap()
        .finish()
        .unwrap();
    let payload = vec![4u8; 16 << 20];
    log.extend((payload.len() as u32).to_le_bytes());
    log.extend(crc32fast::hash(&payload).to_le_bytes());
    log.extend(&payload);
    drop(payload);
    let mut count = 0u64;
    for event in LogReader::new(&log[..]).unwrap() {
        assert_eq!(event.unwrap(), Event::Checkpoint);
        count += 1;
    }
    println!("binary: {count} events");
}

#[test]
fn records_that_do_not_belong_in_a_chunk_are_refused() {
    let dir = TempDir::new("chunk-records");
    let node = |id: u64| Event::Node {
        id,
        q: vec![0.1 + 0.1 * id as f64, 0.5],
    };
    let first = mcap_craft::encode(&[node(0), node(1), node(2), node(3)]);
    let second = mcap_craft::encode(&[node(4), node(5), node(6), node(7)]);
    let metadata = {
        let mut body = mcap_craft::string("other");
        body.extend(0u32.to_le_bytes());
        record(OP_METADATA, &body)
    };
    for (name, intruder) in [("data end", data_end()), ("metadata", metadata)] {
        let mut records = event_channel();
        records.extend(message(1, 0, &first));
        records.extend(intruder);
        let mut data = chunk(&records, true);
        data.extend(chunk(&message(1, 4, &second), true));
        let path = dir.join("intruder.mcap");
        std::fs::write(&path, file(&data)).unwrap();
        let out_file = dir.join("out.rmlog");
        let _ = std::fs::remove_file(&out_file);
        for command in [
            vec!["replay", "--scene", "boxes-2d", "--events", text(&path)],
            vec!["criteria", "--scene", "boxes-2d", "--events", text(&path)],
            vec!["eval", "--scene", "boxes-2d", "--roadmap", text(&path)],
            vec!["convert", "--events", text(&path), "--out", text(&out_file)],
        ] {
            let out = binary(&command);
            assert_bad_input(
                &out,
                &[text(&path), &format!("a {name} record inside the chunk")],
            );
        }
    }
    // Without the intruder all 8 events arrive.
    let mut records = event_channel();
    records.extend(message(1, 0, &first));
    let mut data = chunk(&records, true);
    data.extend(chunk(&message(1, 4, &second), true));
    let path = dir.join("clean.mcap");
    std::fs::write(&path, file(&data)).unwrap();
    let out_file = dir.join("clean.jsonl");
    let out = binary(&[
        "convert",
        "--events",
        text(&path),
        "--out",
        text(&out_file),
        "--json",
    ]);
    assert!(assert_success(&out).contains("\"events\":8"));
}

#[test]
fn convert_refuses_states_json_lines_cannot_hold() {
    let dir = TempDir::new("nan");
    let log = dir.join("nan.rmlog");
    let config = MonitorConfig::builder(2).build().unwrap();
    let mut r = Recorder::create(&log, &LogHeader::new(config)).unwrap();
    r.record(&Event::Node {
        id: 0,
        q: vec![0.5, 0.5],
    })
    .unwrap();
    r.record(&Event::Node {
        id: 7,
        q: vec![f64::NAN, 0.5],
    })
    .unwrap();
    r.record(&Event::Node {
        id: 8,
        q: vec![0.5, f64::INFINITY],
    })
    .unwrap();
    r.finish().unwrap();
    let out_file = dir.join("out.jsonl");
    let out = binary(&["convert", "--events", text(&log), "--out", text(&out_file)]);
    assert_bad_input(
        &out,
        &[
            text(&log),
            "node 7",
            "q[0] is NaN",
            "JSON lines cannot hold",
        ],
    );
    assert!(!out_file.exists(), "no half-written output is left");
    // The binary log keeps them bit for bit.
    let copy = dir.join("copy.rmlog");
    let out = binary(&["convert", "--events", text(&log), "--out", text(&copy)]);
    assert_success(&out);
    let events: Vec<Event> = LogReader::open(&copy)
        .unwrap()
        .map(Result::unwrap)
        .collect();
    assert!(matches!(&events[1], Event::Node { id: 7, q } if q[0].is_nan()));
    assert!(matches!(&events[2], Event::Node { id: 8, q } if q[1] == f64::INFINITY));
    // And the input is never the output.
    let out = binary(&["convert", "--events", text(&log), "--out", text(&log)]);
    assert_bad_input(&out, &["--out", "the input file itself"]);
    assert_eq!(LogReader::open(&log).unwrap().count(), 3);
}

#[test]
fn a_binary_log_of_many_checkpoints_converts_in_moments() {
    let dir = TempDir::new("many-checkpoints");
    let jsonl = dir.join("many.jsonl");
    let mut text_lines = String::from("{\"op\": \"node\", \"id\": 0, \"q\": [0.5, 0.5]}\n");
    for _ in 0..10_000 {
        text_lines.push_str("{\"op\": \"checkpoint\"}\n");
    }
    std::fs::write(&jsonl, text_lines).unwrap();
    let out_file = dir.join("many.rmlog");
    let started = Instant::now();
    let out = binary(&[
        "convert",
        "--events",
        text(&jsonl),
        "--out",
        text(&out_file),
        "--scene",
        "boxes-2d",
    ]);
    assert_success(&out);
    let seconds = started.elapsed().as_secs_f64();
    // A sync at each of the 10,000 checkpoints would take tens of seconds; one takes moments.
    assert!(seconds < 10.0, "{seconds} s");
    assert_eq!(LogReader::open(&out_file).unwrap().count(), 10_001);
}

#[test]
fn a_confidence_whose_quantile_is_infinite_is_refused() {
    let dir = TempDir::new("confidence");
    let log = dir.join("run.rmlog");
    small_log(&log, "boxes-2d");
    let out = binary(&[
        "replay",
        "--events",
        text(&log),
        "--confidence",
        "0.9999999999999999",
    ]);
    assert_bad_input(
        &out,
        &["--confidence", "0.9999999999999999", "too close to 1"],
    );
    let out = binary(&[
        "run",
        "--scene",
        "boxes-2d",
        "--max-nodes",
        "20",
        "--confidence",
        "0.9999999999999999",
    ]);
    assert_bad_input(&out, &["--confidence", "too close to 1"]);
    // The largest accepted level gives finite intervals.
    let witnesses = dir.join("w.json");
    std::fs::write(
        &witnesses,
        "{\"witnesses\": [[0.1, 0.1], [0.9, 0.9], [0.5, 0.2]]}",
    )
    .unwrap();
    let out = binary(&[
        "replay",
        "--events",
        text(&log),
        "--confidence",
        "0.9999999999999998",
        "--witnesses",
        text(&witnesses),
        "--json",
    ]);
    let line = assert_success(&out);
    let report: serde_json::Value = serde_json::from_str(line.trim()).unwrap();
    for key in [
        "coverage_low",
        "coverage_high",
        "connectivity_low",
        "connectivity_high",
    ] {
        assert!(report[key].is_f64(), "{key}: {line}");
    }
}

#[test]
fn replay_max_nodes_stops_and_must_be_positive() {
    let dir = TempDir::new("replay-cap");
    let log = dir.join("run.rmlog");
    let config = MonitorConfig::builder(2).build().unwrap();
    let fingerprint = roadmap_monitor::catalogue::load_scene("boxes-2d")
        .unwrap()
        .fingerprint;
    let header = LogHeader::new(config).with_scene("boxes-2d", fingerprint);
    let mut r = Recorder::create(&log, &header).unwrap();
    for i in 0..6u64 {
        r.record(&Event::Node {
            id: i,
            q: vec![0.05 + 0.04 * i as f64, 0.05],
        })
        .unwrap();
        r.record(&Event::Checkpoint).unwrap();
    }
    r.finish().unwrap();
    let out = binary(&["replay", "--events", text(&log), "--json"]);
    assert_eq!(assert_success(&out).lines().count(), 6);
    let out = binary(&[
        "replay",
        "--events",
        text(&log),
        "--json",
        "--max-nodes",
        "3",
    ]);
    assert_eq!(assert_success(&out).lines().count(), 3);
    let out = binary(&["replay", "--events", text(&log), "--max-nodes", "0"]);
    assert_bad_input(&out, &["--max-nodes", "at least 1"]);
}

#[test]
fn duplicate_keys_are_refused_by_name() {
    let dir = TempDir::new("duplicates");
    let scene = dir.join("dup.json");
    std::fs::write(&scene, "{\"type\": \"boxes\", \"lower\": [0, 0], \"upper\": [1, 1],\n \"obstacles\": [{\"lower\": [0.1, 0.1], \"upper\": [0.2, 0.2], \"upper\": [0.3, 0.3]}]}").unwrap();
    let out = binary(&["run", "--scene", text(&scene), "--max-nodes", "10"]);
    assert_bad_input(
        &out,
        &[
            text(&scene),
            "obstacles[0]",
            "\"upper\" is given twice",
            "line 2",
        ],
    );
    let out = binary(&[
        "run",
        "--scene",
        "boxes-2d",
        "--max-nodes",
        "10",
        "--criterion",
        "spec3b:window=3,window=4",
    ]);
    assert_bad_input(&out, &["--criterion", "window given twice"]);
}

#[test]
fn decode_errors_are_sentences() {
    let dir = TempDir::new("decode");
    // An event of unknown kind, and one cut short, in an MCAP message and a binary record.
    for (payload, needle) in [(vec![9u8], "unknown kind 9"), (vec![0u8, 1], "cut short")] {
        let mut records = event_channel();
        records.extend(message(1, 0, &payload));
        let path = dir.join("bad.mcap");
        std::fs::write(&path, file(&chunk(&records, true))).unwrap();
        let out = binary(&["replay", "--scene", "boxes-2d", "--events", text(&path)]);
        assert_bad_input(&out, &[text(&path), needle]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            !stderr.contains("UnexpectedEnd") && !stderr.contains('{'),
            "{stderr}"
        );
        let config = MonitorConfig::builder(2).build().unwrap();
        let mut log = Recorder::new(Vec::new(), &LogHeader::new(config))
            .unwrap()
            .finish()
            .unwrap();
        log.extend((payload.len() as u32).to_le_bytes());
        log.extend(crc32fast::hash(&payload).to_le_bytes());
        log.extend(&payload);
        let path = dir.join("bad.rmlog");
        std::fs::write(&path, log).unwrap();
        let out = binary(&["replay", "--scene", "boxes-2d", "--events", text(&path)]);
        assert_bad_input(&out, &[text(&path), needle]);
    }
    // A checkpoint channel of the wrong encoding is not told about the event schema.
    let mut records = event_channel();
    records.extend(mcap_craft::schema(2, "x", "x"));
    records.extend(mcap_craft::channel(
        2,
        2,
        roadmap_monitor::log::CHECKPOINTS_TOPIC,
        "cbor",
    ));
    let path = dir.join("checkpoints.mcap");
    std::fs::write(&path, file(&chunk(&records, true))).unwrap();
    let out = binary(&["replay", "--scene", "boxes-2d", "--events", text(&path)]);
    assert_bad_input(&out, &[text(&path), "not json"]);
    assert!(!String::from_utf8_lossy(&out.stderr).contains("EventBatch"));
}

#[test]
fn events_yielded_by_the_streaming_readers_match_the_recorder() {
    // Many events over several chunks and records: the lazy readers give them all, in order.
    let config = MonitorConfig::builder(2).build().unwrap();
    let header = LogHeader::new(config);
    let mut events = Vec::new();
    for i in 0..5000u64 {
        events.push(Event::Node {
            id: i,
            q: vec![i as f64 / 5000.0, 0.5],
        });
        if i > 0 {
            events.push(Event::Edge { a: i, b: i - 1 });
        }
        if i % 97 == 0 {
            events.push(Event::Checkpoint);
        }
    }
    let mut mcap = McapRecorder::in_memory(&header).unwrap();
    let mut binary_log = Recorder::new(Vec::new(), &header).unwrap();
    for e in &events {
        mcap.record_ref(roadmap_monitor::EventRef::from_event(e))
            .unwrap();
        binary_log.record(e).unwrap();
    }
    let mcap_bytes = mcap.finish().unwrap().into_inner();
    let log_bytes = binary_log.finish().unwrap();
    let from_mcap: Vec<Event> = McapReader::new(&mcap_bytes[..])
        .unwrap()
        .map(Result::unwrap)
        .collect();
    let from_log: Vec<Event> = LogReader::new(&log_bytes[..])
        .unwrap()
        .map(Result::unwrap)
        .collect();
    assert_eq!(from_mcap, events);
    assert_eq!(from_log, events);
}

#[test]
fn polygons_of_thousands_of_points_are_obstacles_and_parts_are_refused_as_polygons() {
    let dir = TempDir::new("polygon");
    let circle = |n: usize, r: f64, c: f64| -> String {
        let points: Vec<String> = (0..n)
            .map(|i| {
                let a = std::f64::consts::TAU * i as f64 / n as f64;
                format!("[{}, {}]", c + r * a.cos(), c + r * a.sin())
            })
            .collect();
        points.join(", ")
    };
    let scene = |part: &str, obstacle: &str| {
        format!(
            "{{\"type\": \"planar\", \"lower\": [0, 0], \"upper\": [5, 5], \"robot\": {{\"parts\": [{part}]}}, \"obstacles\": [{{\"shape\": \"polygon\", \"points\": [{obstacle}]}}]}}"
        )
    };
    let ball = "{\"shape\": \"ball\", \"radius\": 0.1}";
    // A disc of radius 1 about (2, 2) as a polygon of 1,000 and of 5,000 points: parry
    // cannot build either as one hull in single precision, the scene takes both, and no
    // node of a run is in the disc grown by the ball robot's radius.
    for n in [1000, 5000] {
        let path = dir.dir().join(format!("disc-{n}.json"));
        std::fs::write(&path, scene(ball, &circle(n, 1.0, 2.0))).unwrap();
        let out_dir = dir.dir().join(format!("run-{n}"));
        assert_success(&binary(&[
            "run",
            "--scene",
            text(&path),
            "--max-nodes",
            "300",
            "--criterion",
            "none",
            "--witness-count",
            "20",
            "--out",
            text(&out_dir),
        ]));
        let roadmap: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out_dir.join("roadmap.json")).unwrap())
                .unwrap();
        let distances: Vec<f64> = roadmap["nodes"]
            .as_array()
            .unwrap()
            .iter()
            .map(|node| {
                let q = node["q"].as_array().unwrap();
                let (x, y) = (q[0].as_f64().unwrap(), q[1].as_f64().unwrap());
                (x - 2.0).hypot(y - 2.0)
            })
            .collect();
        assert_eq!(distances.len(), 300);
        let nearest = distances.iter().copied().fold(f64::INFINITY, f64::min);
        // The polygon lies within 5e-6 of the circle; single precision within 1e-5.
        assert!(
            nearest >= 1.1 - 2e-5,
            "{n} points: a node {nearest} from the centre"
        );
        assert!(
            nearest < 1.3,
            "{n} points: no node near the disc ({nearest}): too big"
        );
    }
    // A robot part is one convex solid: the same polygon as a part is refused, naming the
    // part and its points as a polygon, not as a 3-D hull.
    let path = dir.dir().join("part.json");
    let part = format!(
        "{{\"shape\": \"polygon\", \"points\": [{}]}}",
        circle(1000, 0.2, 0.0)
    );
    std::fs::write(&path, scene(&part, &circle(24, 0.5, 3.0))).unwrap();
    let out = binary(&["run", "--scene", text(&path), "--max-nodes", "10"]);
    assert_bad_input(
        &out,
        &[
            text(&path),
            "robot.parts[0].points",
            "robot part's convex polygon",
            "1000 points",
        ],
    );
    assert!(!String::from_utf8_lossy(&out.stderr).contains("plane"));
    let few = dir.dir().join("few.json");
    std::fs::write(&few, scene(ball, &circle(24, 1.0, 2.0))).unwrap();
    assert_success(&binary(&[
        "run",
        "--scene",
        text(&few),
        "--max-nodes",
        "10",
        "--json",
    ]));
}

#[test]
fn sweep_criterion_grids_take_the_one_grid_parser_and_its_limits() {
    let dir = TempDir::new("sweep-grid");
    let out_dir = dir.dir().join("out");
    let out = text(&out_dir).to_string();
    let sweep = |grids: &[&str]| {
        let mut args = vec![
            "sweep",
            "run",
            "--scenes",
            "boxes-2d",
            "--samplers",
            "basic",
            "--seeds",
            "1",
            "--horizon",
            "100",
            "--witnesses",
            "10",
            "--out",
            &out,
        ];
        for g in grids {
            args.extend(["--criterion-grid", g]);
        }
        binary(&args)
    };
    // 10^10 rules: refused at once, as `criteria --grid` refuses them, nothing written.
    let refused = sweep(&["window=1:100:1;eps=0.0001:1:0.0001;rho=0.0001:1:0.0001"]);
    assert_bad_input(
        &refused,
        &[
            "criterion_grids",
            "grid #1",
            "10000000000 rules",
            "at most 100000",
        ],
    );
    assert!(!out_dir.exists(), "a refused grid wrote {out}");
    // Counted over all grids.
    let sixty = "window=1:60:1;eps=0.001:1:0.001";
    assert_bad_input(
        &sweep(&[sixty, sixty]),
        &[
            "criterion_grids",
            "grid #2",
            "60000 in the grids before it",
            "in all",
        ],
    );
    // More values than 64 bits count: refused, not wrapped to no rule.
    assert_bad_input(
        &sweep(&["eps=0:1:1e-20"]),
        &["criterion_grids", "eps", "more than 10000 values"],
    );
    // The same through a grid file, which names the file.
    let file = dir.write(
        "grid.json",
        r#"{"scenes": ["boxes-2d"], "seeds": "1", "criterion_grids": ["window=0"]}"#,
    );
    let by_file = binary(&["sweep", "run", "--grid", &file, "--out", &out]);
    assert_bad_input(&by_file, &[&file, "criterion_grids", "window: 0"]);
    // A small grid: its rules are judged on every run after the criteria, labelled as
    // `criteria` labels them.
    assert_success(&sweep(&["window=2,3;eps=0.01"]));
    let run: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out_dir.join("shard-0-of-1").join("run-000000.json")).unwrap(),
    )
    .unwrap();
    let labels: Vec<&str> = run["verdicts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v["criterion"].as_str().unwrap())
        .collect();
    assert_eq!(
        labels,
        [
            "default",
            "window=2 eps=0.01 rho=0.05",
            "window=3 eps=0.01 rho=0.05"
        ]
    );
}
