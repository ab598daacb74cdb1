//! `roadmap-monitor eval`: the figures of one roadmap (coverage, connectivity,
//! components, usable components).

use super::CliError;
use super::common::{self, MonitorArgs};
use super::convert::events_error;
use crate::log::open_events;
use crate::{Criterion, Monitor};
use std::path::PathBuf;

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub monitor: MonitorArgs,
    /// The roadmap file (JSON `{"nodes": [{"id": 0, "q": [..]}, ..], "edges": [[0, 7], ..]}`),
    /// or a recorded run (a binary event log or an
    /// MCAP recording, told apart by their first bytes), whose roadmap at its end is
    /// evaluated.
    #[arg(long)]
    pub roadmap: PathBuf,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: Args) -> Result<(), CliError> {
    let (scene, config) = common::config(&args.monitor, Criterion::spec_default())?;
    let mut monitor = Monitor::new(config, scene.space.clone())
        .map_err(|e| common::build_error(e, &args.monitor))?;
    let path = args.roadmap.display();
    if is_recording(&args.roadmap) {
        let mut source = open_events(&args.roadmap).map_err(events_error)?;
        while let Some(event) = source.next() {
            let event = event.map_err(events_error)?;
            if let Err(e) = monitor.apply(&event) {
                let at = source.position();
                return Err(CliError::bad_input(format!("{path}: {at}: {e}")));
            }
        }
        return print(&mut monitor, args.json);
    }
    let roadmap =
        crate::io::read_roadmap(&args.roadmap).map_err(|e| CliError::bad_input(e.to_string()))?;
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
    print(&mut monitor, args.json)
}

/// Whether `path` starts like a binary log or an MCAP file (0x89, which no JSON text
/// starts with); an unreadable file is left to the roadmap reader to report.
fn is_recording(path: &std::path::Path) -> bool {
    use std::io::Read;
    let mut first = [0u8; 1];
    crate::io::open_regular(path)
        .ok()
        .and_then(|mut f| f.read_exact(&mut first).ok())
        .is_some_and(|()| first[0] == crate::log::LOG_MAGIC[0])
}

fn print<V: crate::Visibility>(monitor: &mut Monitor<V>, json: bool) -> Result<(), CliError> {
    let mut out = monitor.figures().to_json();
    out.insert("oracle_calls".into(), monitor.oracle_calls().into());
    let out = serde_json::Value::Object(out);
    if json {
        common::print_json(&out);
    } else {
        common::print_human(&out);
    }
    Ok(())
}
