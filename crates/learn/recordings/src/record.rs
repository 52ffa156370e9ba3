//! Writing a run: [`Recorder`], one ROS 2 MCAP file per run.

use std::collections::{BTreeMap, BTreeSet};
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Metadata};
use pia_msgs::{CdrError, RosMessage, RunMessage, Topics};

use crate::meta::{OUTCOME_METADATA, RUN_METADATA, RunMetadata, RunOutcome};
use crate::qos::{Durability, QOS_METADATA_KEY, offered_qos_profiles};

/// The MCAP header profile of a run file.
pub const PROFILE: &str = "ros2";
/// The message encoding of every channel.
pub const MESSAGE_ENCODING: &str = "cdr";
/// The schema encoding of every schema.
pub const SCHEMA_ENCODING: &str = "ros2msg";
/// The MCAP header's library string.
pub const LIBRARY: &str = concat!("pia-dataset ", env!("CARGO_PKG_VERSION"));

/// One second in nanoseconds.
const SECOND_NS: u64 = 1_000_000_000;

/// Why recording failed.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The run file could not be created.
    #[error("cannot create run file {}: {source}", path.display())]
    Create {
        /// The path given.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// Writing to the file (or writer) failed.
    #[error("run file write failed: {0}")]
    Io(#[from] std::io::Error),
    /// The MCAP writer refused.
    #[error("MCAP writer: {0}")]
    Mcap(#[source] mcap::McapError),
    /// An earlier write failed, so the recorder stopped writing: the file
    /// keeps what was flushed before the failure (read it as a truncated run).
    #[error("the recorder stopped after an earlier write error; the file keeps what was flushed before it")]
    Stopped,
    /// A write in the middle of an episode failed (a full disk, a file-size limit): the
    /// episode's later messages were not recorded.
    #[error(
        "the recording stopped at t = {t_s:.2} s, after {messages} messages: {cause}; the file keeps what was flushed before it"
    )]
    StoppedAt {
        /// The log time of the message that could not be written \[s\].
        t_s: f64,
        /// Messages the recorder had taken before it.
        messages: u64,
        /// The write's error (in the message, not a `source`: said once).
        cause: Box<RecordError>,
    },
    /// A message did not encode as CDR.
    #[error("cannot encode a message for {topic}: {source}")]
    Cdr {
        /// The topic being written.
        topic: String,
        /// The encoder's error.
        source: CdrError,
    },
    /// A topic first written with one message type was written with another.
    #[error("topic {topic} carries {first}, cannot write a {now} on it")]
    TopicTypeMismatch {
        /// The topic.
        topic: String,
        /// The type of its first message.
        first: String,
        /// The type of this message.
        now: String,
    },
    /// A metadata key or record name that pia-dataset reserves.
    #[error("{what} `{name}` is reserved by pia-dataset")]
    Reserved {
        /// `"metadata key"` or `"metadata record name"`.
        what: &'static str,
        /// The name.
        name: String,
    },
}

impl From<mcap::McapError> for RecordError {
    fn from(err: mcap::McapError) -> Self {
        match err {
            mcap::McapError::Io(io) => RecordError::Io(io),
            other => RecordError::Mcap(other),
        }
    }
}

/// How a [`Recorder`] cuts chunks and which topics are latched.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecorderOptions {
    /// Close the current chunk and flush the writer when a message's log
    /// time is at least this long after the last flush (log time, ns;
    /// default 1 s). Everything written before the last flush survives a
    /// crash. 0 flushes before every message.
    pub flush_period_ns: u64,
    /// Also close a chunk once it holds more than this many bytes
    /// (default 1 MiB, mcap's default); `None`: only the flush period cuts chunks.
    pub chunk_size: Option<u64>,
    /// Topics whose offered QoS is `transient_local` (latched); all others
    /// are `volatile`. Default: the default `/tf_static` and `/pia/run_info`.
    pub transient_local_topics: BTreeSet<String>,
}

