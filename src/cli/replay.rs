//! `roadmap-monitor replay`: a recorded event stream (JSON lines, binary log or MCAP)
//! through the monitor, one report per checkpoint.

use super::CliError;
use super::common;
use super::convert::{RunSettings, events_error};
use crate::Monitor;
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub settings: RunSettings,
    /// The event stream: JSON lines (`{"op": "node", "id": 0, "q": [..]}`, ...), a binary log or an MCAP recording
    /// (told apart by their first bytes).
    #[arg(long)]
    pub events: PathBuf,
    /// Print one JSON object per checkpoint.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: Args) -> Result<(), CliError> {
    let (mut source, scene, config) = args.settings.open(&args.events)?;
    let mut monitor = Monitor::new(config, scene.space.clone())
        .map_err(|e| args.settings.monitor_error(e, &args.events, &scene))?;
    let path = args.events.display();
    let mut since_checkpoint = false;
    let print = |report: &crate::CheckpointReport| {
        if args.json {
            common::print_json(&report.to_json());
        } else {
            let f = &report.figures;
            crate::cli::outln!(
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
    let cap = args.settings.max_nodes;
    while let Some(item) = source.next() {
        let event = item.map_err(events_error)?;
        match monitor.apply(&event) {
            Ok(Some(report)) => {
                print(&report);
                since_checkpoint = false;
                if cap.is_some_and(|cap| report.figures.nodes >= cap) {
                    // --max-nodes stops the replay as it stops a run: at the first
                    // checkpoint with that many nodes.
                    return Ok(());
                }
            }
            Ok(None) => since_checkpoint = true,
            Err(e) => {
                let at = source.position();
                return Err(CliError::bad_input(format!("{path}: {at}: {e}")));
            }
        }
    }
    if since_checkpoint {
        print(&monitor.checkpoint());
    }
    Ok(())
}
