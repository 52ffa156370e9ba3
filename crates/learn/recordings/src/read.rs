//! Reading a run back: [`RunReader`].

use crate::compression::DecompressError;
use std::collections::BTreeMap;
use std::path::PathBuf;

use mcap::MAGIC;
use pia_msgs::{CdrError, Topics};

use crate::framing;
use crate::message::{RunMessage, Stamped, TopicKind};
use crate::meta::{RUN_METADATA, RunMetadata};
use crate::record::MESSAGE_ENCODING;

mod load;
use load::Stop;

/// Why a run could not be read (or one of its messages decoded).
#[derive(Debug, thiserror::Error)]
pub enum ReadError {
    /// The file could not be read.
    #[error("cannot read run file {}: {source}", path.display())]
    Io {
        /// The path given.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// The path is neither a regular file nor a folder (a device, a pipe, a socket).
    #[error("{}: not a regular file or a rosbag2 folder", path.display())]
    NotAFile {
        /// The path.
        path: PathBuf,
    },
    /// A file of the recording (a split, `metadata.yaml`) that is not a regular
    /// file or is larger than pia reads whole.
    #[error(transparent)]
    File(#[from] pia_files::FileError),
    /// The bytes do not start with the MCAP magic.
    #[error("not a recording: it does not start with the MCAP magic (89 4d 43 41 50 30 0d 0a), an SQLite header or a zstd frame")]
    NotMcap,
    /// A rosbag2 folder (or one of its files) that cannot be read as its
    /// `metadata.yaml` describes it.
    #[error("rosbag2 {}: {reason}", path.display())]
    Bag {
        /// The folder, its `metadata.yaml`, or the split file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A rosbag2 folder's `metadata.yaml` that is not rosbag2 metadata.
    #[error("rosbag2 {}: not rosbag2 metadata: {source}", path.display())]
    BagMetadata {
        /// The `metadata.yaml`.
        path: PathBuf,
        /// What the YAML parser said.
        #[source]
        source: serde_yaml::Error,
    },
    /// An sqlite3 storage file whose database SQLite refuses.
    #[error("sqlite3 storage {}: {what}: {source}", path.display())]
    SqliteDb {
        /// The file.
        path: PathBuf,
        /// What was being done.
        what: &'static str,
        /// What SQLite said.
        #[source]
        source: Box<rusqlite::Error>,
    },
    /// An sqlite3 storage file (`.db3`) that cannot be opened or has no topics.
    #[error("sqlite3 storage {}: {reason}", path.display())]
    Sqlite {
        /// The file.
        path: PathBuf,
        /// What SQLite or pia said.
        reason: String,
    },
    /// A compressed file or message that does not inflate.
    #[error(
        "{}{}: cannot be decompressed",
        path.display(),
        message.map(|(i, t)| format!(": message {i} (log time {t} ns)")).unwrap_or_default()
    )]
    Decompress {
        /// The file.
        path: PathBuf,
        /// For message-level compression: the message's index and log time (ns).
        message: Option<(usize, u64)>,
        /// The codec's reason.
        #[source]
        source: DecompressError,
    },
    /// A well-formed MCAP feature this reader does not handle (compressed chunks).
    #[error("MCAP: {0}")]
    Mcap(String),
    /// The file ends early or is damaged: its writer died (no summary or
    /// footer, a chunk cut short) or bytes were changed. Every message of
    /// the complete chunks before the damage was recovered; the messages
    /// iterator ends with this error.
    #[error(
        "run file is truncated or damaged: {detail}; recovered {messages_recovered} messages from {complete_chunks} complete chunks"
    )]
    Truncated {
        /// Chunks read whole, CRC checked.
        complete_chunks: u64,
        /// Messages recovered (all topics).
        messages_recovered: u64,
        /// What was wrong, and where.
        detail: String,
    },
    /// A topic that must be in the run has no messages.
    #[error("run has no messages on {topic}; topics with messages: [{}]", available.join(", "))]
    MissingTopic {
        /// The topic asked for.
        topic: String,
        /// The topics that do have messages.
        available: Vec<String>,
    },
    /// A known topic's channel has another schema than its type.
    #[error("{topic} carries schema {found:?}, expected {expected}")]
    WrongSchema {
        /// The topic.
        topic: String,
        /// The schema name its configured role needs.
        expected: String,
        /// The channel's schema name (empty when it has none).
        found: String,
    },
    /// A known topic's channel is not CDR-encoded.
    #[error("{topic} has message encoding {found:?}, expected cdr")]
    WrongEncoding {
        /// The topic.
        topic: String,
        /// The channel's message encoding.
        found: String,
    },
    /// A message's CDR bytes do not decode as its topic's type.
    #[error("message on {topic} at log time {log_time_ns} ns does not decode: {source}")]
    BadCdr {
        /// The topic.
        topic: String,
        /// Its log time, ns.
        log_time_ns: u64,
        /// The decoder's error.
        source: CdrError,
    },
}

