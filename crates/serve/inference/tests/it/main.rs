//! The integration tests of `pia-inference`, one binary: each file here is a module (one link
//! of the crate's dependencies, not one per file).

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

mod bundle;
mod hostile;
mod inputs;
mod service;
mod streaming;
