//! `planner movingai`: the exact A* on every problem of a MovingAI `.scen` file, against its `optimal_length`.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use planner::global::check_scen;
use planner::world::{GridMap, load_scen};
use planner_app::bad;

/// Run every problem of a MovingAI `.scen` file with the exact A* and compare each cost
/// with the file's `optimal_length` (exit 1 on any mismatch beyond 1e-4).
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The `.map` file.
    #[arg(long, value_name = "FILE.map")]
    pub map: PathBuf,
    /// The `.scen` file (its problems must name this map).
    #[arg(long, value_name = "FILE.scen")]
    pub scen: PathBuf,
    /// Print one JSON object (keys problems, mismatches, max_abs_error, mean_us, preprocess_ms).
    #[arg(long)]
    pub json: bool,
}

/// Runs `planner movingai`.
pub fn run(args: Args) -> Result<ExitCode> {
    let Args { map, scen, json } = args;
    let grid = GridMap::load(&map).map_err(|e| bad(e.to_string()))?;
    let problems = load_scen(&scen, &grid, &map).map_err(|e| bad(e.to_string()))?;
    let check = check_scen(&grid, &problems);
    if json {
        println!("{}", serde_json::to_string(&check)?);
    } else {
        println!("map            {}", map.display());
        println!("scen           {}", scen.display());
        println!("problems       {}", check.problems);
        println!("mismatches     {}", check.mismatches);
        println!("max abs error  {:.3e}", check.max_abs_error);
        println!("mean search    {:.1} us", check.mean_us);
        println!("preprocessing  {:.1} ms (once)", check.preprocess_ms);
    }
    for (i, expected, found) in &check.first_mismatches {
        tracing::warn!(
            "mismatch: problem {} expects {expected:.8}, A* found {}",
            i + 1,
            found.map_or("no path".to_string(), |c| format!("{c:.8}"))
        );
    }
    Ok(if check.mismatches == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(planner_app::EXIT_OUTCOME)
    })
}
