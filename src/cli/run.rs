//! `roadmap-monitor run`: grow a PRM with one sampler, watch it with the monitor, stop
//! at convergence, print a summary and optionally write the run's files.

use super::CliError;
use crate::catalogue::LoadedScene;
use crate::sampling::{
    Connect, Method, Prm, SampleError, SamplerSettings, StepRecord, Stop, sample_nodes,
};
use crate::space::StateSpace;
use crate::{Criterion, Monitor, MonitorConfig, UsableBasis};
use plotters::prelude::*;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The scene `run` and `study` use when none is named.
pub const DEFAULT_SCENE: &str = "hook-2d";

/// Seed of the uniform witnesses unless `--witness-seed` says otherwise.
pub const DEFAULT_WITNESS_SEED: u64 = 20_050_012;

#[derive(clap::Args, Debug)]
pub struct Args {
    /// Scene: a built-in name or a scene file.
    #[arg(long, default_value = DEFAULT_SCENE)]
    pub scene: String,
    /// Node generation method: basic, obprm, gauss, bridge or maprm.
    #[arg(long, default_value = "basic")]
    pub sampler: String,
    /// Seed of the sampler's generator.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Nodes per step (one checkpoint per step).
    #[arg(long, default_value_t = 50)]
    pub step: u64,
    /// Stop at this many nodes if not converged before.
    #[arg(long, default_value_t = 5000)]
    pub max_nodes: u64,
    /// Connection strategy: all, knn:K or radius:R.
    #[arg(long, default_value = "knn:10")]
    pub connect: String,
    /// Uniform witnesses sampled from C-free.
    #[arg(long, default_value_t = 100)]
    pub witness_count: usize,
    /// Seed of the witnesses.
    #[arg(long, default_value_t = DEFAULT_WITNESS_SEED)]
    pub witness_seed: u64,
    #[command(flatten)]
    pub usable: super::common::UsableArgs,
    #[command(flatten)]
    pub criterion: super::common::CriterionChoice,
    /// Attempts per node before a sampler gives up.
    #[arg(long, default_value_t = 100_000)]
    pub max_attempts: u64,
    /// Write metrics.csv, metrics.jsonl, roadmap.json, evolution.svg and run.mcap (the
    /// run's events and checkpoint reports as an MCAP recording) here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print the summary as one JSON object.
    #[arg(long)]
    pub json: bool,
}

/// Parsed and checked options shared by `run` and `study`.
pub(super) struct Setup {
    pub scene: LoadedScene,
    pub connect: Connect,
    pub settings: SamplerSettings,
    pub usable_fraction: f64,
    pub usable_basis: UsableBasis,
    pub criterion: Criterion,
    pub confidence: f64,
}

pub(super) fn parse_setup(
    scene: &str,
    connect: &str,
    usable: &super::common::UsableArgs,
    criterion: &super::common::CriterionChoice,
    max_attempts: u64,
) -> Result<Setup, CliError> {
    let scene = super::common::scene(scene)?;
    let connect: Connect = connect
        .parse()
        .map_err(|e| CliError::bad_input(format!("--connect: {e}")))?;
    let confidence = criterion.confidence_or(crate::DEFAULT_CONFIDENCE)?;
    let criterion = criterion.resolve(Criterion::default())?;
    if max_attempts == 0 {
        return Err(CliError::bad_input("--max-attempts: must be at least 1"));
    }
    let settings = SamplerSettings {
        max_attempts,
        // The clearance of the reference space ignores its bounds; the robot scenes
        // have walls of their own.
        bounds_as_walls: scene.as_boxes().is_some(),
        // The robot scenes' local planner keeps a safety margin that `is_valid` does not:
        // keep only nodes it can leave.
        local_planner_check: scene.as_boxes().is_none(),
        ..SamplerSettings::default()
    };
    Ok(Setup {
        scene,
        connect,
        settings,
        usable_fraction: usable.usable_fraction,
        usable_basis: usable.usable_basis,
        criterion,
        confidence,
    })
}

