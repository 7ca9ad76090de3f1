//! Escapes from a local minimum: what a planner does once eq. 5 or eq. 6 has fired.
//!
//! The state machine ([`crate::Planner`]) knows only the [`Escape`] trait and its context
//! [`Ctx`]; each escape of the survey is one private submodule:
//!
//! | escape | submodule | what it decides |
//! |---|---|---|
//! | B-APF | `bapf` | a reachable virtual target beside the robot, sides alternating and escalating on repeated minima, chained until Bug's leave condition |
//! | IM-APF (Hao 2023) | `imapf` | risk judgement, targets at the obstacle boundary angles, evaluated; adaptive step |
//! | Li et al. | `li_vtp` | eqs. 7-9 target placement, eq. 10 conical pull, goal suspended |
//! | contour tracing (section 4.1) | `contour` | follow the influence contour, A*-style choice of direction |
//! | T-APF | [`NoEscape`] | none: the minimum ends the run |
//!
//! [`for_algorithm`] picks the escape of an algorithm.

mod bapf;
mod contour;
mod imapf;
mod li_vtp;

use glam::DVec2;

use crate::field::{Approach, Repulsion};
use crate::params::Params;
use crate::step::{Algorithm, FieldReason, GiveUp, Placement};
use crate::world::{Body, Environment, ObstacleRef};

pub use contour::contour_direction;
pub use imapf::{angle_between, boundary_angles};
pub use li_vtp::{offsets, risk_level};

/// What an escape decides in: the robot, the task, the knowledge and the field of this step.
#[derive(Debug, Clone, Copy)]
pub struct Ctx<'a> {
    /// The robot's position.
    pub x: DVec2,
    /// The goal.
    pub goal: DVec2,
    /// The robot's body facing its heading (its disc, or its footprint).
    pub body: Body<'a>,
    /// The robot's top speed (m/s).
    pub max_speed: f64,
    /// The control period (s).
    pub dt: f64,
    /// The parameters.
    pub p: &'a Params,
    /// What the planner knows of the world.
    pub env: &'a Environment,
    /// The repulsion at the robot this step.
    pub rep: &'a Repulsion,
    /// Where minima were detected so far, this one last (escapes avoid leading back).
    pub minima: &'a [DVec2],
    /// The virtual targets reached so far, the last one last (evaluated escapes avoid
    /// going back and forth between two of them).
    pub reached: &'a [DVec2],
}

impl Ctx<'_> {
    /// How often a candidate target at `vt` leads back: the minima within `vt_distance` of
    /// it and the reached targets within half that; each costs an evaluation 5 m.
    pub(crate) fn revisits(&self, vt: DVec2) -> f64 {
        let d = self.p.vt_distance;
        let minima = self
            .minima
            .iter()
            .filter(|m| (**m - vt).length() < d)
            .count();
        let reached = self
            .reached
            .iter()
            .filter(|t| (**t - vt).length() < 0.5 * d)
            .count();
        (minima + reached) as f64
    }
}

/// The escapes a run may still spend (`max_escapes`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Budget {
    used: u32,
    max: u32,
}

impl Budget {
    /// A budget of `max` escapes.
    pub fn new(max: u32) -> Budget {
        Budget { used: 0, max }
    }

    /// Spends one escape, or gives up when none is left.
    pub fn spend(&mut self) -> Result<(), GiveUp> {
        if self.used >= self.max {
            return Err(GiveUp::LocalMinimum(format!(
                "still stuck after {} escapes (max_escapes)",
                self.used
            )));
        }
        self.used += 1;
        Ok(())
    }
}

/// A virtual target to head for.
#[derive(Debug, Clone, PartialEq)]
pub struct Target {
    /// The virtual target.
    pub point: DVec2,
    /// Why it was placed (algorithm and evaluation).
    pub reason: String,
    /// What kind of target it is.
    pub kind: Placement,
    /// Li: the pull toward it is conical (eq. 10) with this `k_vir`, and the goal's is
    /// suspended; `None`: it pulls together with the goal (B-APF, IM-APF).
    pub conical: Option<f64>,
    /// On reaching it, judge the risk again and chain another target if still blocked.
    pub chain: bool,
    /// A way out of a trap: on reaching it, place the next target by this group at once.
    pub then_group: Option<Vec<ObstacleRef>>,
}

