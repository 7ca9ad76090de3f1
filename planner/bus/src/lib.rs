//! The wire of the process stack: fixed-layout samples exchanged over iceoryx2 zero-copy shared
//! memory by `sensor-sim`, `planner run` and `viewer-bridge`, defined once here, and the
//! services they travel on, opened with the same settings by every side.
//!
//! Every run has its own iceoryx2 prefix (`apf_<run id>_`, [`planner::ids::RunId::prefix`]),
//! so stacks side by side never see each other. Each publish-subscribe service has an event
//! service of the same name: a [`Sender`] notifies it after sending, readers block on it in a
//! `WaitSet`.
//!
//! | item | what |
//! |---|---|
//! | [`PoseSample`], [`ObstacleSample`], [`CommandSample`], [`MapSample`], [`StatusSample`], [`ScanSample`] | the `#[repr(C)]` samples, with their iceoryx2 type names |
//! | [`ShapeKind`], [`GiveUpCode`], [`planner::Mode`], [`planner::Outcome`] | the wire codes (`#[repr(u32)]`, `TryFrom<u32>`) |
//! | [`Topic`] and [`POSE`], [`OBSTACLES`], [`COMMAND`], [`MAP`], [`STATUS`], [`SCAN`] | a service name paired with its payload type |
//! | [`Bus`], [`Sender`], [`Receiver`] | the node of a process and its ports |
//! | [`InvalidSample`] | what validation rejects, naming the sample, the field and the rule |

use glam::DVec2;
use iceoryx2::prelude::ZeroCopySend;
use planner::sim::Metrics;
use planner::world::{Bounds, Drive, DriveLimits, SensedObstacle, Shape};
use planner::{GiveUp, Mode, StepOutput};

mod layout;
mod port;
mod topic;

pub use layout::{SampleLayout, layouts};
pub use port::{Bus, ConnectError, PortError, ReceiveError, Receiver, SendError, Sender};
pub use topic::{
    BUFFER, COMMAND, DEEP_BUFFER, HISTORY, MAP, MAX_NOTIFIERS, MAX_PUBLISHERS, MAX_SUBSCRIBERS,
    OBSTACLES, POSE, SCAN, STATUS, Topic,
};

/// Obstacles one obstacle sample carries at most; more are counted in `overflow`, and the
/// planner treats an overflowing sample as invalid (never silently cut).
pub const MAX_OBSTACLES: usize = 64;
/// Vertices of a polygon obstacle at most (the scenario format's limit).
pub const MAX_VERTICES: usize = planner::world::MAX_POLYGON_VERTICES;
/// Footprint vertices the map sample carries at most (a scenario's polygon limit).
pub const FOOTPRINT_CAPACITY: usize = planner::world::MAX_POLYGON_VERTICES;
/// Static-map rectangles the map sample carries at most.
pub const MAP_CAPACITY: usize = 4096;
/// Key points of the plan a status sample carries at most (the rest are dropped and counted).
pub const MAX_KEY_POINTS: usize = 64;

/// The robot's state, published by `sensor-sim` every step (after the obstacles of the step).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, bytemuck::Zeroable)]
#[type_name("apf::PoseSample")]
pub struct PoseSample {
    /// The control step (0, 1, ...); a command answers it.
    pub sequence: u64,
    /// Simulated time (s).
    pub sim_time: f64,
    pub x: f64,
    pub y: f64,
    /// The robot's heading (rad): a differential robot's own; a holonomic robot's direction
    /// of travel (kept while it stands still).
    pub heading: f64,
    pub vx: f64,
    pub vy: f64,
    /// A differential robot's forward speed (m/s) and turn rate (rad/s) over the last step
    /// (0 for a holonomic robot).
    pub v: f64,
    pub omega: f64,
    /// 0 while running; otherwise the [`planner::Outcome`] code the run ended with (the last
    /// sample): `Outcome::try_from(ended)`.
    pub ended: u32,
    pub _reserved: u32,
}

/// Shape kinds on the wire.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum ShapeKind {
    Circle = 0,
    Rect = 1,
    Polygon = 2,
}

planner::wire_codes!(ShapeKind {
    Circle,
    Rect,
    Polygon
});

