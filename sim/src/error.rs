//! Typed errors of the simulator.

use thiserror::Error;

/// What can go wrong setting up or running a simulation.
#[derive(Debug, Error)]
pub enum SimError {
    /// A scenario file that cannot be used.
    #[error("scenario: {0}")]
    Scenario(String),
    /// A cohort configuration that cannot be used.
    #[error("cohort: {0}")]
    Cohort(String),
    /// A message could not be encoded.
    #[error("encoding: {0}")]
    Encode(String),
}
