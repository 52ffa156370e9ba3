//! Reference vectors from an independent implementation: the bytes the
//! Python package `rosbags` 0.11.9 (`Typestore.serialize_cdr`, ROS 2 Humble
//! type store, and the `.msg` files of `crates/wire/msgs/msg/` for `pia_msgs`) gives
//! for the same messages. The hand-written goldens of `golden.rs` agree with
//! it byte for byte too.

// Test helpers outside #[test] fns may unwrap too (clippy.toml only covers #[test]).
#![allow(clippy::unwrap_used)]

use pia_msgs::{
    Button, ButtonCommand, ForcePrediction, Header, IntentionRequest, Odometry, Quaternion, RosMessage, TFMessage, Time,
    Transform, TransformStamped, Vector3,
};

fn unhex(parts: &[&str]) -> Vec<u8> {
    let hex: String = parts.concat();
    (0..hex.len()).step_by(2).map(|i| u8::from_str_radix(&hex[i..i + 2], 16).unwrap()).collect()
}

fn check<T: RosMessage + PartialEq + std::fmt::Debug>(msg: &T, reference: &[u8]) {
    assert_eq!(msg.encode().unwrap(), reference, "{}", T::TYPE_NAME);
    assert_eq!(&T::decode(reference).unwrap(), msg, "{}", T::TYPE_NAME);
}

#[rustfmt::skip]
const ODOMETRY: &[&str] = &[
    "000100000700000008000000050000006f646f6d000000000f000000626173655f666f6f747072696e74000000000000",
    "0000f03f0000000000000000000000000000000000000000000000000000000000000000000000000000000000000000",
    "0000f03f000000000000e03f000000000000000000000000000000000000000000000000000000000000000000000000",
    "000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000",
    "000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000",
    "000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000",
    "000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000",
    "000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000",
    "000000400000000000000840000000000000000000000000000000000000000000000000000000000000000000000000",
    "000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000",
    "000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000",
    "000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000",
    "000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000",
    "000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000",
    "000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000000",
    "0000f0bf",
];

#[rustfmt::skip]
const FORCE_PREDICTION: &[&str] = &[
    "0001000005000000060000000200000063000000cdcccc3d02000000020000000000803f000000400200000000004040",
    "000080400000000000000000020000006d0000000000003f",
];

#[rustfmt::skip]
const TF_MESSAGE: &[&str] = &[
    "00010000010000000100000002000000040000006d617000050000006f646f6d00000000000000000000f03f00000000",
    "000000400000000000000840000000000000000000000000000000000000000000000000000000000000f03f",
];

#[test]
fn odometry() {
    let mut odom =
        Odometry { header: Header::new(Time::new(7, 8), "odom"), child_frame_id: "base_footprint".into(), ..Odometry::default() };
    odom.pose.pose.position.x = 1.0;
    odom.pose.covariance[0] = 0.5;
    odom.pose.covariance[35] = 2.0;
    odom.twist.twist.linear.x = 3.0;
    odom.twist.covariance[35] = -1.0;
    check(&odom, &unhex(ODOMETRY));
}

/// `fixtures/reference/pia_msgs.json`'s bytes (`make_pia_msgs.py`, rosbags).
fn rosbags_cdr(name: &str) -> Vec<u8> {
    let v: serde_json::Value = serde_json::from_str(include_str!("../fixtures/reference/pia_msgs.json")).unwrap();
    unhex(&[v["cdr"][name].as_str().unwrap()])
}

fn prediction() -> ForcePrediction {
    ForcePrediction {
        header: Header::new(Time::new(5, 6), "c"),
        dt_s: 0.1,
        horizon: 2,
        force_x: vec![1.0, 2.0],
        force_y: vec![3.0, 4.0],
        velocity_linear: vec![],
        velocity_angular: vec![],
        model_id: "m".into(),
        inference_time_ms: 0.5,
        covariance_xx: vec![],
        covariance_xy: vec![],
        covariance_yy: vec![],
    }
}

#[test]
fn force_prediction() {
    let with = ForcePrediction {
        covariance_xx: vec![4.0, 9.0],
        covariance_xy: vec![0.5, -1.0],
        covariance_yy: vec![1.0, 2.25],
        ..prediction()
    };
    check(&with, &rosbags_cdr("force_prediction_with_covariance"));
    assert_eq!(with.validate(), Ok(()));
    assert_eq!(with.covariance().unwrap(), vec![[4.0, 0.5, 1.0], [9.0, -1.0, 2.25]]);
}

#[test]
fn a_force_prediction_recorded_before_the_covariance_reads_without_one() {
    // rosbags' bytes for the message as it was (no covariance fields): every field
    // there, the covariance empty; written again it takes today's layout.
    let old = unhex(FORCE_PREDICTION);
    let p = ForcePrediction::decode(&old).unwrap();
    assert_eq!(p, prediction());
    assert_eq!(p.covariance(), None);
    assert_eq!(p.encode().unwrap().len(), old.len() + 12);
    // Cut inside a field (not at the end of the old layout): still an error.
    for cut in [old.len() - 2, old.len() - 7] {
        assert!(ForcePrediction::decode(&old[..cut]).is_err(), "cut at {cut}");
    }
}

#[test]
fn button_command_and_intention_request() {
    let reply =
        ButtonCommand::new(Header::new(Time::new(12, 500_000_000), "handle"), Button::Right, 2.0, "handle").replying_to(3);
    check(&reply, &rosbags_cdr("button_command_reply"));
    // The same press without `in_reply_to` (as recorded before it existed) reads as unsolicited.
    let bytes = rosbags_cdr("button_command_reply");
    let old = ButtonCommand::decode(&bytes[..bytes.len() - 4]).unwrap();
    assert_eq!(old, ButtonCommand { in_reply_to: 0, ..reply });

    let request = IntentionRequest {
        header: Header::new(Time::new(11, 0), "base_footprint"),
        id: 3,
        question: "Which way: left or right?".into(),
        options: vec!["left".into(), "right".into()],
        deadline_s: 3.0,
    };
    check(&request, &rosbags_cdr("intention_request"));
    assert_eq!(request.validate(), Ok(()));
    assert_eq!(request.buttons(), Ok(vec![Button::Left, Button::Right]));
    // IntentionRequest has no field with a default: cut short, it is an error.
    let b = rosbags_cdr("intention_request");
    assert!(IntentionRequest::decode(&b[..b.len() - 4]).is_err());
}

#[test]
fn tf_message() {
    let tf = TFMessage {
        transforms: vec![TransformStamped {
            header: Header::new(Time::new(1, 2), "map"),
            child_frame_id: "odom".into(),
            transform: Transform { translation: Vector3::new(1.0, 2.0, 3.0), rotation: Quaternion::IDENTITY },
        }],
    };
    check(&tf, &unhex(TF_MESSAGE));
}
