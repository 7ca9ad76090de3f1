//! `fusion` and `fusion-dd` (Ju et al., steps 1-3): the goal and every waypoint ahead inside
//! the detection circle attract (eq. 1 form), obstacles repel as in T-APF (eq. 4); and, with
//! `fusion_escape`, the escape from a local minimum along the plan ([`Follower::escape_to_waypoint`]).
//! The field's velocity ([`Follower::field_velocity`]) is shared with `fusion-lookahead`.

use glam::DVec2;

use super::Follower;
use crate::field::{self as apf, Repulsion, corridor_margin};
use crate::global::GlobalPath;
use crate::safety::{self, MoverClearance};
use crate::step::{Event, Observation, Placement, PlannerSetup, Released, StepOutput};
use crate::world::{Body, Environment, GUARD_MARGIN};

/// A `fusion_escape` in progress: the plan point driven to, and the distance from the goal
/// the robot must get below before the field takes over again.
#[derive(Debug, Clone)]
pub(super) struct WaypointEscape {
    pub(super) point: DVec2,
    /// Its arc length along the plan's key-point polyline.
    pub(super) at: f64,
    pub(super) reason: String,
    /// The clearance the line to it was found with.
    pub(super) margin: f64,
    /// The minimum's distance from the goal less `rho0`.
    pub(super) floor: f64,
    /// How the escape goes.
    pub(super) way: EscapeWay,
}

/// How a fusion's escape from a local minimum goes ([`WaypointEscape::way`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum EscapeWay {
    /// A straight line to the point, a plan point in sight (or the goal itself, straight
    /// in); passed within `vt_reach`, then on to the next.
    Line,
    /// The point is the start of a straight approach to a goal with little room (or a point
    /// on the way round to one): landed on, not passed within `vt_reach`; from it, straight
    /// in. `legs`: the approach legs driven so far (a leg round an obstacle, then the start).
    Approach { legs: u8 },
    /// Along the plan itself (a look-ahead point on it in sight), not a straight line to one
    /// of its points: a second minimum where one was already escaped from.
    Along,
}

/// The approach legs an escape drives at most before it leaves a tight goal to the field.
const MAX_APPROACH_LEGS: u8 = 3;

impl Follower {
    /// `fusion_escape`, on a local minimum of `fusion` or `fusion-dd`: the farthest waypoint
    /// ahead on the plan that the robot's disc reaches in a straight line keeping
    /// `risk_margin` from everything sensed (the collision-risk judgement; if none does, the
    /// farthest with no margin) becomes a virtual target, driven to with the repulsion
    /// ignored. Once it is reached the escape goes on to the next such point while the robot
    /// is not `rho0` nearer the goal than the minimum was (the leave condition of Lumelsky and
    /// Stepanov's Bug algorithms, by the repulsion's range): short of that, the goal's pull
    /// can lead back into the same basin, as it does behind a pocket the plan leads around.
    ///
    /// Near a goal with less room than `risk_margin` that is not in straight sight keeping
    /// its own room, the escape goes first to the start of a straight approach to it, as the
    /// virtual-target planners' does ([`apf::approach`]): the plan's points lead in
    /// past the corners of a gap the disc fits by centimetres, from where no straight line
    /// goes in.
    /// `None` when no point of the plan ahead is in straight sight.
    pub fn escape_to_waypoint(
        &mut self,
        setup: &PlannerSetup,
        env: &Environment,
        obs: &Observation,
        out: &mut StepOutput,
    ) -> Option<DVec2> {
        let x = obs.position;
        let g = &mut self.plan;
        let path = g.path.as_ref()?;
        let from = path.project(x, g.segment).1;
        let body = setup.body(obs.heading);
        let floor = (setup.goal - x).length() - setup.params.rho0;
        if let Some(a) = apf::approach(
            env,
            x,
            setup.goal,
            body,
            &setup.params,
            setup.params.risk_margin,
        ) && let Some(point) = a.point()
        {
            let reason = format!(
                "{}: {}",
                self.algorithm,
                a.reason((setup.goal - x).length())
            );
            return Some(self.begin_escape(
                WaypointEscape {
                    point,
                    at: from,
                    reason,
                    margin: GUARD_MARGIN,
                    floor,
                    way: EscapeWay::Approach { legs: 1 },
                },
                Placement::Approach,
                out,
            ));
        }
        let (at, point, margin) = plan_point_in_sight(setup, env, x, body, path, from)?;
        let reason = format!(
            "{}: local minimum; plan point {:.2} m ahead in straight sight, repulsion ignored",
            self.algorithm,
            (point - x).length()
        );
        Some(self.begin_escape(
            WaypointEscape {
                point,
                at,
                reason,
                margin,
                floor,
                way: EscapeWay::Line,
            },
            Placement::PlanPoint,
            out,
        ))
    }

