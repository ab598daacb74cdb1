//! A merged sweep in OMPL's benchmark terms: one experiment per scene, one planner
//! configuration per sampler x connection x criterion, one run per seed with its
//! properties, and its progress at every checkpoint. Written as OMPL's benchmark log files
//! (which `ompl_benchmark_statistics` reads) and, with feature `sqlite`, straight into the
//! SQLite database that script makes, row for row the same.

use super::store::{Collected, RunRecord, SweepError, VerdictRow};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A value of a run or progress property; a non-finite real is `Null` (the script stores
/// `nan` and `inf` as NULL).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value {
    /// An `INTEGER`, `BOOLEAN` or `ENUM`.
    Int(i64),
    /// A `REAL`.
    Real(f64),
    /// No value.
    Null,
}

impl Value {
    fn real(x: f64) -> Self {
        if x.is_finite() {
            Value::Real(x)
        } else {
            Value::Null
        }
    }

    fn int(x: u64) -> Self {
        Value::Int(i64::try_from(x).unwrap_or(i64::MAX))
    }

    fn boolean(b: bool) -> Self {
        Value::Int(b as i64)
    }

    /// As the log file writes it (empty for `Null`, the shortest exact text for a real).
    fn log_text(&self) -> String {
        match self {
            Value::Int(i) => i.to_string(),
            Value::Real(x) => format!("{x:?}"),
            Value::Null => String::new(),
        }
    }
}

/// A property: its column name and OMPL type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Property {
    /// The column name.
    pub name: &'static str,
    /// `INTEGER`, `REAL`, `BOOLEAN` or `ENUM`.
    pub kind: &'static str,
}

const fn p(name: &'static str, kind: &'static str) -> Property {
    Property { name, kind }
}

/// The run properties, in the order of the log and the `runs` table. `time` is the
/// seconds to the stop and `solved` a stop that was not false (the two columns OMPL's
/// views and Planner Arena rank planners by); `stop_*` are at the checkpoint the
/// criterion stopped at (the last when it never held), the rest at the horizon.
pub const RUN_PROPERTIES: &[Property] = &[
    p("seed", "INTEGER"),
    p("time", "REAL"),
    p("solved", "BOOLEAN"),
    p("horizon_time", "REAL"),
    p("stopped", "BOOLEAN"),
    p("converged", "BOOLEAN"),
    p("false_stop", "BOOLEAN"),
    p("truth", "ENUM"),
    p("true_connectivity", "REAL"),
    p("stop_checkpoint", "INTEGER"),
    p("stop_nodes", "INTEGER"),
    p("stop_edges", "INTEGER"),
    p("stop_oracle_calls", "INTEGER"),
    p("stop_validity_checks", "INTEGER"),
    p("stop_local_planner_calls", "INTEGER"),
    p("stop_coverage", "REAL"),
    p("stop_coverage_low", "REAL"),
    p("stop_coverage_high", "REAL"),
    p("stop_connectivity", "REAL"),
    p("stop_connectivity_low", "REAL"),
    p("stop_connectivity_high", "REAL"),
    p("nodes", "INTEGER"),
    p("edges", "INTEGER"),
    p("oracle_calls", "INTEGER"),
    p("validity_checks", "INTEGER"),
    p("local_planner_calls", "INTEGER"),
    p("coverage", "REAL"),
    p("coverage_low", "REAL"),
    p("coverage_high", "REAL"),
    p("connectivity", "REAL"),
    p("connectivity_low", "REAL"),
    p("connectivity_high", "REAL"),
    p("oracle_nodes", "INTEGER"),
    p("nodes_over_oracle", "REAL"),
];

/// The progress properties, one row per checkpoint; `time` is seconds since the run
/// started (OMPL's progress key).
pub const PROGRESS_PROPERTIES: &[Property] = &[
    p("time", "REAL"),
    p("nodes", "INTEGER"),
    p("edges", "INTEGER"),
    p("coverage", "REAL"),
    p("connectivity", "REAL"),
    p("components", "INTEGER"),
    p("usable_components", "INTEGER"),
    p("revealing", "INTEGER"),
    p("trapped", "INTEGER"),
    p("oracle_calls", "INTEGER"),
];

/// The enums: the `truth` of a run (its value is the description's index).
pub const ENUMS: &[(&str, &[&str])] = &[("truth", &["exact", "future", "by_construction"])];

