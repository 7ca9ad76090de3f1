//! The differential drive: a forward speed and a turn rate (a unicycle), the limits the robot
//! applies to a command, and its exact motion over a step.
//!
//! A command holds for a whole control step. The robot first brings its twist as close to the
//! command as its accelerations allow in one step ([`DriveLimits::window`], the dynamic window
//! of Fox, Burgard and Thrun, the way a velocity controller does), then drives that twist
//! for the step: a straight line when it does not turn, otherwise an arc of radius `v / omega`,
//! integrated in closed form ([`arc`]), never by Euler steps.

use glam::DVec2;

use super::scenario::DriveLimits;

/// A differential robot's velocity in its own frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Twist {
    /// Forward speed (m/s; negative: reversing).
    pub v: f64,
    /// Turn rate (rad/s, counter-clockwise positive).
    pub omega: f64,
}

impl DriveLimits {
    /// The Clearpath Jackal's velocity controller (the BARN challenge's robot): 2 m/s forward,
    /// no reversing, 4 rad/s, 20 m/s^2 and 25 rad/s^2; the defaults of a scenario's limits.
    pub const JACKAL: DriveLimits = DriveLimits {
        max_speed: 2.0,
        max_reverse_speed: 0.0,
        max_turn_rate: 4.0,
        max_accel: 20.0,
        max_turn_accel: 25.0,
    };

    /// The twist the robot reaches in one step of `dt` from `now` toward `command`: each
    /// component moved toward the command by at most its acceleration times `dt`, within
    /// `[-max_reverse_speed, max_speed]` and `[-max_turn_rate, max_turn_rate]`.
    pub fn window(&self, now: Twist, command: Twist, dt: f64) -> Twist {
        let dv = self.max_accel * dt;
        let dw = self.max_turn_accel * dt;
        let v = command
            .v
            .clamp(-self.max_reverse_speed, self.max_speed)
            .clamp(now.v - dv, now.v + dv)
            .clamp(-self.max_reverse_speed, self.max_speed);
        let omega = command
            .omega
            .clamp(-self.max_turn_rate, self.max_turn_rate)
            .clamp(now.omega - dw, now.omega + dw)
            .clamp(-self.max_turn_rate, self.max_turn_rate);
        Twist { v, omega }
    }
}

/// Below this turn rate (rad/s) an arc is driven as a straight line: the closed form divides by
/// `omega`, and the two agree to far below a micrometre over any step.
const STRAIGHT: f64 = 1e-9;

/// The pose after driving `twist` for `t` seconds from position `x` and heading `theta`: the
/// exact unicycle, `x + v / omega (sin(theta + omega t) - sin theta, cos theta - cos(theta +
/// omega t))`, heading `theta + omega t`.
pub fn arc(x: DVec2, theta: f64, twist: Twist, t: f64) -> (DVec2, f64) {
    let Twist { v, omega } = twist;
    if omega.abs() < STRAIGHT {
        return (x + DVec2::from_angle(theta) * (v * t), theta + omega * t);
    }
    let end = theta + omega * t;
    let r = v / omega;
    (
        x + DVec2::new(r * (end.sin() - theta.sin()), r * (theta.cos() - end.cos())),
        end,
    )
}

/// An angle wrapped to `(-pi, pi]`.
pub fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    let w = a - t * (a / t).round();
    if w <= -std::f64::consts::PI { w + t } else { w }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, PI};

    const JACKAL: DriveLimits = DriveLimits::JACKAL;

    #[test]
    fn an_arc_matches_the_circle_it_lies_on() {
        // A quarter circle of radius 2 about (0, 2), from the origin heading +x.
        let twist = Twist { v: 1.0, omega: 0.5 };
        let (p, h) = arc(DVec2::ZERO, 0.0, twist, FRAC_PI_2 / 0.5);
        assert!((p - DVec2::new(2.0, 2.0)).length() < 1e-12, "{p}");
        assert!((h - FRAC_PI_2).abs() < 1e-12);
        // Every point of an arc is at the radius from the centre, whatever the start heading.
        let (x0, th0) = (DVec2::new(3.0, -1.0), 2.1_f64);
        let tw = Twist {
            v: 1.7,
            omega: -0.8,
        };
        let r = tw.v / tw.omega;
        let centre = x0 + DVec2::new(-th0.sin(), th0.cos()) * r;
        for k in 0..=40 {
            let (p, h) = arc(x0, th0, tw, 0.1 * f64::from(k));
            assert!(((p - centre).length() - r.abs()).abs() < 1e-12);
            assert!((h - (th0 + tw.omega * 0.1 * f64::from(k))).abs() < 1e-12);
        }
        // Composing two half steps is the whole step (no Euler drift).
        let (m, hm) = arc(x0, th0, tw, 0.5);
        let (e1, h1) = arc(m, hm, tw, 0.5);
        let (e2, h2) = arc(x0, th0, tw, 1.0);
        assert!((e1 - e2).length() < 1e-12 && (h1 - h2).abs() < 1e-12);
    }

    #[test]
    fn a_straight_twist_drives_a_line_and_the_limit_agrees_with_it() {
        let (p, h) = arc(
            DVec2::new(1.0, 1.0),
            PI / 4.0,
            Twist { v: 2.0, omega: 0.0 },
            0.5,
        );
        assert!((p - DVec2::new(1.0 + 0.5_f64.sqrt(), 1.0 + 0.5_f64.sqrt())).length() < 1e-12);
        assert_eq!(h, PI / 4.0);
        let (q, _) = arc(
            DVec2::new(1.0, 1.0),
            PI / 4.0,
            Twist {
                v: 2.0,
                omega: 1e-7,
            },
            0.5,
        );
        assert!((p - q).length() < 1e-7);
    }

    #[test]
    fn the_window_limits_acceleration_speed_and_reversing() {
        let dt = 0.05;
        // From rest, at most 1 m/s and 1.25 rad/s in one step of the Jackal.
        let t = JACKAL.window(Twist::default(), Twist { v: 2.0, omega: 4.0 }, dt);
        assert!(
            (t.v - 1.0).abs() < 1e-12 && (t.omega - 1.25).abs() < 1e-12,
            "{t:?}"
        );
        // No reversing with max_reverse_speed 0; the turn rate capped at 4 rad/s.
        let t = JACKAL.window(
            Twist { v: 0.5, omega: 3.9 },
            Twist {
                v: -1.0,
                omega: 9.0,
            },
            dt,
        );
        assert_eq!(t.v, 0.0);
        assert_eq!(t.omega, 4.0);
        // Braking from full speed takes two steps.
        let t = JACKAL.window(Twist { v: 2.0, omega: 0.0 }, Twist::default(), dt);
        assert!((t.v - 1.0).abs() < 1e-12);
    }

    #[test]
    fn angles_wrap_to_a_half_turn_either_way() {
        assert!((wrap(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap(-3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap(0.1 - 2.0 * PI) - 0.1).abs() < 1e-12);
        assert_eq!(wrap(-0.5), -0.5);
    }
}
