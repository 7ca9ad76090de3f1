//! The closed loop: the world (true obstacles, moving on their own), the sensor (range limit,
//! seeded noise), the robot (a disc moving at the commanded velocity, at most `max_speed`) and
//! a planner, stepped every `dt` until an outcome. Deterministic given the scenario, the
//! algorithm and the parameters; only `compute_s` depends on the machine.

use std::time::Instant;

use glam::DVec2;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

use crate::global::ReplanReason;
use crate::machine::Planner;
use crate::params::Params;
use crate::step::{Algorithm, Event, GiveUp, Observation, PlannerSetup, StepOutput};
use crate::world::Scenario;
use crate::world::SensedObstacle;
use crate::world::laser::{Laser, LaserSpec, Scan};
use crate::world::{Aabb, DriveLimits, Geom, GridIndex, Shape, Twist, unicycle};

/// Standard gravity (m/s^2), for the energy model.
pub const GRAVITY: f64 = 9.81;
/// Rolling-resistance coefficient of the energy model.
pub const ROLLING_RESISTANCE: f64 = 0.05;

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[repr(u32)]
pub enum Outcome {
    /// The centre came within `goal_tolerance` of the goal.
    Reached = 1,
    /// The robot touched an obstacle or a wall.
    Collision = 2,
    /// Stuck with no escape left.
    LocalMinimum = 3,
    /// `sim.max_time` passed.
    Timeout = 4,
    /// The global search found no way on.
    Unreachable = 5,
    /// The process stack only: stopped by a signal or `--stop-after` before the end.
    Interrupted = 6,
    /// The process stack only: a process failed for good (no command, a crash).
    Failed = 7,
}

crate::wire_codes!(Outcome {
    Reached,
    Collision,
    LocalMinimum,
    Timeout,
    Unreachable,
    Interrupted,
    Failed
});

impl Outcome {
    /// The name used in reports.
    pub fn label(self) -> &'static str {
        match self {
            Outcome::Reached => "reached",
            Outcome::Collision => "collision",
            Outcome::LocalMinimum => "local_minimum",
            Outcome::Timeout => "timeout",
            Outcome::Unreachable => "unreachable",
            Outcome::Interrupted => "interrupted",
            Outcome::Failed => "failed",
        }
    }
}

/// The metrics of one run (the keys of `planner plan --json`, and of a stack run's
/// `report.json` and `summary.json`, which read back into it).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunReport {
    /// The scenario's name.
    pub scenario: String,
    /// The algorithm's name.
    pub algorithm: String,
    /// How the run ended.
    pub outcome: Outcome,
    /// Why the run ended, in words.
    pub reason: String,
    /// Length of the robot's actual trajectory (m).
    pub path_length: f64,
    /// Control steps taken.
    pub iterations: u64,
    /// Simulated time (s).
    pub sim_time: f64,
    /// Energy of the documented model (J): rolling resistance plus acceleration work.
    pub energy_j: f64,
    /// Smallest clearance between the robot's disc and any obstacle or wall (m).
    pub min_clearance: f64,
    /// Wall-clock time spent in the planner (s).
    pub compute_s: f64,
    /// The longest single control step of the planner (s, wall clock).
    pub max_step_s: f64,
    /// Wall-clock time of the control steps that replanned (s; the steps counted by
    /// `replans`, the first plan not included).
    pub replan_s: f64,
    /// The longest of those steps (s, wall clock; 0 without replans).
    pub max_replan_step_s: f64,
    /// Local-minimum detections.
    pub local_minima: u32,
    /// Global replans (A*-based planners; 0 for purely local ones).
    pub replans: u32,
    /// Mode changes.
    pub mode_switches: u32,
    /// Virtual targets placed.
    pub virtual_targets: u32,
    /// Final distance from the robot's centre to the goal (m).
    pub final_distance: f64,
    /// Where the robot's centre ended (after a collision: where its disc first touched).
    pub final_position: DVec2,
    /// The sensor noise seed.
    pub seed: u64,
}

/// The header of a trajectory file (`planner plan --trajectory`, a stack run's
/// `trajectory.csv`): one row a step, the pose before the step and its command (`vx`, `vy` the
/// world-frame velocity; `heading`, `v`, `omega` the robot's heading and its forward speed and
/// turn rate, `omega` 0 for a holonomic robot), and a last row `end` where the robot ended.
pub const TRAJECTORY_HEADER: &str = "step,time,x,y,vx,vy,mode,heading,v,omega\n";

/// One row of a trajectory file: the pose at `x`, `heading` before the step, the world-frame
/// `velocity` commanded, the mode's label, and the twist (for a holonomic robot: its speed,
/// turning 0).
pub fn trajectory_row(
    step: u64,
    time: f64,
    x: DVec2,
    velocity: DVec2,
    mode: &str,
    heading: f64,
    twist: Option<Twist>,
) -> String {
    let t = twist.unwrap_or(Twist {
        v: velocity.length(),
        omega: 0.0,
    });
    format!(
        "{step},{time},{},{},{},{},{mode},{heading},{},{}\n",
        x.x, x.y, velocity.x, velocity.y, t.v, t.omega
    )
}

/// The last row of a trajectory file: where the robot ended, at rest.
pub fn trajectory_end(step: u64, time: f64, x: DVec2, heading: f64) -> String {
    format!("{step},{time},{},{},0,0,end,{heading},0,0\n", x.x, x.y)
}

/// One step of a run, as an observer (a recorder, a test) sees it.
#[derive(Debug)]
pub struct StepRecord<'a> {
    /// The control step.
    pub step: u64,
    /// The simulated time (s).
    pub time: f64,
    /// Position before the step's motion.
    pub position: DVec2,
    /// Heading before the step's motion (rad).
    pub heading: f64,
    /// Every obstacle where it truly is.
    pub obstacles_true: &'a [SensedObstacle],
    /// What the planner knew of: the shape sensor's report (after range, occlusion and
    /// noise), or with a laser what its perception made of the scan (marked cells, movers).
    pub sensed: &'a [SensedObstacle],
    /// With a laser, the scan of the step.
    pub scan: Option<Scan<'a>>,
    /// With a laser, the planner's perception after the scan (its layer, its tracks).
    pub perception: Option<&'a crate::global::Perception>,
    /// What the planner computed.
    pub output: &'a StepOutput,
}

/// The true world of a scenario: the static map and the obstacles' motion.
#[derive(Debug)]
pub struct World<'a> {
    /// The scenario.
    pub scenario: &'a Scenario,
    statics: Vec<Geom>,
    index: GridIndex,
    /// Each `[[obstacle]]`'s parry shape at t = 0, built once and moved by translation.
    obstacles_t0: Vec<Option<Geom>>,
}

