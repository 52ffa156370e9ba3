//! The integration tests of `pia-recordings`, one binary: each file here is a module (one
//! link of the crate's dependencies, not one per file).

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

mod bags;
mod common;
mod conformance;
mod errors;
mod framing;
mod independent;
mod metadata;
mod roundtrip;
mod throughput;
mod truncation;