impl Default for RecorderOptions {
    fn default() -> Self {
        RecorderOptions::for_topics(&Topics::default())
    }
}

impl RecorderOptions {
    /// The defaults, with the topics of `topics` that are latched
    /// ([`TopicKind::durability`](pia_msgs::TopicKind::durability): `tf_static`, `run_info`).
    pub fn for_topics(topics: &Topics) -> Self {
        let latched = pia_msgs::TopicKind::map(topics)
            .into_iter()
            .filter(|(_, k)| k.durability() == Durability::TransientLocal)
            .map(|(topic, _)| topic)
            .collect();
        RecorderOptions {
            flush_period_ns: SECOND_NS,
            chunk_size: Some(mcap::WriteOptions::DEFAULT_CHUNK_SIZE),
            transient_local_topics: latched,
        }
    }
}

/// What a finished recording holds.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct RecordStats {
    /// Messages written.
    pub messages: u64,
    /// CDR payload bytes written (message data, without MCAP framing).
    pub bytes: u64,
    /// Messages per topic.
    pub per_topic: BTreeMap<String, u64>,
    /// Size of the whole MCAP file, bytes.
    pub file_bytes: u64,
}

/// A topic's channel, once registered.
#[derive(Debug)]
struct ChannelState {
    id: u16,
    type_name: &'static str,
    next_sequence: u32,
    messages: u64,
}

/// Records one run as a ROS 2 MCAP file: header profile `ros2`, one
/// `ros2msg` schema per message type, one `cdr` channel per topic with
/// rosbag2's `offered_qos_profiles`, the run's [`RunMetadata`] as the
/// `pia_run` metadata record, uncompressed chunks closed every
/// [`flush_period_ns`](RecorderOptions::flush_period_ns) of log time.
///
/// The same sequence of calls gives byte-identical files: no clock is read.
/// Call [`finish`](Recorder::finish) at the end; a recorder dropped without
/// it still writes the summary (the mcap writer finishes on drop) but
/// swallows any error, and never panics. After a write error the recorder
/// stops: it writes nothing more (no summary either), every later call
/// returns [`RecordError::Stopped`], and the file reads back as a truncated
/// run with everything flushed before the error.
pub struct Recorder<W: Write + Seek> {
    /// `None` once a write failed.
    writer: Option<mcap::Writer<W>>,
    options: RecorderOptions,
    schemas: BTreeMap<&'static str, u16>,
    channels: BTreeMap<String, ChannelState>,
    last_flush_ns: Option<u64>,
    newest_ns: u64,
    messages: u64,
    bytes: u64,
}

/// One episode's recording, the way every run is recorded (`pia simulate`,
/// `pia sim`, the A/B runner): the run's file with its `pia_run` record, each of the
/// episode's messages as it comes ([`record`](EpisodeRecorder::record), which cannot
/// fail in the middle of an episode: the first write error is kept, with when it came,
/// and `record` says so, so that a live lab stops the episode), then its
/// `pia_outcome` record ([`RunOutcome`]) and the summary.
#[derive(Debug)]
pub struct EpisodeRecorder {
    rec: Recorder<BufWriter<File>>,
    topics: Topics,
    error: Option<RecordError>,
}

impl EpisodeRecorder {
    /// Creates the run file at `path` for messages on `topics`.
    ///
    /// # Errors
    /// As [`Recorder::create`].
    pub fn create(path: &Path, meta: &RunMetadata, topics: &Topics) -> Result<Self, RecordError> {
        let rec = Recorder::create(path, meta, RecorderOptions::for_topics(topics))?;
        Ok(Self { rec, topics: topics.clone(), error: None })
    }

    /// Records one of the episode's messages at log time `t_ns`; false once a write has
    /// failed (this one or an earlier): it then records nothing more and
    /// [`finish`](EpisodeRecorder::finish) returns [`RecordError::StoppedAt`].
    pub fn record(&mut self, t_ns: u64, msg: &RunMessage) -> bool {
        if self.error.is_none() {
            let messages = self.rec.messages();
            if let Err(e) = self.rec.write_run(&self.topics, t_ns, msg) {
                self.error = Some(RecordError::StoppedAt { t_s: t_ns as f64 * 1e-9, messages, cause: Box::new(e) });
            }
        }
        self.error.is_none()
    }