/// The `[[obstacle]]` entries at one instant: as reported shapes and as parry shapes.
#[derive(Debug, Clone, Default)]
pub struct Truth {
    /// Each obstacle where it is now.
    pub obstacles: Vec<SensedObstacle>,
    geoms: Vec<Option<Geom>>,
}

impl<'a> World<'a> {
    /// The world of a scenario.
    pub fn new(scenario: &'a Scenario) -> World<'a> {
        let statics: Vec<Geom> = scenario
            .true_static_map()
            .iter()
            .filter_map(Geom::new)
            .collect();
        let index = GridIndex::new(statics.iter().map(Geom::aabb).collect(), 2.0);
        let obstacles_t0 = scenario
            .obstacles
            .iter()
            .map(|o| Geom::new(&o.shape))
            .collect();
        World {
            scenario,
            statics,
            index,
            obstacles_t0,
        }
    }

    /// Every `[[obstacle]]` at time `t`, with its velocity.
    pub fn obstacles_at(&self, t: f64, out: &mut Truth) {
        out.obstacles.clear();
        out.geoms.clear();
        let b = &self.scenario.bounds;
        for (i, (o, g)) in self
            .scenario
            .obstacles
            .iter()
            .zip(&self.obstacles_t0)
            .enumerate()
        {
            let (d, v) = o.motion_at(t, b);
            out.obstacles.push(SensedObstacle {
                id: i as u32,
                shape: o.shape.translated(d),
                velocity: v,
            });
            out.geoms.push(g.as_ref().map(|g| g.translated(d)));
        }
    }

    /// The clearance of the robot's disc over a whole step from `a` to `b`, while the
    /// obstacles move from `before` to `after` (each along its own straight motion in the
    /// step): the least distance from the swept disc to any obstacle (checked as the disc
    /// swept along the motion relative to each obstacle, exactly, with parry capsules) and to
    /// the walls (the world is convex: its ends suffice). 0 means the disc touched or
    /// overlapped something; then the second value is the share of the step at the first
    /// contact.
    pub fn sweep(&self, a: DVec2, b: DVec2, before: &Truth, after: &Truth) -> (f64, Option<f64>) {
        let r = self.scenario.robot.radius;
        let walls = self
            .scenario
            .bounds
            .separation(a)
            .distance
            .min(self.scenario.bounds.separation(b).distance)
            - r;
        let mut best = walls.max(0.0);
        let mut first: Option<f64> = (walls <= 0.0).then(|| {
            // The first point of the segment where the disc meets a wall.
            bisect(|s| self.scenario.bounds.separation(a.lerp(b, s)).distance - r <= 0.0)
        });
        let contact = |best: &mut f64, first: &mut Option<f64>, g: &Geom, to: DVec2| {
            let d = g.sweep_distance(a, to, r);
            *best = best.min(d);
            if d <= 0.0 {
                let s = bisect(|s| g.sweep_distance(a, a.lerp(to, s), r) <= 0.0);
                *first = Some(first.map_or(s, |f: f64| f.min(s)));
            }
        };
        // Static obstacles near the step (their clearance beyond `best` does not matter).
        let q = Aabb::around(&[a, b]).inflated(best + r);
        self.index.for_each_overlapping(&q, |i| {
            contact(&mut best, &mut first, &self.statics[i], b);
        });
        for ((o0, g0), o1) in before
            .obstacles
            .iter()
            .zip(&before.geoms)
            .zip(&after.obstacles)
        {
            let Some(g0) = g0 else { continue };
            // In the obstacle's frame at the step's start, the robot moves from a to b - d.
            let moved = o1.shape.center() - o0.shape.center();
            let rel = b - moved;
            if g0.aabb().distance_to(a).min(g0.aabb().distance_to(rel)) - r
                > (rel - a).length() + best
            {
                continue;
            }
            contact(&mut best, &mut first, g0, rel);
        }
        (best, first)
    }

    /// The robot's shape in the world at position `x` and heading `theta`: its footprint
    /// polygon, or its disc.
    fn robot_shape(&self, x: DVec2, theta: f64) -> Shape {
        let robot = &self.scenario.robot;
        robot.footprint_at(x, theta).unwrap_or(Shape::Circle {
            center: x,
            radius: robot.radius,
        })
    }

    /// The clearance of the robot's shape (its footprint, or its disc) at position `x` and
    /// heading `theta`, with the obstacles of `truth` moved by `moved[i] * s`: the least
    /// distance to the walls, the static map and the obstacles (0 when touching or
    /// overlapping).
    fn shape_clearance(&self, x: DVec2, theta: f64, truth: &Truth, moved: &[DVec2], s: f64) -> f64 {
        let shape = self.robot_shape(x, theta);
        let walls = match &shape {
            // The world is a convex box and the footprint convex: a vertex is nearest a wall.
            Shape::Polygon { points } => points
                .iter()
                .map(|p| self.scenario.bounds.separation(*p).distance)
                .fold(f64::INFINITY, f64::min),
            _ => self.scenario.bounds.separation(x).distance - self.scenario.robot.radius,
        };
        let mut best = walls.max(0.0);
        let Some(robot) = Geom::new(&shape) else {
            return 0.0;
        };
        let q = robot.aabb().inflated(best);
        self.index.for_each_overlapping(&q, |i| {
            best = best.min(robot.gap(&self.statics[i]));
        });
        for (g, d) in truth.geoms.iter().zip(moved) {
            let Some(g) = g else { continue };
            let g = g.translated(*d * s);
            if g.aabb().overlaps(&robot.aabb().inflated(best)) {
                best = best.min(robot.gap(&g));
            }
        }
        best
    }

    /// The clearance of a differential robot's shape over a whole step from position `x` and
    /// heading `theta`, driving `twist` for `dt` (an exact arc, the shape turning along it),
    /// while the obstacles move from `before` to `after`: the least distance found, and the
    /// share of the step at the first contact, if any. Conservative advancement: no point of
    /// the shape moves faster than `|v| + |omega| radius` and no obstacle faster than its
    /// displacement over the step, so advancing by the clearance over their sum never passes
    /// a contact; a clearance below a micrometre is the contact, refined by bisection.
    pub fn sweep_arc(
        &self,
        x: DVec2,
        theta: f64,
        twist: Twist,
        dt: f64,
        before: &Truth,
        after: &Truth,
    ) -> (f64, Option<f64>) {
        let moved: Vec<DVec2> = before
            .obstacles
            .iter()
            .zip(&after.obstacles)
            .map(|(o0, o1)| o1.shape.center() - o0.shape.center())
            .collect();
        let fastest_obstacle = moved.iter().map(|d| d.length()).fold(0.0, f64::max);
        let rate = (twist.v.abs() + twist.omega.abs() * self.scenario.robot.radius) * dt
            + fastest_obstacle;
        let at = |s: f64| {
            let (p, h) = unicycle::arc(x, theta, twist, s * dt);
            self.shape_clearance(p, h, before, &moved, s)
        };
        const CONTACT: f64 = 1e-6;
        let mut s = 0.0;
        let mut least = f64::INFINITY;
        for _ in 0..100_000 {
            let d = at(s);
            least = least.min(d);
            if d <= CONTACT {
                // The first contact lies between the last clear share and this one.
                let first = if s == 0.0 {
                    0.0
                } else {
                    let (mut lo, mut hi) = ((s - d / rate.max(1e-12)).max(0.0), s);
                    for _ in 0..40 {
                        let mid = 0.5 * (lo + hi);
                        if at(mid) <= CONTACT {
                            hi = mid;
                        } else {
                            lo = mid;
                        }
                    }
                    hi
                };
                return (0.0, Some(first));
            }
            if s >= 1.0 || rate <= 0.0 {
                return (least, None);
            }
            s = (s + d / rate).min(1.0);
        }
        // Grazing for 100 000 advances: counted as a contact where it stands.
        (0.0, Some(s))
    }

    /// The clearance between the robot's disc at `x` and everything (negative: overlap).
    pub fn clearance(&self, x: DVec2, truth: &Truth) -> f64 {
        let r = self.scenario.robot.radius;
        let mut best = self.scenario.bounds.separation(x).distance - r;
        let q = Aabb { min: x, max: x }.inflated(best.max(0.0) + r);
        self.index.for_each_overlapping(&q, |i| {
            best = best.min(self.statics[i].separation(x).distance - r);
        });
        for g in truth.geoms.iter().flatten() {
            if g.aabb().distance_to(x) - r < best {
                best = best.min(g.separation(x).distance - r);
            }
        }
        best
    }
}

/// The smallest share `s` of a step in [0, 1] with `hit(s)`, for a `hit` that stays true
/// once true (the swept disc only grows with `s`); 1 when only the end hits.
fn bisect(hit: impl Fn(f64) -> bool) -> f64 {
    let (mut lo, mut hi) = (0.0, 1.0);
    if hit(0.0) {
        return 0.0;
    }
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if hit(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

/// The sensor: what the planner is told of the obstacles.
#[derive(Debug)]
pub struct Sensor {
    range: Option<f64>,
    noise: Option<Normal<f64>>,
    rng: ChaCha8Rng,
    occlusion: Option<Occlusion>,
}

/// Beams of the line-of-sight test (`[sensor] occlusion`): a 360 degree scan at 0.25 degrees.
pub const OCCLUSION_BEAMS: usize = 1440;

/// The line-of-sight test: a scan of [`OCCLUSION_BEAMS`] beams from the robot's centre; an
/// obstacle is seen when it is the first thing some beam hits.
#[derive(Debug, Clone)]
struct Occlusion {
    depth: Vec<f64>,
    owner: Vec<usize>,
    seen: Vec<bool>,
    /// The obstacles within range this step (indices into the truth), reused.
    candidates: Vec<usize>,
}

impl Occlusion {
    fn new() -> Occlusion {
        Occlusion {
            depth: vec![f64::INFINITY; OCCLUSION_BEAMS],
            owner: vec![usize::MAX; OCCLUSION_BEAMS],
            seen: Vec::new(),
            candidates: Vec::new(),
        }
    }

    /// Marks in `seen` (indexed like the truth's obstacles) which of the `candidates` some
    /// beam hits first.
    fn scan(&mut self, x: DVec2, truth: &Truth) {
        use std::f64::consts::TAU;
        self.depth.fill(f64::INFINITY);
        self.owner.fill(usize::MAX);
        self.seen.clear();
        self.seen.resize(truth.obstacles.len(), false);
        let width = TAU / OCCLUSION_BEAMS as f64;
        for &i in &self.candidates {
            let (shape, Some(g)) = (&truth.obstacles[i].shape, &truth.geoms[i]) else {
                continue;
            };
            let c = shape.center();
            let to = c - x;
            let d = to.length();
            // The obstacle's angular extent seen from x (convex shapes, x outside).
            let (lo, hi) = match shape {
                Shape::Circle { radius, .. } if d > *radius => {
                    let half = (radius / d).asin();
                    (to.to_angle() - half, to.to_angle() + half)
                }
                Shape::Circle { .. } => {
                    self.seen[i] = true;
                    continue;
                }
                _ => {
                    if g.separation(x).distance <= 0.0 {
                        self.seen[i] = true;
                        continue;
                    }
                    let axis = to.normalize_or(DVec2::X);
                    let (mut lo, mut hi) = (0.0f64, 0.0f64);
                    for p in shape.outline(8) {
                        let a = axis.angle_to(p - x);
                        lo = lo.min(a);
                        hi = hi.max(a);
                    }
                    (to.to_angle() + lo, to.to_angle() + hi)
                }
            };
            let first = (lo / width).floor() as i64;
            let last = ((hi / width).ceil() as i64).max(first);
            let max = d + shape.aabb().half_extents().length() + 1.0;
            for k in first..=last {
                let beam = k.rem_euclid(OCCLUSION_BEAMS as i64) as usize;
                let angle = (k as f64 + 0.5) * width;
                let Some(t) = g.ray_hit(x, DVec2::from_angle(angle), max) else {
                    continue;
                };
                if t < self.depth[beam] {
                    self.depth[beam] = t;
                    self.owner[beam] = i;
                }
            }
            // Narrower than a beam: its centre line is a beam of its own.
            if let Some(t) = g.ray_hit(x, to.normalize_or(DVec2::X), max) {
                let beam = ((to.to_angle() / width).floor() as i64)
                    .rem_euclid(OCCLUSION_BEAMS as i64) as usize;
                if t < self.depth[beam] && self.owner[beam] == usize::MAX {
                    self.depth[beam] = t;
                    self.owner[beam] = i;
                }
            }
        }
        for &o in &self.owner {
            if o != usize::MAX {
                self.seen[o] = true;
            }
        }
    }
}

impl Sensor {
    /// The sensor of a scenario (its `[sensor]` table).
    pub fn new(scenario: &Scenario) -> Sensor {
        let s = &scenario.sensor;
        Sensor {
            range: s.range,
            noise: (s.noise_std > 0.0)
                .then(|| Normal::new(0.0, s.noise_std))
                .and_then(Result::ok),
            rng: ChaCha8Rng::seed_from_u64(s.seed),
            occlusion: s.occlusion.then(Occlusion::new),
        }
    }

    /// Reports the obstacles within range of the robot's disc at `x`, with noise on positions.
    pub fn sense(&mut self, x: DVec2, radius: f64, truth: &Truth, out: &mut Vec<SensedObstacle>) {
        out.clear();
        let visible: Option<&[bool]> = match self.occlusion.as_mut() {
            None => None,
            Some(occ) => {
                let range = self.range;
                occ.candidates.clear();
                occ.candidates
                    .extend(truth.geoms.iter().enumerate().filter_map(|(i, g)| {
                        let g = g.as_ref()?;
                        range
                            .is_none_or(|r| {
                                g.aabb().distance_to(x) - radius <= r
                                    && g.separation(x).distance - radius <= r
                            })
                            .then_some(i)
                    }));
                occ.scan(x, truth);
                Some(&occ.seen)
            }
        };
        for (i, (o, g)) in truth.obstacles.iter().zip(&truth.geoms).enumerate() {
            if visible.is_some_and(|v| !v[i]) {
                continue;
            }
            if let Some(range) = self.range {
                let Some(g) = g else {
                    continue;
                };
                if g.aabb().distance_to(x) - radius > range
                    || g.separation(x).distance - radius > range
                {
                    continue;
                }
            }
            let shape = match &self.noise {
                Some(n) => {
                    let d = DVec2::new(n.sample(&mut self.rng), n.sample(&mut self.rng));
                    o.shape.translated(d)
                }
                None => o.shape.clone(),
            };
            out.push(SensedObstacle {
                id: o.id,
                shape,
                velocity: o.velocity,
            });
        }
    }
}

/// A `kind = "laser"` sensor on the true world: the scanner, its noise and the scan of this
/// step (buffers made once; a scan allocates nothing).
#[derive(Debug)]
struct LaserRig {
    laser: Laser,
    rng: ChaCha8Rng,
    ranges: Vec<f32>,
    /// Which `[[obstacle]]`s move (the others are in the laser's static index).
    moving: Vec<bool>,
}

impl LaserRig {
    fn new(scenario: &Scenario, spec: LaserSpec) -> LaserRig {
        let mut statics: Vec<Geom> = scenario
            .true_static_map()
            .iter()
            .filter_map(Geom::new)
            .collect();
        statics.extend(
            scenario
                .obstacles
                .iter()
                .filter(|o| !o.is_moving())
                .filter_map(|o| Geom::new(&o.shape)),
        );
        LaserRig {
            laser: Laser::new(spec, scenario.bounds, statics),
            rng: ChaCha8Rng::seed_from_u64(scenario.sensor.seed),
            ranges: vec![spec.range_max as f32; spec.beams],
            moving: scenario.obstacles.iter().map(|o| o.is_moving()).collect(),
        }
    }

    /// This step's scan from the robot at `x` facing `heading`, the movers where `truth`
    /// has them.
    fn scan(&mut self, x: DVec2, heading: f64, truth: &Truth) {
        let movers = truth
            .geoms
            .iter()
            .zip(&self.moving)
            .filter_map(|(g, m)| g.as_ref().filter(|_| *m));
        self.laser
            .scan(x, heading, movers, &mut self.rng, &mut self.ranges);
    }
}

/// The scenario's map cell in micrometres as the bus carries it (0: no grid map), so that
/// `planner plan` and the process stack plan on the same cells, bit for bit.
pub fn map_cell_um(scenario: &Scenario) -> u32 {
    scenario.grid.as_ref().map_or(0, |g| {
        (g.cell_size * 1e6).round().clamp(1.0, f64::from(u32::MAX)) as u32
    })
}

/// The planner set-up of a scenario.
pub fn planner_setup(scenario: &Scenario, params: &Params) -> PlannerSetup {
    PlannerSetup {
        bounds: scenario.bounds,
        static_map: scenario.static_map(),
        map_cell: (map_cell_um(scenario) > 0).then(|| f64::from(map_cell_um(scenario)) / 1e6),
        goal: scenario.robot.goal,
        radius: scenario.robot.radius,
        footprint: scenario.robot.footprint.clone(),
        max_speed: scenario.robot.max_speed,
        goal_tolerance: scenario.robot.goal_tolerance,
        dt: scenario.sim.dt,
        drive: scenario.robot.limits,
        params: *params,
    }
}

/// Accumulates the metrics of a run; shared by the in-process loop and the process stack.
#[derive(Debug, Clone)]
pub struct Metrics {
    /// Length of the trajectory (m).
    pub path_length: f64,
    /// Energy of the documented model (J).
    pub energy_j: f64,
    /// Least clearance so far (m).
    pub min_clearance: f64,
    /// Wall-clock time in the planner (s).
    pub compute_s: f64,
    /// The longest control step (s).
    pub max_step_s: f64,
    /// Wall-clock time of the steps that replanned (s).
    pub replan_s: f64,
    /// The longest of those (s).
    pub max_replan_step_s: f64,
    /// Local-minimum detections.
    pub local_minima: u32,
    /// Mode changes.
    pub mode_switches: u32,
    /// Virtual targets placed.
    pub virtual_targets: u32,
    /// Replans.
    pub replans: u32,
    last_velocity: DVec2,
    mass: f64,
}

impl Metrics {
    /// Empty metrics for a robot of `mass` kg.
    pub fn new(mass: f64) -> Metrics {
        Metrics {
            path_length: 0.0,
            energy_j: 0.0,
            min_clearance: f64::INFINITY,
            compute_s: 0.0,
            max_step_s: 0.0,
            replan_s: 0.0,
            max_replan_step_s: 0.0,
            local_minima: 0,
            mode_switches: 0,
            virtual_targets: 0,
            replans: 0,
            last_velocity: DVec2::ZERO,
            mass,
        }
    }

    /// Counts a planner step's events.
    pub fn count_events(&mut self, events: &[Event]) {
        for e in events {
            match e {
                Event::LocalMinimum { .. } => self.local_minima += 1,
                Event::ModeChanged { .. } => self.mode_switches += 1,
                Event::VirtualTargetPlaced { .. } => self.virtual_targets += 1,
                Event::VirtualTargetReleased { .. }
                | Event::ReplanFailed { .. }
                | Event::BackedOff { .. }
                | Event::Manoeuvre { .. } => {}
                Event::Replanned { reason, .. } => {
                    if *reason != ReplanReason::Start {
                        self.replans += 1;
                    }
                }
            }
        }
    }

    /// Adds one motion step: the distance moved at velocity `v`. Energy: rolling resistance
    /// `c_rr m g |dx|` plus the kinetic energy gained, `max(0, m/2 (|v|^2 - |v_prev|^2))`
    /// (braking is not recovered).
    pub fn add_motion(&mut self, dx: DVec2, v: DVec2) {
        let d = dx.length();
        self.path_length += d;
        let gained = 0.5 * self.mass * (v.length_squared() - self.last_velocity.length_squared());
        self.energy_j += ROLLING_RESISTANCE * self.mass * GRAVITY * d + gained.max(0.0);
        self.last_velocity = v;
    }
}

/// What the robot is told to do for one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command {
    /// A holonomic robot: a velocity in the world frame (m/s), capped at `max_speed`.
    Velocity(DVec2),
    /// A differential robot: a forward speed and a turn rate, within its limits.
    Twist(Twist),
}

impl Command {
    /// The command a planner's step gives: its twist for a differential robot, else its
    /// velocity.
    pub fn of(out: &StepOutput) -> Command {
        match out.twist {
            Some(t) => Command::Twist(t),
            None => Command::Velocity(out.velocity),
        }
    }
}

/// The closed loop of one run without its planner: the true world, the sensor, the robot's
/// kinematics, the outcome checks and the metrics. `run` drives it with an in-process planner;
/// `sensor-sim` drives it with commands from the bus, so both give the same trajectory.
#[derive(Debug)]
pub struct ClosedLoop<'a> {
    /// The scenario.
    pub scenario: &'a Scenario,
    world: World<'a>,
    sensor: Sensor,
    /// The robot's position and velocity.
    pub x: DVec2,
    /// The commanded velocity of the last step (m/s; for a differential robot, its forward
    /// speed along its heading at the end of the step).
    pub v: DVec2,
    /// The robot's heading (rad): a differential robot's own; a holonomic one's direction of
    /// travel (kept while it stands still).
    pub heading: f64,
    /// A differential robot's twist over the last step (zero for a holonomic robot).
    pub twist: Twist,
    /// Steps taken.
    pub step: u64,
    max_steps: u64,
    truth: Truth,
    /// The obstacles at the end of the step being finished (swapped into `truth`).
    next: Truth,
    /// What the shape sensor reports this step (after [`ClosedLoop::begin`]; empty with a
    /// laser).
    pub sensed: Vec<SensedObstacle>,
    laser: Option<LaserRig>,
    /// The metrics so far.
    pub metrics: Metrics,
}

impl<'a> ClosedLoop<'a> {
    /// The loop at t = 0, the robot at its start.
    pub fn new(scenario: &'a Scenario) -> ClosedLoop<'a> {
        let world = World::new(scenario);
        let mut truth = Truth::default();
        world.obstacles_at(0.0, &mut truth);
        let mut metrics = Metrics::new(scenario.robot.mass);
        metrics.min_clearance = world.clearance(scenario.robot.start, &truth);
        ClosedLoop {
            sensor: Sensor::new(scenario),
            world,
            x: scenario.robot.start,
            v: DVec2::ZERO,
            heading: scenario.robot.heading,
            twist: Twist::default(),
            step: 0,
            max_steps: (scenario.sim.max_time / scenario.sim.dt).ceil() as u64,
            truth,
            next: Truth::default(),
            sensed: Vec::new(),
            laser: scenario
                .sensor
                .laser
                .map(|spec| LaserRig::new(scenario, spec)),
            metrics,
            scenario,
        }
    }

    /// The time of the current step.
    pub fn time(&self) -> f64 {
        self.step as f64 * self.scenario.sim.dt
    }

    /// The true obstacles at the current step (after [`ClosedLoop::begin`]).
    pub fn obstacles_true(&self) -> &[SensedObstacle] {
        &self.truth.obstacles
    }

    /// Starts a step: the outcome if the run is over (reached, timeout); otherwise moves the
    /// obstacles to now and senses them into `sensed`.
    pub fn begin(&mut self) -> Option<(Outcome, String)> {
        let robot = &self.scenario.robot;
        if (self.x - robot.goal).length() <= robot.goal_tolerance {
            return Some((
                Outcome::Reached,
                "within goal_tolerance of the goal".to_string(),
            ));
        }
        if self.step >= self.max_steps {
            return Some((
                Outcome::Timeout,
                format!("max_time {} s passed", self.scenario.sim.max_time),
            ));
        }
        self.world.obstacles_at(self.time(), &mut self.truth);
        match self.laser.as_mut() {
            Some(rig) => rig.scan(self.x, self.heading, &self.truth),
            None => self
                .sensor
                .sense(self.x, robot.radius, &self.truth, &mut self.sensed),
        }
        None
    }

    /// With a laser, this step's scan (after [`ClosedLoop::begin`]).
    pub fn scan(&self) -> Option<Scan<'_>> {
        let rig = self.laser.as_ref()?;
        Some(Scan::of(
            rig.laser.spec(),
            self.time(),
            self.x,
            self.heading,
            &rig.ranges,
        ))
    }

