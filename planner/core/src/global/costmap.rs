//! The costmap, as `costmap_2d` and Nav2 build it: one byte a cell, 254 on an obstacle, 253
//! within the footprint's inscribed radius of one, an exponential decay out to
//! `inflation_radius`, 0 beyond; the cost of the footprint laid on it (its outline, as
//! `base_local_planner`'s `CostmapModel` lays it), for `dwa`; and, for the A* planners, the
//! cells a centre may not enter and the weight of entering the others.

use glam::DVec2;

use crate::global::Grid;
use crate::world::{Bounds, Geom};

/// An obstacle cell.
pub const LETHAL: u8 = 254;
/// Within the inscribed radius of an obstacle cell: the robot's centre there is a collision.
pub const INSCRIBED: u8 = 253;

/// How obstacles spread cost around them (`costmap_2d`'s inflation layer).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inflation {
    /// The padded footprint's inscribed radius (m).
    pub inscribed: f64,
    /// `inflation_radius` (m).
    pub radius: f64,
    /// `cost_scaling_factor` (1/m).
    pub scaling: f64,
}

impl Inflation {
    /// The cost of a cell whose centre is `d` from an obstacle, on a grid of `resolution`: a
    /// cell the obstacle reaches into (its centre within half a cell) is lethal.
    pub fn cost(&self, d: f64, resolution: f64) -> u8 {
        if d <= 0.5 * resolution {
            LETHAL
        } else if d <= self.inscribed {
            INSCRIBED
        } else if d <= self.radius {
            (252.0 * (-self.scaling * (d - self.inscribed)).exp()) as u8
        } else {
            0
        }
    }

    /// How far from an obstacle a cell can still get cost (m).
    pub fn reach(&self) -> f64 {
        self.radius.max(self.inscribed)
    }
}

/// A grid of costs over the world: cell `(x, y)` covers `origin + [x, x + 1) * resolution` by
/// `origin + [y, y + 1) * resolution`.
#[derive(Debug, Clone, PartialEq)]
pub struct Costmap {
    origin: DVec2,
    resolution: f64,
    width: usize,
    height: usize,
    cost: Vec<u8>,
}

impl Costmap {
    /// An empty costmap over `bounds`.
    pub fn new(bounds: &Bounds, resolution: f64) -> Costmap {
        let size = bounds.size();
        let width = ((size.x / resolution).ceil() as usize).max(1);
        let height = ((size.y / resolution).ceil() as usize).max(1);
        Costmap {
            origin: bounds.min,
            resolution,
            width,
            height,
            cost: vec![0; width * height],
        }
    }

    /// Cells across.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Cells up.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The cell size (m).
    pub fn resolution(&self) -> f64 {
        self.resolution
    }

    /// The world position of cell (0, 0)'s corner.
    pub fn origin(&self) -> DVec2 {
        self.origin
    }

    /// The occupancy grid of the cells a robot's centre may not enter: those at
    /// [`INSCRIBED`] or [`LETHAL`] (within the footprint's inscribed radius of an obstacle).
    pub fn blocked_grid(&self) -> Grid {
        let mut g = Grid::new(self.width, self.height);
        for y in 0..self.height {
            for x in 0..self.width {
                if self.cost[y * self.width + x] >= INSCRIBED {
                    g.set_blocked(x, y, true);
                }
            }
        }
        g
    }

    /// The weight of a move into cell `(x, y)`: `1 + multiplier * cost / 252` (Smac's
    /// traversal cost), at least 1, so that the octile distance stays a consistent heuristic.
    pub fn weight(&self, x: usize, y: usize, multiplier: f64) -> f64 {
        1.0 + multiplier * f64::from(self.cost[y * self.width + x]) / 252.0
    }

    /// The highest cost of the cells under the segment from `a` to `b`, sampled every half
    /// cell (`LETHAL` where it leaves the map).
    pub fn segment_cost(&self, a: DVec2, b: DVec2) -> u8 {
        let n = ((b - a).length() / (0.5 * self.resolution)).ceil().max(1.0) as usize;
        let mut worst = 0u8;
        for k in 0..=n {
            let q = a.lerp(b, k as f64 / n as f64);
            let c = self.cell_of(q).map_or(LETHAL, |(x, y)| self.get(x, y));
            worst = worst.max(c);
        }
        worst
    }

    /// The cell containing `p`, if inside the map (`worldToMap`).
    pub fn cell_of(&self, p: DVec2) -> Option<(usize, usize)> {
        cell_of(self.origin, self.resolution, (self.width, self.height), p)
    }

    /// A cell's centre.
    pub fn center(&self, x: usize, y: usize) -> DVec2 {
        cell_center(self.origin, self.resolution, x, y)
    }

    /// A cell's cost.
    pub fn get(&self, x: usize, y: usize) -> u8 {
        self.cost[y * self.width + x]
    }

    /// A cell's cost by its flat index (`y * width + x`).
    pub fn at(&self, i: usize) -> u8 {
        self.cost[i]
    }

