//! `planner import sdf|barn`: Gazebo SDF worlds to scenario files.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use glam::DVec2;
use planner::world::{Shape, barn, sdf};
use planner_app::bad;

/// The task a scenario gets beside the world's obstacles.
#[derive(Debug, Clone, PartialEq)]
pub struct Task {
    pub start: DVec2,
    pub goal: DVec2,
    pub radius: f64,
    pub max_speed: f64,
    pub goal_tolerance: f64,
    pub max_time: f64,
    pub sensor_range: Option<f64>,
    pub occlusion: bool,
    /// The sensor's position noise (m), `None` for none.
    pub noise_std: Option<f64>,
    /// Free space around the obstacles, the start and the goal inside the walls (m).
    pub margin: f64,
    /// The robot: the disc of `radius`, or the BARN challenge's Jackal.
    pub robot: RobotModel,
}

/// The robot an imported BARN world is written with.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum RobotModel {
    /// A holonomic disc of radius 0.2 m at 2 m/s (the task as this project has run it).
    #[default]
    Disc,
    /// The challenge's Clearpath Jackal: differential drive, its 0.42 x 0.33 m footprint, 2 m/s,
    /// 4 rad/s, 20 m/s^2, 25 rad/s^2, starting at rest facing +y (1.57 rad), control at 20 Hz.
    Jackal,
}

/// The Jackal's top reverse speed (m/s): its `diff_drive_controller` limits the forward speed
/// to 2 m/s and, with no `min_velocity` of its own, backwards to the same. The tracking law
/// backs up only to make room to turn or to evade a mover; `dwa` at `escape_vel` when nothing
/// else is legal.
pub const JACKAL_REVERSE_SPEED: f64 = 2.0;

/// The Jackal's footprint (`costmap_common_params.yaml` of the challenge), x forward.
pub const JACKAL_FOOTPRINT: [[f64; 2]; 4] = [
    [-0.21, -0.165],
    [-0.21, 0.165],
    [0.21, 0.165],
    [0.21, -0.165],
];

/// The `[robot]` lines of the Jackal but its start, goal, top speed and tolerance: the
/// differential drive, facing +y, its footprint and limits.
pub fn jackal_robot() -> String {
    let f = |v: f64| format!("{v:?}");
    let fp: Vec<String> = JACKAL_FOOTPRINT
        .iter()
        .map(|p| format!("[{}, {}]", f(p[0]), f(p[1])))
        .collect();
    let l = planner::world::DriveLimits::JACKAL;
    format!(
        "drive = \"differential\"\nheading = 1.57\nfootprint = [{}]\nmax_reverse_speed = {}\nmax_turn_rate = {}\nmax_accel = {}\nmax_turn_accel = {}\n",
        fp.join(", "),
        f(JACKAL_REVERSE_SPEED),
        f(l.max_turn_rate),
        f(l.max_accel),
        f(l.max_turn_accel)
    )
}

impl Task {
    /// The BARN challenge's task (see `planner::world::barn`).
    pub fn barn(occlusion: bool, robot: RobotModel, noise_std: Option<f64>) -> Task {
        Task {
            start: barn::START,
            goal: barn::GOAL,
            radius: barn::RADIUS,
            max_speed: barn::MAX_SPEED,
            goal_tolerance: barn::GOAL_TOLERANCE,
            max_time: barn::MAX_TIME,
            sensor_range: Some(barn::SENSOR_RANGE),
            occlusion,
            noise_std,
            margin: 1.0,
            robot,
        }
    }
}

/// A scenario name from a file stem: `[a-z0-9-]+`.
pub fn scenario_name(stem: &str) -> String {
    let mut out: String = stem
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '-'
            }
        })
        .collect();
    while out.contains("--") {
        out = out.replace("--", "-");
    }
    let out = out.trim_matches('-').to_string();
    if out.is_empty() { "world".into() } else { out }
}

