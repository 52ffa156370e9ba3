//! The controller node state machine.

use nalgebra::Vector3;
use pia_forcemodel::{
    Button, ButtonPress, Command, Controller, Diagnostics, Effect, HumanInput, Inputs, LIMITS, Map, MapSpec, ObstacleInput,
    OccupancyView, Params, Pose2, Scan, Vec2,
};
use pia_msgs::{
    ButtonCommand, ForcePrediction, Header, IntentionRequest, LaserScan, OccupancyGrid, Odometry, PoseStamped, Twist,
    Vector3 as RosVector3, WrenchStamped,
};
use serde::{Deserialize, Serialize};

use crate::ask::{AskSettings, Asker};

pub use pia_msgs::{Condition, Fallback, UnknownCondition};
mod inputs;

/// ROS frame names the node reads and writes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FrameIds {
    /// The fixed world frame.
    pub map: String,
    /// The odometry frame.
    pub odom: String,
    /// The robot's base (frame C).
    pub base: String,
    /// The LiDAR.
    pub laser: String,
    /// The wrist force/torque sensor.
    pub wrist_ft: String,
}

impl Default for FrameIds {
    fn default() -> Self {
        Self {
            map: "map".into(),
            odom: "odom".into(),
            base: "base_footprint".into(),
            laser: "base_laser_link".into(),
            wrist_ft: "wrist_right_ft_link".into(),
        }
    }
}

/// The node's configuration (safety timeouts, condition, frames).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NodeConfig {
    /// What is merged.
    pub condition: Condition,
    /// No scan or odometry for this long → zero velocity [s].
    pub sensor_timeout_s: f64,
    /// Predictions older than this are ignored [s].
    pub prediction_max_age_s: f64,
    /// The predicted force's mean direction places the human's heading this far ahead [m].
    pub hint_distance_m: f64,
    /// Below this mean predicted force the prediction gives no heading [N].
    pub hint_min_force_n: f64,
    /// With both: a route button overrides the predictor this long after its press [s].
    pub explicit_override_s: f64,
    /// The LiDAR's mounting pose on the base `[x, y, yaw]` (TIAGo: 0.202 m forward).
    pub laser_mount: [f64; 3],
    /// A message stamped more than this ahead of the node's clock is refused (counted
    /// as `future_stamps`) and never becomes the newest of its kind [s]. At least one
    /// control period, so a sensor that arrives before its tick's `/clock` is kept.
    pub future_tolerance_s: f64,
    /// Frame names.
    pub frames: FrameIds,
    /// With `ask`: the robot asks when the most likely route's probability under the
    /// prediction is below `1 − ask_threshold` (in [0, 1); 0 asks unless certain).
    pub ask_threshold: f64,
    /// With `ask`: it asks only within this distance of a decision point ahead [m].
    pub ask_radius_m: f64,
    /// With `ask`: how long it waits for an answer [s].
    pub ask_deadline_s: f64,
}

impl Default for NodeConfig {
    fn default() -> Self {
        Self {
            condition: Condition::Baseline,
            sensor_timeout_s: 0.3,
            prediction_max_age_s: 0.2,
            hint_distance_m: 1.0,
            hint_min_force_n: 2.0,
            explicit_override_s: 1.0,
            laser_mount: pia_forcemodel::TIAGO.laser_mount,
            future_tolerance_s: 0.5,
            frames: FrameIds::default(),
            ask_threshold: 0.3,
            ask_radius_m: 2.5,
            ask_deadline_s: 3.0,
        }
    }
}

