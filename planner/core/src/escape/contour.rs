//! The survey's contour tracing mode (section 4.1). On a local minimum with an obstacle on the
//! direct line, both fields are switched off and the robot follows the obstacle's "influence
//! contour": the level set at clearance `contour_offset` of the distance field of everything
//! near it (obstacles closer together than that merge into one contour). The direction is
//! chosen A*-style: each way is traced ahead and scored `f = g + h`, the contour length to the
//! first point from which the direct line is clear plus the straight distance from there to the
//! goal. The mode ends when the direct line is clear and wide enough (the planner checks it
//! every step). A contour that closes on itself is traced ahead at smaller clearances for a
//! gap it closed; one that closes both ways down to 3 cm, or runs past `contour_max_length`,
//! ends the run as a local minimum the method cannot leave.

use glam::DVec2;

use super::{Budget, Ctx, Decision, Escape, Traced};
use crate::field::{self as risk, Risk};
use crate::params::Params;
use crate::step::{FieldReason, GiveUp};
use crate::world::{Body, Environment, ObstacleRef};

/// The contour tracing escape: the trace under way, if any, and where each trace started
/// in which direction.
#[derive(Debug, Clone, Default)]
pub(super) struct Contour {
    tracing: Option<Tracing>,
    started: Vec<(DVec2, f64)>,
}

/// What a traced way with no exit within `contour_lookahead` costs on top of its length (m).
const NO_EXIT: f64 = 1.0e3;

/// A trace that starts within this of where an earlier one started (m) starts from the same
/// minimum: the robot came back, so that way did not lead out.
const SAME_START: f64 = 0.5;

impl Escape for Contour {
    fn on_minimum(&mut self, ctx: &Ctx, budget: &mut Budget) -> Result<Decision, GiveUp> {
        budget.spend()?;
        let (x, goal, body, p) = (ctx.x, ctx.goal, ctx.body, ctx.p);
        match risk::judge(ctx.env, x, goal, body, p.risk_margin) {
            Risk::Clear => Ok(Decision::Direct {
                reason: "local minimum; the obstacle is off the direct line and the gap is wide enough: repulsion ignored".into(),
            }),
            Risk::Blocked(blockers) => {
                // Trace the first obstacle on the direct line (with what touches it), not
                // everything the line meets farther on.
                // Eq. 6 also fires when the robot turns back in free space (after a trace
                // that led away): with no contour within reach there is nothing to trace yet,
                // and the field leads on toward the obstacle.
                if contour_step(ctx.env, x, body, p, 1.0).is_none() {
                    return Ok(Decision::Field {
                        reason: FieldReason::NoContourInReach,
                    });
                }
                let first = ctx.env.first_along(&blockers, x);
                let group =
                    ctx.env
                        .cluster(&first, 2.0 * body.inscribed() + p.risk_margin, x, (goal - x).length() + p.rho0);
                // Back where a trace started: the way it took led back here, so the other
                // way is taken (as a Bug robot alternates), if its trace found an exit.
                let failed = self
                    .started
                    .iter()
                    .rev()
                    .find(|(at, _)| (*at - x).length() < SAME_START)
                    .map(|(_, direction)| *direction);
                let tracing = Tracing::start(
                    ctx.env,
                    x,
                    goal,
                    body,
                    p,
                    ctx.max_speed,
                    ctx.dt,
                    group,
                    failed,
                )?;
                self.started.push((x, tracing.direction));
                let reason = format!(
                    "local minimum with an obstacle on the direct line: tracing the influence contour {} ({})",
                    if tracing.direction > 0.0 {
                        "counter-clockwise"
                    } else {
                        "clockwise"
                    },
                    if tracing.alternated {
                        format!(
                            "the other way from here led back; A*-style estimate {:.2} m against {:.2} m",
                            tracing.chosen_cost, tracing.other_cost
                        )
                    } else {
                        format!(
                            "A*-style estimate {:.2} m vs {:.2} m",
                            tracing.chosen_cost, tracing.other_cost
                        )
                    }
                );
                self.tracing = Some(tracing);
                Ok(Decision::Trace { reason })
            }
        }
    }

