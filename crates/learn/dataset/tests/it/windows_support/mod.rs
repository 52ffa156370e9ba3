//! Hand-made runs with known values for the window tests.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::{Path, PathBuf};

use pia_msgs::*;
use pia_recordings::{Recorder, RecorderOptions, RunMetadata};

pub const MS: u64 = 1_000_000;
/// The grid and message period: 100 ms.
pub const DT_NS: u64 = 100 * MS;
/// Mass of the object on the wrist (HumanParams default) and gravity.
pub const OBJECT_KG: f64 = 0.75;
pub const G: f64 = 9.80665;

/// A run at 10 Hz: every topic once per tick (tick `k` at `k · 100 ms`), the
/// goal once at 0.
#[derive(Debug, Clone)]
pub struct RunSpec {
    /// Ticks (odometry messages).
    pub frames: usize,
    /// Heading [rad]; the robot moves along it.
    pub yaw: f64,
    /// Forward speed [m/s] at tick k: `speed + accel · t`.
    pub speed: f64,
    /// Forward acceleration [m/s²].
    pub accel: f64,
    /// Ticks without a scan.
    pub drop_scans: Vec<usize>,
    /// Record the wrist F/T topic.
    pub wrench: bool,
    /// The volunteer in the run's metadata.
    pub volunteer: String,
    /// Added to the human force's x at every tick.
    pub force_offset: f64,
    /// A tick whose wrist reading is NaN.
    pub nan_force_at: Option<usize>,
    /// A tick whose wrist reading is finite but absurd (1e308 N).
    pub huge_force_at: Option<usize>,
    /// Record `/cmd_vel` as `std_msgs/String` (a topic of another type than pia's).
    pub odd_cmd_vel: bool,
}

impl Default for RunSpec {
    fn default() -> Self {
        RunSpec {
            frames: 36,
            yaw: 0.0,
            speed: 0.2,
            accel: 0.0,
            drop_scans: vec![],
            wrench: true,
            volunteer: "v01".into(),
            force_offset: 0.0,
            nan_force_at: None,
            huge_force_at: None,
            odd_cmd_vel: false,
        }
    }
}

/// The force the sensor reads at tick k (sensor frame = base frame), with the object's weight on z.
pub fn sensor_force(spec: &RunSpec, k: usize) -> [f64; 3] {
    [3.0 + 0.1 * k as f64 + spec.force_offset, -1.5, -OBJECT_KG * G]
}

/// Time of tick k [s].
pub fn t(k: usize) -> f64 {
    k as f64 * 0.1
}

/// Speed at tick k.
pub fn speed(spec: &RunSpec, k: usize) -> f64 {
    spec.speed + spec.accel * t(k)
}

/// Distance travelled at tick k.
pub fn travelled(spec: &RunSpec, k: usize) -> f64 {
    spec.speed * t(k) + 0.5 * spec.accel * t(k) * t(k)
}

/// Environment force in the world frame.
pub const ENV_WORLD: [f64; 2] = [1.0, 0.5];
/// The goal in the world frame.
pub const GOAL: [f64; 2] = [5.0, 0.0];

/// Range of the beam straight ahead at tick k.
pub fn ahead_range(k: usize) -> f32 {
    [1.0f32, 1.1, 1.2][k % 3]
}

/// The occupied cells of tick k's scan (cell `ix · 100 + iy`), by hand: the
/// laser is 0.202 m ahead of the base; beams at −90° (2.01 m), −45° (no
/// return), 0° (1.0 / 1.1 / 1.2 m), 45° (5 m: outside the 5 m grid), 90° (0.52 m).
/// - ahead: x = 0.202 + 1.0 = 1.202 m → ix = ⌊1.202 / 0.05 + 50⌋ = 74 (76, 78), iy = 50;
/// - left: x = 0.202 → ix = 54; y = 0.52 → iy = ⌊10.4 + 50⌋ = 60;
/// - right: ix = 54; y = −2.01 → iy = ⌊−40.2 + 50⌋ = 9.
pub fn expected_cells(k: usize) -> Vec<usize> {
    let ahead = [74, 76, 78][k % 3] * 100 + 50;
    let mut v = vec![54 * 100 + 9, 54 * 100 + 60, ahead];
    v.sort();
    v
}

