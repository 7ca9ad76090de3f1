//! The A*-based planners (section 3.2.2 and 4.2 of the survey, and our hybrid): one global
//! plan (exact A* on the inflated grid, pruned to key points, resampled into waypoints) and a
//! local controller per algorithm:
//! - `astar`: follows the key points straight, at full speed; nothing else.
//! - `fusion` (Ju et al., steps 1-3): the goal and every waypoint ahead inside the detection
//!   circle attract (eq. 1 form), obstacles repel as in T-APF (eq. 4). With `fusion_escape`,
//!   a local minimum is left for the farthest waypoint in straight sight, repulsion ignored.
//! - `fusion-dd`: fusion plus the deviation detection formula (eq. 11) and blocked-path
//!   replans; its escape replans first when no point of the plan is in sight.
//!
//! A replan that finds no path keeps the current plan (`ReplanFailed`); only the first plan's
//! failure ends a run.
//! - `fusion-lookahead`: the goal's pull replaced by the pull of a look-ahead point on the
//!   path (the R1/R2 family of the survey), obstacles repelling as in T-APF.
//! - `hybrid`: a look-ahead target kept in sight of the robot, moving obstacles predicted from
//!   their velocities and avoided by choosing the nearest velocity with no predicted conflict,
//!   eq. 11 and blocked-path replans, and a replan around whatever holds it as the escape
//!   from a local minimum.
//!
//! Every one of them slows near moving obstacles and keeps `max_speed` (section 4.3) except
//! `astar`, the survey's baseline.

use glam::DVec2;

use crate::field::{self as apf, Repulsion};
use crate::global::{GlobalPath, GlobalPlanner, ReplanReason};
use crate::step::{Algorithm, Event, GiveUp, Observation, PlannerSetup, StepOutput};
use crate::world::{Environment, GUARD_MARGIN, Geom, SensedObstacle, Shape};

/// Which clearance to a mover section 4.3's speed cap ([`Follower::moving_speed_cap`]) goes
/// by.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MoverClearance {
    /// The clearance now (the path followers).
    Present,
    /// The clearance predicted over `prediction_horizon`, slowing down only where that helps
    /// (the local planners).
    Predicted,
}

/// Time step of the conflict prediction (s).
const PREDICTION_STEP: f64 = 0.1;
/// Clearance the hybrid keeps from a predicted obstacle (m, beyond its disc).
const PREDICTION_MARGIN: f64 = 0.05;

/// The plan follower of an A*-based algorithm: its global plan and where the robot is on it.
#[derive(Debug, Clone)]
pub struct Follower {
    algorithm: Algorithm,
    plan: PlanState,
    /// The hybrid gave way to a moving obstacle this step ([`Follower::yielding`]).
    yielding: bool,
}

#[derive(Debug, Clone)]
struct PlanState {
    planner: GlobalPlanner,
    path: Option<GlobalPath>,
    /// First waypoint not yet passed (fusion).
    next_waypoint: usize,
    /// Key-point segment the robot was last projected onto.
    segment: usize,
    /// Next key point to reach (astar).
    next_key: usize,
    last_plan_time: f64,
    /// Static obstacles remembered since the last plan (they are not in it).
    unplanned: Vec<u32>,
    /// `fusion_escape`: the waypoint the robot heads for, repulsion ignored, after a local
    /// minimum (fusion and fusion-dd).
    escape: Option<WaypointEscape>,
}

/// A `fusion_escape` in progress: the plan point driven to, and the distance from the goal
/// the robot must get below before the field takes over again.
#[derive(Debug, Clone)]
struct WaypointEscape {
    point: DVec2,
    /// Its arc length along the plan's key-point polyline.
    at: f64,
    reason: String,
    /// The clearance the line to it was found with.
    margin: f64,
    /// The minimum's distance from the goal less `rho0`.
    floor: f64,
}

impl Follower {
    /// The follower of `algorithm` (one of [`Algorithm::is_global`]), with no plan yet.
    pub fn new(algorithm: Algorithm, setup: &PlannerSetup) -> Follower {
        Follower {
            algorithm,
            plan: PlanState {
                planner: GlobalPlanner::new(
                    setup.bounds,
                    &setup.static_map,
                    setup.radius,
                    &setup.params,
                ),
                path: None,
                next_waypoint: 0,
                segment: 0,
                next_key: 1,
                last_plan_time: f64::NEG_INFINITY,
                unplanned: Vec::new(),
                escape: None,
            },
            yielding: false,
        }
    }

    /// Whether the hybrid gave way to a moving obstacle this step: its preferred velocity
    /// conflicted with a mover's predicted motion, or its shield bent or stopped the step
    /// with a mover near. A robot that waits for a mover to pass is not in a local minimum.
    pub fn yielding(&self) -> bool {
        self.yielding
    }

    /// One control step of an A*-based planner: (re)plan if needed, then the local control.
    pub fn step(
        &mut self,
        setup: &PlannerSetup,
        env: &Environment,
        obs: &Observation,
        rep: &Repulsion,
        out: &mut StepOutput,
    ) -> Result<DVec2, GiveUp> {
        let x = obs.position;
        let p = setup.params;
        let g = &mut self.plan;
        let new = g.planner.remember(obs.obstacles);
        if g.path.is_some() {
            g.unplanned.extend(new);
        }
        let reason = if g.path.is_none() {
            Some(ReplanReason::Start)
        } else if self.algorithm.replans() && obs.time - g.last_plan_time >= p.replan_interval_s {
            self.replan_reason(setup, env, obs)
        } else {
            None
        };
        if let Some(reason) = reason {
            match self.replan(setup, obs, reason, out) {
                // A replan that finds no path (the grid closes a passage the robot is in, a
                // mover blocks it for now) keeps the plan the robot has.
                Err(GiveUp::Unreachable(error)) if reason != ReplanReason::Start => {
                    out.events.push(Event::ReplanFailed {
                        reason,
                        position: x,
                        error,
                    });
                    self.plan.last_plan_time = obs.time;
                }
                done => done?,
            }
        }
        let v = match self.algorithm {
            Algorithm::AStar => self.follow_key_points(setup, x),
            Algorithm::Fusion | Algorithm::FusionDd => self.fusion_field(setup, env, x, rep, out),
            Algorithm::FusionLookahead => self.lookahead_field(setup, env, x, rep, out),
            _ => {
                let v = self.hybrid_velocity(setup, env, obs, out);
                let safe = shield(setup, env, x, v);
                if safe != v {
                    out.f_total = safe;
                    self.yielding |= env.sensed().any(|o| o.is_moving());
                }
                safe
            }
        };
        out.path_segment = Some(self.plan.segment);
        Ok(v)
    }