    /// Starts `escape`: says where it goes (`kind`) and keeps it; returns its point.
    fn begin_escape(
        &mut self,
        escape: WaypointEscape,
        kind: Placement,
        out: &mut StepOutput,
    ) -> DVec2 {
        let point = escape.point;
        out.events.push(Event::VirtualTargetPlaced {
            point,
            kind,
            reason: escape.reason.clone(),
        });
        self.plan.escape = Some(escape);
        point
    }

    /// `fusion_escape` at a second minimum where the robot already was at one (within
    /// `min_window_travel`: the straight line to a plan point led back), or with no plan point
    /// in straight sight: the escape follows the plan itself, toward a look-ahead point on it
    /// in straight sight (as the hybrid does), the repulsion ignored, until the robot is `rho0`
    /// nearer the goal than the minimum was. `None` without a plan.
    /// `why` says what led here (the machine's rule), for the event.
    pub fn escape_along_plan(
        &mut self,
        setup: &PlannerSetup,
        env: &Environment,
        obs: &Observation,
        why: &str,
        out: &mut StepOutput,
    ) -> Option<DVec2> {
        let x = obs.position;
        let point = self.lookahead_point(setup, env, x)?;
        let reason = format!(
            "{}: {why}; along the plan, repulsion ignored, until rho0 nearer the goal",
            self.algorithm
        );
        Some(self.begin_escape(
            WaypointEscape {
                point,
                at: 0.0,
                reason,
                margin: GUARD_MARGIN,
                floor: (setup.goal - x).length() - setup.params.rho0,
                way: EscapeWay::Along,
            },
            Placement::PlanPoint,
            out,
        ))
    }

    /// A step of an escape along the plan: toward its look-ahead point at full speed (the
    /// cap near movers applies), the repulsion ignored; `None` once released, when the robot
    /// is `rho0` nearer the goal than the minimum was or a mover is within `slow_radius`
    /// (the fused field goes on from the waypoint nearest the robot).
    fn along_step(
        &mut self,
        setup: &PlannerSetup,
        env: &Environment,
        x: DVec2,
        out: &mut StepOutput,
    ) -> Option<DVec2> {
        let p = setup.params;
        let escape = self.plan.escape.as_ref()?;
        let (old, floor) = (escape.point, escape.floor);
        let release = if (setup.goal - x).length() < floor {
            Some(Released::Reached)
        } else if env
            .sensed_geoms()
            .any(|(o, g)| o.is_moving() && g.separation(x).distance - setup.radius < p.slow_radius)
        {
            Some(Released::MoverNear)
        } else {
            None
        };
        let point = match release {
            Some(_) => None,
            None => self.lookahead_point(setup, env, x),
        };
        let g = &mut self.plan;
        let Some(point) = point else {
            g.escape = None;
            if let Some(path) = &g.path {
                g.next_waypoint = nearest_waypoint(path, g.next_waypoint, x);
            }
            out.events.push(Event::VirtualTargetReleased {
                point: old,
                reason: release.unwrap_or(Released::Reached),
            });
            return None;
        };
        let escape = g.escape.as_mut()?;
        escape.point = point;
        out.lookahead = Some(point);
        out.virtual_target = Some(crate::step::VirtualTarget {
            point,
            reason: escape.reason.clone(),
            goal_pulls: false,
        });
        let speed = setup.max_speed.min((setup.goal - x).length() / setup.dt);
        out.f_att = (point - x).normalize_or_zero() * speed / p.force_to_speed;
        out.f_total = out.f_att;
        Some(Self::field_velocity(setup, env, x, out.f_total))
    }

