//! The wire of the process stack: fixed-layout samples exchanged over iceoryx2 zero-copy shared
//! memory by `sensor-sim`, `planner run` and `viewer-bridge`, defined once here, and the
//! services they travel on, opened with the same settings by every side.
//!
//! Every run has its own iceoryx2 prefix (`apf_<run id>_`), so stacks side by side never see
//! each other. Each publish-subscribe service has an event service of the same name: the
//! publisher notifies it after sending, readers block on it in a `WaitSet`.

use std::fmt::Debug;
use std::time::Duration;

use glam::DVec2;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::event::PortFactory as EventFactory;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;

use crate::algorithm::{GiveUp, Mode, StepOutput};
use crate::env::SensedObstacle;
use crate::geometry::{Bounds, Shape};

/// Obstacles one obstacle sample carries at most; more are counted in `overflow`, and the
/// planner treats an overflowing sample as invalid (never silently cut).
pub const MAX_OBSTACLES: usize = 64;
/// Vertices of a polygon obstacle at most (the scenario format's limit).
pub const MAX_VERTICES: usize = crate::scenario::MAX_POLYGON_VERTICES;
/// Static-map rectangles the map sample carries at most.
pub const MAP_CAPACITY: usize = 4096;
/// Key points of the plan a status sample carries at most (the rest are dropped and counted).
pub const MAX_KEY_POINTS: usize = 64;

/// Service names (each is a publish-subscribe service and an event service).
pub const POSE: &str = "apf/pose";
pub const OBSTACLES: &str = "apf/obstacles";
pub const COMMAND: &str = "apf/command";
pub const MAP: &str = "apf/map";
pub const STATUS: &str = "apf/status";

/// Samples a subscriber keeps unread; lockstep never has more than one in flight, so this
/// only matters to observers (the viewer bridge, other clients) that fall behind a fast run.
/// The small samples (pose, command, status) get a deep buffer; the 21 KB obstacle sample a
/// shallow one.
pub const BUFFER: usize = 16;
/// The buffer of the small samples' services.
pub const DEEP_BUFFER: usize = 512;

/// The subscriber buffer of a service (the same on every side).
pub fn buffer_of(service: &str) -> usize {
    match service {
        POSE | COMMAND | STATUS => DEEP_BUFFER,
        _ => BUFFER,
    }
}
/// Samples a late subscriber gets on connecting (the map: the one it needs).
pub const HISTORY: usize = 1;
pub const MAX_PUBLISHERS: usize = 2;
pub const MAX_SUBSCRIBERS: usize = 8;

/// The robot's state, published by `sensor-sim` every step (after the obstacles of the step).
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("apf::PoseSample")]
pub struct PoseSample {
    /// The control step (0, 1, ...); a command answers it.
    pub sequence: u64,
    /// Simulated time (s).
    pub sim_time: f64,
    pub x: f64,
    pub y: f64,
    /// Heading of the last velocity (rad).
    pub heading: f64,
    pub vx: f64,
    pub vy: f64,
    /// 0 while running; otherwise the run ended with [`RunEnd`] code (the last sample).
    pub ended: u32,
    pub _reserved: u32,
}

/// How a run ended, on the wire.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u32)]
pub enum RunEnd {
    Reached = 1,
    Collision = 2,
    LocalMinimum = 3,
    Timeout = 4,
    Unreachable = 5,
    Interrupted = 6,
    Failed = 7,
}

/// Shape kinds on the wire.
pub const KIND_CIRCLE: u32 = 0;
pub const KIND_RECT: u32 = 1;
pub const KIND_POLYGON: u32 = 2;

/// One obstacle: shape, pose, extents and velocity.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("apf::WireObstacle")]
pub struct WireObstacle {
    pub id: u32,
    /// [`KIND_CIRCLE`], [`KIND_RECT`] or [`KIND_POLYGON`].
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
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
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
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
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
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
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
    pub seed: u64,
    pub count: u32,
    /// Rectangles beyond [`MAP_CAPACITY`]: sensor-sim refuses such a map before publishing.
    pub overflow: u32,
    pub rects: [MapRect; MAP_CAPACITY],
}

