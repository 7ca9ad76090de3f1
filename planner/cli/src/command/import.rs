//! `planner import`: Gazebo SDF worlds, and BARN folders, as scenario files.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::Subcommand;
use planner_app::bad;

use crate::import;

/// Import Gazebo SDF worlds as scenario files.
#[derive(Debug, Subcommand)]
pub enum Import {
    /// One SDF world file: its static cylinders and boxes become circles and rectangles, with
    /// the task given by the flags.
    Sdf {
        /// The world file (`.world` / `.sdf`).
        #[arg(value_name = "WORLD")]
        world: PathBuf,
        /// The scenario file to write.
        #[arg(long, value_name = "FILE.toml")]
        out: PathBuf,
        #[command(flatten)]
        task: TaskArgs,
    },
    /// Every `world_N.world` of a BARN folder, with the challenge's task and its reference path
    /// (`path_N.npy`), as `barn-N.toml` in `--out`.
    Barn {
        /// The folder with `world_N.world` and `path_N.npy` files.
        #[arg(value_name = "DIR")]
        dir: PathBuf,
        /// The folder to write into (created if missing).
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Sense only obstacles in line of sight (as BARN's laser).
        #[arg(long)]
        occlusion: bool,
        /// The robot: `disc` (a holonomic disc, the default) or `jackal` (the challenge's
        /// differential-drive Jackal with its footprint and limits).
        #[arg(long, value_enum, default_value_t = import::RobotModel::Disc)]
        robot: import::RobotModel,
        /// Gaussian noise on the sensed obstacles' positions (m, standard deviation): runs
        /// differ by their sensor seed (`planner bench --seeds N`), as the organisers' repeated
        /// Gazebo runs differ. The Jackal's laser has 0.001 m.
        #[arg(long, value_name = "M")]
        noise_std: Option<f64>,
    },
}

/// The task of an imported world.
#[derive(Debug, clap::Args)]
pub struct TaskArgs {
    /// The robot's start, `X,Y`.
    #[arg(long, value_name = "X,Y", value_parser = parse_point)]
    start: glam::DVec2,
    /// The goal, `X,Y`.
    #[arg(long, value_name = "X,Y", value_parser = parse_point)]
    goal: glam::DVec2,
    /// The robot disc's radius (m).
    #[arg(long, default_value_t = 0.25)]
    radius: f64,
    /// Top speed (m/s).
    #[arg(long, default_value_t = 1.0)]
    max_speed: f64,
    /// Success: the centre within this distance of the goal (m).
    #[arg(long, default_value_t = 0.1)]
    goal_tolerance: f64,
    /// The time limit (s).
    #[arg(long, default_value_t = 300.0)]
    max_time: f64,
    /// Obstacles farther than this are not sensed (m; default: all).
    #[arg(long, value_name = "M")]
    sensor_range: Option<f64>,
    /// Sense only obstacles in line of sight.
    #[arg(long)]
    occlusion: bool,
    /// Free space kept around the obstacles, the start and the goal inside the walls (m).
    #[arg(long, default_value_t = 1.0)]
    margin: f64,
}

impl TaskArgs {
    fn task(&self) -> Result<import::Task> {
        if !(self.margin.is_finite() && self.margin >= 0.0) {
            return Err(bad(format!(
                "--margin: must be a number >= 0, found {}",
                self.margin
            )));
        }
        Ok(import::Task {
            start: self.start,
            goal: self.goal,
            radius: self.radius,
            max_speed: self.max_speed,
            goal_tolerance: self.goal_tolerance,
            max_time: self.max_time,
            sensor_range: self.sensor_range,
            occlusion: self.occlusion,
            noise_std: None,
            margin: self.margin,
            robot: import::RobotModel::Disc,
        })
    }
}

/// `X,Y` as a point.
pub(crate) fn parse_point(s: &str) -> std::result::Result<glam::DVec2, String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| format!("`{s}` is not two numbers X,Y"))?;
    match v[..] {
        [x, y] if x.is_finite() && y.is_finite() => Ok(glam::DVec2::new(x, y)),
        _ => Err(format!("`{s}` is not two finite numbers X,Y")),
    }
}

/// Runs `planner import`.
pub fn run(what: Import) -> Result<ExitCode> {
    match what {
        Import::Sdf { world, out, task } => {
            let task = task.task()?;
            let stem = world
                .file_stem()
                .and_then(|s| s.to_str())
                .unwrap_or("world");
            let w = import::import_one(&world, &out, &import::scenario_name(stem), &task, None)?;
            println!(
                "{}: {} obstacle(s), {} duplicate(s) dropped, {} element(s) skipped; wrote {}",
                world.display(),
                w.obstacles.len(),
                w.duplicates,
                w.skipped.len(),
                out.display()
            );
            Ok(ExitCode::SUCCESS)
        }
        Import::Barn {
            dir,
            out,
            occlusion,
            robot,
            noise_std,
        } => {
            if let Some(n) = noise_std
                && !(n.is_finite() && n >= 0.0)
            {
                anyhow::bail!("--noise-std: must be a finite number >= 0, found {n}");
            }
            let task = import::Task::barn(occlusion, robot, noise_std);
            let worlds = import::barn_worlds(&dir)?;
            for (index, file, reference) in &worlds {
                let reference = reference
                    .as_ref()
                    .map(|r| std::fs::canonicalize(r).unwrap_or_else(|_| r.clone()));
                let target = out.join(format!("barn-{index}.toml"));
                let w = import::import_one(
                    file,
                    &target,
                    &format!("barn-{index}"),
                    &task,
                    reference.as_deref(),
                )?;
                tracing::debug!("{}: {} cylinders", file.display(), w.obstacles.len());
            }
            println!(
                "wrote {} BARN scenario(s) to {} (occlusion {})",
                worlds.len(),
                out.display(),
                if occlusion { "on" } else { "off" }
            );
            Ok(ExitCode::SUCCESS)
        }
    }
}
