//! The environment force of a recording that has none (a lab's bag without
//! `/pia/env_force`): F_E,C^norm recomputed from its scan and odometry by the force
//! model's own [`Controller`] — its perception (the partner excluded, by the
//! recorded human pose when there is one, else by the configured partner zone),
//! its planner on the scenario's map when one is given, and eq. 3–7 — the code the
//! controller runs on the robot, stepped at every odometry message.
//!
//! The wrist's force is replayed too: the controller's route yield (a lasting push
//! near a decision point chooses the route) moves the planner's waypoint, and so the
//! goal's attraction. No buttons are replayed (a bag does not say which intentions
//! were in force), so a recording made with virtual obstacles in force differs there.

use nalgebra::Vector3;
use pia_forcemodel::{Command, Controller, HumanInput, Inputs, Map, ObstacleInput, Params, Pose2, Scan, Vec2};
use pia_msgs::LaserScan;

use pia_window::OdomSample;
use pia_window::WindowConfig;

/// A scan older than this at a control step is not used (the control node's sensor timeout) [s].
const SCAN_TIMEOUT_S: f64 = 0.5;

/// What the replay reads, in log time order per series.
pub(crate) struct Recorded<'a> {
    pub(crate) odom: &'a [OdomSample],
    pub(crate) scans: &'a [(u64, LaserScan)],
    pub(crate) goal: &'a [(u64, Vec2)],
    pub(crate) human: &'a [(u64, Vec2)],
    /// The wrist's force/torque reading, sensor frame.
    pub(crate) wrench: &'a [(u64, Vector3<f64>)],
}

/// `(log time, F_E,C^norm in the world frame)` at every odometry message that has a
/// scan no older than the control node's timeout and a goal.
pub(crate) fn env_force(rec: &Recorded<'_>, cfg: &WindowConfig, map: Option<&Map>) -> Vec<(u64, Vec2)> {
    let params = Params { human: cfg.human.clone(), ..Params::default() };
    let mut controller = Controller::new(params, map.cloned());
    let [mx, my, myaw] = cfg.laser_mount;
    let mount = Pose2::new(mx, my, myaw);
    let dt = 1.0 / controller.params().controller.rate_hz;
    let (mut is, mut ig, mut ih, mut iw) = (0usize, 0usize, 0usize, 0usize);
    let mut out = Vec::with_capacity(rec.odom.len());
    for o in rec.odom {
        // Everything logged at or before this odometry message.
        while is < rec.scans.len() && rec.scans[is].0 <= o.t {
            is += 1;
        }
        while ig < rec.goal.len() && rec.goal[ig].0 <= o.t {
            ig += 1;
        }
        while ih < rec.human.len() && rec.human[ih].0 <= o.t {
            ih += 1;
        }
        while iw < rec.wrench.len() && rec.wrench[iw].0 <= o.t {
            iw += 1;
        }
        let (Some((ts, scan)), Some((_, goal))) =
            (is.checked_sub(1).map(|i| &rec.scans[i]), ig.checked_sub(1).map(|i| &rec.goal[i]))
        else {
            continue;
        };
        if (o.t - ts) as f64 * 1e-9 > SCAN_TIMEOUT_S {
            continue;
        }
        let human_position =
            ih.checked_sub(1).map(|i| rec.human[i]).filter(|(th, _)| (o.t - th) as f64 * 1e-9 <= SCAN_TIMEOUT_S).map(|h| h.1);
        let inputs = Inputs {
            time_s: o.t as f64 * 1e-9,
            pose: o.pose,
            velocity: Command { linear: o.linear, angular: o.angular },
            goal: *goal,
            obstacles: ObstacleInput::Scans(vec![Scan {
                angle_min: f64::from(scan.angle_min),
                angle_increment: f64::from(scan.angle_increment),
                range_min: f64::from(scan.range_min),
                range_max: f64::from(scan.range_max),
                ranges: scan.ranges.clone(),
                mount,
            }]),
            human: iw
                .checked_sub(1)
                .map(|i| rec.wrench[i])
                .filter(|(tw, _)| (o.t - tw) as f64 * 1e-9 <= SCAN_TIMEOUT_S)
                .map_or(HumanInput::None, |(_, w)| HumanInput::Wrench(w)),
            human_position,
            buttons: Vec::new(),
            plan_hint: None,
        };
        let (_, diag) = controller.step(&inputs, dt);
        if diag.stop.is_none() {
            out.push((o.t, diag.env_force_norm));
        }
    }
    out
}
