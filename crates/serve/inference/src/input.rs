//! What the predictor service takes and refuses: the typed inputs per robot, and its errors.

use pia_forcemodel::Vec2;
use pia_msgs::{CdrError, Clock, RunMessage, Time, TopicKind};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::streaming::InferenceError;

/// The inputs the service subscribes to, per robot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InputKind {
    /// `sensor_msgs/LaserScan`.
    Scan,
    /// `geometry_msgs/WrenchStamped` from the wrist.
    WristFt,
    /// `nav_msgs/Odometry`.
    Odom,
    /// `geometry_msgs/WrenchStamped`: the controller's `F_E^norm` (map frame); triggers the tick's frame.
    EnvForce,
    /// `geometry_msgs/PoseStamped`: the goal (latched).
    Goal,
    /// `rosgraph_msgs/Clock`: the robot's simulated time. For a lock-step robot
    /// ([`Service::set_lockstep`]) it says every sensor message up to that time has
    /// been sent (the lab publishes the clock after a tick's sensors), so a tick
    /// waits for no wall time.
    Clock,
    /// `geometry_msgs/PoseStamped`: the partner's position in the odometry frame (a leg
    /// tracker's, motion capture's); read only for a model with the partner's inputs
    /// (`pia_window::InputGroup::Partner`).
    HumanPose,
    /// `std_msgs/String`: the controller's `pia_msgs::TickDiagnostics`, its plan; read
    /// only for a model with the plan's inputs (`pia_window::InputGroup::Plan`). It
    /// comes from the controller after the tick's environment force, as the goal does.
    Diagnostics,
}

impl InputKind {
    /// Every kind.
    pub const ALL: [InputKind; 8] = [
        InputKind::Scan,
        InputKind::WristFt,
        InputKind::Odom,
        InputKind::EnvForce,
        InputKind::Goal,
        InputKind::Clock,
        InputKind::HumanPose,
        InputKind::Diagnostics,
    ];

    /// The kinds every model reads (the frame's twelve scalars and its grid, and the clock).
    pub const BASE: [InputKind; 6] =
        [InputKind::Scan, InputKind::WristFt, InputKind::Odom, InputKind::EnvForce, InputKind::Goal, InputKind::Clock];

    /// The kind an optional input group is computed from.
    pub fn of_group(group: pia_window::InputGroup) -> InputKind {
        match group {
            pia_window::InputGroup::Partner => InputKind::HumanPose,
            pia_window::InputGroup::Plan => InputKind::Diagnostics,
        }
    }

    /// The robot topic this input is (`None` for the clock, which is not one of
    /// [`pia_msgs::Topics`]).
    pub fn topic_kind(self) -> Option<TopicKind> {
        Some(match self {
            InputKind::Scan => TopicKind::Scan,
            InputKind::WristFt => TopicKind::WristFt,
            InputKind::Odom => TopicKind::Odom,
            InputKind::EnvForce => TopicKind::EnvForce,
            InputKind::Goal => TopicKind::Goal,
            InputKind::HumanPose => TopicKind::HumanPose,
            InputKind::Diagnostics => TopicKind::Diagnostics,
            InputKind::Clock => return None,
        })
    }

    /// A short name.
    pub fn as_str(self) -> &'static str {
        match self {
            InputKind::Scan => "scan",
            InputKind::WristFt => "wrist_ft",
            InputKind::Odom => "odom",
            InputKind::EnvForce => "env_force",
            InputKind::Goal => "goal",
            InputKind::Clock => "clock",
            InputKind::HumanPose => "human_pose",
            InputKind::Diagnostics => "diagnostics",
        }
    }
}

/// One input of a robot inside the service: a robot topic's message (typed once, as
/// every transport and reader decodes it: [`RunMessage`], [`TopicKind::decode`]) or the
/// robot's clock, which is not a robot topic.
#[derive(Debug, Clone, PartialEq)]
// Short-lived (one input from its arrival to its store), never kept: a box per input would
// cost an allocation on the serving path for no memory saved.
#[allow(clippy::large_enum_variant)]
pub(crate) enum Input {
    /// One of the robot topics the service reads ([`InputKind::of`]).
    Topic(InputKind, RunMessage),
    /// The robot's simulated clock.
    Clock(Clock),
    /// The controller's plan at one tick, read from its diagnostics: the tick's time,
    /// and its waypoint and route (`None`: the controller stopped before it planned).
    Plan(Time, Option<(Vec2, Vec<Vec2>)>),
}

impl Input {
    /// Its kind.
    pub(crate) fn kind(&self) -> InputKind {
        match self {
            Input::Topic(kind, _) => *kind,
            Input::Clock(_) => InputKind::Clock,
            Input::Plan(..) => InputKind::Diagnostics,
        }
    }
}

impl InputKind {
    /// The input a robot topic's message is (`None` for the messages the service does not read).
    pub fn of(msg: &RunMessage) -> Option<InputKind> {
        let kind = msg.kind()?;
        InputKind::ALL.into_iter().find(|k| k.topic_kind() == Some(kind))
    }
}

