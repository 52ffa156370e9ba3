//! Every parameter of the force model in one typed config whose defaults are the paper's.
//!
//! The paper (Sec. 5.1) fixes `w_Att = 1.01`, `w_Rep = 0.99`, `w_E = w_H = 1.0`,
//! `φ_collab = ±45°`, `φ_adver = ±120°`, `k_P = −2.0`, `k_D = −0.35`, and the human
//! force saturated at 12 N (Sec. 4). Values the paper does not print (`d_min`,
//! `d_max`, `f_rep,min`, `d_goal`, velocity limits, perception and planner sizes)
//! are marked *pia default* below and documented in `ARCHITECTURE.md`.

use serde::{Deserialize, Serialize};

use crate::error::ParamsError;
use crate::partnership::PartnershipParams;

/// All parameters of the PIA cycle. Load from TOML with [`Params::from_toml_str`];
/// any missing key takes its default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct Params {
    /// Environment forces (eq. 3–7, 16–19).
    pub environment: EnvironmentParams,
    /// Human force and implicit intention (eq. 8–11).
    pub human: HumanParams,
    /// Situation awareness weights (eq. 13–15) and the robot's role.
    pub situation: SituationParams,
    /// Explicit intentions: validity times and geometry (eq. 12).
    pub intentions: IntentionParams,
    /// The PD task controller (eq. 20) and the safety limits.
    pub controller: ControllerParams,
    /// Obstacle processing from LiDAR (Sec. 4.2.1).
    pub perception: PerceptionParams,
    /// The global planner on the known map.
    pub planner: PlannerParams,
    /// Where the paper leaves freedom: the force filter, roles as states, a partner
    /// behind ([`PartnershipParams::paper`] is the paper's controller exactly).
    pub partnership: PartnershipParams,
}

/// Environment forces: obstacle repulsion (eq. 3), goal attraction (eq. 4), weights (eq. 5–7).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EnvironmentParams {
    /// `f_max` [N]: the common maximum of every force, equal to the human's maximum
    /// force taken into account (Sec. 4.1.1, 4.2.2). Paper: 12 N.
    pub f_max_n: f64,
    /// `w_r` of eq. 6: `f_rep,max = f_max / w_r`. pia default 1.0.
    pub w_r: f64,
    /// `w_a` of eq. 6: `f_att,max = f_max / w_a`. pia default 1.0.
    pub w_a: f64,
    /// `w_Rep` of eq. 5. Paper: 0.99.
    pub w_rep: f64,
    /// `w_Att` of eq. 5. Paper: 1.01 (0.1 when the robot follows, Exp. 2).
    pub w_att: f64,
    /// `f_rep,min` [N]: repulsion at `d_max`, sets the decay α of eq. 3. pia default 0.6 N.
    pub f_rep_min_n: f64,
    /// `d_min` [m]: below it the repulsion is `f_rep,max` (eq. 3). pia default 0.4 m.
    pub d_min_m: f64,
    /// `d_max` [m]: beyond it obstacles are ignored (eq. 3, Sec. 4.2.1). pia default 2.0 m.
    pub d_max_m: f64,
    /// `d_goal` [m]: distance to the goal where attraction starts to decline (eq. 4). pia default 1.0 m.
    pub d_goal_m: f64,
}

impl Default for EnvironmentParams {
    fn default() -> Self {
        Self {
            f_max_n: 12.0,
            w_r: 1.0,
            w_a: 1.0,
            w_rep: 0.99,
            w_att: 1.01,
            f_rep_min_n: 0.6,
            d_min_m: 0.4,
            d_max_m: 2.0,
            d_goal_m: 1.0,
        }
    }
}

impl EnvironmentParams {
    /// `f_rep,max = f_max / w_r` (eq. 6).
    pub fn f_rep_max(&self) -> f64 {
        self.f_max_n / self.w_r
    }
    /// `f_att,max = f_max / w_a` (eq. 6).
    pub fn f_att_max(&self) -> f64 {
        self.f_max_n / self.w_a
    }
    /// The decay constant `α = −log10(f_rep,min / f_rep,max)` of eq. 3.
    pub fn alpha(&self) -> f64 {
        -(self.f_rep_min_n / self.f_rep_max()).log10()
    }
}

