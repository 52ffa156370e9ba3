#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
//! Every form a ROS 2 lab records, written by tools independent of pia
//! (`fixtures/bags/make_bags.py`: Python `rosbags` 0.11 and `mcap` 1.6), read by
//! the one reader: the same recording gives the same messages in every form (and the
//! same windows: `pia-dataset`'s `bag_windows.rs`).

use pia_msgs::Topics;
use pia_recordings::*;

use crate::common::{FORMS, bag as fixture, copy_dir, tmp};

#[test]
fn every_form_reads_to_the_same_messages() {
    let topics = Topics::default();
    let mut first: Option<Vec<(u64, String, String)>> = None;
    for form in FORMS {
        let run = RunReader::open(&fixture(form)).unwrap_or_else(|e| panic!("{form}: {e}"));
        run.check_complete().unwrap_or_else(|e| panic!("{form}: {e}"));
        assert_eq!(run.message_count(), 428, "{form}");
        // The run's identity: rosbag2's custom_data (pia_run.*) or the MCAP's pia_run record.
        assert_eq!(run.metadata().map(|m| m.volunteer.as_str()), Some("v01"), "{form}");
        let msgs: Vec<(u64, String, String)> = run
            .messages(&topics)
            .map(|m| {
                let m = m.unwrap_or_else(|e| panic!("{form}: {e}"));
                (m.log_time_ns, m.topic, format!("{:?}", m.msg))
            })
            .collect();
        assert!(msgs.iter().all(|m| !m.2.starts_with("Other")), "{form}: a standard topic was not decoded");
        match &first {
            None => first = Some(msgs),
            Some(f) => assert!(*f == msgs, "{form} differs from {}", FORMS[0]),
        }
    }
    assert_eq!(RunReader::open(&fixture("rosbag2_sqlite3")).unwrap().storage(), "rosbag2 v8 (sqlite3, rosbags)");
    assert_eq!(RunReader::open(&fixture("zstd_chunks.mcap")).unwrap().storage(), "mcap");
    // A .db3 on its own (no metadata.yaml) reads too.
    let db3 = RunReader::open(&fixture("rosbag2_sqlite3/rosbag2_sqlite3.db3")).unwrap();
    assert_eq!((db3.message_count(), db3.storage()), (428, "rosbag2 sqlite3"));
    // The mcap tools' `pkg/Type` schema names are rosbag2's `pkg/msg/Type`.
    let bare = RunReader::open(&fixture("zstd_chunks.mcap")).unwrap();
    assert!(bare.topics().iter().any(|t| t.schema_name == "sensor_msgs/LaserScan"));
}