/// Whether the planner gave up, on the wire.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum GiveUpCode {
    /// Still planning.
    Planning = 0,
    /// Stuck at a local minimum with no escape left.
    LocalMinimum = 1,
    /// The goal was declared unreachable.
    Unreachable = 2,
}

planner::wire_codes!(GiveUpCode {
    Planning,
    LocalMinimum,
    Unreachable
});

impl GiveUpCode {
    /// The code of a planner's step.
    pub fn of(give_up: Option<&GiveUp>) -> GiveUpCode {
        match give_up {
            None => GiveUpCode::Planning,
            Some(GiveUp::LocalMinimum(_)) => GiveUpCode::LocalMinimum,
            Some(GiveUp::Unreachable(_)) => GiveUpCode::Unreachable,
        }
    }
}

/// The wire code of an optional mode (0: none).
pub fn mode_code(mode: Option<Mode>) -> u32 {
    mode.map_or(0, u32::from)
}

/// The mode of a wire code, if it names one; 0 and unknown codes are none.
pub fn mode_of(code: u32) -> Option<Mode> {
    Mode::try_from(code).ok()
}

/// One obstacle: shape, pose, extents and velocity.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, bytemuck::Zeroable)]
#[type_name("apf::WireObstacle")]
pub struct WireObstacle {
    pub id: u32,
    /// A [`ShapeKind`] code.
    pub kind: u32,
    pub vertex_count: u32,
    pub _reserved: u32,
    /// Centre (circle, rect); vertex mean (polygon).
    pub cx: f64,
    pub cy: f64,
    /// Rect rotation (rad).
    pub angle: f64,
    /// Circle: radius, 0. Rect: half extents.
    pub ex: f64,
    pub ey: f64,
    pub vx: f64,
    pub vy: f64,
    /// Polygon vertices (counter-clockwise), `vertex_count` of them.
    pub vertices: [[f64; 2]; MAX_VERTICES],
}

/// The obstacles sensed at one step.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, bytemuck::Zeroable)]
#[type_name("apf::ObstacleSample")]
pub struct ObstacleSample {
    pub sequence: u64,
    pub sim_time: f64,
    pub count: u32,
    /// Obstacles sensed beyond [`MAX_OBSTACLES`] (not carried): a non-zero value makes the
    /// sample invalid.
    pub overflow: u32,
    pub obstacles: [WireObstacle; MAX_OBSTACLES],
}

impl Default for ObstacleSample {
    fn default() -> Self {
        ObstacleSample {
            sequence: 0,
            sim_time: 0.0,
            count: 0,
            overflow: 0,
            obstacles: [WireObstacle::default(); MAX_OBSTACLES],
        }
    }
}

/// A static-map rectangle (axis-aligned).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, bytemuck::Zeroable)]
#[type_name("apf::MapRect")]
pub struct MapRect {
    pub cx: f64,
    pub cy: f64,
    pub hx: f64,
    pub hy: f64,
}

/// What the planner is set up with: world, robot, task and the static map. Published once by
/// `sensor-sim` with history, so a late or restarted planner gets it.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, bytemuck::Zeroable)]
#[type_name("apf::MapSample")]
pub struct MapSample {
    pub min: [f64; 2],
    pub max: [f64; 2],
    pub start: [f64; 2],
    pub goal: [f64; 2],
    pub radius: f64,
    pub max_speed: f64,
    pub goal_tolerance: f64,
    pub dt: f64,
    /// The robot's drive: `planner::world::Drive`'s code (0 holonomic, 1 differential).
    pub drive: u32,
    /// The static map's cell size in micrometres when it comes from a grid map (a MovingAI or
    /// ROS map), 0 otherwise: the A* planners plan on its cells.
    pub map_cell_um: u32,
    /// A differential robot's limits (0 for a holonomic one; `max_speed` is above).
    pub max_reverse_speed: f64,
    pub max_turn_rate: f64,
    pub max_accel: f64,
    pub max_turn_accel: f64,
    /// The footprint's vertices in the robot frame (x forward), counter-clockwise; 0 for a
    /// disc.
    pub footprint_count: u32,
    pub _reserved2: u32,
    pub footprint: [[f64; 2]; FOOTPRINT_CAPACITY],
    pub seed: u64,
    pub count: u32,
    /// Rectangles beyond [`MAP_CAPACITY`]: sensor-sim refuses such a map before publishing.
    pub overflow: u32,
    pub rects: [MapRect; MAP_CAPACITY],
}

