//! Global planning for the A*-based planners: the occupancy grid of what the robot knows
//! (the static map, inflated by the robot's radius, plus the obstacles sensed so far), an
//! exact A* on it, line-of-sight pruning into key points, and the waypoints the fusion
//! planners are attracted by. Pure: the same knowledge gives the same path.

use std::collections::BTreeMap;

use glam::DVec2;
use serde::Serialize;

use crate::global::{AStar, WorldGrid};
use crate::params::Params;
use crate::world::{Body, Bounds, Geom, Shape};
use crate::world::{Environment, SensedObstacle};

/// Why a global plan was made.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(tag = "reason", rename_all = "kebab-case")]
pub enum ReplanReason {
    /// The first plan, before the first step.
    Start,
    /// Eq. 11: the nearest waypoint is farther than `deviation_alpha`.
    Deviation {
        /// The distance to the nearest waypoint (m).
        distance: f64,
    },
    /// An obstacle (newly sensed, or moving onto the path) blocks the path ahead.
    Blocked {
        /// The obstacle on the path.
        obstacle: u32,
    },
    /// The robot is stuck (a local minimum was detected): plan around what holds it.
    Stuck,
    /// `dwa`: the costmap changed (something newly seen, or a mover moved).
    Costmap,
}

impl ReplanReason {
    /// The reason in words, for events and recordings.
    pub fn describe(&self) -> String {
        match self {
            ReplanReason::Start => "start".into(),
            ReplanReason::Deviation { distance } => format!(
                "deviation (eq. 11): nearest waypoint {distance:.2} m away, beyond deviation_alpha"
            ),
            ReplanReason::Blocked { obstacle } => {
                format!("blocked path: obstacle {obstacle} lies on the path ahead")
            }
            ReplanReason::Stuck => "stuck: local minimum detected".into(),
            ReplanReason::Costmap => "the costmap changed".into(),
        }
    }
}

/// A global plan.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GlobalPath {
    /// The line-of-sight-pruned path, from the robot to the goal.
    pub key_points: Vec<DVec2>,
    /// The key-point polyline resampled every `waypoint_spacing` (key points included).
    pub waypoints: Vec<DVec2>,
    /// Cost of the grid path found by A* (m).
    pub grid_cost: f64,
    /// Length of the key-point polyline (m).
    pub length: f64,
    /// How it was found.
    pub method: PlanMethod,
}

/// The global search that produced a plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum PlanMethod {
    /// Exact A* on the inflated occupancy grid, pruned by line of sight.
    GridAStar,
    /// The exact tangent visibility graph over the obstacles inflated by radius plus margin
    /// (any-angle, shortest); used by the hybrid when few obstacles are known.
    VisibilityGraph,
    /// `dwa`: navfn's Dijkstra on the inflated costmap, the cells of its descent.
    Navfn,
    /// A footprint's plan where its covering disc finds none: A* on the grid inflated by the
    /// footprint's inscribed radius, every segment and every turn between two checked for
    /// the footprint facing along its way.
    FootprintGrid,
}

/// Most obstacles for which the hybrid plans on the visibility graph (its cost grows with
/// the square of the corner count); beyond, the grid A*.
pub const VISIBILITY_GRAPH_LIMIT: usize = 300;

