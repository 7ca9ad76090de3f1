//! The planners: one state machine shared by every algorithm of the survey, each algorithm
//! choosing its own escape when a local minimum is detected. A planner is pure: it sees only
//! its [`Observation`] and returns a [`StepOutput`]; the same inputs give the same outputs.

use glam::DVec2;
use serde::Serialize;

use crate::apf::{self, Repulsion};
use crate::env::{Environment, ObstacleRef, SensedObstacle};
use crate::fusion::Global;
use crate::geometry::{Bounds, Shape};
use crate::global::{GlobalPath, GlobalPlanner, ReplanReason};
use crate::minimum::{Criterion, MinimumDetector};
use crate::params::Params;
use crate::risk::{self, Risk};
use crate::{bapf, contour, imapf, li_vtp};

/// The algorithms, by their command-line names.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub enum Algorithm {
    /// T-APF: eqs. 1-4 only; a detected local minimum ends the run.
    #[serde(rename = "apf")]
    Apf,
    /// B-APF: a virtual target beside the robot, pulling together with the goal.
    #[serde(rename = "b-apf")]
    BApf,
    /// IM-APF (Hao 2023): collision-risk judgement, evaluated virtual targets at the obstacle
    /// boundary angles, adaptive step.
    #[serde(rename = "im-apf")]
    ImApf,
    /// Li et al.: virtual target at `L = sqrt((lambda a)^2 + (mu b)^2)` from the obstacle, goal
    /// pull suspended until it is reached (eqs. 7-10).
    #[serde(rename = "li-vtp")]
    LiVtp,
    /// The survey's contour tracing mode (section 4.1).
    #[serde(rename = "contour")]
    Contour,
    /// The survey's A* baseline: the exact A* path, pruned to key points, followed straight.
    #[serde(rename = "astar")]
    AStar,
    /// Ju et al.'s A*-APF fusion (section 3.2.2): waypoints in a detection circle attract.
    #[serde(rename = "fusion")]
    Fusion,
    /// Fusion with the deviation detection formula (eq. 11) and blocked-path replans.
    #[serde(rename = "fusion-dd")]
    FusionDd,
    /// Fusion by a look-ahead point on the A* path (the R1/R2 family).
    #[serde(rename = "fusion-lookahead")]
    FusionLookahead,
    /// Ours: fusion-dd with look-ahead targets in sight, predicted moving obstacles and
    /// replans as the escape from local minima.
    #[serde(rename = "hybrid")]
    Hybrid,
}

impl Algorithm {
    /// Every algorithm, in report order.
    pub const ALL: [Algorithm; 10] = [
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
    ];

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
        }
    }

    /// Parses a command-line name.
    pub fn parse(s: &str) -> Option<Algorithm> {
        Algorithm::ALL.into_iter().find(|a| a.name() == s)
    }
}

impl std::fmt::Display for Algorithm {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// What the planner is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// Following the potential field.
    Apf,
    /// Heading for a virtual target.
    VirtualTarget,
    /// The direct line is judged clear: repulsion ignored, straight to the goal.
    Direct,
    /// Contour tracing mode: both fields off, following the influence contour.
    Contour,
    /// Following the A* path's key points or a look-ahead target on it.
    Path,
    /// The fused field: goal, path (waypoints or look-ahead point) and obstacles.
    Fusion,
}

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
    pub point: DVec2,
    /// Why it was placed (algorithm and evaluation).
    pub reason: String,
    /// Whether the goal still pulls while it is active.
    pub goal_pulls: bool,
}

/// Something that happened this step.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "event", rename_all = "kebab-case")]
pub enum Event {
    LocalMinimum {
        criterion: Criterion,
        position: DVec2,
    },
    VirtualTargetPlaced {
        point: DVec2,
        reason: String,
    },
    VirtualTargetReleased {
        point: DVec2,
        reason: String,
    },
    ModeChanged {
        from: Mode,
        to: Mode,
        reason: String,
    },
    /// A* planned (the first plan, or a replan, with its reason).
    Replanned {
        reason: ReplanReason,
        position: DVec2,
        key_points: usize,
        length: f64,
    },
}

