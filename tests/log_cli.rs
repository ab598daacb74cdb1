//! The `replay`, `convert` and `criteria` commands on JSON lines and binary logs.

mod helpers;

use helpers::{TempDir, binary, stderr, stdout};

use std::path::Path;

/// A 2-D run in boxes-2d's bounds with 30 witnesses, as JSON lines.
fn write_run(dir: &TempDir) -> (String, String) {
    let mut text = String::new();
    let mut state = 12345u64;
    let mut next = || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    for i in 0..300u64 {
        text += &format!(
            "{{\"op\": \"node\", \"id\": {}, \"q\": [{}, {}]}}\n",
            i * 3 + 1,
            next(),
            next()
        );
        if i > 0 {
            let j = (next() * i as f64) as u64;
            text += &format!(
                "{{\"op\": \"edge\", \"a\": {}, \"b\": {}}}\n",
                i * 3 + 1,
                j * 3 + 1
            );
        }
        if i % 25 == 24 {
            text += "{\"op\": \"checkpoint\"}\n";
        }
    }
    let witnesses: Vec<String> = (0..30)
        .map(|_| format!("[{}, {}]", next(), next()))
        .collect();
    let events = dir.path("run.jsonl");
    let w = dir.path("w.json");
    std::fs::write(&events, text).unwrap();
    std::fs::write(&w, format!("{{\"witnesses\": [{}]}}", witnesses.join(", "))).unwrap();
    (events, w)
}

