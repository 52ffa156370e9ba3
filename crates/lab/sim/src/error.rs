//! Typed errors of the simulator.

use thiserror::Error;

/// What can go wrong setting up or running a simulation.
#[derive(Debug, Error)]
pub enum SimError {
    /// A scenario that cannot be used: unknown, unreadable, inconsistent, or its map.
    #[error(transparent)]
    Scenario(#[from] pia_control::ScenarioError),
    /// Parameters of the force model or the sensors that cannot be used.
    #[error("parameters")]
    Params(#[from] pia_forcemodel::ParamsError),
    /// A sensor noise level that is no standard deviation.
    #[error("sensor noise")]
    Noise(#[from] rand_distr::NormalError),
    /// Node settings or a goal the controller node cannot run with.
    #[error("controller node")]
    Setup(#[source] pia_control::SetupError),
    /// A cohort configuration that cannot be used.
    #[error("cohort: {0}")]
    Cohort(String),
}

impl From<pia_control::SetupError> for SimError {
    fn from(e: pia_control::SetupError) -> Self {
        match e {
            pia_control::SetupError::Params(p) => SimError::Params(p),
            other => SimError::Setup(other),
        }
    }
}
