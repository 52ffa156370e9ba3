//! The integration tests of `pia-experiments`, one binary: each file here is a module (one link
//! of the crate's dependencies, not one per file).

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

mod common;
mod plan_schedule;
mod run_plan;
mod stats_reference;
mod study;
