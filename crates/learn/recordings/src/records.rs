//! MCAP records as the specification lays them out, read two ways: streamed in file
//! order ([`records`], chunks expanded in place) and through the summary's indexes
//! ([`read_indexed`]). Both are bounded and never panic: a damaged or truncated
//! file gives every record before the damage and then one [`RecordDamage`] naming
//! where and what. [`RunReader`](crate::RunReader) is built on the same parsers;
//! its own record-level view is [`RunReader::raw_messages`](crate::RunReader::raw_messages)
//! and friends.

use std::collections::{BTreeMap, BTreeSet, VecDeque};

use mcap::MAGIC;
use mcap::records::op;

use crate::framing::{self, Framed};
pub use crate::framing::{
    Attachment, AttachmentIndex, Channel, ChunkIndex, Footer, Header, Message, MessageIndex, Metadata, MetadataIndex, Schema,
    Statistics, SummaryOffset,
};

/// Where a file stops being readable, and why.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("MCAP damaged at offset {offset}: {detail}")]
pub struct RecordDamage {
    /// Byte offset in the file of the record (or the end) that is wrong.
    pub offset: u64,
    /// What is wrong there.
    pub detail: String,
}

fn damage(offset: usize, detail: impl Into<String>) -> RecordDamage {
    RecordDamage { offset: offset as u64, detail: detail.into() }
}

/// One MCAP record. Chunks are not records here: their records are yielded in their place.
#[derive(Debug, Clone, PartialEq, Eq)]
#[allow(missing_docs)] // each variant is the record of its name in the MCAP specification
pub enum McapRecord {
    Header(Header),
    Footer(Footer),
    Schema(Schema),
    Channel(Channel),
    Message(Message),
    MessageIndex(MessageIndex),
    ChunkIndex(ChunkIndex),
    Attachment(Attachment),
    AttachmentIndex(AttachmentIndex),
    Statistics(Statistics),
    Metadata(Metadata),
    MetadataIndex(MetadataIndex),
    SummaryOffset(SummaryOffset),
    DataEnd {
        /// The data section's CRC (0: not computed).
        data_section_crc: u32,
    },
    /// A record of an opcode the specification does not define (a private record): skipped.
    Unknown {
        /// Its opcode.
        opcode: u8,
        /// Its body's length, bytes.
        length: u64,
    },
}

/// Parses one record outside a chunk (`Ok(None)` for a chunk, which the caller expands).
fn parse(record: Framed<'_>) -> Result<Option<McapRecord>, String> {
    let body = record.body;
    Ok(Some(match record.opcode {
        op::HEADER => McapRecord::Header(framing::header(body)?),
        op::FOOTER => McapRecord::Footer(framing::footer(body)?),
        op::SCHEMA => McapRecord::Schema(framing::schema(body)?),
        op::CHANNEL => McapRecord::Channel(framing::channel(body)?),
        op::MESSAGE => McapRecord::Message(framing::message(body)?),
        op::CHUNK => return Ok(None),
        op::MESSAGE_INDEX => McapRecord::MessageIndex(framing::message_index(body)?),
        op::CHUNK_INDEX => McapRecord::ChunkIndex(framing::chunk_index(body)?),
        op::ATTACHMENT => McapRecord::Attachment(framing::attachment(body)?),
        op::ATTACHMENT_INDEX => McapRecord::AttachmentIndex(framing::attachment_index(body)?),
        op::STATISTICS => McapRecord::Statistics(framing::statistics(body)?),
        op::METADATA => McapRecord::Metadata(framing::metadata(body)?),
        op::METADATA_INDEX => McapRecord::MetadataIndex(framing::metadata_index(body)?),
        op::SUMMARY_OFFSET => McapRecord::SummaryOffset(framing::summary_offset(body)?),
        op::DATA_END => McapRecord::DataEnd { data_section_crc: framing::data_end_crc(body)? },
        opcode => McapRecord::Unknown { opcode, length: body.len() as u64 },
    }))
}

