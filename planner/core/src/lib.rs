#![warn(missing_docs)]

//! Artificial Potential Field path planning after the survey *Research on Mobile Robot Path
//! Planning Based on Artificial Potential Field and the Optimization of Artificial Potential
//! Field*: the pure, deterministic algorithm core.
//!
//! No IPC and no recording happen here, and the only I/O is reading the scenario, map and
//! parameter files a caller asks for: given the same inputs every function returns the same
//! outputs, so a run in one process and a run split over several processes give the same
//! trajectory. The process stack (`planner-bus`), the Rerun recorder (`planner-record`) and the
//! binaries build on this crate.
//!
//! # Map
//!
//! The modules are layers; each depends only on the ones above it in this table:
//!
//! | module | what it holds |
//! |---|---|
//! | [`params`] | every tunable parameter, with its default and range |
//! | [`world`] | shapes and geometry (parry2d), what a planner knows, scenario and MovingAI files, the true shortest path |
//! | [`field`] | eqs. 1-4 (the fields), eqs. 5-6 (local-minimum detection), the collision-risk judgement |
//! | [`global`] | occupancy grids, the exact A* (jump point search), plans, waypoints |
//! | [`step`] | the interface of one control step: [`Algorithm`], [`Mode`], [`Observation`], [`StepOutput`], [`Event`] |
//! | [`safety`] | section 4.3's speed cap near movers and the shield, applied to every planner's step |
//! | [`track`] | the tracking law: a differential robot's twist from any planner's velocity |
//! | [`escape`] | the [`Escape`](escape::Escape) trait and the survey's escapes: B-APF, IM-APF, Li et al., contour tracing |
//! | [`follow`] | the plan followers: `astar`, Ju et al.'s fusion, eq. 11 (`fusion-dd`), `fusion-lookahead`, `hybrid` |
//! | [`dwa`] | the peer: move_base's DWA (`TrajectoryPlannerROS`), its costmap and navfn |
//! | `machine` | the state machine every algorithm shares: [`Planner`] |
//! | [`sim`] | the closed loop: true world, sensor, metrics, outcomes |
//! | [`verify`] | a trajectory file checked against the true world and the robot's limits, from the file alone |
//! | [`generate`] | the generated suites (`grid15`, `clutter`) |
//! | [`ids`] | validated names of a stack run and its processes (no dependency on the rest) |
//!
//! ```no_run
//! use planner::{Algorithm, Params, Scenario, sim};
//! use planner::sim::StepRecord;
//!
//! let scenario = Scenario::load("launch/scenarios/local-minima/u-trap.toml".as_ref())?;
//! let report = sim::run(&scenario, Algorithm::Contour, &Params::default(), |_: &StepRecord| {});
//! println!("{}: {}", report.algorithm, report.outcome.label());
//! # Ok::<(), planner::world::ScenarioError>(())
//! ```

pub mod dwa;
pub mod escape;
pub mod field;
pub mod follow;
pub mod generate;
pub mod global;
pub mod ids;
mod machine;
pub mod params;
pub mod safety;
pub mod sim;
pub mod step;
pub mod track;
pub mod verify;
pub mod world;

pub use machine::Planner;
pub use params::{Params, ParamsError};
pub use sim::{Outcome, RunReport};
pub use step::{
    Algorithm, Event, FieldReason, GiveUp, Mode, ModeReason, Observation, Placement, PlannerSetup,
    Released, StepOutput, UnknownAlgorithm, VirtualTarget,
};
pub use world::{Scenario, ScenarioError};

/// A wire code that names no variant of its enum.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("unknown {kind} code {code}")]
pub struct UnknownCode {
    /// The enum, e.g. `mode`.
    pub kind: &'static str,
    /// The code that names no variant.
    pub code: u32,
}

/// Implements `TryFrom<u32>` for a `#[repr(u32)]` enum from its variant list, so that a wire
/// code has one definition: the enum's discriminants.
#[macro_export]
macro_rules! wire_codes {
    ($ty:ident { $($variant:ident),+ $(,)? }) => {
        impl TryFrom<u32> for $ty {
            type Error = $crate::UnknownCode;

            fn try_from(code: u32) -> Result<$ty, $crate::UnknownCode> {
                $(if code == $ty::$variant as u32 {
                    return Ok($ty::$variant);
                })+
                Err($crate::UnknownCode { kind: stringify!($ty), code })
            }
        }

        impl From<$ty> for u32 {
            fn from(v: $ty) -> u32 {
                v as u32
            }
        }
    };
}