/// Why a target is placed when the direct line is blocked at a minimum.
pub(crate) const BLOCKED_AT_MINIMUM: &str = "local minimum with collision risk on the direct line";

/// Spends one escape and makes the target `placed` found (point, reason, way-out group), or
/// gives up saying `who` found none; `conical` and chained as Li's and IM-APF's targets are.
pub(crate) fn chained_target(
    budget: &mut Budget,
    who: &str,
    why: &str,
    conical: Option<f64>,
    place: impl FnOnce() -> Option<(DVec2, String, Option<Vec<ObstacleRef>>)>,
) -> Result<Target, GiveUp> {
    budget.spend()?;
    let Some((point, reason, then_group)) = place() else {
        return Err(GiveUp::LocalMinimum(format!(
            "{who}: no feasible virtual target ({why})"
        )));
    };
    Ok(Target {
        point,
        reason: format!("{why}; {reason}"),
        kind: Placement::Escape,
        conical,
        chain: true,
        then_group,
    })
}

/// At a local minimum near a goal within `rho0` of an obstacle (in a corner, a gap, a niche:
/// the goal's surroundings repel, and the field's minima gather round it): straight to it,
/// or to the start of a straight approach, or round to one ([`crate::field::approach`]);
/// `None` when nothing is within `rho0` of the goal, the goal is far, or it has no approach.
pub(crate) fn approach(ctx: &Ctx) -> Option<Decision> {
    let a = crate::field::approach(ctx.env, ctx.x, ctx.goal, ctx.body, ctx.p, ctx.p.rho0)?;
    let reason = a.reason((ctx.goal - ctx.x).length());
    Some(match a {
        Approach::Straight { .. } => Decision::Direct { reason },
        Approach::Start { point, .. }
        | Approach::Via { point, .. }
        | Approach::Landed { goal: point, .. } => Decision::Target(Target {
            point,
            reason,
            kind: Placement::Approach,
            conical: None,
            chain: false,
            then_group: None,
        }),
    })
}

/// An escape's decision on a local minimum.
#[derive(Debug, Clone, PartialEq)]
pub enum Decision {
    /// The direct line is judged clear: repulsion ignored, straight to the goal.
    Direct {
        /// The judgement, in words with its figures.
        reason: String,
    },
    /// Head for a virtual target.
    Target(Target),
    /// Both fields off: follow the influence contour ([`Escape::trace`]) until it says
    /// otherwise.
    Trace {
        /// Why the contour is traced, in words.
        reason: String,
    },
    /// Nothing to escape from here (eq. 6 caught the robot turning back in free space): the
    /// field goes on.
    Field {
        /// Why.
        reason: FieldReason,
    },
}

/// What follows a chained target that was reached or timed out ([`Escape::on_released`]).
#[derive(Debug, Clone, PartialEq)]
pub enum Release {
    /// Judge the collision risk on the direct line: clear, the target is left; blocked, the
    /// escape chains the next target by the blockers ([`Escape::chain`]).
    Judge,
    /// The escape is over: the field again.
    Field,
    /// The escape goes on with this target.
    Next(Target),
}

/// One step of contour tracing.
#[derive(Debug, Clone, PartialEq)]
pub enum Traced {
    /// The direct line is clear and wide enough (keeping `margin`): go direct while it stays
    /// so.
    Direct {
        /// The judgement, in words.
        reason: String,
        /// The clearance the line keeps (m).
        margin: f64,
    },
    /// The traced obstacles are off the direct line: disregard their repulsion while they stay
    /// off it, and follow the field again.
    Bypassed {
        /// The obstacles bypassed, whose repulsion is disregarded while they stay off the line.
        group: Vec<ObstacleRef>,
        /// Why, in words.
        reason: String,
    },
    /// Go on along the contour with this velocity.
    Move(DVec2),
    /// Turn back along the contour with this velocity (the other way round a contour that
    /// closed on itself): a deliberate reversal, after which eq. 6's window starts again.
    Turned(DVec2),
}

