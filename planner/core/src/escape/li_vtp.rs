//! Li et al.'s virtual target (the survey's eqs. 7-10). The obstacle group responsible for the
//! minimum is modelled as a box of length `a` (along the travel direction, toward the goal) and
//! width `b` (across it). The target sits `L1 = lambda a` along and `L2 = mu b` across from the
//! group's centre, `L = sqrt(L1^2 + L2^2)` from it (eq. 9), with `lambda` and `mu` growing with
//! the collision risk. Of the four placements (ahead/behind, left/right) the feasible one with
//! the shortest path via it wins; when the robot is inside the group (a trap) and sees none of
//! them, the target behind the group on the travel axis leads it out first. While it is active the goal's pull is suspended and the target
//! pulls with the conical potential of eq. 10, `U = k_vir |x - x_vt|`.

use glam::DVec2;

use super::{BLOCKED_AT_MINIMUM, Budget, Ctx, Decision, Escape, Target, chained_target};
use crate::field::{self, Risk, inflated_outline};
use crate::step::{FieldReason, GiveUp, Placement};
use crate::world::ObstacleRef;

/// Li et al.'s escape (stateless: the minima it avoids are the run's).
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct Li;

impl Escape for Li {
    fn on_minimum(&mut self, ctx: &Ctx, budget: &mut Budget) -> Result<Decision, GiveUp> {
        match field::judge(ctx.env, ctx.x, ctx.goal, ctx.body, ctx.p.risk_margin) {
            Risk::Clear => {
                // The direct line is clear, yet the fields balance: blame every obstacle that
                // repels here (the group that holds the robot back).
                let mut blame: Vec<ObstacleRef> = ctx
                    .rep
                    .terms
                    .iter()
                    .map(|(r, _)| *r)
                    .filter(|r| !matches!(r, ObstacleRef::Wall(_)))
                    .collect();
                blame.sort_unstable();
                blame.dedup();
                if blame.is_empty() {
                    // Nothing but walls (or nothing) repels and the line is clear: eq. 6
                    // caught the robot turning in free space; the field goes on.
                    budget.spend()?;
                    return Ok(Decision::Field {
                        reason: FieldReason::NoObstacleRepelling,
                    });
                }
                if (ctx.goal - ctx.x).length() < GOAL_AS_TARGET * ctx.p.vt_distance {
                    // The goal itself, near and in straight sight, is the virtual target:
                    // eqs. 7-9 would place one beside the obstacles that hold the robot
                    // back from it (a goal between two of them, in a niche), and the goal's
                    // pull alone is what the repulsion balances here.
                    budget.spend()?;
                    let k_vir = boosted_k_vir(ctx);
                    return Ok(Decision::Target(Target {
                        point: ctx.goal,
                        reason: format!(
                            "local minimum with a clear direct line to the goal {:.2} m away: the goal as the virtual target, k_vir {k_vir:.2}",
                            (ctx.goal - ctx.x).length()
                        ),
                        kind: Placement::Goal,
                        conical: Some(k_vir),
                        chain: false,
                        then_group: None,
                    }));
                }
                self.chain(ctx, budget, &blame, "local minimum")
                    .map(Decision::Target)
            }
            Risk::Blocked(blockers) => self
                .chain(ctx, budget, &blockers, BLOCKED_AT_MINIMUM)
                .map(Decision::Target),
        }
    }

    fn chain(
        &mut self,
        ctx: &Ctx,
        budget: &mut Budget,
        blockers: &[ObstacleRef],
        why: &str,
    ) -> Result<Target, GiveUp> {
        let k_vir = boosted_k_vir(ctx);
        let mut target =
            chained_target(budget, "li-vtp", why, Some(k_vir), || place(ctx, blockers))?;
        if k_vir > ctx.p.k_vir {
            target.reason.push_str(&format!(
                "; k_vir {k_vir:.2}: the pull stalled here against the repulsion"
            ));
        }
        Ok(target)
    }
}

