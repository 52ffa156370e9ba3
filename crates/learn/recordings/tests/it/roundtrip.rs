#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
//! Every topic survives a run file unchanged, in time order, with its
//! metadata, QoS and schema; the files are what ROS 2 tools and Foxglove read.

use crate::common;

use std::collections::BTreeMap;
use std::io::Cursor;

use common::*;
use pia_msgs::*;
use pia_recordings::*;

/// Three rounds of one message per topic, written out of time order.
fn three_rounds(topics: &Topics) -> Vec<Stamped> {
    let mut written = Vec::new();
    for (round, t) in [(2, 300 * MS), (0, 100 * MS), (1, 200 * MS)] {
        written.extend(one_of_each(topics, t, round));
    }
    written
}

#[test]
fn every_topic_round_trips_in_time_order() {
    let topics = Topics::default();
    let written = three_rounds(&topics);
    let run = RunReader::from_bytes(record(&written, RecorderOptions::default())).unwrap();
    assert!(run.is_complete());
    run.check_complete().unwrap();
    assert_eq!(run.message_count(), written.len() as u64);
    assert_eq!(run.duration_ns(), 200 * MS);

    let read: Vec<Stamped> = run.messages(&topics).collect::<Result<_, _>>().unwrap();
    let mut expected = written.clone();
    expected.sort_by_key(|s| s.log_time_ns); // stable: write order among equal times
    assert_eq!(read, expected);
    assert!(read.windows(2).all(|w| w[0].log_time_ns <= w[1].log_time_ns));
    // Every variant came back, decoded (not Other), with distinct values per round.
    for (_, topic) in topics.entries() {
        let on_topic: Vec<&Stamped> = read.iter().filter(|s| s.topic == topic).collect();
        assert_eq!(on_topic.len(), 3, "{topic}");
        assert!(on_topic.iter().all(|s| !matches!(s.msg, RunMessage::Other { .. })), "{topic}");
        assert_ne!(on_topic[0].msg, on_topic[1].msg, "{topic}");
        assert_ne!(on_topic[1].msg, on_topic[2].msg, "{topic}");
    }
    let other = read.iter().find(|s| s.topic == "/extra").unwrap();
    assert_eq!(other.msg, RunMessage::Other { topic: "/extra".into(), schema_name: "geometry_msgs/msg/Twist".into() });
}

#[test]
fn equal_log_times_keep_write_order() {
    let topics = Topics::default();
    let mut rec = Recorder::new(Cursor::new(Vec::new()), &meta(), RecorderOptions::default()).unwrap();
    rec.write(&topics.cmd_vel, 5 * MS, &Twist::planar(3.0, 0.0)).unwrap();
    for k in 0..3 {
        rec.write(&topics.cmd_vel, 2 * MS, &Twist::planar(f64::from(k), 0.0)).unwrap();
    }
    rec.write(&topics.cmd_vel, MS, &Twist::planar(-1.0, 0.0)).unwrap();
    let run = RunReader::from_bytes(rec.finish_into_inner().unwrap().1.into_inner()).unwrap();
    let got: Vec<(u64, f64)> = run
        .messages(&topics)
        .map(|m| match m.unwrap() {
            Stamped { log_time_ns, msg: RunMessage::CmdVel(t), .. } => (log_time_ns, t.linear.x),
            other => panic!("{other:?}"),
        })
        .collect();
    assert_eq!(got, [(MS, -1.0), (2 * MS, 0.0), (2 * MS, 1.0), (2 * MS, 2.0), (5 * MS, 3.0)]);
}

