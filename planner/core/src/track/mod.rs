//! The tracking law: how a differential robot follows the velocity a planner asks for.
//!
//! Every planner computes a desired velocity in the world frame (the field's, or the plan
//! follower's), as it does for a holonomic robot. For a differential robot the machine turns
//! it into a forward speed and a turn rate with one law, in the spirit of Nav2's Regulated Pure
//! Pursuit:
//!
//! 1. **Turn toward it.** With `alpha` the angle from the heading to the desired direction,
//!    the turn rate is `alpha / TURN_TIME`, within `max_turn_rate`: the heading error decays
//!    with a time constant of [`TURN_TIME`].
//! 2. **Regulate the speed by the heading error.** The forward speed is the desired speed
//!    times `cos(alpha)`; beyond [`ROTATE_IN_PLACE`] of error the robot turns in place. The
//!    law itself never reverses (making room and evading, below, may).
//! 3. **Within its window.** Both are brought within what the accelerations reach in one
//!    step ([`DriveLimits::window`]).
//! 4. **Safe along the arc, and able to stop.** The robot's body (its disc, or its footprint
//!    turning along the arc) swept along the arc the twist drives, for the step and then as
//!    long as braking takes (`|v| / max_accel`; for a footprint, whose corners sweep on while
//!    a turn brakes, the longer of that and `|omega| / max_turn_accel`), must keep the step
//!    guard's margin from everything the planner knows (each mover along its own motion); if
//!    it does not, the speed is cut (a half, a quarter, the least the window allows), the turn
//!    kept. A robot at speed cannot stop at once, so checking the step alone lets it close on
//!    an obstacle it then cannot brake for. Within twice the margin of something (where the
//!    margin is half the clearance) a footprint first takes a twist that ends its step no
//!    nearer than it is, turning less if it must: giving up half its clearance each step, a
//!    corner swinging toward a wall along which it turns would wear the clearance away.
//! 5. **Out of a mover's way.** When even the least of those is reached by a mover, the twist
//!    of the window that keeps the most clearance from every mover over `EVADE_HORIZON`
//!    (`evade`).
//! 6. **Room to turn.** A disc turns in place without moving; a footprint's corner may sweep
//!    into what is beside it. A footprint that may reverse first tries a gentler turn at the
//!    law's speed (a half, a quarter, none): a wide arc clears a wall a sharp turn would swing
//!    a corner into. A footprint that can neither go on nor turn drives straight to the
//!    nearest point along its heading from which the turn keeps [`GUARD_MARGIN`] clear
//!    ([`Room`]); with none within half a metre, where it may reverse, along the nearest arc
//!    (curvature 2 to 8 per metre, backward first) to such a point; with none, where it may
//!    reverse, along a manoeuvre of several moves a search finds ([`Manoeuvre`], the
//!    [`manoeuvre`] module: a lattice of poses, as a hybrid A* plans a car's parking), once
//!    per pose it stands wedged in; or else it takes the clear twist of the window that
//!    leaves the least heading error (`make_room`). A
//!    footprint that cannot reverse keeps the room it has: more than [`ALIGNED`] off the way
//!    it wants, it turns in place rather than drive its covering circle from clear of
//!    everything to within its room to turn (covering less inscribed radius) of something:
//!    the arc of a turn drifts sideways, and a robot left beside a wall with no room to turn
//!    and no reverse stays there.
//!
//! A holonomic robot does not pass here: its planners' velocities are its commands.

pub mod manoeuvre;

pub use manoeuvre::{Manoeuvre, Move, Progress, Search};

use glam::DVec2;

use crate::step::{Observation, PlannerSetup};
use crate::world::unicycle::{arc, wrap};
use crate::world::{Body, DriveLimits, Environment, GUARD_MARGIN, TURN_SLACK, Twist};

/// The time constant of heading alignment (s).
pub const TURN_TIME: f64 = 0.25;
/// Beyond this heading error (rad) the robot turns in place before it drives.
pub const ROTATE_IN_PLACE: f64 = std::f64::consts::FRAC_PI_2;
/// Beyond this heading error (rad) a footprint does not drive its covering circle nearer
/// to what is beside it (step 6 of the module doc).
pub const ALIGNED: f64 = 0.35;
/// How much of its clearance a footprint within twice the guard's margin may lose in a step
/// while it keeps what it has (m; see [`track`]).
const KEEP_SLACK: f64 = 1e-4;
/// How far the covering circle's room is looked for (m).
const TURN_ROOM_RANGE: f64 = 1.0;

/// The twist the law asks for (steps 1 and 2 of the module doc, before the window) to follow
/// the world velocity `desired` from `heading`, controlled every `dt`.
pub fn wanted(heading: f64, desired: DVec2, limits: &DriveLimits, dt: f64) -> Twist {
    let speed = desired.length().min(limits.max_speed);
    if speed < 1e-9 {
        return Twist::default();
    }
    let alpha = wrap(desired.to_angle() - heading);
    let omega = (alpha / TURN_TIME.max(dt)).clamp(-limits.max_turn_rate, limits.max_turn_rate);
    let v = if alpha.abs() < ROTATE_IN_PLACE {
        speed * alpha.cos()
    } else {
        0.0
    };
    Twist { v, omega }
}

