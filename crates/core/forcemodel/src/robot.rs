//! The robot's geometry that every stage must agree on: where its sensors sit on the base.

/// Where a robot's sensors sit on its base (`base_footprint`): the one copy the
/// simulator's sensors, the controller node's perception and the dataset's
/// rasterisation of recorded scans default to. A recording's `/tf_static`, where it
/// has one, says the same for a real robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotGeometry {
    /// The 2D LiDAR's pose on the base `[x m, y m, yaw rad]`.
    pub laser_mount: [f64; 3],
}

/// PAL TIAGo (the paper's robot, Sec. 5.1): the base laser 0.202 m ahead of the
/// base's centre, looking forward.
pub const TIAGO: RobotGeometry = RobotGeometry { laser_mount: [0.202, 0.0, 0.0] };

impl Default for RobotGeometry {
    fn default() -> Self {
        TIAGO
    }
}