/// One topic of a run: its channel and the messages on it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicInfo {
    /// The topic.
    pub topic: String,
    /// The channel's schema name, e.g. `sensor_msgs/msg/LaserScan` (empty when none).
    pub schema_name: String,
    /// The schema's encoding, `ros2msg` for pia's runs (empty when none).
    pub schema_encoding: String,
    /// The channel's message encoding, `cdr` for pia's runs.
    pub message_encoding: String,
    /// The channel's metadata (`offered_qos_profiles`, ...).
    pub metadata: BTreeMap<String, String>,
    /// Messages recovered on the topic.
    pub count: u64,
    /// Log time of the first of them, ns (0 when `count` is 0).
    pub first_ns: u64,
    /// Log time of the last of them, ns (0 when `count` is 0).
    pub last_ns: u64,
}

/// One topic of a table-based storage (sqlite3), as [`RunReader::from_tables`] takes it.
#[derive(Debug, Clone)]
pub(crate) struct TableTopic {
    /// The channel id the messages refer to (1-based).
    pub(crate) id: u16,
    pub(crate) name: String,
    pub(crate) type_name: String,
    pub(crate) encoding: String,
    pub(crate) metadata: BTreeMap<String, String>,
    /// `(encoding, text)` of the type's definition, when the storage has it.
    pub(crate) definition: Option<(String, Vec<u8>)>,
}

/// `pkg/Type` (the mcap tools' schema names) as `pkg/msg/Type` (rosbag2's).
pub(crate) fn normalise_type_name(name: &str) -> std::borrow::Cow<'_, str> {
    let mut parts = name.split('/');
    match (parts.next(), parts.next(), parts.next()) {
        (Some(pkg), Some(ty), None) if !pkg.is_empty() && !ty.is_empty() => format!("{pkg}/msg/{ty}").into(),
        _ => name.into(),
    }
}

/// A run file read into memory: its metadata, topics and messages.
///
/// Reading never panics. A file whose writer died keeps every message of
/// its complete chunks: [`RunReader::open`] succeeds, and
/// [`messages`](RunReader::messages) yields them, then one
/// [`ReadError::Truncated`].
pub struct RunReader {
    profile: String,
    library: String,
    storage: String,
    pub(crate) schemas: BTreeMap<u16, framing::Schema>,
    pub(crate) channels: BTreeMap<u16, framing::Channel>,
    /// Sorted by log time, file order among equal times.
    pub(crate) messages: Vec<framing::Message>,
    metadata_records: BTreeMap<String, BTreeMap<String, String>>,
    /// Attachment records, in file order.
    pub(crate) attachments: Vec<framing::Attachment>,
    run: Option<RunMetadata>,
    complete_chunks: u64,
    damage: Option<String>,
    /// Damaged regions skipped while reading (the file was read on after each).
    skipped: Vec<crate::resync::Skipped>,
    /// Bytes after the end magic (ignored).
    trailing_bytes: u64,
}