/// One planner configuration of an experiment with its runs.
#[derive(Clone, Debug, PartialEq)]
pub struct PlannerRuns {
    /// `sampler connection criterion`.
    pub name: String,
    /// Its common properties (`key = value`).
    pub settings: Vec<(String, String)>,
    /// One row of [`RUN_PROPERTIES`] per seed.
    pub runs: Vec<Vec<Value>>,
    /// Per run, one row of [`PROGRESS_PROPERTIES`] per checkpoint.
    pub progress: Vec<Vec<Vec<Value>>>,
}

impl PlannerRuns {
    /// The `settings` column OMPL's script stores: each common-property line, its line
    /// break kept, followed by `;`.
    pub fn settings_text(&self) -> String {
        self.settings
            .iter()
            .map(|(k, v)| format!("{k} = {v}\n;"))
            .collect()
    }
}

/// One experiment: a scene.
#[derive(Clone, Debug, PartialEq)]
pub struct Experiment {
    /// The scene's name (white space as `_`: the log's name is one word).
    pub name: String,
    /// Seconds of all its runs.
    pub total_seconds: f64,
    /// Runs per planner (the seeds).
    pub run_count: u64,
    /// `roadmap-monitor <version>`.
    pub version: String,
    /// The hosts that ran it, sorted, joined by `,`.
    pub host: String,
    /// When its first run started (UTC, `YYYY-MM-DD HH:MM:SS`).
    pub date: String,
    /// The witness seed.
    pub seed: String,
    /// The grid, as JSON.
    pub setup: String,
    /// Its planner configurations.
    pub planners: Vec<PlannerRuns>,
}

fn one_word(text: &str) -> String {
    text.split_whitespace().collect::<Vec<_>>().join("_")
}

/// `YYYY-MM-DD HH:MM:SS` of a Unix time (UTC; the civil calendar from days).
fn utc_date(unix: u64) -> String {
    let days = (unix / 86_400) as i64;
    let secs = unix % 86_400;
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02} {:02}:{:02}:{:02}",
        secs / 3600,
        secs / 60 % 60,
        secs % 60
    )
}

fn run_row(record: &RunRecord, verdict: &VerdictRow) -> Vec<Value> {
    let at = &record.checkpoints[verdict.at.min(record.checkpoints.len() - 1)];
    let end = record.checkpoints.last().expect("a run has checkpoints");
    let truth = ENUMS[0]
        .1
        .iter()
        .position(|t| *t == record.truth)
        .unwrap_or(1);
    let mut row = vec![
        Value::int(record.seed),
        Value::real(at.seconds),
        Value::boolean(verdict.stop.is_some() && !verdict.false_stop),
        Value::real(end.seconds),
        Value::boolean(verdict.stop.is_some()),
        Value::boolean(verdict.converged),
        Value::boolean(verdict.false_stop),
        Value::Int(truth as i64),
        record.true_connectivity.map_or(Value::Null, Value::real),
        verdict
            .stop
            .map_or(Value::Null, |s| Value::int(s as u64 + 1)),
    ];
    for c in [at, end] {
        row.extend([
            Value::int(c.nodes),
            Value::int(c.edges),
            Value::int(c.oracle_calls),
            Value::int(c.validity_checks),
            Value::int(c.local_planner_calls),
            Value::real(c.coverage),
            Value::real(c.coverage_low),
            Value::real(c.coverage_high),
            Value::real(c.connectivity),
            Value::real(c.connectivity_low),
            Value::real(c.connectivity_high),
        ]);
    }
    row.extend([
        Value::int(record.oracle_nodes),
        Value::real(verdict.nodes_over_oracle),
    ]);
    debug_assert_eq!(row.len(), RUN_PROPERTIES.len());
    row
}

fn progress_rows(record: &RunRecord) -> Vec<Vec<Value>> {
    record
        .checkpoints
        .iter()
        .map(|c| {
            vec![
                Value::real(c.seconds),
                Value::int(c.nodes),
                Value::int(c.edges),
                Value::real(c.coverage),
                Value::real(c.connectivity),
                Value::int(c.components),
                Value::int(c.usable_components),
                Value::int(c.revealing),
                Value::int(c.trapped),
                Value::int(c.oracle_calls),
            ]
        })
        .collect()
}

