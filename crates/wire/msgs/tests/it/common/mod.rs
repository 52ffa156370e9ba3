//! Strategies shared by the property tests (included with `mod common;`).
#![allow(dead_code)]

use pia_msgs::*;
use proptest::collection::vec;
use proptest::prelude::*;

pub fn f64s() -> impl Strategy<Value = f64> {
    -1e12f64..1e12
}

pub fn f32s() -> impl Strategy<Value = f32> {
    -1e6f32..1e6
}

pub fn text() -> impl Strategy<Value = String> {
    ".{0,12}"
}

pub fn time() -> impl Strategy<Value = Time> {
    (any::<i32>(), 0u32..1_000_000_000).prop_map(|(sec, nanosec)| Time { sec, nanosec })
}

pub fn header() -> impl Strategy<Value = Header> {
    (time(), text()).prop_map(|(stamp, frame_id)| Header { stamp, frame_id })
}

pub fn string_msg() -> impl Strategy<Value = StringMsg> {
    ".{0,40}".prop_map(|data| StringMsg { data })
}

pub fn vector3() -> impl Strategy<Value = Vector3> {
    (f64s(), f64s(), f64s()).prop_map(|(x, y, z)| Vector3 { x, y, z })
}

pub fn point() -> impl Strategy<Value = Point> {
    (f64s(), f64s(), f64s()).prop_map(|(x, y, z)| Point { x, y, z })
}

pub fn quaternion() -> impl Strategy<Value = Quaternion> {
    (f64s(), f64s(), f64s(), f64s()).prop_map(|(x, y, z, w)| Quaternion { x, y, z, w })
}

pub fn covariance() -> impl Strategy<Value = [f64; 36]> {
    vec(f64s(), 36).prop_map(|v| v.try_into().unwrap())
}

pub fn pose() -> impl Strategy<Value = Pose> {
    (point(), quaternion()).prop_map(|(position, orientation)| Pose { position, orientation })
}

pub fn pose_stamped() -> impl Strategy<Value = PoseStamped> {
    (header(), pose()).prop_map(|(header, pose)| PoseStamped { header, pose })
}

pub fn pose_with_covariance() -> impl Strategy<Value = PoseWithCovariance> {
    (pose(), covariance()).prop_map(|(pose, covariance)| PoseWithCovariance { pose, covariance })
}

pub fn twist() -> impl Strategy<Value = Twist> {
    (vector3(), vector3()).prop_map(|(linear, angular)| Twist { linear, angular })
}

pub fn twist_stamped() -> impl Strategy<Value = TwistStamped> {
    (header(), twist()).prop_map(|(header, twist)| TwistStamped { header, twist })
}

pub fn twist_with_covariance() -> impl Strategy<Value = TwistWithCovariance> {
    (twist(), covariance()).prop_map(|(twist, covariance)| TwistWithCovariance { twist, covariance })
}

pub fn wrench() -> impl Strategy<Value = Wrench> {
    (vector3(), vector3()).prop_map(|(force, torque)| Wrench { force, torque })
}

pub fn wrench_stamped() -> impl Strategy<Value = WrenchStamped> {
    (header(), wrench()).prop_map(|(header, wrench)| WrenchStamped { header, wrench })
}

pub fn transform() -> impl Strategy<Value = Transform> {
    (vector3(), quaternion()).prop_map(|(translation, rotation)| Transform { translation, rotation })
}

pub fn transform_stamped() -> impl Strategy<Value = TransformStamped> {
    (header(), text(), transform()).prop_map(|(header, child_frame_id, transform)| TransformStamped {
        header,
        child_frame_id,
        transform,
    })
}

pub fn tf_message() -> impl Strategy<Value = TFMessage> {
    vec(transform_stamped(), 0..4).prop_map(|transforms| TFMessage { transforms })
}

pub fn laser_scan() -> impl Strategy<Value = LaserScan> {
    (header(), [f32s(), f32s(), f32s(), f32s(), f32s(), f32s(), f32s()], vec(f32s(), 0..40), vec(f32s(), 0..40)).prop_map(
        |(header, f, ranges, intensities)| LaserScan {
            header,
            angle_min: f[0],
            angle_max: f[1],
            angle_increment: f[2],
            time_increment: f[3],
            scan_time: f[4],
            range_min: f[5],
            range_max: f[6],
            ranges,
            intensities,
        },
    )
}

pub fn odometry() -> impl Strategy<Value = Odometry> {
    (header(), text(), pose_with_covariance(), twist_with_covariance())
        .prop_map(|(header, child_frame_id, pose, twist)| Odometry { header, child_frame_id, pose, twist })
}

pub fn button_command() -> impl Strategy<Value = ButtonCommand> {
    (header(), any::<u8>(), f32s(), text(), any::<u32>()).prop_map(|(header, command, validity_s, source, in_reply_to)| {
        ButtonCommand { header, command, validity_s, source, in_reply_to }
    })
}

pub fn force_prediction() -> impl Strategy<Value = ForcePrediction> {
    (
        header(),
        f32s(),
        any::<u32>(),
        [vec(f32s(), 0..12), vec(f32s(), 0..12), vec(f32s(), 0..12), vec(f32s(), 0..12)],
        text(),
        f32s(),
        [vec(f32s(), 0..12), vec(f32s(), 0..12), vec(f32s(), 0..12)],
    )
        .prop_map(|(header, dt_s, horizon, [fx, fy, vl, va], model_id, inference_time_ms, [cxx, cxy, cyy])| {
            ForcePrediction {
                header,
                dt_s,
                horizon,
                force_x: fx,
                force_y: fy,
                velocity_linear: vl,
                velocity_angular: va,
                model_id,
                inference_time_ms,
                covariance_xx: cxx,
                covariance_xy: cxy,
                covariance_yy: cyy,
            }
        })
}

pub fn intention_request() -> impl Strategy<Value = IntentionRequest> {
    (header(), any::<u32>(), text(), vec(text(), 0..5), f32s())
        .prop_map(|(header, id, question, options, deadline_s)| IntentionRequest { header, id, question, options, deadline_s })
}

pub fn run_info() -> impl Strategy<Value = RunInfo> {
    (header(), [text(), text(), text(), text(), text()], any::<u64>(), f64s()).prop_map(
        |(header, [scenario, volunteer, condition, outcome, config_json], seed, duration_s)| RunInfo {
            header,
            scenario,
            volunteer,
            condition,
            seed,
            outcome,
            duration_s,
            config_json,
        },
    )
}
