//! `planner generate`: writes a generated benchmark suite.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};

use crate::import::{RobotModel, jackal_robot};
use clap::ValueEnum;

/// Write a generated benchmark suite (deterministic given --seed).
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The suite.
    #[arg(value_enum, value_name = "SUITE")]
    pub suite: Suite,
    /// The folder to write into (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Number of instances.
    #[arg(long, default_value_t = 100)]
    pub count: u32,
    /// Seed of the suite.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The robot of a `barn-like` suite: the disc (the default), or the challenge's Jackal as
    /// `planner import barn --robot jackal` writes it.
    #[arg(long, value_enum, default_value_t = RobotModel::Disc)]
    pub robot: RobotModel,
    /// `stale-map` only: the known map also holds up to N things that are gone in truth
    /// (furniture moved away, a door the map shows closed), across the true route; 0, the
    /// default, writes the suite without them, bit for bit.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub removed: u32,
    /// `stale-map` only: draw the suite on this ROS map (a map_server YAML) instead of
    /// generated buildings: the known map is it (unknown cells as occupied), the truth it
    /// with 5-20 things added.
    #[arg(long, value_name = "MAP.yaml")]
    pub from: Option<PathBuf>,
    /// With `--from`: the start of every instance, `X,Y` in the map's frame (m); drawn for
    /// each instance without it (with `--goal`, both or neither).
    #[arg(long, value_name = "X,Y", value_parser = super::import::parse_point, requires = "from", requires = "goal")]
    pub start: Option<glam::DVec2>,
    /// With `--from`: the goal of every instance, `X,Y` in the map's frame (m).
    #[arg(long, value_name = "X,Y", value_parser = super::import::parse_point, requires = "from", requires = "start")]
    pub goal: Option<glam::DVec2>,
}

