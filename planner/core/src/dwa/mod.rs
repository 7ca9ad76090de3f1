//! `dwa`, the peer: the planner a robotics user would run instead, as the ROS navigation stack
//! runs it on the BARN challenge's Jackal. move_base with `navfn` for the global plan and
//! `base_local_planner`'s `TrajectoryPlannerROS` with `dwa: true` (Fox, Burgard and Thrun's
//! dynamic window approach) for the twist, on a `costmap_2d` costmap with an inflation layer.
//!
//! | idea | file | main items |
//! |---|---|---|
//! | the costmap (shared with the A* planners, in [`crate::global`]): lethal, inscribed, inflated cells; the padded footprint and its cost | `global::costmap` | [`Costmap`], [`Footprint`], [`Inflation`] |
//! | navfn's Dijkstra from the goal; `MapGrid`'s distances to the plan and the local goal | `navfn` | [`Navfn`], [`DistanceGrid`] |
//! | the window, the rollouts and their score, the rotations, backing up | `rollout` | [`rollout::choose`] |
//! | move_base: the plan each step, the local goal, patience and recoveries | here | [`Dwa`] |
//!
//! Each step, as move_base does at `controller_frequency`:
//! 1. **The costmap.** Every obstacle the planner knows (the static map, and each sensed one
//!    from the step it is first seen; a mover where it is now) raises the cells around it to
//!    its inflated cost, with the footprint padded by `footprint_padding`.
//! 2. **The global plan.** navfn's potential is recomputed from the goal whenever the costmap
//!    changed; the plan is its descent from the robot's cell.
//! 3. **The local plan.** The plan's cells within `local_costmap_size / 2` of the robot (the
//!    rolling window), the last of them the local goal; both are flooded over the window.
//! 4. **The window** ([`rollout::choose`]): `vx_samples` x `vtheta_samples` twists within what
//!    `acc_lim_x` and `acc_lim_theta` reach in `1 / controller_frequency`, each rolled out for
//!    `sim_time`; then the rotations in place; then backing up at `escape_vel`.
//! 5. **Patience.** A step with no legal rollout, or no plan, commands a stop; after
//!    `controller_patience` (or `planner_patience`) of them move_base's recoveries run in its
//!    default order (clear the costmap beyond 3 m, rotate in place, clear it beyond four
//!    circumscribed radii, rotate in place); when they are spent the run ends, given up.
//!
//! Differences from ROS, all forced by what this simulator is: the costmap is built from the
//! obstacles' shapes, not from laser hits (a cell is lethal when the shape reaches within
//! half a cell of its centre); navfn's potential goes over 8 neighbours; the robot's twist is
//! read exactly, not from odometry. A holonomic robot drives the unicycle the planner
//! commands, with the heading the planner keeps.

mod navfn;
pub mod rollout;
#[cfg(test)]
mod tests;

use glam::DVec2;

pub use crate::global::{Costmap, Footprint, INSCRIBED, Inflation, LETHAL};
pub use navfn::{DistanceGrid, Navfn, UNREACHABLE};

use crate::global::{GlobalPath, PlanMethod, ReplanReason};
use crate::params::DwaParams;
use crate::step::{Event, GiveUp, Mode, Observation, PlannerSetup};
use crate::world::unicycle::wrap;
use crate::world::{Bounds, Environment, Geom, Shape, Twist};
use rollout::{Flags, Scene};

/// What move_base is doing.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Phase {
    /// Planning and controlling.
    Control,
    /// A rotation in place (a recovery): the heading to turn through, left.
    Rotate { left: f64 },
}

/// One of move_base's recovery behaviours.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Recovery {
    /// Forget what was seen farther than [`CONSERVATIVE_RESET`].
    ConservativeReset,
    /// Forget what was seen farther than four circumscribed radii.
    AggressiveReset,
    /// Turn a full circle in place.
    Rotate,
}

impl Recovery {
    fn name(self) -> &'static str {
        match self {
            Recovery::ConservativeReset => "conservative reset",
            Recovery::AggressiveReset => "aggressive reset",
            Recovery::Rotate => "rotate recovery",
        }
    }
}

/// move_base's default recoveries, in order.
const RECOVERIES: [Recovery; 4] = [
    Recovery::ConservativeReset,
    Recovery::Rotate,
    Recovery::AggressiveReset,
    Recovery::Rotate,
];

/// What failed for longer than its patience.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Failure {
    /// navfn found no plan (`planner_patience`).
    NoPlan,
    /// No rollout was legal (`controller_patience`).
    NoTrajectory,
}

impl Failure {
    fn text(self) -> &'static str {
        match self {
            Failure::NoPlan => "navfn found no plan",
            Failure::NoTrajectory => "the controller found no legal trajectory",
        }
    }
}

