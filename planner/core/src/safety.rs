//! Safety near moving obstacles, which the machine applies to every planner's step (section
//! 4.3 of the survey, and our shield):
//!
//! | what | item |
//! |---|---|
//! | the speed cap near movers that are ahead or closing in, by the clearance now or predicted | [`speed_cap`], [`MoverClearance`] |
//! | the shield: the nearest velocity whose step stays clear of everything known, movers swept relative to their own motion (for a differential footprint in a tight passage, near its own heading) | `shield`, [`SHIELD_MARGIN`] |
//!
//! Both are pure functions of the planner's setup, its picture of the world and the robot's
//! position, with no state. They allocate only near movers: the speed cap its eight candidate
//! speeds when a mover is ahead or closing in, the shield its list of the movers within a
//! step's reach.

use glam::DVec2;

use crate::step::PlannerSetup;
use crate::world::{Body, Environment, Geom, ObstacleRef, Shape};

/// Which clearance to a mover section 4.3's speed cap ([`speed_cap`]) goes
/// by.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MoverClearance {
    /// The clearance now (the path followers).
    Present,
    /// The clearance predicted over `prediction_horizon`, slowing down only where that helps
    /// (the local planners).
    Predicted,
}

const GAIN: f64 = 0.05;

/// Section 4.3: the speed cap near moving obstacles for a robot that would go along
/// `heading` at `speed`, counting the movers that are ahead or closing in; within
/// `slow_radius` the cap shrinks with their clearance, never below `slow_min` of
/// `max_speed`; movers left behind and moving away do not slow the robot.
///
/// - [`MoverClearance::Present`] (`astar` and the fusions with
///   `followers_predict_movers = false`): the clearance now.
/// - [`MoverClearance::Predicted`] (every other planner): the least clearance to any
///   mover within `prediction_horizon`, predicted from both velocities (a disc exactly, by
///   its centre; another shape as the least of five instants). When going on at `speed`
///   is within its cap, the robot does; otherwise, of eight speeds down to the floor, the
///   one with the most predicted clearance (the fastest within `GAIN` of it; with
///   `slow_by_closest_approach`, the clearance at the closest approach at any time ahead,
///   so that putting a meeting off beyond the horizon is no gain) is taken,
///   no faster than its own prediction allows, and only if it gains more than `GAIN` over
///   going on: a mover crossing ahead is passed, not waited for, one coming from the side
///   is not waited for either, and slowing for one mover never leaves the robot in
///   another's way. `slow_min = 1` switches the cap off.
pub fn speed_cap(
    setup: &PlannerSetup,
    env: &Environment,
    x: DVec2,
    heading: DVec2,
    speed: f64,
    clearance_of: MoverClearance,
) -> f64 {
    let p = &setup.params;
    let r = setup.radius;
    let top = speed.min(setup.max_speed).max(0.0);
    if clearance_of == MoverClearance::Present {
        let mut factor: f64 = 1.0;
        for (o, g) in env.sensed_geoms().filter(|(o, _)| o.is_moving()) {
            let sep = g.separation(x);
            let toward = -sep.normal; // from the robot toward the obstacle
            let ahead = heading.dot(toward) > 0.0;
            let closing = o.velocity.dot(-toward) > 0.0;
            if ahead || closing {
                let c = sep.distance - r;
                factor = factor.min((c / p.slow_radius).clamp(p.slow_min, 1.0));
            }
        }
        return top.min(setup.max_speed * factor);
    }
    // Only a mover ahead or closing in slows the robot; whether slowing down helps is
    // judged against every mover (slowing for one must not leave the robot in another's
    // way).
    // (Iterated afresh each time rather than collected; the candidate speeds below are the one
    // allocation, and only when a mover concerns the robot.)
    let movers = || env.sensed_geoms().filter(|(o, _)| o.is_moving());
    let concerned = movers().any(|(o, g)| {
        let toward = -g.separation(x).normal; // from the robot toward the obstacle
        heading.dot(toward) > 0.0 || o.velocity.dot(-toward) > 0.0
    });
    if !concerned {
        return top;
    }
    let horizon = p.prediction_horizon.max(0.0);
    // The least clearance to any of them within the horizon at speed `s`: a disc's at the
    // closest approach of the centres; another shape's the least of five instants (the
    // robot relative to the shape moves along a line).
    let clearance_within = |s: f64, horizon: f64| -> f64 {
        let v = heading * s;
        movers().fold(f64::INFINITY, |least, (o, g)| {
            let u = o.velocity - v;
            let c = match o.shape {
                Shape::Circle { center, radius } => {
                    let rel = center - x;
                    let uu = u.length_squared();
                    let t = if uu > 1e-18 {
                        (-rel.dot(u) / uu).clamp(0.0, horizon)
                    } else {
                        0.0
                    };
                    (rel + u * t).length() - radius
                }
                // (Another shape's least of five instants stays within the horizon.)
                _ => {
                    let h = horizon.min(p.prediction_horizon.max(0.0));
                    (0..5)
                        .map(|k| g.separation(x - u * (h * k as f64 / 4.0)).distance)
                        .fold(f64::INFINITY, f64::min)
                }
            };
            least.min(c - r)
        })
    };
    let clearance = |s: f64| clearance_within(s, horizon);
    // What a speed `s` of clearance `c` within the horizon is ranked by when slowing down:
    // `c`, or with `slow_by_closest_approach` the clearance at the closest approach at any
    // time ahead.
    let rank = |s: f64, c: f64| {
        if p.slow_by_closest_approach {
            clearance_within(s, f64::INFINITY)
        } else {
            c
        }
    };
    let allowed =
        |s: f64, c: f64| s <= setup.max_speed * (c / p.slow_radius).clamp(p.slow_min, 1.0) + 1e-12;
    let c_top = clearance(top);
    if allowed(top, c_top) {
        return top;
    }
    // Slowing down only where it helps: of eight speeds down to the floor, the one with
    // the most predicted clearance (the fastest of those within `GAIN` of it); only when
    // it gains more than `GAIN` over going on at `top` (in front of a mover that crosses
    // the way, slowing down would only wait for it; beside one that comes from the side,
    // it would change nothing); then no faster than its own prediction allows.
    let floor = (p.slow_min * setup.max_speed).min(top);
    // Each rung: its speed, its clearance within the horizon, and what it is ranked by.
    let rungs: Vec<(f64, f64, f64)> = (1..8)
        .map(|k| top * (1.0 - k as f64 / 8.0))
        .filter(|&s| s > floor)
        .chain([floor])
        .map(|s| {
            let c = clearance(s);
            (s, c, rank(s, c))
        })
        .collect();
    let best = rungs
        .iter()
        .map(|&(.., rank)| rank)
        .fold(f64::NEG_INFINITY, f64::max);
    if best <= rank(top, c_top) + GAIN {
        return top;
    }
    let (s, c) = rungs
        .iter()
        .find(|&&(.., rank)| rank >= best - GAIN)
        .map_or((floor, c_top), |&(s, c, _)| (s, c));
    s.min(setup.max_speed * (c / p.slow_radius).clamp(p.slow_min, 1.0))
        .max(floor)
}

