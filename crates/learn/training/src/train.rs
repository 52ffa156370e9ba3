//! The training loop: AdamW with warm-up, cosine decay and gradient clipping on the
//! normalised residual over the tuned ridge (or persistence), validation before the
//! first epoch and after each, early stopping on the 1 s MAE and the best checkpoint
//! kept ([`Keep::Best`]) or the whole budget and the last ([`Keep::Last`]), resumable.

use std::path::{Path, PathBuf};
use std::time::Instant;

use burn::config::Config;
use burn::module::Module;
use burn::optim::grad_clipping::GradientClippingConfig;
use burn::optim::{AdamWConfig, GradientsParams};
use burn::tensor::{Device, Tensor, TensorData};
use pia_model::{
    ARTIFACT_VERSION, Artifact, ArtifactMeta, CORRELATION_LIMIT, CnnLstm, CnnLstmConfig, CnnLstmPredictor, HORIZON,
    LOG_SCALE_LIMIT, LinearAr, LinearFeatures, Normalisation, OutputLayout, Predictor, ResidualBase, WindowBatch, batch_tensors,
};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::encoder::{CpuEncoder, EncoderGrads};
use crate::error::TrainError;
use crate::metrics::{GroupedErrors, MetricsAccumulator, SelectBy, step_error};
use crate::schedule::Schedule;
use crate::source::{BatchBuffers, Split, WindowSource};

/// The training configuration (saved as `train_config.json` beside the weights).
#[derive(Config, Debug, PartialEq)]
pub struct TrainConfig {
    /// The model's sizes.
    pub model: CnnLstmConfig,
    /// Maximum epochs (each of at most `max_train_windows` windows).
    #[config(default = 12)]
    pub epochs: usize,
    /// Windows per batch.
    #[config(default = 32)]
    pub batch_size: usize,
    /// AdamW's peak learning rate (after the warm-up, before the cosine decay).
    #[config(default = 1e-3)]
    pub learning_rate: f64,
    /// Optimiser steps of the linear warm-up from 0 to the peak rate (0: none); never
    /// more than a tenth of the run's steps.
    #[config(default = 100)]
    pub warmup_steps: usize,
    /// The rate at the last step as a fraction of the peak (cosine decay over all the
    /// run's steps after the warm-up; 1: a constant rate).
    #[config(default = 0.05)]
    pub final_lr_fraction: f64,
    /// AdamW's decoupled weight decay.
    #[config(default = 1e-4)]
    pub weight_decay: f64,
    /// Each parameter tensor's gradient is clipped to this L2 norm (0: no clipping).
    #[config(default = 1.0)]
    pub grad_clip_norm: f64,
    /// Seed of the weights and of the batch order.
    #[config(default = 7)]
    pub seed: u64,
    /// Stop after this many epochs without a better validation MAE at 1 s (with
    /// [`Keep::Best`]; [`Keep::Last`] runs the whole budget).
    #[config(default = 4)]
    pub patience: usize,
    /// Which epoch's weights the run saves: the best on validation, or the last.
    #[config(default = "Keep::Best")]
    pub keep: Keep,
    /// What the validation figure that picks the kept epoch and the ridge's λ weighs:
    /// the windows, or the volunteers with their runs weighted equally.
    #[config(default = "SelectBy::Volunteers")]
    pub select_by: SelectBy,
    /// Use at most this many training windows per epoch (a new random subset each
    /// epoch, 0 = all): the default budget is 12 × 4,096 windows, 1,536 steps.
    #[config(default = 4096)]
    pub max_train_windows: usize,
    /// Validate on at most this many windows (an evenly spaced subset, 0 = all).
    #[config(default = 1024)]
    pub max_val_windows: usize,
    /// Weight of the velocity loss when the head predicts velocity.
    #[config(default = 0.2)]
    pub velocity_weight: f64,
    /// Ridge λ of the linear baseline (per window); absent: chosen on the validation
    /// windows' 1 s MAE over [`crate::RIDGE_GRID`].
    #[config(default = "None")]
    pub linear_ridge: Option<f64>,
    /// What the linear baseline sees: `history` (every scalar of the 20 frames) or
    /// `last_frame` (the first baseline's features).
    #[config(default = "LinearFeatures::History")]
    pub linear_features: LinearFeatures,
    /// What the network learns a residual over: `linear` (the linear baseline fitted
    /// on the same split; the network starts at it, with a zero head) or `persistence`.
    #[config(default = "ResidualBase::Linear")]
    pub residual_base: ResidualBase,
    /// Over the ridge, the head's initial weights are the default initialisation
    /// times this (bias 0): small, so training starts near the ridge, but not 0,
    /// which would leave the trunk without gradient until the head grows.
    #[config(default = 0.1)]
    pub head_init_scale: f64,
    /// On the CPU, run the encoder's forward and backward on pia's kernels
    /// ([`CpuEncoder`]; Burn's autodiff runs the rest). Off: Burn's autodiff runs the
    /// whole network, as it does on other devices. The two give the same gradients
    /// up to float rounding.
    #[config(default = true)]
    pub cpu_kernels: bool,
}