impl std::fmt::Debug for RunReader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RunReader")
            .field("profile", &self.profile)
            .field("library", &self.library)
            .field("storage", &self.storage)
            .field("channels", &self.channels.len())
            .field("messages", &self.messages.len())
            .field("metadata", &self.run)
            .field("complete_chunks", &self.complete_chunks)
            .field("damage", &self.damage)
            .finish_non_exhaustive()
    }
}

impl RunReader {
    /// A run from a table-based storage: topics and `(channel id, log time, data)`.
    pub(crate) fn from_tables(
        storage: &str,
        topics: Vec<TableTopic>,
        messages: Vec<(u16, u64, Vec<u8>)>,
        damage: Option<String>,
    ) -> RunReader {
        let mut run = RunReader::empty();
        run.profile = "ros2".into();
        run.storage = storage.into();
        run.library = format!("{storage} storage");
        let mut schema_ids: BTreeMap<String, u16> = BTreeMap::new();
        for t in topics {
            let next = u16::try_from(schema_ids.len() + 1).unwrap_or(u16::MAX);
            let schema_id = *schema_ids.entry(t.type_name.clone()).or_insert(next);
            run.schemas.entry(schema_id).or_insert_with(|| {
                let (encoding, data) = t.definition.clone().unwrap_or_default();
                framing::Schema { id: schema_id, name: t.type_name.clone(), encoding, data }
            });
            run.channels.insert(
                t.id,
                framing::Channel { id: t.id, schema_id, topic: t.name, message_encoding: t.encoding, metadata: t.metadata },
            );
        }
        run.messages = messages
            .into_iter()
            .filter(|m| run.channels.contains_key(&m.0))
            .map(|(channel_id, log_time, data)| framing::Message {
                channel_id,
                sequence: 0,
                log_time,
                publish_time: log_time,
                data,
            })
            .collect();
        run.messages.sort_by_key(|m| m.log_time);
        run.damage = damage;
        run
    }

    /// The split files of one bag as one run: channels matched by topic, type and
    /// encoding across files; messages in log-time order; the first damage kept.
    pub(crate) fn merge(parts: Vec<RunReader>) -> RunReader {
        let mut run = RunReader::empty();
        let mut keys: BTreeMap<(String, String, String), u16> = BTreeMap::new();
        let mut schema_ids: BTreeMap<String, u16> = BTreeMap::new();
        for part in parts {
            if run.profile.is_empty() {
                (run.profile, run.library, run.storage) = (part.profile.clone(), part.library.clone(), part.storage.clone());
            }
            let mut remap: BTreeMap<u16, u16> = BTreeMap::new();
            for (id, ch) in &part.channels {
                let schema = part.schemas.get(&ch.schema_id).cloned();
                let name = schema.as_ref().map(|s| s.name.clone()).unwrap_or_default();
                let schema_id = match &schema {
                    None => 0,
                    Some(info) => {
                        let next = u16::try_from(schema_ids.len() + 1).unwrap_or(u16::MAX);
                        let sid = *schema_ids.entry(info.name.clone()).or_insert(next);
                        run.schemas.entry(sid).or_insert_with(|| framing::Schema { id: sid, ..info.clone() });
                        sid
                    }
                };
                let key = (ch.topic.clone(), name, ch.message_encoding.clone());
                let next = u16::try_from(keys.len() + 1).unwrap_or(u16::MAX);
                let new_id = *keys.entry(key).or_insert(next);
                run.channels.entry(new_id).or_insert_with(|| framing::Channel { id: new_id, schema_id, ..ch.clone() });
                remap.insert(*id, new_id);
            }
            run.complete_chunks += part.complete_chunks;
            if run.damage.is_none() {
                run.damage = part.damage;
            }
            run.skipped.extend(part.skipped);
            run.trailing_bytes += part.trailing_bytes;
            run.attachments.extend(part.attachments);
            for (k, v) in part.metadata_records {
                run.metadata_records.entry(k).or_insert(v);
            }
            run.messages.extend(
                part.messages
                    .into_iter()
                    .filter_map(|m| remap.get(&m.channel_id).map(|&c| framing::Message { channel_id: c, ..m })),
            );
        }
        run.messages.sort_by_key(|m| m.log_time);
        run.run = run.metadata_records.get(RUN_METADATA).and_then(RunMetadata::from_map);
        run
    }

