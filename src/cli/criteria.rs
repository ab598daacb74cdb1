//! `roadmap-monitor criteria`: many stopping rules tried on one recorded run.
//!
//! The run is replayed once; every rule is then judged on prefixes of the checkpoint
//! history (`Criterion::evaluate(&history[..i])`), so a grid of G rules over C checkpoints
//! costs one replay plus O(G x C x window). The grid syntax is in docs/criteria-grid.md.

use super::CliError;
use super::convert::{RunSettings, events_error};
use crate::{CheckpointReport, Monitor};
use std::fmt::Write as _;
use std::path::PathBuf;

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    Csv,
    Markdown,
    Json,
}

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub settings: RunSettings,
    /// The recorded run: JSON lines, a binary log or an MCAP recording.
    #[arg(long)]
    pub events: PathBuf,
    /// A grid of rules, e.g. "window=2,3,4;eps=0.005,0.01,0.02;rho=0.02,0.05,0.1"
    /// (cartesian product; see docs/criteria-grid.md). May be repeated; none means the
    /// run's own criterion.
    #[arg(long)]
    pub grid: Vec<String>,
    /// Output format.
    #[arg(long, value_enum, default_value = "markdown")]
    pub format: Format,
    /// Write the table to this file instead of standard output.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Same as --format json: one JSON object per rule.
    #[arg(long)]
    pub json: bool,
}

pub use crate::sweep::{GridRule, MAX_GRID_RULES, MAX_KEY_VALUES, parse_grid, parse_grids};

/// What one rule would have done on the run.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Outcome {
    pub rule: String,
    pub stopped: bool,
    pub converged: bool,
    pub stop_checkpoint: Option<u64>,
    pub stop_nodes: u64,
    pub stop_coverage: f64,
    pub stop_connectivity: f64,
    pub stop_oracle_calls: u64,
    pub end_checkpoint: u64,
    pub end_nodes: u64,
    pub end_coverage: f64,
    pub end_connectivity: f64,
    pub end_oracle_calls: u64,
    pub nodes_saved: u64,
    pub nodes_saved_fraction: f64,
    pub coverage_cost: f64,
    pub connectivity_cost: f64,
}

/// Judges `rule` on every prefix of the run's history; the first prefix where it holds
/// is where it would have stopped (a rule that never holds runs to the end).
pub fn outcome(
    rule: &GridRule,
    reports: &[CheckpointReport],
    history: &[crate::CheckpointStats],
) -> Outcome {
    let end = reports.last().expect("at least one checkpoint");
    let stop = (1..=history.len())
        .map(|i| (i, rule.criterion.evaluate(&history[..i])))
        .find(|(_, v)| v.holds);
    let (at, converged) = match &stop {
        Some((i, v)) => (&reports[i - 1], v.converged),
        None => (end, false),
    };
    let f = &at.figures;
    let e = &end.figures;
    Outcome {
        rule: rule.label.clone(),
        stopped: stop.is_some(),
        converged,
        stop_checkpoint: stop.as_ref().map(|(i, _)| *i as u64),
        stop_nodes: f.nodes,
        stop_coverage: f.coverage,
        stop_connectivity: f.connectivity,
        stop_oracle_calls: at.oracle_calls,
        end_checkpoint: end.checkpoint,
        end_nodes: e.nodes,
        end_coverage: e.coverage,
        end_connectivity: e.connectivity,
        end_oracle_calls: end.oracle_calls,
        nodes_saved: e.nodes - f.nodes,
        nodes_saved_fraction: if e.nodes == 0 {
            0.0
        } else {
            (e.nodes - f.nodes) as f64 / e.nodes as f64
        },
        coverage_cost: e.coverage - f.coverage,
        connectivity_cost: e.connectivity - f.connectivity,
    }
}