/// An algorithm's escape from a local minimum.
pub trait Escape: std::fmt::Debug + Send {
    /// A local minimum was detected at `ctx.x`: how to leave it (spending from `budget`).
    fn on_minimum(&mut self, ctx: &Ctx, budget: &mut Budget) -> Result<Decision, GiveUp>;

    /// A chained target was reached and the direct line is still blocked by `blockers`: the
    /// next target. Escapes that do not chain have none.
    fn chain(
        &mut self,
        _ctx: &Ctx,
        budget: &mut Budget,
        _blockers: &[ObstacleRef],
        why: &str,
    ) -> Result<Target, GiveUp> {
        budget.spend()?;
        Err(GiveUp::LocalMinimum(format!(
            "no feasible virtual target ({why})"
        )))
    }

    /// A chained target was reached or timed out: what follows. By default the collision
    /// risk is judged ([`Release::Judge`]); B-APF, which has no risk judgement, goes by its
    /// leave condition instead.
    fn on_released(&mut self, _ctx: &Ctx, _budget: &mut Budget) -> Result<Release, GiveUp> {
        Ok(Release::Judge)
    }

    /// Whether a released target with a clear direct line leads to the direct mode (IM-APF)
    /// rather than back to the field.
    fn direct_after_target(&self) -> bool {
        false
    }

    /// The speed cap at `clearance` (IM-APF's adaptive step); `max_speed` by default.
    fn speed_cap(&self, max_speed: f64, _clearance: f64, _p: &Params) -> f64 {
        max_speed
    }

    /// One step of contour tracing, after a [`Decision::Trace`].
    fn trace(&mut self, _ctx: &Ctx) -> Result<Traced, GiveUp> {
        Err(GiveUp::Unreachable(
            "internal: this escape does not trace contours".into(),
        ))
    }

    /// The influence contour ahead while tracing.
    fn preview(&self) -> &[DVec2] {
        &[]
    }
}

/// T-APF: no escape; a detected minimum ends the run.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoEscape;

impl Escape for NoEscape {
    fn on_minimum(&mut self, _ctx: &Ctx, _budget: &mut Budget) -> Result<Decision, GiveUp> {
        Err(GiveUp::LocalMinimum(
            "T-APF has no escape from a local minimum".into(),
        ))
    }
}

/// The escape of a local algorithm; `None` for the A*-based ones (they replan instead) and
/// for `dwa` (its own controller).
pub fn for_algorithm(algorithm: Algorithm) -> Option<Box<dyn Escape>> {
    match algorithm {
        Algorithm::Apf => Some(Box::new(NoEscape)),
        Algorithm::BApf => Some(Box::new(bapf::BApf::default())),
        Algorithm::ImApf => Some(Box::new(imapf::ImApf::default())),
        Algorithm::LiVtp => Some(Box::new(li_vtp::Li)),
        Algorithm::Contour => Some(Box::new(contour::Contour::default())),
        Algorithm::AStar
        | Algorithm::Fusion
        | Algorithm::FusionDd
        | Algorithm::FusionLookahead
        | Algorithm::Hybrid
        | Algorithm::Dwa => None,
    }
}

/// The escapes' tests: a robot of radius 0.25 at 1 m/s with the default parameters.
#[cfg(test)]
mod testing {
    use super::{Ctx, Decision, Placement, approach};
    use crate::field;
    use crate::params::Params;
    use crate::world::{Bounds, Environment, Shape};
    use glam::DVec2;