/// The most costmap cells `dwa` allocates (its potential, floods and two maps take about
/// 14 bytes a cell): a larger world is refused with the resolution that would fit.
const MAX_CELLS: f64 = 64e6;
/// The conservative reset clears the costmap beyond this (m).
const CONSERVATIVE_RESET: f64 = 3.0;

/// The `dwa` planner of one run.
#[derive(Debug)]
pub struct Dwa {
    p: DwaParams,
    goal: DVec2,
    dt: f64,
    robot: (f64, f64, f64),
    holonomic: bool,
    footprint: Footprint,
    inflation: Inflation,
    statics: Costmap,
    map: Costmap,
    /// The walls and the static map alone, stamped once.
    base: Costmap,
    seen: Vec<u32>,
    changed: bool,
    has_movers: bool,
    navfn: Navfn,
    potential_ok: bool,
    plan: Vec<(usize, usize)>,
    path_grid: DistanceGrid,
    goal_grid: DistanceGrid,
    flags: Flags,
    phase: Phase,
    last_valid_control: f64,
    last_valid_plan: f64,
    recovery: usize,
    started: bool,
    /// Why it is in its mode, in words.
    why: String,
    /// Why the world is too large for its costmap, if it is.
    too_large: Option<String>,
    /// Patience counts from the next step (after a recovery).
    restart: bool,
    /// A holonomic robot's heading and twist, which the planner keeps itself.
    own: (f64, Twist),
}

impl Dwa {
    /// The planner for `setup` (its `params.dwa`).
    pub fn new(setup: &PlannerSetup) -> Dwa {
        let p = setup.params.dwa;
        let footprint = Footprint::new(
            setup.footprint.as_deref(),
            setup.radius,
            p.footprint_padding,
        );
        let inflation = Inflation {
            inscribed: footprint.inscribed,
            radius: p.inflation_radius,
            scaling: p.cost_scaling_factor,
        };
        let size = setup.bounds.size() / p.resolution;
        let cells = size.x.ceil() * size.y.ceil();
        let too_large = (cells > MAX_CELLS).then(|| {
            format!(
                "dwa: the world ({:.0} x {:.0} m) needs {:.1} M costmap cells at dwa.resolution {} m, more than {:.0} M; set dwa.resolution to at least {:.3} m",
                setup.bounds.size().x,
                setup.bounds.size().y,
                cells / 1e6,
                p.resolution,
                MAX_CELLS / 1e6,
                p.resolution * (cells / MAX_CELLS).sqrt()
            )
        });
        let mut statics = if too_large.is_some() {
            // Nothing is planned on it: the first step says why.
            Costmap::new(
                &Bounds {
                    min: setup.bounds.min,
                    max: setup.bounds.min + DVec2::splat(p.resolution),
                },
                p.resolution,
            )
        } else {
            Costmap::new(&setup.bounds, p.resolution)
        };
        if too_large.is_none() {
            stamp_static(&mut statics, &setup.bounds, &setup.static_map, &inflation);
        }
        let robot = match setup.drive {
            Some(l) => (l.max_speed, l.max_turn_rate, l.max_reverse_speed),
            None => (setup.max_speed, f64::INFINITY, setup.max_speed),
        };
        Dwa {
            p,
            goal: setup.goal,
            dt: setup.dt,
            robot,
            holonomic: setup.drive.is_none(),
            footprint,
            inflation,
            map: statics.clone(),
            base: statics.clone(),
            statics,
            seen: Vec::new(),
            changed: true,
            has_movers: false,
            navfn: Navfn::default(),
            potential_ok: false,
            plan: Vec::new(),
            path_grid: DistanceGrid::default(),
            goal_grid: DistanceGrid::default(),
            flags: Flags::default(),
            phase: Phase::Control,
            last_valid_control: 0.0,
            last_valid_plan: 0.0,
            recovery: 0,
            started: false,
            restart: false,
            why: String::new(),
            too_large,
            own: (0.0, Twist::default()),
        }
    }

    /// The mode it is in.
    pub fn mode(&self) -> Mode {
        match self.phase {
            Phase::Control if !self.flags.escaping => Mode::Window,
            _ => Mode::Recovery,
        }
    }

