//! `roadmap-monitor study`: the paper's Sections 4 and 5 on one scene, run by
//! [`crate::study::run_study`] and written out here as Markdown, CSV, JSON and SVG.

use super::CliError;
use super::run::{
    DEFAULT_SCENE, DEFAULT_WITNESS_SEED, Panel, Series, create_dir, parse_setup, plot_panels,
    witnesses, write_file,
};
use crate::sampling::{Connect, Method};
use crate::study::{
    MapRow, MethodRun, PAIRS, PairFigures, StepPoint, Study, StudyConfig, mean_sd, run_study_seeds,
    shard_seeds, table1_step,
};
use crate::{Criterion, UsableBasis};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Scene: a built-in name or a scene file.
    #[arg(long, default_value = DEFAULT_SCENE)]
    pub scene: String,
    /// Independent runs (seeds) per method.
    #[arg(long, default_value_t = 10)]
    pub runs: u64,
    /// Seed of the first run; run i uses seed + i.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Write the tables (Markdown, CSV, JSON), section4.csv and the SVG figures here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// With --out: also write every Table 2 and Table 3 map (maps/METHOD-SEED-table2.json,
    /// ...) and the witnesses of both sections, so that `eval` and `compare` can check them.
    #[arg(long, requires = "out")]
    pub maps: bool,
    /// A small study for a smoke test: 2 runs, 3 steps, at most 600 nodes (overrides
    /// --runs, --steps and --max-nodes).
    #[arg(long)]
    pub quick: bool,
    /// Connection strategy: auto (all pairs on the boxes scenes, knn:10 on robot scenes),
    /// all, knn:K or radius:R.
    #[arg(long, default_value = "auto")]
    pub connect: String,
    /// Section 4: steps per run.
    #[arg(long, default_value_t = 15)]
    pub steps: u64,
    /// Step sizes, e.g. basic=30,obprm=10 (others keep the scene's defaults).
    #[arg(long)]
    pub step_sizes: Option<String>,
    /// Section 4: uniform witnesses.
    #[arg(long, default_value_t = 100)]
    pub witness_count: usize,
    /// Seed of the witnesses (Section 5 uses seed + 1 + method index for its mix).
    #[arg(long, default_value_t = DEFAULT_WITNESS_SEED)]
    pub witness_seed: u64,
    /// Section 5: witnesses drawn from each method.
    #[arg(long, default_value_t = 25)]
    pub witnesses_per_method: usize,
    /// Table 2: nodes per map.
    #[arg(long, default_value_t = 100)]
    pub table2_nodes: u64,
    /// Table 3: node cap when a map does not converge.
    #[arg(long, default_value_t = 5000)]
    pub max_nodes: u64,
    /// Table 3: compare the maps of the first N seeds pairwise (all when not given);
    /// Table 2's maps are compared for every seed.
    #[arg(long)]
    pub table3_pair_runs: Option<u64>,
    #[command(flatten)]
    pub usable: super::common::UsableArgs,
    #[command(flatten)]
    pub criterion: super::common::CriterionChoice,
    /// Attempts per node before a sampler gives up.
    #[arg(long, default_value_t = 100_000)]
    pub max_attempts: u64,
    /// Print everything as one JSON object instead of Markdown.
    #[arg(long)]
    pub json: bool,
    /// Run only this share of the seeds, I/N, and write it into --parts (in a Slurm array
    /// job it is read from SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT when not given).
    #[arg(long, requires = "parts")]
    pub shard: Option<String>,
    /// A directory for the parts of a sharded study (study-part-I-of-N.json): written by a
    /// shard, read by --merge.
    #[arg(long)]
    pub parts: Option<PathBuf>,
    /// Make the tables from the parts in --parts (the same options as the shards), instead
    /// of running.
    #[arg(long, requires = "parts", conflicts_with_all = ["shard", "maps"])]
    pub merge: bool,
}

/// A part of a sharded study as written to its file.
#[derive(serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct StudyPart {
    /// The study's options and witnesses, hashed: a merge refuses parts of another study.
    study: String,
    /// `I/N`.
    shard: String,
    /// The part's seeds.
    seeds: Vec<u64>,
    /// What the shard found.
    part: Study,
}

