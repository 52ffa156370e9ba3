use super::*;
use crate::artifact::{ARTIFACT_VERSION, Artifact, ArtifactMeta};
use crate::cnn_lstm::CnnLstmConfig;

fn norm() -> Normalisation {
    let mut n = Normalisation::identity();
    n.std[pia_window::HUMAN_FORCE].copy_from_slice(&[2.0, 3.0]);
    n
}

fn inputs(b: usize, cells: usize) -> (Vec<f32>, Vec<f32>, Vec<f32>) {
    let maps: Vec<f32> = (0..b * PAST * cells * cells).map(|i| if i % 7 == 0 { 1.0 } else { 0.0 }).collect();
    let scalars: Vec<f32> = (0..b * PAST * SCALARS).map(|i| ((i % 13) as f32 - 6.0) / 6.0).collect();
    let past: Vec<f32> = (0..b * PAST * 2).map(|i| (i % 5) as f32).collect();
    (maps, scalars, past)
}

#[test]
fn output_shape_and_residual_decoding() {
    let device = Device::flex();
    let cfg = CnnLstmConfig::new().with_map_cells(20);
    let model = cfg.init(&device);
    let (maps, scalars, past) = inputs(3, 20);
    let batch = WindowBatch {
        cells: None,
        batch: 3,
        map_cells: 20,
        maps: &maps,
        scalars: &scalars,
        width: crate::SCALARS,
        past_force: &past,
    };
    let (m, s) = batch_tensors(&batch, &device);
    let out = model.forward(m, s);
    assert_eq!(out.dims(), [3, HORIZON, 2]);
    let p = CnnLstmPredictor::new(model, 20, norm(), device);
    let preds = p.predict(&batch).unwrap();
    assert_eq!(preds.len(), 3);
    assert!(preds.iter().all(|q| q.force.iter().flatten().all(|v| v.is_finite())));
    // A wrong buffer is an error naming it, not a panic.
    let bad = WindowBatch { batch: 4, ..batch };
    assert!(p.predict(&bad).unwrap_err().to_string().contains("maps"));
}

#[test]
fn a_batch_of_cells_predicts_as_its_dense_grids_on_either_path() {
    let device = Device::flex();
    let model = CnnLstmConfig::new().with_map_cells(20).init(&device);
    let (maps, scalars, past) = inputs(2, 20);
    let lists: Vec<Vec<usize>> = maps.chunks(400).map(|g| (0..400).filter(|&i| g[i] == 1.0).collect()).collect();
    let dense = WindowBatch {
        cells: None,
        batch: 2,
        map_cells: 20,
        maps: &maps,
        scalars: &scalars,
        width: crate::SCALARS,
        past_force: &past,
    };
    let sparse = WindowBatch { cells: Some(&lists), maps: &[], ..dense };
    // Burn's path makes the dense grids from the cells.
    assert_eq!(dense_maps(&sparse), maps);
    let cpu = CnnLstmPredictor::new(model, 20, norm(), device);
    assert!(cpu.uses_cpu_path());
    assert_eq!(cpu.predict(&dense).unwrap(), cpu.predict(&sparse).unwrap());
    // Cells that do not fit the batch are refused by name.
    let short = WindowBatch { cells: Some(&lists[1..]), ..sparse };
    assert!(cpu.predict(&short).unwrap_err().to_string().contains("frames of cells"));
    let mut outside = lists.clone();
    outside[3].push(400);
    let outside = WindowBatch { cells: Some(&outside), ..sparse };
    assert!(cpu.predict(&outside).unwrap_err().to_string().contains("occupied cell 400 is outside"));
}

