//! Traditional APF (T-APF): the attractive field (eqs. 1, 3) and the repulsive field (eqs. 2, 4)
//! with the force along the gradient of the clearance `rho`, the distance from the robot's
//! disc to each obstacle. Every obstacle within `rho0` repels on its own; walls repel too.

use glam::DVec2;

use crate::params::Params;
use crate::world::{Body, Environment, ObstacleRef};

/// Eq. 1: `U = 1/2 k |x - x_d|^2`.
pub fn attractive_potential(k: f64, x: DVec2, goal: DVec2) -> f64 {
    0.5 * k * (x - goal).length_squared()
}

/// Eq. 3: `F = -k (x - x_d)`.
pub fn attractive_force(k: f64, x: DVec2, goal: DVec2) -> DVec2 {
    -k * (x - goal)
}

/// Eq. 2: `U = 1/2 eta (1/rho - 1/rho0)^2` for `rho <= rho0`, else 0.
pub fn repulsive_potential(eta: f64, rho: f64, rho0: f64) -> f64 {
    if rho > rho0 {
        0.0
    } else {
        let d = 1.0 / rho - 1.0 / rho0;
        0.5 * eta * d * d
    }
}

/// Eq. 4: the magnitude `eta (1/rho - 1/rho0) / rho^2` for `rho <= rho0`, else 0. The force
/// points along the gradient of `rho`, away from the obstacle.
pub fn repulsive_magnitude(eta: f64, rho: f64, rho0: f64) -> f64 {
    if rho > rho0 {
        0.0
    } else {
        eta * (1.0 / rho - 1.0 / rho0) / (rho * rho)
    }
}

/// Ge and Cui (2000)'s factor on the repulsive potential near the goal: `U_rep` of eq. 2
/// times `(rho_g / R)^n` while the robot is within `R` of the goal (`rho_g = |x - x_d|`), so
/// that the repulsion vanishes at the goal and the goal is the field's minimum even when
/// obstacles lie within `rho0` of it ("target unreachable", the survey's second APF problem).
/// Ge and Cui use `rho_g^n` everywhere; it is capped at 1 beyond `R` here so that far from
/// the goal the field is T-APF's and the other tables keep their meaning. Returns the factor
/// and its gradient with respect to `x`.
pub fn goal_factor(x: DVec2, goal: DVec2, power: f64, radius: f64) -> (f64, DVec2) {
    let d = x - goal;
    let rho_g = d.length();
    if power <= 0.0 || rho_g >= radius {
        return (1.0, DVec2::ZERO);
    }
    let s = (rho_g / radius).powf(power);
    let grad = if rho_g > 1e-12 {
        // d/dx (rho_g / R)^n = n rho_g^(n-1) / R^n * (x - x_d) / rho_g
        (power * s / rho_g) * (d / rho_g)
    } else {
        DVec2::ZERO
    };
    (s, grad)
}

/// The repulsion acting on the robot: the sum and each obstacle's term.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Repulsion {
    /// The sum of every repulsive term (eq. 4).
    pub total: DVec2,
    /// Each obstacle's repulsive force.
    pub terms: Vec<(ObstacleRef, DVec2)>,
    /// The smallest clearance among the obstacles within `rho0` (or `rho0` if none) ...
    pub min_clearance: f64,
    /// ... and among those that do not move (IM-APF's adaptive step: near movers, section
    /// 4.3's predicted cap decides, which slows down only where that helps).
    pub static_clearance: f64,
}

/// Sums eq. 4 over every obstacle within `rho0` of the robot's disc at `x` for which `keep`
/// says yes. With `goal`, each term is Ge and Cui's (`goal_factor`, `goal_power` and
/// `goal_radius`): the eq. 4 force times the factor, plus the eq. 2 potential times the
/// factor's pull toward the goal (the minus gradient of the product).
pub fn repulsion<'b>(
    env: &Environment,
    x: DVec2,
    body: impl Into<Body<'b>>,
    p: &Params,
    goal: Option<DVec2>,
    keep: impl Fn(ObstacleRef) -> bool,
) -> Repulsion {
    let body = body.into();
    let mut rep = Repulsion {
        total: DVec2::ZERO,
        terms: Vec::new(),
        min_clearance: p.rho0,
        static_clearance: p.rho0,
    };
    let (s, grad_s) = match goal {
        Some(g) => goal_factor(x, g, p.goal_power, p.goal_radius),
        None => (1.0, DVec2::ZERO),
    };
    env.for_each_near_body(x, body, p.rho0, |r, sep| {
        if !keep(r) {
            return;
        }
        let rho = sep.distance;
        rep.min_clearance = rep.min_clearance.min(rho);
        if rho < rep.static_clearance && env.velocity(r) == DVec2::ZERO {
            rep.static_clearance = rho;
        }
        let rho = rho.max(p.rho_min);
        let m = repulsive_magnitude(p.eta, rho, p.rho0);
        if m > 0.0 {
            let f = s * m * sep.normal - repulsive_potential(p.eta, rho, p.rho0) * grad_s;
            rep.total += f;
            rep.terms.push((r, f));
        }
    });
    rep
}