    /// Calls `f` with the context of a robot at `x` bound for `goal` among `shapes` in
    /// `bounds`, this minimum the only one so far.
    pub(super) fn with_ctx<R>(
        bounds: Bounds,
        shapes: Vec<Shape>,
        x: DVec2,
        goal: DVec2,
        f: impl FnOnce(&Ctx) -> R,
    ) -> R {
        ctx_in(&Environment::new(bounds, shapes), x, goal, &[x], f)
    }

    /// Calls `f` with the context of a robot at `x` bound for `goal` in `env`, after the
    /// minima `minima` (this one last).
    pub(super) fn ctx_in<R>(
        env: &Environment,
        x: DVec2,
        goal: DVec2,
        minima: &[DVec2],
        f: impl FnOnce(&Ctx) -> R,
    ) -> R {
        let p = Params::default();
        let rep = field::repulsion(env, x, 0.25, &p, Some(goal), |_| true);
        f(&Ctx {
            x,
            goal,
            body: crate::world::Body::disc(0.25),
            max_speed: 1.0,
            dt: 0.05,
            p: &p,
            env,
            rep: &rep,
            minima,
            reached: &[],
        })
    }

    /// A niche open toward +x, 1.5 m deep, `w` wide inside on each side of the x axis, its
    /// back wall (0.1 m thick) ending at `back`.
    pub(super) fn niche(back: f64, w: f64) -> Vec<Shape> {
        let t = 0.1;
        vec![
            wall(DVec2::new(back - t, -w - t), DVec2::new(back - t, w + t)),
            wall(DVec2::new(back, w + 0.02), DVec2::new(back + 1.5, w + 0.02)),
            wall(
                DVec2::new(back, -w - 0.02),
                DVec2::new(back + 1.5, -w - 0.02),
            ),
        ]
    }

    /// A wall 4 cm thick from `a` to `b`.
    pub(super) fn wall(a: DVec2, b: DVec2) -> Shape {
        Shape::Rect {
            center: 0.5 * (a + b),
            half_extents: DVec2::new(0.5 * (b - a).length(), 0.02),
            angle: (b - a).to_angle(),
        }
    }

    #[test]
    fn a_goal_in_a_narrow_niche_is_approached_along_its_axis() {
        // A niche open toward +x, 0.58 m wide inside (0.04 m to spare on each side of the
        // 0.25 m disc) and 1.5 m deep, its goal 0.04 m from the back wall; the robot stands
        // off the axis, where the straight line clips the niche's mouth.
        let goal = DVec2::new(0.0, 0.0);
        let back = goal.x - 0.25 - 0.04;
        let shapes = niche(back, 0.29);
        let x = DVec2::new(2.0, 1.6);
        with_ctx(square(5.0), shapes.clone(), x, goal, |ctx| {
            let Some(Decision::Target(t)) = approach(ctx) else {
                panic!("an approach target");
            };
            assert_eq!(t.kind, Placement::Approach);
            // On the niche's axis, outside it, and straight in from there keeping the goal's
            // room.
            assert!(t.point.y.abs() < 1e-9 && t.point.x > 1.2, "{}", t.point);
            let m = field::corridor_margin(ctx.env, t.point, goal, ctx.body, 0.15);
            assert!(ctx.env.body_sweep_free(t.point, goal, ctx.body, m));
            assert!(ctx.env.body_sweep_free(x, t.point, ctx.body, 0.0));
        });
        // Behind the niche's back wall, where no start is in sight: a point round the wall in
        // sight of the robot and of a start (the next leg's start is then in sight).
        let behind = DVec2::new(back - 1.2, 0.3);
        with_ctx(square(5.0), shapes.clone(), behind, goal, |ctx| {
            let Some(Decision::Target(t)) = approach(ctx) else {
                panic!("a target on the way round");
            };
            assert_eq!(t.kind, Placement::Approach);
            assert!(t.reason.contains("on the way round"), "{}", t.reason);
            assert!(ctx.env.body_sweep_free(behind, t.point, ctx.body, 0.0));
            with_ctx(square(5.0), shapes.clone(), t.point, goal, |next| {
                let Some(Decision::Target(s)) = approach(next) else {
                    panic!("the start, in sight from there");
                };
                assert!(s.reason.contains("straight approach"), "{}", s.reason);
            });
        });
        // Landed a centimetre beside a start (as the fusions land, within 1 cm): the line
        // judged from there comes nearer the niche's side than the goal's own margin, so the
        // same start would be placed again at once; the goal itself is the next start.
        // (The nearest start on the axis, 0.6 m in, inside the niche.)
        let beside = goal + DVec2::new(0.6, 0.01);
        with_ctx(square(5.0), shapes.clone(), beside, goal, |ctx| {
            assert!(matches!(
                field::judge(ctx.env, beside, goal, ctx.body, ctx.p.risk_margin),
                field::Risk::Blocked(_)
            ));
            let Some(Decision::Target(t)) = approach(ctx) else {
                panic!("a target");
            };
            assert_eq!(t.point, goal);
            assert!(t.reason.contains("straight in"), "{}", t.reason);
        });
        // On the axis already: straight in.
        with_ctx(square(5.0), shapes, DVec2::new(2.0, 0.0), goal, |ctx| {
            assert!(matches!(approach(ctx), Some(Decision::Direct { .. })));
        });
        // A goal with nothing within rho0 of it is none of its business.
        with_ctx(square(5.0), Vec::new(), DVec2::new(2.0, 1.6), goal, |ctx| {
            assert!(approach(ctx).is_none());
        });
    }