    fn trace(&mut self, ctx: &Ctx) -> Result<Traced, GiveUp> {
        let Some(tracing) = self.tracing.as_mut() else {
            return Err(GiveUp::Unreachable(
                "internal: no contour is being traced".into(),
            ));
        };
        // A contour traced closer than the risk margin (through a gap its first clearance
        // closed) is left with a margin it can keep.
        let margin = ctx.p.risk_margin.min(0.5 * tracing.offset);
        match risk::judge(ctx.env, ctx.x, ctx.goal, ctx.body, margin) {
            Risk::Clear => {
                return Ok(Traced::Direct {
                    reason: "the direct line is clear and wide enough".into(),
                    margin,
                });
            }
            Risk::Blocked(b) if !b.iter().any(|o| tracing.group.contains(o)) => {
                // The traced obstacle is off the direct line, which is wide enough past it:
                // leave the mode, disregard its repulsion, restore the goal's pull.
                return Ok(Traced::Bypassed {
                    group: tracing.group.clone(),
                    reason: "the traced obstacle is off the direct line: bypassed".into(),
                });
            }
            Risk::Blocked(_) => {}
        }
        let v = tracing.advance(ctx.env, ctx.x, ctx.body, ctx.p, ctx.max_speed, ctx.dt)?;
        Ok(if std::mem::take(&mut tracing.turned) {
            Traced::Turned(v)
        } else {
            Traced::Move(v)
        })
    }

    fn preview(&self) -> &[DVec2] {
        self.tracing.as_ref().map_or(&[], |t| &t.preview)
    }
}

/// An ongoing trace.
#[derive(Debug, Clone)]
struct Tracing {
    /// +1 counter-clockwise around the obstacle, -1 clockwise.
    direction: f64,
    /// `f = g + h` of the chosen and the other direction at the start.
    chosen_cost: f64,
    other_cost: f64,
    /// Chosen because the other direction, taken from here before, led back.
    alternated: bool,
    /// The influence contour ahead, as traced at the start.
    preview: Vec<DVec2>,
    /// The obstacle group being traced (grows with what the contour meets).
    group: Vec<ObstacleRef>,
    /// The obstacles the contour followed since its entry point.
    on_loop: Vec<ObstacleRef>,
    /// The group was narrowed to a closed loop's obstacles (once, as a last resort).
    narrowed: bool,
    goal: DVec2,
    /// The first point on the contour and the length traced when it was reached: coming
    /// back to it means the contour closed on itself.
    entry: Option<(DVec2, f64)>,
    traced: f64,
    left_entry: bool,
    flips: u32,
    /// The clearance the contour is traced at: `contour_offset`, or a smaller one with an
    /// exit once the contour closed on itself ([`Tracing::tighter_exit`]).
    offset: f64,
    /// The last step turned back along the contour.
    turned: bool,
}

/// The smallest clearance a contour is traced at (m): closed at this one, both ways, it
/// leaves no gap the robot's disc passes with 3 cm to spare on each side.
const MIN_OFFSET: f64 = 0.03;

/// The unit direction that follows the influence contour from `x`, or `None` with nothing near.
pub fn contour_direction(
    env: &Environment,
    x: DVec2,
    body: Body<'_>,
    p: &Params,
    direction: f64,
) -> Option<DVec2> {
    contour_step(env, x, body, p, direction).map(|(d, _, _)| d)
}

/// The contour direction and the obstacle it follows.
fn contour_step(
    env: &Environment,
    x: DVec2,
    body: Body<'_>,
    p: &Params,
    direction: f64,
) -> Option<(DVec2, ObstacleRef, f64)> {
    let (nearest, sep) = env.nearest_body(x, body, p.rho0.max(3.0 * p.contour_offset))?;
    let clearance = sep.distance;
    let tangent = sep.normal.perp() * direction;
    let correction = p.contour_gain * (p.contour_offset - clearance);
    Some((
        (tangent + correction.clamp(-2.0, 2.0) * sep.normal).normalize_or(tangent),
        nearest,
        clearance,
    ))
}

/// Traces ahead from `x`: `f = g + h` and the points (a way with no exit costs 1 km more).
#[allow(clippy::too_many_arguments)]
fn trace_ahead(
    env: &Environment,
    x0: DVec2,
    goal: DVec2,
    body: Body<'_>,
    p: &Params,
    direction: f64,
    step: f64,
    group: &[ObstacleRef],
) -> (f64, Vec<DVec2>) {
    let mut x = x0;
    let mut body = body;
    let mut len = 0.0;
    let mut points = vec![x0];
    let mut k = 0usize;
    while len < p.contour_lookahead {
        let Some(d) = contour_direction(env, x, body, p, direction) else {
            return (len + (goal - x).length(), points);
        };
        x += d * step;
        // A footprint traced ahead faces the way it goes.
        body = body.facing(d.to_angle());
        len += step;
        k += 1;
        if k.is_multiple_of(4) {
            points.push(x);
            let off_line = match risk::judge(env, x, goal, body, p.risk_margin) {
                Risk::Clear => true,
                Risk::Blocked(b) => !b.iter().any(|o| group.contains(o)),
            };
            if off_line {
                return (len + (goal - x).length(), points);
            }
        }
    }
    (len + (goal - x).length() + NO_EXIT, points)
}