/// The input of one control step.
#[derive(Debug, Clone, Copy)]
pub struct Observation<'a> {
    pub step: u64,
    pub time: f64,
    pub position: DVec2,
    pub velocity: DVec2,
    pub obstacles: &'a [SensedObstacle],
}

/// The output of one control step: the command and everything a recording shows.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StepOutput {
    pub velocity: DVec2,
    pub mode: Option<Mode>,
    pub give_up: Option<GiveUp>,
    pub f_att: DVec2,
    pub f_rep: DVec2,
    /// The resultant that drove this step (zero in contour mode, where no field acts).
    pub f_total: DVec2,
    pub rep_terms: Vec<(ObstacleRef, DVec2)>,
    pub virtual_target: Option<VirtualTarget>,
    /// The influence contour ahead while contour tracing mode is on.
    pub contour: Vec<DVec2>,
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
    pub bounds: Bounds,
    /// Known from the start (the scenario's grid).
    pub static_map: Vec<Shape>,
    pub goal: DVec2,
    pub radius: f64,
    pub max_speed: f64,
    pub goal_tolerance: f64,
    pub dt: f64,
    pub params: Params,
}

#[derive(Debug, Clone)]
pub(crate) enum State {
    Apf,
    Direct,
    Target {
        vt: VirtualTarget,
        placed_at: f64,
        /// Li: the pull toward it is conical (eq. 10) and the goal's is suspended.
        conical: bool,
        /// On reaching it, judge the risk again and chain another target if still blocked.
        chain: bool,
        /// A way out of a trap: on reaching it, place the next target by this group at once.
        then_group: Option<Vec<ObstacleRef>>,
    },
    Contour(contour::Tracing),
    /// The A*-based planners (their state is in [`Planner::global`]).
    Follow,
}

/// The planner of one run.
#[derive(Debug, Clone)]
pub struct Planner {
    pub(crate) setup: PlannerSetup,
    pub(crate) env: Environment,
    pub(crate) algorithm: Algorithm,
    detector: MinimumDetector,
    pub(crate) state: State,
    escapes: u32,
    /// Where minima were detected (escapes avoid leading back to them).
    pub(crate) minima: Vec<DVec2>,
    pub(crate) bapf_level: u32,
    /// Obstacles bypassed in contour tracing mode, whose repulsion is disregarded while they
    /// stay off the direct line.
    ignored: Vec<ObstacleRef>,
    /// The global plan of the A*-based planners.
    pub(crate) global: Option<Box<Global>>,
}

/// The context an escape decides in.
pub(crate) struct Ctx<'a> {
    pub x: DVec2,
    pub goal: DVec2,
    pub radius: f64,
    pub p: &'a Params,
    pub env: &'a Environment,
    pub rep: &'a Repulsion,
}

impl Planner {
    /// A planner for `algorithm`.
    pub fn new(algorithm: Algorithm, setup: PlannerSetup) -> Planner {
        let p = &setup.params;
        let window = (p.window_s / setup.dt).round().max(2.0) as usize;
        let detector = MinimumDetector::new(p.eps, p.alpha, window, p.min_window_travel);
        let env = Environment::new(setup.bounds, setup.static_map.clone());
        let global = algorithm.is_global().then(|| {
            Box::new(Global::new(GlobalPlanner::new(
                setup.bounds,
                &setup.static_map,
                setup.radius,
                p,
            )))
        });
        let state = if algorithm.is_global() {
            State::Follow
        } else {
            State::Apf
        };
        Planner {
            setup,
            env,
            algorithm,
            detector,
            state,
            escapes: 0,
            minima: Vec::new(),
            bapf_level: 0,
            ignored: Vec::new(),
            global,
        }
    }

    /// The algorithm.
    pub fn algorithm(&self) -> Algorithm {
        self.algorithm
    }

