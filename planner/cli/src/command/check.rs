//! `planner check`: validates scenario files and reports the first error of each.

use super::FileArgs;
use std::process::ExitCode;

use anyhow::Result;
use planner::Scenario;

/// Check scenario files and report the first error of each.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub files: FileArgs,
}

/// Runs `planner check`.
pub fn run(args: Args) -> Result<ExitCode> {
    let files = args.files.files;
    let mut bad_files = 0;
    for f in &files {
        match Scenario::load(f) {
            Ok(s) => println!(
                "{}: ok ({}, {} obstacle{}{})",
                f.display(),
                s.name,
                s.obstacles.len(),
                if s.obstacles.len() == 1 { "" } else { "s" },
                if s.grid.is_some() { ", grid" } else { "" }
            ),
            Err(e) => {
                tracing::error!("{e}");
                bad_files += 1;
            }
        }
    }
    Ok(if bad_files == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(planner_app::EXIT_BAD_INPUT)
    })
}