impl NodeConfig {
    /// Checks the timeouts and tolerances: finite, positive, and a future tolerance of
    /// at least one control period at `rate_hz`.
    ///
    /// # Errors
    /// [`NodeConfigError`] naming the field.
    pub fn validate(&self, rate_hz: f64) -> Result<(), NodeConfigError> {
        let positive = [
            ("sensor_timeout_s", self.sensor_timeout_s),
            ("prediction_max_age_s", self.prediction_max_age_s),
            ("hint_distance_m", self.hint_distance_m),
            ("future_tolerance_s", self.future_tolerance_s),
            ("ask_radius_m", self.ask_radius_m),
            ("ask_deadline_s", self.ask_deadline_s),
        ];
        for (field, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(NodeConfigError { field, reason: format!("{v} must be finite and above 0") });
            }
        }
        for (field, v) in [("hint_min_force_n", self.hint_min_force_n), ("explicit_override_s", self.explicit_override_s)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(NodeConfigError { field, reason: format!("{v} must be finite and at least 0") });
            }
        }
        if self.condition == Condition::Paper {
            return Err(NodeConfigError {
                field: "condition",
                reason: "paper is each scenario's own condition: name the condition it resolves to (baseline, buttons, leader or follower)".into(),
            });
        }
        if !(0.0..1.0).contains(&self.ask_threshold) {
            return Err(NodeConfigError { field: "ask_threshold", reason: format!("{} must be in [0, 1)", self.ask_threshold) });
        }
        if self.laser_mount.iter().any(|v| !v.is_finite()) {
            return Err(NodeConfigError { field: "laser_mount", reason: "not finite".into() });
        }
        if rate_hz.is_finite() && rate_hz > 0.0 && self.future_tolerance_s < 1.0 / rate_hz {
            return Err(NodeConfigError {
                field: "future_tolerance_s",
                reason: format!(
                    "{} s is under one control period ({} s): a sensor arriving before its tick's clock would be refused",
                    self.future_tolerance_s,
                    1.0 / rate_hz
                ),
            });
        }
        Ok(())
    }
}

/// A node setting out of range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("node config {field}: {reason}")]
pub struct NodeConfigError {
    /// The field.
    pub field: &'static str,
    /// Why.
    pub reason: String,
}

/// A message the node could not use (counted and dropped by the caller).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum NodeError {
    /// A number was NaN or infinite.
    #[error("{topic}: non-finite value in {field}")]
    NotFinite {
        /// The message kind.
        topic: &'static str,
        /// The field.
        field: &'static str,
    },
    /// Older than the newest message of its kind already held.
    #[error("{topic}: out of order (stamp {stamp_s:.3} s < newest {newest_s:.3} s)")]
    OutOfOrder {
        /// The message kind.
        topic: &'static str,
        /// Its stamp [s].
        stamp_s: f64,
        /// The newest held [s].
        newest_s: f64,
    },
    /// A button code the node does not know.
    #[error("buttons: unknown command code {0}")]
    UnknownButton(u8),
    /// A prediction whose arrays disagree with its horizon.
    #[error("prediction")]
    BadPrediction(#[source] pia_msgs::ForcePredictionError),
    /// A scan whose geometry is impossible.
    #[error("scan: {0}")]
    BadScan(String),
    /// A map (an occupancy grid) that makes no map.
    #[error("map: {0}")]
    BadMap(String),
    /// A goal in a frame the node cannot place (it works in the map's frame).
    #[error("{topic}: frame {frame:?} (expected \"map\" or none)")]
    Frame {
        /// The message kind.
        topic: &'static str,
        /// Its frame.
        frame: String,
    },
    /// A finite value beyond the plausibility limits ([`pia_forcemodel::LIMITS`]).
    #[error("{topic}: {field} = {value} is beyond the plausible ±{limit}")]
    Implausible {
        /// The message kind.
        topic: &'static str,
        /// The field.
        field: &'static str,
        /// The largest offending magnitude.
        value: f64,
        /// The limit.
        limit: f64,
    },
    /// More button presses between two ticks than one step takes.
    #[error("buttons: more than {limit} presses since the last tick")]
    TooManyPresses {
        /// The most one tick takes.
        limit: usize,
    },
    /// A header stamp that is not a time (nanoseconds of 10⁹ or more, negative seconds).
    #[error("{topic}: bad stamp")]
    BadStamp {
        /// The message kind.
        topic: &'static str,
        /// What is wrong with it.
        #[source]
        source: pia_msgs::TimeError,
    },
    /// Stamped further ahead of the node's clock than `future_tolerance_s`.
    #[error("{topic}: stamped {ahead_s:.3} s ahead of this node's clock ({clock_s:.3} s); refused")]
    FromTheFuture {
        /// The message kind.
        topic: &'static str,
        /// How far ahead [s].
        ahead_s: f64,
        /// The node's clock [s].
        clock_s: f64,
    },
}