#[test]
fn broken_bags_are_named_errors() {
    let dir = tmp("broken");
    // metadata.yaml lists a split that is not there.
    let bag = dir.join("missing_split");
    copy_dir(&fixture("rosbag2_split"), &bag);
    std::fs::remove_file(bag.join("rosbag2_split_1.db3")).unwrap();
    let e = RunReader::open(&bag).unwrap_err().to_string();
    assert!(e.contains("rosbag2_split_1.db3") && e.contains("not in the folder"), "{e}");
    // A folder without metadata.yaml.
    let e = RunReader::open(&dir).unwrap_err().to_string();
    assert!(e.contains("metadata.yaml"), "{e}");
    // metadata.yaml that is not YAML of a bag.
    let bad = dir.join("bad_yaml");
    copy_dir(&fixture("rosbag2_mcap"), &bad);
    std::fs::write(bad.join("metadata.yaml"), "rosbag2_bagfile_information: [1, 2").unwrap();
    let e = RunReader::open(&bad).unwrap_err().to_string();
    assert!(e.contains("metadata.yaml") && e.contains("not rosbag2 metadata"), "{e}");
    // A split path that leaves the folder is refused, not followed.
    let text = std::fs::read_to_string(fixture("rosbag2_mcap/metadata.yaml")).unwrap();
    std::fs::write(bad.join("metadata.yaml"), text.replace("- rosbag2_mcap.mcap", "- ../../etc/passwd")).unwrap();
    let e = RunReader::open(&bad).unwrap_err().to_string();
    assert!(e.contains("outside"), "{e}");
    // A split inside the folder that is a link to a device (or a pipe): refused by
    // what it is, never read for ever.
    std::os::unix::fs::symlink("/dev/zero", bad.join("zero.mcap")).unwrap();
    std::fs::write(bad.join("metadata.yaml"), text.replace("- rosbag2_mcap.mcap", "- zero.mcap")).unwrap();
    let e = RunReader::open(&bad).unwrap_err();
    assert!(matches!(&e, ReadError::File(pia_files::FileError::NotAFile { .. })), "{e:?}");
    assert!(e.to_string().contains("zero.mcap: is a device"), "{e}");
    // metadata.yaml itself a link to a device.
    std::fs::remove_file(bad.join("metadata.yaml")).unwrap();
    std::os::unix::fs::symlink("/dev/zero", bad.join("metadata.yaml")).unwrap();
    assert!(RunReader::open(&bad).unwrap_err().to_string().contains("metadata.yaml: is a device"));
    std::fs::remove_file(bad.join("metadata.yaml")).unwrap();
    // Storage named wrongly in metadata.yaml.
    std::fs::write(bad.join("metadata.yaml"), text.replace("storage_identifier: mcap", "storage_identifier: sqlite3")).unwrap();
    let e = RunReader::open(&bad).unwrap_err().to_string();
    assert!(e.contains("sqlite3") && e.contains("rosbag2_mcap.mcap"), "{e}");
    std::fs::write(bad.join("metadata.yaml"), text.replace("storage_identifier: mcap", "storage_identifier: parquet")).unwrap();
    assert!(RunReader::open(&bad).unwrap_err().to_string().contains("parquet"));
    // A .db3 cut short: what was read before the damage is kept, and it says so.
    let db = std::fs::read(fixture("rosbag2_sqlite3/rosbag2_sqlite3.db3")).unwrap();
    for cut in [db.len() / 2, db.len() - 100, 4096 + 10] {
        let f = dir.join(format!("cut{cut}.db3"));
        std::fs::write(&f, &db[..cut]).unwrap();
        match RunReader::open(&f) {
            Ok(run) => {
                // Never more than was written, and never called complete.
                assert!(run.message_count() <= 428, "cut at {cut}: {} messages", run.message_count());
                let e = run.check_complete().unwrap_err().to_string();
                assert!(e.contains("truncated or damaged"), "cut at {cut}: {e}");
            }
            Err(e) => assert!(e.to_string().contains(&format!("cut{cut}.db3")), "{e}"),
        }
    }
    // Not an SQLite file at all, named .db3; an empty file.
    std::fs::write(dir.join("x.db3"), b"hello").unwrap();
    assert!(matches!(RunReader::open(&dir.join("x.db3")), Err(ReadError::NotMcap)));
    std::fs::write(dir.join("empty.mcap"), b"").unwrap();
    assert!(
        RunReader::open(&dir.join("empty.mcap")).is_err() || !RunReader::open(&dir.join("empty.mcap")).unwrap().is_complete()
    );
    // A zstd chunk whose bytes are damaged: the complete chunks before it are kept.
    let mut z = std::fs::read(fixture("zstd_chunks.mcap")).unwrap();
    let mid = z.len() / 2;
    for b in &mut z[mid..mid + 64] {
        *b ^= 0x5a;
    }
    let run = RunReader::from_bytes(z).unwrap();
    assert!(run.message_count() < 428 && run.check_complete().is_err());
    // A bag whose message-level compression is not zstd frames.
    let mz = dir.join("msgz");
    copy_dir(&fixture("rosbag2_mcap"), &mz);
    let t = std::fs::read_to_string(mz.join("metadata.yaml")).unwrap();
    std::fs::write(
        mz.join("metadata.yaml"),
        t.replace("compression_format: ''", "compression_format: zstd")
            .replace("compression_mode: ''", "compression_mode: message"),
    )
    .unwrap();
    let e = chain(&RunReader::open(&mz).unwrap_err());
    assert!(e.contains("zstd") && e.contains("rosbag2_mcap.mcap"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// An error and its sources, as `{:#}` prints them.
fn chain(e: &dyn std::error::Error) -> String {
    let mut out = e.to_string();
    let mut cur = e.source();
    while let Some(s) = cur {
        out.push_str(": ");
        out.push_str(&s.to_string());
        cur = s.source();
    }
    out
}
