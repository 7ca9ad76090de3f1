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
//! `astar`, the survey's baseline: the machine applies [`crate::safety`] to their steps.
//!
//! | file | what |
//! |---|---|
//! | `mod.rs` | [`Follower`]: the plan, when to replan (eq. 11, blocked paths), `astar`'s key points |
//! | `fusion.rs` | `fusion`, `fusion-dd` and their escape along the plan |
//! | `lookahead.rs` | `fusion-lookahead` |
//! | `hybrid.rs` | `hybrid`'s look-ahead and its choice among predicted conflicts |

use glam::DVec2;

use crate::field::Repulsion;
use crate::global::{GlobalPath, GlobalPlanner, ReplanReason};
use crate::step::{Algorithm, Event, GiveUp, Observation, PlannerSetup, Released, StepOutput};
use crate::world::{Aabb, Body, Environment, Geom, SensedObstacle};

mod fusion;
mod hybrid;
mod lookahead;
#[cfg(test)]
pub(crate) mod tests;

use fusion::WaypointEscape;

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
    /// Static obstacles remembered since the last plan (they are not in it), sorted.
    unplanned: Vec<u32>,
    /// `fusion_escape`: the waypoint the robot heads for, repulsion ignored, after a local
    /// minimum (fusion and fusion-dd).
    escape: Option<WaypointEscape>,
    /// Known cells cleared in all, when the static map changed since the last plan.
    map_cleared: Option<u32>,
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
                )
                .with_footprint(setup.footprint.clone())
                .with_map_cell(setup.map_cell),
                path: None,
                next_waypoint: 0,
                segment: 0,
                next_key: 1,
                last_plan_time: f64::NEG_INFINITY,
                unplanned: Vec::new(),
                escape: None,
                map_cleared: None,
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

    /// The static map changed: the laser found `cells` known cells empty in all, and the map
    /// is `static_map` from now on. The hybrid replans for it at its next step
    /// ([`ReplanReason::MapCleared`]); the others plan on the new map when they next plan for
    /// a reason of their own (`fusion-dd`: a blocked path, eq. 11, a local minimum). Measured
    /// on 30 `stale-map --removed 3` buildings: a replan for each clearing made fusion-dd
    /// reach 17 (its waypoint escape and progress along the plan reset every scan), one a
    /// `replan_interval_s` 20, none 26; the hybrid 30 either way, 27 when held to the
    /// interval.
    pub fn set_static_map(&mut self, static_map: &[crate::world::Shape], cells: u32) {
        self.plan.planner.set_static_map(static_map);
        self.plan.map_cleared = Some(cells);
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
        if obs.scan.is_some() {
            // A laser's picture is the memory: what it cleared or forgot is not planned
            // around any more.
            g.planner.forget_unseen(obs.obstacles);
        }
        let new = g.planner.remember(obs.obstacles);
        if g.path.is_some() {
            let before = g.unplanned.len();
            g.unplanned.extend(new);
            if g.unplanned.len() > before {
                g.unplanned.sort_unstable();
                g.unplanned.dedup();
            }
        }
        let reason = if g.path.is_none() {
            Some(ReplanReason::Start)
        } else if self.algorithm == Algorithm::Hybrid
            && let Some(cells) = g.map_cleared
        {
            Some(ReplanReason::MapCleared { cells })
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
                    self.plan.map_cleared = None;
                }
                done => done?,
            }
        }
        let v = match self.algorithm {
            Algorithm::AStar => self.follow_key_points(setup, x),
            Algorithm::Fusion | Algorithm::FusionDd => self.fusion_field(setup, env, obs, rep, out),
            Algorithm::FusionLookahead => self.lookahead_field(setup, env, x, rep, out),
            _ => {
                let v = self.hybrid_velocity(setup, env, obs, out);
                let safe = crate::safety::shield(setup, env, x, obs.heading, v);
                let safe = crate::safety::turn_rather_than_stand(setup, env, v, safe);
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
        let body = setup.body(obs.heading);
        let blocks = |geom: &Geom| {
            ahead.windows(2).any(|w| {
                !body
                    .facing_along(w[0], w[1])
                    .sweep_clear(geom, w[0], w[1], 0.0)
            })
        };
        for (o, geom) in env.sensed_geoms().filter(|_| p.replan_blocked) {
            let candidate = if o.is_moving() {
                // The hybrid predicts movers and avoids them locally; only slow ones (which
                // will not clear the path soon) make it replan.
                self.algorithm != Algorithm::Hybrid || o.velocity.length() < 0.1
            } else {
                g.unplanned.binary_search(&o.id).is_ok()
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
        g.map_cleared = None;
        if let Some(escape) = g.escape.take() {
            out.events.push(Event::VirtualTargetReleased {
                point: escape.point,
                reason: Released::Replanned,
            });
        }
        Ok(())
    }

    /// The look-ahead point on the plan (the hybrid's, and the fusions' escape along the
    /// plan): the farthest up to `lookahead` ahead of the robot's projection that the robot
    /// reaches in a straight line (halving five times), else the next key point; the robot's
    /// segment is updated. `None` without a plan. The line keeps half the margin from what the
    /// plan knew, and does not pass through the static obstacles `env` has remembered since
    /// (a laser marks a wall cell by cell as it comes into view: a look-ahead through what
    /// was seen after the plan leads the robot at it until the next replan).
    fn lookahead_point(
        &mut self,
        setup: &PlannerSetup,
        env: &Environment,
        x: DVec2,
    ) -> Option<DVec2> {
        let p = &setup.params;
        let g = &mut self.plan;
        let path = g.path.as_ref()?;
        let (seg, s, _) = path.project(x, g.segment);
        g.segment = seg;
        let margin = 0.5 * p.inflation_margin;
        let body = setup.body(0.0);
        let unplanned = &g.unplanned;
        // Not through them (no margin: a doorway the plan passes with less than the margin
        // to spare is marked again, a cell or two off, scan after scan).
        let clear_of_fresh = |c: DVec2, body: Body<'_>| {
            let swept = Aabb {
                min: x.min(c) - DVec2::splat(body.radius),
                max: x.max(c) + DVec2::splat(body.radius),
            };
            let b = body.facing_along(x, c);
            unplanned.is_empty()
                || env
                    .sensed_geoms()
                    .filter(|(o, _)| !o.is_moving() && unplanned.binary_search(&o.id).is_ok())
                    .all(|(_, geom)| {
                        !geom.aabb().overlaps(&swept) || b.sweep_clear(geom, x, c, 0.0)
                    })
        };
        // The path bends around corners; cutting one would graze it.
        let mut ahead = p.lookahead;
        for _ in 0..6 {
            let c = path.point_at(s + ahead);
            if g.planner.segment_clear(x, c, margin) && clear_of_fresh(c, body) {
                return Some(c);
            }
            ahead *= 0.5;
        }
        // A footprint in a passage barely wider than itself reaches no point off its heading
        // facing along the line from where it stands (a corner would swing into the side),
        // and the next key point may be beside it. The line its inscribed disc keeps clear
        // is one it drives as an arc (the shield and the tracking law check the arc, with
        // their margins; the plan's margin is more than such a passage leaves).
        if body.footprint.is_some() {
            let core = Body {
                radius: body.inscribed(),
                footprint: None,
                heading: 0.0,
            };
            let mut ahead = p.lookahead;
            for _ in 0..6 {
                let c = path.point_at(s + ahead);
                if g.planner.core_segment_clear(x, c, 0.0) && clear_of_fresh(c, core) {
                    return Some(c);
                }
                ahead *= 0.5;
            }
        }
        Some(path.key_points[(seg + 1).min(path.key_points.len() - 1)])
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
