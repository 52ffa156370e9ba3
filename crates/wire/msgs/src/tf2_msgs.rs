//! `tf2_msgs/msg/TFMessage`.

use serde::{Deserialize, Serialize};

use crate::geometry_msgs::TransformStamped;
use crate::message::ros_message;

/// `tf2_msgs/msg/TFMessage`: what `/tf` and `/tf_static` carry.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TFMessage {
    /// The transforms.
    pub transforms: Vec<TransformStamped>,
}

ros_message!(TFMessage, "tf2_msgs/msg/TFMessage", "geometry_msgs/TransformStamped[] transforms\n", [TransformStamped]);
