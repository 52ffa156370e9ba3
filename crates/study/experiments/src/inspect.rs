//! What a run file holds (`pia inspect`) — topics, counts, rates, duration, metadata,
//! outcome — and how plausible its human is (speed, acceleration, contact with solids,
//! partner distance, the wrist force's smoothness), measured from the log alone.

use std::collections::BTreeMap;
use std::path::Path;

use pia_forcemodel::Role;
use pia_forcemodel::Vec2;
use pia_msgs::{RunMessage, Topics};
use pia_recordings::{ReadError, RunReader};
use pia_sim::{
    BaseForceSample, ForceSample, MotionSample, PartnershipSummary, PlausibilitySummary, RoleSample, RunPartnership,
    RunPlausibility, Scenario, SpeedSample,
};
use serde::Serialize;

/// One topic's line.
#[derive(Debug, Clone, Serialize)]
pub struct TopicLine {
    /// Topic name.
    pub topic: String,
    /// ROS 2 type.
    pub schema: String,
    /// Messages.
    pub count: u64,
    /// Mean rate [Hz].
    pub rate_hz: f64,
}

/// Everything `pia inspect` reports.
#[derive(Debug, Clone, Serialize)]
pub struct Inspection {
    /// The file.
    pub file: String,
    /// File size [bytes].
    pub bytes: u64,
    /// MCAP profile.
    pub profile: String,
    /// The writing library.
    pub library: String,
    /// The storage it was read from (`mcap`, `rosbag2 sqlite3`, `rosbag2 v8 (mcap, jazzy)`).
    pub storage: String,
    /// True if the file has its summary and footer.
    pub complete: bool,
    /// What was wrong, if not complete.
    pub truncation: Option<String>,
    /// Messages recovered.
    pub messages: u64,
    /// Damaged regions skipped (offset, bytes, why); `messages` counts what was read around them.
    pub skipped: Vec<pia_recordings::Skipped>,
    /// Bytes after the end magic (ignored).
    pub trailing_bytes: u64,
    /// From the first to the last message [s].
    pub duration_s: f64,
    /// Metadata records by name.
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// The run's outcome (from `pia_outcome` or the last `/pia/run_info`), if known.
    pub outcome: Option<String>,
    /// Per topic.
    pub topics: Vec<TopicLine>,
    /// The human's motion and force, if the run has `/pia/human_pose`, `/pia/robot_pose`
    /// and `/wrist_right_ft` (contact with solids needs the lab's map from `/pia/run_info`).
    pub human: Option<PlausibilitySummary>,
    /// True if contact with solids was measured (the run names its scenario's map).
    pub human_contact_measured: bool,
    /// The partnership, if the run has `/cmd_vel` (or odometry): role changes and time
    /// in each role (from `/pia/diagnostics`, when present), opposition (with the wrist
    /// force) and the commanded speed's steadiness.
    pub partnership: Option<PartnershipSummary>,
    /// Where the speed of the partnership measures came from: `cmd_vel` or `odometry`.
    pub partnership_speed_from: Option<String>,
}

/// The body radius the plausibility measures use [m] (the simulated volunteer's disc).
const BODY_RADIUS_M: f64 = 0.22;

/// The lab's map from the first `/pia/run_info`'s configuration, if it has one.
fn map_of(config_json: &str) -> Option<pia_forcemodel::Map> {
    let v: serde_json::Value = serde_json::from_str(config_json).ok()?;
    let scn: Scenario = serde_json::from_value(v.get("scenario")?.clone()).ok()?;
    scn.build_map().ok()
}

/// The bytes of a recording: the file's, or every file's in a rosbag2 folder.
fn recording_bytes(path: &Path) -> u64 {
    match std::fs::read_dir(path) {
        Ok(entries) => {
            entries.filter_map(Result::ok).filter_map(|e| e.metadata().ok()).filter(|m| m.is_file()).map(|m| m.len()).sum()
        }
        Err(_) => std::fs::metadata(path).map(|m| m.len()).unwrap_or(0),
    }
}

