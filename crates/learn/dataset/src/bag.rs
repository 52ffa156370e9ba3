//! Every form a ROS 2 lab records, read into one [`RunReader`]: rosbag2 folders
//! (`metadata.yaml` with one or more split files, MCAP or sqlite3 storage, file- or
//! message-level zstd), bare `.mcap` files (uncompressed, zstd or lz4 chunks),
//! sqlite3 `.db3` files, and pia's own logs.
//!
//! The storage of a file is told by its first bytes, not its name: the MCAP magic,
//! SQLite's header, or a zstd frame (a file-compressed split, decompressed first).

use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::read::{ReadError, RunReader};

/// The first bytes of a zstd frame.
pub(crate) const ZSTD_MAGIC: [u8; 4] = [0x28, 0xb5, 0x2f, 0xfd];
/// The first 16 bytes of an SQLite 3 database.
pub(crate) const SQLITE_MAGIC: &[u8; 16] = b"SQLite format 3\0";
/// A decompressed file or chunk larger than this is refused (a corrupt size field
/// must not make the reader allocate the machine's memory).
pub(crate) const MAX_DECOMPRESSED: u64 = 16 << 30;

/// `metadata.yaml` of a rosbag2 folder (the fields pia reads; the rest is ignored).
#[derive(Debug, Deserialize)]
struct MetadataFile {
    rosbag2_bagfile_information: BagInfo,
}

#[derive(Debug, Deserialize)]
struct BagInfo {
    #[serde(default)]
    version: u32,
    #[serde(default)]
    storage_identifier: String,
    #[serde(default)]
    relative_file_paths: Vec<String>,
    #[serde(default)]
    compression_format: Option<String>,
    #[serde(default)]
    compression_mode: Option<String>,
    #[serde(default)]
    custom_data: Option<BTreeMap<String, String>>,
    #[serde(default)]
    ros_distro: Option<String>,
}

/// How a rosbag2 folder's messages are compressed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Compression {
    None,
    File,
    Message,
}

fn bag_err(path: &Path, reason: impl Into<String>) -> ReadError {
    ReadError::Bag { path: path.to_owned(), reason: reason.into() }
}

/// Opens a recording: a rosbag2 folder, or one file in any storage pia reads.
pub(crate) fn open(path: &Path) -> Result<RunReader, ReadError> {
    let meta = std::fs::metadata(path).map_err(|source| ReadError::Io { path: path.to_owned(), source })?;
    if meta.is_dir() {
        return open_folder(path);
    }
    if !meta.is_file() {
        // A device or a pipe would read for ever (or until memory runs out).
        return Err(ReadError::NotAFile { path: path.to_owned() });
    }
    let bytes = pia_files::read(path, pia_files::Kind::Recording)?;
    from_file_bytes(path, bytes, "")
}

/// Whether `path` looks like a recording pia reads: a folder with `metadata.yaml`,
/// or a file named `.mcap`, `.db3`, `.mcap.zstd` or `.db3.zstd`.
pub fn is_recording(path: &Path) -> bool {
    if path.is_dir() {
        return path.join("metadata.yaml").is_file();
    }
    let name = path.file_name().map(|n| n.to_string_lossy().to_ascii_lowercase()).unwrap_or_default();
    path.is_file() && [".mcap", ".db3", ".mcap.zstd", ".db3.zstd"].iter().any(|s| name.ends_with(s))
}

/// One file's bytes, by their storage; `storage` is the folder's
/// `storage_identifier` (empty for a file on its own), checked against the bytes.
fn from_file_bytes(path: &Path, bytes: Vec<u8>, storage: &str) -> Result<RunReader, ReadError> {
    if bytes.starts_with(&ZSTD_MAGIC) {
        let inner = decompress_zstd(&bytes, MAX_DECOMPRESSED).map_err(|source| ReadError::Decompress {
            path: path.to_owned(),
            message: None,
            source,
        })?;
        return from_file_bytes(path, inner, storage);
    }
    let is_sqlite = bytes.starts_with(SQLITE_MAGIC);
    match storage {
        "mcap" if is_sqlite => Err(bag_err(path, "metadata.yaml says mcap storage, the file is an SQLite database")),
        "sqlite3" if !is_sqlite => Err(bag_err(
            path,
            "metadata.yaml says sqlite3 storage, the file is not an SQLite database (or is cut short before its header)",
        )),
        _ if is_sqlite => crate::sqlite::read(path, &bytes),
        _ => RunReader::from_bytes(bytes),
    }
}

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

