//! The training loop on a synthetic, learnable task: one step lowers the loss,
//! training beats persistence, same seed → same model, resume continues.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::needless_range_loop, missing_docs)]

use burn::config::Config as _;
use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::{Device, Tensor, TensorData};
use pia_model::{
    Artifact, CnnLstmConfig, HORIZON, Normalisation, PAST, Persistence, Predictor, ResidualBase, SCALARS, batch_tensors,
};
use pia_training::{BatchBuffers, Split, TrainConfig, WindowSource, evaluate, train};

use crate::common;

/// The optional inputs a robot has, beside the scalars.
mod inputs;
/// The map's ablations: without it, and pooled by region.
mod map;

const CELLS: usize = 12;

/// The backend's RNG is process-global: tests that draw weights take turns.
static RNG: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Windows where the human keeps pushing in a direction that rotates at a rate set
/// by one scalar, and an obstacle cell in the map adds a constant push: learnable,
/// and persistence is wrong.
struct Synthetic {
    n: usize,
}

/// [`Synthetic`] plus a push that starts only in the future, its sign given by the
/// obstacle cell alone: no linear model of the past can see it, the CNN can.
struct HiddenPush(Synthetic);

impl WindowSource for HiddenPush {
    fn map_cells(&self) -> usize {
        CELLS
    }
    fn indices(&self, split: Split) -> Vec<usize> {
        self.0.indices(split)
    }
    fn fill(&self, windows: &[usize], buf: &mut BatchBuffers) -> Result<(), pia_training::TrainError> {
        self.0.fill(windows, buf)?;
        for (i, &w) in windows.iter().enumerate() {
            let (_, _, cell) = Synthetic::params(w);
            let sign = if (cell / CELLS) < CELLS / 2 { 1.0 } else { -1.0 };
            for j in 0..HORIZON {
                buf.targets[(i * HORIZON + j) * 2 + 1] += sign * 0.4 * (j + 1) as f32;
            }
        }
        Ok(())
    }
}

impl Synthetic {
    fn params(w: usize) -> (f32, f32, usize) {
        let phase = (w as f32 * 0.37) % std::f32::consts::TAU;
        let rate = ((w * 7919) % 11) as f32 / 10.0 - 0.5; // rad per step
        let cell = (w * 31) % (CELLS * CELLS);
        (phase, rate, cell)
    }
}

impl WindowSource for Synthetic {
    fn map_cells(&self) -> usize {
        CELLS
    }
    fn indices(&self, split: Split) -> Vec<usize> {
        (0..self.n)
            .filter(|w| match split {
                Split::Train => w % 5 < 3,
                Split::Val => w % 5 == 3,
                Split::Test => w % 5 == 4,
            })
            .collect()
    }
    fn fill(&self, windows: &[usize], buf: &mut BatchBuffers) -> Result<(), pia_training::TrainError> {
        let b = windows.len();
        buf.batch = b;
        buf.maps = vec![0.0; b * PAST * CELLS * CELLS];
        buf.scalars = vec![0.0; b * PAST * SCALARS];
        buf.past_force = vec![0.0; b * PAST * 2];
        buf.targets = vec![0.0; b * HORIZON * 2];
        buf.future_velocity = vec![0.0; b * HORIZON * 2];
        for (i, &w) in windows.iter().enumerate() {
            let (phase, rate, cell) = Self::params(w);
            let push = if cell % 2 == 0 { 1.5 } else { -1.5 };
            for k in 0..PAST + HORIZON {
                let a = phase + rate * 0.1 * k as f32;
                let f = [5.0 * a.cos() + push * (k as f32 / 10.0), 5.0 * a.sin()];
                if k < PAST {
                    buf.past_force[(i * PAST + k) * 2] = f[0];
                    buf.past_force[(i * PAST + k) * 2 + 1] = f[1];
                    buf.scalars[(i * PAST + k) * SCALARS] = f[0] / 5.0;
                    buf.scalars[(i * PAST + k) * SCALARS + 1] = f[1] / 5.0;
                    buf.scalars[(i * PAST + k) * SCALARS + 2] = rate;
                    buf.maps[((i * PAST + k) * CELLS * CELLS) + cell] = 1.0;
                } else {
                    let j = k - PAST;
                    buf.targets[(i * HORIZON + j) * 2] = f[0];
                    buf.targets[(i * HORIZON + j) * 2 + 1] = f[1];
                }
            }
        }
        Ok(())
    }
}

fn norm() -> Normalisation {
    // The force's deviation (3 N) is the residual's scale; the rest unit.
    let mut n = Normalisation::identity();
    n.std[pia_window::HUMAN_FORCE].fill(3.0);
    n
}