#[test]
fn binary_log_replays_like_its_jsonl_and_converts_back_exactly() {
    let dir = TempDir::new("convert");
    let (jsonl, w) = write_run(&dir);
    let rmlog = dir.path("run.rmlog");
    let settings = [
        "--scene",
        "boxes-2d",
        "--witnesses",
        &w,
        "--usable-fraction",
        "0.1",
    ];
    let mut args = vec!["convert", "--events", &jsonl, "--out", &rmlog];
    args.extend(settings);
    let o = binary(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::read(&rmlog).unwrap().starts_with(b"\x89RMLOG"));

    // The binary log carries the settings: no option needed.
    let from_binary = binary(&["replay", "--events", &rmlog, "--json"]);
    assert!(from_binary.status.success(), "{}", stderr(&from_binary));
    let mut args = vec!["replay", "--events", &jsonl, "--json"];
    args.extend(settings);
    let from_jsonl = binary(&args);
    assert!(from_jsonl.status.success(), "{}", stderr(&from_jsonl));
    assert_eq!(stdout(&from_binary), stdout(&from_jsonl));
    assert_eq!(stdout(&from_binary).lines().count(), 12);

    // An option overrides the header.
    let overridden = binary(&[
        "replay",
        "--events",
        &rmlog,
        "--json",
        "--usable-fraction",
        "0.5",
    ]);
    let mut args = vec![
        "replay", "--events", &jsonl, "--json", "--scene", "boxes-2d",
    ];
    args.extend(["--witnesses", &w, "--usable-fraction", "0.5"]);
    assert_eq!(stdout(&overridden), stdout(&binary(&args)));

    let back = dir.path("back.jsonl");
    let o = binary(&["convert", "--events", &rmlog, "--out", &back, "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let parse = |p: &str| -> Vec<serde_json::Value> {
        std::fs::read_to_string(p)
            .unwrap()
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect()
    };
    assert_eq!(parse(&back), parse(&jsonl));
}

#[test]
fn bad_logs_exit_2_naming_file_and_offset() {
    let dir = TempDir::new("bad");
    let (jsonl, w) = write_run(&dir);
    let rmlog = dir.path("run.rmlog");
    binary(&[
        "convert",
        "--events",
        &jsonl,
        "--out",
        &rmlog,
        "--scene",
        "boxes-2d",
        "--witnesses",
        &w,
    ]);
    let bytes = std::fs::read(&rmlog).unwrap();

    let cut = dir.path("cut.rmlog");
    std::fs::write(&cut, &bytes[..bytes.len() - 5]).unwrap();
    let o = binary(&["replay", "--events", &cut, "--json"]);
    assert_eq!(o.status.code(), Some(2));
    let message = stderr(&o);
    assert!(
        message.contains("cut.rmlog") && message.contains("byte "),
        "{message}"
    );
    assert_eq!(message.lines().count(), 1);
    // The checkpoints before the cut stand.
    assert!(stdout(&o).lines().count() >= 11);

    let flipped = dir.path("flipped.rmlog");
    let mut bad = bytes.clone();
    let at = bad.len() / 2;
    bad[at] ^= 0x40;
    std::fs::write(&flipped, &bad).unwrap();
    let o = binary(&["criteria", "--events", &flipped]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("flipped.rmlog: byte "),
        "{}",
        stderr(&o)
    );

    let garbage = dir.path("garbage.rmlog");
    std::fs::write(&garbage, b"\x89RMLOG\r\n\x07\x00\x00\x00").unwrap();
    let o = binary(&["replay", "--events", &garbage]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("byte 8"), "{}", stderr(&o));

    let bad_line = dir.path("bad.jsonl");
    std::fs::write(
        &bad_line,
        "{\"op\": \"checkpoint\"}\n{\"op\": \"edge\", \"a\": 1}\n",
    )
    .unwrap();
    let o = binary(&[
        "convert",
        "--events",
        &bad_line,
        "--out",
        &dir.path("x.rmlog"),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("bad.jsonl: line 2"), "{}", stderr(&o));

    let o = binary(&["replay", "--events", &jsonl]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--scene"), "{}", stderr(&o));
}

#[test]
fn criteria_tries_a_grid_on_one_run() {
    let dir = TempDir::new("criteria");
    let (jsonl, w) = write_run(&dir);
    let csv = dir.path("grid.csv");
    let o = binary(&[
        "criteria",
        "--events",
        &jsonl,
        "--scene",
        "boxes-2d",
        "--witnesses",
        &w,
        "--grid",
        "window=2,3,4;eps=0.005,0.01,0.02;rho=0.02,0.05,0.1",
        "--format",
        "csv",
        "--out",
        &csv,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let table = std::fs::read_to_string(&csv).unwrap();
    let rows: Vec<&str> = table.lines().collect();
    assert_eq!(rows.len(), 28);
    assert!(rows[0].starts_with("rule,stopped,converged,stop_checkpoint,stop_nodes"));
    assert!(rows[1].starts_with("window=2 eps=0.005 rho=0.02,"));

    // The same rules in JSON, checked against a replay with each rule as the criterion.
    let o = binary(&[
        "criteria",
        "--events",
        &jsonl,
        "--scene",
        "boxes-2d",
        "--witnesses",
        &w,
        "--grid",
        "window=2,4;eps=0.01;rho=0.1",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let outcomes: Vec<serde_json::Value> = stdout(&o)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(outcomes.len(), 2);
    for (outcome, window) in outcomes.iter().zip(["2", "4"]) {
        let o = binary(&[
            "replay",
            "--events",
            &jsonl,
            "--scene",
            "boxes-2d",
            "--witnesses",
            &w,
            "--window",
            window,
            "--eps",
            "0.01",
            "--rho",
            "0.1",
            "--json",
        ]);
        let reports: Vec<serde_json::Value> = stdout(&o)
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        let first = reports.iter().find(|r| r["converged"] == true);
        match first {
            Some(r) => {
                assert_eq!(outcome["stop_checkpoint"], r["checkpoint"]);
                assert_eq!(outcome["stop_nodes"], r["nodes"]);
                assert_eq!(outcome["stop_coverage"], r["coverage"]);
                assert_eq!(outcome["stop_connectivity"], r["connectivity"]);
            }
            None => assert_eq!(outcome["stopped"], false),
        }
        let last = reports.last().unwrap();
        assert_eq!(outcome["end_nodes"], last["nodes"]);
        assert_eq!(outcome["end_coverage"], last["coverage"]);
    }

    let o = binary(&[
        "criteria", "--events", &jsonl, "--scene", "boxes-2d", "--grid", "window=2",
    ]);
    assert!(o.status.success());
    assert!(
        stdout(&o).starts_with("| rule | stopped |"),
        "{}",
        stdout(&o)
    );
}

#[test]
fn convert_without_scene_takes_the_dimension_from_the_first_node() {
    let dir = TempDir::new("noscene");
    let events = dir.path("e.jsonl");
    std::fs::write(
        &events,
        "{\"op\": \"checkpoint\"}\n{\"op\": \"node\", \"id\": 0, \"q\": [0.1, 0.2, 0.3]}\n",
    )
    .unwrap();
    let out = dir.path("e.rmlog");
    let o = binary(&["convert", "--events", &events, "--out", &out]);
    assert!(o.status.success(), "{}", stderr(&o));
    let log = roadmap_monitor::log::LogReader::open(Path::new(&out)).unwrap();
    assert_eq!(log.header().config.dimension(), 3);
    assert!(log.header().scene.is_none());
    assert_eq!(log.read_all().events.len(), 2);
}
