//! The `run` command, through the real binary.

mod helpers;

use helpers::{TempDir, assert_bad_input_quiet, command};

use std::process::Output;

/// `roadmap-monitor run` with `args`, to its end.
fn run(args: &[&str]) -> Output {
    command()
        .arg("run")
        .args(args)
        .output()
        .expect("the binary runs")
}

/// A small scene: a square with one wall and a wide gap.
const SMALL_SCENE: &str = r#"{"type": "boxes", "lower": [0, 0], "upper": [1, 1],
  "obstacles": [{"lower": [0.45, 0.0], "upper": [0.55, 0.6]}]}"#;

#[test]
fn run_stops_on_convergence_and_writes_its_files() {
    let dir = TempDir::new("converge");
    let scene = dir.join("scene.json");
    std::fs::write(&scene, SMALL_SCENE).unwrap();
    let out = dir.join("out");
    let output = run(&[
        "--scene",
        scene.to_str().unwrap(),
        "--sampler",
        "gauss",
        "--step",
        "40",
        "--max-nodes",
        "4000",
        "--witness-count",
        "60",
        "--criterion",
        "spec3b",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let stdout = String::from_utf8(output.stdout).unwrap();
    assert_eq!(stdout.lines().count(), 1, "one JSON object: {stdout}");
    let summary: serde_json::Value = serde_json::from_str(&stdout).unwrap();
    assert_eq!(summary["stop"], "converged");
    assert_eq!(summary["converged"], true);
    assert_eq!(summary["sampler"], "gauss");
    let nodes = summary["nodes"].as_u64().unwrap();
    assert!(nodes < 4000 && nodes.is_multiple_of(40), "{summary}");
    assert!(summary["validity_checks"].as_u64().unwrap() >= 2 * nodes);

    let jsonl = std::fs::read_to_string(out.join("metrics.jsonl")).unwrap();
    let lines: Vec<serde_json::Value> = jsonl
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len() as u64, summary["checkpoints"].as_u64().unwrap());
    for (i, line) in lines.iter().enumerate() {
        assert_eq!(line["checkpoint"], i as u64 + 1);
        assert_eq!(line["nodes"], 40 * (i as u64 + 1));
        assert_eq!(line["sampler"], "gauss");
    }
    let last = lines.last().unwrap();
    assert_eq!(last["converged"], true);
    assert_eq!(last["stopped_by"], "spec3b");
    // docs/metrics.md §3b: the last k = 3 checkpoints changed little and revealed little.
    for pair in lines[lines.len() - 4..].windows(2) {
        let dcov = pair[1]["coverage"].as_f64().unwrap() - pair[0]["coverage"].as_f64().unwrap();
        assert!(dcov.abs() <= 0.01);
        assert!(pair[1]["revealing"].as_f64().unwrap() <= 0.05 * 40.0);
    }

    let csv = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
    let mut rows = csv.lines();
    let header: Vec<&str> = rows.next().unwrap().split(',').collect();
    assert_eq!(header[..3], ["checkpoint", "nodes", "edges"]);
    assert_eq!(rows.count(), lines.len());

    let roadmap: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("roadmap.json")).unwrap()).unwrap();
    assert_eq!(roadmap["nodes"].as_array().unwrap().len() as u64, nodes);
    assert_eq!(
        roadmap["edges"].as_array().unwrap().len() as u64,
        summary["edges"].as_u64().unwrap()
    );
    assert_eq!(roadmap["nodes"][0]["q"].as_array().unwrap().len(), 2);

    let svg = std::fs::read_to_string(out.join("evolution.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("coverage") && svg.contains("trapped"));
    assert!(svg.contains("<polyline"));
}

#[test]
fn run_works_with_no_arguments_and_stops_at_max_nodes() {
    let output = run(&[]);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let stdout = String::from_utf8(output.stdout).unwrap();
    assert!(stdout.contains("basic on hook-2d"), "{stdout}");
    assert!(stdout.contains("coverage"), "{stdout}");

    let output = run(&[
        "--sampler",
        "bridge",
        "--max-nodes",
        "30",
        "--step",
        "20",
        "--json",
    ]);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let summary: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(
        (summary["nodes"].as_u64(), summary["checkpoints"].as_u64()),
        (Some(30), Some(2))
    );
    assert_eq!(summary["stop"], "max-nodes");
}

/// `run` with `args` refuses them: exit status 2, nothing on stdout, one line on stderr
/// holding every one of `expected`.
#[track_caller]
fn assert_refused(args: &[&str], expected: &[&str]) {
    assert_bad_input_quiet(&run(args), expected);
}

#[test]
fn bad_input_exits_2_with_one_clear_line() {
    assert_refused(
        &["--scene", "no-such-scene"],
        &["--scene", "boxes-2d", "boxes-4d"],
    );
    assert_refused(
        &["--sampler", "rrt"],
        &["--sampler", "basic, obprm, gauss, bridge, maprm"],
    );
    assert_refused(&["--step", "0"], &["--step"]);
    assert_refused(&["--max-nodes", "0"], &["--max-nodes"]);
    assert_refused(
        &["--usable-fraction", "1.5"],
        &["--usable-fraction", "[0, 1]"],
    );
    assert_refused(&["--connect", "knn:0"], &["--connect"]);
    assert_refused(
        &["--connect", "nearest"],
        &["--connect", "all, knn:K or radius:R"],
    );
    assert_refused(&["--usable-basis", "mean"], &["--usable-basis"]);
    // A scene that is almost all obstacle: 50 witnesses cannot be found in 200 attempts each.
    let dir = TempDir::new("full");
    let scene = dir.join("full.json");
    std::fs::write(
        &scene,
        r#"{"type": "boxes", "lower": [0, 0], "upper": [1, 1], "obstacles": [{"lower": [0, 0], "upper": [1, 0.9999]}]}"#,
    )
    .unwrap();
    assert_refused(
        &[
            "--scene",
            scene.to_str().unwrap(),
            "--witness-count",
            "50",
            "--max-attempts",
            "200",
        ],
        &["--witness-count", "50 witnesses"],
    );
}

#[test]
fn run_summary_shows_the_monitors_share_of_the_time() {
    let output = run(&[
        "--scene",
        "hook-2d",
        "--max-nodes",
        "300",
        "--window",
        "100000",
        "--json",
    ]);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let summary: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    let (seconds, monitor) = (
        summary["seconds"].as_f64().unwrap(),
        summary["monitor_s"].as_f64().unwrap(),
    );
    let share = summary["monitor_share"].as_f64().unwrap();
    assert!(monitor > 0.0 && monitor <= seconds, "{summary}");
    assert!((share - monitor / seconds).abs() < 1e-9, "{summary}");
    let text = run(&["--scene", "hook-2d", "--max-nodes", "100"]);
    let text = String::from_utf8(text.stdout).unwrap();
    assert!(
        text.lines()
            .any(|l| l.trim_start().starts_with("monitor ") && l.ends_with("%)")),
        "{text}"
    );
}

/// The checkpoint figures a criterion reads, rebuilt from one line of metrics.jsonl.
fn stats_of(line: &serde_json::Value) -> roadmap_monitor::CheckpointStats {
    let count = |key: &str| line[key].as_u64().expect(key);
    roadmap_monitor::CheckpointStats {
        coverage: line["coverage"].as_f64().unwrap(),
        connectivity: line["connectivity"].as_f64().unwrap(),
        revealing: count("revealing"),
        new_nodes: count("new_nodes"),
        nodes: count("nodes"),
        witnesses: count("witnesses"),
        witness_connectable: count("witness_connectable"),
        witness_queries: count("witness_queries"),
        usable_components: count("usable_components"),
        trapped: count("trapped"),
        // Not in the report; the quiet figures do not read it.
        witness_unreached: 0,
    }
}

/// The quiet figures of every checkpoint, in metrics.jsonl, metrics.csv and the `--json`
/// summary, equal `quiet_evidence` recomputed from the recorded history, at the
/// criterion's `delta` and `bound` (or, for a criterion without a confident leaf, the
/// default rule's); and the run did go quiet, so the check is not of ones only.
#[test]
fn the_quiet_figures_equal_the_evidence_of_the_recorded_history() {
    let dir = TempDir::new("quiet");
    let scene = dir.write("scene.json", SMALL_SCENE);
    for (criterion, delta, bound) in [
        ("none", 0.05, roadmap_monitor::criteria::CONFIDENT_BOUND),
        ("confident:delta=0.1,bound=0.02", 0.1, 0.02),
    ] {
        let out = dir.join(criterion.replace([':', ',', '='], "-"));
        let output = run(&[
            "--scene",
            &scene,
            "--step",
            "50",
            "--max-nodes",
            "1500",
            "--witness-count",
            "60",
            "--criterion",
            criterion,
            "--out",
            out.to_str().unwrap(),
            "--json",
        ]);
        assert!(output.status.success(), "{}", helpers::stderr(&output));
        let summary: serde_json::Value = serde_json::from_str(&helpers::stdout(&output)).unwrap();
        let lines =
            helpers::json_lines(&std::fs::read_to_string(out.join("metrics.jsonl")).unwrap());
        let csv = std::fs::read_to_string(out.join("metrics.csv")).unwrap();
        let mut rows = csv.lines();
        let header: Vec<&str> = rows.next().unwrap().split(',').collect();
        let column = |name: &str| header.iter().position(|c| *c == name).expect(name);
        let (chance_at, quiet_at) = (column("ruled_out_chance"), column("quiet_nodes"));
        let rows: Vec<Vec<&str>> = rows.map(|r| r.split(',').collect()).collect();
        assert_eq!(rows.len(), lines.len());

        let history: Vec<_> = lines.iter().map(stats_of).collect();
        let mut went_quiet = false;
        for (i, (line, row)) in lines.iter().zip(&rows).enumerate() {
            let e = roadmap_monitor::criteria::quiet_evidence(&history[..=i], delta, bound);
            let chance = line["ruled_out_chance"].as_f64().unwrap();
            assert_eq!(
                chance.to_bits(),
                e.ruled_out_chance.to_bits(),
                "{criterion} at {line}"
            );
            assert_eq!(line["quiet_nodes"], e.quiet_nodes, "{criterion} at {line}");
            let from_csv: f64 = row[chance_at].parse().unwrap();
            assert_eq!(from_csv.to_bits(), chance.to_bits());
            assert_eq!(row[quiet_at].parse::<u64>().unwrap(), e.quiet_nodes);
            went_quiet |= e.quiet_nodes > 0 && e.ruled_out_chance < 1.0;
        }
        assert!(went_quiet, "{criterion}: the run never went quiet");
        let last = lines.last().unwrap();
        for key in ["ruled_out_chance", "quiet_nodes"] {
            assert_eq!(summary[key], last[key], "{criterion}: the summary's {key}");
        }
    }
}
