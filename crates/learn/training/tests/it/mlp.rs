//! The MLP baseline: it learns what the ridge cannot, is seeded, and refuses bad input.

use pia_model::{HORIZON, LinearFeatures, PAST, Predictor, SCALARS};
use pia_training::{BatchBuffers, MlpConfig, SelectBy, Split, WindowSource, fit_mlp, fit_ridge};

/// Windows whose future push along x is `3 |u| (k + 1) / 10` N at step k, `u` the last
/// frame's first scalar: a function of the past no linear model can fit (|u| is even).
struct Fold {
    n: usize,
    nan_at: Option<usize>,
}

impl Fold {
    fn u(w: usize) -> f32 {
        ((w * 7919) % 201) as f32 / 100.0 - 1.0
    }
}

impl WindowSource for Fold {
    fn map_cells(&self) -> usize {
        1
    }
    fn indices(&self, split: Split) -> Vec<usize> {
        (0..self.n)
            .filter(|w| {
                (w % 5 < 3 && split == Split::Train)
                    || (w % 5 == 3 && split == Split::Val)
                    || (w % 5 == 4 && split == Split::Test)
            })
            .collect()
    }
    fn fill(&self, windows: &[usize], buf: &mut BatchBuffers) -> Result<(), pia_training::TrainError> {
        let b = windows.len();
        buf.batch = b;
        buf.maps = vec![0.0; b * PAST];
        buf.cells.clear();
        buf.scalars = vec![0.0; b * PAST * SCALARS];
        buf.past_force = vec![0.0; b * PAST * 2];
        buf.targets = vec![0.0; b * HORIZON * 2];
        buf.future_velocity = vec![0.0; b * HORIZON * 2];
        for (i, &w) in windows.iter().enumerate() {
            let u = Self::u(w);
            for k in 0..PAST {
                buf.scalars[(i * PAST + k) * SCALARS] = if k == PAST - 1 { u } else { 0.3 * u };
                buf.past_force[(i * PAST + k) * 2 + 1] = 2.0 * (w % 3) as f32;
            }
            for k in 0..HORIZON {
                buf.targets[(i * HORIZON + k) * 2] = 3.0 * u.abs() * (k + 1) as f32 / 10.0;
                buf.targets[(i * HORIZON + k) * 2 + 1] = 2.0 * (w % 3) as f32;
            }
            if self.nan_at == Some(w) {
                buf.scalars[i * PAST * SCALARS + 3] = f32::NAN;
            }
        }
        Ok(())
    }
}

fn mae_at_1s(src: &Fold, p: &dyn Predictor) -> f64 {
    let test = src.indices(Split::Test);
    let mut buf = BatchBuffers::default();
    src.fill(&test, &mut buf).unwrap();
    let preds = p.predict(&buf.view(1)).unwrap();
    preds.iter().enumerate().map(|(i, p)| pia_training::step_error(p, &buf.targets, i, HORIZON - 1)).sum::<f64>()
        / test.len() as f64
}

#[test]
fn the_mlp_learns_a_push_no_ridge_can_fit_and_is_seeded() {
    let src = Fold { n: 1000, nan_at: None };
    let (train, val) = (src.indices(Split::Train), src.indices(Split::Val));
    let cfg = MlpConfig { hidden: 16, epochs: 60, patience: 60, learning_rate: 3e-3, ..MlpConfig::default() };
    let mlp = fit_mlp(&src, &train, &val, &cfg, SelectBy::Windows).unwrap();
    let ridge = fit_ridge(&src, &train, &val, LinearFeatures::History, &[1e-6], SelectBy::Windows).unwrap().model;
    let (m, r) = (mae_at_1s(&src, &mlp), mae_at_1s(&src, &ridge));
    // |u| about its mean is ±0.75 N at 1 s where the ridge can only fit its mean: the ridge
    // keeps about 0.75 N, the MLP a fraction of it.
    assert!(r > 0.5, "ridge {r}");
    assert!(m < 0.3 * r, "mlp {m} vs ridge {r}");
    assert!(mlp.kept_epoch > 0 && mlp.kept_epoch <= mlp.epochs, "{mlp:?}");
    assert_eq!(mlp.parameters(), 16 * (pia_training::MLP_INPUTS + 1) + HORIZON * 2 * 17);
    // The same seed and windows: the same weights; another seed: others.
    assert_eq!(fit_mlp(&src, &train, &val, &cfg, SelectBy::Windows).unwrap(), mlp);
    assert_ne!(fit_mlp(&src, &train, &val, &MlpConfig { seed: 8, ..cfg }, SelectBy::Windows).unwrap(), mlp);
}

#[test]
fn with_nothing_to_learn_it_keeps_persistence_and_bad_input_is_an_error() {
    // The future is the last force: epoch 0 (persistence) is already exact.
    struct Still;
    impl WindowSource for Still {
        fn map_cells(&self) -> usize {
            1
        }
        fn indices(&self, split: Split) -> Vec<usize> {
            (0..40).filter(|w| (w % 2 == 0) == (split == Split::Train)).collect()
        }
        fn fill(&self, windows: &[usize], buf: &mut BatchBuffers) -> Result<(), pia_training::TrainError> {
            Fold { n: 40, nan_at: None }.fill(windows, buf)?;
            buf.targets.iter_mut().enumerate().for_each(|(j, t)| *t = if j % 2 == 1 { *t } else { 0.0 });
            Ok(())
        }
    }
    let (train, val) = (Still.indices(Split::Train), Still.indices(Split::Val));
    let mlp =
        fit_mlp(&Still, &train, &val, &MlpConfig { hidden: 4, epochs: 3, ..MlpConfig::default() }, SelectBy::Windows).unwrap();
    assert_eq!(mlp.kept_epoch, 0, "{mlp:?}");
    // Persistence's error on the pushing windows is the push itself, 3 |u| at 1 s.
    let persistence = 3.0 * (0..40).filter(|w| w % 5 == 4).map(|w| f64::from(Fold::u(w).abs())).sum::<f64>() / 8.0;
    assert!((mae_at_1s(&Fold { n: 40, nan_at: None }, &mlp) - persistence).abs() < 1e-6);
    // A NaN input, no validation windows, volunteers the source does not know: errors, no panic.
    let nan = Fold { n: 100, nan_at: Some(10) };
    let e = fit_mlp(&nan, &nan.indices(Split::Train), &nan.indices(Split::Val), &MlpConfig::default(), SelectBy::Windows);
    assert!(e.unwrap_err().to_string().contains("not finite"));
    assert!(fit_mlp(&Still, &train, &[], &MlpConfig::default(), SelectBy::Windows).is_err());
    assert!(fit_mlp(&Still, &train, &val, &MlpConfig::default(), SelectBy::Volunteers).is_err());
}
