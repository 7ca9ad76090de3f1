//! `planner run`: the planner as a process of the stack. The same algorithm library as
//! `planner plan`, fed only by what arrives on the bus: it waits for the map (history: a late
//! or restarted planner gets it), then answers every pose with a command, and publishes its
//! status for the viewer. It leaves when the pose says the run ended, or on Ctrl-C / SIGTERM.

use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::{Context, Result, anyhow, bail};
use glam::DVec2;
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;

use planner::algorithm::{Algorithm, Observation, Planner, PlannerSetup, StepOutput};
use planner::bus::{self, CommandSample, MapSample, ObstacleSample, PoseSample, StatusSample};
use planner::params::Params;
use planner::record::Recorder;

/// How the process ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ProcessEnd {
    /// The run ended (the last pose said so).
    RunEnded,
    /// Ctrl-C or SIGTERM.
    Signalled,
}

/// Runs the planner process until the run ends or a signal arrives.
pub fn run(
    run_id: &str,
    run_dir: &Path,
    algorithm: Algorithm,
    params: Params,
    rrd: Option<&Path>,
) -> Result<ProcessEnd> {
    let node = bus::node(run_id, "planner")?;
    let map_sub = bus::subscriber::<MapSample>(&node, bus::MAP)?;
    let pose_sub = bus::subscriber::<PoseSample>(&node, bus::POSE)?;
    let obstacle_sub = bus::subscriber::<ObstacleSample>(&node, bus::OBSTACLES)?;
    let command_pub = bus::publisher::<CommandSample>(&node, bus::COMMAND)?;
    let status_pub = bus::publisher::<StatusSample>(&node, bus::STATUS)?;
    let pose_listener = bus::listener(&node, bus::POSE)?;
    let map_listener = bus::listener(&node, bus::MAP)?;
    let command_event = bus::notifier(&node, bus::COMMAND)?;
    let status_event = bus::notifier(&node, bus::STATUS)?;
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
        .create::<ipc::Service>()
        .map_err(|e| anyhow!("wait set: {e:?}"))?;
    let _pose_guard = waitset
        .attach_notification(&pose_listener)
        .map_err(|e| anyhow!("wait set: {e:?}"))?;
    let _map_guard = waitset
        .attach_notification(&map_listener)
        .map_err(|e| anyhow!("wait set: {e:?}"))?;
    std::fs::create_dir_all(run_dir)
        .with_context(|| format!("{}: cannot create the run folder", run_dir.display()))?;
    std::fs::write(run_dir.join("planner.ready"), b"ready\n").context("ready marker")?;
    let mut heartbeat = bus::Heartbeat::new(run_dir, "planner");
    heartbeat.beat();

    let wait = |timeout: Duration| -> Result<bool> {
        match waitset.wait_and_process_once_with_timeout(
            |_| {
                let _ = pose_listener.try_wait(|_| {});
                let _ = map_listener.try_wait(|_| {});
                CallbackProgression::Continue
            },
            timeout,
        ) {
            Ok(WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt) => Ok(false),
            Ok(_) => Ok(true),
            Err(e) => bail!("waiting on the bus: {e:?}"),
        }
    };

    // The map first (from history if it was published before this process started).
    let map = loop {
        if let Some(m) = map_sub
            .receive()
            .map_err(|e| anyhow!("receiving the map: {e:?}"))?
        {
            let m: Box<MapSample> = Box::new(*m);
            m.validate()?;
            break m;
        }
        heartbeat.beat();
        if !wait(Duration::from_millis(100))? {
            return Ok(ProcessEnd::Signalled);
        }
    };
    let setup = PlannerSetup {
        bounds: map.bounds(),
        static_map: map.shapes(),
        goal: DVec2::from_array(map.goal),
        radius: map.radius,
        max_speed: map.max_speed,
        goal_tolerance: map.goal_tolerance,
        dt: map.dt,
        params,
    };
    // A recording that fails (a full disk, a bad path) never stops the robot: the planner
    // says so once and plans on without it.
    let mut recorder = match rrd.map(|path| Recorder::create(path, run_id, &setup, algorithm)) {
        Some(Ok(r)) => Some(r),
        Some(Err(e)) => {
            eprintln!("planner: recording off: {e}");
            None
        }
        None => None,
    };
    let give_up_recording = |recorder: &mut Option<Recorder>, e: planner::record::RecordError| {
        eprintln!("planner: recording off: {e}");
        *recorder = None;
    };
    let mut planner = Planner::new(algorithm, setup);
    let mut out = StepOutput::default();
    let mut sensed = Vec::new();
    let mut obstacles: Box<ObstacleSample> = Box::default();
    let mut answered: Option<u64> = None;
    let mut rejected = 0u32;
    let mut last_time: Option<f64> = None;
    loop {
        // The newest pose; obstacles are published before their pose, so they are here.
        let mut pose: Option<PoseSample> = None;
        while let Some(p) = pose_sub
            .receive()
            .map_err(|e| anyhow!("receiving poses: {e:?}"))?
        {
            pose = Some(*p);
        }
        while let Some(o) = obstacle_sub
            .receive()
            .map_err(|e| anyhow!("receiving obstacles: {e:?}"))?
        {
            *obstacles = *o;
        }
        if let Some(pose) = pose {
            if pose.ended != 0 {
                if let Some(r) = recorder.take()
                    && let Err(e) = r.finish(end_label(pose.ended), "the run ended")
                {
                    eprintln!("planner: the recording is incomplete: {e}");
                }
                return Ok(ProcessEnd::RunEnded);
            }
            if answered.is_none_or(|a| pose.sequence > a) {
                let valid = pose
                    .validate()
                    .and_then(|()| match last_time {
                        Some(t) if pose.sim_time < t => Err(bus::InvalidSample {
                            sample: "pose",
                            sequence: pose.sequence,
                            field: "sim_time".into(),
                            rule: format!("time goes backwards ({} s after {t} s)", pose.sim_time),
                        }),
                        _ => Ok(()),
                    })
                    .and_then(|()| obstacles.decode(&mut sensed));
                if let Err(e) = valid {
                    // Keep the last good state, count the reject, never command garbage.
                    rejected += 1;
                    eprintln!("planner: rejected: {e}");
                    if let Some(r) = recorder.as_mut()
                        && let Err(err) = r.rejected(pose.sequence, pose.sim_time, &e.to_string())
                    {
                        give_up_recording(&mut recorder, err);
                    }
                    // Answer anyway, with the robot held still: a lockstep world waits for
                    // every answer, and a command is never planned on bad data.
                    let hold = CommandSample {
                        answers: pose.sequence,
                        mode: bus::mode_code(out.mode),
                        ..CommandSample::default()
                    };
                    command_pub
                        .send_copy(hold)
                        .map_err(|e| anyhow!("sending the command: {e:?}"))?;
                    let _ = command_event.notify();
                    answered = Some(pose.sequence);
                } else {
                    let obs = Observation {
                        step: pose.sequence,
                        time: pose.sim_time,
                        position: DVec2::new(pose.x, pose.y),
                        velocity: DVec2::new(pose.vx, pose.vy),
                        obstacles: &sensed,
                    };
                    last_time = Some(pose.sim_time);
                    let started = Instant::now();
                    planner.step_into(&obs, &mut out);
                    let compute = started.elapsed().as_secs_f64();
                    if let Some(r) = recorder.as_mut()
                        && let Err(err) =
                            r.step(pose.sequence, pose.sim_time, obs.position, &sensed, &out)
                    {
                        give_up_recording(&mut recorder, err);
                    }
                    let command = CommandSample::from_output(pose.sequence, &out, compute);
                    command_pub
                        .send_copy(command)
                        .map_err(|e| anyhow!("sending the command: {e:?}"))?;
                    let _ = command_event.notify();
                    answered = Some(pose.sequence);
                    let status = status_of(pose.sequence, &out, rejected);
                    let _ = status_pub.send_copy(status);
                    let _ = status_event.notify();
                }
            }
        }
        heartbeat.beat();
        if !wait(Duration::from_secs(1))? {
            // Ctrl-C / SIGTERM: leave the loop, flush and close the recording.
            if let Some(r) = recorder.take()
                && let Err(e) = r.finish("interrupted", "stopped by a signal")
            {
                eprintln!("planner: the recording is incomplete: {e}");
            }
            return Ok(ProcessEnd::Signalled);
        }
    }
}

fn end_label(code: u32) -> &'static str {
    match code {
        1 => "reached",
        2 => "collision",
        3 => "local_minimum",
        4 => "timeout",
        5 => "unreachable",
        6 => "interrupted",
        _ => "failed",
    }
}

fn status_of(sequence: u64, out: &StepOutput, rejected: u32) -> StatusSample {
    let mut s = StatusSample {
        sequence,
        mode: bus::mode_code(out.mode),
        give_up: u32::from(out.give_up.is_some()),
        f_att: out.f_att.to_array(),
        f_rep: out.f_rep.to_array(),
        f_total: out.f_total.to_array(),
        rejected,
        ..Default::default()
    };
    if let Some(vt) = &out.virtual_target {
        s.has_virtual_target = 1;
        s.virtual_target = vt.point.to_array();
    }
    if let Some(path) = &out.path {
        let n = path.key_points.len().min(bus::MAX_KEY_POINTS);
        s.key_point_count = n as u32;
        s.key_points_dropped = (path.key_points.len() - n) as u32;
        for (slot, k) in s.key_points.iter_mut().zip(&path.key_points) {
            *slot = k.to_array();
        }
    }
    s
}
