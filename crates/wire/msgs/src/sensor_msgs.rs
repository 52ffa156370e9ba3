//! `sensor_msgs/msg/LaserScan`.

use serde::{Deserialize, Serialize};

use crate::message::ros_message;
use crate::std_msgs::Header;

/// `sensor_msgs/msg/LaserScan`: one sweep of a planar laser range finder.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct LaserScan {
    /// Stamp of the first ray; frame of the laser.
    pub header: Header,
    /// Angle of the first ray, rad.
    pub angle_min: f32,
    /// Angle of the last ray, rad.
    pub angle_max: f32,
    /// Angle between rays, rad.
    pub angle_increment: f32,
    /// Time between rays, s.
    pub time_increment: f32,
    /// Time between scans, s.
    pub scan_time: f32,
    /// Shortest valid range, m.
    pub range_min: f32,
    /// Longest valid range, m.
    pub range_max: f32,
    /// Ranges, m (values outside `range_min..=range_max` are invalid).
    pub ranges: Vec<f32>,
    /// Intensities, device units (may be empty).
    pub intensities: Vec<f32>,
}

ros_message!(
    LaserScan,
    "sensor_msgs/msg/LaserScan",
    "std_msgs/Header header
float32 angle_min
float32 angle_max
float32 angle_increment
float32 time_increment
float32 scan_time
float32 range_min
float32 range_max
float32[] ranges
float32[] intensities
",
    [Header]
);
