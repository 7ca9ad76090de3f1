//! The interface of one control step, shared by every planner: the algorithms and modes by
//! name, what a planner observes ([`Observation`]), what it answers ([`StepOutput`]), the events
//! a step reports, and why a planner gives up.

use glam::DVec2;
use serde::{Deserialize, Serialize};

use crate::field::Criterion;
use crate::global::{GlobalPath, ReplanReason};
use crate::params::Params;
use crate::world::{Body, Bounds, DriveLimits, ObstacleRef, SensedObstacle, Shape, Twist};

/// The algorithms, by their command-line names (serde and, with the `clap` feature, clap use
/// the same names).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Algorithm {
    /// T-APF: eqs. 1-4 only; a detected local minimum ends the run.
    #[serde(rename = "apf")]
    #[cfg_attr(feature = "clap", value(name = "apf"))]
    Apf,
    /// B-APF: a virtual target beside the robot, pulling together with the goal.
    #[serde(rename = "b-apf")]
    #[cfg_attr(feature = "clap", value(name = "b-apf"))]
    BApf,
    /// IM-APF (Hao 2023): collision-risk judgement, evaluated virtual targets at the obstacle
    /// boundary angles, adaptive step.
    #[serde(rename = "im-apf")]
    #[cfg_attr(feature = "clap", value(name = "im-apf"))]
    ImApf,
    /// Li et al.: virtual target at `L = sqrt((lambda a)^2 + (mu b)^2)` from the obstacle, goal
    /// pull suspended until it is reached (eqs. 7-10).
    #[serde(rename = "li-vtp")]
    #[cfg_attr(feature = "clap", value(name = "li-vtp"))]
    LiVtp,
    /// The survey's contour tracing mode (section 4.1).
    #[serde(rename = "contour")]
    #[cfg_attr(feature = "clap", value(name = "contour"))]
    Contour,
    /// The survey's A* baseline: the exact A* path, pruned to key points, followed straight.
    #[serde(rename = "astar")]
    #[cfg_attr(feature = "clap", value(name = "astar"))]
    AStar,
    /// Ju et al.'s A*-APF fusion (section 3.2.2): waypoints in a detection circle attract.
    #[serde(rename = "fusion")]
    #[cfg_attr(feature = "clap", value(name = "fusion"))]
    Fusion,
    /// Fusion with the deviation detection formula (eq. 11) and blocked-path replans.
    #[serde(rename = "fusion-dd")]
    #[cfg_attr(feature = "clap", value(name = "fusion-dd"))]
    FusionDd,
    /// Fusion by a look-ahead point on the A* path (the R1/R2 family).
    #[serde(rename = "fusion-lookahead")]
    #[cfg_attr(feature = "clap", value(name = "fusion-lookahead"))]
    FusionLookahead,
    /// Ours: fusion-dd with look-ahead targets in sight, predicted moving obstacles and
    /// replans as the escape from local minima.
    #[serde(rename = "hybrid")]
    #[cfg_attr(feature = "clap", value(name = "hybrid"))]
    Hybrid,
    /// The peer: the ROS navigation stack's dynamic window approach (`TrajectoryPlannerROS`
    /// with `dwa: true`) on a costmap, with navfn's global plan and move_base's recoveries.
    #[serde(rename = "dwa")]
    #[cfg_attr(feature = "clap", value(name = "dwa"))]
    Dwa,
}

impl Algorithm {
    /// Every algorithm, in report order.
    pub const ALL: [Algorithm; 11] = [
        Algorithm::Apf,
        Algorithm::BApf,
        Algorithm::ImApf,
        Algorithm::LiVtp,
        Algorithm::Contour,
        Algorithm::AStar,
        Algorithm::Fusion,
        Algorithm::FusionDd,
        Algorithm::FusionLookahead,
        Algorithm::Hybrid,
        Algorithm::Dwa,
    ];

