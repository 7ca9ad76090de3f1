//! Global planning: occupancy grids, the exact A* (jump point search, with a plain A* as its
//! reference), and the plans the A*-based planners follow (pruned key points, waypoints, the
//! any-angle plan on the visibility graph).
//!
//! | idea | submodule | main items |
//! |---|---|---|
//! | costmaps as `costmap_2d` and Nav2 build them: lethal, inscribed, the inflation's decay; the padded footprint and its cost (the A* planners and `dwa`) | `costmap` | [`Costmap`], [`Inflation`], [`Footprint`] |
//! | occupancy grids, 8-connected A* without corner cutting, MovingAI checks | `grid` | [`Grid`], [`AStar`], [`WorldGrid`], [`check_scen`] |
//! | the obstacle layer a laser builds: marks within `obstacle_range`, ray-traced clearing, marks forgotten after `memory_s` | `scan_layer` | [`ScanLayer`], [`LayerParams`] |
//! | what the beams have seen empty, for drawing the costmap (no planner reads it) | `free_space` | [`FreeSpace`] |
//! | what a planner knows from its laser: marked cells as obstacles, tracked movers with their velocities | `perception` | [`Perception`] |
//! | the known map's cells a laser finds empty, cleared by ray tracing (maps that are out of date) | `stale_map` | [`StaleMap`] |
//! | movers from scans: clusters, circle fits, nearest-neighbour tracks with constant-velocity Kalman filters | `tracker` | [`Tracker`], [`Track`] |
//! | the plan of what is known: inflation, pruning, waypoints, replan reasons | `plan` | [`GlobalPlanner`], [`GlobalPath`], [`ReplanReason`] |
//!
//! The controllers that follow these plans (fusion, eq. 11, hybrid) are in [`crate::follow`],
//! one layer up, because they speak the step interface ([`crate::step`]).

mod costmap;
mod free_space;
mod grid;
mod perception;
mod plan;
mod scan_layer;
mod stale_map;
mod tracker;

pub use costmap::{Costmap, Footprint, INSCRIBED, Inflation, LETHAL};
pub use free_space::FreeSpace;
pub(crate) use grid::DIRECTIONS;
pub use grid::{AStar, Grid, SQRT2, ScenCheck, WorldGrid, check_scen, octile};
pub use perception::{MOVER_HITS, MOVER_ID, Perception};
pub use plan::{
    GlobalPath, GlobalPlanner, PlanError, PlanMethod, ReplanReason, VISIBILITY_GRAPH_LIMIT,
    resample,
};
pub use scan_layer::{LayerParams, ScanLayer};
pub use stale_map::{STALE_SCANS, StaleMap};
pub use tracker::{Track, Tracker, TrackerParams};
