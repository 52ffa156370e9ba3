//! pia's one way to open a file it was given.
//!
//! A path on a command line, in a config or in a bag's metadata may name
//! anything: a folder, a character device such as `/dev/zero` (which reads for
//! ever), a named pipe (which blocks until a writer comes, then streams without
//! end), a socket, or a regular file far larger than the kind of document it is
//! meant to be. Every loader in pia reads through this crate, so each of those
//! gets one clear error naming the path, and the cost of a read is bounded by
//! the cap of its [`Kind`]:
//!
//! | kind | cap | read by |
//! |---|---|---|
//! | [`Kind::Config`] | 1 MiB | TOML configs, scenarios, plans, cohorts, manifests, `metadata.yaml`, Zenoh configs |
//! | [`Kind::Document`] | 16 MiB | `pia step` situation documents, model artifacts' JSON |
//! | [`Kind::Map`] | 8 MiB | lab maps |
//! | [`Kind::Weights`] | 2 GiB | a model's weights (burnpack) |
//! | [`Kind::Recording`] | 8 GiB | one recording file (MCAP, `.db3`, HDF5, zstd), a window set's binary |
//!
//! A file is checked before it is opened (a regular file, not over the cap) and
//! read with the cap again, so a file that grows while read is refused too.
//!
//! ```
//! let dir = std::env::temp_dir().join(format!("pia-files-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! let path = dir.join("robot.toml");
//! std::fs::write(&path, "name = \"tiago\"\n").unwrap();
//! assert_eq!(pia_files::read_text(&path, pia_files::Kind::Config).unwrap(), "name = \"tiago\"\n");
//! let err = pia_files::read_text(&dir, pia_files::Kind::Config).unwrap_err();
//! assert!(err.to_string().contains("a folder"), "{err}");
//! std::fs::remove_dir_all(&dir).unwrap();
//! ```
#![warn(missing_docs)]

use std::io::Read as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// What a file is meant to be; names its size cap in errors.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    /// A configuration: TOML configs, scenarios, plans, cohorts, JSON manifests,
    /// a bag's `metadata.yaml`, a Zenoh config. 1 MiB.
    Config,
    /// A situation document (`pia step`) or a model artifact's JSON. 16 MiB.
    Document,
    /// A lab map. 8 MiB.
    Map,
    /// A model's weights. 2 GiB.
    Weights,
    /// One recording file or a window set's binary, read whole into memory. 8 GiB
    /// (rosbag2 splits a longer recording into several files).
    Recording,
}

impl Kind {
    /// The largest file of this kind pia reads, bytes.
    pub const fn max_bytes(self) -> u64 {
        const MIB: u64 = 1 << 20;
        match self {
            Kind::Config => MIB,
            Kind::Document => 16 * MIB,
            Kind::Map => 8 * MIB,
            Kind::Weights => 2048 * MIB,
            Kind::Recording => 8192 * MIB,
        }
    }

    /// The kind in words, for errors.
    pub const fn name(self) -> &'static str {
        match self {
            Kind::Config => "a configuration file",
            Kind::Document => "a document",
            Kind::Map => "a map",
            Kind::Weights => "a model's weights",
            Kind::Recording => "a recording file",
        }
    }
}

/// What a path that is not a regular file is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NotRegular {
    /// A directory.
    Folder,
    /// A character or block device (`/dev/zero`, `/dev/sda`).
    Device,
    /// A named pipe (FIFO).
    Pipe,
    /// A Unix socket.
    Socket,
    /// Anything else the system reports.
    Other,
}

impl std::fmt::Display for NotRegular {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            NotRegular::Folder => "a folder",
            NotRegular::Device => "a device",
            NotRegular::Pipe => "a named pipe",
            NotRegular::Socket => "a socket",
            NotRegular::Other => "not a file",
        })
    }
}

