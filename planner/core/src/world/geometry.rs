//! Obstacle shapes and the geometric queries every planner needs: the clearance `rho` from the
//! robot's disc to an obstacle and its gradient, sweeps of the robot's disc along a segment, and
//! a uniform-grid spatial index for many static obstacles.
//!
//! All distances go through parry2d (built for `f64`): a shape is projected onto, the projection
//! gives both the distance and the outward normal, which is the gradient of the distance field.

use glam::DVec2;
use parry2d::math::Pose;
use parry2d::query::PointQuery;
use parry2d::shape::{Ball, Capsule, ConvexPolygon, Cuboid};

/// An obstacle shape in world coordinates.
#[derive(Debug, Clone, PartialEq)]
pub enum Shape {
    /// A disc.
    Circle {
        /// Centre.
        center: DVec2,
        /// Radius (m).
        radius: f64,
    },
    /// A rectangle rotated counter-clockwise by `angle` radians about its center.
    Rect {
        /// Centre.
        center: DVec2,
        /// Half the side lengths (m).
        half_extents: DVec2,
        /// Rotation (rad, counter-clockwise).
        angle: f64,
    },
    /// A convex polygon, counter-clockwise, in world coordinates.
    Polygon {
        /// The corners.
        points: Vec<DVec2>,
    },
}

impl Shape {
    /// The reference point the obstacle moves by: the center, or the vertex mean of a polygon.
    pub fn center(&self) -> DVec2 {
        match self {
            Shape::Circle { center, .. } | Shape::Rect { center, .. } => *center,
            Shape::Polygon { points } => {
                points.iter().copied().sum::<DVec2>() / points.len().max(1) as f64
            }
        }
    }

    /// The same shape moved by `d`.
    pub fn translated(&self, d: DVec2) -> Shape {
        match self {
            Shape::Circle { center, radius } => Shape::Circle {
                center: *center + d,
                radius: *radius,
            },
            Shape::Rect {
                center,
                half_extents,
                angle,
            } => Shape::Rect {
                center: *center + d,
                half_extents: *half_extents,
                angle: *angle,
            },
            Shape::Polygon { points } => Shape::Polygon {
                points: points.iter().map(|p| *p + d).collect(),
            },
        }
    }

    /// Outline points of the shape (a circle is sampled with `circle_samples` points).
    pub fn outline(&self, circle_samples: usize) -> Vec<DVec2> {
        match self {
            Shape::Circle { center, radius } => (0..circle_samples)
                .map(|i| {
                    let a = i as f64 / circle_samples as f64 * std::f64::consts::TAU;
                    *center + *radius * DVec2::from_angle(a)
                })
                .collect(),
            Shape::Rect {
                center,
                half_extents,
                angle,
            } => {
                let rot = DVec2::from_angle(*angle);
                [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
                    .iter()
                    .map(|(sx, sy)| {
                        *center + rot.rotate(DVec2::new(sx * half_extents.x, sy * half_extents.y))
                    })
                    .collect()
            }
            Shape::Polygon { points } => points.clone(),
        }
    }

    /// Axis-aligned bounding box.
    pub fn aabb(&self) -> Aabb {
        match self {
            Shape::Circle { center, radius } => Aabb {
                min: *center - DVec2::splat(*radius),
                max: *center + DVec2::splat(*radius),
            },
            _ => Aabb::around(&self.outline(0)),
        }
    }
}

/// Axis-aligned box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aabb {
    /// The lower-left corner.
    pub min: DVec2,
    /// The upper-right corner.
    pub max: DVec2,
}

impl Aabb {
    /// The box around some points (empty input gives an inverted box).
    pub fn around(points: &[DVec2]) -> Aabb {
        let mut b = Aabb {
            min: DVec2::splat(f64::INFINITY),
            max: DVec2::splat(f64::NEG_INFINITY),
        };
        for p in points {
            b.min = b.min.min(*p);
            b.max = b.max.max(*p);
        }
        b
    }

