//! Windows with the optional inputs a robot has (the partner's position from
//! `/pia/human_pose`, the controller's plan from `/pia/diagnostics`): built beside the
//! twelve scalars, stored in `inputs.bin`, kept aligned with their frames through every
//! subset, and refused when damaged or missing.

use std::path::PathBuf;

use pia_dataset::*;
use pia_window::InputGroup;

use crate::sim_windows::simulate;
use crate::windows_support::temp_dir;

fn with_inputs() -> WindowConfig {
    WindowConfig { inputs: vec![InputGroup::Partner, InputGroup::Plan], ..WindowConfig::default() }
}

fn runs(name: &str) -> (PathBuf, Vec<PathBuf>) {
    let dir = temp_dir(name);
    let paths = simulate(&dir).into_iter().map(|r| r.path).collect();
    (dir, paths)
}

#[test]
fn a_set_with_inputs_has_each_frame_s_partner_and_plan_beside_its_scalars() {
    let (_dir, paths) = runs("inputs-build");
    let plain = WindowSet::build_from_runs(&paths, &WindowConfig::default()).unwrap();
    let set = WindowSet::build_from_runs(&paths, &with_inputs()).unwrap();
    assert_eq!(set.input_width(), 5);
    assert!(plain.input_normalisation().is_none() && plain.input_width() == 0);
    // A frame lacking an input (a tick the controller had no plan yet) is a gap: never more windows.
    assert!(set.len() <= plain.len() && set.len() * 10 >= plain.len() * 8, "{} of {}", set.len(), plain.len());
    for i in 0..set.len() {
        let inputs = set.raw_past_inputs(i).unwrap();
        assert_eq!(inputs.len(), 20 * 5);
        for f in inputs.chunks_exact(5) {
            assert!(f.iter().all(|v| v.is_finite()), "window {i}: {f:?}");
            // The partner holds the other end of a 0.8 m bar: never on the robot, never far.
            let d = f[0].hypot(f[1]);
            assert!((0.3..3.0).contains(&d), "window {i}: the partner {d} m away");
            // The plan's remaining length reaches at least its first point.
            assert!(f[4] >= 0.0 && f[4] < 50.0, "window {i}: plan length {}", f[4]);
        }
    }
    let n = set.input_normalisation().unwrap();
    assert!(n.is_valid_for(5));
    assert_eq!(n.frames, set.normalisation().unwrap().frames, "the same training frames as the scalars'");
    assert!(n.std[0] > 0.01 && n.std[4] > 0.1, "{n:?}");
}

#[test]
fn inputs_are_saved_beside_the_windows_and_a_set_without_them_is_written_as_before() {
    let (dir, paths) = runs("inputs-store");
    let set = WindowSet::build_from_runs(&paths, &with_inputs()).unwrap();
    let out = dir.join("with");
    set.save(&out).unwrap();
    assert!(out.join(INPUTS_FILE).is_file());
    let manifest = std::fs::read_to_string(out.join(MANIFEST_FILE)).unwrap();
    assert!(manifest.contains("\"plan_length\"") && manifest.contains("\"input_normalisation\""));
    assert_eq!(WindowSet::load(&out).unwrap(), set);

    let plain = WindowSet::build_from_runs(&paths, &WindowConfig::default()).unwrap();
    let out_plain = dir.join("plain");
    plain.save(&out_plain).unwrap();
    assert!(!out_plain.join(INPUTS_FILE).exists());
    let text = std::fs::read_to_string(out_plain.join(MANIFEST_FILE)).unwrap();
    for key in ["\"inputs\"", "\"input_names\"", "\"input_normalisation\""] {
        assert!(!text.contains(key), "a set without inputs writes no {key}");
    }
    // Saving a set without inputs over one with them leaves no stale inputs.bin behind.
    plain.save(&out).unwrap();
    assert!(!out.join(INPUTS_FILE).exists());
    assert_eq!(WindowSet::load(&out).unwrap(), plain);
}

