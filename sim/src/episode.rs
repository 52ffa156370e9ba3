//! One run: the pair, the volunteer, the sensors and the controller node at a fixed
//! step (100 Hz physics, 10 Hz sensing and control, as on the robot), every message
//! handed to a sink in time order, and the run's outcome and objective measures.

use std::collections::BTreeMap;

use nalgebra::Vector3;
use pia_control::{ControlNode, NodeConfig, NodeCounters};
use pia_forcemodel::{Button, Diagnostics, Params, Pose2, RobotRole, Role, Vec2};
use pia_msgs::{
    ButtonCommand, ForcePrediction, Header, LaserScan, RunInfo, RunMessage, StringMsg, Twist, Vector3 as RosVector3, Wrench,
    WrenchStamped,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

use crate::cohort::Volunteer;
use crate::error::SimError;
use crate::human::Human;
use crate::pair::{Contact, Pair, PairConfig};
use crate::scenario::{RunCondition, Scenario};
use crate::sensors::{self, SensorConfig, frames, ros_time};

/// What a predictor sees at a tick (the sim's hook for the learned predictor).
#[derive(Debug, Clone, Copy)]
pub struct Observation<'a> {
    /// Time [s].
    pub time_s: f64,
    /// Robot pose (odometry).
    pub pose: Pose2,
    /// Robot velocity `[linear, angular]`.
    pub velocity: [f64; 2],
    /// The human's measured force at C, world frame [N] (the last tick's diagnostics).
    pub human_force_c: Vec2,
    /// `F_E,C^norm`, world frame [N] (the last tick's diagnostics).
    pub env_force_norm: Vec2,
    /// The task's goal.
    pub goal: Vec2,
    /// This tick's scan, if not dropped.
    pub scan: Option<&'a LaserScan>,
}

/// A source of force predictions in the loop (the CNN-LSTM in later stages).
pub trait PredictorHook {
    /// A prediction for this tick, or none.
    fn predict(&mut self, obs: &Observation<'_>) -> Option<ForcePrediction>;
}

/// How an episode ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// The robot reached the goal.
    Goal,
    /// The robot's base touched a wall.
    Collision,
    /// Time ran out.
    Timeout,
}

impl Outcome {
    /// The snake_case name.
    pub fn as_str(&self) -> &'static str {
        match self {
            Outcome::Goal => RunInfo::OUTCOME_GOAL,
            Outcome::Collision => RunInfo::OUTCOME_COLLISION,
            Outcome::Timeout => RunInfo::OUTCOME_TIMEOUT,
        }
    }
}

/// Settings of a run beyond the scenario, volunteer and condition.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EpisodeOptions {
    /// The force model's parameters (the robot's role is set by the condition).
    pub params: Params,
    /// The node's timeouts (its condition is set by the run's condition).
    pub node: NodeConfig,
    /// Pair geometry and dynamics.
    pub pair: PairConfig,
    /// Sensor models.
    pub sensors: SensorConfig,
    /// Physics steps per control tick (10 → 100 Hz physics at 10 Hz control).
    pub substeps: u32,
    /// Control period [s].
    pub control_dt_s: f64,
    /// The goal counts as reached within this distance [m].
    pub goal_tolerance_m: f64,
    /// Override of the scenario's timeout [s].
    pub timeout_s: Option<f64>,
    /// `false` runs the robot alone: no human, no bar, no force (the "robot alone" check).
    pub human_present: bool,
}

impl Default for EpisodeOptions {
    fn default() -> Self {
        Self {
            params: Params::default(),
            node: NodeConfig::default(),
            pair: PairConfig::default(),
            sensors: SensorConfig::default(),
            substeps: 10,
            control_dt_s: 0.1,
            goal_tolerance_m: 0.4,
            timeout_s: None,
            human_present: true,
        }
    }
}