impl GlobalPath {
    /// The point of the key-point polyline nearest to `x`, searched from segment `from` on:
    /// (segment index, arc length along the polyline, the point).
    pub fn project(&self, x: DVec2, from: usize) -> (usize, f64, DVec2) {
        let mut best = (from, 0.0, self.key_points[0], f64::INFINITY);
        let mut s0 = 0.0;
        for (i, w) in self.key_points.windows(2).enumerate() {
            let (a, b) = (w[0], w[1]);
            let len = (b - a).length();
            if i >= from {
                let t = if len > 1e-12 {
                    ((x - a).dot(b - a) / (len * len)).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let p = a + (b - a) * t;
                let d = (x - p).length();
                if d < best.3 - 1e-12 {
                    best = (i, s0 + t * len, p, d);
                }
            }
            s0 += len;
        }
        if self.key_points.len() == 1 {
            return (0, 0.0, self.key_points[0]);
        }
        (best.0, best.1, best.2)
    }

    /// The point at arc length `s` along the key-point polyline (clamped to its ends).
    pub fn point_at(&self, s: f64) -> DVec2 {
        let mut left = s.max(0.0);
        for w in self.key_points.windows(2) {
            let len = (w[1] - w[0]).length();
            if left <= len {
                return if len > 1e-12 {
                    w[0] + (w[1] - w[0]) * (left / len)
                } else {
                    w[0]
                };
            }
            left -= len;
        }
        *self.key_points.last().unwrap_or(&DVec2::ZERO)
    }
}

/// Why no path was found.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlanError {
    /// No path from the start (the point given) to the goal on the inflated grid.
    #[error("A* found no path from ({:.2}, {:.2}) to the goal on the inflated grid", .0.x, .0.y)]
    NoPath(DVec2),
    /// No free cell near the start or the goal.
    #[error("no free grid cell near ({:.2}, {:.2}) ({what})", .at.x, .at.y)]
    NoFreeCell {
        /// Where.
        at: DVec2,
        /// Which end (`start` or `goal`).
        what: &'static str,
    },
}

/// The global planner of one run: the static map's grid, built once, and what was sensed.
#[derive(Debug, Clone)]
pub struct GlobalPlanner {
    base: WorldGrid,
    radius: f64,
    /// The footprint (counter-clockwise, robot frame), if the robot has one.
    footprint: Option<Vec<DVec2>>,
    /// Sensed obstacles that never moved, remembered by id (their latest report).
    known_static: BTreeMap<u32, Shape>,
    /// The static map plus the obstacles of the last plan, for line-of-sight checks.
    env: Environment,
    astar: AStar,
}

impl GlobalPlanner {
    /// Rasterizes the static map for a robot of `radius`.
    pub fn new(bounds: Bounds, static_map: &[Shape], radius: f64, p: &Params) -> GlobalPlanner {
        let geoms: Vec<Geom> = static_map.iter().filter_map(Geom::new).collect();
        let base = WorldGrid::rasterize(
            &bounds,
            &geoms,
            radius,
            p.inflation_margin,
            p.grid_resolution,
        );
        GlobalPlanner {
            base,
            radius,
            footprint: None,
            known_static: BTreeMap::new(),
            env: Environment::new(bounds, static_map.to_vec()),
            astar: AStar::new(),
        }
    }

    /// Plans for `footprint` too (counter-clockwise, robot frame; `radius` covers it): where
    /// the covering disc finds no way, a way the footprint fits along.
    pub fn with_footprint(mut self, footprint: Option<Vec<DVec2>>) -> GlobalPlanner {
        self.footprint = footprint;
        self
    }

