//! Plain CDR (XCDR1, little endian) as ROS 2 puts it on the wire.
//!
//! A hand-written serde [`Serializer`](serde::Serializer) /
//! [`Deserializer`](serde::Deserializer) pair, so that every byte is under
//! this crate's control and no dormant dependency is needed:
//!
//! - a payload starts with the 4-byte encapsulation header `00 01 00 00`
//!   (`CDR_LE`); [`to_cdr`] always writes it;
//! - primitives are aligned to their own size (1, 2, 4 or 8 bytes),
//!   counted from the first byte **after** the header; padding is zeros;
//! - `bool` is one byte (0 or 1); `string` is a `u32` length that counts the
//!   trailing NUL, then the UTF-8 bytes, then the NUL;
//! - a sequence (`T[]`, a Rust `Vec`) is a `u32` element count, then the
//!   elements; a fixed array (`T[N]`, a Rust tuple or array) is its elements
//!   with no count;
//! - struct fields follow in declaration order (the `.msg` order) with no
//!   framing; an enum is a `u32` variant index followed by its fields.
//!
//! Decoding accepts `00 01 xx xx` (the option bytes are ignored: DDS
//! implementations use them to announce trailing padding). Big-endian CDR
//! (`00 00`), parameter-list CDR and XCDR2 are rejected with
//! [`CdrError::UnsupportedEncapsulation`]: every ROS 2 platform in use is
//! little endian. Up to three zero bytes after the last field are accepted
//! as padding to a multiple of 4 (CycloneDDS pads payloads that way);
//! anything else left over is [`CdrError::TrailingBytes`].
//!
//! Decoding never panics: each read is bounds-checked, and a string or
//! sequence length larger than the bytes left is refused before anything is
//! allocated.

mod de;
mod ser;

use serde::Serialize;
use serde::de::DeserializeOwned;

/// Length of the encapsulation header that starts every payload.
pub const ENCAPSULATION_HEADER_LEN: usize = 4;

/// The encapsulation header [`to_cdr`] writes: `CDR_LE`, options zero.
pub const CDR_LE_HEADER: [u8; ENCAPSULATION_HEADER_LEN] = [0x00, 0x01, 0x00, 0x00];

/// What went wrong while encoding or decoding CDR.
///
/// Offsets are byte offsets from the start of the whole buffer, the
/// encapsulation header included, so they match a hex dump of the payload.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum CdrError {
    /// The buffer cannot even hold the 4-byte encapsulation header.
    #[error("CDR payload of {len} bytes is too short for the 4-byte encapsulation header")]
    MissingHeader {
        /// Length of the buffer.
        len: usize,
    },
    /// The first four bytes are not a CDR encapsulation header.
    #[error("bad CDR encapsulation header {bytes:02x?} (expected 00 01 xx xx)")]
    BadHeader {
        /// The four header bytes as found.
        bytes: [u8; 4],
    },
    /// A known encapsulation this codec does not decode (big endian,
    /// parameter lists, XCDR2).
    #[error("unsupported CDR encapsulation {kind} (header {bytes:02x?}); only CDR_LE (00 01) is decoded")]
    UnsupportedEncapsulation {
        /// Name of the encapsulation, such as `CDR_BE`.
        kind: &'static str,
        /// The four header bytes as found.
        bytes: [u8; 4],
    },
    /// The buffer ends before a value (or the padding before it) does.
    #[error("CDR payload too short: {needed} bytes needed at offset {offset}, {remaining} left")]
    TooShort {
        /// Bytes the next read needed (padding included).
        needed: usize,
        /// Where the read started.
        offset: usize,
        /// Bytes left in the buffer at that point.
        remaining: usize,
    },
    /// A string or sequence length prefix is larger than the rest of the buffer.
    #[error("{what} length {length} at offset {offset} exceeds the {remaining} bytes left")]
    LengthExceedsBuffer {
        /// `"string"` or `"sequence"`.
        what: &'static str,
        /// The length as read (bytes for a string, elements for a sequence).
        length: u32,
        /// Offset of the length prefix.
        offset: usize,
        /// Bytes left after the length prefix.
        remaining: usize,
    },
    /// A string's last byte (as given by its length) is not NUL.
    #[error("string at offset {offset} is not NUL-terminated")]
    StringNotNulTerminated {
        /// Offset of the string's length prefix.
        offset: usize,
    },
    /// A string's bytes are not UTF-8.
    #[error("string at offset {offset} is not valid UTF-8: {source}")]
    InvalidUtf8 {
        /// Offset of the string's length prefix.
        offset: usize,
        /// What the UTF-8 check found.
        source: std::str::Utf8Error,
    },
    /// A `bool` byte other than 0 or 1.
    #[error("invalid bool byte {value:#04x} at offset {offset}")]
    InvalidBool {
        /// The byte as found.
        value: u8,
        /// Where it was.
        offset: usize,
    },
    /// Bytes remain after the last field that are not 4-byte alignment padding.
    #[error("{count} trailing bytes after the message, starting at offset {offset}")]
    TrailingBytes {
        /// How many bytes are left over.
        count: usize,
        /// Offset of the first one.
        offset: usize,
    },
    /// A string or sequence too long for CDR's `u32` length prefix.
    #[error("{what} of length {length} does not fit CDR's u32 length prefix")]
    LengthOverflow {
        /// `"string"`, `"bytes"`, `"sequence"` or `"map"`.
        what: &'static str,
        /// The length that did not fit.
        length: usize,
    },
    /// A serde construct plain CDR cannot express (options, `char`,
    /// sequences of unknown length, self-describing reads).
    #[error("unsupported in CDR: {0}")]
    Unsupported(&'static str),
    /// An error raised by a type's own `Serialize` / `Deserialize` impl
    /// (for instance an unknown enum variant index).
    #[error("{0}")]
    Message(String),
}

