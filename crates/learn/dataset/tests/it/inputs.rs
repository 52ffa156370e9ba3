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
    // In memory, a manifest with inputs is refused: its inputs are a file of their own.
    assert!(WindowSet::from_bytes(text.as_bytes(), &std::fs::read(out.join(BINARY_FILE)).unwrap()).is_err());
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
