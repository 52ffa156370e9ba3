//! End-to-end tests of `pia dataset`, `pia train` and `pia evaluate`: contracts,
//! self-describing artifacts, and bad input.

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use std::path::Path;
use std::process::{Command, Output};

fn pia(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_pia")).args(args).current_dir(env!("CARGO_MANIFEST_DIR")).output().expect("run pia")
}

fn ok(args: &[&str]) -> String {
    let o = pia(args);
    assert!(o.status.success(), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// A fresh folder for one test, removed when the test ends (passed or failed).
fn tmp(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new().prefix(&format!("pia-learn-{name}-")).tempdir().unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn check_contract(ev: &serde_json::Value, names: &[&str]) {
    for k in ["split", "windows", "tolerance_n", "predictors"] {
        assert!(ev.get(k).is_some(), "missing {k}");
    }
    for n in names {
        let p = &ev["predictors"][n];
        for k in ["mae_n", "rmse_n", "direction_err_deg", "success_rate"] {
            assert_eq!(p[k].as_array().unwrap_or_else(|| panic!("{n}.{k}")).len(), 10, "{n}.{k}");
        }
        let mae: Vec<f64> = p["mae_n"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        let rmse: Vec<f64> = p["rmse_n"].as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect();
        assert!(mae.iter().zip(&rmse).all(|(m, r)| *r >= *m - 1e-9), "{n}: RMSE ≥ MAE");
    }
    // Every predictor is calibrated (a Gaussian per step, fitted on the validation
    // split): coverage of its 90 % region and NLL per step, the reliability curve.
    for n in names {
        let c = &ev["calibration"][n];
        let nums = |k: &str| -> Vec<f64> {
            c[k].as_array().unwrap_or_else(|| panic!("calibration.{n}.{k}")).iter().map(|v| v.as_f64().unwrap()).collect()
        };
        let (cov, nll) = (nums("coverage_90"), nums("nll"));
        assert_eq!((cov.len(), nll.len()), (10, 10), "{n}");
        assert!(cov.iter().all(|v| (0.0..=1.0).contains(v)), "{n}: {cov:?}");
        assert!(nll.iter().all(|v| v.is_finite()), "{n}: {nll:?}");
        assert_eq!(nums("levels").len(), nums("coverage").len());
        assert!(nums("coverage").windows(2).all(|w| w[1] >= w[0]), "{n}: coverage grows with the level");
        assert_eq!(c["invalid"], 0);
    }
}

#[test]
fn windows_baselines_training_and_evaluation_end_to_end() {
    let d_tmp = tmp("e2e");
    let d = d_tmp.path().to_path_buf();
    let (runs, win, model, eval) = (d.join("runs"), d.join("windows"), d.join("model"), d.join("eval"));
    ok(&["simulate", "--scenario", "1", "--volunteers", "4", "--runs", "1", "--seed", "5", "--out", s(&runs)]);
    let report = ok(&["dataset", "build", "--runs", s(&runs), "--out", s(&win)]);
    assert!(report.contains("windows:"), "{report}");
    let manifest: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(win.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["layout_version"], pia_dataset::LAYOUT_VERSION);

    ok(&["evaluate", "--baselines-only", "--data", s(&win), "--split", "test", "--out", s(&eval)]);
    let ev: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(eval.join("evaluation.json")).unwrap()).unwrap();
    check_contract(&ev, &["persistence", "drift", "linear"]);
    assert!(ev["predictors"].get("cnn_lstm").is_none());
    assert_eq!(ev["provenance"]["linear"], "fitted");
    assert_eq!(ev["provenance"]["linear_features"], "history");
    assert!(eval.join("error_vs_horizon.png").exists());
    assert!(eval.join("reliability.png").exists());

    ok(&[
        "train",
        "--data",
        s(&win),
        "--out",
        s(&model),
        "--epochs",
        "1",
        "--max-train-windows",
        "48",
        "--max-val-windows",
        "32",
        "--batch-size",
        "16",
        "--lr",
        "0.002",
        "--keep",
        "last",
        "--residual",
        "linear",
        "--seed",
        "11",
    ]);
    for f in ["model.bpk", "model_config.json", "artifact.json", "linear.json", "train_config.json", "dataset_manifest.json"] {
        assert!(model.join(f).exists(), "{f}");
    }
    // Each flag sets the saved config's field of the same name; the others keep their defaults.
    let saved: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(model.join("train_config.json")).unwrap()).unwrap();
    for (field, value) in [
        ("epochs", serde_json::json!(1)),
        ("max_train_windows", serde_json::json!(48)),
        ("max_val_windows", serde_json::json!(32)),
        ("batch_size", serde_json::json!(16)),
        ("learning_rate", serde_json::json!(0.002)),
        ("keep", serde_json::json!("last")),
        ("residual_base", serde_json::json!("linear")),
        ("seed", serde_json::json!(11)),
        ("patience", serde_json::json!(4)),
        ("warmup_steps", serde_json::json!(100)),
    ] {
        assert_eq!(saved[field], value, "{field}");
    }
    let printed = ok(&["evaluate", "--model", s(&model), "--data", s(&win), "--split", "test", "--out", s(&eval)]);
    let ev: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(eval.join("evaluation.json")).unwrap()).unwrap();
    check_contract(&ev, &["cnn_lstm", "persistence", "drift", "linear"]);
    assert!(printed.contains("skill at 1 s of cnn_lstm vs linear"), "{printed}");
    // Per volunteer: each test volunteer's runs, windows, outcomes and MAE per predictor and step.
    let test_vols = manifest["splits"]["test"].as_array().unwrap().len();
    let per = ev["per_volunteer"].as_array().unwrap();
    assert_eq!(per.len(), test_vols);
    let windows: u64 = per.iter().map(|v| v["windows"].as_u64().unwrap()).sum();
    assert_eq!(windows, ev["windows"].as_u64().unwrap());
    assert!(per.iter().all(|v| v["outcomes"].as_object().unwrap().keys().all(|k| k != "unknown")), "outcomes come from the runs");
    let sk = &ev["skill"]["cnn_lstm"]["linear"][9];
    assert!(sk["ci95"][0].as_f64().unwrap() <= sk["value"].as_f64().unwrap());
    assert_eq!(ev["provenance"]["normalisation"], "model");

    // The same model on two window sets built from the same runs with other splits
    // (so other statistics of their own): with the model's normalisation and its own
    // ridge, the same predictions window by window, so the same per-volunteer figures.
    let win2 = d.join("windows2");
    std::fs::write(d.join("split9.toml"), "split_seed = 9\n").unwrap();
    ok(&["dataset", "build", "--runs", s(&runs), "--out", s(&win2), "--config", s(&d.join("split9.toml"))]);
    let m2: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(win2.join("manifest.json")).unwrap()).unwrap();
    assert_ne!(manifest["splits"], m2["splits"], "the second set must be split otherwise");
    assert_ne!(manifest["normalisation"], m2["normalisation"]);
    let (e1, e2) = (d.join("all1"), d.join("all2"));
    ok(&["evaluate", "--model", s(&model), "--data", s(&win), "--split", "all", "--out", s(&e1)]);
    ok(&["evaluate", "--model", s(&model), "--data", s(&win2), "--split", "all", "--out", s(&e2)]);
    let read = |p: &Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(p.join("evaluation.json")).unwrap()).unwrap()
    };
    let (a1, a2) = (read(&e1), read(&e2));
    assert_eq!(a1["per_volunteer"], a2["per_volunteer"]);
    assert_eq!(a1["per_volunteer"].as_array().unwrap().len(), 4);
    assert_eq!(a1["windows"], manifest["counts"]["windows"]);
    // Baselines fitted on a set cannot be scored on all of it; a set in other units is refused.
    let o = pia(&["evaluate", "--baselines-only", "--data", s(&win), "--split", "all", "--out", s(&e1)]);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("--model"));
    let meta = model.join("artifact.json");
    let original = std::fs::read_to_string(&meta).unwrap();
    let mut art: serde_json::Value = serde_json::from_str(&original).unwrap();
    let sd = art["normalisation"]["std"][0].as_f64().unwrap();
    art["normalisation"]["std"][0] = serde_json::json!(sd * 1000.0);
    std::fs::write(&meta, art.to_string()).unwrap();
    let o = pia(&["evaluate", "--model", s(&model), "--data", s(&win), "--split", "all", "--out", s(&e1)]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("human_force_x") && err.contains("units"), "{err}");
    std::fs::write(&meta, original).unwrap();

    // A model trained on another layout is a clear error.
    let meta = model.join("artifact.json");
    let current = format!("\"layout_version\": {}", pia_dataset::LAYOUT_VERSION);
    let text = std::fs::read_to_string(&meta).unwrap().replace(&current, "\"layout_version\": 7");
    std::fs::write(&meta, text).unwrap();
    let o = pia(&["evaluate", "--model", s(&model), "--data", s(&win), "--out", s(&eval)]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("layout 7") && err.contains(&format!("layout {}", pia_dataset::LAYOUT_VERSION)), "{err}");
}