    /// Whether `compare` and `bench` run it when no algorithm is named: every one but `dwa`,
    /// the ROS peer, which runs when named (with its own parameter file, e.g.
    /// `launch/params/barn-dwa.toml`).
    pub fn runs_by_default(self) -> bool {
        self != Algorithm::Dwa
    }

    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Algorithm::Apf => "apf",
            Algorithm::BApf => "b-apf",
            Algorithm::ImApf => "im-apf",
            Algorithm::LiVtp => "li-vtp",
            Algorithm::Contour => "contour",
            Algorithm::AStar => "astar",
            Algorithm::Fusion => "fusion",
            Algorithm::FusionDd => "fusion-dd",
            Algorithm::FusionLookahead => "fusion-lookahead",
            Algorithm::Hybrid => "hybrid",
            Algorithm::Dwa => "dwa",
        }
    }

    /// Parses a command-line name.
    pub fn parse(s: &str) -> Option<Algorithm> {
        Algorithm::ALL.into_iter().find(|a| a.name() == s)
    }

    /// Whether the algorithm plans globally with A* (followed by [`crate::follow`]).
    pub fn is_global(self) -> bool {
        matches!(
            self,
            Algorithm::AStar
                | Algorithm::Fusion
                | Algorithm::FusionDd
                | Algorithm::FusionLookahead
                | Algorithm::Hybrid
        )
    }

    /// Whether it replans on deviation (eq. 11) and on a blocked path.
    pub fn replans(self) -> bool {
        matches!(self, Algorithm::FusionDd | Algorithm::Hybrid)
    }

    /// Every name, for error messages: `apf, b-apf, ...`.
    pub fn names() -> String {
        let names: Vec<&str> = Algorithm::ALL.iter().map(|a| a.name()).collect();
        names.join(", ")
    }
}

/// An algorithm name that is not one of [`Algorithm::ALL`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown algorithm `{0}`; expected one of {names}", names = Algorithm::names())]
pub struct UnknownAlgorithm(pub String);

impl std::str::FromStr for Algorithm {
    type Err = UnknownAlgorithm;

    fn from_str(s: &str) -> Result<Algorithm, UnknownAlgorithm> {
        Algorithm::parse(s).ok_or_else(|| UnknownAlgorithm(s.to_string()))
    }
}

impl std::fmt::Display for Algorithm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// What the planner is doing. The discriminants are the mode's code on the wire (0 is "no
/// mode"), read back with `Mode::try_from(code)`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
#[repr(u32)]
pub enum Mode {
    /// Following the potential field.
    Apf = 1,
    /// Heading for a virtual target.
    VirtualTarget = 2,
    /// The direct line is judged clear: repulsion ignored, straight to the goal.
    Direct = 3,
    /// Contour tracing mode: both fields off, following the influence contour.
    Contour = 4,
    /// Following the A* path's key points or a look-ahead target on it.
    Path = 5,
    /// The fused field: goal, path (waypoints or look-ahead point) and obstacles.
    Fusion = 6,
    /// `dwa`: choosing a twist in the dynamic window.
    Window = 7,
    /// `dwa`: backing up, or one of move_base's recoveries.
    Recovery = 8,
}

crate::wire_codes!(Mode {
    Apf,
    VirtualTarget,
    Direct,
    Contour,
    Path,
    Fusion,
    Window,
    Recovery
});

impl Mode {
    /// The label used in reports and recordings.
    pub fn label(self) -> &'static str {
        match self {
            Mode::Apf => "apf",
            Mode::VirtualTarget => "virtual-target",
            Mode::Direct => "direct",
            Mode::Contour => "contour",
            Mode::Path => "path",
            Mode::Fusion => "fusion",
            Mode::Window => "window",
            Mode::Recovery => "recovery",
        }
    }
}

/// Why a planner gave up.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum GiveUp {
    /// Stuck and no escape left.
    LocalMinimum(String),
    /// The goal cannot be reached from here.
    Unreachable(String),
}

/// An active virtual target.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct VirtualTarget {
    /// Where it is.
    pub point: DVec2,
    /// Why it was placed (algorithm and evaluation).
    pub reason: String,
    /// Whether the goal still pulls while it is active.
    pub goal_pulls: bool,
}

/// Why a virtual target was released (`VirtualTargetReleased`'s `reason`; serialised, and
/// shown, as the text in each variant's doc).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Released {
    /// "reached": the robot came within `vt_reach` of it.
    Reached,
    /// "timed out": `vt_timeout_s` passed first.
    TimedOut,
    /// "replanned": a new global plan replaced the plan the target was on.
    Replanned,
    /// "no longer in straight sight": something was sensed on the line to it.
    OutOfSight,
    /// "a moving obstacle is near": the field, with the mover's repulsion, takes over.
    MoverNear,
}

impl Released {
    /// The reason in words, as `--events`, the recordings and the logs show it.
    pub fn text(self) -> &'static str {
        match self {
            Released::Reached => "reached",
            Released::TimedOut => "timed out",
            Released::Replanned => "replanned",
            Released::OutOfSight => "no longer in straight sight",
            Released::MoverNear => "a moving obstacle is near",
        }
    }
}

