//! `roadmap-monitor study`: the paper's Sections 4 and 5 on one scene.
//!
//! Section 4: every method at its step size for `--runs` seeds, a fixed number of steps,
//! against uniform witnesses; per step the mean and spread over the runs of revealing
//! nodes, trapped nodes and witness queries solved (Figures 4-6).
//! Section 5: witnesses = 25 samples of each method; Table 2 (each method at 100 nodes)
//! and Table 3 (at convergence or 5000 nodes), single-map figures and the pairwise
//! figures of docs/metrics.md §3 for the paper's ten pairs, each the mean over the runs.

use super::CliError;
use super::run::{
    DEFAULT_SCENE, DEFAULT_WITNESS_SEED, Panel, Series, Setup, create_dir, parse_setup,
    plot_panels, witnesses, write_file,
};
use crate::Roadmap;
use crate::sampling::{Connect, Method, Prm};
use crate::space::StateSpace;
use crate::{Criterion, Monitor, UsableBasis, Visibility};
use rayon::prelude::*;
use std::collections::HashMap;
use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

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
    /// Usable fraction x in [0, 1].
    #[arg(long, default_value_t = 0.01)]
    pub usable_fraction: f64,
    /// Usable basis: largest or total.
    #[arg(long, default_value = "largest")]
    pub usable_basis: String,
    #[command(flatten)]
    pub criterion: super::common::CriterionChoice,
    /// Attempts per node before a sampler gives up.
    #[arg(long, default_value_t = 100_000)]
    pub max_attempts: u64,
    /// Print everything as one JSON object instead of Markdown.
    #[arg(long)]
    pub json: bool,
}

/// The paper's ten pairs of Tables 2 and 3, in its order.
const PAIRS: [(Method, Method); 10] = [
    (Method::Bridge, Method::Gauss),
    (Method::Bridge, Method::Maprm),
    (Method::Gauss, Method::Maprm),
    (Method::Obprm, Method::Bridge),
    (Method::Obprm, Method::Gauss),
    (Method::Obprm, Method::Basic),
    (Method::Obprm, Method::Maprm),
    (Method::Basic, Method::Bridge),
    (Method::Basic, Method::Gauss),
    (Method::Basic, Method::Maprm),
];

/// Step sizes: Table 1 for the paper's scenes (MAPRM, which Table 1 lacks, takes
/// GaussPRM's), Table 1's Hook column divided by ten for the 2-D scenes and the boxes
/// scenes (MAPRM between GaussPRM and Bridge-Test), so that a run shows about ten steps
/// before it converges.
fn default_step(scene: &str, method: Method) -> u64 {
    let column = match scene {
        "hook" => [300, 50, 200, 150, 200],
        "maze" => [200, 50, 50, 50, 50],
        "serial-walls" => [400, 200, 100, 50, 100],
        _ => [30, 10, 20, 15, 20],
    };
    column[Method::ALL.iter().position(|&m| m == method).unwrap_or(0)]
}