    /// Ends a step with the planner's command: the outcome if the planner gave up or the
    /// robot collided; otherwise the robot has moved.
    pub fn finish(
        &mut self,
        command: Command,
        give_up: Option<&GiveUp>,
    ) -> Option<(Outcome, String)> {
        let robot = &self.scenario.robot;
        let dt = self.scenario.sim.dt;
        self.step += 1;
        if let Some(g) = give_up {
            return Some(match g {
                GiveUp::LocalMinimum(r) => (Outcome::LocalMinimum, r.clone()),
                GiveUp::Unreachable(r) => (Outcome::Unreachable, r.clone()),
            });
        }
        let velocity = match (command, robot.limits) {
            (Command::Velocity(v), None) => v,
            (Command::Twist(t), Some(limits)) => return self.finish_differential(limits, t),
            (Command::Velocity(_), Some(_)) => {
                return Some((
                    Outcome::Failed,
                    "a velocity command for a differential robot (it takes a forward speed and a turn rate)".into(),
                ));
            }
            (Command::Twist(_), None) => {
                return Some((
                    Outcome::Failed,
                    "a twist command for a holonomic robot (it takes a velocity)".into(),
                ));
            }
        };
        self.v = velocity.clamp_length_max(robot.max_speed);
        if self.v.length_squared() > 0.0 {
            self.heading = self.v.to_angle();
        }
        let dx = self.v * dt;
        let a = self.x;
        self.world
            .obstacles_at(self.step as f64 * dt, &mut self.next);
        // The whole step is checked, not only where it ends: a fast robot cannot jump through
        // a thin wall, nor graze an obstacle between two steps unseen.
        let (swept, contact) = self.world.sweep(a, a + dx, &self.truth, &self.next);
        std::mem::swap(&mut self.truth, &mut self.next);
        let Some(s) = contact else {
            self.x = a + dx;
            self.metrics.add_motion(dx, self.v);
            self.metrics.min_clearance = self.metrics.min_clearance.min(swept);
            return None;
        };
        // The robot stops where its disc first touched; the report says how deep the
        // commanded step would have gone.
        let end = self.world.clearance(a + dx, &self.truth);
        self.x = a + dx * s;
        self.metrics.add_motion(dx * s, self.v);
        self.metrics.min_clearance = self.metrics.min_clearance.min(end.min(0.0));
        Some((
            Outcome::Collision,
            format!(
                "the robot's disc touches an obstacle at ({:.3}, {:.3}), {:.0} % into step {}; the step would overlap it by {:.3} m",
                self.x.x,
                self.x.y,
                100.0 * s,
                self.step - 1,
                (-end).max(0.0)
            ),
        ))
    }

