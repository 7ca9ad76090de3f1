//! `planner plan`: one closed-loop run in-process, its metrics, and optionally its trajectory, events and Rerun recording.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use planner::Algorithm;
use planner::sim::{self, RunReport};
use std::io::Write as _;

use planner_app::{on_path, outcome_code};
use planner_record::Recorder;

use super::{ParamArgs, ViewerArgs, load_params, load_scenario};

/// Run one closed-loop run in-process and print its metrics.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The scenario file.
    #[arg(long, value_name = "FILE")]
    pub scenario: PathBuf,
    /// The algorithm (see the list below).
    #[arg(long, value_enum, value_name = "NAME")]
    pub algorithm: Algorithm,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// Print every planner event (minima, virtual targets, mode changes) to stderr.
    #[arg(long)]
    pub events: bool,
    /// Write the trajectory as CSV (step, time, x, y, vx, vy, mode).
    #[arg(long, value_name = "FILE")]
    pub trajectory: Option<PathBuf>,
    /// Record the run to a Rerun file (forces, virtual targets, modes, plans, events).
    #[arg(long, value_name = "FILE.rrd")]
    pub rrd: Option<PathBuf>,
    /// The Rerun recording id (default: the scenario and algorithm names).
    #[arg(long, value_name = "ID")]
    pub recording_id: Option<String>,
    /// With a laser, also record the beams of these steps' scans (`planner/scan/rays`).
    #[arg(long, value_name = "STEP,...", value_delimiter = ',')]
    pub record_rays: Vec<u64>,
    #[command(flatten)]
    pub viewer: ViewerArgs,
    #[command(flatten)]
    pub params: ParamArgs,
}

/// Runs `planner plan`.
pub fn run(args: Args) -> Result<ExitCode> {
    let Args {
        scenario,
        algorithm,
        json,
        events,
        trajectory,
        rrd,
        recording_id,
        record_rays,
        viewer,
        params,
    } = args;
    let params = load_params(&params)?;
    let scenario = load_scenario(&scenario)?;
    let mut rows = String::from(sim::TRAJECTORY_HEADER);
    let sinks = viewer.sinks(rrd.as_deref());
    let mut recorder = if sinks.any() {
        let id = recording_id
            .clone()
            .unwrap_or_else(|| format!("{}-{}", scenario.name, algorithm.name()));
        let setup = sim::planner_setup(&scenario, &params);
        let mut r = Recorder::open(&sinks, &id, &setup, algorithm)?;
        if let Some(f) = &scenario.robot.footprint {
            r.set_footprint(f.clone());
        }
        r.set_rays_at(record_rays);
        Some(r)
    } else {
        None
    };
    let mut record_error = None;
    let (report, final_heading) = sim::run_to_end(&scenario, algorithm, &params, |s| {
        if let Some(r) = recorder.as_mut()
            && record_error.is_none()
            && let Err(e) = planner_record::record_step(
                r,
                s.step,
                s.time,
                s.position,
                s.heading,
                s.sensed,
                s.scan.as_ref().zip(s.perception),
                s.output,
            )
        {
            record_error = Some(e);
        }
        if events {
            // Asked-for output, not a log: every event, whatever RUST_LOG says.
            let mut err = std::io::stderr().lock();
            for e in &s.output.events {
                let _ = writeln!(
                    err,
                    "step {} t={:.2}: {}",
                    s.step,
                    s.time,
                    serde_json::to_string(e).unwrap_or_default()
                );
            }
        }
        if trajectory.is_some() {
            rows.push_str(&sim::trajectory_row(
                s.step,
                s.time,
                s.position,
                s.output.velocity,
                s.output.mode.map(|m| m.label()).unwrap_or(""),
                s.heading,
                s.output.twist,
            ));
        }
    });
    if let Some(path) = &trajectory {
        // The last row is where the robot ended (after a collision: where it touched).
        let end = report.final_position;
        rows.push_str(&sim::trajectory_end(
            report.iterations,
            report.sim_time,
            end,
            final_heading,
        ));
        std::fs::write(path, rows)
            .with_context(|| format!("{}: cannot write the trajectory", path.display()))?;
    }
    // The run's report is printed even when its recording failed; the failure is then
    // the exit status (3).
    let recorded = match (record_error, recorder) {
        (Some(e), _) => Err(e),
        (None, Some(r)) => r.finish(report.outcome.label(), &report.reason),
        (None, None) => Ok(()),
    };
    if json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        print_report(&report);
    }
    recorded?;
    if let Some(path) = &rrd {
        tracing::info!("open it in the viewer: rerun {}", path.display());
        if !on_path("rerun") {
            tracing::info!(
                "(the viewer is the Rerun 0.36.3 command: python3 -m pip install rerun-sdk==0.36.3)"
            );
        }
    }
    Ok(outcome_code(report.outcome))
}

fn print_report(r: &RunReport) {
    println!("scenario       {}", r.scenario);
    println!("algorithm      {}", r.algorithm);
    println!("outcome        {} ({})", r.outcome.label(), r.reason);
    println!("path length    {:.3} m", r.path_length);
    println!("iterations     {}", r.iterations);
    println!("sim time       {:.2} s", r.sim_time);
    println!("energy         {:.1} J", r.energy_j);
    println!("min clearance  {:.3} m", r.min_clearance);
    println!("compute        {:.4} s", r.compute_s);
    println!("local minima   {}", r.local_minima);
    println!("virtual targets {}", r.virtual_targets);
    println!("mode switches  {}", r.mode_switches);
    println!("replans        {}", r.replans);
    println!("final distance {:.3} m", r.final_distance);
}
