//! A sample run with messages on every topic, shared by the integration tests.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::{Path, PathBuf};

use pia_msgs::*;
use pia_recordings::{Recorder, RecorderOptions, RunMessage, RunMetadata, Stamped};

/// The forms a ROS 2 lab records in, as `tests/fixtures/bags/make_bags.py` (Python
/// `rosbags` 0.11 and `mcap` 1.6) wrote the same recording in each.
pub const FORMS: [&str; 7] = [
    "rosbag2_mcap",
    "rosbag2_sqlite3",
    "rosbag2_sqlite3_file_zstd",
    "rosbag2_mcap_message_zstd",
    "rosbag2_split",
    "zstd_chunks.mcap",
    "lz4_chunks.mcap",
];

/// One of the bags (`pia-recordings`'s fixtures; the path also holds from `pia-dataset`,
/// its sibling folder, whose tests share this file).
pub fn bag(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../recordings/tests/fixtures/bags").join(name)
}

/// A fresh folder under the system's temporary one, named for the test and the process.
pub fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pia-bags-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Copies a folder's files (a rosbag2 folder has no subfolders).
pub fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), to.join(e.file_name())).unwrap();
    }
}

pub const MS: u64 = 1_000_000;
pub const SECOND: u64 = 1_000_000_000;

pub fn meta() -> RunMetadata {
    RunMetadata {
        scenario: "corridor_door".into(),
        volunteer: "v07".into(),
        condition: "pia".into(),
        seed: 42,
        extra: BTreeMap::from([("robot".to_string(), "tiago".to_string()), ("map".to_string(), "lab_a".to_string())]),
    }
}

fn header(t_ns: u64, frame: &str) -> Header {
    Header::new(Time::from_nanos(t_ns).unwrap(), frame)
}

/// A scan of `n` ranges whose values depend on `i`.
pub fn scan(t_ns: u64, i: u32, n: usize) -> LaserScan {
    LaserScan {
        header: header(t_ns, "base_laser_link"),
        angle_min: -1.9198,
        angle_max: 1.9198,
        angle_increment: 0.005_77,
        time_increment: 0.0,
        scan_time: 0.1,
        range_min: 0.05,
        range_max: 25.0,
        ranges: (0..n).map(|k| 0.5 + (k as f32) * 0.01 + i as f32 * 0.001).collect(),
        intensities: vec![],
    }
}

fn wrench(t_ns: u64, frame: &str, i: u32) -> WrenchStamped {
    let f = f64::from(i);
    WrenchStamped {
        header: header(t_ns, frame),
        wrench: Wrench { force: Vector3::new(f, -f, 0.5), torque: Vector3::new(0.0, 0.1 * f, -0.2) },
    }
}

fn pose(t_ns: u64, frame: &str, x: f64, yaw: f64) -> PoseStamped {
    PoseStamped {
        header: header(t_ns, frame),
        pose: Pose { position: Point::new(x, 0.5 * x, 0.0), orientation: Quaternion::from_yaw(yaw) },
    }
}

fn transform(t_ns: u64, parent: &str, child: &str, x: f64) -> TransformStamped {
    TransformStamped {
        header: header(t_ns, parent),
        child_frame_id: child.into(),
        transform: Transform { translation: Vector3::new(x, 0.0, 0.2), rotation: Quaternion::IDENTITY },
    }
}

/// One message on each of the fourteen topics (and one on `/extra`, which
/// is none of them) at `t_ns`, values depending on `i`.
pub fn one_of_each(topics: &Topics, t_ns: u64, i: u32) -> Vec<Stamped> {
    let f = f64::from(i);
    let mut odom = Odometry { header: header(t_ns, "odom"), child_frame_id: "base_footprint".into(), ..Odometry::default() };
    odom.pose.pose.position.x = f;
    odom.pose.covariance[0] = 0.01 * f;
    odom.twist.twist = Twist::planar(0.1 * f, 0.0);
    odom.twist.covariance[35] = 0.5;
    let prediction = ForcePrediction {
        header: header(t_ns, "base_footprint"),
        dt_s: 0.1,
        horizon: 10,
        force_x: (0..10).map(|k| k as f32 + i as f32).collect(),
        force_y: (0..10).map(|k| -(k as f32)).collect(),
        velocity_linear: vec![],
        velocity_angular: vec![],
        model_id: format!("cnn-lstm-{i}"),
        inference_time_ms: 1.5,
        covariance_xx: vec![1.0 + f as f32; 10],
        covariance_xy: vec![0.1; 10],
        covariance_yy: vec![2.0; 10],
    };
    let run_info = RunInfo {
        header: header(t_ns, ""),
        scenario: "corridor_door".into(),
        volunteer: "v07".into(),
        condition: "pia".into(),
        seed: 42,
        outcome: String::new(),
        duration_s: t_ns as f64 * 1e-9,
        config_json: "{}".into(),
    };
    let msgs = vec![
        (&topics.scan, RunMessage::Scan(scan(t_ns, i, 8))),
        (&topics.wrist_ft, RunMessage::WristFt(wrench(t_ns, "wrist_right_ft_link", i))),
        (&topics.odom, RunMessage::Odom(Box::new(odom))),
        (&topics.cmd_vel, RunMessage::CmdVel(Twist::planar(0.1 * f, -0.05 * f))),
        (&topics.tf, RunMessage::Tf(TFMessage { transforms: vec![transform(t_ns, "odom", "base_footprint", f)] })),
        (
            &topics.tf_static,
            RunMessage::TfStatic(TFMessage {
                transforms: vec![
                    transform(t_ns, "base_footprint", "base_laser_link", 0.2),
                    transform(t_ns, "base_footprint", "wrist_right_ft_link", 0.1 * f),
                ],
            }),
        ),
        (&topics.env_force, RunMessage::EnvForce(wrench(t_ns, "base_footprint", i + 100))),
        (&topics.goal, RunMessage::Goal(pose(t_ns, "map", 5.0 + f, 0.0))),
        (
            &topics.buttons,
            RunMessage::Buttons(ButtonCommand::new(header(t_ns, ""), Button::ALL[i as usize % 6], 2.0, "handle").replying_to(i)),
        ),
        (&topics.prediction, RunMessage::Prediction(prediction)),
        (
            &topics.request,
            RunMessage::Request(pia_msgs::IntentionRequest {
                header: header(t_ns, "base_footprint"),
                id: i + 1,
                question: format!("Which way ({i})?"),
                options: vec!["left".into(), "right".into()],
                deadline_s: 3.0,
            }),
        ),
        (&topics.human_pose, RunMessage::HumanPose(pose(t_ns, "map", f + 1.0, 0.1 * f))),
        (&topics.robot_pose, RunMessage::RobotPose(pose(t_ns, "map", f, -0.1 * f))),
        (&topics.run_info, RunMessage::RunInfo(run_info)),
        (&topics.diagnostics, RunMessage::Diagnostics(StringMsg::new(format!("{{\"step\":{i},\"role\":\"follower\"}}")))),
    ];
    let mut out: Vec<Stamped> =
        msgs.into_iter().map(|(topic, msg)| Stamped { log_time_ns: t_ns, topic: topic.clone(), msg }).collect();
    out.push(Stamped {
        log_time_ns: t_ns,
        topic: "/extra".into(),
        msg: RunMessage::Other { topic: "/extra".into(), schema_name: "geometry_msgs/msg/Twist".into() },
    });
    out
}