/// FNV-1a of everything that makes the study's figures, and of the scene.
fn study_fingerprint(config: &StudyConfig, scene: u64) -> String {
    format!(
        "{:016x}",
        crate::catalogue::fnv1a(format!("{config:?} scene {scene:016x}").as_bytes())
    )
}

fn write_part(
    dir: &std::path::Path,
    shard: crate::sweep::Shard,
    fingerprint: String,
    seeds: Vec<u64>,
    part: Study,
) -> Result<(), CliError> {
    create_dir(dir)?;
    let path = dir.join(format!(
        "study-part-{}-of-{}.json",
        shard.index(),
        shard.count()
    ));
    let summary = serde_json::json!({
        "shard": shard.to_string(),
        "seeds": seeds,
        "seconds": part.seconds,
        "part": path.display().to_string(),
    });
    let record = StudyPart {
        study: fingerprint,
        shard: shard.to_string(),
        seeds,
        part,
    };
    let text = serde_json::to_string(&record).expect("a study serialises");
    crate::sweep::write_atomically(&path, text.as_bytes())
        .map_err(|e| CliError::failure(e.to_string()))?;
    crate::cli::outln!("{summary}");
    Ok(())
}

/// The parts in `dir`, checked against the study, merged.
fn merge_parts(
    dir: &std::path::Path,
    config: &StudyConfig,
    fingerprint: &str,
) -> Result<Study, CliError> {
    let entries = std::fs::read_dir(dir)
        .map_err(|e| CliError::bad_input(format!("--parts {}: {e}", dir.display())))?;
    let mut paths: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("study-part-") && n.ends_with(".json"))
        })
        .collect();
    paths.sort();
    if paths.is_empty() {
        return Err(CliError::bad_input(format!(
            "--parts {}: no study-part-*.json here",
            dir.display()
        )));
    }
    let mut parts = Vec::new();
    for path in &paths {
        let text = std::fs::read_to_string(path)
            .map_err(|e| CliError::bad_input(format!("{}: {e}", path.display())))?;
        let part: StudyPart = serde_json::from_str(&text).map_err(|e| {
            CliError::bad_input(format!(
                "{}: {e} (line {}, column {})",
                path.display(),
                e.line(),
                e.column()
            ))
        })?;
        if part.study != fingerprint {
            return Err(CliError::bad_input(format!(
                "{}: a part of another study (other options, scene or witnesses): give the shards' options",
                path.display()
            )));
        }
        parts.push(part.part);
    }
    Study::merge(config, parts)
        .map_err(|e| CliError::bad_input(format!("--parts {}: {e}", dir.display())))
}

fn step_sizes(scene: &str, text: &Option<String>) -> Result<BTreeMap<Method, u64>, CliError> {
    let mut sizes: BTreeMap<Method, u64> = Method::ALL
        .iter()
        .map(|&m| (m, table1_step(scene, m)))
        .collect();
    if let Some(text) = text {
        for item in text.split(',').filter(|s| !s.is_empty()) {
            let (name, value) = item.split_once('=').ok_or_else(|| {
                CliError::bad_input(format!("--step-sizes: {item:?} is not METHOD=N"))
            })?;
            let method: Method = name
                .parse()
                .map_err(|e| CliError::bad_input(format!("--step-sizes: {e}")))?;
            let n: u64 = value.parse().ok().filter(|&n| n >= 1).ok_or_else(|| {
                CliError::bad_input(format!(
                    "--step-sizes: {name}={value}: the step must be a whole number of at least 1"
                ))
            })?;
            sizes.insert(method, n);
        }
    }
    Ok(sizes)
}