#[test]
fn the_predictor_runs_the_cpu_path_and_it_equals_burns() {
    let device = Device::flex();
    let cfg = CnnLstmConfig::new().with_map_cells(20).with_predict_velocity(true);
    let model = cfg.init(&device);
    let (maps, scalars, past) = inputs(3, 20);
    let batch = WindowBatch {
        cells: None,
        batch: 3,
        map_cells: 20,
        maps: &maps,
        scalars: &scalars,
        width: crate::SCALARS,
        past_force: &past,
    };
    let (m, s) = batch_tensors(&batch, &device);
    let burn: Vec<f32> = model.forward(m, s).into_data().try_to_vec().unwrap();
    let burn = decode_output(burn, &batch, 4, &norm());
    let p = CnnLstmPredictor::new(model, 20, norm(), device);
    assert!(p.uses_cpu_path() && p.predict_velocity());
    let cpu = p.predict(&batch).unwrap();
    for (a, b) in burn.iter().zip(&cpu) {
        let (va, vb) = (a.velocity.unwrap(), b.velocity.unwrap());
        for k in 0..HORIZON {
            for d in 0..2 {
                assert!((a.force[k][d] - b.force[k][d]).abs() < 1e-4, "{a:?} {b:?}");
                assert!((va[k][d] - vb[k][d]).abs() < 1e-4, "{a:?} {b:?}");
            }
        }
    }
    // Grids that are not binary take Burn's forward, and still agree with it.
    let grey: Vec<f32> = maps.iter().map(|v| v * 0.5).collect();
    let gb = WindowBatch { maps: &grey, ..batch };
    let (m, s) = batch_tensors(&gb, &p.device);
    let burn: Vec<f32> = p.model.forward(m, s).into_data().try_to_vec().unwrap();
    assert_eq!(p.predict(&gb).unwrap(), decode_output(burn, &gb, 4, &norm()));
    // The serving path's pieces: one grid's features, the LSTM over cached features.
    let feats = p.encode_grid(&maps[..400], 20).unwrap();
    assert_eq!(feats.len(), 32);
    assert!(p.encode_grid(&maps[..399], 20).unwrap_err().to_string().contains("399"));
    let (out, k) = p.forward_features(vec![0.1; PAST * (32 + SCALARS)], 1).unwrap();
    assert_eq!((out.len(), k), (HORIZON * 4, 4));
    assert!(p.forward_features(vec![0.1; 7], 1).is_err());
}

fn linear_model() -> LinearAr {
    use crate::baselines::LINEAR_FEATURES;
    let weights = (0..LINEAR_FEATURES * HORIZON * 2).map(|i| ((i % 11) as f64 - 5.0) * 0.01).collect();
    LinearAr { weights, samples: 100, features: Default::default(), ridge: None, width: SCALARS }
}

#[test]
fn a_zero_head_over_a_linear_base_is_the_linear_model_and_over_persistence_holds_the_force() {
    let device = Device::flex();
    let model = CnnLstmConfig::new().with_map_cells(20).init(&device).with_zero_head();
    let (maps, scalars, past) = inputs(3, 20);
    let batch = WindowBatch {
        cells: None,
        batch: 3,
        map_cells: 20,
        maps: &maps,
        scalars: &scalars,
        width: crate::SCALARS,
        past_force: &past,
    };
    let linear = linear_model();
    let want = linear.predict(&batch).unwrap();
    let p = CnnLstmPredictor::new(model.clone(), 20, norm(), device.clone()).with_linear_base(linear.clone()).unwrap();
    assert_eq!(p.residual_base(), ResidualBase::Linear);
    for (a, b) in p.predict(&batch).unwrap().iter().zip(&want) {
        for k in 0..HORIZON {
            for d in 0..2 {
                assert!((a.force[k][d] - b.force[k][d]).abs() < 1e-4, "{:?} vs {:?}", a.force[k], b.force[k]);
            }
        }
    }
    // The same network alone (over persistence) holds the last force.
    let q = CnnLstmPredictor::new(model, 20, norm(), device);
    assert_eq!(q.residual_base(), ResidualBase::Persistence);
    for (i, pr) in q.predict(&batch).unwrap().iter().enumerate() {
        assert!(pr.force.iter().all(|f| *f == batch.last_force(i)));
    }
    // A linear model of the wrong size, or with a weight not finite, is refused.
    let mut short = linear.clone();
    short.weights.pop();
    assert!(p.clone().with_linear_base(short).unwrap_err().to_string().contains("weights"));
    let mut nan = linear;
    nan.weights[17] = f64::NAN;
    assert!(p.clone().with_linear_base(nan).unwrap_err().to_string().contains("17"));
    // Decoding checks the output's size against the batch.
    assert!(p.decode(vec![0.0; 5], &batch, 2).is_err());
}