    /// The body the plan is checked for, facing `heading`.
    fn body(&self, heading: f64) -> Body<'_> {
        Body {
            radius: self.radius,
            footprint: self.footprint.as_deref(),
            heading,
        }
    }

    /// Remembers the static ones among this step's sensed obstacles; returns the ids of the
    /// ones not known before.
    pub fn remember(&mut self, sensed: &[SensedObstacle]) -> Vec<u32> {
        let mut new = Vec::new();
        for o in sensed.iter().filter(|o| !o.is_moving()) {
            // Called every control step: clone a shape only when it is new or was moved
            // (sensor noise), not for every obstacle every step.
            match self.known_static.get(&o.id) {
                Some(known) if *known == o.shape => {}
                Some(_) => {
                    self.known_static.insert(o.id, o.shape.clone());
                }
                None => {
                    self.known_static.insert(o.id, o.shape.clone());
                    new.push(o.id);
                }
            }
        }
        new
    }

    /// Plans from `start` to `goal` around the static map, every remembered static obstacle
    /// and `moving` (obstacles blocked where they are now).
    /// With `any_angle`, the exact visibility graph is tried first when at most
    /// [`VISIBILITY_GRAPH_LIMIT`] obstacles are known.
    pub fn plan(
        &mut self,
        start: DVec2,
        goal: DVec2,
        moving: &[SensedObstacle],
        p: &Params,
        any_angle: bool,
    ) -> Result<GlobalPath, PlanError> {
        let mut extra: Vec<SensedObstacle> = self
            .known_static
            .iter()
            .map(|(id, shape)| SensedObstacle {
                id: *id,
                shape: shape.clone(),
                velocity: DVec2::ZERO,
            })
            .collect();
        extra.extend(
            moving
                .iter()
                .filter(|m| !self.known_static.contains_key(&m.id))
                .cloned(),
        );
        // Line-of-sight checks (pruning, and the hybrid's look-ahead) see all of it.
        self.env.set_sensed(&extra);
        let few = self.env.static_shapes().len() + extra.len() <= VISIBILITY_GRAPH_LIMIT;
        if any_angle
            && few
            && let Some(path) = self.visibility_plan(start, goal, &extra, p)
        {
            return Ok(path);
        }
        match self.grid_plan(start, goal, &extra, p) {
            // More obstacles than the visibility graph is tried on first, and none of the
            // grid's cells lead through (its cells close passages narrower than about two
            // cells plus the inflation): the exact plan, slower, rather than no plan.
            Err(e) if any_angle && !few => self.visibility_plan(start, goal, &extra, p).ok_or(e),
            // The grid closes gaps narrower than about two cells plus the inflation: the
            // exact plan, where it is affordable, says whether a way exists.
            Err(e) if !any_angle && few => self.visibility_plan(start, goal, &extra, p).ok_or(e),
            planned => planned,
        }
        .or_else(|e| {
            // A footprint passes lengthwise where the disc that covers it does not.
            if self.footprint.is_some() {
                self.footprint_plan(start, goal, &extra, p).map_err(|_| e)
            } else {
                Err(e)
            }
        })
    }

    /// [`PlanMethod::FootprintGrid`]: a way for the footprint where its covering disc has none.
    /// Candidates, each kept only if every segment is clear for the footprint facing along it
    /// and every turn between two is clear where it turns: the exact visibility graph (when at
    /// most [`VISIBILITY_GRAPH_LIMIT`] obstacles are known) of the footprint's inscribed
    /// circle (a centre nearer than that to an obstacle collides at every heading) grown by
    /// the room to turn (covering less inscribed radius) plus the margin, then by less, down
    /// to none; then A* on a grid as fine as 5 cm (at most 4 M cells) inflated the same ways.
    fn footprint_plan(
        &mut self,
        start: DVec2,
        goal: DVec2,
        extra: &[SensedObstacle],
        p: &Params,
    ) -> Result<GlobalPath, PlanError> {
        let inscribed = self.body(0.0).inscribed();
        let turn_room = self.radius - inscribed;
        let margins = [
            turn_room + p.inflation_margin,
            turn_room,
            p.inflation_margin,
            0.1 * p.inflation_margin,
            0.0,
        ];
        let valid = |planner: &GlobalPlanner, key: &[DVec2]| {
            let body = planner.body(0.0);
            key.windows(2)
                .all(|w| planner.env.body_sweep_free(w[0], w[1], body, 0.0))
                && key.windows(3).all(|w| {
                    let (a, b) = ((w[1] - w[0]).to_angle(), (w[2] - w[1]).to_angle());
                    planner.env.body_turn_free(w[1], body.facing(a), b, 0.0)
                })
        };
        let mut shapes = self.env.static_shapes().to_vec();
        shapes.extend(extra.iter().map(|o| o.shape.clone()));
        let few = shapes.len() <= VISIBILITY_GRAPH_LIMIT;
        let finish = |key_points: Vec<DVec2>, cost: f64| {
            let length = key_points.windows(2).map(|w| (w[1] - w[0]).length()).sum();
            let waypoints = resample(&key_points, p.waypoint_spacing);
            GlobalPath {
                key_points,
                waypoints,
                grid_cost: cost,
                length,
                method: PlanMethod::FootprintGrid,
            }
        };
        for margin in margins {
            if few
                && let Some(opt) = crate::world::shortest_path(
                    &self.env.bounds,
                    &shapes,
                    inscribed + margin,
                    start,
                    goal,
                )
                && valid(self, &opt.points)
            {
                return Ok(finish(opt.points, opt.length));
            }
        }
        let size = self.env.bounds.size();
        let resolution = p
            .grid_resolution
            .min(0.05)
            .max((size.x * size.y / 4e6).sqrt());
        let geoms: Vec<Geom> = shapes.iter().filter_map(Geom::new).collect();
        for margin in margins {
            let mut grid =
                WorldGrid::rasterize(&self.env.bounds, &geoms, inscribed, margin, resolution);
            let Ok((cells, cost)) = self.search(&mut grid, start, goal, &[], inscribed, p) else {
                continue;
            };
            let mut points = Vec::with_capacity(cells.len() + 2);
            points.push(start);
            points.extend(cells.iter().map(|&(x, y)| grid.center(x, y)));
            points.push(goal);
            let key_points = self.prune_for(&points, 0.5 * margin, self.body(0.0));
            if valid(self, &key_points) {
                return Ok(finish(key_points, cost * grid.resolution));
            }
        }
        Err(PlanError::NoPath(start))
    }

    /// A* on `grid` with `extra` blocked, inflated by `radius` plus the margin: the cells and
    /// the cost.
    fn search(
        &mut self,
        grid: &mut WorldGrid,
        start: DVec2,
        goal: DVec2,
        extra: &[SensedObstacle],
        radius: f64,
        p: &Params,
    ) -> Result<(Vec<(usize, usize)>, f64), PlanError> {
        for o in extra {
            if let Some(g) = Geom::new(&o.shape) {
                grid.block_inflated(&g, radius + p.inflation_margin);
            }
        }
        let s = nearest_free(grid, start).ok_or(PlanError::NoFreeCell {
            at: start,
            what: "the robot",
        })?;
        let t = nearest_free(grid, goal).ok_or(PlanError::NoFreeCell {
            at: goal,
            what: "the goal",
        })?;
        let cost = self
            .astar
            .search(&grid.grid, s, t)
            .ok_or(PlanError::NoPath(start))?;
        Ok((self.astar.path(&grid.grid, t), cost))
    }

    /// The exact any-angle plan on the visibility graph of what is known, or `None`.
    fn visibility_plan(
        &self,
        start: DVec2,
        goal: DVec2,
        extra: &[SensedObstacle],
        p: &Params,
    ) -> Option<GlobalPath> {
        let mut shapes = self.env.static_shapes().to_vec();
        shapes.extend(extra.iter().map(|o| o.shape.clone()));
        // The full margin first; a robot already closer than that to an obstacle (it
        // swerved, or the hybrid's shield let it pass closer) plans with a thinner one, down to
        // none (the shield keeps the robot clear of what the plan grazes).
        for margin in [p.inflation_margin, 0.1 * p.inflation_margin, 0.0] {
            if let Some(opt) = crate::world::shortest_path(
                &self.env.bounds,
                &shapes,
                self.radius + margin,
                start,
                goal,
            ) {
                let waypoints = resample(&opt.points, p.waypoint_spacing);
                return Some(GlobalPath {
                    key_points: opt.points,
                    waypoints,
                    grid_cost: opt.length,
                    length: opt.length,
                    method: PlanMethod::VisibilityGraph,
                });
            }
        }
        None
    }

    /// The exact A* plan on the inflated grid of what is known, pruned to key points.
    fn grid_plan(
        &mut self,
        start: DVec2,
        goal: DVec2,
        extra: &[SensedObstacle],
        p: &Params,
    ) -> Result<GlobalPath, PlanError> {
        let mut grid = self.base.clone();
        let (cells, cost) = self.search(&mut grid, start, goal, extra, self.radius, p)?;
        let mut points = Vec::with_capacity(cells.len() + 2);
        points.push(start);
        points.extend(cells.iter().map(|&(x, y)| grid.center(x, y)));
        points.push(goal);
        let key_points = self.prune(&points, p.inflation_margin * 0.5);
        let length = key_points.windows(2).map(|w| (w[1] - w[0]).length()).sum();
        let waypoints = resample(&key_points, p.waypoint_spacing);
        Ok(GlobalPath {
            key_points,
            waypoints,
            grid_cost: cost * grid.resolution,
            length,
            method: PlanMethod::GridAStar,
        })
    }

    /// Line-of-sight pruning: from each key point, the farthest path point reachable by a
    /// straight sweep of the robot's disc that keeps `margin` from everything known.
    fn prune(&self, points: &[DVec2], margin: f64) -> Vec<DVec2> {
        self.prune_for(points, margin, Body::disc(self.radius))
    }

    /// [`GlobalPlanner::prune`] for `body` (a footprint facing along each sight line).
    fn prune_for(&self, points: &[DVec2], margin: f64, body: Body<'_>) -> Vec<DVec2> {
        let mut out = vec![points[0]];
        let mut anchor = 0;
        let mut i = 1;
        while i < points.len() {
            // Extend the sight line as far as it stays free; the next point is always kept,
            // so progress is made even where the grid path grazes a corner.
            let mut j = i;
            while j + 1 < points.len()
                && self
                    .env
                    .body_sweep_free(points[anchor], points[j + 1], body, margin)
            {
                j += 1;
            }
            out.push(points[j]);
            anchor = j;
            i = j + 1;
        }
        out.dedup_by(|a, b| (*a - *b).length_squared() < 1e-18);
        out
    }

    /// Whether the robot moving straight from `a` to `b` (its disc, or its footprint facing
    /// along the move) is clear of the obstacles of the last plan (static map and remembered
    /// obstacles).
    pub fn segment_clear(&self, a: DVec2, b: DVec2, margin: f64) -> bool {
        self.env.body_sweep_free(a, b, self.body(0.0), margin)
    }
}

