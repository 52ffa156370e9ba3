//! Training throughput of the CNN-LSTM (windows per second) on Burn's `flex`
//! CPU backend with autodiff: forward, backward and an Adam step at batch 32.

#![allow(clippy::unwrap_used, missing_docs)]

use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::{Device, Tensor, TensorData};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use pia_model::{CnnLstmConfig, HORIZON, PAST, SCALARS};

fn bench(c: &mut Criterion) {
    let device = Device::flex().autodiff();
    device.seed(1);
    let cfg = CnnLstmConfig::new();
    let cells = cfg.map_cells;
    let batch = 32;
    let maps: Vec<f32> = (0..batch * PAST * cells * cells).map(|i| if i % 37 == 0 { 1.0 } else { 0.0 }).collect();
    let scal: Vec<f32> = (0..batch * PAST * SCALARS).map(|i| (i % 5) as f32 * 0.1).collect();
    let target: Vec<f32> = (0..batch * HORIZON * 2).map(|i| (i % 3) as f32 * 0.2).collect();
    let mut model = Some(cfg.init(&device));
    let mut optim = AdamConfig::new().init();
    let mut g = c.benchmark_group("training");
    g.sample_size(10);
    g.throughput(Throughput::Elements(batch as u64));
    g.bench_function("adam_step_batch32", |b| {
        b.iter(|| {
            let m = model.take().unwrap();
            let x = Tensor::<4>::from_data(TensorData::new(maps.clone(), [batch, PAST, cells, cells]), &device);
            let s = Tensor::<3>::from_data(TensorData::new(scal.clone(), [batch, PAST, SCALARS]), &device);
            let t = Tensor::<3>::from_data(TensorData::new(target.clone(), [batch, HORIZON, 2]), &device);
            let loss = (m.forward(x, s) - t).powf_scalar(2.0).mean();
            let grads = GradientsParams::from_grads(loss.backward(), &m);
            model = Some(optim.step(1e-3, m, grads));
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
