//! Options and loading shared by the commands.

use super::CliError;
use crate::catalogue::{LoadedScene, load_scene};
use crate::error::BuildError;
use crate::{Criterion, MonitorConfig, UsableBasis};
use std::path::PathBuf;

/// `--usable-fraction` and `--usable-basis`: one parse and one message for every command
/// that builds a monitor.
#[derive(clap::Args, Debug, Clone)]
pub struct UsableArgs {
    /// The usable fraction x in [0, 1].
    #[arg(long, default_value_t = 0.01, value_parser = parse_fraction, allow_negative_numbers = true)]
    pub usable_fraction: f64,
    /// What x is a fraction of: largest (component) or total (nodes).
    #[arg(long, default_value = "largest")]
    pub usable_basis: UsableBasis,
}

/// A usable fraction: a number in [0, 1].
pub fn parse_fraction(text: &str) -> Result<f64, String> {
    match text.parse::<f64>() {
        Ok(x) if (0.0..=1.0).contains(&x) => Ok(x),
        Ok(x) => Err(format!("{x} is not in [0, 1]")),
        Err(e) => Err(e.to_string()),
    }
}

/// `--scene`, `--witnesses`, `--usable-fraction`, `--usable-basis`.
#[derive(clap::Args, Debug, Clone)]
pub struct MonitorArgs {
    /// A scene file or the name of a built-in scene.
    #[arg(long)]
    pub scene: String,
    /// A witness file, JSON `{"witnesses": [[x, y, ..], ..]}`: the configurations that
    /// coverage and connectivity are measured at. None: no witnesses, and no such figures.
    #[arg(long)]
    pub witnesses: Option<PathBuf>,
    #[command(flatten)]
    pub usable: UsableArgs,
    /// The confidence level of the coverage and connectivity intervals, in (0, 1).
    #[arg(long, default_value_t = crate::DEFAULT_CONFIDENCE, allow_negative_numbers = true)]
    pub confidence: f64,
}

/// `--criterion` and the `spec3b` parameters `--window`, `--eps`, `--rho`: one rule for
/// every command that takes a convergence criterion.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct CriterionChoice {
    /// The convergence criterion: confident (coverage and connectivity known within a
    /// tolerance at a stated confidence), spec3b (a few quiet checkpoints in a row) or
    /// none, each optionally with parameters as NAME:key=value,... (confident: delta,
    /// bound, tolerance; spec3b: window, eps, rho; docs/convergence.md has the rules and
    /// why). Parameters not given take the rule's
    /// defaults, never a recorded run's. With no criterion option at all: a recorded run's
    /// own criterion (replay, criteria, convert), else confident.
    #[arg(long, value_name = "NAME")]
    pub criterion: Option<String>,
    /// spec3b: how many checkpoints in a row must be quiet (small changes, few revealing
    /// nodes) [default 3]; selects spec3b when --criterion is not given.
    #[arg(long)]
    pub window: Option<usize>,
    /// spec3b: the largest change of coverage and of connectivity from one checkpoint to
    /// the next that still counts as quiet [default 0.01]; selects spec3b when
    /// --criterion is not given.
    #[arg(long, allow_negative_numbers = true)]
    pub eps: Option<f64>,
    /// spec3b: the largest fraction of a checkpoint's new nodes that may be revealing
    /// (seeing what the roadmap did not) in a quiet checkpoint [default 0.05]; selects
    /// spec3b when --criterion is not given.
    #[arg(long, allow_negative_numbers = true)]
    pub rho: Option<f64>,
    /// The confidence level of the coverage and connectivity intervals, in (0, 1)
    /// [default: a recorded run's, else 0.95].
    #[arg(long, allow_negative_numbers = true)]
    pub confidence: Option<f64>,
}

impl CriterionChoice {
    /// Whether any criterion option was given.
    pub fn given(&self) -> bool {
        self.criterion.is_some()
            || self.window.is_some()
            || self.eps.is_some()
            || self.rho.is_some()
    }

    /// `--confidence`, else `default`, checked to lie in (0, 1).
    pub fn confidence_or(&self, default: f64) -> Result<f64, CliError> {
        let level = self.confidence.unwrap_or(default);
        check_confidence(level)?;
        Ok(level)
    }
}

/// Refuses a `--confidence` outside (0, 1) or so close to 1 that its intervals would be
/// infinite (above [`crate::MAX_CONFIDENCE`]).
pub fn check_confidence(level: f64) -> Result<(), CliError> {
    if !(level > 0.0 && level < 1.0) {
        return Err(CliError::bad_input(format!(
            "--confidence: {level} is not in (0, 1)"
        )));
    }
    if level > crate::MAX_CONFIDENCE {
        return Err(CliError::bad_input(format!(
            "--confidence: {level} is too close to 1: its normal quantile is infinite (at most {})",
            crate::MAX_CONFIDENCE
        )));
    }
    Ok(())
}