    /// This box grown by `r` on every side.
    pub fn inflated(&self, r: f64) -> Aabb {
        Aabb {
            min: self.min - DVec2::splat(r),
            max: self.max + DVec2::splat(r),
        }
    }

    /// Whether two boxes overlap (touching counts).
    pub fn overlaps(&self, o: &Aabb) -> bool {
        self.min.x <= o.max.x
            && o.min.x <= self.max.x
            && self.min.y <= o.max.y
            && o.min.y <= self.max.y
    }

    /// The half extents.
    pub fn half_extents(&self) -> DVec2 {
        (self.max - self.min) * 0.5
    }

    /// Distance from `p` to the box (0 inside).
    pub fn distance_to(&self, p: DVec2) -> f64 {
        let d = (self.min - p).max(p - self.max).max(DVec2::ZERO);
        d.length()
    }
}

/// A shape prepared for parry2d queries: the parry shape in local coordinates and its pose.
#[derive(Debug, Clone)]
pub struct Geom {
    kind: GeomKind,
    pose: Pose,
    aabb: Aabb,
}

#[derive(Debug, Clone)]
enum GeomKind {
    Ball(Ball),
    Cuboid(Cuboid),
    Polygon(ConvexPolygon),
}

/// The result of a clearance query against one shape.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Separation {
    /// Signed distance from the query point to the shape boundary (negative inside).
    pub distance: f64,
    /// Unit gradient of `distance` with respect to the query point (points away from the shape).
    pub normal: DVec2,
    /// The closest point on the boundary.
    pub closest: DVec2,
}

impl Geom {
    /// Prepares a shape. Returns `None` for a degenerate polygon (fewer than three
    /// non-collinear points), which scenario validation rejects before this point.
    pub fn new(shape: &Shape) -> Option<Geom> {
        let aabb = shape.aabb();
        let (kind, pose) = match shape {
            Shape::Circle { center, radius } => (
                GeomKind::Ball(Ball::new(*radius)),
                Pose::from_translation(*center),
            ),
            Shape::Rect {
                center,
                half_extents,
                angle,
            } => (
                GeomKind::Cuboid(Cuboid::new(*half_extents)),
                Pose::new(*center, *angle),
            ),
            Shape::Polygon { points } => {
                let c = shape.center();
                let local: Vec<DVec2> = points.iter().map(|p| *p - c).collect();
                let poly = ConvexPolygon::from_convex_hull(&local)?;
                (GeomKind::Polygon(poly), Pose::from_translation(c))
            }
        };
        Some(Geom { kind, pose, aabb })
    }

    /// A convex polygon from its vertices in counter-clockwise order (not checked: the
    /// caller's, as a placed footprint's or a hull's), without computing a hull again.
    pub fn convex_ccw(points: &[DVec2]) -> Option<Geom> {
        let aabb = Aabb::around(points);
        let c = points.iter().copied().sum::<DVec2>() / points.len().max(1) as f64;
        let local: Vec<DVec2> = points.iter().map(|p| *p - c).collect();
        let poly = ConvexPolygon::from_convex_polyline(local)?;
        Some(Geom {
            kind: GeomKind::Polygon(poly),
            pose: Pose::from_translation(c),
            aabb,
        })
    }

    /// Bounding box in world coordinates.
    pub fn aabb(&self) -> Aabb {
        self.aabb
    }

    /// The same geometry moved by `d` (cheap: only the pose changes).
    pub fn translated(&self, d: DVec2) -> Geom {
        let mut g = self.clone();
        g.pose.translation += d;
        g.aabb.min += d;
        g.aabb.max += d;
        g
    }

    fn shape(&self) -> &dyn parry2d::shape::Shape {
        match &self.kind {
            GeomKind::Ball(b) => b,
            GeomKind::Cuboid(c) => c,
            GeomKind::Polygon(p) => p,
        }
    }