/// The free cell nearest to `p` (its own cell when free), searched in growing rings.
fn nearest_free(grid: &WorldGrid, p: DVec2) -> Option<(usize, usize)> {
    let clamped = p.clamp(
        grid.origin,
        grid.origin
            + DVec2::new(grid.grid.width() as f64, grid.grid.height() as f64) * grid.resolution
            - 1e-9,
    );
    let (cx, cy) = grid.cell_of(clamped)?;
    if grid.grid.is_free(cx, cy) {
        return Some((cx, cy));
    }
    let max_ring = grid.grid.width().max(grid.grid.height());
    for ring in 1..=max_ring as isize {
        let mut best: Option<((usize, usize), f64)> = None;
        for dy in -ring..=ring {
            for dx in -ring..=ring {
                if dx.abs() != ring && dy.abs() != ring {
                    continue;
                }
                let (x, y) = (cx as isize + dx, cy as isize + dy);
                if x < 0 || y < 0 {
                    continue;
                }
                let (x, y) = (x as usize, y as usize);
                if grid.grid.is_free(x, y) {
                    let d = (grid.center(x, y) - p).length_squared();
                    if best.is_none_or(|b| d < b.1) {
                        best = Some(((x, y), d));
                    }
                }
            }
        }
        if let Some((c, _)) = best {
            return Some(c);
        }
    }
    None
}

