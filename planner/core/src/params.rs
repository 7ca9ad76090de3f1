//! Planner parameters: every tunable with its documented default, overridable per run from a
//! TOML file (`--params FILE`) or `--set key=value` on the command line.

use serde::{Deserialize, Serialize};

/// All planner parameters. Units: metres, seconds, newtons of "virtual force" (the fields are
/// dimensionless potentials; the commanded speed is `force_to_speed * |F|`, capped).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Params {
    /// `k`, attractive gain of eqs. 1 and 3.
    pub k_att: f64,
    /// `eta`, repulsive gain of eqs. 2 and 4.
    pub eta: f64,
    /// `rho0`, the influence range of the repulsive field (m of clearance).
    pub rho0: f64,
    /// Clearances below this are treated as this when computing the 1/rho terms (m).
    pub rho_min: f64,
    /// Commanded speed per unit of resultant force (m/s per unit), capped by `max_speed`.
    pub force_to_speed: f64,
    /// `eps` of eq. 5: a resultant force below this is a local minimum.
    pub eps: f64,
    /// `alpha` of eq. 6: displacement below `alpha * s_a` over the window is a local minimum.
    pub alpha: f64,
    /// Length of the eq. 6 window (s of travel history).
    pub window_s: f64,
    /// Eq. 6 is judged only once the robot travelled at least this far in the window (m).
    pub min_window_travel: f64,
    /// Ge and Cui (2000): the repulsive potential is scaled by `(|x - x_d| / goal_radius)^n`
    /// near the goal, so that goals within `rho0` of obstacles stay reachable; this is `n`
    /// (0 switches it off). Every algorithm but `apf` (the traditional method) uses it.
    pub goal_power: f64,
    /// Ge and Cui: the distance from the goal within which the repulsion is scaled (m).
    pub goal_radius: f64,
    /// Local-minimum escapes allowed per run before the planner gives up (`local_minimum`).
    pub max_escapes: u32,
    /// Extra clearance demanded by the collision-risk judgement's corridor test (m).
    pub risk_margin: f64,
    /// The virtual targets' reach (m): B-APF places its target `vt_distance (1 + level)` from
    /// the robot at escalation level `level` and chains targets `vt_distance` apart; IM-APF's
    /// ring candidates lie at half, once and twice it; earlier minima and reached targets
    /// within it count as revisits; Li et al. take the goal itself as the target within twice
    /// it.
    pub vt_distance: f64,
    /// Pull of a B-APF / IM-APF virtual target, as a multiple of the goal's pull (> 1 dominates).
    pub vt_gain: f64,
    /// A virtual target counts as reached within this distance (m).
    pub vt_reach: f64,
    /// A safety net: a virtual target not reached after this long is released anyway, and the
    /// release event says "timed out" (s). Li et al.'s goal pull stays suspended until then.
    pub vt_timeout_s: f64,
    /// IM-APF: angle beyond an obstacle boundary angle at which candidates are placed (deg).
    pub boundary_margin_deg: f64,
    /// IM-APF: weight of the turn angle (rad) in the virtual-target evaluation (m per rad).
    pub turn_weight: f64,
    /// IM-APF adaptive step: the speed cap scales with clearance / rho0, never below this share.
    pub adaptive_min: f64,
    /// Li: `lambda` at zero risk (eq. 7, along the travel direction).
    pub lambda0: f64,
    /// Li: `mu` at zero risk (eq. 8, across the travel direction).
    pub mu0: f64,
    /// Li: how much full collision risk adds to `lambda` and `mu` (relative).
    pub risk_gain: f64,
    /// Li: `k_vir` of eq. 10, the pull of the (conical) virtual-target potential.
    pub k_vir: f64,
    /// Contour tracing: clearance of the obstacle influence contour (m beyond the robot's disc).
    pub contour_offset: f64,
    /// Contour tracing: gain pulling the robot back onto the contour (1/m).
    pub contour_gain: f64,
    /// Contour tracing: how far each direction is traced ahead to choose one (m).
    pub contour_lookahead: f64,
    /// Contour tracing: longest trace before the goal is declared unreachable (m).
    pub contour_max_length: f64,
    /// A* planners: side of an occupancy-grid cell (m).
    pub grid_resolution: f64,
    /// A* planners: clearance kept beyond the robot's radius by the exact any-angle plan and
    /// by line-of-sight pruning (m).
    pub inflation_margin: f64,
    /// A* planners' costmap: how far beyond the footprint's inscribed radius the inflation's
    /// cost reaches (m); Nav2's `inflation_radius` is the inscribed radius plus this.
    pub costmap_inflation: f64,
    /// A* planners' costmap: Nav2's `cost_scaling_factor`, the exponential decay of the cost
    /// `252 exp(-cost_scaling_factor (d - inscribed))` away from an obstacle (1/m).
    pub cost_scaling_factor: f64,
    /// A* planners' costmap: a move into a cell of cost `c` costs its length times
    /// `1 + cost_travel_multiplier * c / 252` (Smac's `cost_travel_multiplier`); 0 plans the
    /// shortest way that the inscribed circle passes.
    pub cost_travel_multiplier: f64,
    /// Fusion: spacing of the waypoints along the pruned A* path (m).
    pub waypoint_spacing: f64,
    /// Fusion: radius `r` of the detection circle; waypoints inside it attract (m).
    pub detection_radius: f64,
    /// Fusion: attractive gain of each waypoint in the detection circle (eq. 1 form).
    pub k_wp: f64,
    /// Eq. 11: the robot has deviated when its nearest waypoint is farther than this (m).
    pub deviation_alpha: f64,
    /// Fusion-lookahead and hybrid: distance of the look-ahead point along the path (m).
    pub lookahead: f64,
    /// Section 4.3: within this clearance of a moving obstacle the speed cap shrinks (m).
    pub slow_radius: f64,
    /// Section 4.3: the speed cap never shrinks below this share of `max_speed`.
    pub slow_min: f64,
    /// How far ahead moving obstacles are predicted from their velocities (s): the hybrid's
    /// collision course, and section 4.3's speed cap.
    pub prediction_horizon: f64,
    /// Section 4.3's speed cap, when it slows down, ranks the slower speeds by each one's
    /// closest approach to the movers at any time ahead (`true`) instead of within
    /// `prediction_horizon` (`false`, the default): within the horizon a slower robot seems
    /// to gain on a mover whose meeting it only puts off beyond the horizon, and it crawls at
    /// `slow_min` behind a slower mover, where a faster one runs into it from behind. Whether
    /// it slows at all still goes by the horizon. Measured in docs/results.md.
    pub slow_by_closest_approach: bool,
    /// Fewest seconds between two replans triggered by deviation or a blocked path.
    pub replan_interval_s: f64,
    /// How far along the path ahead a blocking obstacle triggers a replan (m).
    pub path_check_distance: f64,
    /// Whether `fusion-dd` and `hybrid` replan when an obstacle blocks the path ahead; with
    /// `false`, only eq. 11 (deviation) and, for the hybrid, a local minimum replan, so that
    /// eq. 11 can be measured alone.
    pub replan_blocked: bool,
    /// Section 4.3's speed cap near movers goes by the clearance predicted over
    /// `prediction_horizon` for the local planners and the hybrid; with `true` (the default),
    /// for `astar` and the fusions too, which with `false` go by the clearance now.
    pub followers_predict_movers: bool,
    /// On a local minimum (eq. 5 or 6), `fusion` and `fusion-dd` head for the farthest point
    /// of their A* path in straight sight with the repulsion ignored (the survey's
    /// collision-risk judgement and virtual target, section 3.1, on the fused path), point
    /// after point until the robot is `rho0` nearer the goal than the minimum (Bug's leave
    /// condition); with `false` they end there, as Ju et al.'s fusion does.
    pub fusion_escape: bool,
    /// `dwa`: the ROS navigation stack's `TrajectoryPlannerROS` (`dwa: true`), its costmap,
    /// navfn and move_base's recovery, under the ROS names (section `[dwa]` of a params file,
    /// `--set dwa.KEY=VALUE`).
    pub dwa: DwaParams,
    /// What a planner makes of a laser's scans (a scenario's `[sensor] kind = "laser"`): its
    /// obstacle layer and its tracker, under `costmap_2d`'s names where it has them (section
    /// `[perception]`, `--set perception.KEY=VALUE`). Unused with the shape sensor.
    pub perception: PerceptionParams,
}

