//! A small MLP over the flattened history, no map ([`fit_mlp`]): the learned baseline a
//! forecaster would try after the ridge. It sees what the ridge sees (the 20 past forces
//! relative to the last, the last, every scalar of the 20 frames), through one hidden
//! ReLU layer of [`MlpConfig::hidden`] units, and predicts the next 10 forces minus the
//! last. Fitted with AdamW on the training windows (mean squared error), the epoch kept
//! by the validation figure at 1 s ([`SelectBy`]), epoch 0 (persistence: the output
//! layer starts at zero) a candidate too. Plain Rust, seeded, single-threaded: the same
//! seed and windows give the same weights.

use pia_model::{HISTORY_FEATURES, HORIZON, LinearFeatures, ModelError, PAST, Prediction, Predictor, SCALARS, WindowBatch};
use rand::seq::SliceRandom;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::TrainError;
use crate::metrics::{GroupedErrors, SelectBy, step_error};
use crate::source::{BatchBuffers, WindowSource};

/// Inputs per window: the ridge's ([`LinearFeatures::History`]) without its constant,
/// the 20 past forces relative to the last (the last pair replaced by the last force
/// itself), then every scalar of the 20 frames.
pub const MLP_INPUTS: usize = HISTORY_FEATURES - 1;
const _: () = assert!(MLP_INPUTS == PAST * 2 + PAST * SCALARS);
const OUTPUTS: usize = HORIZON * 2;

/// How the MLP is sized and fitted (its defaults: 36 k weights, about the CNN-LSTM's 35 k).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MlpConfig {
    /// Hidden units.
    pub hidden: usize,
    /// Most epochs (each every training window once).
    pub epochs: usize,
    /// Windows per step.
    pub batch_size: usize,
    /// AdamW's learning rate.
    pub learning_rate: f64,
    /// AdamW's decoupled weight decay (weights only).
    pub weight_decay: f64,
    /// Stop after this many epochs without a better validation figure.
    pub patience: usize,
    /// Seed of the weights and the order of the windows.
    pub seed: u64,
}

impl Default for MlpConfig {
    fn default() -> Self {
        Self { hidden: 120, epochs: 40, batch_size: 64, learning_rate: 1e-3, weight_decay: 1e-4, patience: 6, seed: 7 }
    }
}

/// The fitted MLP ([`Predictor`] `mlp`).
#[derive(Debug, Clone, PartialEq)]
pub struct Mlp {
    hidden: usize,
    /// Inputs per window: [`MLP_INPUTS`] for windows of the contract's scalars, more with
    /// the set's optional inputs (the ridge's history features without the constant).
    inputs: usize,
    /// `hidden × inputs`, row-major.
    w1: Vec<f32>,
    b1: Vec<f32>,
    /// `OUTPUTS × hidden`, row-major.
    w2: Vec<f32>,
    b2: Vec<f32>,
    /// The training windows' force deviation [N]: the force inputs and the outputs are in it.
    force_scale: f32,
    /// The epoch kept (0: persistence) and the epochs run.
    pub kept_epoch: usize,
    /// Epochs run.
    pub epochs: usize,
}

/// One window's inputs into `x` (the ridge's history features but the constant): the
/// ridge's features (`ridge` is their buffer), the forces in `force_scale`.
fn features(batch: &WindowBatch<'_>, i: usize, force_scale: f32, ridge: &mut [f64], x: &mut [f32]) {
    LinearFeatures::History.write(batch, i, ridge);
    for (j, (x, r)) in x.iter_mut().zip(ridge.iter()).enumerate() {
        *x = if j < PAST * 2 { *r as f32 / force_scale } else { *r as f32 };
    }
}

