//! Every message type survives encode → decode unchanged.

// Test helpers outside #[test] fns may unwrap too (clippy.toml only covers #[test]).
#![allow(clippy::unwrap_used)]

use crate::common;

use std::fmt::Debug;

use common::*;
use pia_msgs::*;
use proptest::prelude::*;

fn round_trip<T: RosMessage + PartialEq + Debug>(msg: &T) -> Result<(), TestCaseError> {
    let bytes = msg.encode().map_err(|e| TestCaseError::fail(e.to_string()))?;
    prop_assert_eq!(&bytes[..4], &CDR_LE_HEADER[..]);
    let back = T::decode(&bytes).map_err(|e| TestCaseError::fail(e.to_string()))?;
    prop_assert_eq!(&back, msg);
    Ok(())
}

proptest! {
    #[test]
    fn rt_time(m in time()) { round_trip(&m)?; }
    #[test]
    fn rt_header(m in header()) { round_trip(&m)?; }
    #[test]
    fn rt_string_msg(m in string_msg()) { round_trip(&m)?; }
    #[test]
    fn rt_laser_scan(m in laser_scan()) { round_trip(&m)?; }
    #[test]
    fn rt_vector3(m in vector3()) { round_trip(&m)?; }
    #[test]
    fn rt_point(m in point()) { round_trip(&m)?; }
    #[test]
    fn rt_quaternion(m in quaternion()) { round_trip(&m)?; }
    #[test]
    fn rt_pose(m in pose()) { round_trip(&m)?; }
    #[test]
    fn rt_pose_stamped(m in pose_stamped()) { round_trip(&m)?; }
    #[test]
    fn rt_pose_with_covariance(m in pose_with_covariance()) { round_trip(&m)?; }
    #[test]
    fn rt_twist(m in twist()) { round_trip(&m)?; }
    #[test]
    fn rt_twist_stamped(m in twist_stamped()) { round_trip(&m)?; }
    #[test]
    fn rt_twist_with_covariance(m in twist_with_covariance()) { round_trip(&m)?; }
    #[test]
    fn rt_wrench(m in wrench()) { round_trip(&m)?; }
    #[test]
    fn rt_wrench_stamped(m in wrench_stamped()) { round_trip(&m)?; }
    #[test]
    fn rt_transform(m in transform()) { round_trip(&m)?; }
    #[test]
    fn rt_transform_stamped(m in transform_stamped()) { round_trip(&m)?; }
    #[test]
    fn rt_tf_message(m in tf_message()) { round_trip(&m)?; }
    #[test]
    fn rt_odometry(m in odometry()) { round_trip(&m)?; }
    #[test]
    fn rt_button_command(m in button_command()) { round_trip(&m)?; }
    #[test]
    fn rt_force_prediction(m in force_prediction()) { round_trip(&m)?; }
    #[test]
    fn rt_intention_request(m in intention_request()) { round_trip(&m)?; }
    #[test]
    fn rt_run_info(m in run_info()) { round_trip(&m)?; }

    /// Any bit pattern, NaN payloads included, comes back bit for bit.
    #[test]
    fn float_bits_survive(bits in proptest::collection::vec(any::<u64>(), 6), b32 in any::<u32>()) {
        let v = |i: usize| f64::from_bits(bits[i]);
        let msg = Twist {
            linear: Vector3::new(v(0), v(1), v(2)),
            angular: Vector3::new(v(3), v(4), v(5)),
        };
        let bytes = msg.encode().unwrap();
        let back = Twist::decode(&bytes).unwrap();
        prop_assert_eq!(back.encode().unwrap(), bytes);
        prop_assert_eq!(back.angular.z.to_bits(), bits[5]);
        let scan = LaserScan { ranges: vec![f32::from_bits(b32)], ..LaserScan::default() };
        let back = LaserScan::decode(&scan.encode().unwrap()).unwrap();
        prop_assert_eq!(back.ranges[0].to_bits(), b32);
    }
}

#[test]
fn defaults_round_trip() {
    fn check<T: RosMessage + PartialEq + Debug + Default>() {
        let msg = T::default();
        assert_eq!(T::decode(&msg.encode().unwrap()).unwrap(), msg, "{}", T::TYPE_NAME);
    }
    check::<Time>();
    check::<Header>();
    check::<StringMsg>();
    check::<LaserScan>();
    check::<Vector3>();
    check::<Point>();
    check::<Quaternion>();
    check::<Pose>();
    check::<PoseStamped>();
    check::<PoseWithCovariance>();
    check::<Twist>();
    check::<TwistStamped>();
    check::<TwistWithCovariance>();
    check::<Wrench>();
    check::<WrenchStamped>();
    check::<Transform>();
    check::<TransformStamped>();
    check::<Odometry>();
    check::<TFMessage>();
    check::<ButtonCommand>();
    check::<ForcePrediction>();
    check::<RunInfo>();
}

#[test]
fn json_round_trip_of_covariances() {
    // serde's arrays stop at 32; the helper works for self-describing
    // formats too (config files, logs).
    let mut odom = Odometry::default();
    odom.pose.covariance[35] = 1.5;
    let json = serde_json::to_string(&odom).unwrap();
    assert_eq!(serde_json::from_str::<Odometry>(&json).unwrap(), odom);
    let short = json.replacen("1.5]", "]", 1).replacen(",]", "]", 1);
    assert!(serde_json::from_str::<Odometry>(&short).is_err());
}