    /// Where the run was read from (shown by `pia inspect`).
    pub(crate) fn set_origin(&mut self, storage: String) {
        self.storage = storage;
    }

    /// A rosbag2 folder's `custom_data` (`ros2 bag record --custom-data`): kept as the
    /// metadata record `rosbag2_custom_data`; keys `pia_run.<field>` give the run's
    /// [`RunMetadata`] when the files carry no `pia_run` record of their own.
    pub(crate) fn add_custom_data(&mut self, custom: BTreeMap<String, String>) {
        let mut pia: BTreeMap<String, String> =
            custom.iter().filter_map(|(k, v)| k.strip_prefix("pia_run.").map(|f| (f.to_owned(), v.clone()))).collect();
        if !pia.is_empty() && !self.metadata_records.contains_key(RUN_METADATA) {
            // A lab names the volunteer; the rest may be left out.
            for key in ["scenario", "condition", "volunteer"] {
                pia.entry(key.to_owned()).or_default();
            }
            pia.entry("seed".to_owned()).or_insert_with(|| "0".to_owned());
            self.metadata_records.insert(RUN_METADATA.to_owned(), pia);
            self.run = self.metadata_records.get(RUN_METADATA).and_then(RunMetadata::from_map);
        }
        self.metadata_records.insert("rosbag2_custom_data".to_owned(), custom);
    }

    /// Replaces every message's bytes by `f` of them (rosbag2's message-level compression).
    pub(crate) fn decompress_messages(
        &mut self,
        f: impl Fn(&[u8]) -> Result<Vec<u8>, DecompressError>,
    ) -> Result<(), (usize, u64, DecompressError)> {
        for (i, m) in self.messages.iter_mut().enumerate() {
            m.data = f(&m.data).map_err(|e| (i, m.log_time, e))?;
        }
        Ok(())
    }

    fn empty() -> RunReader {
        RunReader {
            profile: String::new(),
            library: String::new(),
            storage: String::new(),
            schemas: BTreeMap::new(),
            channels: BTreeMap::new(),
            messages: Vec::new(),
            metadata_records: BTreeMap::new(),
            attachments: Vec::new(),
            run: None,
            complete_chunks: 0,
            damage: None,
            skipped: Vec::new(),
            trailing_bytes: 0,
        }
    }

    /// The storage it was read from: `mcap`, `rosbag2 sqlite3`, or a rosbag2
    /// folder's `rosbag2 v<version> (<storage>, <distro>)`.
    pub fn storage(&self) -> &str {
        &self.storage
    }

    /// Reads a run from the bytes of an MCAP file. A truncated or damaged
    /// file is not an error here (see [`RunReader::check_complete`]).
    ///
    /// # Errors
    /// [`ReadError::NotMcap`] if the bytes do not start with the MCAP magic;
    /// [`ReadError::Mcap`] for a compressed chunk.
    pub fn from_bytes(bytes: Vec<u8>) -> Result<RunReader, ReadError> {
        let mut run = RunReader::empty();
        run.storage = "mcap".into();
        let start = bytes.get(..MAGIC.len()).unwrap_or(&bytes);
        if !MAGIC.starts_with(start) {
            return Err(ReadError::NotMcap);
        }
        if bytes.len() < MAGIC.len() {
            run.damage = Some(format!("the file ends after {} bytes, inside the MCAP magic", bytes.len()));
        } else {
            match run.load(&bytes) {
                Ok(()) => {}
                Err(Stop::Damaged(detail)) => run.damage = Some(detail),
                Err(Stop::Fatal(err)) => return Err(err),
            }
        }
        run.messages.sort_by_key(|m| m.log_time);
        run.run = run.metadata_records.get(RUN_METADATA).and_then(RunMetadata::from_map);
        Ok(run)
    }

