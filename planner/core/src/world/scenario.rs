//! Scenario files (`docs/scenario-format.md`): parsing with `deny_unknown_fields`, then
//! validation into a [`Scenario`] whose every number is finite and every rule checked.
//! Errors name the file, the field and the rule, with a line and column where TOML gives one.

use std::fmt;
use std::path::{Path, PathBuf};

use glam::DVec2;
use serde::Deserialize;

use crate::world::GridMap;
use crate::world::rosmap::{OccupancyGrid, Unknown};
use crate::world::{Bounds, Geom, Shape};

/// Most vertices a polygon obstacle may have (the wire format carries a fixed array).
pub const MAX_POLYGON_VERTICES: usize = 16;
/// Largest world extent accepted, in metres.
pub const MAX_WORLD_EXTENT: f64 = 100_000.0;

/// A scenario file that cannot be used, with where and why.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioError {
    /// The file.
    pub file: PathBuf,
    /// Line and column (1-based) where the TOML parser points at the problem.
    pub location: Option<(usize, usize)>,
    /// The field, as a path such as `obstacle[2].radius`; empty for the whole file.
    pub field: String,
    /// The rule it breaks.
    pub rule: String,
}

impl fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let Some((l, c)) = self.location {
            write!(f, ":{l}:{c}")?;
        }
        if self.field.is_empty() {
            write!(f, ": {}", self.rule)
        } else {
            write!(f, ": `{}`: {}", self.field, self.rule)
        }
    }
}

impl std::error::Error for ScenarioError {}

/// How the robot moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "lowercase")]
#[repr(u32)]
pub enum Drive {
    /// A velocity in any direction, applied at once (the default).
    #[default]
    Holonomic = 0,
    /// A forward speed and a turn rate (a unicycle), under speed, turn-rate and acceleration
    /// limits.
    Differential = 1,
}

crate::wire_codes!(Drive {
    Holonomic,
    Differential
});

/// The limits of a differential robot, in the robot's own terms.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveLimits {
    /// Top forward speed (m/s).
    pub max_speed: f64,
    /// Top reverse speed (m/s, at least 0; 0: no reversing).
    pub max_reverse_speed: f64,
    /// Top turn rate (rad/s).
    pub max_turn_rate: f64,
    /// Forward acceleration and braking (m/s^2).
    pub max_accel: f64,
    /// Angular acceleration (rad/s^2).
    pub max_turn_accel: f64,
}

/// The robot: a disc, or a differential drive with a disc or a convex footprint.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotSpec {
    /// Where the robot starts.
    pub start: DVec2,
    /// The goal.
    pub goal: DVec2,
    /// The robot disc's radius (m). With a footprint: the radius of the circle about the
    /// robot's centre that covers the footprint at every heading (what the planners plan
    /// for).
    pub radius: f64,
    /// How it moves.
    pub drive: Drive,
    /// The footprint polygon in the robot frame (x forward), counter-clockwise, around the
    /// robot's centre; `None` for a disc.
    pub footprint: Option<Vec<DVec2>>,
    /// The heading at the start (rad); for a differential robot, default: facing the goal.
    pub heading: f64,
    /// The limits of a differential robot (`None` for a holonomic one).
    pub limits: Option<DriveLimits>,
    /// Top speed (m/s).
    pub max_speed: f64,
    /// Reached within this distance of the goal (m).
    pub goal_tolerance: f64,
    /// kg, for the energy model (an extension of the format; default 20 kg).
    pub mass: f64,
}

impl RobotSpec {
    /// The footprint in the world at position `x` and heading `theta`, as a polygon; `None`
    /// for a disc.
    pub fn footprint_at(&self, x: DVec2, theta: f64) -> Option<Shape> {
        let f = self.footprint.as_ref()?;
        let (sin, cos) = theta.sin_cos();
        Some(Shape::Polygon {
            points: f
                .iter()
                .map(|p| x + DVec2::new(cos * p.x - sin * p.y, sin * p.x + cos * p.y))
                .collect(),
        })
    }
}

/// Simulation settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimSpec {
    /// The control period (s).
    pub dt: f64,
    /// The time limit (s).
    pub max_time: f64,
}

/// What the sensor reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorSpec {
    /// Obstacles whose clearance from the robot exceeds this are not reported.
    pub range: Option<f64>,
    /// Standard deviation of the Gaussian position noise (m).
    pub noise_std: f64,
    /// The noise seed.
    pub seed: u64,
    /// An extension: report only the obstacles in line of sight from the robot's centre (a
    /// laser cannot see behind a cylinder). Default false.
    pub occlusion: bool,
    /// `kind = "laser"`: the scanner (then `range` and `noise_std` are its beams' length and
    /// range noise, and `range`, `noise_std`, `occlusion` above do not apply to shapes).
    /// `None`: `kind = "shapes"`, the shape sensor.
    pub laser: Option<crate::world::laser::LaserSpec>,
}

impl SensorSpec {
    /// Whether a run's seed varies anything: the shape sensor's position noise or the laser's
    /// range noise.
    pub fn is_noisy(&self) -> bool {
        self.noise_std > 0.0 || self.laser.is_some_and(|l| l.noise_std > 0.0)
    }
}

/// An extension: the BARN benchmark's reference path of this world (`[barn]`).
#[derive(Debug, Clone, PartialEq)]
pub struct BarnSpec {
    /// The `path_N.npy` file, resolved against the scenario's folder.
    pub reference_path: PathBuf,
    /// Its cells as world points.
    pub reference: Vec<DVec2>,
}

impl BarnSpec {
    /// `t_opt` of the BARN metric: the reference length from start to goal at 2 m/s.
    pub fn optimal_time(&self, start: DVec2, goal: DVec2) -> f64 {
        crate::world::barn::reference_length(start, &self.reference, goal)
            / crate::world::barn::MAX_SPEED
    }
}

/// How an obstacle moves.
#[derive(Debug, Clone, PartialEq)]
pub enum Motion {
    /// It does not move.
    Static,
    /// Constant velocity from t = 0, bouncing off the world bounds.
    Velocity(DVec2),
    /// The center follows a polyline at a speed, back and forth (`looped`) or stopping.
    Path {
        /// The way points.
        points: Vec<DVec2>,
        /// Speed along them (m/s).
        speed: f64,
        /// Whether it goes round again from the last point to the first.
        looped: bool,
    },
}

/// One `[[obstacle]]` entry.
#[derive(Debug, Clone, PartialEq)]
pub struct ObstacleSpec {
    /// The shape at t = 0 (for a path, its center placed on the path's first point).
    pub shape: Shape,
    /// How it moves.
    pub motion: Motion,
}