/// Running counts of the node's fallbacks and drops.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct NodeCounters {
    /// Ticks run.
    pub ticks: u64,
    /// Ticks with zero velocity for a stale or missing sensor.
    pub stale_sensor: u64,
    /// Ticks without a goal.
    pub no_goal: u64,
    /// Ticks whose prediction was too old.
    pub stale_prediction: u64,
    /// Ticks without a live predictor (in a predictor condition).
    pub predictor_lost: u64,
    /// Ticks that used a prediction.
    pub prediction_used: u64,
    /// Button presses ignored (condition without buttons).
    pub ignored_buttons: u64,
    /// Messages dropped as out of order.
    pub out_of_order: u64,
    /// Messages dropped as malformed (NaN, bad geometry, unknown code, a bad stamp).
    pub malformed: u64,
    /// Messages refused as stamped ahead of the node's clock.
    #[serde(default)]
    pub future_stamps: u64,
    /// Messages refused for a finite value beyond the plausibility limits.
    #[serde(default)]
    pub implausible: u64,
    /// Maps taken from ROS (`on_map`).
    #[serde(default)]
    pub maps: u64,
    /// Intention requests made (`ask`).
    #[serde(default)]
    pub requests: u64,
    /// Requests answered before their deadline.
    #[serde(default)]
    pub answered: u64,
    /// Requests answered after their deadline.
    #[serde(default)]
    pub late_answers: u64,
    /// Requests whose deadline passed unanswered (answered late, or never).
    #[serde(default)]
    pub lapsed: u64,
    /// Answers that chose the route the prediction found most likely (the request
    /// was not needed).
    #[serde(default)]
    pub unneeded: u64,
    /// Presses that name a request never made, or one already answered.
    #[serde(default)]
    pub stray_replies: u64,
}

/// One tick's result.
#[derive(Debug, Clone, PartialEq)]
pub struct TickOutput {
    /// The velocity command (zero on a safety fallback).
    pub twist: Twist,
    /// The controller's diagnostics, when it ran.
    pub diagnostics: Option<Diagnostics>,
    /// The fallback taken, if any.
    pub fallback: Option<Fallback>,
    /// The planner hint used this tick, if any.
    pub hint: Option<Vec2>,
    /// The question to put to the person this tick (`ask`), if any.
    pub request: Option<IntentionRequest>,
}

/// The controller node.
#[derive(Debug, Clone)]
pub struct ControlNode {
    controller: Controller,
    cfg: NodeConfig,
    goal: Option<Vec2>,
    scan: Option<(f64, Scan)>,
    odom: Option<(f64, Pose2, Command)>,
    wrench: Option<(f64, Vector3<f64>)>,
    human: Option<(f64, Vec2)>,
    prediction: Option<(f64, ForcePrediction)>,
    predictor_alive: bool,
    buttons: Vec<ButtonPress>,
    route_pressed_at: Option<f64>,
    last_route_active: bool,
    counters: NodeCounters,
    /// The receiver's clock: the last `set_clock` or tick [s].
    clock: Option<f64>,
    /// Per sensor (scan, odom): how far ahead its last refused message was, and when.
    refused_ahead: [Option<(f64, f64)>; 2],
    asker: Asker,
}

/// The sensors whose loss stops the base, for the clock-ahead diagnostic.
fn sensor_index(topic: &str) -> Option<usize> {
    match topic {
        "scan" => Some(0),
        "odom" => Some(1),
        _ => None,
    }
}

/// The largest magnitude among `vs` if it is beyond `limit` (all finite, checked before).
fn beyond(vs: &[f64], limit: f64) -> Option<f64> {
    let m = vs.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    (m > limit).then_some(m)
}

fn finite3(v: &RosVector3) -> bool {
    v.x.is_finite() && v.y.is_finite() && v.z.is_finite()
}

impl ControlNode {
    /// A node running `params` on `map` (or none) with `cfg`.
    pub fn new(params: Params, map: Option<Map>, cfg: NodeConfig) -> Self {
        Self {
            controller: Controller::new(params, map),
            cfg,
            goal: None,
            scan: None,
            odom: None,
            wrench: None,
            human: None,
            prediction: None,
            predictor_alive: true,
            buttons: Vec::new(),
            route_pressed_at: None,
            last_route_active: false,
            counters: NodeCounters::default(),
            clock: None,
            refused_ahead: [None; 2],
            asker: Asker::default(),
        }
    }

    /// Tells the node the time on its own clock (the system clock, or the simulated
    /// clock it follows) [s]: messages stamped beyond it by more than the tolerance are
    /// refused. A tick sets it too.
    pub fn set_clock(&mut self, now: f64) {
        if now.is_finite() {
            self.clock = Some(now);
        }
    }