/// The human's force at the wrist sensor and its interpretation (eq. 8–11).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HumanParams {
    /// The human force is saturated at this magnitude [N] (Sec. 4: 12 N).
    pub saturation_n: f64,
    /// Below this magnitude [N] the force carries no direction: role neutral, `i_im = 0`. pia default 1.0 N.
    pub deadband_n: f64,
    /// `φ_collab` [deg]: |φ| ≤ it → collaborative (Sec. 5.1: 45°).
    pub phi_collab_deg: f64,
    /// `φ_adver` [deg]: |φ| ≥ it → adversarial (Sec. 5.1: 120°).
    pub phi_adver_deg: f64,
    /// Orientation of the force sensor in the robot base frame, roll/pitch/yaw [deg]
    /// (`R_sen,C` of eq. 10 with frame C aligned with the base).
    pub sensor_rpy_deg: [f64; 3],
    /// Sensor bias measured at calibration, subtracted from every reading [N], sensor frame.
    pub sensor_bias_n: [f64; 3],
    /// Mass of the object carried by the sensor [kg]: its weight is discounted (eq. 9). pia default 0.75 kg (half an 80 cm steel bar).
    pub object_mass_kg: f64,
    /// Mass the robot accelerates through the sensor [kg]: `f_robot = m·a` is discounted (eq. 8). pia default 0.75 kg.
    pub inertial_mass_kg: f64,
}

impl Default for HumanParams {
    fn default() -> Self {
        Self {
            saturation_n: 12.0,
            deadband_n: 1.0,
            phi_collab_deg: 45.0,
            phi_adver_deg: 120.0,
            sensor_rpy_deg: [0.0, 0.0, 0.0],
            sensor_bias_n: [0.0, 0.0, 0.0],
            object_mass_kg: 0.75,
            inertial_mass_kg: 0.75,
        }
    }
}

/// Who leads by default: the paper's Exp. 1 (robot leader) and Exp. 2 (robot follower).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum RobotRole {
    /// The PIA cycle as designed: implicit intention amplifies a collaborating human.
    #[default]
    Collaborative,
    /// Exp. 1: `i_im = 0` for the whole run; the human must push harder to prevail.
    Leader,
    /// Exp. 2: `i_im = 0` and `w_Att = 0.1`: obstacle avoidance kept, the human leads.
    Follower,
}

/// Situation awareness (eq. 13–15).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SituationParams {
    /// `w_E` of eq. 14. Paper: 1.0.
    pub w_e: f64,
    /// `w_H` of eq. 14. Paper: 1.0.
    pub w_h: f64,
    /// `w_H` while the human has taken control by button (Sec. 5.2: "a consequent increase in w_H"). pia default 3.0.
    pub w_h_take_control: f64,
    /// `w_Att` when the robot follows (Exp. 2). Paper: 0.1.
    pub w_att_follower: f64,
    /// The robot's role for the whole run.
    pub robot_role: RobotRole,
}

impl Default for SituationParams {
    fn default() -> Self {
        Self { w_e: 1.0, w_h: 1.0, w_h_take_control: 3.0, w_att_follower: 0.1, robot_role: RobotRole::Collaborative }
    }
}

/// Explicit intentions (eq. 12): how long each lasts and what it puts in the environment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IntentionParams {
    /// Validity of "take control" [s]. pia default 5 s.
    pub take_control_s: f64,
    /// Validity of "don't continue along this path" [s]. pia default 30 s.
    pub not_this_path_s: f64,
    /// Validity of "change configuration" (human behind) [s]. pia default 60 s; a second press ends it.
    pub change_configuration_s: f64,
    /// Validity of a route choice (left / middle / right) [s]. pia default 60 s.
    pub route_s: f64,
    /// The virtual obstacle of "not this path" is placed this far ahead along the plan [m]. pia default 1.0 m.
    pub virtual_obstacle_ahead_m: f64,
    /// Radius of that virtual obstacle [m]. pia default 0.5 m.
    pub virtual_obstacle_radius_m: f64,
}

impl Default for IntentionParams {
    fn default() -> Self {
        Self {
            take_control_s: 5.0,
            not_this_path_s: 30.0,
            change_configuration_s: 60.0,
            route_s: 60.0,
            virtual_obstacle_ahead_m: 1.0,
            virtual_obstacle_radius_m: 0.5,
        }
    }
}

