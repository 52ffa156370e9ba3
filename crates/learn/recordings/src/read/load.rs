//! The MCAP loader of [`RunReader::from_bytes`]: the records after the magic read in
//! file order, chunks whole (decompressed on all cores first), damaged regions of the
//! data section skipped up to the next sound chunk and named.

use std::collections::BTreeMap;

use mcap::MAGIC;
use mcap::records::op;

use super::{ReadError, RunReader};
use crate::compression::DecompressError;
use crate::framing::{self, Framed};

/// Decompresses every zstd or lz4 chunk of an MCAP file on all cores, keyed by the
/// chunk record's offset. Chunks are independent, so this is the one step of
/// reading that parallelises; everything else stays in file order. A chunk that
/// does not frame or parse is left out, for the sequential reader to report.
fn inflate_chunks(bytes: &[u8]) -> BTreeMap<usize, Result<Vec<u8>, DecompressError>> {
    let mut jobs: Vec<(usize, String, &[u8], u64)> = Vec::new();
    let mut pos = MAGIC.len();
    while let Ok(Some(record)) = framing::frame(bytes, pos) {
        if record.opcode == op::CHUNK
            && let Ok(chunk) = framing::chunk(record.body)
            && !chunk.compression.is_empty()
        {
            jobs.push((record.offset, chunk.compression, chunk.records, chunk.uncompressed_size));
        }
        if record.opcode == op::DATA_END {
            break;
        }
        pos = record.end;
    }
    if jobs.len() < 2 {
        return BTreeMap::new(); // one chunk or none: decompressed in line
    }
    let inflate = |(offset, compression, data, size): &(usize, String, &[u8], u64)| {
        let limit = (*size).min(crate::compression::MAX_DECOMPRESSED);
        crate::compression::inflate(compression, data, limit).map(|out| (*offset, out))
    };
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get()).min(jobs.len());
    let per = jobs.len().div_ceil(threads);
    std::thread::scope(|scope| {
        let handles: Vec<_> =
            jobs.chunks(per).map(|part| scope.spawn(move || part.iter().filter_map(inflate).collect::<Vec<_>>())).collect();
        handles.into_iter().filter_map(|h| h.join().ok()).flatten().collect()
    })
}

/// Records read from one chunk (or one record outside chunks), kept apart
/// until the whole chunk has been read.
#[derive(Debug, Default)]
struct Batch {
    schemas: BTreeMap<u16, framing::Schema>,
    channels: BTreeMap<u16, framing::Channel>,
    messages: Vec<framing::Message>,
}

/// Keeps record `id`'s first definition (in `known` or this `batch`): the same again is
/// taken, a different one refused.
fn define<V: PartialEq>(known: &BTreeMap<u16, V>, batch: &mut BTreeMap<u16, V>, id: u16, v: V, what: &str) -> Result<(), String> {
    match known.get(&id).or_else(|| batch.get(&id)) {
        Some(k) if *k != v => Err(format!("{what} {id} redefined differently")),
        Some(_) => Ok(()),
        None => {
            batch.insert(id, v);
            Ok(())
        }
    }
}

/// Why loading stopped early.
pub(super) enum Stop {
    /// Truncated or damaged here: keep what was read before.
    Damaged(String),
    /// Not readable at all.
    Fatal(ReadError),
}

impl RunReader {
    /// Reads the records after the magic up to the footer and end magic. A damaged
    /// region of the data section (a record that does not frame or parse, a chunk whose
    /// CRC fails) is skipped up to the next sound chunk, and named in `skipped`.
    pub(super) fn load(&mut self, bytes: &[u8]) -> Result<(), Stop> {
        let mut inflated = inflate_chunks(bytes);
        let mut pos = MAGIC.len();
        let mut in_data_section = true;
        loop {
            let record = match framing::frame(bytes, pos) {
                Ok(Some(r)) if !in_data_section || pos == MAGIC.len() || crate::resync::known_opcode(r.opcode) => r,
                Ok(None) => {
                    let section =
                        if in_data_section { "data section (no data end, summary or footer)" } else { "summary section" };
                    return Err(Stop::Damaged(format!("the file ends at offset {pos}, inside the {section}")));
                }
                Ok(Some(r)) => {
                    pos = self.skip(bytes, pos, format!("{} is no MCAP record", framing::opcode_name(r.opcode)))?;
                    continue;
                }
                Err(detail) if in_data_section && pos > MAGIC.len() => {
                    pos = self.skip(bytes, pos, detail)?;
                    continue;
                }
                Err(detail) => return Err(Stop::Damaged(detail)),
            };
            let damaged = |detail: String| Stop::Damaged(format!("at offset {}: {detail}", record.offset));
            if pos == MAGIC.len() {
                if record.opcode != op::HEADER {
                    return Err(damaged(format!("the first record is a {}, not a header", framing::opcode_name(record.opcode))));
                }
                let header = framing::header(record.body).map_err(damaged)?;
                (self.profile, self.library) = (header.profile, header.library);
                pos = record.end;
                continue;
            }
            let read = match record.opcode {
                op::HEADER => Err(Stop::Damaged("a second header record".into())),
                op::FOOTER => {
                    framing::footer(record.body).map_err(damaged)?;
                    let tail = bytes.get(record.end..).unwrap_or_default();
                    if let Some(after) = tail.strip_prefix(MAGIC) {
                        // Garbage after the end is named as such: the run itself is whole.
                        self.trailing_bytes = after.len() as u64;
                        if !after.is_empty() {
                            return Err(Stop::Damaged(format!(
                                "{} bytes of garbage after the end magic (every record before it read)",
                                after.len()
                            )));
                        }
                        return Ok(());
                    }
                    return Err(damaged(format!("the footer is followed by {} bytes, not the 8-byte end magic", tail.len())));
                }
                // The summary repeats schemas and channels and indexes the
                // data section; reading the data section gave all of it.
                _ if !in_data_section => Ok(()),
                op::CHUNK => self.chunk(record, inflated.remove(&record.offset)),
                op::SCHEMA | op::CHANNEL | op::MESSAGE => {
                    let mut batch = Batch::default();
                    self.add_to(&mut batch, record).map(|()| self.commit(batch)).map_err(Stop::Damaged)
                }
                op::METADATA => framing::metadata(record.body)
                    .map(|m| {
                        self.metadata_records.insert(m.name, m.metadata);
                    })
                    .map_err(Stop::Damaged),
                op::ATTACHMENT => framing::attachment(record.body).map(|a| self.attachments.push(a)).map_err(Stop::Damaged),
                op::DATA_END => {
                    let saved = framing::data_end_crc(record.body).map_err(damaged)?;
                    let computed = crc32fast::hash(bytes.get(..record.offset).unwrap_or_default());
                    // After a skipped region the section's CRC cannot match: that damage is named already.
                    if saved != 0 && saved != computed && self.skipped.is_empty() {
                        return Err(damaged(format!("data section CRC mismatch (saved {saved:08x}, computed {computed:08x})")));
                    }
                    in_data_section = false;
                    Ok(())
                }
                // Message indexes, private records.
                _ => Ok(()),
            };
            pos = match read {
                Ok(()) => record.end,
                Err(Stop::Damaged(detail)) if in_data_section => self.skip(bytes, record.offset, detail)?,
                Err(e) => return Err(e),
            };
        }
    }