impl CriterionChoice {
    /// The criterion these options describe, or `default` when none is given.
    pub fn resolve(&self, default: Criterion) -> Result<Criterion, CliError> {
        let spec_flags = self.window.is_some() || self.eps.is_some() || self.rho.is_some();
        let named = match &self.criterion {
            None if !spec_flags => return Ok(default),
            None => Criterion::spec_default(),
            Some(text) => text
                .parse::<Criterion>()
                .map_err(|e| CliError::bad_input(format!("--criterion: {e}")))?,
        };
        if !spec_flags {
            return Ok(named);
        }
        let Some((window, eps, rho)) = spec_parameters(&named) else {
            return Err(CliError::bad_input(format!(
                "--window/--eps/--rho: apply to --criterion spec3b only, not {}",
                named.name()
            )));
        };
        let rule = Criterion::spec(
            self.window.unwrap_or(window),
            self.eps.unwrap_or(eps),
            self.rho.unwrap_or(rho),
        );
        rule.validate()
            .map_err(|e| CliError::bad_input(format!("--window/--eps/--rho: {e}")))?;
        Ok(rule)
    }
}

/// The `(window, eps, rho)` of a `spec3b` criterion as [`Criterion::spec`] builds it.
fn spec_parameters(rule: &Criterion) -> Option<(usize, f64, f64)> {
    let Criterion::Named { name, criterion } = rule else {
        return None;
    };
    match (name.as_str(), criterion.as_ref()) {
        ("spec3b", Criterion::All(parts)) => match parts.as_slice() {
            [
                Criterion::CoverageStable { window, eps },
                Criterion::ConnectivityStable { .. },
                Criterion::RevealingRate { rho, .. },
            ] => Some((*window, *eps, *rho)),
            _ => None,
        },
        _ => None,
    }
}

/// The criterion of `choice` (else `default`), or'ed with a node cap when one is given.
pub fn criterion_with_cap(
    choice: &CriterionChoice,
    max_nodes: Option<u64>,
    default: Criterion,
) -> Result<Criterion, CliError> {
    let rule = choice.resolve(default)?;
    Ok(match max_nodes {
        Some(cap) => rule | Criterion::node_cap(cap),
        None => rule,
    })
}

pub fn scene(arg: &str) -> Result<LoadedScene, CliError> {
    load_scene(arg).map_err(|e| CliError::bad_input(format!("--scene {e}")))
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
        BuildError::Criterion(_) => format!("--criterion: {error}"),
        BuildError::Confidence(_) => format!("--confidence: {error}"),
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
        .usable_fraction(args.usable.usable_fraction)
        .usable_basis(args.usable.usable_basis)
        .witnesses(witnesses(&args.witnesses)?)
        .criterion(criterion)
        .confidence(args.confidence)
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

/// The most witnesses an option may ask to sample (`--witness-count`): each is a state of
/// the scene's dimension and one coverage query per node, so a million keep memory near
/// 100 MB and a checkpoint within seconds; more is refused before anything is allocated.
pub const MAX_WITNESS_COUNT: u64 = 1_000_000;

/// The most runs per method `study --runs` takes (the paper's study has 10): the run list
/// and every run's rows are kept for the tables.
pub const MAX_STUDY_RUNS: u64 = 10_000;

/// The most Section 4 steps `study --steps` takes.
pub const MAX_STUDY_STEPS: u64 = 100_000;

/// Refuses a count option outside `least..=most` with one line naming it.
pub fn check_count(option: &str, value: u64, least: u64, most: u64) -> Result<(), CliError> {
    if value < least {
        return Err(CliError::bad_input(format!(
            "{option}: must be at least {least}"
        )));
    }
    if value > most {
        return Err(CliError::bad_input(format!(
            "{option}: {value} is more than {most}, the most this tool takes (docs/limits.md)"
        )));
    }
    Ok(())
}

/// The longest sidecar NAME: the longest service, `roadmap-monitor/NAME/control`, stays
/// well inside iceoryx2's 255 bytes.
pub const MAX_SERVICE_NAME: usize = 200;

/// Checks a sidecar service NAME (`--service`): 1 to [`MAX_SERVICE_NAME`] printable ASCII
/// characters, no `/` or space.
pub fn check_service_name(option: &str, name: &str) -> Result<(), CliError> {
    let problem = if name.is_empty() {
        Some("is empty".to_string())
    } else if name.len() > MAX_SERVICE_NAME {
        Some(format!(
            "is {} bytes long: at most {MAX_SERVICE_NAME}",
            name.len()
        ))
    } else {
        name.chars()
            .find(|c| !c.is_ascii_graphic() || *c == '/')
            .map(|c| {
                format!("contains {c:?}: a service name is printable ASCII without spaces or '/'")
            })
    };
    match problem {
        Some(problem) => Err(CliError::bad_input(format!("{option}: {problem}"))),
        None => Ok(()),
    }
}
