//! Options and loading shared by the commands.

use super::CliError;
use crate::error::BuildError;
use crate::space::{LoadedScene, load_scene};
use crate::{Criterion, MonitorConfig, UsableBasis};
use std::path::PathBuf;

/// `--scene`, `--witnesses`, `--usable-fraction`, `--usable-basis`.
#[derive(clap::Args, Debug, Clone)]
pub struct MonitorArgs {
    /// A scene file or the name of a built-in scene.
    #[arg(long)]
    pub scene: String,
    /// A witness file (SPEC §5); none means W = 0.
    #[arg(long)]
    pub witnesses: Option<PathBuf>,
    /// The usable fraction x in [0, 1].
    #[arg(long, default_value_t = 0.01)]
    pub usable_fraction: f64,
    /// What x is a fraction of: largest (component) or total (nodes).
    #[arg(long, default_value = "largest")]
    pub usable_basis: UsableBasis,
}

/// `--window`, `--eps`, `--rho` (SPEC §3b) and an optional node cap.
#[derive(clap::Args, Debug, Clone)]
pub struct CriterionArgs {
    /// Checkpoints the convergence test looks back over (k).
    #[arg(long, default_value_t = 3)]
    pub window: usize,
    /// Largest change of coverage and connectivity allowed per checkpoint.
    #[arg(long, default_value_t = 0.01)]
    pub eps: f64,
    /// Largest fraction of new nodes that may be revealing.
    #[arg(long, default_value_t = 0.05)]
    pub rho: f64,
    /// Stop (without converging) once the roadmap has this many nodes.
    #[arg(long)]
    pub max_nodes: Option<u64>,
}

impl CriterionArgs {
    pub fn criterion(&self) -> Criterion {
        let spec = Criterion::spec(self.window, self.eps, self.rho);
        match self.max_nodes {
            Some(cap) => spec | Criterion::node_cap(cap),
            None => spec,
        }
    }
}

pub fn scene(arg: &str) -> Result<LoadedScene, CliError> {
    load_scene(arg).map_err(|e| CliError::bad_input(e.to_string()))
}

/// The witnesses of `--witnesses`, or none.
pub fn witnesses(path: &Option<PathBuf>) -> Result<Vec<Vec<f64>>, CliError> {
    match path {
        Some(p) => crate::io::read_witnesses(p).map_err(|e| CliError::bad_input(e.to_string())),
        None => Ok(Vec::new()),
    }
}

/// Turns a build error into one line naming the option or file at fault.
pub fn build_error(error: BuildError, args: &MonitorArgs) -> CliError {
    let message = match &error {
        BuildError::Witness { index, error } => format!(
            "{}: witnesses[{index}]: {error}",
            args.witnesses
                .as_ref()
                .map_or("--witnesses".into(), |p| p.display().to_string())
        ),
        BuildError::UsableFraction(_) => format!("--usable-fraction: {error}"),
        BuildError::Criterion(_) => format!("--window/--eps/--rho: {error}"),
        _ => format!("{}: {error}", args.scene),
    };
    CliError::bad_input(message)
}

/// The scene and a config from the shared options.
pub fn config(
    args: &MonitorArgs,
    criterion: Criterion,
) -> Result<(LoadedScene, MonitorConfig), CliError> {
    let scene = scene(&args.scene)?;
    let config = MonitorConfig::builder(scene.space.state_dimension())
        .usable_fraction(args.usable_fraction)
        .usable_basis(args.usable_basis)
        .witnesses(witnesses(&args.witnesses)?)
        .criterion(criterion)
        .build()
        .map_err(|e| build_error(e, args))?;
    Ok((scene, config))
}

/// Prints `value` as one JSON line.
pub fn print_json(value: &serde_json::Value) {
    crate::cli::outln!(
        "{}",
        serde_json::to_string(value).expect("JSON values serialize")
    );
}

/// Prints a JSON object as `key: value` lines for people.
pub fn print_human(value: &serde_json::Value) {
    if let serde_json::Value::Object(map) = value {
        for (k, v) in map {
            crate::cli::outln!("{k}: {v}");
        }
    }
}