/// Within this many `vt_distance` of the goal, a minimum with a clear direct line takes the
/// goal itself as the virtual target.
const GOAL_AS_TARGET: f64 = 2.0;

/// Most doublings of eq. 10's `k_vir` for minima in a row at one place.
const MAX_BOOST: i32 = 6;

/// Eq. 10's `k_vir` for a target placed at this minimum: `k_vir` itself, doubled for every
/// minimum just before it near the same place (within half `vt_distance`): a conical pull of
/// constant magnitude that the repulsion on the way balances stalls the robot again and again
/// (eq. 5) before the target it sees, and the virtual target is there to break that balance.
fn boosted_k_vir(ctx: &Ctx) -> f64 {
    let here = 0.5 * ctx.p.vt_distance;
    let m = ctx.minima;
    let repeats = m[..m.len().saturating_sub(1)]
        .iter()
        .rev()
        .take_while(|q| (**q - ctx.x).length() < here)
        .count() as i32;
    ctx.p.k_vir * 2f64.powi(repeats.min(MAX_BOOST))
}

/// How eqs. 7-9's `lambda` and `mu` grow, candidate after candidate, when the target they
/// place is not free or not reachable in a straight line; then, among close obstacles
/// where every larger one is blocked, shrink below the equations' values.
const CANDIDATE_GROWTH: [f64; 7] = [1.0, 1.5, 2.0, 3.0, 4.0, 0.75, 0.5];

/// The collision risk of a group, in [0, 1]: closeness within `rho0` and closing speed.
pub fn risk_level(clearance: f64, rho0: f64, closing_speed: f64, max_speed: f64) -> f64 {
    let near = (1.0 - clearance / rho0).clamp(0.0, 1.0);
    let closing = (closing_speed / max_speed.max(1e-9)).clamp(0.0, 1.0);
    (near + closing).min(1.0)
}

/// Eqs. 7-9: `(L1, L2, L)` for the box `a x b` and the coefficients.
pub fn offsets(a: f64, b: f64, lambda: f64, mu: f64) -> (f64, f64, f64) {
    let l1 = lambda * a;
    let l2 = mu * b;
    (l1, l2, (l1 * l1 + l2 * l2).sqrt())
}

