//! One scenario, one planner, through the library alone (no processes, no recording):
//! `cargo run -p planner --example one_run -- launch/scenarios/local-minima/u-trap.toml contour`
use std::process::ExitCode;

use planner::sim::{self, StepRecord};
use planner::{Algorithm, Outcome, Params, Scenario};

fn main() -> Result<ExitCode, Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args
        .next()
        .unwrap_or("launch/scenarios/local-minima/u-trap.toml".into());
    let algorithm: Algorithm = args.next().unwrap_or("contour".into()).parse()?;
    let scenario = Scenario::load(path.as_ref())?;
    let mut steps = 0;
    let count = |_: &StepRecord| steps += 1;
    let report = sim::run(&scenario, algorithm, &Params::default(), count);
    let (outcome, length) = (report.outcome.label(), report.path_length);
    println!("{algorithm} on {path}: {outcome} after {steps} steps, {length:.2} m");
    Ok(ExitCode::from(u8::from(report.outcome != Outcome::Reached)))
}
