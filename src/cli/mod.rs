//! The command line (feature `cli`): the only place that prints.
//!
//! Each command lives in its own module with an `Args` struct and a `run` function.
#![allow(missing_docs)]

mod run;
mod study;
mod sweep;

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};

pub mod common;
mod compare;
mod convert;
mod criteria;
mod eval;
#[cfg(feature = "scene")]
mod render;
mod replay;
#[cfg(feature = "ipc")]
mod sidecar;
use std::fmt;
use std::io::Write;
use std::sync::atomic::{AtomicBool, Ordering};

/// Set by a command that serves (the sidecar): a closed standard output then ends printing,
/// not the process.
static KEEPS_SERVING: AtomicBool = AtomicBool::new(false);
/// Set once a write to standard output has failed while serving.
static STDOUT_CLOSED: AtomicBool = AtomicBool::new(false);

/// Makes a closed standard output stop the printing instead of the command.
pub(crate) fn keep_serving_without_stdout() {
    KEEPS_SERVING.store(true, Ordering::Relaxed);
}

/// Writes `text` to standard output and flushes it. When the reader has gone (a closed
/// pipe, as `| head -1` leaves), a batch command ends quietly with status 0; another
/// failure ends it with one line and status 1. A serving command stops printing instead
/// and keeps serving.
pub(crate) fn write_stdout(text: &str) {
    if STDOUT_CLOSED.load(Ordering::Relaxed) {
        return;
    }
    let mut out = std::io::stdout().lock();
    let Err(error) = out.write_all(text.as_bytes()).and_then(|()| out.flush()) else {
        return;
    };
    let closed = error.kind() == std::io::ErrorKind::BrokenPipe;
    if KEEPS_SERVING.load(Ordering::Relaxed) {
        STDOUT_CLOSED.store(true, Ordering::Relaxed);
        if !closed {
            eprintln!("roadmap-monitor: standard output: {error}; printing stopped");
        }
        return;
    }
    if closed {
        std::process::exit(0);
    }
    eprintln!("roadmap-monitor: standard output: {error}");
    std::process::exit(1);
}

/// `println!` through [`write_stdout`]: a closed standard output never panics.
macro_rules! outln {
    ($($arg:tt)*) => {
        $crate::cli::write_stdout(&format!("{}\n", format_args!($($arg)*)))
    };
}
pub(crate) use outln;

/// A failed command: its exit status and the one line for standard error.
#[derive(Debug)]
pub struct CliError {
    pub status: i32,
    pub message: String,
}

impl CliError {
    /// Bad input (exit status 2): the one line names the file, the line or field, and
    /// what is wrong.
    pub fn bad_input(message: impl Into<String>) -> Self {
        Self {
            status: 2,
            message: message.into(),
        }
    }

    /// A failure that is not the input's fault (exit status 1).
    pub fn failure(message: impl Into<String>) -> Self {
        Self {
            status: 1,
            message: message.into(),
        }
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.message)
    }
}

#[derive(Parser, Debug)]
#[command(
    name = "roadmap-monitor",
    version,
    about = "Roadmap quality metrics and convergence for sampling-based motion planners"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Grow a PRM with one sampler, watch it with the monitor, stop at convergence.
    Run(run::Args),
    /// Reproduce the paper's study (Sections 4 and 5) on a scene.
    Study(study::Args),
    /// Sweeps of scenes x samplers x seeds on any number of machines (a Slurm array):
    /// record a shard, merge into OMPL's benchmark database.
    Sweep(sweep::Args),
    /// The figures of one roadmap: coverage, connectivity, components, usable ones.
    Eval(eval::Args),
    /// How far each of two roadmaps over the same scene covers and connects the other.
    Compare(compare::Args),
    /// Replays an event stream; one report per checkpoint.
    Replay(replay::Args),
    /// Tries many stopping rules on one recorded run.
    Criteria(criteria::Args),
    /// Converts an event file between JSON lines and the binary log.
    Convert(convert::Args),
    /// Run a monitor in its own process, fed by planners over iceoryx2 shared memory.
    #[cfg(feature = "ipc")]
    Sidecar(sidecar::Args),
    /// Draw a scene (and a roadmap over it) as SVG.
    #[cfg(feature = "scene")]
    Render(render::Args),
}

/// Every option that takes a value accepts one starting with `-` when it is a number
/// (`--eps -1` is the value -1, not an unknown flag), in every command at any depth.
fn accept_negative_numbers(command: clap::Command) -> clap::Command {
    command
        .mut_args(|arg| {
            if arg.get_action().takes_values() {
                arg.allow_negative_numbers(true)
            } else {
                arg
            }
        })
        .mut_subcommands(accept_negative_numbers)
}

/// A parse error as one line naming the flag and what is wrong: clap's own message without
/// its usage, tips and line breaks.
fn one_line(error: &clap::Error) -> String {
    let rendered = error.render().to_string();
    let mut parts = Vec::new();
    for line in rendered.lines() {
        let line = line.trim();
        if line.starts_with("Usage:") || line.starts_with("For more information") {
            break;
        }
        if line.is_empty() || line.starts_with("tip:") {
            continue;
        }
        parts.push(line.strip_prefix("error: ").unwrap_or(line));
    }
    parts.join(" ")
}

/// The parsed command line, or the exit status after printing help, the version, or the one
/// line for a bad flag or value (exit status 2).
fn parse(args: impl IntoIterator<Item = std::ffi::OsString>) -> Result<Cli, i32> {
    let parsed = accept_negative_numbers(Cli::command())
        .try_get_matches_from(args)
        .and_then(|mut matches| Cli::from_arg_matches_mut(&mut matches));
    parsed.map_err(|e| match e.kind() {
        clap::error::ErrorKind::DisplayHelp
        | clap::error::ErrorKind::DisplayVersion
        | clap::error::ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand => {
            let _ = e.print();
            if e.use_stderr() { 2 } else { 0 }
        }
        _ => {
            eprintln!("roadmap-monitor: {}", one_line(&e));
            2
        }
    })
}

/// Runs the command line and returns the process exit status.
pub fn main() -> i32 {
    let cli = match parse(std::env::args_os()) {
        Ok(cli) => cli,
        Err(status) => return status,
    };
    let result: Result<(), CliError> = match cli.command {
        #[cfg(feature = "ipc")]
        Command::Sidecar(args) => sidecar::run(args),
        Command::Eval(args) => eval::run(args),
        Command::Replay(args) => replay::run(args),
        Command::Compare(args) => compare::run(args),
        #[cfg(feature = "scene")]
        Command::Render(args) => render::run(args),
        Command::Convert(args) => convert::run(args),
        Command::Criteria(args) => criteria::run(args),
        Command::Run(args) => run::run(args),
        Command::Study(args) => study::run(args),
        Command::Sweep(args) => sweep::run(args),
    };
    match result {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("roadmap-monitor: {}", e.message.replace('\n', " "));
            e.status
        }
    }
}

/// The `criteria --grid` parser, for tests and tools that build grids.
pub use criteria::{GridRule, MAX_GRID_RULES, MAX_KEY_VALUES, parse_grid, parse_grids};