fn header(t_ns: u64, frame: &str) -> Header {
    Header::new(Time::from_nanos(t_ns).unwrap(), frame)
}

pub fn meta(volunteer: &str) -> RunMetadata {
    RunMetadata {
        scenario: "handmade".into(),
        volunteer: volunteer.into(),
        condition: "test".into(),
        seed: 1,
        extra: BTreeMap::new(),
    }
}

/// The bytes of a run file following `spec` (1 s flush period: one chunk per second).
pub fn run_bytes(spec: &RunSpec) -> Vec<u8> {
    let topics = Topics::default();
    let options = RecorderOptions { chunk_size: None, ..RecorderOptions::for_topics(&topics) };
    let mut rec = Recorder::new(Cursor::new(Vec::new()), &meta(&spec.volunteer), options).unwrap();
    let goal = PoseStamped {
        header: header(0, "map"),
        pose: Pose { position: Point::new(GOAL[0], GOAL[1], 0.0), orientation: Quaternion::IDENTITY },
    };
    rec.write(&topics.goal, 0, &goal).unwrap();
    let (c, s) = (spec.yaw.cos(), spec.yaw.sin());
    for k in 0..spec.frames {
        let tn = k as u64 * DT_NS;
        let d = travelled(spec, k);
        let mut odom = Odometry { header: header(tn, "odom"), child_frame_id: "base_footprint".into(), ..Odometry::default() };
        odom.pose.pose = Pose { position: Point::new(d * c, d * s, 0.0), orientation: Quaternion::from_yaw(spec.yaw) };
        odom.twist.twist = Twist::planar(speed(spec, k), 0.0);
        if !spec.drop_scans.contains(&k) {
            let scan = LaserScan {
                header: header(tn, "base_laser_link"),
                angle_min: -std::f32::consts::FRAC_PI_2,
                angle_max: std::f32::consts::FRAC_PI_2,
                angle_increment: std::f32::consts::FRAC_PI_4,
                time_increment: 0.0,
                scan_time: 0.1,
                range_min: 0.05,
                range_max: 10.0,
                ranges: vec![2.01, f32::INFINITY, ahead_range(k), 5.0, 0.52],
                intensities: vec![],
            };
            rec.write(&topics.scan, tn, &scan).unwrap();
        }
        if spec.wrench {
            let [mut fx, fy, fz] = sensor_force(spec, k);
            if spec.nan_force_at == Some(k) {
                fx = f64::NAN;
            }
            if spec.huge_force_at == Some(k) {
                fx = 1.0e308;
            }
            let w = WrenchStamped {
                header: header(tn, "wrist_right_ft_link"),
                wrench: Wrench { force: Vector3::new(fx, fy, fz), torque: Vector3::new(0.0, 0.0, 0.0) },
            };
            rec.write(&topics.wrist_ft, tn, &w).unwrap();
        }
        rec.write(&topics.odom, tn, &odom).unwrap();
        let env = WrenchStamped {
            header: header(tn, "map"),
            wrench: Wrench { force: Vector3::new(ENV_WORLD[0], ENV_WORLD[1], 0.0), torque: Vector3::new(0.0, 0.0, 0.0) },
        };
        rec.write(&topics.env_force, tn, &env).unwrap();
        if spec.odd_cmd_vel {
            rec.write(&topics.cmd_vel, tn, &StringMsg::new("forward")).unwrap();
        } else {
            rec.write(&topics.cmd_vel, tn, &Twist::planar(0.2, 0.0)).unwrap();
        }
    }
    let (_, file) = rec.finish_into_inner().unwrap();
    file.into_inner()
}

/// Writes `spec`'s run into `dir/name`.
pub fn write_run(dir: &Path, name: &str, spec: &RunSpec) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, run_bytes(spec)).unwrap();
    path
}

/// A fresh, empty folder for one test.
pub fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("pia-dataset-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}