/// The twist that follows the desired world velocity `desired` from the pose and twist of
/// `obs`, for a robot with `limits` (see the module doc).
pub fn track(
    setup: &PlannerSetup,
    env: &Environment,
    obs: &Observation,
    limits: &DriveLimits,
    desired: DVec2,
    wedge: &mut Wedge,
) -> Twist {
    let Wedge {
        room,
        manoeuvre,
        searching,
        searched,
        fresh,
    } = wedge;
    let dt = setup.dt;
    let speed = desired.length().min(limits.max_speed);
    let alpha = if speed < 1e-9 {
        0.0
    } else {
        wrap(desired.to_angle() - obs.heading)
    };
    let twist = limits.window(obs.twist, wanted(obs.heading, desired, limits, dt), dt);
    let r = setup.body(obs.heading);
    let margin = env
        .body_guard_margin(obs.position, r, speed * dt)
        .unwrap_or(GUARD_MARGIN);
    // The step, then braking from its speed (a footprint's corners also sweep on while its
    // turn brakes: then the longer of the two).
    let turning = r.footprint.is_some();
    let ahead = |t: Twist| {
        let brake = t.v.abs() / limits.max_accel;
        if turning {
            dt + brake.max(t.omega.abs() / limits.max_turn_accel)
        } else {
            dt + brake
        }
    };
    // A manoeuvre out of a wedge, while each step of it keeps the margin it was planned with.
    if let Some(m) = manoeuvre.as_mut() {
        // Each mover along its own motion too (the manoeuvre was planned among what is
        // there now).
        let movers_clear = |t: Twist| {
            !env.sensed().any(|o| o.is_moving())
                || arc_free(env, obs.position, obs.heading, t, ahead(t), r, 0.0)
        };
        match m.twist(obs, limits, dt) {
            Some(t) if m.step_free(env, obs, t, dt, r, margin) && movers_clear(t) => return t,
            _ => *manoeuvre = None,
        }
    }
    // Making room: straight on to where the footprint can turn, while that stays clear.
    if let Some(m) = *room {
        match m.twist(obs, limits, dt) {
            Some(t) if arc_free(env, obs.position, obs.heading, t, ahead(t), r, margin) => {
                return t;
            }
            _ => *room = None,
        }
    }
    // Room to turn kept: a footprint that cannot reverse, still turning toward the way it
    // wants (more than ALIGNED off) and with its room to turn (its covering circle that far
    // from everything: covering less inscribed radius), turns in place rather than drive
    // that circle nearer: the drift of a turning arc would leave it beside a wall, too near
    // to turn and unable to back away. (Already nearer, in a corridor or a doorway, the law
    // goes on: turning in place there is what wedges a footprint.)
    if turning && limits.max_reverse_speed <= 0.0 && alpha.abs() > ALIGNED && twist.v > 0.0 {
        let clearance = |x: DVec2| {
            env.nearest(x, r.radius + TURN_ROOM_RANGE)
                .map_or(TURN_ROOM_RANGE, |(_, s)| s.distance - r.radius)
        };
        let (end, _) = arc(obs.position, obs.heading, twist, dt);
        let (now, then) = (clearance(obs.position), clearance(end));
        let keep = r.radius - r.inscribed();
        if now >= keep && then < keep {
            let spin = limits.window(
                obs.twist,
                Twist {
                    v: 0.0,
                    omega: twist.omega,
                },
                dt,
            );
            if arc_free(env, obs.position, obs.heading, spin, ahead(spin), r, margin) {
                return spin;
            }
        }
    }
    // The law's speed with a share of its turn rate, within the window.
    let turning_less = |share: f64| {
        let t = Twist {
            v: twist.v,
            omega: twist.omega * share,
        };
        limits.window(obs.twist, t, dt)
    };
    // Within twice the guard's margin of something, the margin is half the clearance, and a
    // twist that takes half of it each step wears it away (a corner swinging toward a wall
    // as the robot turns along it, until it can neither turn nor go on). There a footprint
    // first takes a twist that ends its step no nearer than it is, turning less if it must;
    // only if none does may it give up half.
    if turning && margin < GUARD_MARGIN {
        let clearance = |x: DVec2, heading: f64| {
            env.nearest_body(x, r.facing(heading), 2.0 * GUARD_MARGIN)
                .map_or(2.0 * GUARD_MARGIN, |(_, s)| s.distance)
        };
        let now = clearance(obs.position, obs.heading);
        for share in [1.0, 0.5, 0.25, 0.0] {
            let kept = turning_less(share);
            let moves = kept.v > 0.0 || (share > 0.0 && kept.omega.abs() > 1e-9);
            let (end, heading) = arc(obs.position, obs.heading, kept, dt);
            if moves
                && clearance(end, heading) >= now - KEEP_SLACK
                && arc_free(env, obs.position, obs.heading, kept, ahead(kept), r, margin)
            {
                return kept;
            }
        }
    }
    if arc_free(
        env,
        obs.position,
        obs.heading,
        twist,
        ahead(twist),
        r,
        margin,
    ) {
        return twist;
    }
    // The least forward speed the window allows, then slower shares of the twist's.
    let least = limits.window(
        obs.twist,
        Twist {
            v: 0.0,
            omega: twist.omega,
        },
        dt,
    );
    for share in [0.5, 0.25] {
        let slower = Twist {
            v: (twist.v * share).max(least.v),
            omega: twist.omega,
        };
        if arc_free(
            env,
            obs.position,
            obs.heading,
            slower,
            ahead(slower),
            r,
            margin,
        ) {
            return slower;
        }
    }
    // A mover will reach the robot even if it brakes: get out of its way.
    if env.sensed().any(|o| o.is_moving())
        && !arc_free(env, obs.position, obs.heading, least, ahead(least), r, 0.0)
        && let Some(t) = evade(env, obs, limits, r, dt, &ahead)
    {
        *room = None;
        return t;
    }
    if r.footprint.is_some() {
        // A gentler turn at the speed the law asks: a footprint beside a wall swings a corner
        // into it when it turns sharply, but a wide arc clears it as the robot drives on (as
        // move_base's DWA would pick the clear arc of its window nearest to the one it wants).
        // Only where it may reverse: a wider arc may end where it cannot turn, and a robot
        // that cannot back out of that stays there (measured: `stale-map` seed 13 lost two
        // buildings to it, and BARN-like worlds with the Jackal gained).
        let reverses = limits.max_reverse_speed > 0.0;
        for share in [0.5, 0.25, 0.0].into_iter().filter(|_| reverses) {
            let gentler = turning_less(share);
            if gentler.v > 0.0
                && arc_free(
                    env,
                    obs.position,
                    obs.heading,
                    gentler,
                    ahead(gentler),
                    r,
                    margin,
                )
            {
                return gentler;
            }
        }
        // Straight on or back first; then along an arc (a robot wedged at an angle between
        // posts backs out as it turns, as a driver does: the twist of one step that
        // `make_room` takes can undo the last one, two poses a step apart for ever).
        let straight = || Room::find(env, obs, limits, desired, r, &[0.0]);
        // Only where it may reverse: a forward arc may end where a robot that cannot back out
        // cannot turn either (`differential` seed 202 with the laser, scene 4: it drove into
        // a trap's corner along one and stood there).
        let curved = || {
            reverses
                .then(|| Room::find(env, obs, limits, desired, r, &Room::CURVATURES))
                .flatten()
        };
        for m in std::iter::once_with(straight)
            .chain(std::iter::once_with(curved))
            .flatten()
        {
            if let Some(t) = m.twist(obs, limits, dt)
                && arc_free(env, obs.position, obs.heading, t, ahead(t), r, margin)
            {
                *room = Some(m);
                return t;
            }
        }
        *room = None;
        // No single move makes room: a search over short moves, begun once per pose it stands
        // wedged in and run a bounded share a step, the robot standing while it runs.
        let here = |(x, h): (DVec2, f64)| {
            (x - obs.position).length() < SEARCHED_NEAR && wrap(h - obs.heading).abs() < 0.05
        };
        if searching.as_ref().is_some_and(|s| !here(s.from)) {
            *searching = None;
        }
        if reverses && speed > 1e-9 {
            if searching.is_none() && !searched.is_some_and(here) {
                *searched = Some((obs.position, obs.heading));
                *searching = Some(Search::new(env, obs, limits, desired.to_angle(), r, margin));
            }
            if let Some(s) = searching.as_mut() {
                match s.run(env, r, manoeuvre::PER_STEP) {
                    Progress::Pending => return limits.window(obs.twist, Twist::default(), dt),
                    Progress::Found(mut m) => {
                        *searching = None;
                        if let Some(t) = m.twist(obs, limits, dt)
                            && m.step_free(env, obs, t, dt, r, margin)
                        {
                            *manoeuvre = Some(m);
                            *fresh = true;
                            return t;
                        }
                    }
                    Progress::None => *searching = None,
                }
            }
        }
        return make_room(env, obs, limits, desired, r, margin, dt, &ahead);
    }
    least
}

