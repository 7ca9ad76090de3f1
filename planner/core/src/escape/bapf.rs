//! B-APF: escape a local minimum with virtual target points alone (no collision-risk
//! judgement, no evaluation of candidates). The target is placed beside the robot, across the
//! goal direction, and pulls together with the goal.
//!
//! - **Side.** A fresh minimum takes the side the repulsion already pushes toward (left if
//!   none). A minimum again near one of this trap's earlier minima tries the other side, and
//!   each side escalates on its own turn: the target goes farther and turns further back.
//! - **Reachable.** A target is placed only where the robot's disc fits and reaches it in a
//!   straight line (the first such angle from the escalation's angle back, then nearer); a
//!   point behind a wall would only pull the robot against it.
//! - **Leave condition.** On reaching a target the robot goes on along the same side, target
//!   after target, the most forward angle it reaches in a straight line, until it is `rho0`
//!   nearer the goal than the trap's first minimum (the leave condition of Lumelsky and
//!   Stepanov's Bug algorithms, widened by the repulsion's range: short of it the goal's pull
//!   leads back into the basin). Then the field takes over.

use glam::DVec2;

use super::{Budget, Ctx, Decision, Escape, Release, Target};
use crate::step::{FieldReason, GiveUp, Placement};
use crate::world::GUARD_MARGIN;

/// Angles from the goal direction of the targets placed at a minimum, by escalation (deg).
const ESCALATION_DEG: [f64; 4] = [90.0, 110.0, 135.0, 160.0];
/// Angles from the goal direction of the targets chained along a side, most forward first
/// (deg): the first the robot reaches in a straight line is taken.
const CHAIN_DEG: [f64; 9] = [30.0, 45.0, 60.0, 75.0, 90.0, 110.0, 135.0, 160.0, 180.0];
/// Most targets chained in one attempt (at `vt_distance` each): then the field again, and a
/// minimum in the same trap tries the other side.
const CHAIN_MAX: u32 = 25;
/// Shares of the distance tried when nothing at the full distance is reachable.
const NEARER: [f64; 3] = [1.0, 0.5, 0.25];

/// B-APF's escape: the trap it is in, and how far it escalated on each side.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct BApf {
    trap: Option<Trap>,
}

/// A trap: the minima near each other that one escape episode deals with.
#[derive(Debug, Clone, Copy)]
struct Trap {
    /// The first minimum of the trap (the leave condition is measured from it).
    first: DVec2,
    /// The side of the current attempt (+1 left of the goal direction, -1 right).
    side: f64,
    /// Attempts made on the left and on the right side.
    tries: [u32; 2],
    /// Targets chained in the current attempt.
    chained: u32,
}

impl Trap {
    fn tries_on(&mut self, side: f64) -> &mut u32 {
        &mut self.tries[usize::from(side < 0.0)]
    }
}

impl Escape for BApf {
    fn on_minimum(&mut self, ctx: &Ctx, budget: &mut Budget) -> Result<Decision, GiveUp> {
        budget.spend()?;
        let m = ctx.minima;
        // The same trap: near one of the last eight minima before this one.
        let same_trap = self.trap.is_some()
            && m[..m.len().saturating_sub(1)]
                .iter()
                .rev()
                .take(8)
                .any(|p| (*p - ctx.x).length() < 1.5 * ctx.p.vt_distance);
        let mut trap = match (self.trap, same_trap) {
            (Some(mut t), true) => {
                // The other side's turn, unless that side is already further escalated.
                let other = -t.side;
                if *t.tries_on(other) <= *t.tries_on(t.side) {
                    t.side = other;
                }
                t.chained = 0;
                t
            }
            _ => Trap {
                first: ctx.x,
                side: repulsion_side(ctx),
                tries: [0, 0],
                chained: 0,
            },
        };
        let level = *trap.tries_on(trap.side);
        // This side's angles, from its escalation back toward the goal direction; then the
        // other side's.
        let placed = place_at_minimum(ctx, trap.side, level).or_else(|| {
            trap.side = -trap.side;
            let level = *trap.tries_on(trap.side);
            place_at_minimum(ctx, trap.side, level)
        });
        *trap.tries_on(trap.side) += 1;
        self.trap = Some(trap);
        let Some((point, reason)) = placed else {
            // Boxed in at this distance: the field goes on, and the next minimum here, with
            // its wider escalation, tries again (minima in a row end the run).
            return Ok(Decision::Field {
                reason: FieldReason::NoTargetEitherSide,
            });
        };
        Ok(Decision::Target(Target {
            point,
            reason,
            kind: Placement::Escape,
            conical: None,
            chain: true,
            then_group: None,
        }))
    }

