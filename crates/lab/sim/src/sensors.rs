//! The robot's sensors as ROS 2 messages: a 2-D LiDAR that also sees the human's
//! legs and the bar, the wrist force/torque sensor, odometry, `/tf`, and motion
//! capture poses of both agents.

use nalgebra::{Rotation3, Vector3};
use pia_forcemodel::{Map, Pose2, Vec2, ray_segment};
use pia_msgs::{
    Header, LaserScan, Odometry, Point, Pose, PoseStamped, Quaternion, TFMessage, Time, Transform, TransformStamped, Twist,
    Vector3 as RosVector3, Wrench, WrenchStamped,
};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

use crate::pair::Pair;

/// Sensor models and their noise.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SensorConfig {
    /// LiDAR beams (TIAGo-like: 666).
    pub beams: usize,
    /// LiDAR field of view [deg].
    pub fov_deg: f64,
    /// LiDAR maximum range [m].
    pub range_max_m: f64,
    /// LiDAR minimum range [m].
    pub range_min_m: f64,
    /// LiDAR mount on the base `[x, y, yaw]` (TIAGo: 0.202 m forward).
    pub laser_mount: [f64; 3],
    /// Range noise σ [m].
    pub range_noise_m: f64,
    /// Probability that a beam returns nothing.
    pub beam_dropout: f64,
    /// Probability that a whole scan is lost (not published).
    pub frame_drop: f64,
    /// Radius of each of the human's legs seen by the LiDAR [m].
    pub leg_radius_m: f64,
    /// Half the distance between the legs [m].
    pub leg_spread_m: f64,
    /// Force noise σ per axis of the published (period-averaged) reading [N].
    pub force_noise_n: f64,
    /// σ of the per-run residual bias after calibration, per axis [N].
    pub force_bias_n: f64,
    /// Orientation of the F/T sensor in the base frame, roll/pitch/yaw [deg].
    pub ft_rpy_deg: [f64; 3],
    /// σ of the motion capture's position noise per axis [m].
    pub mocap_noise_m: f64,
}

impl Default for SensorConfig {
    fn default() -> Self {
        Self {
            beams: 666,
            fov_deg: 190.0,
            range_max_m: 10.0,
            range_min_m: 0.05,
            laser_mount: pia_forcemodel::TIAGO.laser_mount,
            range_noise_m: 0.01,
            beam_dropout: 0.01,
            frame_drop: 0.005,
            leg_radius_m: 0.06,
            leg_spread_m: 0.12,
            force_noise_n: 0.15,
            force_bias_n: 0.2,
            ft_rpy_deg: [0.0, 0.0, 0.0],
            mocap_noise_m: 0.0005,
        }
    }
}

/// Frame names written in the messages.
pub mod frames {
    /// Fixed world frame (motion capture, goal).
    pub const MAP: &str = "map";
    /// Odometry frame (coincides with `map` in the simulation).
    pub const ODOM: &str = "odom";
    /// Robot base (frame C).
    pub const BASE: &str = "base_footprint";
    /// LiDAR.
    pub const LASER: &str = "base_laser_link";
    /// Wrist force/torque sensor.
    pub const WRIST_FT: &str = "wrist_right_ft_link";
}

/// A ROS time from simulated seconds (never negative in a run).
pub fn ros_time(t_s: f64) -> Time {
    Time::from_secs_f64(t_s.max(0.0)).unwrap_or_default()
}

fn ray_circle(o: &Vec2, d: &Vec2, c: &Vec2, r: f64) -> Option<f64> {
    let oc = o - c;
    let b = oc.dot(d);
    let disc = b * b - (oc.norm_squared() - r * r);
    if disc < 0.0 {
        return None;
    }
    let t = -b - disc.sqrt();
    (t > 0.0).then_some(t)
}

