//! Helpers shared by the controller node's tests.

#![allow(dead_code, clippy::unwrap_used)]

use pia_msgs::{Header, LaserScan, Time};

pub fn t(s: f64) -> Time {
    Time::from_secs_f64(s).unwrap()
}

/// An empty scan (every beam out of range) stamped `s`.
pub fn scan(s: f64) -> LaserScan {
    LaserScan {
        header: Header::new(t(s), "base_laser_link"),
        angle_min: -1.6,
        angle_max: 1.6,
        angle_increment: 0.01,
        range_min: 0.05,
        range_max: 10.0,
        ranges: vec![f32::INFINITY; 321],
        ..LaserScan::default()
    }
}
