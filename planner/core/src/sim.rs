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
use crate::world::{Aabb, Geom, GridIndex, Shape};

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

/// One step of a run, as an observer (a recorder, a test) sees it.
#[derive(Debug)]
pub struct StepRecord<'a> {
    /// The control step.
    pub step: u64,
    /// The simulated time (s).
    pub time: f64,
    /// Position before the step's motion.
    pub position: DVec2,
    /// Every obstacle where it truly is.
    pub obstacles_true: &'a [SensedObstacle],
    /// What the planner was told of (after range, occlusion and noise).
    pub sensed: &'a [SensedObstacle],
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
        let statics: Vec<Geom> = scenario.static_map().iter().filter_map(Geom::new).collect();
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

/// The planner set-up of a scenario.
pub fn planner_setup(scenario: &Scenario, params: &Params) -> PlannerSetup {
    PlannerSetup {
        bounds: scenario.bounds,
        static_map: scenario.static_map(),
        goal: scenario.robot.goal,
        radius: scenario.robot.radius,
        max_speed: scenario.robot.max_speed,
        goal_tolerance: scenario.robot.goal_tolerance,
        dt: scenario.sim.dt,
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
                Event::VirtualTargetReleased { .. } | Event::ReplanFailed { .. } => {}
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
    /// The commanded velocity of the last step (m/s).
    pub v: DVec2,
    /// Steps taken.
    pub step: u64,
    max_steps: u64,
    truth: Truth,
    /// The obstacles at the end of the step being finished (swapped into `truth`).
    next: Truth,
    /// What the sensor reports this step (after [`ClosedLoop::begin`]).
    pub sensed: Vec<SensedObstacle>,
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
            step: 0,
            max_steps: (scenario.sim.max_time / scenario.sim.dt).ceil() as u64,
            truth,
            next: Truth::default(),
            sensed: Vec::new(),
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
        self.sensor
            .sense(self.x, robot.radius, &self.truth, &mut self.sensed);
        None
    }

    /// Ends a step with the planner's command: the outcome if the planner gave up or the
    /// robot collided; otherwise the robot has moved.
    pub fn finish(
        &mut self,
        velocity: DVec2,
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
        self.v = velocity.clamp_length_max(robot.max_speed);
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
    mut observe: impl FnMut(&StepRecord),
) -> RunReport {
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
            obstacles: &cl.sensed,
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
            obstacles_true: cl.obstacles_true(),
            sensed: &cl.sensed,
            output: &out,
        });
        if let Some(end) = cl.finish(out.velocity, out.give_up.as_ref()) {
            break end;
        }
    };
    cl.report(algorithm.name(), outcome, reason)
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
            if let Some(end) = cl.finish(DVec2::new(speed, 0.0), None) {
                return (Some(end), cl.x);
            }
        }
        (None, cl.x)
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
            if let Some(end) = cl.finish(DVec2::new(5.0, 0.0), None) {
                break end;
            }
        };
        let r = cl.report("test", end.0, end.1);
        assert_eq!(r.final_position, cl.x);
        assert!((r.path_length - (cl.x.x - 1.0)).abs() < 1e-9);
        assert!(r.min_clearance <= 0.0);
    }
}