/// Which epoch's weights a training run saves as its model.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum Keep {
    /// The epoch with the lowest validation MAE at 1 s (epoch 0, the model before
    /// training, included); training stops after `patience` epochs without a better one.
    #[default]
    Best,
    /// The last epoch of the whole budget, with no early stop, unless its validation
    /// MAE at 1 s is worse than epoch 0's: then epoch 0 (over the ridge, the ridge
    /// itself), so the saved model is still never worse on validation than its start.
    Last,
}

/// One epoch's figures.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpochReport {
    /// Epoch (1-based; 0 is the model before training, validated as a candidate).
    pub epoch: usize,
    /// Mean training loss (normalised units); `None` for epoch 0 (no training yet).
    pub train_loss: Option<f64>,
    /// Validation MAE averaged over the horizon [N].
    pub val_mae_n: f64,
    /// Validation MAE at 1 s [N].
    pub val_mae_1s_n: f64,
    /// The validation figure over volunteers at 1 s [N] ([`SelectBy::Volunteers`]);
    /// absent when the windows do not say their volunteers.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub val_volunteers_1s_n: Option<f64>,
    /// True if this epoch's weights are the ones kept so far (the best so far with
    /// [`Keep::Best`]; with [`Keep::Last`], every epoch no worse than epoch 0).
    pub best: bool,
    /// Training windows per second this epoch.
    pub windows_per_s: f64,
    /// Wall time of the epoch [s].
    pub seconds: f64,
    /// The learning rate of the epoch's last step (0 for epoch 0).
    #[serde(default)]
    pub learning_rate: f64,
}

impl std::fmt::Display for EpochReport {
    /// One line: the loss, the validation MAE (and at 1 s), the rate, the speed, and
    /// whether its weights are the ones kept.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let loss = self.train_loss.map_or("-".to_owned(), |l| format!("{l:.4}"));
        let per_volunteer = self.val_volunteers_1s_n.map_or(String::new(), |v| format!(", per volunteer {v:.3} N"));
        write!(
            f,
            "epoch {:>3}: loss {loss}, val MAE {:.3} N (at 1 s {:.3} N{per_volunteer}), lr {:.2e}, {:.0} windows/s{}",
            self.epoch,
            self.val_mae_n,
            self.val_mae_1s_n,
            self.learning_rate,
            self.windows_per_s,
            if self.best { ", kept" } else { "" }
        )
    }
}

impl TrainConfig {
    /// This config with the network sized for windows of `width` values a frame (the
    /// twelve scalars and any optional inputs): what [`train`] trains and saves as
    /// `train_config.json`, so a campaign that resumes compares against this.
    pub fn for_width(&self, width: usize) -> TrainConfig {
        let mut c = self.clone();
        c.model.scalar_features = width;
        c
    }
}

