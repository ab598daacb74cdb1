//! `roadmap-monitor render`: draw a scene, and a roadmap over it, as SVG.

use super::CliError;
use crate::scene::render::{Picture, Roadmap, render_svg};
use serde::Deserialize;

/// Draws a scene (top and side views in 3-D, the plane for 2-D) and optionally a roadmap
/// coloured by connected component.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// A scene file, or the name of a built-in scene.
    #[arg(long)]
    pub scene: String,
    /// Where to write the SVG.
    #[arg(long)]
    pub out: std::path::PathBuf,
    /// A roadmap file (JSON `{"nodes": [..], "edges": [..]}`) to draw over the scene.
    #[arg(long)]
    pub roadmap: Option<std::path::PathBuf>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct NodeFile {
    id: u64,
    q: Vec<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RoadmapFile {
    nodes: Vec<serde_json::Value>,
    #[serde(default)]
    edges: Vec<serde_json::Value>,
}

fn read_roadmap(path: &std::path::Path) -> Result<Roadmap, CliError> {
    let name = path.display();
    let text =
        crate::io::read_roadmap_text(path).map_err(|e| CliError::bad_input(e.to_string()))?;
    let file: RoadmapFile =
        serde_json::from_str(&text).map_err(|e| CliError::bad_input(format!("{name}: {e}")))?;
    let mut roadmap = Roadmap::default();
    for (i, v) in file.nodes.into_iter().enumerate() {
        let n: NodeFile = serde_json::from_value(v)
            .map_err(|e| CliError::bad_input(format!("{name}: nodes[{i}]: {e}")))?;
        roadmap.nodes.push((n.id, n.q));
    }
    for (i, v) in file.edges.into_iter().enumerate() {
        let e: (u64, u64) = serde_json::from_value(v).map_err(|e| {
            CliError::bad_input(format!("{name}: edges[{i}]: {e} (expected [id, id])"))
        })?;
        roadmap.edges.push(e);
    }
    Ok(roadmap)
}

pub fn run(args: Args) -> Result<(), CliError> {
    let loaded = super::common::scene(&args.scene)?;
    let roadmap = args.roadmap.as_deref().map(read_roadmap).transpose()?;
    let picture = match (loaded.as_boxes(), loaded.robot()) {
        (Some(boxes), _) => Picture::Boxes(boxes),
        (None, Some(robot)) => Picture::Robot(robot),
        (None, None) => {
            return Err(CliError::bad_input(format!(
                "--scene {}: this scene cannot be drawn",
                loaded.name
            )));
        }
    };
    let svg = render_svg(picture, roadmap.as_ref()).map_err(|e| {
        let file = args
            .roadmap
            .as_deref()
            .map(|p| p.display().to_string())
            .unwrap_or_default();
        CliError::bad_input(format!("{file}: {e}"))
    })?;
    std::fs::write(&args.out, svg)
        .map_err(|e| CliError::failure(format!("{}: cannot write: {e}", args.out.display())))
}
