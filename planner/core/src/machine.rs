//! The state machine every algorithm shares. Each step: the fields (eqs. 1-4), local-minimum
//! detection (eqs. 5, 6), then the algorithm's steering in its current state. A local
//! algorithm leaves a minimum through its [`Escape`]; an A*-based one through its
//! [`Follower`] (a replan). The machine knows the escapes only through the trait.
//!
//! A planner is pure: it sees only its [`Observation`] and returns a [`StepOutput`]; the same
//! inputs give the same outputs.

use glam::DVec2;

use crate::dwa::Dwa;
use crate::escape::{self, Budget, Ctx, Decision, Escape, Release, Target, Traced};
use crate::field::{self as apf, Criterion, MinimumDetector, Repulsion, Risk};
use crate::follow::Follower;
use crate::global::{Perception, ReplanReason};
use crate::safety::{self, MoverClearance};
use crate::step::{
    Algorithm, Event, GiveUp, Mode, ModeReason, Observation, Placement, PlannerSetup, Released,
    StepOutput, VirtualTarget,
};
use crate::track;
use crate::world::{Body, Environment, ObstacleRef, SensedObstacle, Twist};

#[derive(Debug, Clone)]
enum State {
    Apf,
    /// Straight to the goal, repulsion ignored, while the line keeps `margin` clear.
    Direct {
        margin: f64,
    },
    Target {
        vt: VirtualTarget,
        placed_at: f64,
        /// Li: the pull toward it is conical (eq. 10) with this `k_vir`, and the goal's is
        /// suspended.
        conical: Option<f64>,
        /// On reaching it, judge the risk again and chain another target if still blocked.
        chain: bool,
        /// A way out of a trap: on reaching it, place the next target by this group at once.
        then_group: Option<Vec<ObstacleRef>>,
        /// The start of a straight approach to a goal with little room
        /// ([`escape::approach`]): on reaching it, straight to the goal if the line is clear.
        approach: bool,
    },
    /// Contour tracing: the escape steers ([`Escape::trace`]).
    Trace,
    /// The A*-based planners (their state is in the [`Follower`]).
    Follow,
}

/// How the algorithm leaves a local minimum.
#[derive(Debug)]
enum Driver {
    /// A local algorithm and its escape.
    Local(Box<dyn Escape>),
    /// An A*-based algorithm and its plan follower.
    Global(Box<Follower>),
    /// `dwa`, which chooses its twist itself.
    Dwa(Box<Dwa>),
}

/// The planner of one run.
#[derive(Debug)]
pub struct Planner {
    setup: PlannerSetup,
    env: Environment,
    algorithm: Algorithm,
    detector: MinimumDetector,
    state: State,
    driver: Driver,
    budget: Budget,
    /// Where minima were detected (escapes avoid leading back to them).
    minima: Vec<DVec2>,
    /// Obstacles bypassed in contour tracing mode, whose repulsion is disregarded while they
    /// stay off the direct line.
    ignored: Vec<ObstacleRef>,
    /// Minima in a row at one place ([`Planner::note_minimum`]).
    minima_here: u32,
    /// The virtual targets reached so far (evaluated escapes avoid going back and forth).
    reached: Vec<DVec2>,
    /// How long the hybrid has given way to movers in a row (s).
    yielded_s: f64,
    /// A footprint's way out of a wedge, under way ([`track::Wedge`]).
    room: track::Wedge,
    /// With a laser: the perception, made at the first scan.
    perception: Option<Box<Perception>>,
    /// With a laser: what the perception made of this step's scan.
    perceived: Vec<SensedObstacle>,
}

/// Minima in a row at one place, the last a stall, at which a local planner gives up.
const STALLS_IN_A_ROW: u32 = 5;
/// Longest the hybrid gives way to moving obstacles in a row with its stuck replans spending
/// no escape (s): a mover that keeps it standing longer is a stall like any other.
const MAX_YIELD_S: f64 = 10.0;
/// Minima in a row at one place (any criterion) at which a local planner gives up: more
/// than B-APF's escalation needs to leave the U trap (7).
const MINIMA_IN_A_ROW: u32 = 8;

impl Planner {
    /// A planner for `algorithm`.
    pub fn new(algorithm: Algorithm, setup: PlannerSetup) -> Planner {
        let p = &setup.params;
        let window = (p.window_s / setup.dt).round().max(2.0) as usize;
        let detector = MinimumDetector::new(p.eps, p.alpha, window, p.min_window_travel);
        let env = Environment::new(setup.bounds, setup.static_map.clone());
        let (driver, state) = match escape::for_algorithm(algorithm) {
            Some(escape) => (Driver::Local(escape), State::Apf),
            None if algorithm == Algorithm::Dwa => {
                (Driver::Dwa(Box::new(Dwa::new(&setup))), State::Follow)
            }
            None => (
                Driver::Global(Box::new(Follower::new(algorithm, &setup))),
                State::Follow,
            ),
        };
        Planner {
            budget: Budget::new(p.max_escapes),
            setup,
            env,
            algorithm,
            detector,
            state,
            driver,
            minima: Vec::new(),
            ignored: Vec::new(),
            minima_here: 0,
            reached: Vec::new(),
            yielded_s: 0.0,
            room: track::Wedge::default(),
            perception: None,
            perceived: Vec::new(),
        }
    }