    /// The run's [`RunMetadata`], from the `pia_run` record (`None` when the
    /// record is missing or malformed; its raw map is then in
    /// [`metadata_records`](RunReader::metadata_records)).
    pub fn metadata(&self) -> Option<&RunMetadata> {
        self.run.as_ref()
    }

    /// Every MCAP metadata record by name (`pia_run` included); of records
    /// sharing a name, the last.
    pub fn metadata_records(&self) -> &BTreeMap<String, BTreeMap<String, String>> {
        &self.metadata_records
    }

    /// The MCAP header's profile (`ros2` for pia's runs).
    pub fn profile(&self) -> &str {
        &self.profile
    }

    /// The MCAP header's library string.
    pub fn library(&self) -> &str {
        &self.library
    }

    /// The topics, sorted by name: one entry per topic, schema and message
    /// encoding, with the message counts and times.
    pub fn topics(&self) -> Vec<TopicInfo> {
        let mut stats: BTreeMap<u16, (u64, u64, u64)> = BTreeMap::new();
        for m in &self.messages {
            let entry = stats.entry(m.channel_id).or_insert((0, m.log_time, m.log_time));
            entry.0 += 1;
            entry.1 = entry.1.min(m.log_time);
            entry.2 = entry.2.max(m.log_time);
        }
        let mut topics: BTreeMap<(String, String, String), TopicInfo> = BTreeMap::new();
        for (id, channel) in &self.channels {
            let schema = self.schemas.get(&channel.schema_id);
            let schema_name = schema.map(|s| s.name.clone()).unwrap_or_default();
            let (count, first_ns, last_ns) = stats.get(id).copied().unwrap_or_default();
            let key = (channel.topic.clone(), schema_name.clone(), channel.message_encoding.clone());
            let info = topics.entry(key).or_insert_with(|| TopicInfo {
                topic: channel.topic.clone(),
                schema_name,
                schema_encoding: schema.map(|s| s.encoding.clone()).unwrap_or_default(),
                message_encoding: channel.message_encoding.clone(),
                metadata: channel.metadata.clone(),
                count: 0,
                first_ns,
                last_ns,
            });
            if count > 0 {
                if info.count == 0 {
                    (info.first_ns, info.last_ns) = (first_ns, last_ns);
                }
                info.first_ns = info.first_ns.min(first_ns);
                info.last_ns = info.last_ns.max(last_ns);
                info.count += count;
            }
        }
        topics.into_values().collect()
    }

    /// The `ros2msg` text of the schema named `schema_name`, if the run has
    /// one and it is UTF-8.
    pub fn schema_text(&self, schema_name: &str) -> Option<&str> {
        self.schemas.values().find(|s| s.name == schema_name).and_then(|s| std::str::from_utf8(&s.data).ok())
    }

    /// Messages recovered (all topics).
    pub fn message_count(&self) -> u64 {
        self.messages.len() as u64
    }

    /// Log time of the last message minus that of the first, ns (0 without messages).
    pub fn duration_ns(&self) -> u64 {
        match (self.messages.first(), self.messages.last()) {
            (Some(first), Some(last)) => last.log_time - first.log_time,
            _ => 0,
        }
    }

    /// Chunks read whole and CRC checked.
    pub fn complete_chunks(&self) -> u64 {
        self.complete_chunks
    }

    /// Whether the file is complete: footer and end magic present, nothing damaged.
    pub fn is_complete(&self) -> bool {
        self.damage.is_none() && self.skipped.is_empty()
    }

    /// The damaged regions skipped while reading, in file order: what was lost, and why.
    /// The messages of every sound chunk before and after them were read.
    pub fn skipped(&self) -> &[crate::resync::Skipped] {
        &self.skipped
    }