    #[test]
    fn a_goal_in_a_roomy_niche_is_approached_too() {
        // The same niche 1.1 m wide inside, its goal 0.3 m from the back wall and from each
        // side: more room than `risk_margin`, but every wall within rho0, so the field's
        // minima gather at the mouth (near-goal seed 77: B-APF's targets circled the niche
        // for 150 s). Approached along its axis as the narrow one is.
        let goal = DVec2::new(0.0, 0.0);
        let back = goal.x - 0.25 - 0.3;
        let shapes = niche(back, 0.55);
        let x = DVec2::new(2.0, 2.2);
        with_ctx(square(5.0), shapes.clone(), x, goal, |ctx| {
            assert!(ctx.p.risk_margin < 0.3 && 0.3 < ctx.p.rho0);
            assert!(matches!(
                field::judge(ctx.env, x, goal, ctx.body, ctx.p.risk_margin),
                field::Risk::Blocked(_)
            ));
            let Some(Decision::Target(t)) = approach(ctx) else {
                panic!("an approach target");
            };
            assert_eq!(t.kind, Placement::Approach);
            assert!(t.reason.contains("0.300 m of room"), "{}", t.reason);
            assert!(ctx.env.body_sweep_free(x, t.point, ctx.body, 0.0));
            assert!(ctx.env.body_sweep_free(t.point, goal, ctx.body, 0.15));
        });
        // The same walls moved 2.75 m back (beyond rho0 of the goal): the algorithm's own escape.
        with_ctx(square(5.0), niche(back - 2.75, 0.55), x, goal, |ctx| {
            assert!(approach(ctx).is_none());
        });
    }

    #[test]
    fn revisits_count_minima_and_reached_targets_nearby() {
        let x = DVec2::ZERO;
        with_ctx(square(5.0), Vec::new(), x, DVec2::new(4.0, 0.0), |ctx| {
            let reached = [
                DVec2::new(1.0, 0.0),
                DVec2::new(1.2, 0.0),
                DVec2::new(3.0, 0.0),
            ];
            let ctx = Ctx {
                reached: &reached,
                ..*ctx
            };
            // The minimum at the robot (within vt_distance 2) and two targets within 1 m.
            assert_eq!(ctx.revisits(DVec2::new(1.1, 0.0)), 3.0);
            assert_eq!(ctx.revisits(DVec2::new(-4.0, 0.0)), 0.0);
        });
    }

    /// Square bounds from `-half` to `half` on both axes.
    pub(super) fn square(half: f64) -> Bounds {
        Bounds {
            min: DVec2::splat(-half),
            max: DVec2::splat(half),
        }
    }
}