    /// The current mode.
    pub fn mode(&self) -> Mode {
        match self.state {
            State::Apf => Mode::Apf,
            State::Direct => Mode::Direct,
            State::Target { .. } => Mode::VirtualTarget,
            State::Contour(_) => Mode::Contour,
            State::Follow => match self.algorithm {
                Algorithm::Fusion | Algorithm::FusionDd | Algorithm::FusionLookahead => {
                    Mode::Fusion
                }
                _ => Mode::Path,
            },
        }
    }

    /// One control step.
    pub fn step(&mut self, obs: &Observation) -> StepOutput {
        let mut out = StepOutput::default();
        self.step_into(obs, &mut out);
        out
    }

    /// One control step, writing into `out` (cleared first) to reuse its buffers.
    pub fn step_into(&mut self, obs: &Observation, out: &mut StepOutput) {
        out.events.clear();
        out.rep_terms.clear();
        out.contour.clear();
        out.give_up = None;
        out.virtual_target = None;
        out.path = None;
        out.attracting.clear();
        out.lookahead = None;
        out.path_segment = None;
        self.env.set_sensed(obs.obstacles);
        let x = obs.position;
        let p = self.setup.params;
        let goal = self.setup.goal;
        let r = self.setup.radius;
        if !self.ignored.is_empty() {
            // A bypassed obstacle that comes back onto the direct line repels again.
            if let Risk::Blocked(b) = risk::judge(&self.env, x, goal, r, p.risk_margin) {
                self.ignored.retain(|i| !b.contains(i));
            }
        }
        let ignored = &self.ignored;
        let rep = apf::repulsion(&self.env, x, r, &p, |o| !ignored.contains(&o));
        out.f_att = apf::attractive_force(p.k_att, x, goal);
        out.clearance = rep.min_clearance;

        // A minimum changes the state, and the new state steers this very step.
        let near_goal = (x - goal).length() <= p.goal_guard.max(self.setup.goal_tolerance);
        let result = if self.algorithm.is_global() {
            self.step_global(obs, &rep, out)
                .and_then(|v| self.global_minimum(obs, near_goal, v, out))
        } else {
            self.local_step(obs, &rep, near_goal, out)
        };
        let velocity = match result {
            Ok(v) => v,
            Err(g) => {
                out.give_up = Some(g);
                DVec2::ZERO
            }
        };
        out.mode = Some(self.mode());
        if !matches!(self.algorithm, Algorithm::AStar | Algorithm::Hybrid) {
            // The A* follower and the hybrid use no repulsive field.
            out.rep_terms.extend_from_slice(&rep.terms);
            out.f_rep = rep.total;
        } else {
            out.f_rep = DVec2::ZERO;
        }
        if let State::Target { vt, .. } = &self.state {
            out.virtual_target = Some(vt.clone());
        }
        // Never command a non-finite or over-speed velocity.
        out.velocity = if velocity.is_finite() {
            velocity.clamp_length_max(self.setup.max_speed)
        } else {
            DVec2::ZERO
        };
    }

    /// Local-minimum detection for the A*-based planners: fusion has no escape (the survey's
    /// baseline); the hybrid replans around what holds it.
    fn global_minimum(
        &mut self,
        obs: &Observation,
        near_goal: bool,
        v: DVec2,
        out: &mut StepOutput,
    ) -> Result<DVec2, GiveUp> {
        if near_goal || self.algorithm == Algorithm::AStar {
            return Ok(v);
        }
        let Some(criterion) = self.detector.update(obs.position, out.f_total.length()) else {
            return Ok(v);
        };
        self.detector.reset();
        self.minima.push(obs.position);
        out.events.push(Event::LocalMinimum {
            criterion,
            position: obs.position,
        });
        if self.algorithm != Algorithm::Hybrid {
            return Err(GiveUp::LocalMinimum(format!(
                "{} has no escape from a local minimum",
                self.algorithm
            )));
        }
        self.spend_escape()?;
        self.replan(obs, ReplanReason::Stuck, out)?;
        Ok(v)
    }