#[test]
fn velocity_head_has_four_outputs_per_step() {
    let device = Device::flex();
    let cfg = CnnLstmConfig::new().with_map_cells(20).with_predict_velocity(true);
    let model = cfg.init(&device);
    let (maps, scalars, past) = inputs(2, 20);
    let batch = WindowBatch {
        cells: None,
        batch: 2,
        map_cells: 20,
        maps: &maps,
        scalars: &scalars,
        width: crate::SCALARS,
        past_force: &past,
    };
    let (m, s) = batch_tensors(&batch, &device);
    assert_eq!(model.forward(m, s).dims(), [2, HORIZON, 4]);
}

/// An artifact's metadata for a 20-cell model of layout 1, over persistence.
fn test_meta() -> ArtifactMeta {
    ArtifactMeta {
        artifact_version: ARTIFACT_VERSION,
        layout_version: 1,
        model_id: "test".into(),
        normalisation: norm(),
        map_cells: 20,
        residual: ResidualBase::Persistence,
        covariance_scale: None,
        covariance: None,
        inputs: Vec::new(),
        input_normalisation: None,
        notes: serde_json::Value::Null,
    }
}

#[test]
fn an_artifacts_calibration_is_attached_and_checked() {
    let device = Device::flex();
    let cfg = CnnLstmConfig::new().with_map_cells(20);
    let model = cfg.init(&device);
    let dir_tmp = tempfile::tempdir().unwrap();
    let dir = dir_tmp.path().to_path_buf();
    let cov: crate::StepCovariance = std::array::from_fn(|k| [1.0 + k as f32, 0.5, 2.0]);
    let meta = ArtifactMeta { covariance: Some(cov), ..test_meta() };
    Artifact::save(&dir, &model, &cfg, &meta, None).unwrap();
    let (maps, scalars, past) = inputs(2, 20);
    let batch = WindowBatch {
        cells: None,
        batch: 2,
        map_cells: 20,
        maps: &maps,
        scalars: &scalars,
        width: crate::SCALARS,
        past_force: &past,
    };
    let a = Artifact::load(&dir, 1, &device).unwrap();
    assert!(a.predictor.predict(&batch).unwrap().iter().all(|p| p.covariance == Some(cov)));
    // One that is not positive definite, or a scale of 0, is refused with the file named.
    let mut bad = meta.clone();
    bad.covariance.as_mut().unwrap()[4] = [1.0, 2.0, 1.0];
    Artifact::save(&dir, &model, &cfg, &bad, None).unwrap();
    let e = Artifact::load(&dir, 1, &device).unwrap_err().to_string();
    assert!(e.contains("artifact.json") && e.contains("step 5"), "{e}");
    let zero = ArtifactMeta { covariance: None, covariance_scale: Some([0.0; HORIZON]), ..meta };
    Artifact::save(&dir, &model, &cfg, &zero, None).unwrap();
    assert!(Artifact::load(&dir, 1, &device).unwrap_err().to_string().contains("scale"));
}