/// The whole run's summary (saved as `training.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainReport {
    /// Every epoch, including those of an interrupted run that was resumed.
    pub epochs: Vec<EpochReport>,
    /// The best epoch.
    pub best_epoch: usize,
    /// Its validation MAE averaged over the horizon [N].
    pub best_val_mae_n: f64,
    /// Its validation MAE at 1 s over windows [N] (what the kept epoch is chosen by
    /// with [`SelectBy::Windows`]; with `Volunteers`, its epoch's `val_volunteers_1s_n`).
    #[serde(default)]
    pub best_val_mae_1s_n: f64,
    /// Optimiser steps taken.
    #[serde(default)]
    pub steps: usize,
    /// The linear baseline's λ and each λ tried with its validation MAE at 1 s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ridge: Option<crate::RidgeChoice>,
    /// True if early stopping ended it.
    pub early_stopped: bool,
    /// Training windows.
    pub train_windows: usize,
    /// Validation windows.
    pub val_windows: usize,
    /// The factor per step that the uncertainty head's covariances were scaled by
    /// after training (the 90 % region calibrated to hold 90 % of the training and
    /// validation windows;
    /// `ArtifactMeta::covariance_scale`); absent without the head.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub covariance_scale: Option<pia_model::StepScale>,
    /// A point model's covariance per step, fitted after training on the training and
    /// validation windows (`ArtifactMeta::covariance`); absent with the head.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub covariance: Option<pia_model::StepCovariance>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
struct State {
    report: TrainReport,
    since_best: usize,
}

fn file(path: &Path, source: std::io::Error) -> TrainError {
    TrainError::File { path: path.to_owned(), source }
}

fn json(path: &Path, source: serde_json::Error) -> TrainError {
    TrainError::Json { path: path.to_owned(), source }
}

fn record(path: PathBuf, source: burn::store::RecordError) -> TrainError {
    TrainError::Record { path, source }
}

fn mean_mae(m: &MetricsAccumulator) -> (f64, f64) {
    let h = m.finish();
    (h.mae_n.iter().sum::<f64>() / h.mae_n.len().max(1) as f64, h.mae_n.last().copied().unwrap_or(f64::NAN))
}

/// The inference copy of `model` as a predictor over its residual base.
fn predictor(
    model: &CnnLstm,
    norm: &Normalisation,
    cells: usize,
    base: Option<&LinearAr>,
    device: &Device,
) -> Result<CnnLstmPredictor, TrainError> {
    let pred = CnnLstmPredictor::new(model.clone(), cells, norm.clone(), device.clone());
    Ok(match base {
        Some(l) => pred.with_linear_base(l.clone())?,
        None => pred,
    })
}

/// A model's figures on the validation windows.
struct Validation {
    /// MAE over the horizon and at 1 s, over windows [N].
    mae_n: f64,
    mae_1s_n: f64,
    /// The figure at 1 s over volunteers, where the windows say theirs.
    volunteers_1s_n: Option<f64>,
}

impl Validation {
    /// An epoch's report with these figures.
    fn report(&self, epoch: usize, train_loss: Option<f64>) -> EpochReport {
        EpochReport {
            epoch,
            train_loss,
            val_mae_n: self.mae_n,
            val_mae_1s_n: self.mae_1s_n,
            val_volunteers_1s_n: self.volunteers_1s_n,
            best: false,
            windows_per_s: 0.0,
            seconds: 0.0,
            learning_rate: 0.0,
        }
    }
}

/// The figure of an epoch that `by` names.
fn figure(e: &EpochReport, by: SelectBy) -> Result<f64, TrainError> {
    match by {
        SelectBy::Windows => Ok(e.val_mae_1s_n),
        SelectBy::Volunteers => e.val_volunteers_1s_n.ok_or_else(|| {
            TrainError::Data(format!(
                "epoch {} has no validation figure over volunteers to select by (a run begun before that figure \
                     existed: resume it with --select-by windows)",
                e.epoch
            ))
        }),
    }
}

/// A model's (inference copy) validation figures on a split.
fn validate(pred: &CnnLstmPredictor, src: &dyn WindowSource, idx: &[usize], batch: usize) -> Result<Validation, TrainError> {
    let mut acc = MetricsAccumulator::new(1.0);
    let mut grouped = GroupedErrors::default();
    let mut buf = BatchBuffers::default();
    for chunk in idx.chunks(batch.max(1)) {
        src.fill(chunk, &mut buf)?;
        let p = pred.predict(&buf.view(src.map_cells()))?;
        acc.add(&p, &buf.targets);
        for (i, p) in p.iter().enumerate() {
            grouped.add(src.volunteer_run(chunk[i]), step_error(p, &buf.targets, i, HORIZON - 1));
        }
    }
    let (mae_n, mae_1s_n) = mean_mae(&acc);
    Ok(Validation { mae_n, mae_1s_n, volunteers_1s_n: grouped.over_volunteers() })
}