impl Tracing {
    /// Enters the mode at `x`, choosing the direction: the A*-style estimate's, or the other
    /// one than `failed` (taken from here before) when that one found an exit.
    #[allow(clippy::too_many_arguments)]
    fn start(
        env: &Environment,
        x: DVec2,
        goal: DVec2,
        body: Body<'_>,
        p: &Params,
        speed: f64,
        dt: f64,
        group: Vec<ObstacleRef>,
        failed: Option<f64>,
    ) -> Result<Tracing, GiveUp> {
        let step = (speed * dt).max(1e-3);
        let (ccw, ccw_pts) = trace_ahead(env, x, goal, body, p, 1.0, step, &group);
        let (cw, cw_pts) = trace_ahead(env, x, goal, body, p, -1.0, step, &group);
        if ccw_pts.len() < 2 && cw_pts.len() < 2 {
            return Err(GiveUp::LocalMinimum("no influence contour to trace".into()));
        }
        let estimate = if ccw <= cw { 1.0 } else { -1.0 };
        // The other way only if its trace found an exit.
        let other = if estimate > 0.0 { cw } else { ccw };
        let direction = match failed {
            Some(d) if d == estimate && other < NO_EXIT => -d,
            _ => estimate,
        };
        let (chosen_cost, other_cost, preview) = if direction > 0.0 {
            (ccw, cw, ccw_pts)
        } else {
            (cw, ccw, cw_pts)
        };
        Ok(Tracing {
            direction,
            chosen_cost,
            other_cost,
            alternated: direction != estimate,
            preview,
            group,
            on_loop: Vec::new(),
            narrowed: false,
            goal,
            entry: None,
            traced: 0.0,
            left_entry: false,
            flips: 0,
            offset: p.contour_offset,
            turned: false,
        })
    }

    /// A tighter contour with an exit: traced ahead from `x` at half `offset`, then half
    /// again down to [`MIN_OFFSET`], this way and the other, `length` far (at least
    /// `contour_lookahead`): the clearance, the direction and the points of the first that
    /// reaches a point with a clear line past the traced obstacles (with no risk margin: a
    /// straight way for the disc at all).
    fn tighter_exit(
        &self,
        env: &Environment,
        x: DVec2,
        body: Body<'_>,
        p: &Params,
        step: f64,
        length: f64,
    ) -> Option<(f64, f64, Vec<DVec2>)> {
        let mut offset = self.offset;
        while offset > MIN_OFFSET {
            offset = (0.5 * offset).max(MIN_OFFSET);
            // A point with a straight way to the goal at all (no risk margin) opens it.
            let q = Params {
                contour_offset: offset,
                contour_lookahead: length.max(p.contour_lookahead),
                risk_margin: 0.0,
                ..*p
            };
            for direction in [self.direction, -self.direction] {
                let (cost, points) =
                    trace_ahead(env, x, self.goal, body, &q, direction, step, &self.group);
                if cost < NO_EXIT {
                    return Some((offset, direction, points));
                }
            }
        }
        None
    }