/// Windows with the inputs a robot has (the partner's position, the controller's plan):
/// built, fitted and trained on through the binary, served in the loop, and refused where
/// they cannot be read (windows without them).
#[test]
fn windows_with_a_robot_s_inputs_train_evaluate_serve_and_are_refused_where_they_cannot_be_read() {
    let d_tmp = tmp("inputs");
    let d = d_tmp.path().to_path_buf();
    let (runs, win, plain, model) = (d.join("runs"), d.join("windows"), d.join("plain"), d.join("model"));
    ok(&["simulate", "--scenario", "1", "--volunteers", "4", "--runs", "1", "--seed", "5", "--out", s(&runs)]);
    std::fs::write(d.join("inputs.toml"), "inputs = [\"partner\", \"plan\"]\n").unwrap();
    ok(&["dataset", "build", "--runs", s(&runs), "--out", s(&win), "--config", s(&d.join("inputs.toml"))]);
    ok(&["dataset", "build", "--runs", s(&runs), "--out", s(&plain)]);
    let manifest: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(win.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["input_names"].as_array().unwrap().len(), 5);
    assert!(win.join("inputs.bin").is_file() && !plain.join("inputs.bin").exists());
    let eval = d.join("eval");
    ok(&["evaluate", "--baselines-only", "--data", s(&win), "--split", "test", "--out", s(&eval)]);
    let train = ["--epochs", "1", "--max-train-windows", "48", "--max-val-windows", "32", "--batch-size", "16", "--seed", "11"];
    ok(&[&["train", "--data", s(&win), "--out", s(&model)][..], &train[..]].concat());
    let art: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(model.join("artifact.json")).unwrap()).unwrap();
    assert_eq!(art["inputs"], serde_json::json!(["partner", "plan"]));
    assert_eq!(art["input_normalisation"]["mean"].as_array().unwrap().len(), 5);
    let cfg: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(model.join("model_config.json")).unwrap()).unwrap();
    assert_eq!(cfg["scalar_features"], 17);
    ok(&["evaluate", "--model", s(&model), "--data", s(&win), "--split", "all", "--out", s(&eval)]);
    let ev: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(eval.join("evaluation.json")).unwrap()).unwrap();
    assert!(ev["predictors"]["cnn_lstm"]["mae_n"][9].as_f64().unwrap().is_finite());
    assert_eq!(ev["per_volunteer"].as_array().unwrap().len(), 4);
    let refused = |args: &[&str], says: &str| {
        let o = pia(args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains(says), "pia {args:?}: {err}");
    };
    refused(&["evaluate", "--model", s(&model), "--data", s(&plain), "--split", "all", "--out", s(&eval)], "inputs");
    // A cross-validation over them resumes: its folds were trained as it trains them.
    let cv = d.join("cv");
    let args = |seeds| [&["cv", "--data", s(&win), "--out", s(&cv), "--folds", "2", "--seeds", seeds][..], &train[..6]].concat();
    ok(&args("1"));
    let first = std::fs::read_to_string(cv.join("cv.json")).unwrap();
    ok(&args("1,2"));
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(cv.join("cv.json")).unwrap()).unwrap();
    assert_eq!(r["results"].as_array().unwrap().len(), 4, "the first seed's folds kept, the second's trained");
    assert!(first.contains("\"mlp\""), "the MLP fitted over the inputs too");
    // Served in the loop (the A/B runner's service computes the inputs from the run's
    // topics): the predictor's runs are predicted every tick once a window is full.
    let ab = d.join("ab");
    ok(&["ab", "--plan", "round2", "--volunteers", "1", "--model", s(&model), "--out", s(&ab)]);
    let table = std::fs::read_to_string(ab.join("results.csv")).unwrap();
    let rows: Vec<Vec<&str>> = table.lines().map(|l| l.split(',').collect()).collect();
    let col = |name: &str| rows[0].iter().position(|c| *c == name).unwrap();
    let predicted: Vec<&Vec<&str>> = rows[1..].iter().filter(|r| r[col("condition")] == "predictor").collect();
    assert_eq!(predicted.len(), 1, "{table}");
    let n = predicted[0][col("predictions")].parse::<u64>().unwrap();
    assert!(n > 50, "{n} predictions: {table}");
}

