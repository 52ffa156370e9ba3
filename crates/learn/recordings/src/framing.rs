//! MCAP records framed and parsed from bytes in memory: bounded, never
//! panicking, every failure a description of what and where.
//!
//! The mcap crate's readers are not used for reading run files: its
//! streaming readers hand out the messages of a chunk before the whole
//! chunk (and its CRC) has been read, so a chunk cut by a crash leaks a
//! partial, unverified prefix; and with mcap 0.26 a corrupt record length
//! inside a chunk overflows an addition in `ChunkReader` (a panic in debug
//! builds) and `parse_record` slices out of bounds on a short attachment.
//! Layouts follow the MCAP specification (<https://mcap.dev/spec>); opcodes
//! come from `mcap::records::op`.

use std::collections::BTreeMap;

/// Opcode (1 byte) and record length (u64) before every record body.
pub(crate) const RECORD_PREFIX_LEN: usize = 9;

/// One framed record: opcode, body, and where it starts.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Framed<'a> {
    pub(crate) opcode: u8,
    pub(crate) body: &'a [u8],
    /// Offset of the opcode byte in the buffer framed.
    pub(crate) offset: usize,
    /// Offset just after the body.
    pub(crate) end: usize,
}

/// The record at `buf[pos..]`: `Ok(None)` at the end of `buf`, `Err` when
/// the record's prefix or body does not fit in what is left.
pub(crate) fn frame(buf: &[u8], pos: usize) -> Result<Option<Framed<'_>>, String> {
    let rest = buf.get(pos..).unwrap_or_default();
    if rest.is_empty() {
        return Ok(None);
    }
    let Some((prefix, after)) = rest.split_at_checked(RECORD_PREFIX_LEN) else {
        return Err(format!("record at offset {pos} is cut inside its 9-byte opcode and length ({} bytes left)", rest.len()));
    };
    let opcode = prefix.first().copied().unwrap_or_default();
    let len = u64::from_le_bytes(prefix.get(1..9).and_then(|b| b.try_into().ok()).unwrap_or_default());
    let body = usize::try_from(len)
        .ok()
        .and_then(|len| after.get(..len))
        .ok_or_else(|| format!("{} record at offset {pos} needs {len} bytes, {} left", opcode_name(opcode), after.len()))?;
    Ok(Some(Framed { opcode, body, offset: pos, end: pos + RECORD_PREFIX_LEN + body.len() }))
}

/// The record type's name, for messages.
pub(crate) fn opcode_name(opcode: u8) -> String {
    use mcap::records::op;
    match opcode {
        op::HEADER => "header".into(),
        op::FOOTER => "footer".into(),
        op::SCHEMA => "schema".into(),
        op::CHANNEL => "channel".into(),
        op::MESSAGE => "message".into(),
        op::CHUNK => "chunk".into(),
        op::MESSAGE_INDEX => "message index".into(),
        op::CHUNK_INDEX => "chunk index".into(),
        op::ATTACHMENT => "attachment".into(),
        op::ATTACHMENT_INDEX => "attachment index".into(),
        op::STATISTICS => "statistics".into(),
        op::METADATA => "metadata".into(),
        op::METADATA_INDEX => "metadata index".into(),
        op::SUMMARY_OFFSET => "summary offset".into(),
        op::DATA_END => "data end".into(),
        other => format!("opcode {other:#04x}"),
    }
}

/// Little-endian reads from a record body.
struct BodyReader<'a> {
    buf: &'a [u8],
    pos: usize,
    what: &'static str,
}

impl<'a> BodyReader<'a> {
    fn new(buf: &'a [u8], what: &'static str) -> Self {
        BodyReader { buf, pos: 0, what }
    }

