//! `planner params`: prints every parameter with its default, as TOML.

use std::process::ExitCode;

use anyhow::Result;
use planner::Params;

/// Print the default parameters as TOML (the keys --params and --set accept).
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Runs `planner params`.
pub fn run(_: Args) -> Result<ExitCode> {
    print!("{}", toml::to_string(&Params::default())?);
    Ok(ExitCode::SUCCESS)
}