    /// One step of the purely local planners.
    fn local_step(
        &mut self,
        obs: &Observation,
        rep: &Repulsion,
        near_goal: bool,
        out: &mut StepOutput,
    ) -> Result<DVec2, GiveUp> {
        let x = obs.position;
        self.steer(obs, rep, out).and_then(|v| {
            if near_goal || matches!(self.state, State::Contour(_)) {
                return Ok(v);
            }
            let Some(criterion) = self.detector.update(x, out.f_total.length()) else {
                return Ok(v);
            };
            self.detector.reset();
            self.minima.push(x);
            out.events.push(Event::LocalMinimum {
                criterion,
                position: x,
            });
            self.on_minimum(obs, rep, out)?;
            self.steer(obs, rep, out)
        })
    }

    fn ctx<'a>(&'a self, obs: &Observation, rep: &'a Repulsion) -> Ctx<'a> {
        Ctx {
            x: obs.position,
            goal: self.setup.goal,
            radius: self.setup.radius,
            p: &self.setup.params,
            env: &self.env,
            rep,
        }
    }

    fn set_state(&mut self, to: State, reason: &str, out: &mut StepOutput) {
        let from = self.mode();
        self.state = to;
        let to = self.mode();
        if from != to {
            out.events.push(Event::ModeChanged {
                from,
                to,
                reason: reason.to_string(),
            });
        }
    }

    fn speed_cap(&self, clearance: f64) -> f64 {
        let p = &self.setup.params;
        match self.algorithm {
            // IM-APF's adaptive step: slower near obstacles, full speed in free space.
            Algorithm::ImApf => {
                self.setup.max_speed * (clearance / p.rho0).clamp(p.adaptive_min, 1.0)
            }
            _ => self.setup.max_speed,
        }
    }

    fn follow(&self, f: DVec2, clearance: f64) -> DVec2 {
        let speed = (self.setup.params.force_to_speed * f.length()).min(self.speed_cap(clearance));
        f.normalize_or_zero() * speed
    }

    /// The velocity of this step in the current state; may change state (targets released,
    /// direct line blocked again, contour exits).
    fn steer(
        &mut self,
        obs: &Observation,
        rep: &Repulsion,
        out: &mut StepOutput,
    ) -> Result<DVec2, GiveUp> {
        let x = obs.position;
        let p = self.setup.params;
        let goal = self.setup.goal;
        let r = self.setup.radius;
        // Match on a borrow and copy out only what each arm needs: this runs every control
        // step, and a contour state holds the whole traced polyline.
        match &self.state {
            State::Apf | State::Follow => {
                out.f_total = out.f_att + rep.total;
                Ok(self.follow(out.f_total, rep.min_clearance))
            }
            State::Direct => {
                if !self.env.sweep_free(x, goal, r, p.risk_margin) {
                    self.set_state(State::Apf, "the direct line is blocked again", out);
                    out.f_total = out.f_att + rep.total;
                } else {
                    out.f_total = out.f_att;
                }
                Ok(self.follow(out.f_total, rep.min_clearance))
            }
            State::Target {
                vt,
                placed_at,
                conical,
                chain,
                then_group,
            } => {
                let (point, conical, chain) = (vt.point, *conical, *chain);
                let d = (point - x).length();
                let reached = d <= p.vt_reach;
                if reached || obs.time - placed_at > p.vt_timeout_s {
                    let way_out = then_group.clone().filter(|_| reached);
                    out.events.push(Event::VirtualTargetReleased {
                        point,
                        reason: if reached { "reached" } else { "timed out" }.to_string(),
                    });
                    self.detector.reset();
                    match way_out {
                        Some(group) => {
                            self.place_target(obs, rep, &group, "chained after the way out", out)?
                        }
                        None => self.after_target(obs, rep, chain, out)?,
                    }
                    return self.steer(obs, rep, out);
                }
                let toward = (point - x) / d;
                out.f_total = if conical {
                    // Eq. 10: U = k_vir |x - x_vt|, a pull of constant magnitude k_vir; the
                    // goal's pull is suspended until the target is reached.
                    p.k_vir * toward + rep.total
                } else {
                    out.f_att + p.vt_gain * out.f_att.length().max(p.k_att) * toward + rep.total
                };
                Ok(self.follow(out.f_total, rep.min_clearance))
            }
            State::Contour(tracing) => {
                match risk::judge(&self.env, x, goal, r, p.risk_margin) {
                    Risk::Clear => {
                        self.set_state(
                            State::Direct,
                            "the direct line is clear and wide enough",
                            out,
                        );
                        return self.steer(obs, rep, out);
                    }
                    Risk::Blocked(b) if !b.iter().any(|o| tracing.group.contains(o)) => {
                        // The traced obstacle is off the direct line, which is wide enough past
                        // it: leave the mode, disregard its repulsion, restore the goal's pull.
                        self.ignored = tracing.group.clone();
                        self.set_state(
                            State::Apf,
                            "the traced obstacle is off the direct line: bypassed",
                            out,
                        );
                        out.f_total = out.f_att + rep.total;
                        return Ok(self.follow(out.f_total, rep.min_clearance));
                    }
                    Risk::Blocked(_) => {}
                }
                out.f_total = DVec2::ZERO;
                let (speed, dt) = (self.setup.max_speed, self.setup.dt);
                let State::Contour(tracing) = &mut self.state else {
                    return Ok(DVec2::ZERO);
                };
                let v = tracing.advance(&self.env, x, r, &p, speed, dt)?;
                out.contour.extend_from_slice(&tracing.preview);
                Ok(v)
            }
        }
    }

