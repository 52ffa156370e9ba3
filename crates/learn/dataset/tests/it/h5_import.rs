#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
//! Import of the authors' public HDF5 layout, on fixtures written by h5py
//! (`tests/fixtures/make_h5.py` documents every value).

use crate::windows_support;

use std::path::{Path, PathBuf};

use pia_dataset::*;
use windows_support::temp_dir;

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures").join(name)
}

/// The scalars of sequence frame `j` (make_h5.py's formulas); the public dataset has
/// no pose, so the four pose features (layout 2) are 0.
fn scalars(j: usize) -> [f32; 12] {
    let j = j as f64;
    [
        0.5 * j + 1.0,
        -0.25 * j,
        0.125 * j,
        2.0 - 0.125 * j,
        0.25 + 0.0078125 * j,
        -0.03125 * j,
        5.0 - 0.125 * j,
        0.0625 * j,
        0.0,
        0.0,
        0.0,
        0.0,
    ]
    .map(|v| v as f32)
}

/// The occupied cells of sequence frame `j`: (j, 50) and (99 − j, 7).
fn cells(j: usize) -> Vec<usize> {
    let j = j % 100;
    let mut v = vec![j * 100 + 50, (99 - j) * 100 + 7];
    v.sort();
    v
}

/// The public files hold each future force in its own tick's frame: an import says so.
fn own() -> WindowConfig {
    WindowConfig { target_frame: TargetFrame::Own, ..WindowConfig::default() }
}