/// The laser perception's parameters ([`crate::global::Perception`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PerceptionParams {
    /// The obstacle layer's cell (m); each marked cell is an obstacle of this side.
    pub resolution: f64,
    /// `obstacle_range`: hits beyond this are not marked (m; 2.5 for BARN).
    pub obstacle_range: f64,
    /// `raytrace_range`: beams clear the cells they cross out to this (m).
    pub raytrace_range: f64,
    /// A mark not seen again for this long is forgotten (s): what leaves the field of view
    /// is remembered this long.
    pub memory_s: f64,
    /// A track this fast or faster (m/s), seen in five scans or more, is a mover: reported
    /// as a disc with its velocity (section 4.3).
    pub mover_speed: f64,
    /// Whether cells of the known map that the laser sees through are dropped from it (a map
    /// out of date: [`crate::global::StaleMap`]); `false` keeps the known map as it is.
    pub clear_map: bool,
}

impl Default for PerceptionParams {
    fn default() -> Self {
        PerceptionParams {
            resolution: 0.05,
            obstacle_range: 2.5,
            raytrace_range: 3.0,
            memory_s: 30.0,
            mover_speed: 0.3,
            clear_map: true,
        }
    }
}

impl PerceptionParams {
    /// Checks every range; the error names the key (`perception.KEY`) and the rule.
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        for (k, v) in [
            ("perception.resolution", self.resolution),
            ("perception.obstacle_range", self.obstacle_range),
            ("perception.raytrace_range", self.raytrace_range),
            ("perception.memory_s", self.memory_s),
            ("perception.mover_speed", self.mover_speed),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err((k, format!("must be a finite number > 0, found {v}")));
            }
        }
        if self.resolution < 0.005 {
            return Err((
                "perception.resolution",
                format!("must be at least 0.005 m, found {}", self.resolution),
            ));
        }
        Ok(())
    }
}