    /// With a laser, the perception (after the first scan).
    pub fn perception(&self) -> Option<&Perception> {
        self.perception.as_deref()
    }

    /// With a laser, what its perception made of the last scan (empty without).
    pub fn perceived(&self) -> &[SensedObstacle] {
        &self.perceived
    }

    /// The algorithm.
    pub fn algorithm(&self) -> Algorithm {
        self.algorithm
    }

    /// The current mode.
    pub fn mode(&self) -> Mode {
        if let Driver::Dwa(dwa) = &self.driver {
            return dwa.mode();
        }
        match self.state {
            State::Apf => Mode::Apf,
            State::Direct { .. } => Mode::Direct,
            State::Target { .. } => Mode::VirtualTarget,
            State::Trace => Mode::Contour,
            State::Follow => match self.algorithm {
                Algorithm::Fusion | Algorithm::FusionDd | Algorithm::FusionLookahead => {
                    Mode::Fusion
                }
                _ => Mode::Path,
            },
        }
    }

    /// One control step.
    pub fn step(&mut self, obs: &Observation) -> StepOutput {
        let mut out = StepOutput::default();
        self.step_into(obs, &mut out);
        out
    }

    /// One control step, writing into `out` (cleared first) to reuse its buffers.
    pub fn step_into(&mut self, obs: &Observation, out: &mut StepOutput) {
        let Some(scan) = obs.scan else {
            return self.step_known(obs, out);
        };
        let (env, params) = (&self.env, self.setup.params.perception);
        let dwa = self.algorithm == Algorithm::Dwa;
        let cell = self.setup.map_cell.filter(|_| params.clear_map);
        let perception = self.perception.get_or_insert_with(|| {
            let p = Perception::new(env, params).watching_map(env, cell);
            Box::new(if dwa { p.keeping_mover_cells() } else { p })
        });
        let mut perceived = std::mem::take(&mut self.perceived);
        perception.update(&scan, &self.env, &mut perceived);
        let cleared = perception
            .stale_map()
            .filter(|_| perception.cleared_now() > 0)
            .map(|stale| (stale.remaining(), stale.cleared()));
        if let Some((static_map, cells)) = cleared {
            self.map_cleared(static_map, cells);
        }
        let known = Observation {
            obstacles: &perceived,
            ..*obs
        };
        self.step_known(&known, out);
        self.perceived = perceived;
    }

    /// The laser found known cells empty (`cells` in all): the static map is `static_map`
    /// from now on, for the field, the guard and the plans alike.
    fn map_cleared(&mut self, static_map: Vec<crate::world::Shape>, cells: u32) {
        match &mut self.driver {
            Driver::Global(f) => f.set_static_map(&static_map, cells),
            Driver::Dwa(d) => d.set_static_map(&self.setup.bounds, &static_map),
            Driver::Local(_) => {}
        }
        // Obstacles named by index (bypassed, a trap's group): the indices are the new map's.
        self.ignored.clear();
        if let State::Target { then_group, .. } = &mut self.state {
            *then_group = None;
        }
        self.env = Environment::new(self.setup.bounds, static_map);
    }