    /// A differential robot's step: the twist `command` asks for, within the robot's window,
    /// driven as an exact arc; the footprint (or disc) swept along it, turning, against
    /// everything.
    fn finish_differential(
        &mut self,
        limits: DriveLimits,
        command: Twist,
    ) -> Option<(Outcome, String)> {
        let dt = self.scenario.sim.dt;
        let twist = limits.window(self.twist, command, dt);
        self.world
            .obstacles_at(self.step as f64 * dt, &mut self.next);
        let (swept, contact) =
            self.world
                .sweep_arc(self.x, self.heading, twist, dt, &self.truth, &self.next);
        std::mem::swap(&mut self.truth, &mut self.next);
        let share = contact.unwrap_or(1.0);
        let (end, heading) = unicycle::arc(self.x, self.heading, twist, share * dt);
        let travelled = twist.v.abs() * dt * share;
        self.x = end;
        self.heading = heading;
        self.twist = twist;
        self.v = DVec2::from_angle(heading) * twist.v;
        self.metrics.add_motion(DVec2::new(travelled, 0.0), self.v);
        if contact.is_none() {
            self.metrics.min_clearance = self.metrics.min_clearance.min(swept);
            return None;
        }
        self.metrics.min_clearance = self.metrics.min_clearance.min(0.0);
        Some((
            Outcome::Collision,
            format!(
                "the robot's {} touches an obstacle at ({:.3}, {:.3}), heading {:.3} rad, {:.0} % into step {}",
                if self.scenario.robot.footprint.is_some() {
                    "footprint"
                } else {
                    "disc"
                },
                self.x.x,
                self.x.y,
                self.heading,
                100.0 * share,
                self.step - 1
            ),
        ))
    }

