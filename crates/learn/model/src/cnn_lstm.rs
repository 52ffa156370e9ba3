//! The CNN-LSTM: a 2-D CNN encodes each occupancy grid, its features join the
//! step's scalar inputs, a fused-gate LSTM runs over the 20 steps, and a linear
//! head outputs the next 10 steps of human force (and optionally velocity).

use burn::config::Config;
use burn::module::Module;
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::{Initializer, Linear, LinearConfig, PaddingConfig2d};
use burn::prelude::s;
use burn::tensor::activation::{relu, sigmoid, tanh};
use burn::tensor::{Device, Tensor};

/// Sizes of the CNN-LSTM (saved as `model_config.json` beside the weights).
#[derive(Config, Debug, PartialEq)]
pub struct CnnLstmConfig {
    /// Occupancy grid side, cells (the window contract's [`MAP_CELLS`](pia_window::MAP_CELLS): 100).
    #[config(default = "pia_window::MAP_CELLS")]
    pub map_cells: usize,
    /// Scalar inputs per step: the window contract's [`Feature`](pia_window::Feature)s
    /// (human force, environment force, velocity, goal, the robot's pose: 12).
    #[config(default = "pia_window::N_SCALARS")]
    pub scalar_features: usize,
    /// Past steps ([`PAST`](pia_window::PAST): 2 s at 10 Hz).
    #[config(default = "pia_window::PAST")]
    pub past: usize,
    /// Predicted steps ([`HORIZON`](pia_window::HORIZON): 1 s at 10 Hz).
    #[config(default = "pia_window::HORIZON")]
    pub horizon: usize,
    /// Channels of the three stride-2 convolutions.
    #[config(default = "[8, 16, 32]")]
    pub channels: [usize; 3],
    /// Kernel sizes of the three convolutions.
    #[config(default = "[5, 3, 3]")]
    pub kernels: [usize; 3],
    /// LSTM hidden size.
    #[config(default = 64)]
    pub hidden: usize,
    /// Also predict the next 10 velocities (linear, angular).
    #[config(default = false)]
    pub predict_velocity: bool,
    /// Also predict each step's force distribution: a Gaussian whose covariance's
    /// Cholesky factor the head gives (trained with the negative log-likelihood).
    /// Off in configs written before it existed.
    #[config(default = false)]
    pub uncertainty: bool,
    /// Read the occupancy grid. `false` is the no-map ablation: every grid is encoded as
    /// an empty one (in training, validation and serving alike), so the network sees
    /// the scalars alone (its convolutions then only shape one constant feature vector).
    #[config(default = true)]
    pub map_input: bool,
    /// How the map's features keep its layout: the third convolution's output is
    /// average-pooled into `map_pool × map_pool` regions (bands of
    /// [`pool_band`](crate::kernels::pool_band)), each region's channels a feature, so
    /// the network sees `channels[2] · map_pool²` map features per step. 1 (the
    /// default) is global average pooling, which keeps which patterns occur but not
    /// where; 3 keeps whether they are ahead, beside or behind, left or right.
    #[config(default = 1)]
    pub map_pool: usize,
    /// The head also reads the last step's scalars and optional inputs directly, beside
    /// the LSTM's final state (a skip past the recurrence: a value of the newest frame,
    /// such as the partner's position, reaches the forecast through one linear layer
    /// however the LSTM mixes it). Off by default and in configs written before it.
    #[config(default = false)]
    pub head_skip: bool,
}

/// Where each output of a predicted step is, in the network's `[B, horizon, per_step]`:
/// the normalised force residual (2), then the normalised velocity (2) if predicted,
/// then the Cholesky factor of the force's covariance in normalised units (3:
/// `ln l11`, `l21`, `ln l22`) if predicted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct OutputLayout {
    /// The head predicts velocity.
    pub velocity: bool,
    /// The head predicts the force's covariance.
    pub uncertainty: bool,
}

impl OutputLayout {
    /// Outputs per step.
    pub fn per_step(self) -> usize {
        2 + 2 * usize::from(self.velocity) + 3 * usize::from(self.uncertainty)
    }

    /// The layout with `per_step` outputs (2, 4, 5 or 7; each is one layout).
    pub fn from_per_step(per_step: usize) -> Option<Self> {
        [(false, false), (true, false), (false, true), (true, true)]
            .map(|(velocity, uncertainty)| OutputLayout { velocity, uncertainty })
            .into_iter()
            .find(|l| l.per_step() == per_step)
    }