    /// One control step on the obstacles `obs` names.
    fn step_known(&mut self, obs: &Observation, out: &mut StepOutput) {
        out.events.clear();
        out.rep_terms.clear();
        out.contour.clear();
        out.give_up = None;
        out.virtual_target = None;
        out.path = None;
        out.attracting.clear();
        out.lookahead = None;
        out.path_segment = None;
        self.env.set_sensed(obs.obstacles);
        if let Driver::Dwa(dwa) = &mut self.driver {
            // The peer is its own controller: no field, no guard, no tracking law.
            out.f_att = DVec2::ZERO;
            out.f_rep = DVec2::ZERO;
            out.f_total = DVec2::ZERO;
            out.clearance = self
                .env
                .nearest_body(
                    obs.position,
                    self.setup.body(obs.heading),
                    self.setup.params.rho0,
                )
                .map_or(self.setup.params.rho0, |(_, s)| s.distance);
            let before = dwa.mode();
            let twist = match dwa.step(obs, &self.env, &mut out.path, &mut out.events) {
                Ok(t) => t,
                Err(g) => {
                    out.give_up = Some(g);
                    Twist::default()
                }
            };
            out.mode = Some(dwa.mode());
            if dwa.mode() != before {
                out.events.push(Event::ModeChanged {
                    from: before,
                    to: dwa.mode(),
                    reason: ModeReason::Judged(dwa.why().to_string()),
                });
            }
            if self.setup.drive.is_some() {
                out.velocity = DVec2::from_angle(obs.heading) * twist.v;
                out.twist = Some(twist);
            } else {
                // A holonomic robot drives the unicycle along the heading the planner keeps.
                out.velocity = DVec2::from_angle(dwa.own_heading()) * twist.v;
                out.twist = None;
            }
            return;
        }
        let x = obs.position;
        let p = self.setup.params;
        let goal = self.setup.goal;
        let r = self.setup.radius;
        let body = self.setup.body(obs.heading);
        if !self.ignored.is_empty() {
            // A bypassed obstacle that comes back onto the direct line repels again.
            if let Risk::Blocked(b) = apf::judge(&self.env, x, goal, body, p.risk_margin) {
                self.ignored.retain(|i| !b.contains(i));
            }
        }
        let ignored = &self.ignored;
        // Ge and Cui's goal-scaled repulsion for every improved planner; `apf` stays T-APF.
        let scale_at = (self.algorithm != Algorithm::Apf).then_some(goal);
        let rep = apf::repulsion(&self.env, x, body, &p, scale_at, |o| !ignored.contains(&o));
        out.f_att = apf::attractive_force(p.k_att, x, goal);
        out.clearance = rep.min_clearance;

        // A minimum changes the state, and the new state steers this very step.
        let result = if matches!(self.driver, Driver::Global(_)) {
            self.global_step(obs, &rep, out)
        } else {
            self.local_step(obs, &rep, out)
        };
        let velocity = match result {
            Ok(v) => v,
            Err(g) => {
                out.give_up = Some(g);
                DVec2::ZERO
            }
        };
        out.mode = Some(self.mode());
        if !matches!(self.algorithm, Algorithm::AStar | Algorithm::Hybrid) {
            // The A* follower and the hybrid use no repulsive field.
            out.rep_terms.extend_from_slice(&rep.terms);
            out.f_rep = rep.total;
        } else {
            out.f_rep = DVec2::ZERO;
        }
        if let State::Target { vt, .. } = &self.state {
            out.virtual_target = Some(vt.clone());
        }
        // Never command a non-finite or over-speed velocity, nor a step into a known obstacle
        // (but for the `astar` baseline, which follows its plan blindly, and the hybrid).
        let velocity = if velocity.is_finite() {
            velocity.clamp_length_max(self.setup.max_speed)
        } else {
            DVec2::ZERO
        };
        out.velocity = if matches!(self.algorithm, Algorithm::AStar | Algorithm::Hybrid) {
            // The hybrid's own safety shield does the guard's work (and more).
            velocity
        } else {
            let body = self.setup.body(obs.heading);
            let guarded = step_guard(&self.env, x, velocity, body, self.setup.dt);
            let guarded = safety::turn_rather_than_stand(&self.setup, &self.env, velocity, guarded);
            // Near a mover, the hybrid's shield as well: the step swept relative to each
            // mover's own motion must stay clear of it (the guard sees it where it is now).
            // With a laser, a step is held against the tracked movers for a quarter second.
            let hold = if self.perception.is_some() {
                safety::MOVER_LOOKAHEAD_S.max(self.setup.dt)
            } else {
                self.setup.dt
            };
            let near_mover = self.env.sensed_geoms().any(|(o, g)| {
                o.is_moving()
                    && g.separation(x).distance - r
                        < (self.setup.max_speed + o.velocity.length()) * hold
                            + safety::SHIELD_MARGIN
            });
            if near_mover {
                safety::shield_over(&self.setup, &self.env, x, obs.heading, guarded, hold)
            } else {
                guarded
            }
        };
        // With a laser, a holonomic body that overlaps what it knows (or stands within the
        // shield's margin of it) backs out of it first. (With shapes the picture changes only
        // by a mover's motion, which the shield and the guard answer.)
        let backing = self
            .perception
            .is_some()
            .then(|| safety::back_off(&self.setup, &self.env, x, obs.heading));
        if let Some((u, overlap)) = backing.flatten() {
            out.velocity = u;
            out.events.push(Event::BackedOff {
                position: x,
                overlap,
            });
        }
        // A differential robot: the velocity becomes a forward speed and a turn rate.
        out.twist = self.setup.drive.map(|limits| {
            let twist = track::track(
                &self.setup,
                &self.env,
                obs,
                &limits,
                out.velocity,
                &mut self.room,
            );
            out.velocity = DVec2::from_angle(obs.heading) * twist.v;
            if let Some(m) = self.room.take_planned() {
                out.events.push(Event::Manoeuvre {
                    position: x,
                    moves: m.moves().len(),
                    length: m.length(),
                    margin: m.margin,
                });
            }
            twist
        });
    }

