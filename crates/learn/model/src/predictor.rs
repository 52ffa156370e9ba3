//! The `Predictor` interface and the CNN-LSTM behind it.

use std::sync::Arc;

use burn::tensor::{Device, Tensor, TensorData};

use serde::{Deserialize, Serialize};

use crate::artifact::Normalisation;
use crate::baselines::LinearAr;
use crate::calibrated::{StepCovariance, StepScale};
use crate::cnn_lstm::{CnnLstm, OutputLayout, cholesky_covariance};
use crate::cpu::CpuCnnLstm;
use crate::error::ModelError;

/// Past steps in a window, predicted steps and scalar features per step: the
/// window contract's ([`pia_window`]).
pub use pia_window::{HORIZON, N_SCALARS as SCALARS, PAST};

/// A batch of windows in plain buffers (row-major), as the dataset fills them.
#[derive(Debug, Clone, Copy)]
pub struct WindowBatch<'a> {
    /// Windows in the batch.
    pub batch: usize,
    /// Grid side (cells).
    pub map_cells: usize,
    /// `B × 20 × cells × cells`, 0 or 1 (may be empty when `cells` is given).
    pub maps: &'a [f32],
    /// Each frame's occupied cells (`B × 20` lists, ascending, each `< cells²`) when the
    /// batch was filled from bit-packed grids ([`pia_window::occupied_cells`]): the CPU
    /// path reads these, and another backend makes its dense grids from them when `maps`
    /// is empty. `None`: the cells are read from `maps`.
    pub cells: Option<&'a [Vec<usize>]>,
    /// `B × PAST × width`, normalised with the training statistics: each frame's
    /// [`SCALARS`] scalars, then its optional inputs (`pia_window::InputGroup`), if any.
    pub scalars: &'a [f32],
    /// Values per frame in `scalars`: [`SCALARS`], plus the window set's optional inputs.
    pub width: usize,
    /// `B × 20 × 2`, the raw past human force [N] (frame C).
    pub past_force: &'a [f32],
}