/// Normalised training targets: `(future − base) / force_std`, plus velocity; the
/// base is the last force (persistence) or the linear model's prediction.
fn target_tensor(
    buf: &BatchBuffers,
    norm: &Normalisation,
    velocity: bool,
    base: Option<&LinearAr>,
    cells: usize,
    device: &Device,
) -> Result<Tensor<3>, TrainError> {
    let b = buf.batch;
    let view = buf.view(cells);
    let base_force: Vec<[[f32; 2]; HORIZON]> = match base {
        Some(l) => l.predict(&view)?.into_iter().map(|p| p.force).collect(),
        None => (0..b).map(|i| [view.last_force(i); HORIZON]).collect(),
    };
    let per_step = if velocity { 4 } else { 2 };
    let mut t = Vec::with_capacity(b * HORIZON * per_step);
    for (i, bf) in base_force.iter().enumerate() {
        for (k, bk) in bf.iter().enumerate() {
            for (d, (l, sd)) in bk.iter().zip(&norm.force_std()).enumerate() {
                t.push((buf.targets[(i * HORIZON + k) * 2 + d] - l) / sd.max(1e-6));
            }
            if velocity {
                for (d, (m, sd)) in norm.velocity_mean().iter().zip(&norm.velocity_std()).enumerate() {
                    let v = buf.future_velocity.get((i * HORIZON + k) * 2 + d).copied().unwrap_or(0.0);
                    t.push((v - m) / sd.max(1e-6));
                }
            }
        }
    }
    Ok(Tensor::<3>::from_data(TensorData::new(t, [b, HORIZON, per_step]), device))
}

/// A batch's loss from the network's output `[B, H, per_step]` and the normalised
/// targets `[B, H, 2 (+ 2 velocity)]`: the force's mean squared error; when the head
/// predicts uncertainty, plus the Gaussian negative log-likelihood of the force (the
/// log score, a proper scoring rule) around the predicted mean held fixed, so that
/// the covariance learns the mean's errors and the mean stays the squared error's
/// (measured: a likelihood that also moved the mean cost the demo's point forecast
/// 7 % at 1 s); plus `velocity_weight` × the velocity's squared error.
pub fn batch_loss(pred: Tensor<3>, target: Tensor<3>, layout: OutputLayout, cfg: &TrainConfig) -> Tensor<1> {
    use burn::prelude::s;
    let e = target.clone().slice(s![.., .., 0..2]) - pred.clone().slice(s![.., .., 0..2]);
    let mse = e.clone().powf_scalar(2.0).mean();
    let mut loss = match layout.cholesky_at() {
        None => mse,
        Some(c) => {
            // Σ = L Lᵀ, L = [[e^a, 0], [l21, e^d]]; z = L⁻¹ e; −ln p = ½‖z‖² + a + d (+ ln 2π).
            let lim = f64::from(LOG_SCALE_LIMIT);
            let a = pred.clone().slice(s![.., .., c..c + 1]).clamp(-lim, lim);
            let d = pred.clone().slice(s![.., .., c + 2..c + 3]).clamp(-lim, lim);
            // |l21| ≤ CORRELATION_LIMIT · e^d, as at inference.
            let bound = d.clone().exp().mul_scalar(f64::from(CORRELATION_LIMIT));
            let l21 = pred.clone().slice(s![.., .., c + 1..c + 2]).max_pair(bound.clone().neg()).min_pair(bound);
            let e = e.detach();
            let z1 = e.clone().slice(s![.., .., 0..1]) / a.clone().exp();
            let z2 = (e.slice(s![.., .., 1..2]) - l21 * z1.clone()) / d.clone().exp();
            let nll = (z1.powf_scalar(2.0) + z2.powf_scalar(2.0)).mul_scalar(0.5) + a + d;
            mse + nll.mean()
        }
    };
    if let Some(v) = layout.velocity_at() {
        let dv = pred.slice(s![.., .., v..v + 2]) - target.slice(s![.., .., 2..4]);
        loss = loss + dv.powf_scalar(2.0).mean().mul_scalar(cfg.velocity_weight);
    }
    loss
}