pub(super) fn parse_method(name: &str) -> Result<Method, CliError> {
    name.parse()
        .map_err(|e| CliError::bad_input(format!("--sampler: {e}")))
}

/// Witnesses drawn with `method`; a sampler that gives up is the input's fault.
pub(super) fn witnesses(
    space: &dyn StateSpace,
    method: Method,
    settings: &SamplerSettings,
    count: usize,
    seed: u64,
    option: &str,
) -> Result<Vec<Vec<f64>>, CliError> {
    super::common::check_count(option, count as u64, 0, super::common::MAX_WITNESS_COUNT)?;
    sample_nodes(space, method, settings, count, seed).map_err(|e| match e {
        SampleError::GaveUp { .. } => CliError::bad_input(format!(
            "{option}: cannot sample {count} witnesses with {} ({e})",
            method.paper_name()
        )),
        other => CliError::bad_input(format!("{option}: {other}")),
    })
}

impl Setup {
    pub(super) fn monitor_config(
        &self,
        witnesses: Vec<Vec<f64>>,
        criterion: Criterion,
    ) -> Result<MonitorConfig, CliError> {
        MonitorConfig::builder(self.scene.space.state_dimension())
            .usable_fraction(self.usable_fraction)
            .usable_basis(self.usable_basis)
            .witnesses(witnesses)
            .criterion(criterion)
            .confidence(self.confidence)
            .build()
            .map_err(|e| CliError::bad_input(e.to_string()))
    }
}

pub fn run(args: Args) -> Result<(), CliError> {
    let method = parse_method(&args.sampler)?;
    let setup = parse_setup(
        &args.scene,
        &args.connect,
        &args.usable,
        &args.criterion,
        args.max_attempts,
    )?;
    if args.step == 0 {
        return Err(CliError::bad_input("--step: must be at least 1 node"));
    }
    if args.max_nodes == 0 {
        return Err(CliError::bad_input("--max-nodes: must be at least 1 node"));
    }
    let space: &dyn StateSpace = &*setup.scene.space;
    let witnesses = witnesses(
        space,
        Method::Basic,
        &setup.settings,
        args.witness_count,
        args.witness_seed,
        "--witness-count",
    )?;
    let config = setup.monitor_config(witnesses, setup.criterion.clone())?;
    let mut monitor =
        Monitor::new(config, space).map_err(|e| CliError::bad_input(e.to_string()))?;
    let mut prm = Prm::new(space, method, &setup.settings, args.seed, setup.connect)
        .map_err(|e| CliError::bad_input(format!("--sampler {method}: {e}")))?;

    let bar = progress_bar(args.max_nodes);
    let started = Instant::now();
    let result = prm.run(&mut monitor, args.step, args.max_nodes, |record| {
        let f = &record.report.figures;
        bar.set_position(f.nodes);
        bar.set_message(format!(
            "cov {:.2} conn {:.2} rev {}/{} CCs {}",
            f.coverage,
            f.connectivity,
            record.report.revealing,
            record.report.new_nodes,
            f.components
        ));
    });
    bar.finish_and_clear();
    let (steps, stop) = result.map_err(|e| CliError::failure(e.to_string()))?;
    let seconds = started.elapsed().as_secs_f64();

    if let Some(dir) = &args.out {
        write_outputs(dir, method, &steps, &prm)?;
        #[cfg(feature = "mcap")]
        {
            let header = crate::log::LogHeader::new(monitor.config().clone())
                .with_scene(setup.scene.name.clone(), setup.scene.fingerprint);
            write_recording(&dir.join("run.mcap"), &header, &steps, &prm)?;
        }
    }
    let last = steps
        .last()
        .expect("max_nodes >= 1 makes at least one step");
    let summary = summary_json(
        &args,
        &setup,
        method,
        last,
        &stop,
        steps.len(),
        (seconds, prm.monitor_seconds()),
        &monitor,
    );
    if args.json {
        crate::cli::outln!("{summary}");
    } else {
        print_summary(&summary);
    }
    Ok(())
}