/// The scenario file of `world` with `task` (and, for BARN, the reference path).
pub fn scenario_text(
    name: &str,
    source: &Path,
    world: &sdf::SdfWorld,
    task: &Task,
    reference: Option<&Path>,
) -> String {
    let mut lo = task.start.min(task.goal);
    let mut hi = task.start.max(task.goal);
    for o in &world.obstacles {
        let b = o.aabb();
        lo = lo.min(b.min);
        hi = hi.max(b.max);
    }
    let (lo, hi) = (
        lo - DVec2::splat(task.margin),
        hi + DVec2::splat(task.margin),
    );
    let f = |v: f64| format!("{v:?}");
    let mut s = String::new();
    let _ = writeln!(
        s,
        "# Imported by `planner import` from {}",
        source.display()
    );
    let _ = writeln!(
        s,
        "# {} obstacle(s); {} duplicate(s) dropped; {} element(s) skipped.",
        world.obstacles.len(),
        world.duplicates,
        world.skipped.len()
    );
    let _ = writeln!(s, "name = {name:?}");
    let _ = writeln!(
        s,
        "description = {:?}",
        format!("Gazebo world `{}` ({})", world.name, source.display())
    );
    let _ = writeln!(
        s,
        "\n[world]\nmin = [{}, {}]\nmax = [{}, {}]",
        f(lo.x),
        f(lo.y),
        f(hi.x),
        f(hi.y)
    );
    let _ = writeln!(
        s,
        "\n[robot]\nstart = [{}, {}]\ngoal = [{}, {}]",
        f(task.start.x),
        f(task.start.y),
        f(task.goal.x),
        f(task.goal.y),
    );
    match task.robot {
        RobotModel::Disc => {
            let _ = writeln!(s, "radius = {}", f(task.radius));
        }
        RobotModel::Jackal => s.push_str(&jackal_robot()),
    }
    let _ = writeln!(
        s,
        "max_speed = {}\ngoal_tolerance = {}",
        f(task.max_speed),
        f(task.goal_tolerance)
    );
    let _ = writeln!(s, "\n[sim]\ndt = 0.05\nmax_time = {}", f(task.max_time));
    let _ = writeln!(s, "\n[sensor]");
    if let Some(r) = task.sensor_range {
        let _ = writeln!(s, "range = {}", f(r));
    }
    let _ = writeln!(s, "occlusion = {}", task.occlusion);
    if let Some(n) = task.noise_std {
        let _ = writeln!(s, "noise_std = {}", f(n));
    }
    if let Some(path) = reference {
        let _ = writeln!(
            s,
            "\n[barn]\nreference_path = {:?}",
            path.display().to_string()
        );
    }
    for o in &world.obstacles {
        match o {
            Shape::Circle { center, radius } => {
                let _ = writeln!(
                    s,
                    "\n[[obstacle]]\nshape = \"circle\"\ncenter = [{}, {}]\nradius = {}",
                    f(center.x),
                    f(center.y),
                    f(*radius)
                );
            }
            Shape::Rect {
                center,
                half_extents,
                angle,
            } => {
                let _ = writeln!(
                    s,
                    "\n[[obstacle]]\nshape = \"rect\"\ncenter = [{}, {}]\nhalf_extents = [{}, {}]\nangle_deg = {}",
                    f(center.x),
                    f(center.y),
                    f(half_extents.x),
                    f(half_extents.y),
                    f(angle.to_degrees())
                );
            }
            Shape::Polygon { .. } => {}
        }
    }
    s
}

/// Reads one world, logs what was skipped, and writes the scenario to `out`.
pub fn import_one(
    world_file: &Path,
    out: &Path,
    name: &str,
    task: &Task,
    reference: Option<&Path>,
) -> Result<sdf::SdfWorld> {
    let world = sdf::load(world_file).map_err(|e| bad(e.to_string()))?;
    for note in &world.skipped {
        tracing::info!("{}: skipped {note}", world_file.display());
    }
    let text = scenario_text(name, world_file, &world, task, reference);
    // What we write must be a valid scenario: check it before it replaces anything.
    planner::Scenario::parse(&text, out).map_err(|e| {
        bad(format!(
            "{}: the imported world is not a valid scenario with this task: {e}",
            world_file.display()
        ))
    })?;
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("{}: cannot create the folder", dir.display()))?;
    }
    std::fs::write(out, text).with_context(|| format!("{}: cannot write", out.display()))?;
    Ok(world)
}

/// Every `world_N.world` of a BARN folder, with its `path_N.npy` when present, by index.
pub fn barn_worlds(dir: &Path) -> Result<Vec<(u32, PathBuf, Option<PathBuf>)>> {
    let entries = std::fs::read_dir(dir)
        .map_err(|e| bad(format!("{}: cannot read the folder: {e}", dir.display())))?;
    let mut out = Vec::new();
    for entry in entries {
        let path = entry?.path();
        let Some(file) = path.file_name().and_then(|f| f.to_str()) else {
            continue;
        };
        let Some(index) = file
            .strip_prefix("world_")
            .and_then(|r| r.strip_suffix(".world"))
            .and_then(|n| n.parse::<u32>().ok())
        else {
            continue;
        };
        let reference = dir.join(format!("path_{index}.npy"));
        out.push((index, path, reference.exists().then_some(reference)));
    }
    out.sort_by_key(|w| w.0);
    if out.is_empty() {
        return Err(bad(format!(
            "{}: no BARN world files (world_N.world) in the folder",
            dir.display()
        )));
    }
    Ok(out)
}