/// Places the target: the point, the reason, and for a way out of a trap the group to place
/// the next target by; `None` if no placement is feasible.
#[allow(clippy::type_complexity)]
fn place(ctx: &Ctx, blame: &[ObstacleRef]) -> Option<(DVec2, String, Option<Vec<ObstacleRef>>)> {
    let p = ctx.p;
    let along = (ctx.goal - ctx.x).normalize_or(DVec2::X);
    let across = along.perp();
    let reach = (ctx.goal - ctx.x).length() + p.rho0;
    let group = ctx.env.cluster(
        blame,
        2.0 * ctx.body.inscribed() + p.risk_margin,
        ctx.x,
        reach,
    );
    let outline = inflated_outline(ctx.env, &group, 0.0);
    if outline.is_empty() {
        return None;
    }
    // The group's box in the travel frame.
    let (mut lo, mut hi) = (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY));
    for q in &outline {
        let l = DVec2::new((*q - ctx.x).dot(along), (*q - ctx.x).dot(across));
        lo = lo.min(l);
        hi = hi.max(l);
    }
    let a = (hi.x - lo.x).max(1e-3);
    let b = (hi.y - lo.y).max(1e-3);
    let centre_local = (lo + hi) * 0.5;
    let centre = ctx.x + along * centre_local.x + across * centre_local.y;

    let clearance = ctx.rep.min_clearance;
    let closing = group
        .iter()
        .map(|g| {
            ctx.env
                .velocity(*g)
                .dot((ctx.x - centre).normalize_or_zero())
        })
        .fold(0.0, f64::max);
    let risk = risk_level(clearance, p.rho0, closing, ctx.max_speed);
    let lambda = p.lambda0 * (1.0 + p.risk_gain * risk);
    let mu = p.mu0 * (1.0 + p.risk_gain * risk);

    let mut best: Option<(DVec2, f64, String, bool)> = None;
    // The placements beside the group first; the centred one behind it only as a way out.
    let beside = [
        (1.0, 1.0),
        (1.0, -1.0),
        (-1.0, 1.0),
        (-1.0, -1.0),
        (0.0, 1.0),
        (0.0, -1.0),
    ];
    // Eqs. 7-9's candidates: `L` as the equations give it, then larger (lambda and mu grown
    // together) until one is free and in a straight line's reach.
    // First without the candidates near a target already reached (a chain that places the
    // same two targets in turn never leaves), then with them if nothing else is feasible.
    'candidates: for (k, grow, fresh) in [true, false].into_iter().flat_map(|fresh| {
        CANDIDATE_GROWTH
            .iter()
            .enumerate()
            .map(move |(k, grow)| (k, grow, fresh))
    }) {
        let (l1, l2, l) = offsets(a, b, lambda * grow, mu * grow);
        for placements in [&beside[..], &[(-1.0, 0.0)][..]] {
            for &(s1, s2) in placements {
                let vt = centre + along * (s1 * l1) + across * (s2 * l2);
                if (vt - ctx.x).length() < 2.0 * p.vt_reach
                    || !ctx
                        .env
                        .bounds
                        .contains_disc(vt, ctx.body.inscribed(), p.risk_margin)
                    || !ctx
                        .env
                        .body_free(vt, ctx.body.facing_along(ctx.x, vt), p.risk_margin)
                    || !ctx.env.body_sweep_free(ctx.x, vt, ctx.body, 0.0)
                    || (fresh
                        && ctx
                            .reached
                            .iter()
                            .any(|t| (*t - vt).length() < 0.5 * p.vt_distance))
                {
                    continue;
                }
                let revisit = ctx.revisits(vt);
                let cost = (vt - ctx.x).length() + (ctx.goal - vt).length() + 5.0 * revisit;
                if best.as_ref().is_none_or(|b| cost < b.1) {
                    let label = format!(
                        "li-vtp: a = {a:.2} m, b = {b:.2} m, risk {risk:.2}, lambda {:.2}, mu {:.2} (candidate {}): L1 = {:.2}, L2 = {:.2}, L = {l:.2} m ({} {})",
                        lambda * grow,
                        mu * grow,
                        k + 1,
                        s1 * l1,
                        s2 * l2,
                        if s1 > 0.0 {
                            "ahead"
                        } else if s1 < 0.0 {
                            "behind"
                        } else {
                            "abreast"
                        },
                        if s2 > 0.0 {
                            "left"
                        } else if s2 < 0.0 {
                            "right"
                        } else {
                            "centred"
                        }
                    );
                    best = Some((vt, cost, label, s2 == 0.0));
                }
            }
            if best.is_some() {
                break 'candidates;
            }
        }
    }
    if let Some((vt, _, label, way_out)) = best {
        return Some((vt, label, way_out.then(|| group.clone())));
    }
    back_out(ctx, along).map(|(vt, d)| {
        let label = format!(
            "li-vtp: none of eqs. 7-9's placements is reachable in a straight line (a = {a:.2} m, b = {b:.2} m): backing out {d:.2} m along the travel axis, to place again from there"
        );
        (vt, label, Some(group))
    })
}

