//! A self-describing model artifact: `model.bpk` (burnpack weights),
//! `model_config.json`, `artifact.json` (layout version, normalisation, model id),
//! and `linear.json` (the linear baseline fitted on the same training split).

use std::path::Path;

use burn::config::Config;
use burn::module::Module;
use burn::tensor::Device;
use serde::{Deserialize, Serialize};

use crate::baselines::LinearAr;
use crate::cnn_lstm::{CnnLstm, CnnLstmConfig};
use crate::error::ModelError;
use crate::predictor::{CnnLstmPredictor, ResidualBase};

/// Version of the artifact folder's format: 2 added [`ArtifactMeta::residual`]
/// (version-1 folders still load, as residuals over persistence); 3 stores the
/// window contract's own [`Normalisation`] (`mean`, `std`, `frames`), where 1 and 2
/// repeated the force and velocity statistics beside the scalars' (still read, and
/// checked to agree).
pub const ARTIFACT_VERSION: u32 = 3;

pub use pia_window::Normalisation;

/// `artifact.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ArtifactMeta {
    /// [`ARTIFACT_VERSION`].
    pub artifact_version: u32,
    /// The dataset layout the model was trained on.
    pub layout_version: u32,
    /// A name for the model (shown in predictions).
    pub model_id: String,
    /// Input normalisation.
    pub normalisation: Normalisation,
    /// Grid side the model expects.
    pub map_cells: usize,
    /// What the network's output is a residual over (absent in version 1: persistence).
    #[serde(default)]
    pub residual: ResidualBase,
    /// The factor per horizon step that the uncertainty head's covariances are
    /// multiplied by, fitted after training on the training and validation splits so
    /// that the 90 % region holds 90 % of them (`CoverageScaleFit`); absent: none (1).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub covariance_scale: Option<crate::StepScale>,
    /// A point model's covariance per step `[xx, xy, yy]` [N²]: the second moment of
    /// its residuals on the training and validation windows, scaled so that its 90 %
    /// region holds 90 % of them (fitted after training); every prediction carries it.
    /// Absent: predictions without a covariance (a model trained before it existed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub covariance: Option<crate::StepCovariance>,
    /// The optional inputs each frame gives the network beside its scalars, in the
    /// window config's order (`pia_window::InputGroup`); empty, and then not written:
    /// none (every model before they existed).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub inputs: Vec<pia_window::InputGroup>,
    /// Their normalisation (the training split's), for windows of another set.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub input_normalisation: Option<pia_window::InputNormalisation>,
    /// Anything else worth keeping (training summary, dataset manifest digest).
    #[serde(default)]
    pub notes: serde_json::Value,
}

/// A loaded artifact.
#[derive(Debug, Clone)]
pub struct Artifact {
    /// Its metadata.
    pub meta: ArtifactMeta,
    /// The model's sizes.
    pub config: CnnLstmConfig,
    /// The CNN-LSTM ready to predict.
    pub predictor: CnnLstmPredictor,
    /// The linear baseline, if saved with it.
    pub linear: Option<LinearAr>,
}

fn io(dir: &Path, file: &str, source: std::io::Error) -> ModelError {
    ModelError::ArtifactIo { path: dir.join(file), source }
}

fn json(dir: &Path, file: &str, source: serde_json::Error) -> ModelError {
    ModelError::ArtifactJson { path: dir.join(file), source }
}

fn err(path: &Path, reason: impl Into<String>) -> ModelError {
    ModelError::Artifact { path: path.display().to_string(), reason: reason.into() }
}