/// Writes a stamped message with its type (`Other` on `/extra` as a Twist).
pub fn write<W: std::io::Write + std::io::Seek>(rec: &mut Recorder<W>, s: &Stamped) {
    let (topic, t) = (s.topic.as_str(), s.log_time_ns);
    match &s.msg {
        RunMessage::Scan(m) => rec.write(topic, t, m),
        RunMessage::WristFt(m) | RunMessage::EnvForce(m) => rec.write(topic, t, m),
        RunMessage::Odom(m) => rec.write(topic, t, m.as_ref()),
        RunMessage::CmdVel(m) => rec.write(topic, t, m),
        RunMessage::Tf(m) | RunMessage::TfStatic(m) => rec.write(topic, t, m),
        RunMessage::Goal(m) | RunMessage::HumanPose(m) | RunMessage::RobotPose(m) => rec.write(topic, t, m),
        RunMessage::Buttons(m) => rec.write(topic, t, m),
        RunMessage::Prediction(m) => rec.write(topic, t, m),
        RunMessage::Request(m) => rec.write(topic, t, m),
        RunMessage::RunInfo(m) => rec.write(topic, t, m),
        RunMessage::Diagnostics(m) => rec.write(topic, t, m),
        RunMessage::Other { .. } => rec.write(topic, t, &Twist::planar(1.0, 2.0)),
    }
    .unwrap();
}

/// Writes `messages` in the order given to an in-memory run and returns its bytes.
pub fn record(messages: &[Stamped], options: RecorderOptions) -> Vec<u8> {
    let mut rec = Recorder::new(Cursor::new(Vec::new()), &meta(), options).unwrap();
    for s in messages {
        write(&mut rec, s);
    }
    rec.finish_into_inner().unwrap().1.into_inner()
}

/// A run of `seconds` s: scans at 10 Hz, wrist F/T and cmd_vel at 10 Hz,
/// odom at 20 Hz, in time order.
pub fn timeline(topics: &Topics, seconds: u64) -> Vec<Stamped> {
    let mut out = Vec::new();
    for k in 0..seconds * 20 {
        let t = k * 50 * MS;
        let i = k as u32;
        let mut odom = Odometry { header: header(t, "odom"), ..Odometry::default() };
        odom.pose.pose.position.x = 0.01 * f64::from(i);
        out.push(Stamped { log_time_ns: t, topic: topics.odom.clone(), msg: RunMessage::Odom(Box::new(odom)) });
        if k % 2 == 0 {
            out.push(Stamped { log_time_ns: t, topic: topics.scan.clone(), msg: RunMessage::Scan(scan(t, i, 666)) });
            out.push(Stamped {
                log_time_ns: t,
                topic: topics.wrist_ft.clone(),
                msg: RunMessage::WristFt(wrench(t, "wrist_right_ft_link", i)),
            });
            out.push(Stamped {
                log_time_ns: t,
                topic: topics.cmd_vel.clone(),
                msg: RunMessage::CmdVel(Twist::planar(0.01 * f64::from(i), 0.0)),
            });
        }
    }
    out
}

/// One MCAP record as the specification frames it: the opcode, the body's length (u64 LE),
/// the body (for tests that write records by hand).
pub fn mcap_record(opcode: u8, body: &[u8]) -> Vec<u8> {
    let mut out = vec![opcode];
    out.extend_from_slice(&(body.len() as u64).to_le_bytes());
    out.extend_from_slice(body);
    out
}

/// An MCAP string: its length (u32 LE), then its bytes.
pub fn mcap_string(s: &str) -> Vec<u8> {
    let mut out = (s.len() as u32).to_le_bytes().to_vec();
    out.extend_from_slice(s.as_bytes());
    out
}