    /// Why the current plan must be replaced, if it must (fusion-dd and hybrid).
    fn replan_reason(
        &self,
        setup: &PlannerSetup,
        env: &Environment,
        obs: &Observation,
    ) -> Option<ReplanReason> {
        let g = &self.plan;
        let path = g.path.as_ref()?;
        let p = &setup.params;
        let x = obs.position;
        // A blocked path: a newly remembered static obstacle or a moving one on the path
        // within `path_check_distance` ahead.
        let (seg, s, _) = path.project(x, g.segment);
        let ahead = polyline_ahead(path, seg, s, p.path_check_distance);
        let blocks = |geom: &Geom| {
            ahead
                .windows(2)
                .any(|w| !geom.sweep_clear(w[0], w[1], setup.radius, 0.0))
        };
        for (o, geom) in env.sensed_geoms().filter(|_| p.replan_blocked) {
            let candidate = if o.is_moving() {
                // The hybrid predicts movers and avoids them locally; only slow ones (which
                // will not clear the path soon) make it replan.
                self.algorithm != Algorithm::Hybrid || o.velocity.length() < 0.1
            } else {
                g.unplanned.contains(&o.id)
            };
            if candidate && blocks(geom) {
                return Some(ReplanReason::Blocked { obstacle: o.id });
            }
        }
        // Eq. 11: |x - x_i| > alpha for the nearest waypoint x_i.
        let nearest = path
            .waypoints
            .iter()
            .map(|w| (*w - x).length())
            .fold(f64::INFINITY, f64::min);
        (nearest > p.deviation_alpha).then_some(ReplanReason::Deviation { distance: nearest })
    }

    /// Runs A* from the robot's position and makes the result the plan.
    pub fn replan(
        &mut self,
        setup: &PlannerSetup,
        obs: &Observation,
        reason: ReplanReason,
        out: &mut StepOutput,
    ) -> Result<(), GiveUp> {
        let p = setup.params;
        let x = obs.position;
        let goal = setup.goal;
        let near = p.detection_radius + p.path_check_distance;
        // Moving obstacles near the robot are blocked where they are now, except in the
        // first plan (they will have moved by the time the robot gets there).
        let moving: Vec<SensedObstacle> = if reason == ReplanReason::Start {
            Vec::new()
        } else {
            obs.obstacles
                .iter()
                .filter(|o| o.is_moving() && o.shape.aabb().distance_to(x) < near)
                .cloned()
                .collect()
        };
        let g = &mut self.plan;
        let any_angle = self.algorithm == Algorithm::Hybrid;
        let planned = match g.planner.plan(x, goal, &moving, &p, any_angle) {
            Ok(path) => Ok(path),
            // Blocking the movers may close every way for now; they move on, so plan
            // around the static knowledge alone.
            Err(_) if !moving.is_empty() => g.planner.plan(x, goal, &[], &p, any_angle),
            Err(e) => Err(e),
        };
        let path = planned.map_err(|e| GiveUp::Unreachable(e.to_string()))?;
        out.events.push(Event::Replanned {
            reason,
            position: x,
            key_points: path.key_points.len(),
            length: path.length,
        });
        out.path = Some(path.clone());
        g.path = Some(path);
        g.next_waypoint = 0;
        g.segment = 0;
        g.next_key = 1;
        g.last_plan_time = obs.time;
        g.unplanned.clear();
        if let Some(escape) = g.escape.take() {
            out.events.push(Event::VirtualTargetReleased {
                point: escape.point,
                reason: "replanned".into(),
            });
        }
        Ok(())
    }

    /// `fusion_escape`, on a local minimum of `fusion` or `fusion-dd`: the farthest waypoint
    /// ahead on the plan that the robot's disc reaches in a straight line keeping
    /// `risk_margin` from everything sensed (the collision-risk judgement; if none does, the
    /// farthest with no margin) becomes a virtual target, driven to with the repulsion
    /// ignored. Once it is reached the escape goes on to the next such point while the robot
    /// is not `rho0` nearer the goal than the minimum was (the leave condition of Lumelsky and
    /// Stepanov's Bug algorithms, by the repulsion's range): short of that, the goal's pull
    /// can lead back into the same basin, as it does behind a pocket the plan leads around.
    /// `None` when no point of the plan ahead is in straight sight.
    pub fn escape_to_waypoint(
        &mut self,
        setup: &PlannerSetup,
        env: &Environment,
        x: DVec2,
        out: &mut StepOutput,
    ) -> Option<DVec2> {
        let g = &mut self.plan;
        let path = g.path.as_ref()?;
        let from = path.project(x, g.segment).1;
        let (at, point, margin) = plan_point_in_sight(setup, env, x, path, from)?;
        let reason = format!(
            "{}: local minimum; plan point {:.2} m ahead in straight sight, repulsion ignored",
            self.algorithm,
            (point - x).length()
        );
        out.events.push(Event::VirtualTargetPlaced {
            point,
            reason: reason.clone(),
        });
        g.escape = Some(WaypointEscape {
            point,
            at,
            reason,
            margin,
            floor: (setup.goal - x).length() - setup.params.rho0,
        });
        Some(point)
    }

    /// `astar`: straight to the next key point at full speed.
    fn follow_key_points(&mut self, setup: &PlannerSetup, x: DVec2) -> DVec2 {
        let (dt, vmax) = (setup.dt, setup.max_speed);
        let g = &mut self.plan;
        let Some(path) = &g.path else {
            return DVec2::ZERO;
        };
        let keys = &path.key_points;
        while g.next_key + 1 < keys.len() && (keys[g.next_key] - x).length() < 1e-6 {
            g.next_key += 1;
        }
        g.segment = g.next_key.saturating_sub(1);
        let target = keys[g.next_key.min(keys.len() - 1)];
        let d = target - x;
        d.normalize_or_zero() * vmax.min(d.length() / dt)
    }

    /// Which clearance the speed cap near movers of `astar` and the fusions goes by
    /// (`followers_predict_movers`; the hybrid always predicts).
    fn mover_clearance(setup: &PlannerSetup) -> MoverClearance {
        if setup.params.followers_predict_movers {
            MoverClearance::Predicted
        } else {
            MoverClearance::Present
        }
    }

    /// The clearance (m) that slowing down near a mover must gain to be worth it.
    const GAIN: f64 = 0.05;

