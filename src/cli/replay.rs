//! `roadmap-monitor replay`: a recorded event stream through the monitor, one report per
//! checkpoint.

use super::CliError;
use super::common::{self, CriterionArgs, MonitorArgs};
use crate::Monitor;
use crate::io::EventLines;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub monitor: MonitorArgs,
    #[command(flatten)]
    pub criterion: CriterionArgs,
    /// The event stream (SPEC §5 JSON lines).
    #[arg(long)]
    pub events: PathBuf,
    /// Print one JSON object per checkpoint.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: Args) -> Result<(), CliError> {
    let (scene, config) = common::config(&args.monitor, args.criterion.criterion())?;
    let mut monitor = Monitor::new(config, scene.space.clone())
        .map_err(|e| common::build_error(e, &args.monitor))?;
    let lines = EventLines::open(&args.events).map_err(|e| CliError::bad_input(e.to_string()))?;
    let path = args.events.display();
    let mut since_checkpoint = false;
    let print = |report: &crate::CheckpointReport| {
        if args.json {
            common::print_json(&report.to_json());
        } else {
            let f = &report.figures;
            println!(
                "checkpoint {:>4}  nodes {:>7}  components {:>5} (usable {:>4})  coverage {:.3}  connectivity {:.3}  revealing {:>5}  trapped {:>5}{}",
                report.checkpoint,
                f.nodes,
                f.components,
                f.usable_components,
                f.coverage,
                f.connectivity,
                report.revealing,
                report.trapped,
                if report.converged { "  converged" } else { "" }
            );
        }
    };
    for item in lines {
        let (line, event) = item.map_err(|e| CliError::bad_input(e.to_string()))?;
        match monitor.apply(&event) {
            Ok(Some(report)) => {
                print(&report);
                since_checkpoint = false;
            }
            Ok(None) => since_checkpoint = true,
            Err(e) => return Err(CliError::bad_input(format!("{path}: line {line}: {e}"))),
        }
    }
    if since_checkpoint {
        print(&monitor.checkpoint());
    }
    Ok(())
}