impl Artifact {
    /// An artifact with fresh (untrained) weights and identity normalisation, for data
    /// layout `layout_version`: benchmarks, tests and dry runs of the serving path.
    pub fn untrained(config: CnnLstmConfig, model_id: &str, layout_version: u32, device: &Device) -> Self {
        let norm = Normalisation::identity();
        let meta = ArtifactMeta {
            artifact_version: ARTIFACT_VERSION,
            layout_version,
            model_id: model_id.into(),
            normalisation: norm.clone(),
            map_cells: config.map_cells,
            residual: ResidualBase::Persistence,
            covariance_scale: None,
            covariance: None,
            inputs: Vec::new(),
            input_normalisation: None,
            notes: serde_json::Value::Null,
        };
        let predictor = CnnLstmPredictor::new(config.init(device), config.map_cells, norm, device.clone());
        Self { meta, config, predictor, linear: None }
    }

    /// Saves weights, config and metadata into `dir` (created).
    pub fn save(
        dir: &Path,
        model: &CnnLstm,
        config: &CnnLstmConfig,
        meta: &ArtifactMeta,
        linear: Option<&LinearAr>,
    ) -> Result<(), ModelError> {
        std::fs::create_dir_all(dir).map_err(|source| ModelError::ArtifactIo { path: dir.to_owned(), source })?;
        model
            .clone()
            .save_file(dir.join("model.bpk"))
            .map_err(|source| ModelError::Record { path: dir.join("model.bpk"), source })?;
        config.save(dir.join("model_config.json")).map_err(|source| io(dir, "model_config.json", source))?;
        let m = serde_json::to_string_pretty(meta).map_err(|source| json(dir, "artifact.json", source))?;
        std::fs::write(dir.join("artifact.json"), m).map_err(|source| io(dir, "artifact.json", source))?;
        if let Some(l) = linear {
            let t = serde_json::to_string(l).map_err(|source| json(dir, "linear.json", source))?;
            std::fs::write(dir.join("linear.json"), t).map_err(|source| io(dir, "linear.json", source))?;
        }
        Ok(())
    }

    /// Loads an artifact for data layout `expected_layout` on `device`.
    pub fn load(dir: &Path, expected_layout: u32, device: &Device) -> Result<Self, ModelError> {
        use pia_files::Kind;
        let text = pia_files::read_text(&dir.join("artifact.json"), Kind::Document)?;
        let meta: ArtifactMeta = serde_json::from_str(&text).map_err(|source| json(dir, "artifact.json", source))?;
        if !(1..=ARTIFACT_VERSION).contains(&meta.artifact_version) {
            return Err(err(dir, format!("artifact format {} (this build reads {ARTIFACT_VERSION})", meta.artifact_version)));
        }
        if meta.layout_version != expected_layout {
            return Err(ModelError::Layout {
                path: dir.display().to_string(),
                found: meta.layout_version,
                expected: expected_layout,
            });
        }
        // Burn opens these two itself: each must be a bounded regular file first.
        pia_files::check(&dir.join("model_config.json"), Kind::Config)?;
        pia_files::check(&dir.join("model.bpk"), Kind::Weights)?;
        let text = pia_files::read_text(&dir.join("model_config.json"), Kind::Config)?;
        let config = config_with_defaults(&text, &CnnLstmConfig::new())
            .map_err(|source| ModelError::Config { path: dir.join("model_config.json"), source })?;
        config.check_sizes().map_err(|e| err(dir, format!("model_config.json: {e}")))?;
        if config.map_cells != meta.map_cells {
            return Err(err(dir, format!("model_config.json says {} cells, artifact.json {}", config.map_cells, meta.map_cells)));
        }
        let width = pia_window::N_SCALARS + pia_window::input_width(&meta.inputs);
        let contract = (width, pia_window::PAST, pia_window::HORIZON);
        if (config.scalar_features, config.past, config.horizon) != contract {
            return Err(err(
                dir,
                format!(
                    "model_config.json has {} scalar features, {} past and {} predicted steps; the window contract with its inputs {:?} has {:?}",
                    config.scalar_features, config.past, config.horizon, meta.inputs, contract
                ),
            ));
        }
        let inputs_normalised = match &meta.input_normalisation {
            None => meta.inputs.is_empty(),
            Some(n) => n.is_valid_for(pia_window::input_width(&meta.inputs)) && !meta.inputs.is_empty(),
        };
        if !inputs_normalised {
            return Err(err(dir, format!("artifact.json's inputs {:?} and their normalisation do not agree", meta.inputs)));
        }
        let model = config
            .init(device)
            .try_load_file(dir.join("model.bpk"))
            .map_err(|source| ModelError::Record { path: dir.join("model.bpk"), source })?;
        let linear: Option<LinearAr> = match pia_files::read_text_if_exists(&dir.join("linear.json"), Kind::Document)? {
            Some(t) => Some(serde_json::from_str(&t).map_err(|source| json(dir, "linear.json", source))?),
            None => None,
        };
        let mut predictor = CnnLstmPredictor::new(model, config.map_cells, meta.normalisation.clone(), device.clone());
        if meta.residual == ResidualBase::Linear {
            let base = linear
                .clone()
                .ok_or_else(|| err(dir, "the network predicts residuals over the linear model, and linear.json is missing"))?;
            predictor = predictor.with_linear_base(base)?;
        }
        if let Some(scale) = meta.covariance_scale {
            predictor = predictor.with_covariance_scale(scale).map_err(|e| err(dir, format!("artifact.json: {e}")))?;
        }
        if let Some(cov) = meta.covariance {
            predictor = predictor.with_fixed_covariance(cov).map_err(|e| err(dir, format!("artifact.json: {e}")))?;
        }
        Ok(Self { meta, config, predictor, linear })
    }
}