impl ObstacleSpec {
    /// Whether it ever moves.
    pub fn is_moving(&self) -> bool {
        !matches!(self.motion, Motion::Static)
    }

    /// The center displacement from t = 0 and the velocity, at time `t`.
    pub fn motion_at(&self, t: f64, bounds: &Bounds) -> (DVec2, DVec2) {
        match &self.motion {
            Motion::Static => (DVec2::ZERO, DVec2::ZERO),
            Motion::Velocity(v) => {
                let aabb = self.shape.aabb();
                let c0 = self.shape.center();
                // The range of centers that keeps the bounding box inside the world.
                let lo = bounds.min + (c0 - aabb.min);
                let hi = bounds.max - (aabb.max - c0);
                let mut pos = DVec2::ZERO;
                let mut vel = DVec2::ZERO;
                for axis in 0..2 {
                    let (p, vv) = fold(c0[axis], v[axis], t, lo[axis], hi[axis]);
                    pos[axis] = p;
                    vel[axis] = vv;
                }
                (pos - c0, vel)
            }
            Motion::Path {
                points,
                speed,
                looped,
            } => {
                let total: f64 = points.windows(2).map(|w| (w[1] - w[0]).length()).sum();
                let c0 = self.shape.center();
                if total <= 0.0 {
                    return (points[0] - c0, DVec2::ZERO);
                }
                let travelled = speed * t;
                let (s, dir) = if *looped {
                    let m = travelled.rem_euclid(2.0 * total);
                    if m <= total {
                        (m, 1.0)
                    } else {
                        (2.0 * total - m, -1.0)
                    }
                } else if travelled >= total {
                    return (points[points.len() - 1] - c0, DVec2::ZERO);
                } else {
                    (travelled, 1.0)
                };
                let mut left = s;
                for w in points.windows(2) {
                    let seg = (w[1] - w[0]).length();
                    if left <= seg && seg > 0.0 {
                        let u = (w[1] - w[0]) / seg;
                        return (w[0] + u * left - c0, u * speed * dir);
                    }
                    left -= seg;
                }
                (points[points.len() - 1] - c0, DVec2::ZERO)
            }
        }
    }

    /// The shape at time `t`.
    pub fn shape_at(&self, t: f64, bounds: &Bounds) -> Shape {
        self.shape.translated(self.motion_at(t, bounds).0)
    }
}

/// A coordinate moving at `v` from `x0`, reflected at `lo` and `hi`: position and velocity.
fn fold(x0: f64, v: f64, t: f64, lo: f64, hi: f64) -> (f64, f64) {
    let w = hi - lo;
    if w <= 0.0 || v == 0.0 {
        return (
            x0.clamp(lo.min(hi), hi.max(lo)),
            if w <= 0.0 { 0.0 } else { v },
        );
    }
    let u = (x0 - lo + v * t).rem_euclid(2.0 * w);
    if u <= w {
        (lo + u, v)
    } else {
        (lo + 2.0 * w - u, -v)
    }
}

/// A static map of grid cells: a MovingAI map (`[grid]`) or a ROS map_server map
/// (`[map] ros`).
#[derive(Debug, Clone, PartialEq)]
pub struct GridSpec {
    /// The map file.
    pub map_path: PathBuf,
    /// The cell size (m).
    pub cell_size: f64,
    /// The map.
    pub map: GridMap,
    /// The world position of the map's lower-left corner (zero for MovingAI maps).
    pub origin: DVec2,
    /// The scenario key that names the map (`grid.map` or `map.ros`), for errors.
    pub key: &'static str,
}

impl GridSpec {
    /// The world point at the center of map cell (column `x`, row `y`).
    pub fn cell_center(&self, x: usize, y: usize) -> DVec2 {
        let s = self.cell_size;
        self.origin
            + DVec2::new(
                (x as f64 + 0.5) * s,
                (self.map.height as f64 - 1.0 - y as f64 + 0.5) * s,
            )
    }

    /// The map's extent in the world.
    pub fn extent(&self) -> Bounds {
        Bounds {
            min: self.origin,
            max: self.origin
                + DVec2::new(self.map.width as f64, self.map.height as f64) * self.cell_size,
        }
    }

    /// The blocked cells as axis-aligned rectangles in world coordinates.
    pub fn blocked_shapes(&self) -> Vec<Shape> {
        let s = self.cell_size;
        let h = self.map.height as f64;
        self.map
            .blocked_rects()
            .into_iter()
            .map(|(x0, y0, x1, y1)| {
                let min = self.origin + DVec2::new(x0 as f64 * s, (h - 1.0 - y1 as f64) * s);
                let max = self.origin + DVec2::new((x1 + 1) as f64 * s, (h - y0 as f64) * s);
                Shape::Rect {
                    center: (min + max) * 0.5,
                    half_extents: (max - min) * 0.5,
                    angle: 0.0,
                }
            })
            .collect()
    }
}

/// A validated scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// The scenario's name.
    pub name: String,
    /// What it is, in words.
    pub description: Option<String>,
    /// The file it was read from.
    pub path: PathBuf,
    /// The walls.
    pub bounds: Bounds,
    /// The robot and its task.
    pub robot: RobotSpec,
    /// The simulation.
    pub sim: SimSpec,
    /// The sensor.
    pub sensor: SensorSpec,
    /// The obstacles the sensor reports.
    pub obstacles: Vec<ObstacleSpec>,
    /// The static map, if any: what the planner knows from the start.
    pub grid: Option<GridSpec>,
    /// What exists in truth and what a laser sees (`[world] ros`), when it differs from the
    /// known map; `None`: the truth is the known map.
    pub truth: Option<GridSpec>,
    /// The BARN reference path, for the benchmark's metric.
    pub barn: Option<BarnSpec>,
}