    fn bytes(&mut self, n: usize) -> Result<&'a [u8], String> {
        let out = self.pos.checked_add(n).and_then(|end| self.buf.get(self.pos..end)).ok_or_else(|| {
            format!(
                "{} record too short: {n} bytes needed at {}, {} left",
                self.what,
                self.pos,
                self.buf.len() - self.pos.min(self.buf.len())
            )
        })?;
        self.pos += n;
        Ok(out)
    }

    fn array<const N: usize>(&mut self) -> Result<[u8; N], String> {
        let bytes = self.bytes(N)?;
        bytes.try_into().map_err(|_| format!("{} record: bad field width", self.what))
    }

    fn u16(&mut self) -> Result<u16, String> {
        self.array().map(u16::from_le_bytes)
    }

    fn u32(&mut self) -> Result<u32, String> {
        self.array().map(u32::from_le_bytes)
    }

    fn u64(&mut self) -> Result<u64, String> {
        self.array().map(u64::from_le_bytes)
    }

    /// A `u32`-prefixed byte string.
    fn prefixed(&mut self) -> Result<&'a [u8], String> {
        let len = self.u32()?;
        let len = usize::try_from(len).map_err(|_| format!("{} record: length {len} too large", self.what))?;
        self.bytes(len)
    }

    /// A `u32`-prefixed UTF-8 string.
    fn string(&mut self) -> Result<String, String> {
        let at = self.pos;
        let bytes = self.prefixed()?;
        String::from_utf8(bytes.to_vec()).map_err(|_| format!("{} record: string at {at} is not UTF-8", self.what))
    }

    /// A `u32` byte length, then key/value string pairs filling it exactly.
    fn string_map(&mut self) -> Result<BTreeMap<String, String>, String> {
        let what = self.what;
        let mut inner = BodyReader::new(self.prefixed()?, what);
        let mut map = BTreeMap::new();
        while inner.pos < inner.buf.len() {
            let key = inner.string()?;
            let value = inner.string()?;
            if map.contains_key(&key) {
                return Err(format!("{what} record: duplicate key {key:?}"));
            }
            map.insert(key, value);
        }
        Ok(map)
    }

    /// A `u32` byte length, then `(channel id: u16, value: u64)` pairs filling it exactly,
    /// each channel once.
    fn channel_map(&mut self) -> Result<BTreeMap<u16, u64>, String> {
        let what = self.what;
        let mut inner = BodyReader::new(self.prefixed()?, what);
        let mut map = BTreeMap::new();
        while inner.pos < inner.buf.len() {
            let id = inner.u16()?;
            if map.insert(id, inner.u64()?).is_some() {
                return Err(format!("{what} record: channel {id} listed twice"));
            }
        }
        Ok(map)
    }

    fn rest(&mut self) -> &'a [u8] {
        let rest = self.buf.get(self.pos..).unwrap_or_default();
        self.pos = self.buf.len();
        rest
    }
}

/// Header: profile and library.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Header {
    /// The profile (`ros2` for ROS 2 recordings).
    pub profile: String,
    /// The writing library.
    pub library: String,
}

pub(crate) fn header(body: &[u8]) -> Result<Header, String> {
    let mut f = BodyReader::new(body, "header");
    Ok(Header { profile: f.string()?, library: f.string()? })
}

/// Schema record.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Schema {
    /// Its id (1-based; 0 means none).
    pub id: u16,
    /// Its name.
    pub name: String,
    /// Its encoding (`ros2msg`, ...).
    pub encoding: String,
    /// Its bytes.
    pub data: Vec<u8>,
}

pub(crate) fn schema(body: &[u8]) -> Result<Schema, String> {
    let mut f = BodyReader::new(body, "schema");
    Ok(Schema { id: f.u16()?, name: f.string()?, encoding: f.string()?, data: f.prefixed()?.to_vec() })
}

/// Channel record.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Channel {
    /// Its id (1-based; 0 means none).
    pub id: u16,
    /// The schema it uses (0: none).
    pub schema_id: u16,
    /// The topic.
    pub topic: String,
    /// The message encoding (`cdr`, ...).
    pub message_encoding: String,
    /// Its key/value pairs.
    pub metadata: BTreeMap<String, String>,
}

