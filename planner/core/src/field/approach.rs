//! The way into a goal with little room: straight in, or from the start of a straight
//! approach, or round an obstacle to one. The virtual-target planners' escape and the fusions'
//! escape go by it ([`crate::escape`], [`crate::follow`]).

use glam::DVec2;

use super::risk::{Risk, corridor_margin, judge};
use crate::params::Params;
use crate::world::{Body, Environment, GUARD_MARGIN};

/// Directions around a goal an approach is sought along.
const APPROACH_DIRECTIONS: usize = 72;
/// Lengths of the straight approach to a goal (m).
const APPROACH_LENGTHS: [f64; 6] = [0.6, 1.0, 1.5, 2.0, 2.5, 3.0];
/// A robot this near the start of an approach has landed on it (m): the fusions land within
/// 1 cm of it, the virtual-target planners within 1 mm, a differential robot within 5 cm.
const LANDED: f64 = 0.05;

/// How to get into a goal with little room ([`approach`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Approach {
    /// The direct line is clear keeping the goal's own room: straight in.
    Straight {
        /// The goal's room (m): its clearance less the body.
        room: f64,
    },
    /// The start of a straight approach the robot reaches in a straight line.
    Start {
        /// Where the straight way in begins.
        point: DVec2,
        /// Its length (m).
        length: f64,
        /// The goal's room (m).
        room: f64,
    },
    /// Landed on the start of a straight approach (within `LANDED`) whose line from here
    /// is still in straight sight: the goal itself is the next start, driven to as a start
    /// is.
    Landed {
        /// The goal.
        goal: DVec2,
        /// The goal's room (m).
        room: f64,
    },
    /// No start in sight (a niche whose back faces the robot): a point in sight of the robot
    /// and of a start, round the obstacle to the way in.
    Via {
        /// The point on the way round.
        point: DVec2,
        /// The goal's room (m).
        room: f64,
    },
}

impl Approach {
    /// The point to drive to first (the start, or the point on the way round); `None` when
    /// the goal is in straight sight.
    pub fn point(&self) -> Option<DVec2> {
        match *self {
            Approach::Straight { .. } => None,
            Approach::Start { point, .. } | Approach::Via { point, .. } => Some(point),
            Approach::Landed { goal, .. } => Some(goal),
        }
    }

    /// Why, in words, from a minimum `distance` from the goal.
    pub fn reason(&self, distance: f64) -> String {
        match *self {
            Approach::Straight { room } => format!(
                "local minimum {distance:.2} m from a goal with {room:.3} m of room, in straight sight keeping it: repulsion ignored"
            ),
            Approach::Landed { room, .. } => format!(
                "local minimum {distance:.2} m from a goal with {room:.3} m of room, on the start of its straight approach: straight in"
            ),
            Approach::Start { length, room, .. } => format!(
                "local minimum {distance:.2} m from a goal with {room:.3} m of room: the start of a {length:.1} m straight approach that keeps it"
            ),
            Approach::Via { room, .. } => format!(
                "local minimum {distance:.2} m from a goal with {room:.3} m of room: on the way round to the start of a straight approach that keeps it"
            ),
        }
    }
}

/// Near a goal that leaves less room than `within` (in a corner, a gap, a niche: the
/// virtual-target planners and contour tracing pass `rho0`, the goal within the repulsion's
/// reach; the fusions, whose plan leads them in, `risk_margin`):
/// straight to it if the line keeps the goal's own clearance ([`corridor_margin`]); otherwise
/// the start of a straight approach, a point `L` from the goal (`APPROACH_LENGTHS`, in
/// `APPROACH_DIRECTIONS` directions) from which the body reaches the goal keeping the goal's
/// own clearance, that keeps it itself and that the robot reaches in a straight line; of
/// those, the one with the shortest way (to it, then on to the goal); none in sight, a point
/// round the obstacle in sight of both. `None` when the goal has room, is far (beyond
/// `rho0 + 2 vt_distance`), or has no such approach.
pub fn approach(
    env: &Environment,
    x: DVec2,
    goal: DVec2,
    body: Body<'_>,
    p: &Params,
    within: f64,
) -> Option<Approach> {
    if (goal - x).length() > p.rho0 + 2.0 * p.vt_distance {
        return None;
    }
    let (room, n) = env
        .nearest_body(goal, body.facing_along(x, goal), within)
        .map(|(_, s)| (s.distance, s.normal))?;
    if matches!(judge(env, x, goal, body, p.risk_margin), Risk::Clear) {
        return Some(Approach::Straight { room });
    }
    // Along and across the nearest obstacle's face at the goal (the axis of a gap or a niche
    // is one of them), then all round: every start from which the body goes straight in
    // keeping the goal's own clearance, and keeps it there.
    let axes = [n, -n, n.perp(), -n.perp()];
    let round = (0..APPROACH_DIRECTIONS)
        .map(|k| DVec2::from_angle(std::f64::consts::TAU * k as f64 / APPROACH_DIRECTIONS as f64));
    let mut starts: Vec<(DVec2, f64)> = Vec::new();
    for dir in axes.into_iter().chain(round) {
        for l in APPROACH_LENGTHS {
            let start = goal + dir * l;
            let inward = body.facing_along(start, goal);
            let margin = corridor_margin(env, start, goal, body, p.risk_margin);
            if env.body_free(start, inward, margin)
                && env.body_sweep_free(start, goal, inward, margin)
            {
                starts.push((start, l));
            }
        }
    }
    let sight =
        |a: DVec2, b: DVec2| env.body_sweep_free(a, b, body.facing_along(a, b), GUARD_MARGIN);
    // The start in straight sight with the shortest way (to it, then on to the goal) ...
    let direct = starts
        .iter()
        .filter(|(s, _)| sight(x, *s))
        .map(|&(s, l)| ((s - x).length() + l, s, l))
        .min_by(|a, b| a.0.total_cmp(&b.0));
    if let Some((_, point, length)) = direct {
        // Landed on the start (within `LANDED` of it), the goal itself is the next start,
        // driven to as a start is (in straight sight with the step guard's margin, the
        // repulsion ignored): from a centimetre beside a start whose line keeps only the
        // goal's own few centimetres, the line judged may graze, and the same start would be
        // reached again at once, over and over until `max_escapes`.
        if (point - x).length() <= LANDED && sight(x, goal) {
            return Some(Approach::Landed { goal, room });
        }
        return Some(Approach::Start {
            point,
            length,
            room,
        });
    }
    // ... or, none in sight (the goal is in a niche whose back faces the robot), a point in
    // straight sight of both the robot and a start: round the obstacle to the way in.
    let mut best: Option<(f64, DVec2)> = None;
    for r in APPROACH_LENGTHS {
        for k in 0..APPROACH_DIRECTIONS / 2 {
            let via = x + DVec2::from_angle(std::f64::consts::TAU * k as f64 / 36.0) * r;
            if best.is_some_and(|b| r >= b.0) || !sight(x, via) {
                continue;
            }
            for &(s, l) in &starts {
                let cost = r + (s - via).length() + l;
                if best.is_none_or(|b| cost < b.0) && sight(via, s) {
                    best = Some((cost, via));
                }
            }
        }
    }
    let (_, point) = best?;
    Some(Approach::Via { point, room })
}