    /// Chained targets belong to the attempt of the minimum that started it and spend no
    /// escape of their own; an attempt chains at most [`CHAIN_MAX`].
    fn on_released(&mut self, ctx: &Ctx, _budget: &mut Budget) -> Result<Release, GiveUp> {
        let Some(trap) = self.trap.as_mut().filter(|t| t.chained < CHAIN_MAX) else {
            return Ok(Release::Field);
        };
        let left = (ctx.x - ctx.goal).length() < (trap.first - ctx.goal).length() - ctx.p.rho0
            || (ctx.x - ctx.goal).length() < ctx.p.vt_distance;
        if left {
            return Ok(Release::Field);
        }
        let Some((point, reason)) = place_along(ctx, trap.side) else {
            return Ok(Release::Field);
        };
        trap.chained += 1;
        Ok(Release::Next(Target {
            point,
            reason,
            kind: Placement::Chained,
            conical: None,
            chain: true,
            then_group: None,
        }))
    }
}

/// Where the repulsion's component across the goal direction pushes: +1 left, -1 right; left
/// if none.
fn repulsion_side(ctx: &Ctx) -> f64 {
    let to_goal = (ctx.goal - ctx.x).normalize_or(DVec2::X);
    if to_goal.perp_dot(ctx.rep.total) < -1e-9 {
        -1.0
    } else {
        1.0
    }
}

/// The target at a minimum on `side` for escalation `level`: the escalation's angle at
/// `vt_distance (1 + level)`, or the first reachable angle from it back toward the goal
/// direction, then the same nearer.
fn place_at_minimum(ctx: &Ctx, side: f64, level: u32) -> Option<(DVec2, String)> {
    let at = (level as usize).min(ESCALATION_DEG.len() - 1);
    let dist = ctx.p.vt_distance * (1.0 + level as f64);
    let angles: Vec<f64> = ESCALATION_DEG[..=at]
        .iter()
        .rev()
        .copied()
        .chain(ESCALATION_DEG[at + 1..].iter().copied())
        .collect();
    first_reachable(ctx, side, &angles, dist)
        .map(|(p, a, d)| (p, describe(side, a, d, &format!("escalation {level}"))))
}

/// The next target along `side`: the most forward angle the robot reaches in a straight line.
fn place_along(ctx: &Ctx, side: f64) -> Option<(DVec2, String)> {
    first_reachable(ctx, side, &CHAIN_DEG, ctx.p.vt_distance).map(|(p, a, d)| {
        (
            p,
            describe(side, a, d, "along the side, leave condition not met"),
        )
    })
}

/// The first of `angles` (deg from the goal direction, on `side`) whose point at `dist`, or
/// nearer, the robot's disc fits at and reaches in a straight line; kept inside the world,
/// two radii from its walls.
fn first_reachable(ctx: &Ctx, side: f64, angles: &[f64], dist: f64) -> Option<(DVec2, f64, f64)> {
    let to_goal = (ctx.goal - ctx.x).normalize_or(DVec2::X);
    let b = ctx.env.bounds;
    let m = DVec2::splat(ctx.body.radius * 2.0);
    for share in NEARER {
        let d = dist * share;
        for &a in angles {
            let dir = DVec2::from_angle(a.to_radians() * side).rotate(to_goal);
            let point = (ctx.x + dir * d).clamp(b.min + m, b.max - m);
            if (point - ctx.x).length() < 2.0 * ctx.p.vt_reach {
                continue;
            }
            if ctx.env.body_free(
                point,
                ctx.body.facing_along(ctx.x, point),
                ctx.p.risk_margin,
            ) && ctx
                .env
                .body_sweep_free(ctx.x, point, ctx.body, GUARD_MARGIN)
            {
                return Some((point, a, d));
            }
        }
    }
    None
}