/// The twists the window reaches from `obs`'s twist in one step of `dt`, on a grid: `n.0 + 1`
/// speeds from the most backward (at most `reach.0` back) to the most forward (at most
/// `reach.1`), each with `n.1 + 1` turn rates across the window.
fn window_grid<'a>(
    obs: &'a Observation,
    limits: &'a DriveLimits,
    dt: f64,
    reach: (f64, f64),
    n: (usize, usize),
) -> impl Iterator<Item = Twist> + 'a {
    let (dv, dw) = (limits.max_accel * dt, limits.max_turn_accel * dt);
    let v_lo = (obs.twist.v - dv).max(-reach.0);
    let v_hi = (obs.twist.v + dv).min(reach.1);
    let w_lo = (obs.twist.omega - dw).max(-limits.max_turn_rate);
    let w_hi = (obs.twist.omega + dw).min(limits.max_turn_rate);
    (0..=n.0).flat_map(move |i| {
        (0..=n.1).map(move |j| {
            let command = Twist {
                v: v_lo + (v_hi - v_lo).max(0.0) * i as f64 / n.0 as f64,
                omega: w_lo + (w_hi - w_lo).max(0.0) * j as f64 / n.1 as f64,
            };
            limits.window(obs.twist, command, dt)
        })
    })
}

/// How far ahead an evasion looks (s).
const EVADE_HORIZON: f64 = 1.0;

/// A robot that a mover will reach even if it brakes: of the twists the window reaches (five
/// speeds from the most reverse to the most forward it may, five turn rates), those whose arc
/// and braking stay clear of what does not move, the one that keeps the most clearance from
/// every mover over [`EVADE_HORIZON`] (its covering circle driving the twist, each mover
/// along its reported velocity); `None` with no mover near or no twist clear.
fn evade(
    env: &Environment,
    obs: &Observation,
    limits: &DriveLimits,
    body: Body<'_>,
    dt: f64,
    ahead: &dyn Fn(Twist) -> f64,
) -> Option<Twist> {
    let movers: Vec<_> = env.sensed_geoms().filter(|(o, _)| o.is_moving()).collect();
    if movers.is_empty() {
        return None;
    }
    let mut still = env.clone();
    let fixed: Vec<_> = env.sensed().filter(|o| !o.is_moving()).cloned().collect();
    still.set_sensed(&fixed);
    let mut best: Option<(f64, Twist)> = None;
    let reach = (limits.max_reverse_speed, limits.max_speed);
    for t in window_grid(obs, limits, dt, reach, (4, 4)) {
        if !arc_free(&still, obs.position, obs.heading, t, ahead(t), body, 0.0) {
            continue;
        }
        let least = (0..=10)
            .map(|k| {
                let at = EVADE_HORIZON * k as f64 / 10.0;
                let (p, _) = arc(obs.position, obs.heading, t, at);
                movers
                    .iter()
                    .map(|(o, g)| g.translated(o.velocity * at).separation(p).distance)
                    .fold(f64::INFINITY, f64::min)
                    - body.radius
            })
            .fold(f64::INFINITY, f64::min);
        if best.is_none_or(|(b, _)| least > b) {
            best = Some((least, t));
        }
    }
    best.map(|b| b.1)
}

/// A footprint's way out of a wedge, where it can neither follow the law nor turn in place: a
/// straight move along its heading (backward where the robot may reverse) to the nearest
/// point from which it can turn to the desired heading in place, driven at up to `CREEP`;
/// the law takes over again once it is there, or as soon as the move is not clear.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Room {
    from: DVec2,
    heading: f64,
    /// Signed distance along the heading (m; negative: backward).
    distance: f64,
    /// The move's curvature (1/m; 0: straight, positive: turning left as it goes forward).
    curvature: f64,
}

impl Room {
    /// Distances tried along the heading (m).
    const DISTANCES: [f64; 8] = [0.03, 0.06, 0.1, 0.15, 0.2, 0.3, 0.4, 0.5];

    /// Curvatures tried for an arc (1/m), gentlest first, where no straight move makes room.
    const CURVATURES: [f64; 6] = [2.0, -2.0, 4.0, -4.0, 8.0, -8.0];

    /// The nearest move along one of `curvatures` (0: straight on or back), backward first
    /// where the robot may reverse, clear of everything, from whose end the footprint turns
    /// to `desired` in place keeping [`GUARD_MARGIN`]; `None` if there is none within half a
    /// metre. An arc is driven at [`CREEP`].
    fn find(
        env: &Environment,
        obs: &Observation,
        limits: &DriveLimits,
        desired: DVec2,
        body: Body<'_>,
        curvatures: &[f64],
    ) -> Option<Room> {
        let want = desired.to_angle();
        let dir = DVec2::from_angle(obs.heading);
        let signs: &[f64] = if limits.max_reverse_speed > 0.0 {
            &[-1.0, 1.0]
        } else {
            &[1.0]
        };
        let clear = |d: f64, sign: f64, k: f64| {
            if k == 0.0 {
                let end = obs.position + dir * (sign * d);
                return env.body_translate_free(obs.position, end, body, 0.0)
                    && env.body_turn_free(end, body, want, GUARD_MARGIN);
            }
            let top = if sign < 0.0 {
                limits.max_reverse_speed
            } else {
                limits.max_speed
            };
            let t = Twist {
                v: sign * CREEP.min(top),
                omega: k * sign * CREEP.min(top),
            };
            if t.omega.abs() > limits.max_turn_rate || t.v.abs() < 1e-9 {
                return false;
            }
            let time = d / t.v.abs();
            let (end, h) = arc(obs.position, obs.heading, t, time);
            arc_free(env, obs.position, obs.heading, t, time, body, 0.0)
                && env.body_turn_free(end, body.facing(h), want, GUARD_MARGIN)
        };
        Self::DISTANCES.iter().find_map(|&d| {
            signs.iter().find_map(|&sign| {
                curvatures
                    .iter()
                    .find(|&&k| clear(d, sign, k))
                    .map(|&k| Room {
                        from: obs.position,
                        heading: obs.heading,
                        distance: sign * d,
                        curvature: k,
                    })
            })
        })
    }