/// Calibrates the best model on the training and validation splits
/// ([`crate::calibration_windows`] of the test split) and writes it into its
/// `artifact.json`: with the uncertainty head, the scale of its covariances
/// ([`crate::fit_scale`]); a point model, the covariance per step of its residuals,
/// scaled likewise ([`crate::fit_covariance`]). The fit is of the model uncalibrated
/// (a calibration already there, from an earlier run, is not compounded).
#[allow(clippy::type_complexity)]
fn calibrate_model(
    src: &dyn WindowSource,
    out: &Path,
    layout_version: u32,
    device: &Device,
) -> Result<(Option<pia_model::StepScale>, Option<pia_model::StepCovariance>), TrainError> {
    let art = Artifact::load(out, layout_version, device)?;
    let predictor = art.predictor.uncalibrated();
    let idx = crate::calibration_windows(src, Split::Test);
    let (scale, cov) = if predictor.predicts_uncertainty() {
        (Some(crate::calibration::fit_scale(src, &idx, &predictor, 64)?), None)
    } else {
        (None, Some(crate::calibration::fit_covariance(src, &idx, &predictor, 64)?))
    };
    let meta = ArtifactMeta { covariance_scale: scale, covariance: cov, ..art.meta };
    let path = out.join("artifact.json");
    let text = serde_json::to_string_pretty(&meta).map_err(|e| json(&path, e))?;
    std::fs::write(&path, text).map_err(|source| file(&path, source))?;
    Ok((scale, cov))
}

/// A batch's prediction on the autodiff device: Burn's forward end to end, or the
/// encoder on the CPU kernels and the rest in Burn from its features (returned too:
/// their gradient is what the encoder's backward starts from).
fn forward(
    model: &CnnLstm,
    encoder: Option<&mut CpuEncoder>,
    view: &WindowBatch<'_>,
    ad: &Device,
) -> Result<(Tensor<3>, Option<Tensor<3>>), TrainError> {
    let Some(enc) = encoder else {
        let (maps, scalars) = batch_tensors(view, ad);
        return Ok((model.forward(maps, scalars), None));
    };
    if !enc.load(model) {
        return Err(TrainError::Data("the encoder's convolutions changed shape during training".into()));
    }
    let c = enc.features();
    let encoded = match view.cells {
        Some(cells) => enc.forward_cells(cells)?,
        None => enc.forward(view.maps)?,
    };
    let feats = pia_model::step_features(&encoded, c, view.scalars, view.width);
    let x = Tensor::<3>::from_data(TensorData::new(feats, [view.batch, pia_model::PAST, c + view.width]), ad).require_grad();
    Ok((model.forward_features(x.clone()), Some(x)))
}

/// Every parameter's gradient after `grads = loss.backward()`: Burn's for the LSTM
/// and the head, the encoder's own from the features' gradient for the convolutions.
pub fn encoder_grads(
    model: &CnnLstm,
    encoder: &CpuEncoder,
    features: &Tensor<3>,
    mut grads: burn::tensor::Gradients,
    device: &Device,
) -> Result<GradientsParams, TrainError> {
    let g =
        features.grad_remove(&mut grads).ok_or_else(|| TrainError::Data("no gradient reached the encoded features".into()))?;
    let g: Vec<f32> =
        g.into_data().try_to_vec::<f32>().map_err(|e| TrainError::Data(format!("the features' gradient: {e:?}")))?;
    let mut params = GradientsParams::from_grads(grads, model);
    let (c, [_, _, per_step]) = (encoder.features(), features.dims());
    let g_feat: Vec<f32> = g.chunks_exact(per_step.max(1)).flat_map(|row| row[..c].iter().copied()).collect();
    let EncoderGrads { weight, bias } = encoder.backward(&g_feat)?;
    for ((conv, w), b) in model.convolutions().into_iter().zip(weight).zip(bias) {
        let dims = conv.weight.val().dims();
        params.register(conv.weight.id, Tensor::<4>::from_data(TensorData::new(w, dims), device));
        if let Some(p) = &conv.bias {
            params.register(p.id, Tensor::<1>::from_data(TensorData::new(b, [dims[0]]), device));
        }
    }
    Ok(params)
}

