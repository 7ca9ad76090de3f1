//! Collision-risk judgement (Hao 2023, and step 1 of the survey's contour tracing mode): does
//! an obstacle lie on the direct line to the goal, and is the line wide enough for the robot?
//! The "line" is the corridor swept by the robot's body (plus a margin) from its position to
//! the goal: its disc, or its footprint facing the goal.

use glam::DVec2;

use crate::world::{Body, Environment, ObstacleRef};

/// The verdict on the direct line from the robot to the goal.
#[derive(Debug, Clone, PartialEq)]
pub enum Risk {
    /// Nothing lies in the corridor: repulsion may be ignored and the robot go straight.
    Clear,
    /// These obstacles lie in the corridor (deterministic order; never walls).
    Blocked(Vec<ObstacleRef>),
}

/// Judges the corridor the body sweeps (a disc's half-width `radius + margin`; a footprint
/// facing the goal, `margin` around it) from `x` to `goal`.
pub fn judge<'b>(
    env: &Environment,
    x: DVec2,
    goal: DVec2,
    body: impl Into<Body<'b>>,
    margin: f64,
) -> Risk {
    let body = body.into();
    let margin = corridor_margin(env, x, goal, body, margin);
    let blockers: Vec<ObstacleRef> = env
        .body_sweep_blockers(x, goal, body, margin)
        .into_iter()
        .filter(|r| !matches!(r, ObstacleRef::Wall(_)))
        .collect();
    if blockers.is_empty() {
        Risk::Clear
    } else {
        Risk::Blocked(blockers)
    }
}

/// The margin of the corridor from `x` to `goal`: `margin`, or what the goal itself leaves
/// (its clearance for the body arriving from `x`, less a millimetre) when that is less. A goal
/// nearer than the margin to an obstacle would otherwise block its own corridor, and every
/// planner that waits for a clear line would circle it.
pub fn corridor_margin(
    env: &Environment,
    x: DVec2,
    goal: DVec2,
    body: Body<'_>,
    margin: f64,
) -> f64 {
    env.nearest_body(goal, body.facing_along(x, goal), margin)
        .map_or(margin, |(_, s)| margin.min((s.distance - 1e-3).max(0.0)))
}

/// Points around the boundary of the obstacles `members`, pushed outward by `inflate`
/// (the robot's radius plus a margin): the robot's centre can reach them.
pub fn inflated_outline(env: &Environment, members: &[ObstacleRef], inflate: f64) -> Vec<DVec2> {
    use crate::world::Shape;
    let mut pts = Vec::new();
    for m in members {
        match env.shape(*m) {
            Some(Shape::Circle { center, radius }) => {
                for i in 0..48 {
                    let a = i as f64 / 48.0 * std::f64::consts::TAU;
                    pts.push(*center + (radius + inflate) * DVec2::from_angle(a));
                }
            }
            Some(s) => {
                for v in s.outline(0) {
                    for i in 0..12 {
                        let a = i as f64 / 12.0 * std::f64::consts::TAU;
                        pts.push(v + inflate * DVec2::from_angle(a));
                    }
                }
            }
            None => {}
        }
    }
    pts
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::{Bounds, Shape};

    #[test]
    fn a_goal_inside_the_margin_does_not_block_its_own_corridor() {
        // The goal between two posts with 0.04 m to spare on each side of the 0.25 m disc;
        // the line to it runs along the gap's axis.
        let post = |y: f64| Shape::Circle {
            center: DVec2::new(10.0, y),
            radius: 0.5,
        };
        let gap = 0.25 + 0.04 + 0.5;
        let env = Environment::new(
            Bounds {
                min: DVec2::ZERO,
                max: DVec2::new(20.0, 20.0),
            },
            vec![post(10.0 - gap), post(10.0 + gap)],
        );
        let (x, goal) = (DVec2::new(4.0, 10.0), DVec2::new(10.0, 10.0));
        // The margin is what the goal leaves, less a millimetre: 0.039 m, not 0.15.
        let m = corridor_margin(&env, x, goal, Body::disc(0.25), 0.15);
        assert!((m - 0.039).abs() < 1e-9, "{m}");
        assert_eq!(judge(&env, x, goal, 0.25, 0.15), Risk::Clear);
        // Coming at the gap across it, the line is blocked whatever the margin.
        assert!(matches!(
            judge(
                &env,
                DVec2::new(10.0, 4.0),
                DVec2::new(10.0, 10.0) + DVec2::X * 0.6,
                0.25,
                0.15
            ),
            Risk::Blocked(_)
        ));
        // A goal in the open keeps the margin.
        assert_eq!(
            corridor_margin(&env, x, DVec2::new(15.0, 10.0), Body::disc(0.25), 0.15),
            0.15
        );
    }

    #[test]
    fn judges_obstacles_on_and_off_the_line() {
        let env = Environment::new(
            Bounds {
                min: DVec2::ZERO,
                max: DVec2::new(20.0, 20.0),
            },
            vec![
                Shape::Circle {
                    center: DVec2::new(10.0, 10.0),
                    radius: 1.0,
                },
                Shape::Circle {
                    center: DVec2::new(10.0, 14.0),
                    radius: 1.0,
                },
            ],
        );
        let x = DVec2::new(2.0, 10.0);
        assert_eq!(
            judge(&env, x, DVec2::new(18.0, 10.0), 0.25, 0.05),
            Risk::Blocked(vec![ObstacleRef::Static(0)])
        );
        // Passing 1.3 m from the disc's centre: 0.3 m of clearance > 0.25 + 0.05? No: exactly
        // at the limit the corridor is judged blocked; at 1.4 m it is clear.
        assert!(matches!(
            judge(
                &env,
                DVec2::new(2.0, 11.29),
                DVec2::new(18.0, 11.29),
                0.25,
                0.05
            ),
            Risk::Blocked(_)
        ));
        assert_eq!(
            judge(
                &env,
                DVec2::new(2.0, 11.4),
                DVec2::new(18.0, 11.4),
                0.25,
                0.05
            ),
            Risk::Clear
        );
    }
}