#[test]
fn a_damaged_missing_or_mismatched_inputs_file_is_refused_by_name() {
    let (dir, paths) = runs("inputs-damage");
    let set = WindowSet::build_from_runs(&paths, &with_inputs()).unwrap();
    let out = dir.join("set");
    set.save(&out).unwrap();
    let file = out.join(INPUTS_FILE);
    let good = std::fs::read(&file).unwrap();
    let refused = |says: &str| {
        let e = WindowSet::load(&out).expect_err(says).to_string();
        assert!(e.contains(INPUTS_FILE) && e.contains(says), "{says:?}: {e}");
    };
    let mut flipped = good.clone();
    flipped[good.len() / 2] ^= 0x10;
    std::fs::write(&file, &flipped).unwrap();
    refused("CRC");
    std::fs::write(&file, &good[..good.len() - 9]).unwrap();
    refused("bytes");
    let mut other = good.clone();
    other[12] = 4; // four inputs a frame, not five
    std::fs::write(&file, &other).unwrap();
    refused("4 inputs");
    std::fs::write(&file, b"not an inputs file at all").unwrap();
    refused("magic");
    std::fs::remove_file(&file).unwrap();
    refused("");
    // The manifest's names must be its groups'.
    std::fs::write(&file, &good).unwrap();
    let m = out.join(MANIFEST_FILE);
    let text = std::fs::read_to_string(&m).unwrap();
    std::fs::write(&m, text.replace("\"plan_length\"", "\"plan_len\"")).unwrap();
    refused("plan_len");
    std::fs::write(&m, &text).unwrap();
    assert_eq!(WindowSet::load(&out).unwrap(), set);
    // In memory, a manifest with inputs needs its inputs.bin, and reads as from the folder.
    let windows = std::fs::read(out.join(BINARY_FILE)).unwrap();
    let e = WindowSet::from_bytes(text.as_bytes(), &windows).unwrap_err().to_string();
    assert!(e.contains(INPUTS_FILE), "{e}");
    assert_eq!(WindowSet::from_bytes_with_inputs(text.as_bytes(), &windows, Some(&good)).unwrap(), set);
    let e = WindowSet::from_bytes_with_inputs(text.as_bytes(), &windows, Some(&good[..good.len() - 9])).unwrap_err();
    assert!(e.to_string().contains(INPUTS_FILE) && e.to_string().contains("bytes"), "{e}");
    // Inputs given for a set without them are another set's: refused, not dropped.
    let plain = WindowSet::build_from_runs(&paths, &WindowConfig::default()).unwrap();
    let bare = dir.join("bare");
    plain.save(&bare).unwrap();
    let (m, w) = (std::fs::read(bare.join(MANIFEST_FILE)).unwrap(), std::fs::read(bare.join(BINARY_FILE)).unwrap());
    assert_eq!(WindowSet::from_bytes_with_inputs(&m, &w, None).unwrap(), plain);
    let e = WindowSet::from_bytes_with_inputs(&m, &w, Some(&good)).unwrap_err().to_string();
    assert!(e.contains(INPUTS_FILE) && e.contains("names no optional inputs"), "{e}");
}

#[test]
fn a_run_without_an_input_s_topic_is_refused_naming_it() {
    let (_dir, paths) = runs("inputs-missing");
    let mut cfg = with_inputs();
    cfg.topics.human_pose = "/people/tracked".into();
    match WindowSet::build_from_runs(&paths, &cfg) {
        Err(WindowError::MissingTopic { topic, .. }) => assert_eq!(topic, "/people/tracked"),
        other => panic!("{other:?}"),
    }
    let mut cfg = WindowConfig { inputs: vec![InputGroup::Plan], ..WindowConfig::default() };
    cfg.topics.diagnostics = "/elsewhere/diagnostics".into();
    assert!(
        matches!(WindowSet::build_from_runs(&paths, &cfg), Err(WindowError::MissingTopic { topic, .. }) if topic == "/elsewhere/diagnostics")
    );
}

#[test]
fn subsets_keep_each_window_s_inputs_with_its_frames() {
    let (_dir, paths) = runs("inputs-subsets");
    let set = WindowSet::build_from_runs(&paths, &with_inputs()).unwrap();
    let gone = set.runs()[0].volunteer.clone();
    let kept: Vec<usize> = (0..set.len()).filter(|&i| set.run_of(i).unwrap().volunteer != gone).collect();
    let less = set.clone().without_volunteer(&gone);
    assert_eq!(less.len(), kept.len());
    for (j, &i) in kept.iter().enumerate() {
        assert_eq!(less.raw_past_inputs(j).unwrap(), set.raw_past_inputs(i).unwrap(), "window {i}");
        assert_eq!(less.raw_past_scalars(j).unwrap(), set.raw_past_scalars(i).unwrap(), "window {i}");
    }
    let merged = WindowSet::merge(less.clone(), set.clone().without_volunteer(&set.runs()[1].volunteer.clone())).unwrap();
    assert_eq!(
        merged.raw_past_inputs(less.len()).unwrap(),
        set.clone().without_volunteer(&set.runs()[1].volunteer.clone()).raw_past_inputs(0).unwrap()
    );
    // Windows with inputs and without them do not merge.
    let plain = WindowSet::build_from_runs(&paths, &WindowConfig::default()).unwrap();
    assert!(matches!(WindowSet::merge(set, plain), Err(WindowError::Incompatible { .. })));
}