impl Mlp {
    fn new(hidden: usize, inputs: usize, force_scale: f32, rng: &mut ChaCha8Rng) -> Self {
        // He-uniform first layer; the output layer at zero, so epoch 0 is persistence.
        let bound = (6.0 / inputs as f32).sqrt();
        let w1 = (0..hidden * inputs).map(|_| rng.random_range(-bound..bound)).collect();
        Self {
            hidden,
            inputs,
            w1,
            b1: vec![0.0; hidden],
            w2: vec![0.0; OUTPUTS * hidden],
            b2: vec![0.0; OUTPUTS],
            force_scale,
            kept_epoch: 0,
            epochs: 0,
        }
    }

    /// Weights and biases.
    pub fn parameters(&self) -> usize {
        self.w1.len() + self.b1.len() + self.w2.len() + self.b2.len()
    }

    /// The hidden layer's pre-activations into `h` and the outputs into `y`.
    fn forward(&self, x: &[f32], h: &mut [f32], y: &mut [f32]) {
        for (j, hj) in h.iter_mut().enumerate() {
            let row = &self.w1[j * self.inputs..(j + 1) * self.inputs];
            *hj = self.b1[j] + row.iter().zip(x).map(|(w, v)| w * v).sum::<f32>();
        }
        for (o, yo) in y.iter_mut().enumerate() {
            let row = &self.w2[o * self.hidden..(o + 1) * self.hidden];
            *yo = self.b2[o] + row.iter().zip(h.iter()).map(|(w, v)| w * v.max(0.0)).sum::<f32>();
        }
    }

    /// The prediction from the outputs `y` of a window whose last force is `last`.
    fn prediction(&self, y: &[f32; OUTPUTS], last: [f32; 2]) -> Prediction {
        let mut force = [[0.0f32; 2]; HORIZON];
        for (o, v) in y.iter().enumerate() {
            force[o / 2][o % 2] = last[o % 2] + v * self.force_scale;
        }
        Prediction { force, velocity: None, covariance: None }
    }

    /// Every weight finite and the sizes as `hidden` says.
    fn check(&self) -> Result<(), ModelError> {
        let h = self.hidden;
        let sizes =
            [(self.w1.len(), h * self.inputs), (self.b1.len(), h), (self.w2.len(), OUTPUTS * h), (self.b2.len(), OUTPUTS)];
        if h == 0 || sizes.iter().any(|(got, want)| got != want) || !(self.force_scale.is_finite() && self.force_scale > 0.0) {
            return Err(ModelError::Shape(format!("an MLP of {h} hidden units with weights of sizes {sizes:?}")));
        }
        let all = self.w1.iter().chain(&self.b1).chain(&self.w2).chain(&self.b2);
        match all.clone().position(|w| !w.is_finite()) {
            Some(i) => Err(ModelError::Fit(format!("MLP weight {i} is not finite"))),
            None => Ok(()),
        }
    }
}

impl Predictor for Mlp {
    fn name(&self) -> &'static str {
        "mlp"
    }

    fn predict(&self, batch: &WindowBatch<'_>) -> Result<Vec<Prediction>, ModelError> {
        self.check()?;
        if batch.past_force.len() != batch.batch * PAST * 2 || batch.scalars.len() != batch.batch * PAST * batch.width {
            return Err(ModelError::Shape("past_force or scalars do not match the batch size".into()));
        }
        let ridge_len = LinearFeatures::History.count_for(batch.width);
        if ridge_len - 1 != self.inputs {
            return Err(ModelError::Shape(format!("windows of {} values a frame; the MLP was fitted on others", batch.width)));
        }
        let (mut ridge, mut x) = (vec![0.0; ridge_len], vec![0.0; self.inputs]);
        let (mut h, mut y) = (vec![0.0; self.hidden], [0.0f32; OUTPUTS]);
        Ok((0..batch.batch)
            .map(|i| {
                features(batch, i, self.force_scale, &mut ridge, &mut x);
                self.forward(&x, &mut h, &mut y);
                self.prediction(&y, batch.last_force(i))
            })
            .collect())
    }
}

/// AdamW's state for one parameter vector.
struct Adam {
    m: Vec<f32>,
    v: Vec<f32>,
}

impl Adam {
    fn new(n: usize) -> Self {
        Self { m: vec![0.0; n], v: vec![0.0; n] }
    }

