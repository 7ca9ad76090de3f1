//! `hybrid`: a look-ahead target kept in straight-line sight of the robot, moving obstacles
//! predicted from their velocities and avoided by taking the velocity nearest the preferred one
//! with no predicted conflict. Its replans (eq. 11, blocked paths, stuck) are the follower's
//! ([`Follower::step`]); its shield is [`crate::safety::shield`].

use glam::DVec2;

use super::Follower;
use crate::safety::{self, MoverClearance};
use crate::step::{Observation, PlannerSetup, StepOutput};
use crate::track;
use crate::world::unicycle::arc;
use crate::world::{DriveLimits, Environment, Geom, Twist};

/// Time step of the conflict prediction (s).
const PREDICTION_STEP: f64 = 0.1;
/// Clearance the hybrid keeps from a predicted obstacle (m, beyond its disc).
const PREDICTION_MARGIN: f64 = 0.05;
/// How fast that margin grows with the time ahead for a differential robot (m/s: 0.4 m at
/// the 2 s horizon). A mover may turn back (at the end of a patrol, a person changing their
/// mind) where its velocity says it goes on, and a robot that turns before it goes cannot
/// step aside late, as a holonomic one does (which keeps the 5 cm).
const PREDICTION_GROWTH: f64 = 0.2;

/// Where a differential robot at `pose` (position, heading, twist) is [`PREDICTION_STEP`]
/// later following the world velocity `v` as the tracking law drives it (turning toward it
/// at its limits, slowed by its heading error, within its window), controlled every `dt`: a
/// robot that must turn round to go where `v` points gets there late, and the prediction says
/// so.
fn driven(
    (mut x, mut heading, mut twist): (DVec2, f64, Twist),
    v: DVec2,
    limits: &DriveLimits,
    dt: f64,
) -> (DVec2, f64, Twist) {
    let steps = (PREDICTION_STEP / dt).ceil().max(1.0);
    let h = PREDICTION_STEP / steps;
    for _ in 0..steps as usize {
        twist = limits.window(twist, track::wanted(heading, v, limits, dt), h);
        (x, heading) = arc(x, heading, twist, h);
    }
    (x, heading, twist)
}

