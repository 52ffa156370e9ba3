//! The learned intent predictor: a Burn CNN-LSTM that predicts the next second of human force, with its baselines.
//!
//! - [`CnnLstm`] / [`CnnLstmConfig`]: the network (device-agnostic: the binary picks
//!   `Device::flex()` on CPU, `Device::cuda(0)` behind the `cuda` feature).
//! - [`Predictor`]: the interface every predictor implements — [`CnnLstmPredictor`],
//!   [`Persistence`] (the last force held for 1 s) and [`LinearAr`] (a linear
//!   autoregressive model fitted by least squares).
//! - [`CpuCnnLstm`]: the network's inference path on the CPU outside Burn (explicit
//!   SIMD, sparse first convolution, fused LSTM), which [`CnnLstmPredictor`] uses on
//!   `flex`; equal to Burn's forward up to float rounding. Its [`kernels`] are shared
//!   with the training's encoder backward (`pia-training`).
//! - [`Artifact`]: weights (burnpack), model config and the dataset's normalisation and
//!   layout version side by side; loading one made for another layout is an error.

mod adaptive;
mod artifact;
mod baselines;
mod calibrated;
mod cnn_lstm;
mod cpu;
mod device;
mod error;
pub mod kernels;
mod predictor;

pub use adaptive::{ADAPTATION_LIMIT, ADAPTATION_RATE, AdaptiveScale};
pub use artifact::{ARTIFACT_VERSION, Artifact, ArtifactMeta, Normalisation, config_with_defaults};
pub use baselines::{DRIFT_FRAMES, Drift, HISTORY_FEATURES, LINEAR_FEATURES, LinearAr, LinearArFit, LinearFeatures, Persistence};
pub use calibrated::{
    Calibrated, CoverageScaleFit, ResidualCovarianceFit, StepCovariance, StepScale, mahalanobis2, positive_definite,
    region_bound, residuals, scale_covariance,
};
pub use cnn_lstm::{
    CORRELATION_LIMIT, COVARIANCE_GAIN, CnnLstm, CnnLstmConfig, LOG_SCALE_LIMIT, MAX_PARAMETERS, OutputLayout,
    cholesky_covariance,
};
pub use cpu::CpuCnnLstm;
pub use device::DeviceName;
pub use error::ModelError;
pub use predictor::{
    CnnLstmPredictor, HORIZON, PAST, Prediction, Predictor, ResidualBase, SCALARS, WindowBatch, batch_tensors, decode_output,
    dense_maps, occupied_frames, step_features,
};