#[test]
fn import_h5_and_bad_input() {
    let d_tmp = tmp("h5");
    let d = d_tmp.path().to_path_buf();
    let win = d.join("windows");
    let fixture = Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/learn/dataset/tests/fixtures/public_layout.h5");
    let out = ok(&["dataset", "import-h5", s(&fixture), "--split", "train", "--out", s(&win)]);
    assert!(out.contains("windows"), "{out}");
    // The files' targets are each in its own tick's frame: without the key, that is what
    // the import writes; a config asking for the frame at t is refused, naming the key.
    let manifest = std::fs::read_to_string(win.join("manifest.json")).unwrap();
    assert!(manifest.contains(r#""target_frame": "own""#), "{manifest}");
    let cfg = d.join("at_t.toml");
    std::fs::write(&cfg, "target_frame = \"at_t\"\n").unwrap();
    let o = pia(&["dataset", "import-h5", s(&fixture), "--split", "val", "--out", s(&win), "--config", s(&cfg)]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("target_frame"), "{}", String::from_utf8_lossy(&o.stderr));
    let bad = Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/learn/dataset/tests/fixtures/bad_shape.h5");
    let o = pia(&["dataset", "import-h5", s(&bad), "--split", "test", "--out", s(&d.join("w2"))]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("Human_force"), "{}", String::from_utf8_lossy(&o.stderr));
    for (args, says) in [
        (vec!["dataset", "import-h5", s(&fixture), "--split", "holdout", "--out", s(&win)], "holdout"),
        (vec!["evaluate", "--baselines-only", "--data", s(&d.join("nope")), "--out", s(&d)], "nope"),
        (vec!["train", "--data", s(&win), "--out", s(&d.join("m")), "--lr=-1"], "--lr"),
    ] {
        let o = pia(&args);
        assert!(!o.status.success(), "{args:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(says), "{args:?}: {err}");
    }
}

#[test]
fn cross_validation_holds_each_volunteer_out_and_resumes() {
    let d_tmp = tmp("cv");
    let d = d_tmp.path().to_path_buf();
    let (runs, win, cv) = (d.join("runs"), d.join("windows"), d.join("cv"));
    ok(&["simulate", "--scenario", "1", "--volunteers", "6", "--runs", "1", "--seed", "11", "--out", s(&runs)]);
    ok(&["dataset", "build", "--runs", s(&runs), "--out", s(&win)]);
    let args = [
        "cv",
        "--data",
        s(&win),
        "--out",
        s(&cv),
        "--folds",
        "3",
        "--seeds",
        "1,2",
        "--epochs",
        "1",
        "--max-train-windows",
        "32",
        "--max-val-windows",
        "32",
        "--batch-size",
        "16",
    ];
    let printed = ok(&args);
    assert!(printed.contains("| cnn_lstm | linear |"), "{printed}");
    let r: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(cv.join("cv.json")).unwrap()).unwrap();
    // 3 folds × 2 seeds; each of the 6 volunteers held out once per seed, never where it trained or validated.
    assert_eq!(r["results"].as_array().unwrap().len(), 6);
    for f in r["plan"].as_array().unwrap() {
        let test: Vec<&str> = f["test"].as_array().unwrap().iter().map(|v| v.as_str().unwrap()).collect();
        for val in f["val"].as_array().unwrap() {
            assert!(val.as_array().unwrap().iter().all(|v| !test.contains(&v.as_str().unwrap())));
        }
        let held: Vec<String> = r["results"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|x| x["fold"] == f["fold"])
            .flat_map(|x| x["per_volunteer"].as_array().unwrap().iter().map(|v| v["volunteer"].as_str().unwrap().to_owned()))
            .collect();
        assert!(held.iter().all(|v| test.contains(&v.as_str())), "fold {} scored {held:?}", f["fold"]);
    }
    assert_eq!(r["per_volunteer"].as_array().unwrap().len(), 6);
    let row = r["rows"].as_array().unwrap().iter().find(|x| x["model"] == "cnn_lstm" && x["base"] == "linear").unwrap();
    assert_eq!(row["per_fold_1s"].as_array().unwrap().len(), 3);
    assert_eq!(row["per_seed_1s"].as_array().unwrap().len(), 2);
    assert!(row["folds_won"].as_u64().unwrap() <= 3);
    for f in ["cv.md", "skill_per_volunteer.png", "fold0/seed1/result.json", "fold2/seed2/model/model.bpk"] {
        assert!(cv.join(f).exists(), "{f}");
    }
    // The parts of the windows are scored apart, per fold and over the folds.
    assert!(
        r["results"].as_array().unwrap().iter().all(|x| x["subsets"]["reached_goal"].as_array().is_some_and(|v| !v.is_empty()))
    );
    assert!(r["subset_rows"]["reached_goal"].as_array().is_some_and(|v| !v.is_empty()));
    // The MLP is fitted per fold beside the ridge and scored on the same volunteers.
    assert!(r["rows"].as_array().unwrap().iter().any(|x| x["model"] == "mlp" && x["base"] == "linear"));
    assert!(r["per_volunteer"].as_array().unwrap().iter().all(|v| {
        v["mae_n"]["mlp"]
            .as_array()
            .is_some_and(|m| m.len() == 10 && m.iter().all(|e| e.as_f64().is_some_and(|e| e.is_finite() && e > 0.0)))
    }));
    // Rerun: every fold is kept, none retrained, the same figures; a result saved before
    // the parts or the MLP were kept is scored again from its saved model (the MLP fitted
    // again, seeded), to the same figures.
    let before = std::fs::read_to_string(cv.join("cv.json")).unwrap();
    let one = cv.join("fold1/seed2/result.json");
    let mut old: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&one).unwrap()).unwrap();
    old.as_object_mut().unwrap().remove("subsets");
    std::fs::write(&one, old.to_string()).unwrap();
    let two = cv.join("fold2/seed1/result.json");
    let mut old: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&two).unwrap()).unwrap();
    for v in old["per_volunteer"].as_array_mut().unwrap() {
        v["mae_n"].as_object_mut().unwrap().remove("mlp");
    }
    std::fs::write(&two, old.to_string()).unwrap();
    let o = pia(&args);
    assert!(o.status.success());
    assert_eq!(String::from_utf8_lossy(&o.stderr).matches("done before, kept").count(), 6);
    assert_eq!(std::fs::read_to_string(cv.join("cv.json")).unwrap(), before);
    // A fold saved before a setting existed whose default is what it then did (the map
    // read) is kept; the same fold saved without the map is another training, refused.
    let saved = cv.join("fold0/seed1/model/train_config.json");
    let mut c: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&saved).unwrap()).unwrap();
    assert_eq!(c["model"].as_object_mut().unwrap().remove("map_input"), Some(serde_json::Value::Bool(true)));
    assert_eq!(c["model"].as_object_mut().unwrap().remove("map_pool"), Some(serde_json::Value::from(1)));
    std::fs::write(&saved, c.to_string()).unwrap();
    let o = pia(&args);
    assert!(o.status.success() && String::from_utf8_lossy(&o.stderr).matches("done before, kept").count() == 6);
    for (key, other) in [("map_input", serde_json::Value::Bool(false)), ("map_pool", serde_json::Value::from(3))] {
        let mut changed = c.clone();
        changed["model"][key] = other;
        std::fs::write(&saved, changed.to_string()).unwrap();
        let o = pia(&args);
        assert!(
            !o.status.success() && String::from_utf8_lossy(&o.stderr).contains("model"),
            "{key}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    c["model"]["map_input"] = serde_json::Value::Bool(true);
    std::fs::write(&saved, c.to_string()).unwrap();
    // A rerun with another training is refused, not mixed with the folds already trained.
    let mut other = args.to_vec();
    other.extend(["--select-by", "windows"]);
    let o = pia(&other);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success() && err.contains("select_by") && err.contains("another configuration"), "{err}");
    assert_eq!(std::fs::read_to_string(cv.join("cv.json")).unwrap(), before);
    // Too many folds for the volunteers is a clear error.
    let o = pia(&["cv", "--data", s(&win), "--out", s(&d.join("cv2")), "--folds", "7"]);
    assert!(!o.status.success() && String::from_utf8_lossy(&o.stderr).contains("folds"));
}