fn cfg(epochs: usize) -> TrainConfig {
    // The synthetic windows say no volunteers: selected over windows (the tests that
    // select over volunteers give their sources volunteers, or check the refusal).
    TrainConfig::new(CnnLstmConfig::new().with_map_cells(CELLS).with_hidden(32))
        .with_select_by(pia_training::SelectBy::Windows)
        .with_epochs(epochs)
        .with_batch_size(16)
        .with_learning_rate(5e-3)
        .with_patience(50)
}

/// A fresh folder for one test, removed when the test ends (passed or failed).
fn tmp(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new().prefix(&format!("pia-train-{name}-")).tempdir().unwrap()
}

#[test]
fn one_step_lowers_the_loss_on_a_fixed_batch() {
    let _g = RNG.lock().unwrap_or_else(|e| e.into_inner());
    let src = Synthetic { n: 64 };
    let device = Device::flex().autodiff();
    device.seed(3);
    let mut model = CnnLstmConfig::new().with_map_cells(CELLS).init(&device);
    let mut optim = AdamConfig::new().init();
    let mut buf = BatchBuffers::default();
    src.fill(&(0..16).collect::<Vec<_>>(), &mut buf).unwrap();
    let view = buf.view(CELLS);
    let mut target = Vec::new();
    for i in 0..16 {
        let last = view.last_force(i);
        for k in 0..HORIZON {
            for d in 0..2 {
                target.push((buf.targets[(i * HORIZON + k) * 2 + d] - last[d]) / 3.0);
            }
        }
    }
    let loss_of = |m: &pia_model::CnnLstm| {
        let (maps, scalars) = batch_tensors(&view, &device);
        let t = Tensor::<3>::from_data(TensorData::new(target.clone(), [16, HORIZON, 2]), &device);
        (m.forward(maps, scalars) - t).powf_scalar(2.0).mean()
    };
    let before = f64::from(loss_of(&model).into_scalar::<f32>());
    for _ in 0..3 {
        let loss = loss_of(&model);
        let grads = GradientsParams::from_grads(loss.backward(), &model);
        model = optim.step(1e-2, model, grads);
    }
    let after = f64::from(loss_of(&model).into_scalar::<f32>());
    assert!(after < before, "loss {before} → {after}");
}