impl Follower {
    /// `hybrid`: the velocity toward a look-ahead target in sight, or the nearest velocity
    /// with no predicted conflict with a moving obstacle.
    pub(super) fn hybrid_velocity(
        &mut self,
        setup: &PlannerSetup,
        env: &Environment,
        obs: &Observation,
        out: &mut StepOutput,
    ) -> DVec2 {
        self.yielding = false;
        let x = obs.position;
        let p = setup.params;
        let (dt, r) = (setup.dt, setup.radius);
        let goal = setup.goal;
        // The farthest point up to `lookahead` ahead that the robot can reach in a straight
        // line.
        let Some(carrot) = self.lookahead_point(setup, env, x) else {
            return DVec2::ZERO;
        };
        out.lookahead = Some(carrot);
        let to = carrot - x;
        let cap = safety::speed_cap(
            setup,
            env,
            x,
            to.normalize_or_zero(),
            setup.max_speed,
            // The hybrid always goes by the prediction (measured: no cost on any suite).
            MoverClearance::Predicted,
        );
        let d_goal = (goal - x).length();
        let speed = cap
            .min(d_goal / dt)
            .min(if (carrot - goal).length() < 1e-9 {
                f64::INFINITY
            } else {
                cap
            });
        let preferred = to.normalize_or_zero() * speed;
        out.f_att = to;
        out.f_total = preferred;
        let growth = if setup.drive.is_some() {
            PREDICTION_GROWTH
        } else {
            0.0
        };
        // The moving obstacles that can come near within the horizon, with their velocities.
        let movers: Vec<(&Geom, DVec2)> = env
            .sensed_geoms()
            .filter(|(o, _)| o.is_moving())
            .map(|(o, g)| (g, o.velocity))
            .filter(|(g, v)| {
                let reach = (v.length() + cap) * p.prediction_horizon
                    + r
                    + PREDICTION_MARGIN
                    + growth * p.prediction_horizon;
                g.aabb().distance_to(x) <= reach
            })
            .collect();
        if movers.is_empty() {
            return preferred;
        }
        let n = (p.prediction_horizon / PREDICTION_STEP).ceil() as usize;
        let conflict = |v: DVec2| -> Option<f64> {
            let mut pose = (x, obs.heading, obs.twist);
            for k in 0..=n {
                let t = k as f64 * PREDICTION_STEP;
                let at = match setup.drive {
                    None => x + v * t,
                    Some(limits) => {
                        if k > 0 {
                            pose = driven(pose, v, &limits, dt);
                        }
                        pose.0
                    }
                };
                for (m, u) in &movers {
                    if m.translated(*u * t).separation(at).distance
                        < r + PREDICTION_MARGIN + growth * t
                    {
                        return Some(t);
                    }
                }
            }
            None
        };
        // (Over the horizon the robot may turn: the prediction keeps the covering disc's
        // margin; what does not move is checked for the body along the way.)
        let body = setup.body(obs.heading);
        let statically_ok =
            |v: DVec2| env.body_sweep_free(x, x + v * (4.0 * dt).max(0.3), body, 0.0);
        if conflict(preferred).is_none() {
            return preferred;
        }
        // The nearest safe velocity among headings around the preferred one and three
        // speeds; if none is safe, the one whose first conflict is latest.
        let heading = if preferred.length() > 1e-9 {
            preferred.to_angle()
        } else {
            to.to_angle()
        };
        let mut best: Option<(DVec2, bool, f64, f64)> = None; // (v, safe, conflict time, cost)
        let mut consider = |v: DVec2| {
            if !statically_ok(v) {
                return;
            }
            let c = conflict(v);
            let cost = (v - preferred).length_squared();
            let (safe, t) = (c.is_none(), c.unwrap_or(f64::INFINITY));
            let better = match best {
                None => true,
                Some((_, bs, bt, bc)) => match (safe, bs) {
                    (true, false) => true,
                    (false, true) => false,
                    (true, true) => cost < bc,
                    (false, false) => t > bt + 1e-9 || ((t - bt).abs() <= 1e-9 && cost < bc),
                },
            };
            if better {
                best = Some((v, safe, t, cost));
            }
        };
        // Evading may take the full speed: the slow-down near movers caps the preferred
        // velocity only (a robot held at the cap could not outrun one that closes in).
        let vmax = setup.max_speed;
        for k in -8i32..=8 {
            let dir = DVec2::from_angle(heading + f64::from(k) * std::f64::consts::PI / 8.0);
            for share in [1.0, 0.6, 0.3] {
                consider(dir * vmax * share);
            }
        }
        consider(DVec2::ZERO);
        let v = best.map_or(DVec2::ZERO, |b| b.0);
        out.f_total = v;
        self.yielding = true;
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The Jackal, controlled at 20 Hz, predicted `steps` prediction steps ahead.
    fn ahead(steps: usize, heading: f64, twist: Twist, v: DVec2) -> (DVec2, f64, Twist) {
        let mut pose = (DVec2::ZERO, heading, twist);
        for _ in 0..steps {
            pose = driven(pose, v, &DriveLimits::JACKAL, 0.05);
        }
        pose
    }

    #[test]
    fn a_differential_robot_is_predicted_to_turn_before_it_goes() {
        // At rest facing +x, asked for 1 m/s along -x: for 0.4 s the law turns it in place
        // (4 rad/s at most: the heading error stays beyond ROTATE_IN_PLACE), so it is where it
        // stood, where a straight-line prediction puts it 0.4 m behind.
        let (x, heading, twist) = ahead(4, 0.0, Twist::default(), DVec2::new(-1.0, 0.0));
        assert!(x.length() < 1e-12, "{x}");
        assert!(heading > 1.0 && twist.v == 0.0, "{heading} {twist:?}");
        // Asked along its heading, it goes straight on within its acceleration.
        let (x, heading, twist) = ahead(10, 0.0, Twist::default(), DVec2::new(1.0, 0.0));
        assert!(x.y.abs() < 1e-12 && heading.abs() < 1e-12, "{x} {heading}");
        assert!(x.x > 0.9 && x.x <= 1.0 + 1e-9, "{x}");
        assert!((twist.v - 1.0).abs() < 1e-9, "{twist:?}");
        // Asked to stand while driving at 2 m/s, it brakes within its window.
        let (x, _, twist) = ahead(10, 0.0, Twist { v: 2.0, omega: 0.0 }, DVec2::ZERO);
        let brake = 2.0 * 2.0 / (2.0 * DriveLimits::JACKAL.max_accel);
        assert!(x.x > 0.0 && x.x <= brake && twist.v == 0.0, "{x} {twist:?}");
    }
}