/// Clearance the hybrid's shield keeps over the next step (m).
pub const SHIELD_MARGIN: f64 = 0.005;

/// What a differential robot is told when a straight-step check (the hybrid's shield, the
/// other planners' step guard) stopped the velocity `wanted` altogether (`checked` zero): it
/// does not step straight but turns onto the way (in place, along an arc, by a manoeuvre),
/// and the tracking law checks each of those for itself, so with no mover sensed it is
/// handed `wanted`; told to stand within a centimetre or two of posts, it stood there for
/// good. Otherwise, and with a mover sensed (where the stop stands), `checked`.
pub(crate) fn turn_rather_than_stand(
    setup: &PlannerSetup,
    env: &Environment,
    wanted: DVec2,
    checked: DVec2,
) -> DVec2 {
    if checked == DVec2::ZERO
        && wanted != DVec2::ZERO
        && setup.drive.is_some()
        && !env.sensed().any(|o| o.is_moving())
    {
        wanted
    } else {
        checked
    }
}

/// The hybrid's safety shield: the commanded velocity `v` if the robot's disc swept along it
/// for one step stays [`SHIELD_MARGIN`] clear of everything it knows (walls, the static map,
/// the sensed obstacles where they are now, and each moving one along its own motion over
/// the step: the robot's sweep relative to it); otherwise the nearest velocity that does
/// (headings every 11.25 degrees around `v`, four speeds), or standing still; if standing
/// still is not clear either (a mover closes in), the nearest that is at up to `max_speed`
/// in any heading. A plan that
/// grazes an obstacle, a look-ahead point that cuts a corner, an obstacle sensed since the
/// last plan, or a mover closing in can then slow or bend the robot, never run it into what
/// it knows.
pub(crate) fn shield(
    setup: &PlannerSetup,
    env: &Environment,
    x: DVec2,
    heading: f64,
    v: DVec2,
) -> DVec2 {
    shield_over(setup, env, x, heading, v, setup.dt)
}

