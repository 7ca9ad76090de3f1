//! IM-APF (Hao 2023, as the survey reports it): when the collision-risk judgement finds an
//! obstacle on the direct line, virtual-target candidates are generated at the obstacle's
//! boundary angles (the directions that just pass the obstacle group, seen from the robot) and
//! around the robot, then evaluated: feasible ones (clear, reachable in a straight line) are
//! scored by path length via the target, the turn they ask for, and whether they lead back to
//! an earlier minimum; the best wins. The adaptive step lives in the planner's speed cap.

use glam::DVec2;

use super::{BLOCKED_AT_MINIMUM, Budget, Ctx, Decision, Escape, Target, chained_target};
use crate::field::{self, Risk, inflated_outline};
use crate::params::Params;
use crate::step::GiveUp;
use crate::world::ObstacleRef;

/// IM-APF's escape: the side of the goal line its last target lay on (the minima and
/// targets it avoids are the run's).
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct ImApf {
    /// +1 left of the goal direction, -1 right; `None` before the first target.
    side: Option<f64>,
}

/// The evaluation's cost of a chained target on the other side of the goal line than the
/// last one (m): a chain that reverses at every target goes back and forth before one
/// obstacle group, as a revisit does.
const REVERSAL_COST: f64 = 2.0;

impl Escape for ImApf {
    fn on_minimum(&mut self, ctx: &Ctx, budget: &mut Budget) -> Result<Decision, GiveUp> {
        match field::judge(ctx.env, ctx.x, ctx.goal, ctx.body, ctx.p.risk_margin) {
            Risk::Clear => {
                budget.spend()?;
                Ok(Decision::Direct {
                    reason:
                        "local minimum, no collision risk on the direct line: repulsion ignored"
                            .into(),
                })
            }
            Risk::Blocked(blockers) => {
                // A fresh minimum: either side.
                self.side = None;
                self.chain(ctx, budget, &blockers, BLOCKED_AT_MINIMUM)
                    .map(Decision::Target)
            }
        }
    }

    fn chain(
        &mut self,
        ctx: &Ctx,
        budget: &mut Budget,
        blockers: &[ObstacleRef],
        why: &str,
    ) -> Result<Target, GiveUp> {
        let side = self.side;
        let target = chained_target(budget, "im-apf", why, None, || {
            evaluate_targets(ctx, blockers, side).map(|(p, r)| (p, r, None))
        })?;
        self.side = Some(side_of(ctx, target.point));
        Ok(target)
    }

    fn direct_after_target(&self) -> bool {
        true
    }

    /// The adaptive step: slower near obstacles, full speed in free space.
    fn speed_cap(&self, max_speed: f64, clearance: f64, p: &Params) -> f64 {
        max_speed * (clearance / p.rho0).clamp(p.adaptive_min, 1.0)
    }
}

/// The obstacle boundary angles of `points` seen from `x`, relative to the direction `axis`
/// (radians, counter-clockwise positive): the smallest and largest, or `None` when the points
/// surround the robot (no way past on either side).
pub fn boundary_angles(x: DVec2, axis: DVec2, points: &[DVec2]) -> Option<(f64, f64)> {
    if points.is_empty() {
        return None;
    }
    let mut angles: Vec<f64> = points.iter().map(|p| axis.angle_to(*p - x)).collect();
    angles.sort_by(f64::total_cmp);
    // The widest empty sector must contain the backward direction (angle +-pi) for the
    // interval [min, max] to describe the group; otherwise the group wraps around behind.
    let mut widest = (angles[0] + std::f64::consts::TAU) - angles[angles.len() - 1];
    let mut at = angles.len() - 1;
    for i in 0..angles.len() - 1 {
        let gap = angles[i + 1] - angles[i];
        if gap > widest {
            widest = gap;
            at = i;
        }
    }
    if widest < 15f64.to_radians() {
        return None;
    }
    if at == angles.len() - 1 {
        Some((angles[0], angles[angles.len() - 1]))
    } else {
        // The free sector is in front: express the interval as [lo, hi] with hi > pi.
        Some((angles[at + 1], angles[at] + std::f64::consts::TAU))
    }
}