    /// Raises the cells around `g` to its inflated cost (the higher of the two is kept).
    pub fn stamp(&mut self, g: &Geom, inflation: &Inflation) {
        let b = g.aabb().inflated(inflation.reach() + self.resolution);
        let lo = ((b.min - self.origin) / self.resolution)
            .floor()
            .max(DVec2::ZERO);
        let hi = ((b.max - self.origin) / self.resolution).ceil();
        if hi.x < 0.0 || hi.y < 0.0 {
            return;
        }
        let x1 = (hi.x as usize).min(self.width - 1);
        let y1 = (hi.y as usize).min(self.height - 1);
        for y in lo.y as usize..=y1 {
            for x in lo.x as usize..=x1 {
                let d = g.separation(self.center(x, y)).distance;
                let c = inflation.cost(d, self.resolution);
                let slot = &mut self.cost[y * self.width + x];
                *slot = (*slot).max(c);
            }
        }
    }

    /// Raises the cells near the world's walls as if the walls were obstacles.
    pub fn stamp_walls(&mut self, bounds: &Bounds, inflation: &Inflation) {
        for y in 0..self.height {
            for x in 0..self.width {
                let d = bounds.separation(self.center(x, y)).distance;
                let c = inflation.cost(d, self.resolution);
                let slot = &mut self.cost[y * self.width + x];
                *slot = (*slot).max(c);
            }
        }
    }

    /// The cost of the footprint polygon `outline` (world frame) laid on the map: the highest
    /// cell under its edges, or `None` when an edge crosses a lethal cell or leaves the map
    /// (`CostmapModel::footprintCost`'s -1).
    pub fn footprint_cost(&self, outline: &[DVec2]) -> Option<u8> {
        let first = self.cell_of(*outline.first()?)?;
        let mut a = first;
        let mut worst = 0u8;
        for i in 0..outline.len() {
            let b = match outline.get(i + 1) {
                Some(q) => self.cell_of(*q)?,
                None => first,
            };
            let c = self.line_cost(a, b)?;
            if c > worst {
                worst = c;
            }
            a = b;
        }
        Some(worst)
    }

    /// The highest cost on the Bresenham line from `a` to `b`, `None` on a lethal cell.
    fn line_cost(&self, a: (usize, usize), b: (usize, usize)) -> Option<u8> {
        let (mut x, mut y) = (a.0 as i64, a.1 as i64);
        let (x1, y1) = (b.0 as i64, b.1 as i64);
        let dx = (x1 - x).abs();
        let dy = -(y1 - y).abs();
        let sx = if x < x1 { 1 } else { -1 };
        let sy = if y < y1 { 1 } else { -1 };
        let mut err = dx + dy;
        let mut worst = 0u8;
        let cost = &self.cost[..];
        let width = self.width;
        loop {
            // (Comparisons, not `max`: this is the planner's innermost loop.)
            let c = cost[y as usize * width + x as usize];
            if c == LETHAL {
                return None;
            }
            if c > worst {
                worst = c;
            }
            if x == x1 && y == y1 {
                return Some(worst);
            }
            let e2 = 2 * err;
            if e2 >= dy {
                err += dy;
                x += sx;
            }
            if e2 <= dx {
                err += dx;
                y += sy;
            }
        }
    }

    /// Sets every cell back to free.
    pub fn clear(&mut self) {
        self.cost.fill(0);
    }

    /// Copies `other`'s costs into this map (same size).
    pub fn copy_from(&mut self, other: &Costmap) {
        self.cost.copy_from_slice(&other.cost);
    }

    /// Sets every cell farther than `distance` from `p` back to free (move_base's clearing
    /// recoveries), returning whether any cell changed.
    pub fn clear_beyond(&mut self, p: DVec2, distance: f64) -> bool {
        let mut changed = false;
        for y in 0..self.height {
            for x in 0..self.width {
                if self.center(x, y).distance(p) > distance {
                    let slot = &mut self.cost[y * self.width + x];
                    changed |= *slot != 0;
                    *slot = 0;
                }
            }
        }
        changed
    }
}

/// The cell of a grid of `size` cells of `resolution` from `origin` that contains `p`, if any.
pub(crate) fn cell_of(
    origin: DVec2,
    resolution: f64,
    size: (usize, usize),
    p: DVec2,
) -> Option<(usize, usize)> {
    // Truncated where not negative: the floor, without its library call.
    let c = (p - origin) / resolution;
    (c.x >= 0.0 && c.y >= 0.0 && (c.x as usize) < size.0 && (c.y as usize) < size.1)
        .then_some((c.x as usize, c.y as usize))
}

/// The centre of cell `(x, y)` of a grid of cells of `resolution` from `origin`.
pub(crate) fn cell_center(origin: DVec2, resolution: f64, x: usize, y: usize) -> DVec2 {
    origin + (DVec2::new(x as f64, y as f64) + 0.5) * resolution
}