#[test]
fn training_learns_the_task_is_deterministic_and_resumes() {
    let _g = RNG.lock().unwrap_or_else(|e| e.into_inner());
    let src = Synthetic { n: 400 };
    let device = Device::flex();
    let out_tmp = tmp("a");
    let out = out_tmp.path().join("out").to_path_buf();
    let mut seen = Vec::new();
    let rep = train(&src, &norm(), 1, &cfg(6), &out, false, &device, &mut |r, _| seen.push(r.epoch)).unwrap();
    assert_eq!(seen, (0..=6).collect::<Vec<_>>());
    assert!(rep.best_val_mae_n.is_finite());
    for f in ["model.bpk", "model_config.json", "artifact.json", "linear.json", "train_config.json", "training.json"] {
        assert!(out.join(f).exists(), "{f}");
    }
    // It learnt: better than persistence on unseen windows.
    let a = Artifact::load(&out, 1, &device).unwrap();
    let linear = a.linear.clone().unwrap();
    let preds: Vec<&dyn Predictor> = vec![&a.predictor, &Persistence, &linear];
    let ev = evaluate(&src, Split::Test, &preds, 1.0, 64).unwrap();
    let mae = |n: &str| ev.predictors[n].mae_n[HORIZON - 1];
    assert!(mae("cnn_lstm") < 0.8 * mae("persistence"), "cnn {} vs persistence {}", mae("cnn_lstm"), mae("persistence"));
    // By default the network corrects the tuned ridge over the whole history; epoch 0
    // (the zero head: the ridge itself) is validated, so the saved model is never worse
    // on validation at 1 s than the ridge.
    assert_eq!(a.meta.residual, ResidualBase::Linear);
    assert_eq!(a.predictor.residual_base(), ResidualBase::Linear);
    assert_eq!(linear.features, pia_model::LinearFeatures::History);
    let choice = rep.ridge.as_ref().expect("the ridge's λ in training.json");
    assert_eq!(Some(choice.ridge), linear.ridge);
    assert!(choice.tried.len() == pia_training::RIDGE_GRID.len());
    let lin_val =
        evaluate(&src, Split::Val, &[&linear as &dyn Predictor], 1.0, 64).unwrap().predictors["linear"].mae_n[HORIZON - 1];
    assert_eq!(rep.epochs[0].epoch, 0);
    assert!(
        (rep.epochs[0].val_mae_1s_n - lin_val).abs() < 1e-3 * lin_val,
        "epoch 0 {} vs ridge {lin_val}",
        rep.epochs[0].val_mae_1s_n
    );
    assert!(rep.best_val_mae_1s_n <= rep.epochs[0].val_mae_1s_n);
    assert!(rep.steps > 0 && rep.epochs.iter().skip(1).all(|e| e.learning_rate > 0.0 && e.train_loss.is_some()));
    // A point model leaves with its covariance per step, fitted on the training and
    // validation windows: every prediction carries it, training.json says it, and its
    // 90 % region holds about 90 % of the unseen windows.
    let fixed = a.meta.covariance.expect("a point model's covariance in artifact.json");
    assert_eq!(rep.covariance, Some(fixed));
    assert!(a.meta.covariance_scale.is_none() && fixed.iter().all(|c| pia_model::positive_definite(*c)));
    let cal = &ev.calibration["cnn_lstm"];
    let cover = cal.coverage_90.iter().sum::<f64>() / HORIZON as f64;
    assert!((0.8..=0.98).contains(&cover), "coverage_90 {:?}", cal.coverage_90);
    let mut one = BatchBuffers::default();
    src.fill(&[5], &mut one).unwrap();
    assert_eq!(a.predictor.predict(&one.view(CELLS)).unwrap()[0].covariance, Some(fixed));
    let bare = a.predictor.clone().uncalibrated().predict(&one.view(CELLS)).unwrap();
    assert_eq!(bare[0].covariance, None);

    // Same seed and data → the same model.
    let out2_tmp = tmp("b");
    let out2 = out2_tmp.path().join("out").to_path_buf();
    train(&src, &norm(), 1, &cfg(6), &out2, false, &device, &mut |_, _| {}).unwrap();
    let b = Artifact::load(&out2, 1, &device).unwrap();
    let mut buf = BatchBuffers::default();
    src.fill(&[401 % 400, 7, 9], &mut buf).unwrap();
    assert_eq!(a.predictor.predict(&buf.view(CELLS)).unwrap(), b.predictor.predict(&buf.view(CELLS)).unwrap());

    // Interrupted after 3 epochs, resumed to 6: the same as an uninterrupted run.
    let out3_tmp = tmp("c");
    let out3 = out3_tmp.path().join("out").to_path_buf();
    train(&src, &norm(), 1, &cfg(3), &out3, false, &device, &mut |_, _| {}).unwrap();
    let mut resumed = Vec::new();
    let rep3 = train(&src, &norm(), 1, &cfg(6), &out3, true, &device, &mut |r, _| resumed.push(r.epoch)).unwrap();
    assert_eq!(resumed, vec![4, 5, 6]);
    assert_eq!(rep3.epochs.len(), 7);
    let c = Artifact::load(&out3, 1, &device).unwrap();
    let pc = c.predictor.predict(&buf.view(CELLS)).unwrap();
    let pa = a.predictor.predict(&buf.view(CELLS)).unwrap();
    for (x, y) in pc.iter().zip(&pa) {
        for k in 0..HORIZON {
            for d in 0..2 {
                assert!((x.force[k][d] - y.force[k][d]).abs() < 1e-3, "resumed {:?} vs straight {:?}", x.force[k], y.force[k]);
            }
        }
    }
    let _ = Module::num_params(a.predictor.model());
}

/// [`Synthetic`] with Gaussian noise on the future force whose deviation a scalar
/// input shows: 2 N in odd windows (flag 1), 0.3 N in even ones (flag 0).
struct Noisy(Synthetic);

impl Noisy {
    const SIGMA: [f32; 2] = [0.3, 2.0];

    fn normal(w: usize, j: usize) -> f32 {
        common::normal(w, j) as f32
    }
}

impl WindowSource for Noisy {
    fn map_cells(&self) -> usize {
        CELLS
    }
    fn indices(&self, split: Split) -> Vec<usize> {
        self.0.indices(split)
    }
    fn fill(&self, windows: &[usize], buf: &mut BatchBuffers) -> Result<(), pia_training::TrainError> {
        self.0.fill(windows, buf)?;
        for (i, &w) in windows.iter().enumerate() {
            for k in 0..PAST {
                buf.scalars[(i * PAST + k) * SCALARS + 3] = (w % 2) as f32;
            }
            for j in 0..HORIZON * 2 {
                buf.targets[i * HORIZON * 2 + j] += Self::SIGMA[w % 2] * Self::normal(w, j);
            }
        }
        Ok(())
    }
}

