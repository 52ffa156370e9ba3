//! Measures the encoder's second convolution two ways on 20 frames — Burn's
//! `conv2d` (flex) and im2col + nalgebra's matrix product — and the whole
//! encoder, dense Burn against the inference path (sparse first convolution, gemm).
//!
//! `cargo run --release -p pia-model --example conv_gemm`

#![allow(clippy::unwrap_used, missing_docs)]

use std::time::Instant;

use pia_model::gemm_conv::conv_relu;

fn main() {
    use burn::tensor::{Device, Tensor, TensorData};
    let device = Device::flex();
    let n = 20;
    let (c_in, c_out, k, h) = (8usize, 16usize, 3usize, 50usize);
    let input: Vec<f32> = (0..n * c_in * h * h).map(|i| ((i * 7919) % 13) as f32 * 0.1 - 0.5).collect();
    let weight: Vec<f32> = (0..c_out * c_in * k * k).map(|i| ((i * 31) % 11) as f32 * 0.05 - 0.25).collect();
    let bias: Vec<f32> = (0..c_out).map(|i| i as f32 * 0.01).collect();
    let conv = burn::nn::conv::Conv2dConfig::new([c_in, c_out], [k, k])
        .with_stride([2, 2])
        .with_padding(burn::nn::PaddingConfig2d::Explicit(1, 1, 1, 1))
        .init(&device);
    let reps = 200;
    let x = Tensor::<4>::from_data(TensorData::new(input.clone(), [n, c_in, h, h]), &device);
    for _ in 0..5 {
        let _ = conv.forward(x.clone()).into_data();
    }
    let t = Instant::now();
    for _ in 0..reps {
        let _ = burn::tensor::activation::relu(conv.forward(x.clone())).into_data();
    }
    let burn_ms = t.elapsed().as_secs_f64() * 1e3 / reps as f64;
    let t = Instant::now();
    for _ in 0..reps {
        let _ = conv_relu(&input, n, c_in, h, h, &weight, &bias, c_out, k);
    }
    let gemm_ms = t.elapsed().as_secs_f64() * 1e3 / reps as f64;
    println!("conv2 on {n} frames: burn {burn_ms:.3} ms, im2col+nalgebra {gemm_ms:.3} ms");
    encoders();
}

/// The whole encoder: dense Burn vs the sparse + gemm path, on 1 and 20 frames.
fn encoders() {
    use burn::tensor::{Device, Tensor, TensorData};
    let device = Device::flex();
    let model = pia_model::CnnLstmConfig::new().init(&device);
    for n in [1usize, 20] {
        let dense: Vec<f32> = (0..n * 10_000).map(|i| if i % 37 == 0 { 1.0 } else { 0.0 }).collect();
        let occ = pia_model::occupied_frames(&dense, 100).unwrap();
        let reps = 100;
        let t = Instant::now();
        for _ in 0..reps {
            let x = Tensor::<4>::from_data(TensorData::new(dense.clone(), [n, 1, 100, 100]), &device);
            let _ = model.encode_frames(x).into_data();
        }
        let a = t.elapsed().as_secs_f64() * 1e3 / reps as f64;
        let t = Instant::now();
        for _ in 0..reps {
            let _ = model.encode_sparse(&occ, 100).into_data();
        }
        let b = t.elapsed().as_secs_f64() * 1e3 / reps as f64;
        println!("encoder, {n} frames: dense burn {a:.3} ms, sparse + gemm {b:.3} ms");
    }
}