    /// The step of an escape in progress: the pull of its point alone (eq. 1), at the speed
    /// the cap allows; to an approach's start, the virtual-target planners' pull, landing on
    /// it.
    fn escape_velocity(
        setup: &PlannerSetup,
        env: &Environment,
        x: DVec2,
        escape: &WaypointEscape,
        out: &mut StepOutput,
    ) -> DVec2 {
        out.virtual_target = Some(crate::step::VirtualTarget {
            point: escape.point,
            reason: escape.reason.clone(),
            goal_pulls: false,
        });
        let p = &setup.params;
        out.f_att = apf::attractive_force(p.k_att, x, escape.point);
        out.f_total = out.f_att;
        if matches!(escape.way, EscapeWay::Approach { .. }) {
            // The virtual-target planners' pull to an approach's start (`vt_gain`), at most
            // the speed that lands on it this step.
            let d = (escape.point - x).length();
            let pull = out.f_att.length().max(p.k_att) * p.vt_gain;
            let land = d / (setup.dt * p.force_to_speed);
            out.f_total = (escape.point - x).normalize_or_zero() * pull.min(land);
        }
        Self::field_velocity(setup, env, x, out.f_total)
    }

    /// Which clearance the speed cap near movers of `astar` and the fusions goes by
    /// (`followers_predict_movers`; the hybrid always predicts).
    pub(super) fn mover_clearance(setup: &PlannerSetup) -> MoverClearance {
        if setup.params.followers_predict_movers {
            MoverClearance::Predicted
        } else {
            MoverClearance::Present
        }
    }

    pub(super) fn field_velocity(
        setup: &PlannerSetup,
        env: &Environment,
        x: DVec2,
        f: DVec2,
    ) -> DVec2 {
        let speed = safety::speed_cap(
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
    pub(super) fn fusion_field(
        &mut self,
        setup: &PlannerSetup,
        env: &Environment,
        obs: &Observation,
        rep: &Repulsion,
        out: &mut StepOutput,
    ) -> DVec2 {
        let (x, body) = (obs.position, setup.body(obs.heading));
        let p = setup.params;
        if self
            .plan
            .escape
            .as_ref()
            .is_some_and(|e| e.way == EscapeWay::Along)
            && let Some(v) = self.along_step(setup, env, x, out)
        {
            return v;
        }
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
            // An approach's start is where the straight way in begins: reached only on it
            // (within 1 cm; 5 cm for a differential robot), as the virtual-target planners
            // land on theirs.
            let on: f64 = if setup.drive.is_some() { 0.05 } else { 0.01 };
            if let EscapeWay::Approach { legs } = escape.way
                && d <= on.min(p.vt_reach)
            {
                // On it: straight in while the line keeps the goal's room; else the next leg
                // of the way in; else the field.
                let goal = setup.goal;
                let inward = body.facing_along(x, goal);
                let tight = corridor_margin(env, x, goal, body, p.risk_margin);
                let next = if env.body_sweep_free(x, goal, inward, tight) {
                    Some((
                        goal,
                        tight,
                        false,
                        "straight in to the goal, keeping its room".into(),
                    ))
                } else if legs < MAX_APPROACH_LEGS {
                    apf::approach(env, x, goal, body, &p, p.risk_margin).and_then(|a| {
                        let point = a.point()?;
                        Some((point, GUARD_MARGIN, true, a.reason((goal - x).length())))
                    })
                } else {
                    None
                };
                match next {
                    Some((next, margin, approach, why)) => {
                        escape.point = next;
                        escape.margin = margin;
                        escape.way = if approach {
                            EscapeWay::Approach { legs: legs + 1 }
                        } else {
                            EscapeWay::Line
                        };
                        escape.reason = format!("{}: {why}", self.algorithm);
                        out.events.push(Event::VirtualTargetReleased {
                            point,
                            reason: Released::Reached,
                        });
                        out.events.push(Event::VirtualTargetPlaced {
                            point: next,
                            kind: Placement::Approach,
                            reason: escape.reason.clone(),
                        });
                    }
                    None => release = Some(Released::Reached),
                }
            } else if !matches!(escape.way, EscapeWay::Approach { .. })
                && d < p.vt_reach
                && point != setup.goal
            {
                // An escape to the goal itself goes on until the run ends there: released
                // within `vt_reach`, the repulsion of a tight goal's walls would push the
                // robot back out.
                // Reached: on to the next plan point in sight while the robot is not yet
                // `rho0` nearer the goal than the minimum was; with none in sight yet, on to
                // the point itself (round a corner of the plan).
                let to_goal = (setup.goal - x).length();
                let next = (to_goal >= escape.floor)
                    .then(|| plan_point_in_sight(setup, env, x, body, path, escape.at))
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
                            reason: Released::Reached,
                        });
                        out.events.push(Event::VirtualTargetPlaced {
                            point: next,
                            kind: Placement::PlanPointOn,
                            reason: escape.reason.clone(),
                        });
                    }
                    None if to_goal >= escape.floor && d > setup.max_speed * setup.dt => {}
                    None => release = Some(Released::Reached),
                }
            } else if !env.body_sweep_free(
                x,
                point,
                body,
                escape
                    .margin
                    .min(guard_margin(env, x, body.facing_along(x, point))),
            ) {
                // Something was sensed on the way: the fused field takes over again.
                release = Some(Released::OutOfSight);
            } else if mover_near() {
                release = Some(Released::MoverNear);
            }
            if let Some(why) = release {
                g.escape = None;
                // The fused field goes on from the waypoint nearest the escape's point.
                g.next_waypoint = nearest_waypoint(path, g.next_waypoint, point);
                out.events
                    .push(Event::VirtualTargetReleased { point, reason: why });
            } else {
                g.segment = path.project(x, g.segment).0;
                return Self::escape_velocity(setup, env, x, escape, out);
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
}