/// The way out of a group none of whose placements the robot reaches: a point straight back
/// along the travel axis (`along`, toward the goal), at twice `vt_distance`, or the first
/// nearer share of it, that the robot's disc fits at and reaches in a straight line; and its
/// distance.
fn back_out(ctx: &Ctx, along: DVec2) -> Option<(DVec2, f64)> {
    let p = ctx.p;
    [2.0, 1.5, 1.0, 0.5].iter().find_map(|share| {
        let d = share * p.vt_distance;
        let vt = ctx.x - along * d;
        (ctx.env
            .bounds
            .contains_disc(vt, ctx.body.inscribed(), p.risk_margin)
            && ctx
                .env
                .body_free(vt, ctx.body.facing_along(ctx.x, vt), p.risk_margin)
            && ctx.env.body_sweep_free(ctx.x, vt, ctx.body, 0.0))
        .then_some((vt, d))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::escape::testing::{square, with_ctx};

    /// `place` for a robot at `x` before a disc of radius 1 at (5, 0), the goal at (10, 0), in
    /// a world `half_height` high either side of the line.
    fn placed(x: DVec2, half_height: f64) -> Option<(DVec2, String, Option<Vec<ObstacleRef>>)> {
        placed_among(x, half_height, &[])
    }

    /// `placed` with more discs (centre, radius) in the world.
    #[allow(clippy::type_complexity)]
    fn placed_among(
        x: DVec2,
        half_height: f64,
        more: &[(DVec2, f64)],
    ) -> Option<(DVec2, String, Option<Vec<ObstacleRef>>)> {
        use crate::world::{Bounds, Shape};
        let bounds = Bounds {
            min: DVec2::new(0.0, -half_height),
            max: DVec2::new(12.0, half_height),
        };
        let shapes = std::iter::once((DVec2::new(5.0, 0.0), 1.0))
            .chain(more.iter().copied())
            .map(|(center, radius)| Shape::Circle { center, radius })
            .collect();
        with_ctx(bounds, shapes, x, DVec2::new(10.0, 0.0), |ctx| {
            place(ctx, &[ObstacleRef::Static(0)])
        })
    }

    #[test]
    fn a_minimum_with_a_clear_line_and_nothing_repelling_leaves_the_field_on() {
        use crate::world::Shape;
        let far = vec![Shape::Circle {
            center: DVec2::new(0.0, 5.0),
            radius: 0.5,
        }];
        let mut budget = Budget::new(5);
        let decision = with_ctx(
            square(10.0),
            far,
            DVec2::ZERO,
            DVec2::new(8.0, 0.0),
            |ctx| Li.on_minimum(ctx, &mut budget),
        );
        assert!(
            matches!(
                &decision,
                Ok(Decision::Field {
                    reason: FieldReason::NoObstacleRepelling
                })
            ),
            "{decision:?}"
        );
        assert_eq!(budget, {
            let mut b = Budget::new(5);
            b.spend().expect("one escape");
            b
        });
    }

    #[test]
    fn a_near_goal_in_straight_sight_is_the_virtual_target() {
        // The goal between two discs, 1.5 m ahead, the line to it clear: the target is the
        // goal itself, with eq. 10's pull, not a placement beside the discs.
        use crate::world::Shape;
        let discs = vec![
            Shape::Circle {
                center: DVec2::new(0.75, 0.75),
                radius: 0.3,
            },
            Shape::Circle {
                center: DVec2::new(0.75, -0.75),
                radius: 0.3,
            },
        ];
        let goal = DVec2::new(1.5, 0.0);
        let mut budget = Budget::new(5);
        let decision = with_ctx(square(10.0), discs, DVec2::ZERO, goal, |ctx| {
            Li.on_minimum(ctx, &mut budget)
        });
        let Ok(Decision::Target(t)) = decision else {
            panic!("a target: {decision:?}");
        };
        assert_eq!(t.point, goal);
        assert!(t.conical.is_some() && !t.chain, "{t:?}");
        assert!(t.kind == Placement::Goal, "{}", t.reason);
    }

    #[test]
    fn k_vir_doubles_for_each_minimum_just_before_at_the_same_place() {
        with_ctx(
            square(10.0),
            Vec::new(),
            DVec2::ZERO,
            DVec2::new(8.0, 0.0),
            |ctx| {
                let k = ctx.p.k_vir;
                assert_eq!(boosted_k_vir(ctx), k, "a first minimum");
                let minima = [
                    DVec2::new(5.0, 5.0),
                    DVec2::new(0.3, 0.0),
                    DVec2::new(-0.2, 0.1),
                    DVec2::ZERO,
                ];
                let ctx = Ctx {
                    minima: &minima,
                    ..*ctx
                };
                // Two before it within half vt_distance; the one far off ends the run of them.
                assert_eq!(boosted_k_vir(&ctx), 4.0 * k);
            },
        );
    }

    #[test]
    fn a_robot_that_reaches_no_placement_backs_out_along_the_travel_axis() {
        // Inside a V of two walls that closes toward the goal, a wall across it 2.2 m behind
        // the robot: nothing beside or behind the group's box is in straight sight; a metre
        // straight back is.
        use crate::escape::testing::wall;
        let shapes = vec![
            wall(DVec2::new(-3.0, 3.0), DVec2::new(1.0, 0.45)),
            wall(DVec2::new(-3.0, -3.0), DVec2::new(1.0, -0.45)),
            wall(DVec2::new(1.0, -0.45), DVec2::new(1.0, 0.45)),
            wall(DVec2::new(-2.2, -2.0), DVec2::new(-2.2, 2.0)),
        ];
        with_ctx(
            square(10.0),
            shapes,
            DVec2::ZERO,
            DVec2::new(8.0, 0.0),
            |ctx| {
                let blame = [ObstacleRef::Static(2)];
                let (vt, label, way_out) = place(ctx, &blame).expect("a way back");
                assert!(label.contains("backing out"), "{label}");
                assert!(vt.x < -0.9 && vt.y.abs() < 1e-9, "{vt}");
                assert!(way_out.is_some(), "placed again from there");
            },
        );
    }

    #[test]
    fn a_smaller_l_is_tried_when_no_larger_one_is_free() {
        // Walls 2 m either side and a disc behind the robot: every placement at L as eqs.
        // 7-9 give it or larger is outside the world, blocked or out of straight reach; at
        // three quarters of it, beside the disc and behind its centre, one is free.
        let x = DVec2::new(3.2, 0.0);
        let (vt, label, _) =
            placed_among(x, 2.0, &[(DVec2::new(1.5, 0.0), 0.6)]).expect("a smaller candidate");
        assert!(label.contains("(candidate 6)"), "{label}");
        assert!(
            vt.y.abs() > 1.0 && vt.x < 5.0,
            "beside the disc, behind its centre: {vt}"
        );
    }

    #[test]
    fn a_target_out_of_reach_gives_way_to_the_next_candidate() {
        let x = DVec2::new(3.2, 0.0);
        // Room on both sides: the first candidate (eqs. 7-9 as they stand), beside the disc.
        let (vt, label, _) = placed(x, 6.0).expect("a target");
        assert!(label.contains("(candidate 1)"), "{label}");
        assert!(vt.y.abs() > 1.0, "beside the disc: {vt}");
        // Walls 1.6 m either side of the line: every placement beside the disc is outside the
        // world at any L, and the centred one behind it is within reach of the robot only from
        // the second candidate on (L grown 1.5 times): the next candidate, not a give-up.
        let (vt, label, way_out) = placed(x, 1.6).expect("a later candidate");
        assert!(!label.contains("(candidate 1)"), "{label}");
        assert!(label.contains("behind centred"), "{label}");
        assert!(vt.x < x.x, "behind the robot: {vt}");
        assert!(
            way_out.is_some(),
            "a way out names the group for the next target"
        );
    }

    #[test]
    fn eqs_7_to_9() {
        let (l1, l2, l) = offsets(2.0, 3.0, 1.5, 1.0);
        assert_eq!((l1, l2), (3.0, 3.0));
        assert!((l - 18f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn risk_grows_with_closeness_and_closing_speed() {
        assert_eq!(risk_level(2.0, 1.5, 0.0, 1.0), 0.0);
        assert!(risk_level(0.5, 1.5, 0.0, 1.0) > risk_level(1.0, 1.5, 0.0, 1.0));
        assert!(risk_level(1.0, 1.5, 0.5, 1.0) > risk_level(1.0, 1.5, 0.0, 1.0));
        assert_eq!(risk_level(0.0, 1.5, 5.0, 1.0), 1.0);
    }
}
