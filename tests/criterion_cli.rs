//! `--criterion` and the docs/metrics.md §3b flags on the commands that take a criterion, through
//! the real binary.

mod helpers;

use helpers::{assert_bad_input, binary, json_lines, stdout};

use std::process::Output;

/// Refused with exit status 2 and one line on standard error that names `flag`.
#[track_caller]
fn refused(out: &Output, flag: &str) {
    assert_bad_input(out, &[flag]);
}

const RUN: [&str; 7] = [
    "run",
    "--scene",
    "hook-2d",
    "--witness-count",
    "50",
    "--max-nodes",
    "600",
];

fn run_with(extra: &[&str]) -> Output {
    let mut args = RUN.to_vec();
    args.extend_from_slice(extra);
    args.push("--json");
    binary(&args)
}

#[test]
fn the_default_is_confident_and_the_spec_flags_select_spec3b() {
    let out = run_with(&[]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary = &json_lines(&stdout(&out))[0];
    assert_eq!(summary["stopped_by"], "confident", "{summary}");
    assert_eq!(summary["converged"], true);

    for extra in [
        &["--window", "3"][..],
        &["--eps", "0.01"],
        &["--criterion", "spec3b"],
    ] {
        let out = run_with(extra);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let summary = &json_lines(&stdout(&out))[0];
        assert_eq!(summary["stopped_by"], "spec3b", "{extra:?}: {summary}");
    }
    let out = run_with(&["--criterion", "spec3b:window=5", "--eps", "0.02"]);
    assert!(out.status.success());
    // Five quiet checkpoints need at least six.
    assert!(
        json_lines(&stdout(&out))[0]["checkpoints"]
            .as_u64()
            .unwrap()
            >= 6
    );
}

#[test]
fn none_runs_to_the_node_budget() {
    let out = run_with(&["--criterion", "none", "--step", "100"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let summary = &json_lines(&stdout(&out))[0];
    assert_eq!(summary["nodes"], 600, "{summary}");
    assert_eq!(summary["stop"], "max-nodes");
    assert_eq!(summary["converged"], false);
    assert!(summary["stopped_by"].is_null());
}

#[test]
fn bad_criteria_are_refused_naming_the_flag() {
    refused(&run_with(&["--criterion", "fastest"]), "--criterion");
    refused(
        &run_with(&["--criterion", "confident:delta=1.5"]),
        "--criterion",
    );
    refused(
        &run_with(&["--criterion", "confident:bound=0"]),
        "--criterion",
    );
    refused(
        &run_with(&["--criterion", "confident:speed=3"]),
        "--criterion",
    );
    refused(
        &run_with(&["--criterion", "spec3b:window=0"]),
        "--criterion",
    );
    refused(
        &run_with(&["--criterion", "confident", "--window", "3"]),
        "--window",
    );
    refused(&run_with(&["--eps", "-1"]), "--window/--eps/--rho");
    refused(
        &binary(&[
            "sidecar",
            "--scene",
            "boxes-2d",
            "--service",
            "criterion-cli-bad",
            "--criterion",
            "confident:delta=0",
        ]),
        "--criterion",
    );
    refused(
        &binary(&["study", "--scene", "boxes-2d", "--criterion", "nope"]),
        "--criterion",
    );
}

#[test]
fn replay_takes_the_criterion_as_one_rule() {
    let dir =
        std::env::temp_dir().join(format!("roadmap-monitor-criterion-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let events = dir.join("events.jsonl");
    let mut text = String::new();
    for i in 0..40u64 {
        let x = 0.05 + 0.9 * (i as f64 / 40.0);
        text.push_str(&format!(
            "{{\"op\": \"node\", \"id\": {i}, \"q\": [{x}, 0.05]}}\n"
        ));
        if i > 0 {
            text.push_str(&format!(
                "{{\"op\": \"edge\", \"a\": {}, \"b\": {i}}}\n",
                i - 1
            ));
        }
        if i % 5 == 4 {
            text.push_str("{\"op\": \"checkpoint\"}\n");
        }
    }
    std::fs::write(&events, text).unwrap();
    let scene = dir.join("scene.json");
    std::fs::write(
        &scene,
        r#"{"type": "boxes", "lower": [0, 0], "upper": [1, 1], "obstacles": []}"#,
    )
    .unwrap();
    let witnesses = dir.join("witnesses.json");
    std::fs::write(
        &witnesses,
        r#"{"witnesses": [[0.5, 0.05], [0.9, 0.05], [0.1, 0.05]]}"#,
    )
    .unwrap();
    let replay = |extra: &[&str]| {
        let mut args = vec![
            "replay",
            "--scene",
            scene.to_str().unwrap(),
            "--events",
            events.to_str().unwrap(),
            "--witnesses",
            witnesses.to_str().unwrap(),
            "--json",
        ];
        args.extend_from_slice(extra);
        binary(&args)
    };
    let none = replay(&["--criterion", "none"]);
    assert!(
        none.status.success(),
        "{}",
        String::from_utf8_lossy(&none.stderr)
    );
    let lines = json_lines(&stdout(&none));
    assert_eq!(lines.len(), 8);
    assert!(lines.iter().all(|l| l["converged"] == false));
    let spec = replay(&["--window", "2"]);
    let lines = json_lines(&stdout(&spec));
    assert!(
        lines.iter().any(|l| l["stopped_by"] == "spec3b"),
        "{lines:?}"
    );
    refused(&replay(&["--criterion", "bogus"]), "--criterion");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn confidence_sets_the_intervals_level() {
    let wide = &json_lines(&stdout(&run_with(&[
        "--criterion",
        "none",
        "--confidence",
        "0.99",
    ])))[0];
    let narrow = &json_lines(&stdout(&run_with(&[
        "--criterion",
        "none",
        "--confidence",
        "0.5",
    ])))[0];
    assert_eq!(wide["coverage"], narrow["coverage"]);
    let width = |s: &serde_json::Value, f: &str| {
        s[format!("{f}_high")].as_f64().unwrap() - s[format!("{f}_low")].as_f64().unwrap()
    };
    assert!(
        width(wide, "connectivity") > width(narrow, "connectivity"),
        "{wide} {narrow}"
    );
    assert!(width(wide, "coverage") >= width(narrow, "coverage"));
    for bad in ["1.5", "0", "-0.2", "nan"] {
        refused(&run_with(&["--confidence", bad]), "--confidence");
    }
    refused(
        &binary(&[
            "eval",
            "--scene",
            "boxes-2d",
            "--roadmap",
            "none.json",
            "--confidence",
            "1",
        ]),
        "--confidence",
    );
}
