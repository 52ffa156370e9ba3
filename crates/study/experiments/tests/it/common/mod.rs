#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]
//! Helpers shared by the experiments' integration tests.

use std::path::Path;

use burn::tensor::Device;
use pia_model::{ARTIFACT_VERSION, Artifact, ArtifactMeta, CnnLstmConfig, Normalisation};

/// An untrained CNN-LSTM on a 20 × 20 grid (fast), with its window config beside it.
pub fn tiny_model(dir: &Path) {
    tiny_model_with(dir, false);
}

/// The same with the uncertainty head at zero (persistence, 2 N of deviation per axis).
pub fn tiny_model_with(dir: &Path, uncertainty: bool) {
    let device = Device::flex();
    let cfg = CnnLstmConfig::new().with_map_cells(20).with_uncertainty(uncertainty);
    let model = if uncertainty { cfg.init(&device).with_zero_head() } else { cfg.init(&device) };
    let meta = ArtifactMeta {
        artifact_version: ARTIFACT_VERSION,
        layout_version: pia_dataset::LAYOUT_VERSION,
        model_id: "tiny-untrained".into(),
        normalisation: {
            let mut n = Normalisation::identity();
            n.std[pia_window::HUMAN_FORCE].fill(2.0);
            n
        },
        map_cells: 20,
        residual: pia_model::ResidualBase::Persistence,
        covariance_scale: None,
        covariance: None,
        inputs: Vec::new(),
        input_normalisation: None,
        notes: serde_json::Value::Null,
    };
    Artifact::save(dir, &model, &cfg, &meta, None).unwrap();
    std::fs::write(dir.join("dataset_manifest.json"), r#"{"config": {"map_cells": 20, "map_resolution_m": 0.25}}"#).unwrap();
}
