//! The training's CPU kernels ([`CpuEncoder`]: the encoder's forward and backward by
//! hand, Burn's autodiff for the rest) give every parameter the gradient that Burn's
//! autodiff gives on the stock operations, on every instruction set this machine
//! runs, for widths that are and are not multiples of the SIMD width, and training
//! with them follows the same curve.

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use burn::module::{Module, ModuleVisitor, Param, ParamId};
use burn::optim::GradientsParams;
use burn::tensor::{Device, Tensor, TensorData};
use pia_model::kernels::Isa;
use pia_model::{CnnLstm, CnnLstmConfig, PAST, SCALARS};
use pia_training::{CpuEncoder, encoder_grads};

/// The backend's RNG is process-global: tests that draw weights take turns.
static RNG: std::sync::Mutex<()> = std::sync::Mutex::new(());

struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f32 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// Grids of `frames × cells²`: random binary ones, an empty one, a full one, and
/// one with values other than 0 and 1 (the kernels take any grid).
fn maps(frames: usize, cells: usize, rng: &mut Lcg) -> Vec<f32> {
    let plane = cells * cells;
    let mut m = vec![0.0f32; frames * plane];
    for (f, grid) in m.chunks_mut(plane).enumerate() {
        for v in grid.iter_mut() {
            let u = rng.next();
            *v = match f {
                0 => 0.0,
                1 => 1.0,
                2 if u < 0.2 => 0.5 + 2.0 * rng.next(),
                _ if u < 0.12 => 1.0,
                _ => 0.0,
            };
        }
    }
    m
}

/// Every float parameter of a module: its id and rank.
#[derive(Default)]
struct Ids(Vec<(ParamId, usize)>);

impl ModuleVisitor for Ids {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        self.0.push((param.id, D));
    }
}

fn grad_of(p: &GradientsParams, id: ParamId, rank: usize) -> Option<Vec<f32>> {
    let t = match rank {
        1 => p.get::<1>(id).map(|t| t.into_data()),
        2 => p.get::<2>(id).map(|t| t.into_data()),
        4 => p.get::<4>(id).map(|t| t.into_data()),
        _ => None,
    }?;
    t.try_to_vec::<f32>().ok()
}

fn loss(pred: Tensor<3>, target: &[f32], ad: &Device) -> Tensor<1> {
    let dims = pred.dims();
    (pred - Tensor::<3>::from_data(TensorData::new(target.to_vec(), dims), ad)).powf_scalar(2.0).mean()
}

/// The stock gradients, then ours on each instruction set: every value of every
/// parameter's gradient within 1e-4 of that parameter's largest.
fn check(cfg: CnnLstmConfig, batch: usize, seed: u64) {
    let _g = RNG.lock().unwrap_or_else(|e| e.into_inner());
    let ad = Device::flex().autodiff();
    ad.seed(seed);
    let model: CnnLstm = cfg.init(&ad);
    let cells = cfg.map_cells;
    let mut rng = Lcg(seed);
    let frames = batch * PAST;
    let m = maps(frames, cells, &mut rng);
    let scalars: Vec<f32> = (0..frames * SCALARS).map(|_| rng.next() * 2.0 - 1.0).collect();
    let target: Vec<f32> = (0..batch * cfg.horizon * cfg.outputs_per_step()).map(|_| rng.next() * 4.0 - 2.0).collect();

    let mt = Tensor::<4>::from_data(TensorData::new(m.clone(), [batch, PAST, cells, cells]), &ad);
    let st = Tensor::<3>::from_data(TensorData::new(scalars.clone(), [batch, PAST, SCALARS]), &ad);
    let stock_loss = loss(model.forward(mt, st), &target, &ad);
    let stock_value = stock_loss.clone().into_scalar::<f32>();
    let stock = GradientsParams::from_grads(stock_loss.backward(), &model);
    let mut ids = Ids::default();
    model.visit(&mut ids);
    assert_eq!(stock.len(), ids.0.len(), "Burn gives every parameter a gradient");

    for isa in Isa::available() {
        let mut enc = CpuEncoder::from_model(&model, cells).expect("the kernels take this encoder").with_isa(isa);
        let c = enc.features();
        let x = pia_model::step_features(&enc.forward(&m).unwrap(), c, &scalars, pia_model::SCALARS);
        let x = Tensor::<3>::from_data(TensorData::new(x, [batch, PAST, c + SCALARS]), &ad).require_grad();
        let ours_loss = loss(model.forward_features(x.clone()), &target, &ad);
        let value = ours_loss.clone().into_scalar::<f32>();
        assert!((value - stock_value).abs() <= 1e-5 * (1.0 + stock_value.abs()), "{isa:?}: loss {value} vs {stock_value}");
        let ours = encoder_grads(&model, &enc, &x, ours_loss.backward(), &Device::flex()).unwrap();
        assert_eq!(ours.len(), ids.0.len(), "{isa:?}: a gradient for every parameter");
        for &(id, rank) in &ids.0 {
            let want = grad_of(&stock, id, rank).expect("stock gradient");
            let got = grad_of(&ours, id, rank).expect("our gradient");
            assert_eq!(want.len(), got.len());
            let scale = want.iter().fold(0.0f32, |m, v| m.max(v.abs()));
            for (i, (w, g)) in want.iter().zip(&got).enumerate() {
                assert!(
                    (w - g).abs() <= 1e-4 * scale + 1e-9,
                    "{isa:?} {cfg:?}: parameter {id} (rank {rank}) [{i}]: Burn {w}, ours {g}"
                );
            }
        }
        // The convolutions' gradients are not trivially zero (the test sees them).
        for conv in model.convolutions() {
            let g = grad_of(&ours, conv.weight.id, 4).unwrap();
            assert!(g.iter().any(|v| v.abs() > 1e-7), "{isa:?}: conv weight gradient all zero");
        }
    }
}