#[test]
fn an_uncertainty_head_learns_where_the_force_is_uncertain_and_covers_it() {
    let _g = RNG.lock().unwrap_or_else(|e| e.into_inner());
    let src = Noisy(Synthetic { n: 800 });
    let device = Device::flex();
    let dir = tmp("uncertain");
    let out = dir.path().join("out");
    let mut c = cfg(12);
    c.model = c.model.with_uncertainty(true);
    train(&src, &norm(), 1, &c, &out, false, &device, &mut |_, _| {}).unwrap();
    let a = Artifact::load(&out, 1, &device).unwrap();
    assert!(a.predictor.predicts_uncertainty());
    // The head's covariances are scaled after training (not replaced by a fixed one).
    let scale = a.meta.covariance_scale.expect("the head's scale in artifact.json");
    assert!(a.meta.covariance.is_none() && scale.iter().all(|s| s.is_finite() && *s > 0.0), "{scale:?}");
    // Its covariance tracks the noise the scalar announces: the noisy windows' predicted
    // spread at 1 s is several times the quiet ones' (the truth: 2 N against 0.3 N).
    let test = src.indices(Split::Test);
    let mut buf = BatchBuffers::default();
    src.fill(&test, &mut buf).unwrap();
    let preds = a.predictor.predict(&buf.view(CELLS)).unwrap();
    let mut spread = [Vec::new(), Vec::new()];
    for (w, p) in test.iter().zip(&preds) {
        let c = p.covariance.expect("a covariance per window")[HORIZON - 1];
        assert!(pia_model::positive_definite(c), "{c:?}");
        spread[w % 2].push(((c[0] + c[2]) / 2.0).sqrt());
    }
    let mean = |v: &[f32]| v.iter().sum::<f32>() / v.len() as f32;
    let (quiet, noisy) = (mean(&spread[0]), mean(&spread[1]));
    assert!(noisy > 2.5 * quiet, "predicted σ: noisy {noisy} N, quiet {quiet} N");
    // And its 90 % regions cover about 90 % of unseen windows (160 of them).
    let preds_ref: Vec<&dyn Predictor> = vec![&a.predictor];
    let ev = evaluate(&src, Split::Test, &preds_ref, 1.0, 64).unwrap();
    let cal = &ev.calibration["cnn_lstm"];
    let cov: f64 = cal.coverage_90.iter().sum::<f64>() / HORIZON as f64;
    assert!((0.8..=0.97).contains(&cov), "coverage_90 over the horizon {cov}: {:?}", cal.coverage_90);
}

#[test]
fn the_cpu_kernels_and_burns_autodiff_train_the_same_model() {
    // The same run with the encoder on pia's kernels (the default on the CPU) and on
    // Burn's autodiff end to end: the same loss curve, validation and predictions up
    // to float rounding, which Adam carries along but does not grow.
    let _g = RNG.lock().unwrap_or_else(|e| e.into_inner());
    let src = Synthetic { n: 400 };
    let device = Device::flex();
    let run = |cpu_kernels: bool, name: &str| {
        let dir = tmp(name);
        let out = dir.path().join("out");
        let rep = train(&src, &norm(), 1, &cfg(4).with_cpu_kernels(cpu_kernels), &out, false, &device, &mut |_, _| {}).unwrap();
        (rep, Artifact::load(&out, 1, &device).unwrap(), dir)
    };
    let (fast, a, _d1) = run(true, "kernels");
    let (stock, b, _d2) = run(false, "stock");
    assert_eq!(fast.epochs.len(), stock.epochs.len());
    for (x, y) in fast.epochs.iter().zip(&stock.epochs) {
        let rel = |p: f64, q: f64| (p - q).abs() / q.abs().max(1e-9);
        let (lx, ly) = (x.train_loss.unwrap_or(0.0), y.train_loss.unwrap_or(0.0));
        assert!(rel(lx, ly) < 1e-3, "epoch {}: loss {lx} vs {ly}", x.epoch);
        assert!(rel(x.val_mae_n, y.val_mae_n) < 1e-3, "epoch {}: val MAE {} vs {}", x.epoch, x.val_mae_n, y.val_mae_n);
    }
    assert_eq!(fast.best_epoch, stock.best_epoch);
    let mut buf = BatchBuffers::default();
    src.fill(&[3, 77, 201], &mut buf).unwrap();
    let (pa, pb) = (a.predictor.predict(&buf.view(CELLS)).unwrap(), b.predictor.predict(&buf.view(CELLS)).unwrap());
    for (x, y) in pa.iter().zip(&pb) {
        for k in 0..HORIZON {
            for d in 0..2 {
                assert!((x.force[k][d] - y.force[k][d]).abs() < 1e-2, "kernels {:?} vs Burn {:?}", x.force[k], y.force[k]);
            }
        }
    }
}