    /// Whether a disc of radius `r` (at least 0) at `p` keeps clear of this shape: the
    /// signed distance is at least `r` (closed form for a circle).
    pub fn point_clear(&self, p: DVec2, r: f64) -> bool {
        match &self.kind {
            GeomKind::Ball(ball) => {
                let gap = ball.radius + r;
                (p - self.pose.translation).length_squared() >= gap * gap
            }
            _ => self.separation(p).distance >= r,
        }
    }

    /// Signed distance from a point to this shape, with its gradient.
    pub fn separation(&self, p: DVec2) -> Separation {
        let proj = match &self.kind {
            GeomKind::Ball(b) => b.project_point(&self.pose, p, false),
            GeomKind::Cuboid(c) => c.project_point(&self.pose, p, false),
            GeomKind::Polygon(poly) => poly.project_point(&self.pose, p, false),
        };
        let delta = p - proj.point;
        let len = delta.length();
        let (distance, normal) = if len > 1e-12 {
            if proj.is_inside {
                (-len, -delta / len)
            } else {
                (len, delta / len)
            }
        } else {
            // On the boundary: fall back to the direction from the center.
            let away = p - self.pose.translation;
            (0.0, away.try_normalize().unwrap_or(DVec2::X))
        };
        Separation {
            distance,
            normal,
            closest: proj.point,
        }
    }

    /// Whether `p` lies within `d` (>= 0) of this shape, inside included: `separation(p)`'s
    /// distance at most `d`, in closed form for discs and rectangles (no projection, no
    /// normal, no square root: the static-map test of every laser hit).
    pub fn within(&self, p: DVec2, d: f64) -> bool {
        match &self.kind {
            GeomKind::Ball(b) => {
                let reach = b.radius + d;
                (p - self.pose.translation).length_squared() <= reach * reach
            }
            GeomKind::Cuboid(c) => {
                let local = self.pose.inverse_transform_point(p);
                let outside = (local.abs() - c.half_extents).max(DVec2::ZERO);
                outside.length_squared() <= d * d
            }
            GeomKind::Polygon(_) => self.separation(p).distance <= d,
        }
    }

    /// The distance between two shapes (0 when they touch or overlap).
    pub fn gap(&self, other: &Geom) -> f64 {
        parry2d::query::distance(&self.pose, self.shape(), &other.pose, other.shape())
            .map(|d| d.distance)
            .unwrap_or(0.0)
    }

    /// The separation of `robot` (a placed footprint) from this shape when they are within
    /// `range` of each other: the signed distance (negative: overlapping), the direction
    /// that moves the robot away, and this shape's nearest point.
    pub fn contact_with(&self, robot: &Geom, range: f64) -> Option<Separation> {
        let c =
            parry2d::query::contact(&robot.pose, robot.shape(), &self.pose, self.shape(), range)
                .ok()
                .flatten()?;
        (c.dist <= range).then(|| Separation {
            distance: c.dist,
            normal: -c.normal1,
            closest: c.point2,
        })
    }

    /// The distance along the ray from `origin` in the unit direction `dir` to this shape's
    /// boundary, up to `max`; `Some(0)` when `origin` is inside.
    pub fn ray_hit(&self, origin: DVec2, dir: DVec2, max: f64) -> Option<f64> {
        use parry2d::query::{Ray, RayCast};
        let ray = Ray::new(origin, dir);
        match &self.kind {
            GeomKind::Ball(b) => b.cast_ray(&self.pose, &ray, max, true),
            GeomKind::Cuboid(c) => c.cast_ray(&self.pose, &ray, max, true),
            GeomKind::Polygon(p) => p.cast_ray(&self.pose, &ray, max, true),
        }
    }

