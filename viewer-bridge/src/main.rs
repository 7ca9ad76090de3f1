//! `viewer-bridge`: subscribes to everything on the bus of one run and logs the world as the
//! bus shows it to a Rerun recording (`.rrd`): the static map (once, static), the sensed
//! obstacles (moving ones move), the robot and its trail, the commands, the planner's forces
//! and mode. It leaves when the pose says the run ended, or on Ctrl-C / SIGTERM; either way it
//! flushes and drops the recording, so the file is complete.
//!
//! With `--connect [URL]` or `--spawn` it streams to a live Rerun viewer as well.
//!
//! Entity paths (stable): `world/map`, `world/goal`, `world/obstacles`, `world/robot`,
//! `world/robot/trail`, `world/robot/command`, `world/robot/force`, `status/mode`, and with a
//! laser `world/scan` (each scan's hits in the map frame, as `planner/scan` in the planner's
//! recording).
//! Timelines: `step` (sequence) and `sim_time` (seconds).

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context, Result};
use clap::Parser;
use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;
use planner::ids::{ProcessName, RunId};
use planner_app::{Heartbeat, exit_code};
use planner_bus::{self as bus, Bus, PoseSample};
use planner_record::{Live, Sinks, outline};
use re_sdk_types::archetypes::{Arrows2D, Boxes2D, LineStrips2D, Points2D, TextLog};

#[derive(Debug, Parser)]
#[command(
    name = "viewer-bridge",
    version,
    about = "Logs the APF process stack's bus to a Rerun recording"
)]
struct Cli {
    /// The run id: the iceoryx2 prefix of the run's services, and the Rerun recording id.
    #[arg(long, value_name = "ID")]
    run_id: RunId,
    /// The run folder (ready marker; default recording place).
    #[arg(long, value_name = "DIR", default_value = ".")]
    run_dir: PathBuf,
    /// The recording file (default: RUN_DIR/world.rrd).
    #[arg(long, value_name = "FILE")]
    rrd: Option<PathBuf>,
    /// Also stream live to a Rerun viewer at URL (default: the viewer's own address,
    /// rerun+http://127.0.0.1:9876/proxy). A viewer that is not there or goes away never
    /// stops the run: one warning, and the file is written as always.
    #[arg(long, value_name = "URL", num_args = 0..=1, default_missing_value = planner_record::DEFAULT_CONNECT_URL, value_parser = planner_record::parse_url)]
    connect: Option<String>,
    /// Start a Rerun viewer (the `rerun` command) and stream to it live.
    #[arg(long, conflicts_with = "connect")]
    spawn: bool,
}

fn main() -> ExitCode {
    planner_app::init_logging();
    let cli = Cli::parse();
    exit_code(run(&cli).map(|()| ExitCode::SUCCESS))
}