#[test]
fn over_the_linear_model_the_network_learns_what_the_linear_model_cannot_see() {
    let _g = RNG.lock().unwrap_or_else(|e| e.into_inner());
    let src = HiddenPush(Synthetic { n: 400 });
    let device = Device::flex();
    let out_tmp = tmp("h");
    let out = out_tmp.path().join("out").to_path_buf();
    // 20 epochs: on this task the loss stays flat for about 8 (the map's cue is found late).
    train(&src, &norm(), 1, &cfg(20), &out, false, &device, &mut |_, _| {}).unwrap();
    let a = Artifact::load(&out, 1, &device).unwrap();
    let linear = a.linear.clone().unwrap();
    let preds: Vec<&dyn Predictor> = vec![&a.predictor, &linear];
    let ev = evaluate(&src, Split::Test, &preds, 1.0, 64).unwrap();
    let mae = |n: &str| ev.predictors[n].mae_n[HORIZON - 1];
    assert!(mae("cnn_lstm") < 0.7 * mae("linear"), "cnn {} vs linear {}", mae("cnn_lstm"), mae("linear"));
}

#[test]
fn a_residual_over_persistence_is_the_network_alone_and_says_so() {
    let _g = RNG.lock().unwrap_or_else(|e| e.into_inner());
    let src = Synthetic { n: 200 };
    let device = Device::flex();
    let out_tmp = tmp("p");
    let out = out_tmp.path().join("out").to_path_buf();
    let c = cfg(3).with_residual_base(ResidualBase::Persistence);
    train(&src, &norm(), 1, &c, &out, false, &device, &mut |_, _| {}).unwrap();
    let a = Artifact::load(&out, 1, &device).unwrap();
    assert_eq!((a.meta.residual, a.predictor.residual_base()), (ResidualBase::Persistence, ResidualBase::Persistence));
    // Its predictions do not depend on the linear model saved beside it.
    let mut buf = BatchBuffers::default();
    src.fill(&[3, 8], &mut buf).unwrap();
    let alone = pia_model::CnnLstmPredictor::new(a.predictor.model().clone(), CELLS, norm(), device.clone())
        .with_fixed_covariance(a.meta.covariance.unwrap())
        .unwrap();
    assert_eq!(a.predictor.predict(&buf.view(CELLS)).unwrap(), alone.predict(&buf.view(CELLS)).unwrap());
    // Told it is over the linear model, with linear.json gone, the artifact is refused.
    let text = std::fs::read_to_string(out.join("artifact.json")).unwrap();
    std::fs::write(out.join("artifact.json"), text.replace("\"persistence\"", "\"linear\"")).unwrap();
    std::fs::remove_file(out.join("linear.json")).unwrap();
    let e = Artifact::load(&out, 1, &device).unwrap_err().to_string();
    assert!(e.contains("linear.json"), "{e}");
}

#[test]
fn no_validation_windows_is_a_clear_error() {
    struct OnlyTrain(Synthetic);
    impl WindowSource for OnlyTrain {
        fn map_cells(&self) -> usize {
            CELLS
        }
        fn indices(&self, split: Split) -> Vec<usize> {
            if split == Split::Train { self.0.indices(Split::Train) } else { Vec::new() }
        }
        fn fill(&self, w: &[usize], b: &mut BatchBuffers) -> Result<(), pia_training::TrainError> {
            self.0.fill(w, b)
        }
    }
    let e = train(
        &OnlyTrain(Synthetic { n: 50 }),
        &norm(),
        1,
        &cfg(1),
        &tmp("d").path().join("out"),
        false,
        &Device::flex(),
        &mut |_, _| {},
    )
    .unwrap_err();
    assert!(e.to_string().contains("validation"), "{e}");
}

