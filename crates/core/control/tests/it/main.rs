//! The integration tests of `pia-control`, one binary: each file here is a module (one link
//! of the crate's dependencies, not one per file).

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

mod ask;
mod common;
mod node;
mod scenarios;
mod step;
