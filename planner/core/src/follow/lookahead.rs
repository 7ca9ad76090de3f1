//! `fusion-lookahead`: the goal's pull replaced by the pull of a look-ahead point on the path
//! (the R1/R2 family of the survey), obstacles repelling as in T-APF.

use glam::DVec2;

use super::Follower;
use crate::field::{self as apf, Repulsion};
use crate::step::{PlannerSetup, StepOutput};
use crate::world::Environment;

impl Follower {
    /// `fusion-lookahead`: eq. 3 toward a point `lookahead` ahead along the path instead of
    /// the goal; obstacles repel as in T-APF.
    pub(super) fn lookahead_field(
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
}
