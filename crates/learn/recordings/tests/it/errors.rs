#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
//! Each way a run file can be wrong has its own named error.

use crate::common;

use std::collections::BTreeMap;
use std::io::Cursor;

use common::*;
use mcap::records::MessageHeader;
use pia_msgs::*;
use pia_recordings::*;

/// An MCAP file written with the mcap crate directly: `channels` are
/// `(topic, schema name, message encoding)`, each gets one message per
/// entry of `payloads` (channel index, log time, bytes).
fn raw_run(channels: &[(&str, &str, &str)], payloads: &[(usize, u64, Vec<u8>)]) -> Vec<u8> {
    let mut buf = Vec::new();
    {
        let mut w = mcap::WriteOptions::new().profile("ros2").create(Cursor::new(&mut buf)).unwrap();
        let ids: Vec<u16> = channels
            .iter()
            .map(|(topic, schema, encoding)| {
                let schema_id = if schema.is_empty() { 0 } else { w.add_schema(schema, "ros2msg", b"float64 x\n").unwrap() };
                w.add_channel(schema_id, topic, encoding, &BTreeMap::new()).unwrap()
            })
            .collect();
        for (seq, (channel, t, data)) in payloads.iter().enumerate() {
            let header = MessageHeader { channel_id: ids[*channel], sequence: seq as u32, log_time: *t, publish_time: *t };
            w.write_to_known_channel(&header, data).unwrap();
        }
        w.finish().unwrap();
    }
    buf
}

#[test]
fn not_an_mcap_file() {
    for bytes in [
        b"hello, world".to_vec(),
        b"#ROSBAG V2.0\n".to_vec(),
        b"{}".to_vec(),
        vec![0x89, b'P', b'N', b'G'],
        vec![0x89].into_iter().chain(*b"MCAP1\r\n").collect(),
    ] {
        let err = RunReader::from_bytes(bytes.clone()).unwrap_err();
        assert!(matches!(err, ReadError::NotMcap), "{bytes:?}: {err:?}");
        assert!(err.to_string().contains("not a recording") && err.to_string().contains("MCAP magic"), "{err}");
    }
    let path = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("not_mcap.txt");
    std::fs::write(&path, "scan,odom\n1,2\n").unwrap();
    assert!(matches!(RunReader::open(&path), Err(ReadError::NotMcap)));
}