/// The PD task controller of eq. 20 and the robot's safety limits.
///
/// The PD acts on the dimensionless task force `F_Task,C^norm / f_max` in the robot
/// frame (x forward → linear, y left → angular): with error `e = 0 − F̂`,
/// `v = g_lin · (k_P·e_x + k_D·ė_x)` and `ω = g_ang · (k_P·e_y + k_D·ė_y)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControllerParams {
    /// `k_P` (Sec. 5.1: −2.0).
    pub kp: f64,
    /// `k_D` (Sec. 5.1: −0.35).
    pub kd: f64,
    /// Control rate [Hz] (Sec. 4.2.3: 10 Hz, the LiDAR's).
    pub rate_hz: f64,
    /// `g_lin` [m/s per unit of normalised force]. pia default 1.0.
    pub linear_gain: f64,
    /// `g_ang` [rad/s per unit of normalised force]. pia default 1.5.
    pub angular_gain: f64,
    /// Maximum forward speed [m/s]. pia default 0.5 (TIAGo base: 1.0).
    pub v_lin_max: f64,
    /// Maximum backward speed [m/s], positive. pia default 0.3.
    pub v_lin_back_max: f64,
    /// Maximum angular speed [rad/s]. pia default 0.8.
    pub v_ang_max: f64,
    /// Maximum linear acceleration [m/s²]. pia default 0.8.
    pub a_lin_max: f64,
    /// Maximum angular acceleration [rad/s²]. pia default 2.0.
    pub a_ang_max: f64,
    /// Stop when the human is adversarial for `adversarial_stop_s` (Sec. 3.4's "abort"). Default off, as in the paper.
    pub stop_on_adversarial: bool,
    /// How long the adversarial role must last before stopping [s]. pia default 1.0.
    pub adversarial_stop_s: f64,
    /// Slow the linear command so the base can stop, within `a_lin_max` and one tick's
    /// latency, before its footprint meets a perceived point on the arc it is commanded
    /// (forward or back); turning in place is never limited (a round base sweeps nothing).
    /// Like Nav2's collision monitor's approach zone. The paper has none. pia default on.
    pub approach_governor: bool,
    /// The base's footprint radius for the governor [m] (TIAGo: 0.27).
    pub footprint_radius_m: f64,
    /// The gap the governor keeps to the nearest point [m]. pia default 0.05.
    pub stop_margin_m: f64,
    /// With a known map, the governor also keeps clear of the map's walls near the base,
    /// whatever the sensors show: a wall beside the bar is removed from the scan as the
    /// bar, and one behind the base is in no LiDAR's view. pia default on (only with the governor).
    pub governor_map_walls: bool,
    /// When the governor holds the base (its limit under 0.05 m/s) on the arc commanded,
    /// it turns the base, within `a_ang_max`, toward the side whose arc is clearer (a
    /// full left or right turn, the same direction of travel), as a local planner scores
    /// arcs: a base squeezed at a corridor's mouth by a push along its axis, which can
    /// turn nothing, turns into it. pia default on (only with the governor).
    pub governor_steers: bool,
    /// The gap the governor keeps to the partner's body beyond `stop_margin_m` [m]: the
    /// base stops short of the person it carries with, not at their clothes (inside the
    /// 0.45 m of Hall's intimate distance, a person expects no machine to drive on).
    /// pia default 0.2 m (chosen on three cohorts: the person's stretch behind the
    /// robot in exp5 2.05 → 1.77 m; docs/partnership.md). 0: the partner is a wall.
    pub partner_clearance_m: f64,
}

impl Default for ControllerParams {
    fn default() -> Self {
        Self {
            kp: -2.0,
            kd: -0.35,
            rate_hz: 10.0,
            linear_gain: 1.0,
            angular_gain: 1.5,
            v_lin_max: 0.5,
            v_lin_back_max: 0.3,
            v_ang_max: 0.8,
            a_lin_max: 0.8,
            a_ang_max: 2.0,
            stop_on_adversarial: false,
            adversarial_stop_s: 1.0,
            approach_governor: true,
            footprint_radius_m: 0.27,
            stop_margin_m: 0.05,
            governor_map_walls: true,
            governor_steers: true,
            partner_clearance_m: 0.2,
        }
    }
}