/// The `dwa` planner's parameters, named and defaulted as the ROS navigation stack names and
/// defaults them (`base_local_planner`'s `TrajectoryPlannerROS`, `costmap_2d`, `move_base`);
/// `launch/params/barn-dwa.toml` sets the BARN challenge's values. Distances are scored in
/// metres (`meter_scoring: true`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DwaParams {
    /// `max_vel_x`: the fastest forward speed sampled (m/s).
    pub max_vel_x: f64,
    /// `min_vel_x`: the slowest forward speed sampled when driving (m/s).
    pub min_vel_x: f64,
    /// `max_vel_theta`: the fastest turn rate sampled, either way (rad/s).
    pub max_vel_theta: f64,
    /// `min_in_place_vel_theta`: the slowest turn rate of an in-place rotation (rad/s).
    pub min_in_place_vel_theta: f64,
    /// `acc_lim_x`: the forward acceleration of the window and the rollouts (m/s^2).
    pub acc_lim_x: f64,
    /// `acc_lim_theta`: the angular acceleration of the window and the rollouts (rad/s^2).
    pub acc_lim_theta: f64,
    /// `escape_vel`: the speed of backing up when nothing is legal (m/s, negative).
    pub escape_vel: f64,
    /// `sim_time`: how long each sampled twist is rolled out (s).
    pub sim_time: f64,
    /// `sim_granularity`: the rollout's step along its length (m).
    pub sim_granularity: f64,
    /// `angular_sim_granularity`: the rollout's step in heading (rad).
    pub angular_sim_granularity: f64,
    /// `vx_samples`: forward speeds sampled in the window.
    pub vx_samples: u32,
    /// `vtheta_samples`: turn rates sampled in the window.
    pub vtheta_samples: u32,
    /// `pdist_scale`: weight of the rollout end's distance to the global plan (per m).
    pub pdist_scale: f64,
    /// `gdist_scale`: weight of its distance to the local goal (per m).
    pub gdist_scale: f64,
    /// `occdist_scale`: weight of the largest costmap cost (0-254) under the footprint, per
    /// metre of cell (`meter_scoring` multiplies it by the resolution, as ROS does).
    pub occdist_scale: f64,
    /// `heading_lookahead`: how far ahead of an in-place rotation's end its goal distance is
    /// read (m).
    pub heading_lookahead: f64,
    /// `oscillation_reset_dist`: travel that clears the in-place rotation flags (m).
    pub oscillation_reset_dist: f64,
    /// `escape_reset_dist`: travel that ends an escape (m).
    pub escape_reset_dist: f64,
    /// `escape_reset_theta`: turn that ends an escape (rad).
    pub escape_reset_theta: f64,
    /// `controller_frequency`: the window is what the accelerations reach in
    /// `1 / controller_frequency` (Hz).
    pub controller_frequency: f64,
    /// costmap `resolution` (m per cell).
    pub resolution: f64,
    /// costmap `footprint_padding`: added to the footprint for checking (m).
    pub footprint_padding: f64,
    /// costmap `inflation_radius` (m).
    pub inflation_radius: f64,
    /// costmap `cost_scaling_factor` of the inflation's exponential decay (1/m).
    pub cost_scaling_factor: f64,
    /// The local costmap's `width` and `height` (m, a rolling window about the robot).
    pub local_costmap_size: f64,
    /// move_base `controller_patience`: how long the controller may fail before a recovery (s).
    pub controller_patience: f64,
    /// move_base `planner_patience`: how long navfn may find no plan before a recovery (s).
    pub planner_patience: f64,
}

