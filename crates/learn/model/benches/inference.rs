//! Inference latency of the CNN-LSTM on the CPU, 1 and 2 threads: a full window at
//! batch 1 and 32, a serving tick (one new frame's convolutions plus the LSTM over 20
//! cached feature vectors) and the LSTM with its head alone; `predictor_*` is the
//! path `CnnLstmPredictor` takes (`CpuCnnLstm`), `full_window` and
//! `serving_tick_one_new_frame` Burn's own `flex` forward, for comparison;
//! `adaptive_scale_tick` a robot's online calibration per tick.

#![allow(clippy::unwrap_used, missing_docs)]

use std::hint::black_box;

use burn::tensor::{Device, Tensor, TensorData};
use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use pia_model::{
    ADAPTATION_RATE, AdaptiveScale, CnnLstmConfig, CnnLstmPredictor, HORIZON, Normalisation, PAST, Prediction, Predictor,
    SCALARS, WindowBatch,
};

fn bench(c: &mut Criterion) {
    let device = Device::flex();
    let cfg = CnnLstmConfig::new();
    let model = cfg.init(&device);
    let cells = cfg.map_cells;
    let norm = Normalisation::identity();
    let predictor = CnnLstmPredictor::new(model.clone(), cells, norm.clone(), device.clone());
    let uncertain = CnnLstmPredictor::new(cfg.clone().with_uncertainty(true).init(&device), cells, norm, device.clone());
    let mut g = c.benchmark_group("cnn_lstm");
    // Each measurement loop runs on a thread of its pool (`pool.install` around
    // `b.iter`): a hand-off to the pool per call would add a thread wake-up (tens of
    // µs on this machine) to every sample, which PyTorch's reference does not pay.
    g.sample_size(20);
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        for batch in [1usize, 32] {
            let maps: Vec<f32> = (0..batch * PAST * cells * cells).map(|i| if i % 37 == 0 { 1.0 } else { 0.0 }).collect();
            let scal: Vec<f32> = (0..batch * PAST * SCALARS).map(|i| (i % 5) as f32 * 0.1).collect();
            g.throughput(Throughput::Elements(batch as u64));
            g.bench_with_input(BenchmarkId::new(format!("full_window_{threads}t"), batch), &batch, |b, &batch| {
                pool.install(|| {
                    b.iter(|| {
                        let m = Tensor::<4>::from_data(TensorData::new(maps.clone(), [batch, PAST, cells, cells]), &device);
                        let s = Tensor::<3>::from_data(TensorData::new(scal.clone(), [batch, PAST, SCALARS]), &device);
                        black_box(model.forward(m, s).into_data())
                    })
                })
            });
        }
        // The predictor's path (binary grids on the CPU: `CpuCnnLstm`).
        for batch in [1usize, 32] {
            let maps: Vec<f32> = (0..batch * PAST * cells * cells).map(|i| if i % 37 == 0 { 1.0 } else { 0.0 }).collect();
            let scal: Vec<f32> = (0..batch * PAST * SCALARS).map(|i| (i % 5) as f32 * 0.1).collect();
            let past: Vec<f32> = vec![0.5; batch * PAST * 2];
            g.throughput(Throughput::Elements(batch as u64));
            g.bench_with_input(BenchmarkId::new(format!("predictor_full_window_{threads}t"), batch), &batch, |b, &batch| {
                let w = WindowBatch {
                    cells: None,
                    batch,
                    map_cells: cells,
                    maps: &maps,
                    scalars: &scal,
                    width: pia_model::SCALARS,
                    past_force: &past,
                };
                pool.install(|| b.iter(|| black_box(predictor.predict(&w).unwrap())))
            });
        }
        let frame: Vec<f32> = (0..cells * cells).map(|i| if i % 37 == 0 { 1.0 } else { 0.0 }).collect();
        let feats: Vec<f32> = (0..PAST * (cfg.channels[2] + SCALARS)).map(|i| (i % 7) as f32 * 0.1).collect();
        g.throughput(Throughput::Elements(1));
        g.bench_function(format!("predictor_serving_tick_{threads}t"), |b| {
            pool.install(|| {
                b.iter(|| {
                    let enc = predictor.encode_grid(&frame, cells).unwrap();
                    black_box((enc, predictor.forward_features(feats.clone(), 1).unwrap()))
                })
            })
        });
        g.bench_function(format!("predictor_lstm_head_{threads}t"), |b| {
            pool.install(|| b.iter(|| black_box(predictor.forward_features(feats.clone(), 1).unwrap())))
        });
        // The same tick with the uncertainty head (5 outputs per step, not 2) and its
        // decoding into a covariance per step: what `pia train --uncertainty` serves.
        g.bench_function(format!("predictor_serving_tick_uncertainty_{threads}t"), |b| {
            let past: Vec<f32> = vec![0.5; PAST * 2];
            let scal: Vec<f32> = vec![0.1; PAST * SCALARS];
            let maps: Vec<f32> = Vec::new();
            let w = WindowBatch {
                cells: None,
                batch: 1,
                map_cells: cells,
                maps: &maps,
                scalars: &scal,
                width: pia_model::SCALARS,
                past_force: &past,
            };
            pool.install(|| {
                b.iter(|| {
                    let enc = uncertain.encode_grid(&frame, cells).unwrap();
                    let (out, k) = uncertain.forward_features(feats.clone(), 1).unwrap();
                    black_box((enc, uncertain.decode(out, &w, k).unwrap()))
                })
            })
        });
        // A serving tick: one new frame's features, then the LSTM over the cached 20.
        g.bench_function(format!("serving_tick_one_new_frame_{threads}t"), |b| {
            pool.install(|| {
                b.iter(|| {
                    let m = Tensor::<4>::from_data(TensorData::new(frame.clone(), [1, 1, cells, cells]), &device);
                    let enc = model.encode_frames(m).into_data();
                    let f = Tensor::<3>::from_data(TensorData::new(feats.clone(), [1, PAST, cfg.channels[2] + SCALARS]), &device);
                    black_box((enc, model.forward_features(f).into_data()))
                })
            })
        });
    }
    // A robot's online calibration per tick: the new frame's force resolves up to ten
    // waiting predictions' steps, and the new prediction's covariance is scaled.
    g.throughput(Throughput::Elements(1));
    g.bench_function("adaptive_scale_tick", |b| {
        let mut a = AdaptiveScale::new(ADAPTATION_RATE, 100, 0.9);
        let p = Prediction { force: [[1.0, -1.0]; HORIZON], velocity: None, covariance: Some([[2.0, 0.3, 1.0]; HORIZON]) };
        let mut t = 0u64;
        b.iter(|| {
            t += 100;
            a.observed(t, [((t / 100) % 7) as f32 - 3.0, 0.5]);
            let mut q = p.clone();
            a.predicted(t, &mut q, None);
            black_box(q)
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
