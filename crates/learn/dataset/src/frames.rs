//! One run's frames on the 10 Hz grid: occupancy map and scalars per grid time.

use std::collections::BTreeMap;

use nalgebra::Vector3;
use pia_forcemodel::{Limits, Pose2, Vec2};
use pia_msgs::LaserScan;

use pia_recordings::RunMessage;

/// A header stamp further than this from its message's log time is counted as off [ns]
/// (a clock a day off, a stamp from another epoch); the log time orders the frames.
pub const STAMP_SKEW_NS: u64 = 60_000_000_000;
use crate::window_error::WindowError;
use pia_recordings::{ReadError, RunReader};
use pia_window::{
    GapPolicy, InputGroup, N_SCALARS, OdomSample, WindowConfig, frame_scalars, match_grid, partner_inputs, plan_inputs,
    rasterise, repair_gaps,
};

/// A run's frames: one per grid time from the first odometry message to the last.
#[derive(Debug, Default)]
pub(crate) struct RunFrames {
    /// Grid frames.
    pub n: usize,
    /// `n × map_bytes` bit-packed maps (zero for incomplete frames).
    pub maps: Vec<u8>,
    /// Raw scalars per frame (zero for incomplete frames).
    pub scalars: Vec<[f32; N_SCALARS]>,
    /// `n × width` raw optional inputs ([`WindowConfig::inputs`]; zero for incomplete frames).
    pub inputs: Vec<f32>,
    /// Every topic present (possibly by repair).
    pub complete: Vec<bool>,
    /// Some topic held over from an earlier frame.
    pub repaired: Vec<bool>,
    /// Frames at which each topic had no message (before repair), by topic name.
    pub missing: BTreeMap<String, u64>,
    /// The file was cut short (the messages of its complete chunks were used).
    pub truncated: bool,
    /// Messages that did not decode (skipped).
    pub undecodable: u64,
    /// Messages with a finite value beyond [`pia_forcemodel::LIMITS`] (skipped).
    pub implausible: u64,
    /// Messages whose header stamp is more than [`STAMP_SKEW_NS`] from their log time
    /// (counted; the log time is used).
    pub stamps_off: u64,
    /// The run had no goal topic; the goal given from outside (a log sheet) was used.
    pub goal_from_sheet: bool,
    /// The run had no environment-force topic: it was recomputed ([`crate::recompute`]).
    pub env_recomputed: bool,
    /// The run has the human's pose (motion capture).
    pub human_tracked: bool,
}

/// The messages a window needs, by topic.
#[derive(Default)]
struct Series {
    odom: Vec<OdomSample>,
    scans: Vec<(u64, LaserScan)>,
    wrench: Vec<(u64, Vector3<f64>)>,
    env: Vec<(u64, Vec2)>,
    goal: Vec<(u64, Vec2)>,
    human: Vec<(u64, Vec2)>,
    /// The controller's plan per diagnostics message: waypoint and path (map frame).
    plan: Vec<(u64, Vec2, Vec<Vec2>)>,
}

/// The most grid frames of one run (about 28 h at 10 Hz; 1.25 GB of maps while it is read).
const MAX_RUN_FRAMES: u64 = 1_000_000;

const ODOM: usize = 0;
const SCAN: usize = 1;
const WRENCH: usize = 2;
const ENV: usize = 3;
const GOAL: usize = 4;

fn finite2(v: &Vec2) -> bool {
    v.x.is_finite() && v.y.is_finite()
}

