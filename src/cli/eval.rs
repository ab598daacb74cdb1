//! `roadmap-monitor eval`: the docs/metrics.md §2 figures of one roadmap.

use super::CliError;
use super::common::{self, MonitorArgs};
use crate::{Criterion, Monitor};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub monitor: MonitorArgs,
    /// The roadmap file (docs/metrics.md §5).
    #[arg(long)]
    pub roadmap: PathBuf,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: Args) -> Result<(), CliError> {
    let (scene, config) = common::config(&args.monitor, Criterion::spec_default())?;
    let roadmap =
        crate::io::read_roadmap(&args.roadmap).map_err(|e| CliError::bad_input(e.to_string()))?;
    let mut monitor = Monitor::new(config, scene.space.clone())
        .map_err(|e| common::build_error(e, &args.monitor))?;
    let path = args.roadmap.display();
    for (i, node) in roadmap.nodes.iter().enumerate() {
        monitor.add_node(node.id, &node.q).map_err(|e| {
            let field = match e {
                crate::AddNodeError::Configuration { .. } => "q",
                _ => "id",
            };
            CliError::bad_input(format!("{path}: nodes[{i}].{field}: {e}"))
        })?;
    }
    for (i, [a, b]) in roadmap.edges.iter().enumerate() {
        monitor
            .add_edge(*a, *b)
            .map_err(|e| CliError::bad_input(format!("{path}: edges[{i}]: {e}")))?;
    }
    let mut out = monitor.figures().to_json();
    out.insert("oracle_calls".into(), monitor.oracle_calls().into());
    let out = serde_json::Value::Object(out);
    if args.json {
        common::print_json(&out);
    } else {
        common::print_human(&out);
    }
    Ok(())
}