    /// Offset of the velocity outputs.
    pub fn velocity_at(self) -> Option<usize> {
        self.velocity.then_some(2)
    }

    /// Offset of the covariance's Cholesky factor.
    pub fn cholesky_at(self) -> Option<usize> {
        self.uncertainty.then_some(2 + 2 * usize::from(self.velocity))
    }
}

/// The log-diagonal of the Cholesky factor is clamped to this (σ within e^±7 of the
/// force's standard deviation), so that a wild output cannot overflow.
pub const LOG_SCALE_LIMIT: f32 = 7.0;

/// The factor the head's covariance outputs are multiplied by (part of the network:
/// `ln l11, l21, ln l22 = COVARIANCE_GAIN · (W h + b)`). Those outputs learn from
/// the trunk's features detached, through the head's weights alone, and start at
/// zero; Adam moves each weight about the learning rate per step, so without a gain
/// the demo's 512 steps moved a log-scale by at most 0.26 (measured: coverage
/// 0.98–0.998 at 90 %, the covariance never left its start).
pub const COVARIANCE_GAIN: f32 = 10.0;

/// The most weights a CNN-LSTM loaded from a file may have (256 MB of `f32`; the
/// paper's network has about 0.03 M).
pub const MAX_PARAMETERS: u64 = 64_000_000;

/// `l21` is clamped to ± this × `l22`: the correlation stays within ±0.999, so the
/// covariance is positive definite in `f32` too (no cancellation in its determinant).
pub const CORRELATION_LIMIT: f32 = 22.0;

/// The normalised covariance `L Lᵀ` as `[xx, xy, yy]` from the head's three outputs
/// (clamped: [`LOG_SCALE_LIMIT`], [`CORRELATION_LIMIT`]).
pub fn cholesky_covariance(ln_l11: f32, l21: f32, ln_l22: f32) -> [f32; 3] {
    let l11 = ln_l11.clamp(-LOG_SCALE_LIMIT, LOG_SCALE_LIMIT).exp();
    let l22 = ln_l22.clamp(-LOG_SCALE_LIMIT, LOG_SCALE_LIMIT).exp();
    let l21 = if l21.is_nan() { 0.0 } else { l21.clamp(-CORRELATION_LIMIT * l22, CORRELATION_LIMIT * l22) };
    [l11 * l11, l11 * l21, l21 * l21 + l22 * l22]
}

impl CnnLstmConfig {
    /// The head's output layout.
    pub fn layout(&self) -> OutputLayout {
        OutputLayout { velocity: self.predict_velocity, uncertainty: self.uncertainty }
    }

    /// Output channels per predicted step ([`OutputLayout::per_step`]).
    pub fn outputs_per_step(&self) -> usize {
        self.layout().per_step()
    }

    /// The network's weights and biases, counted (saturating: a hostile config's
    /// sizes cannot overflow it).
    pub fn parameter_count(&self) -> u64 {
        let u = |n: usize| n as u64;
        let mut c_in = 1u64;
        let mut total = 0u64;
        for (&c, &k) in self.channels.iter().zip(&self.kernels) {
            total =
                total.saturating_add(c_in.saturating_mul(u(c)).saturating_mul(u(k)).saturating_mul(u(k)).saturating_add(u(c)));
            c_in = u(c);
        }
        let maps = u(self.channels[2]).saturating_mul(u(self.map_pool).saturating_mul(u(self.map_pool)));
        let (h, d_in) = (u(self.hidden), maps.saturating_add(u(self.scalar_features)));
        let gates = d_in.saturating_add(1).saturating_add(h).saturating_mul(h.saturating_mul(4));
        let head_in = h.saturating_add(if self.head_skip { u(self.scalar_features) } else { 0 });
        let head = head_in.saturating_add(1).saturating_mul(u(self.horizon).saturating_mul(u(self.outputs_per_step())));
        total.saturating_add(gates).saturating_add(head)
    }