#[test]
fn the_default_targets_frame_is_refused_naming_the_field_and_what_to_give() {
    let err = import_h5(&fixture("public_layout.h5"), Split::Train, &WindowConfig::default()).unwrap_err();
    let text = err.to_string();
    assert!(text.contains("target_frame") && text.contains(r#"target_frame = "own""#), "{text}");
}

#[test]
fn public_layout_reads_back_exactly() {
    let set = import_h5(&fixture("public_layout.h5"), Split::Train, &own()).unwrap();
    assert_eq!(set.len(), 3);
    let run = &set.runs()[0];
    assert_eq!(run.case_ids, ["9", "10", "11"], "numeric order of the case ids");
    assert_eq!((run.volunteer.as_str(), run.scenario.as_str(), run.split), ("h5:public_layout", "h5", Split::Train));
    assert_eq!((run.frames, run.windows), (60, 3));
    // "10" is "9" one frame later: it shares 19 frames.
    assert_eq!(set.frame_count(), 20 + 1 + 20);
    assert_eq!(set.windows()[1].first_frame, set.windows()[0].first_frame + 1);
    for (w, start) in [(0usize, 0usize), (1, 1), (2, 100)] {
        let raw = set.raw_past_scalars(w).unwrap();
        for (k, s) in raw.iter().enumerate() {
            assert_eq!(*s, scalars(start + k), "window {w} frame {k}");
            assert_eq!(set.occupied_cells(w, k).unwrap(), cells(start + k), "window {w} frame {k}");
        }
        let s = start as f32;
        let force: Vec<[f32; 2]> = (0..10).map(|i| [10.0 + i as f32 + s, -10.0 - 0.5 * i as f32]).collect();
        let velocity: Vec<[f32; 2]> = (0..10).map(|i| [0.5 - 0.03125 * i as f32, 0.125 + s]).collect();
        assert_eq!(set.future_force(w).unwrap(), force);
        assert_eq!(set.future_velocity(w).unwrap(), velocity);
    }
    assert_eq!(set.splits().train, ["h5:public_layout"]);
    assert_eq!(set.len_split(Split::Train), 3);
    // A training file gets its normalisation: over its 41 distinct frames.
    let norm = set.normalisation().unwrap();
    assert_eq!(norm.frames, 41);
    let frames: Vec<[f32; 12]> = (0..21).chain(100..120).map(scalars).collect();
    assert_eq!(Normalisation::from_frames(&frames).as_ref(), Some(norm));
    let batch = set.batch(&[2]).unwrap();
    assert_eq!(batch.maps.iter().filter(|v| **v == 1.0).count(), 40);
}

#[test]
fn a_test_file_takes_the_training_normalisation() {
    let cfg = own();
    let train = import_h5(&fixture("public_layout.h5"), Split::Train, &cfg).unwrap();
    let test = import_h5(&fixture("public_layout.h5"), Split::Test, &cfg).unwrap();
    assert_eq!(test.len_split(Split::Test), 3);
    assert_eq!(test.normalisation(), None);
    assert!(matches!(test.batch(&[0]), Err(WindowError::NoNormalisation)));
    let test = test.with_normalisation(train.normalisation().unwrap());
    assert_eq!(test.batch(&[0]).unwrap(), train.batch(&[0]).unwrap());
}

#[test]
fn a_wrong_shape_names_the_case_the_dataset_and_the_shape() {
    let err = import_h5(&fixture("bad_shape.h5"), Split::Test, &own()).unwrap_err();
    match &err {
        WindowError::H5Shape { case, dataset, found, expected, .. } => {
            assert_eq!(case, "0");
            assert_eq!(dataset, "/0/X/Human_force");
            assert_eq!((found.as_slice(), expected.as_slice()), (&[19, 2][..], &[20, 2][..]));
        }
        other => panic!("{other:?}"),
    }
    let msg = err.to_string();
    assert!(msg.contains("/0/X/Human_force") && msg.contains("[19, 2]") && msg.contains("bad_shape.h5"), "{msg}");
    // A config with other window sizes than the file's: the first dataset read says so.
    let cfg = WindowConfig { past: 19, ..own() };
    let err = import_h5(&fixture("public_layout.h5"), Split::Train, &cfg).unwrap_err();
    assert!(
        matches!(&err, WindowError::H5Shape { dataset, found, .. } if dataset == "/9/X/Map" && found == &[20, 100, 100]),
        "{err:?}"
    );
}

#[test]
fn missing_and_non_hdf5_files_are_named_errors() {
    let err = import_h5(&fixture("nothing_here.h5"), Split::Val, &own()).unwrap_err();
    assert!(matches!(&err, WindowError::File(f) if f.is_not_found() && f.path().ends_with("nothing_here.h5")), "{err:?}");
    let err = import_h5(&fixture("make_h5.py"), Split::Val, &own()).unwrap_err();
    assert!(matches!(err, WindowError::H5 { .. }), "{err:?}");
}

#[test]
fn imports_into_one_folder_make_one_set_and_a_reimport_replaces() {
    let dir = temp_dir("h5dir");
    let out = dir.join("windows");
    let cfg = own();
    let train_file = dir.join("train_dataset.h5");
    let test_file = dir.join("test_dataset.h5");
    std::fs::copy(fixture("public_layout.h5"), &train_file).unwrap();
    std::fs::copy(fixture("public_layout.h5"), &test_file).unwrap();

    let r = import_h5_to_dir(&test_file, Split::Test, &out, &cfg).unwrap();
    assert_eq!((r.counts.windows, r.counts.windows_test, r.normalised), (3, 3, false));
    let r = import_h5_to_dir(&train_file, Split::Train, &out, &cfg).unwrap();
    assert_eq!((r.counts.windows, r.counts.windows_train, r.counts.windows_test), (6, 3, 3));
    assert!(r.normalised);
    assert_eq!(r.splits.train, ["h5:train_dataset"]);
    assert_eq!(r.splits.test, ["h5:test_dataset"]);
    let set = WindowSet::load(&out).unwrap();
    let alone = import_h5(&train_file, Split::Train, &cfg).unwrap();
    assert_eq!(set.normalisation(), alone.normalisation(), "the training file's statistics");
    for i in set.indices(Split::Test) {
        assert_eq!(set.run_of(i).unwrap().volunteer, "h5:test_dataset");
    }
    // Importing the test file again replaces it, now as validation.
    let r = import_h5_to_dir(&test_file, Split::Val, &out, &cfg).unwrap();
    assert_eq!((r.counts.windows, r.counts.windows_train, r.counts.windows_val, r.counts.windows_test), (6, 3, 3, 0));
    assert_eq!(r.counts.runs, 2);
    let reloaded = WindowSet::load(&out).unwrap();
    assert_eq!(reloaded.frame_count(), 2 * 41);
    assert_eq!(reloaded.batch(&[0, 5]).unwrap().size, 2);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn one_file_in_two_splits_cannot_be_merged() {
    let cfg = own();
    let train = import_h5(&fixture("public_layout.h5"), Split::Train, &cfg).unwrap();
    let test = import_h5(&fixture("public_layout.h5"), Split::Test, &cfg).unwrap();
    let err = WindowSet::merge(train, test).unwrap_err();
    assert!(
        matches!(&err, WindowError::VolunteerInTwoSplits { volunteer, first: Split::Train, second: Split::Test } if volunteer == "h5:public_layout"),
        "{err:?}"
    );
}