    /// [`Geom::ray_hit`] in closed form for a circle (the ray's entry into it) and a rectangle
    /// (the slabs of its own frame), parry's cast for a polygon: the laser's cast, a few times
    /// cheaper than parry's general one. The same distances to within rounding (tested).
    pub fn ray_hit_fast(&self, origin: DVec2, dir: DVec2, max: f64) -> Option<f64> {
        match &self.kind {
            GeomKind::Ball(b) => {
                let oc = self.pose.translation - origin;
                let along = oc.dot(dir);
                let r2 = b.radius * b.radius;
                let d2 = oc.length_squared();
                if d2 <= r2 {
                    return Some(0.0);
                }
                if along < 0.0 {
                    return None;
                }
                let disc = r2 - (d2 - along * along);
                if disc < 0.0 {
                    return None;
                }
                let t = along - disc.sqrt();
                (t <= max).then_some(t.max(0.0))
            }
            GeomKind::Cuboid(c) => {
                let o = self.pose.inverse_transform_point(origin);
                let d = self.pose.inverse_transform_vector(dir);
                let h = c.half_extents;
                let (mut t0, mut t1) = (0.0f64, max);
                for (oa, da, ha) in [(o.x, d.x, h.x), (o.y, d.y, h.y)] {
                    if da.abs() < 1e-15 {
                        if oa.abs() > ha {
                            return None;
                        }
                    } else {
                        let (a, b) = ((-ha - oa) / da, (ha - oa) / da);
                        t0 = t0.max(a.min(b));
                        t1 = t1.min(a.max(b));
                        if t0 > t1 {
                            return None;
                        }
                    }
                }
                Some(t0)
            }
            GeomKind::Polygon(_) => self.ray_hit(origin, dir, max),
        }
    }

    /// The distance between a disc of radius `r` swept from `a` to `b` and this shape: the
    /// clearance of the whole step (negative is not reported: overlapping is 0).
    pub fn sweep_distance(&self, a: DVec2, b: DVec2, r: f64) -> f64 {
        if (a - b).length_squared() < 1e-18 {
            return (self.separation(a).distance - r).max(0.0);
        }
        let capsule = Capsule::new(a, b, r);
        parry2d::query::distance(&Pose::IDENTITY, &capsule, &self.pose, self.shape())
            .map(|d| d.distance)
            .unwrap_or_else(|_| {
                let n = ((b - a).length() / (0.25 * r.max(1e-3))).ceil().max(1.0) as usize;
                (0..=n)
                    .map(|i| self.separation(a.lerp(b, i as f64 / n as f64)).distance - r)
                    .fold(f64::INFINITY, f64::min)
                    .max(0.0)
            })
    }

    /// Whether a disc of radius `r` swept from `a` to `b` stays at least `margin` away from
    /// this shape.
    pub fn sweep_clear(&self, a: DVec2, b: DVec2, r: f64, margin: f64) -> bool {
        if (a - b).length_squared() < 1e-18 {
            return self.separation(a).distance >= r + margin;
        }
        if let GeomKind::Ball(ball) = &self.kind {
            // Closed form (the hot case of dense cylinder fields): the capsule's distance to
            // the ball is the centre's distance to the segment less both radii.
            let c = self.pose.translation;
            let ab = b - a;
            let t = ((c - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0);
            let gap = r + ball.radius + margin.max(0.0);
            return (c - (a + ab * t)).length_squared() > gap * gap;
        }
        // The boxes' gap bounds the shapes' distance from below: a shape whose box is more
        // than `margin` from the capsule's is clear of it, with no query (the cells a laser
        // marked, checked against a plan's segments every step).
        let reach = r + margin.max(0.0);
        let (lo, hi) = (
            a.min(b) - DVec2::splat(reach),
            a.max(b) + DVec2::splat(reach),
        );
        if self.aabb.min.x > hi.x
            || self.aabb.min.y > hi.y
            || self.aabb.max.x < lo.x
            || self.aabb.max.y < lo.y
        {
            return true;
        }
        let capsule = Capsule::new(a, b, r);
        match parry2d::query::distance(&Pose::IDENTITY, &capsule, &self.pose, self.shape()) {
            // parry reports 0 for touching and overlapping alike: demand a strict gap.
            Ok(d) => d.distance > margin.max(0.0),
            // Every pair of shapes used here is supported by parry; if that ever changes,
            // sample the segment instead of guessing.
            Err(_) => {
                let n = ((b - a).length() / (0.25 * r.max(1e-3))).ceil().max(1.0) as usize;
                (0..=n).all(|i| {
                    let p = a.lerp(b, i as f64 / n as f64);
                    self.separation(p).distance >= r + margin
                })
            }
        }
    }
}

/// The rectangular world whose bounds are walls.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounds {
    /// The lower-left corner.
    pub min: DVec2,
    /// The upper-right corner.
    pub max: DVec2,
}

