//! Typed errors of training and evaluation.

use thiserror::Error;

/// What can stop training or evaluation.
#[derive(Debug, Error)]
pub enum TrainError {
    /// The data cannot be used.
    #[error("data: {0}")]
    Data(String),
    /// The model failed.
    #[error(transparent)]
    Model(#[from] pia_model::ModelError),
    /// Files could not be written or read.
    #[error("{path}: {reason}")]
    Io {
        /// The file.
        path: String,
        /// What happened.
        reason: String,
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
