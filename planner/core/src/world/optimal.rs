//! The true shortest path of a disc robot among convex obstacles: the physical limit every
//! planner's trajectory is held to (`optimal_length` of the reports).
//!
//! Inflating each obstacle by the robot's radius `r` turns the problem into the shortest path
//! of a point around convex shapes with rounded corners: every vertex of a polygon becomes a
//! circle of radius `r`, every circle of radius `R` a circle of radius `R + r`. A shortest
//! path is made of straight segments tangent to two of these circles (or ending at the start
//! or goal) and arcs along them. This module searches that tangent visibility graph (the
//! bitangents that keep the disc clear of every obstacle and inside the walls, joined by arcs
//! of one circle traversed in the direction the segments arrive and leave) with A\*, building
//! it lazily: only nodes that can lie on a path no longer than the optimum are expanded, the
//! tangents leaving a circle are computed once per direction of travel and sorted by where they
//! leave it (a node queues only those within its free turn), and a tangent is checked for
//! collision only when its entry is taken from the queue. The full
//! graph (every bitangent checked, then Dijkstra; kept in the tests as the reference) cost
//! 37-68 ms on a BARN world of about 300 cylinders; the lazy search takes about 1 ms.
//! Segments are checked exactly (closed forms for circles, parry capsule distances
//! otherwise); arcs are checked at points every 0.02 rad, so a path may graze an obstacle by
//! at most `r (1 - cos 0.01)` (5e-6 m for r = 0.5) between two checked points.

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use rustc_hash::{FxHashMap, FxHashSet};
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
    /// Its length (m).
    pub length: f64,
    /// Its points: tangent points and arc samples.
    pub points: Vec<DVec2>,
}

struct Obstacles {
    geoms: Vec<Geom>,
    index: GridIndex,
    bounds: Bounds,
    r: f64,
}

impl Obstacles {
    fn new(bounds: &Bounds, obstacles: &[Shape], radius: f64) -> Obstacles {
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
        Obstacles {
            geoms,
            index,
            bounds: *bounds,
            r: radius,
        }
    }

    fn point_free(&self, p: DVec2) -> bool {
        let inner_lo = self.bounds.min + self.r - TOLERANCE;
        let inner_hi = self.bounds.max - self.r + TOLERANCE;
        if p.x < inner_lo.x || p.y < inner_lo.y || p.x > inner_hi.x || p.y > inner_hi.y {
            return false;
        }
        let q = Aabb { min: p, max: p }.inflated(self.r);
        let r = (self.r - TOLERANCE).max(0.0);
        self.index
            .all_overlapping(&q, |i| self.geoms[i].point_clear(p, r))
    }

    fn segment_free(&self, a: DVec2, b: DVec2) -> bool {
        // The shrunk world is convex: a segment between free points stays inside it. Checked
        // in pieces of about one index cell from `a` on, so that a blocked segment (most of
        // them, in a dense field) stops near its first obstacle instead of testing every
        // obstacle in its bounding box.
        let pieces = ((b - a).length() / self.index.cell()).ceil().max(1.0) as usize;
        let r = self.r - TOLERANCE;
        (0..pieces).all(|k| {
            let (p, q) = (
                a.lerp(b, k as f64 / pieces as f64),
                a.lerp(b, (k + 1) as f64 / pieces as f64),
            );
            let query = Aabb::around(&[p, q]).inflated(self.r);
            self.index
                .all_overlapping(&query, |i| self.geoms[i].sweep_clear(a, b, r, 0.0))
        })
    }
}

/// The circles of the problem: 0 the start, 1 the goal (radius 0), then every rounded corner
/// that some free point touches (corners buried inside other obstacles are dropped).
fn corner_circles(
    obs: &Obstacles,
    obstacles: &[Shape],
    start: DVec2,
    goal: DVec2,
) -> Vec<(DVec2, f64)> {
    let radius = obs.r;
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
    // At least one point on the circle must be free.
    circles
        .into_iter()
        .enumerate()
        .filter(|(i, (c, rr))| {
            *i < 2
                || (0..16)
                    .any(|k| obs.point_free(*c + *rr * DVec2::from_angle(k as f64 * TAU / 16.0)))
        })
        .map(|(_, c)| c)
        .collect()
}