/// Where the partner is, so that the human and the bar are not taken for obstacles.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PartnerParams {
    /// The robot's grasp point (wrist) in the base frame [m].
    pub grasp_point_m: [f64; 2],
    /// The human's position in the base frame when side by side [m] (used when no pose is given).
    pub human_side_by_side_m: [f64; 2],
    /// The human's position in the base frame when behind the robot [m].
    pub human_behind_m: [f64; 2],
    /// Points within this radius of the human are removed [m].
    pub human_radius_m: f64,
    /// Points within this distance of the bar (grasp point → human) are removed [m].
    pub bar_margin_m: f64,
    /// Where the wrist is with the partner behind, base frame [m] (the simulator's TIAGo:
    /// `[-0.3, 0.0]`); see `arm_self_filter`.
    pub grasp_behind_m: [f64; 2],
    /// The arm swings the bar's root between `grasp_point_m` and `grasp_behind_m`, so
    /// points within `bar_margin_m` of that path are the robot's own arm and the bar's
    /// root (a self filter), not obstacles. Off: only the bar from `grasp_point_m` is
    /// removed (the paper's pipeline, `--paper-strict`). pia default on.
    pub arm_self_filter: bool,
}

impl Default for PartnerParams {
    fn default() -> Self {
        Self {
            grasp_point_m: [0.35, -0.25],
            human_side_by_side_m: [0.35, -1.3],
            human_behind_m: [-1.35, 0.0],
            human_radius_m: 0.45,
            bar_margin_m: 0.12,
            grasp_behind_m: [-0.3, 0.0],
            arm_self_filter: true,
        }
    }
}

/// Obstacle processing (Sec. 4.2.1). The range limit is `environment.d_max_m`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PerceptionParams {
    /// `k` of the statistical outlier filter. pia default 8 (PCL's example uses 50 on denser clouds).
    pub sor_k: usize,
    /// Points whose mean k-neighbour distance exceeds `μ + std_ratio·σ` are outliers. pia default 2.0.
    pub sor_std_ratio: f64,
    /// Neighbours are searched within this radius [m]; missing ones count at this distance. pia default 0.15.
    pub sor_radius_m: f64,
    /// Occupancy grid cell [m]. pia default 0.05.
    pub cell_m: f64,
    /// Clusters smaller than this many cells are noise. pia default 2.
    pub min_cluster_cells: usize,
    /// Geometry of the partner to exclude.
    pub partner: PartnerParams,
    /// With a known map, ray-cast the LiDARs' blind sector from it (1° beams) and merge
    /// it with the scans, so the robot does not back blindly into a known wall.
    pub map_fills_blind_sector: bool,
}

impl Default for PerceptionParams {
    fn default() -> Self {
        Self {
            sor_k: 8,
            sor_std_ratio: 2.0,
            sor_radius_m: 0.15,
            cell_m: 0.05,
            min_cluster_cells: 2,
            partner: PartnerParams::default(),
            map_fills_blind_sector: true,
        }
    }
}

/// The global planner on the known map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlannerParams {
    /// Grid resolution [m]. pia default 0.05.
    pub resolution_m: f64,
    /// Clearance kept from walls when carrying side by side [m]. pia default 0.7.
    pub clearance_side_by_side_m: f64,
    /// Clearance when the human walks behind the robot [m]. pia default 0.35.
    pub clearance_behind_m: f64,
    /// Re-plan from the current position at least this often [s]. pia default 1.0.
    pub replan_period_s: f64,
    /// A waypoint counts as reached within this distance [m]. pia default 0.3.
    pub waypoint_reached_m: f64,
    /// A via point of a route (or of the predictor's hint) counts as passed within this distance [m]. pia default 0.6.
    pub via_reached_m: f64,
}

impl Default for PlannerParams {
    fn default() -> Self {
        Self {
            resolution_m: 0.05,
            clearance_side_by_side_m: 0.7,
            clearance_behind_m: 0.35,
            replan_period_s: 1.0,
            waypoint_reached_m: 0.3,
            via_reached_m: 0.6,
        }
    }
}

fn positive(field: &'static str, v: f64) -> Result<(), ParamsError> {
    if v.is_finite() && v > 0.0 { Ok(()) } else { Err(ParamsError::NotPositive { field, value: v }) }
}