/// The LiDAR's scan at time `t`, or `None` if this frame is dropped.
/// `partner` is the human's body (centre and heading); with none, the human and the
/// bar are absent (the robot alone).
pub fn lidar(
    map: &Map,
    pair: &Pair,
    cfg: &SensorConfig,
    partner: Option<(Vec2, f64)>,
    t: f64,
    rng: &mut ChaCha8Rng,
) -> Option<LaserScan> {
    if rng.random::<f64>() < cfg.frame_drop {
        return None;
    }
    let [mx, my, myaw] = cfg.laser_mount;
    let sensor =
        Pose2::new(pair.pose.to_world(Vec2::new(mx, my)).x, pair.pose.to_world(Vec2::new(mx, my)).y, pair.pose.yaw + myaw);
    let fov = cfg.fov_deg.to_radians();
    let inc = fov / (cfg.beams.max(2) - 1) as f64;
    let amin = -fov / 2.0;
    let (human, heading) = partner.unwrap_or((Vec2::zeros(), 0.0));
    let side = Vec2::new(-heading.sin(), heading.cos()) * cfg.leg_spread_m;
    let legs = [human + side, human - side];
    let (wrist, hand) = (pair.wrist(), pair.hand());
    let noise = Normal::new(0.0, cfg.range_noise_m.max(1e-12)).ok();
    let o = sensor.position();
    // The map's walls, every beam at once (the same ranges as one ray cast per beam).
    let mut fan = Vec::with_capacity(cfg.beams);
    map.cast_fan(&sensor, amin, inc, cfg.beams, cfg.range_max_m, &mut fan);
    let ranges = fan
        .into_iter()
        .map(|(d, mut r)| {
            if partner.is_some() {
                for leg in &legs {
                    if let Some(t) = ray_circle(&o, &d, leg, cfg.leg_radius_m) {
                        r = r.min(t);
                    }
                }
                if let Some(t) = ray_segment(&o, &d, &wrist, &hand) {
                    r = r.min(t);
                }
            }
            if rng.random::<f64>() < cfg.beam_dropout || !r.is_finite() || r > cfg.range_max_m {
                return f32::INFINITY;
            }
            let n = noise.map_or(0.0, |n| n.sample(rng));
            (r + n).max(cfg.range_min_m) as f32
        })
        .collect();
    Some(LaserScan {
        header: Header::new(ros_time(t), frames::LASER),
        angle_min: amin as f32,
        angle_max: (amin + inc * (cfg.beams.max(1) - 1) as f64) as f32,
        angle_increment: inc as f32,
        time_increment: 0.0,
        scan_time: 0.1,
        range_min: cfg.range_min_m as f32,
        range_max: cfg.range_max_m as f32,
        ranges,
        intensities: Vec::new(),
    })
}

/// What the bar transmits to the wrist now, horizontal, base frame [N]: the human's
/// arm force at its far end less the force that accelerates the bar (its mass times
/// its midpoint's acceleration: eq. 8's robot term, and the bar's swing).
pub fn transmitted_force(pair: &Pair, human_force_world: &Vec2) -> Vec2 {
    pair.pose.vector_to_body(*human_force_world - pair.mid_accel * pair.cfg.object_mass_kg)
}

/// The wrist F/T reading published at a tick: `transmitted_base` — what the bar
/// transmitted (see [`transmitted_force`]), averaged by the sensor's driver over the
/// publishing period — plus the bar's weight, with the sensor's bias and noise, in
/// the sensor frame.
pub fn wrist_ft(
    pair: &Pair,
    transmitted_base: &Vec2,
    bias: &Vector3<f64>,
    cfg: &SensorConfig,
    t: f64,
    rng: &mut ChaCha8Rng,
) -> WrenchStamped {
    let weight = -pair.cfg.object_mass_kg * pia_forcemodel::GRAVITY;
    let in_base = Vector3::new(transmitted_base.x, transmitted_base.y, weight);
    let [r, p, y] = cfg.ft_rpy_deg.map(f64::to_radians);
    let r_base_sensor = Rotation3::from_euler_angles(r, p, y);
    let noise = Normal::new(0.0, cfg.force_noise_n.max(1e-12)).ok();
    let mut n = || noise.map_or(0.0, |n| n.sample(rng));
    let s = r_base_sensor.inverse() * in_base + bias + Vector3::new(n(), n(), n());
    WrenchStamped {
        header: Header::new(ros_time(t), frames::WRIST_FT),
        wrench: Wrench { force: RosVector3::new(s.x, s.y, s.z), torque: RosVector3::new(0.0, 0.0, 0.0) },
    }
}

/// Odometry of the base (ground truth: the simulation's odom frame is the map).
pub fn odometry(pair: &Pair, t: f64) -> Odometry {
    let mut o =
        Odometry { header: Header::new(ros_time(t), frames::ODOM), child_frame_id: frames::BASE.into(), ..Odometry::default() };
    o.pose.pose = pose_msg(&pair.pose);
    o.twist.twist = Twist::planar(pair.velocity[0], pair.velocity[1]);
    o
}

