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

use anyhow::{Context, Result};
use clap::{Parser, ValueEnum};
use glam::DVec2;
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use planner::ids::{ProcessName, RunId};
use planner::sim::{ClosedLoop, Command, Outcome};
use planner::world::{Drive, Scenario, Shape, Twist};
use planner::{Algorithm, GiveUp};
use planner_app::{BadInput, Heartbeat, bad, exit_code, outcome_code};
use planner_bus::{
    self as bus, Bus, CommandSample, GiveUpCode, MapRect, MapSample, ObstacleSample, PoseSample,
    ScanSample,
};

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
    run_id: RunId,
    /// Where to write the trajectory, the report and the ready marker.
    #[arg(long, value_name = "DIR", default_value = ".")]
    run_dir: PathBuf,
    #[arg(long, value_enum, default_value = "lockstep")]
    mode: Mode,
    /// The planner's algorithm, for the report's `algorithm` key (`unknown` if not given).
    #[arg(long, value_enum, value_name = "NAME")]
    algorithm: Option<Algorithm>,
    /// Lockstep: how long to wait for a command before ending the run as failed (s).
    #[arg(long, default_value_t = 10.0)]
    command_timeout: f64,
    /// Realtime: a command older than this is stale and the robot stops, as the Jackal's
    /// `diff_drive_controller` does after its `cmd_vel_timeout` (s).
    #[arg(long, value_name = "SECONDS", default_value_t = 0.25, value_parser = cmd_timeout)]
    cmd_timeout: f64,
    /// End the run as interrupted after this many seconds of wall-clock time.
    #[arg(long, value_name = "SECONDS")]
    stop_after: Option<f64>,
    /// Low-latency mode (lockstep): after sending a pose, spin on the command subscriber for
    /// up to this many microseconds before blocking (0: block at once). Costs that CPU time.
    #[arg(long, value_name = "US", default_value_t = 0, value_parser = clap::value_parser!(u32).range(0..=100_000))]
    spin_us: u32,
}

/// `--cmd-timeout`: a finite number of seconds, at least 0.
fn cmd_timeout(s: &str) -> Result<f64, String> {
    let v: f64 = s
        .parse()
        .map_err(|_| format!("`{s}` is not a number of seconds"))?;
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(format!(
            "must be a finite number of seconds >= 0, found {v}"
        ))
    }
}

fn main() -> ExitCode {
    planner_app::init_logging();
    let cli = Cli::parse();
    exit_code(run(&cli).map(outcome_code))
}

/// The static map of a scenario as the bus carries it, or why it cannot.
fn map_rects(s: &Scenario) -> Result<Vec<MapRect>> {
    let shapes = s.static_map();
    if shapes.len() > bus::MAP_CAPACITY {
        return Err(bad(format!(
            "{}: `{}`: the static map has {} rectangles; the bus carries at most {}",
            s.path.display(),
            s.grid.as_ref().map_or("grid", |g| g.key),
            shapes.len(),
            bus::MAP_CAPACITY
        )));
    }
    Ok(shapes
        .iter()
        .filter_map(|shape| match shape {
            Shape::Rect {
                center,
                half_extents,
                ..
            } => Some(MapRect {
                cx: center.x,
                cy: center.y,
                hx: half_extents.x,
                hy: half_extents.y,
            }),
            _ => None,
        })
        .collect())
}

/// Writes the map sample of a scenario in place (`m` starts zeroed).
fn write_map(m: &mut MapSample, s: &Scenario, rects: &[MapRect]) {
    m.min = s.bounds.min.to_array();
    m.max = s.bounds.max.to_array();
    m.start = s.robot.start.to_array();
    m.goal = s.robot.goal.to_array();
    m.radius = s.robot.radius;
    m.max_speed = s.robot.max_speed;
    m.goal_tolerance = s.robot.goal_tolerance;
    m.dt = s.sim.dt;
    m.drive = s.robot.drive.into();
    m.map_cell_um = planner::sim::map_cell_um(s);
    if let Some(l) = s.robot.limits {
        m.max_reverse_speed = l.max_reverse_speed;
        m.max_turn_rate = l.max_turn_rate;
        m.max_accel = l.max_accel;
        m.max_turn_accel = l.max_turn_accel;
    }
    if let Some(f) = &s.robot.footprint {
        m.footprint_count = f.len() as u32;
        for (slot, p) in m.footprint.iter_mut().zip(f) {
            *slot = p.to_array();
        }
    }
    m.seed = s.sensor.seed;
    m.count = rects.len() as u32;
    m.overflow = 0;
    m.rects[..rects.len()].copy_from_slice(rects);
}

