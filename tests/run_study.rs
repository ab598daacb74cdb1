//! The `study` command, through the real binary, on a small budget.

use std::process::{Command, Output};

fn study(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_roadmap-monitor"))
        .arg("study")
        .args(args)
        .output()
        .expect("the binary runs")
}

#[test]
fn a_small_study_writes_tables_and_figures() {
    let dir = std::env::temp_dir().join(format!("roadmap-monitor-study-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let output = study(&[
        "--scene",
        "boxes-2d",
        "--runs",
        "2",
        "--steps",
        "3",
        "--max-nodes",
        "400",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let stdout = String::from_utf8(output.stdout).unwrap();
    for needle in [
        "Connection: all",
        "Table 2",
        "Table 3",
        "| Bridge-Test | GaussPRM |",
        "| BasicPRM | MAPRM |",
        "#CD NodeGen",
    ] {
        assert!(stdout.contains(needle), "{needle} missing from {stdout}");
    }
    for file in [
        "table2.md",
        "table3.md",
        "table2.csv",
        "table3.csv",
        "study.json",
        "section4.csv",
        "section4.md",
        "section4-revealing.svg",
        "section4-trapped.svg",
        "section4-witness-queries.svg",
    ] {
        assert!(dir.join(file).exists(), "{file}");
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("study.json")).unwrap()).unwrap();
    assert_eq!(json["witnesses_section5"], 125);
    assert_eq!(json["table2"]["pairs"].as_array().unwrap().len(), 10);
    for map in json["table2"]["maps"].as_array().unwrap() {
        for run in map["runs"].as_array().unwrap() {
            assert_eq!(run["nodes"], 100);
        }
    }
    for map in json["table3"]["maps"].as_array().unwrap() {
        for run in map["runs"].as_array().unwrap() {
            let nodes = run["nodes"].as_u64().unwrap();
            assert!(run["converged"] == true || nodes == 400, "{run}");
        }
    }
    // Section 4: three steps per run, two runs per method, five methods.
    let csv = std::fs::read_to_string(dir.join("section4.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 5 * 3);
    assert_eq!(json["section4"]["obprm"].as_array().unwrap().len(), 2);
}

#[test]
fn study_bad_input_exits_2() {
    for (args, needle) in [
        (vec!["--runs", "0"], "--runs"),
        (vec!["--scene", "nowhere"], "boxes-2d"),
        (vec!["--step-sizes", "basic=0"], "--step-sizes"),
        (vec!["--step-sizes", "rrt=5"], "basic, obprm"),
        (vec!["--connect", "radius:-1"], "--connect"),
        (vec!["--usable-fraction=-0.1"], "--usable-fraction"),
    ] {
        let output = study(&args);
        assert_eq!(output.status.code(), Some(2), "{args:?}");
        let stderr = String::from_utf8(output.stderr).unwrap();
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
        assert_eq!(stderr.trim_end().lines().count(), 1, "{args:?}: {stderr}");
    }
}