/// Beams a scan sample carries at most (the laser's limit).
pub const MAX_BEAMS: usize = planner::world::laser::MAX_BEAMS;

/// One laser scan with the fields of ROS's `sensor_msgs/LaserScan` (`angle_*` relative to the
/// heading the scan was taken at, counter-clockwise; `ranges[i]` along
/// `angle_min + i angle_increment`; a beam that hit nothing reports `range_max`), the pose it
/// was taken from and the control step it belongs to. Published by loaning the sample and
/// writing it in place ([`ScanSample::fill`]).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, bytemuck::Zeroable)]
#[type_name("apf::ScanSample")]
pub struct ScanSample {
    /// The control step.
    pub sequence: u64,
    /// Simulated time of the scan (s): the `LaserScan` header's stamp.
    pub sim_time: f64,
    /// The pose it was taken from: the robot's centre and heading (the mount is applied).
    pub x: f64,
    pub y: f64,
    pub heading: f64,
    /// The scanner's position in the robot frame (x forward, m).
    pub mount: [f64; 2],
    pub angle_min: f32,
    pub angle_max: f32,
    pub angle_increment: f32,
    /// Time between beams and between scans (s): 0 and the control period here.
    pub time_increment: f32,
    pub scan_time: f32,
    pub range_min: f32,
    pub range_max: f32,
    /// Beams in `ranges`.
    pub count: u32,
    pub ranges: [f32; MAX_BEAMS],
}

impl ScanSample {
    /// Writes one scan of control step `sequence` in place (the scan time is the control
    /// period).
    pub fn fill(&mut self, sequence: u64, scan: &planner::world::laser::Scan, scan_time: f64) {
        self.sequence = sequence;
        self.sim_time = scan.time;
        (self.x, self.y, self.heading) = (scan.position.x, scan.position.y, scan.heading);
        self.mount = scan.mount.to_array();
        self.angle_min = scan.angle_min;
        self.angle_increment = scan.angle_increment;
        self.angle_max =
            scan.angle_min + scan.angle_increment * (scan.ranges.len().max(1) - 1) as f32;
        self.time_increment = 0.0;
        self.scan_time = scan_time as f32;
        self.range_min = scan.range_min;
        self.range_max = scan.range_max;
        let n = scan.ranges.len().min(MAX_BEAMS);
        self.count = n as u32;
        self.ranges[..n].copy_from_slice(&scan.ranges[..n]);
    }

    /// The scan it carries, or why the sample is invalid (naming the field and the rule).
    pub fn scan(&self) -> Result<planner::world::laser::Scan<'_>, InvalidSample> {
        let ranges = self.ranges()?;
        Ok(planner::world::laser::Scan {
            time: self.sim_time,
            position: DVec2::new(self.x, self.y),
            heading: self.heading,
            mount: DVec2::from_array(self.mount),
            angle_min: self.angle_min,
            angle_increment: self.angle_increment,
            range_min: self.range_min,
            range_max: self.range_max,
            ranges,
        })
    }

    /// The ranges of the scan, or why the sample is invalid (naming the field and the rule).
    pub fn ranges(&self) -> Result<&[f32], InvalidSample> {
        let err = |field: String, rule: String| InvalidSample {
            sample: "scan",
            sequence: self.sequence,
            field,
            rule,
        };
        if self.count as usize > MAX_BEAMS || self.count == 0 {
            return Err(err(
                "count".into(),
                format!("must be 1 to {MAX_BEAMS}, found {}", self.count),
            ));
        }
        if !finite(&[
            self.sim_time,
            self.x,
            self.y,
            self.heading,
            self.mount[0],
            self.mount[1],
        ]) {
            return Err(err("pose".into(), "must be finite".into()));
        }
        if !(self.range_min >= 0.0 && self.range_max > self.range_min && self.range_max.is_finite())
        {
            return Err(err(
                "range_max".into(),
                format!(
                    "must be finite and exceed range_min ({}), found {}",
                    self.range_min, self.range_max
                ),
            ));
        }
        if !(self.angle_increment.is_finite() && self.angle_increment > 0.0) {
            return Err(err(
                "angle_increment".into(),
                "must be finite and > 0".into(),
            ));
        }
        let ranges = &self.ranges[..self.count as usize];
        if let Some(i) = ranges
            .iter()
            .position(|r| !(r.is_finite() && *r >= self.range_min && *r <= self.range_max))
        {
            return Err(err(
                format!("ranges[{i}]"),
                format!(
                    "must lie in [range_min, range_max] = [{}, {}], found {}",
                    self.range_min, self.range_max, ranges[i]
                ),
            ));
        }
        Ok(ranges)
    }
}