/// A chunk's records, decompressed (bounded) and checked against its size and CRC.
fn chunk_records(record: Framed<'_>) -> Result<(framing::Chunk<'_>, std::borrow::Cow<'_, [u8]>), String> {
    let chunk = framing::chunk(record.body)?;
    match framing::chunk_records(&chunk, None) {
        Ok(records) => Ok((chunk, records)),
        Err(framing::ChunkFault::Unsupported(c)) => {
            Err(format!("compressed with {c:?}; pia reads uncompressed, zstd and lz4 chunks"))
        }
        Err(framing::ChunkFault::Damaged(detail)) => Err(detail),
    }
}

/// The records of a chunk, all or none: schemas, channels and messages only.
fn expand(record: Framed<'_>) -> Result<Vec<McapRecord>, String> {
    let (_, records) = chunk_records(record)?;
    let mut out = Vec::new();
    let mut pos = 0;
    while let Some(inner) = framing::frame(&records, pos)? {
        match inner.opcode {
            op::SCHEMA | op::CHANNEL | op::MESSAGE => out.extend(parse(inner).map_err(|d| format!("record at {pos}: {d}"))?),
            other => return Err(format!("a {} record inside a chunk", framing::opcode_name(other))),
        }
        pos = inner.end;
    }
    Ok(out)
}

/// Every record of an MCAP file in file order, chunks expanded in place: see [`records`].
#[derive(Debug)]
pub struct McapRecords<'a> {
    bytes: &'a [u8],
    /// Where the next record starts; `None` once the file has ended or is damaged.
    pos: Option<usize>,
    pending: VecDeque<Result<McapRecord, RecordDamage>>,
}

/// Reads `bytes` as an MCAP file record by record, in file order, as a streaming
/// reader sees it: the header first, a chunk's schemas, channels and messages in its
/// place (a chunk is yielded whole only once its size and CRC check; a damaged chunk
/// yields none of its records), the footer last. After the first damage (no magic, a
/// record cut or malformed, no end magic, bytes after it) the iterator yields one
/// [`RecordDamage`] and ends.
pub fn records(bytes: &[u8]) -> McapRecords<'_> {
    let mut out = McapRecords { bytes, pos: Some(MAGIC.len()), pending: VecDeque::new() };
    if !bytes.starts_with(MAGIC) {
        let what = if MAGIC.starts_with(bytes) { "the file ends inside the MCAP magic" } else { "no MCAP magic" };
        out.pending.push_back(Err(damage(0, what)));
        out.pos = None;
    }
    out
}

impl McapRecords<'_> {
    fn read_next(&mut self, pos: usize) -> Option<usize> {
        let fail = |this: &mut Self, at: usize, detail: String| {
            this.pending.push_back(Err(damage(at, detail)));
            None
        };
        let record = match framing::frame(self.bytes, pos) {
            Ok(Some(record)) => record,
            Ok(None) => return fail(self, pos, "the file ends before its footer".into()),
            Err(detail) => return fail(self, pos, detail),
        };
        if (pos == MAGIC.len()) != (record.opcode == op::HEADER) {
            let detail = format!("a {} record where the file {} a header", framing::opcode_name(record.opcode), {
                if pos == MAGIC.len() { "must start with" } else { "has already had" }
            });
            return fail(self, pos, detail);
        }
        match parse(record) {
            Err(detail) => return fail(self, pos, detail),
            Ok(Some(parsed)) => self.pending.push_back(Ok(parsed)),
            Ok(None) => match expand(record) {
                Ok(inner) => self.pending.extend(inner.into_iter().map(Ok)),
                Err(detail) => return fail(self, pos, format!("chunk: {detail}")),
            },
        }
        if record.opcode != op::FOOTER {
            return Some(record.end);
        }
        let tail = self.bytes.get(record.end..).unwrap_or_default();
        match tail.strip_prefix(MAGIC) {
            Some([]) => None,
            Some(after) => fail(self, record.end + MAGIC.len(), format!("{} bytes after the end magic", after.len())),
            None => fail(self, record.end, format!("the footer is followed by {} bytes, not the end magic", tail.len())),
        }
    }
}