    /// Checks the sizes before anything is allocated: every channel count, kernel and
    /// the hidden size at least 1, kernels at most the grid, and at most
    /// [`MAX_PARAMETERS`] weights (a config from a file cannot make the loader
    /// allocate gigabytes).
    ///
    /// # Errors
    /// What is out of range.
    pub fn check_sizes(&self) -> Result<(), String> {
        if self.channels.contains(&0) || self.kernels.contains(&0) || self.hidden == 0 {
            return Err(format!(
                "channels {:?}, kernels {:?} and hidden {} must all be at least 1",
                self.channels, self.kernels, self.hidden
            ));
        }
        if let Some(k) = self.kernels.iter().find(|&&k| k > self.map_cells.max(1)) {
            return Err(format!("a {k} × {k} kernel on a {0} × {0} grid", self.map_cells));
        }
        let side = self.kernels.iter().try_fold(self.map_cells, |n, &k| crate::kernels::conv_side(n, k)).unwrap_or(0);
        if self.map_pool == 0 || self.map_pool > side {
            return Err(format!("map_pool {} must be 1 to the encoder's output side, {side}", self.map_pool));
        }
        let n = self.parameter_count();
        if n > MAX_PARAMETERS {
            return Err(format!("{n} parameters, over the {MAX_PARAMETERS} this build loads"));
        }
        Ok(())
    }

    /// Builds the model with fresh weights on `device`.
    pub fn init(&self, device: &Device) -> CnnLstm {
        let conv = |i: usize, c_in: usize| {
            let k = self.kernels[i];
            Conv2dConfig::new([c_in, self.channels[i]], [k, k])
                .with_stride([2, 2])
                .with_padding(PaddingConfig2d::Explicit(k / 2, k / 2, k / 2, k / 2))
                .init(device)
        };
        let d_in = self.channels[2] * self.map_pool * self.map_pool + self.scalar_features;
        let h = self.hidden;
        let head_skip = if self.head_skip { self.scalar_features } else { 0 };
        CnnLstm {
            conv1: conv(0, 1),
            conv2: conv(1, self.channels[0]),
            conv3: conv(2, self.channels[1]),
            gates_x: LinearConfig::new(d_in, 4 * h).init(device),
            gates_h: LinearConfig::new(h, 4 * h).with_bias(false).init(device),
            head: LinearConfig::new(h + head_skip, self.horizon * self.outputs_per_step()).init(device),
            hidden: h,
            head_skip,
            horizon: self.horizon,
            per_step: self.outputs_per_step(),
            map_input: self.map_input,
            map_pool: self.map_pool.max(1),
        }
    }
}

/// The CNN-LSTM predictor network.
#[derive(Module, Debug)]
pub struct CnnLstm {
    pub(crate) conv1: Conv2d,
    pub(crate) conv2: Conv2d,
    pub(crate) conv3: Conv2d,
    /// Input projection of all four gates at once, for every step in one matmul.
    pub(crate) gates_x: Linear,
    /// Recurrent projection of all four gates: one matmul per step (a fused cell).
    pub(crate) gates_h: Linear,
    pub(crate) head: Linear,
    pub(crate) hidden: usize,
    /// [`CnnLstmConfig::head_skip`]: how many of the last step's values (its scalars and
    /// optional inputs, the features' last columns) the head reads beside the state; 0: none.
    pub(crate) head_skip: usize,
    pub(crate) horizon: usize,
    pub(crate) per_step: usize,
    /// [`CnnLstmConfig::map_input`]: `false` encodes every grid as an empty one.
    pub(crate) map_input: bool,
    /// [`CnnLstmConfig::map_pool`]: the encoder's output pooled into this many regions a side.
    pub(crate) map_pool: usize,
}

impl CnnLstm {
    /// Encodes occupancy grids `[N, 1, H, W]` (0 or 1) into features
    /// `[N, C · map_pool²]` (three ReLU convolutions, then average pooling over
    /// [`CnnLstmConfig::map_pool`]² regions, region-major). The serving path calls this
    /// once per new frame and caches the result. Without [`CnnLstmConfig::map_input`]
    /// every grid is read as empty.
    pub fn encode_frames(&self, maps: Tensor<4>) -> Tensor<2> {
        let maps = if self.map_input { maps } else { maps.zeros_like() };
        let x = relu(self.conv1.forward(maps));
        let x = relu(self.conv2.forward(x));
        let x = relu(self.conv3.forward(x));
        let [n, c, h, w] = x.dims();
        let pool = self.map_pool;
        if pool <= 1 {
            return x.reshape([n, c, h * w]).mean_dim(2).reshape([n, c]);
        }
        let band = |i: usize, side: usize| crate::kernels::pool_band(i, side, pool);
        let regions = (0..pool * pool)
            .map(|r| {
                let (rows, cols) = (band(r / pool, h), band(r % pool, w));
                let area = rows.len() * cols.len();
                x.clone().slice(s![.., .., rows, cols]).reshape([n, c, area]).mean_dim(2).reshape([n, c])
            })
            .collect();
        Tensor::cat(regions, 1)
    }