impl Default for DwaParams {
    fn default() -> Self {
        DwaParams {
            max_vel_x: 0.5,
            min_vel_x: 0.1,
            max_vel_theta: 1.0,
            min_in_place_vel_theta: 0.4,
            acc_lim_x: 2.5,
            acc_lim_theta: 3.2,
            escape_vel: -0.1,
            sim_time: 1.0,
            sim_granularity: 0.025,
            angular_sim_granularity: 0.025,
            vx_samples: 3,
            vtheta_samples: 20,
            pdist_scale: 0.6,
            gdist_scale: 0.8,
            occdist_scale: 0.01,
            heading_lookahead: 0.325,
            oscillation_reset_dist: 0.05,
            escape_reset_dist: 0.1,
            escape_reset_theta: std::f64::consts::FRAC_PI_4,
            controller_frequency: 20.0,
            resolution: 0.05,
            footprint_padding: 0.01,
            inflation_radius: 0.55,
            cost_scaling_factor: 10.0,
            local_costmap_size: 10.0,
            controller_patience: 15.0,
            planner_patience: 5.0,
        }
    }
}

impl DwaParams {
    /// Checks every range; the error names the key (`dwa.KEY`) and the rule.
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        let positive = [
            ("dwa.max_vel_x", self.max_vel_x),
            ("dwa.max_vel_theta", self.max_vel_theta),
            ("dwa.acc_lim_x", self.acc_lim_x),
            ("dwa.acc_lim_theta", self.acc_lim_theta),
            ("dwa.sim_time", self.sim_time),
            ("dwa.sim_granularity", self.sim_granularity),
            ("dwa.angular_sim_granularity", self.angular_sim_granularity),
            ("dwa.controller_frequency", self.controller_frequency),
            ("dwa.resolution", self.resolution),
            ("dwa.cost_scaling_factor", self.cost_scaling_factor),
            ("dwa.local_costmap_size", self.local_costmap_size),
        ];
        for (k, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err((k, format!("must be a finite number > 0, found {v}")));
            }
        }
        let non_negative = [
            ("dwa.min_vel_x", self.min_vel_x),
            ("dwa.min_in_place_vel_theta", self.min_in_place_vel_theta),
            ("dwa.pdist_scale", self.pdist_scale),
            ("dwa.gdist_scale", self.gdist_scale),
            ("dwa.occdist_scale", self.occdist_scale),
            ("dwa.heading_lookahead", self.heading_lookahead),
            ("dwa.oscillation_reset_dist", self.oscillation_reset_dist),
            ("dwa.escape_reset_dist", self.escape_reset_dist),
            ("dwa.escape_reset_theta", self.escape_reset_theta),
            ("dwa.footprint_padding", self.footprint_padding),
            ("dwa.inflation_radius", self.inflation_radius),
            ("dwa.controller_patience", self.controller_patience),
            ("dwa.planner_patience", self.planner_patience),
        ];
        for (k, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err((k, format!("must be a finite number >= 0, found {v}")));
            }
        }
        if self.min_vel_x > self.max_vel_x {
            return Err(("dwa.min_vel_x", "must be at most dwa.max_vel_x".into()));
        }
        if !(self.escape_vel.is_finite() && self.escape_vel <= 0.0) {
            return Err((
                "dwa.escape_vel",
                format!(
                    "must be a finite number <= 0 (it backs up), found {}",
                    self.escape_vel
                ),
            ));
        }
        if self.vx_samples < 1 || self.vtheta_samples < 2 {
            return Err((
                "dwa.vx_samples",
                "vx_samples must be at least 1 and vtheta_samples at least 2".into(),
            ));
        }
        if self.resolution < 1e-3 || self.local_costmap_size / self.resolution > 2000.0 {
            return Err((
                "dwa.resolution",
                "must be at least 0.001 m and leave the local costmap at most 2000 cells wide"
                    .into(),
            ));
        }
        Ok(())
    }
}