/// The shortest path of a disc of radius `radius` from `start` to `goal` inside `bounds`
/// around `obstacles` (convex), or `None` when the goal cannot be reached.
///
/// A\* on the tangent visibility graph, built lazily: a node is the point where a tangent
/// segment arrives on a circle (with the direction of travel around it); expanding it
/// prices every tangent that leaves its circle in that direction (the arc to the departure
/// point plus the segment), and a tangent is checked for collision only when its entry is
/// taken from the queue (each segment once). The heuristic, the straight distance to the
/// goal, is consistent, so the first valid entry of a node has its shortest distance and
/// the result is the graph's exact optimum; only the part of the graph that can lie on a
/// path shorter than the optimum is ever checked.
pub fn shortest_path(
    bounds: &Bounds,
    obstacles: &[Shape],
    radius: f64,
    start: DVec2,
    goal: DVec2,
) -> Option<OptimalPath> {
    let obs = Obstacles::new(bounds, obstacles, radius);
    if !obs.point_free(start) || !obs.point_free(goal) {
        return None;
    }
    if obs.segment_free(start, goal) {
        return Some(OptimalPath {
            length: (goal - start).length(),
            points: vec![start, goal],
        });
    }
    let circles = corner_circles(&obs, obstacles, start, goal);
    TangentSearch {
        obs: &obs,
        circles: &circles,
        goal,
        nodes: Vec::new(),
        closed: FxHashSet::default(),
        segments: FxHashMap::default(),
        queue: BinaryHeap::new(),
        departures: FxHashMap::default(),
        expanded: FxHashMap::default(),
    }
    .run(start)
}

/// A node of the lazy tangent graph: where a tangent arrives on a circle.
#[derive(Debug, Clone, Copy)]
struct Arrival {
    circle: u32,
    pos: DVec2,
    angle: f64,
    /// +1 travelling counter-clockwise around the circle, -1 clockwise, 0 the start or goal.
    sigma: i8,
    /// Length of the shortest path to here.
    g: f64,
    /// The node this one was reached from (`u32::MAX` for the start) and the point where
    /// the tangent left that node's circle.
    parent: u32,
    depart: DVec2,
}

/// One tangent leaving a node's circle: the other circle, which of the pair's tangents,
/// where it leaves and arrives, and the direction of travel at its far end.
#[derive(Debug, Clone, Copy)]
struct Tangent {
    key: u64,
    segment: u64,
    depart: DVec2,
    arrive: DVec2,
    sigma: i8,
}

/// The queue of the lazy search: (f, the node a tangent leaves, the circle it goes to, which
/// tangent of the pair).
type Queue = BinaryHeap<(Reverse<u64>, u32, u32, u8)>;

struct TangentSearch<'a> {
    obs: &'a Obstacles,
    circles: &'a [(DVec2, f64)],
    goal: DVec2,
    nodes: Vec<Arrival>,
    /// Directed tangents whose arrival is settled.
    closed: FxHashSet<u64>,
    /// Segments checked so far: whether each is free.
    segments: FxHashMap<u64, bool>,
    queue: Queue,
    /// Per circle and direction of travel, the tangents leaving it, by departure angle.
    departures: FxHashMap<(u32, i8), Vec<Departure>>,
    /// Per circle and direction of travel, how many nodes were expanded.
    expanded: FxHashMap<(u32, i8), u32>,
}

/// A tangent leaving a circle, with the angle of its departure point.
#[derive(Debug, Clone, Copy)]
struct Departure {
    angle: f64,
    to: u32,
    line: u8,
    tangent: Tangent,
}