    /// Writes the outcome record and the summary.
    ///
    /// # Errors
    /// The first error of [`record`](EpisodeRecorder::record), else as [`Recorder::finish`].
    pub fn finish(mut self, outcome: &RunOutcome) -> Result<RecordStats, RecordError> {
        if let Some(e) = self.error.take() {
            return Err(e);
        }
        self.rec.add_metadata(OUTCOME_METADATA, &outcome.to_map())?;
        self.rec.finish()
    }
}

impl<W: Write + Seek> std::fmt::Debug for Recorder<W> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recorder")
            .field("options", &self.options)
            .field("topics", &self.channels.keys().collect::<Vec<_>>())
            .field("messages", &self.messages)
            .field("bytes", &self.bytes)
            .finish_non_exhaustive()
    }
}

impl Recorder<BufWriter<File>> {
    /// Creates (or truncates) the run file at `path` and writes its header
    /// and `pia_run` record.
    ///
    /// # Errors
    /// [`RecordError::Create`] if the file cannot be created; as [`Recorder::new`].
    pub fn create(path: &Path, meta: &RunMetadata, options: RecorderOptions) -> Result<Self, RecordError> {
        let file = File::create(path).map_err(|source| RecordError::Create { path: path.to_owned(), source })?;
        Recorder::new(BufWriter::new(file), meta, options)
    }
}

impl<W: Write + Seek> Recorder<W> {
    /// Starts a run on `writer`: magic, header, the `pia_run` record.
    ///
    /// # Errors
    /// [`RecordError::Reserved`] if `meta.extra` uses one of the fixed keys;
    /// [`RecordError::Io`] / [`RecordError::Mcap`] if writing fails.
    pub fn new(writer: W, meta: &RunMetadata, options: RecorderOptions) -> Result<Self, RecordError> {
        if let Some(key) = meta.reserved_extra_key() {
            return Err(RecordError::Reserved { what: "metadata key", name: key.to_owned() });
        }
        let writer = mcap::WriteOptions::new()
            .profile(PROFILE)
            .library(LIBRARY)
            .compression(None)
            .chunk_size(options.chunk_size)
            .create(writer)?;
        let mut recorder = Recorder {
            writer: Some(writer),
            options,
            schemas: BTreeMap::new(),
            channels: BTreeMap::new(),
            last_flush_ns: None,
            newest_ns: 0,
            messages: 0,
            bytes: 0,
        };
        let run = Metadata { name: RUN_METADATA.to_owned(), metadata: meta.to_map() };
        recorder.mcap(|w| w.write_metadata(&run))?;
        Ok(recorder)
    }

    /// Writes `msg` on `topic` at `log_time_ns` (publish time = log time):
    /// CDR-encodes it, registers the type's schema and the topic's channel
    /// on first use, and flushes first when the flush period has passed.
    ///
    /// # Errors
    /// [`RecordError::Cdr`] if it does not encode; as [`Recorder::write_cdr`].
    pub fn write<M: RosMessage>(&mut self, topic: &str, log_time_ns: u64, msg: &M) -> Result<(), RecordError> {
        self.check_type::<M>(topic)?;
        let cdr = msg.encode().map_err(|source| RecordError::Cdr { topic: topic.to_owned(), source })?;
        self.write_cdr::<M>(topic, log_time_ns, &cdr)
    }