/// The polyline resampled every `spacing` along each segment, its vertices included.
pub fn resample(points: &[DVec2], spacing: f64) -> Vec<DVec2> {
    let mut out = Vec::new();
    for w in points.windows(2) {
        let n = ((w[1] - w[0]).length() / spacing).ceil().max(1.0) as usize;
        for k in 0..n {
            out.push(w[0].lerp(w[1], k as f64 / n as f64));
        }
    }
    if let Some(last) = points.last() {
        out.push(*last);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bounds() -> Bounds {
        Bounds {
            min: DVec2::ZERO,
            max: DVec2::new(20.0, 10.0),
        }
    }

    /// A wall 0.2 m thick across `bounds()` at x = 10, open from y = `lo` to `hi`.
    fn gap_in_a_wall(lo: f64, hi: f64) -> [Shape; 2] {
        let wall = |y0: f64, y1: f64| Shape::Rect {
            center: DVec2::new(10.0, 0.5 * (y0 + y1)),
            half_extents: DVec2::new(0.1, 0.5 * (y1 - y0)),
            angle: 0.0,
        };
        [wall(0.0, lo), wall(hi, 10.0)]
    }

    #[test]
    fn a_gap_the_grid_closes_is_planned_through_exactly_not_called_unreachable() {
        // A wall with a 0.6 m gap: a 0.25 m disc passes with 0.05 m to spare on each side;
        // the 0.25 m grid inflated by the radius and the 0.1 m margin has no free cell in it.
        let map = gap_in_a_wall(4.7, 5.3);
        let p = Params::default();
        let mut planner = GlobalPlanner::new(bounds(), &map, 0.25, &p);
        let path = planner
            .plan(DVec2::new(5.0, 3.0), DVec2::new(15.0, 7.0), &[], &p, false)
            .expect("the exact plan");
        assert_eq!(path.method, PlanMethod::VisibilityGraph);
        assert!(
            path.key_points
                .windows(2)
                .all(|w| planner.segment_clear(w[0], w[1], 0.0))
        );
    }

    #[test]
    fn a_footprint_plans_lengthwise_through_a_gap_its_covering_disc_does_not_fit() {
        // A wall across the world with a 0.45 m gap: the Jackal's covering disc (0.267 m)
        // needs 0.534 m even with no margin, its footprint driving through along its length
        // (0.33 m wide) fits.
        let map = gap_in_a_wall(4.775, 5.225);
        let p = Params {
            grid_resolution: 0.05,
            ..Params::default()
        };
        let jackal = vec![
            DVec2::new(-0.21, -0.165),
            DVec2::new(0.21, -0.165),
            DVec2::new(0.21, 0.165),
            DVec2::new(-0.21, 0.165),
        ];
        let r = 0.21f64.hypot(0.165);
        let (start, goal) = (DVec2::new(5.0, 5.0), DVec2::new(15.0, 5.0));
        let mut disc = GlobalPlanner::new(bounds(), &map, r, &p);
        assert!(disc.plan(start, goal, &[], &p, false).is_err());
        let mut planner = GlobalPlanner::new(bounds(), &map, r, &p).with_footprint(Some(jackal));
        let path = planner
            .plan(start, goal, &[], &p, false)
            .expect("lengthwise");
        assert_eq!(path.method, PlanMethod::FootprintGrid);
        let body = planner.body(0.0);
        for w in path.key_points.windows(2) {
            assert!(planner.env.body_sweep_free(w[0], w[1], body, 0.0), "{w:?}");
        }
    }

    #[test]
    fn plans_around_a_wall_and_prunes_to_key_points() {
        let wall = Shape::Rect {
            center: DVec2::new(10.0, 4.0),
            half_extents: DVec2::new(0.5, 4.0),
            angle: 0.0,
        };
        let p = Params::default();
        let mut g = GlobalPlanner::new(bounds(), std::slice::from_ref(&wall), 0.25, &p);
        let (a, b) = (DVec2::new(2.0, 2.0), DVec2::new(18.0, 2.0));
        let path = g.plan(a, b, &[], &p, false).expect("path");
        assert_eq!(path.key_points.first(), Some(&a));
        assert_eq!(path.key_points.last(), Some(&b));
        // Over the wall's top (y = 8) and back: a few key points, not a staircase.
        assert!(path.key_points.len() <= 6, "{:?}", path.key_points);
        assert!(path.key_points.iter().any(|k| k.y > 8.0));
        // Every key segment is clear for the disc; the length is near the taut string's.
        let geom = Geom::new(&wall).expect("wall");
        for w in path.key_points.windows(2) {
            assert!(
                geom.sweep_clear(w[0], w[1], 0.25, 0.0),
                "{w:?} hits the wall"
            );
        }
        let taut =
            (DVec2::new(9.5, 8.25) - a).length() + 1.0 + (b - DVec2::new(10.5, 8.25)).length();
        assert!(
            path.length >= taut * 0.99 && path.length < taut * 1.05,
            "{} vs {taut}",
            path.length
        );
        assert!(
            path.grid_cost >= path.length - 1e-9,
            "pruning only shortens"
        );
        // Waypoints are dense along the polyline and include its ends.
        for w in path.waypoints.windows(2) {
            assert!((w[1] - w[0]).length() <= p.waypoint_spacing + 1e-9);
        }
        assert_eq!(path.waypoints.last(), Some(&b));
    }

    #[test]
    fn remembered_and_moving_obstacles_block_the_grid() {
        let p = Params::default();
        let mut g = GlobalPlanner::new(bounds(), &[], 0.25, &p);
        let (a, b) = (DVec2::new(2.0, 5.0), DVec2::new(18.0, 5.0));
        assert_eq!(
            g.plan(a, b, &[], &p, false).expect("open").key_points,
            vec![a, b]
        );
        let disc = |id, x: f64, v| SensedObstacle {
            id,
            shape: Shape::Circle {
                center: DVec2::new(x, 5.0),
                radius: 1.0,
            },
            velocity: v,
        };
        assert_eq!(g.remember(&[disc(3, 10.0, DVec2::ZERO)]), vec![3]);
        assert!(
            g.remember(&[disc(3, 10.0, DVec2::ZERO)]).is_empty(),
            "known already"
        );
        let around = g.plan(a, b, &[], &p, false).expect("around");
        assert!(around.key_points.len() >= 3 && around.length > 16.0);
        // A moving obstacle is not remembered but blocks the plan it is passed to.
        let mut h = GlobalPlanner::new(bounds(), &[], 0.25, &p);
        assert!(h.remember(&[disc(4, 10.0, DVec2::X)]).is_empty());
        let around = h
            .plan(a, b, &[disc(4, 10.0, DVec2::X)], &p, false)
            .expect("around");
        assert!(around.length > 16.0);
    }

    #[test]
    fn no_path_is_an_error() {
        let p = Params::default();
        let split = Shape::Rect {
            center: DVec2::new(10.0, 5.0),
            half_extents: DVec2::new(0.5, 5.0),
            angle: 0.0,
        };
        let mut g = GlobalPlanner::new(bounds(), &[split], 0.25, &p);
        let e = g
            .plan(DVec2::new(2.0, 5.0), DVec2::new(18.0, 5.0), &[], &p, false)
            .expect_err("walled off");
        assert!(matches!(e, PlanError::NoPath(_)), "{e}");
    }

    #[test]
    fn projection_and_arc_length() {
        let path = GlobalPath {
            key_points: vec![DVec2::ZERO, DVec2::new(4.0, 0.0), DVec2::new(4.0, 3.0)],
            waypoints: vec![],
            grid_cost: 7.0,
            length: 7.0,
            method: PlanMethod::GridAStar,
        };
        let (seg, s, q) = path.project(DVec2::new(5.0, 2.0), 0);
        assert_eq!((seg, s), (1, 6.0));
        assert_eq!(q, DVec2::new(4.0, 2.0));
        assert_eq!(path.point_at(2.0), DVec2::new(2.0, 0.0));
        assert_eq!(path.point_at(100.0), DVec2::new(4.0, 3.0));
        assert_eq!(resample(&path.key_points, 1.5).len(), 3 + 2 + 1);
    }

    /// The exact optimum of `world` is a lower bound of every clear path, the grid planner's
    /// included (kept here, beside the planner, so that `world` depends on nothing above it).
    #[test]
    fn never_longer_than_a_clear_grid_path_nor_shorter_than_the_line() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let bounds = Bounds {
            min: DVec2::ZERO,
            max: DVec2::new(15.0, 15.0),
        };
        let r = 0.2;
        let mut checked = 0;
        for _ in 0..30 {
            let mut shapes = Vec::new();
            for _ in 0..25 {
                let c = DVec2::new(
                    rng.random_range(0..15) as f64 + 0.5,
                    rng.random_range(0..15) as f64 + 0.5,
                );
                if (c - DVec2::splat(1.5)).length() < 1.0 || (c - DVec2::splat(11.5)).length() < 1.0
                {
                    continue;
                }
                shapes.push(Shape::Rect {
                    center: c,
                    half_extents: DVec2::splat(0.5),
                    angle: 0.0,
                });
            }
            let (s, t) = (DVec2::splat(1.5), DVec2::splat(11.5));
            let Some(opt) = crate::world::shortest_path(&bounds, &shapes, r, s, t) else {
                continue;
            };
            assert!(opt.length >= (t - s).length() - 1e-9);
            // Any collision-free path is an upper bound: the A* planner's pruned path.
            let params = Params {
                inflation_margin: 0.0,
                ..Default::default()
            };
            let mut g = GlobalPlanner::new(bounds, &shapes, r, &params);
            if let Ok(path) = g.plan(s, t, &[], &params, false) {
                assert!(
                    opt.length <= path.length + 1e-6,
                    "optimal {} > a clear path {}",
                    opt.length,
                    path.length
                );
                checked += 1;
            }
        }
        assert!(checked > 10, "only {checked} instances compared");
    }
}
