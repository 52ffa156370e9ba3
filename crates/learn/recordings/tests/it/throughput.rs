#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
//! Write and read throughput of a typical run (a measurement, not a check):
//!
//! ```sh
//! cargo test -p pia-dataset --release --test throughput -- --ignored --nocapture
//! ```

use crate::common;

use std::io::Cursor;
use std::time::Instant;

use common::*;
use pia_msgs::*;
use pia_recordings::*;

/// `seconds` of a typical run, in time order: LaserScan (666 ranges) at 10 Hz;
/// wrist F/T, odometry and /tf at 50 Hz; cmd_vel, env_force, prediction,
/// robot and human poses, diagnostics at 10 Hz.
fn typical(topics: &Topics, seconds: u64) -> Vec<Stamped> {
    let mut out = Vec::new();
    let base = one_of_each(topics, 0, 0);
    let find = |topic: &str| base.iter().find(|s| s.topic == topic).unwrap().msg.clone();
    for k in 0..seconds * 50 {
        let t = k * 20 * MS;
        let i = k as u32;
        for topic in [&topics.wrist_ft, &topics.odom, &topics.tf] {
            out.push(Stamped { log_time_ns: t, topic: topic.clone(), msg: find(topic) });
        }
        if k % 5 == 0 {
            out.push(Stamped { log_time_ns: t, topic: topics.scan.clone(), msg: RunMessage::Scan(scan(t, i, 666)) });
            for topic in [
                &topics.cmd_vel,
                &topics.env_force,
                &topics.prediction,
                &topics.robot_pose,
                &topics.human_pose,
                &topics.diagnostics,
            ] {
                out.push(Stamped { log_time_ns: t, topic: topic.clone(), msg: find(topic) });
            }
        }
    }
    out
}

#[test]
#[ignore = "a measurement; run in release with --ignored --nocapture"]
fn write_and_read_throughput() {
    let topics = Topics::default();
    let seconds = 600;
    let run = typical(&topics, seconds);

    // In memory.
    let start = Instant::now();
    let mut rec = Recorder::new(Cursor::new(Vec::new()), &meta(), RecorderOptions::default()).unwrap();
    for s in &run {
        write(&mut rec, s);
    }
    let (stats, file) = rec.finish_into_inner().unwrap();
    let write_s = start.elapsed().as_secs_f64();
    let bytes = file.into_inner();

    // To a file.
    let path = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("throughput.mcap");
    let start = Instant::now();
    let mut rec = Recorder::create(&path, &meta(), RecorderOptions::default()).unwrap();
    for s in &run {
        write(&mut rec, s);
    }
    rec.finish().unwrap();
    let file_s = start.elapsed().as_secs_f64();

    // Read back and decode every message.
    let start = Instant::now();
    let reader = RunReader::from_bytes(bytes.clone()).unwrap();
    let decoded = reader.messages(&topics).filter(Result::is_ok).count();
    let read_s = start.elapsed().as_secs_f64();
    assert_eq!(decoded, run.len());

    let mb = stats.file_bytes as f64 / 1e6;
    println!(
        "typical run: {seconds} s, {} messages, {:.1} MB file ({:.1} MB CDR), {:.2} MB/s of run time, {} chunks",
        stats.messages,
        mb,
        stats.bytes as f64 / 1e6,
        mb / seconds as f64,
        reader.complete_chunks()
    );
    println!(
        "write to memory: {write_s:.3} s = {:.0} MB/s, {:.0}x real time; to a file: {file_s:.3} s = {:.0} MB/s",
        mb / write_s,
        seconds as f64 / write_s,
        mb / file_s
    );
    println!("read + decode all: {read_s:.3} s = {:.0} MB/s", mb / read_s);
}
