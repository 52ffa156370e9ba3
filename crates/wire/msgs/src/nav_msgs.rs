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

/// `nav_msgs/msg/MapMetaData`: an occupancy grid's geometry.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct MapMetaData {
    /// When the map was loaded.
    pub map_load_time: crate::Time,
    /// Cell size [m/cell].
    pub resolution: f32,
    /// Cells along x.
    pub width: u32,
    /// Cells along y.
    pub height: u32,
    /// The pose of cell (0, 0)'s corner in the map frame.
    pub origin: crate::Pose,
}

ros_message!(
    MapMetaData,
    "nav_msgs/msg/MapMetaData",
    "builtin_interfaces/Time map_load_time
float32 resolution
uint32 width
uint32 height
geometry_msgs/Pose origin
",
    [crate::Time, crate::Pose]
);

/// `nav_msgs/msg/OccupancyGrid`: a 2-D map (map_server's `/map`), row-major from
/// cell (0, 0), each cell `-1` (unknown) or an occupancy probability 0–100.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct OccupancyGrid {
    /// Stamp and the map's frame (`map`).
    pub header: Header,
    /// Its geometry.
    pub info: MapMetaData,
    /// The cells, `width × height`, row-major.
    pub data: Vec<i8>,
}

ros_message!(
    OccupancyGrid,
    "nav_msgs/msg/OccupancyGrid",
    "std_msgs/Header header
MapMetaData info
int8[] data
",
    [Header, MapMetaData]
);
