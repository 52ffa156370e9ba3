//! The serving tick as `pia serve` runs it per robot and 10 Hz frame, without Zenoh:
//! one new frame pushed as its occupied cells (the scan rasterised), its scalars and
//! (for a model with them) its optional inputs normalised, then one prediction over the
//! robot's 20 cached frames. `plain`: a model of the twelve scalars; `inputs`: one with
//! the partner's position and the plan (`inputs = ["partner", "plan"]`, 17 values a
//! frame). 1 and 2 threads; the issue's goal is < 0.1 ms a tick.

#![allow(clippy::unwrap_used, missing_docs)]

use std::hint::black_box;

use burn::tensor::Device;
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use pia_inference::StreamingPredictor;
use pia_model::{CnnLstmConfig, CnnLstmPredictor, Normalisation, SCALARS};
use pia_window::InputNormalisation;

/// A scan's occupied cells in a 100 × 100 grid: a wall 1.5 m ahead and two pillars
/// (about the 180 cells a scenario-6 scan marks).
fn occupied(cells: usize) -> Vec<usize> {
    let mut v: Vec<usize> = (20..80).map(|iy| 80 * cells + iy).collect();
    for (cx, cy) in [(60usize, 30usize), (65, 70)] {
        for dx in 0..6 {
            for dy in 0..10 {
                v.push((cx + dx) * cells + cy + dy);
            }
        }
    }
    v
}

fn streaming(inputs: usize, device: &Device) -> StreamingPredictor {
    let mut cfg = CnnLstmConfig::new();
    cfg.scalar_features = SCALARS + inputs;
    let cells = cfg.map_cells;
    let p = CnnLstmPredictor::new(cfg.init(device), cells, Normalisation::identity(), device.clone());
    let sp = StreamingPredictor::new(p, cells);
    if inputs == 0 {
        return sp;
    }
    let norm = InputNormalisation { mean: vec![0.0; inputs], std: vec![1.0; inputs], frames: 1 };
    sp.with_inputs(Some(norm)).unwrap()
}

fn bench(c: &mut Criterion) {
    let device = Device::flex();
    device.seed(3);
    let mut g = c.benchmark_group("serving_tick");
    g.sample_size(30);
    g.throughput(Throughput::Elements(1));
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        for (name, inputs) in [("plain", 0usize), ("inputs", 5)] {
            let mut sp = streaming(inputs, &device);
            let cells = CnnLstmConfig::new().map_cells;
            let occ = occupied(cells);
            let extra: Vec<f32> = (0..inputs).map(|i| 0.3 * i as f32 - 0.5).collect();
            let scalars = |t: u64| {
                let mut s = [0.1f32; SCALARS];
                s[0] = (t % 13) as f32 * 0.2;
                s
            };
            let mut t = 0u64;
            // Fill the robot's window first: every measured tick predicts.
            for _ in 0..20 {
                t += 100_000_000;
                sp.push_occupied_with("r", t, &occ, scalars(t), &extra).unwrap();
            }
            g.bench_function(format!("{name}_{threads}t"), |b| {
                pool.install(|| {
                    b.iter(|| {
                        t += 100_000_000;
                        sp.push_occupied_with("r", t, &occ, scalars(t), &extra).unwrap();
                        let out = sp.predict(&["r"]).unwrap();
                        assert_eq!(out.len(), 1);
                        black_box(out)
                    })
                })
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
