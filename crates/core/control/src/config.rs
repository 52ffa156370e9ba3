//! What a controller process is configured by, as a file: the force model's parameters
//! and the node's settings. It is read by the robot's own processes (`pia control
//! --config`), with no simulator: the lab's configuration (`pia simulate --config`) is
//! read too, for the parts the controller shares with the lab.

use pia_forcemodel::{Params, ParamsError};
use serde::{Deserialize, Serialize};

use crate::node::NodeConfig;

/// A controller's configuration: `[params]` (the force model, eq. 1–12) and `[node]`
/// (timeouts, frames, the laser mount, asking). Missing keys take their defaults; an
/// unknown key is refused.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControlConfig {
    /// The force model's parameters (the robot's role is then set by the condition).
    pub params: Params,
    /// The node's settings (its condition is then set by the command's).
    pub node: NodeConfig,
}

/// A configuration that does not parse or whose parameters do not validate.
#[derive(Debug, thiserror::Error)]
pub enum ControlConfigError {
    /// Not TOML, or a table that is not the controller's (`[params]`, `[node]`) nor the lab's (`[episode]`).
    #[error("{0}")]
    Toml(#[from] Box<toml::de::Error>),
    /// Both forms in one file.
    #[error("a config is the controller's ([params], [node]) or the lab's ([episode]), not both: found {0}")]
    Mixed(String),
    /// Parameters out of range.
    #[error(transparent)]
    Params(#[from] ParamsError),
}

/// The lab's form: only what the controller shares with the lab is read.
#[derive(Deserialize)]
struct LabFile {
    episode: LabEpisode,
}

#[derive(Deserialize, Default)]
#[serde(default)]
struct LabEpisode {
    params: Params,
    node: NodeConfig,
    sensors: LabSensors,
}

#[derive(Deserialize)]
#[serde(default)]
struct LabSensors {
    laser_mount: [f64; 3],
}

impl Default for LabSensors {
    fn default() -> Self {
        Self { laser_mount: pia_forcemodel::TIAGO.laser_mount }
    }
}

impl ControlConfig {
    /// Reads a configuration in one of two forms, and validates its parameters:
    /// - the controller's own: `[params]` and `[node]`;
    /// - the lab's (`pia simulate --config`, with an `[episode]` table): its
    ///   `[episode.params]` and `[episode.node]`, with the laser where the lab mounts it
    ///   (`[episode.sensors] laser_mount`, TIAGo's by default), so the controller reads
    ///   the scans the lab sends. The lab's other tables are the lab's, not read here.
    ///
    /// # Errors
    /// [`ControlConfigError`] for text that does not parse, a file with both forms, or
    /// parameters out of range.
    pub fn from_toml_str(text: &str) -> Result<Self, ControlConfigError> {
        let table: toml::Table = toml::from_str(text).map_err(Box::new)?;
        let cfg = if table.contains_key("episode") {
            let own: Vec<&str> = ["params", "node"].into_iter().filter(|k| table.contains_key(*k)).collect();
            if !own.is_empty() {
                return Err(ControlConfigError::Mixed(format!("[episode] and [{}]", own.join("], ["))));
            }
            let lab: LabFile = toml::from_str(text).map_err(Box::new)?;
            let LabEpisode { params, node, sensors } = lab.episode;
            ControlConfig { params, node: NodeConfig { laser_mount: sensors.laser_mount, ..node } }
        } else {
            toml::from_str(text).map_err(Box::new)?
        };
        cfg.params.validate()?;
        Ok(cfg)
    }
}