fn progress_bar(len: u64) -> indicatif::ProgressBar {
    if !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(len);
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{elapsed_precise} [{bar:30}] {pos}/{len} nodes  {msg}",
    ) {
        bar.set_style(style.progress_chars("=> "));
    }
    bar
}

#[allow(clippy::too_many_arguments)]
fn summary_json<V: crate::Visibility>(
    args: &Args,
    setup: &Setup,
    method: Method,
    last: &StepRecord,
    stop: &Stop,
    steps: usize,
    (seconds, monitor_seconds): (f64, f64),
    monitor: &Monitor<V>,
) -> serde_json::Value {
    let mut map = serde_json::Map::new();
    map.insert("scene".into(), setup.scene.name.clone().into());
    map.insert("sampler".into(), method.name().into());
    map.insert("seed".into(), args.seed.into());
    map.insert("connect".into(), setup.connect.to_string().into());
    map.insert("step".into(), args.step.into());
    map.insert("checkpoints".into(), (steps as u64).into());
    if let serde_json::Value::Object(report) = last.report.to_json() {
        map.extend(report);
    }
    map.insert("stop".into(), stop.to_string().into());
    map.insert("converged".into(), monitor.converged().into());
    map.insert(
        "validity_checks".into(),
        last.sampler.validity_checks.into(),
    );
    map.insert(
        "clearance_queries".into(),
        last.sampler.clearance_queries.into(),
    );
    map.insert(
        "local_planner_calls".into(),
        last.local_planner_calls.into(),
    );
    map.insert("seconds".into(), seconds.into());
    // The monitor's share of the run: time inside its calls, over the whole run.
    map.insert("monitor_s".into(), monitor_seconds.into());
    let share = if seconds > 0.0 {
        (monitor_seconds / seconds).min(1.0)
    } else {
        0.0
    };
    map.insert("monitor_share".into(), share.into());
    serde_json::Value::Object(map)
}

fn print_summary(s: &serde_json::Value) {
    let text = |key: &str| s[key].as_str().unwrap_or_default().to_string();
    crate::cli::outln!(
        "{} on {} (seed {}, connect {}, step {}): {} after {} checkpoints",
        text("sampler"),
        text("scene"),
        s["seed"],
        text("connect"),
        s["step"],
        text("stop"),
        s["checkpoints"]
    );
    crate::cli::outln!(
        "  nodes {}  edges {}  components {} (usable {}, largest {})",
        s["nodes"],
        s["edges"],
        s["components"],
        s["usable_components"],
        s["largest_component"]
    );
    let f = |key: &str| s[key].as_f64().unwrap_or(0.0);
    crate::cli::outln!(
        "  coverage {:.3} [{:.3}, {:.3}] ({} of {} witnesses)  connectivity {:.3} [{:.3}, {:.3}] ({} queries)",
        f("coverage"),
        f("coverage_low"),
        f("coverage_high"),
        s["witness_connectable"],
        s["witnesses"],
        f("connectivity"),
        f("connectivity_low"),
        f("connectivity_high"),
        s["witness_queries"]
    );
    crate::cli::outln!(
        "  last step: revealing {} trapped {} of {} new; converged {}",
        s["revealing"],
        s["trapped"],
        s["new_nodes"],
        s["converged"]
    );
    crate::cli::outln!(
        "  #CD NodeGen {}  clearance queries {}  local planner {}  monitor queries {}  {:.2} s",
        s["validity_checks"],
        s["clearance_queries"],
        s["local_planner_calls"],
        s["oracle_calls"],
        s["seconds"].as_f64().unwrap_or(0.0)
    );
    println!(
        "  monitor {:.2} s of the run's {:.2} s ({:.0}%)",
        s["monitor_s"].as_f64().unwrap_or(0.0),
        s["seconds"].as_f64().unwrap_or(0.0),
        100.0 * s["monitor_share"].as_f64().unwrap_or(0.0)
    );
    let rest = unprinted_report_fields(s);
    if !rest.is_empty() {
        crate::cli::outln!("  {rest}");
    }
}

