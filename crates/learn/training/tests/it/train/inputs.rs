//! The optional inputs (`pia_window::InputGroup`) on the synthetic task: a push that
//! starts only in the future, its sign in one optional input and nowhere else. The ridge,
//! the MLP and the network read the inputs beside the scalars and learn the push; each
//! refuses windows of another width; the saved model says what it reads.

use burn::tensor::Device;
use pia_model::{Artifact, HORIZON, LinearFeatures, PAST, Predictor, SCALARS};
use pia_training::{BatchBuffers, MlpConfig, SelectBy, Split, WindowSource, evaluate, fit_mlp, fit_ridge, train};
use pia_window::InputGroup;

use super::{CELLS, RNG, Synthetic, cfg, norm, tmp};

/// [`Synthetic`] with the partner's two inputs after its scalars; the future push's sign
/// is the first of them when `shown`, and the window's frames carry no trace of it.
struct Cued {
    base: Synthetic,
    shown: bool,
}

fn sign(w: usize) -> f32 {
    if (w * 2654435761) % 7 < 3 { 1.0 } else { -1.0 }
}

impl WindowSource for Cued {
    fn map_cells(&self) -> usize {
        CELLS
    }
    fn frame_width(&self) -> usize {
        if self.shown { SCALARS + 2 } else { SCALARS }
    }
    fn inputs(&self) -> Vec<InputGroup> {
        if self.shown { vec![InputGroup::Partner] } else { Vec::new() }
    }
    fn input_normalisation(&self) -> Option<pia_window::InputNormalisation> {
        self.shown.then(|| pia_window::InputNormalisation { mean: vec![0.0; 2], std: vec![1.0; 2], frames: 240 })
    }
    fn indices(&self, split: Split) -> Vec<usize> {
        self.base.indices(split)
    }
    fn fill(&self, windows: &[usize], buf: &mut BatchBuffers) -> Result<(), pia_training::TrainError> {
        self.base.fill(windows, buf)?;
        for (i, &w) in windows.iter().enumerate() {
            for j in 0..HORIZON {
                buf.targets[(i * HORIZON + j) * 2 + 1] += sign(w) * 0.4 * (j + 1) as f32;
            }
        }
        if self.shown {
            let width = SCALARS + 2;
            let mut wide = vec![0.0; windows.len() * PAST * width];
            for (i, &w) in windows.iter().enumerate() {
                for k in 0..PAST {
                    let (from, to) = ((i * PAST + k) * SCALARS, (i * PAST + k) * width);
                    wide[to..to + SCALARS].copy_from_slice(&buf.scalars[from..from + SCALARS]);
                    wide[to + SCALARS] = sign(w);
                }
            }
            (buf.scalars, buf.width) = (wide, width);
        }
        Ok(())
    }
}

fn cued(shown: bool) -> Cued {
    Cued { base: Synthetic { n: 400 }, shown }
}

