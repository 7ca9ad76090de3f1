//! B-APF: escape a local minimum with a virtual target point alone (no risk judgement, no
//! evaluation). The target is placed beside the robot, across the goal direction, on the side
//! the repulsion already pushes toward; it pulls together with the goal. A minimum detected
//! again near the last one escalates: the target goes farther and turns further back.

use glam::DVec2;

use super::{Budget, Ctx, Decision, Escape, Target};
use crate::step::GiveUp;

/// B-APF's escape: its escalation level is its only state.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct BApf {
    level: u32,
}

impl Escape for BApf {
    fn on_minimum(&mut self, ctx: &Ctx, budget: &mut Budget) -> Result<Decision, GiveUp> {
        budget.spend()?;
        let m = ctx.minima;
        let repeated = m.len() >= 2 && (m[m.len() - 2] - ctx.x).length() < 1.5 * ctx.p.vt_distance;
        self.level = if repeated { self.level + 1 } else { 0 };
        let (point, reason) = place(ctx, self.level);
        Ok(Decision::Target(Target {
            point,
            reason,
            conical: false,
            chain: false,
            then_group: None,
        }))
    }
}

/// The virtual target for escalation `level` (0 for a fresh minimum) and the reason.
fn place(ctx: &Ctx, level: u32) -> (DVec2, String) {
    let to_goal = (ctx.goal - ctx.x).normalize_or(DVec2::X);
    // Side: where the repulsion's component across the goal direction pushes; left if none.
    let across = to_goal.perp_dot(ctx.rep.total);
    let side = if across < -1e-9 { -1.0 } else { 1.0 };
    const ANGLES_DEG: [f64; 4] = [90.0, 110.0, 135.0, 160.0];
    let angle = ANGLES_DEG[(level as usize).min(ANGLES_DEG.len() - 1)].to_radians() * side;
    let dist = ctx.p.vt_distance * (1.0 + level as f64);
    let raw = ctx.x + DVec2::from_angle(angle).rotate(to_goal) * dist;
    // Keep the target inside the world, two robot radii from the walls.
    let b = ctx.env.bounds;
    let m = DVec2::splat(ctx.radius * 2.0);
    let point = raw.clamp(b.min + m, b.max - m);
    (
        point,
        format!(
            "b-apf: {:.0} deg {} of the goal direction at {:.2} m (escalation {level})",
            angle.abs().to_degrees(),
            if side > 0.0 { "left" } else { "right" },
            dist
        ),
    )
}