/// Runs `planner generate`.
pub fn run(args: Args) -> Result<ExitCode> {
    let Args {
        suite,
        out,
        count,
        seed,
        robot,
        removed,
        from,
        start,
        goal,
    } = args;
    if let Some(map) = from {
        if suite != Suite::StaleMap {
            eprintln!(
                "error: --from {}: a map of one's own is for a stale-map suite only (`{}` draws its own worlds)",
                map.display(),
                suite.name()
            );
            return Ok(ExitCode::from(2));
        }
        let task = start.zip(goal).map(|(a, b)| ((a.x, a.y), (b.x, b.y)));
        return write_stale_map_from(&out, &map, task, count, seed, removed);
    }
    if removed > 0 && suite != Suite::StaleMap {
        eprintln!(
            "error: --removed {removed}: things gone in truth are for a stale-map suite only (`{}` has no known map apart from its truth)",
            suite.name()
        );
        return Ok(ExitCode::from(2));
    }
    if robot == RobotModel::Jackal && suite != Suite::BarnLike {
        eprintln!(
            "error: --robot jackal: the robot of a barn-like suite only (`{}` has its own robots)",
            suite.name()
        );
        return Ok(ExitCode::from(2));
    }
    let generate: fn(u64, u32) -> String = match suite {
        Suite::Grid15 => planner::generate::grid15,
        Suite::Clutter => planner::generate::clutter,
        Suite::BarnLike => planner::generate::barn_like,
        Suite::NearGoal => planner::generate::near_goal,
        Suite::TightGoal => planner::generate::tight_goal,
        Suite::FastThin => planner::generate::fast_thin,
        Suite::Deviation => planner::generate::deviation,
        Suite::Movers => planner::generate::movers,
        Suite::Differential => planner::generate::differential,
        Suite::Indoor => return write_indoor(&out, count, seed),
        Suite::StaleMap => return write_stale_map(&out, count, seed, removed),
    };
    let suite = suite.name();
    std::fs::create_dir_all(&out)
        .with_context(|| format!("{}: cannot create the folder", out.display()))?;
    for i in 0..count {
        let path = out.join(format!("{suite}-{i:03}.toml"));
        let text = match robot {
            RobotModel::Disc => generate(seed, i),
            RobotModel::Jackal => with_jackal(&generate(seed, i)),
        };
        std::fs::write(&path, text).with_context(|| format!("{}: cannot write", path.display()))?;
    }
    println!(
        "wrote {count} {suite} scenarios (seed {seed}) to {}",
        out.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// Writes a `stale-map` suite: each scenario with its known and its true ROS maps beside it.
fn write_stale_map(out: &std::path::Path, count: u32, seed: u64, removed: u32) -> Result<ExitCode> {
    std::fs::create_dir_all(out)
        .with_context(|| format!("{}: cannot create the folder", out.display()))?;
    for i in 0..count {
        let scene = planner::generate::stale_map_with(seed, i, removed);
        write_stale_scene(out, i, &scene)?;
    }
    println!(
        "wrote {count} stale-map scenarios with their known and true ROS maps (seed {seed}) to {}",
        out.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// Writes a `stale-map` suite drawn on the ROS map `map`. An instance whose robot does not
/// fit the given task is said on stderr and not written; none written is an error.
fn write_stale_map_from(
    out: &std::path::Path,
    map: &std::path::Path,
    task: Option<((f64, f64), (f64, f64))>,
    count: u32,
    seed: u64,
    removed: u32,
) -> Result<ExitCode> {
    let grid = match planner::world::rosmap::OccupancyGrid::load(map) {
        Ok(g) => g,
        Err(e) => {
            eprintln!("error: --from: {e}");
            return Ok(ExitCode::from(2));
        }
    };
    let label = map.file_name().map_or_else(
        || map.display().to_string(),
        |n| n.to_string_lossy().into_owned(),
    );
    let base = planner::generate::BaseMap::new(&grid, &label);
    std::fs::create_dir_all(out)
        .with_context(|| format!("{}: cannot create the folder", out.display()))?;
    let mut written = 0;
    for i in 0..count {
        let scene = match planner::generate::stale_map_from(&base, task, seed, i, removed) {
            Ok(scene) => scene,
            Err(e) => {
                eprintln!("{}: instance {i} not written: {e}", map.display());
                continue;
            }
        };
        write_stale_scene(out, i, &scene)?;
        written += 1;
    }
    if written == 0 {
        eprintln!(
            "error: {}: no instance written (every robot tried was refused above)",
            map.display()
        );
        return Ok(ExitCode::from(1));
    }
    println!(
        "wrote {written} of {count} stale-map scenarios on {} with their known and true ROS maps (seed {seed}) to {}",
        map.display(),
        out.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// Writes one `stale-map` instance: its scenario, its known and its true maps.
fn write_stale_scene(
    out: &std::path::Path,
    i: u32,
    scene: &planner::generate::StaleMapScene,
) -> Result<()> {
    let stem = format!("stale-map-{i:03}");
    for (file, bytes) in [
        (format!("{stem}.pgm"), scene.known_pgm.as_slice()),
        (format!("{stem}.yaml"), scene.known_yaml.as_bytes()),
        (format!("{stem}-truth.pgm"), scene.truth_pgm.as_slice()),
        (format!("{stem}-truth.yaml"), scene.truth_yaml.as_bytes()),
        (format!("{stem}.toml"), scene.toml.as_bytes()),
    ] {
        let path = out.join(file);
        std::fs::write(&path, bytes)
            .with_context(|| format!("{}: cannot write", path.display()))?;
    }
    Ok(())
}

/// Writes an `indoor` suite: each scenario with its ROS map (PGM and YAML) beside it.
fn write_indoor(out: &std::path::Path, count: u32, seed: u64) -> Result<ExitCode> {
    std::fs::create_dir_all(out)
        .with_context(|| format!("{}: cannot create the folder", out.display()))?;
    for i in 0..count {
        let scene = planner::generate::indoor(seed, i);
        let stem = format!("indoor-{i:03}");
        for (ext, bytes) in [
            ("pgm", scene.pgm.as_slice()),
            ("yaml", scene.yaml.as_bytes()),
            ("toml", scene.toml.as_bytes()),
        ] {
            let path = out.join(format!("{stem}.{ext}"));
            std::fs::write(&path, bytes)
                .with_context(|| format!("{}: cannot write", path.display()))?;
        }
    }
    println!(
        "wrote {count} indoor scenarios with their ROS maps (seed {seed}) to {}",
        out.display()
    );
    Ok(ExitCode::SUCCESS)
}

/// A BARN-like scene's text with the Jackal instead of its disc, controlled at 20 Hz.
fn with_jackal(text: &str) -> String {
    let mut out = String::with_capacity(text.len() + 256);
    let mut table = "";
    for line in text.lines() {
        if line.starts_with('[') {
            table = if line == "[robot]" {
                "robot"
            } else if line == "[sim]" {
                "sim"
            } else {
                ""
            };
        }
        if table == "robot" && line.starts_with("radius = ") {
            out.push_str(&jackal_robot());
            continue;
        }
        if table == "sim" && line.starts_with("dt = ") {
            continue;
        }
        out.push_str(line);
        out.push('\n');
        if line == "[sim]" {
            out.push_str("dt = 0.05\n");
        }
    }
    out
}

/// The generated suites.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Suite {
    /// The survey's Table 2 set-up: 15 x 15 cells, 50 random unit squares.
    Grid15,
    /// Random circles, rotated rectangles and convex polygons in a 30 x 20 world.
    Clutter,
    /// BARN-like worlds: cylinders on BARN's lattice grown by a cellular automaton, with the
    /// BARN task (fresh instances of the benchmark's class).
    BarnLike,
    /// Goals within rho0 of obstacles: in a corner, in front of a wall, between two
    /// obstacles, inside a niche open toward the robot.
    NearGoal,
    /// The same four kinds of goal with only 0.01-0.10 m between the robot's disc at the goal
    /// and the nearest obstacle (and on each side between two, and in a niche).
    TightGoal,
    /// A robot at 3-5 m/s with dt 0.1 among walls 0.02-0.05 m thick.
    FastThin,
    /// The survey's Fig. 8: a moving disc pushes the robot off its A* path before a slanted
    /// wall.
    Deviation,
    /// Section 4.3: a fast robot (1.5-3 m/s) sensing 3-5 m among 5-10 moving discs that cross
    /// its way, come head-on or chase it.
    Movers,
    /// Differential-drive robots with rectangular footprints of several sizes and limits, in
    /// traps, clutter, near-goal and mover scenes.
    Differential,
    /// Rooms along a corridor with doorways 0.6-1.2 m wide and furniture, as ROS map_server
    /// maps (PGM and YAML beside each scenario) at 0.05 or 0.1 m, robots of several sizes.
    Indoor,
    /// `indoor` buildings whose known map (`[map] ros`) lacks 5-20 things the true one
    /// (`[world] ros`) holds, some across the known route or closing a doorway on it; with
    /// the challenge's laser.
    StaleMap,
}

impl Suite {
    fn name(self) -> &'static str {
        match self {
            Suite::Grid15 => "grid15",
            Suite::Clutter => "clutter",
            Suite::BarnLike => "barn-like",
            Suite::NearGoal => "near-goal",
            Suite::TightGoal => "tight-goal",
            Suite::FastThin => "fast-thin",
            Suite::Deviation => "deviation",
            Suite::Movers => "movers",
            Suite::Differential => "differential",
            Suite::Indoor => "indoor",
            Suite::StaleMap => "stale-map",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_barn_like_scene_with_the_jackal_is_the_import_s_robot_at_20_hz() {
        let text = with_jackal(&planner::generate::barn_like(3, 1));
        let s = planner::world::Scenario::parse(&text, std::path::Path::new("b.toml"))
            .unwrap_or_else(|e| panic!("{e}\n{text}"));
        assert_eq!(s.robot.drive, planner::world::Drive::Differential);
        let f = s.robot.footprint.as_ref().expect("a footprint");
        assert_eq!(f.len(), 4);
        assert!((s.robot.radius - 0.21f64.hypot(0.165)).abs() < 1e-12);
        assert_eq!(s.sim.dt, 0.05);
        assert_eq!(text.matches("dt = ").count(), 1);
        assert!((s.robot.heading - 1.57).abs() < 1e-12);
    }
}
