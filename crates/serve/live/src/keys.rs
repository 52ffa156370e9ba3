//! The keys of one robot on Zenoh: its ROS 2 topics as zenoh-bridge-ros2dds maps
//! them under the robot's namespace, plus pia's presence tokens.

use pia_msgs::{Clock, KeyError, KeyStyle, Keys, MessageSchema, OccupancyGrid, PoseStamped, RosMessage, TopicKind, Topics};
use serde::{Deserialize, Serialize};

/// Liveliness token of a predictor service (`pia/predictor/<service>`).
pub const PREDICTOR_TOKEN_PREFIX: &str = "pia/predictor";
/// Liveliness tokens of a robot's controllers (`pia/controller/<robot>/<id>`).
pub const CONTROLLER_TOKEN_PREFIX: &str = "pia/controller";
/// A stopping predictor service's [`crate::fleet::Farewell`] (`pia/farewell/<service>`).
pub const FAREWELL_PREFIX: &str = "pia/farewell";
/// The predictor service's queryable for on-demand window predictions.
pub const PREDICT_QUERY_KEY: &str = "pia/predict";

/// Every key of one robot.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct RobotKeys {
    /// The robot's name (its namespace).
    pub robot: String,
    /// How its topics appear as keys (zenoh-bridge-ros2dds or rmw_zenoh).
    #[serde(default)]
    pub style: KeyStyle,
    /// Its topics (the names the keys come from).
    #[serde(default)]
    pub topics: Topics,
    /// Its topics' keys.
    pub keys: Keys,
    /// `<robot>/clock` (`rosgraph_msgs/Clock`, the simulated time).
    pub clock: String,
    /// `<robot>/pia/sync`: the lab's hello ([`crate::lockstep::SyncHello`]).
    pub sync: String,
    /// `<robot>/pia/sync_ack`: the peers' answers ([`crate::lockstep::SyncAck`]).
    pub sync_ack: String,
    /// `<robot>/pia/prediction_status`: the service's answer to each lock-step tick ([`crate::lockstep::TickStatus`]).
    pub prediction_status: String,
    /// `<robot>/map` (`nav_msgs/OccupancyGrid`, map_server's), or the global `/map`.
    #[serde(default)]
    pub map: String,
    /// `<robot>/goal_pose` (`geometry_msgs/PoseStamped`, RViz's goal tool), or the global `/goal_pose`.
    #[serde(default)]
    pub goal_pose: String,
    /// The map and the goal are the global `/map` and `/goal_pose`, not the robot's.
    #[serde(default)]
    pub global_map_goal: bool,
}

/// The ROS topic of a robot's map (under its namespace unless global).
pub const MAP_TOPIC: &str = "map";
/// The ROS topic of a robot's goal (under its namespace unless global).
pub const GOAL_POSE_TOPIC: &str = "goal_pose";

/// The key suffix of the lab's hello (`<robot>/pia/sync`).
pub const SYNC_SUFFIX: &str = "pia/sync";
/// The key suffix of the peers' answers (`<robot>/pia/sync_ack`).
pub const SYNC_ACK_SUFFIX: &str = "pia/sync_ack";
/// The key suffix of the service's tick answers (`<robot>/pia/prediction_status`).
pub const PREDICTION_STATUS_SUFFIX: &str = "pia/prediction_status";
/// The key suffix of the simulated clock (`<robot>/clock`).
pub const CLOCK_SUFFIX: &str = "clock";

impl RobotKeys {
    /// The keys of `robot` for `topics` (`--robot tiago`: `tiago/scan`, `tiago/cmd_vel`, ...),
    /// as zenoh-bridge-ros2dds maps them.
    ///
    /// # Errors
    /// [`KeyError`] for a robot name or topic that cannot be a Zenoh key.
    pub fn new(robot: &str, topics: &Topics) -> Result<Self, KeyError> {
        RobotKeys::styled(robot, topics, KeyStyle::Bridge)
    }