/// The waypoint from `from` on nearest `near` (`from` itself when none is left): where the
/// fused field goes on after an escape.
fn nearest_waypoint(path: &GlobalPath, from: usize, near: DVec2) -> usize {
    let w = &path.waypoints;
    (from.min(w.len())..w.len())
        .min_by(|a, b| (w[*a] - near).length().total_cmp(&(w[*b] - near).length()))
        .unwrap_or(from)
}

/// Spacing of the plan points a waypoint escape considers (m).
const SIGHT_STEP: f64 = 0.05;

/// The farthest point of the plan's key-point polyline past arc length `from` (within twice
/// the detection circle's diameter of it) that the robot's disc at `x` reaches in a straight
/// line keeping `risk_margin` from everything sensed, or if none does, the step guard's margin
/// (a line the guard would stop on is no way out), and farther than `vt_reach` (the goal at
/// any distance); near a goal that leaves less room than the margin, the goal's own room
/// (less a millimetre) is the margin: its arc length, the point and the margin the line was
/// found with (the one the escape holds it to afterwards).
fn plan_point_in_sight(
    setup: &PlannerSetup,
    env: &Environment,
    x: DVec2,
    body: Body<'_>,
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
        .filter(|(_, q)| (*q - x).length() > p.vt_reach || *q == setup.goal)
        .collect();
    // Near a goal that leaves the robot less room than the margin, the margin is what the
    // goal itself leaves (less a millimetre): a line into a tight goal is a way out, not a
    // risk (the risk judgement's corridor rule).
    let tight = corridor_margin(env, x, setup.goal, body, p.risk_margin);
    let near_goal = |q: DVec2| (q - setup.goal).length() < p.rho0;
    [p.risk_margin, guard_margin(env, x, body)]
        .iter()
        .find_map(|&margin| {
            points.iter().find_map(|&(at, q)| {
                let m = if near_goal(q) {
                    margin.min(tight)
                } else {
                    margin
                };
                env.body_sweep_free(x, q, body, m).then_some((at, q, m))
            })
        })
}

/// The margin the step guard keeps at `x` ([`Environment::guard_margin`]).
fn guard_margin(env: &Environment, x: DVec2, body: Body<'_>) -> f64 {
    env.body_guard_margin(x, body, 0.0).unwrap_or(GUARD_MARGIN)
}