/// `target_frame = "at_t"`: every future force turned into the base frame of the
/// window's last tick. The same force (its norm), turned by exactly the yaw the robot
/// turned since then; the last past frame's own force is unchanged; saved and loaded
/// with the config, and a model of one target cannot score the other's windows.
#[test]
fn targets_in_the_frame_at_t_are_each_future_force_turned_by_the_yaw_since_t() {
    let (dir, paths) = runs("target-frame");
    let own_cfg = WindowConfig { target_frame: TargetFrame::Own, ..WindowConfig::default() };
    let own = WindowSet::build_from_runs(&paths, &own_cfg).unwrap();
    let at_t = WindowSet::build_from_runs(&paths, &WindowConfig::default()).unwrap();
    assert_eq!(at_t.config().target_frame, TargetFrame::AtT, "the default");
    assert_eq!(own.len(), at_t.len());
    let (cos, sin) = (pia_window::Feature::PoseCosYaw.index(), pia_window::Feature::PoseSinYaw.index());
    let yaw = |s: &[f32; N_SCALARS]| f64::from(s[sin]).atan2(f64::from(s[cos]));
    let mut turned = 0.0f64;
    for w in 0..own.len() {
        assert_eq!(own.raw_past_scalars(w).unwrap(), at_t.raw_past_scalars(w).unwrap(), "the inputs are the same");
        let (a, b) = (own.future_force(w).unwrap(), at_t.future_force(w).unwrap());
        // The yaw at t, and at each future tick (the next window's frames hold them).
        let past = own.raw_past_scalars(w).unwrap();
        let psi_t = yaw(&past[19]);
        for k in 0..10 {
            // Window w + k + 1 ends at tick t + k + 1 when it starts k + 1 frames later in the same run.
            let next = w + k + 1;
            if next >= own.len()
                || own.window(next).unwrap().run != own.window(w).unwrap().run
                || own.window(next).unwrap().first_frame != own.window(w).unwrap().first_frame + k as u32 + 1
            {
                continue;
            }
            let later = own.raw_past_scalars(next).unwrap()[19];
            let dpsi = yaw(&later) - psi_t;
            let (c, s) = (dpsi.cos() as f32, dpsi.sin() as f32);
            let want = [c * a[k][0] - s * a[k][1], s * a[k][0] + c * a[k][1]];
            assert!(
                (want[0] - b[k][0]).abs() < 1e-3 && (want[1] - b[k][1]).abs() < 1e-3,
                "window {w} step {k}: {want:?} vs {:?}",
                b[k]
            );
            turned = turned.max(dpsi.sin().abs());
        }
    }
    assert!(turned > 0.1, "the robot turns in these runs: the frames differ ({turned})");
    let out = dir.join("at_t");
    at_t.save(&out).unwrap();
    let manifest = std::fs::read_to_string(out.join(MANIFEST_FILE)).unwrap();
    assert!(manifest.contains(r#""target_frame": "at_t""#) || manifest.contains(r#""target_frame":"at_t""#), "{manifest}");
    assert_eq!(WindowSet::load(&out).unwrap(), at_t);
    let plain = dir.join("own");
    own.save(&plain).unwrap();
    let path = plain.join(MANIFEST_FILE);
    let mut value: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    assert_eq!(value["config"]["target_frame"], "own", "always written");
    // A set written before the key existed has none: it loads as what it holds, own.
    value["config"].as_object_mut().unwrap().remove("target_frame");
    std::fs::write(&path, serde_json::to_string_pretty(&value).unwrap()).unwrap();
    let old = WindowSet::load(&plain).unwrap();
    assert_eq!(old.config().target_frame, TargetFrame::Own);
    assert_eq!(old, own);
}
