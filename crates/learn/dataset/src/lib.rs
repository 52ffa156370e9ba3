//! pia's run logs (one ROS 2 MCAP file per run, written and read back with named errors) and the training windows built from them.
//!
//! The recording half of the crate:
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
//!   (`crates/learn/dataset/tests/fixtures/mcap-conformance/`: 416 of 416 files, both ways).
//!
//! Foxglove opens the files as they are (`cdr` + `ros2msg`).
//!
//! The learning half: training windows in the layout of the authors' public
//! human-force dataset (10 Hz; 20 past frames of a 100 × 100 local occupancy
//! grid, human force, SFM force, velocity and distance to the goal; targets
//! the next 10 frames' human force and velocity):
//!
//! - [`WindowConfig`] (serde, every key optional; [`GapPolicy`], split
//!   fractions and seed, topics, eq. 10's sensor parameters, the laser mount).
//! - [`WindowSet::build_from_runs`] reads runs onto a `dt_s` grid from the
//!   first odometry message: per grid time the scan as an occupancy grid in
//!   the base frame, the human force by eq. 10
//!   ([`eq10_human_force_at_c`](pia_forcemodel::eq10_human_force_at_c)),
//!   the environment force rotated into the base frame, odometry's twist,
//!   and the goal's distance and bearing. Gaps (a dropped scan) are dropped
//!   or repaired and counted; [`Splits`] are by volunteer, never by window;
//!   [`Normalisation`] comes from the training split alone.
//! - Frames are stored once (maps bit-packed, 1298 bytes a frame) and shared
//!   by the windows that overlap them: about 1.45 kB per window, 210 MB for
//!   the paper's 246 runs of 60 s. [`WindowSet::fill_batch`] makes the f32
//!   tensors a trainer needs; [`WindowSet::raw_past_force`] and friends
//!   serve baselines without maps.
//! - [`WindowSet::save`] / [`WindowSet::load`]: a folder with
//!   `manifest.json` ([`WindowManifest`]) and `windows.bin` (versioned by
//!   [`LAYOUT_VERSION`], magic, lengths and CRC checked).
//! - [`import_h5`] reads a file of the public dataset (pure-Rust HDF5).
//! - [`build_dir`] and [`import_h5_to_dir`] are the CLI's steps; both
//!   return a [`WindowReport`]. Every failure is a [`WindowError`].
//!
//! ```
//! use std::io::Cursor;
//!
//! use pia_dataset::{Recorder, RecorderOptions, RunMessage, RunMetadata, RunReader};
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
mod frames;
mod h5;
mod message;
mod meta;
mod pipeline;
mod qos;
mod read;
mod recompute;
mod record;
pub mod records;
mod resync;
mod sheet;
mod split;
mod sqlite;
mod store;
mod window_error;
mod window_set;
mod wire;

pub use bag::is_recording;
pub use compression::DecompressError;
pub use h5::import_h5;
pub use message::{RunMessage, Stamped};
pub use meta::{OUTCOME_METADATA, RESERVED_KEYS, RUN_METADATA, RunMetadata, RunOutcome};
pub use pia_window::{ConfigError, OdomSample, frame_scalars, rasterise, unpack_grid};
pub use pia_window::{GapPolicy, N_PUBLIC_SCALARS, N_SCALARS, SCALAR_FEATURES, Split, WINDOW_INDEX_BYTES, WindowConfig};
pub use pia_window::{MIN_STD, Normalisation};
pub use pipeline::{WindowReport, build_dir, build_from_sheet, build_from_sheet_with_maps, import_h5_to_dir};
pub use qos::{Durability, QOS_METADATA_KEY, offered_qos_profiles};
pub use read::{ReadError, RunReader, TopicInfo};
pub use record::{
    EpisodeRecorder, LIBRARY, MESSAGE_ENCODING, PROFILE, RecordError, RecordStats, Recorder, RecorderOptions, SCHEMA_ENCODING,
};
pub use resync::Skipped;
pub use sheet::{Sheet, SheetRow};
pub use split::Splits;
pub use store::{
    BINARY_FILE, DATASET_MANIFEST_FILE, LAYOUT_VERSION, MANIFEST_FILE, MAP_INDEX_DOC, MemoryUse, WindowManifest, read_manifest,
};
pub use window_error::WindowError;
pub use window_set::{Batch, Counts, RunSummary, Window, WindowSet};
