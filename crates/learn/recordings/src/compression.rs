//! The compressions a recording's files and chunks come in (zstd, lz4), each
//! inflated into memory with a limit: a corrupt size field must not make the reader
//! allocate the machine's memory.

use std::io::Read;

/// The first bytes of a zstd frame.
pub(crate) const ZSTD_MAGIC: [u8; 4] = [0x28, 0xb5, 0x2f, 0xfd];
/// A decompressed file or chunk larger than this is refused (a corrupt size field
/// must not make the reader allocate the machine's memory).
pub(crate) const MAX_DECOMPRESSED: u64 = 16 << 30;

/// Decompresses zstd frames into memory, refusing more than `limit` bytes. When the
/// first frame's header states its size and that is within `limit`, the output is
/// allocated once and decoded in one call; otherwise it is streamed.
pub(crate) fn decompress_zstd(data: &[u8], limit: u64) -> Result<Vec<u8>, DecompressError> {
    let codec = |source| DecompressError::Codec { codec: "zstd", source };
    if let Ok(Some(size)) = zstd::zstd_safe::get_frame_content_size(data)
        && size <= limit
        && zstd::zstd_safe::find_frame_compressed_size(data).is_ok_and(|n| n == data.len())
        && let Ok(capacity) = usize::try_from(size)
    {
        return zstd::bulk::decompress(data, capacity).map_err(codec);
    }
    let decoder = zstd::stream::read::Decoder::new(data).map_err(codec)?;
    read_limited("zstd", decoder, limit)
}

/// Streams an LZ4 frame into memory, refusing more than `limit` bytes.
pub(crate) fn decompress_lz4(data: &[u8], limit: u64) -> Result<Vec<u8>, DecompressError> {
    read_limited("lz4", lz4_flex::frame::FrameDecoder::new(data), limit)
}

/// Inflates compressed records by their MCAP compression name, refusing more than
/// `limit` bytes (`None`: a compression pia does not read).
pub(crate) fn inflate(compression: &str, data: &[u8], limit: u64) -> Option<Result<Vec<u8>, DecompressError>> {
    match compression {
        "zstd" => Some(decompress_zstd(data, limit)),
        "lz4" => Some(decompress_lz4(data, limit)),
        _ => None,
    }
}

fn read_limited(codec: &'static str, reader: impl Read, limit: u64) -> Result<Vec<u8>, DecompressError> {
    let mut out = Vec::new();
    reader.take(limit.saturating_add(1)).read_to_end(&mut out).map_err(|source| DecompressError::Codec { codec, source })?;
    if out.len() as u64 > limit {
        return Err(DecompressError::TooLarge { codec, limit });
    }
    Ok(out)
}

/// Why compressed bytes (a file, a chunk or a message) could not be inflated.
#[derive(Debug, thiserror::Error)]
pub enum DecompressError {
    /// The codec refused the bytes (not a frame, a frame cut short, a bad checksum).
    #[error("{codec} refused the bytes")]
    Codec {
        /// `zstd` or `lz4`.
        codec: &'static str,
        /// The codec's reason.
        #[source]
        source: std::io::Error,
    },
    /// The bytes inflate past the reader's limit (a decompression bomb, or a file too large to hold).
    #[error("{codec}: decompresses to more than {limit} bytes")]
    TooLarge {
        /// `zstd` or `lz4`.
        codec: &'static str,
        /// The limit, bytes.
        limit: u64,
    },
}