    fn step(&mut self, p: &mut [f32], g: &[f32], lr: f32, decay: f32, t: i32) {
        let (b1, b2, eps) = (0.9f32, 0.999f32, 1e-8f32);
        let (c1, c2) = (1.0 - b1.powi(t), 1.0 - b2.powi(t));
        for (((p, g), m), v) in p.iter_mut().zip(g).zip(&mut self.m).zip(&mut self.v) {
            *m = b1 * *m + (1.0 - b1) * g;
            *v = b2 * *v + (1.0 - b2) * g * g;
            *p -= lr * ((*m / c1) / ((*v / c2).sqrt() + eps) + decay * *p);
        }
    }
}

/// Windows as inputs, scaled residual targets, the targets in N and each last force.
struct Rows {
    /// Inputs per window.
    n_in: usize,
    x: Vec<f32>,
    t: Vec<f32>,
    targets_n: Vec<f32>,
    last: Vec<[f32; 2]>,
}

fn rows(src: &dyn WindowSource, windows: &[usize], force_scale: Option<f32>) -> Result<(Rows, f32), TrainError> {
    let mut buf = BatchBuffers::default();
    let ridge_len = LinearFeatures::History.count_for(src.frame_width());
    let (mut ridge, n_in) = (vec![0.0; ridge_len], ridge_len - 1);
    let (mut x, mut targets_n, mut last) = (Vec::new(), Vec::new(), Vec::new());
    let mut raw = Vec::new();
    for chunk in windows.chunks(256) {
        src.fill(chunk, &mut buf)?;
        let view = buf.view(src.map_cells());
        let n = chunk.len();
        let shape_ok = view.width == src.frame_width() && view.scalars.len() == n * PAST * view.width;
        if view.past_force.len() != n * PAST * 2 || !shape_ok || buf.targets.len() != n * OUTPUTS {
            return Err(TrainError::Data("a batch's forces or scalars do not match its windows".into()));
        }
        for i in 0..chunk.len() {
            let l = view.last_force(i);
            last.push(l);
            let start = x.len();
            x.resize(start + n_in, 0.0);
            features(&view, i, 1.0, &mut ridge, &mut x[start..]);
            targets_n.extend_from_slice(&buf.targets[i * OUTPUTS..(i + 1) * OUTPUTS]);
            raw.extend((0..OUTPUTS).map(|o| buf.targets[i * OUTPUTS + o] - l[o % 2]));
        }
    }
    if let Some(i) = x.iter().chain(&targets_n).position(|v| !v.is_finite()) {
        return Err(TrainError::Data(format!("the MLP's inputs or targets hold a value that is not finite (at {i})")));
    }
    let scale = force_scale.unwrap_or_else(|| {
        let n = raw.len().max(1) as f32;
        let mean = raw.iter().sum::<f32>() / n;
        (raw.iter().map(|v| (v - mean) * (v - mean)).sum::<f32>() / n).sqrt().max(1e-3)
    });
    // The force inputs were written unscaled: scale them now.
    for w in x.chunks_mut(n_in) {
        w[..PAST * 2].iter_mut().for_each(|v| *v /= scale);
    }
    let t = raw.iter().map(|v| v / scale).collect();
    Ok((Rows { n_in, x, t, targets_n, last }, scale))
}

/// The validation figure at 1 s of `mlp` over `val` (`rows` of those windows).
fn figure(mlp: &Mlp, src: &dyn WindowSource, val: &[usize], rows: &Rows, by: SelectBy) -> Result<f64, TrainError> {
    let mut errors = GroupedErrors::default();
    let (mut h, mut y) = (vec![0.0; mlp.hidden], [0.0f32; OUTPUTS]);
    for (i, &w) in val.iter().enumerate() {
        mlp.forward(&rows.x[i * rows.n_in..(i + 1) * rows.n_in], &mut h, &mut y);
        let p = mlp.prediction(&y, rows.last[i]);
        errors.add(src.volunteer_run(w), step_error(&p, &rows.targets_n[i * OUTPUTS..(i + 1) * OUTPUTS], 0, HORIZON - 1));
    }
    errors.figure(by)
}