impl TangentSearch<'_> {
    fn run(mut self, start: DVec2) -> Option<OptimalPath> {
        self.nodes.push(Arrival {
            circle: 0,
            pos: start,
            angle: 0.0,
            sigma: 0,
            g: 0.0,
            parent: u32::MAX,
            depart: start,
        });
        self.expand(0);
        while let Some((_, from, to, line)) = self.queue.pop() {
            let u = self.nodes[from as usize];
            let Some(t) = self.tangents(&u, to)[line as usize] else {
                continue;
            };
            if self.closed.contains(&t.key) {
                continue;
            }
            // The arc to the departure was checked when the entry was queued.
            let arc = arc_length(&u, self.circles[u.circle as usize], t.depart);
            if !self.segment_free(&t) {
                continue;
            }
            self.closed.insert(t.key);
            let (c, _) = self.circles[to as usize];
            self.nodes.push(Arrival {
                circle: to,
                pos: t.arrive,
                angle: (t.arrive - c).to_angle().rem_euclid(TAU),
                sigma: t.sigma,
                g: u.g + arc + (t.arrive - t.depart).length(),
                parent: from,
                depart: t.depart,
            });
            let k = self.nodes.len() - 1;
            if to == 1 {
                return Some(self.path(k));
            }
            self.expand(k);
        }
        None
    }

    /// Queues every tangent that leaves node `k`'s circle in its direction of travel within
    /// its free turn.
    fn expand(&mut self, k: usize) {
        let u = self.nodes[k];
        let (c, rr) = self.circles[u.circle as usize];
        let free_turn = self.free_turn(&u);
        // The first node on a circle prices the tangents to every other circle directly; a
        // second one (a search that comes back to the circle: long detours) sorts them once
        // for every later node.
        let seen = self.expanded.entry((u.circle, u.sigma)).or_insert(0);
        *seen += 1;
        if *seen == 1 {
            self.expand_directly(k, c, rr, free_turn);
            return;
        }
        self.build_departures(u.circle, u.sigma);
        let deps = &self.departures[&(u.circle, u.sigma)];
        // The departures within the free turn, by angle: one or two ranges of the sorted list
        // (a hair before the arrival too: rounding may put a departure at the arrival point
        // just behind it).
        let (lo, hi) = if u.sigma >= 0 {
            (u.angle - 1e-9, u.angle + free_turn.min(TAU) + 1e-9)
        } else {
            (u.angle - free_turn.min(TAU) - 1e-9, u.angle + 1e-9)
        };
        let mut ranges = [(0.0, 0.0); 3];
        let count = if u.sigma == 0 || hi - lo >= TAU {
            ranges[0] = (f64::NEG_INFINITY, f64::INFINITY);
            1
        } else if lo < 0.0 {
            ranges[0] = (lo + TAU, TAU);
            ranges[1] = (0.0, hi);
            2
        } else if hi > TAU {
            ranges[0] = (lo, TAU);
            ranges[1] = (0.0, hi - TAU);
            2
        } else {
            ranges[0] = (lo, hi);
            1
        };
        let leaving = Leaving {
            node: k as u32,
            at: u,
            circle: (c, rr),
            free_turn,
        };
        for &(from, until) in &ranges[..count] {
            let first = deps.partition_point(|d| d.angle < from);
            for d in deps[first..].iter().take_while(|d| d.angle <= until) {
                offer(
                    &self.closed,
                    &mut self.queue,
                    self.goal,
                    &leaving,
                    d.to,
                    d.line,
                    &d.tangent,
                );
            }
        }
    }

    /// Queues the tangents from node `k` (on circle `(c, rr)`) to every other circle that
    /// leave within its free turn, computing each.
    fn expand_directly(&mut self, k: usize, c: DVec2, rr: f64, free_turn: f64) {
        let u = self.nodes[k];
        // A free turn shorter than half a circle is a sector: a departure outside it is
        // dropped by two cross products, before the angle is computed.
        let sigma = f64::from(u.sigma);
        let sector = (u.sigma != 0 && free_turn < std::f64::consts::PI).then(|| {
            (
                DVec2::from_angle(u.angle),
                DVec2::from_angle(u.angle + sigma * free_turn),
            )
        });
        let slack = 1e-9 * rr * rr;
        let leaving = Leaving {
            node: k as u32,
            at: u,
            circle: (c, rr),
            free_turn,
        };
        for to in 1..self.circles.len() as u32 {
            if to == u.circle {
                continue;
            }
            for (line, t) in self.tangents(&u, to).into_iter().enumerate() {
                let Some(t) = t else {
                    continue;
                };
                if let Some((from, until)) = sector {
                    let d = t.depart - c;
                    if sigma * (rr * from).perp_dot(d) < -slack
                        || sigma * d.perp_dot(rr * until) < -slack
                    {
                        continue;
                    }
                }
                offer(
                    &self.closed,
                    &mut self.queue,
                    self.goal,
                    &leaving,
                    to,
                    line as u8,
                    &t,
                );
            }
        }
    }

    /// Builds (once) the tangents leaving `circle` turning `sigma`, sorted by the angle of
    /// their departure point: they do not depend on where a node arrived on the circle.
    fn build_departures(&mut self, circle: u32, sigma: i8) {
        if self.departures.contains_key(&(circle, sigma)) {
            return;
        }
        let (c, _) = self.circles[circle as usize];
        let probe = Arrival {
            circle,
            pos: c,
            angle: 0.0,
            sigma,
            g: 0.0,
            parent: u32::MAX,
            depart: c,
        };
        let mut list = Vec::new();
        for to in 1..self.circles.len() as u32 {
            if to == circle {
                continue;
            }
            for (line, t) in self.tangents(&probe, to).into_iter().enumerate() {
                if let Some(tangent) = t {
                    list.push(Departure {
                        angle: (tangent.depart - c).to_angle().rem_euclid(TAU),
                        to,
                        line: line as u8,
                        tangent,
                    });
                }
            }
        }
        list.sort_by(|a, b| a.angle.total_cmp(&b.angle));
        self.departures.insert((circle, sigma), list);
    }

    /// The tangents of the pair (node `u`'s circle, `to`) travelled from `u`'s circle that
    /// leave in `u`'s direction of travel (any direction from the start), by their index
    /// among the pair's tangents.
    fn tangents(&self, u: &Arrival, to: u32) -> [Option<Tangent>; 4] {
        let mut out = [None; 4];
        let from = u.circle;
        let (a, b) = (from.min(to), from.max(to));
        let (ca, ra) = self.circles[a as usize];
        let (cb, rb) = self.circles[b as usize];
        let (lines, count) = bitangents(ca, ra, cb, rb);
        let n = self.circles.len() as u64;
        let forward = from == a;
        for (line, &(ta, tb)) in lines[..count].iter().enumerate() {
            let d = tb - ta;
            if d.length_squared() < 1e-24 {
                continue;
            }
            let sa = sign((ta - ca).perp_dot(d));
            let sb = sign((tb - cb).perp_dot(d));
            // Forward a -> b leaves a turning sa and arrives on b turning sb; backward, both
            // orientations are reversed.
            let (depart, arrive, leave_sigma, sigma) = if forward {
                (ta, tb, sa, sb)
            } else {
                (tb, ta, -sb, -sa)
            };
            if u.sigma != 0 && leave_sigma != u.sigma {
                continue;
            }
            let segment = ((u64::from(a) * n + u64::from(b)) << 2) | line as u64;
            out[line] = Some(Tangent {
                key: (segment << 1) | u64::from(!forward),
                segment,
                depart,
                arrive,
                sigma,
            });
        }
        out
    }

    /// How far (rad) node `u` can travel around its circle from where it arrived: up to the
    /// first blocked point of the checks every `ARC_STEP` (the whole turn from the start).
    fn free_turn(&self, u: &Arrival) -> f64 {
        let (c, rr) = self.circles[u.circle as usize];
        if u.sigma == 0 || rr <= 0.0 {
            return TAU;
        }
        let sigma = f64::from(u.sigma);
        let mut turn = ARC_STEP;
        while turn < TAU {
            if !self
                .obs
                .point_free(c + rr * DVec2::from_angle(u.angle + sigma * turn))
            {
                return turn;
            }
            turn += ARC_STEP;
        }
        TAU
    }

    fn segment_free(&mut self, t: &Tangent) -> bool {
        if let Some(&free) = self.segments.get(&t.segment) {
            return free;
        }
        let free = self.obs.point_free(t.depart)
            && self.obs.point_free(t.arrive)
            && self.obs.segment_free(t.depart, t.arrive);
        self.segments.insert(t.segment, free);
        free
    }

    /// The points from the start to node `k`: tangent points and arc samples.
    fn path(&self, k: usize) -> OptimalPath {
        let mut chain = vec![k];
        while self.nodes[*chain.last().unwrap_or(&0)].parent != u32::MAX {
            chain.push(self.nodes[*chain.last().unwrap_or(&0)].parent as usize);
        }
        chain.reverse();
        let mut points = vec![self.nodes[chain[0]].pos];
        for w in chain.windows(2) {
            let (u, v) = (&self.nodes[w[0]], &self.nodes[w[1]]);
            if u.sigma != 0 {
                let (c, rr) = self.circles[u.circle as usize];
                let delta = arc_length(u, (c, rr), v.depart) / rr;
                let steps = (delta / ARC_STEP).ceil() as usize;
                let sigma = f64::from(u.sigma);
                for s in 1..steps {
                    let ang = u.angle + sigma * delta * s as f64 / steps as f64;
                    points.push(c + rr * DVec2::from_angle(ang));
                }
                points.push(v.depart);
            }
            points.push(v.pos);
        }
        points.dedup_by(|a, b| (*a - *b).length_squared() < 1e-24);
        OptimalPath {
            length: self.nodes[k].g,
            points,
        }
    }
}