    /// The velocity of one step along the contour.
    fn advance(
        &mut self,
        env: &Environment,
        x: DVec2,
        body: Body<'_>,
        p: &Params,
        speed: f64,
        dt: f64,
    ) -> Result<DVec2, GiveUp> {
        let p = &Params {
            contour_offset: self.offset,
            ..*p
        };
        let Some((d, nearest, clearance)) = contour_step(env, x, body, p, self.direction) else {
            // Nothing left to trace around: head for the goal.
            return Ok((self.goal - x).normalize_or_zero() * speed);
        };
        if !matches!(nearest, ObstacleRef::Wall(_)) {
            if !self.group.contains(&nearest) {
                self.group.push(nearest);
            }
            if self.entry.is_some() && !self.on_loop.contains(&nearest) {
                self.on_loop.push(nearest);
            }
        }
        let step = speed * dt;
        self.traced += step;
        if self.traced > p.contour_max_length {
            return Err(GiveUp::LocalMinimum(format!(
                "traced {:.1} m of influence contour without finding a clear line to the goal",
                self.traced
            )));
        }
        match self.entry {
            None if (clearance - p.contour_offset).abs() < 0.1 * p.contour_offset + 0.02 => {
                self.entry = Some((x, self.traced));
                self.on_loop.clear();
            }
            None => {}
            Some((at, since)) => {
                let near = (x - at).length() < (2.0 * step).max(0.5 * p.contour_offset);
                if !self.left_entry && !near {
                    self.left_entry = true;
                } else if self.left_entry
                    && near
                    && self.traced - since > 4.0 * p.contour_offset + 1.0
                {
                    // Closed at this clearance: gaps narrower than twice it (plus the disc)
                    // are closed to the contour, not to the robot. Trace ahead at half the
                    // clearance, then half again, down to `MIN_OFFSET`, both ways, as far as
                    // the closed loop was long; the first that finds an exit is followed.
                    let loop_length = self.traced - since;
                    if let Some((offset, direction, preview)) =
                        self.tighter_exit(env, x, body, p, step, loop_length)
                    {
                        self.offset = offset;
                        self.turned = direction != self.direction;
                        self.direction = direction;
                        self.preview = preview;
                        self.left_entry = false;
                        self.entry = None;
                        self.flips = 0;
                        return Ok(d * speed);
                    }
                    self.flips += 1;
                    if self.flips >= 2
                        && !self.narrowed
                        && !self.on_loop.is_empty()
                        && self.on_loop.len() < self.group.len()
                    {
                        // Closed both ways round only some of the group: the others, which
                        // may be what blocks the line from every point of this loop, are on
                        // another contour. As a last resort the group becomes this loop's
                        // obstacles, so that the robot leaves them once they are off the
                        // direct line (bypassed), and the loop is traced once more.
                        self.group = std::mem::take(&mut self.on_loop);
                        self.narrowed = true;
                        self.flips = 0;
                        self.left_entry = false;
                        self.entry = None;
                        return Ok(d * speed);
                    }
                    if self.flips >= 2 {
                        // Not a proof that the goal cannot be reached (the exit test asks
                        // for a line past every obstacle the trace met): the method found
                        // no way on, which is a local minimum it cannot leave.
                        return Err(GiveUp::LocalMinimum(format!(
                            "the influence contour closed on itself in both directions, and traced ahead down to {MIN_OFFSET} m of clearance with no exit, without a clear line to the goal"
                        )));
                    }
                    // Closed one way: try the other before giving up.
                    self.direction = -self.direction;
                    self.turned = true;
                    self.left_entry = false;
                    self.entry = Some((x, self.traced));
                }
            }
        }
        Ok(d * speed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::escape::testing::{square, with_ctx};
    use crate::world::Shape;

    #[test]
    fn a_trace_from_where_one_started_before_takes_the_other_way() {
        // A wall across the direct line, longer on the left: the estimate goes round its
        // near end on the right (counter-clockwise round the wall); back at the same minimum,
        // the robot traces the other way.
        let wall = || {
            vec![Shape::Rect {
                center: DVec2::new(1.5, 1.0),
                half_extents: DVec2::new(0.1, 3.0),
                angle: 0.0,
            }]
        };
        let goal = DVec2::new(8.0, 0.0);
        let mut contour = Contour::default();
        let mut budget = Budget::new(5);
        let mut trace_from = |x: DVec2| {
            with_ctx(square(10.0), wall(), x, goal, |ctx| {
                match contour.on_minimum(ctx, &mut budget) {
                    Ok(Decision::Trace { reason }) => reason,
                    other => panic!("a trace: {other:?}"),
                }
            })
        };
        let first = trace_from(DVec2::ZERO);
        assert!(
            first.contains("counter-clockwise") && !first.contains("led back"),
            "{first}"
        );
        let second = trace_from(DVec2::ZERO);
        assert!(
            second.contains(" clockwise") && second.contains("led back"),
            "{second}"
        );
        // Elsewhere the estimate decides again.
        let third = trace_from(DVec2::new(0.0, -2.0));
        assert!(!third.contains("led back"), "{third}");
    }

    #[test]
    fn a_minimum_with_no_contour_within_reach_leaves_the_field_on() {
        // Eq. 6 in free space, the direct line blocked far ahead.
        let disc = vec![Shape::Circle {
            center: DVec2::new(6.0, 0.0),
            radius: 0.5,
        }];
        let decision = with_ctx(
            square(10.0),
            disc,
            DVec2::ZERO,
            DVec2::new(8.0, 0.0),
            |ctx| Contour::default().on_minimum(ctx, &mut Budget::new(5)),
        );
        assert!(
            matches!(
                &decision,
                Ok(Decision::Field {
                    reason: FieldReason::NoContourInReach
                })
            ),
            "{decision:?}"
        );
    }
}
