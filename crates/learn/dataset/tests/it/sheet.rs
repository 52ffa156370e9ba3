#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
//! A lab's log sheet (`pia dataset build --runs-table`): the volunteer and the goal
//! of recordings that carry neither, over bags written by independent tools.

use std::path::{Path, PathBuf};

use pia_dataset::*;
use pia_msgs::Topics;
use pia_recordings::{RunMessage, RunReader};

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../recordings/tests/fixtures/bags")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pia-sheet-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A sheet in `dir` whose `file` cells point back at the fixtures.
fn sheet(dir: &Path, text: &str) -> PathBuf {
    let p = dir.join("sheet.csv");
    std::fs::write(&p, text.replace("FX/", &format!("{}/", fixtures().display()))).unwrap();
    p
}

fn only_train() -> WindowConfig {
    WindowConfig { train_fraction: 1.0, val_fraction: 0.0, test_fraction: 0.0, ..WindowConfig::default() }
}

/// The goal the full recording's /pia/goal holds.
fn recorded_goal() -> [f64; 2] {
    let run = RunReader::open(&fixtures().join("zstd_chunks.mcap")).unwrap();
    let goals: Vec<[f64; 2]> = run
        .messages(&Topics::default())
        .filter_map(|m| match m.unwrap().msg {
            RunMessage::Goal(g) => Some([g.pose.position.x, g.pose.position.y]),
            _ => None,
        })
        .collect();
    assert!(goals.windows(2).all(|w| w[0] == w[1]), "the fixture's goal is fixed");
    goals[0]
}

#[test]
fn the_sheet_names_the_volunteer_and_the_goal_and_wins_over_the_recording() {
    let dir = tmp("ok");
    let [gx, gy] = recorded_goal();
    let text = format!(
        "file,Volunteer,goal_x,goal_y,scenario,run,condition,operator\n\
         FX/no_goal_no_meta.mcap,lab-07,{gx},{gy},exp6,1,baseline,ana\n\
         FX/rosbag2_sqlite3,lab-08,,,,2,baseline,ana\n\
         \n\
         FX/lz4_chunks.mcap,lab-09,,,exp5,3,,joan\n"
    );
    let out = dir.join("windows");
    let rep = build_from_sheet(&sheet(&dir, &text), &out, &WindowConfig::default()).unwrap();
    assert_eq!(rep.counts.runs, 3);
    assert_eq!(rep.ignored_columns, ["operator"]);
    let set = WindowSet::load(&out).unwrap();
    let vols: Vec<&str> = set.runs().iter().map(|r| r.volunteer.as_str()).collect();
    assert_eq!(vols, ["lab-07", "lab-08", "lab-09"]);
    // The sheet disagrees with the pia_run the bags carry (volunteer v01, scenario exp6): noted, the sheet wins.
    let notes = rep.notes.join("\n");
    assert!(notes.contains("lab-08") && notes.contains("v01") && notes.contains("the sheet wins"), "{notes}");
    assert!(notes.contains("scenario \"exp5\""), "{notes}");
    assert_eq!(set.runs()[2].scenario, "exp5");
    // The recording without a goal topic used the sheet's goal, and says so.
    assert!(notes.contains("no goal topic") && notes.contains("line 2"), "{notes}");
    let shown = rep.to_string();
    assert!(shown.contains("log sheet columns ignored: operator") && shown.contains("note:"), "{shown}");

    // With the recorded goal given in the sheet, the goal-less bag gives the windows of the full recording.
    let full = WindowSet::build_from_runs(&[fixtures().join("zstd_chunks.mcap")], &only_train()).unwrap();
    let one = format!("file,volunteer,goal_x,goal_y\nFX/no_goal_no_meta.mcap,v01,{gx},{gy}\n");
    build_from_sheet(&sheet(&dir, &one), &dir.join("w1"), &only_train()).unwrap();
    let from_sheet = WindowSet::load(&dir.join("w1")).unwrap();
    let all: Vec<usize> = (0..full.len()).collect();
    assert_eq!(from_sheet.len(), full.len());
    assert!(from_sheet.batch(&all).unwrap() == full.batch(&all).unwrap());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_sheets_name_the_line() {
    let dir = tmp("bad");
    let cases: &[(&str, &[&str])] = &[
        ("file,volunteer\nFX/rosbag2_mcap,a\nFX/nope.mcap,b\n", &["line 3", "nope.mcap", "does not exist"]),
        ("file,volunteer\nFX/rosbag2_mcap,\n", &["line 2", "no volunteer"]),
        ("file,volunteer,goal_x\nFX/rosbag2_mcap,a,1\n", &["line 1", "goal_x and goal_y"]),
        ("file,volunteer,goal_x,goal_y\nFX/rosbag2_mcap,a,1,\n", &["line 2", "together"]),
        ("file,volunteer,goal_x,goal_y\nFX/rosbag2_mcap,a,one,2\n", &["line 2", "goal_x", "not a number"]),
        ("file,volunteer,goal_x,goal_y\nFX/rosbag2_mcap,a,NaN,2\n", &["line 2", "not finite"]),
        ("file,volunteer\nFX/rosbag2_mcap,a\nFX/rosbag2_mcap,b\n", &["line 3", "twice"]),
        ("recording,who\nFX/rosbag2_mcap,a\n", &["line 1", "file and volunteer", "recording, who"]),
        ("file,volunteer\n", &["lists no recordings"]),
        ("file,volunteer\nFX/rosbag2_mcap,a,extra\n", &["line 2"]),
        ("file,volunteer,file\nFX/rosbag2_mcap,a,b\n", &["twice"]),
    ];
    for (text, wants) in cases {
        let e = build_from_sheet(&sheet(&dir, text), &dir.join("w"), &only_train()).unwrap_err().to_string();
        for w in *wants {
            assert!(e.contains(w), "{text:?}: {e}");
        }
        assert!(e.contains("sheet.csv"), "{e}");
    }
    // A recording with no goal topic and no goal in the sheet: the missing topic, named.
    let e = build_from_sheet(&sheet(&dir, "file,volunteer\nFX/no_goal_no_meta.mcap,a\n"), &dir.join("w"), &only_train())
        .unwrap_err()
        .to_string();
    assert!(e.contains("/pia/goal") && e.contains("no_goal_no_meta.mcap"), "{e}");
    // A sheet that is not there.
    assert!(build_from_sheet(&dir.join("none.csv"), &dir.join("w"), &only_train()).unwrap_err().to_string().contains("none.csv"));
    // Without a sheet, the bag without metadata names no volunteer and says how to give one.
    let e = WindowSet::build_from_runs(&[fixtures().join("no_goal_no_meta.mcap")], &only_train()).unwrap_err().to_string();
    assert!(e.contains("--runs-table"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}
