//! Typed errors of the model crate.

use thiserror::Error;

/// What can go wrong building, loading or running a predictor.
#[derive(Debug, Error)]
pub enum ModelError {
    /// A batch whose buffers disagree with its size.
    #[error("batch: {0}")]
    Shape(String),
    /// A compute device this build cannot run.
    #[error("device {0}")]
    Device(String),
    /// An artifact that cannot be read.
    #[error("artifact {path}: {reason}")]
    Artifact {
        /// The artifact folder or file.
        path: String,
        /// What is wrong.
        reason: String,
    },
    /// A file of an artifact that cannot be read or written.
    #[error("artifact file {}", path.display())]
    ArtifactIo {
        /// The file.
        path: std::path::PathBuf,
        /// What the OS said.
        #[source]
        source: std::io::Error,
    },
    /// A file of an artifact that is missing, not a regular file or larger than its kind may be.
    #[error(transparent)]
    File(#[from] pia_files::FileError),
    /// A file of an artifact that is not what it should be (JSON, fields).
    #[error("artifact file {}: {source}", path.display())]
    ArtifactJson {
        /// The file.
        path: std::path::PathBuf,
        /// What the parser said.
        #[source]
        source: serde_json::Error,
    },
    /// An artifact made for another data layout.
    #[error(
        "artifact {path} was trained on data layout {found}, this build reads layout {expected}: rebuild the windows or retrain"
    )]
    Layout {
        /// The artifact folder.
        path: String,
        /// Its layout.
        found: u32,
        /// This build's layout.
        expected: u32,
    },
    /// A weights file (burnpack) that cannot be written, read or applied.
    #[error("artifact file {}", path.display())]
    Record {
        /// The file.
        path: std::path::PathBuf,
        /// What Burn's store said.
        #[source]
        source: burn::store::RecordError,
    },
    /// A model config that cannot be read.
    #[error("artifact file {}", path.display())]
    Config {
        /// The file.
        path: std::path::PathBuf,
        /// What Burn's config loader said.
        #[source]
        source: burn::config::ConfigError,
    },
    /// A tensor's values that cannot be read back to the host.
    #[error("reading a tensor back")]
    Tensor(#[from] burn::tensor::DataError),
    /// The least-squares fit had no data or a singular system.
    #[error("fit: {0}")]
    Fit(String),
}