fn finite(field: &'static str, v: f64) -> Result<(), ParamsError> {
    if v.is_finite() { Ok(()) } else { Err(ParamsError::NotFinite { field }) }
}

impl Params {
    /// Parses a TOML document (missing keys take their defaults) and validates it.
    pub fn from_toml_str(text: &str) -> Result<Self, ParamsError> {
        let p: Params = toml::from_str(text).map_err(|e| ParamsError::Toml(Box::new(e)))?;
        p.validate()?;
        Ok(p)
    }

    /// The paper's controller exactly (every `[partnership]` choice and the approach
    /// governor off), the rest default.
    pub fn paper_strict() -> Self {
        let mut p = Self::default();
        p.make_paper_strict();
        p
    }

    /// Turns off every choice pia makes where the paper leaves freedom (`[partnership]`,
    /// `controller.approach_governor`, `perception.partner.arm_self_filter`), keeping the
    /// other values.
    pub fn make_paper_strict(&mut self) {
        self.partnership = PartnershipParams::paper();
        self.controller.approach_governor = false;
        self.perception.partner.arm_self_filter = false;
    }

    /// True when the controller is the paper's exactly (see [`Params::make_paper_strict`]).
    pub fn is_paper_strict(&self) -> bool {
        self.partnership.is_paper() && !self.controller.approach_governor && !self.perception.partner.arm_self_filter
    }

    /// The TOML with a header saying which values are the paper's and which are pia's
    /// choices where the paper leaves freedom (`pia params`).
    pub fn to_annotated_toml(&self) -> Result<String, ParamsError> {
        let which = if self.is_paper_strict() { "the paper's controller exactly" } else { "pia's partnership controller" };
        Ok(format!(
            "# Every value is the paper's (Sec. 4-5) where it prints one, else a pia default (see each field's doc).\n\
             # [partnership], controller.approach_governor (with governor_map_walls, governor_steers, partner_clearance_m) and\n\
             # perception.partner.arm_self_filter are pia's choices where the paper leaves freedom;\n\
             # --paper-strict turns them off: the paper's controller exactly (docs/partnership.md).\n\
             # This set is {which}.\n{}",
            self.to_toml_string()?
        ))
    }

    /// Serialises to TOML (what is saved next to every artifact).
    pub fn to_toml_string(&self) -> Result<String, ParamsError> {
        toml::to_string_pretty(self).map_err(ParamsError::TomlWrite)
    }

