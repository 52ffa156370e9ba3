#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
//! Windows from the simulated lab: short runs of three volunteers through
//! `pia_sim::run_episode`, recorded as `pia simulate` records them.

use crate::windows_support;

use std::io::Cursor;
use std::path::PathBuf;

use pia_dataset::*;
use pia_msgs::Topics;
use pia_recordings::*;
use pia_sim::{Condition, EpisodeOptions, RunCondition, RunId, Scenario, TraitRanges, cohort, run_episode};
use windows_support::temp_dir;

pub(crate) struct Recorded {
    pub(crate) path: PathBuf,
    odom: u64,
    scans: u64,
    env: u64,
}

pub(crate) fn simulate(dir: &std::path::Path) -> Vec<Recorded> {
    let scn = Scenario::load("6").unwrap();
    let cond = RunCondition::resolve(Condition::Paper, &scn);
    let mut opts = EpisodeOptions { timeout_s: Some(5.0), ..EpisodeOptions::default() };
    // Lose more LiDAR frames than the default 0.5 % so that gaps occur in a short run.
    opts.sensors.frame_drop = 0.05;
    let topics = Topics::default();
    let mut out = Vec::new();
    for (i, v) in cohort(3, 5, &TraitRanges::default()).unwrap().iter().enumerate() {
        let seed = 100 + i as u64;
        let id = RunId { volunteer: v.id.clone(), condition: cond.label(&scn), seed };
        let meta = RunMetadata {
            scenario: scn.name.clone(),
            volunteer: v.id.clone(),
            condition: id.condition.clone(),
            seed,
            ..Default::default()
        };
        let mut rec = Recorder::new(Cursor::new(Vec::new()), &meta, RecorderOptions::for_topics(&topics)).unwrap();
        let (mut odom, mut scans, mut env) = (0, 0, 0);
        run_episode(&scn, v, &cond, &id, &opts, None, &mut |t, m| {
            match &m {
                RunMessage::Odom(_) => odom += 1,
                RunMessage::Scan(_) => scans += 1,
                RunMessage::EnvForce(_) => env += 1,
                _ => {}
            }
            rec.write_run(&topics, t, &m).unwrap();
        })
        .unwrap();
        let (_, file) = rec.finish_into_inner().unwrap();
        let path = dir.join(format!("{}.mcap", v.id));
        std::fs::write(&path, file.into_inner()).unwrap();
        out.push(Recorded { path, odom, scans, env });
    }
    out
}

#[test]
fn simulated_runs_give_consistent_counted_windows() {
    let dir = temp_dir("sim");
    let runs = simulate(&dir);
    let paths: Vec<PathBuf> = runs.iter().map(|r| r.path.clone()).collect();
    let set =
        WindowSet::build_from_runs(&paths, &WindowConfig { gap_policy: GapPolicy::Drop, ..WindowConfig::default() }).unwrap();
    let counts = set.counts();
    assert_eq!(counts.runs, 3);
    let mut lost_total = 0;
    for (run, rec) in set.runs().iter().zip(&runs) {
        // One grid frame per control tick; every lost scan is one frame missing /scan.
        assert_eq!(run.frames, rec.odom, "{}", run.file);
        let lost = rec.odom - rec.scans;
        lost_total += lost;
        assert_eq!(run.frames_missing["/scan"], lost, "{}", run.file);
        // The controller publishes no environment force on a tick it falls back (no scan yet).
        assert_eq!(run.frames_missing["/pia/env_force"], rec.odom - rec.env, "{}", run.file);
        for topic in ["/wrist_right_ft", "/mobile_base_controller/odom", "/pia/goal"] {
            assert_eq!(run.frames_missing[topic], 0, "{topic} in {}", run.file);
        }
        assert_eq!(run.windows + run.dropped_for_gaps, run.frames - 29, "every candidate is kept or counted as dropped");
        assert!(!run.truncated);
    }
    assert!(lost_total > 0, "the test needs a lost scan");
    assert!(counts.dropped_for_gaps > 0);
    assert_eq!(counts.windows, (counts.windows_train + counts.windows_val + counts.windows_test));
    assert_eq!((set.splits().train.len(), set.splits().val.len(), set.splits().test.len()), (1, 1, 1));
    for w in 0..set.len() {
        for s in set.raw_past_scalars(w).unwrap() {
            assert!(s.iter().all(|v| v.is_finite()));
            assert!(s[0].hypot(s[1]) < 60.0, "human force {s:?}");
            assert!(s[4].abs() <= 1.05 && s[5].abs() <= 1.1, "velocity {s:?}");
            assert!(s[6] >= 0.0 && s[7].abs() <= std::f32::consts::PI);
        }
        // The robot sees walls or the partner somewhere in every frame.
        assert!(!set.occupied_cells(w, 19).unwrap().is_empty());
    }
    // Repair keeps the windows across single lost scans and says so.
    let cfg = WindowConfig { gap_policy: GapPolicy::Repair, ..WindowConfig::default() };
    let repaired = WindowSet::build_from_runs(&paths, &cfg).unwrap();
    let rc = repaired.counts();
    assert!(rc.windows > counts.windows && rc.repaired > 0, "{rc:?}");
    assert_eq!(rc.windows + rc.dropped_for_gaps, counts.windows + counts.dropped_for_gaps);
    let _ = std::fs::remove_dir_all(dir);
}
