#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
//! Windows from every form a ROS 2 lab records (`pia-recordings`'s fixtures, written by
//! Python `rosbags` 0.11 and `mcap` 1.6): the same recording gives the same windows in
//! every form, and a folder of bags builds like a folder of MCAP files.

use pia_dataset::*;

use crate::common::{FORMS, bag as fixture, copy_dir, tmp};

fn only_train() -> WindowConfig {
    WindowConfig { train_fraction: 1.0, val_fraction: 0.0, test_fraction: 0.0, ..WindowConfig::default() }
}

#[test]
fn every_form_gives_identical_windows() {
    let mut first: Option<(Batch, usize)> = None;
    for form in FORMS {
        let set = WindowSet::build_from_runs(&[fixture(form)], &only_train()).unwrap_or_else(|e| panic!("{form}: {e}"));
        assert!(set.len() >= 20, "{form}: {} windows", set.len());
        let all: Vec<usize> = (0..set.len()).collect();
        let batch = set.batch(&all).unwrap();
        match &first {
            None => first = Some((batch, set.len())),
            Some((b, n)) => {
                assert_eq!(*n, set.len(), "{form}");
                assert!(*b == batch, "{form}: windows differ from {}", FORMS[0]);
            }
        }
    }
}

#[test]
fn a_folder_of_bags_builds_like_a_folder_of_mcaps() {
    let dir = tmp("folder");
    copy_dir(&fixture("rosbag2_sqlite3"), &dir.join("run_a"));
    std::fs::copy(fixture("lz4_chunks.mcap"), dir.join("run_b.mcap")).unwrap();
    std::fs::write(dir.join("notes.txt"), "not a recording").unwrap();
    let out = dir.join("windows");
    let rep = build_dir(&dir, &out, &only_train()).unwrap();
    assert_eq!(rep.counts.runs, 2, "{rep:?}");
    // A rosbag2 folder given as the runs folder is one recording.
    let rep = build_dir(&fixture("rosbag2_mcap"), &dir.join("w2"), &only_train()).unwrap();
    assert_eq!(rep.counts.runs, 1);
    let _ = std::fs::remove_dir_all(&dir);
}