pub(crate) fn channel(body: &[u8]) -> Result<Channel, String> {
    let mut f = BodyReader::new(body, "channel");
    Ok(Channel {
        id: f.u16()?,
        schema_id: f.u16()?,
        topic: f.string()?,
        message_encoding: f.string()?,
        metadata: f.string_map()?,
    })
}

/// Message record.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Message {
    /// The channel it is on.
    pub channel_id: u16,
    /// The publisher's sequence number.
    pub sequence: u32,
    /// When it was recorded, ns.
    pub log_time: u64,
    /// When it was published, ns.
    pub publish_time: u64,
    /// Its bytes.
    pub data: Vec<u8>,
}

/// A message record: every byte after its fixed fields is its data.
pub(crate) fn message(body: &[u8]) -> Result<Message, String> {
    let mut f = BodyReader::new(body, "message");
    Ok(Message { channel_id: f.u16()?, sequence: f.u32()?, log_time: f.u64()?, publish_time: f.u64()?, data: f.rest().to_vec() })
}

/// Chunk record: its header fields and its (possibly compressed) records.
#[derive(Debug)]
pub(crate) struct Chunk<'a> {
    pub(crate) message_start_time: u64,
    pub(crate) message_end_time: u64,
    pub(crate) uncompressed_size: u64,
    pub(crate) uncompressed_crc: u32,
    pub(crate) compression: String,
    pub(crate) records: &'a [u8],
}

pub(crate) fn chunk(body: &[u8]) -> Result<Chunk<'_>, String> {
    let mut f = BodyReader::new(body, "chunk");
    let message_start_time = f.u64()?;
    let message_end_time = f.u64()?;
    let uncompressed_size = f.u64()?;
    let uncompressed_crc = f.u32()?;
    let compression = f.string()?;
    let compressed_size = f.u64()?;
    let size = usize::try_from(compressed_size).map_err(|_| format!("chunk record: size {compressed_size} too large"))?;
    Ok(Chunk { message_start_time, message_end_time, uncompressed_size, uncompressed_crc, compression, records: f.bytes(size)? })
}

/// Why a chunk's records could not be had.
pub(crate) enum ChunkFault {
    /// A compression pia does not read (its name).
    Unsupported(String),
    /// The records do not decompress, or differ from the chunk's size or CRC.
    Damaged(String),
}

/// A chunk's records: as stored, or decompressed (`inflated` when that was done already,
/// else here, bounded by the chunk's stated size and [`crate::compression::MAX_DECOMPRESSED`]),
/// checked against its uncompressed size and CRC.
pub(crate) fn chunk_records<'a>(
    chunk: &Chunk<'a>,
    inflated: Option<Result<Vec<u8>, crate::compression::DecompressError>>,
) -> Result<std::borrow::Cow<'a, [u8]>, ChunkFault> {
    let records: std::borrow::Cow<'a, [u8]> = if chunk.compression.is_empty() {
        chunk.records.into()
    } else {
        let limit = chunk.uncompressed_size.min(crate::compression::MAX_DECOMPRESSED);
        let done = inflated
            .or_else(|| crate::compression::inflate(&chunk.compression, chunk.records, limit))
            .ok_or_else(|| ChunkFault::Unsupported(chunk.compression.clone()))?;
        done.map_err(|e| {
            let reason = std::error::Error::source(&e).map(|s| format!(": {s}")).unwrap_or_default();
            ChunkFault::Damaged(format!("{e}{reason}"))
        })?
        .into()
    };
    if chunk.uncompressed_size != records.len() as u64 {
        return Err(ChunkFault::Damaged(format!(
            "uncompressed size {} differs from its {} bytes of records",
            chunk.uncompressed_size,
            records.len()
        )));
    }
    let computed = crc32fast::hash(&records);
    if chunk.uncompressed_crc != 0 && chunk.uncompressed_crc != computed {
        return Err(ChunkFault::Damaged(format!("CRC mismatch (saved {:08x}, computed {computed:08x})", chunk.uncompressed_crc)));
    }
    Ok(records)
}