/// A velocity command, answering the pose of `answers`.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, ZeroCopySend)]
#[type_name("apf::CommandSample")]
pub struct CommandSample {
    pub answers: u64,
    pub vx: f64,
    pub vy: f64,
    /// [`mode_code`] of the planner's mode.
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
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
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

/// The wire code of a mode.
pub fn mode_code(m: Option<Mode>) -> u32 {
    match m {
        None => 0,
        Some(Mode::Apf) => 1,
        Some(Mode::VirtualTarget) => 2,
        Some(Mode::Direct) => 3,
        Some(Mode::Contour) => 4,
        Some(Mode::Path) => 5,
        Some(Mode::Fusion) => 6,
    }
}

/// The label of a mode code (as in reports and recordings).
pub fn mode_label(code: u32) -> &'static str {
    match code {
        1 => "apf",
        2 => "virtual-target",
        3 => "direct",
        4 => "contour",
        5 => "path",
        6 => "fusion",
        _ => "none",
    }
}

/// A sample that fails validation: which field and why.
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
                w.kind = KIND_CIRCLE;
                (w.cx, w.cy, w.ex) = (center.x, center.y, *radius);
            }
            Shape::Rect {
                center,
                half_extents,
                angle,
            } => {
                w.kind = KIND_RECT;
                (w.cx, w.cy, w.ex, w.ey, w.angle) =
                    (center.x, center.y, half_extents.x, half_extents.y, *angle);
            }
            Shape::Polygon { points } => {
                w.kind = KIND_POLYGON;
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
        let shape = match self.kind {
            KIND_CIRCLE => {
                if self.ex <= 0.0 {
                    return bad("ex", "a circle's radius must be > 0");
                }
                Shape::Circle {
                    center: DVec2::new(self.cx, self.cy),
                    radius: self.ex,
                }
            }
            KIND_RECT => {
                if self.ex <= 0.0 || self.ey <= 0.0 {
                    return bad("ex/ey", "a rect's half extents must be > 0");
                }
                Shape::Rect {
                    center: DVec2::new(self.cx, self.cy),
                    half_extents: DVec2::new(self.ex, self.ey),
                    angle: self.angle,
                }
            }
            KIND_POLYGON => {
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
            k => return bad("kind", &format!("unknown shape kind {k}")),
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
        ]) {
            Ok(())
        } else {
            Err(InvalidSample {
                sample: "pose",
                sequence: self.sequence,
                field: "sim_time/x/y/vx/vy/heading".into(),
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
        let scalars = [self.radius, self.max_speed, self.goal_tolerance, self.dt];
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
        let mut c = CommandSample {
            answers,
            vx: out.velocity.x,
            vy: out.velocity.y,
            mode: mode_code(out.mode),
            give_up: match out.give_up {
                None => 0,
                Some(GiveUp::LocalMinimum(_)) => 1,
                Some(GiveUp::Unreachable(_)) => 2,
            },
            compute_s,
            ..Default::default()
        };
        let mut m = crate::sim::Metrics::new(1.0);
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

/// The iceoryx2 prefix of a run: every file the run's nodes and services create starts with it.
pub fn prefix(run_id: &str) -> String {
    format!("apf_{run_id}_")
}

/// Why the bus could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum ConnectError {
    #[error("run id `{0}`: only letters, digits, `-` and `_`, at most 64 characters")]
    RunId(String),
    #[error("cannot create the iceoryx2 node: {0}")]
    Node(String),
    #[error("cannot open the iceoryx2 service `{service}`: {reason}")]
    Service { service: String, reason: String },
    #[error("cannot create a {port} port on `{service}`: {reason}")]
    Port {
        port: &'static str,
        service: String,
        reason: String,
    },
}

/// A node of one run, on its own prefix.
pub fn node(run_id: &str, name: &str) -> Result<Node<ipc::Service>, ConnectError> {
    if run_id.is_empty()
        || run_id.len() > 64
        || !run_id
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
    {
        return Err(ConnectError::RunId(run_id.to_string()));
    }
    let mut config = Config::default();
    config.global.prefix = FileName::new(prefix(run_id).as_bytes())
        .map_err(|e| ConnectError::RunId(format!("{run_id} ({e:?})")))?;
    let node_name = NodeName::new(name).map_err(|e| ConnectError::Node(format!("{e:?}")))?;
    NodeBuilder::new()
        .name(&node_name)
        .config(&config)
        // Ctrl-C and SIGTERM make `node.wait` and the wait sets return: each process leaves
        // its loop, flushes and drops in order.
        .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
        .create::<ipc::Service>()
        .map_err(|e| ConnectError::Node(format!("{e:?}")))
}

/// Opens (or creates) a publish-subscribe service with the stack's settings.
pub fn pubsub<T: Debug + ZeroCopySend>(
    node: &Node<ipc::Service>,
    name: &str,
) -> Result<PubSubFactory<ipc::Service, T, ()>, ConnectError> {
    let err = |reason: String| ConnectError::Service {
        service: name.to_string(),
        reason,
    };
    let service_name: ServiceName = name.try_into().map_err(|e| err(format!("{e:?}")))?;
    node.service_builder(&service_name)
        .publish_subscribe::<T>()
        .history_size(HISTORY)
        .subscriber_max_buffer_size(buffer_of(name))
        .max_publishers(MAX_PUBLISHERS)
        .max_subscribers(MAX_SUBSCRIBERS)
        .open_or_create()
        .map_err(|e| err(format!("{e:?}")))
}

/// Opens (or creates) the event service beside a publish-subscribe service.
pub fn event(
    node: &Node<ipc::Service>,
    name: &str,
) -> Result<EventFactory<ipc::Service>, ConnectError> {
    let err = |reason: String| ConnectError::Service {
        service: format!("{name} (event)"),
        reason,
    };
    let service_name: ServiceName = name.try_into().map_err(|e| err(format!("{e:?}")))?;
    node.service_builder(&service_name)
        .event()
        .max_notifiers(MAX_PUBLISHERS + 2)
        .max_listeners(MAX_SUBSCRIBERS)
        .open_or_create()
        .map_err(|e| err(format!("{e:?}")))
}

/// A publisher on a service of the stack.
pub fn publisher<T: Debug + ZeroCopySend>(
    node: &Node<ipc::Service>,
    name: &str,
) -> Result<Publisher<ipc::Service, T, ()>, ConnectError> {
    pubsub::<T>(node, name)?
        .publisher_builder()
        .create()
        .map_err(|e| port_error("publisher", name, e))
}

/// A subscriber on a service of the stack (it gets the service's history on connecting).
pub fn subscriber<T: Debug + ZeroCopySend>(
    node: &Node<ipc::Service>,
    name: &str,
) -> Result<Subscriber<ipc::Service, T, ()>, ConnectError> {
    pubsub::<T>(node, name)?
        .subscriber_builder()
        .create()
        .map_err(|e| port_error("subscriber", name, e))
}

/// A notifier on the event service beside a publish-subscribe service.
pub fn notifier(
    node: &Node<ipc::Service>,
    name: &str,
) -> Result<Notifier<ipc::Service>, ConnectError> {
    event(node, name)?
        .notifier_builder()
        .create()
        .map_err(|e| port_error("notifier", name, e))
}

/// A listener on the event service beside a publish-subscribe service.
pub fn listener(
    node: &Node<ipc::Service>,
    name: &str,
) -> Result<Listener<ipc::Service>, ConnectError> {
    event(node, name)?
        .listener_builder()
        .create()
        .map_err(|e| port_error("listener", name, e))
}

fn port_error(port: &'static str, service: &str, e: impl Debug) -> ConnectError {
    ConnectError::Port {
        port,
        service: service.to_string(),
        reason: format!("{e:?}"),
    }
}

/// A process's sign of life for `launch`: `<run dir>/<name>.alive`, rewritten at most once a
/// second from the process's loop, so a hung process (stopped, deadlocked) stops beating.
#[derive(Debug)]
pub struct Heartbeat {
    path: std::path::PathBuf,
    last: Option<std::time::Instant>,
}

impl Heartbeat {
    pub fn new(run_dir: &std::path::Path, name: &str) -> Heartbeat {
        Heartbeat {
            path: run_dir.join(format!("{name}.alive")),
            last: None,
        }
    }

    /// Beats if a second has passed since the last beat (I/O errors are ignored: a missing
    /// heartbeat is what `launch` acts on).
    pub fn beat(&mut self) {
        if self
            .last
            .is_none_or(|t| t.elapsed() >= Duration::from_secs(1))
        {
            let _ = std::fs::write(&self.path, b"alive\n");
            self.last = Some(std::time::Instant::now());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sample_sizes_are_the_documented_ones() {
        // The README's service table and every other-language client depend on these.
        assert_eq!(size_of::<PoseSample>(), 64);
        assert_eq!(size_of::<WireObstacle>(), 328);
        assert_eq!(size_of::<ObstacleSample>(), 24 + 64 * 328);
        assert_eq!(size_of::<CommandSample>(), 56);
        assert_eq!(size_of::<StatusSample>(), 1120);
        assert_eq!(size_of::<MapSample>(), 112 + 4096 * 32);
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