impl Bounds {
    /// Signed distance from a point to the nearest wall (positive inside) and the gradient.
    pub fn separation(&self, p: DVec2) -> Separation {
        let candidates = [
            (p.x - self.min.x, DVec2::X, DVec2::new(self.min.x, p.y)),
            (self.max.x - p.x, -DVec2::X, DVec2::new(self.max.x, p.y)),
            (p.y - self.min.y, DVec2::Y, DVec2::new(p.x, self.min.y)),
            (self.max.y - p.y, -DVec2::Y, DVec2::new(p.x, self.max.y)),
        ];
        let mut best = candidates[0];
        for c in &candidates[1..] {
            if c.0 < best.0 {
                best = *c;
            }
        }
        Separation {
            distance: best.0,
            normal: best.1,
            closest: best.2,
        }
    }

    /// Per-wall separations (left, right, bottom, top): each wall repels on its own.
    pub fn walls(&self, p: DVec2) -> [Separation; 4] {
        [
            Separation {
                distance: p.x - self.min.x,
                normal: DVec2::X,
                closest: DVec2::new(self.min.x, p.y),
            },
            Separation {
                distance: self.max.x - p.x,
                normal: -DVec2::X,
                closest: DVec2::new(self.max.x, p.y),
            },
            Separation {
                distance: p.y - self.min.y,
                normal: DVec2::Y,
                closest: DVec2::new(p.x, self.min.y),
            },
            Separation {
                distance: self.max.y - p.y,
                normal: -DVec2::Y,
                closest: DVec2::new(p.x, self.max.y),
            },
        ]
    }

    /// Whether a disc of radius `r` at `p` lies inside the bounds with `margin` to spare.
    pub fn contains_disc(&self, p: DVec2, r: f64, margin: f64) -> bool {
        self.separation(p).distance >= r + margin
    }

    /// The world's size.
    pub fn size(&self) -> DVec2 {
        self.max - self.min
    }
}

/// Walks the cells of a grid (`(origin, cell size, (columns, rows))`) that the ray from
/// `origin` along the unit `dir` crosses, from cell `start` (the one the ray is in) in order
/// (Amanatides and Woo's traversal), calling `f(column, row, exit)` with the distance along
/// the ray at which it leaves each; stops when `f` returns `false`, when a cell is left at or
/// beyond `end`, or when the ray leaves the grid.
pub(crate) fn walk_cells(
    (lo, cell, (nx, ny)): (DVec2, f64, (usize, usize)),
    origin: DVec2,
    dir: DVec2,
    (mut cx, mut cy): (usize, usize),
    end: f64,
    mut f: impl FnMut(usize, usize, f64) -> bool,
) {
    let axis = |d: f64, o: f64, l: f64, c: usize| -> (isize, f64, f64) {
        if d > 1e-15 {
            (1, (l + (c + 1) as f64 * cell - o) / d, cell / d)
        } else if d < -1e-15 {
            (-1, (l + c as f64 * cell - o) / d, -cell / d)
        } else {
            (0, f64::INFINITY, f64::INFINITY)
        }
    };
    let (sx, mut tx, dx) = axis(dir.x, origin.x, lo.x, cx);
    let (sy, mut ty, dy) = axis(dir.y, origin.y, lo.y, cy);
    loop {
        let exit = tx.min(ty).min(end);
        if !f(cx, cy, exit) || exit >= end {
            return;
        }
        if tx < ty {
            let n = cx as isize + sx;
            if n < 0 || n >= nx as isize {
                return;
            }
            cx = n as usize;
            tx += dx;
        } else {
            let n = cy as isize + sy;
            if n < 0 || n >= ny as isize {
                return;
            }
            cy = n as usize;
            ty += dy;
        }
    }
}