/// A command, answering the pose of `answers`: a holonomic robot's velocity (`vx`, `vy`), or a
/// differential robot's twist (`v`, `omega`, with `vx`, `vy` its forward speed along its
/// heading, for the record).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, bytemuck::Zeroable)]
#[type_name("apf::CommandSample")]
pub struct CommandSample {
    pub answers: u64,
    pub vx: f64,
    pub vy: f64,
    /// A differential robot's forward speed (m/s) and turn rate (rad/s); 0 for a holonomic one.
    pub v: f64,
    pub omega: f64,
    /// The planner's [`Mode`] code ([`mode_code`]; 0 none).
    pub mode: u32,
    /// 0 planning; 1 gave up at a local minimum; 2 declared the goal unreachable.
    pub give_up: u32,
    /// Events of this step, for the run's metrics.
    pub local_minima: u32,
    pub mode_switches: u32,
    pub virtual_targets: u32,
    pub replans: u32,
    /// Wall-clock seconds the planner spent on this step.
    pub compute_s: f64,
}

/// The planner's view, for the viewer.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend, bytemuck::Zeroable)]
#[type_name("apf::StatusSample")]
pub struct StatusSample {
    pub sequence: u64,
    pub mode: u32,
    pub give_up: u32,
    pub f_att: [f64; 2],
    pub f_rep: [f64; 2],
    pub f_total: [f64; 2],
    pub has_virtual_target: u32,
    pub key_point_count: u32,
    pub virtual_target: [f64; 2],
    pub key_points_dropped: u32,
    /// Samples rejected as invalid so far.
    pub rejected: u32,
    pub key_points: [[f64; 2]; MAX_KEY_POINTS],
}

impl Default for StatusSample {
    fn default() -> Self {
        StatusSample {
            sequence: 0,
            mode: 0,
            give_up: 0,
            f_att: [0.0; 2],
            f_rep: [0.0; 2],
            f_total: [0.0; 2],
            has_virtual_target: 0,
            key_point_count: 0,
            virtual_target: [0.0; 2],
            key_points_dropped: 0,
            rejected: 0,
            key_points: [[0.0; 2]; MAX_KEY_POINTS],
        }
    }
}

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{sample} sample {sequence}: `{field}`: {rule}")]
pub struct InvalidSample {
    pub sample: &'static str,
    pub sequence: u64,
    pub field: String,
    pub rule: String,
}

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

impl WireObstacle {
    /// The wire form of a sensed obstacle.
    pub fn from_sensed(o: &SensedObstacle) -> WireObstacle {
        let mut w = WireObstacle {
            id: o.id,
            vx: o.velocity.x,
            vy: o.velocity.y,
            ..Default::default()
        };
        match &o.shape {
            Shape::Circle { center, radius } => {
                w.kind = ShapeKind::Circle.into();
                (w.cx, w.cy, w.ex) = (center.x, center.y, *radius);
            }
            Shape::Rect {
                center,
                half_extents,
                angle,
            } => {
                w.kind = ShapeKind::Rect.into();
                (w.cx, w.cy, w.ex, w.ey, w.angle) =
                    (center.x, center.y, half_extents.x, half_extents.y, *angle);
            }
            Shape::Polygon { points } => {
                w.kind = ShapeKind::Polygon.into();
                let c = o.shape.center();
                (w.cx, w.cy) = (c.x, c.y);
                w.vertex_count = points.len().min(MAX_VERTICES) as u32;
                for (slot, p) in w.vertices.iter_mut().zip(points) {
                    *slot = [p.x, p.y];
                }
            }
        }
        w
    }