/// Parses a config's JSON with every field it lacks taken from `defaults` (objects
/// merged field by field): a config written before a field existed still loads, with
/// that field's default (the CNN-LSTM's `uncertainty`, training's `cpu_kernels`).
pub fn config_with_defaults<C: burn::config::Config>(text: &str, defaults: &C) -> Result<C, burn::config::ConfigError> {
    fn merge(base: &mut serde_json::Value, over: serde_json::Value) {
        match (base, over) {
            (serde_json::Value::Object(b), serde_json::Value::Object(o)) => {
                for (k, v) in o {
                    match b.get_mut(&k) {
                        Some(slot) => merge(slot, v),
                        None => {
                            b.insert(k, v);
                        }
                    }
                }
            }
            (slot, v) => *slot = v,
        }
    }
    let over: serde_json::Value =
        serde_json::from_str(text).map_err(|e| burn::config::ConfigError::InvalidFormat(e.to_string()))?;
    let mut base = serde_json::to_value(defaults).map_err(|e| burn::config::ConfigError::InvalidFormat(e.to_string()))?;
    merge(&mut base, over);
    C::load_binary(base.to_string().as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_config_written_before_a_field_existed_loads_with_its_default() {
        // A model_config.json of before the uncertainty head (no `uncertainty`).
        let old = r#"{"map_cells": 100, "scalar_features": 12, "past": 20, "horizon": 10,
            "channels": [8, 16, 32], "kernels": [5, 3, 3], "hidden": 48, "predict_velocity": true}"#;
        let c: CnnLstmConfig = config_with_defaults(old, &CnnLstmConfig::new()).unwrap();
        assert_eq!((c.hidden, c.predict_velocity, c.uncertainty), (48, true, false));
        // Values given win over the defaults, nested objects merged field by field.
        let c: CnnLstmConfig = config_with_defaults(r#"{"uncertainty": true}"#, &CnnLstmConfig::new()).unwrap();
        assert!(c.uncertainty && c.hidden == 64);
        // Not JSON, or a field of the wrong type: an error, not a default.
        assert!(config_with_defaults::<CnnLstmConfig>("{", &CnnLstmConfig::new()).is_err());
        assert!(config_with_defaults::<CnnLstmConfig>(r#"{"hidden": "wide"}"#, &CnnLstmConfig::new()).is_err());
    }
}