    /// The values per step it reads beside the map's features: the window contract's
    /// scalars, plus any optional inputs it was built for ([`CnnLstmConfig::scalar_features`],
    /// read back from the gates' input width, so every saved model knows its own).
    pub fn scalar_inputs(&self) -> usize {
        let [d_in, _] = self.gates_x.weight.val().dims();
        let [channels, ..] = self.conv3.weight.val().dims();
        d_in.saturating_sub(channels * self.map_pool * self.map_pool)
    }

    /// Runs the LSTM over per-step features `[B, T, C + S]` and returns the head's
    /// output `[B, horizon, per_step]`.
    pub fn forward_features(&self, features: Tensor<3>) -> Tensor<3> {
        let [b, t, d] = features.dims();
        let hdim = self.hidden;
        let skip = self.head_skip.min(d);
        let last = (skip > 0 && t > 0).then(|| features.clone().slice(s![.., t - 1..t, d - skip..d]).reshape([b, skip]));
        let xg = self.gates_x.forward(features); // [B, T, 4H]
        let device = xg.device();
        let mut h: Tensor<2> = Tensor::zeros([b, hdim], &device);
        let mut c: Tensor<2> = Tensor::zeros([b, hdim], &device);
        for step in 0..t {
            let g = xg.clone().slice(s![.., step..step + 1, ..]).reshape([b, 4 * hdim]) + self.gates_h.forward(h.clone());
            let i = sigmoid(g.clone().slice(s![.., 0..hdim]));
            let f = sigmoid(g.clone().slice(s![.., hdim..2 * hdim]));
            let gg = tanh(g.clone().slice(s![.., 2 * hdim..3 * hdim]));
            let o = sigmoid(g.slice(s![.., 3 * hdim..4 * hdim]));
            c = f * c + i * gg;
            h = o * tanh(c.clone());
        }
        let head_in = |h: Tensor<2>| match &last {
            Some(x) => Tensor::cat(vec![h, x.clone()], 1),
            None => h,
        };
        let out = self.head.forward(head_in(h.clone())).reshape([b, self.horizon, self.per_step]);
        match self.layout().cholesky_at() {
            None => out,
            // The covariance's columns read the trunk's features detached: its
            // likelihood shapes its own weights, never the features the point forecast
            // is made from (measured: with the trunk shared, the quick start's model
            // lost 40 % at 1 s). At inference the two are the same numbers.
            Some(c) => {
                let cov =
                    self.head.forward(head_in(h).detach()).reshape([b, self.horizon, self.per_step]).slice(s![.., .., c..c + 3]);
                let cov = cov.mul_scalar(COVARIANCE_GAIN);
                Tensor::cat(vec![out.slice(s![.., .., 0..c]), cov], 2)
            }
        }
    }

    /// The whole window: maps `[B, T, H, W]` and scalars `[B, T, S]` → `[B, horizon, per_step]`
    /// (normalised residuals over persistence; see [`crate::CnnLstmPredictor`]).
    pub fn forward(&self, maps: Tensor<4>, scalars: Tensor<3>) -> Tensor<3> {
        let [b, t, hh, ww] = maps.dims();
        let enc = self.encode_frames(maps.reshape([b * t, 1, hh, ww]));
        let [_, c] = enc.dims();
        let features = Tensor::cat(vec![enc.reshape([b, t, c]), scalars], 2);
        self.forward_features(features)
    }

    /// The same network with its output head set to zero, so it outputs 0 until
    /// trained: a residual model then starts exactly at its base.
    pub fn with_zero_head(mut self) -> Self {
        let [d_in, d_out] = self.head.weight.dims();
        let device = self.head.weight.device();
        self.head = LinearConfig::new(d_in, d_out).with_initializer(Initializer::Zeros).init(&device);
        self
    }

