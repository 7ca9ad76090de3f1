//! The robot's body as the planners check it: a disc, or a convex footprint at a heading.
//!
//! A disc's clearance is a point's distance less the radius, the same at every heading; a
//! footprint's is the parry2d distance from the polygon placed at the robot's pose, and it
//! changes as the robot turns. Every check a planner makes goes through a [`Body`]:
//!
//! - **at a pose** (the field's eqs. 2 and 4, the nearest obstacle, the guard's margin): the
//!   footprint placed at the position and the body's `heading`;
//! - **along a straight move** from `a` to `b` ([`Environment::body_sweep_free`]): a
//!   differential robot drives a straight line facing along it, so the footprint faces
//!   `b - a`, and a convex polygon translated along a segment covers exactly the convex hull
//!   of its two placements, which is what is checked;
//! - **along an arc** (the tracking law): poses sampled so closely that no point of the
//!   footprint moves more than the slack between two of them.
//!
//! A disc body takes every query back to the disc code, bit for bit.

use glam::DVec2;

use crate::world::{Environment, Geom, ObstacleRef, Separation};

/// The most any point of a footprint travels between two poses a turn or an arc is checked
/// at (m).
pub const TURN_SLACK: f64 = 0.02;

/// The robot's body: its covering radius, its footprint if it has one, and the heading it
/// faces for the queries that do not say.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Body<'a> {
    /// The disc's radius; with a footprint, the circle that covers it at every heading.
    pub radius: f64,
    /// The footprint, counter-clockwise in the robot frame (x forward).
    pub footprint: Option<&'a [DVec2]>,
    /// The heading the footprint faces (rad).
    pub heading: f64,
}

impl From<f64> for Body<'_> {
    fn from(radius: f64) -> Self {
        Body::disc(radius)
    }
}

impl<'a> Body<'a> {
    /// A disc of radius `r`.
    pub fn disc(radius: f64) -> Body<'a> {
        Body {
            radius,
            footprint: None,
            heading: 0.0,
        }
    }

    /// The same body facing `heading`.
    pub fn facing(self, heading: f64) -> Body<'a> {
        Body { heading, ..self }
    }

    /// The same body facing from `a` toward `b` (its own heading when they coincide).
    pub fn facing_along(self, a: DVec2, b: DVec2) -> Body<'a> {
        let d = b - a;
        if d.length_squared() < 1e-18 {
            self
        } else {
            self.facing(d.to_angle())
        }
    }

    /// The footprint's vertices in the world at `x`, facing the body's heading.
    pub fn vertices(&self, x: DVec2) -> Option<Vec<DVec2>> {
        let f = self.footprint?;
        let r = DVec2::from_angle(self.heading);
        Some(f.iter().map(|p| x + r.rotate(*p)).collect())
    }

    /// The footprint placed at `x`, facing the body's heading.
    pub fn placed(&self, x: DVec2) -> Option<Geom> {
        self.placed_with_vertices(x).map(|(g, _)| g)
    }

    /// [`Body::placed`] with the vertices it was made of.
    fn placed_with_vertices(&self, x: DVec2) -> Option<(Geom, Vec<DVec2>)> {
        let vs = self.vertices(x)?;
        Some((Geom::convex_ccw(&vs)?, vs))
    }

    /// The least distance from the centre to the footprint's edge (the inscribed circle's
    /// radius), or the disc's radius.
    pub fn inscribed(&self) -> f64 {
        match self.footprint {
            Some(f) => crate::world::inscribed_radius(f),
            None => self.radius,
        }
    }

    /// The hull the footprint covers translated from `a` to `b` at the body's heading, with
    /// its vertices (a convex polygon translated along a segment covers exactly that hull).
    pub fn swept(&self, a: DVec2, b: DVec2) -> Option<(Geom, Vec<DVec2>)> {
        let mut pts = self.vertices(a)?;
        let d = b - a;
        if d.length_squared() >= 1e-18 {
            let n = pts.len();
            for i in 0..n {
                pts.push(pts[i] + d);
            }
        }
        let hull = Geom::convex_ccw(&hull_ccw(&pts))?;
        Some((hull, pts))
    }

    /// Whether the body translated from `a` to `b` at its heading keeps `margin` from `g`
    /// ([`Geom::sweep_clear`] for a disc).
    pub fn sweep_clear(&self, g: &Geom, a: DVec2, b: DVec2, margin: f64) -> bool {
        match self.swept(a, b) {
            None => g.sweep_clear(a, b, self.radius, margin),
            Some((hull, _)) => g.gap(&hull) > margin.max(0.0),
        }
    }

    /// The body's clearance from `g` at `x` (0 when touching or overlapping a footprint; a
    /// disc's is signed).
    pub fn clearance_to(&self, g: &Geom, x: DVec2) -> f64 {
        match self.placed(x) {
            None => g.separation(x).distance - self.radius,
            Some(robot) => g.gap(&robot),
        }
    }

    /// How far any point of the body moves at most when the centre moves by `d` and the
    /// body turns by `turn` (rad).
    pub fn reach(&self, d: f64, turn: f64) -> f64 {
        d + turn.abs() * self.radius
    }
}

