//! Sweeps: shards merged equal one process run by run and figure by figure, in the run
//! files and in the database; a task killed midway and rerun redoes only its unfinished
//! runs; a missing or duplicated shard, another grid, a bad shard are refused.

use roadmap_monitor::Criterion;
use roadmap_monitor::catalogue::load_scene;
use roadmap_monitor::sampling::{Connect, Method};
use roadmap_monitor::sweep::{
    Grid, GridSpec, RecordSettings, RunRecord, Shard, Truth, collect, experiments, record_grid,
    record_run, run_shard, write_database, write_logs,
};
use std::path::{Path, PathBuf};
use std::process::Command;

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("rm-sweep-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn spec(json: &str) -> GridSpec {
    serde_json::from_str(json).expect("a grid spec")
}

fn small_grid() -> Grid {
    Grid::new(spec(
        r#"{"scenes": ["boxes-2d", "hook-2d"], "samplers": ["basic", "gauss"],
            "seeds": "1-3", "criteria": ["default", "spec3b", "node_cap:200"],
            "horizon": 300, "step": 50, "witnesses": 30}"#,
    ))
    .expect("a valid grid")
}

/// A run with what depends on where and when it ran taken out.
fn figures_only(mut run: RunRecord) -> RunRecord {
    run.shard.clear();
    run.host.clear();
    run.started_unix = 0;
    run.seconds = 0.0;
    for c in &mut run.checkpoints {
        c.seconds = 0.0;
    }
    run
}

fn bin() -> &'static str {
    env!("CARGO_BIN_EXE_roadmap-monitor")
}

/// Every row of every table, the timing columns left out.
fn tables(db: &Path) -> Vec<(String, Vec<Vec<String>>)> {
    let conn = rusqlite::Connection::open(db).expect("the database opens");
    let skip = ["time", "horizon_time", "totaltime", "date"];
    let mut out = Vec::new();
    for (table, order) in [
        ("experiments", "id"),
        ("plannerConfigs", "id"),
        ("enums", "name, value"),
        ("runs", "id"),
        ("progress", "runid, time"),
    ] {
        let columns: Vec<String> = conn
            .prepare(&format!("PRAGMA table_info({table})"))
            .unwrap()
            .query_map([], |r| r.get::<_, String>(1))
            .unwrap()
            .map(Result::unwrap)
            .filter(|c| !skip.contains(&c.as_str()))
            .collect();
        let mut statement = conn
            .prepare(&format!(
                "SELECT {} FROM {table} ORDER BY {order}",
                columns.join(",")
            ))
            .unwrap();
        let rows: Vec<Vec<String>> = statement
            .query_map([], |r| {
                (0..columns.len())
                    .map(|i| {
                        r.get::<_, rusqlite::types::Value>(i)
                            .map(|v| format!("{v:?}"))
                    })
                    .collect()
            })
            .unwrap()
            .map(Result::unwrap)
            .collect();
        out.push((format!("{table}: {}", columns.join(",")), rows));
    }
    out
}