    /// The sensed obstacle, or why this wire obstacle is invalid (`field` is relative).
    pub fn to_sensed(&self) -> Result<SensedObstacle, (String, String)> {
        let bad = |f: &str, r: &str| Err((f.to_string(), r.to_string()));
        if !finite(&[
            self.cx, self.cy, self.angle, self.ex, self.ey, self.vx, self.vy,
        ]) {
            return bad("pose/extents/velocity", "must be finite numbers");
        }
        let Ok(kind) = ShapeKind::try_from(self.kind) else {
            return bad("kind", &format!("unknown shape kind {}", self.kind));
        };
        let shape = match kind {
            ShapeKind::Circle => {
                if self.ex <= 0.0 {
                    return bad("ex", "a circle's radius must be > 0");
                }
                Shape::Circle {
                    center: DVec2::new(self.cx, self.cy),
                    radius: self.ex,
                }
            }
            ShapeKind::Rect => {
                if self.ex <= 0.0 || self.ey <= 0.0 {
                    return bad("ex/ey", "a rect's half extents must be > 0");
                }
                Shape::Rect {
                    center: DVec2::new(self.cx, self.cy),
                    half_extents: DVec2::new(self.ex, self.ey),
                    angle: self.angle,
                }
            }
            ShapeKind::Polygon => {
                let n = self.vertex_count as usize;
                if !(3..=MAX_VERTICES).contains(&n) {
                    return bad("vertex_count", "a polygon has 3 to 16 vertices");
                }
                let pts = &self.vertices[..n];
                if !pts.iter().all(|p| finite(p)) {
                    return bad("vertices", "must be finite numbers");
                }
                Shape::Polygon {
                    points: pts.iter().map(|p| DVec2::new(p[0], p[1])).collect(),
                }
            }
        };
        Ok(SensedObstacle {
            id: self.id,
            shape,
            velocity: DVec2::new(self.vx, self.vy),
        })
    }
}

impl ObstacleSample {
    /// Fills the sample from this step's sensed obstacles.
    pub fn fill(&mut self, sequence: u64, sim_time: f64, sensed: &[SensedObstacle]) {
        self.sequence = sequence;
        self.sim_time = sim_time;
        self.count = sensed.len().min(MAX_OBSTACLES) as u32;
        self.overflow = sensed.len().saturating_sub(MAX_OBSTACLES) as u32;
        for (slot, o) in self.obstacles.iter_mut().zip(sensed) {
            *slot = WireObstacle::from_sensed(o);
        }
    }

    /// The sensed obstacles, or why the sample is invalid.
    pub fn decode(&self, out: &mut Vec<SensedObstacle>) -> Result<(), InvalidSample> {
        let err = |field: String, rule: String| InvalidSample {
            sample: "obstacle",
            sequence: self.sequence,
            field,
            rule,
        };
        if self.overflow > 0 || self.count as usize > MAX_OBSTACLES {
            return Err(err(
                "count".into(),
                format!(
                    "{} obstacles sensed, the sample carries at most {MAX_OBSTACLES}",
                    self.count as usize + self.overflow as usize
                ),
            ));
        }
        if !self.sim_time.is_finite() {
            return Err(err("sim_time".into(), "must be finite".into()));
        }
        out.clear();
        for (i, w) in self.obstacles[..self.count as usize].iter().enumerate() {
            let o = w
                .to_sensed()
                .map_err(|(f, r)| err(format!("obstacles[{i}].{f}"), r))?;
            out.push(o);
        }
        Ok(())
    }
}

impl PoseSample {
    /// Checks the pose is finite.
    pub fn validate(&self) -> Result<(), InvalidSample> {
        if finite(&[
            self.sim_time,
            self.x,
            self.y,
            self.vx,
            self.vy,
            self.heading,
            self.v,
            self.omega,
        ]) {
            Ok(())
        } else {
            Err(InvalidSample {
                sample: "pose",
                sequence: self.sequence,
                field: "sim_time/x/y/vx/vy/heading/v/omega".into(),
                rule: "must be finite numbers".into(),
            })
        }
    }
}

impl MapSample {
    /// The bounds, robot and task, and the static map as shapes.
    pub fn bounds(&self) -> Bounds {
        Bounds {
            min: DVec2::from_array(self.min),
            max: DVec2::from_array(self.max),
        }
    }