impl Default for Params {
    fn default() -> Self {
        Params {
            k_att: 1.0,
            eta: 1.0,
            rho0: 1.5,
            rho_min: 0.01,
            force_to_speed: 1.0,
            eps: 0.05,
            alpha: 0.25,
            window_s: 3.0,
            min_window_travel: 0.3,
            goal_power: 2.0,
            goal_radius: 2.0,
            max_escapes: 25,
            risk_margin: 0.15,
            vt_distance: 2.0,
            vt_gain: 3.0,
            vt_reach: 0.3,
            vt_timeout_s: 15.0,
            boundary_margin_deg: 8.0,
            turn_weight: 0.5,
            adaptive_min: 0.35,
            lambda0: 0.75,
            mu0: 0.75,
            risk_gain: 0.5,
            k_vir: 1.5,
            contour_offset: 0.35,
            contour_gain: 4.0,
            contour_lookahead: 60.0,
            contour_max_length: 400.0,
            grid_resolution: 0.25,
            inflation_margin: 0.1,
            costmap_inflation: 0.5,
            cost_scaling_factor: 3.0,
            cost_travel_multiplier: 2.0,
            waypoint_spacing: 0.5,
            detection_radius: 2.0,
            k_wp: 6.0,
            deviation_alpha: 1.0,
            lookahead: 1.5,
            slow_radius: 2.0,
            slow_min: 0.3,
            prediction_horizon: 2.0,
            slow_by_closest_approach: false,
            replan_interval_s: 1.0,
            path_check_distance: 4.0,
            replan_blocked: true,
            followers_predict_movers: true,
            fusion_escape: true,
            dwa: DwaParams::default(),
            perception: PerceptionParams::default(),
        }
    }
}

/// A parameter override that cannot be applied.
#[derive(Debug, thiserror::Error)]
#[error("{source_name}: `{key}`: {rule}")]
pub struct ParamsError {
    /// Where the override came from: a file path or `--set`.
    pub source_name: String,
    /// The parameter's key.
    pub key: String,
    /// The rule it breaks.
    pub rule: String,
}

impl Params {
    /// Applies overrides from a TOML table (a params file).
    pub fn with_toml(&self, text: &str, source_name: &str) -> Result<Params, ParamsError> {
        let table: toml::Table = toml::from_str(text).map_err(|e| ParamsError {
            source_name: source_name.to_string(),
            key: String::new(),
            rule: e.message().to_string(),
        })?;
        let mut p = *self;
        for (k, v) in table {
            match v {
                // A section (`[dwa]`): each of its keys on its own, so that the others keep
                // their values.
                toml::Value::Table(section) => {
                    for (sk, sv) in section {
                        p = p.with_value(&format!("{k}.{sk}"), sv, source_name)?;
                    }
                }
                v => p = p.with_value(&k, v, source_name)?,
            }
        }
        Ok(p)
    }