#[test]
fn shards_merge_into_what_one_process_records() {
    let grid = small_grid();
    let (whole, parts) = (scratch("whole"), scratch("parts"));
    let summary = run_shard(&grid, Shard::WHOLE, &whole, 2, &|_| {}).unwrap();
    assert_eq!((summary.runs, summary.recorded), (12, 12));
    for i in 0..3 {
        let s = run_shard(&grid, Shard::new(i, 3).unwrap(), &parts, 1, &|_| {}).unwrap();
        assert_eq!((s.runs, s.already_done, s.recorded), (4, 0, 4));
    }
    let (a, b) = (collect(&whole).unwrap(), collect(&parts).unwrap());
    assert_eq!(a.runs.len(), 12);
    for (x, y) in a.runs.iter().zip(&b.runs) {
        assert_eq!(figures_only(x.clone()), figures_only(y.clone()));
    }
    // The files hold what the library computes in memory for each run.
    let in_memory = record_grid(&grid, 2).unwrap();
    assert_eq!(in_memory.len(), b.runs.len());
    for ((run, recording), file) in in_memory.iter().zip(&b.runs) {
        assert_eq!((run.index, run.seed), (file.run, file.seed));
        assert_eq!(recording.checkpoints.len(), file.checkpoints.len());
        for (named, verdict) in grid.criteria().iter().zip(&file.verdicts) {
            let j = recording.judge(&named.criterion);
            assert_eq!(
                (j.stop, j.at, j.converged, j.false_stop, j.nodes_over_oracle),
                (
                    verdict.stop,
                    verdict.at,
                    verdict.converged,
                    verdict.false_stop,
                    verdict.nodes_over_oracle
                ),
                "{} {}",
                file.run,
                named.label
            );
        }
    }
    // And record_run alone, as benches/verdict.rs would call it.
    let run = &b.runs[10];
    let scene = load_scene(&run.scene).unwrap();
    let settings = RecordSettings {
        step: 50,
        horizon: 300,
        witnesses: 30,
        witness_seed: grid.witness_seed(),
    };
    let method: Method = run.sampler.parse().unwrap();
    let again = record_run(&scene, method, Connect::Nearest(10), run.seed, &settings).unwrap();
    assert_eq!(again.oracle_nodes(), run.oracle_nodes);
    let never = again.judge(&Criterion::Never);
    assert_eq!(never.stop_nodes, 300);
    // A node cap of 200 stops every run at 200 nodes, and SPEC's rule on a boxes scene
    // against the exact truth.
    for r in &b.runs {
        assert_eq!(r.checkpoints[r.verdicts[2].at].nodes, 200, "{}", r.run);
        assert_eq!(r.true_connectivity.is_some(), r.scene == "boxes-2d");
    }

    let (db_a, db_b) = (whole.join("sweep.db"), parts.join("sweep.db"));
    write_database(&experiments(&a), &db_a).unwrap();
    write_database(&experiments(&b), &db_b).unwrap();
    let (ta, tb) = (tables(&db_a), tables(&db_b));
    assert_eq!(ta.len(), tb.len());
    for ((name_a, rows_a), (name_b, rows_b)) in ta.iter().zip(&tb) {
        assert_eq!(name_a, name_b);
        assert_eq!(rows_a, rows_b, "{name_a}");
    }
    // One experiment per scene, a planner per sampler x connection x criterion, the truth
    // enum's three values, a run per seed, a progress row per checkpoint.
    let counts: Vec<usize> = ta.iter().map(|(_, rows)| rows.len()).collect();
    assert_eq!(counts, [2, 2 * 3, 3, 2 * 6 * 3, 2 * 6 * 3 * 6]);
    let logs = write_logs(&experiments(&b), &parts.join("logs")).unwrap();
    assert_eq!(logs.len(), 2);
    let text = std::fs::read_to_string(&logs[1]).unwrap();
    assert!(
        text.starts_with("roadmap-monitor version ") && text.contains("\nExperiment hook-2d\n")
    );
    assert_eq!(text.matches("\n.\n").count(), 2 * 3);
    let _ = (
        std::fs::remove_dir_all(&whole),
        std::fs::remove_dir_all(&parts),
    );
}

fn run_files(dir: &Path) -> usize {
    std::fs::read_dir(dir)
        .map(|d| {
            d.filter(|e| {
                e.as_ref()
                    .is_ok_and(|e| e.file_name().to_string_lossy().starts_with("run-"))
            })
            .count()
        })
        .unwrap_or(0)
}

