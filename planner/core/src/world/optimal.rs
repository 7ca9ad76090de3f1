//! The true shortest path of a disc robot among convex obstacles: the physical limit every
//! planner's trajectory is held to (`optimal_length` of the reports).
//!
//! Inflating each obstacle by the robot's radius `r` turns the problem into the shortest path
//! of a point around convex shapes with rounded corners: every vertex of a polygon becomes a
//! circle of radius `r`, every circle of radius `R` a circle of radius `R + r`. A shortest
//! path is made of straight segments tangent to two of these circles (or ending at the start
//! or goal) and arcs along them; this module builds that tangent visibility graph (every
//! bitangent that keeps the disc clear of every obstacle and inside the walls, and the arcs
//! between consecutive tangent points of one circle, traversed in the direction the segments
//! arrive and leave) and runs Dijkstra on it. Segments are checked exactly (parry capsule
//! distances); arcs are checked at points every 0.02 rad, so a path may graze an obstacle by
//! at most `r (1 - cos 0.01)` (5e-6 m for r = 0.5) between two checked points.

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::f64::consts::TAU;

use glam::DVec2;

use crate::world::{Aabb, Bounds, Geom, GridIndex, Shape};

/// Clearance tolerance of the checks (m): a segment tangent to an inflated obstacle touches it.
const TOLERANCE: f64 = 1e-7;
/// Angular step of the arc checks (rad).
const ARC_STEP: f64 = 0.02;

/// A shortest path: its length and its points (tangent points and arc samples).
#[derive(Debug, Clone, PartialEq)]
pub struct OptimalPath {
    pub length: f64,
    pub points: Vec<DVec2>,
}

#[derive(Debug, Clone, Copy)]
struct Node {
    circle: usize,
    pos: DVec2,
    angle: f64,
    /// +1 travelling counter-clockwise around the circle, -1 clockwise, 0 the start or goal.
    sigma: i8,
}

struct Obstacles {
    geoms: Vec<Geom>,
    index: GridIndex,
    bounds: Bounds,
    r: f64,
}

impl Obstacles {
    fn point_free(&self, p: DVec2) -> bool {
        let inner_lo = self.bounds.min + self.r - TOLERANCE;
        let inner_hi = self.bounds.max - self.r + TOLERANCE;
        if p.x < inner_lo.x || p.y < inner_lo.y || p.x > inner_hi.x || p.y > inner_hi.y {
            return false;
        }
        let mut free = true;
        let q = Aabb { min: p, max: p }.inflated(self.r);
        self.index.for_each_overlapping(&q, |i| {
            if free && self.geoms[i].separation(p).distance < self.r - TOLERANCE {
                free = false;
            }
        });
        free
    }

    fn segment_free(&self, a: DVec2, b: DVec2) -> bool {
        // The shrunk world is convex: a segment between free points stays inside it.
        let q = Aabb::around(&[a, b]).inflated(self.r);
        let mut free = true;
        self.index.for_each_overlapping(&q, |i| {
            if free && !self.geoms[i].sweep_clear(a, b, self.r - TOLERANCE, 0.0) {
                free = false;
            }
        });
        free
    }
}