/// The experiments of a collected sweep, scenes in the grid's order, planners sampler by
/// sampler, connection by connection, criterion by criterion, runs seed by seed.
pub fn experiments(collected: &Collected) -> Vec<Experiment> {
    let grid = &collected.grid;
    let setup = format!(
        "{}\n",
        serde_json::to_string_pretty(grid.spec()).expect("a grid serialises")
    );
    grid.scenes()
        .iter()
        .map(|scene| {
            let runs: Vec<&RunRecord> = collected
                .runs
                .iter()
                .filter(|r| &r.scene == scene)
                .collect();
            let mut hosts: Vec<String> = runs.iter().map(|r| one_word(&r.host)).collect();
            hosts.sort();
            hosts.dedup();
            let mut planners = Vec::new();
            for sampler in grid.samplers() {
                for connect in grid.connections() {
                    let mine: Vec<&&RunRecord> = runs
                        .iter()
                        .filter(|r| r.sampler == sampler.name() && r.connect == connect.to_string())
                        .collect();
                    for (c, named) in grid.criteria().iter().enumerate() {
                        planners.push(PlannerRuns {
                            name: format!("{sampler} {connect} {}", named.label),
                            settings: vec![
                                ("sampler".into(), sampler.name().into()),
                                ("connect".into(), connect.to_string()),
                                ("criterion".into(), named.label.clone()),
                                ("rule".into(), named.criterion.name()),
                                ("step".into(), grid.step().to_string()),
                                ("horizon".into(), grid.horizon().to_string()),
                                ("witnesses".into(), grid.witnesses().to_string()),
                            ],
                            runs: mine.iter().map(|r| run_row(r, &r.verdicts[c])).collect(),
                            progress: mine.iter().map(|r| progress_rows(r)).collect(),
                        });
                    }
                }
            }
            Experiment {
                name: one_word(scene),
                total_seconds: runs.iter().map(|r| r.seconds).sum(),
                run_count: grid.seeds().len() as u64,
                version: format!("roadmap-monitor {}", env!("CARGO_PKG_VERSION")),
                host: hosts.join(","),
                date: utc_date(runs.iter().map(|r| r.started_unix).min().unwrap_or(0)),
                seed: grid.witness_seed().to_string(),
                setup: setup.clone(),
                planners,
            }
        })
        .collect()
}

/// One experiment as an OMPL benchmark log file (the format `ompl_benchmark_statistics`
/// parses).
pub fn log_text(experiment: &Experiment) -> String {
    let mut out = String::new();
    let (lib, version) = experiment
        .version
        .split_once(' ')
        .unwrap_or(("roadmap-monitor", "0"));
    let _ = writeln!(out, "{lib} version {version}");
    let _ = writeln!(out, "Experiment {}", experiment.name);
    let _ = writeln!(out, "Running on {}", experiment.host);
    let _ = writeln!(out, "Starting at {}", experiment.date);
    let _ = write!(out, "<<<|\n{}|>>>\n", experiment.setup);
    let _ = writeln!(out, "{} is the random seed", experiment.seed);
    let _ = writeln!(out, "0 seconds per run");
    let _ = writeln!(out, "0 MB per run");
    let _ = writeln!(out, "{} runs per planner", experiment.run_count);
    let _ = writeln!(
        out,
        "{:?} seconds spent to collect the data",
        experiment.total_seconds
    );
    let _ = writeln!(out, "{} enum types", ENUMS.len());
    for (name, values) in ENUMS {
        let _ = writeln!(out, "{name}|{}", values.join("|"));
    }
    let _ = writeln!(out, "{} planners", experiment.planners.len());
    for planner in &experiment.planners {
        let _ = writeln!(out, "{}", planner.name);
        let _ = writeln!(out, "{} common properties", planner.settings.len());
        for (k, v) in &planner.settings {
            let _ = writeln!(out, "{k} = {v}");
        }
        let _ = writeln!(out, "{} properties for each run", RUN_PROPERTIES.len());
        for prop in RUN_PROPERTIES {
            let _ = writeln!(out, "{} {}", prop.name, prop.kind);
        }
        let _ = writeln!(out, "{} runs", planner.runs.len());
        for row in &planner.runs {
            for value in row {
                let _ = write!(out, "{}; ", value.log_text());
            }
            out.push('\n');
        }
        let _ = writeln!(
            out,
            "{} progress properties for each run",
            PROGRESS_PROPERTIES.len()
        );
        for prop in PROGRESS_PROPERTIES {
            let _ = writeln!(out, "{} {}", prop.name, prop.kind);
        }
        let _ = writeln!(out, "{} runs", planner.progress.len());
        for series in &planner.progress {
            for sample in series {
                for value in sample {
                    let _ = write!(out, "{},", value.log_text());
                }
                out.push(';');
            }
            out.push('\n');
        }
        out.push_str(".\n");
    }
    out
}

