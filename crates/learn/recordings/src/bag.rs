//! Every form a ROS 2 lab records, read into one [`RunReader`]: rosbag2 folders
//! (`metadata.yaml` with one or more split files, MCAP or sqlite3 storage, file- or
//! message-level zstd), bare `.mcap` files (uncompressed, zstd or lz4 chunks),
//! sqlite3 `.db3` files, and pia's own logs.
//!
//! The storage of a file is told by its first bytes, not its name: the MCAP magic,
//! SQLite's header, or a zstd frame (a file-compressed split, decompressed first).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::compression::{MAX_DECOMPRESSED, ZSTD_MAGIC, decompress_zstd};
use crate::read::{ReadError, RunReader};

/// The first 16 bytes of an SQLite 3 database.
pub(crate) const SQLITE_MAGIC: &[u8; 16] = b"SQLite format 3\0";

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

impl RunReader {
    /// Reads a recording whole into memory: a rosbag2 folder (`metadata.yaml` and
    /// its split files, MCAP or sqlite3, file- or message-level zstd), or one file
    /// (MCAP with uncompressed, zstd or lz4 chunks; sqlite3 `.db3`; either
    /// zstd-compressed), told by its first bytes.
    ///
    /// # Errors
    /// [`ReadError::Io`] if it cannot be read; [`ReadError::Bag`] for a folder
    /// whose `metadata.yaml` is missing or wrong, or lists a split that is not
    /// there; [`ReadError::Sqlite`] for a `.db3` that does not open; as
    /// [`RunReader::from_bytes`] for MCAP.
    pub fn open(path: &Path) -> Result<RunReader, ReadError> {
        open(path)
    }
}

/// Opens a recording: a rosbag2 folder, or one file in any storage pia reads.
fn open(path: &Path) -> Result<RunReader, ReadError> {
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