#[test]
fn a_device_is_refused_not_read_for_ever() {
    match RunReader::open(std::path::Path::new("/dev/zero")) {
        Err(ReadError::NotAFile { path }) => assert_eq!(path, std::path::Path::new("/dev/zero")),
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_missing_file_is_io_with_its_path() {
    let path = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("no_such_run.mcap");
    match RunReader::open(&path) {
        Err(ReadError::Io { path: p, source }) => {
            assert_eq!(p, path);
            assert_eq!(source.kind(), std::io::ErrorKind::NotFound);
        }
        other => panic!("{other:?}"),
    }
    let bad_dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("no_such_dir").join("run.mcap");
    let err = Recorder::create(&bad_dir, &meta(), RecorderOptions::default()).unwrap_err();
    assert!(matches!(err, RecordError::Create { ref path, .. } if *path == bad_dir), "{err:?}");
    assert!(err.to_string().contains("run.mcap"), "{err}");
}

#[test]
fn a_missing_topic_is_named() {
    let topics = Topics::default();
    let mut rec = Recorder::new(Cursor::new(Vec::new()), &meta(), RecorderOptions::default()).unwrap();
    rec.write(&topics.cmd_vel, MS, &Twist::planar(0.1, 0.0)).unwrap();
    rec.write(&topics.odom, MS, &Odometry::default()).unwrap();
    let run = RunReader::from_bytes(rec.finish_into_inner().unwrap().1.into_inner()).unwrap();
    run.require_topics(&["/cmd_vel"]).unwrap();
    run.require_topics(&[]).unwrap();
    let err = run.require_topics(&["/cmd_vel", "/scan", "/tf"]).unwrap_err();
    match &err {
        ReadError::MissingTopic { topic, available } => {
            assert_eq!(topic, "/scan");
            assert_eq!(available, &["/cmd_vel".to_string(), "/mobile_base_controller/odom".to_string()]);
        }
        other => panic!("{other:?}"),
    }
    let text = err.to_string();
    assert!(text.contains("/scan") && text.contains("/cmd_vel"), "{text}");
}

#[test]
fn a_known_topic_with_another_schema_is_wrong_schema() {
    let scan = LaserScan::default().encode().unwrap();
    let cmd = Twist::planar(1.0, 0.0).encode().unwrap();
    let bytes = raw_run(
        &[("/scan", "sensor_msgs/msg/PointCloud2", "cdr"), ("/cmd_vel", "geometry_msgs/msg/Twist", "cdr"), ("/tf", "", "cdr")],
        &[(0, 1, scan), (1, 2, cmd.clone()), (2, 3, vec![])],
    );
    let run = RunReader::from_bytes(bytes).unwrap();
    assert!(run.is_complete());
    let items: Vec<_> = run.messages(&Topics::default()).collect();
    assert_eq!(items.len(), 3);
    match &items[0] {
        Err(ReadError::WrongSchema { topic, expected, found }) => {
            assert_eq!(
                (topic.as_str(), expected.as_str(), found.as_str()),
                ("/scan", "sensor_msgs/msg/LaserScan", "sensor_msgs/msg/PointCloud2")
            );
        }
        other => panic!("{other:?}"),
    }
    // The iteration goes on after the error.
    assert_eq!(items[1].as_ref().unwrap().msg, RunMessage::CmdVel(Twist::decode(&cmd).unwrap()));
    // A channel without a schema.
    assert!(matches!(&items[2], Err(ReadError::WrongSchema { found, .. }) if found.is_empty()));
    let text = items[0].as_ref().unwrap_err().to_string();
    assert!(text.contains("/scan") && text.contains("sensor_msgs/msg/LaserScan"), "{text}");
}

#[test]
fn garbage_cdr_is_bad_cdr_with_the_topic() {
    let good = Twist::planar(0.5, 0.0).encode().unwrap();
    let bytes = raw_run(
        &[("/cmd_vel", "geometry_msgs/msg/Twist", "cdr")],
        &[(0, 10 * MS, vec![0x00, 0x01, 0x00, 0x00, 1, 2, 3]), (0, 20 * MS, vec![0xde, 0xad]), (0, 30 * MS, good)],
    );
    let run = RunReader::from_bytes(bytes).unwrap();
    let items: Vec<_> = run.messages(&Topics::default()).collect();
    match &items[0] {
        Err(ReadError::BadCdr { topic, log_time_ns, source }) => {
            assert_eq!(topic, "/cmd_vel");
            assert_eq!(*log_time_ns, 10 * MS);
            assert!(matches!(source, CdrError::TooShort { .. }), "{source:?}");
        }
        other => panic!("{other:?}"),
    }
    assert!(matches!(&items[1], Err(ReadError::BadCdr { source: CdrError::MissingHeader { len: 2 }, .. })));
    assert!(matches!(&items[2], Ok(Stamped { msg: RunMessage::CmdVel(_), .. })));
    let text = items[0].as_ref().unwrap_err().to_string();
    assert!(text.contains("/cmd_vel") && text.contains("10000000"), "{text}");
    // Recorded through write_cdr, unchecked, the same.
    let mut rec = Recorder::new(Cursor::new(Vec::new()), &meta(), RecorderOptions::default()).unwrap();
    rec.write_cdr::<Twist>("/cmd_vel", MS, &[1, 2, 3]).unwrap();
    let run = RunReader::from_bytes(rec.finish_into_inner().unwrap().1.into_inner()).unwrap();
    assert!(matches!(run.messages(&Topics::default()).next(), Some(Err(ReadError::BadCdr { .. }))));
}

#[test]
fn another_message_encoding_is_wrong_encoding() {
    let bytes = raw_run(&[("/cmd_vel", "geometry_msgs/msg/Twist", "json")], &[(0, 1, b"{}".to_vec())]);
    let run = RunReader::from_bytes(bytes).unwrap();
    let items: Vec<_> = run.messages(&Topics::default()).collect();
    assert!(matches!(&items[..], [Err(ReadError::WrongEncoding { topic, found })] if topic == "/cmd_vel" && found == "json"));
    // Unknown topics are not decoded, so any encoding is fine there.
    let bytes = raw_run(&[("/camera", "sensor_msgs/msg/Image", "json")], &[(0, 1, b"{}".to_vec())]);
    let run = RunReader::from_bytes(bytes).unwrap();
    let items: Vec<_> = run.messages(&Topics::default()).collect();
    assert!(matches!(&items[..], [Ok(Stamped { msg: RunMessage::Other { .. }, .. })]));
    assert_eq!(run.topics()[0].message_encoding, "json");
}

#[test]
fn an_unknown_chunk_compression_is_an_mcap_error_and_a_bad_frame_is_damage() {
    // Magic, a header, and a chunk record that says zstd.
    use crate::common::{mcap_record as record, mcap_string as string};
    let mut bytes = mcap::MAGIC.to_vec();
    bytes.extend(record(0x01, &[string("ros2"), string("test")].concat()));
    let data = [1u8, 2, 3, 4];
    let mut chunk = Vec::new();
    chunk.extend(0u64.to_le_bytes());
    chunk.extend(0u64.to_le_bytes());
    chunk.extend(100u64.to_le_bytes());
    chunk.extend(0u32.to_le_bytes());
    let with = |compression: &str| {
        let mut c = chunk.clone();
        c.extend(string(compression));
        c.extend((data.len() as u64).to_le_bytes());
        c.extend(data);
        let mut b = bytes.clone();
        b.extend(record(0x06, &c));
        b
    };
    // A compression MCAP does not define is an error naming it.
    let err = RunReader::from_bytes(with("brotli")).unwrap_err();
    assert!(matches!(&err, ReadError::Mcap(text) if text.contains("brotli")), "{err:?}");
    // zstd and lz4 chunks are read; bytes that are not a frame are damage at that chunk.
    for c in ["zstd", "lz4"] {
        let run = RunReader::from_bytes(with(c)).unwrap();
        let e = run.check_complete().unwrap_err().to_string();
        assert!(e.contains("in the chunk at offset 33"), "{c}: {e}");
    }
}

#[test]
fn a_file_with_a_foreign_first_record_is_truncated_not_a_panic() {
    let mut bytes = mcap::MAGIC.to_vec();
    bytes.push(0x05);
    bytes.extend(3u64.to_le_bytes());
    bytes.extend([1, 2, 3]);
    let run = RunReader::from_bytes(bytes).unwrap();
    let err = run.check_complete().unwrap_err();
    assert!(err.to_string().contains("not a header"), "{err}");
}