    /// One step of an A*-based planner: (re)plan if needed and follow; then local-minimum
    /// detection: fusion and fusion-dd head for a waypoint in straight sight
    /// (`fusion_escape`; without it they end there, as the survey's fusion does); the hybrid
    /// replans around what holds it.
    fn global_step(
        &mut self,
        obs: &Observation,
        rep: &Repulsion,
        out: &mut StepOutput,
    ) -> Result<DVec2, GiveUp> {
        let Driver::Global(follower) = &mut self.driver else {
            return Err(GiveUp::Unreachable("internal: no plan follower".into()));
        };
        let v = follower.step(&self.setup, &self.env, obs, rep, out)?;
        if self.algorithm == Algorithm::AStar {
            return Ok(v);
        }
        // The hybrid waiting for a mover to pass: eq. 5 fires at every step it stands still;
        // its replans (around the movers where they are) go on, but for up to `MAX_YIELD_S`
        // in a row they spend no escape.
        if follower.yielding() {
            self.yielded_s += self.setup.dt;
        } else {
            self.yielded_s = 0.0;
        }
        let giving_way = follower.yielding() && self.yielded_s < MAX_YIELD_S;
        let Some(criterion) = self.detector.update(obs.position, out.f_total.length()) else {
            return Ok(v);
        };
        self.detector.reset();
        self.minima.push(obs.position);
        out.events.push(Event::LocalMinimum {
            criterion,
            position: obs.position,
        });
        let waypoint_escape = matches!(self.algorithm, Algorithm::Fusion | Algorithm::FusionDd)
            && self.setup.params.fusion_escape;
        if waypoint_escape {
            self.budget.spend()?;
            // A second minimum where one was escaped from (within `min_window_travel`): the
            // straight line led back; from a plan made here, the escape follows the plan.
            let (before, _) = self.minima.split_at(self.minima.len() - 1);
            let again = before
                .iter()
                .any(|m| (*m - obs.position).length() < self.setup.params.min_window_travel);
            if again
                && follower
                    .replan(&self.setup, obs, ReplanReason::Stuck, out)
                    .is_ok()
                && follower
                    .escape_along_plan(
                        &self.setup,
                        &self.env,
                        obs,
                        "local minimum again where one was escaped from",
                        out,
                    )
                    .is_some()
            {
                return Ok(v);
            }
            let mut found = follower
                .escape_to_waypoint(&self.setup, &self.env, obs, out)
                .is_some();
            // No waypoint of the plan in sight: the fused algorithm restarts from here (step 1
            // again, as eq. 11 restarts it on a deviation), and the new plan's first waypoints
            // are in sight. A plan that cannot be made here (the grid closes the robot's spot)
            // leaves the old one.
            if !found
                && follower
                    .replan(&self.setup, obs, ReplanReason::Stuck, out)
                    .is_ok()
            {
                found = follower
                    .escape_to_waypoint(&self.setup, &self.env, obs, out)
                    .is_some();
            }
            // Still none in straight sight (the plan leaves round a corner the robot stands
            // at): the escape follows the plan itself.
            if !found {
                found = follower
                    .escape_along_plan(
                        &self.setup,
                        &self.env,
                        obs,
                        "local minimum and no plan point in straight sight",
                        out,
                    )
                    .is_some();
            }
            if !found {
                return Err(GiveUp::LocalMinimum(format!(
                    "{}: local minimum and no plan to escape along",
                    self.algorithm
                )));
            }
            return Ok(v);
        }
        if self.algorithm != Algorithm::Hybrid {
            return Err(GiveUp::LocalMinimum(format!(
                "{} has no escape from a local minimum",
                self.algorithm
            )));
        }
        if !giving_way {
            self.budget.spend()?;
        }
        follower.replan(&self.setup, obs, ReplanReason::Stuck, out)?;
        Ok(v)
    }

    /// One step of the purely local planners.
    fn local_step(
        &mut self,
        obs: &Observation,
        rep: &Repulsion,
        out: &mut StepOutput,
    ) -> Result<DVec2, GiveUp> {
        let x = obs.position;
        self.steer(obs, rep, out).and_then(|v| {
            // Contour tracing has no field to balance (eq. 5) and turns by design (eq. 6),
            // but a robot that stalls on the contour, or goes back and forth on it and gets
            // nowhere over the window, is stuck all the same.
            let tracing = matches!(self.state, State::Trace);
            let force = if tracing {
                f64::INFINITY
            } else {
                out.f_total.length()
            };
            let criterion = self.detector.update(x, force);
            let nowhere = self
                .detector
                .window_displacement()
                .is_some_and(|d| d < self.setup.params.min_window_travel);
            let Some(criterion) = criterion.filter(|c| {
                !tracing || *c == Criterion::Stall || (*c == Criterion::Displacement && nowhere)
            }) else {
                return Ok(v);
            };
            self.detector.reset();
            self.note_minimum(criterion, x)?;
            self.minima.push(x);
            out.events.push(Event::LocalMinimum {
                criterion,
                position: x,
            });
            self.on_minimum(obs, rep, out)?;
            self.steer(obs, rep, out)
        })
    }

    /// Counts minima in a row at one place (within `min_window_travel`): escapes that did not
    /// get the robot away. At [`STALLS_IN_A_ROW`] when the last is a stall, or at
    /// [`MINIMA_IN_A_ROW`], the run ends as a local minimum with the criterion, rather than
    /// standing or rocking in place until `max_time`.
    fn note_minimum(&mut self, criterion: Criterion, x: DVec2) -> Result<(), GiveUp> {
        let here = self
            .minima
            .last()
            .is_some_and(|m| (*m - x).length() < self.setup.params.min_window_travel.max(0.1));
        self.minima_here = if here { self.minima_here + 1 } else { 1 };
        let limit = if criterion == Criterion::Stall {
            STALLS_IN_A_ROW
        } else {
            MINIMA_IN_A_ROW
        };
        if self.minima_here >= limit {
            return Err(GiveUp::LocalMinimum(format!(
                "stuck at ({:.3}, {:.3}): {} escapes in a row did not get the robot away ({})",
                x.x,
                x.y,
                limit - 1,
                criterion.label()
            )));
        }
        Ok(())
    }

