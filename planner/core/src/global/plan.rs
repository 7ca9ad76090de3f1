//! Global planning for the A*-based planners: the occupancy grid of what the robot knows
//! (the static map, inflated by the robot's radius, plus the obstacles sensed so far), an
//! exact A* on it, line-of-sight pruning into key points, and the waypoints the fusion
//! planners are attracted by. Pure: the same knowledge gives the same path.

use std::collections::BTreeMap;

use glam::DVec2;
use serde::Serialize;

use crate::global::{AStar, Costmap, Grid, Inflation, WorldGrid};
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
    /// The laser found cells of the known map empty (a map out of date): they are gone from
    /// the static map, and the plan is made again without them.
    MapCleared {
        /// Known cells cleared in all so far.
        cells: u32,
    },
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
            ReplanReason::MapCleared { cells } => {
                format!("map cleared: {cells} cells of the known map seen empty by the laser")
            }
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

/// One costmap plan's set-up: its cell size, the robot's padding, and whether the plan is the
/// shortest way (the hybrid's) or the least-cost one.
#[derive(Debug, Clone, Copy)]
struct Pass {
    resolution: f64,
    padding: f64,
    shortest: bool,
}

/// Lengths of the straight approach to a goal whose own cell the costmap closes (m).
const APPROACHES: [f64; 7] = [0.25, 0.5, 0.75, 1.0, 1.5, 2.0, 3.0];
/// Directions the approach is sought in.
const APPROACH_DIRECTIONS: usize = 72;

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

/// The global planner of one run: the static map's costmap, built once, and what was sensed.
#[derive(Debug, Clone)]
pub struct GlobalPlanner {
    /// The walls and the static map on a costmap, by (cell size, padding) bits, each made at
    /// the first plan that needs it (when the footprint and the map's cells are known).
    bases: Vec<((u64, u64), Costmap)>,
    /// The static map, for the costmap.
    static_geoms: Vec<Geom>,
    /// The costmap's cell size: the map's own cells, or `grid_resolution`.
    resolution: f64,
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
    /// The planner of a robot of `radius` around the static map, on a costmap of cells of
    /// `grid_resolution` (see [`GlobalPlanner::with_map_cell`]).
    pub fn new(bounds: Bounds, static_map: &[Shape], radius: f64, p: &Params) -> GlobalPlanner {
        GlobalPlanner {
            bases: Vec::new(),
            static_geoms: static_map.iter().filter_map(Geom::new).collect(),
            resolution: p.grid_resolution,
            radius,
            footprint: None,
            known_static: BTreeMap::new(),
            env: Environment::new(bounds, static_map.to_vec()),
            astar: AStar::new(),
        }
    }

    /// Replaces the static map (the known map less the cells a laser found empty): the
    /// costmaps are made again at the next plan.
    pub fn set_static_map(&mut self, static_map: &[Shape]) {
        self.static_geoms = static_map.iter().filter_map(Geom::new).collect();
        self.env = Environment::new(self.env.bounds, static_map.to_vec());
        self.bases.clear();
    }

    /// Plans for `footprint` too (counter-clockwise, robot frame; `radius` covers it): where
    /// the covering disc finds no way, a way the footprint fits along.
    pub fn with_footprint(mut self, footprint: Option<Vec<DVec2>>) -> GlobalPlanner {
        self.footprint = footprint;
        self.bases.clear();
        self
    }

    /// Plans on the static map's own cells when it comes from a grid map of `cell` metres.
    pub fn with_map_cell(mut self, cell: Option<f64>) -> GlobalPlanner {
        if let Some(c) = cell {
            self.resolution = c;
            self.bases.clear();
        }
        self
    }

    /// The inflation of the costmap: lethal within the body's inscribed radius (the disc's
    /// radius, the footprint's inscribed circle) plus `padding`, decaying over
    /// `costmap_inflation` beyond.
    fn inflation(&self, p: &Params, padding: f64) -> Inflation {
        let inscribed = self.body(0.0).inscribed() + padding;
        Inflation {
            inscribed,
            radius: inscribed + p.costmap_inflation,
            scaling: p.cost_scaling_factor,
        }
    }