/// The report's fields that the lines above do not print (with their `checkpoint` and
/// `stopped_by`, shown as the checkpoint count and the stop), as `name value` pairs: a
/// field added to the report shows in the summary without more code.
fn unprinted_report_fields(s: &serde_json::Value) -> String {
    crate::report_fields()
        .into_iter()
        .filter(|f| !summary_printed().contains(&f.name.as_str()) && f.name != "stopped_by")
        .map(|f| format!("{} {}", f.name, s[&f.name]))
        .collect::<Vec<_>>()
        .join("  ")
}

/// The report's fields that the summary's own lines print.
fn summary_printed() -> Vec<&'static str> {
    "checkpoint nodes edges components usable_components largest_component coverage \
     coverage_low coverage_high witness_connectable witnesses connectivity connectivity_low \
     connectivity_high witness_queries revealing trapped new_nodes converged oracle_calls"
        .split_whitespace()
        .collect()
}

/// The columns of metrics.csv: every field of the report, in its order, then what the
/// sampler adds (`step_json`).
fn csv_columns() -> Vec<String> {
    crate::report_fields()
        .into_iter()
        .map(|f| f.name)
        .chain(
            [
                "validity_checks",
                "clearance_queries",
                "local_planner_calls",
            ]
            .map(String::from),
        )
        .collect()
}

fn step_json(method: Method, record: &StepRecord) -> serde_json::Value {
    let mut line = record.report.to_json();
    if let serde_json::Value::Object(map) = &mut line {
        map.insert("sampler".into(), method.name().into());
        map.insert(
            "validity_checks".into(),
            record.sampler.validity_checks.into(),
        );
        map.insert(
            "clearance_queries".into(),
            record.sampler.clearance_queries.into(),
        );
        map.insert(
            "local_planner_calls".into(),
            record.local_planner_calls.into(),
        );
    }
    line
}