    /// The same network with its output head's weights scaled by `scale` and its bias
    /// zero: a residual model then starts within a small correction of its base
    /// while the trunk already receives gradient (a zero head is a saddle the trunk
    /// leaves only after the head has grown: measured, 6–8 epochs of a flat loss on
    /// the training tests).
    pub fn with_small_head(mut self, scale: f64) -> Self {
        // New leaves (detached), so the scaling is not part of any autodiff graph.
        self.head.weight = self.head.weight.map(|w| w.mul_scalar(scale).detach().require_grad());
        self.head.bias = self.head.bias.map(|b| b.map(|t| t.zeros_like().detach().require_grad()));
        self
    }

    /// The encoder's three convolutions, first to last (the training's CPU kernels
    /// read their weights and write their gradients).
    pub fn convolutions(&self) -> [&Conv2d; 3] {
        [&self.conv1, &self.conv2, &self.conv3]
    }

    /// The factor each of the head's outputs is multiplied by, in the order of
    /// its `horizon × per_step` outputs ([`COVARIANCE_GAIN`] on the covariance's).
    pub fn head_gains(&self) -> Vec<f32> {
        let c = self.layout().cholesky_at();
        (0..self.horizon * self.per_step)
            .map(|o| if c.is_some_and(|c| (c..c + 3).contains(&(o % self.per_step))) { COVARIANCE_GAIN } else { 1.0 })
            .collect()
    }

    /// The head's output layout.
    pub fn layout(&self) -> OutputLayout {
        // per_step comes from a config, so it is one of the layouts; 2 otherwise.
        OutputLayout::from_per_step(self.per_step).unwrap_or(OutputLayout { velocity: false, uncertainty: false })
    }

    /// Number of predicted steps.
    pub fn horizon(&self) -> usize {
        self.horizon
    }

    /// Regions a side its map features are pooled over ([`CnnLstmConfig::map_pool`]).
    pub fn map_pool(&self) -> usize {
        self.map_pool
    }

    /// Whether it reads the occupancy grid ([`CnnLstmConfig::map_input`]).
    pub fn reads_map(&self) -> bool {
        self.map_input
    }

