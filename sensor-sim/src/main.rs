//! `sensor-sim`: the world of the process stack. Loads a scenario, owns the world clock and the
//! robot's kinematics, moves the obstacles, senses them (range, seeded noise), publishes the
//! static map, the pose and the obstacles over iceoryx2, applies the commands it receives, and
//! ends the run (reached, collision, timeout, or the planner giving up).
//!
//! Modes: `lockstep` waits for the command answering each step (deterministic: the same
//! trajectory as `planner plan`, bit for bit); `realtime` steps at `dt` of wall-clock time with
//! the latest command, and stops the robot when commands go stale.
//!
//! Exit codes: 0 reached, 1 any other end, 2 bad input, 3 a bus or I/O failure.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use clap::{Parser, ValueEnum};
use glam::DVec2;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;

use planner::algorithm::GiveUp;
use planner::bus::{self, CommandSample, MapRect, MapSample, ObstacleSample, PoseSample, RunEnd};
use planner::geometry::Shape;
use planner::scenario::Scenario;
use planner::sim::{ClosedLoop, Outcome};

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Mode {
    /// Wait for the command answering each step.
    Lockstep,
    /// Step at `dt` of wall-clock time with the latest command.
    Realtime,
}

#[derive(Debug, Parser)]
#[command(
    name = "sensor-sim",
    version,
    about = "The simulated world and sensor of the APF process stack"
)]
struct Cli {
    /// The scenario file.
    #[arg(long, value_name = "FILE")]
    scenario: PathBuf,
    /// The run id: the iceoryx2 prefix of every service of this run.
    #[arg(long, value_name = "ID")]
    run_id: String,
    /// Where to write the trajectory, the report and the ready marker.
    #[arg(long, value_name = "DIR", default_value = ".")]
    run_dir: PathBuf,
    #[arg(long, value_enum, default_value = "lockstep")]
    mode: Mode,
    /// The planner's algorithm, for the report's `algorithm` key.
    #[arg(long, value_name = "NAME", default_value = "unknown")]
    algorithm: String,
    /// Lockstep: how long to wait for a command before ending the run as failed (s).
    #[arg(long, default_value_t = 10.0)]
    command_timeout: f64,
    /// Realtime: a command older than this many control periods is stale (the robot stops).
    #[arg(long, default_value_t = 3)]
    stale_periods: u64,
    /// End the run as interrupted after this many seconds of wall-clock time.
    #[arg(long, value_name = "SECONDS")]
    stop_after: Option<f64>,
}

/// Bad input: exit code 2.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
struct BadInput(String);

fn main() -> ExitCode {
    set_log_level_from_env_or(LogLevel::Warn);
    let cli = Cli::parse();
    match run(&cli) {
        Ok(Outcome::Reached) => ExitCode::SUCCESS,
        Ok(_) => ExitCode::from(1),
        Err(e) => {
            eprintln!("sensor-sim: error: {e:#}");
            if e.is::<BadInput>() {
                ExitCode::from(2)
            } else {
                ExitCode::from(3)
            }
        }
    }
}

/// The map sample of a scenario, or why the bus cannot carry it.
fn map_sample(s: &Scenario) -> Result<Box<MapSample>> {
    let shapes = s.static_map();
    if shapes.len() > bus::MAP_CAPACITY {
        return Err(BadInput(format!(
            "{}: `grid`: the static map has {} rectangles; the bus carries at most {}",
            s.path.display(),
            shapes.len(),
            bus::MAP_CAPACITY
        ))
        .into());
    }
    let mut m = Box::new(MapSample {
        min: s.bounds.min.to_array(),
        max: s.bounds.max.to_array(),
        start: s.robot.start.to_array(),
        goal: s.robot.goal.to_array(),
        radius: s.robot.radius,
        max_speed: s.robot.max_speed,
        goal_tolerance: s.robot.goal_tolerance,
        dt: s.sim.dt,
        seed: s.sensor.seed,
        count: shapes.len() as u32,
        overflow: 0,
        rects: [MapRect::default(); bus::MAP_CAPACITY],
    });
    for (slot, shape) in m.rects.iter_mut().zip(&shapes) {
        if let Shape::Rect {
            center,
            half_extents,
            ..
        } = shape
        {
            *slot = MapRect {
                cx: center.x,
                cy: center.y,
                hx: half_extents.x,
                hy: half_extents.y,
            };
        }
    }
    Ok(m)
}