/// A planar pose as `geometry_msgs/Pose`.
pub fn pose_msg(p: &Pose2) -> Pose {
    Pose { position: Point::new(p.x, p.y, 0.0), orientation: Quaternion::from_yaw(p.yaw) }
}

/// A stamped pose in the map frame (motion capture, goal).
pub fn pose_stamped(p: &Pose2, t: f64) -> PoseStamped {
    PoseStamped { header: Header::new(ros_time(t), frames::MAP), pose: pose_msg(p) }
}

fn transform(parent: &str, child: &str, p: &Pose2, t: f64) -> TransformStamped {
    TransformStamped {
        header: Header::new(ros_time(t), parent),
        child_frame_id: child.into(),
        transform: Transform { translation: RosVector3::new(p.x, p.y, 0.0), rotation: Quaternion::from_yaw(p.yaw) },
    }
}

/// `/tf`: odom → base_footprint.
pub fn tf(pair: &Pair, t: f64) -> TFMessage {
    TFMessage { transforms: vec![transform(frames::ODOM, frames::BASE, &pair.pose, t)] }
}

/// `/tf_static`: map → odom (identity), base → laser, base → wrist sensor.
pub fn tf_static(pair: &Pair, cfg: &SensorConfig) -> TFMessage {
    let [lx, ly, lyaw] = cfg.laser_mount;
    let [wx, wy] = pair.cfg.wrist_m;
    TFMessage {
        transforms: vec![
            transform(frames::MAP, frames::ODOM, &Pose2::default(), 0.0),
            transform(frames::BASE, frames::LASER, &Pose2::new(lx, ly, lyaw), 0.0),
            transform(frames::BASE, frames::WRIST_FT, &Pose2::new(wx, wy, cfg.ft_rpy_deg[2].to_radians()), 0.0),
        ],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::pair::PairConfig;
    use rand::SeedableRng;

    fn map() -> Map {
        Map::from_toml_str("[map]\nwidth_m = 10.0\nheight_m = 10.0\nwall_thickness_m = 0.0\n").unwrap()
    }

    #[test]
    fn lidar_sees_walls_legs_and_bar() {
        let m = map();
        let pair = Pair::new(PairConfig::default(), Pose2::new(5.0, 5.0, 0.0), &m);
        let cfg = SensorConfig { range_noise_m: 0.0, beam_dropout: 0.0, frame_drop: 0.0, ..SensorConfig::default() };
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let s = lidar(&m, &pair, &cfg, Some((pair.slot_at(pair.beta), 0.0)), 1.0, &mut rng).unwrap();
        assert_eq!(s.ranges.len(), 666);
        assert_eq!(s.header.frame_id, "base_laser_link");
        // straight ahead: the wall at x = 10 from the laser at x = 5.202
        let mid = s.ranges[333];
        assert!((f64::from(mid) - (10.0 - 5.202)).abs() < 0.02, "{mid}");
        // towards the human (right, −y): something much closer than the wall at 5 m
        let min_right = s.ranges[..200].iter().copied().fold(f32::INFINITY, f32::min);
        assert!(min_right < 1.6, "legs or bar seen at {min_right}");
    }

    #[test]
    fn wrench_reads_human_force_in_sensor_frame_with_weight() {
        let m = map();
        let pair = Pair::new(PairConfig::default(), Pose2::new(5.0, 5.0, std::f64::consts::FRAC_PI_2), &m);
        let cfg = SensorConfig { force_noise_n: 0.0, ..SensorConfig::default() };
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        // a human pushing along world +y = the robot's forward when it faces +y
        let f = transmitted_force(&pair, &Vec2::new(0.0, 5.0));
        let w = wrist_ft(&pair, &f, &Vector3::zeros(), &cfg, 0.0, &mut rng);
        assert!((w.wrench.force.x - 5.0).abs() < 1e-9 && w.wrench.force.y.abs() < 1e-9);
        assert!((w.wrench.force.z + 0.75 * pia_forcemodel::GRAVITY).abs() < 1e-9);
    }

    #[test]
    fn frame_drops_happen_at_their_rate() {
        let m = map();
        let pair = Pair::new(PairConfig::default(), Pose2::new(5.0, 5.0, 0.0), &m);
        let cfg = SensorConfig { frame_drop: 0.5, beams: 10, ..SensorConfig::default() };
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let dropped =
            (0..1000).filter(|_| lidar(&m, &pair, &cfg, Some((pair.slot_at(pair.beta), 0.0)), 0.0, &mut rng).is_none()).count();
        assert!((400..600).contains(&dropped), "{dropped}");
    }
}