#[test]
fn metadata_topics_qos_and_schemas() {
    let topics = Topics::default();
    let written = three_rounds(&topics);
    let mut rec = Recorder::new(Cursor::new(Vec::new()), &meta(), RecorderOptions::default()).unwrap();
    for s in &written {
        write(&mut rec, s);
    }
    let outcome = BTreeMap::from([("outcome".to_string(), "goal".to_string()), ("duration_s".to_string(), "0.3".to_string())]);
    rec.add_metadata(OUTCOME_METADATA, &outcome).unwrap();
    let (stats, file) = rec.finish_into_inner().unwrap();
    let bytes = file.into_inner();

    // Stats.
    assert_eq!(stats.messages, written.len() as u64);
    assert_eq!(stats.per_topic.len(), 16);
    assert!(stats.per_topic.values().all(|&n| n == 3));
    assert_eq!(stats.file_bytes, bytes.len() as u64);
    assert!(stats.bytes > 0 && stats.bytes < stats.file_bytes);

    let run = RunReader::from_bytes(bytes).unwrap();
    assert_eq!(run.metadata(), Some(&meta()));
    assert_eq!(run.metadata_records()[RUN_METADATA]["seed"], "42");
    assert_eq!(run.metadata_records()[RUN_METADATA]["robot"], "tiago");
    assert_eq!(run.metadata_records()[OUTCOME_METADATA], outcome);
    assert_eq!(run.profile(), "ros2");
    assert_eq!(run.library(), LIBRARY);
    assert!(run.library().starts_with("pia-dataset "));

    let infos = run.topics();
    assert_eq!(infos.len(), 16);
    let expected_types: BTreeMap<&str, &str> = [
        (topics.scan.as_str(), "sensor_msgs/msg/LaserScan"),
        (&topics.wrist_ft, "geometry_msgs/msg/WrenchStamped"),
        (&topics.odom, "nav_msgs/msg/Odometry"),
        (&topics.cmd_vel, "geometry_msgs/msg/Twist"),
        (&topics.tf, "tf2_msgs/msg/TFMessage"),
        (&topics.tf_static, "tf2_msgs/msg/TFMessage"),
        (&topics.env_force, "geometry_msgs/msg/WrenchStamped"),
        (&topics.goal, "geometry_msgs/msg/PoseStamped"),
        (&topics.buttons, "pia_msgs/msg/ButtonCommand"),
        (&topics.prediction, "pia_msgs/msg/ForcePrediction"),
        (&topics.request, "pia_msgs/msg/IntentionRequest"),
        (&topics.human_pose, "geometry_msgs/msg/PoseStamped"),
        (&topics.robot_pose, "geometry_msgs/msg/PoseStamped"),
        (&topics.run_info, "pia_msgs/msg/RunInfo"),
        (&topics.diagnostics, "std_msgs/msg/String"),
        ("/extra", "geometry_msgs/msg/Twist"),
    ]
    .into();
    for info in &infos {
        assert_eq!(info.schema_name, expected_types[info.topic.as_str()], "{}", info.topic);
        assert_eq!(info.schema_encoding, "ros2msg");
        assert_eq!(info.message_encoding, "cdr");
        assert_eq!((info.count, info.first_ns, info.last_ns), (3, 100 * MS, 300 * MS), "{}", info.topic);
        let qos = &info.metadata[QOS_METADATA_KEY];
        assert!(qos.starts_with("- history: 1\n  depth: 10\n  reliability: 1\n"), "{qos}");
        let latched = info.topic == topics.tf_static || info.topic == topics.run_info;
        let durability = if latched { Durability::TransientLocal } else { Durability::Volatile };
        assert_eq!(*qos, offered_qos_profiles(durability), "{}", info.topic);
    }
    // Topics come sorted by name.
    assert!(infos.windows(2).all(|w| w[0].topic < w[1].topic));

    // Schema texts are pia-msgs' ros2msg texts, dependencies as MSG: sections.
    let scan = run.schema_text("sensor_msgs/msg/LaserScan").unwrap();
    assert_eq!(scan, LaserScan::schema_text());
    assert!(scan.contains(&format!("{}\nMSG: std_msgs/Header\n", "=".repeat(80))));
    assert!(scan.contains("MSG: builtin_interfaces/Time\n"));
    let odom = run.schema_text("nav_msgs/msg/Odometry").unwrap();
    assert_eq!(odom.matches("MSG: ").count(), 9);
    assert_eq!(run.schema_text("pia_msgs/msg/RunInfo").unwrap(), RunInfo::schema_text());
    assert_eq!(run.schema_text("std_msgs/msg/String").unwrap(), "string data\n");
    assert_eq!(run.schema_text("tf2_msgs/msg/TFMessage").unwrap(), TFMessage::schema_text());
    assert!(run.schema_text("sensor_msgs/LaserScan").is_none());

    run.require_topics(&[&topics.scan, &topics.wrist_ft, "/extra"]).unwrap();
}