/// The convex hull of `points`, counter-clockwise, without collinear points (Andrew's
/// monotone chain: a footprint's hulls have a handful of points).
fn hull_ccw(points: &[DVec2]) -> Vec<DVec2> {
    let mut pts = points.to_vec();
    pts.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    pts.dedup_by(|a, b| (*a - *b).length_squared() < 1e-24);
    if pts.len() < 3 {
        return pts;
    }
    let cross = |o: DVec2, a: DVec2, b: DVec2| (a - o).perp_dot(b - o);
    let mut hull: Vec<DVec2> = Vec::with_capacity(2 * pts.len());
    // The lower chain left to right, then the upper one right to left.
    for chain in [pts.clone(), pts.iter().rev().copied().collect()] {
        let start = hull.len();
        for p in chain {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 1e-15
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    hull
}

impl Environment {
    /// Calls `f` for every obstacle (walls included) within `range` of the body at `x`, with
    /// the body's clearance from it: the distance (negative when overlapping), the unit
    /// direction that increases it, and the obstacle's nearest point.
    pub fn for_each_near_body(
        &self,
        x: DVec2,
        body: Body<'_>,
        range: f64,
        mut f: impl FnMut(ObstacleRef, Separation),
    ) {
        let Some((robot, vs)) = body.placed_with_vertices(x) else {
            self.for_each_near(x, body.radius + range, |r, s| {
                f(
                    r,
                    Separation {
                        distance: s.distance - body.radius,
                        ..s
                    },
                )
            });
            return;
        };
        for i in 0..4 {
            let w = self.footprint_wall(&vs, i);
            if w.distance <= range {
                f(ObstacleRef::Wall(i as u8), w);
            }
        }
        let q = robot.aabb().inflated(range);
        self.index.for_each_overlapping(&q, |i| {
            if let Some(s) = self.statics[i].contact_with(&robot, range) {
                f(ObstacleRef::Static(i as u32), s);
            }
        });
        for (o, g) in &self.sensed {
            if g.aabb().overlaps(&q)
                && let Some(s) = g.contact_with(&robot, range)
            {
                f(ObstacleRef::Sensed(o.id), s);
            }
        }
    }

    /// The obstacle nearest the body at `x` within `range` of it, with the body's clearance.
    pub fn nearest_body(
        &self,
        x: DVec2,
        body: Body<'_>,
        range: f64,
    ) -> Option<(ObstacleRef, Separation)> {
        if body.footprint.is_none() {
            return self.nearest(x, body.radius + range).map(|(r, s)| {
                (
                    r,
                    Separation {
                        distance: s.distance - body.radius,
                        ..s
                    },
                )
            });
        }
        // The footprint lies between its inscribed and its covering circle: an obstacle at
        // `d` from the centre is between `d - covering` and `d - inscribed` from it, so only
        // those within the least upper bound of the covering one can be the nearest.
        let (robot, vs) = body.placed_with_vertices(x)?;
        let (inner, outer) = (body.inscribed(), body.radius);
        let mut near: Vec<(ObstacleRef, f64)> = Vec::new();
        self.for_each_near(x, outer + range, |r, s| near.push((r, s.distance)));
        let upper = near
            .iter()
            .map(|(_, d)| d - inner)
            .fold(f64::INFINITY, f64::min);
        let mut best: Option<(ObstacleRef, Separation)> = None;
        for (r, d) in near {
            if d - outer > upper {
                continue;
            }
            let sep = match r {
                ObstacleRef::Wall(i) => {
                    Some(self.footprint_wall(&vs, i as usize)).filter(|w| w.distance <= range)
                }
                _ => self.geom(r).and_then(|g| g.contact_with(&robot, range)),
            };
            if let Some(s) = sep
                && best.as_ref().is_none_or(|b| s.distance < b.1.distance)
            {
                best = Some((r, s));
            }
        }
        best
    }

    /// Wall `i`'s separation from a footprint with vertices `vs`: the world is a convex box
    /// and the footprint convex, so a vertex is nearest it.
    fn footprint_wall(&self, vs: &[DVec2], i: usize) -> Separation {
        vs.iter()
            .map(|v| self.bounds.walls(*v)[i])
            .min_by(|a, b| a.distance.total_cmp(&b.distance))
            .expect("a footprint has vertices")
    }

    /// Whether the body at `x` keeps `margin` from everything.
    pub fn body_free(&self, x: DVec2, body: Body<'_>, margin: f64) -> bool {
        // A footprint lies inside its covering circle: a clear circle is a clear footprint
        // (and the cheaper query).
        if self.disc_free(x, body.radius, margin) {
            return true;
        }
        if body.footprint.is_none() {
            return false;
        }
        self.nearest_body(x, body, margin)
            .is_none_or(|(_, s)| s.distance >= margin)
    }

    /// The step guard's margin for the body at `x` moving by up to `reach`, as
    /// [`Environment::guard_margin`] gives it for a disc.
    pub fn body_guard_margin(&self, x: DVec2, body: Body<'_>, reach: f64) -> Option<f64> {
        if body.footprint.is_none() {
            return self.guard_margin(x, body.radius, reach);
        }
        let (_, near) = self.nearest_body(x, body, reach + crate::world::GUARD_MARGIN)?;
        Some(super::env::guard_margin_at(near.distance))
    }

    /// Whether the body turning in place at `x` from its heading to `to` (the shorter way)
    /// keeps `margin` from everything: headings no more than [`TURN_SLACK`] of travel apart at
    /// the footprint's farthest point, each keeping that much more. A disc turns in place
    /// without moving.
    pub fn body_turn_free(&self, x: DVec2, body: Body<'_>, to: f64, margin: f64) -> bool {
        if body.footprint.is_none() {
            return true;
        }
        let turn = crate::world::unicycle::wrap(to - body.heading);
        let n = (turn.abs() * body.radius / TURN_SLACK).ceil().max(1.0) as usize;
        let slack = 0.5 * body.reach(0.0, turn / n as f64);
        (0..=n).all(|k| {
            let h = body.heading + turn * k as f64 / n as f64;
            self.body_free(x, body.facing(h), margin + slack)
        })
    }

    /// Whether the body driving straight from `a` to `b` keeps `margin` from everything (a
    /// footprint facing along the move, see the module doc).
    pub fn body_sweep_free(&self, a: DVec2, b: DVec2, body: Body<'_>, margin: f64) -> bool {
        self.body_translate_free(a, b, body.facing_along(a, b), margin)
    }

    /// Whether the body translated from `a` to `b` at its own heading keeps `margin` from
    /// everything.
    pub fn body_translate_free(&self, a: DVec2, b: DVec2, body: Body<'_>, margin: f64) -> bool {
        // The hull lies inside the covering circle's capsule: a clear capsule is a clear hull.
        if self.sweep_free(a, b, body.radius, margin) {
            return true;
        }
        let Some((hull, pts)) = body.swept(a, b) else {
            return false;
        };
        if pts
            .iter()
            .any(|p| self.bounds.separation(*p).distance < margin.max(0.0))
        {
            return false;
        }
        let q = hull.aabb().inflated(margin.max(0.0));
        let clear = |g: &Geom| !g.aabb().overlaps(&q) || g.gap(&hull) > margin.max(0.0);
        self.index.all_overlapping(&q, |i| clear(&self.statics[i]))
            && self.sensed.iter().all(|(_, g)| clear(g))
    }

    /// The obstacles (walls included) the body driving straight from `a` to `b` comes within
    /// `margin` of, in a deterministic order.
    pub fn body_sweep_blockers(
        &self,
        a: DVec2,
        b: DVec2,
        body: Body<'_>,
        margin: f64,
    ) -> Vec<ObstacleRef> {
        let Some((hull, pts)) = body.facing_along(a, b).swept(a, b) else {
            return self.sweep_blockers(a, b, body.radius, margin);
        };
        let mut out = Vec::new();
        for i in 0..4 {
            if pts.iter().any(|p| self.bounds.walls(*p)[i].distance < 0.0) {
                out.push(ObstacleRef::Wall(i as u8));
            }
        }
        let q = hull.aabb().inflated(margin.max(0.0));
        self.index.for_each_overlapping(&q, |i| {
            if self.statics[i].gap(&hull) <= margin.max(0.0) {
                out.push(ObstacleRef::Static(i as u32));
            }
        });
        for (o, g) in &self.sensed {
            if g.aabb().overlaps(&q) && g.gap(&hull) <= margin.max(0.0) {
                out.push(ObstacleRef::Sensed(o.id));
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::{Bounds, SensedObstacle, Shape};

    const JACKAL: [DVec2; 4] = [
        DVec2::new(-0.21, -0.165),
        DVec2::new(0.21, -0.165),
        DVec2::new(0.21, 0.165),
        DVec2::new(-0.21, 0.165),
    ];

    fn env(shapes: Vec<Shape>) -> Environment {
        Environment::new(
            Bounds {
                min: DVec2::ZERO,
                max: DVec2::new(10.0, 10.0),
            },
            shapes,
        )
    }

    fn jackal(heading: f64) -> Body<'static> {
        Body {
            radius: 0.21f64.hypot(0.165),
            footprint: Some(&JACKAL),
            heading,
        }
    }

    fn post(x: f64, y: f64) -> Shape {
        Shape::Circle {
            center: DVec2::new(x, y),
            radius: 0.05,
        }
    }

    #[test]
    fn the_hull_is_counter_clockwise_without_inner_collinear_or_repeated_points() {
        let pts = [
            DVec2::new(1.0, 1.0),
            DVec2::new(0.0, 0.0),
            DVec2::new(2.0, 0.0),
            DVec2::new(2.0, 2.0),
            DVec2::new(0.0, 2.0),
            DVec2::new(1.0, 0.0),
            DVec2::new(2.0, 2.0),
        ];
        let h = hull_ccw(&pts);
        assert_eq!(
            h,
            vec![
                DVec2::new(0.0, 0.0),
                DVec2::new(2.0, 0.0),
                DVec2::new(2.0, 2.0),
                DVec2::new(0.0, 2.0)
            ]
        );
    }

    #[test]
    fn a_footprint_clearance_depends_on_its_heading() {
        // A post 0.4 m ahead of the centre: 0.4 - 0.05 - 0.21 facing it, 0.4 - 0.05 - 0.165
        // side on.
        let e = env(vec![post(5.4, 5.0)]);
        let x = DVec2::new(5.0, 5.0);
        let (_, ahead) = e.nearest_body(x, jackal(0.0), 1.0).expect("within range");
        assert!((ahead.distance - 0.14).abs() < 1e-9, "{ahead:?}");
        assert!((ahead.normal - -DVec2::X).length() < 1e-9, "{ahead:?}");
        let (_, side) = e
            .nearest_body(x, jackal(std::f64::consts::FRAC_PI_2), 1.0)
            .expect("within range");
        assert!((side.distance - 0.185).abs() < 1e-9, "{side:?}");
        // A disc body is the disc: the point's distance less the radius.
        let (_, disc) = e
            .nearest_body(x, Body::disc(0.3), 1.0)
            .expect("within range");
        assert!((disc.distance - 0.05).abs() < 1e-12, "{disc:?}");
        // Overlapping is negative.
        let (_, inside) = e
            .nearest_body(DVec2::new(5.3, 5.0), jackal(0.0), 1.0)
            .expect("within range");
        assert!(inside.distance < 0.0, "{inside:?}");
    }

    #[test]
    fn a_rectangle_passes_lengthwise_where_its_covering_disc_does_not() {
        // Two posts 0.5 m apart (a 0.4 m gap): the disc (0.267 m) closes it, the footprint
        // driving through along its length (0.33 m wide) fits, across (0.42 m) it does not.
        let e = env(vec![post(5.0, 4.75), post(5.0, 5.25)]);
        let (a, b) = (DVec2::new(4.0, 5.0), DVec2::new(6.0, 5.0));
        assert!(!e.sweep_free(a, b, 0.267, 0.0));
        assert!(e.body_sweep_free(a, b, jackal(1.0), 0.0));
        assert!(!e.body_sweep_free(a, b, jackal(1.0), 0.05));
        let across = Body {
            footprint: Some(&[
                DVec2::new(-0.165, -0.21),
                DVec2::new(0.165, -0.21),
                DVec2::new(0.165, 0.21),
                DVec2::new(-0.165, 0.21),
            ]),
            ..jackal(0.0)
        };
        assert!(!e.body_sweep_free(a, b, across, 0.0));
        assert_eq!(
            e.body_sweep_blockers(a, b, across, 0.0),
            vec![ObstacleRef::Static(0), ObstacleRef::Static(1)]
        );
        // The walls: a footprint's corner past one.
        assert!(!e.body_free(DVec2::new(0.2, 5.0), jackal(0.0), 0.0));
        assert!(e.body_free(
            DVec2::new(0.2, 5.0),
            jackal(std::f64::consts::FRAC_PI_2),
            0.0
        ));
    }

    #[test]
    fn the_nearest_is_the_least_of_all_contacts() {
        // A field of posts and a wall near: the pruned search finds what the exhaustive one
        // does, at every heading.
        let posts: Vec<Shape> = (0..40)
            .map(|i| post(3.0 + 0.37 * (i % 8) as f64, 4.0 + 0.41 * (i / 8) as f64))
            .collect();
        let e = env(posts);
        for k in 0..24 {
            let x = DVec2::new(3.2 + 0.11 * k as f64, 4.3 + 0.07 * k as f64);
            let b = jackal(0.29 * k as f64);
            let mut all: Option<(ObstacleRef, f64)> = None;
            e.for_each_near_body(x, b, 1.0, |r, s| {
                if all.is_none_or(|a| s.distance < a.1) {
                    all = Some((r, s.distance));
                }
            });
            let got = e.nearest_body(x, b, 1.0).map(|(r, s)| (r, s.distance));
            assert_eq!(got, all, "at {x}");
        }
    }

    #[test]
    fn sensed_obstacles_count_for_a_footprint() {
        let mut e = env(Vec::new());
        e.set_sensed(&[SensedObstacle {
            id: 7,
            shape: post(5.3, 5.0),
            velocity: DVec2::ZERO,
        }]);
        let near: Vec<_> = {
            let mut v = Vec::new();
            e.for_each_near_body(DVec2::new(5.0, 5.0), jackal(0.0), 0.5, |r, s| {
                v.push((r, s.distance))
            });
            v
        };
        assert_eq!(near.len(), 1);
        assert_eq!(near[0].0, ObstacleRef::Sensed(7));
        assert!((near[0].1 - 0.04).abs() < 1e-9);
        assert_eq!(
            e.body_guard_margin(DVec2::new(5.0, 5.0), jackal(0.0), 0.1),
            Some(0.01)
        );
    }
}
