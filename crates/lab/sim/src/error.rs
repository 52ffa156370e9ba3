//! Typed errors of the simulator.

use std::path::PathBuf;

use thiserror::Error;

/// What can go wrong setting up or running a simulation.
#[derive(Debug, Error)]
pub enum SimError {
    /// A scenario that cannot be used (unknown name, inconsistent values).
    #[error("scenario: {0}")]
    Scenario(String),
    /// A scenario file that cannot be read, or is not a bounded regular file.
    #[error("scenario")]
    ScenarioFile(#[source] pia_files::FileError),
    /// A scenario file that is not a scenario (TOML, fields).
    #[error("scenario {}: {source}", path.display())]
    ScenarioToml {
        /// The file (empty for a built-in text).
        path: PathBuf,
        /// What the parser said.
        #[source]
        source: Box<toml::de::Error>,
    },
    /// A scenario's map that does not build.
    #[error("scenario {scenario}: its map")]
    Map {
        /// The scenario.
        scenario: String,
        /// Why.
        #[source]
        source: pia_forcemodel::MapError,
    },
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