/// What kind of virtual target was placed (`VirtualTargetPlaced`'s `kind`); its `reason` says
/// why in words, with the evaluation's figures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Placement {
    /// An escape's target at a local minimum or after one was reached while the line stays
    /// blocked: B-APF's side target, IM-APF's evaluated candidate, Li et al.'s eqs. 7-9.
    Escape,
    /// B-APF's next target along the same side, toward its leave condition.
    Chained,
    /// Li et al.: the goal itself, near and in straight sight.
    Goal,
    /// The fusions' escape: a point of the plan in straight sight.
    PlanPoint,
    /// The fusions' escape going on to the next plan point, not yet `rho0` nearer the goal.
    PlanPointOn,
    /// A goal with little room (an obstacle within `rho0` of it for the virtual-target
    /// planners and contour tracing, within `risk_margin` for the fusions): the start of a
    /// straight approach to it
    /// that keeps the goal's own clearance, which the robot reaches in a straight line; from
    /// there, straight to the goal.
    Approach,
}

/// Why an escape left the field on at a local minimum ([`crate::escape::Decision::Field`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FieldReason {
    /// B-APF found no virtual target the robot reaches in a straight line on either side.
    NoTargetEitherSide,
    /// Contour tracing found no influence contour within reach.
    NoContourInReach,
    /// Li et al.: the direct line is clear and no obstacle repels (eq. 6 caught the robot
    /// turning in free space).
    NoObstacleRepelling,
}

impl FieldReason {
    /// The reason in words.
    pub fn text(self) -> &'static str {
        match self {
            FieldReason::NoTargetEitherSide => {
                "b-apf: no virtual target the robot reaches in a straight line on either side; the field goes on"
            }
            FieldReason::NoContourInReach => {
                "local minimum with no influence contour within reach: the field goes on"
            }
            FieldReason::NoObstacleRepelling => {
                "local minimum with a clear direct line and no obstacle repelling: the field goes on"
            }
        }
    }
}

/// Why the mode changed (`ModeChanged`'s `reason`; serialised, and shown, as its text).
#[derive(Debug, Clone, PartialEq)]
pub enum ModeReason {
    /// "virtual target placed".
    TargetPlaced,
    /// "virtual target released".
    TargetReleased,
    /// "virtual target released; the escape is over".
    EscapeOver,
    /// "virtual target released; the direct line is clear".
    LineClear,
    /// "the direct line is blocked again".
    BlockedAgain,
    /// An escape left the field on.
    Field(FieldReason),
    /// An escape's own judgement (a clear direct line, a contour to trace, an obstacle
    /// bypassed), in words with the figures it was judged by.
    Judged(String),
}

impl ModeReason {
    /// The reason in words.
    pub fn text(&self) -> &str {
        match self {
            ModeReason::TargetPlaced => "virtual target placed",
            ModeReason::TargetReleased => "virtual target released",
            ModeReason::EscapeOver => "virtual target released; the escape is over",
            ModeReason::LineClear => "virtual target released; the direct line is clear",
            ModeReason::BlockedAgain => "the direct line is blocked again",
            ModeReason::Field(f) => f.text(),
            ModeReason::Judged(s) => s,
        }
    }
}

/// Display and Serialize as the reason's text.
macro_rules! reason_as_text {
    ($($t:ty),*) => {$(
        impl std::fmt::Display for $t {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str(self.text())
            }
        }
        impl Serialize for $t {
            fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_str(self.text())
            }
        }
    )*};
}
reason_as_text!(Released, FieldReason, ModeReason);

/// Something that happened this step.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "event", rename_all = "kebab-case")]
pub enum Event {
    /// A local minimum was detected (eq. 5, eq. 6 or a stall).
    LocalMinimum {
        /// Which criterion fired.
        criterion: Criterion,
        /// Where the robot was.
        position: DVec2,
    },
    /// A virtual target was placed.
    VirtualTargetPlaced {
        /// Where.
        point: DVec2,
        /// What kind of target.
        kind: Placement,
        /// Why: the algorithm and its evaluation, in words with the figures.
        reason: String,
    },
    /// A virtual target was released.
    VirtualTargetReleased {
        /// Where it was.
        point: DVec2,
        /// Why.
        reason: Released,
    },
    /// The planner's mode changed.
    ModeChanged {
        /// The mode before.
        from: Mode,
        /// The mode after.
        to: Mode,
        /// Why.
        reason: ModeReason,
    },
    /// A* planned (the first plan, or a replan, with its reason).
    Replanned {
        /// Why it planned.
        reason: ReplanReason,
        /// Where the robot was.
        position: DVec2,
        /// The plan's key points.
        key_points: usize,
        /// The plan's length (m).
        length: f64,
    },
    /// A replan found no path; the robot keeps its plan and tries again after
    /// `replan_interval_s`.
    ReplanFailed {
        /// Why it replanned.
        reason: ReplanReason,
        /// Where the robot was.
        position: DVec2,
        /// Why no path was found.
        error: String,
    },
    /// With a laser, the robot's body overlapped what it knows or stood within the shield's
    /// margin of it (a surface it passes close to, marked since the last step) and it backed
    /// off (`safety::back_off`).
    BackedOff {
        /// Where the robot was.
        position: DVec2,
        /// How far the body was inside the shield's margin (m).
        overlap: f64,
    },
    /// A differential footprint wedged where no single move makes room to turn planned a
    /// manoeuvre of several moves out of it (`track::Manoeuvre`).
    Manoeuvre {
        /// Where the robot was.
        position: DVec2,
        /// How many moves (drives along arcs and turns in place), the last turn included.
        moves: usize,
        /// How far it drives (m).
        length: f64,
        /// The clearance each move keeps (m).
        margin: f64,
    },
}