    /// A differential robot's limits (`None` for a holonomic robot).
    pub fn limits(&self) -> Option<DriveLimits> {
        (Drive::try_from(self.drive) == Ok(Drive::Differential)).then_some(DriveLimits {
            max_speed: self.max_speed,
            max_reverse_speed: self.max_reverse_speed,
            max_turn_rate: self.max_turn_rate,
            max_accel: self.max_accel,
            max_turn_accel: self.max_turn_accel,
        })
    }

    /// The static map's cell size (m), when it comes from a grid map.
    pub fn map_cell(&self) -> Option<f64> {
        (self.map_cell_um > 0).then(|| f64::from(self.map_cell_um) / 1e6)
    }

    /// The footprint polygon in the robot frame (`None` for a disc).
    pub fn footprint(&self) -> Option<Vec<DVec2>> {
        let n = (self.footprint_count as usize).min(FOOTPRINT_CAPACITY);
        (n >= 3).then(|| {
            self.footprint[..n]
                .iter()
                .map(|p| DVec2::from_array(*p))
                .collect()
        })
    }

    /// The static map's rectangles.
    pub fn shapes(&self) -> Vec<Shape> {
        self.rects[..(self.count as usize).min(MAP_CAPACITY)]
            .iter()
            .map(|r| Shape::Rect {
                center: DVec2::new(r.cx, r.cy),
                half_extents: DVec2::new(r.hx, r.hy),
                angle: 0.0,
            })
            .collect()
    }

    /// Checks every number is finite and the counts fit.
    pub fn validate(&self) -> Result<(), InvalidSample> {
        let err = |field: &str, rule: String| InvalidSample {
            sample: "map",
            sequence: 0,
            field: field.to_string(),
            rule,
        };
        let scalars = [
            self.radius,
            self.max_speed,
            self.goal_tolerance,
            self.dt,
            self.max_reverse_speed,
            self.max_turn_rate,
            self.max_accel,
            self.max_turn_accel,
        ];
        if !finite(&self.min)
            || !finite(&self.max)
            || !finite(&self.start)
            || !finite(&self.goal)
            || !finite(&scalars)
        {
            return Err(err("bounds/robot", "must be finite numbers".into()));
        }
        if self.radius <= 0.0 || self.max_speed <= 0.0 || self.dt <= 0.0 {
            return Err(err("radius/max_speed/dt", "must be > 0".into()));
        }
        if let Err(e) = Drive::try_from(self.drive) {
            return Err(err("drive", e.to_string()));
        }
        if self.footprint_count as usize > FOOTPRINT_CAPACITY
            || !self.footprint.iter().all(|p| finite(p))
        {
            return Err(err(
                "footprint",
                format!("at most {FOOTPRINT_CAPACITY} finite vertices"),
            ));
        }
        if self.overflow > 0 || self.count as usize > MAP_CAPACITY {
            return Err(err(
                "count",
                format!("the map has more than {MAP_CAPACITY} rectangles"),
            ));
        }
        for (i, r) in self.rects[..self.count as usize].iter().enumerate() {
            if !finite(&[r.cx, r.cy, r.hx, r.hy]) || r.hx <= 0.0 || r.hy <= 0.0 {
                return Err(err(
                    &format!("rects[{i}]"),
                    "must be finite with half extents > 0".into(),
                ));
            }
        }
        Ok(())
    }
}