/// The footprint `costmap_2d` checks: the robot's polygon (a disc becomes a 16-gon, as
/// `makeFootprintFromRadius` makes it), each vertex moved out by `padding` along x and y.
#[derive(Debug, Clone, PartialEq)]
pub struct Footprint {
    /// The padded polygon in the robot frame (x forward).
    pub points: Vec<DVec2>,
    /// Its inscribed radius: the least distance from the centre to an edge (m).
    pub inscribed: f64,
    /// Its circumscribed radius (m).
    pub circumscribed: f64,
}

impl Footprint {
    /// The padded footprint of a polygon robot, or of a disc of `radius` without one.
    pub fn new(polygon: Option<&[DVec2]>, radius: f64, padding: f64) -> Footprint {
        let raw: Vec<DVec2> = match polygon {
            Some(p) if p.len() >= 3 => p.to_vec(),
            _ => (0..16)
                .map(|i| DVec2::from_angle(i as f64 * std::f64::consts::TAU / 16.0) * radius)
                .collect(),
        };
        let sign = |v: f64| {
            if v > 0.0 {
                1.0
            } else if v < 0.0 {
                -1.0
            } else {
                0.0
            }
        };
        let points: Vec<DVec2> = raw
            .iter()
            .map(|p| DVec2::new(p.x + sign(p.x) * padding, p.y + sign(p.y) * padding))
            .collect();
        let n = points.len();
        let inscribed = (0..n)
            .map(|i| point_segment_distance(DVec2::ZERO, points[i], points[(i + 1) % n]))
            .fold(f64::INFINITY, f64::min);
        let circumscribed = points.iter().map(|p| p.length()).fold(0.0, f64::max);
        Footprint {
            points,
            inscribed,
            circumscribed,
        }
    }

    /// The polygon at position `x`, heading `theta`, into `out`.
    pub fn place(&self, x: DVec2, theta: f64, out: &mut Vec<DVec2>) {
        let rot = DVec2::from_angle(theta);
        out.clear();
        out.extend(self.points.iter().map(|p| x + rot.rotate(*p)));
    }
}

fn point_segment_distance(p: DVec2, a: DVec2, b: DVec2) -> f64 {
    let ab = b - a;
    let t = if ab.length_squared() > 0.0 {
        ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
    } else {
        0.0
    };
    p.distance(a + ab * t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::Shape;

    fn inflation() -> Inflation {
        Inflation {
            inscribed: 0.265,
            radius: 0.30,
            scaling: 10.0,
        }
    }

    #[test]
    fn the_jackal_pads_to_0_62_by_0_53() {
        let jackal = [
            DVec2::new(-0.21, -0.165),
            DVec2::new(-0.21, 0.165),
            DVec2::new(0.21, 0.165),
            DVec2::new(0.21, -0.165),
        ];
        let f = Footprint::new(Some(&jackal), 0.267, 0.1);
        assert!((f.inscribed - 0.265).abs() < 1e-12, "{}", f.inscribed);
        assert!((f.circumscribed - 0.31f64.hypot(0.265)).abs() < 1e-12);
    }

    #[test]
    fn inflation_is_lethal_inscribed_then_decays() {
        let i = inflation();
        assert_eq!(i.cost(0.0, 0.05), LETHAL);
        assert_eq!(i.cost(0.2, 0.05), INSCRIBED);
        let c = i.cost(0.28, 0.05);
        assert!(c < INSCRIBED && c > 150, "{c}");
        assert_eq!(i.cost(0.31, 0.05), 0);
    }

    #[test]
    fn a_footprint_edge_over_a_post_is_illegal_and_beside_it_costs() {
        let bounds = Bounds {
            min: DVec2::new(-2.0, -2.0),
            max: DVec2::new(2.0, 2.0),
        };
        let mut map = Costmap::new(&bounds, 0.05);
        let post = Geom::new(&Shape::Circle {
            center: DVec2::new(0.5, 0.0),
            radius: 0.075,
        })
        .expect("geom");
        map.stamp(&post, &inflation());
        let f = Footprint::new(None, 0.2, 0.0);
        let mut poly = Vec::new();
        f.place(DVec2::new(0.3, 0.0), 0.0, &mut poly);
        assert_eq!(map.footprint_cost(&poly), None, "the edge crosses the post");
        // The edge's cell 0.25 m from the post's surface: inscribed (0.265 m), not lethal.
        f.place(DVec2::new(-0.03, 0.0), 0.0, &mut poly);
        let c = map.footprint_cost(&poly).expect("clear of it");
        assert_eq!(c, INSCRIBED, "but in its inflation");
        f.place(DVec2::new(-1.0, 0.0), 0.0, &mut poly);
        assert_eq!(map.footprint_cost(&poly), Some(0));
        f.place(DVec2::new(-1.9, 0.0), 0.0, &mut poly);
        assert_eq!(map.footprint_cost(&poly), None, "off the map");
    }
}
