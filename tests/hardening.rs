//! Inputs that once panicked, hung or lost data (issue 18), through the real binary: each
//! ends with exit status 2 and one line on standard error naming the file or flag, or, where
//! the input is fine, with the right result.

mod helpers;

use helpers::{TempDir, assert_bad_input, binary};

use roadmap_monitor::log::{LogHeader, Recorder};
use roadmap_monitor::{Event, MonitorConfig};
use std::io::{BufRead, BufReader};
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Instant;

fn write(dir: &Path, name: &str, text: &str) -> String {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path.to_str().unwrap().to_string()
}

const SQUARE: &str = r#"{"type": "boxes", "lower": [0, 0], "upper": [1, 1]}"#;
const ROADMAP: &str =
    r#"{"nodes": [{"id": 0, "q": [0.1, 0.1]}, {"id": 1, "q": [0.9, 0.1]}], "edges": [[0, 1]]}"#;

#[test]
fn text_after_a_json_value_is_an_error_naming_the_line() {
    let dir = TempDir::new("trailing");
    let scene = write(&dir, "scene.json", SQUARE);
    let two = write(&dir, "two.json", &format!("{ROADMAP}\n{ROADMAP}"));
    let out = binary(&["eval", "--scene", &scene, "--roadmap", &two, "--json"]);
    assert_bad_input(&out, &[&two, "line 2", "text after the JSON value"]);
    let witnesses = write(&dir, "w.json", "{\"witnesses\": [[0.5, 0.5]]} x");
    let good = write(&dir, "good.json", ROADMAP);
    let out = binary(&[
        "eval",
        "--scene",
        &scene,
        "--roadmap",
        &good,
        "--witnesses",
        &witnesses,
    ]);
    assert_bad_input(&out, &[&witnesses, "line 1", "text after"]);
    // Whitespace after the value is fine.
    let spaced = write(&dir, "spaced.json", &format!("{ROADMAP}\n\n  \n"));
    let out = binary(&["eval", "--scene", &scene, "--roadmap", &spaced, "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Two events on one line: replay and convert refuse the line.
    let events = write(
        &dir,
        "e.jsonl",
        "{\"op\": \"node\", \"id\": 0, \"q\": [0.1, 0.1]}\n{\"op\": \"node\", \"id\": 1, \"q\": [0.2, 0.1]}{\"op\": \"node\", \"id\": 2, \"q\": [0.3, 0.1]}\n{\"op\": \"checkpoint\"}\n",
    );
    let out = binary(&["replay", "--scene", &scene, "--events", &events, "--json"]);
    assert_eq!(out.status.code(), Some(2));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains(&events) && stderr.contains("line 2"),
        "{stderr}"
    );
    let converted = dir.join("out.rmlog");
    let out = binary(&[
        "convert",
        "--events",
        &events,
        "--out",
        converted.to_str().unwrap(),
    ]);
    assert_bad_input(&out, &[&events, "line 2"]);
}

#[test]
fn absurd_knn_values_do_not_allocate_or_panic() {
    for k in ["18446744073709551615", "4294967296"] {
        let connect = format!("knn:{k}");
        let out = binary(&[
            "run",
            "--scene",
            "boxes-2d",
            "--connect",
            &connect,
            "--step",
            "20",
            "--max-nodes",
            "60",
            "--witness-count",
            "10",
            "--criterion",
            "none",
            "--json",
        ]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "run {connect}: {stderr}");
        let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        // K above the roadmap's size connects to every earlier node.
        assert_eq!(summary["nodes"], 60, "{summary}");
        let out = binary(&[
            "study",
            "--scene",
            "boxes-2d",
            "--connect",
            &connect,
            "--runs",
            "1",
            "--steps",
            "2",
            "--max-nodes",
            "40",
            "--table2-nodes",
            "20",
            "--witness-count",
            "10",
        ]);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(out.status.success(), "study {connect}: {stderr}");
    }
}

#[test]
fn extents_that_overflow_are_refused_at_load() {
    let dir = TempDir::new("huge");
    let boxes = write(
        &dir,
        "huge.json",
        r#"{"type": "boxes", "lower": [-1e308, 0], "upper": [1e308, 1]}"#,
    );
    for command in [
        vec!["run", "--scene", &boxes, "--max-nodes", "20"],
        vec!["study", "--scene", &boxes, "--runs", "1"],
        vec![
            "sidecar",
            "--scene",
            &boxes,
            "--service",
            "harden-huge",
            "--witness-count",
            "5",
        ],
    ] {
        let out = binary(&command);
        assert_bad_input(&out, &[&boxes, "upper[0]", "overflows"]);
    }
    let chain = write(
        &dir,
        "chain.json",
        &CHAIN.replace(
            "\"lower\": -1.57, \"upper\": 1.57",
            "\"lower\": -1e308, \"upper\": 1e308",
        ),
    );
    let out = binary(&["run", "--scene", &chain, "--max-nodes", "20"]);
    assert_bad_input(&out, &[&chain, "robot.joints[0].upper", "overflows"]);
    // Large but finite extents are fine.
    let wide = write(
        &dir,
        "wide.json",
        r#"{"type": "boxes", "lower": [-1e300, 0], "upper": [1e300, 1]}"#,
    );
    let out = binary(&["run", "--scene", &wide, "--max-nodes", "20", "--step", "10"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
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
   {"shape": "box", "lower": [1.9, -1, -1], "upper": [2.1, 0.8, 3]},
   {"shape": "convex", "points": [[3, 1, 1], [3.5, 1, 1], [3, 1.5, 1], [3, 1, 1.5]]}
 ],
 "local_planner": "safe", "tolerance": 0.001,
 "start": [1, 1, 1, 0, 0, 0, 0], "goal": [3, 0.5, 0.5, 0, 0, 0, 0.5]}"#;

#[test]
fn a_closed_stdout_ends_replay_quietly() {
    let dir = TempDir::new("pipe");
    let scene = write(&dir, "scene.json", SQUARE);
    // Thousands of checkpoints: far more output than a pipe holds.
    let mut events = String::new();
    for i in 0..3000u64 {
        events += &format!(
            "{{\"op\": \"node\", \"id\": {i}, \"q\": [{}, 0.5]}}\n{{\"op\": \"checkpoint\"}}\n",
            (i as f64 + 0.5) / 3000.0
        );
    }
    let events = write(&dir, "e.jsonl", &events);
    let mut child = Command::new(env!("CARGO_BIN_EXE_roadmap-monitor"))
        .args(["replay", "--scene", &scene, "--events", &events, "--json"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut first = String::new();
    BufReader::new(child.stdout.take().unwrap())
        .read_line(&mut first)
        .unwrap();
    // The reader is gone (as `| head -1` leaves it).
    let output = child.wait_with_output().unwrap();
    assert!(first.contains("\"checkpoint\":1"), "{first}");
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{:?}: {stderr}", output.status);
    assert!(stderr.is_empty(), "{stderr}");
}

#[test]
fn graphml_that_is_not_graphml_is_refused() {
    let dir = TempDir::new("graphml");
    let scene = write(&dir, "scene.json", SQUARE);
    let good = write(&dir, "good.json", ROADMAP);
    let cut = "<?xml version=\"1.0\"?>\n<graphml><key id=\"key0\" for=\"node\" attr.name=\"coords\" attr.type=\"string\"/>\n<graph id=\"G\" edgedefault=\"undirected\">\n<node id=\"n0\"><data key=\"key0\">0.1,0.2</data></node>\n<node id=\"n1\">";
    for (name, text, needle) in [
        ("empty.graphml", "", "no <graphml> element"),
        ("hello.graphml", "hello", "text outside"),
        ("cut.graphml", cut, "ends inside an element"),
        ("json.graphml", ROADMAP, "text outside"),
        ("html.graphml", "<html></html>", "<html>"),
    ] {
        let path = write(&dir, name, text);
        let out = binary(&[
            "compare", "--scene", &scene, "--a", &path, "--b", &good, "--format", "graphml",
        ]);
        assert_bad_input(&out, &[&path, needle]);
    }
}

#[test]
fn graphml_reading_is_linear() {
    let n = 32_000;
    let mut graphml = String::from(
        "<?xml version=\"1.0\"?>\n<graphml>\n<key id=\"key0\" for=\"node\" attr.name=\"coords\" attr.type=\"string\"/>\n<graph id=\"G\" edgedefault=\"undirected\">\n",
    );
    let mut json = String::from("{\"nodes\": [");
    for i in 0..n {
        let (x, y) = ((i % 179) as f64 / 179.0, (i / 179) as f64 / 179.0);
        graphml += &format!("<node id=\"n{i}\"><data key=\"key0\">{x},{y}</data></node>\n");
        json += &format!(
            "{}{{\"id\": {i}, \"q\": [{x}, {y}]}}",
            if i > 0 { ", " } else { "" }
        );
    }
    json += "], \"edges\": [";
    for i in 1..n {
        graphml += &format!(
            "<edge id=\"e{i}\" source=\"n{}\" target=\"n{i}\"/>\n",
            i - 1
        );
        json += &format!("{}[{}, {i}]", if i > 1 { ", " } else { "" }, i - 1);
    }
    graphml += "</graph>\n</graphml>\n";
    json += "]}";
    // Interleaved, best of three each: the machine's speed drifts.
    let (mut best_graphml, mut best_json) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..3 {
        let start = Instant::now();
        let map = roadmap_monitor::io::parse_graphml("big.graphml", &graphml).unwrap();
        best_graphml = best_graphml.min(start.elapsed().as_secs_f64());
        assert_eq!((map.nodes.len(), map.edges.len()), (n, n - 1));
        let start = Instant::now();
        let map = roadmap_monitor::io::parse_roadmap("big.json", &json).unwrap();
        best_json = best_json.min(start.elapsed().as_secs_f64());
        assert_eq!(map.nodes.len(), n);
    }
    eprintln!("32,000 vertices: GraphML {best_graphml:.3} s, JSON {best_json:.3} s");
    assert!(
        best_graphml < 20.0 * best_json + 0.05,
        "GraphML {best_graphml:.3} s against JSON {best_json:.3} s"
    );
}

#[test]
fn planner_settings_finer_than_the_scene_are_refused() {
    let dir = TempDir::new("tolerance");
    let tiny = write(
        &dir,
        "tiny.json",
        &CHAIN.replace("\"tolerance\": 0.001", "\"tolerance\": 1e-50"),
    );
    let start = Instant::now();
    let out = binary(&["run", "--scene", &tiny, "--max-nodes", "20"]);
    assert_bad_input(&out, &[&tiny, "tolerance", "too fine"]);
    assert!(start.elapsed().as_secs_f64() < 15.0); // refused at once, not after a long search (room for a loaded machine)
    let fine = write(
        &dir,
        "fine.json",
        &CHAIN.replace(
            "\"local_planner\": \"safe\", \"tolerance\": 0.001",
            "\"local_planner\": \"discrete\", \"resolution\": 1e-9",
        ),
    );
    let out = binary(&["run", "--scene", &fine, "--max-nodes", "20"]);
    assert_bad_input(&out, &[&fine, "resolution", "too fine"]);
    // The documented example (tolerance 0.001 at scale 4) still loads and runs.
    let ok = write(&dir, "ok.json", CHAIN);
    let out = binary(&["run", "--scene", &ok, "--max-nodes", "20", "--step", "10"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn bad_option_values_are_one_line_and_negative_numbers_are_values() {
    let dir = TempDir::new("flags");
    let scene = write(&dir, "scene.json", SQUARE);
    let roadmap = write(&dir, "r.json", ROADMAP);
    let events = write(&dir, "e.jsonl", "{\"op\": \"checkpoint\"}\n");
    for (args, needles) in [
        (
            vec![
                "eval",
                "--scene",
                &scene,
                "--roadmap",
                &roadmap,
                "--usable-fraction",
                "abc",
            ],
            vec!["--usable-fraction", "abc"],
        ),
        (
            vec![
                "replay",
                "--scene",
                &scene,
                "--events",
                &events,
                "--window=-1",
            ],
            vec!["--window", "-1"],
        ),
        (
            vec![
                "compare", "--scene", &scene, "--a", &roadmap, "--b", &roadmap, "--format", "xml",
            ],
            vec!["--format", "xml"],
        ),
        (vec!["eval", "--scene", &scene], vec!["--roadmap"]),
        (vec!["eval", "--bogus"], vec!["--bogus"]),
        (vec!["run", "--step", "many"], vec!["--step", "many"]),
        (
            vec![
                "sidecar",
                "--service",
                "x",
                "--scene",
                &scene,
                "--seed",
                "-1",
            ],
            vec!["--seed"],
        ),
    ] {
        let out = binary(&args);
        assert_bad_input(&out, &needles);
    }
    // A bare negative number is the flag's value: refused by the range check that names
    // the flag, not taken for an unknown flag.
    let out = binary(&[
        "eval",
        "--scene",
        &scene,
        "--roadmap",
        &roadmap,
        "--usable-fraction",
        "-0.5",
    ]);
    assert_bad_input(&out, &["--usable-fraction"]);
    let out = binary(&[
        "replay", "--scene", &scene, "--events", &events, "--eps", "-1",
    ]);
    assert_bad_input(&out, &["--window/--eps/--rho"]);
    let out = binary(&[
        "eval",
        "--scene",
        &scene,
        "--roadmap",
        &roadmap,
        "--usable-fraction",
        "-0",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Help and version still print in full, with status 0.
    let out = binary(&["replay", "--help"]);
    assert_eq!(out.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&out.stdout).contains("--events"));
}

#[test]
fn scene_shapes_and_fields_are_validated() {
    let dir = TempDir::new("shapes");
    let planar = |obstacle: &str| {
        format!(
            r#"{{"type": "planar", "lower": [0, 0], "upper": [4, 2],
  "robot": {{"parts": [{{"shape": "ball", "radius": 0.1}}]}},
  "obstacles": [{obstacle}]}}"#
        )
    };
    let rigid = |obstacle: &str| {
        format!(
            r#"{{"type": "rigid-body", "lower": [0, 0, 0], "upper": [4, 2, 2],
  "robot": {{"parts": [{{"shape": "ball", "radius": 0.1}}]}},
  "obstacles": [{obstacle}]}}"#
        )
    };
    for (name, text, needles) in [
        (
            "enabled.json",
            r#"{"type": "boxes", "lower": [0, 0], "upper": [1, 1], "obstacles": [{"lower": [0.2, 0.2], "upper": [0.4, 0.4], "enabled": false}]}"#.to_string(),
            vec!["enabled"],
        ),
        (
            "three.json",
            rigid(r#"{"shape": "convex", "points": [[1, 1, 1], [2, 1, 1], [1, 2, 1]]}"#),
            vec!["obstacles[0].points", "at least 4"],
        ),
        (
            "flat.json",
            rigid(r#"{"shape": "convex", "points": [[1, 1, 1], [2, 1, 1], [1, 2, 1], [2, 2, 1]]}"#),
            vec!["obstacles[0].points", "one plane"],
        ),
        (
            "dart.json",
            planar(r#"{"shape": "polygon", "points": [[1, 0.5], [2, 0.5], [1.5, 0.8], [1.5, 1.5]]}"#),
            vec!["obstacles[0].points", "convex"],
        ),
        (
            "line.json",
            planar(r#"{"shape": "polygon", "points": [[1, 0.5], [2, 0.5], [3, 0.5]]}"#),
            vec!["obstacles[0].points", "collinear"],
        ),
        (
            "star.json",
            planar(r#"{"shape": "polygon", "points": [[2, 2], [2.6, 0.2], [1, 1.3], [3, 1.3], [1.4, 0.2]]}"#),
            vec!["obstacles[0].points", "crosses itself"],
        ),
    ] {
        let path = write(&dir, name, &text);
        let out = binary(&["run", "--scene", &path, "--max-nodes", "10"]);
        let mut all = vec![path.as_str()];
        all.extend(needles);
        assert_bad_input(&out, &all);
    }
    // A convex polygon in either orientation, and a solid, load.
    for (name, text) in [
        (
            "ccw.json",
            planar(r#"{"shape": "polygon", "points": [[1, 0.5], [2, 0.5], [1.5, 1.5]]}"#),
        ),
        (
            "cw.json",
            planar(r#"{"shape": "polygon", "points": [[1, 0.5], [1.5, 1.5], [2, 0.5]]}"#),
        ),
        (
            "solid.json",
            rigid(r#"{"shape": "convex", "points": [[1, 1, 1], [2, 1, 1], [1, 2, 1], [1, 1, 2]]}"#),
        ),
    ] {
        let path = write(&dir, name, &text);
        let out = binary(&["run", "--scene", &path, "--max-nodes", "10", "--step", "5"]);
        assert!(
            out.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

fn log_file(dir: &Path, name: &str, config: MonitorConfig) -> String {
    let path = dir.join(name);
    let mut recorder = Recorder::create(&path, &LogHeader::new(config)).unwrap();
    recorder.record(&Event::Checkpoint).unwrap();
    recorder.finish().unwrap();
    path.to_str().unwrap().to_string()
}

#[test]
fn event_log_messages_name_the_file() {
    let dir = TempDir::new("log-messages");
    let three = log_file(
        &dir,
        "three.rmlog",
        MonitorConfig::builder(3).build().unwrap(),
    );
    let out = binary(&["replay", "--scene", "boxes-2d", "--events", &three]);
    assert_bad_input(&out, &[&three, "3-D", "2-D"]);
    let outside = log_file(
        &dir,
        "outside.rmlog",
        MonitorConfig::builder(2)
            .witnesses(vec![vec![5.0, 5.0]])
            .build()
            .unwrap(),
    );
    let out = binary(&["replay", "--scene", "boxes-2d", "--events", &outside]);
    assert_bad_input(&out, &[&outside, "witness 0"]);
}

#[test]
fn a_recording_is_never_overwritten() {
    let dir = TempDir::new("record");
    let existing = dir.join("run.rmlog");
    std::fs::write(&existing, b"a dead sidecar's log").unwrap();
    let path = existing.to_str().unwrap();
    let out = binary(&[
        "sidecar",
        "--scene",
        "boxes-2d",
        "--service",
        "harden-record",
        "--record",
        path,
    ]);
    assert_bad_input(&out, &[path, "exists"]);
    assert_eq!(std::fs::read(&existing).unwrap(), b"a dead sidecar's log");
    let nowhere = dir.join("no/such/dir/run.rmlog");
    let nowhere = nowhere.to_str().unwrap();
    let out = binary(&[
        "sidecar",
        "--scene",
        "boxes-2d",
        "--service",
        "harden-record",
        "--record",
        nowhere,
    ]);
    assert_bad_input(&out, &[nowhere, "cannot create"]);
}
