//! `planner optimal`: the true shortest path length of each scenario's disc robot.

use super::FileArgs;
use std::process::ExitCode;

use super::load_scenario;
use anyhow::Result;

/// Print the true shortest path length of each scenario's disc robot around its static
/// obstacles (exact tangent visibility graph), the bound every trajectory is held to.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub files: FileArgs,
}

/// Runs `planner optimal`.
pub fn run(args: Args) -> Result<ExitCode> {
    let files = args.files.files;
    for f in &files {
        let s = load_scenario(f)?;
        let started = std::time::Instant::now();
        match s.optimal_length() {
            Some(l) => println!(
                "{}: {l:.4} m ({:.3} s)",
                s.name,
                started.elapsed().as_secs_f64()
            ),
            None => println!("{}: unreachable", s.name),
        }
    }
    Ok(ExitCode::SUCCESS)
}