fn step_sizes(scene: &str, text: &Option<String>) -> Result<HashMap<Method, u64>, CliError> {
    let mut sizes: HashMap<Method, u64> = Method::ALL
        .iter()
        .map(|&m| (m, default_step(scene, m)))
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

/// One Section 4 step of one run.
#[derive(Clone, Debug, serde::Serialize)]
struct StepPoint {
    nodes: u64,
    revealing: u64,
    trapped: u64,
    witness_queries: u64,
    coverage: f64,
    connectivity: f64,
    converged: bool,
}

/// The single-map figures of a Table 2/3 row, for one run.
#[derive(Clone, Debug, Default, serde::Serialize)]
struct MapRow {
    nodes: u64,
    validity_checks: u64,
    clearance_queries: u64,
    components: u64,
    usable_components: u64,
    witness_connectable: u64,
    witness_queries: u64,
    coverage: f64,
    connectivity: f64,
    converged: bool,
}

/// A map frozen for the pairwise comparisons.
struct Snapshot {
    row: MapRow,
    roadmap: Roadmap,
}

/// docs/metrics.md §3 figures of a pair, both directions.
#[derive(Clone, Copy, Debug, Default, serde::Serialize)]
pub(super) struct PairFigures {
    spanning_a_to_b: u64,
    spanning_b_to_a: u64,
    revealing_a_to_b: u64,
    trapped_a_to_b: u64,
    revealing_b_to_a: u64,
    trapped_b_to_a: u64,
}

type Space = dyn StateSpace + Send + Sync;

pub fn run(args: Args) -> Result<(), CliError> {
    let mut setup = parse_setup(
        &args.scene,
        if args.connect == "auto" {
            "all"
        } else {
            &args.connect
        },
        args.usable_fraction,
        &args.usable_basis,
        &args.criterion,
        args.max_attempts,
    )?;
    if args.connect == "auto" && setup.scene.as_boxes().is_none() {
        // Robot scenes: a local-planner call is a swept collision check, too dear for
        // all pairs within the time budget.
        setup.connect = Connect::Nearest(10);
    }
    for (value, name) in [
        (args.runs, "--runs"),
        (args.steps, "--steps"),
        (args.table2_nodes, "--table2-nodes"),
        (args.max_nodes, "--max-nodes"),
    ] {
        if value == 0 {
            return Err(CliError::bad_input(format!("{name}: must be at least 1")));
        }
    }
    if args.witnesses_per_method == 0 {
        return Err(CliError::bad_input(
            "--witnesses-per-method: must be at least 1",
        ));
    }
    let scene_key = builtin_key(&setup.scene.name);
    let sizes = step_sizes(scene_key, &args.step_sizes)?;
    let space: &Space = &*setup.scene.space;
    let started = Instant::now();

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

    let jobs: Vec<(Method, u64)> = Method::ALL
        .iter()
        .flat_map(|&m| (0..args.runs).map(move |r| (m, r)))
        .collect();
    let bar = progress(3 * jobs.len() as u64);
    let done = AtomicU64::new(0);
    let tick = || {
        bar.set_position(done.fetch_add(1, Ordering::Relaxed) + 1);
    };

    // Section 4.
    let evolution: Vec<Result<Vec<StepPoint>, CliError>> = jobs
        .par_iter()
        .map(|&(method, r)| {
            let out = evolve(
                &setup,
                space,
                method,
                args.seed + r,
                sizes[&method],
                args.steps,
                &uniform,
            );
            tick();
            out
        })
        .collect();
    let evolution: Vec<Vec<StepPoint>> = evolution.into_iter().collect::<Result<_, _>>()?;

    // Section 5: maps at 100 nodes and at convergence.
    let maps: Vec<Result<(Snapshot, Snapshot), CliError>> = jobs
        .par_iter()
        .map(|&(method, r)| {
            let out = build_maps(
                &setup,
                space,
                method,
                args.seed + r,
                sizes[&method],
                &args,
                &mix,
            );
            tick();
            out
        })
        .collect();
    let maps: Vec<(Snapshot, Snapshot)> = maps.into_iter().collect::<Result<_, _>>()?;
    let map_of = |method: Method, r: u64| {
        let i = jobs
            .iter()
            .position(|&j| j == (method, r))
            .expect("every job ran");
        &maps[i]
    };
    let pair_jobs: Vec<(usize, u64)> = (0..PAIRS.len())
        .flat_map(|p| (0..args.runs).map(move |r| (p, r)))
        .collect();
    let pair_results: Vec<Result<(PairFigures, PairFigures), CliError>> = pair_jobs
        .par_iter()
        .map(|&(p, r)| {
            let (a, b) = PAIRS[p];
            let (a2, a3) = map_of(a, r);
            let (b2, b3) = map_of(b, r);
            let basis = setup.usable_basis;
            let x = setup.usable_fraction;
            let out = pairwise(&space, &a2.roadmap, &b2.roadmap, x, basis)
                .and_then(|t2| Ok((t2, pairwise(&space, &a3.roadmap, &b3.roadmap, x, basis)?)));
            if r == 0 {
                for _ in 0..(jobs.len() / PAIRS.len()).max(1) {
                    tick();
                }
            }
            out
        })
        .collect();
    bar.finish_and_clear();
    let pair_results: Vec<(PairFigures, PairFigures)> =
        pair_results.into_iter().collect::<Result<_, _>>()?;
    let seconds = started.elapsed().as_secs_f64();

    // Gather.
    let rows = |pick: &dyn Fn(&(Snapshot, Snapshot)) -> &Snapshot| -> Vec<(Method, Vec<MapRow>)> {
        Method::ALL
            .iter()
            .map(|&m| {
                (
                    m,
                    (0..args.runs)
                        .map(|r| pick(map_of(m, r)).row.clone())
                        .collect(),
                )
            })
            .collect()
    };
    let table2_rows = rows(&|s| &s.0);
    let table3_rows = rows(&|s| &s.1);
    let pairs_of = |which: usize| -> Vec<Vec<PairFigures>> {
        (0..PAIRS.len())
            .map(|p| {
                (0..args.runs)
                    .map(|r| {
                        let i = pair_jobs.iter().position(|&j| j == (p, r)).expect("ran");
                        if which == 2 {
                            pair_results[i].0
                        } else {
                            pair_results[i].1
                        }
                    })
                    .collect()
            })
            .collect()
    };
    let table2_pairs = pairs_of(2);
    let table3_pairs = pairs_of(3);
    let mix_pairs = (mix.len() * mix.len().saturating_sub(1) / 2) as f64;

    let header = format!(
        "Scene: {} ({}-D). Runs: {} per method (seeds {}..={}). Connection: {}. Usable: at least {} of the {} component. Witnesses: {} per method ({} in all) for Tables 2 and 3; {} uniform for Section 4. Convergence: {}. Step sizes: {}. Figures are means over the runs (sd in the CSV/JSON). {:.1} s.",
        setup.scene.name,
        space.state_dimension(),
        args.runs,
        args.seed,
        args.seed + args.runs - 1,
        setup.connect,
        setup.usable_fraction,
        match setup.usable_basis {
            UsableBasis::Largest => "largest",
            UsableBasis::Total => "total (nodes)",
        },
        args.witnesses_per_method,
        mix.len(),
        uniform.len(),
        criterion_description(&setup.criterion),
        Method::ALL
            .iter()
            .map(|m| format!("{}={}", m.name(), sizes[m]))
            .collect::<Vec<_>>()
            .join(", "),
        seconds
    );
    let table2 = table_markdown(
        &format!("Table 2: each method at {} nodes", args.table2_nodes),
        &table2_rows,
        &table2_pairs,
        mix.len(),
        mix_pairs,
    );
    let table3 = table_markdown(
        &format!(
            "Table 3: each method at convergence or {} nodes",
            args.max_nodes
        ),
        &table3_rows,
        &table3_pairs,
        mix.len(),
        mix_pairs,
    );
    let section4 = section4_markdown(&jobs, &evolution, &sizes, args.steps);

    let json = serde_json::json!({
        "scene": setup.scene.name,
        "connect": setup.connect.to_string(),
        "runs": args.runs,
        "first_seed": args.seed,
        "step_sizes": Method::ALL.iter().map(|m| (m.name().to_string(), sizes[m])).collect::<HashMap<_, _>>(),
        "witnesses_section4": uniform.len(),
        "witnesses_section5": mix.len(),
        "seconds": seconds,
        "section4": Method::ALL.iter().map(|&m| {
            let runs: Vec<&Vec<StepPoint>> = jobs.iter().zip(&evolution).filter(|(j, _)| j.0 == m).map(|(_, e)| e).collect();
            (m.name().to_string(), serde_json::to_value(runs).unwrap_or_default())
        }).collect::<serde_json::Map<_, _>>(),
        "table2": table_json(&table2_rows, &table2_pairs, mix.len(), mix_pairs),
        "table3": table_json(&table3_rows, &table3_pairs, mix.len(), mix_pairs),
    });

    if let Some(dir) = &args.out {
        create_dir(dir)?;
        write_file(&dir.join("table2.md"), &table2)?;
        write_file(&dir.join("table3.md"), &table3)?;
        write_file(
            &dir.join("table2.csv"),
            &table_csv(&table2_rows, &table2_pairs, mix.len(), mix_pairs),
        )?;
        write_file(
            &dir.join("table3.csv"),
            &table_csv(&table3_rows, &table3_pairs, mix.len(), mix_pairs),
        )?;
        write_file(
            &dir.join("study.json"),
            &serde_json::to_string_pretty(&json).unwrap_or_default(),
        )?;
        write_file(&dir.join("section4.csv"), &section4_csv(&jobs, &evolution))?;
        write_file(&dir.join("section4.md"), &section4)?;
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
            let overview = Panel {
                title: "all methods (mean over runs)".into(),
                y_label: "mean over runs".into(),
                fixed_unit: false,
                series: Method::ALL
                    .iter()
                    .map(|&m| {
                        let runs: Vec<&Vec<StepPoint>> = jobs
                            .iter()
                            .zip(&evolution)
                            .filter(|(j, _)| j.0 == m)
                            .map(|(_, e)| e)
                            .collect();
                        let (means, _) = per_step(&runs, pick);
                        Series::line(
                            m.paper_name(),
                            means
                                .iter()
                                .enumerate()
                                .map(|(i, &y)| ((i + 1) as f64, y))
                                .collect(),
                        )
                    })
                    .collect(),
            };
            let panels: Vec<Panel> = std::iter::once(overview)
                .chain(Method::ALL.iter().map(|&m| {
                    let runs: Vec<&Vec<StepPoint>> = jobs
                        .iter()
                        .zip(&evolution)
                        .filter(|(j, _)| j.0 == m)
                        .map(|(_, e)| e)
                        .collect();
                    let (means, sds) = per_step(&runs, pick);
                    Panel {
                        title: format!("{} (step {})", m.paper_name(), sizes[&m]),
                        y_label: "mean over runs".into(),
                        fixed_unit: false,
                        series: vec![Series {
                            name: format!("mean +- sd, {} runs", runs.len()),
                            points: means
                                .iter()
                                .enumerate()
                                .map(|(i, &y)| ((i + 1) as f64, y))
                                .collect(),
                            band: Some(
                                means
                                    .iter()
                                    .zip(&sds)
                                    .map(|(m, s)| (m - s, m + s))
                                    .collect(),
                            ),
                        }],
                    }
                }))
                .collect();
            let svg = plot_panels(&format!("{}: {title}", setup.scene.name), "step", &panels)?;
            write_file(&dir.join(file), &svg)?;
        }
    }

    if args.json {
        crate::cli::outln!("{json}");
    } else {
        crate::cli::outln!("{header}\n\n{section4}\n{table2}\n{table3}");
    }
    Ok(())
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

/// A Section 4 run: `steps` steps of `step` nodes, whatever the monitor says.
fn evolve(
    setup: &Setup,
    space: &Space,
    method: Method,
    seed: u64,
    step: u64,
    steps: u64,
    uniform: &[Vec<f64>],
) -> Result<Vec<StepPoint>, CliError> {
    let config = setup.monitor_config(uniform.to_vec(), setup.criterion.clone())?;
    let mut monitor =
        Monitor::new(config, space).map_err(|e| CliError::bad_input(e.to_string()))?;
    let mut prm = Prm::new(space, method, &setup.settings, seed, setup.connect)
        .map_err(|e| CliError::bad_input(format!("{method}: {e}")))?;
    let mut points = Vec::new();
    for _ in 0..steps {
        let record = prm
            .step(step, &mut monitor)
            .map_err(|e| CliError::failure(format!("{method} seed {seed}: {e}")))?;
        let r = &record.report;
        points.push(StepPoint {
            nodes: r.figures.nodes,
            revealing: r.revealing,
            trapped: r.trapped,
            witness_queries: r.figures.witness_queries,
            coverage: r.figures.coverage,
            connectivity: r.figures.connectivity,
            converged: r.converged,
        });
    }
    Ok(points)
}

/// A Section 5 run: a first step to `table2_nodes` (Table 2), then steps of `step` until
/// the monitor says converged or `max_nodes` (Table 3).
fn build_maps(
    setup: &Setup,
    space: &Space,
    method: Method,
    seed: u64,
    step: u64,
    args: &Args,
    mix: &[Vec<f64>],
) -> Result<(Snapshot, Snapshot), CliError> {
    let criterion = setup.criterion.clone() | Criterion::node_cap(args.max_nodes);
    let config = setup.monitor_config(mix.to_vec(), criterion)?;
    let mut monitor =
        Monitor::new(config, space).map_err(|e| CliError::bad_input(e.to_string()))?;
    let mut prm = Prm::new(space, method, &setup.settings, seed, setup.connect)
        .map_err(|e| CliError::bad_input(format!("{method}: {e}")))?;
    let fail =
        |e: crate::sampling::PrmError| CliError::failure(format!("{method} seed {seed}: {e}"));
    let first = prm
        .step(args.table2_nodes.min(args.max_nodes), &mut monitor)
        .map_err(fail)?;
    let snapshot = |record: &crate::sampling::StepRecord, prm: &Prm<'_, Space>| Snapshot {
        row: MapRow {
            nodes: record.report.figures.nodes,
            validity_checks: record.sampler.validity_checks,
            clearance_queries: record.sampler.clearance_queries,
            components: record.report.figures.components,
            usable_components: record.report.figures.usable_components,
            witness_connectable: record.report.figures.witness_connectable,
            witness_queries: record.report.figures.witness_queries,
            coverage: record.report.figures.coverage,
            connectivity: record.report.figures.connectivity,
            converged: record.report.converged,
        },
        roadmap: prm.roadmap(),
    };
    let table2 = snapshot(&first, &prm);
    let mut last = first;
    while !monitor.should_stop() && prm.nodes() < args.max_nodes {
        last = prm
            .step(step.min(args.max_nodes - prm.nodes()), &mut monitor)
            .map_err(fail)?;
    }
    let table3 = snapshot(&last, &prm);
    Ok((table2, table3))
}