impl WindowBatch<'_> {
    /// Checks the buffers' lengths.
    pub fn check(&self) -> Result<(), ModelError> {
        let b = self.batch;
        let plane = self.map_cells * self.map_cells;
        let dense = b * PAST * plane;
        if let Some(cells) = self.cells {
            if cells.len() != b * PAST {
                return Err(ModelError::Shape(format!("{} frames of cells, expected {} for {b} windows", cells.len(), b * PAST)));
            }
            if let Some(&bad) = cells.iter().flatten().find(|&&c| c >= plane) {
                return Err(ModelError::Shape(format!("occupied cell {bad} is outside the {0} × {0} grid", self.map_cells)));
            }
        }
        if self.width < SCALARS {
            return Err(ModelError::Shape(format!("{} values a frame, fewer than the {SCALARS} scalars", self.width)));
        }
        let maps_want = if self.cells.is_some() && self.maps.is_empty() { 0 } else { dense };
        let want = [
            ("maps", maps_want, self.maps.len()),
            ("scalars", b * PAST * self.width, self.scalars.len()),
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
    /// The force's covariance at each step `[xx, xy, yy]` [N²], when the predictor
    /// gives a distribution (a Gaussian per step around `force`) and not only a point.
    pub covariance: Option<[[f32; 3]; HORIZON]>,
}

/// Anything that predicts the next second of human force from a window.
pub trait Predictor {
    /// Short name (`cnn_lstm`, `persistence`, `linear`).
    fn name(&self) -> &'static str;
    /// Predicts every window of the batch.
    fn predict(&self, batch: &WindowBatch<'_>) -> Result<Vec<Prediction>, ModelError>;
    /// True if every prediction carries its own covariance (a calibration leaves it as
    /// it is); false for a point predictor.
    fn carries_covariance(&self) -> bool {
        false
    }
}

/// What the CNN-LSTM's force output is a residual over.
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ResidualBase {
    /// `force_k = last_force + out_k · force_std` (the network alone).
    #[default]
    Persistence,
    /// `force_k = linear_k + out_k · force_std`: the network corrects the linear
    /// autoregressive model fitted on the same training split (a wide-and-deep
    /// model: the linear part is closed-form, the deep part learns what it misses).
    Linear,
}

impl ResidualBase {
    /// `persistence` or `linear`.
    pub fn as_str(self) -> &'static str {
        match self {
            ResidualBase::Persistence => "persistence",
            ResidualBase::Linear => "linear",
        }
    }
}

impl std::fmt::Display for ResidualBase {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// The CNN-LSTM as a [`Predictor`]: its output is a normalised residual over
/// persistence, `force_k = last_force + out_k · force_std`, or over the linear model
/// when built [`with_linear_base`](Self::with_linear_base).
///
/// On the CPU (`Device::flex()`) and binary grids it runs [`CpuCnnLstm`], a host copy
/// of the weights packed once here; otherwise (a GPU, or grids with other values)
/// Burn's forward.
#[derive(Debug, Clone)]
pub struct CnnLstmPredictor {
    model: CnnLstm,
    norm: Normalisation,
    device: Device,
    cpu: Option<Arc<CpuCnnLstm>>,
    base: Option<Arc<LinearAr>>,
    covariance_scale: Option<StepScale>,
    fixed_covariance: Option<StepCovariance>,
}

impl CnnLstmPredictor {
    /// Wraps a network trained with `norm` for grids of `map_cells × map_cells`.
    pub fn new(model: CnnLstm, map_cells: usize, norm: Normalisation, device: Device) -> Self {
        let cpu = (device == Device::flex()).then(|| CpuCnnLstm::from_model(&model, map_cells)).flatten().map(Arc::new);
        Self { model, norm, device, cpu, base: None, covariance_scale: None, fixed_covariance: None }
    }

    /// The network's force output becomes a residual over `linear`
    /// ([`ResidualBase::Linear`]); a model with the wrong number of weights, or any
    /// weight not finite, is refused.
    pub fn with_linear_base(mut self, linear: LinearAr) -> Result<Self, ModelError> {
        linear.check()?;
        self.base = Some(Arc::new(linear));
        Ok(self)
    }

    /// Every predicted covariance multiplied by its step's factor (the calibration fitted
    /// on held-out windows, [`crate::CoverageScaleFit`]); factors must be finite and > 0.
    pub fn with_covariance_scale(mut self, scale: StepScale) -> Result<Self, ModelError> {
        if let Some(k) = scale.iter().position(|s| !(s.is_finite() && *s > 0.0)) {
            return Err(ModelError::Shape(format!("covariance scale at step {} is {}", k + 1, scale[k])));
        }
        self.covariance_scale = Some(scale);
        Ok(self)
    }

    /// A point model's covariance per step, attached to every prediction that has none
    /// of its own (fitted after training on held-out windows: a Gaussian per step
    /// around the point forecast); each must be positive definite.
    pub fn with_fixed_covariance(mut self, cov: StepCovariance) -> Result<Self, ModelError> {
        if let Some(k) = cov.iter().position(|c| !crate::positive_definite(*c)) {
            return Err(ModelError::Shape(format!("covariance at step {} is not positive definite: {:?}", k + 1, cov[k])));
        }
        self.fixed_covariance = Some(cov);
        Ok(self)
    }

    /// The fixed covariance per step, if any.
    pub fn fixed_covariance(&self) -> Option<&StepCovariance> {
        self.fixed_covariance.as_ref()
    }

    /// The same predictor without its calibration: the head's covariances as they
    /// come (no scale), a point model's predictions without a covariance.
    pub fn uncalibrated(mut self) -> Self {
        self.covariance_scale = None;
        self.fixed_covariance = None;
        self
    }

    /// The covariance's calibration factors per step, if any.
    pub fn covariance_scale(&self) -> Option<&StepScale> {
        self.covariance_scale.as_ref()
    }

    /// What the force output is a residual over.
    pub fn residual_base(&self) -> ResidualBase {
        if self.base.is_some() { ResidualBase::Linear } else { ResidualBase::Persistence }
    }

    /// Turns the network's raw output `[B, horizon, per_step]` into predictions:
    /// `batch` needs `past_force`, and `scalars` too over a linear base.
    pub fn decode(&self, out: Vec<f32>, batch: &WindowBatch<'_>, per_step: usize) -> Result<Vec<Prediction>, ModelError> {
        if out.len() != batch.batch * HORIZON * per_step || batch.past_force.len() != batch.batch * PAST * 2 {
            return Err(ModelError::Shape(format!(
                "{} outputs and {} past forces for {} windows of {per_step} per step",
                out.len(),
                batch.past_force.len(),
                batch.batch
            )));
        }
        let mut preds = decode_output(out, batch, per_step, &self.norm);
        if let Some(scale) = &self.covariance_scale {
            for c in preds.iter_mut().filter_map(|p| p.covariance.as_mut()) {
                crate::calibrated::scale_covariance(c, scale);
            }
        }
        if let Some(cov) = &self.fixed_covariance {
            for p in &mut preds {
                p.covariance.get_or_insert(*cov);
            }
        }
        if let Some(base) = &self.base {
            // decode_output added the last force; the linear model predicts the whole force.
            for (i, (p, b)) in preds.iter_mut().zip(base.predict(batch)?).enumerate() {
                let last = batch.last_force(i);
                for (f, bf) in p.force.iter_mut().zip(&b.force) {
                    for d in 0..2 {
                        f[d] += bf[d] - last[d];
                    }
                }
            }
        }
        Ok(preds)
    }

    /// The network.
    pub fn model(&self) -> &CnnLstm {
        &self.model
    }

    /// The statistics it was trained with.
    pub fn norm(&self) -> &Normalisation {
        &self.norm
    }

    /// The device it runs on.
    pub fn device(&self) -> &Device {
        &self.device
    }

    /// Whether the head also predicts velocity.
    pub fn predict_velocity(&self) -> bool {
        self.model.layout().velocity
    }

    /// Whether the head also predicts each step's force covariance.
    pub fn predicts_uncertainty(&self) -> bool {
        self.model.layout().uncertainty
    }

    /// Predictions hold [`HORIZON`] steps: a network built for another horizon is an error.
    fn check_horizon(&self) -> Result<(), ModelError> {
        match self.model.horizon() {
            HORIZON => Ok(()),
            h => Err(ModelError::Shape(format!("the network predicts {h} steps, predictions hold {HORIZON}"))),
        }
    }

    /// True when inference runs on [`CpuCnnLstm`] (binary grids on the CPU).
    pub fn uses_cpu_path(&self) -> bool {
        self.cpu.is_some()
    }

    /// Encodes one `cells × cells` grid into its per-frame features (the serving
    /// path calls this once per new frame and caches the result).
    pub fn encode_grid(&self, grid: &[f32], cells: usize) -> Result<Vec<f32>, ModelError> {
        if grid.len() != cells * cells {
            return Err(ModelError::Shape(format!("grid has {} values, expected {cells} × {cells}", grid.len())));
        }
        if let Some(cpu) = self.cpu.as_ref().filter(|c| c.cells() == cells)
            && let Some(frames) = occupied_frames(grid, cells)
        {
            return Ok(cpu.encode(&frames));
        }
        let x = Tensor::<4>::from_data(TensorData::new(grid.to_vec(), [1, 1, cells, cells]), &self.device);
        self.model.encode_frames(x).into_data().try_to_vec::<f32>().map_err(ModelError::from)
    }

    /// Encodes one grid given as its occupied cells (`ix · cells + iy`, each < cells²):
    /// the CPU path scatters the first convolution's kernel from them directly; another
    /// backend gets the dense grid.
    pub fn encode_occupied(&self, occupied: &[usize], cells: usize) -> Result<Vec<f32>, ModelError> {
        let plane = cells * cells;
        if let Some(&bad) = occupied.iter().find(|&&c| c >= plane) {
            return Err(ModelError::Shape(format!("occupied cell {bad} is outside the {cells} × {cells} grid")));
        }
        if let Some(cpu) = self.cpu.as_ref().filter(|c| c.cells() == cells) {
            let mut sorted = occupied.to_vec();
            sorted.sort_unstable();
            sorted.dedup();
            return Ok(cpu.encode(&[sorted]));
        }
        let mut grid = vec![0.0f32; plane];
        for &c in occupied {
            grid[c] = 1.0;
        }
        self.encode_grid(&grid, cells)
    }

    /// Runs the LSTM and head over per-step features `[batch, PAST, features + SCALARS]`;
    /// returns the raw output `[batch, HORIZON, per_step]` and `per_step`.
    pub fn forward_features(&self, features: Vec<f32>, batch: usize) -> Result<(Vec<f32>, usize), ModelError> {
        self.check_horizon()?;
        if let Some(cpu) = &self.cpu {
            return Ok((cpu.forward_features(&features, batch, PAST)?, cpu.per_step()));
        }
        let d = if batch == 0 { 0 } else { features.len() / (batch * PAST) };
        if features.len() != batch * PAST * d {
            return Err(ModelError::Shape(format!("features have {} values for {batch} windows", features.len())));
        }
        let out = self.model.forward_features(Tensor::<3>::from_data(TensorData::new(features, [batch, PAST, d]), &self.device));
        let [_, _, k] = out.dims();
        Ok((out.into_data().try_to_vec::<f32>().map_err(ModelError::from)?, k))
    }
}

/// Turns the network's output `[B, horizon, per_step]` into predictions (the
/// layout of [`OutputLayout::from_per_step`]; an unknown width gives forces only).
pub fn decode_output(out: Vec<f32>, batch: &WindowBatch<'_>, per_step: usize, norm: &Normalisation) -> Vec<Prediction> {
    let (force_std, velocity_mean, velocity_std) = (norm.force_std(), norm.velocity_mean(), norm.velocity_std());
    let layout = OutputLayout::from_per_step(per_step).unwrap_or(OutputLayout { velocity: false, uncertainty: false });
    let [sx, sy] = force_std.map(|s| s.max(1e-6));
    (0..batch.batch)
        .map(|i| {
            let last = batch.last_force(i);
            let mut force = [[0.0; 2]; HORIZON];
            let mut vel = [[0.0; 2]; HORIZON];
            let mut cov = [[0.0; 3]; HORIZON];
            for k in 0..HORIZON {
                let o = (i * HORIZON + k) * per_step;
                for d in 0..2 {
                    force[k][d] = last[d] + out[o + d] * force_std[d];
                }
                if let Some(v) = layout.velocity_at() {
                    for d in 0..2 {
                        vel[k][d] = velocity_mean[d] + out[o + v + d] * velocity_std[d];
                    }
                }
                if let Some(c) = layout.cholesky_at() {
                    // The residual was normalised by the force's deviation per axis.
                    let [xx, xy, yy] = cholesky_covariance(out[o + c], out[o + c + 1], out[o + c + 2]);
                    cov[k] = [xx * sx * sx, xy * sx * sy, yy * sy * sy];
                }
            }
            Prediction { force, velocity: layout.velocity.then_some(vel), covariance: layout.uncertainty.then_some(cov) }
        })
        .collect()
}

/// The occupied cells of each `cells × cells` frame of `maps`, when every value is
/// 0 or 1 (then [`CpuCnnLstm`] applies);
/// `None` for any other value.
pub fn occupied_frames(maps: &[f32], cells: usize) -> Option<Vec<Vec<usize>>> {
    let plane = cells * cells;
    if plane == 0 || !maps.len().is_multiple_of(plane) {
        return None;
    }
    let mut out = Vec::with_capacity(maps.len() / plane);
    const RUN: usize = 16;
    for frame in maps.chunks(plane) {
        let mut occupied = Vec::new();
        for (r, run) in frame.chunks(RUN).enumerate() {
            // A bit per value that is not +0.0 (one vectorised compare for the run);
            // most runs of a grid have none.
            let mut mask = run.iter().enumerate().fold(0u32, |m, (i, v)| m | (u32::from(v.to_bits() != 0) << i));
            while mask != 0 {
                let i = mask.trailing_zeros() as usize;
                mask &= mask - 1;
                match run[i] {
                    1.0 => occupied.push(r * RUN + i),
                    0.0 => {} // −0.0
                    _ => return None,
                }
            }
        }
        out.push(occupied);
    }
    Some(out)
}

/// Each step's LSTM input: its frame's encoded features (`features` per frame) then
/// its scalars, for `encoded` `[steps, features]` and `scalars` `[steps, width]`
/// ([`WindowBatch::width`]).
pub fn step_features(encoded: &[f32], features: usize, scalars: &[f32], width: usize) -> Vec<f32> {
    let mut out = Vec::with_capacity(encoded.len() + scalars.len());
    for (e, s) in encoded.chunks_exact(features.max(1)).zip(scalars.chunks_exact(width.max(1))) {
        out.extend_from_slice(e);
        out.extend_from_slice(s);
    }
    out
}

/// A batch's occupied cells per frame: the ones it was filled with, else read from its
/// dense maps (`None` for a grid that is not binary).
fn batch_cells<'a>(batch: &WindowBatch<'a>) -> Option<std::borrow::Cow<'a, [Vec<usize>]>> {
    match batch.cells {
        Some(cells) => Some(std::borrow::Cow::Borrowed(cells)),
        None => occupied_frames(batch.maps, batch.map_cells).map(std::borrow::Cow::Owned),
    }
}