    /// Applies one `key=value` override.
    pub fn with_assignment(&self, assignment: &str) -> Result<Params, ParamsError> {
        let (k, v) = assignment.split_once('=').ok_or_else(|| ParamsError {
            source_name: "--set".into(),
            key: assignment.to_string(),
            rule: "expected key=value".into(),
        })?;
        let value: toml::Value = toml::from_str::<toml::Table>(&format!("v = {}", v.trim()))
            .ok()
            .and_then(|mut t| t.remove("v"))
            .ok_or_else(|| ParamsError {
                source_name: "--set".into(),
                key: k.trim().to_string(),
                rule: format!("`{}` is not a number or boolean", v.trim()),
            })?;
        self.with_value(k.trim(), value, "--set")
    }

    fn with_value(
        &self,
        key: &str,
        value: toml::Value,
        source_name: &str,
    ) -> Result<Params, ParamsError> {
        let err = |rule: String| ParamsError {
            source_name: source_name.to_string(),
            key: key.to_string(),
            rule,
        };
        let mut table = toml::Table::try_from(self).map_err(|e| err(e.to_string()))?;
        let known = |t: &toml::Table, prefix: &str| -> Vec<String> {
            t.iter()
                .flat_map(|(k, v)| match v {
                    toml::Value::Table(sub) => {
                        sub.keys().map(|sk| format!("{prefix}{k}.{sk}")).collect()
                    }
                    _ => vec![format!("{prefix}{k}")],
                })
                .collect()
        };
        let names = known(&table, "");
        let slot = match key.split_once('.') {
            Some((section, sub)) => table
                .get_mut(section)
                .and_then(|t| t.as_table_mut())
                .and_then(|t| t.get_mut(sub)),
            None => table.get_mut(key).filter(|v| !v.is_table()),
        };
        let Some(slot) = slot else {
            return Err(err(format!(
                "unknown parameter; known: {}",
                names.join(", ")
            )));
        };
        // Integers are accepted where a float is expected.
        let value = match (&*slot, value) {
            (toml::Value::Float(_), toml::Value::Integer(i)) => toml::Value::Float(i as f64),
            (_, v) => v,
        };
        *slot = value;
        let p: Params = table
            .try_into()
            .map_err(|e: toml::de::Error| err(e.message().to_string()))?;
        p.validate().map_err(|(k, rule)| ParamsError {
            source_name: source_name.to_string(),
            key: k.to_string(),
            rule,
        })?;
        Ok(p)
    }

