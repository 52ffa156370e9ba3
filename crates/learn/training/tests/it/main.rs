//! The integration tests of `pia-training`, one binary: each file here is a module (one link
//! of the crate's dependencies, not one per file).

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

mod adapted;
mod calibration;
mod common;
mod gradients;
mod metrics;
mod mlp;
mod train;