/// The total potential at `x` (eq. 1 plus eq. 2 over all obstacles, with Ge and Cui's factor
/// when `scaled`), for tests and plots.
pub fn total_potential<'b>(
    env: &Environment,
    x: DVec2,
    goal: DVec2,
    body: impl Into<Body<'b>>,
    p: &Params,
    scaled: bool,
) -> f64 {
    let body = body.into();
    let s = if scaled {
        goal_factor(x, goal, p.goal_power, p.goal_radius).0
    } else {
        1.0
    };
    let mut u = attractive_potential(p.k_att, x, goal);
    env.for_each_near_body(x, body, p.rho0, |_, sep| {
        u += s * repulsive_potential(p.eta, sep.distance.max(p.rho_min), p.rho0);
    });
    u
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::{Bounds, Shape};
    use std::f64::consts::PI;

    fn env() -> Environment {
        Environment::new(
            Bounds {
                min: DVec2::ZERO,
                max: DVec2::new(20.0, 20.0),
            },
            vec![
                Shape::Circle {
                    center: DVec2::new(10.0, 10.0),
                    radius: 1.5,
                },
                Shape::Rect {
                    center: DVec2::new(6.0, 4.0),
                    half_extents: DVec2::new(1.0, 0.5),
                    angle: 0.5,
                },
                Shape::Polygon {
                    points: vec![
                        DVec2::new(12.0, 2.0),
                        DVec2::new(14.0, 2.0),
                        DVec2::new(13.0, 4.0),
                    ],
                },
            ],
        )
    }

    fn fd_gradient(f: impl Fn(DVec2) -> f64, x: DVec2) -> DVec2 {
        let h = 1e-6;
        DVec2::new(
            (f(x + DVec2::X * h) - f(x - DVec2::X * h)) / (2.0 * h),
            (f(x + DVec2::Y * h) - f(x - DVec2::Y * h)) / (2.0 * h),
        )
    }

    #[test]
    fn attractive_force_is_minus_gradient() {
        let goal = DVec2::new(18.0, 10.0);
        for x in [
            DVec2::new(2.0, 10.0),
            DVec2::new(7.5, 3.1),
            DVec2::new(17.0, 19.0),
        ] {
            let g = fd_gradient(|y| attractive_potential(1.7, y, goal), x);
            assert!((attractive_force(1.7, x, goal) + g).length() < 1e-6);
        }
    }

    #[test]
    fn repulsive_force_is_minus_gradient_for_every_shape_and_the_walls() {
        let e = env();
        let p = Params::default();
        let r = 0.25;
        // Points near the circle, the rotated rect, the polygon (edge and vertex) and a wall.
        let points = [
            DVec2::new(12.2, 10.3),
            DVec2::new(10.4, 12.0),
            DVec2::new(6.2, 5.4),
            DVec2::new(7.6, 4.1),
            DVec2::new(13.0, 1.2),
            DVec2::new(14.6, 1.7),
            DVec2::new(13.9, 3.9),
            DVec2::new(0.9, 15.0),
            DVec2::new(19.2, 18.9),
        ];
        for x in points {
            let u = |y: DVec2| total_potential(&e, y, y, r, &p, false); // goal = x: no pull
            let grad = fd_gradient(u, x);
            let rep = repulsion(&e, x, r, &p, None, |_| true);
            assert!(
                !rep.terms.is_empty(),
                "{x} should be within rho0 of something"
            );
            let err = (rep.total + grad).length();
            assert!(
                err < 1e-4 * (1.0 + grad.length()),
                "at {x}: force {} vs -grad {}",
                rep.total,
                -grad
            );
        }
    }

    #[test]
    fn a_footprint_repulsion_is_minus_gradient_and_depends_on_its_heading() {
        let e = env();
        let p = Params::default();
        let jackal = [
            DVec2::new(-0.21, -0.165),
            DVec2::new(0.21, -0.165),
            DVec2::new(0.21, 0.165),
            DVec2::new(-0.21, 0.165),
        ];
        let body = |heading: f64| Body {
            radius: 0.21f64.hypot(0.165),
            footprint: Some(&jackal),
            heading,
        };
        // Near the circle, the rotated rect, the polygon and a wall; the footprint at a slant.
        for x in [
            DVec2::new(12.2, 10.3),
            DVec2::new(6.2, 5.4),
            DVec2::new(13.0, 1.2),
            DVec2::new(0.9, 15.0),
        ] {
            let b = body(0.7);
            let grad = fd_gradient(|y| total_potential(&e, y, y, b, &p, false), x);
            let rep = repulsion(&e, x, b, &p, None, |_| true);
            assert!(!rep.terms.is_empty(), "{x}");
            let err = (rep.total + grad).length();
            assert!(
                err < 1e-4 * (1.0 + grad.length()),
                "at {x}: {} vs {}",
                rep.total,
                -grad
            );
        }
        // In front of the circle's right-hand side: facing it, the footprint's front is 0.21
        // from the centre; side on, its flank 0.165: less clearance facing it, more force.
        let x = DVec2::new(11.5 + 0.21 + 0.3, 10.0);
        let facing = repulsion(&e, x, body(PI), &p, None, |_| true);
        let side = repulsion(&e, x, body(PI / 2.0), &p, None, |_| true);
        assert!(
            (facing.min_clearance - 0.3).abs() < 1e-9,
            "{}",
            facing.min_clearance
        );
        assert!(
            (side.min_clearance - 0.345).abs() < 1e-9,
            "{}",
            side.min_clearance
        );
        assert!(facing.total.x > side.total.x && side.total.x > 0.0);
    }

    #[test]
    fn goal_scaled_repulsion_is_minus_gradient_and_vanishes_at_the_goal() {
        let e = env();
        let p = Params::default();
        let r = 0.25;
        // A goal 0.3 m in front of the circle (clearance 0.05 m beyond the disc) and points
        // around it, inside and outside goal_radius.
        let goal = DVec2::new(11.8, 10.0);
        for x in [
            DVec2::new(12.3, 10.2),
            DVec2::new(12.0, 11.0),
            DVec2::new(12.9, 9.4),
            DVec2::new(13.5, 10.0),
        ] {
            let grad = fd_gradient(|y| total_potential(&e, y, goal, r, &p, true), x);
            let rep = repulsion(&e, x, r, &p, Some(goal), |_| true);
            let f = attractive_force(p.k_att, x, goal) + rep.total;
            assert!(
                (f + grad).length() < 1e-4 * (1.0 + grad.length()),
                "at {x}: force {f} vs -grad {}",
                -grad
            );
        }
        let at_goal = repulsion(&e, goal, r, &p, Some(goal), |_| true);
        assert!(at_goal.total.length() < 1e-12, "{}", at_goal.total);
        // 0.15 m beyond the goal, away from the circle, the resultant points at the goal: the
        // traditional field pushes the robot away from it.
        let x = goal + DVec2::new(0.15, 0.0);
        let scaled = attractive_force(p.k_att, x, goal)
            + repulsion(&e, x, r, &p, Some(goal), |_| true).total;
        let plain =
            attractive_force(p.k_att, x, goal) + repulsion(&e, x, r, &p, None, |_| true).total;
        assert!(scaled.x < 0.0, "{scaled}");
        assert!(plain.x > 0.0, "{plain}");
    }

    #[test]
    fn repulsion_vanishes_beyond_rho0_and_grows_near_contact() {
        assert_eq!(repulsive_magnitude(1.0, 2.0, 1.5), 0.0);
        assert_eq!(repulsive_magnitude(1.0, 1.5, 1.5), 0.0);
        assert!(repulsive_magnitude(1.0, 0.1, 1.5) > repulsive_magnitude(1.0, 0.2, 1.5));
        // eta (1/rho - 1/rho0) / rho^2 at rho = 0.5, rho0 = 1: 2 * (2 - 1) / 0.25 = 8.
        assert!((repulsive_magnitude(2.0, 0.5, 1.0) - 8.0).abs() < 1e-12);
        let e = env();
        let far = repulsion(
            &e,
            DVec2::new(3.0, 15.0),
            0.25,
            &Params::default(),
            None,
            |_| true,
        );
        assert!(far.terms.is_empty());
        assert_eq!(far.total, DVec2::ZERO);
    }
}