pub fn run(mut args: Args) -> Result<(), CliError> {
    if args.quick {
        args.runs = 2;
        args.steps = 3;
        args.max_nodes = args.max_nodes.min(600);
    }
    let mut setup = parse_setup(
        &args.scene,
        if args.connect == "auto" {
            "all"
        } else {
            &args.connect
        },
        &args.usable,
        &args.criterion,
        args.max_attempts,
    )?;
    if args.connect == "auto" && setup.scene.as_boxes().is_none() {
        // Robot scenes: a local-planner call is a swept collision check, too dear for
        // all pairs within the time budget.
        setup.connect = Connect::Nearest(10);
    }
    use super::common::{MAX_STUDY_RUNS, MAX_STUDY_STEPS, MAX_WITNESS_COUNT, check_count};
    for (value, name, most) in [
        (args.runs, "--runs", MAX_STUDY_RUNS),
        (args.steps, "--steps", MAX_STUDY_STEPS),
        (args.table2_nodes, "--table2-nodes", u64::MAX),
        (args.max_nodes, "--max-nodes", u64::MAX),
        (
            args.witness_count as u64,
            "--witness-count",
            MAX_WITNESS_COUNT,
        ),
        (
            args.witnesses_per_method as u64,
            "--witnesses-per-method",
            MAX_WITNESS_COUNT / Method::ALL.len() as u64,
        ),
        (
            args.table3_pair_runs.unwrap_or(1),
            "--table3-pair-runs",
            u64::MAX,
        ),
    ] {
        check_count(name, value, 1, most)?;
    }
    let sizes = step_sizes(builtin_key(&setup.scene.name), &args.step_sizes)?;
    let space = &*setup.scene.space;

    let uniform = witnesses(
        space,
        Method::Basic,
        &setup.settings,
        args.witness_count,
        args.witness_seed,
        "--witness-count",
    )?;
    let mut mix = Vec::new();
    for (i, &method) in Method::ALL.iter().enumerate() {
        mix.extend(witnesses(
            space,
            method,
            &setup.settings,
            args.witnesses_per_method,
            args.witness_seed + 1 + i as u64,
            "--witnesses-per-method",
        )?);
    }
    if !args.json {
        eprintln!(
            "study on {}: {} runs per method, connect {}, {} uniform witnesses (Section 4), {} mixed (Section 5)",
            setup.scene.name,
            args.runs,
            setup.connect,
            uniform.len(),
            mix.len()
        );
    }
    let config = StudyConfig {
        runs: args.runs,
        first_seed: args.seed,
        steps: args.steps,
        step_sizes: sizes,
        table2_nodes: args.table2_nodes,
        max_nodes: args.max_nodes,
        table3_pair_runs: args.table3_pair_runs.unwrap_or(args.runs).min(args.runs),
        connect: setup.connect,
        settings: setup.settings.clone(),
        usable_fraction: setup.usable_fraction,
        usable_basis: setup.usable_basis,
        confidence: setup.confidence,
        criterion: setup.criterion.clone(),
        uniform_witnesses: uniform,
        mixed_witnesses: mix,
    };
    let fingerprint = study_fingerprint(&config, setup.scene.fingerprint);
    let sharded = match (&args.parts, args.merge) {
        (Some(_), false) => Some(super::sweep::shard_of(args.shard.as_deref())?),
        _ => None,
    };
    let seeds: Vec<u64> = match sharded {
        Some(shard) => shard_seeds(
            args.seed,
            args.runs,
            shard.index().into(),
            shard.count().into(),
        ),
        None => (0..args.runs).map(|r| args.seed + r).collect(),
    };
    let study = match (&args.parts, args.merge) {
        (Some(dir), true) => merge_parts(dir, &config, &fingerprint)?,
        _ => {
            let bar = progress(seeds.len() as u64 * (Method::ALL.len() + PAIRS.len()) as u64);
            let done = AtomicU64::new(0);
            let study = run_study_seeds(space, &config, &seeds, &|| {
                bar.set_position(done.fetch_add(1, Ordering::Relaxed) + 1);
            })
            .map_err(|e| CliError::failure(e.to_string()))?;
            bar.finish_and_clear();
            study
        }
    };
    if let (Some(shard), Some(dir)) = (sharded, &args.parts) {
        return write_part(dir, shard, fingerprint, seeds, study);
    }

    let header = format!(
        "Scene: {} ({}-D). Runs: {} per method (seeds {}..={}). Connection: {}. Usable: at least {} of the {} component. Witnesses: {} per method ({} in all) for Tables 2 and 3; {} uniform for Section 4. Convergence: {}. Step sizes: {}. Figures are means over the runs (sd in the CSV/JSON). {:.1} s.",
        setup.scene.name,
        space.state_dimension(),
        args.runs,
        args.seed,
        args.seed + args.runs - 1,
        config.connect,
        config.usable_fraction,
        match config.usable_basis {
            UsableBasis::Largest => "largest",
            UsableBasis::Total => "total (nodes)",
        },
        args.witnesses_per_method,
        config.mixed_witnesses.len(),
        config.uniform_witnesses.len(),
        criterion_description(&config.criterion),
        Method::ALL
            .iter()
            .map(|&m| format!("{}={}", m.name(), config.step_of(m)))
            .collect::<Vec<_>>()
            .join(", "),
        study.seconds
    );
    let tables = Tables::new(&study, &config);
    let table2 = tables.markdown(
        &format!("Table 2: each method at {} nodes", args.table2_nodes),
        Which::Table2,
    );
    let table3 = tables.markdown(
        &format!(
            "Table 3: each method at convergence or {} nodes{}",
            args.max_nodes,
            if config.table3_pair_runs < args.runs {
                format!(
                    " (pairwise rows: the first {} seeds)",
                    config.table3_pair_runs
                )
            } else {
                String::new()
            }
        ),
        Which::Table3,
    );
    let section4 = section4_markdown(&study, &config);
    let json = serde_json::json!({
        "scene": setup.scene.name,
        "connect": config.connect.to_string(),
        "criterion": config.criterion.name(),
        "runs": args.runs,
        "first_seed": args.seed,
        "step_sizes": Method::ALL.iter().map(|&m| (m.name().to_string(), config.step_of(m))).collect::<BTreeMap<_, _>>(),
        "witnesses_section4": config.uniform_witnesses.len(),
        "witnesses_section5": config.mixed_witnesses.len(),
        "seconds": study.seconds,
        "section4": Method::ALL.iter().map(|&m| {
            let runs: Vec<&Vec<StepPoint>> = study.runs_of(m).map(|r| &r.section4).collect();
            (m.name().to_string(), serde_json::to_value(runs).unwrap_or_default())
        }).collect::<serde_json::Map<_, _>>(),
        "section4_stop": Method::ALL.iter().map(|&m| {
            let stops: Vec<Option<u64>> = study.runs_of(m).map(|r| r.section4_stop).collect();
            (m.name().to_string(), serde_json::to_value(stops).unwrap_or_default())
        }).collect::<serde_json::Map<_, _>>(),
        "table2": tables.json(Which::Table2),
        "table3": tables.json(Which::Table3),
    });

    if let Some(dir) = &args.out {
        create_dir(dir)?;
        write_file(&dir.join("table2.md"), &table2)?;
        write_file(&dir.join("table3.md"), &table3)?;
        write_file(&dir.join("table2.csv"), &tables.csv(Which::Table2))?;
        write_file(&dir.join("table3.csv"), &tables.csv(Which::Table3))?;
        write_file(
            &dir.join("study.json"),
            &serde_json::to_string_pretty(&json).unwrap_or_default(),
        )?;
        write_file(&dir.join("section4.csv"), &section4_csv(&study))?;
        write_file(&dir.join("section4.md"), &section4)?;
        write_section4_svgs(dir, &setup.scene.name, &study, &config)?;
        if args.maps {
            write_maps(dir, &study, &config)?;
        }
    }

    if args.json {
        crate::cli::outln!("{json}");
    } else {
        crate::cli::outln!("{header}\n\n{section4}\n{table2}\n{table3}");
    }
    Ok(())
}

