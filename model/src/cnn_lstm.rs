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
}

impl CnnLstmConfig {
    /// Output channels per predicted step: force (2), plus velocity (2) if asked for.
    pub fn outputs_per_step(&self) -> usize {
        if self.predict_velocity { 4 } else { 2 }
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
        let d_in = self.channels[2] + self.scalar_features;
        let h = self.hidden;
        CnnLstm {
            conv1: conv(0, 1),
            conv2: conv(1, self.channels[0]),
            conv3: conv(2, self.channels[1]),
            gates_x: LinearConfig::new(d_in, 4 * h).init(device),
            gates_h: LinearConfig::new(h, 4 * h).with_bias(false).init(device),
            head: LinearConfig::new(h, self.horizon * self.outputs_per_step()).init(device),
            hidden: h,
            horizon: self.horizon,
            per_step: self.outputs_per_step(),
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
    pub(crate) horizon: usize,
    pub(crate) per_step: usize,
}

impl CnnLstm {
    /// Encodes occupancy grids `[N, 1, H, W]` (0 or 1) into features `[N, C]`
    /// (three ReLU convolutions, then global average pooling). The serving path
    /// calls this once per new frame and caches the result.
    pub fn encode_frames(&self, maps: Tensor<4>) -> Tensor<2> {
        let x = relu(self.conv1.forward(maps));
        let x = relu(self.conv2.forward(x));
        let x = relu(self.conv3.forward(x));
        let [n, c, h, w] = x.dims();
        x.reshape([n, c, h * w]).mean_dim(2).reshape([n, c])
    }

    /// Runs the LSTM over per-step features `[B, T, C + S]` and returns the head's
    /// output `[B, horizon, per_step]`.
    pub fn forward_features(&self, features: Tensor<3>) -> Tensor<3> {
        let [b, t, _] = features.dims();
        let hdim = self.hidden;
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
        self.head.forward(h).reshape([b, self.horizon, self.per_step])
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

    /// The encoder's three convolutions, first to last (the training's CPU kernels
    /// read their weights and write their gradients).
    pub fn convolutions(&self) -> [&Conv2d; 3] {
        [&self.conv1, &self.conv2, &self.conv3]
    }

    /// Number of predicted steps.
    pub fn horizon(&self) -> usize {
        self.horizon
    }
}
