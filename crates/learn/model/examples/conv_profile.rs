//! Where a full window's inference time goes (20 frames, batch 1, one thread): each
//! layer on Burn's flex backend, then the predictor's CPU path (`CpuCnnLstm`): the
//! encoder, the LSTM with its head, the occupied-cell scan and the whole call.
//! Run: `cargo run --release -p pia-model --example conv_profile`.

#![allow(clippy::unwrap_used, missing_docs)]

use std::time::Instant;

use burn::nn::PaddingConfig2d;
use burn::nn::conv::Conv2dConfig;
use burn::tensor::{Device, Tensor};
use pia_model::{CnnLstmConfig, CnnLstmPredictor, CpuCnnLstm, Normalisation, PAST, Predictor, SCALARS, WindowBatch};

fn time<F: FnMut()>(name: &str, iters: usize, mut f: F) {
    f();
    let t = Instant::now();
    for _ in 0..iters {
        f();
    }
    println!("{name:<48} {:>8.3} ms", t.elapsed().as_secs_f64() * 1e3 / iters as f64);
}

fn main() {
    // The CPU path first: after Burn's layers its pool's threads keep spinning for a
    // while and share the two cores.
    cpu_path();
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

/// The predictor's CPU path, on a one-thread pool.
fn cpu_path() {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let device = Device::flex();
    let cfg = CnnLstmConfig::new();
    let cells = cfg.map_cells;
    let model = cfg.init(&device);
    let cpu = CpuCnnLstm::from_model(&model, cells).unwrap();
    let predictor = CnnLstmPredictor::new(model, cells, Normalisation::identity(), device);
    let maps: Vec<f32> = (0..PAST * cells * cells).map(|i| if i % 37 == 0 { 1.0 } else { 0.0 }).collect();
    let scalars: Vec<f32> = (0..PAST * SCALARS).map(|i| (i % 5) as f32 * 0.1).collect();
    let past = vec![0.5f32; PAST * 2];
    let window = WindowBatch {
        cells: None,
        batch: 1,
        map_cells: cells,
        maps: &maps,
        scalars: &scalars,
        width: pia_model::SCALARS,
        past_force: &past,
    };
    let frame: Vec<usize> = (0..cells * cells).filter(|i| i % 37 == 0).collect();
    let frames = vec![frame; PAST];
    let feats: Vec<f32> = (0..PAST * (cpu.features() + SCALARS)).map(|i| (i % 7) as f32 * 0.1).collect();
    pool.install(|| {
        time("encode, 1 frame", 2000, || {
            std::hint::black_box(cpu.encode(&frames[..1]));
        });
        time("encode, 20 frames", 200, || {
            std::hint::black_box(cpu.encode(&frames));
        });
        time("LSTM + head, 20 steps, batch 1", 2000, || {
            std::hint::black_box(cpu.forward_features(&feats, 1, PAST).unwrap());
        });
        time("CnnLstmPredictor::forward_features, batch 1", 2000, || {
            std::hint::black_box(predictor.forward_features(feats.clone(), 1).unwrap());
        });
        time("occupied cells of 20 grids", 2000, || {
            std::hint::black_box(pia_model::occupied_frames(&maps, cells));
        });
        time("CnnLstmPredictor::predict, batch 1", 200, || {
            std::hint::black_box(predictor.predict(&window).unwrap());
        });
    });
}
