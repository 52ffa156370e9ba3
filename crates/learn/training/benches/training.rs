//! Training throughput of the CNN-LSTM (windows per second): forward, backward and an
//! Adam step at batch 32 on the CPU, two ways: Burn's autodiff on the stock
//! operations (`burn_autodiff`), and what `pia train` runs on the CPU (`cpu_kernels`:
//! the encoder on pia's kernels, Burn's autodiff for the LSTM, the head and the loss).
//! Batch assembly is `pia train`'s own figure (`training.json`), not measured here.

#![allow(clippy::unwrap_used, missing_docs)]

use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::{Device, Tensor, TensorData};
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use pia_model::{CnnLstmConfig, HORIZON, PAST, SCALARS};
use pia_training::{CpuEncoder, encoder_grads};

fn bench(c: &mut Criterion) {
    let device = Device::flex().autodiff();
    device.seed(1);
    let cfg = CnnLstmConfig::new();
    let cells = cfg.map_cells;
    let batch = 32;
    // About 5 % of the cells occupied, as in the simulated lab's local maps.
    let maps: Vec<f32> = (0..batch * PAST * cells * cells).map(|i| if (i * 7919) % 97 < 5 { 1.0 } else { 0.0 }).collect();
    let scal: Vec<f32> = (0..batch * PAST * SCALARS).map(|i| (i % 5) as f32 * 0.1).collect();
    let target: Vec<f32> = (0..batch * HORIZON * 2).map(|i| (i % 3) as f32 * 0.2).collect();
    let mut g = c.benchmark_group("training");
    g.sample_size(10);
    g.throughput(Throughput::Elements(batch as u64));

    let mut model = Some(cfg.init(&device));
    let mut optim = AdamConfig::new().init();
    g.bench_function("burn_autodiff_batch32", |b| {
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

    let mut model = Some(cfg.init(&device));
    let mut optim = AdamConfig::new().init();
    let mut enc = CpuEncoder::from_model(model.as_ref().unwrap(), cells).unwrap();
    g.bench_function("cpu_kernels_batch32", |b| {
        b.iter(|| {
            let m = model.take().unwrap();
            assert!(enc.load(&m));
            let k = enc.features();
            let feats = pia_model::step_features(&enc.forward(&maps).unwrap(), k, &scal, pia_model::SCALARS);
            let x = Tensor::<3>::from_data(TensorData::new(feats, [batch, PAST, k + SCALARS]), &device).require_grad();
            let t = Tensor::<3>::from_data(TensorData::new(target.clone(), [batch, HORIZON, 2]), &device);
            let loss = (m.forward_features(x.clone()) - t).powf_scalar(2.0).mean();
            let grads = encoder_grads(&m, &enc, &x, loss.backward(), &Device::flex()).unwrap();
            model = Some(optim.step(1e-3, m, grads));
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
