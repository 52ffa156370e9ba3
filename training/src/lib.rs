//! Training and evaluation of the intent predictor: a seeded, resumable Burn loop with validation and early stopping, and per-horizon metrics.
//!
//! The loop reads windows through [`WindowSource`] (implemented by the dataset's
//! window set), so it never holds more than one batch of maps. It runs on
//! `Device::flex().autodiff()` by default; the binary may pass another device.

mod error;
mod evaluate;
mod metrics;
mod source;
mod train;

pub use error::TrainError;
pub use evaluate::{Evaluation, PredictorEval, evaluate};
pub use metrics::{DIRECTION_MIN_N, HorizonMetrics, MetricsAccumulator};
pub use source::{BatchBuffers, Split, WindowSource};
pub use train::{EpochReport, TrainConfig, TrainReport, train};