/// Fits the MLP on `train` windows, keeping the epoch whose validation figure at 1 s on
/// `val` is lowest by `by`.
///
/// # Errors
/// No training or validation windows, a non-finite input, a batch the source cannot
/// fill, or [`SelectBy::Volunteers`] on windows whose volunteers the source does not know.
pub fn fit_mlp(src: &dyn WindowSource, train: &[usize], val: &[usize], cfg: &MlpConfig, by: SelectBy) -> Result<Mlp, TrainError> {
    if train.is_empty() || val.is_empty() || cfg.hidden == 0 || cfg.batch_size == 0 {
        return Err(TrainError::Data(format!(
            "the MLP needs training and validation windows ({} and {}) and a hidden layer and batch of at least 1",
            train.len(),
            val.len()
        )));
    }
    let (tr, scale) = rows(src, train, None)?;
    let (va, _) = rows(src, val, Some(scale))?;
    let mut rng = ChaCha8Rng::seed_from_u64(cfg.seed);
    let mut mlp = Mlp::new(cfg.hidden, tr.n_in, scale, &mut rng);
    let mut best = (figure(&mlp, src, val, &va, by)?, mlp.clone());
    let (hd, n) = (cfg.hidden, train.len());
    let mut opt = [Adam::new(mlp.w1.len()), Adam::new(hd), Adam::new(mlp.w2.len()), Adam::new(OUTPUTS)];
    let mut g = [vec![0.0f32; mlp.w1.len()], vec![0.0; hd], vec![0.0; mlp.w2.len()], vec![0.0; OUTPUTS]];
    let (mut h, mut y, mut dh) = (vec![0.0f32; hd], [0.0f32; OUTPUTS], vec![0.0f32; hd]);
    let mut order: Vec<usize> = (0..n).collect();
    let (mut t, mut since_best) = (0, 0);
    for epoch in 1..=cfg.epochs {
        order.shuffle(&mut rng);
        for batch in order.chunks(cfg.batch_size) {
            g.iter_mut().for_each(|g| g.fill(0.0));
            let inv = 1.0 / (batch.len() * OUTPUTS) as f32;
            for &i in batch {
                let x = &tr.x[i * tr.n_in..(i + 1) * tr.n_in];
                mlp.forward(x, &mut h, &mut y);
                dh.fill(0.0);
                for o in 0..OUTPUTS {
                    let dy = (y[o] - tr.t[i * OUTPUTS + o]) * inv;
                    g[3][o] += dy;
                    for j in 0..hd {
                        g[2][o * hd + j] += dy * h[j].max(0.0);
                        dh[j] += dy * mlp.w2[o * hd + j];
                    }
                }
                for j in (0..hd).filter(|&j| h[j] > 0.0) {
                    g[1][j] += dh[j];
                    for (gw, xv) in g[0][j * tr.n_in..(j + 1) * tr.n_in].iter_mut().zip(x) {
                        *gw += dh[j] * xv;
                    }
                }
            }
            t += 1;
            let (lr, wd) = (cfg.learning_rate as f32, cfg.weight_decay as f32);
            opt[0].step(&mut mlp.w1, &g[0], lr, wd, t);
            opt[1].step(&mut mlp.b1, &g[1], lr, 0.0, t);
            opt[2].step(&mut mlp.w2, &g[2], lr, wd, t);
            opt[3].step(&mut mlp.b2, &g[3], lr, 0.0, t);
        }
        mlp.epochs = epoch;
        let f = figure(&mlp, src, val, &va, by)?;
        if f < best.0 {
            mlp.kept_epoch = epoch;
            best = (f, mlp.clone());
            since_best = 0;
        } else {
            since_best += 1;
            if since_best >= cfg.patience {
                break;
            }
        }
    }
    let mut kept = best.1;
    kept.epochs = mlp.epochs;
    kept.check()?;
    Ok(kept)
}
