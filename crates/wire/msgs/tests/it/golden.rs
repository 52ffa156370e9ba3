//! Golden CDR bytes, computed by hand. Offsets in the comments count from
//! the first byte AFTER the 4-byte encapsulation header, as CDR alignment
//! does.

// Test helpers outside #[test] fns may unwrap too (clippy.toml only covers #[test]).
#![allow(clippy::unwrap_used)]

use pia_msgs::{
    ButtonCommand, Header, LaserScan, Odometry, PoseWithCovariance, Quaternion, RosMessage, RunInfo, StringMsg, Time, Twist,
    TwistWithCovariance, Vector3, Wrench, WrenchStamped, from_cdr,
};

fn check<T: RosMessage + PartialEq + std::fmt::Debug>(msg: &T, golden: &[u8]) {
    let bytes = msg.encode().unwrap();
    assert_eq!(bytes, golden, "encoding of {}", T::TYPE_NAME);
    assert_eq!(&T::decode(golden).unwrap(), msg, "decoding of {}", T::TYPE_NAME);
}

#[test]
fn laser_scan() {
    let scan = LaserScan {
        header: Header::new(Time::new(1, 2), "laser"),
        angle_min: -1.5,
        angle_max: 1.5,
        angle_increment: 1.5,
        time_increment: 0.0,
        scan_time: 0.125,
        range_min: 0.0625,
        range_max: 25.0,
        ranges: vec![1.0, 2.0, 4.0],
        intensities: vec![],
    };
    #[rustfmt::skip]
    let golden = [
        0x00, 0x01, 0x00, 0x00,             // encapsulation header CDR_LE, options 0
        0x01, 0x00, 0x00, 0x00,             // @0  header.stamp.sec = 1 (int32)
        0x02, 0x00, 0x00, 0x00,             // @4  header.stamp.nanosec = 2 (uint32)
        0x06, 0x00, 0x00, 0x00,             // @8  header.frame_id length 6 ("laser" + NUL)
        b'l', b'a', b's', b'e', b'r', 0x00, // @12 "laser\0", ends at 18
        0x00, 0x00,                         // @18 padding: next float32 aligns to 4 -> 20
        0x00, 0x00, 0xc0, 0xbf,             // @20 angle_min = -1.5 (0xbfc00000)
        0x00, 0x00, 0xc0, 0x3f,             // @24 angle_max = 1.5 (0x3fc00000)
        0x00, 0x00, 0xc0, 0x3f,             // @28 angle_increment = 1.5
        0x00, 0x00, 0x00, 0x00,             // @32 time_increment = 0.0
        0x00, 0x00, 0x00, 0x3e,             // @36 scan_time = 0.125 (0x3e000000)
        0x00, 0x00, 0x80, 0x3d,             // @40 range_min = 0.0625 (0x3d800000)
        0x00, 0x00, 0xc8, 0x41,             // @44 range_max = 25.0 (0x41c80000)
        0x03, 0x00, 0x00, 0x00,             // @48 ranges count = 3 (uint32, no padding needed)
        0x00, 0x00, 0x80, 0x3f,             // @52 ranges[0] = 1.0 (0x3f800000)
        0x00, 0x00, 0x00, 0x40,             // @56 ranges[1] = 2.0 (0x40000000)
        0x00, 0x00, 0x80, 0x40,             // @60 ranges[2] = 4.0 (0x40800000)
        0x00, 0x00, 0x00, 0x00,             // @64 intensities count = 0; body ends at 68
    ];
    assert_eq!(golden.len(), 4 + 68);
    check(&scan, &golden);
}

#[test]
fn wrench_stamped() {
    let msg = WrenchStamped {
        header: Header::new(Time::new(10, 500), "wrist"),
        wrench: Wrench { force: Vector3::new(1.0, -2.0, 0.5), torque: Vector3::new(0.0, 3.0, -0.25) },
    };
    #[rustfmt::skip]
    let golden = [
        0x00, 0x01, 0x00, 0x00,                         // encapsulation header
        0x0a, 0x00, 0x00, 0x00,                         // @0  stamp.sec = 10
        0xf4, 0x01, 0x00, 0x00,                         // @4  stamp.nanosec = 500 (0x1f4)
        0x06, 0x00, 0x00, 0x00,                         // @8  frame_id length 6
        b'w', b'r', b'i', b's', b't', 0x00,             // @12 "wrist\0", ends at 18
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00,             // @18 padding: float64 aligns to 8 -> 24
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xf0, 0x3f, // @24 force.x = 1.0 (0x3ff0...)
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xc0, // @32 force.y = -2.0 (0xc000...)
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xe0, 0x3f, // @40 force.z = 0.5 (0x3fe0...)
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, // @48 torque.x = 0.0
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x08, 0x40, // @56 torque.y = 3.0 (0x4008...)
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xd0, 0xbf, // @64 torque.z = -0.25 (0xbfd0...); ends at 72
    ];
    assert_eq!(golden.len(), 4 + 72);
    check(&msg, &golden);
}