/// Every Table 2 and Table 3 map as a roadmap file, and both sections' witnesses.
fn write_maps(dir: &std::path::Path, study: &Study, config: &StudyConfig) -> Result<(), CliError> {
    let maps = dir.join("maps");
    create_dir(&maps)?;
    let witnesses = |w: &[Vec<f64>]| serde_json::json!({ "witnesses": w }).to_string();
    write_file(
        &dir.join("witnesses-section4.json"),
        &witnesses(&config.uniform_witnesses),
    )?;
    write_file(
        &dir.join("witnesses-section5.json"),
        &witnesses(&config.mixed_witnesses),
    )?;
    for run in &study.runs {
        for (table, map) in [("table2", &run.table2_map), ("table3", &run.table3_map)] {
            let text = serde_json::to_string(map)
                .map_err(|e| CliError::failure(format!("roadmap: {e}")))?;
            write_file(
                &maps.join(format!("{}-{}-{table}.json", run.method.name(), run.seed)),
                &text,
            )?;
        }
    }
    Ok(())
}

/// Figures 4-6: one panel with every method's mean, then one per method with mean +- sd
/// and a ring on the mean curve at each run's Section 4 stop within the steps shown.
fn write_section4_svgs(
    dir: &std::path::Path,
    scene: &str,
    study: &Study,
    config: &StudyConfig,
) -> Result<(), CliError> {
    for (file, title, pick) in [
        (
            "section4-revealing.svg",
            "revealing nodes per step",
            (|p: &StepPoint| p.revealing as f64) as fn(&StepPoint) -> f64,
        ),
        (
            "section4-trapped.svg",
            "trapped nodes per step",
            |p: &StepPoint| p.trapped as f64,
        ),
        (
            "section4-witness-queries.svg",
            "witness queries solved",
            |p: &StepPoint| p.witness_queries as f64,
        ),
    ] {
        let marked = file == "section4-witness-queries.svg";
        let overview = Panel {
            title: "all methods (mean over runs)".into(),
            y_label: "mean over runs".into(),
            fixed_unit: false,
            series: Method::ALL
                .iter()
                .map(|&m| {
                    let stats = study.section4_series(m, pick);
                    Series::line(
                        m.paper_name(),
                        stats
                            .iter()
                            .enumerate()
                            .map(|(i, s)| ((i + 1) as f64, s.mean))
                            .collect(),
                    )
                })
                .collect(),
        };
        let panels: Vec<Panel> = std::iter::once(overview)
            .chain(Method::ALL.iter().map(|&m| {
                let stats = study.section4_series(m, pick);
                let runs: Vec<&MethodRun> = study.runs_of(m).collect();
                let points: Vec<(f64, f64)> = stats
                    .iter()
                    .enumerate()
                    .map(|(i, s)| ((i + 1) as f64, s.mean))
                    .collect();
                let marks: Vec<(f64, f64)> = if marked {
                    runs.iter()
                        .filter_map(|r| r.section4_stop)
                        .filter_map(|step| points.get(step as usize - 1).copied())
                        .collect()
                } else {
                    Vec::new()
                };
                let title = if marked {
                    format!(
                        "{} (step {}); {}",
                        m.paper_name(),
                        config.step_of(m),
                        stop_summary(&runs, config)
                    )
                } else {
                    format!("{} (step {})", m.paper_name(), config.step_of(m))
                };
                Panel {
                    title,
                    y_label: "mean over runs".into(),
                    fixed_unit: false,
                    series: vec![
                        Series::line(&format!("mean +- sd, {} runs", runs.len()), points)
                            .with_band(
                                stats
                                    .iter()
                                    .map(|s| (s.mean - s.sd, s.mean + s.sd))
                                    .collect(),
                            )
                            .with_marks(marks),
                    ],
                }
            }))
            .collect();
        let svg = plot_panels(&format!("{scene}: {title}"), "step", &panels)?;
        write_file(&dir.join(file), &svg)?;
    }
    Ok(())
}

