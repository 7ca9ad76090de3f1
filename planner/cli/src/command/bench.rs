//! `planner bench`: every scenario of a suite with every algorithm (and seed) in parallel, written to a folder.

use std::path::PathBuf;
use std::process::ExitCode;

use super::{Suite, SuiteArgs};
use crate::bench;
use anyhow::Result;
use planner_app::bad;

/// Run every scenario of a suite with every algorithm (and seed) in parallel, and write
/// results.csv, timings.csv, results.md and one SVG figure per scenario into --out.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(flatten)]
    pub runs: SuiteArgs,
    /// The output folder.
    #[arg(long, value_name = "DIR", default_value = "bench-out")]
    pub out: PathBuf,
    /// Runs per scenario and algorithm of the scenarios with sensor noise, with sensor
    /// seeds seed, seed + 1, ... (the only thing a seed varies; noise-free scenarios run
    /// once, and a suite with no noise refuses more than one).
    #[arg(long, default_value_t = 1)]
    pub seeds: u64,
    /// Write figures only for the scenarios where some algorithm failed.
    #[arg(long)]
    pub svg_only_failures: bool,
}

/// Runs `planner bench`.
pub fn run(args: Args) -> Result<ExitCode> {
    let Args {
        runs,
        out,
        seeds,
        svg_only_failures,
    } = args;
    if seeds == 0 {
        return Err(bad("--seeds: must be at least 1"));
    }
    let Suite {
        dir: suite,
        files,
        scenarios,
        algorithms,
        params,
    } = runs.load()?;
    // A seed varies the sensor noise and nothing else: more seeds than one only for
    // the scenarios that have noise, and none asked for where nothing would vary.
    let noisy = scenarios.iter().filter(|s| s.sensor.is_noisy()).count();
    if seeds > 1 && noisy == 0 {
        return Err(bad(format!(
            "--seeds {seeds}: no scenario of {} has sensor noise (`sensor.noise_std`, a laser's included), the only thing a seed varies: every seed would repeat the same runs",
            suite.display()
        )));
    }
    if seeds > 1 && noisy < scenarios.len() {
        tracing::info!(
            "--seeds {seeds}: the seeds vary the sensor noise of {noisy} of {} scenarios; the {} without noise run once",
            scenarios.len(),
            scenarios.len() - noisy
        );
    }
    let started = std::time::Instant::now();
    bench::run(
        &suite,
        &files,
        &scenarios,
        &algorithms,
        &params,
        seeds,
        &out,
        svg_only_failures,
    )?;
    let runs = (noisy * seeds as usize + scenarios.len() - noisy) * algorithms.len();
    println!(
        "{} runs in {:.1} s; wrote {}/results.csv, results.md, timings.csv and svg/",
        runs,
        started.elapsed().as_secs_f64(),
        out.display()
    );
    Ok(ExitCode::SUCCESS)
}