/// A node being expanded: its index, itself, its circle and its free turn.
struct Leaving {
    node: u32,
    at: Arrival,
    circle: (DVec2, f64),
    free_turn: f64,
}

/// Queues tangent `t` (of the pair to circle `to`, index `line`) from the node being expanded,
/// unless its arrival is settled or it leaves beyond the node's free turn.
fn offer(
    closed: &FxHashSet<u64>,
    queue: &mut Queue,
    goal: DVec2,
    from: &Leaving,
    to: u32,
    line: u8,
    t: &Tangent,
) {
    if closed.contains(&t.key) {
        return;
    }
    let arc = arc_length(&from.at, from.circle, t.depart);
    if from.at.sigma != 0 && arc > from.circle.1 * from.free_turn {
        return;
    }
    let f = from.at.g + arc + (t.arrive - t.depart).length() + (goal - t.arrive).length();
    queue.push((Reverse(f.to_bits()), from.node, to, line));
}

fn sign(v: f64) -> i8 {
    if v > 0.0 { 1 } else { -1 }
}

/// Length of the arc from `u`'s arrival to `depart` on its circle `(c, rr)` in its direction
/// of travel (0 from the start, or where the tangent leaves where it arrived).
fn arc_length(u: &Arrival, (c, rr): (DVec2, f64), depart: DVec2) -> f64 {
    if u.sigma == 0 || rr <= 0.0 {
        return 0.0;
    }
    let angle = (depart - c).to_angle().rem_euclid(TAU);
    let mut delta = (f64::from(u.sigma) * (angle - u.angle)).rem_euclid(TAU);
    // Rounding can put a departure at the arrival point just "behind" it.
    if delta > TAU - 1e-9 {
        delta = 0.0;
    }
    rr * delta
}

