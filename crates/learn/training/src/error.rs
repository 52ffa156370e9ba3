//! Typed errors of training and evaluation.

use thiserror::Error;

/// What can stop training or evaluation.
#[derive(Debug, Error)]
pub enum TrainError {
    /// The data cannot be used.
    #[error("data: {0}")]
    Data(String),
    /// The window set could not fill a batch.
    #[error("windows")]
    Windows(#[from] pia_dataset::WindowError),
    /// The model failed.
    #[error(transparent)]
    Model(#[from] pia_model::ModelError),
    /// A file could not be written or read.
    #[error("{}", path.display())]
    File {
        /// The file.
        path: std::path::PathBuf,
        /// What the OS said.
        #[source]
        source: std::io::Error,
    },
    /// A file to read that is missing, not a regular file or larger than its kind may be.
    #[error("reading")]
    Read(#[from] pia_files::FileError),
    /// A checkpoint (weights or optimiser state) the backend could not write or read.
    #[error("checkpoint {}", path.display())]
    Record {
        /// The file.
        path: std::path::PathBuf,
        /// What Burn's store said.
        #[source]
        source: burn::store::RecordError,
    },
    /// A JSON file (state, report, manifest) that could not be written or read.
    #[error("{}", path.display())]
    Json {
        /// The file.
        path: std::path::PathBuf,
        /// What the parser said.
        #[source]
        source: serde_json::Error,
    },
    /// The loss became NaN or infinite.
    #[error("training diverged at epoch {epoch} (loss {loss})")]
    Diverged {
        /// The epoch.
        epoch: usize,
        /// The loss.
        loss: f64,
    },
}