    /// Checks every value once, so nothing downstream re-validates.
    ///
    /// Why it is long: one check per parameter, in the order of the parameter tables,
    /// so that every value is validated once in one place.
    pub fn validate(&self) -> Result<(), ParamsError> {
        let e = &self.environment;
        positive("environment.f_max_n", e.f_max_n)?;
        positive("environment.w_r", e.w_r)?;
        positive("environment.w_a", e.w_a)?;
        positive("environment.w_rep", e.w_rep)?;
        positive("environment.w_att", e.w_att)?;
        positive("environment.f_rep_min_n", e.f_rep_min_n)?;
        if e.f_rep_min_n >= e.f_rep_max() {
            return Err(ParamsError::Inconsistent("environment.f_rep_min_n must be below f_rep,max = f_max_n / w_r".into()));
        }
        positive("environment.d_min_m", e.d_min_m)?;
        positive("environment.d_max_m", e.d_max_m)?;
        if e.d_min_m >= e.d_max_m {
            return Err(ParamsError::Inconsistent("environment.d_min_m must be below d_max_m".into()));
        }
        positive("environment.d_goal_m", e.d_goal_m)?;
        let h = &self.human;
        positive("human.saturation_n", h.saturation_n)?;
        finite("human.deadband_n", h.deadband_n)?;
        if h.deadband_n < 0.0 {
            return Err(ParamsError::NotPositive { field: "human.deadband_n", value: h.deadband_n });
        }
        positive("human.phi_collab_deg", h.phi_collab_deg)?;
        positive("human.phi_adver_deg", h.phi_adver_deg)?;
        if !(h.phi_collab_deg < h.phi_adver_deg && h.phi_adver_deg <= 180.0) {
            return Err(ParamsError::Inconsistent("need 0 < human.phi_collab_deg < human.phi_adver_deg <= 180".into()));
        }
        for v in h.sensor_rpy_deg.iter().chain(h.sensor_bias_n.iter()) {
            finite("human.sensor_rpy_deg / sensor_bias_n", *v)?;
        }
        finite("human.object_mass_kg", h.object_mass_kg)?;
        finite("human.inertial_mass_kg", h.inertial_mass_kg)?;
        let s = &self.situation;
        positive("situation.w_e", s.w_e)?;
        positive("situation.w_h", s.w_h)?;
        positive("situation.w_h_take_control", s.w_h_take_control)?;
        positive("situation.w_att_follower", s.w_att_follower)?;
        let i = &self.intentions;
        positive("intentions.take_control_s", i.take_control_s)?;
        positive("intentions.not_this_path_s", i.not_this_path_s)?;
        positive("intentions.change_configuration_s", i.change_configuration_s)?;
        positive("intentions.route_s", i.route_s)?;
        positive("intentions.virtual_obstacle_ahead_m", i.virtual_obstacle_ahead_m)?;
        positive("intentions.virtual_obstacle_radius_m", i.virtual_obstacle_radius_m)?;
        let c = &self.controller;
        finite("controller.kp", c.kp)?;
        finite("controller.kd", c.kd)?;
        positive("controller.rate_hz", c.rate_hz)?;
        positive("controller.linear_gain", c.linear_gain)?;
        positive("controller.angular_gain", c.angular_gain)?;
        positive("controller.v_lin_max", c.v_lin_max)?;
        finite("controller.v_lin_back_max", c.v_lin_back_max)?;
        if c.v_lin_back_max < 0.0 {
            return Err(ParamsError::NotPositive { field: "controller.v_lin_back_max", value: c.v_lin_back_max });
        }
        positive("controller.v_ang_max", c.v_ang_max)?;
        positive("controller.a_lin_max", c.a_lin_max)?;
        positive("controller.a_ang_max", c.a_ang_max)?;
        finite("controller.adversarial_stop_s", c.adversarial_stop_s)?;
        positive("controller.footprint_radius_m", c.footprint_radius_m)?;
        finite("controller.stop_margin_m", c.stop_margin_m)?;
        if c.stop_margin_m < 0.0 {
            return Err(ParamsError::NotPositive { field: "controller.stop_margin_m", value: c.stop_margin_m });
        }
        finite("controller.partner_clearance_m", c.partner_clearance_m)?;
        if !(0.0..=1.0).contains(&c.partner_clearance_m) {
            return Err(ParamsError::Inconsistent(format!(
                "controller.partner_clearance_m must be within 0–1 m (the partner holds the bar about 1.35 m from the base), got {}",
                c.partner_clearance_m
            )));
        }
        let p = &self.perception;
        if p.sor_k == 0 {
            return Err(ParamsError::Inconsistent("perception.sor_k must be at least 1".into()));
        }
        positive("perception.sor_std_ratio", p.sor_std_ratio)?;
        positive("perception.sor_radius_m", p.sor_radius_m)?;
        positive("perception.cell_m", p.cell_m)?;
        let cells = (2.0 * e.d_max_m / p.cell_m).ceil();
        if cells > 4096.0 {
            return Err(ParamsError::Inconsistent(format!(
                "perception grid of {cells}x{cells} cells is too large: raise perception.cell_m or lower environment.d_max_m"
            )));
        }
        for v in p
            .partner
            .grasp_point_m
            .iter()
            .chain(&p.partner.human_side_by_side_m)
            .chain(&p.partner.human_behind_m)
            .chain(&p.partner.grasp_behind_m)
        {
            finite("perception.partner positions", *v)?;
        }
        positive("perception.partner.human_radius_m", p.partner.human_radius_m)?;
        positive("perception.partner.bar_margin_m", p.partner.bar_margin_m)?;
        let pl = &self.planner;
        positive("planner.resolution_m", pl.resolution_m)?;
        positive("planner.clearance_side_by_side_m", pl.clearance_side_by_side_m)?;
        positive("planner.clearance_behind_m", pl.clearance_behind_m)?;
        positive("planner.replan_period_s", pl.replan_period_s)?;
        positive("planner.waypoint_reached_m", pl.waypoint_reached_m)?;
        positive("planner.via_reached_m", pl.via_reached_m)?;
        let q = &self.partnership;
        for (field, v) in [
            ("partnership.force_filter_s", q.force_filter_s),
            ("partnership.role_force_n", q.role_force_n),
            ("partnership.role_hysteresis_deg", q.role_hysteresis_deg),
            ("partnership.role_dwell_s", q.role_dwell_s),
            ("partnership.role_blend_s", q.role_blend_s),
            ("partnership.linear_admittance_s", q.linear_admittance_s),
            ("partnership.angular_admittance_s", q.angular_admittance_s),
            ("partnership.partner_sweep_mps", q.partner_sweep_mps),
            ("partnership.yield_route_after_s", q.yield_route_after_s),
            ("partnership.yield_radius_m", q.yield_radius_m),
        ] {
            finite(field, v)?;
            if v < 0.0 {
                return Err(ParamsError::NotPositive { field, value: v });
            }
        }
        if q.force_filter_s > 5.0
            || q.linear_admittance_s > 10.0
            || q.angular_admittance_s > 10.0
            || q.role_dwell_s > 30.0
            || q.role_blend_s > 30.0
        {
            return Err(ParamsError::Inconsistent(
                "partnership: force_filter_s must be at most 5 s, linear_admittance_s and angular_admittance_s at most 10 s, \
                 role_dwell_s and role_blend_s at most 30 s"
                    .into(),
            ));
        }
        if h.phi_collab_deg + q.role_hysteresis_deg >= h.phi_adver_deg - q.role_hysteresis_deg {
            return Err(ParamsError::Inconsistent(
                "need human.phi_collab_deg + partnership.role_hysteresis_deg < human.phi_adver_deg - partnership.role_hysteresis_deg"
                    .into(),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_papers() {
        let p = Params::default();
        assert_eq!(p.environment.w_att, 1.01);
        assert_eq!(p.environment.w_rep, 0.99);
        assert_eq!(p.situation.w_e, 1.0);
        assert_eq!(p.situation.w_h, 1.0);
        assert_eq!(p.human.phi_collab_deg, 45.0);
        assert_eq!(p.human.phi_adver_deg, 120.0);
        assert_eq!(p.controller.kp, -2.0);
        assert_eq!(p.controller.kd, -0.35);
        assert_eq!(p.human.saturation_n, 12.0);
        assert_eq!(p.controller.rate_hz, 10.0);
        p.validate().unwrap();
    }

    #[test]
    fn toml_round_trip_and_partial_override() {
        // Both the defaults and the paper's controller come back as they were saved
        // (every choice a value TOML can hold: no option whose absence means another).
        for p in [Params::default(), Params::paper_strict()] {
            let text = p.to_toml_string().unwrap();
            assert_eq!(Params::from_toml_str(&text).unwrap(), p);
        }
        let q = Params::from_toml_str("[controller]\nv_lin_max = 0.3\n").unwrap();
        assert_eq!(q.controller.v_lin_max, 0.3);
        assert_eq!(q.controller.kp, -2.0);
    }

    #[test]
    fn bad_values_name_the_field() {
        let err = Params::from_toml_str("[environment]\nd_max_m = -1.0\n").unwrap_err();
        assert!(err.to_string().contains("environment.d_max_m"), "{err}");
        let err = Params::from_toml_str("[human]\nphi_collab_deg = 130.0\n").unwrap_err();
        assert!(err.to_string().contains("phi_collab_deg"), "{err}");
        let err = Params::from_toml_str("[controller]\nno_such_key = 1\n").unwrap_err();
        assert!(err.to_string().contains("no_such_key"), "{err}");
        for v in ["-0.1", "1.5", "nan", "inf"] {
            let err = Params::from_toml_str(&format!("[controller]\npartner_clearance_m = {v}\n")).unwrap_err();
            assert!(err.to_string().contains("controller.partner_clearance_m"), "{v}: {err}");
        }
    }

    #[test]
    fn alpha_gives_f_rep_min_at_d_max() {
        let e = EnvironmentParams::default();
        // α = −log10(0.6 / 12) = log10(20) ≈ 1.30103
        assert!((e.alpha() - 20f64.log10()).abs() < 1e-12);
    }
}