impl Scenario {
    /// Reads and validates a scenario file.
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        let bytes = std::fs::read(path).map_err(|e| ScenarioError {
            file: path.to_path_buf(),
            location: None,
            field: String::new(),
            rule: format!("cannot read the file: {e}"),
        })?;
        let text = String::from_utf8(bytes).map_err(|e| ScenarioError {
            file: path.to_path_buf(),
            location: None,
            field: String::new(),
            rule: format!(
                "the file is not valid UTF-8 (invalid byte at offset {})",
                e.utf8_error().valid_up_to()
            ),
        })?;
        Scenario::parse(&text, path)
    }

    /// Parses and validates scenario text; `path` names the file in errors and anchors the
    /// relative `[grid].map` path.
    pub fn parse(text: &str, path: &Path) -> Result<Scenario, ScenarioError> {
        let raw = parse_raw(text, path)?;
        validate(raw, path)
    }

    /// The static map: the `[grid]`'s blocked cells (empty without a grid). Unlike the
    /// `[[obstacle]]` entries, which the planner only knows through its sensor, the map is
    /// known from the start.
    pub fn static_map(&self) -> Vec<Shape> {
        self.grid
            .as_ref()
            .map(GridSpec::blocked_shapes)
            .unwrap_or_default()
    }

    /// The true static map: the `[world] ros` map's blocked cells, or the known map's.
    pub fn true_static_map(&self) -> Vec<Shape> {
        match &self.truth {
            Some(t) => t.blocked_shapes(),
            None => self.static_map(),
        }
    }

    /// Every obstacle that never moves, in truth: the true static map and the static
    /// `[[obstacle]]`s.
    pub fn static_obstacles(&self) -> Vec<Shape> {
        let mut out = self.true_static_map();
        out.extend(
            self.obstacles
                .iter()
                .filter(|o| !o.is_moving())
                .map(|o| o.shape.clone()),
        );
        out
    }

    /// The true shortest path of the robot's disc from start to goal around the static
    /// obstacles (moving ones ignored), by the exact tangent visibility graph; `None` when
    /// the goal cannot be reached. With a footprint, the disc is the footprint's inscribed
    /// one (about the robot's centre): it goes wherever the footprint goes, so that no
    /// trajectory of the footprint is shorter (the covering disc's path is not a bound: a
    /// footprint turned lengthwise passes where that disc does not).
    pub fn optimal_path(&self) -> Option<crate::world::OptimalPath> {
        let radius = self
            .robot
            .footprint
            .as_deref()
            .map_or(self.robot.radius, inscribed_radius);
        crate::world::shortest_path(
            &self.bounds,
            &self.static_obstacles(),
            radius,
            self.robot.start,
            self.robot.goal,
        )
    }

    /// The length of [`Scenario::optimal_path`].
    pub fn optimal_length(&self) -> Option<f64> {
        self.optimal_path().map(|p| p.length)
    }

    /// The shortest length of any trajectory that counts as reached: the true shortest path
    /// to the goal less `goal_tolerance` (the bound every run's `length_ratio` divides by).
    pub fn optimal_bound(&self) -> Option<f64> {
        self.optimal_length()
            .map(|l| (l - self.robot.goal_tolerance).max(0.0))
    }
}

fn location_of(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before
        .rsplit('\n')
        .next()
        .map(|s| s.chars().count())
        .unwrap_or(0)
        + 1;
    (line, col)
}