    /// A virtual target was reached or timed out: judge what comes next.
    fn after_target(
        &mut self,
        obs: &Observation,
        rep: &Repulsion,
        chain: bool,
        out: &mut StepOutput,
    ) -> Result<(), GiveUp> {
        if !chain {
            self.set_state(State::Apf, "virtual target released", out);
            return Ok(());
        }
        let p = &self.setup.params;
        match risk::judge(
            &self.env,
            obs.position,
            self.setup.goal,
            self.setup.radius,
            p.risk_margin,
        ) {
            Risk::Clear => {
                let next = if self.algorithm == Algorithm::ImApf {
                    State::Direct
                } else {
                    State::Apf
                };
                self.set_state(
                    next,
                    "virtual target released; the direct line is clear",
                    out,
                );
                Ok(())
            }
            Risk::Blocked(blockers) => {
                // Still blocked: iterate the judgement and place the next target.
                self.place_target(
                    obs,
                    rep,
                    &blockers,
                    "chained: the direct line is still blocked",
                    out,
                )
            }
        }
    }

    fn spend_escape(&mut self) -> Result<(), GiveUp> {
        if self.escapes >= self.setup.params.max_escapes {
            return Err(GiveUp::LocalMinimum(format!(
                "still stuck after {} escapes (max_escapes)",
                self.escapes
            )));
        }
        self.escapes += 1;
        Ok(())
    }

    fn place_target(
        &mut self,
        obs: &Observation,
        rep: &Repulsion,
        blockers: &[ObstacleRef],
        why: &str,
        out: &mut StepOutput,
    ) -> Result<(), GiveUp> {
        self.spend_escape()?;
        let ctx = self.ctx(obs, rep);
        let (placed, conical) = match self.algorithm {
            Algorithm::ImApf => (
                imapf::evaluate_targets(&ctx, blockers, &self.minima).map(|(p, r)| (p, r, None)),
                false,
            ),
            Algorithm::LiVtp => (li_vtp::place(&ctx, blockers, &self.minima), true),
            _ => (None, false),
        };
        let Some((point, reason, then_group)) = placed else {
            return Err(GiveUp::LocalMinimum(format!(
                "{}: no feasible virtual target ({why})",
                self.algorithm
            )));
        };
        let reason = format!("{why}; {reason}");
        self.activate_target(point, reason, obs.time, conical, then_group, out);
        Ok(())
    }