/// A batch's dense grids: its `maps`, or made from its cells when it has none.
pub fn dense_maps(batch: &WindowBatch<'_>) -> Vec<f32> {
    let plane = batch.map_cells * batch.map_cells;
    match batch.cells {
        Some(cells) if batch.maps.is_empty() => {
            let mut maps = vec![0.0f32; cells.len() * plane];
            for (grid, frame) in maps.chunks_mut(plane.max(1)).zip(cells) {
                for &c in frame {
                    grid[c] = 1.0;
                }
            }
            maps
        }
        _ => batch.maps.to_vec(),
    }
}

/// Builds the input tensors of a batch.
pub fn batch_tensors(batch: &WindowBatch<'_>, device: &Device) -> (Tensor<4>, Tensor<3>) {
    let (b, n) = (batch.batch, batch.map_cells);
    let maps = Tensor::<4>::from_data(TensorData::new(dense_maps(batch), [b, PAST, n, n]), device);
    let scalars = Tensor::<3>::from_data(TensorData::new(batch.scalars.to_vec(), [b, PAST, batch.width]), device);
    (maps, scalars)
}

impl Predictor for CnnLstmPredictor {
    fn carries_covariance(&self) -> bool {
        self.predicts_uncertainty() || self.fixed_covariance.is_some()
    }