impl serde::ser::Error for CdrError {
    fn custom<T: std::fmt::Display>(msg: T) -> Self {
        CdrError::Message(msg.to_string())
    }
}

impl serde::de::Error for CdrError {
    fn custom<T: std::fmt::Display>(msg: T) -> Self {
        CdrError::Message(msg.to_string())
    }
}

/// Encodes `msg` as a complete CDR payload: the `00 01 00 00` header, then
/// the body. These are the exact bytes ROS 2 (and zenoh-bridge-ros2dds, and
/// MCAP's `cdr` encoding) carry.
///
/// # Errors
/// [`CdrError::LengthOverflow`] for a string or sequence longer than
/// `u32::MAX`, [`CdrError::Unsupported`] for types CDR cannot express, and
/// whatever the type's own `Serialize` impl raises.
pub fn to_cdr<T: Serialize + ?Sized>(msg: &T) -> Result<Vec<u8>, CdrError> {
    let mut serializer = ser::CdrSerializer::new();
    msg.serialize(&mut serializer)?;
    Ok(serializer.into_bytes())
}

/// Decodes a complete CDR payload (header included) into a `T`.
///
/// # Errors
/// Every malformed input gives a [`CdrError`]; none panics.
pub fn from_cdr<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, CdrError> {
    let body = check_header(bytes)?;
    let mut deserializer = de::CdrDeserializer::new(body);
    // A struct that ended early and then missed a field without a default reports
    // the truncation, not serde's "invalid length".
    let value = T::deserialize(&mut deserializer).map_err(|e| deserializer.take_cut().unwrap_or(e))?;
    deserializer.finish()?;
    Ok(value)
}

/// Checks the encapsulation header and returns the body after it.
fn check_header(bytes: &[u8]) -> Result<&[u8], CdrError> {
    let Some((header, body)) = bytes.split_first_chunk::<ENCAPSULATION_HEADER_LEN>() else {
        return Err(CdrError::MissingHeader { len: bytes.len() });
    };
    let bytes = *header;
    if bytes[0] != 0x00 {
        return Err(CdrError::BadHeader { bytes });
    }
    let kind = match bytes[1] {
        0x01 => return Ok(body),
        0x00 => "CDR_BE",
        0x02 => "PL_CDR_BE",
        0x03 => "PL_CDR_LE",
        0x06 => "CDR2_BE",
        0x07 => "CDR2_LE",
        0x08 => "D_CDR2_BE",
        0x09 => "D_CDR2_LE",
        0x0a => "PL_CDR2_BE",
        0x0b => "PL_CDR2_LE",
        _ => return Err(CdrError::BadHeader { bytes }),
    };
    Err(CdrError::UnsupportedEncapsulation { kind, bytes })
}