const COLUMNS: [&str; 17] = [
    "rule",
    "stopped",
    "converged",
    "stop_checkpoint",
    "stop_nodes",
    "stop_coverage",
    "stop_connectivity",
    "stop_oracle_calls",
    "end_checkpoint",
    "end_nodes",
    "end_coverage",
    "end_connectivity",
    "end_oracle_calls",
    "nodes_saved",
    "nodes_saved_fraction",
    "coverage_cost",
    "connectivity_cost",
];

fn cells(o: &Outcome, float: impl Fn(f64) -> String) -> Vec<String> {
    vec![
        o.rule.clone(),
        o.stopped.to_string(),
        o.converged.to_string(),
        o.stop_checkpoint.map_or(String::new(), |c| c.to_string()),
        o.stop_nodes.to_string(),
        float(o.stop_coverage),
        float(o.stop_connectivity),
        o.stop_oracle_calls.to_string(),
        o.end_checkpoint.to_string(),
        o.end_nodes.to_string(),
        float(o.end_coverage),
        float(o.end_connectivity),
        o.end_oracle_calls.to_string(),
        o.nodes_saved.to_string(),
        float(o.nodes_saved_fraction),
        float(o.coverage_cost),
        float(o.connectivity_cost),
    ]
}

fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

pub fn render(outcomes: &[Outcome], format: Format) -> String {
    let mut out = String::new();
    match format {
        Format::Csv => {
            out.push_str(&COLUMNS.join(","));
            out.push('\n');
            for o in outcomes {
                let row: Vec<String> = cells(o, |x| x.to_string())
                    .iter()
                    .map(|c| csv_field(c))
                    .collect();
                out.push_str(&row.join(","));
                out.push('\n');
            }
        }
        Format::Markdown => {
            let _ = writeln!(out, "| {} |", COLUMNS.join(" | "));
            let _ = writeln!(
                out,
                "|{}",
                COLUMNS
                    .iter()
                    .enumerate()
                    .map(|(i, _)| if i == 0 { " --- |" } else { " ---: |" })
                    .collect::<String>()
            );
            for o in outcomes {
                let row: Vec<String> = cells(o, |x| format!("{x:.4}"))
                    .iter()
                    .map(|c| c.replace('|', "\\|"))
                    .collect();
                let _ = writeln!(out, "| {} |", row.join(" | "));
            }
        }
        Format::Json => {
            for o in outcomes {
                out.push_str(&serde_json::to_string(o).expect("outcomes serialize"));
                out.push('\n');
            }
        }
    }
    out
}

pub fn run(args: Args) -> Result<(), CliError> {
    let mut rules = parse_grids(&args.grid).map_err(CliError::bad_input)?;
    let (mut source, scene, config) = args.settings.open(&args.events)?;
    if rules.is_empty() {
        rules.push(GridRule {
            label: config.criterion().name(),
            criterion: config.criterion().clone(),
        });
    }
    let mut monitor = Monitor::new(config, scene.space.clone())
        .map_err(|e| args.settings.monitor_error(e, &args.events, &scene))?;
    let path = args.events.display().to_string();
    let mut reports = Vec::new();
    let mut since_checkpoint = false;
    while let Some(item) = source.next() {
        let event = item.map_err(events_error)?;
        match monitor.apply(&event) {
            Ok(Some(report)) => {
                reports.push(report);
                since_checkpoint = false;
            }
            Ok(None) => since_checkpoint = true,
            Err(e) => {
                let at = source.position();
                return Err(CliError::bad_input(format!("{path}: {at}: {e}")));
            }
        }
    }
    if since_checkpoint || reports.is_empty() {
        reports.push(monitor.checkpoint());
    }
    let history = monitor.history();
    let outcomes: Vec<Outcome> = rules
        .iter()
        .map(|rule| outcome(rule, &reports, history))
        .collect();
    let format = if args.json { Format::Json } else { args.format };
    let text = render(&outcomes, format);
    match &args.out {
        Some(out) => std::fs::write(out, text)
            .map_err(|e| CliError::failure(format!("{}: {e}", out.display())))?,
        None => crate::cli::write_stdout(&text),
    }
    Ok(())
}