/// Where the criterion stopped a method's Section 4 runs, in words: "default stop (ring):
/// 3 of 10 runs, steps 7, 9, 12; 7 not by 5000 nodes".
fn stop_summary(runs: &[&MethodRun], config: &StudyConfig) -> String {
    let stops: Vec<u64> = runs.iter().filter_map(|r| r.section4_stop).collect();
    let never = runs.len() - stops.len();
    let mut text = format!(
        "{} stop (ring): {} of {} runs",
        config.criterion.name(),
        stops.len(),
        runs.len()
    );
    if !stops.is_empty() {
        let list: Vec<String> = stops.iter().map(|s| s.to_string()).collect();
        let _ = write!(text, ", step {}", list.join(", "));
    }
    if never > 0 {
        let _ = write!(text, "; {never} not by {} nodes", config.max_nodes);
    }
    text
}

/// The built-in name a scene argument stands for (a file path keeps its file stem).
fn builtin_key(name: &str) -> &str {
    std::path::Path::new(name)
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or(name)
}

fn progress(len: u64) -> indicatif::ProgressBar {
    if !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(len);
    if let Ok(style) =
        indicatif::ProgressStyle::with_template("{elapsed_precise} [{bar:30}] {pos}/{len} jobs")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    bar
}

const ROW_COLUMNS: [&str; 7] = [
    "Method",
    "Nodes",
    "#CD NodeGen",
    "#CCs",
    "Usable #CCs",
    "Witness connectable",
    "Witness Queries",
];
const PAIR_COLUMNS: [&str; 8] = [
    "A",
    "B",
    "Connectivity a->b",
    "Connectivity b->a",
    "Coverage a->b",
    "Trapped a->b",
    "Coverage b->a",
    "Trapped b->a",
];
const ROW_NAMES: [&str; 6] = [
    "nodes",
    "cd_nodegen",
    "components",
    "usable_components",
    "witness_connectable_percent",
    "witness_queries_percent",
];
const PAIR_NAMES: [&str; 6] = [
    "spanning_a_to_b",
    "spanning_b_to_a",
    "revealing_a_to_b",
    "trapped_a_to_b",
    "revealing_b_to_a",
    "trapped_b_to_a",
];