#[test]
fn twist() {
    let msg = Twist { linear: Vector3::new(1.0, 2.0, 0.0), angular: Vector3::new(0.0, 0.0, -1.0) };
    #[rustfmt::skip]
    let golden = [
        0x00, 0x01, 0x00, 0x00,                         // encapsulation header
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xf0, 0x3f, // @0  linear.x = 1.0: offset 0 is 8-aligned,
                                                        //     alignment counts from after the header
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x40, // @8  linear.y = 2.0 (0x4000...)
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, // @16 linear.z = 0.0
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, // @24 angular.x = 0.0
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00, // @32 angular.y = 0.0
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xf0, 0xbf, // @40 angular.z = -1.0 (0xbff0...); ends at 48
    ];
    assert_eq!(golden.len(), 4 + 48);
    check(&msg, &golden);
}

#[test]
fn button_command() {
    let msg = ButtonCommand {
        header: Header::new(Time::new(3, 0), ""),
        command: ButtonCommand::RIGHT,
        validity_s: 2.0,
        source: "handle".into(),
        in_reply_to: 7,
    };
    #[rustfmt::skip]
    let golden = [
        0x00, 0x01, 0x00, 0x00,                         // encapsulation header
        0x03, 0x00, 0x00, 0x00,                         // @0  stamp.sec = 3
        0x00, 0x00, 0x00, 0x00,                         // @4  stamp.nanosec = 0
        0x01, 0x00, 0x00, 0x00,                         // @8  frame_id length 1: just the NUL
        0x00,                                           // @12 "" + NUL
        0x05,                                           // @13 command = RIGHT (uint8, no alignment)
        0x00, 0x00,                                     // @14 padding: float32 aligns to 4 -> 16
        0x00, 0x00, 0x00, 0x40,                         // @16 validity_s = 2.0 (0x40000000)
        0x07, 0x00, 0x00, 0x00,                         // @20 source length 7
        b'h', b'a', b'n', b'd', b'l', b'e', 0x00,       // @24 "handle\0"; ends at 31
        0x00,                                           // @31 padding: uint32 aligns to 4 -> 32
        0x07, 0x00, 0x00, 0x00,                         // @32 in_reply_to = 7; ends at 36
    ];
    assert_eq!(golden.len(), 4 + 36);
    check(&msg, &golden);
    // Recorded before `in_reply_to` existed: the bytes up to `source`, with or without
    // the padding to 4, read as an unsolicited press.
    for end in [4 + 31, 4 + 32] {
        assert_eq!(ButtonCommand::decode(&golden[..end]).unwrap(), ButtonCommand { in_reply_to: 0, ..msg.clone() });
    }
}

#[test]
fn run_info_aligns_u64_and_f64() {
    let msg = RunInfo {
        header: Header::new(Time::new(0, 0), "a"),
        scenario: "s".into(),
        volunteer: String::new(),
        condition: "c".into(),
        seed: 0x0102_0304_0506_0708,
        outcome: "goal".into(),
        duration_s: 1.0,
        config_json: "{}".into(),
    };
    #[rustfmt::skip]
    let golden = [
        0x00, 0x01, 0x00, 0x00,                         // encapsulation header
        0x00, 0x00, 0x00, 0x00,                         // @0  stamp.sec = 0
        0x00, 0x00, 0x00, 0x00,                         // @4  stamp.nanosec = 0
        0x02, 0x00, 0x00, 0x00, b'a', 0x00,             // @8  frame_id "a": length 2, ends at 14
        0x00, 0x00,                                     // @14 padding to 16
        0x02, 0x00, 0x00, 0x00, b's', 0x00,             // @16 scenario "s", ends at 22
        0x00, 0x00,                                     // @22 padding to 24
        0x01, 0x00, 0x00, 0x00, 0x00,                   // @24 volunteer "": length 1, NUL; ends at 29
        0x00, 0x00, 0x00,                               // @29 padding to 32
        0x02, 0x00, 0x00, 0x00, b'c', 0x00,             // @32 condition "c", ends at 38
        0x00, 0x00,                                     // @38 padding: uint64 aligns to 8 -> 40
        0x08, 0x07, 0x06, 0x05, 0x04, 0x03, 0x02, 0x01, // @40 seed (little endian)
        0x05, 0x00, 0x00, 0x00,                         // @48 outcome length 5
        b'g', b'o', b'a', b'l', 0x00,                   // @52 "goal\0", ends at 57
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00,       // @57 padding: float64 aligns to 8 -> 64
        0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0xf0, 0x3f, // @64 duration_s = 1.0
        0x03, 0x00, 0x00, 0x00, b'{', b'}', 0x00,       // @72 config_json "{}"; ends at 79
    ];
    assert_eq!(golden.len(), 4 + 79);
    check(&msg, &golden);
}