    fn name(&self) -> &'static str {
        "cnn_lstm"
    }

    fn predict(&self, batch: &WindowBatch<'_>) -> Result<Vec<Prediction>, ModelError> {
        batch.check()?;
        self.check_horizon()?;
        if batch.width != self.model.scalar_inputs() {
            return Err(ModelError::Shape(format!(
                "windows of {} values a frame; the network takes {}",
                batch.width,
                self.model.scalar_inputs()
            )));
        }
        if batch.batch == 0 {
            return Ok(Vec::new());
        }
        // Binary grids (all of the datasets') on the CPU: the packed host path.
        if let Some(cpu) = self.cpu.as_ref().filter(|c| c.cells() == batch.map_cells)
            && let Some(frames) = batch_cells(batch)
        {
            let enc = cpu.encode(&frames);
            let features = step_features(&enc, cpu.features(), batch.scalars, batch.width);
            let (values, k) = self.forward_features(features, batch.batch)?;
            return self.decode(values, batch, k);
        }
        let (maps, scalars) = batch_tensors(batch, &self.device);
        let out = self.model.forward(maps, scalars);
        let [_, _, k] = out.dims();
        let values: Vec<f32> = out.into_data().try_to_vec::<f32>().map_err(ModelError::from)?;
        self.decode(values, batch, k)
    }
}

#[cfg(test)]
mod tests;