#[derive(Clone, Copy, PartialEq)]
enum Which {
    Table2,
    Table3,
}

/// Tables 2 and 3 gathered from a study: per method its runs' rows, per pair its runs'
/// figures.
struct Tables<'a> {
    study: &'a Study,
    witnesses: usize,
    witness_pairs: f64,
}

impl<'a> Tables<'a> {
    fn new(study: &'a Study, config: &StudyConfig) -> Self {
        let w = config.mixed_witnesses.len();
        Self {
            study,
            witnesses: w,
            witness_pairs: (w * w.saturating_sub(1) / 2) as f64,
        }
    }

    fn rows(&self, method: Method, which: Which) -> Vec<&'a MapRow> {
        self.study
            .runs_of(method)
            .map(|r| match which {
                Which::Table2 => &r.table2,
                Which::Table3 => &r.table3,
            })
            .collect()
    }

    fn pairs(&self, a: Method, b: Method, which: Which) -> Vec<PairFigures> {
        self.study
            .pairs_of(a, b)
            .filter_map(|p| match which {
                Which::Table2 => Some(p.table2),
                Which::Table3 => p.table3,
            })
            .collect()
    }

    fn row_values(&self, r: &MapRow) -> [f64; 6] {
        [
            r.nodes as f64,
            r.validity_checks as f64,
            r.components as f64,
            r.usable_components as f64,
            100.0 * r.witness_connectable as f64 / self.witnesses.max(1) as f64,
            100.0 * r.witness_queries as f64 / self.witness_pairs.max(1.0),
        ]
    }

    fn row_stats(&self, method: Method, which: Which) -> [(f64, f64); 6] {
        column_stats(
            &self
                .rows(method, which)
                .iter()
                .map(|r| self.row_values(r))
                .collect::<Vec<_>>(),
        )
    }

    fn pair_stats(&self, a: Method, b: Method, which: Which) -> [(f64, f64); 6] {
        column_stats(
            &self
                .pairs(a, b, which)
                .iter()
                .map(pair_values)
                .collect::<Vec<_>>(),
        )
    }

    fn markdown(&self, title: &str, which: Which) -> String {
        let mut s = format!(
            "### {title}\n\n| {} |\n|{}\n",
            ROW_COLUMNS.join(" | "),
            "---|".repeat(ROW_COLUMNS.len())
        );
        for &method in &Method::ALL {
            let stats = self.row_stats(method, which);
            let rows = self.rows(method, which);
            let converged = rows.iter().filter(|r| r.converged).count();
            let _ = writeln!(
                s,
                "| {} | {:.0} | {:.0} | {:.1} | {:.1} | {:.1}% | {:.1}% |{}",
                method.paper_name(),
                stats[0].0,
                stats[1].0,
                stats[2].0,
                stats[3].0,
                stats[4].0,
                stats[5].0,
                if which == Which::Table3 {
                    format!(" {converged} of {} runs converged", rows.len())
                } else {
                    String::new()
                }
            );
        }
        let _ = write!(
            s,
            "\n| {} |\n|{}\n",
            PAIR_COLUMNS.join(" | "),
            "---|".repeat(PAIR_COLUMNS.len())
        );
        for &(a, b) in &PAIRS {
            let cells: Vec<String> = self
                .pair_stats(a, b, which)
                .iter()
                .map(|(m, _)| format!("{m:.1}"))
                .collect();
            let _ = writeln!(
                s,
                "| {} | {} | {} |",
                a.paper_name(),
                b.paper_name(),
                cells.join(" | ")
            );
        }
        s
    }

    fn csv(&self, which: Which) -> String {
        let mut s = String::from("kind,a,b,figure,mean,sd,runs\n");
        for &method in &Method::ALL {
            let runs = self.rows(method, which).len();
            for (name, (m, sd)) in ROW_NAMES.iter().zip(self.row_stats(method, which)) {
                let _ = writeln!(s, "map,{},,{name},{m},{sd},{runs}", method.name());
            }
        }
        for &(a, b) in &PAIRS {
            let runs = self.pairs(a, b, which).len();
            for (name, (m, sd)) in PAIR_NAMES.iter().zip(self.pair_stats(a, b, which)) {
                let _ = writeln!(s, "pair,{},{},{name},{m},{sd},{runs}", a.name(), b.name());
            }
        }
        s
    }

    fn json(&self, which: Which) -> serde_json::Value {
        serde_json::json!({
            "witnesses": self.witnesses,
            "witness_pairs": self.witness_pairs,
            "maps": Method::ALL.iter().map(|&m| serde_json::json!({
                "method": m.name(),
                "runs": self.study.runs_of(m).map(|r| {
                    let row = match which { Which::Table2 => &r.table2, Which::Table3 => &r.table3 };
                    with_seed(serde_json::to_value(row).unwrap_or_default(), r.seed)
                }).collect::<Vec<_>>(),
            })).collect::<Vec<_>>(),
            "pairs": PAIRS.iter().map(|&(a, b)| serde_json::json!({
                "a": a.name(),
                "b": b.name(),
                "runs": self.study.pairs_of(a, b).filter_map(|p| {
                    let figures = match which { Which::Table2 => Some(p.table2), Which::Table3 => p.table3 };
                    figures.map(|f| with_seed(serde_json::to_value(f).unwrap_or_default(), p.seed))
                }).collect::<Vec<_>>(),
            })).collect::<Vec<_>>(),
        })
    }
}