    /// Bytes found after the end magic, ignored (a file something appended to).
    pub fn trailing_bytes(&self) -> u64 {
        self.trailing_bytes
    }

    /// `Ok` for a complete file.
    ///
    /// # Errors
    /// [`ReadError::Truncated`] for a truncated or damaged one.
    pub fn check_complete(&self) -> Result<(), ReadError> {
        let skipped = (!self.skipped.is_empty()).then(|| {
            let bytes: u64 = self.skipped.iter().map(|s| s.bytes).sum();
            let first = &self.skipped[0];
            format!(
                "{} damaged region(s) of {bytes} bytes skipped (the first at offset {}: {})",
                self.skipped.len(),
                first.offset,
                first.reason
            )
        });
        let detail = match (&self.damage, skipped) {
            (None, None) => return Ok(()),
            (Some(d), None) => d.clone(),
            (None, Some(s)) => s,
            (Some(d), Some(s)) => format!("{s}; then {d}"),
        };
        Err(ReadError::Truncated { complete_chunks: self.complete_chunks, messages_recovered: self.message_count(), detail })
    }

    /// Every message in log-time order (file order among equal times),
    /// decoded by the topic it is on: the topics of `topics` as their
    /// [`RunMessage`] variant, any other as [`RunMessage::Other`]. For a
    /// truncated or damaged file the last item is [`ReadError::Truncated`].
    ///
    /// Each item is decoded when it is reached; a message that fails is an
    /// `Err` item ([`ReadError::WrongSchema`], [`ReadError::WrongEncoding`],
    /// [`ReadError::BadCdr`]) and the iteration goes on.
    pub fn messages<'a>(&'a self, topics: &Topics) -> impl Iterator<Item = Result<Stamped, ReadError>> + use<'a> {
        let kinds = TopicKind::map(topics);
        let tail = self.check_complete().err();
        self.messages.iter().map(move |m| self.decode(&kinds, m)).chain(tail.map(Err))
    }

    /// `Ok` if every one of `names` has at least one message.
    ///
    /// # Errors
    /// [`ReadError::MissingTopic`] naming the first that has none.
    pub fn require_topics(&self, names: &[&str]) -> Result<(), ReadError> {
        let mut available: Vec<String> = self.topics().into_iter().filter(|t| t.count > 0).map(|t| t.topic).collect();
        available.dedup();
        match names.iter().find(|name| !available.iter().any(|t| t == *name)) {
            None => Ok(()),
            Some(missing) => Err(ReadError::MissingTopic { topic: (*missing).to_owned(), available }),
        }
    }

    fn schema_name(&self, schema_id: u16) -> &str {
        self.schemas.get(&schema_id).map(|s| s.name.as_str()).unwrap_or_default()
    }

    fn decode(&self, kinds: &BTreeMap<String, TopicKind>, m: &framing::Message) -> Result<Stamped, ReadError> {
        let Some(channel) = self.channels.get(&m.channel_id) else {
            // Loading keeps only messages whose channel it has read.
            return Err(ReadError::Mcap(format!("message on unknown channel {}", m.channel_id)));
        };
        let topic = channel.topic.clone();
        let schema_name = self.schema_name(channel.schema_id);
        let msg = match kinds.get(&channel.topic) {
            None => RunMessage::Other { topic: topic.clone(), schema_name: schema_name.to_owned() },
            Some(kind) => {
                if normalise_type_name(schema_name) != kind.type_name() {
                    return Err(ReadError::WrongSchema {
                        topic,
                        expected: kind.type_name().to_owned(),
                        found: schema_name.to_owned(),
                    });
                }
                if channel.message_encoding != MESSAGE_ENCODING {
                    return Err(ReadError::WrongEncoding { topic, found: channel.message_encoding.clone() });
                }
                kind.decode(&m.data).map_err(|source| ReadError::BadCdr {
                    topic: topic.clone(),
                    log_time_ns: m.log_time,
                    source,
                })?
            }
        };
        Ok(Stamped { log_time_ns: m.log_time, topic, msg })
    }
}
