//! The integration tests of `pia-msgs`, one binary: each file here is a module (one link
//! of the crate's dependencies, not one per file).

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

mod common;
mod diagnostics;
mod errors;
mod fuzz;
mod golden;
mod reference;
mod rmw;
mod roundtrip;
mod schema;
