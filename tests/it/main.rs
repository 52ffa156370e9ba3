//! The integration tests of `pia`, one binary: each file here is a module (one link
//! of the crate's dependencies, not one per file).

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

mod ab_cli;
mod common;
mod config_files;
mod figures;
mod figures_predictor;
mod fleet_cli;
mod fuzz_targets;
mod learn_cli;
mod live_e2e;
mod live_rmw;
mod readme;
mod robot;
mod simulate_cli;
mod step_cli;
mod view_e2e;
