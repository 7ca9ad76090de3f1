//! The world the planners run in: shapes and their geometry, what a planner knows of the world,
//! scenario files, MovingAI map files, and the true shortest path every trajectory is held to.
//!
//! | idea | submodule | main items |
//! |---|---|---|
//! | bearings at a laser's rate: a fast arctangent, exact beam lookups | [`angle`] | [`angle::atan2`], [`angle::BeamLookup`] |
//! | shapes, clearances, sweeps, the spatial index (parry2d, `f64`) | `geometry` | [`Shape`], [`Geom`], [`Bounds`], [`GridIndex`] |
//! | what the planner knows: walls, static map, sensed obstacles | `env` | [`Environment`], [`SensedObstacle`], [`ObstacleRef`] |
//! | the robot's body as the planners check it: a disc, or a footprint at a heading | `body` | [`Body`] |
//! | scenario files (`docs/scenario-format.md`), validated | `scenario` | [`Scenario`], [`ScenarioError`] |
//! | MovingAI `.map` and `.scen` files | `movingai` | [`GridMap`], [`ScenProblem`], [`load_scen`] |
//! | ROS map_server occupancy grids (YAML + PGM/PNG), Nav2's loading rules | [`rosmap`] | [`rosmap::OccupancyGrid`] |
//! | the exact optimum: the tangent visibility graph of the disc robot | `optimal` | [`shortest_path`] |
//! | Gazebo SDF worlds as obstacles | [`sdf`] | [`sdf::load`], [`sdf::SdfWorld`] |
//! | the BARN benchmark: task, reference paths (`.npy`), metric | [`barn`] | [`barn::metric`] |
//! | the differential drive: its limits and its exact arcs | [`unicycle`] | [`Twist`], [`unicycle::arc`], [`DriveLimits`] |
//! | a planar laser scanner: ray casting against the true world (`sensor_msgs/LaserScan`'s geometry) | [`laser`] | [`laser::Laser`], [`laser::LaserSpec`] |
//!
//! This is the bottom layer of the crate: it depends on nothing else in it.

pub mod angle;
pub mod barn;
mod body;
mod env;
mod geometry;
pub mod laser;
mod movingai;
mod optimal;
pub mod rosmap;
mod scenario;
pub mod sdf;
pub mod unicycle;

pub use body::{Body, TURN_SLACK};
pub use env::{Environment, GUARD_MARGIN, ObstacleRef, SensedObstacle};
pub(crate) use geometry::walk_cells;
pub use geometry::{Aabb, Bounds, Geom, GridIndex, Separation, Shape};
pub use movingai::{GridFileError, GridMap, SCEN_TOLERANCE, ScenProblem, load_scen};
pub use optimal::{OptimalPath, full_graph_shortest_length, shortest_path};
pub use scenario::{
    BarnSpec, Drive, DriveLimits, GridSpec, MAX_POLYGON_VERTICES, MAX_WORLD_EXTENT, Motion,
    ObstacleSpec, RobotSpec, Scenario, ScenarioError, SensorSpec, SimSpec, convex_ccw,
    inscribed_radius,
};
pub use unicycle::Twist;