/// Writes one log file per experiment into `dir` (`<scene>.log`), each atomically, and
/// returns their paths.
///
/// # Errors
///
/// [`SweepError::Io`] naming the path.
pub fn write_logs(experiments: &[Experiment], dir: &Path) -> Result<Vec<PathBuf>, SweepError> {
    std::fs::create_dir_all(dir).map_err(|error| SweepError::Io {
        path: dir.to_path_buf(),
        error,
    })?;
    let mut paths = Vec::new();
    for experiment in experiments {
        let path = dir.join(format!("{}.log", experiment.name.replace('/', "_")));
        super::store::write_atomically(&path, log_text(experiment).as_bytes())?;
        paths.push(path);
    }
    Ok(paths)
}

/// The tables as `ompl_benchmark_statistics` creates them.
#[cfg(feature = "sqlite")]
const SCHEMA: &str = "CREATE TABLE IF NOT EXISTS experiments
        (id INTEGER PRIMARY KEY AUTOINCREMENT, name VARCHAR(512),
        totaltime REAL, timelimit REAL, memorylimit REAL, runcount INTEGER,
        version VARCHAR(128), hostname VARCHAR(1024), cpuinfo TEXT,
        date DATETIME, seed VARCHAR(24), setup TEXT);
        CREATE TABLE IF NOT EXISTS plannerConfigs
        (id INTEGER PRIMARY KEY AUTOINCREMENT,
        name VARCHAR(512) NOT NULL, settings TEXT);
        CREATE TABLE IF NOT EXISTS enums
        (name VARCHAR(512), value INTEGER, description TEXT,
        PRIMARY KEY (name, value));
        CREATE TABLE IF NOT EXISTS runs
        (id INTEGER PRIMARY KEY AUTOINCREMENT, experimentid INTEGER, plannerid INTEGER,
        FOREIGN KEY (experimentid) REFERENCES experiments(id) ON DELETE CASCADE,
        FOREIGN KEY (plannerid) REFERENCES plannerConfigs(id) ON DELETE CASCADE);
        CREATE TABLE IF NOT EXISTS progress
        (runid INTEGER, time REAL, PRIMARY KEY (runid, time),
        FOREIGN KEY (runid) REFERENCES runs(id) ON DELETE CASCADE)";

/// The views `ompl_benchmark_statistics` computes after reading logs (runs with `solved`
/// and `time`, no `simplification_time`).
#[cfg(feature = "sqlite")]
const VIEWS: &str = "DROP VIEW IF EXISTS bestPlannerConfigsPerExperiment;
CREATE VIEW IF NOT EXISTS bestPlannerConfigsPerExperiment AS SELECT plannerid, experimentid, MIN(avg_solved) AS avg_solved, avg_total_time
        FROM (SELECT plannerid, plannerName, experimentid, AVG(solved) AS avg_solved,
        AVG(total_time) AS avg_total_time
        FROM (SELECT plannerid, plannerConfigs.name AS plannerName, experimentid,
            solved, time AS total_time
            FROM plannerConfigs INNER JOIN experiments INNER JOIN runs
            ON plannerConfigs.id=runs.plannerid AND experiments.id=runs.experimentid) GROUP BY plannerid, experimentid) GROUP BY plannerName, experimentid ORDER BY avg_solved DESC,
        avg_total_time ASC;
DROP VIEW IF EXISTS bestPlannerConfigs;
CREATE VIEW IF NOT EXISTS bestPlannerConfigs AS SELECT plannerid, MIN(avg_solved) AS avg_solved, avg_total_time
        FROM (SELECT plannerid, plannerName, AVG(solved) AS avg_solved,
        AVG(total_time) AS avg_total_time
        FROM (SELECT plannerid, plannerConfigs.name AS plannerName, experimentid,
            solved, time AS total_time
            FROM plannerConfigs INNER JOIN experiments INNER JOIN runs
            ON plannerConfigs.id=runs.plannerid AND experiments.id=runs.experimentid) GROUP BY plannerid) GROUP BY plannerName ORDER BY avg_solved DESC, avg_total_time ASC;";