    /// The escape of a local algorithm and its context (split borrows of `self`).
    fn escape_and_ctx<'a>(
        &'a mut self,
        obs: &Observation,
        rep: &'a Repulsion,
    ) -> Option<(&'a mut dyn Escape, Ctx<'a>, &'a mut Budget)> {
        let Driver::Local(escape) = &mut self.driver else {
            return None;
        };
        let ctx = Ctx {
            x: obs.position,
            goal: self.setup.goal,
            body: self.setup.body(obs.heading),
            max_speed: self.setup.max_speed,
            dt: self.setup.dt,
            p: &self.setup.params,
            env: &self.env,
            rep,
            minima: &self.minima,
            reached: &self.reached,
        };
        Some((escape.as_mut(), ctx, &mut self.budget))
    }

    fn set_state(&mut self, to: State, reason: ModeReason, out: &mut StepOutput) {
        let from = self.mode();
        self.state = to;
        let to = self.mode();
        if from != to {
            out.events.push(Event::ModeChanged { from, to, reason });
        }
    }

    /// The velocity along the force `f` at `x`: its speed (`force_to_speed`), capped by the
    /// escape's own cap (IM-APF's adaptive step) and by section 4.3's predicted cap near
    /// moving obstacles.
    fn follow(&self, x: DVec2, f: DVec2, clearance: f64) -> DVec2 {
        let heading = f.normalize_or_zero();
        let speed = self.setup.params.force_to_speed * f.length();
        match &self.driver {
            Driver::Local(escape) => {
                // The escape's own cap (IM-APF's adaptive step, slower near obstacles) holds
                // unless a mover closes in within `slow_radius`: a robot it slows there is
                // caught between the mover and what it slows for. (Checked only when the
                // cap slows: the other escapes have none.)
                let (p, max) = (&self.setup.params, self.setup.max_speed);
                let cap = escape.speed_cap(max, clearance, p);
                let chased = || {
                    self.env.sensed_geoms().any(|(o, g)| {
                        let sep = g.separation(x);
                        o.is_moving()
                            && sep.distance - self.setup.radius < p.slow_radius
                            && o.velocity.dot(sep.normal) > 0.0
                    })
                };
                let cap = if cap < max && chased() { max } else { cap };
                heading
                    * safety::speed_cap(
                        &self.setup,
                        &self.env,
                        x,
                        heading,
                        speed.min(cap),
                        MoverClearance::Predicted,
                    )
            }
            // The followers cap their own motion near movers.
            Driver::Global(_) | Driver::Dwa(_) => heading * speed.min(self.setup.max_speed),
        }
    }

    /// The velocity of this step in the current state; may change state (targets released,
    /// direct line blocked again, contour exits).
    fn steer(
        &mut self,
        obs: &Observation,
        rep: &Repulsion,
        out: &mut StepOutput,
    ) -> Result<DVec2, GiveUp> {
        let x = obs.position;
        let p = self.setup.params;
        let goal = self.setup.goal;
        let body = self.setup.body(obs.heading);
        // Match on a borrow and copy out only what each arm needs: this runs every control
        // step.
        match &self.state {
            State::Apf | State::Follow => {
                out.f_total = out.f_att + rep.total;
                Ok(self.follow(x, out.f_total, rep.static_clearance))
            }
            State::Direct { margin } => {
                let margin = apf::corridor_margin(&self.env, x, goal, body, *margin);
                if !self.env.body_sweep_free(x, goal, body, margin) {
                    self.set_state(State::Apf, ModeReason::BlockedAgain, out);
                    out.f_total = out.f_att + rep.total;
                } else {
                    out.f_total = out.f_att;
                }
                Ok(self.follow(x, out.f_total, rep.static_clearance))
            }
            State::Target {
                vt,
                placed_at,
                conical,
                chain,
                then_group,
                approach,
            } => {
                let (point, conical, chain, approach) = (vt.point, *conical, *chain, *approach);
                let d = (point - x).length();
                // An approach's start is where the straight way in begins: reached only on it
                // (within 1 mm, where the last step lands; 5 cm for a differential robot,
                // which cannot side-step), not within `vt_reach`: from a centimetre beside a
                // start 2.5 m out the line into a goal with 0.011 m of room came 3 mm nearer
                // the niche's side at its mouth than the step guard lets it.
                let reached = if approach {
                    let on: f64 = if self.setup.drive.is_some() {
                        0.05
                    } else {
                        0.001
                    };
                    d <= on.min(p.vt_reach)
                } else {
                    d <= p.vt_reach
                };
                if reached || obs.time - placed_at > p.vt_timeout_s {
                    let way_out = then_group.clone().filter(|_| reached);
                    out.events.push(Event::VirtualTargetReleased {
                        point,
                        reason: if reached {
                            Released::Reached
                        } else {
                            Released::TimedOut
                        },
                    });
                    self.detector.reset();
                    if reached {
                        self.reached.push(point);
                    }
                    match way_out {
                        Some(group) => {
                            self.chain_target(obs, rep, &group, "chained after the way out", out)?
                        }
                        None if approach => {
                            // On the way in: straight to the goal, or on to the start of the
                            // way in (from a point round the obstacle; each leg spends an
                            // escape, so that legs cannot go round for ever), else the field.
                            let next = match self.escape_and_ctx(obs, rep) {
                                Some((_, ctx, budget)) if reached => match escape::approach(&ctx) {
                                    Some(Decision::Target(t)) => {
                                        budget.spend()?;
                                        Some(t)
                                    }
                                    _ => None,
                                },
                                _ => None,
                            };
                            match next {
                                Some(t) => self.activate_target(t, obs.time, out),
                                _ => {
                                    let body = self.setup.body(obs.heading);
                                    let next =
                                        match apf::judge(&self.env, x, goal, body, p.risk_margin) {
                                            Risk::Clear => State::Direct {
                                                margin: p.risk_margin,
                                            },
                                            Risk::Blocked(_) => State::Apf,
                                        };
                                    self.set_state(next, ModeReason::TargetReleased, out);
                                }
                            }
                        }
                        None => self.after_target(obs, rep, chain, out)?,
                    }
                    return self.steer(obs, rep, out);
                }
                let toward = (point - x) / d;
                // To an approach's start in straight sight (the step guard's margin, as it was
                // placed), the repulsion ignored: near a goal with centimetres of room the
                // walls' repulsion is what holds the robot at the minimum.
                if approach {
                    let body = self.setup.body(obs.heading).facing_along(x, point);
                    if self
                        .env
                        .body_sweep_free(x, point, body, crate::world::GUARD_MARGIN)
                    {
                        // At most the speed that lands on it this step.
                        let pull = out.f_att.length().max(p.k_att) * p.vt_gain;
                        let land = d / (self.setup.dt * p.force_to_speed);
                        out.f_total = pull.min(land) * toward;
                        return Ok(self.follow(x, out.f_total, rep.static_clearance));
                    }
                }
                out.f_total = match conical {
                    // Eq. 10: U = k_vir |x - x_vt|, a pull of constant magnitude k_vir; the
                    // goal's pull is suspended until the target is reached.
                    Some(k_vir) => k_vir * toward + rep.total,
                    None => {
                        out.f_att + p.vt_gain * out.f_att.length().max(p.k_att) * toward + rep.total
                    }
                };
                Ok(self.follow(x, out.f_total, rep.static_clearance))
            }
            State::Trace => {
                out.f_total = DVec2::ZERO;
                let Some((escape, ctx, _)) = self.escape_and_ctx(obs, rep) else {
                    return Err(GiveUp::Unreachable(
                        "internal: tracing without an escape".into(),
                    ));
                };
                let traced = escape.trace(&ctx)?;
                if matches!(traced, Traced::Move(_) | Traced::Turned(_)) {
                    out.contour.extend_from_slice(escape.preview());
                }
                if matches!(traced, Traced::Turned(_)) {
                    self.detector.reset();
                }
                match traced {
                    Traced::Direct { reason, margin } => {
                        self.set_state(State::Direct { margin }, ModeReason::Judged(reason), out);
                        self.steer(obs, rep, out)
                    }
                    Traced::Bypassed { group, reason } => {
                        self.ignored = group;
                        self.set_state(State::Apf, ModeReason::Judged(reason), out);
                        out.f_total = out.f_att + rep.total;
                        Ok(self.follow(x, out.f_total, rep.static_clearance))
                    }
                    Traced::Move(v) | Traced::Turned(v) => {
                        // Tracing keeps its own speed, within section 4.3's cap.
                        let heading = v.normalize_or_zero();
                        let cap = safety::speed_cap(
                            &self.setup,
                            &self.env,
                            x,
                            heading,
                            v.length(),
                            MoverClearance::Predicted,
                        );
                        Ok(heading * cap)
                    }
                }
            }
        }
    }

    /// A virtual target was reached or timed out: judge what comes next.
    fn after_target(
        &mut self,
        obs: &Observation,
        rep: &Repulsion,
        chain: bool,
        out: &mut StepOutput,
    ) -> Result<(), GiveUp> {
        if !chain {
            self.set_state(State::Apf, ModeReason::TargetReleased, out);
            return Ok(());
        }
        let Some((escape, ctx, budget)) = self.escape_and_ctx(obs, rep) else {
            return Err(GiveUp::Unreachable("internal: no escape".into()));
        };
        match escape.on_released(&ctx, budget)? {
            Release::Judge => {}
            Release::Field => {
                self.set_state(State::Apf, ModeReason::EscapeOver, out);
                return Ok(());
            }
            Release::Next(target) => {
                self.activate_target(target, obs.time, out);
                return Ok(());
            }
        }
        let p = &self.setup.params;
        match apf::judge(
            &self.env,
            obs.position,
            self.setup.goal,
            self.setup.body(obs.heading),
            p.risk_margin,
        ) {
            Risk::Clear => {
                let direct = matches!(&self.driver, Driver::Local(e) if e.direct_after_target());
                let next = if direct {
                    State::Direct {
                        margin: self.setup.params.risk_margin,
                    }
                } else {
                    State::Apf
                };
                self.set_state(next, ModeReason::LineClear, out);
                Ok(())
            }
            Risk::Blocked(blockers) => {
                // Still blocked: iterate the judgement and place the next target.
                self.chain_target(
                    obs,
                    rep,
                    &blockers,
                    "chained: the direct line is still blocked",
                    out,
                )
            }
        }
    }

    /// The escape's next target by `blockers`, made active.
    fn chain_target(
        &mut self,
        obs: &Observation,
        rep: &Repulsion,
        blockers: &[ObstacleRef],
        why: &str,
        out: &mut StepOutput,
    ) -> Result<(), GiveUp> {
        let Some((escape, ctx, budget)) = self.escape_and_ctx(obs, rep) else {
            return Err(GiveUp::Unreachable("internal: no escape".into()));
        };
        let target = escape.chain(&ctx, budget, blockers, why)?;
        self.activate_target(target, obs.time, out);
        Ok(())
    }

    /// Makes `target` the active virtual target.
    fn activate_target(&mut self, target: Target, time: f64, out: &mut StepOutput) {
        let Target {
            point,
            reason,
            kind,
            conical,
            chain,
            then_group,
        } = target;
        out.events.push(Event::VirtualTargetPlaced {
            point,
            kind,
            reason: reason.clone(),
        });
        self.set_state(
            State::Target {
                vt: VirtualTarget {
                    point,
                    reason,
                    goal_pulls: conical.is_none(),
                },
                placed_at: time,
                conical,
                chain,
                then_group,
                approach: kind == Placement::Approach,
            },
            ModeReason::TargetPlaced,
            out,
        );
    }

    /// A local minimum was detected: the algorithm's escape.
    fn on_minimum(
        &mut self,
        obs: &Observation,
        rep: &Repulsion,
        out: &mut StepOutput,
    ) -> Result<(), GiveUp> {
        let approaches = matches!(
            self.algorithm,
            Algorithm::BApf | Algorithm::ImApf | Algorithm::LiVtp | Algorithm::Contour
        );
        let Some((escape, ctx, budget)) = self.escape_and_ctx(obs, rep) else {
            return Err(GiveUp::LocalMinimum(format!(
                "{} has no local escape",
                self.algorithm
            )));
        };
        // A goal with little room, near: straight to it, or first to the start of a straight
        // approach, keeping its clearance (the virtual-target planners and contour tracing,
        // whose contour round a goal in a niche or a gap can close both ways; T-APF has no
        // escape).
        let decision = match approaches.then(|| escape::approach(&ctx)).flatten() {
            Some(decision) => {
                budget.spend()?;
                decision
            }
            None => escape.on_minimum(&ctx, budget)?,
        };
        match decision {
            Decision::Direct { reason } => {
                let margin = self.setup.params.risk_margin;
                self.set_state(State::Direct { margin }, ModeReason::Judged(reason), out)
            }
            Decision::Target(target) => self.activate_target(target, obs.time, out),
            Decision::Trace { reason } => {
                self.ignored.clear();
                self.set_state(State::Trace, ModeReason::Judged(reason), out);
            }
            Decision::Field { reason } => {
                self.set_state(State::Apf, ModeReason::Field(reason), out)
            }
        }
        Ok(())
    }
}