    /// The walls and the static map on a costmap of `resolution`, the robot padded by
    /// `padding`.
    fn static_costmap(&self, p: &Params, resolution: f64, padding: f64) -> Costmap {
        let inflation = self.inflation(p, padding);
        let mut map = Costmap::new(&self.env.bounds, resolution);
        map.stamp_walls(&self.env.bounds, &inflation);
        for g in &self.static_geoms {
            map.stamp(g, &inflation);
        }
        map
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

    /// Forgets the remembered static obstacles that `sensed` no longer names (a laser's
    /// marks cleared by ray tracing or forgotten: its picture is the planner's memory).
    pub fn forget_unseen(&mut self, sensed: &[SensedObstacle]) {
        // `sensed` lists the cells in increasing id order, the movers after them.
        self.known_static
            .retain(|id, _| sensed.binary_search_by(|o| o.id.cmp(id)).is_ok());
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
        let planned = match self.grid_plan(start, goal, &extra, p, any_angle) {
            // More obstacles than the visibility graph is tried on first, and none of the
            // grid's cells lead through (its cells close passages narrower than about two
            // cells plus the inflation): the exact plan, slower, rather than no plan.
            Err(e) if any_angle && !few => self.visibility_plan(start, goal, &extra, p).ok_or(e),
            // The grid closes gaps narrower than about two cells plus the inflation: the
            // exact plan, where it is affordable, says whether a way exists.
            Err(e) if !any_angle && few => self.visibility_plan(start, goal, &extra, p).ok_or(e),
            planned => planned,
        };
        match planned {
            // The costmap lets the centre within the covering radius of obstacles (lethal is
            // within the inscribed one): a plan the footprint cannot follow at every heading
            // gives way to one it can, if there is one.
            Ok(path)
                if self.footprint.is_some()
                    && path.method == PlanMethod::GridAStar
                    && !self.footprint_valid(&path.key_points) =>
            {
                Ok(self.footprint_plan(start, goal, &extra, p).unwrap_or(path))
            }
            // A footprint passes lengthwise where the disc that covers it does not.
            Err(e) if self.footprint.is_some() => {
                self.footprint_plan(start, goal, &extra, p).map_err(|_| e)
            }
            planned => planned,
        }
    }

    /// Whether the footprint, facing along each segment of `key`, sweeps it clear, and turns
    /// clear at each key point from one segment's heading to the next.
    fn footprint_valid(&self, key: &[DVec2]) -> bool {
        let body = self.body(0.0);
        key.windows(2)
            .all(|w| self.env.body_sweep_free(w[0], w[1], body, 0.0))
            && key.windows(3).all(|w| {
                let (a, b) = ((w[1] - w[0]).to_angle(), (w[2] - w[1]).to_angle());
                self.env.body_turn_free(w[1], body.facing(a), b, 0.0)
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
        let valid = |planner: &GlobalPlanner, key: &[DVec2]| planner.footprint_valid(key);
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
        let body = Body::disc(radius);
        let env = &self.env;
        let reach = |from: DVec2| {
            move |c: DVec2, whole: bool| {
                env.body_sweep_free(from, c, if whole { body } else { Body::disc(0.0) }, 0.0)
            }
        };
        let s = nearest_free(
            &grid.grid,
            grid.origin,
            grid.resolution,
            start,
            reach(start),
        )
        .ok_or(PlanError::NoFreeCell {
            at: start,
            what: "the robot",
        })?;
        let t = nearest_free(&grid.grid, grid.origin, grid.resolution, goal, reach(goal)).ok_or(
            PlanError::NoFreeCell {
                at: goal,
                what: "the goal",
            },
        )?;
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

    /// The least-cost A* plan on the costmap of what is known (at `resolution`, the robot
    /// padded by `padding`), pruned to key points that keep the clearance the cells had; or,
    /// `shortest` (the hybrid's any-angle plan), the shortest way on it (the lethal cells
    /// alone, `cost_travel_multiplier` 0) pruned by line of sight with half the margin.
    fn costmap_plan(
        &mut self,
        start: DVec2,
        goal: DVec2,
        extra: &[SensedObstacle],
        p: &Params,
        pass: Pass,
    ) -> Result<GlobalPath, PlanError> {
        let Pass {
            resolution,
            padding,
            shortest,
        } = pass;
        let key = (resolution.to_bits(), padding.to_bits());
        let mut map = match self.bases.iter().find(|(k, _)| *k == key) {
            Some((_, map)) => map.clone(),
            None => {
                let map = self.static_costmap(p, resolution, padding);
                self.bases.push((key, map.clone()));
                map
            }
        };
        let inflation = self.inflation(p, padding);
        for o in extra {
            if let Some(g) = Geom::new(&o.shape) {
                map.stamp(&g, &inflation);
            }
        }
        let grid = map.blocked_grid();
        let (origin, res) = (map.origin(), map.resolution());
        let body = Body::disc(self.radius);
        let env = &self.env;
        let reach = |from: DVec2| {
            move |c: DVec2, whole: bool| {
                env.body_sweep_free(from, c, if whole { body } else { Body::disc(0.0) }, 0.0)
            }
        };
        let s =
            nearest_free(&grid, origin, res, start, reach(start)).ok_or(PlanError::NoFreeCell {
                at: start,
                what: "the robot",
            })?;
        // A goal whose own cell the costmap closes (centimetres to spare in a niche, a
        // corner, a gap) is entered along a straight approach: the nearest point from which
        // the robot reaches it in a straight line whose cell reaches that point; the plan
        // ends there, then goes straight in.
        let goal_free = map.cell_of(goal).is_some_and(|(x, y)| grid.is_free(x, y));
        let entry = (!goal_free)
            .then(|| {
                APPROACHES.iter().find_map(|&l| {
                    (0..APPROACH_DIRECTIONS).find_map(|k| {
                        let dir = DVec2::from_angle(
                            std::f64::consts::TAU * k as f64 / APPROACH_DIRECTIONS as f64,
                        );
                        let q = goal + dir * l;
                        let cell = map.cell_of(q)?;
                        (grid.is_free(cell.0, cell.1) && env.body_sweep_free(q, goal, body, 0.0))
                            .then_some(q)
                    })
                })
            })
            .flatten();
        let target = entry.unwrap_or(goal);
        let t = nearest_free(&grid, origin, res, target, reach(target)).ok_or(
            PlanError::NoFreeCell {
                at: goal,
                what: "the goal",
            },
        )?;
        let multiplier = if shortest {
            0.0
        } else {
            p.cost_travel_multiplier
        };
        let cost = self
            .astar
            .search_weighted(&grid, s, t, |x, y| map.weight(x, y, multiplier))
            .ok_or(PlanError::NoPath(start))?;
        let cells = self.astar.path(&grid, t);
        let mut points = Vec::with_capacity(cells.len() + 2);
        points.push(start);
        points.extend(cells.iter().map(|&(x, y)| map.center(x, y)));
        points.extend(entry);
        points.push(goal);
        // The cost of each point's own cell: a shortcut may not pass nearer an obstacle than
        // the cells it skips.
        let costs: Vec<u8> = points
            .iter()
            .map(|&q| map.cell_of(q).map_or(0, |(x, y)| map.get(x, y)))
            .collect();
        let key_points = if shortest {
            self.prune_for(&points, 0.5 * p.inflation_margin, Body::disc(self.radius))
        } else {
            self.prune_costed(&points, &costs, &map)
        };
        let length = key_points.windows(2).map(|w| (w[1] - w[0]).length()).sum();
        let waypoints = resample(&key_points, p.waypoint_spacing);
        Ok(GlobalPath {
            key_points,
            waypoints,
            grid_cost: cost * res,
            length,
            method: PlanMethod::GridAStar,
        })
    }

    /// The costmap plan at the planner's resolution with the robot padded by
    /// `inflation_margin` (costmap_2d's `footprint_padding`: the clearance kept where the way
    /// allows it); where it finds none, unpadded (a doorway the robot fits with less than the
    /// padding to spare); then on costmaps of half and a quarter of the cells (at most 4 M
    /// cells, no finer than 1 cm): a doorway the inscribed circle passes with less than a cell
    /// to spare is found on a finer grid, and no plan on any of them is what `unreachable`
    /// says for maps of many obstacles.
    fn grid_plan(
        &mut self,
        start: DVec2,
        goal: DVec2,
        extra: &[SensedObstacle],
        p: &Params,
        shortest: bool,
    ) -> Result<GlobalPath, PlanError> {
        let pass = |resolution: f64, padding: f64| Pass {
            resolution,
            padding,
            shortest,
        };
        let first = self.costmap_plan(
            start,
            goal,
            extra,
            p,
            pass(self.resolution, p.inflation_margin),
        );
        let Err(error) = first else {
            return first;
        };
        if p.inflation_margin > 0.0
            && let Ok(path) = self.costmap_plan(start, goal, extra, p, pass(self.resolution, 0.0))
        {
            return Ok(path);
        }
        let area = self.env.bounds.size().x * self.env.bounds.size().y;
        for k in [2.0, 4.0] {
            let r = self.resolution / k;
            if r < 0.01 || area / (r * r) > 4e6 {
                break;
            }
            if let Ok(path) = self.costmap_plan(start, goal, extra, p, pass(r, 0.0)) {
                return Ok(path);
            }
        }
        Err(error)
    }

    /// Line-of-sight pruning on a costmap plan: from each key point, the farthest path point
    /// reachable by a straight sweep of the robot's disc that stays clear of everything known
    /// and whose cells cost no more than the most costly of the path points it skips (so the
    /// clearance the plan keeps where there is room is kept, and a doorway is still passed).
    fn prune_costed(&self, points: &[DVec2], costs: &[u8], map: &Costmap) -> Vec<DVec2> {
        let body = Body::disc(self.radius);
        prune(points, |a, b| {
            let worst = costs[a..=b].iter().copied().max().unwrap_or(0);
            map.segment_cost(points[a], points[b]) <= worst
                && self.env.body_sweep_free(points[a], points[b], body, 0.0)
        })
    }

    /// Line-of-sight pruning: from each key point, the farthest path point reachable by a
    /// straight sweep of `body` (a footprint facing along each sight line) that keeps
    /// `margin` from everything known.
    fn prune_for(&self, points: &[DVec2], margin: f64, body: Body<'_>) -> Vec<DVec2> {
        prune(points, |a, b| {
            self.env.body_sweep_free(points[a], points[b], body, margin)
        })
    }

    /// Whether the robot moving straight from `a` to `b` (its disc, or its footprint facing
    /// along the move) is clear of the obstacles of the last plan (static map and remembered
    /// obstacles).
    pub fn segment_clear(&self, a: DVec2, b: DVec2, margin: f64) -> bool {
        self.env.body_sweep_free(a, b, self.body(0.0), margin)
    }

    /// Whether the disc inscribed in the robot's body (its disc itself, or the largest disc
    /// inside its footprint) moving straight from `a` to `b` is clear of the obstacles of the
    /// last plan.
    pub fn core_segment_clear(&self, a: DVec2, b: DVec2, margin: f64) -> bool {
        self.env
            .sweep_free(a, b, self.body(0.0).inscribed(), margin)
    }
}

/// `points` pruned to key points: from each key point (index `a`), on to the farthest path
/// point `b` for which `shortcut(a, b)` holds while it holds for every one before it; the next
/// point is always kept, so progress is made even where the grid path grazes a corner.
fn prune(points: &[DVec2], mut shortcut: impl FnMut(usize, usize) -> bool) -> Vec<DVec2> {
    let mut out = vec![points[0]];
    let mut anchor = 0;
    let mut i = 1;
    while i < points.len() {
        let mut j = i;
        while j + 1 < points.len() && shortcut(anchor, j + 1) {
            j += 1;
        }
        out.push(points[j]);
        anchor = j;
        i = j + 1;
    }
    out.dedup_by(|a, b| (*a - *b).length_squared() < 1e-18);
    out
}

/// The free cell of `grid` (cells of `resolution` from `origin`) nearest to `p` (its own cell
/// when free) that `p` reaches in a straight line: `reach(c, body)` of the cell's centre `c`,
/// with the robot's body (`true`) or as a point (`false`), searched in growing rings out to
/// 3 m; the nearest the body reaches, else the nearest in a point's sight, else the nearest
/// free cell. `reach` sweeps a disc from `p`: `reach(p, _)`, the move of no length, says
/// whether the disc (or point) is clear where it stands. A goal the padded cells close in (a
/// niche, a corner with centimetres to spare) is entered from a cell in sight of it, never
/// from one behind the thin wall at its back.
fn nearest_free(
    grid: &Grid,
    origin: DVec2,
    resolution: f64,
    p: DVec2,
    reach: impl Fn(DVec2, bool) -> bool,
) -> Option<(usize, usize)> {
    let size = DVec2::new(grid.width() as f64, grid.height() as f64);
    let clamped = p.clamp(origin, origin + size * resolution - 1e-9);
    let c = ((clamped - origin) / resolution).floor();
    let (cx, cy) = (
        (c.x.max(0.0) as usize).min(grid.width() - 1),
        (c.y.max(0.0) as usize).min(grid.height() - 1),
    );
    let center = |x: usize, y: usize| origin + (DVec2::new(x as f64, y as f64) + 0.5) * resolution;
    if grid.is_free(cx, cy) {
        return Some((cx, cy));
    }
    let max_ring = grid.width().max(grid.height()) as isize;
    let reach_rings = (3.0 / resolution).ceil() as isize;
    // A disc (or point) that is not clear where it stands is not clear along any straight
    // move from there: such a `p` (a robot a mover's predicted shape covers) skips those
    // sweeps; it used to try every cell within 3 m twice, about 27,000 sweeps a replan.
    let (body_clear, point_clear) = (reach(p, true), reach(p, false));
    let (mut nearest, mut in_sight) = (None, None);
    let mut ring_cells = Vec::new();
    for ring in 1..=max_ring {
        ring_cells.clear();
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
                if grid.is_free(x, y) {
                    ring_cells.push(((center(x, y) - p).length_squared(), (x, y)));
                }
            }
        }
        ring_cells.sort_by(|a, b| a.0.total_cmp(&b.0));
        if nearest.is_none() {
            nearest = ring_cells.first().map(|c| c.1);
        }
        if ring > reach_rings || (!body_clear && !point_clear && nearest.is_some()) {
            return in_sight.or(nearest);
        }
        for &(_, (x, y)) in &ring_cells {
            if body_clear && reach(center(x, y), true) {
                return Some((x, y));
            }
            if point_clear && in_sight.is_none() && reach(center(x, y), false) {
                in_sight = Some((x, y));
            }
        }
    }
    in_sight.or(nearest)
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
    fn a_start_that_is_not_clear_where_it_stands_tries_no_sweeps_from_it() {
        // A 100 x 100 grid of 0.05 m cells, a blocked 1 m block at its centre, the robot in
        // it. A robot a mover's predicted shape covers is clear nowhere it could sweep to:
        // the nearest free cell is taken without a sweep toward each of the ~14,000 free
        // cells within 3 m (twice each: 0.4 s a replan in a release build).
        let mut grid = Grid::new(100, 100);
        for x in 40..60 {
            for y in 40..60 {
                grid.set_blocked(x, y, true);
            }
        }
        let p = DVec2::new(2.46, 2.51);
        let calls = std::cell::Cell::new(0);
        let wedged = |_: DVec2, _: bool| {
            calls.set(calls.get() + 1);
            false
        };
        let cell = nearest_free(&grid, DVec2::ZERO, 0.05, p, wedged);
        assert_eq!(cell, Some((39, 50)), "the nearest free cell");
        assert_eq!(calls.get(), 2, "only the move of no length, body and point");
        // A clear start still sweeps, and takes the nearest cell its body reaches.
        calls.set(0);
        let clear = |c: DVec2, _: bool| {
            calls.set(calls.get() + 1);
            c.y > 2.0
        };
        let cell = nearest_free(&grid, DVec2::ZERO, 0.05, p, clear).expect("a cell");
        assert!(grid.is_free(cell.0, cell.1) && cell.1 >= 40, "{cell:?}");
        assert!(calls.get() > 2);
    }

    #[test]
    fn a_gap_the_disc_fits_is_planned_through_not_called_unreachable() {
        // A wall with a 0.6 m gap: a 0.25 m disc passes with 0.05 m to spare on each side.
        // The costmap is lethal only within the radius: its cells (or, where none of them
        // lies in the 0.1 m band, a finer costmap's) lead through.
        let map = gap_in_a_wall(4.7, 5.3);
        let p = Params::default();
        let mut planner = GlobalPlanner::new(bounds(), &map, 0.25, &p);
        let path = planner
            .plan(DVec2::new(5.0, 3.0), DVec2::new(15.0, 7.0), &[], &p, false)
            .expect("through the gap");
        assert!(
            path.key_points
                .windows(2)
                .all(|w| planner.segment_clear(w[0], w[1], 0.0))
        );
        // With the costmap off its exact fallback would find it too; a gap the disc does not
        // fit is unreachable on every grid and on the visibility graph.
        let closed = gap_in_a_wall(4.76, 5.24);
        let mut planner = GlobalPlanner::new(bounds(), &closed, 0.25, &p);
        let e = planner
            .plan(DVec2::new(5.0, 3.0), DVec2::new(15.0, 7.0), &[], &p, false)
            .expect_err("0.48 m is narrower than the disc");
        assert!(matches!(e, PlanError::NoPath(_)), "{e}");
    }

    #[test]
    fn a_goal_in_a_niche_is_entered_from_its_mouth_not_through_the_wall_behind_it() {
        // A niche open toward -x, its back a 0.1 m wall at x = 9.9-10.0; the goal inside
        // leaves the 0.25 m disc 0.03 m a side, so its own cell (and every cell in the niche)
        // is lethal on the padded 0.25 m costmap. The nearest free cell is behind the back
        // wall, 0.8 m from the goal; the one the plan must end at is at the mouth.
        let rect = |x0: f64, y0: f64, x1: f64, y1: f64| Shape::Rect {
            center: DVec2::new(0.5 * (x0 + x1), 0.5 * (y0 + y1)),
            half_extents: DVec2::new(0.5 * (x1 - x0), 0.5 * (y1 - y0)),
            angle: 0.0,
        };
        let map = vec![
            rect(9.9, 4.62, 10.0, 5.38),
            rect(8.9, 4.62, 10.0, 4.72),
            rect(8.9, 5.28, 10.0, 5.38),
        ];
        let goal = DVec2::new(9.9 - 0.25 - 0.03, 5.0);
        let p = Params::default();
        for any_angle in [false, true] {
            let mut planner = GlobalPlanner::new(bounds(), &map, 0.25, &p);
            let path = planner
                .plan(DVec2::new(15.0, 5.0), goal, &[], &p, any_angle)
                .expect("round to the mouth");
            for w in path.key_points.windows(2) {
                assert!(
                    planner.segment_clear(w[0], w[1], 0.0),
                    "{any_angle}: {w:?} {:?} {:?}",
                    path.method,
                    path.key_points
                );
            }
            assert!(path.length > 6.0, "{}", path.length);
        }
    }

    #[test]
    fn doorways_are_passed_on_a_map_of_many_cells_and_clearance_kept_where_there_is_room() {
        // A map of 0.05 m cells (a ROS map's): a room cut by a wall of cells (0.15 m thick) with a 0.5 m
        // doorway, more cells than the visibility graph is tried on. A 0.2 m disc passes
        // with 0.05 m a side; in the open the plan keeps away from the wall.
        let cell = 0.05;
        let mut shapes = Vec::new();
        for k in 0..200 {
            let y = k as f64 * cell;
            if (4.75..5.25).contains(&(y + 0.5 * cell)) {
                continue;
            }
            // Three cells thick.
            for i in 0..3 {
                shapes.push(Shape::Rect {
                    center: DVec2::new(10.0 + (i as f64 + 0.5) * cell, y + 0.5 * cell),
                    half_extents: DVec2::splat(0.5 * cell),
                    angle: 0.0,
                });
            }
        }
        assert!(shapes.len() > VISIBILITY_GRAPH_LIMIT);
        let p = Params::default();
        let mut planner = GlobalPlanner::new(bounds(), &shapes, 0.2, &p).with_map_cell(Some(cell));
        let (a, b) = (DVec2::new(2.0, 2.0), DVec2::new(18.0, 8.0));
        let path = planner
            .plan(a, b, &[], &p, false)
            .expect("through the door");
        assert_eq!(path.method, PlanMethod::GridAStar);
        let env = Environment::new(bounds(), shapes.clone());
        for w in path.key_points.windows(2) {
            assert!(
                env.body_sweep_free(w[0], w[1], Body::disc(0.2), 0.0),
                "{w:?}"
            );
        }
        // Through the doorway's middle, within a couple of cells.
        let at_wall = path.point_at(path.project(DVec2::new(10.0, 5.0), 0).1);
        assert!((at_wall.y - 5.0).abs() < 0.1, "{at_wall:?}");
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
            path.length >= taut * 0.99 && path.length < taut * 1.1,
            "{} vs {taut}",
            path.length
        );
        // The costmap's decay keeps it off the wall where there is room (2 m above it).
        let clearance = path
            .key_points
            .windows(2)
            .map(|w| geom.sweep_distance(w[0], w[1], 0.0))
            .fold(f64::INFINITY, f64::min);
        assert!(clearance > 0.25 + 0.1, "{clearance}");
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