#[test]
fn the_schedule_warms_up_linearly_then_decays_by_a_cosine_to_its_floor() {
    let c = cfg(1).with_learning_rate(1e-3).with_warmup_steps(10).with_final_lr_fraction(0.05);
    let s = pia_training::Schedule::new(&c, 1000);
    assert!((s.rate(0) - 1e-4).abs() < 1e-12 && (s.rate(9) - 1e-3).abs() < 1e-12);
    // Halfway through the decay, the mean of peak and floor; at the end, the floor.
    assert!((s.rate(10 + 495) - 1e-3 * (0.05 + 0.95 * 0.5)).abs() < 1e-9);
    assert!((s.rate(1000) - 5e-5).abs() < 1e-12 && s.rate(5000) == s.rate(1000));
    let rates: Vec<f64> = (10..1000).map(|k| s.rate(k)).collect();
    assert!(rates.windows(2).all(|w| w[1] <= w[0]), "the decay never rises");
    // The warm-up never takes more than a tenth of a short run; a fraction of 1 is a constant rate.
    assert!((pia_training::Schedule::new(&c, 20).rate(1) - 1e-3).abs() < 1e-12);
    let flat = pia_training::Schedule::new(&c.clone().with_warmup_steps(0).with_final_lr_fraction(1.0), 100);
    assert!((0..100).all(|k| (flat.rate(k) - 1e-3).abs() < 1e-15));
}

/// [`HiddenPush`]'s map-cued push on the training windows only: what the network
/// learns from the map is wrong on validation, where the ridge (blind to the map,
/// the push averaging out over its signs) is right.
struct PushOnlyInTraining(HiddenPush);

impl WindowSource for PushOnlyInTraining {
    fn map_cells(&self) -> usize {
        CELLS
    }
    fn indices(&self, split: Split) -> Vec<usize> {
        self.0.indices(split)
    }
    fn fill(&self, windows: &[usize], buf: &mut BatchBuffers) -> Result<(), pia_training::TrainError> {
        if windows.iter().all(|w| w % 5 < 3) { self.0.fill(windows, buf) } else { self.0.0.fill(windows, buf) }
    }
}

#[test]
fn keep_last_runs_the_whole_budget_and_saves_the_last_epoch() {
    let _g = RNG.lock().unwrap_or_else(|e| e.into_inner());
    let src = Synthetic { n: 200 };
    let device = Device::flex();
    let out_tmp = tmp("last");
    let out = out_tmp.path().join("out").to_path_buf();
    // Patience 1 would stop `Keep::Best` at the first epoch that is not better; `Last` ignores it.
    // Over persistence the start is the untrained network, which training beats.
    let c = cfg(4).with_patience(1).with_keep(pia_training::Keep::Last).with_residual_base(ResidualBase::Persistence);
    let mut seen = Vec::new();
    let rep = train(&src, &norm(), 1, &c, &out, false, &device, &mut |r, _| seen.push(r.epoch)).unwrap();
    assert_eq!(seen, vec![0, 1, 2, 3, 4]);
    assert!(!rep.early_stopped);
    assert!(rep.epochs[4].val_mae_1s_n < rep.epochs[0].val_mae_1s_n, "{:?}", rep.epochs);
    assert_eq!(rep.best_epoch, 4);
    assert_eq!(rep.best_val_mae_1s_n, rep.epochs[4].val_mae_1s_n);
    let a = Artifact::load(&out, 1, &device).unwrap();
    assert!(a.meta.model_id.ends_with("epoch4"), "{}", a.meta.model_id);
    let saved: TrainConfig = TrainConfig::load(out.join("train_config.json")).unwrap();
    assert_eq!(saved.keep, pia_training::Keep::Last);
}

#[test]
fn keep_last_falls_back_to_the_start_when_the_last_epoch_is_worse_on_validation() {
    let _g = RNG.lock().unwrap_or_else(|e| e.into_inner());
    let src = PushOnlyInTraining(HiddenPush(Synthetic { n: 400 }));
    let device = Device::flex();
    let out_tmp = tmp("fallback");
    let out = out_tmp.path().join("out").to_path_buf();
    let c = cfg(12).with_keep(pia_training::Keep::Last);
    let rep = train(&src, &norm(), 1, &c, &out, false, &device, &mut |_, _| {}).unwrap();
    assert_eq!(rep.epochs.len(), 13);
    let (start, last) = (rep.epochs[0].val_mae_1s_n, rep.epochs[12].val_mae_1s_n);
    assert!(last > start, "the push learnt in training should cost on validation: {start} → {last}");
    // An earlier epoch was no worse than the start and was kept for a while: the fallback
    // replaced it with the start when the last epoch came out worse.
    assert!(rep.epochs[1..12].iter().any(|e| e.best), "{:?}", rep.epochs);
    assert_eq!((rep.best_epoch, rep.best_val_mae_1s_n), (0, start));
    // Epoch 0 over the ridge is the ridge itself: the saved model predicts what it does.
    let a = Artifact::load(&out, 1, &device).unwrap();
    assert!(a.meta.model_id.ends_with("epoch0"), "{}", a.meta.model_id);
    let linear = a.linear.clone().unwrap();
    let mut buf = BatchBuffers::default();
    src.fill(&[3, 8, 13], &mut buf).unwrap();
    let (net, ridge) = (a.predictor.predict(&buf.view(CELLS)).unwrap(), linear.predict(&buf.view(CELLS)).unwrap());
    for (x, y) in net.iter().zip(&ridge) {
        for k in 0..HORIZON {
            for d in 0..2 {
                assert!((x.force[k][d] - y.force[k][d]).abs() < 1e-4, "kept {:?} vs ridge {:?}", x.force[k], y.force[k]);
            }
        }
    }
}