/// Why a file was not read.
#[derive(Debug, Clone, thiserror::Error)]
pub enum FileError {
    /// The system refused: missing, no permission, an I/O error.
    #[error("{}: {source}", path.display())]
    Io {
        /// The path given.
        path: PathBuf,
        /// The system's error (shared, so the error stays `Clone`).
        #[source]
        source: Arc<std::io::Error>,
    },
    /// The path is a folder, a device, a pipe or a socket.
    #[error("{}: is {found}, not a regular file ({} expected)", path.display(), kind.name())]
    NotAFile {
        /// The path given.
        path: PathBuf,
        /// What it is.
        found: NotRegular,
        /// What it was meant to be.
        kind: Kind,
    },
    /// The file is larger than its kind's cap, or grew past it while read.
    #[error("{}: {bytes} bytes or more, larger than {} may be ({} bytes)", path.display(), kind.name(), kind.max_bytes())]
    TooLarge {
        /// The path given.
        path: PathBuf,
        /// Its size when refused (at least this many bytes).
        bytes: u64,
        /// What it was meant to be.
        kind: Kind,
    },
    /// The file is meant to be text and is not UTF-8.
    #[error("{}: is not UTF-8 text (invalid byte at offset {offset})", path.display())]
    NotText {
        /// The path given.
        path: PathBuf,
        /// Where the first invalid byte is.
        offset: usize,
    },
}

impl FileError {
    /// Whether the file does not exist (so an optional file may be skipped).
    pub fn is_not_found(&self) -> bool {
        matches!(self, FileError::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound)
    }

    /// The path the error is about.
    pub fn path(&self) -> &Path {
        match self {
            FileError::Io { path, .. }
            | FileError::NotAFile { path, .. }
            | FileError::TooLarge { path, .. }
            | FileError::NotText { path, .. } => path,
        }
    }
}

fn io_error(path: &Path) -> impl FnOnce(std::io::Error) -> FileError + '_ {
    move |e| FileError::Io { path: path.to_owned(), source: Arc::new(e) }
}

fn not_regular(file_type: std::fs::FileType) -> NotRegular {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt as _;
        if file_type.is_char_device() || file_type.is_block_device() {
            return NotRegular::Device;
        }
        if file_type.is_fifo() {
            return NotRegular::Pipe;
        }
        if file_type.is_socket() {
            return NotRegular::Socket;
        }
    }
    if file_type.is_dir() { NotRegular::Folder } else { NotRegular::Other }
}

/// Checks that `path` is a regular file (links followed) within `kind`'s cap,
/// without reading it; returns its size. For files another library opens
/// (model weights, HDF5, a Zenoh config).
///
/// # Errors
/// [`FileError::Io`], [`FileError::NotAFile`], [`FileError::TooLarge`].
pub fn check(path: &Path, kind: Kind) -> Result<u64, FileError> {
    let meta = std::fs::metadata(path).map_err(io_error(path))?;
    if !meta.is_file() {
        return Err(FileError::NotAFile { path: path.to_owned(), found: not_regular(meta.file_type()), kind });
    }
    if meta.len() > kind.max_bytes() {
        return Err(FileError::TooLarge { path: path.to_owned(), bytes: meta.len(), kind });
    }
    Ok(meta.len())
}

/// Reads a whole regular file of `kind`, bounded by its cap.
///
/// # Errors
/// As [`check`]; [`FileError::TooLarge`] also for a file that grew past the cap
/// while it was read.
pub fn read(path: &Path, kind: Kind) -> Result<Vec<u8>, FileError> {
    let len = check(path, kind)?;
    let cap = kind.max_bytes();
    let file = std::fs::File::open(path).map_err(io_error(path))?;
    // The size seen a moment ago, plus one page for a file still being written.
    let mut bytes = Vec::with_capacity(usize::try_from(len.saturating_add(4096).min(cap)).unwrap_or(0));
    file.take(cap + 1).read_to_end(&mut bytes).map_err(io_error(path))?;
    if bytes.len() as u64 > cap {
        return Err(FileError::TooLarge { path: path.to_owned(), bytes: bytes.len() as u64, kind });
    }
    Ok(bytes)
}

