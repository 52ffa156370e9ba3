//! Serving the intent predictor: per-robot streaming windows whose per-frame CNN features are cached, batched across robots.
//!
//! Each new frame is encoded once ([`pia_model::CnnLstm::encode_frames`] on one
//! grid) and its features kept in the robot's 20-frame ring, so a tick costs one
//! frame's convolutions plus the LSTM — not twenty. Robots due in the same tick
//! are predicted in one batched LSTM pass. The transport (Zenoh) is an adapter
//! around [`Service`] (it decodes each sample into the robot topic's typed message,
//! `pia_msgs::RunMessage`, or the robot's clock;
//! `pia_msgs/ForcePrediction` out, frames built with the training windows' own
//! transform); this crate does no I/O and reads time only from its injected
//! [`ServiceClock`].

mod bundle;
mod clock;
mod counters;
mod input;
mod service;
mod streaming;

pub use bundle::{Bundle, BundleError};
pub use input::{InputError, InputKind, ServiceError};
pub use service::{
    AssembledFrame, MAX_INPUT_BYTES, MAX_PLAN_POINTS, Service, ServiceClock, ServiceConfig, ServiceCounters, TickResolution,
    WindowFrame, to_message,
};
pub use streaming::{FrameInput, InferenceError, ModelFailure, StreamStats, StreamingPredictor};