#[test]
fn a_killed_task_rerun_redoes_only_its_unfinished_runs() {
    let out = scratch("killed");
    let args = [
        "sweep",
        "run",
        "--scenes",
        "hook-2d",
        "--samplers",
        "basic,gauss,bridge,obprm",
        "--seeds",
        "1-5",
        "--horizon",
        "600",
        "--witnesses",
        "40",
        "--criterion",
        "default",
        "--criterion",
        "spec3b",
        "--threads",
        "1",
        "--out",
    ];
    let mut child = Command::new(bin())
        .args(args)
        .arg(&out)
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let shard_dir = out.join("shard-0-of-1");
    while run_files(&shard_dir) < 2 {
        assert!(
            child.try_wait().unwrap().is_none(),
            "finished before the kill"
        );
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let before = run_files(&shard_dir);
    assert!(
        (2..20).contains(&before),
        "{before} runs finished before the kill"
    );
    let rerun = Command::new(bin()).args(args).arg(&out).output().unwrap();
    assert!(rerun.status.success(), "{rerun:?}");
    let summary: serde_json::Value = serde_json::from_slice(&rerun.stdout).unwrap();
    assert_eq!(summary["runs"], 20);
    assert_eq!(summary["already_done"], before);
    assert_eq!(summary["recorded"], 20 - before);
    // No temporary file is left and no run is missing or twice; the runs equal a clean
    // recording of the same grid.
    let names: Vec<String> = std::fs::read_dir(&shard_dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(names.len(), 20, "{names:?}");
    let merged = collect(&out).unwrap();
    let clean = scratch("clean");
    let status = Command::new(bin())
        .args(args)
        .arg(&clean)
        .stdout(std::process::Stdio::null())
        .status()
        .unwrap();
    assert!(status.success());
    let again = collect(&clean).unwrap();
    for (x, y) in merged.runs.into_iter().zip(again.runs) {
        assert_eq!(figures_only(x), figures_only(y));
    }
    let _ = (
        std::fs::remove_dir_all(&out),
        std::fs::remove_dir_all(&clean),
    );
}

fn merge(dir: &Path) -> std::process::Output {
    Command::new(bin())
        .args(["sweep", "merge"])
        .arg(dir)
        .arg("--db")
        .arg(dir.join("sweep.db"))
        .output()
        .unwrap()
}

fn one_line_refusal(output: &std::process::Output) -> String {
    assert_eq!(output.status.code(), Some(2), "{output:?}");
    let err = String::from_utf8_lossy(&output.stderr).into_owned();
    assert_eq!(err.lines().count(), 1, "{err}");
    err
}

#[test]
fn a_missing_or_duplicated_shard_is_refused_by_name() {
    let grid = Grid::new(spec(
        r#"{"scenes": ["boxes-2d"], "samplers": ["basic", "gauss"], "seeds": "1-3",
            "horizon": 150, "witnesses": 20}"#,
    ))
    .unwrap();
    let dir = scratch("refused");
    for i in [0, 2] {
        run_shard(&grid, Shard::new(i, 3).unwrap(), &dir, 1, &|_| {}).unwrap();
    }
    let err = one_line_refusal(&merge(&dir));
    assert!(
        err.contains("shard 1/3 is missing: 2 of its 2 runs"),
        "{err}"
    );
    assert!(!dir.join("sweep.db").exists());
    run_shard(&grid, Shard::new(1, 3).unwrap(), &dir, 1, &|_| {}).unwrap();
    assert!(merge(&dir).status.success());
    // The same grid as one shard into the same directory: every run twice.
    run_shard(&grid, Shard::WHOLE, &dir, 1, &|_| {}).unwrap();
    std::fs::remove_file(dir.join("sweep.db")).unwrap();
    let err = one_line_refusal(&merge(&dir));
    assert!(
        err.contains("run 0 (boxes-2d basic knn:10 seed 1) is in "),
        "{err}"
    );
    assert!(err.contains("shard written twice"), "{err}");
    assert!(!dir.join("sweep.db").exists());
    // A file planted in the wrong shard is named with its path.
    std::fs::remove_dir_all(dir.join("shard-0-of-1")).unwrap();
    std::fs::copy(
        dir.join("shard-1-of-3/run-000001.json"),
        dir.join("shard-1-of-3/run-000004.json"),
    )
    .unwrap();
    let err = one_line_refusal(&merge(&dir));
    assert!(
        err.contains("shard-1-of-3/run-000004.json: holds run 1"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_input_is_refused_with_one_line() {
    let dir = scratch("bad");
    let run = |extra: &[&str], envs: &[(&str, &str)]| {
        let mut cmd = Command::new(bin());
        cmd.args(["sweep", "run", "--out"]).arg(&dir).args(extra);
        cmd.env_remove("SLURM_ARRAY_TASK_ID");
        for (k, v) in envs {
            cmd.env(k, v);
        }
        cmd.output().unwrap()
    };
    let base = [
        "--scenes",
        "boxes-2d",
        "--samplers",
        "basic",
        "--seeds",
        "1-2",
        "--horizon",
        "100",
        "--witnesses",
        "10",
    ];
    fn with<'a>(base: &[&'a str], more: &[&'a str]) -> Vec<&'a str> {
        [base, more].concat()
    }
    let err = one_line_refusal(&run(&with(&base, &["--shard", "2/2"]), &[]));
    assert!(err.contains("shard 2/2"), "{err}");
    let err = one_line_refusal(&run(&with(&base, &["--criterion", "fastest"]), &[]));
    assert!(err.contains("criteria"), "{err}");
    let err = one_line_refusal(&run(&["--scenes", "boxes-2d", "--seeds", "3-1"], &[]));
    assert!(err.contains("seeds"), "{err}");
    let err = one_line_refusal(&run(&with(&base, &[]), &[("SLURM_ARRAY_TASK_ID", "5")]));
    assert!(err.contains("SLURM_ARRAY_TASK_COUNT"), "{err}");
    // Inside an array task the shard comes from Slurm's variables.
    let ok = run(
        &with(&base, &[]),
        &[
            ("SLURM_ARRAY_TASK_ID", "4"),
            ("SLURM_ARRAY_TASK_COUNT", "2"),
            ("SLURM_ARRAY_TASK_MIN", "3"),
        ],
    );
    assert!(ok.status.success(), "{ok:?}");
    assert!(dir.join("shard-1-of-2/run-000001.json").exists());
    // Another grid into the same directory.
    let err = one_line_refusal(&run(&with(&base, &["--step", "25"]), &[]));
    assert!(err.contains("grid.json: holds another grid"), "{err}");
    // A grid file with a bad field: its path, line and field.
    let file = dir.join("bad-grid.json");
    std::fs::write(&file, "{\"scenes\": [\"boxes-2d\"],\n \"seeds\": 3}\n").unwrap();
    let err = one_line_refusal(
        &Command::new(bin())
            .args(["sweep", "run", "--grid"])
            .arg(&file)
            .arg("--out")
            .arg(dir.join("other"))
            .output()
            .unwrap(),
    );
    assert!(
        err.contains("bad-grid.json") && err.contains("line 2") && err.contains("seeds"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_sharded_study_merges_into_the_tables_of_one_process() {
    let dir = scratch("study");
    // The study's options, the same for the whole, the shards and the merge.
    const STUDY: [&str; 15] = [
        "study",
        "--scene",
        "boxes-2d",
        "--runs",
        "3",
        "--steps",
        "3",
        "--table2-nodes",
        "40",
        "--max-nodes",
        "300",
        "--witness-count",
        "30",
        "--witnesses-per-method",
        "6",
    ];
    let study = |extra: &[&str]| {
        let out = Command::new(bin())
            .args(STUDY)
            .args(extra)
            .env_remove("SLURM_ARRAY_TASK_ID")
            .output()
            .unwrap();
        assert!(out.status.success(), "{out:?}");
        out
    };
    let parts = dir.join("parts");
    let (whole, merged) = (dir.join("whole"), dir.join("merged"));
    study(&["--out", whole.to_str().unwrap()]);
    for shard in ["0/2", "1/2"] {
        let out = study(&["--shard", shard, "--parts", parts.to_str().unwrap()]);
        let line: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        let seeds = if shard == "0/2" {
            [1, 3].as_slice()
        } else {
            &[2]
        };
        assert_eq!(line["seeds"], serde_json::json!(seeds));
    }
    study(&[
        "--merge",
        "--parts",
        parts.to_str().unwrap(),
        "--out",
        merged.to_str().unwrap(),
    ]);
    for file in [
        "table2.md",
        "table3.md",
        "table2.csv",
        "table3.csv",
        "section4.csv",
        "section4.md",
    ] {
        let a = std::fs::read_to_string(whole.join(file)).unwrap();
        let b = std::fs::read_to_string(merged.join(file)).unwrap();
        assert!(!a.is_empty());
        assert_eq!(a, b, "{file}");
    }
    let json = |d: &Path| {
        let mut v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("study.json")).unwrap()).unwrap();
        v.as_object_mut().unwrap().remove("seconds");
        v
    };
    assert_eq!(json(&whole), json(&merged));
    // A part missing, or one of another study, is refused by name.
    std::fs::remove_file(parts.join("study-part-1-of-2.json")).unwrap();
    let out = Command::new(bin())
        .args(STUDY)
        .args(["--json", "--merge", "--parts"])
        .arg(&parts)
        .output()
        .unwrap();
    let err = one_line_refusal(&out);
    assert!(err.contains("basic seed 2 is in no part"), "{err}");
    let out = Command::new(bin())
        .args([
            "study", "--scene", "boxes-2d", "--runs", "3", "--steps", "4",
        ])
        .args(["--json", "--merge", "--parts"])
        .arg(&parts)
        .output()
        .unwrap();
    let err = one_line_refusal(&out);
    assert!(err.contains("a part of another study"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The connectivity of witnesses by the room of the bar's centre in `cage-2d`, computed
/// here on its own: pairs within a room over all pairs.
fn cage_connectivity(witnesses: &[Vec<f64>]) -> f64 {
    let left = witnesses.iter().filter(|w| w[0] <= 2.0).count() as f64;
    let right = witnesses.len() as f64 - left;
    let pairs = |k: f64| k * (k - 1.0).max(0.0) / 2.0;
    (pairs(left) + pairs(right)) / pairs(witnesses.len() as f64)
}

#[test]
fn a_sweep_over_cage_2d_judges_its_stops_against_the_truth_by_construction() {
    let cage = format!("{}/benches/scenes/cage-2d.json", env!("CARGO_MANIFEST_DIR"));
    let grid = Grid::new(GridSpec {
        scenes: vec![cage.clone()],
        samplers: vec!["basic".into(), "gauss".into()],
        seeds: "1-2".into(),
        criteria: vec!["node_cap:10".into(), "node_cap:200".into(), "none".into()],
        horizon: 200,
        step: 10,
        witnesses: 40,
        ..spec(r#"{"scenes": [], "seeds": ""}"#)
    })
    .unwrap();
    let dir = scratch("cage");
    run_shard(&grid, Shard::WHOLE, &dir, 2, &|_| {}).unwrap();
    let collected = collect(&dir).unwrap();
    let scene = load_scene(&cage).unwrap();
    let witnesses = roadmap_monitor::sampling::sample_nodes(
        &*scene.space,
        Method::Basic,
        &roadmap_monitor::sweep::sweep_sampler_settings(&scene),
        40,
        grid.witness_seed(),
    )
    .unwrap();
    let truth = cage_connectivity(&witnesses);
    assert!(
        truth > 0.2 && truth < 0.8,
        "witnesses in both rooms: {truth}"
    );
    for run in &collected.runs {
        assert_eq!(run.truth, "by_construction");
        assert_eq!(run.true_connectivity, Some(truth));
        for verdict in &run.verdicts {
            let at = &run.checkpoints[verdict.at];
            // Against the truth, not the run's future: short of it by more than 0.05.
            let short = verdict.stop.is_some() && truth - at.connectivity > 0.05;
            assert_eq!(verdict.false_stop, short, "{} {:?}", run.sampler, verdict);
        }
    }
    // The bar cannot pass the door: no roadmap joins the rooms, so no checkpoint is above
    // the truth (a roadmap that did would be a wrong local planner, not a wrong truth).
    assert!(
        collected.runs.iter().all(|r| r
            .checkpoints
            .iter()
            .all(|c| c.connectivity <= truth + 1e-12)),
        "a roadmap joined the two rooms"
    );
    // The database names the truth in its enum.
    let db = dir.join("sweep.db");
    write_database(&experiments(&collected), &db).unwrap();
    let conn = rusqlite::Connection::open(&db).unwrap();
    let value: i64 = conn
        .query_row(
            "SELECT value FROM enums WHERE name = 'truth' AND description = 'by_construction'",
            [],
            |row| row.get(0),
        )
        .unwrap();
    let by_construction: i64 = conn
        .query_row(
            "SELECT COUNT(*) FROM runs WHERE truth = ?1",
            [value],
            |row| row.get(0),
        )
        .unwrap();
    assert_eq!(by_construction, 4 * 3);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_stop_short_of_the_truth_by_construction_is_false_though_the_run_stays_quiet() {
    let cage = format!("{}/benches/scenes/cage-2d.json", env!("CARGO_MANIFEST_DIR"));
    let scene = load_scene(&cage).unwrap();
    let settings = RecordSettings {
        step: 10,
        horizon: 100,
        witnesses: 40,
        witness_seed: 7,
    };
    let mut run = record_run(&scene, Method::Basic, Connect::Nearest(10), 1, &settings).unwrap();
    let Truth::ByConstruction { connectivity } = run.truth else {
        panic!("cage-2d's truth is by construction: {:?}", run.truth);
    };
    let rule = Criterion::node_cap(10);
    // Two open rooms: the first checkpoint already connects what can be connected.
    assert!(!run.judge(&rule).false_stop);
    let stop = run.checkpoints[0].report.figures.connectivity;
    assert!(
        (stop - connectivity).abs() <= 0.05,
        "{stop} against {connectivity}"
    );
    // Were the truth higher, the same quiet run would have stopped falsely: the verdict is
    // judged against the truth, where the run's future sees nothing wrong.
    run.truth = Truth::ByConstruction {
        connectivity: stop + 0.1,
    };
    assert!(run.judge(&rule).false_stop);
    run.truth = Truth::Future;
    assert!(!run.judge(&rule).false_stop);
}

#[test]
fn an_edited_cage_is_another_scene_whose_truth_is_the_future() {
    let cage = format!("{}/benches/scenes/cage-2d.json", env!("CARGO_MANIFEST_DIR"));
    let mut value: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&cage).unwrap()).unwrap();
    // The door widened past the bar's width: the rooms are one piece now.
    value["obstacles"][5]["lower"][1] = serde_json::json!(1.9);
    let dir = scratch("edited-cage");
    std::fs::create_dir_all(&dir).unwrap();
    let edited = dir.join("wide-door.json");
    std::fs::write(&edited, value.to_string()).unwrap();
    let settings = RecordSettings {
        step: 50,
        horizon: 100,
        witnesses: 20,
        witness_seed: 7,
    };
    let scene = load_scene(edited.to_str().unwrap()).unwrap();
    let run = record_run(&scene, Method::Basic, Connect::Nearest(10), 1, &settings).unwrap();
    assert_eq!(run.truth, Truth::Future);
    let scene = load_scene(&cage).unwrap();
    let run = record_run(&scene, Method::Basic, Connect::Nearest(10), 1, &settings).unwrap();
    assert_eq!(run.truth.name(), "by_construction");
    let _ = std::fs::remove_dir_all(&dir);
}
