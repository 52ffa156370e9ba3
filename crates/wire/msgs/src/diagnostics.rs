//! `/pia/diagnostics`: the controller's state at one control tick, typed once.
//!
//! The controller node publishes one [`TickDiagnostics`] per tick as JSON in a
//! `std_msgs/String` (so any ROS 2 tool can echo it); the simulator records the same
//! struct, and every reader (the A/B analysis, the plots, the simulated lab on the
//! wire) parses it back with [`TickDiagnostics::from_json`]. The vocabulary it is made
//! of — the human's [`Role`], the pair's [`Configuration`], the planner's
//! [`PlanStatus`], a [`StopReason`] and a node [`Fallback`] — lives here too, so a
//! name on the wire has one definition.
//!
//! Vectors are `[x, y]` in the map frame, SI units (N, m, m/s).

use std::borrow::Cow;

use serde::{Deserialize, Serialize};

use crate::pia_msgs::Button;

/// The version of [`TickDiagnostics`]' layout; recordings made before it was
/// versioned read as 0.
pub const DIAGNOSTICS_SCHEMA_VERSION: u32 = 1;

/// The role the robot assigns to the human (the paper's Sec. 3.4, Fig. 14).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, PartialOrd, Ord)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// |φ| ≤ φ_collab: the human's force agrees with the plan; it is amplified.
    Collaborative,
    /// Between the thresholds, or no measurable force: nothing can be stated.
    Neutral,
    /// |φ| ≥ φ_adver: the human opposes the task; the force is not amplified.
    Adversarial,
    /// The human leads: took control by button, or the robot is set to follow (Exp. 2).
    Leader,
    /// The human follows a robot set to lead (Exp. 1).
    Follower,
}

impl Role {
    /// Every role, in a fixed order (for tables).
    pub const ALL: [Role; 5] = [Role::Collaborative, Role::Neutral, Role::Adversarial, Role::Leader, Role::Follower];

    /// The snake_case name used on the wire and in JSON.
    pub fn as_str(&self) -> &'static str {
        match self {
            Role::Collaborative => "collaborative",
            Role::Neutral => "neutral",
            Role::Adversarial => "adversarial",
            Role::Leader => "leader",
            Role::Follower => "follower",
        }
    }

    /// The role of a wire name (`None` for a name that is no role).
    pub fn from_name(name: &str) -> Option<Role> {
        Role::ALL.into_iter().find(|r| r.as_str() == name)
    }
}

/// How the pair carries the object.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Configuration {
    /// Human beside the robot (the default).
    #[default]
    SideBySide,
    /// Human behind the robot, to pass a narrow corridor.
    HumanBehind,
}

/// Whether a route exists.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlanStatus {
    /// A route was found; the waypoint is valid.
    Ok,
    /// No map is known: the goal itself is the only waypoint.
    NoMap,
    /// The goal cannot be reached under the current constraints: no attraction (Sec. 4.1.1).
    NoRoute,
}

/// Why the controller commanded a stop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "reason")]
pub enum StopReason {
    /// An input could not be used.
    InputFault {
        /// The error.
        error: String,
    },
    /// The human was adversarial for longer than configured (`stop_on_adversarial`).
    Adversarial {
        /// For how long [s].
        #[serde(deserialize_with = "infinite_if_null")]
        for_s: f64,
    },
}

/// Why a control tick did not use everything (the node counts each).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "fallback")]
pub enum Fallback {
    /// No goal set: zero velocity.
    NoGoal,
    /// A sensor is missing or stale: zero velocity.
    StaleSensor {
        /// Which sensor (`scan`, `odom`, `wrist_ft`).
        sensor: Cow<'static, str>,
        /// Its age [s], or infinity if never received (`null` in JSON).
        #[serde(deserialize_with = "infinite_if_null")]
        age_s: f64,
    },
    /// The newest prediction is too old: force model alone.
    StalePrediction {
        /// Its age [s], or infinity if none was received (`null` in JSON).
        #[serde(deserialize_with = "infinite_if_null")]
        age_s: f64,
    },
    /// The predictor is not alive: force model alone.
    PredictorLost,
    /// A sensor's messages arrive but are stamped ahead of this node's clock by more
    /// than the tolerance (the robot's clock runs ahead: no NTP?): zero velocity.
    ClockAhead {
        /// Which sensor.
        sensor: Cow<'static, str>,
        /// How far ahead its last message was [s].
        #[serde(deserialize_with = "infinite_if_null")]
        ahead_s: f64,
    },
}