/// A row's JSON object with the seed of its run added.
fn with_seed(mut value: serde_json::Value, seed: u64) -> serde_json::Value {
    if let Some(object) = value.as_object_mut() {
        object.insert("seed".into(), seed.into());
    }
    value
}

fn pair_values(p: &PairFigures) -> [f64; 6] {
    [
        p.spanning_a_to_b as f64,
        p.spanning_b_to_a as f64,
        p.revealing_a_to_b as f64,
        p.trapped_a_to_b as f64,
        p.revealing_b_to_a as f64,
        p.trapped_b_to_a as f64,
    ]
}

fn column_stats<const N: usize>(values: &[[f64; N]]) -> [(f64, f64); N] {
    std::array::from_fn(|i| {
        let s = mean_sd(&values.iter().map(|v| v[i]).collect::<Vec<_>>());
        (s.mean, s.sd)
    })
}

fn section4_markdown(study: &Study, config: &StudyConfig) -> String {
    let mut s = format!(
        "### Section 4: evolution over {} steps (mean over runs)\n\n| Method | Step | Runs converged in the steps shown | Mean first converged step | Stopped by {} (any step to {} nodes) | Revealing, step 1 | Revealing, last | Trapped, max mean | Witness queries, last | Coverage, last |\n|---|---|---|---|---|---|---|---|---|---|\n",
        config.steps,
        config.criterion.name(),
        config.max_nodes,
    );
    for &m in &Method::ALL {
        let runs: Vec<&MethodRun> = study.runs_of(m).collect();
        let firsts: Vec<f64> = runs
            .iter()
            .filter_map(|r| r.section4.iter().position(|p| p.converged))
            .map(|i| (i + 1) as f64)
            .collect();
        let stops: Vec<f64> = runs
            .iter()
            .filter_map(|r| r.section4_stop)
            .map(|s| s as f64)
            .collect();
        let last = |pick: fn(&StepPoint) -> f64| {
            study
                .section4_series(m, pick)
                .last()
                .map_or(0.0, |s| s.mean)
        };
        let revealing = study.section4_series(m, |p| p.revealing as f64);
        let trapped_max = study
            .section4_series(m, |p| p.trapped as f64)
            .iter()
            .map(|s| s.mean)
            .fold(0.0, f64::max);
        let _ = writeln!(
            s,
            "| {} | {} | {} of {} | {} | {} | {:.1} | {:.1} | {:.1} | {:.0} | {:.3} |",
            m.paper_name(),
            config.step_of(m),
            firsts.len(),
            runs.len(),
            if firsts.is_empty() {
                "-".to_string()
            } else {
                format!("{:.1}", mean_sd(&firsts).mean)
            },
            if stops.is_empty() {
                format!("0 of {}", runs.len())
            } else {
                format!(
                    "{} of {}, mean step {:.1}",
                    stops.len(),
                    runs.len(),
                    mean_sd(&stops).mean
                )
            },
            revealing.first().map_or(0.0, |s| s.mean),
            revealing.last().map_or(0.0, |s| s.mean),
            trapped_max,
            last(|p| p.witness_queries as f64),
            last(|p| p.coverage),
        );
    }
    s
}

