use super::*;
use pia_msgs::{Header, Quaternion, Transform, TransformStamped, Vector3};

fn tf(parent: &str, child: &str, x: f64, y: f64, yaw: f64) -> TransformStamped {
    TransformStamped {
        header: Header::new(Time::default(), parent),
        child_frame_id: child.into(),
        transform: Transform { translation: Vector3::new(x, y, 0.0), rotation: Quaternion::from_yaw(yaw) },
    }
}

#[test]
fn odometry_is_moved_into_the_maps_frame_by_map_to_odom() {
    let msg = TFMessage {
        transforms: vec![tf("odom", "base_footprint", 9.0, 9.0, 0.0), tf("/map", "odom", 1.0, 2.0, std::f64::consts::FRAC_PI_2)],
    };
    let t = map_to_odom(&msg).unwrap();
    assert_eq!((t.x, t.y), (1.0, 2.0));
    assert!(map_to_odom(&TFMessage { transforms: vec![tf("map", "odom", f64::NAN, 0.0, 0.0)] }).is_none());
    assert!(map_to_odom(&TFMessage { transforms: vec![tf("odom", "base_footprint", 1.0, 0.0, 0.0)] }).is_none());
    let mut o = Odometry::default();
    o.pose.pose.position.x = 1.0;
    o.pose.pose.orientation = Quaternion::from_yaw(0.0);
    let m = in_map_frame(o.clone(), Some(t));
    // (1, 0) in odom, odom at (1, 2) turned a quarter: (1, 3) in the map, facing +y.
    assert!((m.pose.pose.position.x - 1.0).abs() < 1e-12 && (m.pose.pose.position.y - 3.0).abs() < 1e-12);
    assert!((m.pose.pose.orientation.z - std::f64::consts::FRAC_PI_4.sin()).abs() < 1e-12);
    assert_eq!(m.header.frame_id, "map");
    assert_eq!(in_map_frame(o.clone(), None), o);
}