#[test]
fn the_ridge_and_the_mlp_learn_what_only_an_input_shows_and_refuse_other_widths() {
    let (shown, hidden) = (cued(true), cued(false));
    let (train_idx, val_idx, test_idx) = (shown.indices(Split::Train), shown.indices(Split::Val), shown.indices(Split::Test));
    let ridge =
        |src: &Cued| fit_ridge(src, &train_idx, &val_idx, LinearFeatures::History, &[1e-4], SelectBy::Windows).unwrap().model;
    let (with, without) = (ridge(&shown), ridge(&hidden));
    assert_eq!((with.width, without.width), (SCALARS + 2, SCALARS));
    assert_eq!(with.weights.len(), LinearFeatures::History.count_for(SCALARS + 2) * HORIZON * 2);
    let mlp_cfg = MlpConfig { epochs: 15, ..MlpConfig::default() };
    let (mlp_with, mlp_without) = (
        fit_mlp(&shown, &train_idx, &val_idx, &mlp_cfg, SelectBy::Windows).unwrap(),
        fit_mlp(&hidden, &train_idx, &val_idx, &mlp_cfg, SelectBy::Windows).unwrap(),
    );
    let mae = |src: &Cued, p: &dyn Predictor| {
        let ev = evaluate(src, Split::Test, &[p], 1.0, 64).unwrap();
        ev.predictors[p.name()].mae_n[HORIZON - 1]
    };
    // The push at 1 s is ±4 N: a forecaster without its sign is off by about that.
    assert!(mae(&shown, &with) < 0.5 * mae(&hidden, &without), "{} vs {}", mae(&shown, &with), mae(&hidden, &without));
    assert!(
        mae(&shown, &mlp_with) < 0.6 * mae(&hidden, &mlp_without),
        "{} vs {}",
        mae(&shown, &mlp_with),
        mae(&hidden, &mlp_without)
    );
    // Windows of another width are refused, never read past their end or short.
    let mut buf = BatchBuffers::default();
    hidden.fill(&test_idx[..4], &mut buf).unwrap();
    assert!(with.predict(&buf.view(CELLS)).is_err() && mlp_with.predict(&buf.view(CELLS)).is_err());
    shown.fill(&test_idx[..4], &mut buf).unwrap();
    assert!(without.predict(&buf.view(CELLS)).is_err() && mlp_without.predict(&buf.view(CELLS)).is_err());
}

#[test]
fn the_network_reads_its_inputs_and_its_artifact_says_which() {
    let _g = RNG.lock().unwrap_or_else(|e| e.into_inner());
    let src = cued(true);
    let device = Device::flex();
    let out_tmp = tmp("inputs");
    let out = out_tmp.path().join("out").to_path_buf();
    // The config says the contract's twelve: training sizes the network by the windows.
    train(&src, &norm(), 1, &cfg(12), &out, false, &device, &mut |_, _| {}).unwrap();
    let a = Artifact::load(&out, 1, &device).unwrap();
    assert_eq!((a.meta.inputs.clone(), a.config.scalar_features), (vec![InputGroup::Partner], SCALARS + 2));
    assert_eq!(a.predictor.model().scalar_inputs(), SCALARS + 2);
    let linear = a.linear.clone().unwrap();
    assert_eq!(linear.width, SCALARS + 2);
    let ev = evaluate(&src, Split::Test, &[&a.predictor, &linear], 1.0, 64).unwrap();
    let mae = |n: &str| ev.predictors[n].mae_n[HORIZON - 1];
    let hidden_ridge = {
        let h = cued(false);
        let (t, v) = (h.indices(Split::Train), h.indices(Split::Val));
        let r = fit_ridge(&h, &t, &v, LinearFeatures::History, &[1e-4], SelectBy::Windows).unwrap().model;
        evaluate(&h, Split::Test, &[&r], 1.0, 64).unwrap().predictors["linear"].mae_n[HORIZON - 1]
    };
    assert!(mae("cnn_lstm") < 0.5 * hidden_ridge, "network {} vs the ridge without the input {hidden_ridge}", mae("cnn_lstm"));
    // A batch without the inputs is refused by the network.
    let mut buf = BatchBuffers::default();
    cued(false).fill(&[4, 9], &mut buf).unwrap();
    assert!(a.predictor.predict(&buf.view(CELLS)).unwrap_err().to_string().contains("values a frame"));
    // The artifact's inputs and the network's width must agree.
    let text = std::fs::read_to_string(out.join("artifact.json")).unwrap();
    let meta: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(meta["inputs"], serde_json::json!(["partner"]));
    let mut other = meta.clone();
    other["inputs"] = serde_json::json!(["partner", "plan"]);
    std::fs::write(out.join("artifact.json"), other.to_string()).unwrap();
    assert!(Artifact::load(&out, 1, &device).unwrap_err().to_string().contains("scalar features"));
}
