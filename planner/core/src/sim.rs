//! The closed loop: the world (true obstacles, moving on their own), the sensor (range limit,
//! seeded noise), the robot (a disc moving at the commanded velocity, at most `max_speed`) and
//! a planner, stepped every `dt` until an outcome. Deterministic given the scenario, the
//! algorithm and the parameters; only `compute_s` depends on the machine.

use std::time::Instant;

use glam::DVec2;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::Serialize;

use crate::global::ReplanReason;
use crate::machine::Planner;
use crate::params::Params;
use crate::step::{Algorithm, Event, GiveUp, Observation, PlannerSetup, StepOutput};
use crate::world::Scenario;
use crate::world::SensedObstacle;
use crate::world::{Aabb, Geom, GridIndex};

/// Standard gravity (m/s^2), for the energy model.
pub const GRAVITY: f64 = 9.81;
/// Rolling-resistance coefficient of the energy model.
pub const ROLLING_RESISTANCE: f64 = 0.05;

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
#[repr(u32)]
pub enum Outcome {
    Reached = 1,
    Collision = 2,
    LocalMinimum = 3,
    Timeout = 4,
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

/// The metrics of one run (the keys of `planner plan --json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunReport {
    pub scenario: String,
    pub algorithm: String,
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
    pub seed: u64,
}

/// One step of a run, as an observer (a recorder, a test) sees it.
#[derive(Debug)]
pub struct StepRecord<'a> {
    pub step: u64,
    pub time: f64,
    /// Position before the step's motion.
    pub position: DVec2,
    pub obstacles_true: &'a [SensedObstacle],
    pub sensed: &'a [SensedObstacle],
    pub output: &'a StepOutput,
}

/// The true world of a scenario: the static map and the obstacles' motion.
#[derive(Debug)]
pub struct World<'a> {
    pub scenario: &'a Scenario,
    statics: Vec<Geom>,
    index: GridIndex,
    /// Each `[[obstacle]]`'s parry shape at t = 0, built once and moved by translation.
    obstacles_t0: Vec<Option<Geom>>,
}

/// The `[[obstacle]]` entries at one instant: as reported shapes and as parry shapes.
#[derive(Debug, Clone, Default)]
pub struct Truth {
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

/// The sensor: what the planner is told of the obstacles.
#[derive(Debug)]
pub struct Sensor {
    range: Option<f64>,
    noise: Option<Normal<f64>>,
    rng: ChaCha8Rng,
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
        }
    }

    /// Reports the obstacles within range of the robot's disc at `x`, with noise on positions.
    pub fn sense(&mut self, x: DVec2, radius: f64, truth: &Truth, out: &mut Vec<SensedObstacle>) {
        out.clear();
        for (o, g) in truth.obstacles.iter().zip(&truth.geoms) {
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
    pub path_length: f64,
    pub energy_j: f64,
    pub min_clearance: f64,
    pub compute_s: f64,
    pub local_minima: u32,
    pub mode_switches: u32,
    pub virtual_targets: u32,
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
                Event::VirtualTargetReleased { .. } => {}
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
    pub scenario: &'a Scenario,
    world: World<'a>,
    sensor: Sensor,
    /// The robot's position and velocity.
    pub x: DVec2,
    pub v: DVec2,
    /// Steps taken.
    pub step: u64,
    max_steps: u64,
    truth: Truth,
    /// What the sensor reports this step (after [`ClosedLoop::begin`]).
    pub sensed: Vec<SensedObstacle>,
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
        self.x += dx;
        self.metrics.add_motion(dx, self.v);
        self.world
            .obstacles_at(self.step as f64 * dt, &mut self.truth);
        let c = self.world.clearance(self.x, &self.truth);
        self.metrics.min_clearance = self.metrics.min_clearance.min(c);
        if c < 0.0 {
            return Some((
                Outcome::Collision,
                format!(
                    "the robot's disc overlaps an obstacle by {:.3} m at ({:.3}, {:.3})",
                    -c, self.x.x, self.x.y
                ),
            ));
        }
        None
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
            local_minima: m.local_minima,
            replans: m.replans,
            mode_switches: m.mode_switches,
            virtual_targets: m.virtual_targets,
            final_distance: (self.x - self.scenario.robot.goal).length(),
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
        cl.metrics.compute_s += started.elapsed().as_secs_f64();
        cl.metrics.count_events(&out.events);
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