    /// Checks every parameter's range; the error names the parameter and the rule.
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        let positive = [
            ("k_att", self.k_att),
            ("eta", self.eta),
            ("rho0", self.rho0),
            ("rho_min", self.rho_min),
            ("force_to_speed", self.force_to_speed),
            ("eps", self.eps),
            ("alpha", self.alpha),
            ("window_s", self.window_s),
            ("vt_distance", self.vt_distance),
            ("vt_gain", self.vt_gain),
            ("vt_reach", self.vt_reach),
            ("vt_timeout_s", self.vt_timeout_s),
            ("adaptive_min", self.adaptive_min),
            ("lambda0", self.lambda0),
            ("mu0", self.mu0),
            ("k_vir", self.k_vir),
            ("contour_offset", self.contour_offset),
            ("contour_gain", self.contour_gain),
            ("contour_lookahead", self.contour_lookahead),
            ("contour_max_length", self.contour_max_length),
            ("grid_resolution", self.grid_resolution),
            ("cost_scaling_factor", self.cost_scaling_factor),
            ("waypoint_spacing", self.waypoint_spacing),
            ("detection_radius", self.detection_radius),
            ("k_wp", self.k_wp),
            ("deviation_alpha", self.deviation_alpha),
            ("lookahead", self.lookahead),
            ("slow_radius", self.slow_radius),
            ("slow_min", self.slow_min),
            ("prediction_horizon", self.prediction_horizon),
            ("path_check_distance", self.path_check_distance),
            ("goal_radius", self.goal_radius),
        ];
        for (k, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err((k, format!("must be a finite number > 0, found {v}")));
            }
        }
        let non_negative = [
            ("min_window_travel", self.min_window_travel),
            ("goal_power", self.goal_power),
            ("risk_margin", self.risk_margin),
            ("boundary_margin_deg", self.boundary_margin_deg),
            ("turn_weight", self.turn_weight),
            ("risk_gain", self.risk_gain),
            ("inflation_margin", self.inflation_margin),
            ("costmap_inflation", self.costmap_inflation),
            ("cost_travel_multiplier", self.cost_travel_multiplier),
            ("replan_interval_s", self.replan_interval_s),
        ];
        for (k, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err((k, format!("must be a finite number >= 0, found {v}")));
            }
        }
        if self.alpha >= 1.0 {
            return Err((
                "alpha",
                format!(
                    "must be < 1 (displacement never exceeds travel), found {}",
                    self.alpha
                ),
            ));
        }
        if self.adaptive_min > 1.0 {
            return Err((
                "adaptive_min",
                format!("must be at most 1, found {}", self.adaptive_min),
            ));
        }
        if self.slow_min > 1.0 {
            return Err((
                "slow_min",
                format!("must be at most 1, found {}", self.slow_min),
            ));
        }
        if self.grid_resolution < 1e-3 {
            return Err((
                "grid_resolution",
                format!(
                    "must be at least 0.001 m (grids grow with 1/resolution^2), found {}",
                    self.grid_resolution
                ),
            ));
        }
        if self.rho_min >= self.rho0 {
            return Err(("rho_min", "must be smaller than rho0".to_string()));
        }
        self.dwa.validate()?;
        self.perception.validate()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        Params::default().validate().expect("defaults");
    }

    #[test]
    fn overrides_apply_and_bad_ones_are_named() {
        let p = Params::default()
            .with_assignment("rho0=2")
            .expect("int as float");
        assert_eq!(p.rho0, 2.0);
        let p = p
            .with_toml("eta = 0.5\nmax_escapes = 3\n", "p.toml")
            .expect("file");
        assert_eq!((p.eta, p.max_escapes), (0.5, 3));
        let e = Params::default()
            .with_assignment("rho=2")
            .expect_err("unknown");
        assert!(e.to_string().contains("`rho`: unknown parameter"), "{e}");
        let e = Params::default()
            .with_assignment("eta=-1")
            .expect_err("range");
        assert!(
            e.to_string().contains("`eta`: must be a finite number > 0"),
            "{e}"
        );
        let e = Params::default()
            .with_assignment("eta=abc")
            .expect_err("type");
        assert!(e.to_string().contains("not a number"), "{e}");
        let e = Params::default()
            .with_toml("alpha = 1.5", "p.toml")
            .expect_err("alpha");
        assert!(e.to_string().starts_with("p.toml: `alpha`"), "{e}");
    }

    #[test]
    fn the_dwa_section_takes_its_keys_one_by_one() {
        let p = Params::default()
            .with_toml(
                "eta = 0.5\n[dwa]\nmax_vel_x = 0.4\nvx_samples = 6\n",
                "d.toml",
            )
            .expect("section");
        assert_eq!((p.eta, p.dwa.max_vel_x, p.dwa.vx_samples), (0.5, 0.4, 6));
        assert_eq!(p.dwa.sim_time, DwaParams::default().sim_time);
        let p = p.with_assignment("dwa.sim_time=2").expect("dotted --set");
        assert_eq!((p.dwa.sim_time, p.dwa.max_vel_x), (2.0, 0.4));
        let e = Params::default()
            .with_assignment("dwa.max_vel=1")
            .expect_err("unknown");
        assert!(
            e.to_string().contains("`dwa.max_vel`: unknown parameter"),
            "{e}"
        );
        assert!(e.to_string().contains("dwa.max_vel_x"), "{e}");
        let e = Params::default()
            .with_toml("[dwa]\nescape_vel = 0.5\n", "d.toml")
            .expect_err("range");
        assert!(
            e.to_string()
                .starts_with("d.toml: `dwa.escape_vel`: must be"),
            "{e}"
        );
        let e = Params::default()
            .with_assignment("dwa=1")
            .expect_err("a section is not a value");
        assert!(e.to_string().contains("unknown parameter"), "{e}");
    }
}