/// Metadata record.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Metadata {
    /// Its name.
    pub name: String,
    /// Its key/value pairs.
    pub metadata: BTreeMap<String, String>,
}

pub(crate) fn metadata(body: &[u8]) -> Result<Metadata, String> {
    let mut f = BodyReader::new(body, "metadata");
    Ok(Metadata { name: f.string()?, metadata: f.string_map()? })
}

/// The data section CRC of a data end record.
pub(crate) fn data_end_crc(body: &[u8]) -> Result<u32, String> {
    BodyReader::new(body, "data end").u32()
}

/// Footer record.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Footer {
    /// Where the summary section starts (0: none).
    pub summary_start: u64,
    /// Where the summary offsets start (0: none).
    pub summary_offset_start: u64,
    /// The summary's CRC (0: not computed).
    pub summary_crc: u32,
}

pub(crate) fn footer(body: &[u8]) -> Result<Footer, String> {
    let mut f = BodyReader::new(body, "footer");
    Ok(Footer { summary_start: f.u64()?, summary_offset_start: f.u64()?, summary_crc: f.u32()? })
}

/// Attachment record (its CRC checked when not 0).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Attachment {
    /// When it was recorded, ns.
    pub log_time: u64,
    /// When it was created, ns.
    pub create_time: u64,
    /// Its name.
    pub name: String,
    /// Its media type.
    pub media_type: String,
    /// Its bytes.
    pub data: Vec<u8>,
}

pub(crate) fn attachment(body: &[u8]) -> Result<Attachment, String> {
    let mut f = BodyReader::new(body, "attachment");
    let (log_time, create_time, name, media_type) = (f.u64()?, f.u64()?, f.string()?, f.string()?);
    let len = f.u64()?;
    let len = usize::try_from(len).map_err(|_| format!("attachment record: data length {len} too large"))?;
    let data = f.bytes(len)?.to_vec();
    let covered = f.pos;
    let crc = f.u32()?;
    let computed = crc32fast::hash(body.get(..covered).unwrap_or_default());
    if crc != 0 && crc != computed {
        return Err(format!("attachment {name:?}: CRC mismatch (saved {crc:08x}, computed {computed:08x})"));
    }
    Ok(Attachment { log_time, create_time, name, media_type, data })
}

/// Message index record: `(log time, offset in the uncompressed chunk)` per message of one channel.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MessageIndex {
    /// The channel it is on.
    pub channel_id: u16,
    /// `(log time, offset in the uncompressed chunk)` per message.
    pub records: Vec<(u64, u64)>,
}

pub(crate) fn message_index(body: &[u8]) -> Result<MessageIndex, String> {
    let mut f = BodyReader::new(body, "message index");
    let channel_id = f.u16()?;
    let mut inner = BodyReader::new(f.prefixed()?, "message index");
    let mut records = Vec::new();
    while inner.pos < inner.buf.len() {
        records.push((inner.u64()?, inner.u64()?));
    }
    Ok(MessageIndex { channel_id, records })
}

/// Chunk index record.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChunkIndex {
    /// The earliest message log time, ns.
    pub message_start_time: u64,
    /// The latest message log time, ns.
    pub message_end_time: u64,
    /// Where the chunk record starts in the file.
    pub chunk_start_offset: u64,
    /// The chunk record's length, prefix included.
    pub chunk_length: u64,
    /// Where each channel's message index record starts in the file.
    pub message_index_offsets: BTreeMap<u16, u64>,
    /// The length of the message index records after the chunk.
    pub message_index_length: u64,
    /// The chunk's compression (empty: none).
    pub compression: String,
    /// The chunk's records compressed, bytes.
    pub compressed_size: u64,
    /// The chunk's records uncompressed, bytes.
    pub uncompressed_size: u64,
}