#[test]
fn string_msg() {
    let msg = StringMsg::new("{\"a\":1}");
    #[rustfmt::skip]
    let golden = [
        0x00, 0x01, 0x00, 0x00,                         // encapsulation header
        0x08, 0x00, 0x00, 0x00,                         // @0  data length 8: 7 bytes + NUL
        b'{', b'"', b'a', b'"', b':', b'1', b'}', 0x00, // @4  "{\"a\":1}\0"; ends at 12
    ];
    assert_eq!(golden.len(), 4 + 12);
    check(&msg, &golden);
    // The empty string is its NUL alone.
    check(&StringMsg::default(), &[0x00, 0x01, 0x00, 0x00, 0x01, 0x00, 0x00, 0x00, 0x00]);
    assert_eq!(StringMsg::TYPE_NAME, "std_msgs/msg/String");
}

#[test]
fn odometry_layout() {
    let mut pose = PoseWithCovariance::default();
    pose.pose.position.x = 1.0;
    pose.pose.orientation = Quaternion::IDENTITY;
    pose.covariance[0] = 0.5;
    pose.covariance[35] = 2.0;
    let mut twist = TwistWithCovariance::default();
    twist.twist.linear.x = 3.0;
    twist.covariance[35] = -1.0;
    let odom = Odometry { header: Header::new(Time::new(7, 8), "odom"), child_frame_id: "base_footprint".into(), pose, twist };
    let bytes = odom.encode().unwrap();
    // @0 stamp; @8 frame_id length 5, "odom\0" @12..17; padding to 20;
    // @20 child_frame_id length 15, "base_footprint\0" @24..39; padding to 40;
    // @40 pose.position (3 x f64); @64 orientation (4 x f64);
    // @96 pose covariance (36 x f64, no count) to 384; @384 twist.linear;
    // @408 twist.angular; @432 twist covariance to 720.
    assert_eq!(bytes.len(), 4 + 720);
    let f64_at = |body_offset: usize| {
        let start = 4 + body_offset;
        f64::from_le_bytes(bytes[start..start + 8].try_into().unwrap())
    };
    assert_eq!(&bytes[4 + 8..4 + 17], b"\x05\0\0\0odom\0");
    assert_eq!(&bytes[4 + 17..4 + 20], [0, 0, 0]);
    assert_eq!(&bytes[4 + 20..4 + 24], [15, 0, 0, 0]);
    assert_eq!(&bytes[4 + 24..4 + 39], b"base_footprint\0");
    assert_eq!(bytes[4 + 39], 0);
    assert_eq!(f64_at(40), 1.0); // position.x
    assert_eq!(f64_at(88), 1.0); // orientation.w
    assert_eq!(f64_at(96), 0.5); // pose covariance[0]
    assert_eq!(f64_at(96 + 35 * 8), 2.0); // pose covariance[35]
    assert_eq!(f64_at(384), 3.0); // twist.linear.x
    assert_eq!(f64_at(432 + 35 * 8), -1.0); // twist covariance[35]
    assert_eq!(Odometry::decode(&bytes).unwrap(), odom);
}

#[test]
fn decoding_accepts_dds_end_padding() {
    // RunInfo's body here is 71 bytes; CycloneDDS pads the payload to a
    // multiple of 4 and records the pad count in the option bytes.
    let msg = RunInfo { config_json: "{}".into(), ..RunInfo::default() };
    let mut bytes = msg.encode().unwrap();
    assert_eq!(bytes.len(), 4 + 71);
    bytes.push(0);
    bytes[3] = 0x01;
    assert_eq!(from_cdr::<RunInfo>(&bytes).unwrap(), msg);
}
