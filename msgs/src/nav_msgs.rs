//! `nav_msgs/msg/Odometry`.

use serde::{Deserialize, Serialize};

use crate::geometry_msgs::{PoseWithCovariance, TwistWithCovariance};
use crate::message::ros_message;
use crate::std_msgs::Header;

/// `nav_msgs/msg/Odometry`: the estimated pose (in `header.frame_id`) and
/// velocity (in `child_frame_id`) of a mobile base.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Odometry {
    /// Stamp and the frame of the pose (usually `odom`).
    pub header: Header,
    /// The frame of the twist (usually `base_footprint` or `base_link`).
    pub child_frame_id: String,
    /// Pose in `header.frame_id`.
    pub pose: PoseWithCovariance,
    /// Velocity in `child_frame_id`.
    pub twist: TwistWithCovariance,
}

ros_message!(
    Odometry,
    "nav_msgs/msg/Odometry",
    "std_msgs/Header header
string child_frame_id
geometry_msgs/PoseWithCovariance pose
geometry_msgs/TwistWithCovariance twist
",
    [Header, PoseWithCovariance, TwistWithCovariance]
);