/// The outcome and objective measures of a run (the paper's Sec. 5.1 measures).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpisodeResult {
    /// How it ended.
    pub outcome: Outcome,
    /// What touched a wall, for a collision.
    pub contact: Option<String>,
    /// Duration [s].
    pub duration_s: f64,
    /// The robot's path length [m].
    pub path_length_m: f64,
    /// Mean magnitude of the human's force measured at the wrist [N].
    pub mean_force_n: f64,
    /// Maximum of that magnitude [N].
    pub max_force_n: f64,
    /// Mean over the last 25 % of the run [N].
    pub mean_force_last25_n: f64,
    /// Fraction of ticks in each role.
    pub role_fraction: BTreeMap<String, f64>,
    /// Button presses.
    pub button_presses: u32,
    /// Seconds during which the human's body touched a wall (squeezing past).
    pub human_contact_s: f64,
    /// Seconds during which the bar touched a wall.
    pub bar_contact_s: f64,
    /// Ticks with a safety fallback (stale sensors, stale prediction, lost predictor).
    pub fallbacks: u64,
    /// The node's counters.
    pub node: NodeCounters,
    /// Routes the human ended up choosing, per decision point.
    pub routes: Vec<String>,
    /// When the human first saw a sign blocking their route [s].
    pub sign_seen_s: Option<f64>,
    /// Every press `(time [s], button)`.
    pub presses: Vec<(f64, String)>,
    /// The robot's trajectory at 10 Hz `[t, x, y]`.
    #[serde(skip)]
    pub trajectory: Vec<[f64; 3]>,
    /// The measured human force magnitude at 10 Hz.
    #[serde(skip)]
    pub force_series: Vec<f64>,
}

/// A run's identity, recorded in `/pia/run_info`.
#[derive(Debug, Clone, PartialEq)]
pub struct RunId {
    /// Volunteer id.
    pub volunteer: String,
    /// Condition label.
    pub condition: String,
    /// Seed of the run's random numbers.
    pub seed: u64,
}

fn diag_json(d: &Diagnostics, fallback: Option<&pia_control::Fallback>, hint: Option<Vec2>) -> String {
    serde_json::json!({
        "role": d.role,
        "i_im": d.i_im,
        "phi_deg": d.phi_deg,
        "human_force_c": d.human_force_c,
        "env_force_norm": d.env_force_norm,
        "task_force_norm": d.task_force_norm,
        "waypoint": d.waypoint,
        "plan": d.plan,
        "configuration": d.configuration,
        "intentions": d.intentions.iter().map(|a| a.button.as_str()).collect::<Vec<_>>(),
        "stop": d.stop,
        "fallback": fallback,
        "hint": hint,
        "cmd": d.cmd_vel,
    })
    .to_string()
}

