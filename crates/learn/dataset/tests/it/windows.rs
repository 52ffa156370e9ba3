#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
//! Training windows from hand-made runs whose every value is known: frames,
//! maps, eq. 10, frames of reference, targets, gaps, splits, normalisation,
//! the files on disk and their memory.

use crate::windows_support;

use std::path::Path;

use pia_dataset::*;
use windows_support::*;

/// All windows in training (a single volunteer cannot fill three splits).
fn one_split() -> WindowConfig {
    WindowConfig { train_fraction: 1.0, val_fraction: 0.0, test_fraction: 0.0, ..WindowConfig::default() }
}

fn build(dir: &Path, spec: &RunSpec, cfg: &WindowConfig) -> WindowSet {
    let path = write_run(dir, "run.mcap", spec);
    WindowSet::build_from_runs(&[path], cfg).unwrap()
}

/// The grid frame a window starts at, recovered from its first force (3 + 0.1 k).
fn start_of(set: &WindowSet, w: usize) -> usize {
    ((set.raw_past_force(w).unwrap()[0][0] - 3.0) / 0.1).round() as usize
}

#[test]
fn handmade_run_gives_exact_frames_maps_forces_and_targets() {
    let dir = temp_dir("exact");
    let spec = RunSpec::default(); // 3.5 s at 10 Hz: 36 frames
    let set = build(&dir, &spec, &one_split());
    assert_eq!(set.len(), 36 - 30 + 1);
    assert_eq!(set.frame_count(), 6 + 20, "past frames stored once");
    let c = set.counts();
    assert_eq!((c.frames, c.windows, c.dropped_for_gaps, c.repaired), (36, 7, 0, 0));
    assert!(c.frames_missing.values().all(|n| *n == 0), "{:?}", c.frames_missing);
    for w in 0..set.len() {
        let scalars = set.raw_past_scalars(w).unwrap();
        for (k, s) in scalars.iter().enumerate() {
            let g = w + k;
            assert_eq!(set.occupied_cells(w, k).unwrap(), expected_cells(g), "window {w} frame {k}");
            // Eq. 10 with no acceleration: the sensor's force, its weight (0.75 kg) discounted.
            let [fx, fy, _] = sensor_force(&spec, g);
            assert_eq!([s[0], s[1]], [fx as f32, fy as f32]);
            // Heading 0: the environment force as it is in the world.
            assert_eq!([s[2], s[3]], [1.0, 0.5]);
            assert_eq!([s[4], s[5]], [0.2, 0.0]);
            // The goal (5, 0) straight ahead of the robot at x = 0.02 k.
            assert_eq!([s[6], s[7]], [(GOAL[0] - travelled(&spec, g)) as f32, 0.0]);
        }
        let targets = set.future_force(w).unwrap();
        assert_eq!(targets.len(), 10);
        for (i, f) in targets.iter().enumerate() {
            let [fx, fy, _] = sensor_force(&spec, w + 20 + i);
            assert_eq!(*f, [fx as f32, fy as f32], "window {w} target {i}");
        }
        assert_eq!(set.future_velocity(w).unwrap(), vec![[0.2f32, 0.0]; 10]);
        assert_eq!(set.raw_past_force(w).unwrap().len(), 20);
        assert_eq!(set.raw_past_velocity(w).unwrap(), vec![[0.2f32, 0.0]; 20]);
    }
    assert!(matches!(set.occupied_cells(0, 20), Err(WindowError::FrameIndex { frame: 20, past: 20 })));
    assert!(matches!(set.future_force(7), Err(WindowError::WindowIndex { index: 7, len: 7 })));
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn heading_90_degrees_rotates_sfm_and_goal_into_the_base_frame() {
    let dir = temp_dir("yaw90");
    let spec = RunSpec { yaw: std::f64::consts::FRAC_PI_2, ..RunSpec::default() };
    let set = build(&dir, &spec, &one_split());
    assert_eq!(set.len(), 7);
    let close = |a: f32, b: f64| (f64::from(a) - b).abs() < 1e-5;
    for w in 0..set.len() {
        for (k, s) in set.raw_past_scalars(w).unwrap().iter().enumerate() {
            let g = w + k;
            // World (1, 0.5) seen from a robot facing +y: (0.5, −1).
            assert!(close(s[2], 0.5) && close(s[3], -1.0), "{s:?}");
            // The map and the wrist are in the robot's frame: unchanged by the heading.
            assert_eq!(set.occupied_cells(w, k).unwrap(), expected_cells(g));
            assert_eq!(s[0], sensor_force(&spec, g)[0] as f32);
            // Goal (5, 0) from (0, y) facing +y: relative (5, −y) → body (−y, −5).
            let y = travelled(&spec, g);
            assert!(close(s[6], (25.0 + y * y).sqrt()), "{s:?}");
            assert!(close(s[7], (-5.0f64).atan2(-y)), "{s:?}");
        }
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn eq10_adds_back_the_force_the_robot_spends_accelerating_the_object() {
    let dir = temp_dir("accel");
    let spec = RunSpec { speed: 0.1, accel: 0.5, ..RunSpec::default() };
    let set = build(&dir, &spec, &one_split());
    let scalars = set.raw_past_scalars(0).unwrap();
    // The first odometry message has no predecessor: no acceleration.
    assert_eq!(scalars[0][0], sensor_force(&spec, 0)[0] as f32);
    for (k, s) in scalars.iter().enumerate().skip(1) {
        let want = sensor_force(&spec, k)[0] + OBJECT_KG * 0.5;
        assert!((f64::from(s[0]) - want).abs() < 1e-4, "frame {k}: {} vs {want}", s[0]);
        assert!((f64::from(s[4]) - speed(&spec, k)).abs() < 1e-6);
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_dropped_scan_drops_exactly_the_windows_that_contain_it() {
    let dir = temp_dir("drop");
    let (n, lost) = (70, 35);
    let spec = RunSpec { frames: n, drop_scans: vec![lost], ..RunSpec::default() };
    let set = build(&dir, &spec, &WindowConfig { gap_policy: GapPolicy::Drop, ..one_split() });
    let candidates = n - 30 + 1;
    let containing = (0..candidates).filter(|s| (*s..*s + 30).contains(&lost)).count();
    assert_eq!(containing, 30);
    let c = set.counts();
    assert_eq!(c.dropped_for_gaps, containing as u64);
    assert_eq!(set.len(), candidates - containing);
    assert_eq!(c.frames_missing["/scan"], 1);
    assert_eq!(c.frames_missing["/wrist_right_ft"], 0);
    assert_eq!(c.repaired, 0);
    for w in 0..set.len() {
        let s = start_of(&set, w);
        assert!(!(s..s + 30).contains(&lost), "window from {s} crosses the gap");
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn repair_keeps_them_holding_the_last_scan_and_counts_them() {
    let dir = temp_dir("repair");
    let (n, lost) = (70, 35);
    let cfg = WindowConfig { gap_policy: GapPolicy::Repair, ..one_split() };
    let set = build(&dir, &RunSpec { frames: n, drop_scans: vec![lost], ..RunSpec::default() }, &cfg);
    let c = set.counts();
    assert_eq!(set.len(), n - 30 + 1);
    assert_eq!((c.dropped_for_gaps, c.repaired, c.frames_repaired), (0, 30, 1));
    assert_eq!(c.frames_missing["/scan"], 1, "counted before the repair");
    // The window from frame 16 has the lost frame last: it holds frame 34's map.
    let w = (0..set.len()).find(|w| start_of(&set, *w) == 16).unwrap();
    assert_eq!(set.occupied_cells(w, 19).unwrap(), expected_cells(34));
    assert_eq!(set.occupied_cells(w, 18).unwrap(), expected_cells(34));

    // A gap longer than max_repair_frames (2) is dropped all the same.
    let spec = RunSpec { frames: n, drop_scans: vec![35, 36, 37], ..RunSpec::default() };
    let set = build(&dir, &spec, &cfg);
    let c = set.counts();
    assert_eq!((c.repaired, c.frames_repaired, c.frames_missing["/scan"]), (0, 0, 3));
    let containing = (0..n - 29).filter(|s| (*s..*s + 30).any(|k| (35..38).contains(&k))).count() as u64;
    assert_eq!(c.dropped_for_gaps, containing);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn stride_skips_window_starts() {
    let dir = temp_dir("stride");
    let set = build(&dir, &RunSpec::default(), &WindowConfig { stride: 5, ..one_split() });
    assert_eq!(set.len(), 2);
    assert_eq!((start_of(&set, 0), start_of(&set, 1)), (0, 5));
    assert_eq!(set.frame_count(), 25);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_run_without_the_wrist_topic_names_it() {
    let dir = temp_dir("nowrist");
    let path = write_run(&dir, "no_wrist.mcap", &RunSpec { wrench: false, ..RunSpec::default() });
    let err = WindowSet::build_from_runs(&[&path], &one_split()).unwrap_err();
    match &err {
        WindowError::MissingTopic { topic, run } => {
            assert_eq!(topic, "/wrist_right_ft");
            assert!(run.ends_with("no_wrist.mcap"), "{run}");
        }
        other => panic!("{other:?}"),
    }
    assert!(err.to_string().contains("/wrist_right_ft"), "{err}");
    // A robot that names its topic differently: configure it.
    let cfg = WindowConfig { topics: pia_msgs::Topics { odom: "/odom".into(), ..pia_msgs::Topics::default() }, ..one_split() };
    let path = write_run(&dir, "ok.mcap", &RunSpec::default());
    assert!(
        matches!(WindowSet::build_from_runs(&[&path], &cfg), Err(WindowError::MissingTopic { topic, .. }) if topic == "/odom")
    );
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn topics_the_windows_do_not_need_may_have_any_type() {
    let dir = temp_dir("oddtype");
    let set = build(&dir, &RunSpec { odd_cmd_vel: true, ..RunSpec::default() }, &one_split());
    assert_eq!(set.len(), 7);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_nan_reading_names_the_run_and_the_time() {
    let dir = temp_dir("nan");
    let path = write_run(&dir, "nan.mcap", &RunSpec { nan_force_at: Some(12), ..RunSpec::default() });
    let err = WindowSet::build_from_runs(&[&path], &one_split()).unwrap_err();
    match &err {
        WindowError::NonFinite { run, at, field } => {
            assert!(run.ends_with("nan.mcap"), "{run}");
            assert!(at.contains("1.200 s"), "{at}");
            assert!(field.contains("/wrist_right_ft"), "{field}");
        }
        other => panic!("{other:?}"),
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn an_absurd_reading_is_skipped_and_counted_not_windowed() {
    let dir = temp_dir("huge");
    let clean = WindowSet::build_from_runs(&[&write_run(&dir, "clean.mcap", &RunSpec::default())], &one_split()).unwrap();
    let path = write_run(&dir, "huge.mcap", &RunSpec { huge_force_at: Some(12), ..RunSpec::default() });
    let set = WindowSet::build_from_runs(&[&path], &one_split()).unwrap();
    assert_eq!(set.runs()[0].implausible_messages, 1);
    assert_eq!(clean.runs()[0].implausible_messages, 0);
    // The frame without its reading is repaired from the one before: no 1e308 N reaches a window.
    for w in 0..set.len() {
        for frame in set.raw_past_scalars(w).unwrap() {
            assert!(frame.iter().all(|v| v.abs() < 1.0e6), "window {w}: {frame:?}");
        }
    }
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn merge_shifts_indices_and_recomputes_the_normalisation() {
    let dir = temp_dir("merge");
    let a = build(&dir, &RunSpec { volunteer: "v01".into(), ..RunSpec::default() }, &one_split());
    let b = build(&dir, &RunSpec { volunteer: "v02".into(), frames: 40, force_offset: 10.0, ..RunSpec::default() }, &one_split());
    let merged = WindowSet::merge(a.clone(), b.clone()).unwrap();
    assert_eq!(merged.len(), a.len() + b.len());
    assert_eq!(merged.frame_count(), a.frame_count() + b.frame_count());
    assert_eq!(merged.splits().train, ["v01", "v02"]);
    for w in 0..b.len() {
        let m = a.len() + w;
        assert_eq!(merged.raw_past_scalars(m).unwrap(), b.raw_past_scalars(w).unwrap());
        assert_eq!(merged.future_force(m).unwrap(), b.future_force(w).unwrap());
        assert_eq!(merged.run_of(m).unwrap().volunteer, "v02");
    }
    assert_eq!(merged.normalisation().unwrap().frames, (a.frame_count() + b.frame_count()) as u64);
    // Without v02 it is a again.
    assert_eq!(merged.clone().without_volunteer("v02"), a);
    // Split anew (a cross-validation fold): v02 to test, v01 trains; the windows and
    // their data are the same, only their splits and the statistics (v01's alone) change.
    let splits = pia_dataset::Splits { train: vec!["v01".into()], val: vec![], test: vec!["v02".into()] };
    let fold = merged.clone().with_splits(splits).unwrap();
    assert_eq!(fold.indices(Split::Test), (a.len()..a.len() + b.len()).collect::<Vec<_>>());
    assert_eq!(fold.indices(Split::Train).len(), a.len());
    assert_eq!(fold.runs()[1].split, Split::Test);
    assert_eq!(fold.normalisation(), a.normalisation());
    assert_eq!(fold.raw_past_scalars(a.len()).unwrap(), merged.raw_past_scalars(a.len()).unwrap());
    // A volunteer left out, or in two splits, or no training volunteer, is refused.
    let missing = pia_dataset::Splits { train: vec!["v01".into()], ..Default::default() };
    assert!(matches!(merged.clone().with_splits(missing), Err(WindowError::BadSplits { .. })));
    let twice = pia_dataset::Splits { train: vec!["v01".into(), "v02".into()], test: vec!["v02".into()], ..Default::default() };
    assert!(matches!(merged.clone().with_splits(twice), Err(WindowError::BadSplits { .. })));
    let none = pia_dataset::Splits { val: vec!["v01".into()], test: vec!["v02".into()], ..Default::default() };
    assert!(matches!(merged.clone().with_splits(none), Err(WindowError::EmptySplit { .. })));
    // Another layout cannot be merged.
    let coarse = build(
        &dir,
        &RunSpec { volunteer: "v03".into(), ..RunSpec::default() },
        &WindowConfig { map_resolution_m: 0.1, ..one_split() },
    );
    assert!(matches!(WindowSet::merge(a, coarse), Err(WindowError::Incompatible { .. })));
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_truncated_run_gives_the_windows_of_what_was_recovered() {
    let dir = temp_dir("truncated");
    let bytes = run_bytes(&RunSpec { frames: 100, ..RunSpec::default() });
    let path = dir.join("cut.mcap");
    std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
    let set = WindowSet::build_from_runs(&[&path], &one_split()).unwrap();
    let run = &set.runs()[0];
    assert!(run.truncated);
    assert!(run.frames > 30 && run.frames < 100, "{}", run.frames);
    assert_eq!(run.windows, run.frames - 29);
    assert_eq!(set.counts().runs_truncated, 1);
    let report = WindowReport::of(&set, &dir);
    assert_eq!(report.truncated_runs, [path.display().to_string()]);
    assert!(report.to_string().contains("truncated run"), "{report}");
    let _ = std::fs::remove_dir_all(dir);
}

/// Six volunteers, two runs each.
fn cohort(dir: &Path, offset_for: &dyn Fn(&str) -> f64) -> Vec<std::path::PathBuf> {
    let mut paths = Vec::new();
    for v in 1..=6 {
        for r in 1..=2 {
            let volunteer = format!("v{v:02}");
            let spec = RunSpec { volunteer: volunteer.clone(), force_offset: offset_for(&volunteer), ..RunSpec::default() };
            paths.push(write_run(dir, &format!("{volunteer}_r{r}.mcap"), &spec));
        }
    }
    paths
}

#[test]
fn splits_are_by_volunteer_disjoint_and_seeded() {
    let dir = temp_dir("splits");
    let paths = cohort(&dir, &|_| 0.0);
    let cfg = WindowConfig { split_seed: 7, ..WindowConfig::default() };
    let set = WindowSet::build_from_runs(&paths, &cfg).unwrap();
    let s = set.splits();
    assert!(!s.train.is_empty() && !s.val.is_empty() && !s.test.is_empty(), "{s:?}");
    let mut all: Vec<&String> = s.train.iter().chain(&s.val).chain(&s.test).collect();
    all.sort();
    let before = all.len();
    all.dedup();
    assert_eq!((before, all.len()), (6, 6), "no volunteer in two splits");
    for w in set.windows() {
        let run = &set.runs()[w.run as usize];
        assert_eq!(Some(w.split), s.of(&run.volunteer));
        assert_eq!(w.split, run.split);
    }
    let total: usize = Split::ALL.iter().map(|sp| set.len_split(*sp)).sum();
    assert_eq!(total, set.len());
    for sp in Split::ALL {
        assert_eq!(set.indices(sp).len(), set.len_split(sp));
        assert!(set.indices(sp).iter().all(|i| set.windows()[*i].split == sp));
    }
    let again = WindowSet::build_from_runs(&paths, &cfg).unwrap();
    assert_eq!(again.splits(), set.splits(), "same seed, same splits");
    assert_eq!(again, set);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn normalisation_comes_from_the_training_split_only() {
    let dir = temp_dir("norm");
    let cfg = WindowConfig { split_seed: 3, ..WindowConfig::default() };
    let varied = |v: &str| v[1..].parse::<f64>().unwrap();
    let set = WindowSet::build_from_runs(&cohort(&dir, &varied), &cfg).unwrap();
    let norm = set.normalisation().unwrap().clone();
    let held_out: Vec<String> = set.splits().val.iter().chain(&set.splits().test).cloned().collect();
    // The training frames: 2 runs × 26 stored frames per training volunteer.
    assert_eq!(norm.frames, set.splits().train.len() as u64 * 2 * 26);

    // Change the validation and test volunteers' forces: the statistics do not move...
    let shifted = |v: &str| varied(v) + if held_out.iter().any(|h| h == v) { 100.0 } else { 0.0 };
    let changed = WindowSet::build_from_runs(&cohort(&dir, &shifted), &cfg).unwrap();
    assert_eq!(changed.splits(), set.splits());
    assert_eq!(changed.normalisation(), Some(&norm));
    let val = changed.indices(Split::Val)[0];
    assert!(changed.raw_past_force(val).unwrap()[0][0] > 100.0, "the validation data did change");
    // ... but changing the training volunteers' forces does move them.
    let train_shift = |v: &str| varied(v) + if held_out.iter().any(|h| h == v) { 0.0 } else { 100.0 };
    let moved = WindowSet::build_from_runs(&cohort(&dir, &train_shift), &cfg).unwrap();
    assert!((moved.normalisation().unwrap().mean[0] - norm.mean[0] - 100.0).abs() < 1e-3);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn fill_batch_makes_the_trainers_tensors() {
    let dir = temp_dir("batch");
    let spec = RunSpec::default();
    let set = build(&dir, &spec, &one_split());
    let norm = set.normalisation().unwrap().clone();
    let picks = [3usize, 0];
    let b = set.batch(&picks).unwrap();
    assert_eq!(b.size, 2);
    assert_eq!(b.maps.len(), 2 * 20 * 100 * 100);
    assert_eq!(b.scalars.len(), 2 * 20 * pia_dataset::N_SCALARS);
    assert_eq!((b.targets.len(), b.future_velocity.len()), (2 * 10 * 2, 2 * 10 * 2));
    for (i, &w) in picks.iter().enumerate() {
        for k in 0..20 {
            let map = &b.maps[(i * 20 + k) * 10_000..(i * 20 + k + 1) * 10_000];
            let ones: Vec<usize> = (0..10_000).filter(|c| map[*c] == 1.0).collect();
            assert_eq!(ones, expected_cells(w + k));
            assert!(map.iter().all(|v| *v == 0.0 || *v == 1.0));
            let raw = set.raw_past_scalars(w).unwrap()[k];
            let n = pia_dataset::N_SCALARS;
            let got = &b.scalars[(i * 20 + k) * n..(i * 20 + k + 1) * n];
            for j in 0..n {
                assert_eq!(got[j], (raw[j] - norm.mean[j]) / norm.std[j]);
            }
        }
        let force: Vec<f32> = set.future_force(w).unwrap().concat();
        assert_eq!(&b.targets[i * 20..(i + 1) * 20], force.as_slice(), "targets are in newtons");
    }
    // Constant features are divided by 1: the velocity is constant here.
    assert_eq!((norm.mean[4], norm.std[4]), (0.2, 1.0));
    // Wrong buffers and indices are errors, not panics.
    let (mut m, mut s, mut t, mut v) = (vec![0.0; 10], vec![0.0; 16 * 20], vec![0.0; 20], vec![0.0; 20]);
    assert!(matches!(set.fill_batch(&[0], &mut m, &mut s, &mut t, &mut v), Err(WindowError::BatchShape { buffer: "maps", .. })));
    assert!(matches!(set.batch(&[99]), Err(WindowError::WindowIndex { index: 99, .. })));
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn save_load_round_trip_and_damaged_files() {
    let dir = temp_dir("store");
    let cfg = WindowConfig { gap_policy: GapPolicy::Repair, ..one_split() };
    let set = build(&dir, &RunSpec { frames: 50, drop_scans: vec![25], ..RunSpec::default() }, &cfg);
    let out = dir.join("windows");
    set.save(&out).unwrap();
    let loaded = WindowSet::load(&out).unwrap();
    assert_eq!(loaded, set);
    let manifest = read_manifest(&out).unwrap();
    assert_eq!(manifest.layout_version, LAYOUT_VERSION);
    assert_eq!(manifest.counts, set.counts());
    assert_eq!(manifest.counts.repaired, 21);
    assert_eq!(manifest.bytes_per_window, set.bytes_per_window());
    assert_eq!(manifest.runs[0].frames, 50);
    assert_eq!(manifest.memory.frame_bytes, 1298);
    let bin = std::fs::read(out.join(BINARY_FILE)).unwrap();
    assert_eq!(manifest.binary_bytes, bin.len() as u64);

    let corrupt = |bytes: &[u8]| {
        std::fs::write(out.join(BINARY_FILE), bytes).unwrap();
        let err = WindowSet::load(&out).unwrap_err();
        assert!(matches!(err, WindowError::Corrupt { .. }), "{err:?}");
        err.to_string()
    };
    // One flipped byte in the maps, in the scalars, in the window index.
    for at in [100, bin.len() / 2, bin.len() - 300] {
        let mut flipped = bin.clone();
        flipped[at] ^= 0x5a;
        let msg = corrupt(&flipped);
        assert!(msg.contains("CRC mismatch"), "{msg}");
    }
    for cut in [0, 5, 30, bin.len() / 3, bin.len() - 1] {
        let msg = corrupt(&bin[..cut]);
        assert!(msg.contains("truncated") || msg.contains("ends at byte"), "{cut}: {msg}");
    }
    let mut longer = bin.clone();
    longer.push(0);
    assert!(corrupt(&longer).contains("needs"));
    let mut magic = bin.clone();
    magic[0] = b'X';
    assert!(corrupt(&magic).contains("magic"));
    std::fs::write(out.join(BINARY_FILE), &bin).unwrap();
    assert_eq!(WindowSet::load(&out).unwrap(), set);

    // A manifest of another layout version names both.
    let path = out.join(MANIFEST_FILE);
    let text = std::fs::read_to_string(&path).unwrap();
    let old = text.replacen(&format!("\"layout_version\": {LAYOUT_VERSION}"), "\"layout_version\": 99", 1);
    assert_ne!(old, text);
    std::fs::write(&path, old).unwrap();
    let err = WindowSet::load(&out).unwrap_err();
    assert!(matches!(err, WindowError::LayoutVersion { found: 99, expected: LAYOUT_VERSION, .. }), "{err:?}");
    let msg = err.to_string();
    assert!(msg.contains("99") && msg.contains(&format!("version {LAYOUT_VERSION}")), "{msg}");
    // A missing folder is an I/O error naming the file.
    let err = WindowSet::load(&dir.join("nowhere")).unwrap_err();
    assert!(matches!(&err, WindowError::File(f) if f.is_not_found() && f.path().ends_with("manifest.json")), "{err:?}");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_window_costs_under_2_kb_in_a_long_run() {
    let dir = temp_dir("size");
    let set = build(&dir, &RunSpec { frames: 300, ..RunSpec::default() }, &one_split());
    assert_eq!(set.len(), 271);
    assert_eq!(set.frame_count(), 290);
    let per_window = set.bytes_per_window();
    assert_eq!(per_window, (290.0 * 1298.0 + 271.0 * 172.0) / 271.0);
    assert!(per_window < 2048.0, "{per_window}");
    // The paper's 246 runs of 60 s fit in a few hundred MB.
    let total = WindowConfig::default().estimate_bytes(246, 60.0);
    assert!(total < 300_000_000, "{total}");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn build_dir_reads_every_run_and_the_runs_manifest_when_metadata_lacks_a_volunteer() {
    let dir = temp_dir("builddir");
    let runs = dir.join("runs");
    std::fs::create_dir_all(&runs).unwrap();
    for v in ["v01", "v02", "v03"] {
        write_run(&runs, &format!("{v}.mcap"), &RunSpec { volunteer: v.into(), ..RunSpec::default() });
    }
    write_run(&runs, "anon.mcap", &RunSpec { volunteer: String::new(), ..RunSpec::default() });
    std::fs::write(runs.join("notes.txt"), "not a run").unwrap();
    let out = dir.join("windows");
    // Without a manifest the anonymous run has no volunteer.
    let err = build_dir(&runs, &out, &WindowConfig::default()).unwrap_err();
    assert!(matches!(&err, WindowError::MissingVolunteer { run } if run.ends_with("anon.mcap")), "{err:?}");
    std::fs::write(runs.join("manifest.json"), r#"{"runs": [{"file": "anon.mcap", "volunteer": "v04", "scenario": "exp6"}]}"#)
        .unwrap();
    let report = build_dir(&runs, &out, &WindowConfig::default()).unwrap();
    assert_eq!(report.counts.runs, 4);
    assert_eq!(report.counts.windows, 4 * 7);
    let all: usize = Split::ALL.iter().map(|s| report.splits.get(*s).len()).sum();
    assert_eq!(all, 4);
    assert!(report.splits.of("v04").is_some());
    let set = WindowSet::load(&out).unwrap();
    assert_eq!(set.counts(), report.counts);
    assert!(set.runs().iter().any(|r| r.volunteer == "v04" && r.scenario == "exp6"));
    let text = report.to_string();
    assert!(text.contains("windows: 28"), "{text}");
    assert!(matches!(build_dir(&runs, &runs, &WindowConfig::default()), Err(WindowError::OutIsRunsDir { .. })));
    assert!(matches!(build_dir(&out, &dir.join("w2"), &WindowConfig::default()), Err(WindowError::NoRuns { .. })));
    let _ = std::fs::remove_dir_all(dir);
}