fn run(cli: &Cli) -> Result<Outcome> {
    let scenario = Scenario::load(&cli.scenario).map_err(|e| BadInput(e.to_string()))?;
    let rects = map_rects(&scenario)?;
    std::fs::create_dir_all(&cli.run_dir)
        .with_context(|| format!("{}: cannot create the run folder", cli.run_dir.display()))?;
    let bus = Bus::open(&cli.run_id, ProcessName::SensorSim)?;
    let maps = bus.sender(bus::MAP)?;
    let poses = bus.sender(bus::POSE)?;
    let obstacle_samples = bus.sender(bus::OBSTACLES)?;
    // Only a scenario with a laser publishes scans.
    let scans = scenario
        .sensor
        .laser
        .is_some()
        .then(|| bus.sender(bus::SCAN))
        .transpose()?;
    let commands = bus.receiver(bus::COMMAND)?;
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
        .create::<ipc::Service>()
        .context("cannot create the wait set")?;
    let _guard = waitset
        .attach_notification(commands.listener())
        .context("cannot attach the command listener to the wait set")?;

    // Written in place in shared memory, like the obstacles every step.
    maps.send_in_place(|m| write_map(m, &scenario, &rects))?;
    std::fs::write(cli.run_dir.join("sensor-sim.ready"), b"ready\n").context("ready marker")?;
    let mut heartbeat = Heartbeat::new(&cli.run_dir, ProcessName::SensorSim.as_str());

    let dt = scenario.sim.dt;
    let started = Instant::now();
    let mut cl = ClosedLoop::new(&scenario);
    let mut rows = String::from(planner::sim::TRAJECTORY_HEADER);
    let mut latest: Option<CommandSample> = None;
    let mut next_tick = Instant::now();
    let period = Duration::from_secs_f64(dt);
    let spin = Duration::from_micros(u64::from(cli.spin_us));
    if cli.spin_us > 0 && cli.mode == Mode::Lockstep {
        tracing::info!(
            "low-latency mode: spinning up to {} us for each command before blocking",
            cli.spin_us
        );
    }
    // The notification of a command found by spinning, read once the next pose is out.
    let mut unread_event = false;
    let (outcome, reason) = 'run: loop {
        if let Some(limit) = cli.stop_after
            && started.elapsed().as_secs_f64() >= limit
        {
            break (
                Outcome::Interrupted,
                format!("--stop-after {limit} s passed"),
            );
        }
        let (time, left) = (cl.time(), (cl.x - scenario.robot.goal).length());
        heartbeat.beat_with(|| format!("t = {time:.1} s, {left:.2} m to the goal"));
        if let Some(end) = cl.begin() {
            break end;
        }
        let step = cl.step;
        let pose = PoseSample {
            sequence: step,
            sim_time: cl.time(),
            x: cl.x.x,
            y: cl.x.y,
            heading: cl.heading,
            vx: cl.v.x,
            vy: cl.v.y,
            v: cl.twist.v,
            omega: cl.twist.omega,
            ended: 0,
            _reserved: 0,
        };
        // The obstacles go out before the pose that wakes the readers.
        let (time, sensed) = (cl.time(), &cl.sensed);
        obstacle_samples
            .send_in_place_quietly(|o: &mut ObstacleSample| o.fill(step, time, sensed))?;
        // The scan too, written where it lies in the loaned sample.
        if let (Some(scans), Some(scan)) = (&scans, cl.scan()) {
            scans.send_in_place_quietly(|s: &mut ScanSample| s.fill(step, &scan, dt))?;
        }
        poses.send(pose)?;
        if unread_event {
            commands.clear_events();
            unread_event = false;
        }

        let command = match cli.mode {
            Mode::Lockstep => {
                // Wait for the command answering this step; keep the map and the history
                // reachable for a late planner meanwhile.
                let deadline = Instant::now() + Duration::from_secs_f64(cli.command_timeout);
                loop {
                    let mut found = None;
                    while let Some(s) = commands.receive()? {
                        if s.answers == step {
                            found = Some(*s);
                        }
                    }
                    if let Some(c) = found {
                        break c;
                    }
                    // Low-latency mode: spin for the answer first; block only when none came.
                    if !spin.is_zero()
                        && let Some(c) = commands.spin_receive(spin)?
                    {
                        unread_event = true;
                        if c.answers == step {
                            break *c;
                        }
                        continue;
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
                    maps.update_connections();
                    poses.update_connections();
                    obstacle_samples.update_connections();
                    if let Some(scans) = &scans {
                        scans.update_connections();
                    }
                    heartbeat.beat();
                    match waitset.wait_and_process_once_with_timeout(
                        |_| {
                            commands.clear_events();
                            CallbackProgression::Continue
                        },
                        Duration::from_millis(50),
                    ) {
                        Ok(WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt) => {
                            break 'run (Outcome::Interrupted, "stopped by a signal".into());
                        }
                        Ok(_) => {}
                        Err(e) => return Err(anyhow::Error::new(e).context("waiting for commands")),
                    }
                }
            }
            Mode::Realtime => {
                next_tick += period;
                let now = Instant::now();
                if next_tick > now {
                    match waitset.wait_and_process_once_with_timeout(
                        |_| {
                            commands.clear_events();
                            CallbackProgression::Continue
                        },
                        next_tick - now,
                    ) {
                        Ok(WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt) => {
                            break 'run (Outcome::Interrupted, "stopped by a signal".into());
                        }
                        Ok(_) => {}
                        Err(e) => {
                            return Err(anyhow::Error::new(e).context("waiting for the next tick"));
                        }
                    }
                    // Sleep out the rest of the period (notifications may wake early).
                    let left = next_tick.saturating_duration_since(Instant::now());
                    std::thread::sleep(left);
                }
                maps.update_connections();
                while let Some(s) = commands.receive()? {
                    latest = Some(*s);
                }
                match latest {
                    // Fresh enough: apply it.
                    Some(c)
                        if (step.saturating_sub(c.answers)) as f64 * dt
                            <= cli.cmd_timeout + 1e-9 =>
                    {
                        c
                    }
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
        m.max_step_s = m.max_step_s.max(command.compute_s);
        m.local_minima += command.local_minima;
        m.mode_switches += command.mode_switches;
        m.virtual_targets += command.virtual_targets;
        m.replans += command.replans;
        if command.replans > 0 {
            m.replan_s += command.compute_s;
            m.max_replan_step_s = m.max_replan_step_s.max(command.compute_s);
        }
        let give_up = match GiveUpCode::try_from(command.give_up) {
            Ok(GiveUpCode::LocalMinimum) => Some(GiveUp::LocalMinimum(
                "the planner gave up at a local minimum".into(),
            )),
            Ok(GiveUpCode::Unreachable) => Some(GiveUp::Unreachable(
                "the planner declared the goal unreachable".into(),
            )),
            Ok(GiveUpCode::Planning) => None,
            Err(e) => {
                break (
                    Outcome::Failed,
                    format!("the command answering step {step}: {e}"),
                );
            }
        };
        let command_of = match scenario.robot.drive {
            Drive::Holonomic => Command::Velocity(velocity),
            Drive::Differential => Command::Twist(Twist {
                v: command.v,
                omega: command.omega,
            }),
        };
        rows.push_str(&planner::sim::trajectory_row(
            step,
            cl.time(),
            cl.x,
            velocity,
            bus::mode_of(command.mode).map_or("none", |m| m.label()),
            cl.heading,
            match command_of {
                Command::Twist(t) => Some(t),
                Command::Velocity(_) => None,
            },
        ));
        if !velocity.is_finite() || !command.v.is_finite() || !command.omega.is_finite() {
            break (
                Outcome::Failed,
                format!("the command answering step {step} is not finite"),
            );
        }
        if let Some(end) = cl.finish(command_of, give_up.as_ref()) {
            break end;
        }
    };
    // The last pose says the run ended, so the planner and the viewer leave too.
    let last = PoseSample {
        sequence: cl.step,
        sim_time: cl.time(),
        x: cl.x.x,
        y: cl.x.y,
        heading: cl.heading,
        vx: cl.v.x,
        vy: cl.v.y,
        v: cl.twist.v,
        omega: cl.twist.omega,
        ended: outcome.into(),
        _reserved: 0,
    };
    if let Err(e) = poses.send(last) {
        tracing::warn!(
            "the last pose (the run's end) was not sent: {:#}",
            anyhow::Error::new(e)
        );
    }
    let algorithm = cli.algorithm.map_or("unknown", Algorithm::name);
    let report = cl.report(algorithm, outcome, reason);
    // The last row is where the robot ended (after a collision: where its disc touched).
    rows.push_str(&planner::sim::trajectory_end(
        cl.step,
        cl.time(),
        cl.x,
        cl.heading,
    ));
    std::fs::write(cli.run_dir.join("trajectory.csv"), rows).context("writing trajectory.csv")?;
    std::fs::write(
        cli.run_dir.join("report.json"),
        serde_json::to_string_pretty(&report)?,
    )
    .context("writing report.json")?;
    tracing::info!(
        "{} after {} steps ({})",
        report.outcome.label(),
        report.iterations,
        report.reason
    );
    Ok(outcome)
}
