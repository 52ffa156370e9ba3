//! Where the CPU inference path's time goes (one thread): the encoder over 20 frames
//! and the LSTM with its head, timed separately, and the predictor's whole call.
//! Run: `cargo run --release -p pia-model --example cpu_profile`.

#![allow(clippy::unwrap_used, missing_docs)]

use std::time::Instant;

use burn::tensor::Device;
use pia_model::{CnnLstmConfig, CnnLstmPredictor, CpuCnnLstm, Normalisation, PAST, Predictor, SCALARS, WindowBatch};

fn time<F: FnMut()>(name: &str, iters: usize, mut f: F) {
    f();
    let t = Instant::now();
    for _ in 0..iters {
        f();
    }
    println!("{name:<44} {:>9.1} µs", t.elapsed().as_secs_f64() * 1e6 / iters as f64);
}

fn main() {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let device = Device::flex();
    let cfg = CnnLstmConfig::new();
    let cells = cfg.map_cells;
    let model = cfg.init(&device);
    let cpu = CpuCnnLstm::from_model(&model, cells).unwrap();
    let predictor = CnnLstmPredictor::new(model, cells, Normalisation::identity(), device, false);
    let maps: Vec<f32> = (0..PAST * cells * cells).map(|i| if i % 37 == 0 { 1.0 } else { 0.0 }).collect();
    let scalars: Vec<f32> = (0..PAST * SCALARS).map(|i| (i % 5) as f32 * 0.1).collect();
    let past = vec![0.5f32; PAST * 2];
    let window = WindowBatch { batch: 1, map_cells: cells, maps: &maps, scalars: &scalars, past_force: &past };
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