/// The docs/metrics.md §3 figures the tables print, both ways, from [`crate::compare::compare`]
/// (no witnesses: the tables' witness figures come from the monitors).
pub(super) fn pairwise<V: Visibility>(
    visibility: &V,
    a: &Roadmap,
    b: &Roadmap,
    x: f64,
    basis: UsableBasis,
) -> Result<PairFigures, CliError> {
    let c = crate::compare::compare(visibility, a, b, &[], x, basis)
        .map_err(|e| CliError::failure(format!("compare: {e}")))?;
    Ok(PairFigures {
        spanning_a_to_b: c.a_to_b.spanning,
        spanning_b_to_a: c.b_to_a.spanning,
        revealing_a_to_b: c.a_to_b.revealing,
        trapped_a_to_b: c.a_to_b.trapped,
        revealing_b_to_a: c.b_to_a.revealing,
        trapped_b_to_a: c.b_to_a.trapped,
    })
}

fn mean_sd(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    if values.is_empty() {
        return (0.0, 0.0);
    }
    let mean = values.iter().sum::<f64>() / n;
    let var = if values.len() > 1 {
        values.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / (n - 1.0)
    } else {
        0.0
    };
    (mean, var.sqrt())
}

fn per_step(runs: &[&Vec<StepPoint>], pick: fn(&StepPoint) -> f64) -> (Vec<f64>, Vec<f64>) {
    let steps = runs.iter().map(|r| r.len()).min().unwrap_or(0);
    (0..steps)
        .map(|s| mean_sd(&runs.iter().map(|r| pick(&r[s])).collect::<Vec<_>>()))
        .unzip()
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

fn row_values(r: &MapRow, w: usize, pairs: f64) -> [f64; 6] {
    [
        r.nodes as f64,
        r.validity_checks as f64,
        r.components as f64,
        r.usable_components as f64,
        100.0 * r.witness_connectable as f64 / w.max(1) as f64,
        100.0 * r.witness_queries as f64 / pairs.max(1.0),
    ]
}

fn column_stats<const N: usize>(values: &[[f64; N]]) -> [(f64, f64); N] {
    std::array::from_fn(|i| mean_sd(&values.iter().map(|v| v[i]).collect::<Vec<_>>()))
}

fn table_markdown(
    title: &str,
    rows: &[(Method, Vec<MapRow>)],
    pairs: &[Vec<PairFigures>],
    w: usize,
    w_pairs: f64,
) -> String {
    let mut s = format!(
        "### {title}\n\n| {} |\n|{}\n",
        ROW_COLUMNS.join(" | "),
        "---|".repeat(ROW_COLUMNS.len())
    );
    for (method, runs) in rows {
        let stats = column_stats(
            &runs
                .iter()
                .map(|r| row_values(r, w, w_pairs))
                .collect::<Vec<_>>(),
        );
        let converged = runs.iter().filter(|r| r.converged).count();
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
            if converged > 0 && converged < runs.len() {
                format!(" <!-- {converged} of {} runs converged -->", runs.len())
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
    for ((a, b), runs) in PAIRS.iter().zip(pairs) {
        let stats = column_stats(&runs.iter().map(pair_values).collect::<Vec<_>>());
        let cells: Vec<String> = stats.iter().map(|(m, _)| format!("{m:.1}")).collect();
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

fn table_csv(
    rows: &[(Method, Vec<MapRow>)],
    pairs: &[Vec<PairFigures>],
    w: usize,
    w_pairs: f64,
) -> String {
    let mut s = String::from("kind,a,b,figure,mean,sd,runs\n");
    let names = [
        "nodes",
        "cd_nodegen",
        "components",
        "usable_components",
        "witness_connectable_percent",
        "witness_queries_percent",
    ];
    for (method, runs) in rows {
        let stats = column_stats(
            &runs
                .iter()
                .map(|r| row_values(r, w, w_pairs))
                .collect::<Vec<_>>(),
        );
        for (name, (m, sd)) in names.iter().zip(stats) {
            let _ = writeln!(s, "map,{},,{name},{m},{sd},{}", method.name(), runs.len());
        }
    }
    let pair_names = [
        "spanning_a_to_b",
        "spanning_b_to_a",
        "revealing_a_to_b",
        "trapped_a_to_b",
        "revealing_b_to_a",
        "trapped_b_to_a",
    ];
    for ((a, b), runs) in PAIRS.iter().zip(pairs) {
        let stats = column_stats(&runs.iter().map(pair_values).collect::<Vec<_>>());
        for (name, (m, sd)) in pair_names.iter().zip(stats) {
            let _ = writeln!(
                s,
                "pair,{},{},{name},{m},{sd},{}",
                a.name(),
                b.name(),
                runs.len()
            );
        }
    }
    s
}

fn table_json(
    rows: &[(Method, Vec<MapRow>)],
    pairs: &[Vec<PairFigures>],
    w: usize,
    w_pairs: f64,
) -> serde_json::Value {
    serde_json::json!({
        "witnesses": w,
        "witness_pairs": w_pairs,
        "maps": rows.iter().map(|(m, runs)| serde_json::json!({"method": m.name(), "runs": runs})).collect::<Vec<_>>(),
        "pairs": PAIRS.iter().zip(pairs).map(|((a, b), runs)| serde_json::json!({"a": a.name(), "b": b.name(), "runs": runs})).collect::<Vec<_>>(),
    })
}

fn section4_markdown(
    jobs: &[(Method, u64)],
    evolution: &[Vec<StepPoint>],
    sizes: &HashMap<Method, u64>,
    steps: u64,
) -> String {
    let mut s = format!(
        "### Section 4: evolution over {steps} steps (mean over runs)\n\n| Method | Step | Runs converged | Mean first converged step | Revealing, step 1 | Revealing, last | Trapped, max mean | Witness queries, last | Coverage, last |\n|---|---|---|---|---|---|---|---|---|\n"
    );
    for &m in &Method::ALL {
        let runs: Vec<&Vec<StepPoint>> = jobs
            .iter()
            .zip(evolution)
            .filter(|(j, _)| j.0 == m)
            .map(|(_, e)| e)
            .collect();
        let firsts: Vec<f64> = runs
            .iter()
            .filter_map(|r| r.iter().position(|p| p.converged).map(|i| (i + 1) as f64))
            .collect();
        let (rev, _) = per_step(&runs, |p| p.revealing as f64);
        let (trap, _) = per_step(&runs, |p| p.trapped as f64);
        let (wq, _) = per_step(&runs, |p| p.witness_queries as f64);
        let (cov, _) = per_step(&runs, |p| p.coverage);
        let _ = writeln!(
            s,
            "| {} | {} | {} of {} | {} | {:.1} | {:.1} | {:.1} | {:.0} | {:.3} |",
            m.paper_name(),
            sizes[&m],
            firsts.len(),
            runs.len(),
            if firsts.is_empty() {
                "-".to_string()
            } else {
                format!("{:.1}", mean_sd(&firsts).0)
            },
            rev.first().copied().unwrap_or(0.0),
            rev.last().copied().unwrap_or(0.0),
            trap.iter().copied().fold(0.0, f64::max),
            wq.last().copied().unwrap_or(0.0),
            cov.last().copied().unwrap_or(0.0),
        );
    }
    s
}

fn section4_csv(jobs: &[(Method, u64)], evolution: &[Vec<StepPoint>]) -> String {
    let mut s = String::from(
        "method,step,runs,nodes_mean,revealing_mean,revealing_sd,trapped_mean,trapped_sd,witness_queries_mean,witness_queries_sd,coverage_mean,connectivity_mean,converged_runs\n",
    );
    for &m in &Method::ALL {
        let runs: Vec<&Vec<StepPoint>> = jobs
            .iter()
            .zip(evolution)
            .filter(|(j, _)| j.0 == m)
            .map(|(_, e)| e)
            .collect();
        let steps = runs.iter().map(|r| r.len()).min().unwrap_or(0);
        for i in 0..steps {
            let col = |f: fn(&StepPoint) -> f64| {
                mean_sd(&runs.iter().map(|r| f(&r[i])).collect::<Vec<_>>())
            };
            let (nodes, _) = col(|p| p.nodes as f64);
            let (rm, rs) = col(|p| p.revealing as f64);
            let (tm, ts) = col(|p| p.trapped as f64);
            let (qm, qs) = col(|p| p.witness_queries as f64);
            let (cm, _) = col(|p| p.coverage);
            let (nm, _) = col(|p| p.connectivity);
            let conv = runs.iter().filter(|r| r[i].converged).count();
            let _ = writeln!(
                s,
                "{},{},{},{nodes},{rm},{rs},{tm},{ts},{qm},{qs},{cm},{nm},{conv}",
                m.name(),
                i + 1,
                runs.len()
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