/// Reads a recording (a file, or a rosbag2 folder) and summarises it.
///
/// # Errors
/// [`ReadError`] for a recording that cannot be read.
///
/// Why it is long: one pass over a recording summarising every topic (counts, rates,
/// gaps, stamps out of order) and the run's record beside them.
pub fn inspect(path: &Path) -> Result<Inspection, ReadError> {
    let reader = RunReader::open(path)?;
    let bytes = recording_bytes(path);
    let topics: Vec<TopicLine> = reader
        .topics()
        .into_iter()
        .map(|t| {
            let span = (t.last_ns.saturating_sub(t.first_ns)) as f64 * 1e-9;
            let rate = if t.count > 1 && span > 0.0 { (t.count - 1) as f64 / span } else { 0.0 };
            TopicLine { topic: t.topic, schema: t.schema_name, count: t.count, rate_hz: rate }
        })
        .collect();
    let mut outcome = reader
        .metadata_records()
        .get(pia_recordings::OUTCOME_METADATA)
        .and_then(pia_recordings::RunOutcome::from_map)
        .map(|o| o.outcome);
    let mut truncation = None;
    let (mut motion, mut force) = (Vec::new(), Vec::new());
    let (mut cmd, mut odom, mut roles, mut base_force) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    // The wrist sensor's yaw on the base, from /tf_static (else aligned with the base).
    let mut ft_yaw = 0.0f64;
    let mut robot: Option<Vec2> = None;
    let mut map = None;
    for m in reader.messages(&Topics::default()) {
        match m {
            Ok(s) => {
                let t = s.log_time_ns as f64 * 1e-9;
                match &s.msg {
                    RunMessage::RunInfo(info) => {
                        if !info.outcome.is_empty() {
                            outcome.get_or_insert(info.outcome.clone());
                        }
                        if map.is_none() && !info.config_json.is_empty() {
                            map = map_of(&info.config_json);
                        }
                    }
                    RunMessage::RobotPose(p) => robot = Some(Vec2::new(p.pose.position.x, p.pose.position.y)),
                    RunMessage::HumanPose(p) => {
                        if let Some(r) = robot {
                            motion.push(MotionSample { t, human: Vec2::new(p.pose.position.x, p.pose.position.y), robot: r });
                        }
                    }
                    RunMessage::WristFt(w) => {
                        let f = Vec2::new(w.wrench.force.x, w.wrench.force.y);
                        force.push(ForceSample { t, force: f });
                        base_force
                            .push(BaseForceSample { t, force: pia_forcemodel::Pose2::new(0.0, 0.0, ft_yaw).vector_to_world(f) });
                    }
                    RunMessage::TfStatic(tf) => {
                        if let Some(tr) = tf.transforms.iter().find(|tr| tr.child_frame_id == pia_sim::frames::WRIST_FT) {
                            let q = &tr.transform.rotation;
                            let yaw = (2.0 * (q.w * q.z + q.x * q.y)).atan2(1.0 - 2.0 * (q.y * q.y + q.z * q.z));
                            if yaw.is_finite() {
                                ft_yaw = yaw;
                            }
                        }
                    }
                    RunMessage::CmdVel(tw) => cmd.push(SpeedSample { t, linear: tw.linear.x }),
                    RunMessage::Odom(o) => odom.push(SpeedSample { t, linear: o.twist.twist.linear.x }),
                    RunMessage::Diagnostics(d) => {
                        if let Some(role) = diagnostics_role(&d.data) {
                            roles.push(RoleSample { t, role });
                        }
                    }
                    _ => {}
                }
            }
            Err(ReadError::Truncated { .. }) => {}
            Err(e) => {
                truncation.get_or_insert(e.to_string());
            }
        }
    }
    let human = (motion.len() >= 3).then(|| RunPlausibility::measure(&motion, &force, map.as_ref(), BODY_RADIUS_M).summary());
    let (speeds, from) = if cmd.len() >= 2 { (cmd, "cmd_vel") } else { (odom, "odometry") };
    let partnership =
        (speeds.len() >= 2).then(|| PartnershipSummary::of(&[RunPartnership::measure(&speeds, &roles, &base_force)]));
    let partnership_speed_from = partnership.is_some().then(|| from.to_string());
    if let Err(e) = reader.check_complete() {
        truncation = Some(e.to_string());
    }
    Ok(Inspection {
        file: path.display().to_string(),
        bytes,
        profile: reader.profile().to_string(),
        library: reader.library().to_string(),
        storage: reader.storage().to_string(),
        complete: reader.is_complete(),
        truncation,
        messages: reader.message_count(),
        skipped: reader.skipped().to_vec(),
        trailing_bytes: reader.trailing_bytes(),
        duration_s: reader.duration_ns() as f64 * 1e-9,
        metadata: reader.metadata_records().clone(),
        outcome,
        topics,
        human,
        human_contact_measured: map.is_some(),
        partnership,
        partnership_speed_from,
    })
}

/// The role of a `/pia/diagnostics` message, if it names one (a message that is not
/// JSON, or names no known role, gives none).
fn diagnostics_role(data: &str) -> Option<Role> {
    Some(pia_msgs::TickDiagnostics::from_json(data).ok()?.state?.role)
}

/// The human-readable form.
pub fn render(i: &Inspection) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(s, "file      {} ({} bytes, {}, profile {:?}, {})", i.file, i.bytes, i.storage, i.profile, i.library);
    match &i.truncation {
        None => {
            let _ = writeln!(s, "status    complete");
        }
        Some(t) => {
            let _ = writeln!(s, "status    TRUNCATED: {t}");
        }
    }
    let _ = writeln!(s, "messages  {} over {:.1} s", i.messages, i.duration_s);
    for k in &i.skipped {
        let _ = writeln!(s, "skipped   {} bytes at offset {}: {}", k.bytes, k.offset, k.reason);
    }
    let _ = writeln!(s, "outcome   {}", i.outcome.as_deref().unwrap_or("(unknown)"));
    for (name, rec) in &i.metadata {
        let kv: Vec<String> = rec.iter().map(|(k, v)| format!("{k}={v}")).collect();
        let _ = writeln!(s, "metadata  {name}: {}", kv.join(", "));
    }
    let _ = writeln!(s, "\n{:<32} {:<36} {:>8} {:>8}", "topic", "type", "count", "Hz");
    for t in &i.topics {
        let _ = writeln!(s, "{:<32} {:<36} {:>8} {:>8.1}", t.topic, t.schema, t.count, t.rate_hz);
    }
    match &i.human {
        Some(h) => {
            let _ = writeln!(s, "\nthe human (from /pia/human_pose, /pia/robot_pose, /wrist_right_ft)");
            s.push_str(&h.render());
            if !i.human_contact_measured {
                let _ = writeln!(s, "(no lab map in /pia/run_info: contact with solids not measured)");
            }
        }
        None => {
            let _ = writeln!(s, "\nthe human: no /pia/human_pose with /pia/robot_pose in this run");
        }
    }
    match (&i.partnership, &i.partnership_speed_from) {
        (Some(p), Some(from)) => {
            let _ =
                writeln!(s, "\nthe partnership (speed from /{from}, roles from /pia/diagnostics, force from /wrist_right_ft)");
            s.push_str(&p.render());
        }
        _ => {
            let _ = writeln!(s, "\nthe partnership: no /cmd_vel or odometry in this run");
        }
    }
    s
}
