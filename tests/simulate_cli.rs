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
        (vec!["simulate", "--condition", "fast", "--out"], "unknown condition"),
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
