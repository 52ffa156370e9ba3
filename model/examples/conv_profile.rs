//! Where a full window's inference time goes: each convolution layer and the LSTM,
//! timed separately on Burn's flex backend (20 frames, batch 1).
//! Run: `cargo run --release -p pia-model --example conv_profile`.

#![allow(clippy::unwrap_used, missing_docs)]

use std::time::Instant;

use burn::nn::PaddingConfig2d;
use burn::nn::conv::Conv2dConfig;
use burn::tensor::{Device, Tensor};
use pia_model::CnnLstmConfig;

fn time<F: FnMut()>(name: &str, iters: usize, mut f: F) {
    f();
    let t = Instant::now();
    for _ in 0..iters {
        f();
    }
    println!("{name:<44} {:>8.3} ms", t.elapsed().as_secs_f64() * 1e3 / iters as f64);
}

fn main() {
    let device = Device::flex();
    let layers = [(1usize, 8usize, 5usize, 100usize), (8, 16, 3, 50), (16, 32, 3, 25)];
    for (i, (cin, cout, k, side)) in layers.into_iter().enumerate() {
        let conv = Conv2dConfig::new([cin, cout], [k, k])
            .with_stride([2, 2])
            .with_padding(PaddingConfig2d::Explicit(k / 2, k / 2, k / 2, k / 2))
            .init(&device);
        let x = Tensor::<4>::ones([20, cin, side, side], &device);
        time(&format!("conv{} {cin}→{cout} {k}×{k} on 20×{side}×{side}", i + 1), 50, || {
            let _ = conv.forward(x.clone()).into_data();
        });
    }
    // conv1 as unfold + matmul (im2col by hand) for comparison.
    let w = Tensor::<2>::ones([8, 25], &device);
    let x = Tensor::<4>::ones([20, 1, 100, 100], &device);
    time("conv1 as unfold4d + matmul", 50, || {
        let cols =
            burn::tensor::module::unfold4d(x.clone(), [5, 5], burn::tensor::ops::UnfoldOptions::new([2, 2], [2, 2], [1, 1]));
        let [n, ck, _] = cols.dims();
        let y = w.clone().unsqueeze::<3>().expand([n, 8, ck]).matmul(cols);
        let _ = y.reshape([n, 8, 50, 50]).into_data();
    });
    let model = CnnLstmConfig::new().init(&device);
    let maps = Tensor::<4>::ones([20, 1, 100, 100], &device);
    time("encode_frames (3 convs + pooling), 20 frames", 50, || {
        let _ = model.encode_frames(maps.clone()).into_data();
    });
    let feats = Tensor::<3>::ones([1, 20, 40], &device);
    time("fused LSTM over 20 steps + head, batch 1", 200, || {
        let _ = model.forward_features(feats.clone()).into_data();
    });
}
