//! `base_local_planner`'s `TrajectoryPlanner` with `dwa: true`: sample (v, omega) in the
//! dynamic window, roll each pair out for `sim_time` under the acceleration limits, reject the
//! ones whose footprint crosses a lethal cell or whose centre leaves the flooded distance maps,
//! score the rest, then the in-place rotations, then backing up.

use glam::DVec2;

use super::navfn::{DistanceGrid, UNREACHABLE};
use crate::global::{Costmap, Footprint};
use crate::params::DwaParams;
use crate::world::Twist;
use crate::world::unicycle::wrap;

/// A rollout's cost: `>= 0` legal (lower is better), [`ILLEGAL`] (the footprint hits a lethal
/// cell or leaves the map) or [`IMPOSSIBLE`] (a point with no clear path to the goal).
pub const ILLEGAL: f64 = -1.0;
/// See [`ILLEGAL`].
pub const IMPOSSIBLE: f64 = -2.0;

/// What a rollout scores against.
#[derive(Debug)]
pub struct Scene<'a> {
    /// The costmap.
    pub map: &'a Costmap,
    /// The padded footprint.
    pub footprint: &'a Footprint,
    /// Distances to the global plan's cells.
    pub path: &'a DistanceGrid,
    /// Distances to the local goal.
    pub goal: &'a DistanceGrid,
    /// The final goal (the forward speed is capped so as to reach it in `sim_time`).
    pub final_goal: DVec2,
}

/// The oscillation and escape flags `TrajectoryPlanner` keeps between steps.
#[derive(Debug, Clone, Default)]
pub struct Flags {
    rotating_left: bool,
    rotating_right: bool,
    stuck_left: bool,
    stuck_right: bool,
    prev: DVec2,
    /// Backing up: forward samples are not tried until it ends.
    pub escaping: bool,
    escape_pose: (DVec2, f64),
}

/// The chosen twist and its cost.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Choice {
    /// The command.
    pub twist: Twist,
    /// Its cost (negative: see [`ILLEGAL`], [`IMPOSSIBLE`]).
    pub cost: f64,
}

fn new_velocity(goal: f64, now: f64, acc: f64, dt: f64) -> f64 {
    if goal >= now {
        (now + acc * dt).min(goal)
    } else {
        (now - acc * dt).max(goal)
    }
}

/// Rolls the sample `samp` out from pose (`x`, `theta`) and twist `now`
/// (`generateTrajectory`): the twist ramps to the sample at the acceleration limits, Euler
/// steps of `sim_granularity` along it, each pose's footprint laid on the map.
pub fn rollout(
    p: &DwaParams,
    scene: &Scene,
    x: DVec2,
    theta: f64,
    now: Twist,
    samp: Twist,
    poly: &mut Vec<DVec2>,
) -> f64 {
    let steps = ((samp.v.abs() * p.sim_time) / p.sim_granularity)
        .max(samp.omega.abs() / p.angular_sim_granularity)
        + 0.5;
    let steps = (steps as usize).max(1);
    let dt = p.sim_time / steps as f64;
    let (mut xi, mut th) = (x, theta);
    let (mut v, mut w) = (now.v, now.omega);
    let (mut path_dist, mut goal_dist) = (0u32, 0u32);
    let mut occ = 0u8;
    for _ in 0..steps {
        let Some((cx, cy)) = scene.map.cell_of(xi) else {
            return ILLEGAL;
        };
        scene.footprint.place(xi, th, poly);
        let Some(fc) = scene.map.footprint_cost(poly) else {
            return ILLEGAL;
        };
        let here = scene.map.get(cx, cy);
        occ = if fc > occ { fc } else { occ };
        occ = if here > occ { here } else { occ };
        path_dist = scene.path.get(cx, cy);
        goal_dist = scene.goal.get(cx, cy);
        if path_dist == UNREACHABLE || goal_dist == UNREACHABLE {
            return IMPOSSIBLE;
        }
        v = new_velocity(samp.v, v, p.acc_lim_x, dt);
        w = new_velocity(samp.omega, w, p.acc_lim_theta, dt);
        xi += DVec2::from_angle(th) * v * dt;
        th += w * dt;
    }
    // meter_scoring: the scales are per metre, the distances in cells.
    let res = scene.map.resolution();
    p.pdist_scale * res * path_dist as f64
        + p.gdist_scale * res * goal_dist as f64
        + p.occdist_scale * res * occ as f64
}