/// Trains on `src` and writes the artifact (the best epoch) into `out`; with
/// `resume`, continues from `out/checkpoint/` after an interruption.
///
/// Why it is long: the training loop as one sequence: the ridge fitted and epoch 0
/// validated (the saved model never worse than its base), resume, then each epoch's
/// batches, validation, early stopping and checkpoint, all on one optimiser state; a
/// batch's step is `batch_loss`.
#[allow(clippy::too_many_arguments)]
pub fn train(
    src: &dyn WindowSource,
    norm: &Normalisation,
    layout_version: u32,
    cfg: &TrainConfig,
    out: &Path,
    resume: bool,
    device: &Device,
    on_epoch: &mut dyn FnMut(&EpochReport, usize),
) -> Result<TrainReport, TrainError> {
    // The network reads what each frame of the windows holds: the scalars, and the
    // optional inputs where the set has them (saved so in train_config.json).
    let inputs = src.inputs();
    if pia_dataset::N_SCALARS + pia_dataset::input_width(&inputs) != src.frame_width()
        || src.input_normalisation().is_some_and(|n| !n.is_valid_for(pia_dataset::input_width(&inputs)))
        || (!inputs.is_empty() && src.input_normalisation().is_none())
    {
        return Err(TrainError::Data(format!(
            "the windows carry {} values a frame and the optional inputs {inputs:?}, without their statistics or not of their width",
            src.frame_width()
        )));
    }
    let sized = cfg.for_width(src.frame_width());
    let cfg = &sized;
    // A config from a file or a flag: sizes the network cannot be built with are an error.
    cfg.model.check_sizes().map_err(|e| TrainError::Data(format!("the model's sizes: {e}")))?;
    let train_idx = src.indices(Split::Train);
    let mut val_idx = src.indices(Split::Val);
    if cfg.max_val_windows > 0 && val_idx.len() > cfg.max_val_windows {
        let step = val_idx.len() as f64 / cfg.max_val_windows as f64;
        val_idx = (0..cfg.max_val_windows).map(|i| val_idx[(i as f64 * step) as usize]).collect();
    }
    if train_idx.is_empty() {
        return Err(TrainError::Data("no training windows".into()));
    }
    if val_idx.is_empty() {
        return Err(TrainError::Data("no validation windows: early stopping needs a validation split".into()));
    }
    let ckpt = out.join("checkpoint");
    std::fs::create_dir_all(&ckpt).map_err(|source| file(&ckpt, source))?;
    cfg.save(out.join("train_config.json")).map_err(|e| file(&out.join("train_config.json"), e))?;
    // The windows' manifest beside the model: a server builds its frames with the
    // same config (the bundle pia_inference::Bundle loads).
    if let Some(manifest) = src.manifest() {
        let path = out.join(pia_dataset::DATASET_MANIFEST_FILE);
        let text = serde_json::to_string_pretty(&manifest).map_err(|e| json(&path, e))?;
        std::fs::write(&path, text).map_err(|source| file(&path, source))?;
    }
    let ad = device.clone().autodiff();
    // The backend's RNG is process-global: seed it right before drawing the weights.
    ad.seed(cfg.seed);
    let layout = cfg.model.layout();
    let mut model = cfg.model.init(&ad);
    // Epoch 0's candidate: over the ridge, the zero head (the ridge itself); training
    // starts from a small head instead, off the zero head's saddle.
    let start = match cfg.residual_base {
        ResidualBase::Linear => {
            let start = model.clone().with_zero_head();
            model = model.with_small_head(cfg.head_init_scale);
            start
        }
        ResidualBase::Persistence => model.clone(),
    };
    let clip = (cfg.grad_clip_norm > 0.0).then_some(GradientClippingConfig::Norm(cfg.grad_clip_norm as f32));
    let mut optim = AdamWConfig::new().with_weight_decay(cfg.weight_decay as f32).with_grad_clipping(clip).init();
    let mut state = State {
        report: TrainReport {
            epochs: Vec::new(),
            best_epoch: 0,
            best_val_mae_n: f64::INFINITY,
            best_val_mae_1s_n: f64::INFINITY,
            steps: 0,
            ridge: None,
            early_stopped: false,
            train_windows: train_idx.len(),
            val_windows: val_idx.len(),
            covariance_scale: None,
            covariance: None,
        },
        since_best: 0,
    };
    let state_path = ckpt.join("state.json");
    if resume && state_path.exists() {
        let text = pia_files::read_text(&state_path, pia_files::Kind::Document)?;
        pia_files::check(&ckpt.join("last.bpk"), pia_files::Kind::Weights)?;
        pia_files::check(&ckpt.join("optim.bpk"), pia_files::Kind::Weights)?;
        state = serde_json::from_str(&text).map_err(|e| json(&state_path, e))?;
        model = model.try_load_file(ckpt.join("last.bpk")).map_err(|e| record(ckpt.join("last.bpk"), e))?;
        optim = optim.load(ckpt.join("optim.bpk")).map_err(|e| record(ckpt.join("optim.bpk"), e))?;
    }
    // The linear baseline, fitted once on the same training split, its λ chosen on validation.
    let grid = cfg.linear_ridge.map_or(crate::RIDGE_GRID.to_vec(), |l| vec![l]);
    let tuned = crate::fit_ridge(src, &train_idx, &val_idx, cfg.linear_features, &grid, cfg.select_by)?;
    state.report.ridge = Some(tuned.choice.clone());
    let linear = tuned.model;
    let base = (cfg.residual_base == ResidualBase::Linear).then_some(&linear);
    let mut encoder =
        (cfg.cpu_kernels && *device == Device::flex()).then(|| CpuEncoder::from_model(&model, src.map_cells())).flatten();
    let mut buf = BatchBuffers::default();
    let per_epoch = if cfg.max_train_windows > 0 { train_idx.len().min(cfg.max_train_windows) } else { train_idx.len() };
    let schedule = Schedule::new(cfg, per_epoch.div_ceil(cfg.batch_size.max(1)) * cfg.epochs);
    let save_best = |model: &CnnLstm, epoch: usize, val_mae: f64, val_1s: f64| -> Result<(), TrainError> {
        let meta = ArtifactMeta {
            artifact_version: ARTIFACT_VERSION,
            layout_version,
            model_id: format!("cnn_lstm-seed{}-epoch{}", cfg.seed, epoch),
            normalisation: norm.clone(),
            map_cells: cfg.model.map_cells,
            residual: cfg.residual_base,
            covariance_scale: None,
            covariance: None,
            inputs: src.inputs(),
            input_normalisation: src.input_normalisation(),
            notes: serde_json::json!({ "val_mae_n": val_mae, "val_mae_1s_n": val_1s, "epoch": epoch }),
        };
        Ok(Artifact::save(out, model, &cfg.model, &meta, Some(&linear))?)
    };
    // Epoch 0: the model before training is a candidate (over the ridge with a zero
    // head it *is* the ridge), so the saved model is never worse on validation than its start.
    if state.report.epochs.is_empty() {
        let started = Instant::now();
        let valid = start.valid();
        let v = validate(&predictor(&valid, norm, src.map_cells(), base, device)?, src, &val_idx, 64)?;
        (state.report.best_val_mae_n, state.report.best_val_mae_1s_n, state.report.best_epoch) = (v.mae_n, v.mae_1s_n, 0);
        save_best(&valid, 0, v.mae_n, v.mae_1s_n)?;
        let rep = EpochReport { best: true, seconds: started.elapsed().as_secs_f64(), ..v.report(0, None) };
        figure(&rep, cfg.select_by)?;
        on_epoch(&rep, cfg.epochs);
        state.report.epochs.push(rep);
    }

    let first = state.report.epochs.last().map_or(1, |e| e.epoch + 1);
    for epoch in first..=cfg.epochs {
        if state.report.early_stopped {
            break;
        }
        let started = Instant::now();
        let mut order = train_idx.clone();
        // The batch order depends only on (seed, epoch): a resumed run sees the same batches.
        let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed ^ (epoch as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15));
        order.shuffle(&mut rng);
        if cfg.max_train_windows > 0 {
            order.truncate(cfg.max_train_windows);
        }
        let mut loss_sum = 0.0;
        let mut batches = 0usize;
        let mut lr = 0.0;
        for chunk in order.chunks(cfg.batch_size.max(1)) {
            src.fill(chunk, &mut buf)?;
            let view = buf.view(src.map_cells());
            let (pred, features) = forward(&model, encoder.as_mut(), &view, &ad)?;
            let target = target_tensor(&buf, norm, layout.velocity, base, src.map_cells(), &ad)?;
            let loss = batch_loss(pred, target, layout, cfg);
            let l = f64::from(loss.clone().into_scalar::<f32>());
            if !l.is_finite() {
                return Err(TrainError::Diverged { epoch, loss: l });
            }
            loss_sum += l;
            batches += 1;
            let grads = match (encoder.as_ref(), features) {
                (Some(enc), Some(x)) => encoder_grads(&model, enc, &x, loss.backward(), device)?,
                _ => GradientsParams::from_grads(loss.backward(), &model),
            };
            lr = schedule.rate(state.report.steps);
            model = optim.step(lr, model, grads);
            state.report.steps += 1;
        }
        let seconds = started.elapsed().as_secs_f64();
        let valid = model.valid();
        let v = validate(&predictor(&valid, norm, src.map_cells(), base, device)?, src, &val_idx, 64)?;
        let rep = EpochReport {
            best: false,
            windows_per_s: order.len() as f64 / seconds.max(1e-9),
            seconds,
            learning_rate: lr,
            ..v.report(epoch, Some(loss_sum / batches.max(1) as f64))
        };
        // Against the best so far (`Best`) or the start (`Last`).
        let against = match cfg.keep {
            Keep::Best => state.report.epochs.iter().find(|e| e.epoch == state.report.best_epoch),
            Keep::Last => state.report.epochs.first(),
        };
        let (now, then) = (figure(&rep, cfg.select_by)?, against.map_or(Ok(f64::INFINITY), |e| figure(e, cfg.select_by))?);
        let best = match cfg.keep {
            Keep::Best => now < then,
            Keep::Last => now <= then,
        };
        if best {
            (state.report.best_val_mae_n, state.report.best_val_mae_1s_n) = (v.mae_n, v.mae_1s_n);
            state.report.best_epoch = epoch;
            state.since_best = 0;
            save_best(&valid, epoch, v.mae_n, v.mae_1s_n)?;
        } else {
            state.since_best += 1;
            if cfg.keep == Keep::Last && state.report.best_epoch != 0 {
                // The last epoch is worse than the start: the start is kept again.
                let e0 = &state.report.epochs[0];
                (state.report.best_val_mae_n, state.report.best_val_mae_1s_n) = (e0.val_mae_n, e0.val_mae_1s_n);
                state.report.best_epoch = 0;
                save_best(&start.valid(), 0, e0.val_mae_n, e0.val_mae_1s_n)?;
            }
        }
        let rep = EpochReport { best, ..rep };
        on_epoch(&rep, cfg.epochs);
        state.report.epochs.push(rep);
        if cfg.keep == Keep::Best && state.since_best >= cfg.patience {
            state.report.early_stopped = true;
        }
        // Checkpoint: the last weights, the optimiser's moments and the state.
        model.clone().save_file(ckpt.join("last.bpk")).map_err(|e| record(ckpt.join("last.bpk"), e))?;
        optim.save(ckpt.join("optim.bpk")).map_err(|e| record(ckpt.join("optim.bpk"), e))?;
        let text = serde_json::to_string_pretty(&state).map_err(|e| json(&state_path, e))?;
        std::fs::write(&state_path, text).map_err(|source| file(&state_path, source))?;
    }
    {
        let (scale, cov) = calibrate_model(src, out, layout_version, device)?;
        state.report.covariance_scale = scale;
        state.report.covariance = cov;
    }
    let text = serde_json::to_string_pretty(&state.report).map_err(|e| json(out, e))?;
    std::fs::write(out.join("training.json"), text).map_err(|source| file(&out.join("training.json"), source))?;
    Ok(state.report)
}
