//! `roadmap-monitor compare`: how far each of two roadmaps over one scene covers and
//! connects what the other does, and each one's own figures.

use super::CliError;
use super::common::{self, MonitorArgs};
use crate::io::{ReadError, RoadmapFile, parse_graphml, read_roadmap};
use std::path::{Path, PathBuf};

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// Roadmap JSON: `{"nodes": [{"id": 0, "q": [..]}, ..], "edges": [[0, 7], ..]}`.
    Json,
    /// OMPL's PlannerData GraphML export (vertex `coords`).
    Graphml,
}

#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    pub monitor: MonitorArgs,
    /// The first roadmap.
    #[arg(long)]
    pub a: PathBuf,
    /// The second roadmap.
    #[arg(long)]
    pub b: PathBuf,
    /// The roadmaps' format; by default from the extension (`.graphml` or JSON).
    #[arg(long)]
    pub format: Option<Format>,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
}

fn read(path: &Path, format: Option<Format>) -> Result<RoadmapFile, ReadError> {
    let format = format.unwrap_or(if path.extension().is_some_and(|e| e == "graphml") {
        Format::Graphml
    } else {
        Format::Json
    });
    match format {
        Format::Json => read_roadmap(path),
        Format::Graphml => {
            let text = crate::io::read_roadmap_text(path)?;
            parse_graphml(path, &text)
        }
    }
}

pub fn run(args: Args) -> Result<(), CliError> {
    let scene = common::scene(&args.monitor.scene)?;
    let witnesses = common::witnesses(&args.monitor.witnesses)?;
    let bad = |e: ReadError| CliError::bad_input(e.to_string());
    let a = read(&args.a, args.format).map_err(bad)?;
    let b = read(&args.b, args.format).map_err(bad)?;
    let comparison = crate::compare::compare(
        &scene.space,
        &a,
        &b,
        &witnesses,
        args.monitor.usable.usable_fraction,
        args.monitor.usable.usable_basis,
    )
    .map_err(|e| {
        let file = match e.map {
            "a" => args.a.display().to_string(),
            "b" => args.b.display().to_string(),
            _ => args
                .monitor
                .witnesses
                .as_ref()
                .map_or("--witnesses".into(), |p| p.display().to_string()),
        };
        CliError::bad_input(if e.field.is_empty() {
            format!("{file}: {}", e.message)
        } else {
            format!("{file}: {}: {}", e.field, e.message)
        })
    })?;
    let out = comparison.to_json();
    if args.json {
        common::print_json(&out);
    } else {
        common::print_human(&out);
    }
    Ok(())
}