/// A velocity command of a differential-drive base.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Velocity {
    /// Linear velocity [m/s], forward positive.
    pub linear: f64,
    /// Angular velocity [rad/s], counter-clockwise positive.
    pub angular: f64,
}

/// One control tick as `/pia/diagnostics` carries it: its time, the command sent, the
/// node's fallback and — on every tick the force model ran — the controller's state.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TickDiagnostics {
    /// The layout's version ([`DIAGNOSTICS_SCHEMA_VERSION`]; 0 in older recordings).
    #[serde(default)]
    pub schema: u32,
    /// The tick's time [s].
    pub t: f64,
    /// The command sent (after the acceleration and velocity limits; `[linear,
    /// angular]` in recordings made before the layout was versioned).
    #[serde(deserialize_with = "velocity_or_pair")]
    pub cmd: Velocity,
    /// Why the node did not use everything this tick, if it did not.
    pub fallback: Option<Fallback>,
    /// The direction the person's answer gave, while it is in force (`None`: no answer).
    pub hint: Option<[f64; 2]>,
    /// The controller's state (`None` on a tick the node stopped before the force
    /// model ran: a stale sensor, no goal).
    #[serde(flatten)]
    pub state: Option<ControllerState>,
}

/// What the force model computed at one tick (the fields of [`TickDiagnostics`] that
/// exist only when it ran).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControllerState {
    /// The human's role.
    pub role: Role,
    /// `i_im`, the implicit intention (eq. 11).
    pub i_im: f64,
    /// `φ_h,C;goal` [deg], when defined.
    pub phi_deg: Option<f64>,
    /// `f_h,C`, the human's force at frame C, saturated (eq. 10) [N].
    pub human_force_c: [f64; 2],
    /// `F_E,C^norm` (eq. 7) [N].
    pub env_force_norm: [f64; 2],
    /// `F_Task,C^norm` (eq. 15) [N].
    pub task_force_norm: [f64; 2],
    /// The waypoint attracted to [m].
    pub waypoint: Option<[f64; 2]>,
    /// The planner's current route, its waypoints in the map frame [m] (empty without a plan).
    #[serde(default)]
    pub path: Vec<[f64; 2]>,
    /// The planner's status.
    pub plan: PlanStatus,
    /// The decision's option the robot took after a lasting push against its route.
    pub yielded_route: Option<String>,
    /// The pair's configuration.
    #[serde(default)]
    pub configuration: Configuration,
    /// The explicit intentions in force, by their button.
    #[serde(default)]
    pub intentions: Vec<Button>,
    /// Set when the tick commanded a stop.
    pub stop: Option<StopReason>,
    /// The approach governor's speed limit this tick [m/s] (`None`: nothing ahead or off).
    pub approach_limit: Option<f64>,
    /// The point that sets that limit [m].
    pub approach_point: Option<[f64; 2]>,
    /// True while the partner walks behind the robot's axle.
    #[serde(default)]
    pub partner_behind: bool,
    /// The virtual obstacles the buttons put in force, `[x, y, radius]` [m].
    #[serde(default)]
    pub virtual_obstacles: Vec<[f64; 3]>,
    /// The via points of a route the buttons chose, not yet passed [m].
    #[serde(default)]
    pub subgoals: Vec<[f64; 2]>,
}

impl TickDiagnostics {
    /// The JSON text `/pia/diagnostics` carries.
    pub fn to_json(&self) -> String {
        // A struct of numbers, strings and enums: serialising it cannot fail
        // (non-finite floats become `null`).
        serde_json::to_string(self).unwrap_or_default()
    }

    /// Parses a `/pia/diagnostics` text.
    ///
    /// # Errors
    /// The JSON error for text that is not a tick's diagnostics.
    pub fn from_json(text: &str) -> Result<TickDiagnostics, serde_json::Error> {
        serde_json::from_str(text)
    }
}

/// JSON writes a non-finite float as `null`: an age never seen reads back as infinity.
fn infinite_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Option::<f64>::deserialize(d).map(|v| v.unwrap_or(f64::INFINITY))
}

/// A velocity as `{"linear", "angular"}`, or as the `[linear, angular]` pair early
/// recordings wrote on a fallback tick.
fn velocity_or_pair<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Velocity, D::Error> {
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Form {
        Named(Velocity),
        Pair([f64; 2]),
    }
    Ok(match Form::deserialize(d)? {
        Form::Named(v) => v,
        Form::Pair([linear, angular]) => Velocity { linear, angular },
    })
}
