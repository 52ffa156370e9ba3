//! One run: the pair, the volunteer, the sensors and the controller node at a fixed
//! step (100 Hz physics, 10 Hz sensing and control, as on the robot), every message
//! handed to a sink in time order, and the run's outcome and objective measures.

use std::collections::BTreeMap;

use nalgebra::Vector3;
use pia_control::{ControlNode, NodeConfig, NodeCounters};
use pia_forcemodel::{Diagnostics, Params, Pose2, RobotRole, Role, Vec2};
use pia_msgs::{
    ButtonCommand, ForcePrediction, Header, IntentionRequest, LaserScan, Odometry, PoseStamped, RunInfo, RunMessage, StringMsg,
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
use crate::partnership::{BaseForceSample, RoleSample, RunPartnership, SpeedSample};
use crate::plausibility::{ForceSample, MotionSample, RunPlausibility};
use crate::sensors::{self, SensorConfig, frames, ros_time};
use pia_control::{RunCondition, Scenario};
mod run;
pub use run::{controller_node, run_episode};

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
///
/// In the predictor conditions the hook sees every message of the run as it is
/// recorded ([`PredictorHook::observe`]: the tick's sensors, then the controller's
/// environment force and goal), and is asked for a prediction at the start of each
/// tick — so a prediction made from tick *k*'s messages is used at tick *k* + 1,
/// as with the live service in lock-step.
pub trait PredictorHook {
    /// A prediction for this tick, or none.
    fn predict(&mut self, obs: &Observation<'_>) -> Option<ForcePrediction>;

    /// One message of the run, at its log time \[ns\] (default: ignored).
    fn observe(&mut self, _log_time_ns: u64, _msg: &RunMessage) {}
}

/// How an episode ended (the wire's [`pia_msgs::Outcome`]).
pub use pia_msgs::Outcome;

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

impl EpisodeOptions {
    /// The node's settings as the lab runs it: [`EpisodeOptions::node`] with the laser
    /// where the simulated sensors mount it (`sensors.laser_mount`), so the controller
    /// reads the scans it is given (its condition is set by the run's, through
    /// [`RunCondition::node_setup`]).
    pub fn node_config(&self) -> NodeConfig {
        NodeConfig { laser_mount: self.sensors.laser_mount, ..self.node.clone() }
    }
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
    /// The robot's questions as the volunteer met them (`ask`).
    #[serde(default)]
    pub requests: RequestTally,
    /// The robot's trajectory at 10 Hz `[t, x, y]`.
    #[serde(skip)]
    pub trajectory: Vec<[f64; 3]>,
    /// The measured human force magnitude at 10 Hz.
    #[serde(skip)]
    pub force_series: Vec<f64>,
    /// The plausibility measures of the run's logged motion and force.
    #[serde(skip)]
    pub plausibility: RunPlausibility,
    /// The partnership measures of the run's logged commands, roles and force.
    #[serde(skip)]
    pub partnership: Option<RunPartnership>,
}

/// The robot's questions in a run as the lab saw them: made (heard by the volunteer),
/// answered before their deadline, answered after it, never answered. The same in
/// process and live (the controller's own view, with the answers it found unneeded,
/// is [`NodeCounters`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct RequestTally {
    /// Requests the volunteer heard.
    pub made: u32,
    /// Answered in time.
    pub answered: u32,
    /// Answered after the deadline.
    pub late: u32,
    /// Never answered.
    pub ignored: u32,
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

/// One tick's sensor readings and the volunteer's button presses, as ROS 2 messages.
#[derive(Debug, Clone)]
pub struct Sensed {
    /// Tick time [s].
    pub t: f64,
    /// The laser scan (none when the frame was lost).
    pub scan: Option<LaserScan>,
    /// The wrist force/torque reading.
    pub wrench: WrenchStamped,
    /// Odometry.
    pub odom: Odometry,
    /// `/tf` (odom → base).
    pub tf: pia_msgs::TFMessage,
    /// The robot's pose (motion capture).
    pub robot_pose: PoseStamped,
    /// The person's pose (motion capture).
    pub human_pose: PoseStamped,
    /// Buttons pressed at this tick.
    pub buttons: Vec<ButtonCommand>,
}

impl Sensed {
    /// Every message of the tick in recording order (scan, wrist, odometry, tf, poses, buttons).
    pub fn messages(&self) -> Vec<RunMessage> {
        let mut out = Vec::with_capacity(6 + self.buttons.len());
        if let Some(s) = &self.scan {
            out.push(RunMessage::Scan(s.clone()));
        }
        out.push(RunMessage::WristFt(self.wrench.clone()));
        out.push(RunMessage::Odom(Box::new(self.odom.clone())));
        out.push(RunMessage::Tf(self.tf.clone()));
        out.push(RunMessage::RobotPose(self.robot_pose.clone()));
        out.push(RunMessage::HumanPose(self.human_pose.clone()));
        out.extend(self.buttons.iter().cloned().map(RunMessage::Buttons));
        out
    }
}

/// The simulated lab of one run as a steppable world: the pair, the volunteer and the
/// sensors, without the controller. [`run_episode`] drives it with an in-process
/// [`ControlNode`]; the live simulator drives it with commands from the wire.
///
/// A tick is: [`World::sense`] (sensors at the tick time, the human decides),
/// [`World::end`] (goal or timeout?), [`World::command`] (the newest `cmd_vel`),
/// [`World::advance`] (physics to the next tick, with the base's watchdog).
pub struct World {
    scn: Scenario,
    id: RunId,
    opts: EpisodeOptions,
    map: pia_forcemodel::Map,
    rng: ChaCha8Rng,
    params: Params,
    pair: Pair,
    human: Human,
    bias: Vector3<f64>,
    goal: Vec2,
    timeout: f64,
    k: u64,
    t: f64,
    cmd: [f64; 2],
    last_cmd_t: Option<f64>,
    roles: BTreeMap<String, u64>,
    role_ticks: u64,
    fallbacks: u64,
    forces: Vec<f64>,
    trajectory: Vec<[f64; 3]>,
    contact: Option<Contact>,
    human_contact_s: f64,
    bar_contact_s: f64,
    sign_seen_s: Option<f64>,
    press_log: Vec<(f64, String)>,
    config_json: String,
    motion: Vec<MotionSample>,
    wrist: Vec<ForceSample>,
    base_force: Vec<BaseForceSample>,
    speeds: Vec<SpeedSample>,
    role_samples: Vec<RoleSample>,
    ft_sum: Vec2,
    ft_samples: u32,
    /// Requests heard and not answered yet: (id, when, deadline [s]).
    open_requests: Vec<(u32, f64, f64)>,
    requests: RequestTally,
}

impl World {
    /// Builds the run's world. The force model's parameters for the controller
    /// (the condition's robot role set) are [`World::params`].
    pub fn new(
        scn: &Scenario,
        volunteer: &Volunteer,
        condition: &RunCondition,
        id: &RunId,
        opts: &EpisodeOptions,
    ) -> Result<World, SimError> {
        let map = scn.build_map()?;
        let mut rng = ChaCha8Rng::seed_from_u64(id.seed);
        let mut params = opts.params.clone();
        params.situation.robot_role = condition.robot_role;
        if condition.robot_role == RobotRole::Follower {
            params.situation.w_att_follower = opts.params.situation.w_att_follower;
        }
        params.validate()?;
        let pair = Pair::new(opts.pair.clone(), scn.start(), &map);
        let human = Human::new(&volunteer.traits, scn, &map, &pair, condition.buttons, &params.planner, &mut rng);
        let bias_noise = Normal::new(0.0, opts.sensors.force_bias_n.max(1e-12))?;
        let bias = Vector3::new(bias_noise.sample(&mut rng), bias_noise.sample(&mut rng), bias_noise.sample(&mut rng));
        let config_json =
            serde_json::json!({ "scenario": scn, "traits": volunteer.traits, "options": opts, "condition": condition })
                .to_string();
        Ok(World {
            scn: scn.clone(),
            id: id.clone(),
            opts: opts.clone(),
            goal: scn.goal(),
            timeout: opts.timeout_s.unwrap_or(scn.task.timeout_s),
            map,
            rng,
            params,
            pair,
            human,
            bias,
            k: 0,
            t: 0.0,
            cmd: [0.0, 0.0],
            last_cmd_t: None,
            roles: Role::ALL.iter().map(|r| (r.as_str().to_string(), 0)).collect(),
            role_ticks: 0,
            fallbacks: 0,
            forces: Vec::new(),
            trajectory: Vec::new(),
            contact: None,
            human_contact_s: 0.0,
            bar_contact_s: 0.0,
            sign_seen_s: None,
            press_log: Vec::new(),
            config_json,
            motion: Vec::new(),
            wrist: Vec::new(),
            base_force: Vec::new(),
            speeds: Vec::new(),
            role_samples: Vec::new(),
            ft_sum: Vec2::zeros(),
            ft_samples: 0,
            open_requests: Vec::new(),
            requests: RequestTally::default(),
        })
    }

    /// The controller's force-model parameters (the condition's robot role set).
    pub fn params(&self) -> &Params {
        &self.params
    }

    /// The lab's map.
    pub fn map(&self) -> &pia_forcemodel::Map {
        &self.map
    }

    /// The task's goal.
    pub fn goal(&self) -> Vec2 {
        self.goal
    }

    /// The current tick's time [s].
    pub fn time(&self) -> f64 {
        self.t
    }

    /// The current tick's time [ns].
    pub fn time_ns(&self) -> u64 {
        ns(self.t)
    }

    /// The robot's pose now (ground truth).
    pub fn robot_pose(&self) -> Pose2 {
        self.pair.pose
    }

    /// The robot's velocity now `[linear, angular]` (ground truth).
    pub fn velocity(&self) -> [f64; 2] {
        self.pair.velocity
    }

    fn run_info(&self, outcome: &str, duration: f64) -> RunInfo {
        RunInfo {
            header: Header::new(ros_time(self.t), frames::MAP),
            scenario: self.scn.name.clone(),
            volunteer: self.id.volunteer.clone(),
            condition: self.id.condition.clone(),
            seed: self.id.seed,
            outcome: outcome.into(),
            duration_s: duration,
            config_json: String::new(),
        }
    }

    /// The messages of time 0, before the first tick: run info (with the whole
    /// configuration as JSON), static transforms and the goal.
    pub fn preamble(&self) -> Vec<RunMessage> {
        let mut first = self.run_info("", 0.0);
        first.config_json = self.config_json.clone();
        let g = self.goal;
        vec![
            RunMessage::RunInfo(first),
            RunMessage::TfStatic(sensors::tf_static(&self.pair, &self.opts.sensors)),
            RunMessage::Goal(sensors::pose_stamped(&Pose2::new(g.x, g.y, 0.0), 0.0)),
        ]
    }

    /// Senses at the current tick: LiDAR, wrist F/T, odometry, poses; the volunteer
    /// looks around and may press buttons.
    pub fn sense(&mut self) -> Sensed {
        let t = self.t;
        let opts = &self.opts;
        let body = self.human.body();
        let partner = opts.human_present.then_some((body.position, body.heading));
        let scan = sensors::lidar(&self.map, &self.pair, &opts.sensors, partner, t, &mut self.rng);
        // The driver publishes the mean over its period of what it sampled.
        let transmitted = if self.ft_samples > 0 {
            self.ft_sum / f64::from(self.ft_samples)
        } else {
            sensors::transmitted_force(&self.pair, &self.human.force)
        };
        self.ft_sum = Vec2::zeros();
        self.ft_samples = 0;
        let wrench = sensors::wrist_ft(&self.pair, &transmitted, &self.bias, &opts.sensors, t, &mut self.rng);
        let odom = sensors::odometry(&self.pair, t);
        // Motion capture of the body's centre: sub-millimetre noise.
        let body = self.human.body();
        let (hpos, hyaw) = (body.position, body.heading);
        let mocap = self.opts.sensors.mocap_noise_m.max(1e-12);
        let jitter =
            Normal::new(0.0, mocap).map_or(Vec2::zeros(), |n| Vec2::new(n.sample(&mut self.rng), n.sample(&mut self.rng)));
        let hpose = Pose2::new(hpos.x + jitter.x, hpos.y + jitter.y, hyaw);
        if opts.human_present {
            self.motion.push(MotionSample { t, human: hpose.position(), robot: self.pair.pose.position() });
            self.wrist.push(ForceSample { t, force: Vec2::new(wrench.wrench.force.x, wrench.wrench.force.y) });
            let yaw = opts.sensors.ft_rpy_deg[2].to_radians();
            let f = Pose2::new(0.0, 0.0, yaw).vector_to_world(Vec2::new(wrench.wrench.force.x, wrench.wrench.force.y));
            self.base_force.push(BaseForceSample { t, force: f });
        }
        self.forces.push(Vec2::new(wrench.wrench.force.x, wrench.wrench.force.y).norm());
        self.trajectory.push([t, self.pair.pose.x, self.pair.pose.y]);
        let presses =
            if opts.human_present { self.human.tick(t, &self.scn, &self.map, &self.pair, &mut self.rng) } else { Vec::new() };
        if self.sign_seen_s.is_none() && self.human.rerouted() {
            self.sign_seen_s = Some(t);
        }
        let mut buttons = Vec::new();
        for (b, reply_to) in presses {
            self.press_log.push((t, b.as_str().to_string()));
            if let Some(i) = self.open_requests.iter().position(|r| r.0 == reply_to && reply_to != 0) {
                let (_, at, deadline) = self.open_requests.swap_remove(i);
                if t <= at + deadline + 1e-9 {
                    self.requests.answered += 1;
                } else {
                    self.requests.late += 1;
                }
            }
            buttons.push(ButtonCommand::new(Header::new(ros_time(t), "handle"), b, 0.0, "handle").replying_to(reply_to));
        }
        Sensed {
            t,
            scan,
            wrench,
            odom,
            tf: sensors::tf(&self.pair, t),
            robot_pose: sensors::pose_stamped(&self.pair.pose, t),
            human_pose: sensors::pose_stamped(&hpose, t),
            buttons,
        }
    }

    /// The robot's question reaches the volunteer (a display or a voice on the handle);
    /// a request that is not well formed is not heard.
    pub fn hear(&mut self, request: &IntentionRequest) {
        let Ok(options) = request.buttons() else { return };
        if request.validate().is_ok() && self.opts.human_present {
            self.requests.made += 1;
            self.open_requests.push((request.id, self.t, f64::from(request.deadline_s)));
            self.human.hear(self.t, request.id, &options, &self.scn, self.pair.pose, &mut self.rng);
        }
    }

    /// Whether the run ends at this tick: the goal is reached or time is up.
    pub fn end(&self) -> Option<Outcome> {
        if (self.pair.pose.position() - self.goal).norm() < self.opts.goal_tolerance_m {
            Some(Outcome::Goal)
        } else if self.t >= self.timeout {
            Some(Outcome::Timeout)
        } else {
            None
        }
    }

    /// The base receives `cmd_vel` `[linear, angular]` now. A non-finite command is
    /// refused (the base keeps its last valid one; its watchdog still runs).
    pub fn command(&mut self, cmd: [f64; 2]) -> bool {
        if !(cmd[0].is_finite() && cmd[1].is_finite()) {
            return false;
        }
        self.cmd = cmd;
        self.last_cmd_t = Some(self.t);
        self.speeds.push(SpeedSample { t: self.t, linear: cmd[0] });
        true
    }

    /// Stops the base now (its controller is gone): a zero command, as of now.
    pub fn stop_base(&mut self) {
        self.cmd = [0.0, 0.0];
        self.last_cmd_t = Some(self.t);
    }

    /// Seconds since the last command (infinite before the first).
    pub fn command_age_s(&self) -> f64 {
        self.last_cmd_t.map_or(f64::INFINITY, |c| self.t - c)
    }

    /// Counts the controller's role at this tick (for the role percentages).
    pub fn record_role(&mut self, role: Role) {
        *self.roles.entry(role.as_str().to_string()).or_default() += 1;
        self.role_samples.push(RoleSample { t: self.t, role });
    }

    /// Counts a controller tick, and whether it was a safety fallback.
    pub fn record_tick(&mut self, fallback: bool) {
        self.role_ticks += 1;
        if fallback {
            self.fallbacks += 1;
        }
    }

    /// Integrates the physics to the next tick (100 Hz): the base follows its last
    /// command unless it is older than its watchdog, then stops. A collision ends the run.
    pub fn advance(&mut self) -> Option<Outcome> {
        let substeps = self.opts.substeps.max(1);
        let dt = self.opts.control_dt_s / f64::from(substeps);
        let present = self.opts.human_present;
        for s in 0..substeps {
            let ts = self.t + dt * f64::from(s);
            let fresh = self.last_cmd_t.is_some_and(|c| ts - c <= self.opts.pair.watchdog_s);
            let c = if fresh { self.cmd } else { [0.0, 0.0] };
            let (torque, damping, beta_ref) = if present {
                self.human.update_body(&self.pair, &self.map, dt, &mut self.rng);
                (self.pair.yaw_torque(&self.human.force), self.human.arm_damping(), self.human.slot_beta())
            } else {
                (0.0, 0.0, self.pair.beta)
            };
            self.pair.integrate(c, torque, damping, beta_ref, dt);
            self.ft_sum += sensors::transmitted_force(&self.pair, &self.human.force);
            self.ft_samples += 1;
            if present && self.human.brushing() {
                self.human_contact_s += dt;
            }
            if present && self.pair.bar_contact(&self.map) {
                self.bar_contact_s += dt;
            }
            if let Some(c) = self.pair.contact(&self.map) {
                self.contact = Some(c);
                self.t = ts + dt;
                return Some(Outcome::Collision);
            }
        }
        self.k += 1;
        self.t = self.k as f64 * self.opts.control_dt_s;
        None
    }

    /// Ends the run: the final run info message (at the end time) and the measures.
    pub fn finish(self, outcome: Outcome, node: NodeCounters) -> (RunMessage, EpisodeResult) {
        let duration = self.t;
        let last = RunMessage::RunInfo(self.run_info(outcome.as_str(), duration));
        let (mean, max, mean_last) = force_measures(&self.forces);
        let plausibility = RunPlausibility::measure(&self.motion, &self.wrist, Some(&self.map), self.opts.pair.human_radius_m);
        let partnership =
            self.opts.human_present.then(|| RunPartnership::measure(&self.speeds, &self.role_samples, &self.base_force));
        let ticks = self.role_ticks.max(1) as f64;
        let role_fraction = self.roles.into_iter().map(|(r, c)| (r, c as f64 / ticks)).collect();
        let result = EpisodeResult {
            outcome,
            contact: self.contact.map(|c| format!("{c:?}").to_lowercase()),
            duration_s: duration,
            path_length_m: self.pair.path_length_m,
            mean_force_n: mean,
            max_force_n: max,
            mean_force_last25_n: mean_last,
            role_fraction,
            button_presses: self.human.presses,
            human_contact_s: self.human_contact_s,
            bar_contact_s: self.bar_contact_s,
            fallbacks: self.fallbacks,
            node,
            routes: self.human.chosen().to_vec(),
            sign_seen_s: self.sign_seen_s,
            presses: self.press_log,
            requests: RequestTally { ignored: self.open_requests.len() as u32, ..self.requests },
            trajectory: self.trajectory,
            force_series: self.forces,
            plausibility,
            partnership,
        };
        (last, result)
    }
}

/// The run's force measures from its force magnitudes at 10 Hz [N]: the mean, the
/// maximum and the mean over the last 25 % of the run (the whole run's mean when that
/// is empty); a lab's recording is measured by the same function.
pub fn force_measures(forces: &[f64]) -> (f64, f64, f64) {
    let n = forces.len().max(1) as f64;
    let mean = forces.iter().sum::<f64>() / n;
    let max = forces.iter().copied().fold(0.0, f64::max);
    let tail = &forces[((forces.len() as f64 * 0.75).floor() as usize).min(forces.len())..];
    let mean_last = if tail.is_empty() { mean } else { tail.iter().sum::<f64>() / tail.len() as f64 };
    (mean, max, mean_last)
}

fn ns(t: f64) -> u64 {
    (t.max(0.0) * 1e9).round() as u64
}