/// The same optimum as [`shortest_path`] (its length only) by the whole tangent visibility
/// graph: every bitangent of every pair of circles checked, then Dijkstra. The reference the
/// lazy search is tested and benchmarked against; tens of times slower in dense fields.
pub fn full_graph_shortest_length(
    bounds: &Bounds,
    obstacles: &[Shape],
    radius: f64,
    start: DVec2,
    goal: DVec2,
) -> Option<f64> {
    #[derive(Debug, Clone, Copy)]
    struct Node {
        circle: usize,
        angle: f64,
        sigma: i8,
    }
    let obs = Obstacles::new(bounds, obstacles, radius);
    if !obs.point_free(start) || !obs.point_free(goal) {
        return None;
    }
    if obs.segment_free(start, goal) {
        return Some((goal - start).length());
    }
    let circles = corner_circles(&obs, obstacles, start, goal);
    let mut nodes: Vec<Node> = vec![
        Node {
            circle: 0,
            angle: 0.0,
            sigma: 0,
        },
        Node {
            circle: 1,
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
            angle: (pos - c).to_angle().rem_euclid(TAU),
            sigma,
        });
        edges.push(Vec::new());
        nodes.len() - 1
    };
    for i in 0..circles.len() {
        for j in i + 1..circles.len() {
            let (c1, r1) = circles[i];
            let (c2, r2) = circles[j];
            let (lines, count) = bitangents(c1, r1, c2, r2);
            for &(t1, t2) in &lines[..count] {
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
    dist[1].is_finite().then_some(dist[1])
}

/// The (up to four) segments tangent to both circles, as (point on the first, point on the
/// second), and how many there are. A circle of radius 0 is a point.
fn bitangents(c1: DVec2, r1: f64, c2: DVec2, r2: f64) -> ([(DVec2, DVec2); 4], usize) {
    let d = c2 - c1;
    let l = d.length();
    let mut out = [(DVec2::ZERO, DVec2::ZERO); 4];
    let mut count = 0;
    if l < 1e-12 {
        return (out, 0);
    }
    let u = d / l;
    let perp = u.perp();
    if r1 == 0.0 && r2 == 0.0 {
        out[0] = (c1, c2);
        return (out, 1);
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
            out[count] = (c1 - rho1 * n, c2 - rho2 * n);
            count += 1;
        }
    }
    (out, count)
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

#[cfg(test)]
mod lazy_search {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// Random scenes of discs, rotated boxes and polygons, dense and sparse, with random
    /// start and goal: the lazy A* finds exactly the full graph's optimum, or no path when
    /// it finds none, and its points keep the disc clear.
    #[test]
    fn the_lazy_search_finds_the_full_graphs_optimum() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let bounds = Bounds {
            min: DVec2::new(0.0, 0.0),
            max: DVec2::new(12.0, 8.0),
        };
        let (mut found, mut none) = (0, 0);
        for scene in 0..300 {
            let count = rng.random_range(1..if scene % 3 == 0 { 60 } else { 15 });
            let shapes: Vec<Shape> = (0..count)
                .map(|_| {
                    let center =
                        DVec2::new(rng.random_range(1.0..11.0), rng.random_range(0.5..7.5));
                    match rng.random_range(0..3) {
                        0 => Shape::Circle {
                            center,
                            radius: rng.random_range(0.05..1.0),
                        },
                        1 => Shape::Rect {
                            center,
                            half_extents: DVec2::new(
                                rng.random_range(0.02..1.5),
                                rng.random_range(0.02..0.6),
                            ),
                            angle: rng.random_range(0.0..std::f64::consts::PI),
                        },
                        _ => {
                            let r = rng.random_range(0.2..0.8);
                            let a0 = rng.random_range(0.0..TAU);
                            Shape::Polygon {
                                points: (0..5)
                                    .map(|k| {
                                        center + r * DVec2::from_angle(a0 + k as f64 * TAU / 5.0)
                                    })
                                    .collect(),
                            }
                        }
                    }
                })
                .collect();
            let radius = rng.random_range(0.05..0.4);
            let start = DVec2::new(0.6, rng.random_range(0.6..7.4));
            let goal = DVec2::new(11.4, rng.random_range(0.6..7.4));
            let lazy = shortest_path(&bounds, &shapes, radius, start, goal);
            let full = full_graph_shortest_length(&bounds, &shapes, radius, start, goal);
            match (&lazy, full) {
                (Some(p), Some(l)) => {
                    found += 1;
                    assert!(
                        (p.length - l).abs() < 1e-9,
                        "scene {scene}: lazy {} against full {l}",
                        p.length
                    );
                    assert_eq!(p.points.first(), Some(&start));
                    assert_eq!(p.points.last(), Some(&goal));
                    let polyline: f64 = p.points.windows(2).map(|w| (w[1] - w[0]).length()).sum();
                    assert!(polyline <= p.length + 1e-9 && polyline > p.length * (1.0 - 1e-3));
                    let geoms: Vec<Geom> = shapes.iter().filter_map(Geom::new).collect();
                    for q in &p.points {
                        for g in &geoms {
                            assert!(
                                g.separation(*q).distance >= radius - 1e-6,
                                "scene {scene}: {q}"
                            );
                        }
                    }
                }
                (None, None) => none += 1,
                _ => panic!("scene {scene}: lazy {lazy:?} against full {full:?}"),
            }
        }
        // Both kinds of answer occur.
        assert!(found > 150 && none > 5, "found {found}, none {none}");
    }
}