#[test]
fn save_load_gives_identical_predictions_and_layout_is_checked() {
    let device = Device::flex();
    let cfg = CnnLstmConfig::new().with_map_cells(20);
    let model = cfg.init(&device);
    let dir_tmp = tempfile::tempdir().unwrap();
    let dir = dir_tmp.path().to_path_buf();
    let meta = test_meta();
    Artifact::save(&dir, &model, &cfg, &meta, None).unwrap();
    let (maps, scalars, past) = inputs(2, 20);
    let batch = WindowBatch {
        cells: None,
        batch: 2,
        map_cells: 20,
        maps: &maps,
        scalars: &scalars,
        width: crate::SCALARS,
        past_force: &past,
    };
    let before = CnnLstmPredictor::new(model, 20, norm(), device.clone()).predict(&batch).unwrap();
    let a = Artifact::load(&dir, 1, &device).unwrap();
    assert_eq!(a.predictor.predict(&batch).unwrap(), before);
    let e = Artifact::load(&dir, 2, &device).unwrap_err();
    assert!(e.to_string().contains("layout 1") && e.to_string().contains("layout 2"), "{e}");
    // An artifact of format 1 (no `residual`, the normalisation's force and
    // velocity statistics repeated) loads as a residual over persistence; a format
    // from a newer build is refused by number.
    let text = std::fs::read_to_string(dir.join("artifact.json")).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&text).unwrap();
    v["artifact_version"] = 1.into();
    v.as_object_mut().unwrap().remove("residual");
    let n = norm();
    v["normalisation"] = serde_json::json!({
        "scalar_mean": n.mean, "scalar_std": n.std, "force_std": n.force_std(),
        "velocity_mean": n.velocity_mean(), "velocity_std": n.velocity_std(),
    });
    std::fs::write(dir.join("artifact.json"), v.to_string()).unwrap();
    let old = Artifact::load(&dir, 1, &device).unwrap();
    assert_eq!((old.meta.residual, old.predictor.residual_base()), (ResidualBase::Persistence, ResidualBase::Persistence));
    assert_eq!(old.predictor.predict(&batch).unwrap(), before);
    v["artifact_version"] = (ARTIFACT_VERSION + 1).into();
    std::fs::write(dir.join("artifact.json"), v.to_string()).unwrap();
    let e = Artifact::load(&dir, 1, &device).unwrap_err().to_string();
    assert!(e.contains(&format!("format {}", ARTIFACT_VERSION + 1)), "{e}");
    // Over the linear model: saved with it, loaded with it, the same predictions.
    let lin_dir = dir.join("lin");
    let meta_lin = ArtifactMeta { residual: ResidualBase::Linear, ..meta.clone() };
    let m = CnnLstmConfig::new().with_map_cells(20).init(&device);
    Artifact::save(&lin_dir, &m, &cfg, &meta_lin, Some(&linear_model())).unwrap();
    let want = CnnLstmPredictor::new(m, 20, norm(), device.clone()).with_linear_base(linear_model()).unwrap();
    let got = Artifact::load(&lin_dir, 1, &device).unwrap();
    assert_eq!(got.predictor.predict(&batch).unwrap(), want.predict(&batch).unwrap());
    std::fs::write(lin_dir.join("linear.json"), b"{\"weights\": [1.0], \"samples\": 3}").unwrap();
    assert!(Artifact::load(&lin_dir, 1, &device).unwrap_err().to_string().contains("weights"));
    std::fs::write(dir.join("artifact.json"), text).unwrap();
    // A model of other window sizes than the contract's is refused by them.
    let good = std::fs::read_to_string(dir.join("model_config.json")).unwrap();
    burn::config::Config::save(&CnnLstmConfig::new().with_map_cells(20).with_past(30), dir.join("model_config.json")).unwrap();
    let e = Artifact::load(&dir, 1, &device).unwrap_err().to_string();
    assert!(e.contains("30 past") && e.contains("window contract"), "{e}");
    std::fs::write(dir.join("model_config.json"), good).unwrap();
    std::fs::write(dir.join("model.bpk"), b"garbage").unwrap();
    assert!(Artifact::load(&dir, 1, &device).unwrap_err().to_string().contains("model.bpk"));
    assert!(Artifact::load(&dir.join("missing"), 1, &device).is_err());
}
