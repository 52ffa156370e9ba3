//! `geometry_msgs/msg/*`: vectors, poses, twists, wrenches, transforms.

use serde::{Deserialize, Serialize};

use crate::message::{fixed_array, ros_message};
use crate::std_msgs::Header;

/// `geometry_msgs/msg/Vector3`: a free vector.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Vector3 {
    /// x component.
    pub x: f64,
    /// y component.
    pub y: f64,
    /// z component.
    pub z: f64,
}

impl Vector3 {
    /// A vector from its components.
    pub const fn new(x: f64, y: f64, z: f64) -> Self {
        Vector3 { x, y, z }
    }
}

/// `geometry_msgs/msg/Point`: a position.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Point {
    /// x coordinate.
    pub x: f64,
    /// y coordinate.
    pub y: f64,
    /// z coordinate.
    pub z: f64,
}

impl Point {
    /// A point from its coordinates.
    pub const fn new(x: f64, y: f64, z: f64) -> Self {
        Point { x, y, z }
    }
}

/// `geometry_msgs/msg/Quaternion`: an orientation. The default is the
/// identity (`w = 1`), as in ROS 2.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x component.
    pub x: f64,
    /// y component.
    pub y: f64,
    /// z component.
    pub z: f64,
    /// w (scalar) component.
    pub w: f64,
}

impl Quaternion {
    /// The identity rotation.
    pub const IDENTITY: Quaternion = Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 };

    /// A rotation of `yaw` rad about z (planar robots).
    pub fn from_yaw(yaw: f64) -> Self {
        let (s, c) = (yaw / 2.0).sin_cos();
        Quaternion { x: 0.0, y: 0.0, z: s, w: c }
    }

    /// The rotation's yaw about z, rad in `-pi..=pi` (its z-y-x Euler angle).
    pub fn yaw(&self) -> f64 {
        let siny_cosp = 2.0 * (self.w * self.z + self.x * self.y);
        let cosy_cosp = 1.0 - 2.0 * (self.y * self.y + self.z * self.z);
        siny_cosp.atan2(cosy_cosp)
    }
}

impl Default for Quaternion {
    fn default() -> Self {
        Self::IDENTITY
    }
}

/// `geometry_msgs/msg/Pose`: position and orientation.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Pose {
    /// Position.
    pub position: Point,
    /// Orientation.
    pub orientation: Quaternion,
}

/// `geometry_msgs/msg/PoseStamped`: a pose with a stamp and frame.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct PoseStamped {
    /// Stamp and frame of the pose.
    pub header: Header,
    /// The pose.
    pub pose: Pose,
}

/// `geometry_msgs/msg/PoseWithCovariance`: a pose with its uncertainty.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PoseWithCovariance {
    /// The pose.
    pub pose: Pose,
    /// Row-major 6x6 covariance of (x, y, z, rot x, rot y, rot z).
    #[serde(with = "fixed_array")]
    pub covariance: [f64; 36],
}

impl Default for PoseWithCovariance {
    fn default() -> Self {
        PoseWithCovariance { pose: Pose::default(), covariance: [0.0; 36] }
    }
}

/// `geometry_msgs/msg/Twist`: linear and angular velocity.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Twist {
    /// Linear velocity, m/s.
    pub linear: Vector3,
    /// Angular velocity, rad/s.
    pub angular: Vector3,
}

impl Twist {
    /// The twist of a planar base: forward speed `linear_x` (m/s) and turn
    /// rate `angular_z` (rad/s), the rest zero.
    pub const fn planar(linear_x: f64, angular_z: f64) -> Self {
        Twist { linear: Vector3::new(linear_x, 0.0, 0.0), angular: Vector3::new(0.0, 0.0, angular_z) }
    }
}

/// `geometry_msgs/msg/TwistStamped`: a twist with a stamp and frame.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TwistStamped {
    /// Stamp and frame of the twist.
    pub header: Header,
    /// The twist.
    pub twist: Twist,
}