/// Shortens a step that would run the robot's disc into a known obstacle (a wall 0.02 m thin
/// lies inside one step of a robot at 5 m/s with `dt` 0.1): the swept disc of the step is
/// checked against every obstacle and wall, and the step stops [`GUARD_MARGIN`](crate::world::GUARD_MARGIN) short of the
/// first contact (found by bisection). A robot the guard holds still is then a stall for
/// local-minimum detection, never a collision.
fn step_guard(env: &Environment, x: DVec2, v: DVec2, body: Body<'_>, dt: f64) -> DVec2 {
    let step = v * dt;
    let len = step.length();
    if len < 1e-12 {
        return v;
    }
    // Nothing within reach of the step: nothing to check (the common case, one query).
    // A footprint as it stands, swept along the step: where it will face is the tracking
    // law's to check, along the arc it drives.
    let Some(margin) = env.body_guard_margin(x, body, len) else {
        return v;
    };
    let free = |to: DVec2| env.body_translate_free(x, to, body, margin);
    if free(x + step) {
        return v;
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..12 {
        let mid = 0.5 * (lo + hi);
        if free(x + step * mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    v * lo
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Params;
    use crate::world::Bounds;

    fn planner(algorithm: Algorithm) -> Planner {
        Planner::new(
            algorithm,
            PlannerSetup {
                bounds: Bounds {
                    min: DVec2::ZERO,
                    max: DVec2::new(100.0, 100.0),
                },
                static_map: Vec::new(),
                map_cell: None,
                goal: DVec2::new(90.0, 50.0),
                radius: 0.25,
                footprint: None,
                max_speed: 1.0,
                goal_tolerance: 0.1,
                dt: 0.05,
                drive: None,
                params: Params::default(),
            },
        )
    }

    fn target(point: DVec2, conical: bool) -> State {
        let conical = conical.then_some(Params::default().k_vir);
        State::Target {
            vt: VirtualTarget {
                point,
                reason: "test".into(),
                goal_pulls: conical.is_none(),
            },
            placed_at: 0.0,
            conical,
            chain: true,
            then_group: None,
            approach: false,
        }
    }

    fn step(p: &mut Planner, x: DVec2) -> StepOutput {
        p.step(&Observation {
            step: 0,
            time: 0.0,
            position: x,
            velocity: DVec2::ZERO,
            heading: 0.0,
            twist: Default::default(),
            obstacles: &[],
            scan: None,
        })
    }

    #[test]
    fn li_target_pulls_with_eq10_and_suspends_the_goal() {
        // Far from everything: no repulsion, so the resultant is the target's pull alone.
        let mut p = planner(Algorithm::LiVtp);
        let x = DVec2::new(50.0, 50.0);
        let vt = DVec2::new(50.0, 60.0);
        p.state = target(vt, true);
        let out = step(&mut p, x);
        // Eq. 10: U = k_vir |x - x_vt| pulls with magnitude k_vir toward the target; the goal
        // (at +x) adds nothing while the target is active.
        let expected = Params::default().k_vir * DVec2::Y;
        assert!((out.f_total - expected).length() < 1e-12, "{}", out.f_total);
        assert_eq!(out.mode, Some(Mode::VirtualTarget));
        assert_eq!(out.virtual_target.map(|v| v.goal_pulls), Some(false));
    }

    #[test]
    fn virtual_target_of_hao_pulls_together_with_the_goal() {
        let mut p = planner(Algorithm::ImApf);
        let x = DVec2::new(50.0, 50.0);
        p.state = target(DVec2::new(50.0, 60.0), false);
        let out = step(&mut p, x);
        let pr = Params::default();
        let f_att = apf::attractive_force(pr.k_att, x, DVec2::new(90.0, 50.0));
        let expected = f_att + pr.vt_gain * f_att.length() * DVec2::Y;
        assert!((out.f_total - expected).length() < 1e-9, "{}", out.f_total);
        assert!(out.f_total.x > 0.0 && out.f_total.y > 0.0, "both pulls act");
    }

    #[test]
    fn the_hybrid_waiting_for_a_mover_spends_no_escape() {
        // A robot held where it is (the test does not move it) with a mover closing head-on
        // in front of it: the hybrid gives way at every step. With eq. 5's `eps` so large
        // that every step is a minimum (as when it stands still, hemmed in), it replans around
        // the mover at every step; for `MAX_YIELD_S` that spends no escape (25 would be spent
        // in 1.25 s); past it, the budget runs out.
        use crate::world::{SensedObstacle, Shape};
        let mut p = Planner::new(
            Algorithm::Hybrid,
            PlannerSetup {
                params: Params {
                    eps: 1e3,
                    ..Params::default()
                },
                ..planner(Algorithm::Hybrid).setup
            },
        );
        let x = DVec2::new(50.0, 50.0);
        let mover = [SensedObstacle {
            id: 0,
            shape: Shape::Circle {
                center: DVec2::new(51.2, 50.0),
                radius: 0.4,
            },
            velocity: DVec2::new(-0.8, 0.0),
        }];
        let (mut minima, mut ended) = (0, None);
        for k in 0..((MAX_YIELD_S + 5.0) / 0.05) as u64 {
            let out = p.step(&Observation {
                step: k,
                time: k as f64 * 0.05,
                position: x,
                velocity: DVec2::ZERO,
                heading: 0.0,
                twist: Default::default(),
                obstacles: &mover,
                scan: None,
            });
            minima += out
                .events
                .iter()
                .filter(|e| matches!(e, Event::LocalMinimum { .. }))
                .count();
            if let Some(g) = out.give_up {
                ended = Some((k as f64 * 0.05, g));
                break;
            }
        }
        assert!(
            minima > 100,
            "a minimum and a replan at every step: {minima}"
        );
        let (at, why) = ended.expect("the budget runs out past MAX_YIELD_S");
        assert!(at >= MAX_YIELD_S, "ended at {at} s: {why:?}");
        assert!(matches!(why, GiveUp::LocalMinimum(_)), "{why:?}");
    }

    #[test]
    fn a_reached_target_is_released() {
        let mut p = planner(Algorithm::BApf);
        let x = DVec2::new(50.0, 50.0);
        p.state = target(x + DVec2::new(0.1, 0.0), false);
        let out = step(&mut p, x);
        assert!(out.events.iter().any(|e| matches!(
            e,
            Event::VirtualTargetReleased {
                reason: Released::Reached,
                ..
            }
        )));
        assert_eq!(out.mode, Some(Mode::Apf));
    }
}