impl Iterator for McapRecords<'_> {
    type Item = Result<McapRecord, RecordDamage>;

    fn next(&mut self) -> Option<Self::Item> {
        while self.pending.is_empty() {
            let pos = self.pos?;
            self.pos = self.read_next(pos);
        }
        self.pending.pop_front()
    }
}

/// What an indexed reader finds through a file's summary section: see [`read_indexed`].
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct IndexedMcap {
    /// Every schema, by id: the summary's and those in the indexed chunks.
    pub schemas: Vec<Schema>,
    /// Every channel, by id: the summary's and those in the indexed chunks.
    pub channels: Vec<Channel>,
    /// The messages the chunk indexes reach (through the message indexes when there are
    /// any), in log-time order, file order among equal times.
    pub messages: Vec<Message>,
    /// The attachments the attachment indexes reach, in index order.
    pub attachments: Vec<Attachment>,
    /// The metadata records the metadata indexes reach, in index order.
    pub metadata: Vec<Metadata>,
    /// The summary's statistics record, if it has one.
    pub statistics: Option<Statistics>,
}

/// The record an index points at: it must frame at `offset` with the opcode and
/// total length the index gives.
fn indexed(bytes: &[u8], offset: u64, length: Option<u64>, opcode: u8) -> Result<Framed<'_>, RecordDamage> {
    let at = usize::try_from(offset).unwrap_or(usize::MAX);
    let what = framing::opcode_name(opcode);
    let record = match framing::frame(bytes, at) {
        Ok(Some(r)) => r,
        Ok(None) => return Err(damage(at, format!("an index points at a {what} past the end of the file"))),
        Err(detail) => return Err(damage(at, format!("an index points at a {what} that does not frame: {detail}"))),
    };
    if record.opcode != opcode {
        return Err(damage(at, format!("an index points at a {what}, the file has a {}", framing::opcode_name(record.opcode))));
    }
    if let Some(length) = length.filter(|&l| l != (record.end - record.offset) as u64) {
        return Err(damage(at, format!("the {what} is {} bytes long, its index says {length}", record.end - record.offset)));
    }
    Ok(record)
}