    /// Writes a typed message on its topic under `topics` (the simulator's and the
    /// live recorder's entry point).
    ///
    /// # Errors
    /// As [`Recorder::write`]; a [`RunMessage::Other`] cannot be written.
    pub fn write_run(&mut self, topics: &Topics, log_time_ns: u64, msg: &RunMessage) -> Result<(), RecordError> {
        let topic = msg.topic(topics).to_owned();
        match msg {
            RunMessage::Scan(m) => self.write(&topic, log_time_ns, m),
            RunMessage::WristFt(m) | RunMessage::EnvForce(m) => self.write(&topic, log_time_ns, m),
            RunMessage::Odom(m) => self.write(&topic, log_time_ns, m.as_ref()),
            RunMessage::CmdVel(m) => self.write(&topic, log_time_ns, m),
            RunMessage::Tf(m) | RunMessage::TfStatic(m) => self.write(&topic, log_time_ns, m),
            RunMessage::Goal(m) | RunMessage::HumanPose(m) | RunMessage::RobotPose(m) => self.write(&topic, log_time_ns, m),
            RunMessage::Buttons(m) => self.write(&topic, log_time_ns, m),
            RunMessage::Prediction(m) => self.write(&topic, log_time_ns, m),
            RunMessage::Request(m) => self.write(&topic, log_time_ns, m),
            RunMessage::RunInfo(m) => self.write(&topic, log_time_ns, m),
            RunMessage::Diagnostics(m) => self.write(&topic, log_time_ns, m),
            RunMessage::Other { .. } => {
                Err(RecordError::Cdr { topic, source: CdrError::Unsupported("an undecoded message cannot be recorded") })
            }
        }
    }

    /// Writes CDR bytes that are already encoded (e.g. a payload received
    /// from zenoh-bridge-ros2dds) as a message of type `M`. The bytes are
    /// not checked.
    ///
    /// # Errors
    /// [`RecordError::TopicTypeMismatch`] if `topic` was first written with
    /// another type; [`RecordError::Io`] / [`RecordError::Mcap`] if writing
    /// fails (the recorder then stops); [`RecordError::Stopped`] after that.
    pub fn write_cdr<M: RosMessage>(&mut self, topic: &str, log_time_ns: u64, cdr: &[u8]) -> Result<(), RecordError> {
        self.check_type::<M>(topic)?;
        match self.last_flush_ns {
            None => self.last_flush_ns = Some(log_time_ns),
            Some(last) if log_time_ns >= last.saturating_add(self.options.flush_period_ns) => {
                self.mcap(mcap::Writer::flush)?;
                self.last_flush_ns = Some(log_time_ns);
            }
            Some(_) => {}
        }
        let (channel_id, sequence) = match self.channels.get(topic) {
            Some(channel) => (channel.id, channel.next_sequence),
            None => (self.register::<M>(topic)?, 0),
        };
        let header = MessageHeader { channel_id, sequence, log_time: log_time_ns, publish_time: log_time_ns };
        self.mcap(|w| w.write_to_known_channel(&header, cdr))?;
        if let Some(channel) = self.channels.get_mut(topic) {
            channel.next_sequence = sequence.wrapping_add(1);
            channel.messages += 1;
        }
        self.messages += 1;
        self.bytes += cdr.len() as u64;
        self.newest_ns = self.newest_ns.max(log_time_ns);
        Ok(())
    }

    /// Writes a further MCAP metadata record, e.g. [`OUTCOME_METADATA`](crate::OUTCOME_METADATA)
    /// at the end of the run. Closes the current chunk (not a flush of the writer).
    ///
    /// # Errors
    /// [`RecordError::Reserved`] for the name `pia_run`; [`RecordError::Io`] /
    /// [`RecordError::Mcap`] if writing fails.
    pub fn add_metadata(&mut self, name: &str, map: &BTreeMap<String, String>) -> Result<(), RecordError> {
        if name == RUN_METADATA {
            return Err(RecordError::Reserved { what: "metadata record name", name: name.to_owned() });
        }
        let record = Metadata { name: name.to_owned(), metadata: map.clone() };
        self.mcap(|w| w.write_metadata(&record))
    }