impl CommandSample {
    /// The command of a planner step answering pose `answers`.
    pub fn from_output(answers: u64, out: &StepOutput, compute_s: f64) -> CommandSample {
        let twist = out.twist.unwrap_or_default();
        let mut c = CommandSample {
            answers,
            vx: out.velocity.x,
            vy: out.velocity.y,
            v: twist.v,
            omega: twist.omega,
            mode: mode_code(out.mode),
            give_up: GiveUpCode::of(out.give_up.as_ref()).into(),
            compute_s,
            ..Default::default()
        };
        let mut m = Metrics::new(1.0);
        m.count_events(&out.events);
        (
            c.local_minima,
            c.mode_switches,
            c.virtual_targets,
            c.replans,
        ) = (
            m.local_minima,
            m.mode_switches,
            m.virtual_targets,
            m.replans,
        );
        c
    }
}
#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sample_sizes_are_the_documented_ones() {
        // docs/stack.md's service table and every other-language client depend on these.
        assert_eq!(size_of::<PoseSample>(), 80);
        assert_eq!(size_of::<WireObstacle>(), 328);
        assert_eq!(size_of::<ObstacleSample>(), 24 + 64 * 328);
        assert_eq!(size_of::<CommandSample>(), 72);
        assert_eq!(size_of::<StatusSample>(), 1120);
        // 96 of bounds and task, 8 of drive, 32 of limits, 8 + 16 * 16 of footprint, 16 of seed
        // and counts, then the rectangles.
        assert_eq!(
            size_of::<MapSample>(),
            96 + 8 + 32 + 8 + 256 + 16 + 4096 * 32
        );
        // 40 of step, time and pose, 16 of mount, 28 of LaserScan's fields, 4 of count.
        assert_eq!(size_of::<ScanSample>(), 40 + 16 + 28 + 4 + 2048 * 4);
    }

    #[test]
    fn a_scan_round_trips_with_laserscans_geometry_and_bad_ranges_are_named() {
        use planner::world::laser::LaserSpec;
        let spec = LaserSpec::jackal();
        let ranges: Vec<f32> = (0..spec.beams).map(|i| 0.5 + i as f32 * 0.01).collect();
        let mut s = bytemuck::Zeroable::zeroed();
        let sample: &mut ScanSample = &mut s;
        let scan = planner::world::laser::Scan::of(&spec, 0.35, DVec2::new(1.0, 2.0), 0.5, &ranges);
        sample.fill(7, &scan, 0.05);
        assert_eq!(sample.ranges().expect("valid"), &ranges[..]);
        // What the planner reads is what was written, field for field.
        assert_eq!(sample.scan().expect("valid"), scan);
        assert_eq!(sample.count, 720);
        assert!((f64::from(sample.angle_min) + 135f64.to_radians()).abs() < 1e-6);
        assert!((f64::from(sample.angle_max) - 135f64.to_radians()).abs() < 1e-5);
        assert_eq!(sample.mount, [0.12, 0.0]);
        let mut bad = *sample;
        bad.ranges[3] = 31.0;
        let e = bad.ranges().expect_err("beyond range_max");
        assert_eq!((e.sample, e.field.as_str()), ("scan", "ranges[3]"));
        let mut bad = *sample;
        bad.count = 4096;
        assert_eq!(bad.ranges().expect_err("too many").field, "count");
        let mut bad = *sample;
        bad.x = f64::NAN;
        assert_eq!(bad.ranges().expect_err("not finite").field, "pose");
    }

    #[test]
    fn obstacles_round_trip_exactly_and_overflow_is_invalid() {
        let sensed = vec![
            SensedObstacle {
                id: 3,
                shape: Shape::Circle {
                    center: DVec2::new(1.0 / 3.0, 2.5),
                    radius: 0.7,
                },
                velocity: DVec2::new(0.1, -0.2),
            },
            SensedObstacle {
                id: 4,
                shape: Shape::Rect {
                    center: DVec2::new(5.0, 6.0),
                    half_extents: DVec2::new(0.5, 1.5),
                    angle: 0.3,
                },
                velocity: DVec2::ZERO,
            },
            SensedObstacle {
                id: 9,
                shape: Shape::Polygon {
                    points: vec![
                        DVec2::new(0.0, 0.0),
                        DVec2::new(2.0, 0.0),
                        DVec2::new(1.0, 1.7),
                    ],
                },
                velocity: DVec2::ZERO,
            },
        ];
        let mut s = ObstacleSample::default();
        s.fill(7, 0.35, &sensed);
        let mut back = Vec::new();
        s.decode(&mut back).expect("valid");
        assert_eq!(back, sensed, "bit for bit");
        let many: Vec<SensedObstacle> = (0..MAX_OBSTACLES as u32 + 2)
            .map(|id| SensedObstacle {
                id,
                ..sensed[0].clone()
            })
            .collect();
        s.fill(8, 0.4, &many);
        let e = s.decode(&mut back).expect_err("overflow");
        assert!(e.to_string().contains("66 obstacles sensed"), "{e}");
        s.fill(9, 0.45, &sensed);
        s.obstacles[1].ex = f64::NAN;
        let e = s.decode(&mut back).expect_err("nan");
        assert!(e.to_string().contains("obstacles[1]"), "{e}");
    }
}
