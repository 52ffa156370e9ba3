//! The `Predictor` interface and the CNN-LSTM behind it.

use burn::tensor::{Device, Tensor, TensorData};

use crate::artifact::Normalisation;
use crate::cnn_lstm::CnnLstm;
use crate::error::ModelError;

/// Past steps in a window (2 s at 10 Hz).
pub const PAST: usize = 20;
/// Predicted steps (1 s at 10 Hz).
pub const HORIZON: usize = 10;
/// Scalar features per step.
pub const SCALARS: usize = 8;

/// A batch of windows in plain buffers (row-major), as the dataset fills them.
#[derive(Debug, Clone, Copy)]
pub struct WindowBatch<'a> {
    /// Windows in the batch.
    pub batch: usize,
    /// Grid side (cells).
    pub map_cells: usize,
    /// `B × 20 × cells × cells`, 0 or 1.
    pub maps: &'a [f32],
    /// `B × 20 × 8`, normalised with the training statistics.
    pub scalars: &'a [f32],
    /// `B × 20 × 2`, the raw past human force [N] (frame C).
    pub past_force: &'a [f32],
}

impl WindowBatch<'_> {
    /// Checks the buffers' lengths.
    pub fn check(&self) -> Result<(), ModelError> {
        let b = self.batch;
        let want = [
            ("maps", b * PAST * self.map_cells * self.map_cells, self.maps.len()),
            ("scalars", b * PAST * SCALARS, self.scalars.len()),
            ("past_force", b * PAST * 2, self.past_force.len()),
        ];
        for (name, expect, got) in want {
            if expect != got {
                return Err(ModelError::Shape(format!("{name} has {got} values, expected {expect} for {b} windows")));
            }
        }
        Ok(())
    }

    /// The last past force of window `i`.
    pub fn last_force(&self, i: usize) -> [f32; 2] {
        let o = (i * PAST + PAST - 1) * 2;
        [self.past_force[o], self.past_force[o + 1]]
    }
}

/// One window's prediction: 10 future forces [N] (frame C), optionally velocities.
#[derive(Debug, Clone, PartialEq)]
pub struct Prediction {
    /// Force at each horizon step.
    pub force: [[f32; 2]; HORIZON],
    /// Velocity (linear, angular) at each step, when the model predicts it.
    pub velocity: Option<[[f32; 2]; HORIZON]>,
}

/// Anything that predicts the next second of human force from a window.
pub trait Predictor {
    /// Short name (`cnn_lstm`, `persistence`, `linear`).
    fn name(&self) -> &'static str;
    /// Predicts every window of the batch.
    fn predict(&self, batch: &WindowBatch<'_>) -> Result<Vec<Prediction>, ModelError>;
}

/// The CNN-LSTM as a [`Predictor`]: its output is a normalised residual over
/// persistence, `force_k = last_force + out_k · force_std`.
#[derive(Debug, Clone)]
pub struct CnnLstmPredictor {
    /// The network.
    pub model: CnnLstm,
    /// The statistics it was trained with.
    pub norm: Normalisation,
    /// The device it runs on.
    pub device: Device,
    /// Whether the head also predicts velocity.
    pub predict_velocity: bool,
}

/// Turns the network's output `[B, horizon, k]` into predictions.
pub fn decode_output(out: Vec<f32>, batch: &WindowBatch<'_>, per_step: usize, norm: &Normalisation) -> Vec<Prediction> {
    (0..batch.batch)
        .map(|i| {
            let last = batch.last_force(i);
            let mut force = [[0.0; 2]; HORIZON];
            let mut vel = [[0.0; 2]; HORIZON];
            for k in 0..HORIZON {
                let o = (i * HORIZON + k) * per_step;
                for d in 0..2 {
                    force[k][d] = last[d] + out[o + d] * norm.force_std[d];
                }
                if per_step == 4 {
                    for d in 0..2 {
                        vel[k][d] = norm.velocity_mean[d] + out[o + 2 + d] * norm.velocity_std[d];
                    }
                }
            }
            Prediction { force, velocity: (per_step == 4).then_some(vel) }
        })
        .collect()
}

/// The occupied cells of each `cells × cells` frame of `maps`, when every value is
/// 0 or 1 (then [`CnnLstm::encode_sparse`](crate::CnnLstm::encode_sparse) applies);
/// `None` for any other value.
pub fn occupied_frames(maps: &[f32], cells: usize) -> Option<Vec<Vec<usize>>> {
    let plane = cells * cells;
    if plane == 0 || !maps.len().is_multiple_of(plane) {
        return None;
    }
    let mut out = Vec::with_capacity(maps.len() / plane);
    for frame in maps.chunks(plane) {
        let mut occupied = Vec::new();
        for (i, &v) in frame.iter().enumerate() {
            if v == 1.0 {
                occupied.push(i);
            } else if v != 0.0 {
                return None;
            }
        }
        out.push(occupied);
    }
    Some(out)
}

/// Builds the input tensors of a batch.
pub fn batch_tensors(batch: &WindowBatch<'_>, device: &Device) -> (Tensor<4>, Tensor<3>) {
    let (b, n) = (batch.batch, batch.map_cells);
    let maps = Tensor::<4>::from_data(TensorData::new(batch.maps.to_vec(), [b, PAST, n, n]), device);
    let scalars = Tensor::<3>::from_data(TensorData::new(batch.scalars.to_vec(), [b, PAST, SCALARS]), device);
    (maps, scalars)
}

impl Predictor for CnnLstmPredictor {
    fn name(&self) -> &'static str {
        "cnn_lstm"
    }