/// Reads a run's frames.
///
/// Messages are taken by their MCAP log time. Required topics: odometry,
/// scan, wrist F/T, environment force and goal; a run without any message on
/// one is [`WindowError::MissingTopic`]. A truncated file gives the frames
/// of what was recovered (`truncated`); a message that does not decode is
/// skipped and counted.
///
/// `goal` is used when the run has no message on the goal topic (a log sheet's
/// `goal_x`, `goal_y`); the run's own goal topic wins when it has one.
///
/// Why it is long: one pass over the run's messages in log order: each of the five
/// topics is decoded, stamp-checked and counted beside the others into one `RunFrames`,
/// so that every refusal and gap lands in the same counts.
pub(crate) fn extract(
    reader: &RunReader,
    run: &str,
    cfg: &WindowConfig,
    goal: Option<[f64; 2]>,
    map: Option<&pia_forcemodel::Map>,
) -> Result<RunFrames, WindowError> {
    let topics = &cfg.topics;
    // Decode only the topics the windows need (the diagnostics only for the plan's
    // inputs): the others stay undecoded, so a robot's other types (a TwistStamped
    // cmd_vel, ...) cannot fail a build.
    let mut wanted = topics.clone();
    let plan_wanted = cfg.inputs.contains(&InputGroup::Plan);
    for (i, t) in [
        &mut wanted.cmd_vel,
        &mut wanted.tf,
        &mut wanted.tf_static,
        &mut wanted.buttons,
        &mut wanted.prediction,
        &mut wanted.robot_pose,
        &mut wanted.run_info,
    ]
    .into_iter()
    .chain((!plan_wanted).then_some(&mut wanted.diagnostics))
    .enumerate()
    {
        *t = format!("\u{0}pia-dataset-unused-{i}");
    }
    let mut series = Series::default();
    let mut frames = RunFrames::default();
    let non_finite = |t: u64, field: &str| WindowError::NonFinite {
        run: run.to_owned(),
        at: format!("log time {:.3} s", t as f64 * 1e-9),
        field: field.to_owned(),
    };
    let limits = pia_forcemodel::LIMITS;
    for item in reader.messages(&wanted) {
        if let Ok(m) = &item
            && let Some(stamp) = m.msg.stamp()
            && (stamp.to_nanos() as i128 - i128::from(m.log_time_ns)).unsigned_abs() > u128::from(STAMP_SKEW_NS)
        {
            frames.stamps_off += 1;
        }
        let m = match item {
            Ok(m) => m,
            Err(ReadError::Truncated { .. }) => {
                frames.truncated = true;
                continue;
            }
            Err(ReadError::BadCdr { .. }) => {
                frames.undecodable += 1;
                continue;
            }
            Err(source) => return Err(WindowError::Read { path: run.into(), source }),
        };
        let t = m.log_time_ns;
        match m.msg {
            RunMessage::Odom(o) => {
                let p = &o.pose.pose;
                let pose = Pose2::new(p.position.x, p.position.y, p.orientation.yaw());
                let (linear, angular) = (o.twist.twist.linear.x, o.twist.twist.angular.z);
                if ![pose.x, pose.y, pose.yaw, linear, angular].iter().all(|v| v.is_finite()) {
                    return Err(non_finite(t, &format!("odometry on {}", topics.odom)));
                }
                if !limits.coordinates(&[pose.x, pose.y])
                    || linear.abs() > limits.linear_mps
                    || angular.abs() > limits.angular_rps
                {
                    frames.implausible += 1;
                    continue;
                }
                series.odom.push(OdomSample { t, pose, linear, angular });
            }
            RunMessage::Scan(s) => {
                if s.ranges.len() > limits.beams || !Limits::within(f64::from(s.range_max), limits.range_m) {
                    frames.implausible += 1;
                    continue;
                }
                series.scans.push((t, s));
            }
            RunMessage::WristFt(w) => {
                let f = &w.wrench.force;
                let v = Vector3::new(f.x, f.y, f.z);
                if !v.iter().all(|x| x.is_finite()) {
                    return Err(non_finite(t, &format!("force on {}", topics.wrist_ft)));
                }
                if !limits.forces(&[v.x, v.y, v.z]) {
                    frames.implausible += 1;
                    continue;
                }
                series.wrench.push((t, v));
            }
            RunMessage::EnvForce(w) => {
                let v = Vec2::new(w.wrench.force.x, w.wrench.force.y);
                if !finite2(&v) {
                    return Err(non_finite(t, &format!("force on {}", topics.env_force)));
                }
                if !limits.forces(&[v.x, v.y]) {
                    frames.implausible += 1;
                    continue;
                }
                series.env.push((t, v));
            }
            RunMessage::HumanPose(p) => {
                // Optional (a tracker loses people): a position that is not one is
                // counted and left out, and its frames are gaps like any lost message's.
                let v = Vec2::new(p.pose.position.x, p.pose.position.y);
                if limits.coordinates(&[v.x, v.y]) {
                    series.human.push((t, v));
                } else {
                    frames.implausible += 1;
                }
            }
            RunMessage::Goal(g) => {
                let v = Vec2::new(g.pose.position.x, g.pose.position.y);
                if !finite2(&v) {
                    return Err(non_finite(t, &format!("position on {}", topics.goal)));
                }
                if !limits.coordinates(&[v.x, v.y]) {
                    frames.implausible += 1;
                    continue;
                }
                series.goal.push((t, v));
            }
            RunMessage::Diagnostics(d) => match pia_msgs::TickDiagnostics::from_json(&d.data) {
                Err(_) => frames.undecodable += 1,
                // A tick the controller stopped before it planned has no plan: a gap.
                Ok(d) => {
                    if let Some(state) = d.state
                        && let Some([x, y]) = state.waypoint
                    {
                        let path: Vec<Vec2> = state.path.iter().map(|p| Vec2::new(p[0], p[1])).collect();
                        let all: Vec<f64> = path.iter().flat_map(|p| [p.x, p.y]).chain([x, y]).collect();
                        if limits.coordinates(&all) {
                            series.plan.push((t, Vec2::new(x, y), path));
                        } else {
                            frames.implausible += 1;
                        }
                    }
                }
            },
            _ => {}
        }
    }
    if series.goal.is_empty()
        && let Some([x, y]) = goal
    {
        // A fixed goal, latched from the start of the run.
        series.goal.push((0, Vec2::new(x, y)));
        frames.goal_from_sheet = true;
    }
    if series.env.is_empty() && cfg.recompute_env_force && !series.odom.is_empty() && !series.scans.is_empty() {
        let rec = crate::recompute::Recorded {
            odom: &series.odom,
            scans: &series.scans,
            goal: &series.goal,
            human: &series.human,
            wrench: &series.wrench,
        };
        series.env = crate::recompute::env_force(&rec, cfg, map);
        frames.env_recomputed = !series.env.is_empty();
    }
    frames.human_tracked = !series.human.is_empty();
    let required = [
        (&topics.odom, series.odom.is_empty()),
        (&topics.scan, series.scans.is_empty()),
        (&topics.wrist_ft, series.wrench.is_empty()),
        (&topics.env_force, series.env.is_empty()),
        (&topics.goal, series.goal.is_empty()),
    ];
    let inputs_required = cfg.inputs.iter().map(|g| match g {
        InputGroup::Partner => (&topics.human_pose, series.human.is_empty()),
        InputGroup::Plan => (&topics.diagnostics, series.plan.is_empty()),
    });
    if let Some((topic, _)) = required.into_iter().chain(inputs_required).find(|(_, empty)| *empty) {
        return Err(WindowError::MissingTopic { topic: topic.clone(), run: run.to_owned() });
    }
    let (dt, skew) = (cfg.dt_ns(), cfg.skew_ns());
    let (t0, t_end) = match (series.odom.first(), series.odom.last()) {
        (Some(a), Some(b)) => (a.t, b.t),
        _ => return Err(WindowError::MissingTopic { topic: topics.odom.clone(), run: run.to_owned() }),
    };
    let n64 = (t_end - t0).saturating_add(skew) / dt + 1;
    if n64 > MAX_RUN_FRAMES {
        return Err(WindowError::TooManyFrames { run: run.to_owned(), frames: n64, max: MAX_RUN_FRAMES });
    }
    let n = n64 as usize;
    let times = [
        series.odom.iter().map(|o| o.t).collect::<Vec<_>>(),
        series.scans.iter().map(|s| s.0).collect(),
        series.wrench.iter().map(|s| s.0).collect(),
        series.env.iter().map(|s| s.0).collect(),
        series.goal.iter().map(|s| s.0).collect(),
    ];
    let names = [&topics.odom, &topics.scan, &topics.wrist_ft, &topics.env_force, &topics.goal];
    let mut matches: Vec<Vec<Option<usize>>> =
        times.iter().enumerate().map(|(i, ts)| match_grid(ts, t0, dt, n, skew, i == GOAL)).collect();
    let mut names: Vec<&String> = names.to_vec();
    // The optional inputs' topics, matched and repaired as the others (after them).
    for g in &cfg.inputs {
        let (topic, ts): (&String, Vec<u64>) = match g {
            InputGroup::Partner => (&topics.human_pose, series.human.iter().map(|h| h.0).collect()),
            InputGroup::Plan => (&topics.diagnostics, series.plan.iter().map(|p| p.0).collect()),
        };
        matches.push(match_grid(&ts, t0, dt, n, skew, false));
        names.push(topic);
    }
    frames.repaired = vec![false; n];
    for (i, m) in matches.iter_mut().enumerate() {
        let missing = m.iter().filter(|x| x.is_none()).count() as u64;
        *frames.missing.entry(names[i].clone()).or_default() += missing;
        if cfg.gap_policy == GapPolicy::Repair {
            for (k, filled) in repair_gaps(m, cfg.max_repair_frames).into_iter().enumerate() {
                frames.repaired[k] |= filled;
            }
        }
    }
    let map_bytes = cfg.map_bytes();
    frames.n = n;
    frames.maps = vec![0u8; n * map_bytes];
    frames.scalars = vec![[0f32; N_SCALARS]; n];
    let width = cfg.input_width();
    frames.inputs = vec![0f32; n * width];
    frames.complete = vec![false; n];
    let per_frame: Vec<[Option<usize>; 5]> = (0..n).map(|k| std::array::from_fn(|i| matches[i][k])).collect();
    for (k, m) in per_frame.iter().enumerate() {
        let (Some(io), Some(is), Some(iw), Some(ie), Some(ig)) = (m[ODOM], m[SCAN], m[WRENCH], m[ENV], m[GOAL]) else {
            continue;
        };
        let g = t0 + k as u64 * dt;
        let at = || format!("t = {:.3} s (grid frame {k}, log time {:.3} s)", (g - t0) as f64 * 1e-9, g as f64 * 1e-9);
        let bad = |field: &str| WindowError::NonFinite { run: run.to_owned(), at: at(), field: field.to_owned() };
        let o = series.odom[io];
        let prev = io.checked_sub(1).map(|i| &series.odom[i]);
        // The optional inputs, each group's in turn (a frame missing one is incomplete).
        let mut extra = Vec::with_capacity(width);
        for (g, m) in cfg.inputs.iter().zip(&matches[GOAL + 1..]) {
            let Some(i) = m[k] else { break };
            match g {
                InputGroup::Partner => extra.extend(partner_inputs(&o.pose, series.human[i].1).map_err(bad)?),
                InputGroup::Plan => {
                    let (_, waypoint, path) = &series.plan[i];
                    extra.extend(plan_inputs(&o.pose, *waypoint, path).map_err(bad)?);
                }
            }
        }
        if extra.len() < width {
            continue;
        }
        frames.inputs[k * width..(k + 1) * width].copy_from_slice(&extra);
        let values = frame_scalars(&o, prev, series.wrench[iw].1, series.env[ie].1, series.goal[ig].1, cfg).map_err(bad)?;
        frames.scalars[k] = values;
        let bits = &mut frames.maps[k * map_bytes..(k + 1) * map_bytes];
        rasterise(&series.scans[is].1, cfg, bits).map_err(bad)?;
        frames.complete[k] = true;
    }
    Ok(frames)
}