    /// The keys of `robot` for `topics` in `style`: with rmw_zenoh's,
    /// `0/tiago/scan/sensor_msgs::msg::dds_::LaserScan_/RIHS01_…`; the lock-step
    /// protocol's keys (pia's own, no ROS type) keep the bridge's form.
    ///
    /// # Errors
    /// [`KeyError`] for a robot name or topic that cannot be a Zenoh key.
    pub fn styled(robot: &str, topics: &Topics, style: KeyStyle) -> Result<Self, KeyError> {
        let own = |suffix: &str| style.key(Some(robot), suffix, None);
        Ok(RobotKeys {
            robot: robot.to_string(),
            style,
            topics: topics.clone(),
            keys: topics.keys_in(Some(robot), style)?,
            clock: style.key(Some(robot), CLOCK_SUFFIX, Some(&<Clock as RosMessage>::SCHEMA))?,
            sync: own(SYNC_SUFFIX)?,
            sync_ack: own(SYNC_ACK_SUFFIX)?,
            prediction_status: own(PREDICTION_STATUS_SUFFIX)?,
            map: style.key(Some(robot), MAP_TOPIC, Some(&<OccupancyGrid as RosMessage>::SCHEMA))?,
            goal_pose: style.key(Some(robot), GOAL_POSE_TOPIC, Some(&<PoseStamped as RosMessage>::SCHEMA))?,
            global_map_goal: false,
        })
    }

    /// The same keys with the map and the goal at the root (`/map`, `/goal_pose`), as a
    /// single robot's map_server and RViz publish them.
    ///
    /// # Errors
    /// [`KeyError`] (not for pia's own topic names).
    pub fn with_global_map_goal(mut self) -> Result<Self, KeyError> {
        self.map = self.style.key(None, MAP_TOPIC, Some(&<OccupancyGrid as RosMessage>::SCHEMA))?;
        self.goal_pose = self.style.key(None, GOAL_POSE_TOPIC, Some(&<PoseStamped as RosMessage>::SCHEMA))?;
        self.global_map_goal = true;
        Ok(self)
    }

    /// The ROS 2 topic (fully qualified: `/tiago/scan`) and type of one of its keys;
    /// `None` for the lock-step protocol's keys.
    pub fn ros_topic(&self, key: &str) -> Option<(String, &'static MessageSchema)> {
        let ns = self.robot.trim_matches('/');
        let full = |topic: &str| format!("/{ns}/{}", topic.trim_start_matches('/'));
        if key == self.clock {
            return Some((full(CLOCK_SUFFIX), &<Clock as RosMessage>::SCHEMA));
        }
        let map_goal = |topic: &str| if self.global_map_goal { format!("/{topic}") } else { full(topic) };
        if key == self.map {
            return Some((map_goal(MAP_TOPIC), &<OccupancyGrid as RosMessage>::SCHEMA));
        }
        if key == self.goal_pose {
            return Some((map_goal(GOAL_POSE_TOPIC), &<PoseStamped as RosMessage>::SCHEMA));
        }
        let kinds = TopicKind::map(&self.topics);
        self.topics
            .entries()
            .into_iter()
            .zip(self.keys.entries())
            .find(|(_, (_, k))| *k == key)
            .and_then(|((_, topic), _)| kinds.get(topic).map(|kind| (full(topic), kind.schema())))
    }

    /// The prefix of its controllers' liveliness tokens (`pia/controller/<robot>`): each
    /// controller holds `<prefix>/<its Zenoh id>`, so the lab counts two as two.
    pub fn controller_token(&self) -> String {
        format!("{CONTROLLER_TOKEN_PREFIX}/{}", self.robot)
    }
}

/// The service name in a predictor's liveliness token (`pia/predictor/<name>/<zid>`,
/// or `pia/predictor/<name>` from a service before fleets → `<name>`).
pub fn predictor_of(token: &str) -> Option<String> {
    let rest = token.strip_prefix(PREDICTOR_TOKEN_PREFIX)?.strip_prefix('/')?;
    let name = rest.split('/').next().unwrap_or_default();
    (!name.is_empty()).then(|| name.to_string())
}

/// The fleet member in a predictor's token (`pia/predictor/<name>/<zid>` → `<name>/<zid>`).
pub fn member_of(token: &str) -> Option<String> {
    let rest = token.strip_prefix(PREDICTOR_TOKEN_PREFIX)?.strip_prefix('/')?;
    (!rest.is_empty()).then(|| rest.to_string())
}