    fn predict(&self, batch: &WindowBatch<'_>) -> Result<Vec<Prediction>, ModelError> {
        batch.check()?;
        if batch.batch == 0 {
            return Ok(Vec::new());
        }
        // Binary grids (all of the datasets'): the sparse first convolution.
        let out = match occupied_frames(batch.maps, batch.map_cells) {
            Some(frames) => {
                let scalars =
                    Tensor::<3>::from_data(TensorData::new(batch.scalars.to_vec(), [batch.batch, PAST, SCALARS]), &self.device);
                let enc = self.model.encode_sparse(&frames, batch.map_cells);
                let [_, c] = enc.dims();
                let features = Tensor::cat(vec![enc.reshape([batch.batch, PAST, c]), scalars], 2);
                self.model.forward_features(features)
            }
            None => {
                let (maps, scalars) = batch_tensors(batch, &self.device);
                self.model.forward(maps, scalars)
            }
        };
        let [_, _, k] = out.dims();
        let values: Vec<f32> = out.into_data().try_to_vec::<f32>().map_err(|e| ModelError::Shape(format!("{e:?}")))?;
        Ok(decode_output(values, batch, k, &self.norm))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::artifact::{ARTIFACT_VERSION, Artifact, ArtifactMeta};
    use crate::cnn_lstm::CnnLstmConfig;

    fn norm() -> Normalisation {
        Normalisation {
            scalar_mean: [0.0; SCALARS],
            scalar_std: [1.0; SCALARS],
            force_std: [2.0, 3.0],
            velocity_mean: [0.0; 2],
            velocity_std: [1.0; 2],
        }
    }

    fn inputs(b: usize, cells: usize) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
        let maps: Vec<f32> = (0..b * PAST * cells * cells).map(|i| if i % 7 == 0 { 1.0 } else { 0.0 }).collect();
        let scalars: Vec<f32> = (0..b * PAST * SCALARS).map(|i| ((i % 13) as f32 - 6.0) / 6.0).collect();
        let past: Vec<f32> = (0..b * PAST * 2).map(|i| (i % 5) as f32).collect();
        (maps, scalars, past)
    }

    #[test]
    fn output_shape_and_residual_decoding() {
        let device = Device::flex();
        let cfg = CnnLstmConfig::new().with_map_cells(20);
        let model = cfg.init(&device);
        let (maps, scalars, past) = inputs(3, 20);
        let batch = WindowBatch { batch: 3, map_cells: 20, maps: &maps, scalars: &scalars, past_force: &past };
        let (m, s) = batch_tensors(&batch, &device);
        let out = model.forward(m, s);
        assert_eq!(out.dims(), [3, HORIZON, 2]);
        let p = CnnLstmPredictor { model, norm: norm(), device, predict_velocity: false };
        let preds = p.predict(&batch).unwrap();
        assert_eq!(preds.len(), 3);
        assert!(preds.iter().all(|q| q.force.iter().flatten().all(|v| v.is_finite())));
        // A wrong buffer is an error naming it, not a panic.
        let bad = WindowBatch { batch: 4, ..batch };
        assert!(p.predict(&bad).unwrap_err().to_string().contains("maps"));
    }

    #[test]
    fn velocity_head_has_four_outputs_per_step() {
        let device = Device::flex();
        let cfg = CnnLstmConfig::new().with_map_cells(20).with_predict_velocity(true);
        let model = cfg.init(&device);
        let (maps, scalars, past) = inputs(2, 20);
        let batch = WindowBatch { batch: 2, map_cells: 20, maps: &maps, scalars: &scalars, past_force: &past };
        let (m, s) = batch_tensors(&batch, &device);
        assert_eq!(model.forward(m, s).dims(), [2, HORIZON, 4]);
    }

    #[test]
    fn save_load_gives_identical_predictions_and_layout_is_checked() {
        let device = Device::flex();
        let cfg = CnnLstmConfig::new().with_map_cells(20);
        let model = cfg.init(&device);
        let dir = std::env::temp_dir().join(format!("pia-model-{}", std::process::id()));
        let meta = ArtifactMeta {
            artifact_version: ARTIFACT_VERSION,
            layout_version: 1,
            model_id: "test".into(),
            normalisation: norm(),
            map_cells: 20,
            notes: serde_json::Value::Null,
        };
        Artifact::save(&dir, &model, &cfg, &meta, None).unwrap();
        let (maps, scalars, past) = inputs(2, 20);
        let batch = WindowBatch { batch: 2, map_cells: 20, maps: &maps, scalars: &scalars, past_force: &past };
        let before =
            CnnLstmPredictor { model, norm: norm(), device: device.clone(), predict_velocity: false }.predict(&batch).unwrap();
        let a = Artifact::load(&dir, 1, &device).unwrap();
        assert_eq!(a.predictor.predict(&batch).unwrap(), before);
        let e = Artifact::load(&dir, 2, &device).unwrap_err();
        assert!(e.to_string().contains("layout 1") && e.to_string().contains("layout 2"), "{e}");
        std::fs::write(dir.join("model.bpk"), b"garbage").unwrap();
        assert!(Artifact::load(&dir, 1, &device).unwrap_err().to_string().contains("model.bpk"));
        assert!(Artifact::load(&dir.join("missing"), 1, &device).is_err());
    }
}