    /// This step's twist toward the move's end; `None` once it is there.
    fn twist(&self, obs: &Observation, limits: &DriveLimits, dt: f64) -> Option<Twist> {
        // How far along: by the heading turned on an arc (its length times the curvature).
        let done = if self.curvature == 0.0 {
            (obs.position - self.from).dot(DVec2::from_angle(self.heading))
        } else {
            wrap(obs.heading - self.heading) / self.curvature
        };
        let left = self.distance - done;
        if left.abs() < 1e-3 || left * self.distance < 0.0 {
            return None;
        }
        // No faster than it can stop at the end, nor than CREEP.
        let stop = (2.0 * limits.max_accel * left.abs()).sqrt();
        let v = left.signum() * CREEP.min(stop).min(left.abs() / dt);
        let omega = self.curvature * v;
        Some(limits.window(obs.twist, Twist { v, omega }, dt))
    }
}

/// What a footprint does across steps to get out of a wedge: a move under way to where it
/// can turn ([`Room`]), a manoeuvre a search found ([`Manoeuvre`]), the search under way,
/// and where it last began one.
#[derive(Debug, Clone, Default)]
pub struct Wedge {
    room: Option<Room>,
    manoeuvre: Option<Manoeuvre>,
    searching: Option<Search>,
    searched: Option<(DVec2, f64)>,
    /// Whether the manoeuvre was planned at the last step.
    fresh: bool,
}

impl Wedge {
    /// The manoeuvre planned at the last step, once (`None` at the steps after).
    pub fn take_planned(&mut self) -> Option<&Manoeuvre> {
        std::mem::take(&mut self.fresh)
            .then_some(self.manoeuvre.as_ref())
            .flatten()
    }
}

/// Within this of where it last searched (m), and facing the same way, a wedged footprint
/// does not search again.
const SEARCHED_NEAR: f64 = 0.01;

/// The fastest a footprint creeps while it makes room to turn (m/s).
const CREEP: f64 = 0.5;

/// A footprint that can neither follow the law nor turn in place (a corner would sweep into
/// what is beside it): of the twists the window reaches (forward and, where the robot may,
/// backward at up to [`CREEP`], every turn rate), the clear ones are ranked by the heading
/// error to `desired` they leave; the first from whose end the footprint can turn to
/// `desired` in place (keeping [`GUARD_MARGIN`]) is taken, else the best aligned that
/// moves; with none clear, the stop the window allows.
#[allow(clippy::too_many_arguments)]
fn make_room(
    env: &Environment,
    obs: &Observation,
    limits: &DriveLimits,
    desired: DVec2,
    body: Body<'_>,
    margin: f64,
    dt: f64,
    ahead: &dyn Fn(Twist) -> f64,
) -> Twist {
    let want = desired.to_angle();
    // (heading error left, the twist, its end pose)
    let mut clear: Vec<(f64, Twist, DVec2, f64)> = Vec::new();
    let reach = (
        limits.max_reverse_speed.min(CREEP),
        limits.max_speed.min(CREEP),
    );
    for t in window_grid(obs, limits, dt, reach, (4, 8)) {
        let moves = t.v.abs() > 1e-9 || t.omega.abs() > 1e-9;
        if moves && arc_free(env, obs.position, obs.heading, t, ahead(t), body, margin) {
            let (p, h) = arc(obs.position, obs.heading, t, dt);
            clear.push((wrap(want - h).abs(), t, p, h));
        }
    }
    clear.sort_by(|a, b| a.0.total_cmp(&b.0));
    clear
        .iter()
        .find(|(_, _, p, h)| env.body_turn_free(*p, body.facing(*h), want, GUARD_MARGIN))
        .or(clear.first())
        .map_or_else(|| limits.window(obs.twist, Twist::default(), dt), |c| c.1)
}

/// Whether a disc of radius `r` swept along the arc of `twist` over `dt` from `x`, `theta`
/// keeps `margin` from everything known: the arc as chords of at most 0.1 rad each, each chord
/// swept with the disc grown by its sagitta (the arc's farthest departure from the chord),
/// against everything where it is now and against each mover along its reported motion.
pub fn arc_free<'b>(
    env: &Environment,
    x: DVec2,
    theta: f64,
    twist: Twist,
    dt: f64,
    body: impl Into<Body<'b>>,
    margin: f64,
) -> bool {
    let body = body.into();
    if body.footprint.is_some() {
        return footprint_arc_free(env, x, theta, twist, dt, body, margin);
    }
    let r = body.radius;
    let turn = (twist.omega * dt).abs();
    let n = (turn / 0.1).ceil().max(1.0) as usize;
    let sagitta = if twist.omega.abs() > 1e-9 {
        let radius = (twist.v / twist.omega).abs();
        radius * (1.0 - (0.5 * turn / n as f64).cos())
    } else {
        0.0
    };
    let mut a = x;
    (1..=n).all(|k| {
        let (t0, t1) = (dt * (k - 1) as f64 / n as f64, dt * k as f64 / n as f64);
        let (b, _) = arc(x, theta, twist, t1);
        // Everything where it is now, and each mover along its own motion: the chord swept
        // relative to it (as the shield sweeps a step).
        let free = env.sweep_free(a, b, r + sagitta, margin)
            && env
                .sensed_geoms()
                .filter(|(o, _)| o.is_moving())
                .all(|(o, g)| {
                    g.sweep_clear(
                        a - o.velocity * t0,
                        b - o.velocity * t1,
                        r + sagitta,
                        margin,
                    )
                });
        a = b;
        free
    })
}

