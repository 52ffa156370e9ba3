//! End-to-end tests of `pia simulate` and `pia inspect`: the manifest contract,
//! determinism byte for byte, and bad input.

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use std::path::Path;
use std::process::{Command, Output};

fn pia(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_pia")).args(args).current_dir(env!("CARGO_MANIFEST_DIR")).output().expect("run pia")
}

/// A fresh folder for one test, removed when the test ends (passed or failed).
fn tmp(name: &str) -> tempfile::TempDir {
    tempfile::Builder::new().prefix(&format!("pia-{name}-")).tempdir().unwrap()
}

fn simulate(out: &Path, seed: &str) -> serde_json::Value {
    let o =
        pia(&["simulate", "--scenario", "4", "--volunteers", "2", "--runs", "2", "--seed", seed, "--out", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap()
}

#[test]
fn simulate_writes_runs_and_a_manifest_that_keeps_its_contract() {
    let out_tmp = tmp("sim-a");
    let out = out_tmp.path().to_path_buf();
    let m = simulate(&out, "7");
    let runs = m["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 4);
    for r in runs {
        for key in [
            "file",
            "scenario",
            "volunteer",
            "run",
            "condition",
            "seed",
            "outcome",
            "duration_s",
            "path_length_m",
            "mean_force_n",
            "max_force_n",
            "mean_force_last25_n",
            "button_presses",
        ] {
            assert!(r.get(key).is_some(), "missing {key} in {r}");
        }
        assert_eq!(r["scenario"], "exp4");
        assert_eq!(r["condition"], "exp4");
        assert!(["goal", "collision", "timeout"].contains(&r["outcome"].as_str().unwrap()));
        let file = out.join(r["file"].as_str().unwrap());
        assert!(file.exists());
        // inspect agrees with the manifest
        let o = pia(&["inspect", file.to_str().unwrap(), "--json"]);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let i: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(i["outcome"], r["outcome"]);
        assert_eq!(i["complete"], true);
        assert_eq!(i["metadata"]["pia_run"]["volunteer"], r["volunteer"]);
        let topics: Vec<&str> = i["topics"].as_array().unwrap().iter().map(|t| t["topic"].as_str().unwrap()).collect();
        for t in
            ["/scan", "/wrist_right_ft", "/mobile_base_controller/odom", "/cmd_vel", "/tf", "/pia/env_force", "/pia/run_info"]
        {
            assert!(topics.contains(&t), "{t} missing from {topics:?}");
        }
    }
    // the volunteers' seeds differ, so do their runs
    assert_ne!(runs[0]["seed"], runs[1]["seed"]);
    assert!(out.join("config.toml").exists() && out.join("cohort.json").exists());
}

#[test]
fn same_seed_same_files_byte_for_byte() {
    let tmps = (tmp("sim-b1"), tmp("sim-b2"), tmp("sim-b3"));
    let (a, b, c) = (tmps.0.path().to_path_buf(), tmps.1.path().to_path_buf(), tmps.2.path().to_path_buf());
    let ma = simulate(&a, "11");
    simulate(&b, "11");
    simulate(&c, "12");
    let mut differ = 0;
    for r in ma["runs"].as_array().unwrap() {
        let f = r["file"].as_str().unwrap();
        let (x, y) = (std::fs::read(a.join(f)).unwrap(), std::fs::read(b.join(f)).unwrap());
        assert_eq!(x, y, "{f} differs between two runs with the same seed");
        if let Ok(z) = std::fs::read(c.join(f))
            && z != x
        {
            differ += 1;
        }
    }
    assert!(differ > 0, "another seed gives other files");
    assert_eq!(std::fs::read(a.join("manifest.json")).unwrap(), std::fs::read(b.join("manifest.json")).unwrap());
}

#[test]
fn inspect_names_a_truncation_and_bad_arguments_are_errors() {
    let out_tmp = tmp("sim-c");
    let out = out_tmp.path().to_path_buf();
    let m = simulate(&out, "3");
    let f = out.join(m["runs"][0]["file"].as_str().unwrap());
    let bytes = std::fs::read(&f).unwrap();
    let cut = out.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let o = pia(&["inspect", cut.to_str().unwrap()]);
    assert!(o.status.success(), "a truncated file is still inspected: {}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains("TRUNCATED"), "{text}");

    let junk = out.join("junk.mcap");
    std::fs::write(&junk, b"not an mcap file").unwrap();
    let o = pia(&["inspect", junk.to_str().unwrap()]);
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).to_lowercase().contains("mcap"));

    for (args, says) in [
        (vec!["simulate", "--scenario", "9", "--out"], "no scenario"),
        (vec!["simulate", "--condition", "fast", "--out"], "invalid value 'fast' for '--condition"),
        (vec!["simulate", "--volunteers", "0", "--out"], "at least 1"),
        (vec!["simulate", "--condition", "predictor", "--out"], "predictor"),
    ] {
        let mut a = args.clone();
        let dir = out.join("bad");
        a.push(dir.to_str().unwrap());
        let o = pia(&a);
        assert!(!o.status.success(), "{args:?}");
        assert!(String::from_utf8_lossy(&o.stderr).contains(says), "{args:?}: {}", String::from_utf8_lossy(&o.stderr));
    }
}

/// The partnership is measured from the log alone: `pia inspect` of each run gives what
/// the simulator measured in the episode (the manifest's cohort mean), for pia's
/// controller and for the paper's (`--paper-strict`), and pia's commanded speed is the
/// steadier of the two on the same volunteers.
#[test]
fn inspect_measures_the_partnership_from_the_log_as_the_simulation_did() {
    let mut speed_change = Vec::new();
    for strict in [false, true] {
        let out_tmp = tmp("sim-partner");
        let out = out_tmp.path();
        let mut args = vec!["simulate", "--scenario", "6", "--volunteers", "2", "--runs", "1", "--seed", "5", "--out"];
        args.push(out.to_str().unwrap());
        if strict {
            args.push("--paper-strict");
        }
        let o = pia(&args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        assert!(String::from_utf8_lossy(&o.stdout).contains("the partnership, mean over the runs"));
        let m: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
        let cohort = &m["partnership"];
        assert_eq!(cohort["runs"], 2);
        let mut from_logs = [0.0f64; 3];
        for r in m["runs"].as_array().unwrap() {
            let o = pia(&["inspect", out.join(r["file"].as_str().unwrap()).to_str().unwrap(), "--json"]);
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            let i: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
            assert_eq!(i["partnership_speed_from"], "cmd_vel");
            let p = &i["partnership"];
            for (k, key) in ["role_changes_per_min", "speed_change_mps", "speed_variance_above_0_5hz"].iter().enumerate() {
                from_logs[k] += p[key].as_f64().unwrap() / 2.0;
            }
            let fractions: f64 = p["role_fraction"].as_object().unwrap().values().map(|v| v.as_f64().unwrap()).sum();
            assert!((fractions - 1.0).abs() < 1e-9, "the role fractions sum to one: {fractions}");
        }
        for (k, key) in ["role_changes_per_min", "speed_change_mps", "speed_variance_above_0_5hz"].iter().enumerate() {
            let episode = cohort[key].as_f64().unwrap();
            assert!(
                (from_logs[k] - episode).abs() <= 1e-6 * episode.abs().max(1.0),
                "{key}: logs {} vs episode {episode}",
                from_logs[k]
            );
        }
        speed_change.push(cohort["speed_change_mps"].as_f64().unwrap());
    }
    assert!(speed_change[0] < speed_change[1], "pia's commanded speed is steadier than the paper's: {speed_change:?}");
}

/// `pia params` says which values are the paper's, and `--paper-strict` turns pia's
/// choices off.
#[test]
fn params_name_the_papers_controller_and_pias() {
    let o = pia(&["params"]);
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(text.contains("This set is pia's partnership controller."), "{text}");
    let p = pia_forcemodel::Params::from_toml_str(&text).unwrap();
    assert_eq!(p, pia_forcemodel::Params::default());
    let o = pia(&["params", "--paper-strict"]);
    let text = String::from_utf8_lossy(&o.stdout).to_string();
    assert!(text.contains("This set is the paper's controller exactly."), "{text}");
    let p = pia_forcemodel::Params::from_toml_str(&text).unwrap();
    assert!(p.is_paper_strict() && !p.controller.approach_governor && p.partnership.force_filter_s == 0.0);
    assert_eq!(p, pia_forcemodel::Params::paper_strict());
}
