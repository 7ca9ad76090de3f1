//! `planner run`: the planner as a process of the stack. The same algorithm library as
//! `planner plan`, fed only by what arrives on the bus: it waits for the map (history: a late
//! or restarted planner gets it), then answers every pose with a command, and publishes its
//! status for the viewer. It leaves when the pose says the run ended, or on Ctrl-C / SIGTERM.

use std::path::Path;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use glam::DVec2;
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use planner::ids::{ProcessName, RunId};
use planner::world::Twist;
use planner::{Algorithm, Observation, Outcome, Params, Planner, PlannerSetup, StepOutput};
use planner_app::Heartbeat;
use planner_bus::{
    self as bus, Bus, CommandSample, GiveUpCode, InvalidSample, PoseSample, StatusSample,
};
use planner_record::{RecordError, Recorder, Sinks};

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
    run_id: &RunId,
    run_dir: &Path,
    algorithm: Algorithm,
    params: Params,
    sinks: &Sinks,
    spin: Duration,
    record_rays: &[u64],
) -> Result<ProcessEnd> {
    let bus = Bus::open(run_id, ProcessName::Planner)?;
    let maps = bus.receiver(bus::MAP)?;
    let poses = bus.receiver(bus::POSE)?;
    let obstacle_samples = bus.receiver(bus::OBSTACLES)?;
    let scans = bus.receiver(bus::SCAN)?;
    let commands = bus.sender(bus::COMMAND)?;
    let statuses = bus.sender(bus::STATUS)?;
    std::fs::create_dir_all(run_dir)
        .with_context(|| format!("{}: cannot create the run folder", run_dir.display()))?;
    std::fs::write(run_dir.join("planner.ready"), b"ready\n").context("ready marker")?;
    let mut heartbeat = Heartbeat::new(run_dir, ProcessName::Planner.as_str());
    heartbeat.beat();
    if !spin.is_zero() {
        tracing::info!(
            "low-latency mode: spinning up to {} us for each pose before blocking",
            spin.as_micros()
        );
    }

    // The map first (from history if it was published before this process started), waiting
    // on the map's listener alone.
    let map = {
        let waitset = wait_set()?;
        let _map_guard = waitset
            .attach_notification(maps.listener())
            .context("cannot attach the map listener to the wait set")?;
        loop {
            if let Some(m) = maps.receive()? {
                m.validate()?;
                break m;
            }
            heartbeat.beat();
            if !wait_on(&waitset, || maps.clear_events(), Duration::from_millis(100))? {
                return Ok(ProcessEnd::Signalled);
            }
        }
    };
    // Then one listener, the pose's: a step costs one wake-up (none when spinning) and the
    // reads of that one notification, nothing for a map that no longer comes.
    let waitset = wait_set()?;
    let _pose_guard = waitset
        .attach_notification(poses.listener())
        .context("cannot attach the pose listener to the wait set")?;
    let wait = |timeout: Duration| wait_on(&waitset, || poses.clear_events(), timeout);
    let setup = PlannerSetup {
        bounds: map.bounds(),
        static_map: map.shapes(),
        map_cell: map.map_cell(),
        goal: DVec2::from_array(map.goal),
        radius: map.radius,
        footprint: map.footprint(),
        max_speed: map.max_speed,
        goal_tolerance: map.goal_tolerance,
        dt: map.dt,
        drive: map.limits(),
        params,
    };
    // A recording that fails (a full disk, a bad path) never stops the robot: the planner
    // says so once and plans on without it.
    let footprint = map.footprint();
    let recording = sinks.any().then(|| {
        Recorder::open(sinks, run_id.as_str(), &setup, algorithm).map(|mut r| {
            if let Some(f) = footprint {
                r.set_footprint(f);
            }
            r.set_rays_at(record_rays.to_vec());
            r
        })
    });
    drop(map);
    let mut recorder = match recording {
        Some(Ok(r)) => Some(r),
        Some(Err(e)) => {
            tracing::warn!("recording off: {:#}", anyhow::Error::new(e));
            None
        }
        None => None,
    };
    let give_up_recording = |recorder: &mut Option<Recorder>, e: RecordError| {
        tracing::warn!("recording off: {:#}", anyhow::Error::new(e));
        *recorder = None;
    };
    let mut planner = Planner::new(algorithm, setup);
    let mut out = StepOutput::default();
    let mut sensed = Vec::new();
    // The newest obstacle sample, decoded where it lies in shared memory (nothing copied
    // out of it first), and whether it was valid.
    let mut obstacles_valid: Result<(), InvalidSample> = Ok(());
    let mut scan_sample = None;
    let mut answered: Option<u64> = None;
    // Poses planned on (realtime: a planner that falls behind answers only the newest).
    let mut planned = 0u64;
    let mut rejected = 0u32;
    let mut last_time: Option<f64> = None;
    let mut unread_event = false;
    // A pose received while spinning, planned on at the top of the loop.
    let mut spun: Option<PoseSample> = None;
    loop {
        // The newest pose; obstacles are published before their pose, so they are here.
        let mut pose: Option<PoseSample> = spun.take();
        while let Some(p) = poses.receive()? {
            pose = Some(*p);
        }
        if let Some(o) = obstacle_samples.latest()? {
            obstacles_valid = o.decode(&mut sensed);
        }
        // With a laser, the newest scan, held where it lies in shared memory and planned on
        // there (receiving the next one drops it: at most two are borrowed at once).
        while let Some(s) = scans.receive()? {
            scan_sample = Some(s);
        }
        if let Some(pose) = pose {
            if pose.ended != 0 {
                tracing::info!("the run ended: {planned} poses planned on, {rejected} rejected");
                if let Some(r) = recorder.take()
                    && let Err(e) = r.finish(end_label(pose.ended), "the run ended")
                {
                    tracing::warn!("the recording is incomplete: {:#}", anyhow::Error::new(e));
                }
                return Ok(ProcessEnd::RunEnded);
            }
            if answered.is_none_or(|a| pose.sequence > a) {
                let valid = pose
                    .validate()
                    .and_then(|()| match last_time {
                        Some(t) if pose.sim_time < t => Err(InvalidSample {
                            sample: "pose",
                            sequence: pose.sequence,
                            field: "sim_time".into(),
                            rule: format!("time goes backwards ({} s after {t} s)", pose.sim_time),
                        }),
                        _ => Ok(()),
                    })
                    .and_then(|()| obstacles_valid.clone())
                    .and_then(|()| match &scan_sample {
                        None => Ok(None),
                        Some(s) if s.sequence != pose.sequence => Err(InvalidSample {
                            sample: "scan",
                            sequence: s.sequence,
                            field: "sequence".into(),
                            rule: format!(
                                "must be the pose's ({}): the scan is stale",
                                pose.sequence
                            ),
                        }),
                        Some(s) => s.scan().map(Some),
                    });
                match valid {
                    Err(e) => {
                        // Keep the last good state, count the reject, never command garbage.
                        rejected += 1;
                        tracing::warn!("rejected: {e}");
                        if let Some(r) = recorder.as_mut()
                            && let Err(err) =
                                r.rejected(pose.sequence, pose.sim_time, &e.to_string())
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
                        commands.send(hold)?;
                        answered = Some(pose.sequence);
                    }
                    Ok(scan) => {
                        let obs = Observation {
                            step: pose.sequence,
                            time: pose.sim_time,
                            position: DVec2::new(pose.x, pose.y),
                            velocity: DVec2::new(pose.vx, pose.vy),
                            heading: pose.heading,
                            twist: Twist {
                                v: pose.v,
                                omega: pose.omega,
                            },
                            obstacles: &sensed,
                            scan,
                        };
                        last_time = Some(pose.sim_time);
                        let started = Instant::now();
                        planner.step_into(&obs, &mut out);
                        let compute = started.elapsed().as_secs_f64();
                        if let Some(r) = recorder.as_mut()
                            && let Err(err) = planner_record::record_step(
                                r,
                                pose.sequence,
                                pose.sim_time,
                                obs.position,
                                pose.heading,
                                if scan.is_some() {
                                    planner.perceived()
                                } else {
                                    &sensed
                                },
                                scan.as_ref().zip(planner.perception()),
                                &out,
                            )
                        {
                            give_up_recording(&mut recorder, err);
                        }
                        // The status first (for observers: losing one never stops the robot),
                        // the command last: answering is the last thing a step does before the
                        // planner blocks, so the scheduler wakes the sensor on this same CPU
                        // instead of waking another, idle one (see the README's round trip).
                        let status = status_of(pose.sequence, &out, rejected);
                        if let Err(e) = statuses.send(status) {
                            tracing::debug!("status not sent: {e}");
                        }
                        let command = CommandSample::from_output(pose.sequence, &out, compute);
                        commands.send(command)?;
                        answered = Some(pose.sequence);
                        planned += 1;
                    }
                }
            }
        }
        // The notification of a pose found by spinning, read after the answer went out.
        if unread_event {
            poses.clear_events();
            unread_event = false;
        }
        heartbeat.beat();
        // Low-latency mode: spin for the next pose first; block only when none came.
        if !spin.is_zero()
            && let Some(p) = poses.spin_receive(spin)?
        {
            spun = Some(*p);
            unread_event = true;
            continue;
        }
        if !wait(Duration::from_secs(1))? {
            // Ctrl-C / SIGTERM: leave the loop, flush and close the recording.
            if let Some(r) = recorder.take()
                && let Err(e) = r.finish("interrupted", "stopped by a signal")
            {
                tracing::warn!("the recording is incomplete: {:#}", anyhow::Error::new(e));
            }
            return Ok(ProcessEnd::Signalled);
        }
    }
}

fn wait_set() -> Result<WaitSet<ipc::Service>> {
    WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
        .create::<ipc::Service>()
        .context("cannot create the wait set")
}

/// Waits for a notification (then `clear`s it) or the timeout; `false` on Ctrl-C / SIGTERM.
fn wait_on(waitset: &WaitSet<ipc::Service>, clear: impl Fn(), timeout: Duration) -> Result<bool> {
    match waitset.wait_and_process_once_with_timeout(
        |_| {
            clear();
            CallbackProgression::Continue
        },
        timeout,
    ) {
        Ok(WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt) => Ok(false),
        Ok(_) => Ok(true),
        Err(e) => Err(anyhow::Error::new(e).context("waiting on the bus")),
    }
}

/// The outcome label of a pose's `ended` code (an unknown code is a failed run).
fn end_label(code: u32) -> &'static str {
    Outcome::try_from(code).unwrap_or(Outcome::Failed).label()
}

fn status_of(sequence: u64, out: &StepOutput, rejected: u32) -> StatusSample {
    let mut s = StatusSample {
        sequence,
        mode: bus::mode_code(out.mode),
        give_up: GiveUpCode::of(out.give_up.as_ref()).into(),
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