/// Reads `bytes` as an indexed reader does: the footer, the summary section (its CRC
/// checked), then each chunk its chunk indexes point at (messages through the message
/// indexes when the chunk has them), each attachment and metadata record its indexes
/// point at. Nothing outside what the indexes reach is read.
///
/// # Errors
/// [`RecordDamage`] when the file has no end magic or footer (truncated: read it with
/// [`records`]), no summary section, no chunk index while it has (or may have)
/// messages, an index that points at anything but the record it names, a damaged
/// chunk, or statistics that disagree with what the indexes reach.
pub fn read_indexed(bytes: &[u8]) -> Result<IndexedMcap, RecordDamage> {
    const FOOTER_LEN: usize = framing::RECORD_PREFIX_LEN + 20;
    if !bytes.starts_with(MAGIC) {
        return Err(damage(0, "no MCAP magic"));
    }
    if bytes.len() < 2 * MAGIC.len() + FOOTER_LEN || !bytes.ends_with(MAGIC) {
        return Err(damage(bytes.len(), "no end magic: the file is truncated (its records can still be streamed)"));
    }
    let footer_at = bytes.len() - MAGIC.len() - FOOTER_LEN;
    let footer = framing::frame(bytes, footer_at)
        .ok()
        .flatten()
        .filter(|r| r.opcode == op::FOOTER && r.end == bytes.len() - MAGIC.len())
        .and_then(|r| framing::footer(r.body).ok())
        .ok_or_else(|| damage(footer_at, "no footer before the end magic"))?;
    if footer.summary_start == 0 {
        return Err(damage(footer_at, "no summary section: the file has no index (its records can still be streamed)"));
    }
    let summary_at = usize::try_from(footer.summary_start).unwrap_or(usize::MAX);
    let Some(summary) = bytes.get(summary_at..footer_at).filter(|_| summary_at > MAGIC.len()) else {
        return Err(damage(footer_at, format!("the footer's summary start {summary_at} is outside the file")));
    };
    let computed = crc32fast::hash(bytes.get(summary_at..footer_at + framing::RECORD_PREFIX_LEN + 16).unwrap_or_default());
    if footer.summary_crc != 0 && footer.summary_crc != computed {
        return Err(damage(
            summary_at,
            format!("summary CRC mismatch (saved {:08x}, computed {computed:08x})", footer.summary_crc),
        ));
    }
    let mut out = IndexedMcap::default();
    let (mut schemas, mut channels) = (BTreeMap::new(), BTreeMap::new());
    let (mut chunks, mut attachments, mut metadata) = (BTreeMap::new(), Vec::new(), Vec::new());
    let mut pos = 0;
    while let Some(record) = framing::frame(summary, pos).map_err(|d| damage(summary_at + pos, d))? {
        let at = summary_at + pos;
        match parse(record).map_err(|d| damage(at, d))? {
            Some(McapRecord::Schema(s)) => insert_schema(&mut schemas, s).map_err(|d| damage(at, d))?,
            Some(McapRecord::Channel(c)) => insert_channel(&mut channels, c).map_err(|d| damage(at, d))?,
            Some(McapRecord::ChunkIndex(c)) => {
                if chunks.insert(c.chunk_start_offset, c).is_some() {
                    return Err(damage(at, "two chunk indexes for one chunk"));
                }
            }
            Some(McapRecord::AttachmentIndex(a)) => attachments.push(a),
            Some(McapRecord::MetadataIndex(m)) => metadata.push(m),
            Some(McapRecord::Statistics(s)) => out.statistics = Some(s),
            Some(McapRecord::SummaryOffset(_) | McapRecord::Unknown { .. }) => {}
            _ => return Err(damage(at, format!("a {} record in the summary section", framing::opcode_name(record.opcode)))),
        }
        pos = record.end;
    }
    if chunks.is_empty() && out.statistics.as_ref().is_none_or(|s| s.message_count > 0) {
        return Err(damage(summary_at, "the summary has no chunk index (its records can still be streamed)"));
    }
    let mut messages = Vec::new();
    for (&offset, index) in &chunks {
        let record = indexed(bytes, offset, Some(index.chunk_length), op::CHUNK)?;
        read_chunk(bytes, record, index, &mut schemas, &mut channels, &mut messages)?;
    }
    messages.sort_by_key(|(key, _)| *key);
    out.messages = messages.into_iter().map(|(_, m)| m).collect();
    if let Some(&Message { channel_id, .. }) = out.messages.iter().find(|m| !channels.contains_key(&m.channel_id)) {
        return Err(damage(summary_at, format!("a message on channel {channel_id}, which neither summary nor chunk defines")));
    }
    if let Some(stats) = out.statistics.as_ref().filter(|s| s.message_count != out.messages.len() as u64) {
        let detail = format!("the statistics count {} messages, the indexes reach {}", stats.message_count, out.messages.len());
        return Err(damage(summary_at, detail));
    }
    for index in attachments {
        let record = indexed(bytes, index.offset, Some(index.length), op::ATTACHMENT)?;
        out.attachments.push(framing::attachment(record.body).map_err(|d| damage(record.offset, d))?);
    }
    for index in metadata {
        let record = indexed(bytes, index.offset, Some(index.length), op::METADATA)?;
        out.metadata.push(framing::metadata(record.body).map_err(|d| damage(record.offset, d))?);
    }
    (out.schemas, out.channels) = (schemas.into_values().collect(), channels.into_values().collect());
    Ok(out)
}

fn insert_schema(schemas: &mut BTreeMap<u16, Schema>, s: Schema) -> Result<(), String> {
    match schemas.get(&s.id) {
        Some(known) if *known != s => Err(format!("schema {} defined twice, differently", s.id)),
        _ if s.id == 0 => Err("a schema with id 0".into()),
        _ => {
            schemas.insert(s.id, s);
            Ok(())
        }
    }
}