/// What Foxglove and the ROS 2 MCAP tools check, read with the mcap crate's
/// own reader (independent of pia-dataset's).
#[test]
fn files_are_ros2_profile_mcap() {
    let topics = Topics::default();
    let written = three_rounds(&topics);
    let bytes = record(&written, RecorderOptions::default());

    let mut records = mcap::read::LinearReader::new(&bytes).unwrap();
    match records.next().unwrap().unwrap() {
        mcap::records::Record::Header(h) => {
            assert_eq!(h.profile, "ros2");
            assert_eq!(h.library, LIBRARY);
        }
        other => panic!("first record {other:?}"),
    }
    let mut count = 0;
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        count += 1;
        let channel = &message.channel;
        assert_eq!(channel.message_encoding, "cdr");
        assert!(channel.metadata.contains_key("offered_qos_profiles"));
        let schema = channel.schema.as_ref().unwrap();
        assert_eq!(schema.encoding, "ros2msg");
        let (package, rest) = schema.name.split_once("/msg/").unwrap();
        assert!(!package.is_empty() && !rest.is_empty() && !rest.contains('/'), "{}", schema.name);
        assert_eq!(message.publish_time, message.log_time);
        assert_eq!(message.data[..4], CDR_LE_HEADER);
    }
    assert_eq!(count, written.len());
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let stats = summary.stats.unwrap();
    assert_eq!(stats.message_count, written.len() as u64);
    assert_eq!(stats.channel_count, 16);
    // One schema per type: 11 types on 16 topics.
    assert_eq!(stats.schema_count, 11);
    assert_eq!(stats.metadata_count, 1);
    assert!(summary.chunk_indexes.iter().all(|c| c.compression.is_empty()));
    // Sequence numbers count per channel.
    let sequences: Vec<u32> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == topics.scan)
        .map(|m| m.sequence)
        .collect();
    assert_eq!(sequences, [0, 1, 2]);
}

#[test]
fn identical_writes_give_identical_bytes() {
    let topics = Topics::default();
    let mut written = three_rounds(&topics);
    written.extend(timeline(&topics, 3));
    let options = RecorderOptions { flush_period_ns: 500 * MS, ..RecorderOptions::default() };
    let a = record(&written, options.clone());
    let b = record(&written, options.clone());
    assert_eq!(a, b);
    // Through files too.
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR"));
    let paths = [dir.join("determinism_a.mcap"), dir.join("determinism_b.mcap")];
    for path in &paths {
        let mut rec = Recorder::create(path, &meta(), options.clone()).unwrap();
        for s in &written {
            write(&mut rec, s);
        }
        assert_eq!(rec.finish().unwrap().file_bytes, a.len() as u64);
    }
    assert_eq!(std::fs::read(&paths[0]).unwrap(), a);
    assert_eq!(std::fs::read(&paths[1]).unwrap(), a);
    let run = RunReader::open(&paths[0]).unwrap();
    assert_eq!(run.message_count(), written.len() as u64);
    // A different write order gives a different file.
    written.swap(0, 1);
    assert_ne!(record(&written, options), a);
}

#[test]
fn configured_topic_names_decode() {
    let topics = Topics { scan: "/base_scan".into(), cmd_vel: "/nav_vel".into(), ..Topics::default() };
    let written = one_of_each(&topics, 10 * MS, 4);
    let run = RunReader::from_bytes(record(&written, RecorderOptions::for_topics(&topics))).unwrap();
    let read: Vec<Stamped> = run.messages(&topics).collect::<Result<_, _>>().unwrap();
    assert_eq!(read, written);
    // Read with the default names, those two topics are not known.
    let defaults: Vec<Stamped> = run.messages(&Topics::default()).collect::<Result<_, _>>().unwrap();
    let scan = defaults.iter().find(|s| s.topic == "/base_scan").unwrap();
    assert_eq!(scan.msg, RunMessage::Other { topic: "/base_scan".into(), schema_name: "sensor_msgs/msg/LaserScan".into() });
}