    /// Section 4.3: the speed cap near moving obstacles for a robot that would go along
    /// `heading` at `speed`, counting the movers that are ahead or closing in; within
    /// `slow_radius` the cap shrinks with their clearance, never below `slow_min` of
    /// `max_speed`; movers left behind and moving away do not slow the robot.
    ///
    /// - [`MoverClearance::Present`] (`astar` and the fusions with
    ///   `followers_predict_movers = false`): the clearance now.
    /// - [`MoverClearance::Predicted`] (every other planner): the least clearance to any
    ///   mover within `prediction_horizon`, predicted from both velocities (a disc exactly, by
    ///   its centre; another shape as the least of five instants). When going on at `speed`
    ///   is within its cap, the robot does; otherwise, of eight speeds down to the floor, the
    ///   one with the most predicted clearance (the fastest within `GAIN` of it) is taken,
    ///   no faster than its own prediction allows, and only if it gains more than `GAIN` over
    ///   going on: a mover crossing ahead is passed, not waited for, one coming from the side
    ///   is not waited for either, and slowing for one mover never leaves the robot in
    ///   another's way. `slow_min = 1` switches the cap off.
    pub fn moving_speed_cap(
        setup: &PlannerSetup,
        env: &Environment,
        x: DVec2,
        heading: DVec2,
        speed: f64,
        clearance_of: MoverClearance,
    ) -> f64 {
        let p = &setup.params;
        let r = setup.radius;
        let top = speed.min(setup.max_speed).max(0.0);
        if clearance_of == MoverClearance::Present {
            let mut factor: f64 = 1.0;
            for (o, g) in env.sensed_geoms().filter(|(o, _)| o.is_moving()) {
                let sep = g.separation(x);
                let toward = -sep.normal; // from the robot toward the obstacle
                let ahead = heading.dot(toward) > 0.0;
                let closing = o.velocity.dot(-toward) > 0.0;
                if ahead || closing {
                    let c = sep.distance - r;
                    factor = factor.min((c / p.slow_radius).clamp(p.slow_min, 1.0));
                }
            }
            return top.min(setup.max_speed * factor);
        }
        // Only a mover ahead or closing in slows the robot; whether slowing down helps is
        // judged against every mover (slowing for one must not leave the robot in another's
        // way).
        // (Iterated afresh each time rather than collected: no allocation in the control step.)
        let movers = || env.sensed_geoms().filter(|(o, _)| o.is_moving());
        let concerned = movers().any(|(o, g)| {
            let toward = -g.separation(x).normal; // from the robot toward the obstacle
            heading.dot(toward) > 0.0 || o.velocity.dot(-toward) > 0.0
        });
        if !concerned {
            return top;
        }
        let horizon = p.prediction_horizon.max(0.0);
        // The least clearance to any of them within the horizon at speed `s`: a disc's at the
        // closest approach of the centres; another shape's the least of five instants (the
        // robot relative to the shape moves along a line).
        let clearance = |s: f64| -> f64 {
            let v = heading * s;
            movers().fold(f64::INFINITY, |least, (o, g)| {
                let u = o.velocity - v;
                let c = match o.shape {
                    Shape::Circle { center, radius } => {
                        let rel = center - x;
                        let uu = u.length_squared();
                        let t = if uu > 1e-18 {
                            (-rel.dot(u) / uu).clamp(0.0, horizon)
                        } else {
                            0.0
                        };
                        (rel + u * t).length() - radius
                    }
                    _ => (0..5)
                        .map(|k| g.separation(x - u * (horizon * k as f64 / 4.0)).distance)
                        .fold(f64::INFINITY, f64::min),
                };
                least.min(c - r)
            })
        };
        let allowed = |s: f64, c: f64| {
            s <= setup.max_speed * (c / p.slow_radius).clamp(p.slow_min, 1.0) + 1e-12
        };
        let c_top = clearance(top);
        if allowed(top, c_top) {
            return top;
        }
        // Slowing down only where it helps: of eight speeds down to the floor, the one with
        // the most predicted clearance (the fastest of those within `GAIN` of it); only when
        // it gains more than `GAIN` over going on at `top` (in front of a mover that crosses
        // the way, slowing down would only wait for it; beside one that comes from the side,
        // it would change nothing); then no faster than its own prediction allows.
        let floor = (p.slow_min * setup.max_speed).min(top);
        let rungs: Vec<(f64, f64)> = (1..8)
            .map(|k| top * (1.0 - k as f64 / 8.0))
            .filter(|&s| s > floor)
            .chain([floor])
            .map(|s| (s, clearance(s)))
            .collect();
        let best = rungs
            .iter()
            .map(|&(_, c)| c)
            .fold(f64::NEG_INFINITY, f64::max);
        if best <= c_top + Self::GAIN {
            return top;
        }
        let (s, c) = rungs
            .iter()
            .copied()
            .find(|&(_, c)| c >= best - Self::GAIN)
            .unwrap_or((floor, best));
        s.min(setup.max_speed * (c / p.slow_radius).clamp(p.slow_min, 1.0))
            .max(floor)
    }

    fn field_velocity(setup: &PlannerSetup, env: &Environment, x: DVec2, f: DVec2) -> DVec2 {
        let speed = Self::moving_speed_cap(
            setup,
            env,
            x,
            f.normalize_or_zero(),
            setup.params.force_to_speed * f.length(),
            Self::mover_clearance(setup),
        );
        f.normalize_or_zero() * speed
    }