fn insert_channel(channels: &mut BTreeMap<u16, Channel>, c: Channel) -> Result<(), String> {
    match channels.get(&c.id) {
        Some(known) if *known != c => Err(format!("channel {} defined twice, differently", c.id)),
        _ => {
            channels.insert(c.id, c);
            Ok(())
        }
    }
}

/// Sort key of a message found through the index: log time, then file order.
type Order = (u64, u64, u64);

/// One indexed chunk: its schemas and channels, and its messages (through its message
/// indexes when it has any, each offset at most once; else all of them).
fn read_chunk(
    bytes: &[u8],
    record: Framed<'_>,
    index: &ChunkIndex,
    schemas: &mut BTreeMap<u16, Schema>,
    channels: &mut BTreeMap<u16, Channel>,
    messages: &mut Vec<(Order, Message)>,
) -> Result<(), RecordDamage> {
    let at = record.offset;
    let (chunk, records) = chunk_records(record).map_err(|d| damage(at, format!("chunk: {d}")))?;
    let mut wanted: BTreeMap<u64, (u16, u64)> = BTreeMap::new();
    for (&channel_id, &offset) in &index.message_index_offsets {
        let mx = indexed(bytes, offset, None, op::MESSAGE_INDEX)?;
        let mx = framing::message_index(mx.body).map_err(|d| damage(mx.offset, d))?;
        if mx.channel_id != channel_id {
            return Err(damage(at, format!("the index of channel {channel_id} is channel {}'s", mx.channel_id)));
        }
        for (log_time, offset) in mx.records {
            if wanted.insert(offset, (channel_id, log_time)).is_some() {
                return Err(damage(at, format!("the message indexes name offset {offset} of the chunk twice")));
            }
        }
    }
    let mut seen = BTreeSet::new();
    let mut pos = 0;
    while let Some(inner) = framing::frame(&records, pos).map_err(|d| damage(at, format!("chunk: {d}")))? {
        let bad = |d: String| damage(at, format!("chunk: record at {pos}: {d}"));
        match parse(inner).map_err(bad)? {
            Some(McapRecord::Schema(s)) => insert_schema(schemas, s).map_err(bad)?,
            Some(McapRecord::Channel(c)) => insert_channel(channels, c).map_err(bad)?,
            Some(McapRecord::Message(m)) if index.message_index_offsets.is_empty() || wanted.contains_key(&(pos as u64)) => {
                if let Some(&(channel_id, log_time)) = wanted.get(&(pos as u64))
                    && (channel_id, log_time) != (m.channel_id, m.log_time)
                {
                    return Err(bad(format!("the message index says channel {channel_id} at {log_time} ns")));
                }
                seen.insert(pos as u64);
                messages.push(((m.log_time, record.offset as u64, pos as u64), m));
            }
            _ => {}
        }
        pos = inner.end;
    }
    if let Some(missing) = wanted.keys().find(|o| !seen.contains(o)) {
        return Err(damage(at, format!("a message index points at offset {missing} of the chunk, where no message starts")));
    }
    if (chunk.message_start_time, chunk.message_end_time) != (index.message_start_time, index.message_end_time) {
        return Err(damage(at, "the chunk's message times differ from its index's"));
    }
    Ok(())
}

impl crate::RunReader {
    /// Every message as recorded, in log-time order (file order among equal times):
    /// channel, sequence, log and publish time, bytes. (A sqlite3 storage has no
    /// sequence or publish time: 0 and the log time.)
    pub fn raw_messages(&self) -> &[Message] {
        &self.messages
    }

    /// Every schema, by id.
    pub fn schemas(&self) -> impl Iterator<Item = &Schema> {
        self.schemas.values()
    }

    /// Every channel, by id.
    pub fn channels(&self) -> impl Iterator<Item = &Channel> {
        self.channels.values()
    }

    /// Every attachment record, in file order.
    pub fn attachments(&self) -> &[Attachment] {
        &self.attachments
    }
}