fn parse_raw(text: &str, path: &Path) -> Result<RawScenario, ScenarioError> {
    let to_err = |e: toml::de::Error, field: String| ScenarioError {
        file: path.to_path_buf(),
        location: e.span().map(|s| location_of(text, s.start)),
        field,
        rule: e.message().trim().to_string(),
    };
    let de = toml::de::Deserializer::parse(text).map_err(|e| to_err(e, String::new()))?;
    serde_path_to_error::deserialize(de).map_err(|e| {
        let field = e.path().to_string();
        let field = if field == "." { String::new() } else { field };
        to_err(e.into_inner(), field)
    })
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    name: String,
    description: Option<String>,
    world: Option<RawWorld>,
    robot: RawRobot,
    sim: Option<RawSim>,
    sensor: Option<RawSensor>,
    #[serde(default)]
    obstacle: Vec<RawObstacle>,
    grid: Option<RawGrid>,
    map: Option<RawMap>,
    barn: Option<RawBarn>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMap {
    ros: String,
    #[serde(default)]
    unknown: Unknown,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBarn {
    reference_path: String,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawWorld {
    min: Option<[f64; 2]>,
    max: Option<[f64; 2]>,
    /// What exists and what a laser sees, when the known map (`[map] ros`) is out of date.
    ros: Option<String>,
    #[serde(default)]
    unknown: Unknown,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRobot {
    start: [f64; 2],
    goal: [f64; 2],
    radius: Option<f64>,
    max_speed: Option<f64>,
    goal_tolerance: Option<f64>,
    mass: Option<f64>,
    drive: Option<Drive>,
    heading: Option<f64>,
    footprint: Option<Vec<[f64; 2]>>,
    max_reverse_speed: Option<f64>,
    max_turn_rate: Option<f64>,
    max_accel: Option<f64>,
    max_turn_accel: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSim {
    dt: Option<f64>,
    max_time: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSensor {
    kind: Option<String>,
    range: Option<f64>,
    noise_std: Option<f64>,
    seed: Option<u64>,
    occlusion: Option<bool>,
    beams: Option<usize>,
    fov_deg: Option<f64>,
    range_min: Option<f64>,
    mount: Option<[f64; 2]>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawObstacle {
    shape: String,
    center: Option<[f64; 2]>,
    radius: Option<f64>,
    half_extents: Option<[f64; 2]>,
    angle_deg: Option<f64>,
    points: Option<Vec<[f64; 2]>>,
    velocity: Option<[f64; 2]>,
    path: Option<Vec<[f64; 2]>>,
    speed: Option<f64>,
    #[serde(rename = "loop")]
    looped: Option<bool>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGrid {
    map: String,
    cell_size: Option<f64>,
}

/// The laser of a `[sensor]` table with `kind = "laser"` (`None` for `kind = "shapes"`).
fn laser_spec(
    ck: &Checker,
    raw: Option<&RawSensor>,
) -> Result<Option<crate::world::laser::LaserSpec>, ScenarioError> {
    use crate::world::laser::LaserSpec;
    let Some(raw) = raw else { return Ok(None) };
    match raw.kind.as_deref() {
        None | Some("shapes") => {
            for (key, set) in [
                ("beams", raw.beams.is_some()),
                ("fov_deg", raw.fov_deg.is_some()),
                ("range_min", raw.range_min.is_some()),
                ("mount", raw.mount.is_some()),
            ] {
                if set {
                    return Err(ck.err(
                        format!("sensor.{key}"),
                        "is a laser's key: it needs `kind = \"laser\"`",
                    ));
                }
            }
            Ok(None)
        }
        Some("laser") => {
            if raw.occlusion.is_some() {
                return Err(ck.err(
                    "sensor.occlusion",
                    "is the shape sensor's line-of-sight test: a laser never sees behind a hit",
                ));
            }
            let d = LaserSpec::jackal();
            let spec = LaserSpec {
                beams: raw.beams.unwrap_or(d.beams),
                fov: raw.fov_deg.map_or(d.fov, f64::to_radians),
                range_min: raw.range_min.unwrap_or(d.range_min),
                range_max: raw.range.unwrap_or(d.range_max),
                noise_std: raw.noise_std.unwrap_or(d.noise_std),
                mount: raw.mount.map_or(d.mount, DVec2::from_array),
            };
            spec.validate()
                .map_err(|(key, rule)| ck.err(format!("sensor.{key}"), rule))?;
            Ok(Some(spec))
        }
        Some(other) => Err(ck.err(
            "sensor.kind",
            format!("must be \"shapes\" or \"laser\", found \"{other}\""),
        )),
    }
}

struct Checker<'a> {
    file: &'a Path,
}

impl Checker<'_> {
    fn err(&self, field: impl Into<String>, rule: impl Into<String>) -> ScenarioError {
        ScenarioError {
            file: self.file.to_path_buf(),
            location: None,
            field: field.into(),
            rule: rule.into(),
        }
    }

    fn finite(&self, field: &str, v: f64) -> Result<f64, ScenarioError> {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(self.err(field, format!("must be a finite number, found {v}")))
        }
    }

    fn vec(&self, field: &str, v: [f64; 2]) -> Result<DVec2, ScenarioError> {
        for (i, c) in v.iter().enumerate() {
            if !c.is_finite() {
                return Err(self.err(field, format!("component {i} must be finite, found {c}")));
            }
            if c.abs() > MAX_WORLD_EXTENT {
                return Err(self.err(
                    field,
                    format!(
                        "component {i} is {c:e}; coordinates must lie within +/-{MAX_WORLD_EXTENT} m"
                    ),
                ));
            }
        }
        Ok(DVec2::new(v[0], v[1]))
    }

    fn positive(&self, field: &str, v: f64) -> Result<f64, ScenarioError> {
        let v = self.finite(field, v)?;
        if v > 0.0 && v <= MAX_WORLD_EXTENT {
            Ok(v)
        } else {
            Err(self.err(
                field,
                format!("must be > 0 and <= {MAX_WORLD_EXTENT}, found {v}"),
            ))
        }
    }

    fn non_negative(&self, field: &str, v: f64) -> Result<f64, ScenarioError> {
        let v = self.finite(field, v)?;
        if (0.0..=MAX_WORLD_EXTENT).contains(&v) {
            Ok(v)
        } else {
            Err(self.err(
                field,
                format!("must be >= 0 and <= {MAX_WORLD_EXTENT}, found {v}"),
            ))
        }
    }
}

/// The `[robot]` table: a disc (`radius`) or a footprint, holonomic or differential.
fn robot_spec(ck: &Checker, r: &RawRobot) -> Result<RobotSpec, ScenarioError> {
    let start = ck.vec("robot.start", r.start)?;
    let goal = ck.vec("robot.goal", r.goal)?;
    let max_speed = ck.positive("robot.max_speed", r.max_speed.unwrap_or(1.0))?;
    let drive = r.drive.unwrap_or_default();
    let (radius, footprint) = match (r.radius, &r.footprint) {
        (Some(_), Some(_)) => {
            return Err(ck.err(
                "robot",
                "give either `radius` (a disc) or `footprint` (a convex polygon), not both",
            ));
        }
        (None, None) => {
            return Err(ck.err(
                "robot.radius",
                "is required (or `footprint`, a convex polygon in the robot frame)",
            ));
        }
        (Some(radius), None) => (ck.positive("robot.radius", radius)?, None),
        (None, Some(points)) => {
            if drive != Drive::Differential {
                return Err(ck.err(
                    "robot.footprint",
                    "needs `drive = \"differential\"` (a holonomic robot is a disc: give `radius`)",
                ));
            }
            let pts = points
                .iter()
                .enumerate()
                .map(|(i, p)| ck.vec(&format!("robot.footprint[{i}]"), *p))
                .collect::<Result<Vec<_>, _>>()?;
            let ccw = convex_ccw(&pts).map_err(|e| ck.err("robot.footprint", e))?;
            if inscribed_radius(&ccw) <= 0.0 {
                return Err(ck.err(
                    "robot.footprint",
                    "must contain the robot's centre (0, 0) strictly inside (the robot turns about it)",
                ));
            }
            let circumscribed = ccw.iter().map(|p| p.length()).fold(0.0, f64::max);
            (circumscribed, Some(ccw))
        }
    };
    let differential_only = [
        ("robot.heading", r.heading.is_some()),
        ("robot.max_reverse_speed", r.max_reverse_speed.is_some()),
        ("robot.max_turn_rate", r.max_turn_rate.is_some()),
        ("robot.max_accel", r.max_accel.is_some()),
        ("robot.max_turn_accel", r.max_turn_accel.is_some()),
    ];
    let limits = match drive {
        Drive::Holonomic => {
            if let Some((field, _)) = differential_only.iter().find(|(_, given)| *given) {
                return Err(ck.err(
                    *field,
                    "applies to `drive = \"differential\"` only (a holonomic robot has no heading and no acceleration limit)",
                ));
            }
            None
        }
        Drive::Differential => Some(DriveLimits {
            max_speed,
            max_reverse_speed: ck.non_negative(
                "robot.max_reverse_speed",
                r.max_reverse_speed.unwrap_or(0.0),
            )?,
            max_turn_rate: ck.positive(
                "robot.max_turn_rate",
                r.max_turn_rate.unwrap_or(DriveLimits::JACKAL.max_turn_rate),
            )?,
            max_accel: ck.positive(
                "robot.max_accel",
                r.max_accel.unwrap_or(DriveLimits::JACKAL.max_accel),
            )?,
            max_turn_accel: ck.positive(
                "robot.max_turn_accel",
                r.max_turn_accel
                    .unwrap_or(DriveLimits::JACKAL.max_turn_accel),
            )?,
        }),
    };
    let heading = match r.heading {
        Some(h) => ck.finite("robot.heading", h)?,
        None if drive == Drive::Differential => (goal - start).to_angle(),
        None => 0.0,
    };
    Ok(RobotSpec {
        start,
        goal,
        radius,
        drive,
        footprint,
        heading,
        limits,
        max_speed,
        goal_tolerance: ck.positive("robot.goal_tolerance", r.goal_tolerance.unwrap_or(0.1))?,
        mass: ck.positive("robot.mass", r.mass.unwrap_or(20.0))?,
    })
}

/// The start footprint (at the start heading) against the walls, the obstacles and the grid.
fn check_footprint_free(ck: &Checker, s: &Scenario, at: &Shape) -> Result<(), ScenarioError> {
    let where_ = format!(
        "the robot's footprint at {:?} heading {:.3} rad",
        [s.robot.start.x, s.robot.start.y],
        s.robot.heading
    );
    let Shape::Polygon { points } = at else {
        return Ok(());
    };
    if points
        .iter()
        .any(|p| s.bounds.separation(*p).distance < 0.0)
    {
        return Err(ck.err(
            "robot.start",
            format!("must be collision-free: {where_} crosses the world bounds"),
        ));
    }
    let Some(robot) = Geom::new(at) else {
        return Err(ck.err("robot.footprint", "degenerate polygon"));
    };
    for (i, o) in s.obstacles.iter().enumerate() {
        let g = Geom::new(&o.shape)
            .ok_or_else(|| ck.err(format!("obstacle[{i}]"), "degenerate shape"))?;
        if robot.gap(&g) <= 0.0 {
            return Err(ck.err(
                "robot.start",
                format!("must be collision-free: {where_} overlaps obstacle[{i}]"),
            ));
        }
    }
    for g in s.grid.iter().chain(s.truth.iter()) {
        let bb = at.aabb();
        for shape in g.blocked_shapes() {
            if shape.aabb().overlaps(&bb) && Geom::new(&shape).is_some_and(|c| robot.gap(&c) <= 0.0)
            {
                return Err(ck.err(
                    "robot.start",
                    format!(
                        "must be collision-free: {where_} overlaps a blocked cell of {}",
                        g.key
                    ),
                ));
            }
        }
    }
    Ok(())
}

/// The radius of the largest circle about the origin inside a counter-clockwise convex
/// polygon (negative when the origin is outside): the least distance from the origin to an
/// edge's line.
pub fn inscribed_radius(ccw: &[DVec2]) -> f64 {
    (0..ccw.len())
        .map(|i| {
            let (a, b) = (ccw[i], ccw[(i + 1) % ccw.len()]);
            let e = b - a;
            // Left of every edge is inside: the signed distance of the origin from the edge.
            e.perp_dot(-a) / e.length()
        })
        .fold(f64::INFINITY, f64::min)
}

fn validate(raw: RawScenario, file: &Path) -> Result<Scenario, ScenarioError> {
    let ck = Checker { file };
    if raw.name.is_empty()
        || !raw
            .name
            .chars()
            .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-' || c == '_')
    {
        return Err(ck.err(
            "name",
            format!(
                "must match [a-z0-9_-]+ (lower-case letters, digits, '-', '_'), found {:?}",
                raw.name
            ),
        ));
    }

    let grid = match (&raw.grid, &raw.map) {
        (Some(_), Some(_)) => {
            return Err(ck.err(
                "map",
                "a scenario takes its static map from [grid] or from [map], not both",
            ));
        }
        (None, None) => None,
        (None, Some(m)) => {
            let yaml = file.parent().unwrap_or(Path::new(".")).join(&m.ros);
            let og = OccupancyGrid::load(&yaml).map_err(|e| ck.err("map.ros", format!("{e}")))?;
            let map = og.to_grid_map(m.unknown);
            if !map.blocked.iter().any(|b| !b) {
                return Err(ck.err("map.ros", "the map has no free cell"));
            }
            Some(GridSpec {
                map_path: yaml,
                cell_size: og.resolution,
                map,
                origin: og.origin,
                key: "map.ros",
            })
        }
        (Some(g), None) => {
            let cell_size = ck.positive("grid.cell_size", g.cell_size.unwrap_or(1.0))?;
            let map_path = file.parent().unwrap_or(Path::new(".")).join(&g.map);
            let map = GridMap::load(&map_path).map_err(|e| ck.err("grid.map", format!("{e}")))?;
            if !map.blocked.iter().any(|b| !b) {
                return Err(ck.err("grid.map", "the map has no passable cell"));
            }
            Some(GridSpec {
                map_path,
                cell_size,
                map,
                origin: DVec2::ZERO,
                key: "grid.map",
            })
        }
    };

    let truth = match raw
        .world
        .as_ref()
        .and_then(|w| w.ros.as_ref().map(|r| (r, w.unknown)))
    {
        None => None,
        Some((ros, unknown)) => {
            let yaml = file.parent().unwrap_or(Path::new(".")).join(ros);
            let og = OccupancyGrid::load(&yaml).map_err(|e| ck.err("world.ros", format!("{e}")))?;
            let map = og.to_grid_map(unknown);
            if !map.blocked.iter().any(|b| !b) {
                return Err(ck.err("world.ros", "the map has no free cell"));
            }
            Some(GridSpec {
                map_path: yaml,
                cell_size: og.resolution,
                map,
                origin: og.origin,
                key: "world.ros",
            })
        }
    };
    if truth.is_some() && raw.sensor.as_ref().and_then(|s| s.kind.as_deref()) != Some("laser") {
        return Err(ck.err(
            "world.ros",
            "a true world that differs from the known map needs [sensor] kind = \"laser\" (the shape sensor reports only [[obstacle]]s)",
        ));
    }
    let extent = grid.as_ref().or(truth.as_ref()).map(GridSpec::extent);
    let given = raw
        .world
        .as_ref()
        .and_then(|w| w.min.zip(w.max).map(|m| (w, m)));
    if let Some(w) = &raw.world
        && w.min.is_some() != w.max.is_some()
    {
        return Err(ck.err(
            if w.min.is_none() {
                "world.min"
            } else {
                "world.max"
            },
            "is required with the other: the world's corners come as a pair",
        ));
    }
    let bounds = match (given, extent) {
        (Some((w, (min, max))), _) => {
            let min = ck.vec("world.min", min)?;
            let max = ck.vec("world.max", max)?;
            if !(max.x > min.x && max.y > min.y) {
                return Err(ck.err(
                    "world.max",
                    format!(
                        "must exceed world.min in x and y; min = {:?}, max = {:?}",
                        w.min.unwrap_or_default(),
                        w.max.unwrap_or_default()
                    ),
                ));
            }
            Bounds { min, max }
        }
        (None, Some(e)) => e,
        (None, None) => {
            return Err(ck.err(
                "world",
                "is required unless a [grid] or [map] gives the world's extent",
            ));
        }
    };
    if bounds.size().max_element() > MAX_WORLD_EXTENT {
        return Err(ck.err("world", format!("is larger than {MAX_WORLD_EXTENT} m")));
    }

    let robot = robot_spec(&ck, &raw.robot)?;
    if 2.0 * robot.radius >= bounds.size().min_element() {
        let field = if robot.footprint.is_some() {
            "robot.footprint"
        } else {
            "robot.radius"
        };
        return Err(ck.err(field, "the robot does not fit inside the world"));
    }

    let sim = SimSpec {
        dt: raw
            .sim
            .as_ref()
            .and_then(|s| s.dt)
            .map(|v| ck.positive("sim.dt", v))
            .transpose()?
            .unwrap_or(0.05),
        max_time: raw
            .sim
            .as_ref()
            .and_then(|s| s.max_time)
            .map(|v| ck.positive("sim.max_time", v))
            .transpose()?
            .unwrap_or(300.0),
    };
    if sim.dt > 1.0 {
        return Err(ck.err("sim.dt", format!("must be at most 1 s, found {}", sim.dt)));
    }
    if sim.max_time / sim.dt > 10_000_000.0 {
        return Err(ck.err(
            "sim.max_time",
            format!(
                "{} s at dt {} s is more than 10 million steps",
                sim.max_time, sim.dt
            ),
        ));
    }

    let laser = laser_spec(&ck, raw.sensor.as_ref())?;
    let sensor = SensorSpec {
        laser,
        range: raw
            .sensor
            .as_ref()
            .and_then(|s| s.range)
            .map(|v| ck.positive("sensor.range", v))
            .transpose()?,
        noise_std: raw
            .sensor
            .as_ref()
            .and_then(|s| s.noise_std)
            .map(|v| ck.non_negative("sensor.noise_std", v))
            .transpose()?
            .unwrap_or(0.0),
        seed: raw.sensor.as_ref().and_then(|s| s.seed).unwrap_or(1),
        occlusion: raw
            .sensor
            .as_ref()
            .and_then(|s| s.occlusion)
            .unwrap_or(false),
    };

    let sensor = if sensor.laser.is_some() {
        // The laser's range and noise are its own; the shape sensor's do not apply.
        SensorSpec {
            range: None,
            noise_std: 0.0,
            ..sensor
        }
    } else {
        sensor
    };

    let barn = match &raw.barn {
        None => None,
        Some(b) => {
            let reference_path = file
                .parent()
                .unwrap_or(Path::new("."))
                .join(&b.reference_path);
            let reference = crate::world::barn::read_reference(&reference_path)
                .map_err(|e| ck.err("barn.reference_path", format!("{e}")))?;
            Some(BarnSpec {
                reference_path,
                reference,
            })
        }
    };

    let mut obstacles = Vec::with_capacity(raw.obstacle.len());
    for (i, o) in raw.obstacle.iter().enumerate() {
        obstacles.push(validate_obstacle(&ck, i, o)?);
    }

    let scenario = Scenario {
        name: raw.name,
        description: raw.description,
        path: file.to_path_buf(),
        bounds,
        robot,
        sim,
        sensor,
        obstacles,
        grid,
        truth,
        barn,
    };
    check_free(&ck, &scenario)?;
    Ok(scenario)
}

fn validate_obstacle(
    ck: &Checker,
    i: usize,
    o: &RawObstacle,
) -> Result<ObstacleSpec, ScenarioError> {
    let f = |name: &str| format!("obstacle[{i}].{name}");
    let allowed: &[&str] = match o.shape.as_str() {
        "circle" => &["center", "radius"],
        "rect" => &["center", "half_extents", "angle_deg"],
        "polygon" => &["points"],
        other => {
            return Err(ck.err(
                f("shape"),
                format!("unknown shape {other:?}; expected \"circle\", \"rect\" or \"polygon\""),
            ));
        }
    };
    let present = [
        ("center", o.center.is_some()),
        ("radius", o.radius.is_some()),
        ("half_extents", o.half_extents.is_some()),
        ("angle_deg", o.angle_deg.is_some()),
        ("points", o.points.is_some()),
    ];
    for (name, is) in present {
        if is && !allowed.contains(&name) {
            return Err(ck.err(
                f(name),
                format!(
                    "is not a field of shape {:?} (its fields: {})",
                    o.shape,
                    allowed.join(", ")
                ),
            ));
        }
    }
    let need = |name: &str| ck.err(f(name), format!("is required for shape {:?}", o.shape));
    let shape = match o.shape.as_str() {
        "circle" => Shape::Circle {
            center: ck.vec(&f("center"), o.center.ok_or_else(|| need("center"))?)?,
            radius: ck.positive(&f("radius"), o.radius.ok_or_else(|| need("radius"))?)?,
        },
        "rect" => {
            let he = ck.vec(
                &f("half_extents"),
                o.half_extents.ok_or_else(|| need("half_extents"))?,
            )?;
            if !(he.x > 0.0 && he.y > 0.0) {
                return Err(ck.err(f("half_extents"), format!("both must be > 0, found {he:?}")));
            }
            let angle_deg = ck.finite(&f("angle_deg"), o.angle_deg.unwrap_or(0.0))?;
            if angle_deg.abs() > 1e6 {
                return Err(ck.err(f("angle_deg"), "must be within +/-1e6 degrees"));
            }
            Shape::Rect {
                center: ck.vec(&f("center"), o.center.ok_or_else(|| need("center"))?)?,
                half_extents: he,
                angle: angle_deg.to_radians(),
            }
        }
        _ => {
            let raw_pts = o.points.as_ref().ok_or_else(|| need("points"))?;
            let mut pts = Vec::with_capacity(raw_pts.len());
            for (j, p) in raw_pts.iter().enumerate() {
                pts.push(ck.vec(&format!("obstacle[{i}].points[{j}]"), *p)?);
            }
            Shape::Polygon {
                points: convex_ccw(&pts).map_err(|rule| ck.err(f("points"), rule))?,
            }
        }
    };
    let motion = match (o.velocity, &o.path) {
        (Some(_), Some(_)) => {
            return Err(ck.err(
                f("path"),
                "an obstacle moves by `velocity` or by `path`, not both",
            ));
        }
        (Some(v), None) => {
            for name in ["speed", "loop"] {
                let set = if name == "speed" {
                    o.speed.is_some()
                } else {
                    o.looped.is_some()
                };
                if set {
                    return Err(ck.err(f(name), "goes with `path`, not with `velocity`"));
                }
            }
            let v = ck.vec(&f("velocity"), v)?;
            if v.length() > 1000.0 {
                return Err(ck.err(f("velocity"), "must be at most 1000 m/s"));
            }
            Motion::Velocity(v)
        }
        (None, Some(path)) => {
            if path.is_empty() {
                return Err(ck.err(f("path"), "must have at least one point"));
            }
            let mut points = Vec::with_capacity(path.len());
            for (j, p) in path.iter().enumerate() {
                points.push(ck.vec(&format!("obstacle[{i}].path[{j}]"), *p)?);
            }
            let speed = ck.positive(
                &f("speed"),
                o.speed
                    .ok_or_else(|| ck.err(f("speed"), "is required with `path`"))?,
            )?;
            if speed > 1000.0 {
                return Err(ck.err(f("speed"), "must be at most 1000 m/s"));
            }
            Motion::Path {
                points,
                speed,
                looped: o.looped.unwrap_or(false),
            }
        }
        (None, None) => {
            for (name, set) in [("speed", o.speed.is_some()), ("loop", o.looped.is_some())] {
                if set {
                    return Err(ck.err(f(name), "goes with `path`, which is missing"));
                }
            }
            Motion::Static
        }
    };
    // A path-following obstacle's center starts on the path's first point.
    let shape = match &motion {
        Motion::Path { points, .. } => shape.translated(points[0] - shape.center()),
        _ => shape,
    };
    Ok(ObstacleSpec { shape, motion })
}

/// Checks that the points form a strictly convex polygon; returns them counter-clockwise.
pub fn convex_ccw(pts: &[DVec2]) -> Result<Vec<DVec2>, String> {
    if pts.len() < 3 {
        return Err(format!(
            "a polygon needs at least 3 points, found {}",
            pts.len()
        ));
    }
    if pts.len() > MAX_POLYGON_VERTICES {
        return Err(format!(
            "a polygon may have at most {MAX_POLYGON_VERTICES} points, found {}",
            pts.len()
        ));
    }
    let n = pts.len();
    let area2: f64 = (0..n).map(|i| pts[i].perp_dot(pts[(i + 1) % n])).sum();
    let scale = pts.iter().map(|p| p.length_squared()).fold(1.0, f64::max);
    if area2.abs() <= 1e-12 * scale {
        return Err("the polygon is degenerate (zero area)".to_string());
    }
    let sign = area2.signum();
    let mut turning = 0.0;
    for i in 0..n {
        let a = pts[i];
        let b = pts[(i + 1) % n];
        let c = pts[(i + 2) % n];
        let e1 = b - a;
        let e2 = c - b;
        if e1.length_squared() < 1e-18 {
            return Err(format!("points {i} and {} coincide", (i + 1) % n));
        }
        let cross = e1.perp_dot(e2) * sign;
        if cross <= 1e-12 * e1.length() * e2.length().max(1e-12) {
            return Err(format!(
                "the polygon is not strictly convex at point {} (it must be convex, in either winding order, with no collinear points)",
                (i + 1) % n
            ));
        }
        turning += e1.angle_to(e2).abs();
    }
    if (turning - std::f64::consts::TAU).abs() > 1e-6 {
        return Err("the polygon winds around more than once (self-intersecting)".to_string());
    }
    let mut out = pts.to_vec();
    if sign < 0.0 {
        out.reverse();
    }
    Ok(out)
}

fn check_free(ck: &Checker, s: &Scenario) -> Result<(), ScenarioError> {
    if let Some(start) = s.robot.footprint_at(s.robot.start, s.robot.heading) {
        check_footprint_free(ck, s, &start)?;
    }
    // A footprint's goal must leave room for its inscribed circle (the heading it arrives
    // with is the planner's); a disc's start and goal, for the disc.
    let (r, ends): (f64, &[(&str, DVec2)]) = match &s.robot.footprint {
        Some(f) => (inscribed_radius(f), &[("robot.goal", s.robot.goal)]),
        None => (
            s.robot.radius,
            &[("robot.start", s.robot.start), ("robot.goal", s.robot.goal)],
        ),
    };
    for &(name, p) in ends {
        let wall = s.bounds.separation(p).distance;
        if wall < r {
            return Err(ck.err(
                name,
                format!(
                    "must be collision-free: the robot's disc (radius {r}) at {:?} crosses the world bounds",
                    [p.x, p.y]
                ),
            ));
        }
        for (i, o) in s.obstacles.iter().enumerate() {
            // The goal must be clear of static obstacles; moving ones may pass over it.
            if name == "robot.goal" && o.is_moving() {
                continue;
            }
            let g = Geom::new(&o.shape)
                .ok_or_else(|| ck.err(format!("obstacle[{i}]"), "degenerate shape"))?;
            let d = g.separation(p).distance;
            if d < r {
                return Err(ck.err(
                    name,
                    format!(
                        "must be collision-free: the robot's disc (radius {r}) at {:?} overlaps obstacle[{i}] ({}) by {:.3} m",
                        [p.x, p.y],
                        match o.shape {
                            Shape::Circle { .. } => "circle",
                            Shape::Rect { .. } => "rect",
                            Shape::Polygon { .. } => "polygon",
                        },
                        r - d
                    ),
                ));
            }
        }
        // The start is clear in the known map and in truth; the goal in the known map (a
        // goal the truth blocks is a task the planner must find unreachable).
        let truth = s.truth.as_ref().filter(|_| name == "robot.start");
        for g in s.grid.iter().chain(truth) {
            for shape in g.blocked_shapes() {
                let aabb = shape.aabb();
                if aabb.distance_to(p) < r {
                    let gm = Geom::new(&shape).ok_or_else(|| ck.err("grid", "degenerate cell"))?;
                    if gm.separation(p).distance < r {
                        let q = p - g.origin;
                        let cx = (q.x / g.cell_size).floor();
                        let cy = g.map.height as f64 - 1.0 - (q.y / g.cell_size).floor();
                        return Err(ck.err(
                            name,
                            format!(
                                "must be collision-free: the robot's disc (radius {r}) at {:?} overlaps a blocked cell of {} near column {cx}, row {cy}",
                                [p.x, p.y],
                                g.key
                            ),
                        ));
                    }
                }
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
name = "t"
[world]
min = [0.0, 0.0]
max = [20.0, 20.0]
[robot]
start = [2.0, 10.0]
goal = [18.0, 10.0]
radius = 0.25
[[obstacle]]
shape = "circle"
center = [10.0, 10.0]
radius = 1.5
[[obstacle]]
shape = "polygon"
points = [[12.0, 2.0], [13.0, 4.0], [14.0, 2.0]]
[[obstacle]]
shape = "rect"
center = [15.0, 8.0]
half_extents = [0.4, 0.4]
path = [[15.0, 8.0], [15.0, 12.0]]
speed = 0.5
loop = true
"#;

    fn parse(text: &str) -> Result<Scenario, ScenarioError> {
        Scenario::parse(text, Path::new("s.toml"))
    }

    #[test]
    fn reads_defaults_and_normalises_polygons() {
        let s = parse(GOOD).expect("valid");
        assert_eq!(s.robot.max_speed, 1.0);
        assert_eq!(s.sim.dt, 0.05);
        assert_eq!(s.sim.max_time, 300.0);
        assert_eq!(s.sensor.seed, 1);
        match &s.obstacles[1].shape {
            Shape::Polygon { points } => {
                let n = points.len();
                let a: f64 = (0..n)
                    .map(|i| points[i].perp_dot(points[(i + 1) % n]))
                    .sum();
                assert!(a > 0.0, "counter-clockwise");
            }
            other => panic!("{other:?}"),
        }
    }

    /// A wall with a 0.4 m gap: the Jackal's footprint (0.42 x 0.33 m) passes it lengthwise,
    /// its covering disc (0.53 m wide) does not. The optimum is its inscribed disc's, through
    /// the gap, no longer than any trajectory the footprint drives.
    #[test]
    fn a_footprints_optimum_is_its_inscribed_discs() {
        let text = r#"
name = "gap"
[world]
min = [0.0, 0.0]
max = [10.0, 20.0]
[robot]
start = [2.0, 10.0]
goal = [8.0, 10.0]
drive = "differential"
footprint = [[-0.21, -0.165], [-0.21, 0.165], [0.21, 0.165], [0.21, -0.165]]
[[obstacle]]
shape = "rect"
center = [5.0, 4.9]
half_extents = [0.1, 4.9]
[[obstacle]]
shape = "rect"
center = [5.0, 15.1]
half_extents = [0.1, 4.9]
"#;
        let s = parse(text).expect("valid");
        let covering = crate::world::shortest_path(
            &s.bounds,
            &s.static_obstacles(),
            s.robot.radius,
            s.robot.start,
            s.robot.goal,
        );
        assert!(covering.is_none(), "{covering:?}");
        let l = s.optimal_length().expect("through the gap");
        assert!((l - 6.0).abs() < 1e-9, "{l}");
    }

    #[test]
    fn path_motion_goes_back_and_forth() {
        let s = parse(GOOD).expect("valid");
        let o = &s.obstacles[2];
        let (d, v) = o.motion_at(4.0, &s.bounds);
        assert!((d - DVec2::new(0.0, 2.0)).length() < 1e-12);
        assert!((v - DVec2::new(0.0, 0.5)).length() < 1e-12);
        let (d, v) = o.motion_at(12.0, &s.bounds);
        assert!((d - DVec2::new(0.0, 2.0)).length() < 1e-12, "{d}");
        assert!((v - DVec2::new(0.0, -0.5)).length() < 1e-12);
    }

    #[test]
    fn velocity_motion_bounces_off_walls() {
        let b = Bounds {
            min: DVec2::ZERO,
            max: DVec2::new(10.0, 10.0),
        };
        let o = ObstacleSpec {
            shape: Shape::Circle {
                center: DVec2::new(8.0, 5.0),
                radius: 1.0,
            },
            motion: Motion::Velocity(DVec2::new(1.0, 0.0)),
        };
        // Reaches x = 9 at t = 1, then comes back: at t = 3, x = 7.
        let (d, v) = o.motion_at(3.0, &b);
        assert!((d.x + 1.0).abs() < 1e-12, "{d}");
        assert!(v.x < 0.0);
    }

    #[test]
    fn names_take_underscores_as_ros_maps_are_named() {
        let s = parse(&GOOD.replace("name = \"t\"", "name = \"shopping_mall-2\"")).expect("valid");
        assert_eq!(s.name, "shopping_mall-2");
        for bad in ["Shopping_mall", "a b", "", "x.y"] {
            let e = parse(&GOOD.replace("name = \"t\"", &format!("name = {bad:?}")))
                .expect_err(bad)
                .to_string();
            assert!(
                e.contains("`name`") && e.contains("[a-z0-9_-]+"),
                "{bad}: {e}"
            );
        }
    }

    #[test]
    fn errors_name_file_field_and_rule() {
        let cases: &[(&str, &str, &str)] = &[
            (
                &GOOD.replace("radius = 0.25", "radius = 0.0"),
                "robot.radius",
                "> 0",
            ),
            (
                &GOOD.replace("radius = 0.25", "radius = -1.0"),
                "robot.radius",
                "> 0",
            ),
            (
                &GOOD.replace("radius = 0.25", "radius = nan"),
                "robot.radius",
                "finite",
            ),
            (
                &GOOD.replace("start = [2.0, 10.0]", "start = [10.0, 10.0]"),
                "robot.start",
                "collision-free",
            ),
            (
                &GOOD.replace("goal = [18.0, 10.0]", "goal = [13.0, 2.5]"),
                "robot.goal",
                "collision-free",
            ),
            (
                &GOOD.replace("shape = \"circle\"", "shape = \"star\""),
                "obstacle[0].shape",
                "unknown shape",
            ),
            (
                &GOOD.replace("name = \"t\"", "name = \"T t\""),
                "name",
                "[a-z0-9_-]+",
            ),
            (
                &GOOD.replace(
                    "[[12.0, 2.0], [13.0, 4.0], [14.0, 2.0]]",
                    "[[0.0, 0.0], [4.0, 0.0], [1.0, 1.0], [0.0, 4.0]]",
                ),
                "obstacle[1].points",
                "convex",
            ),
            (
                &GOOD.replace(
                    "[[12.0, 2.0], [13.0, 4.0], [14.0, 2.0]]",
                    "[[0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]",
                ),
                "obstacle[1].points",
                "degenerate",
            ),
            (
                &GOOD.replace("radius = 1.5", "radius = 1.5\nfoo = 1"),
                "obstacle[0].foo",
                "unknown field `foo`",
            ),
            (
                &GOOD.replace("[robot]", "[robot]\ncolour = \"red\""),
                "robot.colour",
                "unknown field `colour`",
            ),
            (
                &GOOD.replace("speed = 0.5", "speed = \"fast\""),
                "obstacle[2].speed",
                "invalid type",
            ),
            (
                &GOOD.replace(
                    "center = [10.0, 10.0]",
                    "center = [10.0, 10.0]\nhalf_extents = [1.0, 1.0]",
                ),
                "obstacle[0].half_extents",
                "not a field",
            ),
        ];
        for (text, field, rule) in cases {
            let e = parse(text).expect_err(field);
            assert_eq!(e.file, Path::new("s.toml"));
            assert_eq!(&e.field, field, "{e}");
            assert!(e.rule.contains(rule), "{e} should say {rule}");
        }
    }

    #[test]
    fn bad_toml_gives_line_and_column() {
        let e = parse("name = \"x\"\n[robot\nstart = 1").expect_err("bad toml");
        assert_eq!(e.location.map(|l| l.0), Some(2), "{e}");
        let e = parse(&GOOD.replace("speed = 0.5", "speed = \"fast\"")).expect_err("type");
        assert!(e.location.is_some(), "{e}");
        assert!(e.to_string().starts_with("s.toml:"), "{e}");
    }

    #[test]
    fn missing_required_fields() {
        let e =
            parse("name = \"x\"\n[world]\nmin=[0.0,0.0]\nmax=[1.0,1.0]\n").expect_err("no robot");
        assert!(e.rule.contains("missing field `robot`"), "{e}");
        let e = parse(&GOOD.replace("[world]\nmin = [0.0, 0.0]\nmax = [20.0, 20.0]\n", ""))
            .expect_err("no world");
        assert_eq!(e.field, "world");
    }
}