fn run(cli: &Cli) -> Result<()> {
    let bus = Bus::open(&cli.run_id, ProcessName::ViewerBridge)?;
    let maps = bus.receiver(bus::MAP)?;
    let poses = bus.receiver(bus::POSE)?;
    let obstacle_samples = bus.receiver(bus::OBSTACLES)?;
    let commands = bus.receiver(bus::COMMAND)?;
    let statuses = bus.receiver(bus::STATUS)?;
    let scans = bus.receiver(bus::SCAN)?;
    let waitset = WaitSetBuilder::new()
        .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
        .create::<ipc::Service>()
        .context("cannot create the wait set")?;
    let _g1 = waitset
        .attach_notification(poses.listener())
        .context("cannot attach the pose listener to the wait set")?;
    let _g2 = waitset
        .attach_notification(commands.listener())
        .context("cannot attach the command listener to the wait set")?;

    std::fs::create_dir_all(&cli.run_dir)
        .with_context(|| format!("{}: cannot create the run folder", cli.run_dir.display()))?;
    let path = cli
        .rrd
        .clone()
        .unwrap_or_else(|| cli.run_dir.join("world.rrd"));
    let sinks = Sinks {
        file: Some(path.clone()),
        live: match (&cli.connect, cli.spawn) {
            (Some(url), _) => Some(Live::Connect(url.clone())),
            (None, true) => Some(Live::Spawn),
            (None, false) => None,
        },
    };
    let rec = sinks
        .open(cli.run_id.as_str())
        .with_context(|| format!("{}: cannot create the recording", path.display()))?;
    planner_record::log_y_up(&rec, &["world"]).context("logging the map frame")?;
    std::fs::write(cli.run_dir.join("viewer-bridge.ready"), b"ready\n").context("ready marker")?;
    let mut heartbeat = Heartbeat::new(&cli.run_dir, ProcessName::ViewerBridge.as_str());

    let mut map_logged = false;
    let mut trail: Vec<[f32; 2]> = Vec::new();
    let mut radius = 0.25f32;
    let mut footprint = None;
    let mut sensed = Vec::new();
    let mut hits: Vec<[f32; 2]> = Vec::new();
    let mut last_pose: Option<PoseSample> = None;
    let result = loop {
        if !map_logged && let Some(m) = maps.receive()? {
            radius = m.radius as f32;
            footprint = m.footprint();
            let rects = &m.rects[..(m.count as usize).min(bus::MAP_CAPACITY)];
            rec.log_static(
                "world/map",
                &Boxes2D::from_centers_and_half_sizes(
                    rects.iter().map(|r| (r.cx as f32, r.cy as f32)),
                    rects.iter().map(|r| (r.hx as f32, r.hy as f32)),
                ),
            )?;
            let (lo, hi) = (m.min, m.max);
            rec.log_static(
                "world/bounds",
                &LineStrips2D::new([[
                    [lo[0] as f32, lo[1] as f32],
                    [hi[0] as f32, lo[1] as f32],
                    [hi[0] as f32, hi[1] as f32],
                    [lo[0] as f32, hi[1] as f32],
                    [lo[0] as f32, lo[1] as f32],
                ]]),
            )?;
            rec.log_static(
                "world/goal",
                &Points2D::new([(m.goal[0] as f32, m.goal[1] as f32)])
                    .with_radii([m.goal_tolerance.max(0.05) as f32]),
            )?;
            map_logged = true;
        }
        while let Some(o) = obstacle_samples.receive()? {
            // Decoded where it lies in shared memory.
            if o.decode(&mut sensed).is_ok() {
                rec.set_time_sequence("step", o.sequence as i64);
                rec.set_duration_secs("sim_time", o.sim_time);
                rec.log(
                    "world/obstacles",
                    &LineStrips2D::new(sensed.iter().map(|s| outline(&s.shape))),
                )?;
            }
        }
        while let Some(s) = scans.receive()? {
            // Read where it lies in shared memory; a malformed sample is not drawn.
            if let Ok(scan) = s.scan() {
                planner_record::scan_hits(&scan, &mut hits);
                rec.set_time_sequence("step", s.sequence as i64);
                rec.set_duration_secs("sim_time", scan.time);
                rec.log(
                    "world/scan",
                    &Points2D::new(hits.iter().copied())
                        .with_radii([0.015f32])
                        .with_colors([[255u8, 60, 60, 255]]),
                )?;
            }
        }
        let mut ended = false;
        while let Some(p) = poses.receive()? {
            let p = *p;
            rec.set_time_sequence("step", p.sequence as i64);
            rec.set_duration_secs("sim_time", p.sim_time);
            let at = [p.x as f32, p.y as f32];
            rec.log("world/robot", &Points2D::new([at]).with_radii([radius]))?;
            rec.log(
                "world/robot/pose",
                &Arrows2D::from_vectors(planner_record::frame_axes(f64::from(radius), p.heading))
                    .with_origins([at; 2])
                    .with_colors(planner_record::FRAME_COLORS),
            )?;
            if let Some(f) = &footprint {
                let (sin, cos) = p.heading.sin_cos();
                let mut strip: Vec<[f32; 2]> = f
                    .iter()
                    .map(|q| {
                        [
                            (p.x + cos * q.x - sin * q.y) as f32,
                            (p.y + sin * q.x + cos * q.y) as f32,
                        ]
                    })
                    .collect();
                strip.push(strip[0]);
                rec.log("world/robot/footprint", &LineStrips2D::new([strip]))?;
            }
            trail.push(at);
            if trail.len() % 10 == 1 || p.ended != 0 {
                rec.log("world/robot/trail", &LineStrips2D::new([trail.clone()]))?;
            }
            if p.ended != 0 {
                ended = true;
            }
            last_pose = Some(p);
        }
        while let Some(c) = commands.receive()? {
            if let Some(p) = last_pose {
                rec.set_time_sequence("step", c.answers as i64);
                rec.log(
                    "world/robot/command",
                    &Arrows2D::from_vectors([(c.vx as f32, c.vy as f32)])
                        .with_origins([(p.x as f32, p.y as f32)]),
                )?;
            }
        }
        while let Some(s) = statuses.receive()? {
            if let Some(p) = last_pose {
                rec.set_time_sequence("step", s.sequence as i64);
                rec.log(
                    "world/robot/force",
                    &Arrows2D::from_vectors([(s.f_total[0] as f32, s.f_total[1] as f32)])
                        .with_origins([(p.x as f32, p.y as f32)]),
                )?;
                rec.log(
                    "status/mode",
                    &TextLog::new(bus::mode_of(s.mode).map_or("none", |m| m.label())),
                )?;
            }
        }
        if ended {
            break Ok(());
        }
        heartbeat.beat();
        match waitset.wait_and_process_once_with_timeout(
            |_| {
                poses.clear_events();
                commands.clear_events();
                CallbackProgression::Continue
            },
            Duration::from_millis(200),
        ) {
            Ok(WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt) => break Ok(()),
            Ok(_) => {}
            Err(e) => break Err(anyhow::Error::new(e).context("waiting on the bus")),
        }
    };
    // Flush and drop: the file sink writes its footer when the last stream handle goes.
    rec.flush_blocking().context("flushing the recording")?;
    drop(rec);
    result
}