pub(crate) fn chunk_index(body: &[u8]) -> Result<ChunkIndex, String> {
    let mut f = BodyReader::new(body, "chunk index");
    let (message_start_time, message_end_time, chunk_start_offset, chunk_length) = (f.u64()?, f.u64()?, f.u64()?, f.u64()?);
    let message_index_offsets = f.channel_map()?;
    Ok(ChunkIndex {
        message_start_time,
        message_end_time,
        chunk_start_offset,
        chunk_length,
        message_index_offsets,
        message_index_length: f.u64()?,
        compression: f.string()?,
        compressed_size: f.u64()?,
        uncompressed_size: f.u64()?,
    })
}

/// Attachment index record.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AttachmentIndex {
    /// Where the indexed record starts in the file.
    pub offset: u64,
    /// The indexed record's length, prefix included.
    pub length: u64,
    /// When it was recorded, ns.
    pub log_time: u64,
    /// When it was created, ns.
    pub create_time: u64,
    /// The attachment's data, bytes.
    pub data_size: u64,
    /// Its name.
    pub name: String,
    /// Its media type.
    pub media_type: String,
}

pub(crate) fn attachment_index(body: &[u8]) -> Result<AttachmentIndex, String> {
    let mut f = BodyReader::new(body, "attachment index");
    Ok(AttachmentIndex {
        offset: f.u64()?,
        length: f.u64()?,
        log_time: f.u64()?,
        create_time: f.u64()?,
        data_size: f.u64()?,
        name: f.string()?,
        media_type: f.string()?,
    })
}

/// Statistics record.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Statistics {
    /// Messages in the file.
    pub message_count: u64,
    /// Schemas.
    pub schema_count: u16,
    /// Channels.
    pub channel_count: u32,
    /// Attachments.
    pub attachment_count: u32,
    /// Metadata records.
    pub metadata_count: u32,
    /// Chunks.
    pub chunk_count: u32,
    /// The earliest message log time, ns.
    pub message_start_time: u64,
    /// The latest message log time, ns.
    pub message_end_time: u64,
    /// Messages per channel.
    pub channel_message_counts: BTreeMap<u16, u64>,
}

pub(crate) fn statistics(body: &[u8]) -> Result<Statistics, String> {
    let mut f = BodyReader::new(body, "statistics");
    let (message_count, schema_count, channel_count) = (f.u64()?, f.u16()?, f.u32()?);
    let (attachment_count, metadata_count, chunk_count) = (f.u32()?, f.u32()?, f.u32()?);
    let (message_start_time, message_end_time) = (f.u64()?, f.u64()?);
    let channel_message_counts = f.channel_map()?;
    Ok(Statistics {
        message_count,
        schema_count,
        channel_count,
        attachment_count,
        metadata_count,
        chunk_count,
        message_start_time,
        message_end_time,
        channel_message_counts,
    })
}

/// Metadata index record.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MetadataIndex {
    /// Where the indexed record starts in the file.
    pub offset: u64,
    /// The indexed record's length, prefix included.
    pub length: u64,
    /// Its name.
    pub name: String,
}

pub(crate) fn metadata_index(body: &[u8]) -> Result<MetadataIndex, String> {
    let mut f = BodyReader::new(body, "metadata index");
    Ok(MetadataIndex { offset: f.u64()?, length: f.u64()?, name: f.string()? })
}

/// Summary offset record.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SummaryOffset {
    /// The opcode of the records in the group.
    pub group_opcode: u8,
    /// Where the group starts in the file.
    pub group_start: u64,
    /// The group's length, bytes.
    pub group_length: u64,
}

pub(crate) fn summary_offset(body: &[u8]) -> Result<SummaryOffset, String> {
    let mut f = BodyReader::new(body, "summary offset");
    let [group_opcode] = f.array::<1>()?;
    Ok(SummaryOffset { group_opcode, group_start: f.u64()?, group_length: f.u64()? })
}