/// The headings off its own (rad) a differential robot's shield tries when none of the
/// others is clear (see [`shield_over`]).
const NEAR_HEADING: [f64; 9] = [0.0, 0.02, -0.02, 0.05, -0.05, 0.1, -0.1, 0.2, -0.2];

/// How long the local planners' shield holds a step against the movers a laser tracks (s):
/// a step clear for one control period can still lead in between two movers closing in.
pub const MOVER_LOOKAHEAD_S: f64 = 0.25;

/// [`shield`], each step held against the movers for `horizon` (at least a step): the
/// robot's sweep relative to each mover over that time must stay clear of it.
pub(crate) fn shield_over(
    setup: &PlannerSetup,
    env: &Environment,
    x: DVec2,
    heading: f64,
    v: DVec2,
    horizon: f64,
) -> DVec2 {
    let (r, dt) = (setup.radius, setup.dt);
    let hold = horizon.max(dt);
    // A footprint faces along each step it is checked for (standing still, its heading).
    let body = setup.body(heading);
    // The movers a step could meet: within the robot's and their own reach over it.
    let reach = r + SHIELD_MARGIN + (v.length() + setup.max_speed) * hold;
    let movers: Vec<(DVec2, &Geom)> = env
        .sensed_geoms()
        .filter(|(o, g)| {
            o.is_moving() && g.separation(x).distance < reach + o.velocity.length() * hold
        })
        .map(|(o, g)| (o.velocity, g))
        .collect();
    // A step swept by the body `b` translated along it.
    let free_as = |u: DVec2, b: Body<'_>| {
        env.body_translate_free(x, x + u * dt, b, SHIELD_MARGIN)
            && movers
                .iter()
                .all(|(w, g)| b.sweep_clear(g, x, x + (u - *w) * hold, SHIELD_MARGIN))
    };
    let free = |u: DVec2| free_as(u, body.facing_along(x, x + u * dt));
    if free(v) {
        return v;
    }
    let speed = v.length();
    let heading = if speed > 1e-9 { v.to_angle() } else { 0.0 };
    let mut best: Option<(DVec2, f64)> = None;
    for k in 1..=16i32 {
        for sign in [1.0, -1.0] {
            let dir =
                DVec2::from_angle(heading + sign * f64::from(k) * std::f64::consts::PI / 16.0);
            for share in [1.0, 0.6, 0.3, 0.1] {
                let u = dir * speed * share;
                let cost = (u - v).length_squared();
                if best.is_some_and(|b| cost >= b.1) {
                    continue;
                }
                if free(u) {
                    best = Some((u, cost));
                }
            }
        }
    }
    // Slower along the same heading is the other choice.
    for share in [0.6, 0.3, 0.1] {
        let u = v * share;
        let cost = (u - v).length_squared();
        if best.is_none_or(|b| cost < b.1) && free(u) {
            best = Some((u, cost));
        }
    }
    // A differential robot's footprint faces each step it is checked for; in a passage barely
    // wider than the footprint, every heading but its own may sweep a corner into a wall
    // beside it (the ones above step 11.25 degrees from `v`'s). Near its own heading it turns
    // no corner: a step a little off it, swept by the footprint as it stands, is one the
    // tracking law drives as a gentle arc (and checks as one: `track::arc_free`), before
    // standing still. (Forward only: the law turns round rather than reverse.)
    if best.is_none() && setup.drive.is_some() && body.footprint.is_some() {
        for off in NEAR_HEADING {
            let dir = DVec2::from_angle(body.heading + off);
            for share in [1.0, 0.6, 0.3, 0.1] {
                let u = dir * speed * share;
                let cost = (u - v).length_squared();
                if best.is_none_or(|b| cost < b.1) && free_as(u, body) {
                    best = Some((u, cost));
                }
            }
        }
    }
    if best.is_none() && !free(DVec2::ZERO) {
        // Nothing up to this speed is clear and standing still is not either (a mover
        // closes in): evade at up to `max_speed`, any heading, the nearest to `v`.
        for k in 0..32i32 {
            let dir = DVec2::from_angle(heading + f64::from(k) * std::f64::consts::PI / 16.0);
            for share in [1.0, 0.6, 0.3] {
                let u = dir * setup.max_speed * share;
                let cost = (u - v).length_squared();
                if best.is_none_or(|b| cost < b.1) && free(u) {
                    best = Some((u, cost));
                }
            }
        }
    }
    best.map_or(DVec2::ZERO, |b| b.0)
}