    /// How many of the last step's values its head reads directly ([`CnnLstmConfig::head_skip`]; 0: none).
    pub fn head_skip(&self) -> usize {
        self.head_skip
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::predictor::{HORIZON, PAST, SCALARS, WindowBatch, decode_output};

    #[test]
    fn each_layout_has_its_width_and_offsets() {
        for (v, u, n, vel, chol) in [
            (false, false, 2, None, None),
            (true, false, 4, Some(2), None),
            (false, true, 5, None, Some(2)),
            (true, true, 7, Some(2), Some(4)),
        ] {
            let l = OutputLayout { velocity: v, uncertainty: u };
            assert_eq!((l.per_step(), l.velocity_at(), l.cholesky_at()), (n, vel, chol));
            assert_eq!(OutputLayout::from_per_step(n), Some(l));
        }
        assert_eq!(OutputLayout::from_per_step(3), None);
        assert_eq!(CnnLstmConfig::new().with_uncertainty(true).with_predict_velocity(true).outputs_per_step(), 7);
    }

    #[test]
    fn the_head_skip_reads_the_last_step_s_values_and_is_counted() {
        let device = Device::flex();
        device.seed(6);
        for cfg in [
            CnnLstmConfig::new().with_map_cells(20),
            CnnLstmConfig::new().with_map_cells(20).with_head_skip(true),
            CnnLstmConfig::new().with_map_cells(20).with_scalar_features(17).with_head_skip(true).with_uncertainty(true),
        ] {
            let model = cfg.init(&device);
            assert_eq!(cfg.parameter_count(), model.num_params() as u64, "{cfg:?}");
            assert_eq!(model.head_skip(), if cfg.head_skip { cfg.scalar_features } else { 0 });
        }
        // The head's weights on the state set to zero: what is left is the skip, so the
        // forecast moves with the last step's values and not with an earlier step's.
        let cfg = CnnLstmConfig::new().with_map_cells(20).with_head_skip(true);
        let mut model = cfg.init(&device);
        let [d_in, d_out] = model.head.weight.dims();
        let mut w: Vec<f32> = model.head.weight.val().into_data().try_to_vec().unwrap();
        w[..cfg.hidden * d_out].iter_mut().for_each(|v| *v = 0.0);
        let w = Tensor::<2>::from_data(burn::tensor::TensorData::new(w, [d_in, d_out]), &device);
        model.head.weight = burn::module::Param::from_tensor(w);
        let feats = 32 + SCALARS;
        let base: Vec<f32> = (0..PAST * feats).map(|i| ((i % 13) as f32 - 6.0) / 4.0).collect();
        let run = |x: &[f32]| -> Vec<f32> {
            let t = Tensor::<3>::from_data(burn::tensor::TensorData::new(x.to_vec(), [1, PAST, feats]), &device);
            model.forward_features(t).into_data().try_to_vec().unwrap()
        };
        let cpu = crate::CpuCnnLstm::from_model(&model, 20).expect("packs");
        let (mut last, mut earlier) = (base.clone(), base.clone());
        last[PAST * feats - 1] += 1.0; // the last step's last scalar
        earlier[(PAST - 2) * feats + feats - 1] += 1.0; // the step before's
        let (b, l, e) = (run(&base), run(&last), run(&earlier));
        assert_ne!(b, l, "the last step's value reaches the forecast");
        assert_eq!(b, e, "an earlier step's reaches it only through the state, zeroed here");
        for x in [&base, &last, &earlier] {
            let c = cpu.forward_features(x, 1, PAST).unwrap();
            assert!(c.iter().zip(run(x)).all(|(a, b)| (a - b).abs() <= 1e-5 * (1.0 + b.abs())), "the CPU path agrees");
        }
    }

    #[test]
    fn the_no_map_ablation_reads_every_grid_as_empty_on_both_paths() {
        let device = Device::flex();
        device.seed(5);
        let cells = 20;
        // A few cells, a wall, a dense pattern: each a grid the encoder tells from the empty one.
        let frames: Vec<Vec<usize>> =
            vec![vec![0, 21, 399], (0..cells).map(|c| 7 * cells + c).collect(), (0..cells * cells).step_by(3).collect()];
        let empty = vec![Vec::new(); frames.len()];
        let burn = |model: &CnnLstm, f: &[Vec<usize>]| -> Vec<f32> {
            let mut maps = vec![0.0f32; f.len() * cells * cells];
            for (k, occupied) in f.iter().enumerate() {
                occupied.iter().for_each(|&i| maps[k * cells * cells + i] = 1.0);
            }
            let x = Tensor::<4>::from_data(burn::tensor::TensorData::new(maps, [f.len(), 1, cells, cells]), &device);
            model.encode_frames(x).into_data().try_to_vec().unwrap()
        };
        for map_input in [true, false] {
            let model = CnnLstmConfig::new().with_map_cells(cells).with_map_input(map_input).init(&device);
            assert_eq!(model.reads_map(), map_input);
            let cpu = crate::CpuCnnLstm::from_model(&model, cells).expect("packs");
            let (burn_f, cpu_f) = (burn(&model, &frames), cpu.encode(&frames));
            assert!(burn_f.iter().zip(&cpu_f).all(|(a, b)| (a - b).abs() <= 1e-5 * (1.0 + a.abs())), "the two paths agree");
            // With the map the grids' features differ from the empty grid's; without it they
            // are the empty grid's exactly, on both paths.
            let differs = burn_f != burn(&model, &empty) && cpu_f != cpu.encode(&empty);
            assert_eq!(differs, map_input, "map_input {map_input}");
        }
    }

    #[test]
    fn a_map_pooled_by_region_keeps_where_obstacles_are_on_both_paths() {
        let device = Device::flex();
        let cells = 40; // a 5 × 5 output, bands of 1, 2, 2
        let encode = |pool: usize, f: &[Vec<usize>]| -> (Vec<f32>, Vec<f32>) {
            device.seed(6); // the same convolutions for every pooling (they are made first)
            let model = CnnLstmConfig::new().with_map_cells(cells).with_map_pool(pool).init(&device);
            let mut maps = vec![0.0f32; f.len() * cells * cells];
            for (k, occupied) in f.iter().enumerate() {
                occupied.iter().for_each(|&i| maps[k * cells * cells + i] = 1.0);
            }
            let x = Tensor::<4>::from_data(burn::tensor::TensorData::new(maps, [f.len(), 1, cells, cells]), &device);
            let cpu = crate::CpuCnnLstm::from_model(&model, cells).expect("packs");
            assert_eq!(cpu.features(), 32 * pool * pool);
            (model.encode_frames(x).into_data().try_to_vec().unwrap(), cpu.encode(f))
        };
        // A post in the top-left corner, the same post in the bottom-right, the empty grid,
        // the post in the top-right (rows first: region 2, not 6).
        let post = |r0: usize, c0: usize| (r0..r0 + 3).flat_map(|r| (c0..c0 + 3).map(move |c| r * cells + c)).collect();
        let frames: Vec<Vec<usize>> = vec![post(1, 1), post(cells - 4, cells - 4), vec![], post(1, cells - 4)];
        let (burn3, cpu3) = encode(3, &frames);
        assert!(burn3.iter().zip(&cpu3).all(|(a, b)| (a - b).abs() <= 1e-5 * (1.0 + a.abs())), "the two paths agree");
        let region = |f: usize, r: usize| &cpu3[(f * 9 + r) * 32..(f * 9 + r + 1) * 32];
        // Each post changes its own corner's region and leaves the far corner's as the
        // empty grid's (outside the encoder's 17-cell receptive field).
        assert!(region(0, 0) != region(2, 0) && region(0, 8) == region(2, 8));
        assert!(region(1, 8) != region(2, 8) && region(1, 0) == region(2, 0));
        assert!(region(3, 2) != region(2, 2) && region(3, 6) == region(2, 6));
        // The regions' area-weighted mean is global average pooling (bands of 1, 2, 2).
        let (_, cpu1) = encode(1, &frames);
        let area = |r: usize| [1.0f32, 2.0, 2.0][r / 3] * [1.0f32, 2.0, 2.0][r % 3];
        for (f, global) in cpu1.chunks(32).enumerate() {
            for (ch, g) in global.iter().enumerate() {
                let mean = (0..9).map(|r| area(r) * region(f, r)[ch]).sum::<f32>() / 25.0;
                assert!((mean - g).abs() <= 1e-5 * (1.0 + g.abs()), "frame {f} channel {ch}: {mean} vs {g}");
            }
        }
        // Pooled finer than the encoder's output, or not at all, is refused before it is built.
        for pool in [0, 6] {
            assert!(CnnLstmConfig::new().with_map_cells(cells).with_map_pool(pool).check_sizes().is_err(), "pool {pool}");
        }
        assert!(CnnLstmConfig::new().with_map_cells(cells).with_map_pool(5).check_sizes().is_ok());
        // A hostile file's sizes are refused, never an overflow.
        assert!(CnnLstmConfig::new().with_map_cells(usize::MAX).with_map_pool(usize::MAX).check_sizes().is_err());
    }

    #[test]
    fn the_covariance_is_decoded_by_hand_and_stays_positive_definite() {
        // L = [[2, 0], [0.5, 1]] → L Lᵀ = [[4, 1], [1, 1.25]] in normalised units; with
        // the force's deviations (2, 3) N: [[16, 6], [6, 11.25]] N².
        assert_eq!(cholesky_covariance(2f32.ln(), 0.5, 0.0), [4.0, 1.0, 1.25]);
        let mut norm = crate::Normalisation::identity();
        norm.std[pia_window::HUMAN_FORCE].copy_from_slice(&[2.0, 3.0]);
        let out: Vec<f32> = (0..HORIZON).flat_map(|_| [0.5, -1.0, 2f32.ln(), 0.5, 0.0]).collect();
        let past: Vec<f32> = (0..PAST).flat_map(|_| [1.0, 1.0]).collect();
        let (maps, scalars) = (vec![0.0; PAST * 4], vec![0.0; PAST * SCALARS]);
        let batch = WindowBatch {
            cells: None,
            batch: 1,
            map_cells: 2,
            maps: &maps,
            scalars: &scalars,
            width: crate::SCALARS,
            past_force: &past,
        };
        let p = &decode_output(out, &batch, 5, &norm)[0];
        assert_eq!(p.force[3], [2.0, -2.0]);
        let c = p.covariance.expect("a covariance")[3];
        for (got, want) in c.iter().zip([16.0f32, 6.0, 11.25]) {
            assert!((got - want).abs() < 1e-4, "{c:?}");
        }
        // Wild outputs are clamped, never a covariance that is not positive definite.
        for (a, b, d) in [(50.0, 1e3, -50.0), (-50.0, 0.0, -50.0), (3.0, -1e6, 3.0)] {
            assert!(crate::positive_definite(cholesky_covariance(a, b, d)), "{a} {b} {d}");
        }
    }
}
