//! The integration tests of `pia-dataset`, one binary: each file here is a module (one link
//! of the crate's dependencies, not one per file).

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

mod bag_windows;
/// The recordings' test helpers (a run written, a scan), shared with `pia-recordings`'s tests.
#[path = "../../../recordings/tests/it/common/mod.rs"]
mod common;
mod h5_import;
mod inputs;
mod recompute;
mod sheet;
mod sim_windows;
mod splits;
mod windows;
mod windows_support;
