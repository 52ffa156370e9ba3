//! One frame of the 10 Hz grid from live or recorded messages: its scalars
//! ([`frame_scalars`]) and its bit-packed occupancy map ([`rasterise`]). The
//! training windows, the evaluation and the predictor service call the same
//! functions, so a frame means the same thing in all three.

use crate::{Feature, N_SCALARS};
use nalgebra::Vector3;
use pia_forcemodel::{Pose2, Vec2, WrenchReading, eq10_human_force_at_c};
use pia_msgs::LaserScan;

use crate::config::WindowConfig;

/// One odometry reading, as the frame transform takes it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OdomSample {
    /// Its time [ns].
    pub t: u64,
    /// The robot's pose in the odometry (world) frame.
    pub pose: Pose2,
    /// Linear velocity [m/s].
    pub linear: f64,
    /// Angular velocity [rad/s].
    pub angular: f64,
}

/// The [`N_SCALARS`] raw scalars of one frame, exactly as the training windows
/// compute them (the predictor service uses the same function on live messages):
/// the human force at C by eq. 10 from the wrist force and the robot's
/// acceleration (a backward difference to `prev`, and the centripetal term v·ω),
/// the environment force and the goal in the robot's frame, and the velocity.
///
/// # Errors
/// The name of the first non-finite scalar.
pub fn frame_scalars(
    odom: &OdomSample,
    prev: Option<&OdomSample>,
    wrist_force: Vector3<f64>,
    env_world: Vec2,
    goal_world: Vec2,
    cfg: &WindowConfig,
) -> Result<[f32; N_SCALARS], &'static str> {
    let o = odom;
    let a_lin = match prev {
        Some(p) if o.t > p.t => (o.linear - p.linear) / ((o.t - p.t) as f64 * 1e-9),
        _ => 0.0,
    };
    let accel = Vec2::new(a_lin, o.linear * o.angular);
    let human = eq10_human_force_at_c(&WrenchReading { force_sensor: wrist_force, robot_accel: accel }, &cfg.human);
    let sfm = o.pose.vector_to_body(env_world);
    let to_goal = o.pose.vector_to_body(goal_world - o.pose.position());
    let dist = to_goal.norm();
    let angle = if dist > 0.0 { to_goal.y.atan2(to_goal.x) } else { 0.0 };
    // Exhaustive over the contract's features: a new one must be given a value here.
    let values = Feature::ALL.map(|f| match f {
        Feature::HumanForceX => human.x,
        Feature::HumanForceY => human.y,
        Feature::EnvForceX => sfm.x,
        Feature::EnvForceY => sfm.y,
        Feature::VelocityLinear => o.linear,
        Feature::VelocityAngular => o.angular,
        Feature::GoalDistance => dist,
        Feature::GoalAngle => angle,
        Feature::PoseX => o.pose.x,
        Feature::PoseY => o.pose.y,
        Feature::PoseCosYaw => o.pose.yaw.cos(),
        Feature::PoseSinYaw => o.pose.yaw.sin(),
    });
    if let Some(f) = Feature::ALL.into_iter().find(|f| !values[f.index()].is_finite()) {
        return Err(f.name());
    }
    Ok(values.map(|v| v as f32))
}

/// Unpacks a bit-packed grid (as [`rasterise`] writes it) into 0.0 / 1.0 cells, the
/// model's input order.
pub fn unpack_grid(packed: &[u8], out: &mut [f32]) {
    for (chunk, &byte) in out.chunks_mut(8).zip(packed) {
        for (bit, o) in chunk.iter_mut().enumerate() {
            *o = f32::from((byte >> bit) & 1);
        }
    }
}

/// The occupied cells of a bit-packed grid (as [`rasterise`] writes it: cell `i` is bit
/// `i % 8` of byte `i / 8`), ascending, appended to `out`: straight from the packed
/// bits, a byte at a time (most of a grid's bytes are empty), never through dense
/// cells. Cells at or past `cells` (a last byte's padding) are not listed. Training,
/// evaluation and serving all read a frame's grid through this one function.
pub fn occupied_cells(packed: &[u8], cells: usize, out: &mut Vec<usize>) {
    for (i, &byte) in packed.iter().enumerate() {
        let mut b = byte;
        while b != 0 {
            let cell = i * 8 + b.trailing_zeros() as usize;
            if cell >= cells {
                return;
            }
            out.push(cell);
            b &= b - 1;
        }
    }
}

/// Sets the cell of each valid beam of `scan`, in the base frame through the
/// laser mount, in `bits` (`map_cells²` bits, cell `ix · map_cells + iy`).
///
/// # Errors
/// The name of a non-finite angle field.
pub fn rasterise(scan: &LaserScan, cfg: &WindowConfig, bits: &mut [u8]) -> Result<(), &'static str> {
    let (amin, inc) = (f64::from(scan.angle_min), f64::from(scan.angle_increment));
    if !amin.is_finite() {
        return Err("scan.angle_min");
    }
    if !inc.is_finite() {
        return Err("scan.angle_increment");
    }
    let (rmin, rmax) = (f64::from(scan.range_min), f64::from(scan.range_max));
    BEAMS.with_borrow_mut(|beams| {
        // The beams' directions, the same numbers as computed beam by beam, kept per
        // thread for the scan geometry last seen (a robot's scans all share one).
        let key = (scan.angle_min.to_bits(), scan.angle_increment.to_bits(), scan.ranges.len());
        if beams.0 != key {
            beams.0 = key;
            beams.1 = (0..scan.ranges.len()).map(|i| (amin + inc * i as f64).sin_cos()).collect();
        }
        mark_beams(scan, &beams.1, cfg, bits, (rmin, rmax));
    });
    Ok(())
}

/// A scan geometry `(angle_min bits, angle_increment bits, beams)` and each beam's `(sin, cos)`.
type BeamDirections = ((u32, u32, usize), Vec<(f64, f64)>);

thread_local! {
    static BEAMS: std::cell::RefCell<BeamDirections> = const { std::cell::RefCell::new(((0, 0, 0), Vec::new())) };
}

/// [`rasterise`]'s loop over the beams, with their directions `(sin, cos)` given.
fn mark_beams(scan: &LaserScan, dirs: &[(f64, f64)], cfg: &WindowConfig, bits: &mut [u8], (rmin, rmax): (f64, f64)) {
    let [mx, my, myaw] = cfg.laser_mount;
    let (c, s) = (myaw.cos(), myaw.sin());
    let cells = cfg.map_cells as f64;
    let half = cells / 2.0;
    let res = cfg.map_resolution_m;
    for (&r, &(sin_a, cos_a)) in scan.ranges.iter().zip(dirs) {
        let r = f64::from(r);
        // ROS: a range outside [range_min, range_max] (or NaN / inf) is no return.
        if !(r.is_finite() && r >= rmin && r <= rmax) {
            continue;
        }
        let (lx, ly) = (r * cos_a, r * sin_a);
        let (bx, by) = (mx + c * lx - s * ly, my + s * lx + c * ly);
        let (fx, fy) = ((bx / res + half).floor(), (by / res + half).floor());
        if fx >= 0.0 && fx < cells && fy >= 0.0 && fy < cells {
            let idx = fx as usize * cfg.map_cells + fy as usize;
            if let Some(b) = bits.get_mut(idx / 8) {
                *b |= 1 << (idx % 8);
            }
        }
    }
}
