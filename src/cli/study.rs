//! `roadmap-monitor study`: the paper's Sections 4 and 5 on one scene.

use super::CliError;

#[derive(clap::Args, Debug)]
pub struct Args {}

pub fn run(_args: Args) -> Result<(), CliError> {
    Err(CliError::failure("study: not built yet"))
}