#[test]
fn a_topic_keeps_its_first_type() {
    let mut rec = Recorder::new(Cursor::new(Vec::new()), &meta(), RecorderOptions::default()).unwrap();
    rec.write("/cmd_vel", MS, &Twist::planar(1.0, 0.0)).unwrap();
    let err = rec.write("/cmd_vel", 2 * MS, &LaserScan::default()).unwrap_err();
    match &err {
        RecordError::TopicTypeMismatch { topic, first, now } => {
            assert_eq!(
                (topic.as_str(), first.as_str(), now.as_str()),
                ("/cmd_vel", "geometry_msgs/msg/Twist", "sensor_msgs/msg/LaserScan")
            );
        }
        other => panic!("{other:?}"),
    }
    assert!(err.to_string().contains("/cmd_vel"), "{err}");
    let err = rec.write_cdr::<Odometry>("/cmd_vel", 3 * MS, &[0, 1, 0, 0]).unwrap_err();
    assert!(matches!(err, RecordError::TopicTypeMismatch { .. }));
    // The refused writes left nothing behind.
    rec.write("/cmd_vel", 4 * MS, &Twist::planar(2.0, 0.0)).unwrap();
    let (stats, file) = rec.finish_into_inner().unwrap();
    assert_eq!(stats.messages, 2);
    let run = RunReader::from_bytes(file.into_inner()).unwrap();
    assert_eq!(run.message_count(), 2);
    assert_eq!(run.topics().len(), 1);
}

#[test]
fn reserved_metadata_names_are_refused() {
    let mut bad = meta();
    bad.extra.insert("seed".into(), "7".into());
    let err = Recorder::new(Cursor::new(Vec::new()), &bad, RecorderOptions::default()).unwrap_err();
    assert!(matches!(err, RecordError::Reserved { what: "metadata key", ref name } if name == "seed"), "{err}");
    let mut rec = Recorder::new(Cursor::new(Vec::new()), &meta(), RecorderOptions::default()).unwrap();
    let err = rec.add_metadata(RUN_METADATA, &BTreeMap::new()).unwrap_err();
    assert!(matches!(err, RecordError::Reserved { what: "metadata record name", .. }), "{err}");
    rec.finish().unwrap();
}

#[test]
fn write_cdr_records_bytes_as_given() {
    let topics = Topics::default();
    let cmd = Twist::planar(0.4, -0.2);
    let mut rec = Recorder::new(Cursor::new(Vec::new()), &meta(), RecorderOptions::default()).unwrap();
    rec.write_cdr::<Twist>(&topics.cmd_vel, 7 * MS, &cmd.encode().unwrap()).unwrap();
    let run = RunReader::from_bytes(rec.finish_into_inner().unwrap().1.into_inner()).unwrap();
    let got: Vec<Stamped> = run.messages(&topics).collect::<Result<_, _>>().unwrap();
    assert_eq!(got, [Stamped { log_time_ns: 7 * MS, topic: topics.cmd_vel.clone(), msg: RunMessage::CmdVel(cmd) }]);
}

#[test]
fn an_empty_run_is_complete() {
    let run = RunReader::from_bytes(record(&[], RecorderOptions::default())).unwrap();
    assert!(run.is_complete());
    assert_eq!(run.message_count(), 0);
    assert_eq!(run.duration_ns(), 0);
    assert!(run.topics().is_empty());
    assert_eq!(run.metadata(), Some(&meta()));
    assert_eq!(run.messages(&Topics::default()).count(), 0);
}

#[test]
fn dropping_a_recorder_unfinished_does_not_panic() {
    let path = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("dropped.mcap");
    {
        let mut rec = Recorder::create(&path, &meta(), RecorderOptions::default()).unwrap();
        for s in timeline(&Topics::default(), 2) {
            write(&mut rec, &s);
        }
    }
    // The mcap writer finishes the file when dropped.
    let run = RunReader::open(&path).unwrap();
    assert!(run.is_complete());
    assert_eq!(run.message_count(), timeline(&Topics::default(), 2).len() as u64);
}