/// A uniform-grid spatial index over fixed bounding boxes. Queries visit each item once.
#[derive(Debug, Clone)]
pub struct GridIndex {
    origin: DVec2,
    cell: f64,
    nx: usize,
    ny: usize,
    /// `starts[c]..starts[c + 1]` indexes `items` for cell `c` (compressed rows).
    starts: Vec<u32>,
    items: Vec<u32>,
    boxes: Vec<Aabb>,
}

impl GridIndex {
    /// Builds the index over `boxes` with square cells of size `cell`.
    pub fn new(boxes: Vec<Aabb>, cell: f64) -> GridIndex {
        let cell = cell.max(1e-3);
        let mut all = Aabb::around(&[]);
        for b in &boxes {
            all.min = all.min.min(b.min);
            all.max = all.max.max(b.max);
        }
        if boxes.is_empty() {
            all = Aabb {
                min: DVec2::ZERO,
                max: DVec2::ONE,
            };
        }
        let origin = all.min;
        // At most 2^14 cells a side: a larger extent gets larger cells.
        const MAX_CELLS: usize = 1 << 14;
        let cell = cell.max(((all.max - origin) / (MAX_CELLS - 1) as f64).max_element());
        let nx = (((all.max.x - origin.x) / cell).floor() as usize + 1).min(MAX_CELLS);
        let ny = (((all.max.y - origin.y) / cell).floor() as usize + 1).min(MAX_CELLS);
        let mut counts = vec![0u32; nx * ny + 1];
        let range = |b: &Aabb| -> (usize, usize, usize, usize) {
            let lo = ((b.min - origin) / cell).floor();
            let hi = ((b.max - origin) / cell).floor();
            (
                (lo.x.max(0.0) as usize).min(nx - 1),
                (hi.x.max(0.0) as usize).min(nx - 1),
                (lo.y.max(0.0) as usize).min(ny - 1),
                (hi.y.max(0.0) as usize).min(ny - 1),
            )
        };
        for b in &boxes {
            let (x0, x1, y0, y1) = range(b);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    counts[y * nx + x + 1] += 1;
                }
            }
        }
        for i in 1..counts.len() {
            counts[i] += counts[i - 1];
        }
        let starts = counts.clone();
        let mut fill = counts;
        let mut items = vec![0u32; *starts.last().unwrap_or(&0) as usize];
        for (i, b) in boxes.iter().enumerate() {
            let (x0, x1, y0, y1) = range(b);
            for y in y0..=y1 {
                for x in x0..=x1 {
                    let c = y * nx + x;
                    items[fill[c] as usize] = i as u32;
                    fill[c] += 1;
                }
            }
        }
        GridIndex {
            origin,
            cell,
            nx,
            ny,
            starts,
            items,
            boxes,
        }
    }

    /// The side of the index's cells.
    pub fn cell(&self) -> f64 {
        self.cell
    }

    /// Number of indexed items.
    pub fn len(&self) -> usize {
        self.boxes.len()
    }

    /// Whether nothing is indexed.
    pub fn is_empty(&self) -> bool {
        self.boxes.is_empty()
    }

    fn cell_of(&self, p: DVec2) -> (usize, usize) {
        // Truncated after the clamp at zero: the floor, without its library call.
        let q = (p - self.origin) / self.cell;
        (
            (q.x.max(0.0) as usize).min(self.nx - 1),
            (q.y.max(0.0) as usize).min(self.ny - 1),
        )
    }

    /// The cells `(x0, y0, x1, y1)` that `query` covers, or `None` when it misses them all.
    fn cells(&self, query: &Aabb) -> Option<(usize, usize, usize, usize)> {
        let all = Aabb {
            min: self.origin,
            max: self.origin + DVec2::new(self.nx as f64, self.ny as f64) * self.cell,
        };
        if self.boxes.is_empty() || !all.overlaps(query) {
            return None;
        }
        let (x0, y0) = self.cell_of(query.min);
        let (x1, y1) = self.cell_of(query.max);
        Some((x0, y0, x1, y1))
    }

    /// The items of cell `(x, y)`.
    fn cell_items(&self, x: usize, y: usize) -> &[u32] {
        let c = y * self.nx + x;
        &self.items[self.starts[c] as usize..self.starts[c + 1] as usize]
    }

    /// Whether `pred` holds for every item whose box overlaps `query`; stops at the first
    /// that fails (an item spanning several cells may be asked more than once).
    pub fn all_overlapping(&self, query: &Aabb, mut pred: impl FnMut(usize) -> bool) -> bool {
        let Some((x0, y0, x1, y1)) = self.cells(query) else {
            return true;
        };
        (y0..=y1).all(|y| {
            (x0..=x1).all(|x| {
                self.cell_items(x, y)
                    .iter()
                    .all(|&i| !self.boxes[i as usize].overlaps(query) || pred(i as usize))
            })
        })
    }

    /// Walks the cells the ray from `origin` along the unit `dir` crosses up to `max`, in
    /// order (Amanatides and Woo's traversal), calling `f` with each cell's items and the
    /// distance along the ray at which it leaves the cell; stops when `f` returns `false` or
    /// the ray leaves the index. An item spanning several cells comes in each.
    pub fn walk_ray(
        &self,
        origin: DVec2,
        dir: DVec2,
        max: f64,
        mut f: impl FnMut(&[u32], f64) -> bool,
    ) {
        if self.boxes.is_empty() {
            return;
        }
        let lo = self.origin;
        let hi = lo + DVec2::new(self.nx as f64, self.ny as f64) * self.cell;
        // The part of the ray inside the index.
        let (mut t0, mut t1) = (0.0f64, max);
        for (o, d, l, h) in [(origin.x, dir.x, lo.x, hi.x), (origin.y, dir.y, lo.y, hi.y)] {
            if d.abs() < 1e-15 {
                if o < l || o > h {
                    return;
                }
            } else {
                let (a, b) = ((l - o) / d, (h - o) / d);
                t0 = t0.max(a.min(b));
                t1 = t1.min(a.max(b));
            }
        }
        if t0 > t1 {
            return;
        }
        let start = self.cell_of(origin + dir * t0);
        walk_cells(
            (lo, self.cell, (self.nx, self.ny)),
            origin,
            dir,
            start,
            t1,
            |cx, cy, exit| f(self.cell_items(cx, cy), exit),
        );
    }

    /// Calls `f` once for every item whose box overlaps `query`.
    pub fn for_each_overlapping(&self, query: &Aabb, mut f: impl FnMut(usize)) {
        let Some((x0, y0, x1, y1)) = self.cells(query) else {
            return;
        };
        for y in y0..=y1 {
            for x in x0..=x1 {
                for &i in self.cell_items(x, y) {
                    let b = &self.boxes[i as usize];
                    if !b.overlaps(query) {
                        continue;
                    }
                    // Visit each item only in the first cell shared by the item and the query.
                    let (bx, by) = self.cell_of(b.min);
                    if bx.max(x0) == x && by.max(y0) == y {
                        f(i as usize);
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `within` is `separation`'s distance against `d`, for a disc, a turned rectangle and a
    /// polygon, on points inside, on and about each shape.
    #[test]
    fn within_agrees_with_the_separation() {
        use rand::{Rng, SeedableRng};
        let shapes = [
            Shape::Circle {
                center: DVec2::new(1.0, 2.0),
                radius: 0.5,
            },
            Shape::Rect {
                center: DVec2::new(-1.0, 0.5),
                half_extents: DVec2::new(0.4, 0.2),
                angle: 0.7,
            },
            Shape::Polygon {
                points: vec![
                    DVec2::new(0.0, -2.0),
                    DVec2::new(1.0, -2.0),
                    DVec2::new(0.5, -1.0),
                ],
            },
        ];
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        for shape in &shapes {
            let g = Geom::new(shape).expect("a shape");
            let c = shape.center();
            for _ in 0..20_000 {
                let p = c + DVec2::new(rng.random_range(-1.5..1.5), rng.random_range(-1.5..1.5));
                let d = rng.random_range(0.0..0.3);
                let distance = g.separation(p).distance;
                // Away from the boundary of the test (rounding aside), both say the same.
                if (distance - d).abs() > 1e-9 {
                    assert_eq!(g.within(p, d), distance <= d, "{shape:?} {p} {d}");
                }
            }
        }
    }

    #[test]
    fn circle_separation_is_exact() {
        let g = Geom::new(&Shape::Circle {
            center: DVec2::new(1.0, 2.0),
            radius: 0.5,
        })
        .expect("circle");
        let s = g.separation(DVec2::new(4.0, 2.0));
        assert!((s.distance - 2.5).abs() < 1e-12);
        assert!((s.normal - DVec2::X).length() < 1e-12);
        let inside = g.separation(DVec2::new(1.2, 2.0));
        assert!((inside.distance + 0.3).abs() < 1e-12);
        assert!((inside.normal - DVec2::X).length() < 1e-12);
    }

    #[test]
    fn rotated_rect_separation() {
        let g = Geom::new(&Shape::Rect {
            center: DVec2::ZERO,
            half_extents: DVec2::new(2.0, 1.0),
            angle: std::f64::consts::FRAC_PI_2,
        })
        .expect("rect");
        // Rotated by 90 degrees, the long side is vertical: x extent is 1.
        let s = g.separation(DVec2::new(3.0, 0.0));
        assert!((s.distance - 2.0).abs() < 1e-9, "{s:?}");
        let s = g.separation(DVec2::new(0.0, 5.0));
        assert!((s.distance - 3.0).abs() < 1e-9, "{s:?}");
    }

    #[test]
    fn polygon_separation_and_sweep() {
        let g = Geom::new(&Shape::Polygon {
            points: vec![
                DVec2::new(0.0, 0.0),
                DVec2::new(2.0, 0.0),
                DVec2::new(1.0, 2.0),
            ],
        })
        .expect("triangle");
        let s = g.separation(DVec2::new(1.0, -1.0));
        assert!((s.distance - 1.0).abs() < 1e-9);
        assert!((s.normal + DVec2::Y).length() < 1e-9);
        assert!(!g.sweep_clear(DVec2::new(-2.0, 1.0), DVec2::new(4.0, 1.0), 0.2, 0.0));
        assert!(g.sweep_clear(DVec2::new(-2.0, -1.0), DVec2::new(4.0, -1.0), 0.2, 0.0));
        assert!(!g.sweep_clear(DVec2::new(-2.0, -1.0), DVec2::new(4.0, -1.0), 0.2, 0.9));
    }

    #[test]
    fn index_visits_each_overlapping_item_once() {
        let boxes: Vec<Aabb> = (0..50)
            .map(|i| {
                let p = DVec2::new((i % 10) as f64 * 1.3, (i / 10) as f64 * 1.7);
                Aabb {
                    min: p,
                    max: p + DVec2::new(2.5, 0.4),
                }
            })
            .collect();
        let idx = GridIndex::new(boxes.clone(), 1.0);
        let q = Aabb {
            min: DVec2::new(2.0, 1.0),
            max: DVec2::new(7.0, 4.0),
        };
        let mut seen = Vec::new();
        idx.for_each_overlapping(&q, |i| seen.push(i));
        let mut expected: Vec<usize> = (0..50).filter(|&i| boxes[i].overlaps(&q)).collect();
        seen.sort_unstable();
        expected.sort_unstable();
        assert_eq!(seen, expected);
    }
}
