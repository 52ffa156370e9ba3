//! Finding the way back into a damaged MCAP file: after a region that does not read
//! (a flipped bit in a length, a chunk whose CRC fails), the next record that is
//! certainly sound — a chunk whose structure and CRC check, or the data end.

use mcap::records::op;
use serde::{Deserialize, Serialize};

use crate::framing;

/// A region of a recording that was damaged and skipped; reading went on after it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Skipped {
    /// Where the region starts (byte offset in its file).
    pub offset: u64,
    /// Its length [bytes].
    pub bytes: u64,
    /// What was wrong at its start.
    pub reason: String,
}

/// True if `body` is a chunk whose fields agree with its length and whose records
/// inflate (when compressed) to the size and CRC it states.
pub(crate) fn chunk_is_sound(body: &[u8]) -> bool {
    let Ok(chunk) = framing::chunk(body) else { return false };
    // Its records end exactly at the end of the record.
    if chunk.records.as_ptr_range().end != body.as_ptr_range().end {
        return false;
    }
    let limit = chunk.uncompressed_size.min(crate::compression::MAX_DECOMPRESSED);
    let inflated;
    let records: &[u8] = if chunk.compression.is_empty() {
        chunk.records
    } else {
        match crate::compression::inflate(&chunk.compression, chunk.records, limit) {
            Some(Ok(v)) => {
                inflated = v;
                &inflated
            }
            _ => return false,
        }
    };
    records.len() as u64 == chunk.uncompressed_size
        && (chunk.uncompressed_crc == 0 || chunk.uncompressed_crc == crc32fast::hash(records))
}

/// The offset of the first record at or after `from` that is a sound chunk or a
/// data-end record (`None`: nothing sound follows). Linear in the bytes scanned: a
/// candidate is only weighed where the opcode byte matches and its length fits.
pub(crate) fn resync(bytes: &[u8], from: usize) -> Option<usize> {
    let mut p = from;
    while p < bytes.len() {
        let rel = bytes.get(p..)?.iter().position(|&b| b == op::CHUNK || b == op::DATA_END)?;
        p += rel;
        if let Ok(Some(r)) = framing::frame(bytes, p) {
            let sound = match r.opcode {
                op::DATA_END => r.body.len() == 4,
                _ => chunk_is_sound(r.body),
            };
            if sound {
                return Some(p);
            }
        }
        p += 1;
    }
    None
}

/// True for an opcode the MCAP specification defines (0x01–0x0F) or leaves to
/// private records (0x80 and above): anything else in a data section is damage.
pub(crate) fn known_opcode(opcode: u8) -> bool {
    (0x01..=0x0F).contains(&opcode) || opcode >= 0x80
}