    /// Makes `point` the active virtual target. `conical`: Li's target (eq. 10, goal pull
    /// suspended); B-APF's targets are not chained, IM-APF's and Li's are.
    fn activate_target(
        &mut self,
        point: DVec2,
        reason: String,
        time: f64,
        conical: bool,
        then_group: Option<Vec<ObstacleRef>>,
        out: &mut StepOutput,
    ) {
        out.events.push(Event::VirtualTargetPlaced {
            point,
            reason: reason.clone(),
        });
        self.set_state(
            State::Target {
                vt: VirtualTarget {
                    point,
                    reason,
                    goal_pulls: !conical,
                },
                placed_at: time,
                conical,
                chain: self.algorithm != Algorithm::BApf,
                then_group,
            },
            "virtual target placed",
            out,
        );
    }

    /// A local minimum was detected: the algorithm's escape.
    fn on_minimum(
        &mut self,
        obs: &Observation,
        rep: &Repulsion,
        out: &mut StepOutput,
    ) -> Result<(), GiveUp> {
        let p = self.setup.params;
        let x = obs.position;
        let goal = self.setup.goal;
        let r = self.setup.radius;
        match self.algorithm {
            Algorithm::Apf => Err(GiveUp::LocalMinimum(
                "T-APF has no escape from a local minimum".into(),
            )),
            // Handled in `global_minimum`; never reached.
            Algorithm::AStar
            | Algorithm::Fusion
            | Algorithm::FusionDd
            | Algorithm::FusionLookahead
            | Algorithm::Hybrid => Err(GiveUp::LocalMinimum(format!(
                "{} has no local escape",
                self.algorithm
            ))),
            Algorithm::BApf => {
                self.spend_escape()?;
                let repeated = self.minima.len() >= 2
                    && (self.minima[self.minima.len() - 2] - x).length() < 1.5 * p.vt_distance;
                self.bapf_level = if repeated { self.bapf_level + 1 } else { 0 };
                let ctx = self.ctx(obs, rep);
                let (point, reason) = bapf::place(&ctx, self.bapf_level);
                self.activate_target(point, reason, obs.time, false, None, out);
                Ok(())
            }
            Algorithm::ImApf | Algorithm::LiVtp => {
                let judged = risk::judge(&self.env, x, goal, r, p.risk_margin);
                match (self.algorithm, judged) {
                    (Algorithm::ImApf, Risk::Clear) => {
                        self.spend_escape()?;
                        self.set_state(State::Direct, "local minimum, no collision risk on the direct line: repulsion ignored", out);
                        Ok(())
                    }
                    (_, Risk::Clear) => {
                        // Li: the direct line is clear, yet the fields balance: blame every
                        // obstacle that repels here (the group that holds the robot back).
                        let mut blame: Vec<ObstacleRef> = rep
                            .terms
                            .iter()
                            .map(|(r, _)| *r)
                            .filter(|r| !matches!(r, ObstacleRef::Wall(_)))
                            .collect();
                        blame.sort_unstable();
                        blame.dedup();
                        if blame.is_empty() {
                            return Err(GiveUp::LocalMinimum(
                                "stuck with no obstacle to place a virtual target by".into(),
                            ));
                        }
                        self.place_target(obs, rep, &blame, "local minimum", out)
                    }
                    (_, Risk::Blocked(blockers)) => self.place_target(
                        obs,
                        rep,
                        &blockers,
                        "local minimum with collision risk on the direct line",
                        out,
                    ),
                }
            }
            Algorithm::Contour => {
                self.spend_escape()?;
                match risk::judge(&self.env, x, goal, r, p.risk_margin) {
                    Risk::Clear => {
                        self.set_state(
                            State::Direct,
                            "local minimum; the obstacle is off the direct line and the gap is wide enough: repulsion ignored",
                            out,
                        );
                        Ok(())
                    }
                    Risk::Blocked(blockers) => {
                        self.ignored.clear();
                        // Trace the first obstacle on the direct line (with what touches it),
                        // not everything the line meets farther on.
                        let first = self.env.first_along(&blockers, x);
                        let group = self.env.cluster(
                            &first,
                            2.0 * r + p.risk_margin,
                            x,
                            (goal - x).length() + p.rho0,
                        );
                        let tracing = contour::Tracing::start(
                            &self.env,
                            x,
                            goal,
                            r,
                            &p,
                            self.setup.max_speed,
                            self.setup.dt,
                            group,
                        )?;
                        let why = format!(
                            "local minimum with an obstacle on the direct line: tracing the influence contour {} (A*-style estimate {:.2} m vs {:.2} m)",
                            if tracing.direction > 0.0 {
                                "counter-clockwise"
                            } else {
                                "clockwise"
                            },
                            tracing.chosen_cost,
                            tracing.other_cost
                        );
                        self.set_state(State::Contour(tracing), &why, out);
                        Ok(())
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn planner(algorithm: Algorithm) -> Planner {
        Planner::new(
            algorithm,
            PlannerSetup {
                bounds: Bounds {
                    min: DVec2::ZERO,
                    max: DVec2::new(100.0, 100.0),
                },
                static_map: Vec::new(),
                goal: DVec2::new(90.0, 50.0),
                radius: 0.25,
                max_speed: 1.0,
                goal_tolerance: 0.1,
                dt: 0.05,
                params: Params::default(),
            },
        )
    }

    fn target(point: DVec2, conical: bool) -> State {
        State::Target {
            vt: VirtualTarget {
                point,
                reason: "test".into(),
                goal_pulls: !conical,
            },
            placed_at: 0.0,
            conical,
            chain: true,
            then_group: None,
        }
    }

    fn step(p: &mut Planner, x: DVec2) -> StepOutput {
        p.step(&Observation {
            step: 0,
            time: 0.0,
            position: x,
            velocity: DVec2::ZERO,
            obstacles: &[],
        })
    }

    #[test]
    fn li_target_pulls_with_eq10_and_suspends_the_goal() {
        // Far from everything: no repulsion, so the resultant is the target's pull alone.
        let mut p = planner(Algorithm::LiVtp);
        let x = DVec2::new(50.0, 50.0);
        let vt = DVec2::new(50.0, 60.0);
        p.state = target(vt, true);
        let out = step(&mut p, x);
        // Eq. 10: U = k_vir |x - x_vt| pulls with magnitude k_vir toward the target; the goal
        // (at +x) adds nothing while the target is active.
        let expected = Params::default().k_vir * DVec2::Y;
        assert!((out.f_total - expected).length() < 1e-12, "{}", out.f_total);
        assert_eq!(out.mode, Some(Mode::VirtualTarget));
        assert_eq!(out.virtual_target.map(|v| v.goal_pulls), Some(false));
    }

    #[test]
    fn virtual_target_of_hao_pulls_together_with_the_goal() {
        let mut p = planner(Algorithm::ImApf);
        let x = DVec2::new(50.0, 50.0);
        p.state = target(DVec2::new(50.0, 60.0), false);
        let out = step(&mut p, x);
        let pr = Params::default();
        let f_att = apf::attractive_force(pr.k_att, x, DVec2::new(90.0, 50.0));
        let expected = f_att + pr.vt_gain * f_att.length() * DVec2::Y;
        assert!((out.f_total - expected).length() < 1e-9, "{}", out.f_total);
        assert!(out.f_total.x > 0.0 && out.f_total.y > 0.0, "both pulls act");
    }

    #[test]
    fn a_reached_target_is_released() {
        let mut p = planner(Algorithm::BApf);
        let x = DVec2::new(50.0, 50.0);
        p.state = target(x + DVec2::new(0.1, 0.0), false);
        let out = step(&mut p, x);
        assert!(out.events.iter().any(
            |e| matches!(e, Event::VirtualTargetReleased { reason, .. } if reason == "reached")
        ));
        assert_eq!(out.mode, Some(Mode::Apf));
    }
}