/// One step of `TrajectoryPlanner::createTrajectories` with `dwa: true`, from pose (`x`,
/// `theta`) and twist `now`, the window being what `acc_lim_*` reach in `period`; the
/// robot's own limits cap the samples (`max_speed`, `max_turn_rate`, `max_reverse_speed`).
#[allow(clippy::too_many_arguments)]
pub fn choose(
    p: &DwaParams,
    scene: &Scene,
    flags: &mut Flags,
    x: DVec2,
    theta: f64,
    now: Twist,
    period: f64,
    robot: (f64, f64, f64),
) -> Choice {
    let (max_speed, max_turn, max_reverse) = robot;
    let mut poly = Vec::with_capacity(scene.footprint.points.len());
    let mut max_vel_x = p.max_vel_x.min(max_speed);
    let max_th = p.max_vel_theta.min(max_turn);
    max_vel_x = max_vel_x.min(x.distance(scene.final_goal) / p.sim_time);
    let max_vel_x = max_vel_x.min(now.v + p.acc_lim_x * period).max(p.min_vel_x);
    let min_vel_x = p.min_vel_x.max(now.v - p.acc_lim_x * period);
    let max_vel_theta = max_th.min(now.omega + p.acc_lim_theta * period);
    let min_vel_theta = (-max_th).max(now.omega - p.acc_lim_theta * period);
    let n_x = p.vx_samples.max(1);
    let n_th = p.vtheta_samples.max(2);
    let dvx = if n_x > 1 {
        (max_vel_x - min_vel_x) / (n_x - 1) as f64
    } else {
        0.0
    };
    let dvtheta = (max_vel_theta - min_vel_theta) / (n_th - 1) as f64;
    let mut best = Choice {
        twist: Twist::default(),
        cost: ILLEGAL,
    };
    let better = |c: f64, best: &Choice| c >= 0.0 && (c < best.cost || best.cost < 0.0);
    if !flags.escaping {
        let mut vx = min_vel_x;
        for _ in 0..n_x {
            let straight = Twist { v: vx, omega: 0.0 };
            let c = rollout(p, scene, x, theta, now, straight, &mut poly);
            if better(c, &best) {
                best = Choice {
                    twist: straight,
                    cost: c,
                };
            }
            let mut vth = min_vel_theta;
            for _ in 0..n_th - 1 {
                let t = Twist { v: vx, omega: vth };
                let c = rollout(p, scene, x, theta, now, t, &mut poly);
                if better(c, &best) {
                    best = Choice { twist: t, cost: c };
                }
                vth += dvtheta;
            }
            vx += dvx;
        }
    }
    // Rotations in place, toward open space (the goal distance just ahead of the end).
    let mut vth = min_vel_theta;
    let mut heading_dist = u32::MAX;
    for _ in 0..n_th {
        let limited = if vth > 0.0 {
            vth.max(p.min_in_place_vel_theta)
        } else {
            vth.min(-p.min_in_place_vel_theta)
        };
        let t = Twist {
            v: 0.0,
            omega: limited,
        };
        let c = rollout(p, scene, x, theta, now, t, &mut poly);
        if c >= 0.0 && (c <= best.cost || best.cost < 0.0) && (vth > dvtheta || vth < -dvtheta) {
            // The end pose of this rotation, a heading_lookahead ahead.
            let end_th = rotation_end(p, theta, now.omega, limited);
            let ahead = x + DVec2::from_angle(end_th) * p.heading_lookahead;
            if let Some((cx, cy)) = scene.map.cell_of(ahead) {
                let g = scene.goal.get(cx, cy);
                if g < heading_dist
                    && ((vth < 0.0 && !flags.stuck_left) || (vth > 0.0 && !flags.stuck_right))
                {
                    best = Choice { twist: t, cost: c };
                    heading_dist = g;
                }
            }
        }
        vth += dvtheta;
    }
    if best.cost >= 0.0 {
        if best.twist.v <= 0.0 {
            if best.twist.omega < 0.0 {
                if flags.rotating_right {
                    flags.stuck_right = true;
                }
                flags.rotating_right = true;
            } else if best.twist.omega > 0.0 {
                if flags.rotating_left {
                    flags.stuck_left = true;
                }
                flags.rotating_left = true;
            }
            flags.prev = x;
        }
        reset_flags(p, flags, x, theta);
        return best;
    }
    // Nothing legal: back up slowly, even into what the map shows.
    let back = Twist {
        v: p.escape_vel.max(-max_reverse),
        omega: 0.0,
    };
    let c = rollout(p, scene, x, theta, now, back, &mut poly);
    if x.distance(flags.prev) > p.oscillation_reset_dist {
        clear_oscillation(flags);
    }
    if !flags.escaping && c > IMPOSSIBLE {
        flags.escape_pose = (x, theta);
        flags.escaping = true;
    }
    let (ex, eth) = flags.escape_pose;
    if x.distance(ex) > p.escape_reset_dist || wrap(eth - theta).abs() > p.escape_reset_theta {
        flags.escaping = false;
    }
    Choice {
        twist: back,
        cost: if c == ILLEGAL { 1.0 } else { c },
    }
}

fn clear_oscillation(flags: &mut Flags) {
    flags.rotating_left = false;
    flags.rotating_right = false;
    flags.stuck_left = false;
    flags.stuck_right = false;
}

fn reset_flags(p: &DwaParams, flags: &mut Flags, x: DVec2, theta: f64) {
    if x.distance(flags.prev) > p.oscillation_reset_dist {
        clear_oscillation(flags);
    }
    let (ex, eth) = flags.escape_pose;
    if x.distance(ex) > p.escape_reset_dist || wrap(eth - theta).abs() > p.escape_reset_theta {
        flags.escaping = false;
    }
}

/// The heading at the end of an in-place rotation's rollout (as [`rollout`] integrates it).
fn rotation_end(p: &DwaParams, theta: f64, now_omega: f64, omega: f64) -> f64 {
    let steps = ((omega.abs() / p.angular_sim_granularity + 0.5) as usize).max(1);
    let dt = p.sim_time / steps as f64;
    let (mut th, mut w) = (theta, now_omega);
    // The rollout scores the pose before its last integration step.
    for _ in 0..steps - 1 {
        w = new_velocity(omega, w, p.acc_lim_theta, dt);
        th += w * dt;
    }
    th
}