/// [`Synthetic`] whose windows come from runs of unequal length (run `w² mod 7`) of
/// three volunteers.
struct Volunteers(Synthetic);

impl WindowSource for Volunteers {
    fn map_cells(&self) -> usize {
        CELLS
    }
    fn indices(&self, split: Split) -> Vec<usize> {
        self.0.indices(split)
    }
    fn fill(&self, windows: &[usize], buf: &mut BatchBuffers) -> Result<(), pia_training::TrainError> {
        self.0.fill(windows, buf)
    }
    fn volunteer_run(&self, w: usize) -> Option<(&str, u32)> {
        let run = (w * w) % 7;
        Some((["a", "b", "c"][run % 3], run as u32))
    }
}

/// The figure over volunteers at 1 s, by hand: each run's mean, each volunteer's mean
/// of their runs, the geometric mean of the volunteers.
fn by_volunteers(src: &Volunteers, p: &dyn Predictor) -> f64 {
    let val = src.indices(Split::Val);
    let mut buf = BatchBuffers::default();
    src.fill(&val, &mut buf).unwrap();
    let preds = p.predict(&buf.view(CELLS)).unwrap();
    let mut runs: std::collections::BTreeMap<u32, (&str, f64, f64)> = Default::default();
    for (i, (&w, p)) in val.iter().zip(&preds).enumerate() {
        let (v, r) = src.volunteer_run(w).unwrap();
        let t = &buf.targets[(i * HORIZON + HORIZON - 1) * 2..];
        let e = f64::from(p.force[HORIZON - 1][0] - t[0]).hypot(f64::from(p.force[HORIZON - 1][1] - t[1]));
        let run = runs.entry(r).or_insert((v, 0.0, 0.0));
        run.1 += e;
        run.2 += 1.0;
    }
    let mut vols: std::collections::BTreeMap<&str, Vec<f64>> = Default::default();
    for (v, sum, n) in runs.values() {
        vols.entry(v).or_default().push(sum / n);
    }
    let ln: f64 = vols.values().map(|r| (r.iter().sum::<f64>() / r.len() as f64).ln()).sum();
    (ln / vols.len() as f64).exp()
}

#[test]
fn selecting_by_volunteers_keeps_the_epoch_and_the_ridge_the_figure_over_volunteers_ranks_first() {
    let _g = RNG.lock().unwrap_or_else(|e| e.into_inner());
    let src = Volunteers(Synthetic { n: 200 });
    let device = Device::flex();
    let out_tmp = tmp("volunteers");
    let out = out_tmp.path().join("out").to_path_buf();
    let c = cfg(4).with_select_by(pia_training::SelectBy::Volunteers);
    let rep = train(&src, &norm(), 1, &c, &out, false, &device, &mut |_, _| {}).unwrap();
    let figures: Vec<f64> = rep.epochs.iter().map(|e| e.val_volunteers_1s_n.unwrap()).collect();
    let argmin = (0..figures.len()).min_by(|&a, &b| figures[a].total_cmp(&figures[b])).unwrap();
    assert_eq!(rep.best_epoch, argmin, "{figures:?}");
    // The kept model's figure, recomputed from its predictions by hand, is the one reported.
    let a = Artifact::load(&out, 1, &device).unwrap();
    let kept = by_volunteers(&src, &a.predictor);
    assert!((kept - figures[argmin]).abs() < 1e-4 * kept, "{kept} vs {}", figures[argmin]);
    // The ridge's λ was chosen by the same figure: the chosen λ's is the lowest tried, and
    // it is what the saved ridge scores by hand.
    let ridge = rep.ridge.clone().unwrap();
    let chosen = ridge.tried.iter().find(|(l, _)| *l == ridge.ridge).unwrap().1.unwrap();
    assert!(ridge.tried.iter().filter_map(|t| t.1).all(|m| m >= chosen), "{ridge:?}");
    let by_hand = by_volunteers(&src, a.linear.as_ref().unwrap());
    assert!((by_hand - chosen).abs() < 1e-6 * by_hand, "{by_hand} vs {chosen}");
    // Windows of unequal runs: the figure over windows differs from it.
    assert!((rep.epochs[0].val_mae_1s_n - figures[0]).abs() > 1e-6, "{:?}", rep.epochs[0]);
    let saved: TrainConfig = TrainConfig::load(out.join("train_config.json")).unwrap();
    assert_eq!(saved.select_by, pia_training::SelectBy::Volunteers);
}