fn csv_cell(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::Null => String::new(),
        serde_json::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

pub(super) fn write_file(path: &Path, text: &str) -> Result<(), CliError> {
    std::fs::write(path, text)
        .map_err(|e| CliError::failure(format!("{}: cannot write: {e}", path.display())))
}

pub(super) fn create_dir(dir: &Path) -> Result<(), CliError> {
    std::fs::create_dir_all(dir)
        .map_err(|e| CliError::failure(format!("{}: cannot create: {e}", dir.display())))
}

/// Writes the run as an MCAP recording at `path`: the events the monitor was given, in
/// its order (node `id`, then its edges, from the driver's roadmap), and each step's
/// checkpoint with its report. Written after the run, so that recording costs the
/// run's timing nothing; `replay` of the file gives the run's reports. O(roadmap).
#[cfg(feature = "mcap")]
fn write_recording(
    path: &Path,
    header: &crate::log::LogHeader,
    steps: &[StepRecord],
    prm: &Prm<'_, dyn StateSpace + '_>,
) -> Result<(), CliError> {
    use crate::log::EventRecorder;
    let failed = |e: crate::log::RecordError| CliError::failure(format!("{}: {e}", path.display()));
    let mut recorder = crate::log::McapRecorder::create(path, header).map_err(failed)?;
    let edges = prm.edges();
    let mut next_edge = 0;
    let mut checkpoints = steps.iter().peekable();
    let mut neighbours = Vec::new();
    for id in 0..prm.nodes() {
        let q = prm
            .configuration(id)
            .expect("ids below nodes() have configurations");
        recorder.record_node(id, q).map_err(failed)?;
        neighbours.clear();
        while let Some(&(other, _)) = edges.get(next_edge).filter(|(_, to)| *to == id) {
            neighbours.push(other);
            next_edge += 1;
        }
        recorder.record_edges(id, &neighbours).map_err(failed)?;
        while let Some(step) = checkpoints.next_if(|s| s.report.figures.nodes == id + 1) {
            recorder.record_checkpoint(&step.report).map_err(failed)?;
        }
    }
    for step in checkpoints {
        recorder.record_checkpoint(&step.report).map_err(failed)?;
    }
    recorder.finish().map_err(failed)?;
    Ok(())
}

fn write_outputs(
    dir: &Path,
    method: Method,
    steps: &[StepRecord],
    prm: &Prm<'_, dyn StateSpace + '_>,
) -> Result<(), CliError> {
    create_dir(dir)?;
    let lines: Vec<serde_json::Value> = steps.iter().map(|r| step_json(method, r)).collect();
    let columns = csv_columns();
    let mut csv = columns.join(",");
    csv.push('\n');
    let mut jsonl = String::new();
    for line in &lines {
        let cells: Vec<String> = columns.iter().map(|c| csv_cell(&line[c])).collect();
        csv.push_str(&cells.join(","));
        csv.push('\n');
        jsonl.push_str(&line.to_string());
        jsonl.push('\n');
    }
    write_file(&dir.join("metrics.csv"), &csv)?;
    write_file(&dir.join("metrics.jsonl"), &jsonl)?;
    write_file(&dir.join("roadmap.json"), &prm.roadmap_json().to_string())?;
    let nodes: Vec<f64> = steps
        .iter()
        .map(|r| r.report.figures.nodes as f64)
        .collect();
    let series = |f: &dyn Fn(&StepRecord) -> f64| -> Vec<(f64, f64)> {
        nodes.iter().copied().zip(steps.iter().map(f)).collect()
    };
    let panels = vec![
        Panel {
            title: "coverage and connectivity".into(),
            y_label: "fraction of witnesses / queries".into(),
            fixed_unit: true,
            series: vec![
                Series::line("coverage", series(&|r| r.report.figures.coverage)).with_band(
                    steps
                        .iter()
                        .map(|r| {
                            (
                                r.report.figures.coverage_low,
                                r.report.figures.coverage_high,
                            )
                        })
                        .collect(),
                ),
                Series::line("connectivity", series(&|r| r.report.figures.connectivity)).with_band(
                    steps
                        .iter()
                        .map(|r| {
                            let f = &r.report.figures;
                            (f.connectivity_low, f.connectivity_high)
                        })
                        .collect(),
                ),
            ],
        },
        Panel {
            title: "revealing nodes per step".into(),
            y_label: "nodes".into(),
            fixed_unit: false,
            series: vec![Series::line(
                "revealing",
                series(&|r| r.report.revealing as f64),
            )],
        },
        Panel {
            title: "trapped nodes per step".into(),
            y_label: "nodes".into(),
            fixed_unit: false,
            series: vec![Series::line(
                "trapped",
                series(&|r| r.report.trapped as f64),
            )],
        },
    ];
    let title = format!("{} evolution", method.paper_name());
    let svg = plot_panels(&title, "nodes", &panels)?;
    write_file(&dir.join("evolution.svg"), &svg)
}

/// One curve, optionally with a band (low, high) per point: an interval, or mean +- sd,
/// drawn as a shaded area.
pub(super) struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
    pub band: Option<Vec<(f64, f64)>>,
    /// Points drawn as rings on the curve (where a criterion stopped).
    pub marks: Vec<(f64, f64)>,
}

impl Series {
    pub(super) fn line(name: &str, points: Vec<(f64, f64)>) -> Self {
        Self {
            name: name.to_string(),
            points,
            band: None,
            marks: Vec::new(),
        }
    }

    pub(super) fn with_marks(mut self, marks: Vec<(f64, f64)>) -> Self {
        self.marks = marks;
        self
    }

    pub(super) fn with_band(mut self, band: Vec<(f64, f64)>) -> Self {
        self.band = Some(band);
        self
    }
}

/// One chart of a figure.
pub(super) struct Panel {
    pub title: String,
    pub y_label: String,
    /// The y axis is [0, 1] (fractions).
    pub fixed_unit: bool,
    pub series: Vec<Series>,
}

const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(23, 190, 207),
];