    /// A message's stamp [s], checked: a valid time, not ahead of the clock.
    fn stamp(&mut self, topic: &'static str, stamp: &pia_msgs::Time) -> Result<f64, NodeError> {
        let t = match stamp.validate() {
            Ok(t) => t.to_secs_f64(),
            Err(source) => {
                self.counters.malformed += 1;
                return Err(NodeError::BadStamp { topic, source });
            }
        };
        if let Some(clock) = self.clock
            && t - clock > self.cfg.future_tolerance_s
        {
            self.counters.future_stamps += 1;
            if let Some(i) = sensor_index(topic) {
                self.refused_ahead[i] = Some((t - clock, clock));
            }
            return Err(NodeError::FromTheFuture { topic, ahead_s: t - clock, clock_s: clock });
        }
        if let Some(i) = sensor_index(topic) {
            self.refused_ahead[i] = None;
        }
        Ok(t)
    }

    /// Forgets held messages stamped beyond `now` + the tolerance (taken before the
    /// node knew its clock); each counts as a future stamp.
    fn drop_future(&mut self, now: f64) {
        let limit = now + self.cfg.future_tolerance_s;
        let mut dropped = 0;
        let mut over = |t: Option<f64>| {
            t.is_some_and(|t| t > limit) && {
                dropped += 1;
                true
            }
        };
        if over(self.scan.as_ref().map(|(t, _)| *t)) {
            self.scan = None;
        }
        if over(self.odom.map(|(t, _, _)| t)) {
            self.odom = None;
        }
        if over(self.wrench.map(|(t, _)| t)) {
            self.wrench = None;
        }
        if over(self.human.map(|(t, _)| t)) {
            self.human = None;
        }
        if over(self.prediction.as_ref().map(|(t, _)| *t)) {
            self.prediction = None;
        }
        self.counters.future_stamps += dropped;
    }

    /// The configuration.
    pub fn config(&self) -> &NodeConfig {
        &self.cfg
    }

    /// The controller (for its parameters, counters and plan).
    pub fn controller(&self) -> &Controller {
        &self.controller
    }

    /// The counters so far.
    pub fn counters(&self) -> NodeCounters {
        self.counters
    }

    /// Sets the task's goal (world frame).
    pub fn set_goal(&mut self, goal: Vec2) {
        self.goal = Some(goal);
    }

    /// Sets the map the planner plans on (world frame; a ROS map's frame is the world's).
    pub fn set_map(&mut self, map: Map) {
        self.controller.set_map(Some(map));
    }

    /// The goal, if set.
    pub fn goal(&self) -> Option<Vec2> {
        self.goal
    }

    /// Tells the node whether the predictor's liveliness token is present.
    pub fn set_predictor_alive(&mut self, alive: bool) {
        self.predictor_alive = alive;
    }

    fn zero(&mut self, fallback: Fallback) -> TickOutput {
        TickOutput { twist: Twist::default(), diagnostics: None, fallback: Some(fallback), hint: None, request: None }
    }

    /// The planner hint from the newest prediction, if it may be used now.
    fn hint(&mut self, now: f64, pose: &Pose2) -> (Option<Vec2>, Option<Fallback>) {
        if !self.cfg.condition.uses_predictor() {
            return (None, None);
        }
        if !self.predictor_alive {
            self.counters.predictor_lost += 1;
            return (None, Some(Fallback::PredictorLost));
        }
        let Some((t, pred)) = &self.prediction else {
            self.counters.stale_prediction += 1;
            return (None, Some(Fallback::StalePrediction { age_s: f64::INFINITY }));
        };
        let age = now - t;
        if age > self.cfg.prediction_max_age_s {
            self.counters.stale_prediction += 1;
            return (None, Some(Fallback::StalePrediction { age_s: age }));
        }
        // With both systems, the explicit route choice overrides after its first second.
        if matches!(self.cfg.condition, Condition::Both | Condition::Ask)
            && let Some(tp) = self.route_pressed_at
            && now - tp >= self.cfg.explicit_override_s
            && self.route_in_force()
        {
            return (None, None);
        }
        self.counters.prediction_used += 1;
        let n = pred.force_x.len().max(1) as f64;
        let mean = Vec2::new(
            pred.force_x.iter().map(|v| f64::from(*v)).sum::<f64>() / n,
            pred.force_y.iter().map(|v| f64::from(*v)).sum::<f64>() / n,
        );
        if mean.norm() < self.cfg.hint_min_force_n {
            return (None, None);
        }
        // Frame C is the base frame unless the prediction says the world frame.
        let dir_world = if pred.header.frame_id == self.cfg.frames.map { mean } else { pose.vector_to_world(mean) };
        let hint = dir_world.try_normalize(1e-9).map(|u| pose.position() + u * self.cfg.hint_distance_m);
        (hint, None)
    }

