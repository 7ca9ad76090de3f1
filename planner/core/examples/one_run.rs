//! One scenario, one planner, through the library alone (no processes, no recording):
//! `cargo run -p planner --example one_run -- launch/scenarios/local-minima/u-trap.toml contour`
use std::process::ExitCode;

use planner::sim::{self, StepRecord};
use planner::{Algorithm, Outcome, Params, Scenario};

fn main() -> ExitCode {
    let mut args = std::env::args().skip(1);
    let path = args
        .next()
        .unwrap_or("launch/scenarios/local-minima/u-trap.toml".into());
    let algorithm = args.next().unwrap_or("contour".into());
    let (scenario, algorithm) = match (
        Scenario::load(path.as_ref()),
        algorithm.parse::<Algorithm>(),
    ) {
        (Ok(s), Ok(a)) => (s, a),
        (Err(e), _) => return fail(&e),
        (_, Err(e)) => return fail(&e),
    };
    let mut steps = 0;
    let report = sim::run(
        &scenario,
        algorithm,
        &Params::default(),
        |_: &StepRecord| steps += 1,
    );
    println!(
        "{algorithm} on {path}: {} after {steps} steps, {:.2} m",
        report.outcome.label(),
        report.path_length
    );
    if report.outcome == Outcome::Reached {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    }
}

fn fail(e: &dyn std::error::Error) -> ExitCode {
    eprintln!("error: {e}");
    ExitCode::from(2)
}