/// The input of one control step.
#[derive(Debug, Clone, Copy)]
pub struct Observation<'a> {
    /// The control step.
    pub step: u64,
    /// The simulated time (s).
    pub time: f64,
    /// The robot's position.
    pub position: DVec2,
    /// The robot's velocity.
    pub velocity: DVec2,
    /// The robot's heading (rad; a differential robot's own, a holonomic robot's direction of
    /// travel).
    pub heading: f64,
    /// A differential robot's twist (zero for a holonomic robot).
    pub twist: Twist,
    /// What the shape sensor reports this step (empty with a laser).
    pub obstacles: &'a [SensedObstacle],
    /// With a laser (`[sensor] kind = "laser"`), this step's scan: the planner's perception
    /// ([`crate::global::Perception`]) turns it into the obstacles it knows, in place of
    /// `obstacles`.
    pub scan: Option<crate::world::laser::Scan<'a>>,
}

/// The output of one control step: the command and everything a recording shows.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StepOutput {
    /// The commanded velocity (m/s; for a differential robot, its commanded forward speed
    /// along its heading).
    pub velocity: DVec2,
    /// A differential robot's command: the tracking law's twist ([`crate::track`]); `None`
    /// for a holonomic robot.
    pub twist: Option<Twist>,
    /// The mode the step ran in.
    pub mode: Option<Mode>,
    /// Set when the planner gives up: the run ends with it.
    pub give_up: Option<GiveUp>,
    /// The attractive force (eqs. 1, 3, or eq. 10 toward a virtual target).
    pub f_att: DVec2,
    /// The sum of the repulsive forces (eq. 4).
    pub f_rep: DVec2,
    /// The resultant that drove this step (zero in contour mode, where no field acts).
    pub f_total: DVec2,
    /// Each obstacle's repulsive force.
    pub rep_terms: Vec<(ObstacleRef, DVec2)>,
    /// The active virtual target.
    pub virtual_target: Option<VirtualTarget>,
    /// The influence contour ahead while contour tracing mode is on.
    pub contour: Vec<DVec2>,
    /// What happened this step.
    pub events: Vec<Event>,
    /// Clearance from the robot's disc to the nearest obstacle within `rho0`.
    pub clearance: f64,
    /// The new global plan, on the steps that planned.
    pub path: Option<GlobalPath>,
    /// Fusion: the waypoints inside the detection circle that attracted this step.
    pub attracting: Vec<DVec2>,
    /// Fusion-lookahead and hybrid: the look-ahead target of this step.
    pub lookahead: Option<DVec2>,
    /// The key-point segment of the plan the robot is on.
    pub path_segment: Option<usize>,
}

/// What every planner is set up with before the first step.
#[derive(Debug, Clone)]
pub struct PlannerSetup {
    /// The world's walls.
    pub bounds: Bounds,
    /// Known from the start (the scenario's grid).
    pub static_map: Vec<Shape>,
    /// The goal.
    pub goal: DVec2,
    /// The static map's cell size (m) when it comes from a grid map (a MovingAI or ROS map):
    /// the A* planners plan on its cells. `None`: `grid_resolution`.
    pub map_cell: Option<f64>,
    /// The robot disc's radius (m); with a footprint, the circle that covers it.
    pub radius: f64,
    /// The footprint polygon in the robot frame (x forward), if the robot has one.
    pub footprint: Option<Vec<DVec2>>,
    /// The top speed (m/s).
    pub max_speed: f64,
    /// Reached within this distance of the goal (m).
    pub goal_tolerance: f64,
    /// The control period (s).
    pub dt: f64,
    /// A differential robot's limits (`None`: holonomic). With them, every planner's
    /// velocity becomes a twist through [`crate::track`].
    pub drive: Option<DriveLimits>,
    /// The parameters.
    pub params: Params,
}

impl PlannerSetup {
    /// The robot's body facing `heading`: its footprint if it has one, else its disc. Every
    /// planner's clearance and check goes through it.
    pub fn body(&self, heading: f64) -> Body<'_> {
        Body {
            radius: self.radius,
            footprint: self.footprint.as_deref(),
            heading,
        }
    }
}