/// Reads a whole regular file of `kind` as UTF-8 text, bounded by its cap.
///
/// # Errors
/// As [`read`]; [`FileError::NotText`] for bytes that are not UTF-8.
pub fn read_text(path: &Path, kind: Kind) -> Result<String, FileError> {
    String::from_utf8(read(path, kind)?)
        .map_err(|e| FileError::NotText { path: path.to_owned(), offset: e.utf8_error().valid_up_to() })
}

/// As [`read_text`], with `None` for a file that does not exist (an optional file).
///
/// # Errors
/// As [`read_text`], except a missing file.
pub fn read_text_if_exists(path: &Path, kind: Kind) -> Result<Option<String>, FileError> {
    match read_text(path, kind) {
        Ok(text) => Ok(Some(text)),
        Err(e) if e.is_not_found() => Ok(None),
        Err(e) => Err(e),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_regular_file_is_read_and_a_folder_is_named() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.toml");
        std::fs::write(&p, "x = 1").unwrap();
        assert_eq!(read_text(&p, Kind::Config).unwrap(), "x = 1");
        let err = read(dir.path(), Kind::Config).unwrap_err();
        assert!(matches!(err, FileError::NotAFile { found: NotRegular::Folder, kind: Kind::Config, .. }), "{err:?}");
        assert_eq!(err.path(), dir.path());
    }

    #[test]
    fn devices_and_pipes_are_refused_without_reading() {
        // /dev/zero reads for ever: a read would hang the test, the check refuses at once.
        let err = read(Path::new("/dev/zero"), Kind::Config).unwrap_err();
        assert!(matches!(err, FileError::NotAFile { found: NotRegular::Device, .. }), "{err:?}");
        assert!(err.to_string().contains("/dev/zero: is a device"), "{err}");
        let dir = tempfile::tempdir().unwrap();
        let fifo = dir.path().join("fifo");
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        if made.is_ok_and(|s| s.success()) {
            // Opening a FIFO with no writer blocks: the check must come first.
            let err = read_text(&fifo, Kind::Document).unwrap_err();
            assert!(matches!(err, FileError::NotAFile { found: NotRegular::Pipe, .. }), "{err:?}");
        }
    }

    #[test]
    fn a_file_over_the_cap_is_refused_and_text_must_be_utf8() {
        let dir = tempfile::tempdir().unwrap();
        let big = dir.path().join("big.toml");
        let f = std::fs::File::create(&big).unwrap();
        f.set_len(Kind::Config.max_bytes() + 1).unwrap();
        let err = read(&big, Kind::Config).unwrap_err();
        assert!(matches!(err, FileError::TooLarge { bytes, .. } if bytes == Kind::Config.max_bytes() + 1), "{err:?}");
        // The same size is fine for a document.
        assert_eq!(read(&big, Kind::Document).unwrap().len() as u64, Kind::Config.max_bytes() + 1);
        let bin = dir.path().join("bin.toml");
        std::fs::write(&bin, b"ok\xff\xfe").unwrap();
        assert!(matches!(read_text(&bin, Kind::Config), Err(FileError::NotText { offset: 2, .. })));
    }

    #[test]
    fn a_missing_optional_file_is_none_and_other_errors_stay() {
        let dir = tempfile::tempdir().unwrap();
        assert_eq!(read_text_if_exists(&dir.path().join("absent.json"), Kind::Config).unwrap(), None);
        assert!(read_text_if_exists(dir.path(), Kind::Config).is_err());
        let err = read(&dir.path().join("absent"), Kind::Config).unwrap_err();
        assert!(err.is_not_found());
        assert!(std::error::Error::source(&err).is_some(), "the system's error is kept as the source");
    }

    #[test]
    fn caps_grow_with_the_kind() {
        let kinds = [Kind::Config, Kind::Map, Kind::Document, Kind::Weights, Kind::Recording];
        assert!(kinds.windows(2).all(|w| w[0].max_bytes() < w[1].max_bytes()));
    }
}