fn open_folder(dir: &Path) -> Result<RunReader, ReadError> {
    let meta_path = dir.join("metadata.yaml");
    let Some(text) = pia_files::read_text_if_exists(&meta_path, pia_files::Kind::Config)? else {
        return Err(bag_err(
            dir,
            "a folder without metadata.yaml is not a rosbag2 bag (give the .mcap or .db3 file, or the bag's folder)",
        ));
    };
    let meta: MetadataFile =
        serde_yaml::from_str(&text).map_err(|source| ReadError::BagMetadata { path: meta_path.clone(), source })?;
    let info = meta.rosbag2_bagfile_information;
    let storage = info.storage_identifier.to_ascii_lowercase();
    if !matches!(storage.as_str(), "mcap" | "sqlite3") {
        return Err(bag_err(&meta_path, format!("storage {:?}: pia reads mcap and sqlite3", info.storage_identifier)));
    }
    let format = info.compression_format.clone().unwrap_or_default().to_ascii_lowercase();
    let mode = match info.compression_mode.clone().unwrap_or_default().to_ascii_lowercase().as_str() {
        "" | "none" => Compression::None,
        "file" => Compression::File,
        "message" => Compression::Message,
        other => return Err(bag_err(&meta_path, format!("compression mode {other:?}: expected none, file or message"))),
    };
    if mode != Compression::None && format != "zstd" {
        return Err(bag_err(&meta_path, format!("compression format {format:?}: rosbag2 compresses with zstd")));
    }
    if info.relative_file_paths.is_empty() {
        return Err(bag_err(&meta_path, "lists no storage files (relative_file_paths is empty)"));
    }
    let mut parts = Vec::with_capacity(info.relative_file_paths.len());
    for rel in &info.relative_file_paths {
        let rel_path = Path::new(rel);
        if rel_path.is_absolute() || rel_path.components().any(|c| matches!(c, std::path::Component::ParentDir)) {
            return Err(bag_err(&meta_path, format!("split {rel:?} is outside the bag's folder")));
        }
        let file: PathBuf = dir.join(rel_path);
        let bytes = match pia_files::read(&file, pia_files::Kind::Recording) {
            Ok(b) => b,
            Err(e) if e.is_not_found() => {
                return Err(bag_err(&meta_path, format!("lists split {rel:?}, which is not in the folder")));
            }
            Err(e) => return Err(e.into()),
        };
        if mode == Compression::File && !bytes.starts_with(&ZSTD_MAGIC) {
            return Err(bag_err(&file, "metadata.yaml says file-level zstd, the file is not a zstd frame"));
        }
        let mut part = from_file_bytes(&file, bytes, &storage).map_err(|e| in_split(e, &file))?;
        if mode == Compression::Message {
            part.decompress_messages(|data| decompress_zstd(data, MAX_DECOMPRESSED)).map_err(
                |(index, log_time_ns, source)| ReadError::Decompress {
                    path: file.clone(),
                    message: Some((index, log_time_ns)),
                    source,
                },
            )?;
        }
        parts.push(part);
    }
    let mut run = RunReader::merge(parts);
    run.set_origin(format!(
        "rosbag2 v{} ({storage}{})",
        info.version,
        info.ros_distro.map(|d| format!(", {d}")).unwrap_or_default()
    ));
    if let Some(custom) = info.custom_data {
        run.add_custom_data(custom);
    }
    Ok(run)
}

/// Names the split file in errors that do not name a path.
fn in_split(e: ReadError, file: &Path) -> ReadError {
    match e {
        ReadError::NotMcap => bag_err(file, "neither MCAP nor sqlite3"),
        ReadError::Mcap(m) => bag_err(file, m),
        other => other,
    }
}
