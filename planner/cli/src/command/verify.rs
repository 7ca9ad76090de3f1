//! `planner verify`: a trajectory file checked against its scenario's true world and the
//! robot's limits, from the file alone ([`planner::verify`]).

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use planner::Scenario;
use planner::verify::{parse_trajectory, verify};
use planner_app::{EXIT_BAD_INPUT, EXIT_OUTCOME};

/// Check a trajectory against the true world and the robot's limits: exit 0 when it touched
/// nothing, kept every limit and ended at the goal, 1 when not, 2 on a bad file.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The scenario the trajectory was driven in (its `[world]`, else its `[map]`, and its
    /// obstacles are the truth; its `[robot]` the limits).
    #[arg(long, value_name = "FILE")]
    pub scenario: PathBuf,
    /// The trajectory: a CSV file with `step`, `time`, `x`, `y` and `heading` columns (what
    /// `planner plan --trajectory` and a stack run's `trajectory.csv` write).
    #[arg(long, value_name = "FILE.csv")]
    pub trajectory: PathBuf,
    /// Print the verdict as one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
}

/// Runs `planner verify`.
pub fn run(args: Args) -> Result<ExitCode> {
    let Args {
        scenario: scenario_file,
        trajectory,
        json,
    } = args;
    let scenario = match Scenario::load(&scenario_file) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e}");
            return Ok(ExitCode::from(EXIT_BAD_INPUT));
        }
    };
    let file = trajectory.display();
    let text = match std::fs::read_to_string(&trajectory) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: {file}: cannot read the trajectory: {e}");
            return Ok(ExitCode::from(EXIT_BAD_INPUT));
        }
    };
    let poses = match parse_trajectory(&text) {
        Ok(p) => p,
        Err(e) => {
            eprintln!("error: {file}: {e}");
            return Ok(ExitCode::from(EXIT_BAD_INPUT));
        }
    };
    let v = verify(&scenario, &poses);
    if json {
        let json = serde_json::json!({
            "scenario": scenario_file.display().to_string(),
            "trajectory": file.to_string(),
            "poses": v.poses,
            "min_clearance": v.min_clearance,
            "contact": v.contact.map(|c| serde_json::json!({
                "step": c.step, "time": c.time, "position": [c.position.x, c.position.y],
            })),
            "violations": v.violations.iter().map(|b| serde_json::json!({
                "step": b.step, "rule": b.rule,
            })).collect::<Vec<_>>(),
            "final_distance": v.final_distance,
            "reached": v.reached,
            "passed": v.passed(),
        });
        println!("{json}");
    } else {
        println!("{file} in {}", scenario_file.display());
        println!("poses          {}", v.poses);
        println!("min clearance  {:.4} m", v.min_clearance);
        match v.contact {
            None => println!("contact        none"),
            Some(c) => println!(
                "contact        in the move from step {} at t = {:.3} s, at ({:.3}, {:.3})",
                c.step, c.time, c.position.x, c.position.y
            ),
        }
        match v.violations.first() {
            None => println!("limits         kept"),
            Some(first) => println!(
                "limits         {} move(s) broke them; the first, from step {}: {}",
                v.violations.len(),
                first.step,
                first.rule
            ),
        }
        println!(
            "goal           {} ({:.3} m from it, goal_tolerance {})",
            if v.reached { "reached" } else { "not reached" },
            v.final_distance,
            scenario.robot.goal_tolerance
        );
        println!(
            "verdict        {}",
            if v.passed() { "passed" } else { "failed" }
        );
    }
    Ok(if v.passed() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(EXIT_OUTCOME)
    })
}