fn describe(side: f64, angle: f64, dist: f64, what: &str) -> String {
    format!(
        "b-apf: {angle:.0} deg {} of the goal direction at {dist:.2} m ({what})",
        if side > 0.0 { "left" } else { "right" },
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::escape::testing::{ctx_in, square, wall, with_ctx};
    use crate::world::Environment;

    #[test]
    fn a_target_behind_a_wall_is_never_placed() {
        // A wall just left of the robot along the goal direction, ending half a metre behind
        // it: the left side's 90, 110 and 135 deg targets would lie behind it; the target the
        // robot reaches turns further back, past the wall's end.
        let shapes = vec![
            wall(DVec2::new(-0.5, 0.6), DVec2::new(3.0, 0.6)),
            wall(DVec2::new(0.8, -3.0), DVec2::new(0.8, 3.0)),
        ];
        with_ctx(
            square(10.0),
            shapes,
            DVec2::ZERO,
            DVec2::new(8.0, 0.0),
            |ctx| {
                for side in [1.0, -1.0] {
                    let (p, _) = place_at_minimum(ctx, side, 0).expect("a reachable target");
                    assert!(ctx.env.sweep_free(ctx.x, p, ctx.body.radius, 0.0), "{p}");
                    if side > 0.0 {
                        assert!(p.x < -0.5 && p.y > 0.0, "round the wall's end: {p}");
                    }
                }
            },
        );
    }

    #[test]
    fn boxed_in_the_field_goes_on() {
        // Walls 0.45 m around the robot: no target on either side is in straight sight.
        let h = 0.45;
        let shapes = vec![
            wall(DVec2::new(-h, -h), DVec2::new(h, -h)),
            wall(DVec2::new(h, -h), DVec2::new(h, h)),
            wall(DVec2::new(h, h), DVec2::new(-h, h)),
            wall(DVec2::new(-h, h), DVec2::new(-h, -h)),
        ];
        let mut budget = Budget::new(3);
        let decision = with_ctx(
            square(10.0),
            shapes,
            DVec2::ZERO,
            DVec2::new(8.0, 0.0),
            |ctx| BApf::default().on_minimum(ctx, &mut budget),
        );
        assert!(
            matches!(
                &decision,
                Ok(Decision::Field {
                    reason: FieldReason::NoTargetEitherSide
                })
            ),
            "{decision:?}"
        );
    }

    #[test]
    fn the_other_side_is_tried_on_a_minimum_in_the_same_trap() {
        let env = Environment::new(
            square(20.0),
            vec![wall(DVec2::new(2.0, -4.0), DVec2::new(2.0, 4.0))],
        );
        let goal = DVec2::new(8.0, 0.0);
        let mut escape = BApf::default();
        let mut budget = Budget::new(10);
        let mut sides = Vec::new();
        let mut minima = Vec::new();
        for x in [
            DVec2::new(1.0, 0.1),
            DVec2::new(1.0, -0.2),
            DVec2::new(1.1, 0.0),
        ] {
            minima.push(x);
            let Ok(Decision::Target(t)) = ctx_in(&env, x, goal, &minima, |ctx| {
                escape.on_minimum(ctx, &mut budget)
            }) else {
                panic!("a target");
            };
            sides.push((t.point.y - x.y).signum());
        }
        assert_ne!(sides[0], sides[1], "{sides:?}");
        assert_ne!(sides[1], sides[2], "{sides:?}");
    }

    #[test]
    fn the_leave_condition_chains_targets_until_the_robot_is_nearer_the_goal() {
        let env = Environment::new(
            square(20.0),
            vec![wall(DVec2::new(2.0, -4.0), DVec2::new(2.0, 4.0))],
        );
        let goal = DVec2::new(8.0, 0.0);
        let mut escape = BApf {
            trap: Some(Trap {
                first: DVec2::new(1.0, 0.0),
                side: 1.0,
                tries: [1, 0],
                chained: 0,
            }),
        };
        let mut budget = Budget::new(10);
        let release = |escape: &mut BApf, budget: &mut Budget, x: DVec2| {
            ctx_in(&env, x, goal, &[DVec2::new(1.0, 0.0)], |ctx| {
                escape.on_released(ctx, budget).expect("within budget")
            })
        };
        // Along the wall, farther from the goal than the minimum: the next target, on the
        // left, in straight sight.
        let Release::Next(t) = release(&mut escape, &mut budget, DVec2::new(1.0, 2.0)) else {
            panic!("a chained target");
        };
        assert!(t.point.y > 2.0, "{}", t.point);
        assert!(env.sweep_free(DVec2::new(1.0, 2.0), t.point, 0.25, 0.0));
        // Past the wall and rho0 nearer the goal: the field again.
        assert_eq!(
            release(&mut escape, &mut budget, DVec2::new(5.0, 1.0)),
            Release::Field
        );
    }
}