    /// One control step: the twist to command; the plan, events and a give-up go to `out`.
    pub fn step(
        &mut self,
        obs: &Observation,
        env: &Environment,
        path: &mut Option<GlobalPath>,
        events: &mut Vec<Event>,
    ) -> Result<Twist, GiveUp> {
        if let Some(why) = &self.too_large {
            return Err(GiveUp::Unreachable(why.clone()));
        }
        if !self.started {
            self.started = true;
            self.own = (obs.heading, Twist::default());
            self.last_valid_control = obs.time;
            self.last_valid_plan = obs.time;
        }
        if std::mem::take(&mut self.restart) {
            self.last_valid_control = obs.time;
            self.last_valid_plan = obs.time;
        }
        let (x, theta, now) = if self.holonomic {
            // The last command, driven for a step along the heading it was chosen at.
            let (h, last) = self.own;
            self.own.0 = wrap(h + last.omega * self.dt);
            (obs.position, self.own.0, last)
        } else {
            (obs.position, obs.heading, obs.twist)
        };
        self.update_costmap(env, obs.scan.is_some());
        let twist = match self.phase {
            Phase::Rotate { left } => self.rotate(x, theta, now, left),
            Phase::Control => self.control(obs, x, theta, now, path, events)?,
        };
        self.own.1 = twist;
        Ok(twist)
    }

    /// Why it is in its mode (the reason of a mode change), in words.
    pub fn why(&self) -> &str {
        if self.flags.escaping && matches!(self.phase, Phase::Control) {
            "no legal trajectory in the window nor in place: backing up at escape_vel"
        } else if matches!(self.phase, Phase::Control) {
            "a legal trajectory in the window"
        } else {
            &self.why
        }
    }

    /// Replaces the static map (the known map less the cells the laser found empty): the
    /// static layer is stamped again from it, and what was marked since is stamped again at
    /// the next step.
    pub fn set_static_map(&mut self, bounds: &Bounds, static_map: &[Shape]) {
        if self.too_large.is_some() {
            return;
        }
        self.base.clear();
        stamp_static(&mut self.base, bounds, static_map, &self.inflation);
        self.statics.copy_from(&self.base);
        self.seen.clear();
        self.changed = true;
    }

    /// The heading the planner drives a holonomic robot along this step (its own, kept by
    /// it: the last step's, turned by the last step's command).
    pub fn own_heading(&self) -> f64 {
        self.own.0
    }

    /// Stamps what is newly known; with a laser (`forgets`: its picture drops what ray
    /// tracing cleared), an obstacle stamped before and no longer reported has the static
    /// layer stamped again from what is.
    fn update_costmap(&mut self, env: &Environment, forgets: bool) {
        let mut movers = false;
        if forgets {
            let still = env
                .sensed()
                .filter(|s| !s.is_moving() && self.seen.binary_search(&s.id).is_ok())
                .count();
            if still < self.seen.len() {
                self.statics.copy_from(&self.base);
                self.seen.clear();
            }
        }
        for (s, g) in env.sensed_geoms() {
            if s.is_moving() {
                movers = true;
            } else if let Err(i) = self.seen.binary_search(&s.id) {
                self.seen.insert(i, s.id);
                self.statics.stamp(g, &self.inflation);
                self.changed = true;
            }
        }
        if movers || self.has_movers || self.changed {
            self.map.copy_from(&self.statics);
            for (s, g) in env.sensed_geoms() {
                if s.is_moving() {
                    self.map.stamp(g, &self.inflation);
                }
            }
            self.changed |= movers || self.has_movers;
        }
        self.has_movers = movers;
    }

