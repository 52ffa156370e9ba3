//! Training and evaluation of the intent predictor: a seeded, resumable Burn loop with validation and early stopping, and per-horizon metrics.
//!
//! The loop reads windows through [`WindowSource`] (implemented by the dataset's
//! window set), so it never holds more than one batch of maps. It runs on
//! `Device::flex().autodiff()` by default; the binary may pass another device. On the
//! CPU the encoder's forward and backward run on pia's own kernels ([`CpuEncoder`]:
//! the inference path's convolutions and a hand-written backward) and Burn's autodiff
//! runs the LSTM, the head and the loss; elsewhere, or with
//! [`TrainConfig::cpu_kernels`] off, Burn's autodiff runs the whole network.

mod baselines;
mod calibration;
mod encoder;
mod error;
mod evaluate;
mod metrics;
mod mlp;
mod schedule;
mod source;
mod train;

pub use baselines::{RIDGE_GRID, RidgeChoice, TunedRidge, fit_ridge};
pub use calibration::{
    Calibration, CalibrationAccumulator, LEVELS, calibrate, calibration_windows, fit_covariance, fit_scale, mahalanobis2,
};
pub use encoder::{CpuEncoder, EncoderGrads};
pub use error::TrainError;
pub use evaluate::{Evaluation, PredictorEval, WindowErrors, evaluate, evaluate_adapted, evaluate_windows};
pub use metrics::{DIRECTION_MIN_N, GroupedErrors, HorizonMetrics, MetricsAccumulator, SelectBy, step_error};
pub use mlp::{MLP_INPUTS, Mlp, MlpConfig, fit_mlp};
pub use schedule::Schedule;
pub use source::{BatchBuffers, Split, WindowSource};
pub use train::{EpochReport, Keep, TrainConfig, TrainReport, batch_loss, encoder_grads, train};
