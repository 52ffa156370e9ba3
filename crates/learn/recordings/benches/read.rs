//! Reading a recording, in file bytes per second (the goal: ≥ 300 MB/s):
//! eight simulated runs in one recording (pia's own MCAP, every topic the lab records and pia's),
//! stored as uncompressed MCAP, zstd-chunked MCAP (written by the `mcap` crate, as
//! Foxglove and the mcap CLI write it), rosbag2 sqlite3 (`.db3` with rosbag2's
//! tables) and a rosbag2 folder around it; `RunReader::open` and then every message
//! decoded.
//!
//! ```sh
//! cargo bench -p pia-recordings --bench read
//! ```
#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use std::collections::BTreeMap;
use std::hint::black_box;
use std::io::Cursor;
use std::path::{Path, PathBuf};

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use pia_msgs::Topics;
use pia_recordings::{Recorder, RecorderOptions, RunMetadata, RunReader};
use pia_sim::{Condition, EpisodeOptions, RunCondition, RunId, Scenario, TraitRanges, cohort, run_episode};

/// Eight simulated runs of Exp. 6 one after the other (log times shifted), as one
/// recording of a session: about 9 MB, the size where chunking matters.
fn simulated_run() -> Vec<u8> {
    let scn = Scenario::load("6").unwrap();
    let cond = RunCondition::resolve(Condition::Paper, &scn);
    let opts = EpisodeOptions { timeout_s: Some(120.0), ..EpisodeOptions::default() };
    let topics = Topics::default();
    let vols = cohort(8, 5, &TraitRanges::default()).unwrap();
    let meta = RunMetadata {
        scenario: scn.name.clone(),
        volunteer: "session".into(),
        condition: "exp6".into(),
        seed: 3,
        ..Default::default()
    };
    let mut rec = Recorder::new(Cursor::new(Vec::new()), &meta, RecorderOptions::for_topics(&topics)).unwrap();
    let mut offset = 0u64;
    for v in &vols {
        let id = RunId { volunteer: v.id.clone(), condition: cond.label(&scn), seed: 3 };
        let mut last = 0;
        run_episode(&scn, v, &cond, &id, &opts, None, &mut |t, m| {
            last = last.max(t);
            rec.write_run(&topics, offset + t, &m).unwrap();
        })
        .unwrap();
        offset += last + 1_000_000_000;
    }
    rec.finish_into_inner().unwrap().1.into_inner()
}

/// `(topic, schema name, schema text, log time, data)` of every message.
type Raw = (String, String, Vec<u8>, u64, Vec<u8>);

fn raw_messages(mcap_bytes: &[u8]) -> Vec<Raw> {
    mcap::MessageStream::new(mcap_bytes)
        .unwrap()
        .map(|m| {
            let m = m.unwrap();
            let schema = m.channel.schema.as_ref().unwrap();
            (m.channel.topic.clone(), schema.name.clone(), schema.data.to_vec(), m.log_time, m.data.to_vec())
        })
        .collect()
}

fn zstd_mcap(raw: &[Raw]) -> Vec<u8> {
    let mut w = mcap::WriteOptions::new()
        .compression(Some(mcap::Compression::Zstd))
        .profile("ros2")
        .create(Cursor::new(Vec::new()))
        .unwrap();
    let mut channels: BTreeMap<String, u16> = BTreeMap::new();
    for (topic, schema, text, t, data) in raw {
        let id = match channels.get(topic) {
            Some(id) => *id,
            None => {
                let sid = w.add_schema(schema, "ros2msg", text).unwrap();
                let id = w.add_channel(sid, topic, "cdr", &BTreeMap::new()).unwrap();
                channels.insert(topic.clone(), id);
                id
            }
        };
        let header = mcap::records::MessageHeader { channel_id: id, sequence: 0, log_time: *t, publish_time: *t };
        w.write_to_known_channel(&header, data).unwrap();
    }
    w.finish().unwrap();
    w.into_inner().into_inner()
}

fn db3(raw: &[Raw], path: &Path) {
    let _ = std::fs::remove_file(path);
    let conn = rusqlite::Connection::open(path).unwrap();
    conn.execute_batch(
        "CREATE TABLE topics(id INTEGER PRIMARY KEY, name TEXT NOT NULL, type TEXT NOT NULL, \
         serialization_format TEXT NOT NULL, offered_qos_profiles TEXT NOT NULL);
         CREATE TABLE messages(id INTEGER PRIMARY KEY, topic_id INTEGER NOT NULL, timestamp INTEGER NOT NULL, data BLOB NOT NULL);
         CREATE INDEX timestamp_idx ON messages (timestamp ASC);",
    )
    .unwrap();
    let mut ids: BTreeMap<String, i64> = BTreeMap::new();
    let tx = conn.unchecked_transaction().unwrap();
    for (topic, schema, _, t, data) in raw {
        let n = ids.len() as i64 + 1;
        let id = *ids.entry(topic.clone()).or_insert_with(|| {
            tx.execute("INSERT INTO topics VALUES (?1, ?2, ?3, 'cdr', '')", rusqlite::params![n, topic, schema]).unwrap();
            n
        });
        tx.execute("INSERT INTO messages(topic_id, timestamp, data) VALUES (?1, ?2, ?3)", rusqlite::params![id, *t as i64, data])
            .unwrap();
    }
    tx.commit().unwrap();
}

fn bench(c: &mut Criterion) {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("read-bench");
    std::fs::create_dir_all(&dir).unwrap();
    let plain = simulated_run();
    let raw = raw_messages(&plain);
    let forms: Vec<(&str, PathBuf)> = {
        let p = dir.join("run.mcap");
        std::fs::write(&p, &plain).unwrap();
        let z = dir.join("run_zstd.mcap");
        std::fs::write(&z, zstd_mcap(&raw)).unwrap();
        let bag = dir.join("bag");
        std::fs::create_dir_all(&bag).unwrap();
        let d = bag.join("bag_0.db3");
        db3(&raw, &d);
        std::fs::write(
            bag.join("metadata.yaml"),
            "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: sqlite3\n  relative_file_paths:\n  - bag_0.db3\n",
        )
        .unwrap();
        vec![("mcap", p), ("mcap_zstd", z), ("sqlite3_db3", d), ("rosbag2_sqlite3_folder", bag)]
    };
    let topics = Topics::default();
    let mut g = c.benchmark_group("read");
    g.sample_size(20);
    for (name, path) in &forms {
        let bytes: u64 = if path.is_dir() {
            std::fs::read_dir(path).unwrap().map(|e| e.unwrap().metadata().unwrap().len()).sum()
        } else {
            std::fs::metadata(path).unwrap().len()
        };
        eprintln!("{name}: {bytes} bytes, {} messages", raw.len());
        g.throughput(Throughput::Bytes(bytes));
        g.bench_function(format!("open/{name}"), |b| b.iter(|| black_box(RunReader::open(path).unwrap().message_count())));
        g.bench_function(format!("open_and_decode/{name}"), |b| {
            b.iter(|| {
                let run = RunReader::open(path).unwrap();
                black_box(run.messages(&topics).filter(Result::is_ok).count())
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