    /// `fusion` and `fusion-dd` (Ju et al. step 2): the goal and the waypoints ahead inside
    /// the detection circle attract; obstacles repel as in T-APF.
    fn fusion_field(
        &mut self,
        setup: &PlannerSetup,
        env: &Environment,
        x: DVec2,
        rep: &Repulsion,
        out: &mut StepOutput,
    ) -> DVec2 {
        let p = setup.params;
        let g = &mut self.plan;
        let Some(path) = &g.path else {
            return DVec2::ZERO;
        };
        if let Some(escape) = &mut g.escape {
            let point = escape.point;
            // A mover within `slow_radius` hands the robot back to the field: its repulsion
            // is what keeps the robot off it.
            let mover_near = || {
                env.sensed_geoms().any(|(o, g)| {
                    o.is_moving() && g.separation(x).distance - setup.radius < p.slow_radius
                })
            };
            let mut release = None;
            let d = (point - x).length();
            if d < p.vt_reach {
                // Reached: on to the next plan point in sight while the robot is not yet
                // `rho0` nearer the goal than the minimum was; with none in sight yet, on to
                // the point itself (round a corner of the plan).
                let to_goal = (setup.goal - x).length();
                let next = (to_goal >= escape.floor)
                    .then(|| plan_point_in_sight(setup, env, x, path, escape.at))
                    .flatten();
                match next {
                    Some((at, next, margin)) => {
                        escape.point = next;
                        escape.at = at;
                        escape.margin = margin;
                        escape.reason = format!(
                            "{}: escape goes on, {to_goal:.2} m from the goal, not rho0 nearer \
                             than the minimum ({:.2} m); plan point {:.2} m ahead in straight \
                             sight, repulsion ignored",
                            self.algorithm,
                            escape.floor + p.rho0,
                            (next - x).length()
                        );
                        out.events.push(Event::VirtualTargetReleased {
                            point,
                            reason: "reached".into(),
                        });
                        out.events.push(Event::VirtualTargetPlaced {
                            point: next,
                            reason: escape.reason.clone(),
                        });
                    }
                    None if to_goal >= escape.floor && d > setup.max_speed * setup.dt => {}
                    None => release = Some("reached"),
                }
            } else if !env.sweep_free(
                x,
                point,
                setup.radius,
                escape.margin.min(guard_margin(env, x, setup.radius)),
            ) {
                // Something was sensed on the way: the fused field takes over again.
                release = Some("no longer in straight sight");
            } else if mover_near() {
                release = Some("a moving obstacle is near");
            }
            if let Some(why) = release {
                g.escape = None;
                // The fused field goes on from the waypoint nearest the escape's point.
                let w = &path.waypoints;
                if let Some(i) = (g.next_waypoint.min(w.len())..w.len()).min_by(|a, b| {
                    (w[*a] - point)
                        .length()
                        .total_cmp(&(w[*b] - point).length())
                }) {
                    g.next_waypoint = i;
                }
                out.events.push(Event::VirtualTargetReleased {
                    point,
                    reason: why.into(),
                });
            } else {
                let point = escape.point;
                out.virtual_target = Some(crate::step::VirtualTarget {
                    point,
                    reason: escape.reason.clone(),
                    goal_pulls: false,
                });
                g.segment = path.project(x, g.segment).0;
                out.f_att = apf::attractive_force(p.k_att, x, point);
                out.f_total = out.f_att;
                return Self::field_velocity(setup, env, x, out.f_total);
            }
        }
        let w = &path.waypoints;
        // Waypoints before the nearest one ahead are passed; the nearest one is passed once
        // the robot is within a spacing of it.
        let window = (4.0 * p.detection_radius / p.waypoint_spacing).ceil() as usize + 2;
        let end = (g.next_waypoint + window).min(w.len());
        if let Some((i, d)) = (g.next_waypoint..end)
            .map(|i| (i, (w[i] - x).length()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
        {
            g.next_waypoint = if d < p.waypoint_spacing { i + 1 } else { i };
        }
        let mut pull = DVec2::ZERO;
        for wp in w[g.next_waypoint.min(w.len())..]
            .iter()
            .take_while(|wp| (**wp - x).length() <= 2.0 * p.detection_radius + p.waypoint_spacing)
        {
            if (*wp - x).length() <= p.detection_radius {
                pull += p.k_wp * (*wp - x);
                out.attracting.push(*wp);
            }
        }
        g.segment = path.project(x, g.segment).0;
        out.f_att += pull;
        out.f_total = out.f_att + rep.total;
        Self::field_velocity(setup, env, x, out.f_total)
    }

    /// `fusion-lookahead`: eq. 3 toward a point `lookahead` ahead along the path instead of
    /// the goal; obstacles repel as in T-APF.
    fn lookahead_field(
        &mut self,
        setup: &PlannerSetup,
        env: &Environment,
        x: DVec2,
        rep: &Repulsion,
        out: &mut StepOutput,
    ) -> DVec2 {
        let p = setup.params;
        let g = &mut self.plan;
        let Some(path) = &g.path else {
            return DVec2::ZERO;
        };
        let (seg, s, _) = path.project(x, g.segment);
        g.segment = seg;
        let carrot = path.point_at(s + p.lookahead);
        out.lookahead = Some(carrot);
        out.f_att = apf::attractive_force(p.k_att, x, carrot);
        out.f_total = out.f_att + rep.total;
        Self::field_velocity(setup, env, x, out.f_total)
    }

    /// `hybrid`: the velocity toward a look-ahead target in sight, or the nearest velocity
    /// with no predicted conflict with a moving obstacle.
    fn hybrid_velocity(
        &mut self,
        setup: &PlannerSetup,
        env: &Environment,
        obs: &Observation,
        out: &mut StepOutput,
    ) -> DVec2 {
        self.yielding = false;
        let x = obs.position;
        let p = setup.params;
        let (dt, r) = (setup.dt, setup.radius);
        let goal = setup.goal;
        let g = &mut self.plan;
        let Some(path) = &g.path else {
            return DVec2::ZERO;
        };
        let (seg, s, _) = path.project(x, g.segment);
        g.segment = seg;
        // The farthest point up to `lookahead` ahead that the robot can reach in a straight
        // line (the path bends around corners; cutting one would graze it).
        let mut carrot = path.key_points[(seg + 1).min(path.key_points.len() - 1)];
        let mut ahead = p.lookahead;
        for _ in 0..6 {
            let c = path.point_at(s + ahead);
            if g.planner.segment_clear(x, c, 0.5 * p.inflation_margin) {
                carrot = c;
                break;
            }
            ahead *= 0.5;
        }
        out.lookahead = Some(carrot);
        let to = carrot - x;
        let cap = Self::moving_speed_cap(
            setup,
            env,
            x,
            to.normalize_or_zero(),
            setup.max_speed,
            // The hybrid always goes by the prediction (measured: no cost on any suite).
            MoverClearance::Predicted,
        );
        let d_goal = (goal - x).length();
        let speed = cap
            .min(d_goal / dt)
            .min(if (carrot - goal).length() < 1e-9 {
                f64::INFINITY
            } else {
                cap
            });
        let preferred = to.normalize_or_zero() * speed;
        out.f_att = to;
        out.f_total = preferred;
        // The moving obstacles that can come near within the horizon, with their velocities.
        let movers: Vec<(&Geom, DVec2)> = env
            .sensed_geoms()
            .filter(|(o, _)| o.is_moving())
            .map(|(o, g)| (g, o.velocity))
            .filter(|(g, v)| {
                let reach = (v.length() + cap) * p.prediction_horizon + r + PREDICTION_MARGIN;
                g.aabb().distance_to(x) <= reach
            })
            .collect();
        if movers.is_empty() {
            return preferred;
        }
        let conflict = |v: DVec2| -> Option<f64> {
            let n = (p.prediction_horizon / PREDICTION_STEP).ceil() as usize;
            for k in 0..=n {
                let t = k as f64 * PREDICTION_STEP;
                let at = x + v * t;
                for (m, u) in &movers {
                    if m.translated(*u * t).separation(at).distance < r + PREDICTION_MARGIN {
                        return Some(t);
                    }
                }
            }
            None
        };
        let statically_ok = |v: DVec2| env.sweep_free(x, x + v * (4.0 * dt).max(0.3), r, 0.0);
        if conflict(preferred).is_none() {
            return preferred;
        }
        // The nearest safe velocity among headings around the preferred one and three
        // speeds; if none is safe, the one whose first conflict is latest.
        let heading = if preferred.length() > 1e-9 {
            preferred.to_angle()
        } else {
            to.to_angle()
        };
        let mut best: Option<(DVec2, bool, f64, f64)> = None; // (v, safe, conflict time, cost)
        let mut consider = |v: DVec2| {
            if !statically_ok(v) {
                return;
            }
            let c = conflict(v);
            let cost = (v - preferred).length_squared();
            let (safe, t) = (c.is_none(), c.unwrap_or(f64::INFINITY));
            let better = match best {
                None => true,
                Some((_, bs, bt, bc)) => match (safe, bs) {
                    (true, false) => true,
                    (false, true) => false,
                    (true, true) => cost < bc,
                    (false, false) => t > bt + 1e-9 || ((t - bt).abs() <= 1e-9 && cost < bc),
                },
            };
            if better {
                best = Some((v, safe, t, cost));
            }
        };
        // Evading may take the full speed: the slow-down near movers caps the preferred
        // velocity only (a robot held at the cap could not outrun one that closes in).
        let vmax = setup.max_speed;
        for k in -8i32..=8 {
            let dir = DVec2::from_angle(heading + f64::from(k) * std::f64::consts::PI / 8.0);
            for share in [1.0, 0.6, 0.3] {
                consider(dir * vmax * share);
            }
        }
        consider(DVec2::ZERO);
        let v = best.map_or(DVec2::ZERO, |b| b.0);
        out.f_total = v;
        self.yielding = true;
        v
    }
}

/// Clearance the hybrid's shield keeps over the next step (m).
pub const SHIELD_MARGIN: f64 = 0.005;

/// Spacing of the plan points a waypoint escape considers (m).
const SIGHT_STEP: f64 = 0.05;

/// The farthest point of the plan's key-point polyline past arc length `from` (within twice
/// the detection circle's diameter of it) that the robot's disc at `x` reaches in a straight
/// line keeping `risk_margin` from everything sensed, or if none does, the step guard's margin
/// (a line the guard would stop on is no way out), and farther than `vt_reach`: its arc
/// length, the point and the margin.
fn plan_point_in_sight(
    setup: &PlannerSetup,
    env: &Environment,
    x: DVec2,
    path: &GlobalPath,
    from: f64,
) -> Option<(f64, DVec2, f64)> {
    let p = &setup.params;
    let end = path.length.min(from + 4.0 * p.detection_radius);
    if end <= from {
        return None;
    }
    let n = ((end - from) / SIGHT_STEP).ceil() as usize;
    let points: Vec<(f64, DVec2)> = (1..=n)
        .rev()
        .map(|k| {
            let at = from + (end - from) * k as f64 / n as f64;
            (at, path.point_at(at))
        })
        .filter(|(_, q)| (*q - x).length() > p.vt_reach)
        .collect();
    [p.risk_margin, guard_margin(env, x, setup.radius)]
        .iter()
        .find_map(|&margin| {
            points
                .iter()
                .find(|(_, q)| env.sweep_free(x, *q, setup.radius, margin))
                .map(|&(at, q)| (at, q, margin))
        })
}

/// The margin the step guard keeps at `x` ([`Environment::guard_margin`]).
fn guard_margin(env: &Environment, x: DVec2, r: f64) -> f64 {
    env.guard_margin(x, r, 0.0).unwrap_or(GUARD_MARGIN)
}

/// The hybrid's safety shield: the commanded velocity `v` if the robot's disc swept along it
/// for one step stays [`SHIELD_MARGIN`] clear of everything it knows (walls, the static map,
/// the sensed obstacles where they are now, and each moving one along its own motion over
/// the step: the robot's sweep relative to it); otherwise the nearest velocity that does
/// (headings every 11.25 degrees around `v`, four speeds), or standing still; if standing
/// still is not clear either (a mover closes in), the nearest that is at up to `max_speed`
/// in any heading. A plan that
/// grazes an obstacle, a look-ahead point that cuts a corner, an obstacle sensed since the
/// last plan, or a mover closing in can then slow or bend the robot, never run it into what
/// it knows.
pub(crate) fn shield(setup: &PlannerSetup, env: &Environment, x: DVec2, v: DVec2) -> DVec2 {
    let (r, dt) = (setup.radius, setup.dt);
    // The movers a step could meet: within the robot's and their own reach over it.
    let reach = r + SHIELD_MARGIN + (v.length() + setup.max_speed) * dt;
    let movers: Vec<(DVec2, &Geom)> = env
        .sensed_geoms()
        .filter(|(o, g)| {
            o.is_moving() && g.separation(x).distance < reach + o.velocity.length() * dt
        })
        .map(|(o, g)| (o.velocity, g))
        .collect();
    let free = |u: DVec2| {
        env.sweep_free(x, x + u * dt, r, SHIELD_MARGIN)
            && movers
                .iter()
                .all(|(w, g)| g.sweep_clear(x, x + (u - *w) * dt, r, SHIELD_MARGIN))
    };
    if free(v) {
        return v;
    }
    let speed = v.length();
    let heading = if speed > 1e-9 { v.to_angle() } else { 0.0 };
    let mut best: Option<(DVec2, f64)> = None;
    for k in 1..=16i32 {
        for sign in [1.0, -1.0] {
            let dir =
                DVec2::from_angle(heading + sign * f64::from(k) * std::f64::consts::PI / 16.0);
            for share in [1.0, 0.6, 0.3, 0.1] {
                let u = dir * speed * share;
                let cost = (u - v).length_squared();
                if best.is_some_and(|b| cost >= b.1) {
                    continue;
                }
                if free(u) {
                    best = Some((u, cost));
                }
            }
        }
    }
    // Slower along the same heading is the other choice.
    for share in [0.6, 0.3, 0.1] {
        let u = v * share;
        let cost = (u - v).length_squared();
        if best.is_none_or(|b| cost < b.1) && free(u) {
            best = Some((u, cost));
        }
    }
    if best.is_none() && !free(DVec2::ZERO) {
        // Nothing up to this speed is clear and standing still is not either (a mover
        // closes in): evade at up to `max_speed`, any heading, the nearest to `v`.
        for k in 0..32i32 {
            let dir = DVec2::from_angle(heading + f64::from(k) * std::f64::consts::PI / 16.0);
            for share in [1.0, 0.6, 0.3] {
                let u = dir * setup.max_speed * share;
                let cost = (u - v).length_squared();
                if best.is_none_or(|b| cost < b.1) && free(u) {
                    best = Some((u, cost));
                }
            }
        }
    }
    best.map_or(DVec2::ZERO, |b| b.0)
}

/// The polyline of `path` from arc length `s` (on segment `seg`) to `distance` farther.
fn polyline_ahead(path: &GlobalPath, seg: usize, s: f64, distance: f64) -> Vec<DVec2> {
    let mut at = path.point_at(s);
    let mut out = vec![at];
    let mut left = distance;
    for k in path.key_points.iter().skip(seg + 1) {
        let d = (*k - at).length();
        if d >= left {
            out.push(at + (*k - at) * (left / d.max(1e-12)));
            return out;
        }
        left -= d;
        out.push(*k);
        at = *k;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Planner;
    use crate::params::Params;
    use crate::step::Mode;
    use crate::world::{Bounds, Shape};

    fn setup(params: Params) -> PlannerSetup {
        PlannerSetup {
            bounds: Bounds {
                min: DVec2::ZERO,
                max: DVec2::new(40.0, 20.0),
            },
            static_map: Vec::new(),
            goal: DVec2::new(30.0, 10.0),
            radius: 0.25,
            max_speed: 1.0,
            goal_tolerance: 0.1,
            dt: 0.05,
            params,
        }
    }

    fn observe(step: u64, x: DVec2, obstacles: &[SensedObstacle]) -> Observation<'_> {
        Observation {
            step,
            time: step as f64 * 0.05,
            position: x,
            velocity: DVec2::ZERO,
            obstacles,
        }
    }

    fn disc(id: u32, c: DVec2, r: f64, v: DVec2) -> SensedObstacle {
        SensedObstacle {
            id,
            shape: Shape::Circle {
                center: c,
                radius: r,
            },
            velocity: v,
        }
    }

    /// The follower's first plan from `x`, with no repulsion; the repulsion for its next
    /// steps.
    fn first_plan(
        follower: &mut Follower,
        s: &PlannerSetup,
        env: &Environment,
        x: DVec2,
    ) -> Repulsion {
        let rep = Repulsion {
            total: DVec2::ZERO,
            terms: Vec::new(),
            min_clearance: s.params.rho0,
            static_clearance: s.params.rho0,
        };
        let mut out = StepOutput::default();
        follower
            .step(s, env, &observe(0, x, &[]), &rep, &mut out)
            .expect("a first plan");
        rep
    }

    fn replans(out: &StepOutput) -> Vec<ReplanReason> {
        out.events
            .iter()
            .filter_map(|e| match e {
                Event::Replanned { reason, .. } => Some(*reason),
                _ => None,
            })
            .collect()
    }

    #[test]
    fn fusion_waypoints_in_the_detection_circle_pull_with_the_goal() {
        let p = Params::default();
        let mut planner = Planner::new(Algorithm::Fusion, setup(p));
        let x = DVec2::new(5.0, 10.0);
        let out = planner.step(&observe(0, x, &[]));
        assert_eq!(replans(&out), vec![ReplanReason::Start]);
        assert_eq!(out.mode, Some(Mode::Fusion));
        let path = out.path.as_ref().expect("first plan");
        // On an empty world the plan is the straight line; waypoints every spacing.
        assert_eq!(path.key_points, vec![x, DVec2::new(30.0, 10.0)]);
        // The waypoints ahead within the detection radius pull (eq. 1 form, gain k_wp),
        // together with the goal.
        let inside: Vec<DVec2> = path
            .waypoints
            .iter()
            .copied()
            .filter(|w| {
                (*w - x).length() <= p.detection_radius
                    && (*w - x).length() >= p.waypoint_spacing - 1e-9
            })
            .collect();
        assert_eq!(
            out.attracting, inside,
            "passed waypoint (the start) excluded"
        );
        let expected = p.k_att * (DVec2::new(30.0, 10.0) - x)
            + inside.iter().map(|w| p.k_wp * (*w - x)).sum::<DVec2>();
        assert!(
            (out.f_att - expected).length() < 1e-9,
            "{} vs {expected}",
            out.f_att
        );
        assert!(
            (out.velocity.length() - 1.0).abs() < 1e-12,
            "capped at max_speed"
        );
    }

    #[test]
    fn deviation_detection_replans_fusion_dd_but_not_fusion() {
        let p = Params::default();
        let far = DVec2::new(10.0, 10.0 + p.deviation_alpha + 0.5);
        let near = DVec2::new(10.0, 10.0 + 0.5 * p.deviation_alpha);
        for (algorithm, expect) in [(Algorithm::FusionDd, true), (Algorithm::Fusion, false)] {
            let mut planner = Planner::new(algorithm, setup(p));
            planner.step(&observe(0, DVec2::new(5.0, 10.0), &[]));
            // Within alpha of the path: no replan (eq. 11 not satisfied).
            let later = (p.replan_interval_s / 0.05) as u64 + 1;
            let out = planner.step(&observe(later, near, &[]));
            assert!(replans(&out).is_empty(), "{algorithm}: {:?}", out.events);
            // Beyond alpha: fusion-dd replans from where it is; fusion keeps its plan.
            let out = planner.step(&observe(later + 1, far, &[]));
            let r = replans(&out);
            if expect {
                assert!(
                    matches!(r.as_slice(), [ReplanReason::Deviation { distance }] if *distance > p.deviation_alpha),
                    "{r:?}"
                );
                assert_eq!(out.path.as_ref().map(|p| p.key_points[0]), Some(far));
            } else {
                assert!(r.is_empty(), "{algorithm} never replans");
            }
        }
    }

    #[test]
    fn a_newly_seen_obstacle_on_the_path_triggers_a_replan() {
        let p = Params::default();
        let mut planner = Planner::new(Algorithm::FusionDd, setup(p));
        let x = DVec2::new(5.0, 10.0);
        planner.step(&observe(0, x, &[]));
        let later = (p.replan_interval_s / 0.05) as u64 + 1;
        // A static disc appears 2 m ahead on the path: blocked, replanned around it.
        let seen = [disc(7, DVec2::new(7.5, 10.0), 0.5, DVec2::ZERO)];
        let out = planner.step(&observe(later, x, &seen));
        assert_eq!(replans(&out), vec![ReplanReason::Blocked { obstacle: 7 }]);
        let path = out.path.expect("new plan");
        let g = Geom::new(&seen[0].shape).expect("disc");
        for w in path.key_points.windows(2) {
            assert!(
                g.sweep_clear(w[0], w[1], 0.25, 0.0),
                "the new plan avoids it"
            );
        }
        // Off the path (behind the robot): no replan.
        let mut planner = Planner::new(Algorithm::FusionDd, setup(p));
        planner.step(&observe(0, x, &[]));
        let behind = [disc(8, DVec2::new(2.0, 10.0), 0.5, DVec2::ZERO)];
        assert!(replans(&planner.step(&observe(later, x, &behind))).is_empty());
    }

    #[test]
    fn a_replan_that_finds_no_path_keeps_the_plan() {
        let p = Params::default();
        let mut planner = Planner::new(Algorithm::FusionDd, setup(p));
        let x = DVec2::new(5.0, 10.0);
        planner.step(&observe(0, x, &[]));
        let later = (p.replan_interval_s / 0.05) as u64 + 1;
        // A wall across the whole world appears ahead: the blocked-path replan finds no path.
        let wall = [SensedObstacle {
            id: 9,
            shape: Shape::Rect {
                center: DVec2::new(7.5, 10.0),
                half_extents: DVec2::new(0.2, 10.0),
                angle: 0.0,
            },
            velocity: DVec2::ZERO,
        }];
        let out = planner.step(&observe(later, x, &wall));
        assert!(out.give_up.is_none(), "{:?}", out.give_up);
        assert!(
            out.events.iter().any(|e| matches!(
                e,
                Event::ReplanFailed { reason: ReplanReason::Blocked { obstacle: 9 }, error, .. }
                    if error.contains("no path")
            )),
            "{:?}",
            out.events
        );
        assert!(out.velocity.length() > 0.0, "it keeps following its plan");
        // Tried again only after replan_interval_s.
        let out = planner.step(&observe(later + 1, x, &wall));
        assert!(
            !out.events
                .iter()
                .any(|e| matches!(e, Event::ReplanFailed { .. }))
        );
    }

    #[test]
    fn a_waypoint_escape_goes_on_until_the_robot_is_nearer_the_goal_than_the_minimum() {
        // A pocket open away from the goal: the plan leads out backwards and around, and
        // the goal's pull would lead back in from anywhere on the way out.
        let p = Params::default();
        let mut s = setup(p);
        let wall = |center: DVec2, half_extents: DVec2| Shape::Rect {
            center,
            half_extents,
            angle: 0.0,
        };
        s.static_map = vec![
            wall(DVec2::new(8.25, 10.0), DVec2::new(0.25, 2.25)),
            wall(DVec2::new(6.5, 12.0), DVec2::new(1.5, 0.25)),
            wall(DVec2::new(6.5, 8.0), DVec2::new(1.5, 0.25)),
        ];
        let env = Environment::new(s.bounds, s.static_map.clone());
        let mut follower = Follower::new(Algorithm::FusionDd, &s);
        let minimum = DVec2::new(7.3, 10.0);
        let floor = (s.goal - minimum).length() - p.rho0;
        let rep = first_plan(&mut follower, &s, &env, minimum);
        let mut out = StepOutput::default();
        let mut target = follower
            .escape_to_waypoint(&s, &env, minimum, &mut out)
            .expect("the way out is in sight");
        let mut x = minimum;
        let mut chained = 0;
        for step in 1..50 {
            assert!(env.sweep_free(x, target, s.radius, 0.0), "{x} -> {target}");
            // The robot arrives at the target.
            x = target;
            let mut out = StepOutput::default();
            follower
                .step(&s, &env, &observe(step, x, &[]), &rep, &mut out)
                .expect("a step");
            match &out.virtual_target {
                Some(next) => {
                    assert!(
                        (s.goal - x).length() >= floor,
                        "goes on only while not rho0 nearer the goal"
                    );
                    assert!(out.events.iter().any(|e| matches!(
                        e,
                        Event::VirtualTargetPlaced { reason, .. } if reason.contains("goes on")
                    )));
                    target = next.point;
                    chained += 1;
                }
                None => {
                    assert!((s.goal - x).length() < floor, "released at {x}");
                    break;
                }
            }
        }
        assert!(out_of_pocket(x), "{x}");
        assert!(chained >= 1, "the way out takes more than one line");

        fn out_of_pocket(x: DVec2) -> bool {
            x.x > 8.5 || x.y > 12.25 || x.y < 7.75
        }
    }

    #[test]
    fn the_shield_moves_a_robot_out_of_a_closing_movers_way() {
        // A slow command (or none) with a disc 2 cm off, closing at 0.8 m/s from behind:
        // nothing at that speed, and not standing still, is clear of it; at up to
        // `max_speed` some heading is, and the shield takes the nearest.
        let s = setup(Params::default());
        let mut env = Environment::new(s.bounds, Vec::new());
        let x = DVec2::new(5.0, 10.0);
        let mover = [disc(7, DVec2::new(4.43, 10.0), 0.3, DVec2::new(0.8, 0.0))];
        env.set_sensed(&mover);
        let (_, geom) = env.sensed_geoms().next().expect("the mover");
        for v in [DVec2::ZERO, DVec2::new(0.1, 0.0)] {
            let u = shield(&s, &env, x, v);
            assert!(u.length() > v.length(), "{v} -> {u}");
            assert!(geom.sweep_clear(
                x,
                x + (u - mover[0].velocity) * s.dt,
                s.radius,
                SHIELD_MARGIN
            ));
        }
        // With no mover, standing still stays standing still.
        let env = Environment::new(s.bounds, Vec::new());
        assert_eq!(shield(&s, &env, x, DVec2::ZERO), DVec2::ZERO);
    }

    #[test]
    fn the_shield_sweeps_the_step_relative_to_a_closing_mover() {
        // A disc 5 cm from the robot's disc, closing at 1 m/s: a step of 0.5 m/s toward it
        // clears it where it is now, but not where it will be.
        let s = setup(Params::default());
        let mut env = Environment::new(s.bounds, Vec::new());
        let x = DVec2::new(5.0, 10.0);
        let mover = [disc(7, DVec2::new(5.6, 10.0), 0.3, DVec2::new(-1.0, 0.0))];
        env.set_sensed(&mover);
        let v = DVec2::new(0.5, 0.0);
        assert!(env.sweep_free(x, x + v * s.dt, s.radius, SHIELD_MARGIN));
        let u = shield(&s, &env, x, v);
        assert_ne!(u, v);
        let (_, geom) = env.sensed_geoms().next().expect("the mover");
        assert!(geom.sweep_clear(
            x,
            x + (u - mover[0].velocity) * s.dt,
            s.radius,
            SHIELD_MARGIN
        ));
    }

    #[test]
    fn a_waypoint_escape_gives_way_to_a_mover() {
        let p = Params::default();
        let s = setup(p);
        let mut env = Environment::new(s.bounds, Vec::new());
        let mut follower = Follower::new(Algorithm::FusionDd, &s);
        let x = DVec2::new(5.0, 10.0);
        let rep = first_plan(&mut follower, &s, &env, x);
        let mut out = StepOutput::default();
        let target = follower
            .escape_to_waypoint(&s, &env, x, &mut out)
            .expect("the plan's waypoints are in sight in an empty world");
        assert!((target - x).length() > p.vt_reach);
        // Nothing near: the robot heads for it, the repulsion ignored.
        let mut out = StepOutput::default();
        follower
            .step(&s, &env, &observe(1, x, &[]), &rep, &mut out)
            .expect("a step");
        assert_eq!(out.virtual_target.as_ref().map(|v| v.point), Some(target));
        // A mover within slow_radius: the field takes over again.
        // Off the straight line to the target, so that only its nearness counts.
        let mover = [disc(3, DVec2::new(6.0, 11.5), 0.3, DVec2::new(0.0, 0.5))];
        env.set_sensed(&mover);
        let mut out = StepOutput::default();
        follower
            .step(&s, &env, &observe(2, x, &mover), &rep, &mut out)
            .expect("a step");
        assert!(out.virtual_target.is_none());
        assert!(out.events.iter().any(|e| matches!(
            e,
            Event::VirtualTargetReleased { reason, .. } if reason.contains("moving obstacle")
        )));
    }

    #[test]
    fn the_speed_cap_shrinks_only_near_movers_ahead_or_closing_in() {
        let p = Params::default();
        let s = setup(p);
        let mut env = Environment::new(s.bounds, Vec::new());
        let cap = |env: &mut Environment, sensed: &[SensedObstacle]| {
            env.set_sensed(sensed);
            Follower::moving_speed_cap(
                &s,
                env,
                DVec2::new(5.0, 10.0),
                DVec2::X,
                s.max_speed,
                MoverClearance::Present,
            )
        };
        let ahead = [disc(1, DVec2::new(6.25, 10.0), 0.5, DVec2::new(0.0, 0.3))];
        // Clearance 0.5 m of slow_radius 2 m: a quarter of max_speed, above slow_min.
        let c = cap(&mut env, &ahead);
        assert!((c - 0.25_f64.max(p.slow_min)).abs() < 1e-9, "{c}");
        // Behind the robot and moving away: no slow-down.
        let behind = [disc(1, DVec2::new(3.75, 10.0), 0.5, DVec2::new(-0.5, 0.0))];
        assert_eq!(cap(&mut env, &behind), 1.0);
        // Behind but closing in: slowed.
        let chasing = [disc(1, DVec2::new(3.75, 10.0), 0.5, DVec2::new(0.5, 0.0))];
        assert!(cap(&mut env, &chasing) < 1.0);
    }

    #[test]
    fn the_speed_cap_predicts_the_closest_approach_over_the_horizon() {
        let p = Params::default();
        let x = DVec2::new(5.0, 10.0);
        let cap = |p: Params, sensed: &[SensedObstacle], speed: f64| {
            let s = setup(p);
            let mut env = Environment::new(s.bounds, Vec::new());
            env.set_sensed(sensed);
            Follower::moving_speed_cap(&s, &env, x, DVec2::X, speed, MoverClearance::Predicted)
        };
        // Head-on, 3.25 m of clearance (beyond slow_radius), closing at 1 m/s: now it does
        // not slow the robot, but within the 2 s horizon the two would meet.
        let head_on = [disc(1, DVec2::new(9.0, 10.0), 0.5, DVec2::new(-1.0, 0.0))];
        let now_only = Params {
            prediction_horizon: 0.0,
            ..p
        };
        assert_eq!(cap(now_only, &head_on, 1.0), 1.0);
        let predicted = cap(p, &head_on, 1.0);
        assert!(predicted < 0.9, "{predicted}");
        // Slowing down gains clearance here (the two meet later and farther apart), and the
        // speed taken is no faster than its own prediction allows.
        let s = setup(p);
        let clearance = |speed: f64| {
            let u = DVec2::new(-1.0, 0.0) - DVec2::X * speed;
            let rel = DVec2::new(4.0, 0.0);
            let t = (-rel.dot(u) / u.length_squared()).clamp(0.0, p.prediction_horizon);
            (rel + u * t).length() - 0.5 - s.radius
        };
        assert!(clearance(predicted) > clearance(1.0) + Follower::GAIN);
        let allowed = (clearance(predicted) / p.slow_radius).clamp(p.slow_min, 1.0);
        assert!(predicted <= allowed + 1e-9, "{predicted} {allowed}");
        // The same mover crossing far ahead, moving away sideways: no slow-down.
        let crossing = [disc(1, DVec2::new(9.0, 12.0), 0.5, DVec2::new(0.0, 1.0))];
        assert_eq!(cap(p, &crossing, 1.0), 1.0);
        // A slower request is kept when its own prediction allows it.
        assert_eq!(cap(p, &head_on, 0.2), 0.2);
        // Never below slow_min of max_speed, whatever the prediction.
        for v in [-2.0, -0.5, 0.5] {
            let on_top = [disc(1, DVec2::new(5.8, 10.0), 0.5, DVec2::new(v, 0.0))];
            assert!(cap(p, &on_top, 1.0) >= p.slow_min - 1e-9);
        }
    }

    #[test]
    fn the_hybrid_leaves_the_way_of_a_mover_on_collision_course() {
        let p = Params::default();
        let s = setup(p);
        let (dt, r) = (s.dt, s.radius);
        let mut planner = Planner::new(Algorithm::Hybrid, s);
        let mut x = DVec2::new(5.0, 10.0);
        planner.step(&observe(0, x, &[]));
        // A disc 3 m ahead comes straight at the robot at 1 m/s, along the robot's way. In a
        // closed loop of 4 s (the disc moving on, the robot by its commands): never touched,
        // and the robot leaves the line to let it pass (it may first slow down: the speed cap
        // near movers; the evasion does the rest).
        let (mut c, v_o) = (DVec2::new(8.0, 10.0), DVec2::new(-1.0, 0.0));
        let mut aside: f64 = 0.0;
        for k in 1..=80u64 {
            let mover = [disc(1, c, 0.5, v_o)];
            let out = planner.step(&observe(k, x, &mover));
            x += out.velocity * dt;
            c += v_o * dt;
            assert!((c - x).length() > 0.5 + r, "touched at step {k}: {x} {c}");
            aside = aside.max((x.y - 10.0).abs());
        }
        assert!(aside > 0.5, "it steps aside: {aside}");
        assert!(c.x < x.x, "the disc has passed");
    }

    #[test]
    fn astar_follows_the_key_points_exactly() {
        let p = Params::default();
        let mut s = setup(p);
        s.static_map = vec![Shape::Rect {
            center: DVec2::new(15.0, 10.0),
            half_extents: DVec2::new(1.0, 6.0),
            angle: 0.0,
        }];
        let mut planner = Planner::new(Algorithm::AStar, s);
        let mut x = DVec2::new(5.0, 10.0);
        let out = planner.step(&observe(0, x, &[]));
        let keys = out.path.expect("plan").key_points;
        assert!(keys.len() >= 3, "around the wall: {keys:?}");
        let mut visited = vec![x];
        for k in 1..2000 {
            let out = planner.step(&observe(k, x, &[]));
            x += out.velocity * 0.05;
            visited.push(x);
            if (x - DVec2::new(30.0, 10.0)).length() < 1e-9 {
                break;
            }
        }
        for key in &keys {
            assert!(
                visited.iter().any(|v| (*v - *key).length() < 1e-9),
                "key point {key} visited"
            );
        }
    }
}