/// Why one input was refused (the service keeps running; the refusal is counted).
#[derive(Debug, Clone, PartialEq, Error)]
pub enum InputError {
    /// A message that decodes but whose content does not (the diagnostics' JSON).
    #[error("robot {robot}: {kind} does not parse: {reason}")]
    Unparsable {
        /// The robot.
        robot: String,
        /// The key's input.
        kind: &'static str,
        /// What the parser said.
        reason: String,
    },
    /// The payload is not the key's message type.
    #[error("robot {robot}: {kind} payload does not decode")]
    BadCdr {
        /// The robot.
        robot: String,
        /// The key's input.
        kind: &'static str,
        /// What the decoder said.
        #[source]
        source: CdrError,
    },
    /// A NaN or infinite value.
    #[error("robot {robot}: {kind} has a non-finite {field}")]
    NonFinite {
        /// The robot.
        robot: String,
        /// The key's input.
        kind: &'static str,
        /// Which value.
        field: String,
    },
    /// A value no robot reports (past `pia_forcemodel::LIMITS`).
    #[error("robot {robot}: {kind} has an implausible {field} (past pia's limits); refused")]
    Implausible {
        /// The robot.
        robot: String,
        /// The key's input.
        kind: &'static str,
        /// Which value.
        field: String,
    },
    /// Older than the newest message of its kind.
    #[error("robot {robot}: {kind} stamped {stamp_ns} ns is older than the newest ({newest_ns} ns)")]
    OutOfOrder {
        /// The robot.
        robot: String,
        /// The key's input.
        kind: &'static str,
        /// Its stamp.
        stamp_ns: i64,
        /// The newest seen.
        newest_ns: i64,
    },
    /// The tick's values are not finite (a frame the model must not see).
    #[error("robot {robot}: frame at {stamp_ns} ns has a non-finite {field}")]
    BadFrame {
        /// The robot.
        robot: String,
        /// The tick.
        stamp_ns: u64,
        /// Which value.
        field: String,
    },
    /// Too many robots.
    #[error("robot {robot}: refused, the service already serves {max} robots")]
    TooManyRobots {
        /// The robot.
        robot: String,
        /// The limit.
        max: usize,
    },
    /// A stamp that is not a time.
    #[error("robot {robot}: {kind} has a bad stamp")]
    BadStamp {
        /// The robot.
        robot: String,
        /// The key's input.
        kind: &'static str,
        /// What is wrong with it.
        #[source]
        source: pia_msgs::TimeError,
    },
    /// Stamped too far ahead of the robot's clock as the service follows it.
    #[error(
        "robot {robot}: {kind} stamped {ahead_s:.3} s ahead of {clock} (a forged stamp, or a robot clock without NTP); refused"
    )]
    FromTheFuture {
        /// The robot.
        robot: String,
        /// The key's input.
        kind: &'static str,
        /// How far ahead [s].
        ahead_s: f64,
        /// Which clock judged it.
        clock: &'static str,
    },
    /// A `/clock` reading that is not a plausible step.
    #[error("robot {robot}: clock reading refused")]
    Clock {
        /// The robot.
        robot: String,
        /// Why.
        #[source]
        source: pia_msgs::ClockJump,
    },
    /// A payload over the size limit.
    #[error("robot {robot}: {kind} payload of {bytes} bytes is over the {max}-byte limit; refused unread")]
    TooLarge {
        /// The robot.
        robot: String,
        /// The key's input.
        kind: &'static str,
        /// Its size.
        bytes: usize,
        /// The limit.
        max: usize,
    },
    /// The tick's frame could not be assembled.
    #[error("robot {robot}: no frame at {stamp_ns} ns: {missing} missing; the robot's window restarts")]
    Gap {
        /// The robot.
        robot: String,
        /// The tick.
        stamp_ns: u64,
        /// What was missing.
        missing: &'static str,
    },
    /// The model refused the frame.
    #[error(transparent)]
    Model(#[from] InferenceError),
}

/// Why the service could not start or predict.
#[derive(Debug, Error)]
pub enum ServiceError {
    /// The model and the dataset config disagree.
    #[error("the model expects {model} × {model} grids but the dataset config makes {config} × {config}")]
    GridMismatch {
        /// The model's.
        model: usize,
        /// The config's.
        config: usize,
    },
    /// The dataset config is not valid.
    #[error("dataset config")]
    Config(#[source] pia_window::ConfigError),
    /// The window config's lengths or period are not the model's (the contract's).
    #[error("{0}")]
    WindowMismatch(String),
    /// A setting of [`ServiceConfig`](crate::ServiceConfig) out of its range.
    #[error("the service's settings: {0}")]
    Settings(String),
    /// A query's payload that is not a window (`{"frames": [...]}`).
    #[error("the query's payload is not a window: {0}")]
    BadQuery(String),
    /// The model failed.
    #[error(transparent)]
    Model(#[from] InferenceError),
}