#[test]
fn the_default_network_has_burns_gradients() {
    check(CnnLstmConfig::new(), 2, 1);
}

#[test]
fn widths_that_are_not_multiples_of_the_simd_width_have_burns_gradients() {
    // Odd channel counts everywhere (first layer stored unpadded: 3 and 6 channels),
    // a hidden size of 30 and a velocity head.
    check(CnnLstmConfig::new().with_map_cells(17).with_channels([3, 5, 9]).with_kernels([5, 5, 3]), 3, 2);
    check(CnnLstmConfig::new().with_map_cells(20).with_channels([6, 12, 20]).with_hidden(30).with_predict_velocity(true), 2, 3);
}

#[test]
fn other_kernels_and_wide_layers_have_burns_gradients() {
    check(CnnLstmConfig::new().with_map_cells(21).with_kernels([3, 5, 3]), 2, 4);
    // 64 channels: eight AVX2 vectors per output position.
    check(CnnLstmConfig::new().with_map_cells(20).with_channels([16, 32, 64]).with_kernels([3, 3, 3]), 2, 5);
}

#[test]
fn a_map_pooled_by_region_has_burns_gradients() {
    // 100 cells: a 13 × 13 output in bands of 4, 4 and 5; 17 cells: 3 × 3 in bands of 1, 1, 1.
    check(CnnLstmConfig::new().with_map_pool(3), 2, 6);
    check(CnnLstmConfig::new().with_map_cells(17).with_channels([3, 5, 9]).with_map_pool(3), 2, 7);
    check(CnnLstmConfig::new().with_map_cells(20).with_map_pool(2), 3, 8);
}

#[test]
fn bad_inputs_are_errors_not_panics() {
    let _g = RNG.lock().unwrap_or_else(|e| e.into_inner());
    let ad = Device::flex().autodiff();
    let model = CnnLstmConfig::new().with_map_cells(12).init(&ad);
    let mut enc = CpuEncoder::from_model(&model, 12).unwrap();
    let e = enc.forward(&[0.0; 100]).unwrap_err();
    assert!(e.to_string().contains("not whole 12² grids"), "{e}");
    let mut grid = vec![0.0f32; 144];
    grid[7] = f32::NAN;
    let e = enc.forward(&grid).unwrap_err();
    assert!(e.to_string().contains("map value 7 is not finite"), "{e}");
    enc.forward(&[0.0; 288]).unwrap();
    let e = enc.backward(&[0.0; 5]).unwrap_err();
    assert!(e.to_string().contains("5 feature gradients for 2 frames of 32"), "{e}");
    // No grid: nothing for the kernels to compute.
    assert!(CpuEncoder::from_model(&model, 0).is_none());
}

#[test]
fn binary_grids_given_as_their_cells_encode_and_backpropagate_as_the_dense_grids() {
    let _g = RNG.lock().unwrap_or_else(|e| e.into_inner());
    let ad = Device::flex().autodiff();
    ad.seed(5);
    let cells = 16;
    let model = CnnLstmConfig::new().with_map_cells(cells).init(&ad);
    let mut rng = Lcg(5);
    // Binary grids only (cells carry no values): the grey frame 2 of `maps` set to 0.
    let frames = 2 * PAST;
    let mut m = maps(frames, cells, &mut rng);
    m.iter_mut().for_each(|v| *v = if *v == 1.0 { 1.0 } else { 0.0 });
    let plane = cells * cells;
    let lists: Vec<Vec<usize>> = m.chunks(plane).map(|g| (0..plane).filter(|&i| g[i] == 1.0).collect()).collect();
    assert!(lists.iter().any(|l| l.len() == plane) && lists.iter().any(Vec::is_empty));
    let mut dense = CpuEncoder::from_model(&model, cells).unwrap();
    let mut sparse = CpuEncoder::from_model(&model, cells).unwrap();
    let a = dense.forward(&m).unwrap();
    let b = sparse.forward_cells(&lists).unwrap();
    assert_eq!(a, b, "the same features, bit for bit");
    let grad: Vec<f32> = (0..a.len()).map(|_| rng.next() - 0.5).collect();
    let (ga, gb) = (dense.backward(&grad).unwrap(), sparse.backward(&grad).unwrap());
    assert!(ga == gb, "the same weight gradients");
    // A cell outside the grid is refused by name, not indexed.
    let e = sparse.forward_cells(&[vec![plane]]).unwrap_err();
    assert!(e.to_string().contains(&format!("occupied cell {plane} is outside")), "{e}");
}