    /// The report of the run, ended with `outcome`.
    pub fn report(&self, algorithm: &str, outcome: Outcome, reason: String) -> RunReport {
        let m = &self.metrics;
        RunReport {
            scenario: self.scenario.name.clone(),
            algorithm: algorithm.to_string(),
            outcome,
            reason,
            path_length: m.path_length,
            iterations: self.step,
            sim_time: self.time(),
            energy_j: m.energy_j,
            min_clearance: m.min_clearance,
            compute_s: m.compute_s,
            max_step_s: m.max_step_s,
            replan_s: m.replan_s,
            max_replan_step_s: m.max_replan_step_s,
            local_minima: m.local_minima,
            replans: m.replans,
            mode_switches: m.mode_switches,
            virtual_targets: m.virtual_targets,
            final_distance: (self.x - self.scenario.robot.goal).length(),
            final_position: self.x,
            seed: self.scenario.sensor.seed,
        }
    }
}

/// Runs a scenario in-process with `algorithm`, calling `observe` after every step.
pub fn run(
    scenario: &Scenario,
    algorithm: Algorithm,
    params: &Params,
    observe: impl FnMut(&StepRecord),
) -> RunReport {
    run_to_end(scenario, algorithm, params, observe).0
}

/// [`run`], with the heading the robot ended with (rad; the report has where it ended).
pub fn run_to_end(
    scenario: &Scenario,
    algorithm: Algorithm,
    params: &Params,
    mut observe: impl FnMut(&StepRecord),
) -> (RunReport, f64) {
    let mut planner = Planner::new(algorithm, planner_setup(scenario, params));
    let mut out = StepOutput::default();
    let mut cl = ClosedLoop::new(scenario);
    let (outcome, reason) = loop {
        if let Some(end) = cl.begin() {
            break end;
        }
        let obs = Observation {
            step: cl.step,
            time: cl.time(),
            position: cl.x,
            velocity: cl.v,
            heading: cl.heading,
            twist: cl.twist,
            obstacles: &cl.sensed,
            scan: cl.scan(),
        };
        let started = Instant::now();
        planner.step_into(&obs, &mut out);
        let took = started.elapsed().as_secs_f64();
        cl.metrics.compute_s += took;
        cl.metrics.max_step_s = cl.metrics.max_step_s.max(took);
        let replans = cl.metrics.replans;
        cl.metrics.count_events(&out.events);
        if cl.metrics.replans > replans {
            cl.metrics.replan_s += took;
            cl.metrics.max_replan_step_s = cl.metrics.max_replan_step_s.max(took);
        }
        observe(&StepRecord {
            step: cl.step,
            time: cl.time(),
            position: cl.x,
            heading: cl.heading,
            obstacles_true: cl.obstacles_true(),
            sensed: if cl.scan().is_some() {
                planner.perceived()
            } else {
                &cl.sensed
            },
            scan: cl.scan(),
            perception: planner.perception(),
            output: &out,
        });
        if let Some(end) = cl.finish(Command::of(&out), out.give_up.as_ref()) {
            break end;
        }
    };
    (cl.report(algorithm.name(), outcome, reason), cl.heading)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    fn scenario(text: &str) -> Scenario {
        Scenario::parse(text, Path::new("t.toml")).expect("a valid scenario")
    }

    const OCCLUDED: &str = r#"
name = "occlusion"
[world]
min = [0.0, 0.0]
max = [20.0, 10.0]
[robot]
start = [1.0, 5.0]
goal = [19.0, 5.0]
radius = 0.2
[sensor]
range = 8.0
occlusion = OCC
[[obstacle]]
shape = "circle"
center = [3.0, 5.0]
radius = 0.5
[[obstacle]]
shape = "circle"
center = [6.0, 5.0]
radius = 0.3
[[obstacle]]
shape = "rect"
center = [4.0, 8.0]
half_extents = [0.3, 0.3]
angle_deg = 20.0
"#;

    fn sensed_ids(occlusion: bool) -> Vec<u32> {
        let s = scenario(&OCCLUDED.replace("OCC", &occlusion.to_string()));
        let mut cl = ClosedLoop::new(&s);
        assert!(cl.begin().is_none());
        cl.sensed.iter().map(|o| o.id).collect()
    }

    #[test]
    fn occlusion_hides_what_is_behind_a_cylinder() {
        assert_eq!(sensed_ids(false), vec![0, 1, 2]);
        // The disc at (6, 5) is behind the larger one at (3, 5), seen from (1, 5).
        assert_eq!(sensed_ids(true), vec![0, 2]);
    }

    /// A robot driven straight along +x at `speed` through `obstacle` (TOML), `steps` times.
    fn drive(obstacle: &str, speed: f64, steps: usize) -> (Option<(Outcome, String)>, DVec2) {
        let text = format!(
            "name = \"fast\"\n[world]\nmin = [0.0, 0.0]\nmax = [20.0, 10.0]\n[robot]\nstart = [1.0, 5.0]\ngoal = [19.0, 5.0]\nradius = 0.1\nmax_speed = {speed}\n[sim]\ndt = 0.1\n{obstacle}"
        );
        let s = scenario(&text);
        let mut cl = ClosedLoop::new(&s);
        for _ in 0..steps {
            if let Some(end) = cl.begin() {
                return (Some(end), cl.x);
            }
            if let Some(end) = cl.finish(Command::Velocity(DVec2::new(speed, 0.0)), None) {
                return (Some(end), cl.x);
            }
        }
        (None, cl.x)
    }

    /// The Jackal's footprint on a differential robot at (10, 10) heading +x, with `extra`.
    fn jackal(extra: &str) -> Scenario {
        scenario(&format!(
            "name = \"jackal\"\n[world]\nmin = [0.0, 0.0]\nmax = [20.0, 20.0]\n[robot]\nstart = [10.0, 10.0]\ngoal = [18.0, 10.0]\ndrive = \"differential\"\nheading = 0.0\nmax_speed = 2.0\nfootprint = [[-0.21, -0.165], [-0.21, 0.165], [0.21, 0.165], [0.21, -0.165]]\n{extra}"
        ))
    }

    #[test]
    fn a_rectangle_turning_in_place_sweeps_its_corner_through_a_thin_post() {
        // A post 0.25 m from the centre at 83 degrees: outside the footprint heading 0 (it is
        // 0.248 m to the side, the half width 0.165) and heading 90 degrees (0.248 m ahead,
        // the half length 0.21), inside the circle the corner sweeps (0.267 m).
        let at = DVec2::new(10.0, 10.0) + DVec2::from_angle(83f64.to_radians()) * 0.25;
        let s = jackal(&format!(
            "[[obstacle]]\nshape = \"circle\"\ncenter = [{}, {}]\nradius = 0.002\n",
            at.x, at.y
        ));
        let world = World::new(&s);
        let mut truth = Truth::default();
        world.obstacles_at(0.0, &mut truth);
        let quarter = Twist {
            v: 0.0,
            omega: std::f64::consts::FRAC_PI_2,
        };
        let none = vec![DVec2::ZERO];
        let start = world.shape_clearance(s.robot.start, 0.0, &truth, &none, 0.0);
        let end = world.shape_clearance(
            s.robot.start,
            std::f64::consts::FRAC_PI_2,
            &truth,
            &none,
            0.0,
        );
        assert!(start > 0.05 && end > 0.01, "both ends clear: {start} {end}");
        let (_, contact) = world.sweep_arc(s.robot.start, 0.0, quarter, 1.0, &truth, &truth);
        let share = contact.expect("the corner meets the post on the way");
        // The corner (at 38.2 degrees) reaches the post's bearing, less the post's width,
        // after about 83 - 38.2 - (a few) degrees of the 90 turned.
        assert!((0.3..0.55).contains(&share), "{share}");
        // The pose found is touching, not inside: just before it the shape is clear.
        let before = world.shape_clearance(
            s.robot.start,
            std::f64::consts::FRAC_PI_2 * (share - 1e-3),
            &truth,
            &none,
            0.0,
        );
        assert!(before > 0.0 && before < 1e-3, "{before}");
        // Half as far, it turns clear of the post.
        let (least, contact) = world.sweep_arc(
            s.robot.start,
            0.0,
            Twist {
                v: 0.0,
                omega: 0.25,
            },
            1.0,
            &truth,
            &truth,
        );
        assert_eq!(contact, None);
        assert!(least > 0.0);
    }

    #[test]
    fn a_differential_robot_drives_exact_arcs_within_its_limits() {
        let s = jackal("[sim]\ndt = 0.05\n");
        let mut cl = ClosedLoop::new(&s);
        let limits = s.robot.limits.expect("differential");
        let command = Twist { v: 1.5, omega: 1.0 };
        let mut expected = (cl.x, cl.heading, Twist::default());
        for _ in 0..20 {
            assert!(cl.begin().is_none());
            assert_eq!(cl.finish(Command::Twist(command), None), None);
            let twist = limits.window(expected.2, command, 0.05);
            let (x, h) = unicycle::arc(expected.0, expected.1, twist, 0.05);
            expected = (x, h, twist);
            assert_eq!((cl.x, cl.heading, cl.twist), expected);
        }
        // It accelerated at 20 m/s^2 and 25 rad/s^2: full command after two steps.
        assert_eq!(cl.twist, command);
        // The path is the arcs' length.
        let arcs = 0.05 * (1.0 + 19.0 * 1.5);
        assert!((cl.metrics.path_length - arcs).abs() < 1e-12);
        // A holonomic command is refused, honestly.
        assert!(cl.begin().is_none());
        let (outcome, reason) = cl
            .finish(Command::Velocity(DVec2::X), None)
            .expect("refused");
        assert_eq!(outcome, Outcome::Failed, "{reason}");
    }

    #[test]
    fn the_footprint_collides_where_the_disc_it_is_planned_as_would_not_say() {
        // Driving straight at a wall face-on: the footprint's front touches it at its half
        // length, 0.21 m, not at the covering circle's 0.267 m.
        let s = jackal(
            "[[obstacle]]\nshape = \"rect\"\ncenter = [11.0, 10.0]\nhalf_extents = [0.05, 2.0]\n",
        );
        let mut cl = ClosedLoop::new(&s);
        let end = loop {
            assert!(cl.begin().is_none());
            if let Some(end) = cl.finish(Command::Twist(Twist { v: 1.0, omega: 0.0 }), None) {
                break end;
            }
        };
        assert_eq!(end.0, Outcome::Collision, "{}", end.1);
        assert!((cl.x.x + 0.21 - 10.95).abs() < 1e-5, "{}", cl.x);
    }

    #[test]
    fn a_fast_robot_cannot_jump_through_a_thin_wall() {
        // 5 m/s at dt 0.1: 0.5 m a step, the wall 0.02 m thick between two step ends.
        // The step ends at x = 5.0 and 5.5 are both clear of the wall (faces 5.24 and 5.26).
        let wall =
            "[[obstacle]]\nshape = \"rect\"\ncenter = [5.25, 5.0]\nhalf_extents = [0.01, 3.0]\n";
        let (end, x) = drive(wall, 5.0, 40);
        let (outcome, reason) = end.expect("the run ends");
        assert_eq!(outcome, Outcome::Collision, "{reason}");
        // It stops where its disc first touches the wall's face at x = 5.24.
        assert!((x.x - 5.14).abs() < 1e-6, "{x} ({reason})");
    }

    #[test]
    fn a_mover_crossing_between_two_steps_is_a_collision() {
        // A disc moving down across the robot's line: at the step ends it is above or below
        // the robot, in between it sweeps through it.
        // The robot passes x = 3.25 at t = 0.45, between its steps at t = 0.4 and 0.5; the
        // mover crosses y = 5 there at the same time, 0.36 m clear of the robot at both ends.
        let mover = "[[obstacle]]\nshape = \"circle\"\ncenter = [3.25, 9.5]\nradius = 0.1\nvelocity = [0.0, -10.0]\n";
        let (end, _) = drive(mover, 5.0, 6);
        let (outcome, reason) = end.expect("the run ends");
        assert_eq!(outcome, Outcome::Collision, "{reason}");
        // Without the mover's motion in the check the run would go on.
        let still = "[[obstacle]]\nshape = \"circle\"\ncenter = [3.25, 9.5]\nradius = 0.1\n";
        assert_eq!(drive(still, 5.0, 6).0, None);
    }

    #[test]
    fn the_report_ends_where_the_robot_ended() {
        let wall =
            "[[obstacle]]\nshape = \"rect\"\ncenter = [5.25, 5.0]\nhalf_extents = [0.01, 3.0]\n";
        let text = format!(
            "name = \"fast\"\n[world]\nmin = [0.0, 0.0]\nmax = [20.0, 10.0]\n[robot]\nstart = [1.0, 5.0]\ngoal = [19.0, 5.0]\nradius = 0.1\nmax_speed = 5.0\n[sim]\ndt = 0.1\n{wall}"
        );
        let s = scenario(&text);
        let mut cl = ClosedLoop::new(&s);
        let end = loop {
            if let Some(end) = cl.begin() {
                break end;
            }
            if let Some(end) = cl.finish(Command::Velocity(DVec2::new(5.0, 0.0)), None) {
                break end;
            }
        };
        let r = cl.report("test", end.0, end.1);
        assert_eq!(r.final_position, cl.x);
        assert!((r.path_length - (cl.x.x - 1.0)).abs() < 1e-9);
        assert!(r.min_clearance <= 0.0);
    }

    /// Writes a ROS map of 0.1 m cells, 10 x 6 m, with the wall at x = 5.0..5.2 over the
    /// spans of y in `wall`.
    fn write_ros_map(dir: &Path, name: &str, wall: &[(f64, f64)]) {
        let (w, h) = (100usize, 60usize);
        let mut pgm = format!("P5\n{w} {h}\n255\n").into_bytes();
        for iy in (0..h).rev() {
            let y = (iy as f64 + 0.5) * 0.1;
            for ix in 0..w {
                let x = (ix as f64 + 0.5) * 0.1;
                let occupied = (5.0..5.2).contains(&x) && wall.iter().any(|&(a, b)| y > a && y < b);
                pgm.push(if occupied { 0 } else { 254 });
            }
        }
        std::fs::write(dir.join(format!("{name}.pgm")), pgm).expect("pgm");
        let yaml = format!(
            "image: {name}.pgm\nresolution: 0.1\norigin: [0.0, 0.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\nmode: trinary\n"
        );
        std::fs::write(dir.join(format!("{name}.yaml")), yaml).expect("yaml");
    }

    /// The known map shows the middle door of a wall closed; in truth it is open. The laser
    /// sees through the door's cells on the way to the other door, and the hybrid drops them
    /// from the map, replans (naming the reason) and goes through, not round by the top door
    /// the known map leaves open; fusion-dd reaches the goal too.
    #[test]
    fn a_door_the_map_shows_closed_is_cleared_by_the_laser_and_taken() {
        let dir = std::env::temp_dir().join(format!("open-door-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        write_ros_map(&dir, "known", &[(0.0, 5.0)]);
        write_ros_map(&dir, "truth", &[(0.0, 2.5), (3.5, 5.0)]);
        let text = "name = \"open-door\"\n[robot]\nstart = [1.0, 3.0]\ngoal = [9.0, 3.0]\nradius = 0.2\nmax_speed = 1.0\n[sim]\nmax_time = 60.0\n[map]\nros = \"known.yaml\"\n[world]\nros = \"truth.yaml\"\n[sensor]\nkind = \"laser\"\n";
        let file = dir.join("open-door.toml");
        std::fs::write(&file, text).expect("toml");
        let s = Scenario::load(&file).expect("a valid scenario");
        let params = Params::default();
        for algorithm in [Algorithm::Hybrid, Algorithm::FusionDd] {
            let (mut cleared, mut highest) = (Vec::new(), 0f64);
            let r = run(&s, algorithm, &params, |rec| {
                highest = highest.max(rec.position.y);
                for e in &rec.output.events {
                    if let Event::Replanned {
                        reason: ReplanReason::MapCleared { cells },
                        ..
                    } = e
                    {
                        cleared.push(*cells);
                    }
                }
            });
            assert_eq!(r.outcome, Outcome::Reached, "{algorithm:?}: {}", r.reason);
            if algorithm == Algorithm::FusionDd {
                // fusion-dd takes the corrected map at its next replan, without one for it.
                assert!(cleared.is_empty(), "{cleared:?}");
                continue;
            }
            assert!(!cleared.is_empty(), "{algorithm:?}: no map-cleared replan");
            // The door is 1 m of the wall, 10 x 2 cells: all of them, nothing of the wall.
            let last = *cleared.last().expect("one");
            assert!(last <= 20, "{algorithm:?}: {cleared:?}");
            // Through the middle door (y 2.5 to 3.5), never up to the top one (y above 5).
            assert!(highest < 4.2, "{algorithm:?}: up to y = {highest}");
        }
    }
}
