//! The keys of one robot on Zenoh: its ROS 2 topics as zenoh-bridge-ros2dds maps
//! them under the robot's namespace, plus pia's presence tokens.

use pia_msgs::{KeyError, Keys, Topics};
use serde::{Deserialize, Serialize};

/// Liveliness token of a predictor service (`pia/predictor/<service>`).
pub const PREDICTOR_TOKEN_PREFIX: &str = "pia/predictor";
/// Liveliness token of a controller (`pia/controller/<robot>`).
pub const CONTROLLER_TOKEN_PREFIX: &str = "pia/controller";
/// The predictor service's queryable for on-demand window predictions.
pub const PREDICT_QUERY_KEY: &str = "pia/predict";

/// Every key of one robot.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct RobotKeys {
    /// The robot's name (its namespace).
    pub robot: String,
    /// Its topics' keys.
    pub keys: Keys,
    /// `<robot>/clock` (`rosgraph_msgs/Clock`, the simulated time).
    pub clock: String,
}

impl RobotKeys {
    /// The keys of `robot` for `topics` (`--robot tiago`: `tiago/scan`, `tiago/cmd_vel`, ...).
    ///
    /// # Errors
    /// [`KeyError`] for a robot name or topic that cannot be a Zenoh key.
    pub fn new(robot: &str, topics: &Topics) -> Result<Self, KeyError> {
        Ok(RobotKeys {
            robot: robot.to_string(),
            keys: topics.keys(Some(robot))?,
            clock: pia_msgs::topic_to_key(Some(robot), "/clock")?,
        })
    }

    /// The controller's liveliness token.
    pub fn controller_token(&self) -> String {
        format!("{CONTROLLER_TOKEN_PREFIX}/{}", self.robot)
    }
}

/// The robot a key belongs to, given the key's topic part (`tiago/scan` with `scan` → `tiago`).
pub fn robot_of(key: &str, topic_key: &str) -> Option<String> {
    let robot = key.strip_suffix(topic_key)?.strip_suffix('/')?;
    (!robot.is_empty()).then(|| robot.to_string())
}