/// Runs one episode, handing every message to `sink` in time order.
pub fn run_episode(
    scn: &Scenario,
    volunteer: &Volunteer,
    condition: &RunCondition,
    id: &RunId,
    opts: &EpisodeOptions,
    mut predictor: Option<&mut dyn PredictorHook>,
    sink: &mut dyn FnMut(u64, RunMessage),
) -> Result<EpisodeResult, SimError> {
    let map = scn.build_map()?;
    let mut rng = ChaCha8Rng::seed_from_u64(id.seed);
    let mut params = opts.params.clone();
    params.situation.robot_role = condition.robot_role;
    if condition.robot_role == RobotRole::Follower {
        params.situation.w_att_follower = opts.params.situation.w_att_follower;
    }
    params.validate().map_err(|e| SimError::Scenario(e.to_string()))?;
    let mut node_cfg = opts.node.clone();
    node_cfg.condition = condition.node_condition();
    node_cfg.laser_mount = opts.sensors.laser_mount;
    let mut node = ControlNode::new(params.clone(), Some(map.clone()), node_cfg);
    let goal = scn.goal();
    node.set_goal(goal);
    let mut pair = Pair::new(opts.pair.clone(), scn.start(), &map);
    let mut human = Human::new(&volunteer.traits, scn, &map, condition.buttons, &params.planner, &mut rng);
    let bias_noise = Normal::new(0.0, opts.sensors.force_bias_n.max(1e-12)).map_err(|e| SimError::Scenario(e.to_string()))?;
    let bias = Vector3::new(bias_noise.sample(&mut rng), bias_noise.sample(&mut rng), bias_noise.sample(&mut rng));
    let timeout = opts.timeout_s.unwrap_or(scn.task.timeout_s);
    let dt_ctrl = opts.control_dt_s;
    let substeps = opts.substeps.max(1);
    let dt = dt_ctrl / f64::from(substeps);
    let ns = |t: f64| (t.max(0.0) * 1e9).round() as u64;

    let run_info = |outcome: &str, duration: f64, t: f64| RunInfo {
        header: Header::new(ros_time(t), frames::MAP),
        scenario: scn.name.clone(),
        volunteer: id.volunteer.clone(),
        condition: id.condition.clone(),
        seed: id.seed,
        outcome: outcome.into(),
        duration_s: duration,
        config_json: String::new(),
    };
    let mut first = run_info("", 0.0, 0.0);
    first.config_json =
        serde_json::json!({ "scenario": scn, "traits": volunteer.traits, "options": opts, "condition": condition }).to_string();
    sink(0, RunMessage::RunInfo(first));
    sink(0, RunMessage::TfStatic(sensors::tf_static(&pair, &opts.sensors)));
    sink(0, RunMessage::Goal(sensors::pose_stamped(&Pose2::new(goal.x, goal.y, 0.0), 0.0)));

    let mut cmd: Twist;
    let mut last_cmd_t: f64;
    let mut roles: BTreeMap<String, u64> = Role::ALL.iter().map(|r| (r.as_str().to_string(), 0)).collect();
    let mut ticks = 0u64;
    let mut fallbacks = 0u64;
    let mut forces: Vec<f64> = Vec::new();
    let mut trajectory = Vec::new();
    let mut last_diag: Option<Diagnostics> = None;
    let outcome: Outcome;
    let mut contact: Option<Contact> = None;
    let mut human_contact_s = 0.0;
    let mut sign_seen_s: Option<f64> = None;
    let mut press_log: Vec<(f64, String)> = Vec::new();
    let mut bar_contact_s = 0.0;
    let mut t: f64;
    let mut k: u64 = 0;
    'run: loop {
        t = k as f64 * dt_ctrl;
        let tn = ns(t);
        // --- sensing (10 Hz) ---
        let scan = sensors::lidar(&map, &pair, &opts.sensors, opts.human_present, t, &mut rng);
        let wrench = sensors::wrist_ft(&pair, &human.force, &bias, &opts.sensors, t, &mut rng);
        let odom = sensors::odometry(&pair, t);
        let hpos = pair.human();
        let hpose = Pose2::new(hpos.x, hpos.y, pair.pose.yaw);
        let f_meas = Vec2::new(wrench.wrench.force.x, wrench.wrench.force.y).norm();
        forces.push(f_meas);
        trajectory.push([t, pair.pose.x, pair.pose.y]);
        if let Some(s) = &scan {
            // Malformed input is counted by the node; the simulator's own never is.
            let _ = node.on_scan(s);
        }
        let _ = node.on_odom(&odom);
        let _ = node.on_wrench(&wrench);
        let human_pose = sensors::pose_stamped(&hpose, t);
        let _ = node.on_human_pose(&human_pose);
        // --- the human decides, the predictor predicts ---
        let presses = if opts.human_present { human.tick(t, scn, &map, &pair, &mut rng) } else { Vec::new() };
        if sign_seen_s.is_none() && human.rerouted() {
            sign_seen_s = Some(t);
        }
        let mut button_msgs = Vec::new();
        for b in presses {
            press_log.push((t, b.as_str().to_string()));
            let m = ButtonCommand::new(Header::new(ros_time(t), "handle"), to_wire(b), 0.0, "handle");
            let _ = node.on_button(&m);
            button_msgs.push(m);
        }
        let mut prediction = None;
        if condition.predictor
            && let Some(p) = predictor.as_deref_mut()
        {
            let obs = Observation {
                time_s: t,
                pose: pair.pose,
                velocity: pair.velocity,
                human_force_c: last_diag.as_ref().map_or(Vec2::zeros(), |d| d.human_force_c),
                env_force_norm: last_diag.as_ref().map_or(Vec2::zeros(), |d| d.env_force_norm),
                goal,
                scan: scan.as_ref(),
            };
            prediction = p.predict(&obs);
            if let Some(pr) = &prediction {
                let _ = node.on_prediction(pr);
            }
        }
        // --- control (10 Hz) ---
        let out = node.tick(t);
        ticks += 1;
        if out.fallback.is_some() {
            fallbacks += 1;
        }
        cmd = out.twist;
        last_cmd_t = t;
        if let Some(d) = &out.diagnostics {
            *roles.entry(d.role.as_str().to_string()).or_default() += 1;
        }
        // --- record, in time order within the tick ---
        if let Some(s) = scan {
            sink(tn, RunMessage::Scan(s));
        }
        sink(tn, RunMessage::WristFt(wrench));
        sink(tn, RunMessage::Odom(Box::new(odom)));
        sink(tn, RunMessage::Tf(sensors::tf(&pair, t)));
        sink(tn, RunMessage::RobotPose(sensors::pose_stamped(&pair.pose, t)));
        sink(tn, RunMessage::HumanPose(human_pose));
        for m in button_msgs {
            sink(tn, RunMessage::Buttons(m));
        }
        if let Some(p) = prediction {
            sink(tn, RunMessage::Prediction(p));
        }
        if let Some(d) = &out.diagnostics {
            let e = d.env_force_norm;
            sink(
                tn,
                RunMessage::EnvForce(WrenchStamped {
                    header: Header::new(ros_time(t), frames::MAP),
                    wrench: Wrench { force: RosVector3::new(e.x, e.y, 0.0), torque: RosVector3::new(0.0, 0.0, 0.0) },
                }),
            );
            sink(tn, RunMessage::Diagnostics(StringMsg { data: diag_json(d, out.fallback.as_ref(), out.hint) }));
        }
        sink(tn, RunMessage::CmdVel(cmd));
        last_diag = out.diagnostics;
        if (pair.pose.position() - goal).norm() < opts.goal_tolerance_m {
            outcome = Outcome::Goal;
            break 'run;
        }
        if t >= timeout {
            outcome = Outcome::Timeout;
            break 'run;
        }
        // --- physics (100 Hz) ---
        let beta_target = pair.clear_beta(&map, human.behind());
        for s in 0..substeps {
            let ts = t + dt * f64::from(s);
            let c = if ts - last_cmd_t > opts.pair.watchdog_s { [0.0, 0.0] } else { [cmd.linear.x, cmd.angular.z] };
            if opts.human_present {
                human.update_force(&pair, dt, &mut rng);
            }
            pair.integrate(c, beta_target, dt);
            if opts.human_present && pair.human_contact(&map) {
                human_contact_s += dt;
            }
            if opts.human_present && pair.bar_contact(&map) {
                bar_contact_s += dt;
            }
            if let Some(c) = pair.contact(&map) {
                contact = Some(c);
                outcome = Outcome::Collision;
                t = ts + dt;
                break 'run;
            }
        }
        k += 1;
    }
    let duration = t;
    sink(ns(t), RunMessage::RunInfo(run_info(outcome.as_str(), duration, t)));
    let n = forces.len().max(1) as f64;
    let mean = forces.iter().sum::<f64>() / n;
    let max = forces.iter().copied().fold(0.0, f64::max);
    let tail_start = (forces.len() as f64 * 0.75).floor() as usize;
    let tail = &forces[tail_start.min(forces.len())..];
    let mean_last = if tail.is_empty() { mean } else { tail.iter().sum::<f64>() / tail.len() as f64 };
    let role_fraction = roles.into_iter().map(|(r, c)| (r, c as f64 / ticks.max(1) as f64)).collect();
    Ok(EpisodeResult {
        outcome,
        contact: contact.map(|c| format!("{c:?}").to_lowercase()),
        duration_s: duration,
        path_length_m: pair.path_length_m,
        mean_force_n: mean,
        max_force_n: max,
        mean_force_last25_n: mean_last,
        role_fraction,
        button_presses: human.presses,
        human_contact_s,
        bar_contact_s,
        fallbacks,
        node: node.counters(),
        routes: human.chosen().to_vec(),
        sign_seen_s,
        presses: press_log,
        trajectory,
        force_series: forces,
    })
}

fn to_wire(b: Button) -> pia_msgs::Button {
    // Both enums name the same six commands; the wire code is the contract.
    match pia_msgs::Button::try_from(pia_control::button_to_wire(b)) {
        Ok(w) => w,
        Err(_) => pia_msgs::Button::TakeControl,
    }
}