#[test]
fn selecting_by_volunteers_on_windows_without_volunteers_is_a_clear_error() {
    let _g = RNG.lock().unwrap_or_else(|e| e.into_inner());
    let out_tmp = tmp("no-volunteers");
    let c = cfg(1).with_select_by(pia_training::SelectBy::Volunteers);
    let e = train(&Synthetic { n: 100 }, &norm(), 1, &c, out_tmp.path(), false, &Device::flex(), &mut |_, _| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("volunteer"), "{e}");
}

/// [`HiddenPush`] on the training windows and, on validation, for three volunteers
/// with few windows; the fourth, with most of the validation windows, has no push.
/// What the network learns from the map helps three volunteers and costs one.
struct PushForMostVolunteers(HiddenPush);

impl PushForMostVolunteers {
    fn pushed(w: usize) -> bool {
        w % 5 < 3 || Self::volunteer(w) != "a"
    }
    fn volunteer(w: usize) -> &'static str {
        let k = (w / 5) % 20;
        if k < 3 { ["b", "c", "d"][k] } else { "a" }
    }
}

impl WindowSource for PushForMostVolunteers {
    fn map_cells(&self) -> usize {
        CELLS
    }
    fn indices(&self, split: Split) -> Vec<usize> {
        self.0.indices(split)
    }
    fn fill(&self, windows: &[usize], buf: &mut BatchBuffers) -> Result<(), pia_training::TrainError> {
        let (mut pushed, mut plain) = (BatchBuffers::default(), BatchBuffers::default());
        self.0.fill(windows, &mut pushed)?;
        self.0.0.fill(windows, &mut plain)?;
        *buf = pushed;
        for (i, &w) in windows.iter().enumerate() {
            if !Self::pushed(w) {
                let t = i * HORIZON * 2..(i + 1) * HORIZON * 2;
                buf.targets[t.clone()].copy_from_slice(&plain.targets[t]);
            }
        }
        Ok(())
    }
    fn volunteer_run(&self, w: usize) -> Option<(&str, u32)> {
        let v = Self::volunteer(w);
        Some((v, v.as_bytes()[0] as u32))
    }
}

#[test]
fn the_figure_over_windows_and_over_volunteers_keep_different_models_when_one_volunteer_holds_most_windows() {
    let _g = RNG.lock().unwrap_or_else(|e| e.into_inner());
    let src = PushForMostVolunteers(HiddenPush(Synthetic { n: 400 }));
    let device = Device::flex();
    let mut reports = Vec::new();
    for by in [pia_training::SelectBy::Windows, pia_training::SelectBy::Volunteers] {
        let out_tmp = tmp("by");
        let rep = train(&src, &norm(), 1, &cfg(20).with_select_by(by), out_tmp.path(), false, &device, &mut |_, _| {}).unwrap();
        reports.push(rep);
    }
    let (w, v) = (&reports[0], &reports[1]);
    let show: Vec<(usize, f64, Option<f64>)> =
        w.epochs.iter().map(|e| (e.epoch, e.val_mae_1s_n, e.val_volunteers_1s_n)).collect();
    // The same seed trains the same epochs; only the choice differs. Over windows, the
    // volunteer with most windows decides (a model that ignores the map); over
    // volunteers, the three the map helps do (a later one that learnt it).
    assert_eq!(w.epochs.len(), v.epochs.len());
    assert_ne!(w.best_epoch, v.best_epoch, "{show:?}");
    let (kw, kv) = (&w.epochs[w.best_epoch], &v.epochs[v.best_epoch]);
    assert!(kw.val_mae_1s_n < kv.val_mae_1s_n, "{show:?}");
    assert!(kv.val_volunteers_1s_n.unwrap() < 0.8 * kw.val_volunteers_1s_n.unwrap(), "{show:?}");
    for (rep, by) in [(w, pia_training::SelectBy::Windows), (v, pia_training::SelectBy::Volunteers)] {
        let f = |e: &pia_training::EpochReport| match by {
            pia_training::SelectBy::Windows => e.val_mae_1s_n,
            pia_training::SelectBy::Volunteers => e.val_volunteers_1s_n.unwrap(),
        };
        assert!(rep.epochs.iter().all(|e| f(e) >= f(&rep.epochs[rep.best_epoch])), "{by:?}: {show:?}");
    }
}
