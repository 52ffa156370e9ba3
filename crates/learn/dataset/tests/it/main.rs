//! The integration tests of `pia-dataset`, one binary: each file here is a module (one link
//! of the crate's dependencies, not one per file).

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

mod bags;
mod common;
mod conformance;
mod errors;
mod h5_import;
mod independent;
mod recompute;
mod roundtrip;
mod sheet;
mod sim_windows;
mod throughput;
mod truncation;
mod windows;
mod windows_support;