/// Writes the experiments into a new SQLite file at `path` in the schema of OMPL's
/// `ompl_benchmark_statistics` (tables `experiments`, `plannerConfigs`, `enums`, `runs`,
/// `progress`; property columns added in the log's order), the same rows that script
/// makes of [`write_logs`]' files. The file is written beside `path` and renamed over it.
///
/// # Errors
///
/// [`SweepError::Database`] naming the path.
#[cfg(feature = "sqlite")]
pub fn write_database(experiments: &[Experiment], path: &Path) -> Result<(), SweepError> {
    use rusqlite::{Connection, params, types::Value as Sql};
    let fail = |e: rusqlite::Error| SweepError::Database {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("db");
    let tmp = path.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
    let _ = std::fs::remove_file(&tmp);
    let sql = |v: &Value| match v {
        Value::Int(i) => Sql::Integer(*i),
        Value::Real(x) => Sql::Real(*x),
        Value::Null => Sql::Null,
    };
    {
        let mut conn = Connection::open(&tmp).map_err(fail)?;
        conn.execute_batch("PRAGMA FOREIGN_KEYS = ON;")
            .map_err(fail)?;
        conn.execute_batch(SCHEMA).map_err(fail)?;
        let tx = conn.transaction().map_err(fail)?;
        for (name, values) in ENUMS {
            for (i, description) in values.iter().enumerate() {
                tx.execute(
                    "INSERT INTO enums VALUES (?1, ?2, ?3)",
                    params![name, i as i64, description],
                )
                .map_err(fail)?;
            }
        }
        let add_columns = |table: &str, props: &[Property]| -> rusqlite::Result<()> {
            for prop in props {
                let exists: bool = tx.query_row(
                    &format!("SELECT count(*) FROM pragma_table_info('{table}') WHERE name = ?1"),
                    [prop.name],
                    |r| r.get::<_, i64>(0).map(|n| n > 0),
                )?;
                if !exists {
                    tx.execute_batch(&format!(
                        "ALTER TABLE {table} ADD {} {}",
                        prop.name, prop.kind
                    ))?;
                }
            }
            Ok(())
        };
        let run_insert = format!(
            "INSERT INTO runs (experimentid, plannerid, {}) VALUES (?1, ?2, {})",
            RUN_PROPERTIES
                .iter()
                .map(|p| p.name)
                .collect::<Vec<_>>()
                .join(","),
            (3..3 + RUN_PROPERTIES.len())
                .map(|i| format!("?{i}"))
                .collect::<Vec<_>>()
                .join(",")
        );
        let progress_insert = format!(
            "INSERT INTO progress (runid, {}) VALUES (?1, {})",
            PROGRESS_PROPERTIES
                .iter()
                .map(|p| p.name)
                .collect::<Vec<_>>()
                .join(","),
            (2..2 + PROGRESS_PROPERTIES.len())
                .map(|i| format!("?{i}"))
                .collect::<Vec<_>>()
                .join(",")
        );
        for experiment in experiments {
            tx.execute(
                "INSERT INTO experiments (name, totaltime, timelimit, memorylimit, runcount, \
                 version, hostname, cpuinfo, date, seed, setup) \
                 VALUES (?1, ?2, 0.0, 0.0, ?3, ?4, ?5, NULL, ?6, ?7, ?8)",
                params![
                    experiment.name,
                    experiment.total_seconds,
                    experiment.run_count as i64,
                    experiment.version,
                    experiment.host,
                    experiment.date,
                    experiment.seed,
                    experiment.setup
                ],
            )
            .map_err(fail)?;
            let experiment_id = tx.last_insert_rowid();
            for planner in &experiment.planners {
                let settings = planner.settings_text();
                let known: Option<i64> = tx
                    .query_row(
                        "SELECT id FROM plannerConfigs WHERE (name = ?1 AND settings = ?2)",
                        params![planner.name, settings],
                        |r| r.get(0),
                    )
                    .ok();
                let planner_id = match known {
                    Some(id) => id,
                    None => {
                        tx.execute(
                            "INSERT INTO plannerConfigs VALUES (NULL, ?1, ?2)",
                            params![planner.name, settings],
                        )
                        .map_err(fail)?;
                        tx.last_insert_rowid()
                    }
                };
                add_columns("runs", RUN_PROPERTIES).map_err(fail)?;
                let mut run_ids = Vec::new();
                for row in &planner.runs {
                    let mut values = vec![Sql::Integer(experiment_id), Sql::Integer(planner_id)];
                    values.extend(row.iter().map(sql));
                    tx.execute(&run_insert, rusqlite::params_from_iter(values))
                        .map_err(fail)?;
                    run_ids.push(tx.last_insert_rowid());
                }
                add_columns("progress", PROGRESS_PROPERTIES).map_err(fail)?;
                for (run_id, series) in run_ids.iter().zip(&planner.progress) {
                    for sample in series {
                        let mut values = vec![Sql::Integer(*run_id)];
                        values.extend(sample.iter().map(sql));
                        tx.execute(&progress_insert, rusqlite::params_from_iter(values))
                            .map_err(fail)?;
                    }
                }
            }
        }
        tx.execute_batch(VIEWS).map_err(fail)?;
        tx.commit().map_err(fail)?;
    }
    std::fs::rename(&tmp, path).map_err(|error| SweepError::Io {
        path: path.to_path_buf(),
        error,
    })
}