/// The absolute difference of two angles, in [0, pi].
pub fn angle_between(a: f64, b: f64) -> f64 {
    ((a - b + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI).abs()
}

/// The side of the goal line through the robot that `point` lies on: +1 left, -1 right.
fn side_of(ctx: &Ctx, point: DVec2) -> f64 {
    if (ctx.goal - ctx.x).perp_dot(point - ctx.x) < 0.0 {
        -1.0
    } else {
        1.0
    }
}

/// Virtual-target evaluation: the best candidate and the reason, or `None` if none is
/// feasible; a candidate on the other side than `side` (the last chained target's) costs
/// [`REVERSAL_COST`] more.
fn evaluate_targets(
    ctx: &Ctx,
    blockers: &[ObstacleRef],
    side: Option<f64>,
) -> Option<(DVec2, String)> {
    let p = ctx.p;
    let r = ctx.body.radius;
    let to_goal = (ctx.goal - ctx.x).normalize_or(DVec2::X);
    let gap = 2.0 * ctx.body.inscribed() + p.risk_margin;
    let reach = (ctx.goal - ctx.x).length() + p.rho0;
    let group = ctx.env.cluster(blockers, gap, ctx.x, reach);
    let inflate = r + 2.0 * p.risk_margin + 0.1;
    let outline = inflated_outline(ctx.env, &group, inflate);

    // (point, angle from the goal direction, label, tier: tried in order, the next only when
    // none of the one before is feasible).
    let mut candidates: Vec<(DVec2, f64, &'static str, u8)> = Vec::new();
    if let Some((lo, hi)) = boundary_angles(ctx.x, to_goal, &outline) {
        let margin = p.boundary_margin_deg.to_radians();
        for (edge, label) in [(hi, "left boundary angle"), (lo, "right boundary angle")] {
            let angle = if label.starts_with("left") {
                edge + margin
            } else {
                edge - margin
            };
            // First abreast of the group's farthest point along that direction (a target
            // short of it leaves the group on the line from the target to the goal); if that
            // is not feasible (a dense field closes it), as far as the group's points near
            // that boundary reach.
            let dir = DVec2::from_angle(angle).rotate(to_goal);
            let near = outline
                .iter()
                .filter(|q| angle_between(to_goal.angle_to(**q - ctx.x), edge) < 20f64.to_radians())
                .map(|q| (*q - ctx.x).length())
                .fold(p.vt_distance * 0.5, f64::max);
            let far = outline
                .iter()
                .map(|q| (*q - ctx.x).dot(dir))
                .fold(near, f64::max);
            candidates.push((ctx.x + dir * far, angle, label, 0));
            if far > near + 1e-9 {
                candidates.push((ctx.x + dir * near, angle, label, 1));
            }
        }
    }
    for i in 0..16 {
        let angle = (i as f64 / 16.0) * std::f64::consts::TAU;
        let dir = DVec2::from_angle(angle).rotate(to_goal);
        for scale in [1.0, 2.0] {
            candidates.push((ctx.x + dir * p.vt_distance * scale, angle, "ring", 2));
        }
        candidates.push((ctx.x + dir * p.vt_distance * 0.5, angle, "near ring", 3));
    }

    // Boundary-angle candidates first, abreast of the group's far end, then as far as its
    // points near the boundary; the ring around the robot only when none is feasible; a ring
    // at half `vt_distance` only when nothing on the first ring is in straight sight (among
    // close obstacles, as in BARN's fields).
    let mut best: Option<(DVec2, f64, &'static str)> = None;
    for tier in 0..=3 {
        for (vt, angle, label, _) in candidates.iter().copied().filter(|c| c.3 == tier) {
            if (vt - ctx.x).length() < 2.0 * p.vt_reach
                || !ctx
                    .env
                    .body_free(vt, ctx.body.facing_along(ctx.x, vt), p.risk_margin)
                || !ctx.env.body_sweep_free(ctx.x, vt, ctx.body, 0.0)
            {
                continue;
            }
            let turn = angle_between(angle, 0.0);
            let revisit = ctx.revisits(vt);
            let reversal = side.is_some_and(|s| side_of(ctx, vt) != s);
            let cost = (vt - ctx.x).length()
                + (ctx.goal - vt).length()
                + p.turn_weight * turn
                + 5.0 * revisit
                + if reversal { REVERSAL_COST } else { 0.0 };
            if best.is_none_or(|b| cost < b.1) {
                best = Some((vt, cost, label));
            }
        }
        if best.is_some() {
            break;
        }
    }
    best.map(|(vt, cost, label)| (vt, format!("im-apf: {label} candidate, evaluated cost {cost:.2} m, {} obstacle(s) in the group", group.len())))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `evaluate_targets` for a robot at the origin, the goal at (10, 0), among `discs`
    /// (centre, radius), the first of them blocking the direct line.
    fn evaluated(discs: &[(DVec2, f64)]) -> Option<(DVec2, String)> {
        use crate::escape::testing::{square, with_ctx};
        use crate::world::Shape;
        let shapes = discs
            .iter()
            .map(|&(center, radius)| Shape::Circle { center, radius })
            .collect();
        with_ctx(
            square(12.0),
            shapes,
            DVec2::ZERO,
            DVec2::new(10.0, 0.0),
            |ctx| evaluate_targets(ctx, &[ObstacleRef::Static(0)], None),
        )
    }

    #[test]
    fn the_near_ring_is_tried_only_when_nothing_on_the_ring_is_in_sight() {
        // A ring of cylinders 1.6 m around the robot, closed but for gaps narrower than the
        // robot: no boundary angle, nothing at `vt_distance` or twice it in straight sight;
        // inside it, the ring at half `vt_distance`.
        let ring: Vec<(DVec2, f64)> = (0..24)
            .map(|i| {
                (
                    DVec2::from_angle(i as f64 * std::f64::consts::TAU / 24.0) * 1.6,
                    0.15,
                )
            })
            .collect();
        let (vt, label) = evaluated(&ring).expect("a candidate on the near ring");
        assert!(label.contains("near ring"), "{label}");
        assert!((vt.length() - 1.0).abs() < 1e-9, "{vt}");
        // One cylinder ahead and open space: never the near ring.
        let (_, label) = evaluated(&[(DVec2::new(1.5, 0.0), 0.5)]).expect("a candidate");
        assert!(!label.contains("near ring"), "{label}");
    }

    #[test]
    fn a_boundary_target_lies_abreast_of_the_far_side_of_the_group() {
        // A long box just ahead: a target at its near corners' distance would leave the
        // box's far end on the line from the target to the goal (the robot reaches it and is
        // blocked again); the target is as far along its direction as the far end.
        use crate::escape::testing::{square, with_ctx};
        use crate::world::Shape;
        let boxed = Shape::Rect {
            center: DVec2::new(2.5, 0.0),
            half_extents: DVec2::new(1.5, 0.55),
            angle: 0.0,
        };
        with_ctx(
            square(12.0),
            vec![boxed],
            DVec2::ZERO,
            DVec2::new(10.0, 0.0),
            |ctx| {
                let (vt, label) =
                    evaluate_targets(ctx, &[ObstacleRef::Static(0)], None).expect("a candidate");
                assert!(label.contains("boundary angle"), "{label}");
                let margin = ctx.p.risk_margin;
                assert!(
                    ctx.env.sweep_free(vt, ctx.goal, ctx.body.radius, margin),
                    "{vt}"
                );
            },
        );
    }

    #[test]
    fn a_chain_keeps_its_side_when_the_other_is_no_better() {
        // A disc on the goal line: both boundary angles cost the same but for rounding; the
        // side of the last chained target wins.
        let disc = [(DVec2::new(2.0, 0.0), 0.6)];
        use crate::escape::testing::{square, with_ctx};
        use crate::world::Shape;
        let shapes = vec![Shape::Circle {
            center: disc[0].0,
            radius: disc[0].1,
        }];
        with_ctx(
            square(12.0),
            shapes,
            DVec2::ZERO,
            DVec2::new(10.0, 0.0),
            |ctx| {
                for side in [1.0, -1.0] {
                    let (vt, _) = evaluate_targets(ctx, &[ObstacleRef::Static(0)], Some(side))
                        .expect("a candidate");
                    assert_eq!(side_of(ctx, vt), side, "{vt}");
                }
            },
        );
    }

    #[test]
    fn boundary_angles_of_a_group_ahead() {
        let pts = [
            DVec2::new(5.0, -1.0),
            DVec2::new(5.0, 2.0),
            DVec2::new(6.0, 0.0),
        ];
        let (lo, hi) = boundary_angles(DVec2::ZERO, DVec2::X, &pts).expect("ahead");
        assert!((lo - (-1.0f64).atan2(5.0)).abs() < 1e-12);
        assert!((hi - 2.0f64.atan2(5.0)).abs() < 1e-12);
    }

    #[test]
    fn boundary_angles_of_a_group_wrapping_behind() {
        // A U around the robot, open behind it (toward -x).
        let pts: Vec<DVec2> = (-150..=150)
            .step_by(10)
            .map(|d| DVec2::from_angle((d as f64).to_radians()) * 2.0)
            .collect();
        let (lo, hi) = boundary_angles(DVec2::ZERO, DVec2::X, &pts).expect("open behind");
        assert!((lo + 150f64.to_radians()).abs() < 1e-9 && (hi - 150f64.to_radians()).abs() < 1e-9);
        // Closed all around: no boundary.
        let ring: Vec<DVec2> = (0..36)
            .map(|d| DVec2::from_angle((d as f64 * 10.0).to_radians()))
            .collect();
        assert_eq!(boundary_angles(DVec2::ZERO, DVec2::X, &ring), None);
    }
}
