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
//!    times `cos(alpha)`; beyond [`ROTATE_IN_PLACE`] of error the robot turns in place. A
//!    robot never reverses by this law.
//! 3. **Within its window.** Both are brought within what the accelerations reach in one
//!    step ([`DriveLimits::window`]).
//! 4. **Safe along the arc, and able to stop.** The robot's disc (for a footprint, the circle
//!    that covers it at every heading) swept along the arc the twist drives, for the step and
//!    then as long as braking from that speed takes (`|v| / max_accel`), must keep the step
//!    guard's margin from everything the planner knows (each mover swept along its own
//!    motion); if it does not, the speed is cut (a half, a quarter, the least the window
//!    allows), the turn kept. A robot at speed cannot
//!    stop at once, so checking the step alone lets it close on an obstacle it then cannot
//!    brake for. Turning in place never moves the covering disc, so a robot that cannot go on
//!    can always turn.
//!
//! A holonomic robot does not pass here: its planners' velocities are its commands.

use glam::DVec2;

use crate::step::{Observation, PlannerSetup};
use crate::world::unicycle::{arc, wrap};
use crate::world::{DriveLimits, Environment, GUARD_MARGIN, Twist};

/// The time constant of heading alignment (s).
pub const TURN_TIME: f64 = 0.25;
/// Beyond this heading error (rad) the robot turns in place before it drives.
pub const ROTATE_IN_PLACE: f64 = std::f64::consts::FRAC_PI_2;

/// The twist that follows the desired world velocity `desired` from the pose and twist of
/// `obs`, for a robot with `limits` (see the module doc).
pub fn track(
    setup: &PlannerSetup,
    env: &Environment,
    obs: &Observation,
    limits: &DriveLimits,
    desired: DVec2,
) -> Twist {
    let dt = setup.dt;
    let speed = desired.length().min(limits.max_speed);
    let wanted = if speed < 1e-9 {
        Twist::default()
    } else {
        let alpha = wrap(desired.to_angle() - obs.heading);
        let omega = (alpha / TURN_TIME.max(dt)).clamp(-limits.max_turn_rate, limits.max_turn_rate);
        let v = if alpha.abs() < ROTATE_IN_PLACE {
            speed * alpha.cos()
        } else {
            0.0
        };
        Twist { v, omega }
    };
    let twist = limits.window(obs.twist, wanted, dt);
    let r = setup.radius;
    let margin = env
        .guard_margin(obs.position, r, speed * dt)
        .unwrap_or(GUARD_MARGIN);
    // The step, then braking from its speed.
    let ahead = |t: Twist| dt + t.v.abs() / limits.max_accel;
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
    least
}

/// Whether a disc of radius `r` swept along the arc of `twist` over `dt` from `x`, `theta`
/// keeps `margin` from everything known: the arc as chords of at most 0.1 rad each, each chord
/// swept with the disc grown by its sagitta (the arc's farthest departure from the chord),
/// against everything where it is now and against each mover along its reported motion.
pub fn arc_free(
    env: &Environment,
    x: DVec2,
    theta: f64,
    twist: Twist,
    dt: f64,
    r: f64,
    margin: f64,
) -> bool {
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Params;
    use crate::world::{Bounds, SensedObstacle, Shape};
    use std::f64::consts::PI;

    const JACKAL: DriveLimits = DriveLimits::JACKAL;

    fn setup() -> PlannerSetup {
        PlannerSetup {
            bounds: Bounds {
                min: DVec2::ZERO,
                max: DVec2::new(20.0, 20.0),
            },
            static_map: Vec::new(),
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

    fn obs(heading: f64, twist: Twist) -> Observation<'static> {
        Observation {
            step: 0,
            time: 0.0,
            position: DVec2::new(10.0, 10.0),
            velocity: DVec2::from_angle(heading) * twist.v,
            heading,
            twist,
            obstacles: &[],
        }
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
        );
        assert!((t.v - 2.0).abs() < 1e-12 && t.omega.abs() < 1e-12, "{t:?}");
        // 60 degrees off: half the speed, turning toward it.
        let t = track(
            &s,
            &env,
            &obs(0.0, Twist { v: 1.0, omega: 3.0 }),
            &JACKAL,
            DVec2::from_angle(PI / 3.0) * 2.0,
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
        let post = [SensedObstacle {
            id: 0,
            shape: Shape::Circle {
                center: DVec2::new(10.0 + 0.27 + 0.05 + 0.08, 10.0),
                radius: 0.05,
            },
            velocity: DVec2::ZERO,
        }];
        env.set_sensed(&post);
        let o = obs(0.0, Twist { v: 2.0, omega: 0.0 });
        let t = track(&s, &env, &o, &JACKAL, DVec2::new(2.0, 0.0));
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
        let post = [SensedObstacle {
            id: 0,
            shape: Shape::Circle {
                center: DVec2::new(10.0 + 0.27 + 0.18 + 0.05, 10.0),
                radius: 0.05,
            },
            velocity: DVec2::ZERO,
        }];
        env.set_sensed(&post);
        let o = obs(0.0, Twist { v: 2.0, omega: 0.0 });
        assert!(arc_free(
            &env, o.position, 0.0, o.twist, s.dt, s.radius, 0.05
        ));
        let t = track(&s, &env, &o, &JACKAL, DVec2::new(2.0, 0.0));
        assert!((t.v - 1.0).abs() < 1e-12, "{t:?}");
    }
}