/// [`arc_free`] for a footprint: the poses along the arc at most [`TURN_SLACK`] of travel
/// apart at the footprint's farthest point (and of each mover's), each keeping the margin
/// and half that travel from everything where it is then.
fn footprint_arc_free(
    env: &Environment,
    x: DVec2,
    theta: f64,
    twist: Twist,
    dt: f64,
    body: Body<'_>,
    margin: f64,
) -> bool {
    let fastest = env
        .sensed()
        .map(|o| o.velocity.length())
        .fold(0.0, f64::max);
    let travel = body.reach(twist.v.abs() * dt, twist.omega * dt) + fastest * dt;
    // Finer near what it could touch: the slack within a quarter of the clearance now.
    let now = env
        .nearest_body(x, body.facing(theta), TURN_SLACK)
        .map_or(TURN_SLACK, |(_, s)| s.distance.max(0.0));
    let step = (0.5 * now).clamp(1e-5, TURN_SLACK);
    let n = ((travel / step).ceil() as usize).clamp(1, 4000);
    let slack = 0.5 * travel / n as f64;
    let movers: Vec<_> = env.sensed_geoms().filter(|(o, _)| o.is_moving()).collect();
    (0..=n).all(|k| {
        let t = dt * k as f64 / n as f64;
        let (p, h) = arc(x, theta, twist, t);
        let b = body.facing(h);
        // Everything where it is now (a mover there too: it is checked again where it
        // will be), then each mover where it will be.
        env.body_free(p, b, margin + slack)
            && movers
                .iter()
                .all(|(o, g)| b.clearance_to(&g.translated(o.velocity * t), p) >= margin + slack)
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Params;
    use crate::world::{Bounds, SensedObstacle, Shape};
    use std::f64::consts::{FRAC_PI_2, PI};

    const JACKAL: DriveLimits = DriveLimits::JACKAL;

    fn setup() -> PlannerSetup {
        PlannerSetup {
            bounds: Bounds {
                min: DVec2::ZERO,
                max: DVec2::new(20.0, 20.0),
            },
            static_map: Vec::new(),
            map_cell: None,
            goal: DVec2::new(18.0, 10.0),
            radius: 0.27,
            footprint: None,
            max_speed: 2.0,
            goal_tolerance: 0.1,
            dt: 0.05,
            drive: Some(JACKAL),
            params: Params::default(),
        }
    }

    /// [`setup`] with the Jackal's footprint.
    fn jackal_setup() -> PlannerSetup {
        PlannerSetup {
            footprint: Some(vec![
                DVec2::new(-0.21, -0.165),
                DVec2::new(0.21, -0.165),
                DVec2::new(0.21, 0.165),
                DVec2::new(-0.21, 0.165),
            ]),
            radius: 0.21f64.hypot(0.165),
            ..setup()
        }
    }

    /// One sensed disc (id 0).
    fn sensed_disc(center: DVec2, radius: f64, velocity: DVec2) -> [SensedObstacle; 1] {
        [SensedObstacle {
            id: 0,
            shape: Shape::Circle { center, radius },
            velocity,
        }]
    }

    fn obs(heading: f64, twist: Twist) -> Observation<'static> {
        Observation {
            step: 0,
            time: 0.0,
            position: DVec2::new(10.0, 10.0),
            velocity: DVec2::from_angle(heading) * twist.v,
            heading,
            twist,
            obstacles: &[],
            scan: None,
        }
    }

    /// The Jackal's footprint on `setup()`, with `reverse` m/s of reversing, among `posts`
    /// (centre, radius): drives the law toward `desired` for `steps` steps from (10, 10)
    /// heading 0; the poses, and whether the footprint kept clear at every one.
    fn drive_footprint(
        posts: &[(DVec2, f64)],
        reverse: f64,
        desired: DVec2,
        steps: usize,
    ) -> (Vec<(DVec2, f64)>, bool) {
        let shapes: Vec<Shape> = posts
            .iter()
            .map(|&(center, radius)| Shape::Circle { center, radius })
            .collect();
        drive_footprint_among(shapes, reverse, 0.0, desired, steps)
    }

    /// [`drive_footprint`] among any `shapes`, from heading `heading`.
    fn drive_footprint_among(
        shapes: Vec<Shape>,
        reverse: f64,
        heading: f64,
        desired: DVec2,
        steps: usize,
    ) -> (Vec<(DVec2, f64)>, bool) {
        let mut s = jackal_setup();
        let limits = DriveLimits {
            max_reverse_speed: reverse,
            ..JACKAL
        };
        s.drive = Some(limits);
        let env = Environment::new(s.bounds, shapes);
        let (mut x, mut h, mut tw) = (DVec2::new(10.0, 10.0), heading, Twist::default());
        let mut room = Wedge::default();
        let mut poses = vec![(x, h)];
        let mut clear = true;
        for step in 0..steps {
            let o = Observation {
                step: step as u64,
                time: step as f64 * s.dt,
                position: x,
                velocity: DVec2::from_angle(h) * tw.v,
                heading: h,
                twist: tw,
                obstacles: &[],
                scan: None,
            };
            tw = limits.window(tw, track(&s, &env, &o, &limits, desired, &mut room), s.dt);
            (x, h) = arc(x, h, tw, s.dt);
            clear &= env.body_free(x, s.body(h), 0.0);
            poses.push((x, h));
        }
        (poses, clear)
    }

    #[test]
    fn a_footprint_wedged_among_posts_backs_out_along_an_arc_to_turn() {
        // The Jackal among BARN-like posts of 0.075 m on a 0.15 m lattice (`planner generate
        // barn-like --robot jackal --seed 4747`, world 4, where the hybrid stood to
        // `max_escapes`), facing up into a row of posts with a column of them on its right,
        // wanting to turn round: its corners sweep into the row or the column wherever it
        // stands along its heading within half a metre, forward or back; backing out along an
        // arc away from the column makes the room.
        let posts = [
            (-0.2982, -0.5899),
            (0.3018, -0.5899),
            (0.3018, -0.4399),
            (0.3018, -0.2899),
            (0.3018, -0.1399),
            (0.3018, 0.0101),
            (0.3018, 0.1601),
            (0.0018, 0.3101),
            (0.1518, 0.3101),
            (0.3018, 0.3101),
            (-0.1482, 0.4601),
            (0.0018, 0.4601),
            (0.1518, 0.4601),
            (0.3018, 0.4601),
            (-0.1482, 0.6101),
            (0.0018, 0.6101),
            (0.3018, 0.6101),
        ];
        let shapes: Vec<Shape> = posts
            .iter()
            .map(|&(x, y)| Shape::Circle {
                center: DVec2::new(10.0 + x, 10.0 + y),
                radius: 0.075,
            })
            .collect();
        let (heading, desired) = (-4.694921120498765, DVec2::new(-0.0188, -0.1991));
        let s = jackal_setup();
        let env = Environment::new(s.bounds, shapes.clone());
        let o = Observation {
            step: 0,
            time: 0.0,
            position: DVec2::new(10.0, 10.0),
            velocity: DVec2::ZERO,
            heading,
            twist: Twist::default(),
            obstacles: &[],
            scan: None,
        };
        let body = s.body(heading);
        let limits = DriveLimits {
            max_reverse_speed: 2.0,
            ..JACKAL
        };
        assert_eq!(Room::find(&env, &o, &limits, desired, body, &[0.0]), None);
        assert!(Room::find(&env, &o, &limits, desired, body, &Room::CURVATURES).is_some());
        let (poses, clear) = drive_footprint_among(shapes, 2.0, heading, desired, 160);
        assert!(clear, "the footprint touched a post");
        let turned = poses
            .iter()
            .any(|&(_, h)| wrap(desired.to_angle() - h).abs() < 0.3);
        assert!(
            turned,
            "it never faced the way it wants: {:?}",
            poses.last()
        );
    }

    /// BARN-like posts of 0.075 m on BARN's 0.15 m lattice around a Jackal wedged between a
    /// column of them on its left and one ahead (`planner generate barn-like --robot jackal
    /// --seed 2512`, world 14, where the hybrid stood to `max_escapes`), as lattice indices,
    /// placed so that the robot stands at (10, 10).
    fn wedged_posts() -> Vec<Shape> {
        let lattice = [
            (0, 52),
            (0, 53),
            (5, 53),
            (6, 53),
            (0, 54),
            (7, 54),
            (0, 55),
            (5, 55),
            (0, 56),
            (0, 57),
            (0, 58),
            (8, 58),
            (0, 59),
            (0, 60),
            (2, 60),
            (0, 61),
            (0, 62),
            (0, 63),
        ];
        lattice
            .iter()
            .map(|&(i, j)| Shape::Circle {
                center: DVec2::new(
                    10.0 + 4.152 - 4.425 + 0.15 * f64::from(i),
                    10.0 - 8.758 + 0.075 + 0.15 * f64::from(j),
                ),
                radius: 0.075,
            })
            .collect()
    }

    /// The Jackal reversing at up to 2 m/s.
    const REVERSING: DriveLimits = DriveLimits {
        max_reverse_speed: 2.0,
        ..JACKAL
    };

    /// The heading of the robot in [`wedged_posts`] (rad: facing up, a little to the right).
    const WEDGED: f64 = 1.455;

    /// The Jackal at rest at (10, 10) among [`wedged_posts`], facing [`WEDGED`]: its set-up,
    /// its picture of the posts, its observation and the law's margin there.
    fn wedge_scene() -> (PlannerSetup, Environment, Observation<'static>, f64) {
        let s = jackal_setup();
        let env = Environment::new(s.bounds, wedged_posts());
        let o = obs(WEDGED, Twist::default());
        let margin = env
            .body_guard_margin(o.position, s.body(WEDGED), 0.1)
            .expect("a post near");
        (s, env, o, margin)
    }

    #[test]
    fn a_footprint_no_single_move_frees_searches_a_manoeuvre_and_turns() {
        // Facing up (1.455 rad) with the column 6 cm from its left side and a post 3 cm ahead,
        // wanting to go right: no move along one arc within half a metre leaves it where it
        // can turn, and one-step twists undid each other (the hybrid stood there 80 s).
        let (heading, desired) = (WEDGED, DVec2::new(2.0, 0.0));
        let (s, env, o, margin) = wedge_scene();
        let body = s.body(heading);
        let limits = REVERSING;
        assert_eq!(Room::find(&env, &o, &limits, desired, body, &[0.0]), None);
        assert_eq!(
            Room::find(&env, &o, &limits, desired, body, &Room::CURVATURES),
            None
        );
        let m = Manoeuvre::search(&env, &o, &limits, 0.0, body, margin).expect("a manoeuvre");
        assert!(m.moves().len() >= 2, "{:?}", m.moves());
        // Driven by the law: it turns to face the way it wants without touching a post.
        let (poses, clear) = drive_footprint_among(wedged_posts(), 2.0, heading, desired, 100);
        assert!(clear, "the footprint touched a post");
        let faced = poses.iter().position(|&(_, h)| wrap(h).abs() < ALIGNED);
        assert!(
            faced.is_some(),
            "it never faced the way it wants: {:?}",
            poses.last()
        );
    }

    #[test]
    fn a_manoeuvre_keeps_its_margin_along_every_move() {
        // The search's moves, driven exactly from the wedge, keep the margin at every pose
        // (checked every half millimetre of the footprint's travel), and the turn at the end
        // faces the way wanted.
        let (heading, want) = (WEDGED, 0.0);
        let (s, env, o, margin) = wedge_scene();
        let body = s.body(heading);
        let m = Manoeuvre::search(&env, &o, &REVERSING, want, body, margin).expect("a manoeuvre");
        let (mut x, mut h) = (o.position, heading);
        for &mv in m.moves() {
            let (twist, time) = match mv {
                Move::Drive { length, curvature } => (
                    Twist {
                        v: length.signum(),
                        omega: curvature * length.signum(),
                    },
                    length.abs(),
                ),
                Move::Turn { angle } => (
                    Twist {
                        v: 0.0,
                        omega: angle.signum(),
                    },
                    angle.abs(),
                ),
            };
            let n = (body.reach(twist.v.abs() * time, twist.omega * time) / 5e-4).ceil() as usize;
            for k in 0..=n {
                let (p, q) = arc(x, h, twist, time * k as f64 / n as f64);
                let c = env
                    .nearest_body(p, body.facing(q), 1.0)
                    .expect("a post near")
                    .1
                    .distance;
                assert!(c >= margin - 1e-9, "{mv:?}: {c} < {margin} at {p} {q}");
            }
            (x, h) = arc(x, h, twist, time);
        }
        assert!(wrap(h - want).abs() < 1e-6, "it ends facing {h}");
    }

    #[test]
    fn a_manoeuvre_driven_step_by_step_can_stop_at_every_step() {
        // Driven one control step at a time from the wedge: every step's twist is one the
        // robot can stop from in the next (its turn rate within a step's turn acceleration),
        // every step keeps the search's margin, and the manoeuvre ends facing the way wanted.
        let (heading, want) = (WEDGED, 0.0);
        let (s, env, o, margin) = wedge_scene();
        let limits = REVERSING;
        let (mut x, mut h, mut tw) = (o.position, heading, Twist::default());
        let body = s.body(heading);
        let mut m = Manoeuvre::search(&env, &o, &limits, want, body, margin).expect("a manoeuvre");
        let mut steps = 0;
        loop {
            let o = Observation {
                position: x,
                velocity: DVec2::from_angle(h) * tw.v,
                ..obs(h, tw)
            };
            let Some(t) = m.twist(&o, &limits, s.dt) else {
                break;
            };
            assert!(
                m.step_free(&env, &o, t, s.dt, body, margin),
                "step {steps}: {t:?}"
            );
            assert!(
                t.omega.abs() <= limits.max_turn_accel * s.dt + 1e-9,
                "{t:?}"
            );
            assert!(t.v.abs() <= limits.max_accel * s.dt + 1e-9, "{t:?}");
            tw = limits.window(tw, t, s.dt);
            assert_eq!(tw, t, "the window cut the twist");
            (x, h) = arc(x, h, tw, s.dt);
            steps += 1;
            assert!(steps < 400, "the manoeuvre never ended");
        }
        assert!(wrap(h - want).abs() < 0.01, "it ends facing {h}");
    }

    #[test]
    fn a_search_run_a_share_at_a_time_finds_the_same_manoeuvre() {
        // Run ten poses a step (a control step that searches stays short), the search finds
        // what it finds run to its end.
        let (s, env, o, margin) = wedge_scene();
        let body = s.body(WEDGED);
        let limits = REVERSING;
        let whole = Manoeuvre::search(&env, &o, &limits, 0.0, body, margin).expect("a manoeuvre");
        let mut search = Search::new(&env, &o, &limits, 0.0, body, margin);
        let mut runs = 1;
        let found = loop {
            match search.run(&env, body, 10) {
                Progress::Pending => runs += 1,
                Progress::Found(m) => break m,
                Progress::None => panic!("no manoeuvre run by shares"),
            }
        };
        assert!(runs > 1, "one run of ten poses found it");
        assert_eq!(found, whole);
    }

    #[test]
    fn a_footprint_boxed_in_finds_no_manoeuvre() {
        // A box 2 cm wider and longer than the footprint: it cannot turn anywhere in it, and
        // the search says so (within its budget) rather than plan through a wall.
        let s = jackal_setup();
        let (w, l) = (0.33 + 0.02, 0.42 + 0.02);
        let (x0, x1, y0, y1) = (
            10.0 - l / 2.0,
            10.0 + l / 2.0,
            10.0 - w / 2.0,
            10.0 + w / 2.0,
        );
        let wall = |a: DVec2, b: DVec2| Shape::Polygon {
            points: vec![a, DVec2::new(b.x, a.y), b, DVec2::new(a.x, b.y)],
        };
        let shapes = vec![
            wall(DVec2::new(x0 - 0.1, y0 - 0.1), DVec2::new(x1 + 0.1, y0)),
            wall(DVec2::new(x0 - 0.1, y1), DVec2::new(x1 + 0.1, y1 + 0.1)),
            wall(DVec2::new(x0 - 0.1, y0), DVec2::new(x0, y1)),
            wall(DVec2::new(x1, y0), DVec2::new(x1 + 0.1, y1)),
        ];
        let env = Environment::new(s.bounds, shapes);
        let o = obs(0.0, Twist::default());
        let body = s.body(0.0);
        let margin = env
            .body_guard_margin(o.position, body, 0.1)
            .expect("a post near");
        assert!(margin > 0.0);
        assert_eq!(
            Manoeuvre::search(&env, &o, &REVERSING, FRAC_PI_2, body, margin),
            None
        );
    }

    #[test]
    fn a_footprint_wedged_beside_a_post_backs_out_to_turn() {
        // A post inside the covering circle, beside the front-left corner: turning toward +y
        // in place would sweep that corner into it.
        let post = (
            DVec2::new(10.0, 10.0) + DVec2::from_angle(50f64.to_radians()) * 0.25,
            0.01,
        );
        let (poses, clear) = drive_footprint(&[post], 0.5, DVec2::new(0.0, 1.0), 80);
        assert!(clear, "the footprint touched the post");
        let (x, h) = *poses.last().expect("the start at least");
        assert!((h - PI / 2.0).abs() < 0.1, "turned to +y: {h}");
        // It made room by backing out, not through the post.
        assert!(poses.iter().any(|(p, _)| p.x < 9.95), "{x}");
        // The way out, found where it stands: straight back, the nearest distance from which
        // the turn is clear.
        let s = jackal_setup();
        let env = Environment::new(
            s.bounds,
            vec![Shape::Circle {
                center: post.0,
                radius: post.1,
            }],
        );
        let o = obs(0.0, Twist::default());
        let up = DVec2::new(0.0, 1.0);
        assert!(!env.body_turn_free(o.position, s.body(0.0), PI / 2.0, 0.0));
        let reversing = DriveLimits {
            max_reverse_speed: 0.5,
            ..JACKAL
        };
        let m = Room::find(&env, &o, &reversing, up, s.body(0.0), &[0.0]).expect("a way back");
        assert!(m.distance < 0.0 && m.distance > -0.2, "{m:?}");
        let end = o.position + DVec2::X * m.distance;
        assert!(env.body_turn_free(end, s.body(0.0), PI / 2.0, 0.0));
        // Without reversing, forward: past the post, where the rear corner clears it.
        let m = Room::find(&env, &o, &JACKAL, up, s.body(0.0), &[0.0]).expect("a way forward");
        assert!(m.distance > 0.0, "{m:?}");
        // A robot that may not reverse, with the way ahead closed too, stops short: it never
        // turns its corner into the post.
        let ahead = (DVec2::new(10.0 + 0.21 + 0.02 + 0.05, 10.0), 0.05);
        let (_, clear) = drive_footprint(&[post, ahead], 0.0, DVec2::new(0.0, 1.0), 80);
        assert!(clear, "the footprint touched a post");
    }

    #[test]
    fn a_footprint_turning_round_beside_a_wall_keeps_its_room_to_turn() {
        // A wall 0.45 m to the right of the centre (its covering circle 0.18 m clear of it),
        // the robot facing down along it and wanting to go up: the shorter turn passes facing
        // the wall, and an arc driven while still far off the way would carry the footprint
        // toward the wall, too near to turn at all (a robot that does not reverse stays
        // there).
        let wall = || Shape::Rect {
            center: DVec2::new(10.45 + 0.1, 10.0),
            half_extents: DVec2::new(0.1, 5.0),
            angle: 0.0,
        };
        let s = jackal_setup();
        let room = |x: DVec2| 10.45 - x.x - s.radius;
        let up = DVec2::new(-0.06, 1.0);
        let (poses, clear) = drive_footprint_among(vec![wall()], 0.0, -1.36, up, 60);
        assert!(clear, "the footprint touched the wall");
        let turned = poses
            .iter()
            .position(|&(_, h)| wrap(up.to_angle() - h).abs() < ALIGNED)
            .expect("it turned toward the way it wants");
        let least = poses[..=turned]
            .iter()
            .map(|&(x, _)| room(x))
            .fold(f64::INFINITY, f64::min);
        // Nearer than its room to turn (covering less inscribed radius) only by what the
        // last step's arc drifts before the law stops it.
        let keep = s.radius - s.body(0.0).inscribed();
        assert!(
            least > keep - 0.01,
            "its covering circle came within {least} m of the wall"
        );
        // Turned, and it drives on up.
        let (x, _) = *poses.last().expect("the start at least");
        assert!(x.y > 10.5, "{x}");
        assert!(
            Environment::new(s.bounds, vec![wall()]).body_turn_free(
                poses[turned].0,
                s.body(poses[turned].1),
                poses[turned].1 + PI,
                0.0
            ),
            "it can still turn round where it turned"
        );
    }

    #[test]
    fn along_a_wall_a_footprint_turning_away_does_not_wear_its_clearance_away() {
        // Facing along a wall 18 mm to its left, heading 0.1 rad away from it, wanting to go
        // at right angles away from it: turning in place swings its rear corner into the
        // wall, and a turn that takes half its clearance each step ends with none, neither
        // turning nor going on. It keeps what it has, driving on until it can turn.
        let s = jackal_setup();
        // The footprint's highest corner, its rear left one, at that heading.
        let top = 0.21 * 0.1f64.sin() + 0.165 * 0.1f64.cos();
        let wall = Shape::Rect {
            center: DVec2::new(10.0, 10.0 + top + 0.018 + 0.1),
            half_extents: DVec2::new(5.0, 0.1),
            angle: 0.0,
        };
        let env = Environment::new(s.bounds, vec![wall.clone()]);
        let right = DVec2::new(0.0, -1.0);
        let (poses, clear) = drive_footprint_among(vec![wall], 2.0, -0.1, right, 80);
        assert!(clear, "the footprint touched the wall");
        let start = env
            .nearest_body(poses[0].0, s.body(poses[0].1), 1.0)
            .map(|(_, n)| n.distance)
            .expect("the wall is near");
        let least = poses
            .iter()
            .map(|&(x, h)| {
                env.nearest_body(x, s.body(h), 1.0)
                    .map_or(1.0, |(_, n)| n.distance)
            })
            .fold(f64::INFINITY, f64::min);
        assert!(least > start - 0.002, "{least} m left of {start}");
        let &(x, h) = poses.last().expect("the start at least");
        assert!(
            wrap(right.to_angle() - h).abs() < 0.3 && x.y < 9.5,
            "it turned and drove away: {x} {h}"
        );
    }

    #[test]
    fn a_footprint_that_cannot_reverse_goes_on_past_a_face_beside_its_way() {
        // The Jackal, unable to reverse, facing the way it wants all but 0.01 rad toward its
        // left, where a piece's face begins 15 mm ahead of its front and runs on 12 mm
        // outside its left side: going on, or turning the 0.01 rad, brings its corner nearer.
        // It goes on past without touching (a rule that crept along any arc ending no nearer
        // turned it into the face and wedged it there).
        let face = 10.0 + 0.165 + 0.012;
        let piece = Shape::Rect {
            center: DVec2::new(10.0 + 0.21 + 0.015 + 0.5, face + 0.1),
            half_extents: DVec2::new(0.5, 0.1),
            angle: 0.0,
        };
        let want = DVec2::from_angle(0.01);
        let (poses, clear) = drive_footprint_among(vec![piece], 0.0, 0.0, want, 60);
        assert!(clear, "the footprint touched the piece");
        let &(x, _) = poses.last().expect("the start at least");
        assert!(x.x > 10.3, "it stood beside the piece: {x}");
    }

    #[test]
    fn a_robot_a_mover_will_reach_drives_out_of_its_way() {
        let s = setup();
        let mut env = Environment::new(s.bounds, Vec::new());
        // A mover 0.08 m from the robot's circle, coming straight down at it at 2 m/s: braking
        // where it stands is no escape; driving on along its heading is.
        let mover = sensed_disc(
            DVec2::new(10.0, 10.0 + 0.27 + 0.3 + 0.08),
            0.3,
            DVec2::new(0.0, -2.0),
        );
        env.set_sensed(&mover);
        let o = obs(0.0, Twist::default());
        let still = limits_window_zero();
        assert!(!arc_free(&env, o.position, 0.0, still, s.dt, s.radius, 0.0));
        let t = track(&s, &env, &o, &JACKAL, DVec2::ZERO, &mut Wedge::default());
        assert!(t.v > 0.5, "{t:?}");
    }

    fn limits_window_zero() -> Twist {
        JACKAL.window(Twist::default(), Twist::default(), 0.05)
    }

    #[test]
    fn it_turns_in_place_before_driving_away_from_its_heading() {
        let s = setup();
        let env = Environment::new(s.bounds, Vec::new());
        // The goal behind the robot: no forward speed, the turn rate grows within its window.
        let t = track(
            &s,
            &env,
            &obs(0.0, Twist::default()),
            &JACKAL,
            DVec2::new(-1.0, 0.1),
            &mut Wedge::default(),
        );
        assert_eq!(t.v, 0.0);
        assert!((t.omega - 25.0 * 0.05).abs() < 1e-12, "{t:?}");
        // Aligned: full speed as the window allows, no turn.
        let t = track(
            &s,
            &env,
            &obs(0.0, Twist { v: 1.5, omega: 0.0 }),
            &JACKAL,
            DVec2::new(2.0, 0.0),
            &mut Wedge::default(),
        );
        assert!((t.v - 2.0).abs() < 1e-12 && t.omega.abs() < 1e-12, "{t:?}");
        // 60 degrees off: half the speed, turning toward it.
        let t = track(
            &s,
            &env,
            &obs(0.0, Twist { v: 1.0, omega: 3.0 }),
            &JACKAL,
            DVec2::from_angle(PI / 3.0) * 2.0,
            &mut Wedge::default(),
        );
        assert!((t.v - 1.0).abs() < 1e-9, "{t:?}");
        assert!(
            (t.omega - (PI / 3.0 / TURN_TIME).min(4.0)).abs() < 1e-9,
            "{t:?}"
        );
    }

    #[test]
    fn it_slows_on_an_arc_that_would_graze_a_post() {
        let s = setup();
        let mut env = Environment::new(s.bounds, Vec::new());
        // A post 0.3 m ahead of the disc's edge: a full-speed step would reach it.
        let post = sensed_disc(
            DVec2::new(10.0 + 0.27 + 0.05 + 0.08, 10.0),
            0.05,
            DVec2::ZERO,
        );
        env.set_sensed(&post);
        let o = obs(0.0, Twist { v: 2.0, omega: 0.0 });
        let t = track(
            &s,
            &env,
            &o,
            &JACKAL,
            DVec2::new(2.0, 0.0),
            &mut Wedge::default(),
        );
        assert!(t.v < 2.0, "{t:?}");
        assert!(
            arc_free(&env, o.position, o.heading, t, s.dt, s.radius, 0.0) || t.v <= 1.0 + 1e-12,
            "either clear or the least the window allows: {t:?}"
        );
    }

    #[test]
    fn it_slows_where_it_could_not_brake_in_time() {
        let s = setup();
        let mut env = Environment::new(s.bounds, Vec::new());
        // 0.18 m ahead of the disc's edge: a step at 2 m/s (0.1 m) would stay clear, but
        // braking from 2 m/s at 20 m/s^2 takes 0.1 m more, which would not.
        let post = sensed_disc(
            DVec2::new(10.0 + 0.27 + 0.18 + 0.05, 10.0),
            0.05,
            DVec2::ZERO,
        );
        env.set_sensed(&post);
        let o = obs(0.0, Twist { v: 2.0, omega: 0.0 });
        assert!(arc_free(
            &env, o.position, 0.0, o.twist, s.dt, s.radius, 0.05
        ));
        let t = track(
            &s,
            &env,
            &o,
            &JACKAL,
            DVec2::new(2.0, 0.0),
            &mut Wedge::default(),
        );
        assert!((t.v - 1.0).abs() < 1e-12, "{t:?}");
    }
}