fn end_code(o: Outcome) -> u32 {
    (match o {
        Outcome::Reached => RunEnd::Reached,
        Outcome::Collision => RunEnd::Collision,
        Outcome::LocalMinimum => RunEnd::LocalMinimum,
        Outcome::Timeout => RunEnd::Timeout,
        Outcome::Unreachable => RunEnd::Unreachable,
        Outcome::Interrupted => RunEnd::Interrupted,
        Outcome::Failed => RunEnd::Failed,
    }) as u32
}

fn run(cli: &Cli) -> Result<Outcome> {
    let scenario = Scenario::load(&cli.scenario).map_err(|e| BadInput(e.to_string()))?;
    let map = map_sample(&scenario)?;
    std::fs::create_dir_all(&cli.run_dir)
        .with_context(|| format!("{}: cannot create the run folder", cli.run_dir.display()))?;
    let node = bus::node(&cli.run_id, "sensor-sim").map_err(|e| match e {
        bus::ConnectError::RunId(_) => anyhow::Error::from(BadInput(format!("--run-id: {e}"))),
        e => e.into(),
    })?;
    let map_pub = bus::publisher::<MapSample>(&node, bus::MAP)?;
    let pose_pub = bus::publisher::<PoseSample>(&node, bus::POSE)?;
    let obstacle_pub = bus::publisher::<ObstacleSample>(&node, bus::OBSTACLES)?;
    let command_sub = bus::subscriber::<CommandSample>(&node, bus::COMMAND)?;
    let pose_event = bus::notifier(&node, bus::POSE)?;
    let map_event = bus::notifier(&node, bus::MAP)?;
    let command_listener = bus::listener(&node, bus::COMMAND)?;
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
        .create::<ipc::Service>()
        .map_err(|e| anyhow::anyhow!("wait set: {e:?}"))?;
    let _guard = waitset
        .attach_notification(&command_listener)
        .map_err(|e| anyhow::anyhow!("wait set attachment: {e:?}"))?;

    map_pub
        .send_copy(*map)
        .map_err(|e| anyhow::anyhow!("sending the map: {e:?}"))?;
    let _ = map_event.notify();
    std::fs::write(cli.run_dir.join("sensor-sim.ready"), b"ready\n").context("ready marker")?;
    let mut heartbeat = bus::Heartbeat::new(&cli.run_dir, "sensor-sim");

    let dt = scenario.sim.dt;
    let started = Instant::now();
    let mut cl = ClosedLoop::new(&scenario);
    let mut rows = String::from("step,time,x,y,vx,vy,mode\n");
    let mut obstacles = Box::<ObstacleSample>::default();
    let mut latest: Option<CommandSample> = None;
    let mut next_tick = Instant::now();
    let period = Duration::from_secs_f64(dt);
    let (outcome, reason) = 'run: loop {
        if let Some(limit) = cli.stop_after
            && started.elapsed().as_secs_f64() >= limit
        {
            break (
                Outcome::Interrupted,
                format!("--stop-after {limit} s passed"),
            );
        }
        heartbeat.beat();
        if let Some(end) = cl.begin() {
            break end;
        }
        let step = cl.step;
        obstacles.fill(step, cl.time(), &cl.sensed);
        let heading = if cl.v.length_squared() > 0.0 {
            cl.v.y.atan2(cl.v.x)
        } else {
            0.0
        };
        let pose = PoseSample {
            sequence: step,
            sim_time: cl.time(),
            x: cl.x.x,
            y: cl.x.y,
            heading,
            vx: cl.v.x,
            vy: cl.v.y,
            ended: 0,
            _reserved: 0,
        };
        obstacle_pub
            .send_copy(*obstacles)
            .map_err(|e| anyhow::anyhow!("sending obstacles: {e:?}"))?;
        pose_pub
            .send_copy(pose)
            .map_err(|e| anyhow::anyhow!("sending the pose: {e:?}"))?;
        let _ = pose_event.notify();

        let command = match cli.mode {
            Mode::Lockstep => {
                // Wait for the command answering this step; keep the map and the history
                // reachable for a late planner meanwhile.
                let deadline = Instant::now() + Duration::from_secs_f64(cli.command_timeout);
                loop {
                    let mut found = None;
                    while let Some(s) = command_sub
                        .receive()
                        .map_err(|e| anyhow::anyhow!("receiving commands: {e:?}"))?
                    {
                        if s.answers == step {
                            found = Some(*s);
                        }
                    }
                    if let Some(c) = found {
                        break c;
                    }
                    if Instant::now() >= deadline {
                        break 'run (
                            Outcome::Failed,
                            format!(
                                "no command answering step {step} within {} s",
                                cli.command_timeout
                            ),
                        );
                    }
                    let _ = map_pub.update_connections();
                    let _ = pose_pub.update_connections();
                    let _ = obstacle_pub.update_connections();
                    heartbeat.beat();
                    match waitset.wait_and_process_once_with_timeout(
                        |_| {
                            let _ = command_listener.try_wait(|_| {});
                            CallbackProgression::Continue
                        },
                        Duration::from_millis(50),
                    ) {
                        Ok(WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt) => {
                            break 'run (Outcome::Interrupted, "stopped by a signal".into());
                        }
                        Ok(_) => {}
                        Err(e) => bail!("waiting for commands: {e:?}"),
                    }
                }
            }
            Mode::Realtime => {
                next_tick += period;
                let now = Instant::now();
                if next_tick > now {
                    match waitset.wait_and_process_once_with_timeout(
                        |_| {
                            let _ = command_listener.try_wait(|_| {});
                            CallbackProgression::Continue
                        },
                        next_tick - now,
                    ) {
                        Ok(WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt) => {
                            break 'run (Outcome::Interrupted, "stopped by a signal".into());
                        }
                        Ok(_) => {}
                        Err(e) => bail!("waiting for the next tick: {e:?}"),
                    }
                    // Sleep out the rest of the period (notifications may wake early).
                    let left = next_tick.saturating_duration_since(Instant::now());
                    std::thread::sleep(left);
                }
                let _ = map_pub.update_connections();
                while let Some(s) = command_sub
                    .receive()
                    .map_err(|e| anyhow::anyhow!("receiving commands: {e:?}"))?
                {
                    latest = Some(*s);
                }
                match latest {
                    // Fresh enough: apply it.
                    Some(c) if c.answers + cli.stale_periods >= step => c,
                    // Stale or none yet: the robot stops.
                    _ => CommandSample {
                        answers: step,
                        ..Default::default()
                    },
                }
            }
        };
        let velocity = DVec2::new(command.vx, command.vy);
        let m = &mut cl.metrics;
        m.compute_s += command.compute_s;
        m.local_minima += command.local_minima;
        m.mode_switches += command.mode_switches;
        m.virtual_targets += command.virtual_targets;
        m.replans += command.replans;
        let give_up = match command.give_up {
            1 => Some(GiveUp::LocalMinimum(
                "the planner gave up at a local minimum".into(),
            )),
            2 => Some(GiveUp::Unreachable(
                "the planner declared the goal unreachable".into(),
            )),
            _ => None,
        };
        rows.push_str(&format!(
            "{},{},{},{},{},{},{}\n",
            step,
            cl.time(),
            cl.x.x,
            cl.x.y,
            velocity.x,
            velocity.y,
            bus::mode_label(command.mode)
        ));
        if !velocity.is_finite() {
            break (
                Outcome::Failed,
                format!("the command answering step {step} is not finite"),
            );
        }
        if let Some(end) = cl.finish(velocity, give_up.as_ref()) {
            break end;
        }
    };
    // The last pose says the run ended, so the planner and the viewer leave too.
    let last = PoseSample {
        sequence: cl.step,
        sim_time: cl.time(),
        x: cl.x.x,
        y: cl.x.y,
        heading: 0.0,
        vx: cl.v.x,
        vy: cl.v.y,
        ended: end_code(outcome),
        _reserved: 0,
    };
    let _ = pose_pub.send_copy(last);
    let _ = pose_event.notify();
    let report = cl.report(&cli.algorithm, outcome, reason);
    std::fs::write(cli.run_dir.join("trajectory.csv"), rows).context("writing trajectory.csv")?;
    std::fs::write(
        cli.run_dir.join("report.json"),
        serde_json::to_string_pretty(&report)?,
    )
    .context("writing report.json")?;
    eprintln!(
        "sensor-sim: {} after {} steps ({})",
        report.outcome.label(),
        report.iterations,
        report.reason
    );
    Ok(outcome)
}