    fn control(
        &mut self,
        obs: &Observation,
        x: DVec2,
        theta: f64,
        now: Twist,
        path: &mut Option<GlobalPath>,
        events: &mut Vec<Event>,
    ) -> Result<Twist, GiveUp> {
        let start = self.map.cell_of(x);
        let goal = self.map.cell_of(self.goal);
        let (Some(start), Some(goal)) = (start, goal) else {
            return Err(GiveUp::Unreachable(
                "dwa: the robot or the goal is off the costmap".into(),
            ));
        };
        if self.changed {
            let first = self.plan.is_empty() && !self.potential_ok;
            self.potential_ok = self.navfn.compute(&self.map, goal, start);
            self.changed = false;
            if let Some(plan) = self.potential_ok.then(|| self.navfn.path(start)).flatten() {
                let points: Vec<DVec2> = plan.iter().map(|c| self.map.center(c.0, c.1)).collect();
                let length = points.windows(2).map(|w| w[0].distance(w[1])).sum();
                events.push(Event::Replanned {
                    reason: if first {
                        ReplanReason::Start
                    } else {
                        ReplanReason::Costmap
                    },
                    position: x,
                    key_points: points.len(),
                    length,
                });
                *path = Some(GlobalPath {
                    waypoints: points.clone(),
                    key_points: points,
                    grid_cost: length,
                    length,
                    method: PlanMethod::Navfn,
                });
            }
        }
        // navfn at planner_frequency: the descent from where the robot is now.
        match self.potential_ok.then(|| self.navfn.path(start)).flatten() {
            Some(plan) => {
                self.plan = plan;
                self.last_valid_plan = obs.time;
            }
            None => {
                if obs.time - self.last_valid_plan > self.p.planner_patience {
                    return self.recover(x, theta, Failure::NoPlan);
                }
                if self.plan.is_empty() {
                    return Ok(Twist::default());
                }
            }
        }
        // The local plan: the plan's first cells within the rolling window.
        let half = 0.5 * self.p.local_costmap_size;
        let cells = (half / self.p.resolution).ceil() as usize;
        let window = (
            start.0.saturating_sub(cells),
            start.1.saturating_sub(cells),
            (2 * cells + 1).min(self.map.width() - start.0.saturating_sub(cells)),
            (2 * cells + 1).min(self.map.height() - start.1.saturating_sub(cells)),
        );
        let near = self
            .plan
            .iter()
            .take_while(|c| self.map.center(c.0, c.1).distance(x) <= half)
            .count()
            .max(1)
            .min(self.plan.len());
        let local = &self.plan[..near];
        self.path_grid
            .flood(&self.map, window, local.iter().copied());
        self.goal_grid
            .flood(&self.map, window, local.last().copied());
        let scene = Scene {
            map: &self.map,
            footprint: &self.footprint,
            path: &self.path_grid,
            goal: &self.goal_grid,
            final_goal: self.goal,
        };
        let period = 1.0 / self.p.controller_frequency;
        let choice = rollout::choose(
            &self.p,
            &scene,
            &mut self.flags,
            x,
            theta,
            now,
            period,
            self.robot,
        );
        if choice.cost < 0.0 {
            if obs.time - self.last_valid_control > self.p.controller_patience {
                return self.recover(x, theta, Failure::NoTrajectory);
            }
            return Ok(Twist::default());
        }
        self.last_valid_control = obs.time;
        self.recovery = 0;
        Ok(choice.twist)
    }

    /// The next of move_base's recoveries, or the end of the run when they are spent.
    fn recover(&mut self, x: DVec2, theta: f64, why: Failure) -> Result<Twist, GiveUp> {
        let Some(&recovery) = RECOVERIES.get(self.recovery) else {
            let names: Vec<&str> = RECOVERIES.iter().map(|r| r.name()).collect();
            let text = format!(
                "dwa: {} and every recovery of move_base ({}) is spent: aborting",
                why.text(),
                names.join(", ")
            );
            // No plan: the goal cannot be reached as far as navfn knows; no trajectory: stuck.
            return Err(match why {
                Failure::NoPlan => GiveUp::Unreachable(text),
                Failure::NoTrajectory => GiveUp::LocalMinimum(text),
            });
        };
        self.recovery += 1;
        self.why = format!(
            "{} for longer than its patience: move_base's {}",
            why.text(),
            recovery.name()
        );
        match recovery {
            Recovery::Rotate => {
                self.phase = Phase::Rotate {
                    left: std::f64::consts::TAU,
                };
                Ok(self.rotate(x, theta, Twist::default(), std::f64::consts::TAU))
            }
            Recovery::ConservativeReset | Recovery::AggressiveReset => {
                let reach = if recovery == Recovery::ConservativeReset {
                    CONSERVATIVE_RESET
                } else {
                    4.0 * self.footprint.circumscribed
                };
                // The memory of what was seen farther away is forgotten; what the sensor
                // still reports comes back on the next step.
                self.statics.clear_beyond(x, reach);
                self.seen.clear();
                self.changed = true;
                self.restart_patience();
                Ok(Twist::default())
            }
        }
    }

    /// Back to planning and controlling, with patience counted from the next step.
    fn restart_patience(&mut self) {
        self.phase = Phase::Control;
        self.restart = true;
    }

    /// A rotation in place at `max_vel_theta` through `left` radians, ended early when the
    /// footprint would hit something.
    fn rotate(&mut self, x: DVec2, theta: f64, now: Twist, left: f64) -> Twist {
        let w = self
            .p
            .max_vel_theta
            .min(self.robot.1)
            .min(now.omega.abs() + self.p.acc_lim_theta / self.p.controller_frequency);
        let turn = w * self.dt;
        let mut poly = Vec::new();
        self.footprint.place(x, theta + turn, &mut poly);
        if left <= 0.0 || self.map.footprint_cost(&poly).is_none() {
            self.restart_patience();
            return Twist::default();
        }
        self.phase = Phase::Rotate { left: left - turn };
        Twist { v: 0.0, omega: w }
    }
}

/// The walls and the static map on `map`, inflated.
fn stamp_static(map: &mut Costmap, bounds: &Bounds, shapes: &[Shape], inflation: &Inflation) {
    map.stamp_walls(bounds, inflation);
    for s in shapes {
        if let Some(g) = Geom::new(s) {
            map.stamp(&g, inflation);
        }
    }
}