/// The shortest path of a disc of radius `radius` from `start` to `goal` inside `bounds`
/// around `obstacles` (convex), or `None` when the goal cannot be reached.
pub fn shortest_path(
    bounds: &Bounds,
    obstacles: &[Shape],
    radius: f64,
    start: DVec2,
    goal: DVec2,
) -> Option<OptimalPath> {
    let geoms: Vec<Geom> = obstacles.iter().filter_map(Geom::new).collect();
    // Cells of a few obstacle sizes: a segment check then looks at the obstacles near the
    // segment, not at a whole dense field (BARN's 0.15 m cylinders).
    let mut sizes: Vec<f64> = geoms
        .iter()
        .map(|g| g.aabb().half_extents().max_element())
        .collect();
    sizes.sort_by(f64::total_cmp);
    let typical = sizes.get(sizes.len() / 2).copied().unwrap_or(1.0);
    let cell = (8.0 * (typical + radius)).clamp(0.5, 2.0);
    let index = GridIndex::new(geoms.iter().map(Geom::aabb).collect(), cell);
    let obs = Obstacles {
        geoms,
        index,
        bounds: *bounds,
        r: radius,
    };
    if !obs.point_free(start) || !obs.point_free(goal) {
        return None;
    }
    if obs.segment_free(start, goal) {
        return Some(OptimalPath {
            length: (goal - start).length(),
            points: vec![start, goal],
        });
    }
    // Circles: 0 the start, 1 the goal (radius 0), then every rounded corner.
    let mut circles: Vec<(DVec2, f64)> = vec![(start, 0.0), (goal, 0.0)];
    for s in obstacles {
        match s {
            Shape::Circle { center, radius: rr } => circles.push((*center, rr + radius)),
            _ => circles.extend(s.outline(0).into_iter().map(|v| (v, radius))),
        }
    }
    // Corners shared by touching obstacles are one circle.
    let mut seen = std::collections::HashSet::new();
    circles.retain(|(c, rr)| {
        seen.insert((
            (c.x * 1e9).round() as i64,
            (c.y * 1e9).round() as i64,
            (rr * 1e9).round() as i64,
        ))
    });
    // Corners that no free tangent point can touch (buried inside other obstacles) are
    // dropped early: at least one point on the circle must be free.
    let circles: Vec<(DVec2, f64)> = circles
        .into_iter()
        .enumerate()
        .filter(|(i, (c, rr))| {
            *i < 2
                || (0..16)
                    .any(|k| obs.point_free(*c + *rr * DVec2::from_angle(k as f64 * TAU / 16.0)))
        })
        .map(|(_, c)| c)
        .collect();

    let mut nodes: Vec<Node> = vec![
        Node {
            circle: 0,
            pos: start,
            angle: 0.0,
            sigma: 0,
        },
        Node {
            circle: 1,
            pos: goal,
            angle: 0.0,
            sigma: 0,
        },
    ];
    let mut edges: Vec<Vec<(usize, f64)>> = vec![Vec::new(), Vec::new()];
    let add_node = |circle: usize,
                    pos: DVec2,
                    sigma: i8,
                    nodes: &mut Vec<Node>,
                    edges: &mut Vec<Vec<(usize, f64)>>| {
        if circle < 2 {
            return circle;
        }
        let c = circles[circle].0;
        nodes.push(Node {
            circle,
            pos,
            angle: (pos - c).to_angle().rem_euclid(TAU),
            sigma,
        });
        edges.push(Vec::new());
        nodes.len() - 1
    };
    let sign = |v: f64| if v > 0.0 { 1i8 } else { -1i8 };
    for i in 0..circles.len() {
        for j in i + 1..circles.len() {
            let (c1, r1) = circles[i];
            let (c2, r2) = circles[j];
            for (t1, t2) in bitangents(c1, r1, c2, r2) {
                let d = t2 - t1;
                let len = d.length();
                if len < 1e-12
                    || !obs.point_free(t1)
                    || !obs.point_free(t2)
                    || !obs.segment_free(t1, t2)
                {
                    continue;
                }
                let s1 = sign((t1 - c1).perp_dot(d));
                let s2 = sign((t2 - c2).perp_dot(d));
                // Forward t1 -> t2, and backward with both orientations reversed.
                let a = add_node(i, t1, s1, &mut nodes, &mut edges);
                let b = add_node(j, t2, s2, &mut nodes, &mut edges);
                edges[a].push((b, len));
                let b2 = add_node(j, t2, -s2, &mut nodes, &mut edges);
                let a2 = add_node(i, t1, -s1, &mut nodes, &mut edges);
                edges[b2].push((a2, len));
            }
        }
    }
    // Arcs between consecutive tangent points of a circle, in each direction of travel.
    let mut by_circle: Vec<Vec<usize>> = vec![Vec::new(); circles.len()];
    for (k, n) in nodes.iter().enumerate().skip(2) {
        by_circle[n.circle].push(k);
    }
    for (ci, members) in by_circle.iter().enumerate() {
        let (c, rr) = circles[ci];
        for sigma in [1i8, -1] {
            let mut ring: Vec<usize> = members
                .iter()
                .copied()
                .filter(|&k| nodes[k].sigma == sigma)
                .collect();
            if ring.len() < 2 {
                continue;
            }
            ring.sort_by(|a, b| nodes[*a].angle.total_cmp(&nodes[*b].angle));
            if sigma < 0 {
                ring.reverse();
            }
            for w in 0..ring.len() {
                let (a, b) = (ring[w], ring[(w + 1) % ring.len()]);
                let delta = (f64::from(sigma) * (nodes[b].angle - nodes[a].angle)).rem_euclid(TAU);
                let steps = (delta / ARC_STEP).ceil() as usize;
                let free = (1..steps).all(|s| {
                    let ang = nodes[a].angle + f64::from(sigma) * delta * s as f64 / steps as f64;
                    obs.point_free(c + rr * DVec2::from_angle(ang))
                });
                if free {
                    edges[a].push((b, rr * delta));
                }
            }
        }
    }
    // Dijkstra from the start (node 0) to the goal (node 1).
    let mut dist = vec![f64::INFINITY; nodes.len()];
    let mut prev = vec![usize::MAX; nodes.len()];
    let mut heap = BinaryHeap::new();
    dist[0] = 0.0;
    heap.push((Reverse(0u64), 0usize));
    while let Some((Reverse(db), u)) = heap.pop() {
        let du = f64::from_bits(db);
        if du > dist[u] {
            continue;
        }
        if u == 1 {
            break;
        }
        for &(v, w) in &edges[u] {
            let nd = du + w;
            if nd < dist[v] {
                dist[v] = nd;
                prev[v] = u;
                heap.push((Reverse(nd.to_bits()), v));
            }
        }
    }
    if !dist[1].is_finite() {
        return None;
    }
    let mut points = vec![goal];
    let mut k = 1;
    while prev[k] != usize::MAX {
        let (a, b) = (prev[k], k);
        // An arc from a to b: add its samples (in reverse, as the path is built backwards).
        if nodes[a].circle == nodes[b].circle && a >= 2 {
            let (c, rr) = circles[nodes[a].circle];
            let sigma = f64::from(nodes[a].sigma);
            let delta = (sigma * (nodes[b].angle - nodes[a].angle)).rem_euclid(TAU);
            let steps = (delta / ARC_STEP).ceil() as usize;
            for s in (1..steps).rev() {
                let ang = nodes[a].angle + sigma * delta * s as f64 / steps as f64;
                points.push(c + rr * DVec2::from_angle(ang));
            }
        }
        points.push(nodes[a].pos);
        k = a;
    }
    points.reverse();
    Some(OptimalPath {
        length: dist[1],
        points,
    })
}