/// Backing off: a holonomic robot whose body overlaps what it knows, or stands within
/// [`SHIELD_MARGIN`] of it (where no step the shield allows is clear, standing still
/// included; with a laser, a surface it passes within a cell of, marked since the last step
/// as the laser saw more of it), moves out rather than stand there for ever, as a real
/// stack's recovery does (Nav2's `BackUp`). Of sixteen headings, at the speed that reaches
/// twice the margin in one step (and half that), within `max_speed`, the move whose end and
/// midpoint leave the most clearance, if that gains on standing still and keeps off the
/// world's walls (known exactly, unlike what the laser marked). With movers near, each is
/// judged where it will be (after half a step, a step and [`MOVER_LOOKAHEAD_S`]), and
/// moves at `max_speed` and 0.6 of it are candidates too, to outrun one, but none that takes
/// the body nearer what stands than the margin or than it is. `None` when the body
/// is clear by the margin, or no move gains. Returns the velocity and how far the body is
/// inside the margin (m).
pub(crate) fn back_off(
    setup: &PlannerSetup,
    env: &Environment,
    x: DVec2,
    heading: f64,
) -> Option<(DVec2, f64)> {
    if setup.drive.is_some() {
        return None;
    }
    let body = setup.body(heading);
    let dt = setup.dt;
    let reach = setup.max_speed * dt + SHIELD_MARGIN;
    let clear = |p: DVec2| {
        env.nearest_body(p, body, reach)
            .map_or(f64::INFINITY, |(_, s)| s.distance)
    };
    let c0 = clear(x);
    if c0 >= SHIELD_MARGIN {
        return None;
    }
    // The world's walls are known exactly, unlike a marked cell or a tracked mover: backing
    // out of what the robot believes it overlaps must not take it into a wall (a move that
    // would bring the body's covering circle nearer a wall than the margin, or than it is).
    let wall = |p: DVec2| env.bounds.separation(p).distance - body.radius;
    let keep = wall(x).min(SHIELD_MARGIN);
    let speed = ((2.0 * SHIELD_MARGIN - c0) / dt).min(setup.max_speed);
    // The movers a move could meet within the shield's look-ahead: backing out of one's way
    // is judged where it will be, not where it is (a mover that follows the robot is
    // outrun, up to `max_speed`, not backed away from at a margin's pace).
    let hold = MOVER_LOOKAHEAD_S.max(dt);
    let movers: Vec<(u32, DVec2, &Geom)> = env
        .sensed_geoms()
        .filter(|(o, g)| {
            o.is_moving()
                && g.separation(x).distance - body.radius
                    < reach + (setup.max_speed + o.velocity.length()) * hold
        })
        .map(|(o, g)| (o.id, o.velocity, g))
        .collect();
    // Everything but those movers, where it is (with none near, exactly `clear`).
    let still = |p: DVec2| {
        if movers.is_empty() {
            return clear(p);
        }
        let mut c = f64::INFINITY;
        env.for_each_near_body(p, body, reach, |r, s| {
            if !matches!(r, ObstacleRef::Sensed(id) if movers.iter().any(|m| m.0 == id)) {
                c = c.min(s.distance);
            }
        });
        c
    };
    // The body at `p` after `t`, against each of those movers moved on by `t`.
    let moving = |p: DVec2, t: f64| {
        movers
            .iter()
            .map(|(_, w, g)| body.clearance_to(g, p - *w * t))
            .fold(f64::INFINITY, f64::min)
    };
    // A move's clearance: its end and midpoint against what stands, and against the movers
    // after half a step, a step and the look-ahead; (what stands, the whole).
    let score = |u: DVec2| {
        let end = x + u * dt;
        let standing = still(end).min(still(0.5 * (x + end)));
        let all = standing
            .min(moving(x + u * (0.5 * dt), 0.5 * dt))
            .min(moving(end, dt))
            .min(moving(x + u * hold, hold));
        (standing, all)
    };
    // What stands is what the laser saw the surface of (or the map holds); a mover's disc is
    // a guess at where a body is, its radius fitted and padded. Getting out of a mover's way
    // must not take the body into what stands (nearer than the margin, or than it is): two
    // movers taken for one wide disc around the robot had it back out at full speed into a
    // post (`movers` seed 291, instance 17, with the laser). With no mover near this is the
    // gain on standing still the move needs anyway.
    let keep_still = still(x).min(SHIELD_MARGIN);
    // A negative share is of `max_speed`: outrunning a mover.
    let shares: &[f64] = if movers.is_empty() {
        &[1.0, 0.5]
    } else {
        &[1.0, 0.5, -1.0, -0.6]
    };
    // Standing still is what a move must gain on (with a mover closing in, less than now;
    // with none near, `c0`).
    let (_, stay) = score(DVec2::ZERO);
    let mut best: Option<(DVec2, f64)> = None;
    for k in 0..16 {
        let dir = DVec2::from_angle(heading + f64::from(k) * std::f64::consts::PI / 8.0);
        for &share in shares {
            let s = if share > 0.0 {
                speed * share
            } else {
                -share * setup.max_speed
            };
            let u = dir * s;
            let end = x + u * dt;
            let (standing, c) = score(u);
            if c > stay + 1e-4
                && wall(end) >= keep
                && standing >= keep_still
                && best.is_none_or(|b| c > b.1)
            {
                best = Some((u, c));
            }
        }
    }
    best.map(|(u, _)| (u, SHIELD_MARGIN - c0))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::follow::tests::{disc, jackal, setup};
    use crate::params::Params;
    use crate::world::SensedObstacle;

    #[test]
    fn in_a_passage_barely_wider_than_its_footprint_the_shield_keeps_a_differential_robot_going() {
        // The Jackal facing up a passage 12 mm from the wall on its right and 50 mm from the
        // one on its left, asked to go 50 degrees to the left: every heading the shield tries
        // around that one turns a corner of the footprint into a wall where it stands.
        let mut s = jackal(Params::default());
        s.max_speed = 2.0;
        let wall = |x: f64| Shape::Rect {
            center: DVec2::new(x, 10.0),
            half_extents: DVec2::new(0.1, 3.0),
            angle: 0.0,
        };
        let x = DVec2::new(10.0, 10.0);
        let heading = std::f64::consts::FRAC_PI_2;
        let env = Environment::new(
            s.bounds,
            vec![
                wall(10.0 + 0.165 + 0.012 + 0.1),
                wall(10.0 - 0.165 - 0.05 - 0.1),
            ],
        );
        let v = DVec2::from_angle(heading + 0.86) * 2.0;
        let u = shield(&s, &env, x, heading, v);
        assert!(u.length() > 0.1, "it stood still: {u}");
        let off = crate::world::unicycle::wrap(u.to_angle() - heading);
        assert!(
            off > 0.0 && off <= 0.2 + 1e-9,
            "{off} rad off its heading, toward v"
        );
        assert!(
            env.body_translate_free(x, x + u * s.dt, s.body(heading), SHIELD_MARGIN),
            "the step is clear for the footprint as it stands"
        );
    }

    #[test]
    fn the_shield_moves_a_robot_out_of_a_closing_movers_way() {
        // A slow command (or none) with a disc 2 cm off, closing at 0.8 m/s from behind:
        // nothing at that speed, and not standing still, is clear of it; at up to
        // `max_speed` some heading is, and the shield takes the nearest.
        let s = setup(Params::default());
        let mut env = Environment::new(s.bounds, Vec::new());
        let x = DVec2::new(5.0, 10.0);
        let mover = [disc(7, DVec2::new(4.43, 10.0), 0.3, DVec2::new(0.8, 0.0))];
        env.set_sensed(&mover);
        let (_, geom) = env.sensed_geoms().next().expect("the mover");
        for v in [DVec2::ZERO, DVec2::new(0.1, 0.0)] {
            let u = shield(&s, &env, x, 0.0, v);
            assert!(u.length() > v.length(), "{v} -> {u}");
            assert!(geom.sweep_clear(
                x,
                x + (u - mover[0].velocity) * s.dt,
                s.radius,
                SHIELD_MARGIN
            ));
        }
        // With no mover, standing still stays standing still.
        let env = Environment::new(s.bounds, Vec::new());
        assert_eq!(shield(&s, &env, x, 0.0, DVec2::ZERO), DVec2::ZERO);
    }

    #[test]
    fn the_shield_sweeps_the_step_relative_to_a_closing_mover() {
        // A disc 5 cm from the robot's disc, closing at 1 m/s: a step of 0.5 m/s toward it
        // clears it where it is now, but not where it will be.
        let s = setup(Params::default());
        let mut env = Environment::new(s.bounds, Vec::new());
        let x = DVec2::new(5.0, 10.0);
        let mover = [disc(7, DVec2::new(5.6, 10.0), 0.3, DVec2::new(-1.0, 0.0))];
        env.set_sensed(&mover);
        let v = DVec2::new(0.5, 0.0);
        assert!(env.sweep_free(x, x + v * s.dt, s.radius, SHIELD_MARGIN));
        let u = shield(&s, &env, x, 0.0, v);
        assert_ne!(u, v);
        let (_, geom) = env.sensed_geoms().next().expect("the mover");
        assert!(geom.sweep_clear(
            x,
            x + (u - mover[0].velocity) * s.dt,
            s.radius,
            SHIELD_MARGIN
        ));
    }

    #[test]
    fn held_for_a_quarter_second_the_shield_leaves_a_squeeze_it_would_stand_in() {
        // Two discs 0.1 m off the robot's, above and below, closing at 0.6 m/s each: standing
        // still is clear for a step, so the one-step shield stands; held against them for
        // 0.25 s it is not, and the shield steps out sideways, clear of both for that long.
        let mut s = setup(Params::default());
        s.max_speed = 2.0;
        let mut env = Environment::new(s.bounds, Vec::new());
        let x = DVec2::new(5.0, 10.0);
        let movers = [
            disc(7, DVec2::new(5.0, 9.35), 0.3, DVec2::new(0.0, 0.6)),
            disc(8, DVec2::new(5.0, 10.65), 0.3, DVec2::new(0.0, -0.6)),
        ];
        env.set_sensed(&movers);
        assert_eq!(shield(&s, &env, x, 0.0, DVec2::ZERO), DVec2::ZERO);
        let hold = MOVER_LOOKAHEAD_S;
        let u = shield_over(&s, &env, x, 0.0, DVec2::ZERO, hold);
        assert!(u.x.abs() > 0.5, "{u}");
        for ((_, geom), m) in env.sensed_geoms().zip(&movers) {
            assert!(geom.sweep_clear(x, x + (u - m.velocity) * hold, s.radius, SHIELD_MARGIN));
        }
    }

    #[test]
    fn the_speed_cap_shrinks_only_near_movers_ahead_or_closing_in() {
        let p = Params::default();
        let s = setup(p);
        let mut env = Environment::new(s.bounds, Vec::new());
        let cap = |env: &mut Environment, sensed: &[SensedObstacle]| {
            env.set_sensed(sensed);
            speed_cap(
                &s,
                env,
                DVec2::new(5.0, 10.0),
                DVec2::X,
                s.max_speed,
                MoverClearance::Present,
            )
        };
        let ahead = [disc(1, DVec2::new(6.25, 10.0), 0.5, DVec2::new(0.0, 0.3))];
        // Clearance 0.5 m of slow_radius 2 m: a quarter of max_speed, above slow_min.
        let c = cap(&mut env, &ahead);
        assert!((c - 0.25_f64.max(p.slow_min)).abs() < 1e-9, "{c}");
        // Behind the robot and moving away: no slow-down.
        let behind = [disc(1, DVec2::new(3.75, 10.0), 0.5, DVec2::new(-0.5, 0.0))];
        assert_eq!(cap(&mut env, &behind), 1.0);
        // Behind but closing in: slowed.
        let chasing = [disc(1, DVec2::new(3.75, 10.0), 0.5, DVec2::new(0.5, 0.0))];
        assert!(cap(&mut env, &chasing) < 1.0);
    }

    #[test]
    fn ranked_by_the_closest_approach_the_cap_slows_only_where_slowing_misses_a_mover() {
        // The head-on disc below sits on the robot's line: it is met at every speed, and
        // within the horizon a slower robot only seems farther from it (the meeting put off
        // beyond the horizon). Ranked by the closest approach at any time, no slower speed
        // gains and the robot goes on (its field and the shield steer round). A disc that
        // crosses the line where the robot would be at its speed, and is gone by the time a
        // slower robot gets there, still slows it.
        let x = DVec2::new(5.0, 10.0);
        let cap = |p: Params, sensed: &[SensedObstacle]| {
            let s = setup(p);
            let mut env = Environment::new(s.bounds, Vec::new());
            env.set_sensed(sensed);
            speed_cap(&s, &env, x, DVec2::X, 1.0, MoverClearance::Predicted)
        };
        let horizon = Params::default();
        assert!(!horizon.slow_by_closest_approach);
        let closest = Params {
            slow_by_closest_approach: true,
            ..horizon
        };
        let head_on = [disc(1, DVec2::new(9.0, 10.0), 0.5, DVec2::new(-1.0, 0.0))];
        assert!(cap(horizon, &head_on) < 0.9);
        assert_eq!(cap(closest, &head_on), 1.0);
        let crossing = [disc(1, DVec2::new(7.0, 8.0), 0.5, DVec2::new(0.0, 1.0))];
        let slowed = cap(closest, &crossing);
        assert!(slowed < 0.9, "{slowed}");
        assert!(slowed >= closest.slow_min - 1e-9, "{slowed}");
    }

    #[test]
    fn the_speed_cap_predicts_the_closest_approach_over_the_horizon() {
        let p = Params::default();
        let x = DVec2::new(5.0, 10.0);
        let cap = |p: Params, sensed: &[SensedObstacle], speed: f64| {
            let s = setup(p);
            let mut env = Environment::new(s.bounds, Vec::new());
            env.set_sensed(sensed);
            speed_cap(&s, &env, x, DVec2::X, speed, MoverClearance::Predicted)
        };
        // Head-on, 3.25 m of clearance (beyond slow_radius), closing at 1 m/s: now it does
        // not slow the robot, but within the 2 s horizon the two would meet.
        let head_on = [disc(1, DVec2::new(9.0, 10.0), 0.5, DVec2::new(-1.0, 0.0))];
        let now_only = Params {
            prediction_horizon: 0.0,
            ..p
        };
        assert_eq!(cap(now_only, &head_on, 1.0), 1.0);
        let predicted = cap(p, &head_on, 1.0);
        assert!(predicted < 0.9, "{predicted}");
        // Slowing down gains clearance here (the two meet later and farther apart), and the
        // speed taken is no faster than its own prediction allows.
        let s = setup(p);
        let clearance = |speed: f64| {
            let u = DVec2::new(-1.0, 0.0) - DVec2::X * speed;
            let rel = DVec2::new(4.0, 0.0);
            let t = (-rel.dot(u) / u.length_squared()).clamp(0.0, p.prediction_horizon);
            (rel + u * t).length() - 0.5 - s.radius
        };
        assert!(clearance(predicted) > clearance(1.0) + GAIN);
        let allowed = (clearance(predicted) / p.slow_radius).clamp(p.slow_min, 1.0);
        assert!(predicted <= allowed + 1e-9, "{predicted} {allowed}");
        // The same mover crossing far ahead, moving away sideways: no slow-down.
        let crossing = [disc(1, DVec2::new(9.0, 12.0), 0.5, DVec2::new(0.0, 1.0))];
        assert_eq!(cap(p, &crossing, 1.0), 1.0);
        // A slower request is kept when its own prediction allows it.
        assert_eq!(cap(p, &head_on, 0.2), 0.2);
        // Never below slow_min of max_speed, whatever the prediction.
        for v in [-2.0, -0.5, 0.5] {
            let on_top = [disc(1, DVec2::new(5.8, 10.0), 0.5, DVec2::new(v, 0.0))];
            assert!(cap(p, &on_top, 1.0) >= p.slow_min - 1e-9);
        }
    }

    #[test]
    fn backing_out_of_a_marked_cell_never_goes_into_a_wall() {
        // A marked cell 1 cm inside the disc's edge, below and to the left. In the open the
        // robot backs out up and to the right; 1 cm below the top wall it moves along the
        // wall instead (or not at all), never nearer it than the margin.
        let s = setup(Params::default());
        let cell_at = |x: DVec2| SensedObstacle {
            id: 3,
            shape: Shape::Rect {
                center: x + DVec2::from_angle(-2.0) * 0.265,
                half_extents: DVec2::splat(0.025),
                angle: 0.0,
            },
            velocity: DVec2::ZERO,
        };
        let back_off_at = |x: DVec2| {
            let mut env = Environment::new(s.bounds, Vec::new());
            env.set_sensed(&[cell_at(x)]);
            back_off(&s, &env, x, 0.0)
        };
        let open = DVec2::new(5.0, 10.0);
        let (u, _) = back_off_at(open).expect("backs off");
        assert!(u.y > 0.0, "{u}");
        let top = s.bounds.max.y;
        let near_wall = DVec2::new(5.0, top - s.radius - 0.01);
        if let Some((u, _)) = back_off_at(near_wall) {
            let end = near_wall + u * s.dt;
            assert!(top - end.y - s.radius >= SHIELD_MARGIN - 1e-12, "{u}");
        }
    }

    #[test]
    fn a_body_inside_what_it_knows_backs_out_and_a_clear_one_does_not() {
        let s = setup(Params::default());
        let x = DVec2::new(5.0, 10.0);
        // A cell marked 1 cm inside the disc's edge, ahead and to the left.
        let cell = SensedObstacle {
            id: 3,
            shape: Shape::Rect {
                center: DVec2::new(5.0, 10.0) + DVec2::from_angle(0.5) * 0.265,
                half_extents: DVec2::splat(0.025),
                angle: 0.0,
            },
            velocity: DVec2::ZERO,
        };
        let mut env = Environment::new(s.bounds, Vec::new());
        env.set_sensed(std::slice::from_ref(&cell));
        let (u, overlap) = back_off(&s, &env, x, 0.0).expect("backs off");
        assert!(overlap > SHIELD_MARGIN, "{overlap}");
        // Away from the cell, and clear of it by the margin at the end of the step.
        assert!(u.dot(DVec2::from_angle(0.5)) < 0.0, "{u}");
        assert!(env.disc_free(x + u * s.dt, s.radius, SHIELD_MARGIN));
        // Clear by more than the margin: nothing to do.
        assert!(back_off(&s, &env, x - DVec2::from_angle(0.5) * 0.1, 0.0).is_none());
    }

    #[test]
    fn backing_out_of_a_movers_disc_outruns_the_mover() {
        // The robot's disc 2 cm inside a mover's, which comes on at 1 m/s from behind. Backing
        // away at a margin's pace (about 0.5 m/s) would leave it inside the mover for good;
        // the back-off is judged where the mover will be, so the robot moves off faster
        // than the mover comes and is clear of it after the shield's look-ahead.
        let mut s = setup(Params::default());
        s.max_speed = 2.0;
        let x = DVec2::new(5.0, 10.0);
        let w = DVec2::new(1.0, 0.0);
        let centre = x - DVec2::new(s.radius + 0.3 - 0.02, 0.0);
        let mover = [disc(7, centre, 0.3, w)];
        let mut env = Environment::new(s.bounds, Vec::new());
        env.set_sensed(&mover);
        let (u, overlap) = back_off(&s, &env, x, 0.0).expect("backs off");
        assert!(overlap > 0.02, "{overlap}");
        assert!(u.dot(w) > w.length_squared(), "{u}");
        let (_, geom) = env.sensed_geoms().next().expect("the mover");
        let hold = MOVER_LOOKAHEAD_S;
        let later = geom.separation(x + (u - w) * hold).distance - s.radius;
        let now = geom.separation(x).distance - s.radius;
        assert!(later > now + 0.1, "{now} -> {later}");
        // The same disc standing still: backed away from at the margin's pace, as before.
        let standing = [disc(7, centre, 0.3, DVec2::ZERO)];
        env.set_sensed(&standing);
        let (v, _) = back_off(&s, &env, x, 0.0).expect("backs off");
        assert!(v.length() < u.length(), "{v} {u}");
    }

    #[test]
    fn backing_out_of_a_movers_disc_never_goes_into_what_stands() {
        // Two movers taken for one wide disc, its centre 0.15 m behind the robot, which it
        // overlaps by 0.4 m; a marked cell 3 cm ahead of the body, where getting out of the
        // disc fastest leads. Backing out must leave the cell as clear as the margin.
        let mut s = setup(Params::default());
        s.max_speed = 2.0;
        let x = DVec2::new(5.0, 10.0);
        let centre = x - DVec2::new(0.15, 0.0);
        let cell = SensedObstacle {
            id: 3,
            shape: Shape::Rect {
                center: x + DVec2::new(s.radius + 0.03 + 0.05, 0.0),
                half_extents: DVec2::new(0.05, 0.5),
                angle: 0.0,
            },
            velocity: DVec2::ZERO,
        };
        let sensed = [cell, disc(9, centre, 0.5, DVec2::new(0.8, 0.0))];
        let mut env = Environment::new(s.bounds, Vec::new());
        env.set_sensed(&sensed);
        let (u, overlap) = back_off(&s, &env, x, 0.0).expect("backs off");
        assert!(overlap > 0.3, "{overlap}");
        let (_, cell) = env.sensed_geoms().next().expect("the cell");
        for t in [0.5, 1.0] {
            let c = cell.separation(x + u * (t * s.dt)).distance - s.radius;
            assert!(c >= SHIELD_MARGIN - 1e-12, "{u}: {c} from the cell");
        }
    }
}