    /// True if the last step had a route intention in force.
    fn route_in_force(&self) -> bool {
        self.last_route_active
    }

    /// Runs one control cycle at time `now` [s] (the clock all processes follow).
    pub fn tick(&mut self, now: f64) -> TickOutput {
        self.counters.ticks += 1;
        self.set_clock(now);
        self.drop_future(now);
        let Some(goal) = self.goal else {
            self.counters.no_goal += 1;
            return self.zero(Fallback::NoGoal);
        };
        let timeout = self.cfg.sensor_timeout_s;
        let scan_age = self.scan.as_ref().map_or(f64::INFINITY, |(t, _)| now - t);
        let odom_age = self.odom.map_or(f64::INFINITY, |(t, _, _)| now - t);
        for (sensor, age) in [("scan", scan_age), ("odom", odom_age)] {
            if age.is_nan() || age > timeout {
                self.counters.stale_sensor += 1;
                // Messages that arrive but are all refused as future: say so, with the offset.
                if let Some((ahead_s, at)) = sensor_index(sensor).and_then(|i| self.refused_ahead[i])
                    && now - at <= timeout
                {
                    return self.zero(Fallback::ClockAhead { sensor: sensor.into(), ahead_s });
                }
                return self.zero(Fallback::StaleSensor { sensor: sensor.into(), age_s: age });
            }
        }
        let Some((_, pose, velocity)) = self.odom else {
            return self.zero(Fallback::StaleSensor { sensor: "odom".into(), age_s: f64::INFINITY });
        };
        let (hint, fallback) = self.hint(now, &pose);
        let human = match self.wrench {
            Some((t, f)) if now - t <= timeout => HumanInput::Wrench(f),
            _ => HumanInput::None,
        };
        let human_position = self.human.and_then(|(t, p)| (now - t <= timeout).then_some(p));
        let obstacles = match &self.scan {
            Some((_, s)) => ObstacleInput::Scans(vec![s.clone()]),
            None => ObstacleInput::None,
        };
        let inputs = Inputs {
            time_s: now,
            pose,
            velocity,
            goal,
            obstacles,
            human,
            human_position,
            buttons: std::mem::take(&mut self.buttons),
            plan_hint: hint,
        };
        let (cmd, diag) = self.controller.step(&inputs, 1.0 / self.controller.params().controller.rate_hz);
        self.last_route_active = diag.intentions.iter().any(|a| matches!(a.effect, Effect::Route { .. }));
        let request = self.ask(now, &pose, fallback.is_none());
        let mut twist = Twist::default();
        twist.linear.x = cmd.linear;
        twist.angular.z = cmd.angular;
        TickOutput { twist, diagnostics: Some(diag), fallback, hint, request }
    }

    /// The question to ask now (`ask`): only on a fresh prediction from a live
    /// predictor (`prediction_ok`), with the map's decision points.
    fn ask(&mut self, now: f64, pose: &Pose2, prediction_ok: bool) -> Option<IntentionRequest> {
        if !self.cfg.condition.asks() {
            return None;
        }
        self.asker.expire(now, &mut self.counters);
        let (Some(map), Some((_, pred))) = (self.controller.map(), &self.prediction) else { return None };
        if !prediction_ok {
            return None;
        }
        let settings = AskSettings {
            threshold: self.cfg.ask_threshold,
            radius_m: self.cfg.ask_radius_m,
            deadline_s: self.cfg.ask_deadline_s,
            min_force_n: self.cfg.hint_min_force_n,
        };
        let world = pred.header.frame_id == self.cfg.frames.map;
        let header = Header::new(pia_msgs::Time::from_secs_f64(now).unwrap_or_default(), self.cfg.frames.base.clone());
        let request = self.asker.consider(pose, map, pred, world, &settings, header);
        if request.is_some() {
            self.counters.requests += 1;
        }
        request
    }
}
