//! The CNN-LSTM: a 2-D CNN encodes each occupancy grid, its features join the
//! step's scalar inputs, a fused-gate LSTM runs over the 20 steps, and a linear
//! head outputs the next 10 steps of human force (and optionally velocity).

use burn::config::Config;
use burn::module::Module;
use burn::nn::conv::{Conv2d, Conv2dConfig};
use burn::nn::{Linear, LinearConfig, PaddingConfig2d};
use burn::prelude::s;
use burn::tensor::activation::{relu, sigmoid, tanh};
use burn::tensor::{Device, Tensor};

/// Sizes of the CNN-LSTM (saved as `model_config.json` beside the weights).
#[derive(Config, Debug, PartialEq)]
pub struct CnnLstmConfig {
    /// Occupancy grid side, cells (the public dataset: 100).
    #[config(default = 100)]
    pub map_cells: usize,
    /// Scalar inputs per step: human force (2), environment force (2), velocity (2), goal distance/angle (2).
    #[config(default = 8)]
    pub scalar_features: usize,
    /// Past steps (2 s at 10 Hz).
    #[config(default = 20)]
    pub past: usize,
    /// Predicted steps (1 s at 10 Hz).
    #[config(default = 10)]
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
    conv1: Conv2d,
    conv2: Conv2d,
    conv3: Conv2d,
    /// Input projection of all four gates at once, for every step in one matmul.
    gates_x: Linear,
    /// Recurrent projection of all four gates: one matmul per step (a fused cell).
    gates_h: Linear,
    head: Linear,
    hidden: usize,
    horizon: usize,
    per_step: usize,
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

    /// [`encode_frames`](CnnLstm::encode_frames) for binary grids given by their
    /// occupied cells (row-major `r · cells + c`, as the grids are laid out): the
    /// first convolution is computed by scattering its kernel from each occupied
    /// cell (a grid of 10,000 cells has a few hundred occupied), the second and
    /// third as im2col and one matrix product each ([`crate::gemm_conv`]), on the
    /// CPU. Equal to the dense path up to float rounding; the serving and
    /// evaluation paths use it, training keeps Burn's `conv2d` (autodiff).
    pub fn encode_sparse(&self, frames: &[Vec<usize>], cells: usize) -> Tensor<2> {
        use rayon::prelude::*;
        let device = self.conv1.weight.val().device();
        let layer = |conv: &Conv2d| {
            let dims = conv.weight.val().dims();
            let w: Vec<f32> = conv.weight.val().into_data().try_to_vec::<f32>().unwrap_or_default();
            let b: Vec<f32> = match &conv.bias {
                Some(b) => b.val().into_data().try_to_vec::<f32>().unwrap_or_default(),
                None => vec![0.0; dims[0]],
            };
            (dims, w, b)
        };
        let layers = [layer(&self.conv1), layer(&self.conv2), layer(&self.conv3)];
        let features = layers[2].0[0];
        // A few frames per matrix product keeps im2col's buffer in cache; chunks run in parallel.
        const CHUNK: usize = 2;
        let pooled: Vec<f32> =
            frames.par_chunks(CHUNK).map(|chunk| encode_chunk(chunk, cells, &layers)).collect::<Vec<_>>().concat();
        Tensor::<2>::from_data(burn::tensor::TensorData::new(pooled, [frames.len(), features]), &device)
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

    /// Number of predicted steps.
    pub fn horizon(&self) -> usize {
        self.horizon
    }
}

type Layer = ([usize; 4], Vec<f32>, Vec<f32>);

/// [`CnnLstm::encode_sparse`] on a few frames: the first convolution by scatter, the
/// others by im2col + gemm, ReLU after each, global average pooling.
fn encode_chunk(frames: &[Vec<usize>], cells: usize, layers: &[Layer; 3]) -> Vec<f32> {
    let ([c1, _, k, _], w, b) = &layers[0];
    let (c1, k) = (*c1, *k);
    // Stride 2, padding k/2 on each side (as `CnnLstmConfig::init` builds it).
    let p = k / 2;
    let o = (cells + 2 * p - k) / 2 + 1;
    let n = frames.len();
    let plane = o * o;
    let mut out = vec![0.0f32; n * c1 * plane];
    for (f, occupied) in frames.iter().enumerate() {
        let base = f * c1 * plane;
        for ch in 0..c1 {
            out[base + ch * plane..base + (ch + 1) * plane].fill(b.get(ch).copied().unwrap_or(0.0));
        }
        for &cell in occupied {
            let (r, c) = (cell / cells, cell % cells);
            if r >= cells {
                continue;
            }
            for ky in 0..k {
                // Output row oy sees input row 2·oy + ky − p.
                let y2 = r + p;
                if y2 < ky || !(y2 - ky).is_multiple_of(2) {
                    continue;
                }
                let oy = (y2 - ky) / 2;
                if oy >= o {
                    continue;
                }
                for kx in 0..k {
                    let x2 = c + p;
                    if x2 < kx || !(x2 - kx).is_multiple_of(2) {
                        continue;
                    }
                    let ox = (x2 - kx) / 2;
                    if ox >= o {
                        continue;
                    }
                    for ch in 0..c1 {
                        if let Some(v) = w.get((ch * k + ky) * k + kx) {
                            out[base + ch * plane + oy * o + ox] += v;
                        }
                    }
                }
            }
        }
    }
    for v in &mut out {
        *v = v.max(0.0);
    }
    let (mut x, mut side, mut ch) = (out, o, c1);
    for ([c_out, c_in, k, _], w, b) in &layers[1..] {
        if *c_in != ch {
            break;
        }
        let (y, oh, _) = crate::gemm_conv::conv_relu(&x, n, *c_in, side, side, w, b, *c_out, *k);
        (x, side, ch) = (y, oh, *c_out);
    }
    let plane = (side * side).max(1);
    x.chunks(plane).map(|c| c.iter().sum::<f32>() / plane as f32).collect()
}

#[cfg(test)]
mod sparse_tests {
    use super::*;
    use burn::tensor::TensorData;

    #[test]
    fn sparse_first_convolution_equals_the_dense_one() {
        let device = Device::flex();
        device.seed(4);
        for (cells, kernels) in [(100, [5, 3, 3]), (21, [3, 3, 3]), (20, [5, 3, 3])] {
            let model = CnnLstmConfig::new().with_map_cells(cells).with_kernels(kernels).init(&device);
            // Three frames: empty, a few cells including the corners, a dense blob.
            let mut frames: Vec<Vec<usize>> =
                vec![vec![], vec![0, cells - 1, cells * cells - 1, cells * (cells - 1), cells * 7 + 3]];
            frames.push((0..cells * cells).filter(|i| (i % 7 == 0) || (i / cells == cells / 2)).collect());
            let mut dense = vec![0.0f32; frames.len() * cells * cells];
            for (f, occ) in frames.iter().enumerate() {
                for &i in occ {
                    dense[f * cells * cells + i] = 1.0;
                }
            }
            let x = Tensor::<4>::from_data(TensorData::new(dense, [frames.len(), 1, cells, cells]), &device);
            let a: Vec<f32> = model.encode_frames(x).into_data().try_to_vec().unwrap();
            let b: Vec<f32> = model.encode_sparse(&frames, cells).into_data().try_to_vec().unwrap();
            assert_eq!(a.len(), b.len());
            for (i, (x, y)) in a.iter().zip(&b).enumerate() {
                assert!((x - y).abs() <= 1e-5 * (1.0 + x.abs()), "cells {cells} feature {i}: dense {x} sparse {y}");
            }
        }
    }
}
