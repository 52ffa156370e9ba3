//! pia's run logs: one ROS 2 MCAP file per run written as rosbag2 records it, and every
//! form a lab records read back with named errors (rosbag2 folders with MCAP or sqlite3
//! splits, file- or message-level zstd, bare MCAP with zstd or lz4 chunks, `.db3`). The
//! windows a trainer reads are built from these by `pia-dataset`.
//!
//!
//! - [`Recorder`] writes a run as ROS 2 tools record it (rosbag2's MCAP
//!   storage): header profile `ros2`, a `ros2msg` schema per message type
//!   named like `sensor_msgs/msg/LaserScan` (the text of
//!   [`RosMessage::schema_text`](pia_msgs::RosMessage::schema_text)), a
//!   `cdr` channel per topic with rosbag2's `offered_qos_profiles`, and the
//!   run's [`RunMetadata`] as the MCAP metadata record `pia_run`. Chunks are
//!   uncompressed and closed every [`RecorderOptions::flush_period_ns`] of
//!   log time, so a run cut short keeps everything up to its last flush.
//!   No clock is read: the same writes give the same bytes.
//! - [`RunReader`] reads a run back: [`RunMetadata`], the other metadata
//!   records, [`TopicInfo`] per topic, and the messages in log-time order,
//!   decoded into [`RunMessage`] by the topic names of a
//!   [`Topics`](pia_msgs::Topics). A truncated or damaged file gives every
//!   message of its complete chunks and then one [`ReadError::Truncated`];
//!   nothing panics on any input.
//!
//! - [`records`] reads any MCAP file record by record, streamed in file order or
//!   through its summary's indexes, as the MCAP conformance suite checks readers
//!   (`crates/learn/recordings/tests/fixtures/mcap-conformance/`: 416 of 416 files, both ways).
//!
//! Foxglove opens the files as they are (`cdr` + `ros2msg`).
//!
//!
//! ```
//! use std::io::Cursor;
//!
//! use pia_recordings::{Recorder, RecorderOptions, RunMessage, RunMetadata, RunReader};
//! use pia_msgs::{Topics, Twist};
//!
//! let topics = Topics::default();
//! let meta = RunMetadata { scenario: "corridor".into(), seed: 7, ..RunMetadata::default() };
//! let mut recorder = Recorder::new(Cursor::new(Vec::new()), &meta, RecorderOptions::default())?;
//! recorder.write(&topics.cmd_vel, 200_000_000, &Twist::planar(0.3, 0.0))?;
//! recorder.write(&topics.cmd_vel, 100_000_000, &Twist::planar(0.2, 0.1))?;
//! let (stats, file) = recorder.finish_into_inner()?;
//! assert_eq!(stats.messages, 2);
//!
//! let run = RunReader::from_bytes(file.into_inner())?;
//! assert_eq!(run.metadata(), Some(&meta));
//! assert_eq!(run.topics()[0].schema_name, "geometry_msgs/msg/Twist");
//! let first = run.messages(&topics).next().unwrap()?;
//! assert_eq!(first.log_time_ns, 100_000_000);
//! assert_eq!(first.msg, RunMessage::CmdVel(Twist::planar(0.2, 0.1)));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

mod bag;
mod compression;
mod framing;
mod message;
mod meta;
mod qos;
mod read;
mod record;
pub mod records;
mod resync;
mod sqlite;

pub use bag::is_recording;
pub use compression::DecompressError;
pub use message::{RunMessage, Stamped};
pub use meta::{OUTCOME_METADATA, RESERVED_KEYS, RUN_METADATA, RunMetadata, RunOutcome};
pub use qos::{Durability, QOS_METADATA_KEY, offered_qos_profiles};
pub use read::{ReadError, RunReader, TopicInfo};
pub use record::{
    EpisodeRecorder, LIBRARY, MESSAGE_ENCODING, PROFILE, RecordError, RecordStats, Recorder, RecorderOptions, SCHEMA_ENCODING,
};
pub use resync::Skipped;