    /// Skips the damaged region starting at `at` up to the next sound chunk or data
    /// end, noting it; `Err` when nothing sound follows.
    fn skip(&mut self, bytes: &[u8], at: usize, reason: String) -> Result<usize, Stop> {
        let Some(next) = crate::resync::resync(bytes, at + 1) else {
            let n = self.skipped.len();
            let before = if n == 0 { String::new() } else { format!(" ({n} damaged regions skipped before)") };
            return Err(Stop::Damaged(format!("at offset {at}: {reason}; nothing sound follows{before}")));
        };
        self.skipped.push(crate::resync::Skipped { offset: at as u64, bytes: (next - at) as u64, reason });
        Ok(next)
    }

    /// Reads one chunk whole: its records count only if all of them parse.
    /// `inflated` is its records already decompressed (see [`inflate_chunks`]).
    fn chunk(&mut self, record: Framed<'_>, inflated: Option<Result<Vec<u8>, DecompressError>>) -> Result<(), Stop> {
        let at = record.offset;
        let damaged = |detail: String| Stop::Damaged(format!("in the chunk at offset {at}: {detail}"));
        let chunk = framing::chunk(record.body).map_err(damaged)?;
        let records = match framing::chunk_records(&chunk, inflated) {
            Ok(records) => records,
            Err(framing::ChunkFault::Unsupported(compression)) => {
                return Err(Stop::Fatal(ReadError::Mcap(format!(
                    "the chunk at offset {at} is compressed with {compression:?}; pia reads uncompressed, zstd and lz4 chunks"
                ))));
            }
            Err(framing::ChunkFault::Damaged(detail)) => return Err(damaged(detail)),
        };
        let mut batch = Batch::default();
        let mut pos = 0;
        while let Some(inner) = framing::frame(&records, pos).map_err(damaged)? {
            if matches!(inner.opcode, op::SCHEMA | op::CHANNEL | op::MESSAGE) {
                self.add_to(&mut batch, inner).map_err(|d| damaged(format!("record at {}: {d}", inner.offset)))?;
            }
            pos = inner.end;
        }
        self.commit(batch);
        self.complete_chunks += 1;
        Ok(())
    }

    /// Parses a schema, channel or message record into `batch`, checking it
    /// against what was read before.
    fn add_to(&self, batch: &mut Batch, record: Framed<'_>) -> Result<(), String> {
        match record.opcode {
            op::SCHEMA => {
                let s = framing::schema(record.body)?;
                if s.id == 0 {
                    return Err("a schema with id 0".into());
                }
                define(&self.schemas, &mut batch.schemas, s.id, s, "schema")?;
            }
            op::CHANNEL => {
                let c = framing::channel(record.body)?;
                if c.schema_id != 0 && !self.schemas.contains_key(&c.schema_id) && !batch.schemas.contains_key(&c.schema_id) {
                    return Err(format!("channel {} ({}) uses unknown schema {}", c.id, c.topic, c.schema_id));
                }
                define(&self.channels, &mut batch.channels, c.id, c, "channel")?;
            }
            op::MESSAGE => {
                let m = framing::message(record.body)?;
                if !self.channels.contains_key(&m.channel_id) && !batch.channels.contains_key(&m.channel_id) {
                    return Err(format!("a message on unknown channel {}", m.channel_id));
                }
                batch.messages.push(m);
            }
            _ => {}
        }
        Ok(())
    }

    fn commit(&mut self, batch: Batch) {
        self.schemas.extend(batch.schemas);
        self.channels.extend(batch.channels);
        self.messages.extend(batch.messages);
    }
}