/// `geometry_msgs/msg/TwistWithCovariance`: a twist with its uncertainty.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TwistWithCovariance {
    /// The twist.
    pub twist: Twist,
    /// Row-major 6x6 covariance of (x, y, z, rot x, rot y, rot z).
    #[serde(with = "fixed_array")]
    pub covariance: [f64; 36],
}

impl Default for TwistWithCovariance {
    fn default() -> Self {
        TwistWithCovariance { twist: Twist::default(), covariance: [0.0; 36] }
    }
}

/// `geometry_msgs/msg/Wrench`: force and torque.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Wrench {
    /// Force, N.
    pub force: Vector3,
    /// Torque, N m.
    pub torque: Vector3,
}

/// `geometry_msgs/msg/WrenchStamped`: a wrench with a stamp and frame (a
/// force/torque sensor reading).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct WrenchStamped {
    /// Stamp and frame of the wrench.
    pub header: Header,
    /// The wrench.
    pub wrench: Wrench,
}

/// `geometry_msgs/msg/Transform`: a translation and rotation between frames.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Transform {
    /// Translation, m.
    pub translation: Vector3,
    /// Rotation.
    pub rotation: Quaternion,
}

/// `geometry_msgs/msg/TransformStamped`: the transform from `header.frame_id`
/// to `child_frame_id` (a `/tf` entry).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TransformStamped {
    /// Stamp and parent frame.
    pub header: Header,
    /// Child frame.
    pub child_frame_id: String,
    /// The child frame's pose in the parent frame.
    pub transform: Transform,
}

ros_message!(Vector3, "geometry_msgs/msg/Vector3", "float64 x\nfloat64 y\nfloat64 z\n", []);
ros_message!(Point, "geometry_msgs/msg/Point", "float64 x\nfloat64 y\nfloat64 z\n", []);
ros_message!(Quaternion, "geometry_msgs/msg/Quaternion", "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n", []);
ros_message!(Pose, "geometry_msgs/msg/Pose", "Point position\nQuaternion orientation\n", [Point, Quaternion]);
ros_message!(PoseStamped, "geometry_msgs/msg/PoseStamped", "std_msgs/Header header\nPose pose\n", [Header, Pose]);
ros_message!(PoseWithCovariance, "geometry_msgs/msg/PoseWithCovariance", "Pose pose\nfloat64[36] covariance\n", [Pose]);
ros_message!(Twist, "geometry_msgs/msg/Twist", "Vector3 linear\nVector3 angular\n", [Vector3]);
ros_message!(TwistStamped, "geometry_msgs/msg/TwistStamped", "std_msgs/Header header\nTwist twist\n", [Header, Twist]);
ros_message!(TwistWithCovariance, "geometry_msgs/msg/TwistWithCovariance", "Twist twist\nfloat64[36] covariance\n", [Twist]);
ros_message!(Wrench, "geometry_msgs/msg/Wrench", "Vector3 force\nVector3 torque\n", [Vector3]);
ros_message!(WrenchStamped, "geometry_msgs/msg/WrenchStamped", "std_msgs/Header header\nWrench wrench\n", [Header, Wrench]);
ros_message!(Transform, "geometry_msgs/msg/Transform", "Vector3 translation\nQuaternion rotation\n", [Vector3, Quaternion]);
ros_message!(
    TransformStamped,
    "geometry_msgs/msg/TransformStamped",
    "std_msgs/Header header\nstring child_frame_id\nTransform transform\n",
    [Header, Transform]
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quaternion_default_is_identity() {
        assert_eq!(Quaternion::default(), Quaternion::IDENTITY);
        assert_eq!(Pose::default().orientation.w, 1.0);
        assert_eq!(Transform::default().rotation.w, 1.0);
    }

    #[test]
    fn yaw_round_trip() {
        for yaw in [-3.0, -1.0, 0.0, 0.5, 3.0] {
            assert!((Quaternion::from_yaw(yaw).yaw() - yaw).abs() < 1e-12);
        }
    }

    #[test]
    fn planar_twist() {
        let t = Twist::planar(0.5, -0.2);
        assert_eq!(t.linear, Vector3::new(0.5, 0.0, 0.0));
        assert_eq!(t.angular, Vector3::new(0.0, 0.0, -0.2));
    }
}