    /// Closes the current chunk and flushes the writer now: a crash-safety
    /// point outside the flush period (the period restarts at the newest
    /// log time written).
    ///
    /// # Errors
    /// [`RecordError::Io`] / [`RecordError::Mcap`] if writing fails.
    pub fn flush(&mut self) -> Result<(), RecordError> {
        self.mcap(mcap::Writer::flush)?;
        if self.messages > 0 {
            self.last_flush_ns = Some(self.newest_ns);
        }
        Ok(())
    }

    /// Messages written so far.
    pub fn messages(&self) -> u64 {
        self.messages
    }

    /// Writes the summary, footer and end magic, flushes, and returns what
    /// the file holds.
    ///
    /// # Errors
    /// [`RecordError::Io`] / [`RecordError::Mcap`] if writing fails.
    pub fn finish(self) -> Result<RecordStats, RecordError> {
        self.finish_into_inner().map(|(stats, _)| stats)
    }

    /// As [`finish`](Recorder::finish), and hands back the writer (e.g. the
    /// `Cursor<Vec<u8>>` of an in-memory run).
    ///
    /// # Errors
    /// [`RecordError::Io`] / [`RecordError::Mcap`] if writing fails.
    pub fn finish_into_inner(self) -> Result<(RecordStats, W), RecordError> {
        let Recorder { writer, channels, messages, bytes, .. } = self;
        let mut writer = writer.ok_or(RecordError::Stopped)?;
        if let Err(err) = writer.finish() {
            drop(writer.into_inner());
            return Err(err.into());
        }
        let mut inner = writer.into_inner();
        inner.flush()?;
        let file_bytes = inner.stream_position()?;
        let per_topic = channels.into_iter().map(|(topic, channel)| (topic, channel.messages)).collect();
        Ok((RecordStats { messages, bytes, per_topic, file_bytes }, inner))
    }

    /// Runs one mcap writer call; on an error, stops the recorder: the
    /// writer is taken apart so that nothing (not even the summary its drop
    /// would write) follows the failed write.
    fn mcap<T>(&mut self, op: impl FnOnce(&mut mcap::Writer<W>) -> mcap::McapResult<T>) -> Result<T, RecordError> {
        let writer = self.writer.as_mut().ok_or(RecordError::Stopped)?;
        match op(writer) {
            Ok(value) => Ok(value),
            Err(err) => {
                if let Some(writer) = self.writer.take() {
                    drop(writer.into_inner());
                }
                Err(err.into())
            }
        }
    }

    /// [`RecordError::TopicTypeMismatch`] if `topic` has a channel of another type.
    fn check_type<M: RosMessage>(&self, topic: &str) -> Result<(), RecordError> {
        match self.channels.get(topic) {
            Some(channel) if channel.type_name != M::TYPE_NAME => Err(RecordError::TopicTypeMismatch {
                topic: topic.to_owned(),
                first: channel.type_name.to_owned(),
                now: M::TYPE_NAME.to_owned(),
            }),
            _ => Ok(()),
        }
    }

    /// Adds `M`'s schema (once per type) and `topic`'s channel.
    fn register<M: RosMessage>(&mut self, topic: &str) -> Result<u16, RecordError> {
        let schema_id = match self.schemas.get(M::TYPE_NAME) {
            Some(&id) => id,
            None => {
                let text = M::schema_text();
                let id = self.mcap(|w| w.add_schema(M::TYPE_NAME, SCHEMA_ENCODING, text.as_bytes()))?;
                self.schemas.insert(M::TYPE_NAME, id);
                id
            }
        };
        let durability =
            if self.options.transient_local_topics.contains(topic) { Durability::TransientLocal } else { Durability::Volatile };
        let metadata = BTreeMap::from([(QOS_METADATA_KEY.to_owned(), offered_qos_profiles(durability))]);
        let id = self.mcap(|w| w.add_channel(schema_id, topic, MESSAGE_ENCODING, &metadata))?;
        self.channels.insert(topic.to_owned(), ChannelState { id, type_name: M::TYPE_NAME, next_sequence: 0, messages: 0 });
        Ok(id)
    }
}