/// The (up to four) segments tangent to both circles, as (point on the first, point on the
/// second). A circle of radius 0 is a point.
fn bitangents(c1: DVec2, r1: f64, c2: DVec2, r2: f64) -> Vec<(DVec2, DVec2)> {
    let d = c2 - c1;
    let l = d.length();
    let mut out = Vec::with_capacity(4);
    if l < 1e-12 {
        return out;
    }
    let u = d / l;
    let perp = u.perp();
    if r1 == 0.0 && r2 == 0.0 {
        out.push((c1, c2));
        return out;
    }
    // Lines n.p = e with n.c1 - e = rho1 and n.c2 - e = rho2 (signed distances); fixing the
    // sign of the first radius counts each line once (n and -n are the same line).
    let combos: &[(f64, f64)] = match (r1 > 0.0, r2 > 0.0) {
        (true, true) => &[(1.0, 1.0), (1.0, -1.0)],
        (true, false) => &[(1.0, 0.0)],
        _ => &[(0.0, 1.0)],
    };
    for &(s1, s2) in combos {
        let (rho1, rho2) = (s1 * r1, s2 * r2);
        let k = (rho2 - rho1) / l;
        if k.abs() > 1.0 {
            continue;
        }
        let h = (1.0 - k * k).max(0.0).sqrt();
        let roots: &[f64] = if h < 1e-12 { &[1.0] } else { &[1.0, -1.0] };
        for &sh in roots {
            let n = k * u + sh * h * perp;
            out.push((c1 - rho1 * n, c2 - rho2 * n));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn world() -> Bounds {
        Bounds {
            min: DVec2::new(-10.0, -10.0),
            max: DVec2::new(10.0, 10.0),
        }
    }

    #[test]
    fn straight_when_nothing_is_in_the_way() {
        let p = shortest_path(
            &world(),
            &[],
            0.3,
            DVec2::new(-5.0, 1.0),
            DVec2::new(4.0, -2.0),
        )
        .expect("path");
        assert!((p.length - (9.0f64 * 9.0 + 9.0).sqrt()).abs() < 1e-12);
    }

    #[test]
    fn around_a_disc_matches_the_closed_form() {
        // Start and goal at distance d on either side of a disc: two tangents and an arc.
        let (big_r, r, d) = (1.5, 0.25, 5.0);
        let disc = Shape::Circle {
            center: DVec2::ZERO,
            radius: big_r,
        };
        let p = shortest_path(
            &world(),
            &[disc],
            r,
            DVec2::new(-d, 0.0),
            DVec2::new(d, 0.0),
        )
        .expect("path");
        let rho: f64 = big_r + r;
        let expected = 2.0 * (d * d - rho * rho).sqrt()
            + rho * (std::f64::consts::PI - 2.0 * (rho / d).acos());
        assert!(
            (p.length - expected).abs() < 1e-9,
            "{} vs {expected}",
            p.length
        );
    }

    #[test]
    fn around_a_square_matches_the_closed_form() {
        let square = Shape::Rect {
            center: DVec2::ZERO,
            half_extents: DVec2::ONE,
            angle: 0.0,
        };
        let r = 0.3;
        let s = DVec2::new(-5.0, 0.0);
        let p = shortest_path(&world(), &[square], r, s, DVec2::new(5.0, 0.0)).expect("path");
        // Tangent from s to the corner circle at (-1, 1), the arc onto the top edge's
        // offset, the edge (2 m), and the same on the other side.
        let c = DVec2::new(-1.0, 1.0);
        let dist = (c - s).length();
        let tangent = (dist * dist - r * r).sqrt();
        let phi = (c - s).to_angle() + (r / dist).asin();
        let expected = 2.0 * (tangent + r * phi) + 2.0;
        assert!(
            (p.length - expected).abs() < 1e-9,
            "{} vs {expected}",
            p.length
        );
        // The path keeps the disc clear of the square (to the arc check's tolerance).
        let g = Geom::new(&Shape::Rect {
            center: DVec2::ZERO,
            half_extents: DVec2::ONE,
            angle: 0.0,
        })
        .expect("square");
        for q in &p.points {
            assert!(g.separation(*q).distance >= r - 1e-6, "{q}");
        }
    }

    #[test]
    fn a_wall_across_the_world_has_no_path() {
        let wall = Shape::Rect {
            center: DVec2::ZERO,
            half_extents: DVec2::new(0.5, 10.0),
            angle: 0.0,
        };
        assert_eq!(
            shortest_path(
                &world(),
                &[wall],
                0.2,
                DVec2::new(-5.0, 0.0),
                DVec2::new(5.0, 0.0)
            ),
            None
        );
    }
}