/// An SVG with the panels stacked, drawn by plotters' SVG backend (text is written as
/// SVG text elements, so no font library is needed).
pub(super) fn plot_panels(
    title: &str,
    x_label: &str,
    panels: &[Panel],
) -> Result<String, CliError> {
    let mut svg = String::new();
    let height = 60 + 300 * panels.len() as u32;
    {
        let root = SVGBackend::with_string(&mut svg, (900, height)).into_drawing_area();
        let fail = |e: &dyn std::fmt::Display| CliError::failure(format!("plot: {e}"));
        root.fill(&WHITE).map_err(|e| fail(&e))?;
        let root = root
            .titled(title, ("sans-serif", 22))
            .map_err(|e| fail(&e))?;
        let areas = root.split_evenly((panels.len().max(1), 1));
        for (panel, area) in panels.iter().zip(areas.iter()) {
            let x_max = panel
                .series
                .iter()
                .flat_map(|s| s.points.iter().map(|p| p.0))
                .fold(1.0f64, f64::max);
            let y_max = if panel.fixed_unit {
                1.0
            } else {
                panel
                    .series
                    .iter()
                    .flat_map(|s| {
                        s.points
                            .iter()
                            .enumerate()
                            .map(move |(i, p)| s.band.as_ref().map_or(p.1, |b| b[i].1.max(p.1)))
                    })
                    .fold(1.0f64, f64::max)
                    * 1.05
            };
            let mut chart = ChartBuilder::on(area)
                .caption(&panel.title, ("sans-serif", 16))
                .margin(12)
                .x_label_area_size(36)
                .y_label_area_size(56)
                .build_cartesian_2d(0f64..x_max, 0f64..y_max)
                .map_err(|e| fail(&e))?;
            chart
                .configure_mesh()
                .x_desc(x_label)
                .y_desc(&panel.y_label)
                .light_line_style(WHITE.mix(0.0))
                .draw()
                .map_err(|e| fail(&e))?;
            for (i, series) in panel.series.iter().enumerate() {
                let color = PALETTE[i % PALETTE.len()];
                chart
                    .draw_series(LineSeries::new(
                        series.points.iter().copied(),
                        color.stroke_width(2),
                    ))
                    .map_err(|e| fail(&e))?
                    .label(series.name.clone())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
                    });
                chart
                    .draw_series(
                        series
                            .marks
                            .iter()
                            .map(|&p| Circle::new(p, 6, BLACK.stroke_width(2))),
                    )
                    .map_err(|e| fail(&e))?;
                if let Some(band) = &series.band {
                    let xs = series.points.iter().map(|p| p.0);
                    let upper = xs.clone().zip(band.iter().map(|b| b.1));
                    let lower = xs.zip(band.iter().map(|b| b.0.max(0.0))).rev();
                    let outline: Vec<(f64, f64)> = upper.chain(lower).collect();
                    chart
                        .draw_series(std::iter::once(Polygon::new(
                            outline,
                            color.mix(0.2).filled(),
                        )))
                        .map_err(|e| fail(&e))?;
                }
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.8))
                .border_style(BLACK)
                .position(SeriesLabelPosition::UpperRight)
                .draw()
                .map_err(|e| fail(&e))?;
        }
        root.present().map_err(|e| fail(&e))?;
    }
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every field of the report is a column of metrics.csv, and every column is filled
    /// by the line a step writes.
    #[test]
    fn the_csv_has_every_report_field() {
        let columns = csv_columns();
        for field in crate::report_fields() {
            assert!(
                columns.contains(&field.name),
                "metrics.csv lacks the report's {}",
                field.name
            );
        }
        assert_eq!(columns.len(), crate::report_fields().len() + 3);
    }

    /// The summary prints every field of the report: the lines name real fields, and the
    /// last line takes the others.
    #[test]
    fn the_summary_shows_every_report_field() {
        let report = crate::CheckpointReport::default().to_json();
        let rest = unprinted_report_fields(&report);
        assert!(rest.starts_with("efficiency 0.0"), "{rest}");
        let names: Vec<String> = crate::report_fields().into_iter().map(|f| f.name).collect();
        let shown = |name: &str| {
            summary_printed().contains(&name) || name == "stopped_by" || rest.contains(name)
        };
        assert!(names.iter().all(|n| shown(n)));
        assert!(
            summary_printed()
                .iter()
                .all(|p| names.iter().any(|n| n == p))
        );
    }
}