fn section4_csv(study: &Study) -> String {
    let mut s = String::from(
        "method,step,runs,nodes_mean,revealing_mean,revealing_sd,trapped_mean,trapped_sd,witness_queries_mean,witness_queries_sd,coverage_mean,connectivity_mean,converged_runs\n",
    );
    for &m in &Method::ALL {
        let runs: Vec<&MethodRun> = study.runs_of(m).collect();
        let nodes = study.section4_series(m, |p| p.nodes as f64);
        let revealing = study.section4_series(m, |p| p.revealing as f64);
        let trapped = study.section4_series(m, |p| p.trapped as f64);
        let queries = study.section4_series(m, |p| p.witness_queries as f64);
        let coverage = study.section4_series(m, |p| p.coverage);
        let connectivity = study.section4_series(m, |p| p.connectivity);
        for i in 0..nodes.len() {
            let converged = runs.iter().filter(|r| r.section4[i].converged).count();
            let _ = writeln!(
                s,
                "{},{},{},{},{},{},{},{},{},{},{},{},{converged}",
                m.name(),
                i + 1,
                runs.len(),
                nodes[i].mean,
                revealing[i].mean,
                revealing[i].sd,
                trapped[i].mean,
                trapped[i].sd,
                queries[i].mean,
                queries[i].sd,
                coverage[i].mean,
                connectivity[i].mean,
            );
        }
    }
    s
}

/// The criterion in force, as the study's text names it.
fn criterion_description(rule: &Criterion) -> String {
    serde_json::to_string(rule)
        .map_or_else(|_| rule.name(), |json| format!("{} ({json})", rule.name()))
}
