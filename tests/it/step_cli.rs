//! End-to-end tests of `pia step`: the binary on the shipped examples, its JSON
//! contract, and its behaviour on bad input (error on stderr, nothing on stdout).

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use std::path::PathBuf;
use std::process::{Command, Output};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn pia(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_pia")).args(args).current_dir(root()).output().expect("run pia")
}

fn step_json(file: &str) -> serde_json::Value {
    let out = pia(&["step", "--input", file]);
    assert!(out.status.success(), "stderr: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("stdout is JSON")
}

fn vec2(v: &serde_json::Value, key: &str) -> [f64; 2] {
    let a = v[key].as_array().unwrap_or_else(|| panic!("{key} is not an array: {v}"));
    [a[0].as_f64().unwrap(), a[1].as_f64().unwrap()]
}

#[test]
fn situation_example_has_every_contract_key_and_consistent_values() {
    let v = step_json("examples/step/situation.json");
    for key in [
        "env_force",
        "env_force_norm",
        "repulsive",
        "attractive",
        "human_force_c",
        "phi_deg",
        "i_im",
        "role",
        "task_force",
        "task_force_norm",
        "waypoint",
        "cmd_vel",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    // eq. 7: F_E^norm = F_E / (w_Rep + w_Att) = F_E / 2
    let (fe, fen) = (vec2(&v, "env_force"), vec2(&v, "env_force_norm"));
    assert!((fe[0] / 2.0 - fen[0]).abs() < 1e-9 && (fe[1] / 2.0 - fen[1]).abs() < 1e-9);
    // human force 4, 1 along a goal at +x: φ = atan(1/4) = 14.036°, collaborative
    assert!((v["phi_deg"].as_f64().unwrap() - 14.036_243_467_926_479).abs() < 1e-9);
    assert_eq!(v["role"], "collaborative");
    assert!((v["i_im"].as_f64().unwrap() - 0.970_142_500_145_331_9).abs() < 1e-12);
    // two obstacles within d_max, repulsion pointing away from them (−x)
    assert_eq!(v["obstacles"].as_array().unwrap().len(), 2);
    assert!(vec2(&v, "repulsive")[0] < 0.0);
    let cmd = &v["cmd_vel"];
    let lin = cmd["linear"].as_f64().unwrap();
    // from 0.3 m/s, at most 0.08 m/s more in one step (a_lin_max 0.8 m/s² · 0.1 s)
    assert!(lin > 0.3 && lin <= 0.38 + 1e-12, "{lin}");
}

#[test]
fn narrow_pass_example_takes_the_narrow_route_after_the_button() {
    let v = step_json("examples/step/narrow_pass.json");
    assert_eq!(v["configuration"], "human_behind");
    assert_eq!(v["plan"], "ok");
    // the pass is at (4, 1): the route goes straight there, not over the wall (y > 4)
    let wp = vec2(&v, "waypoint");
    assert!(wp[1] < 1.6, "waypoint {wp:?}");
    assert_eq!(v["intentions"].as_array().unwrap().len(), 1);
    // 666 virtual LiDAR beams plus the blind sector filled from the known map at 1°
    assert_eq!(v["perception"]["beams"], 666 + 169);
}

#[test]
fn scan_example_runs_the_perception_pipeline() {
    let v = step_json("examples/step/scan.json");
    let p = &v["perception"];
    assert_eq!(p["beams"], 666);
    assert!(p["in_range"].as_u64().unwrap() > 100);
    // one wall → one obstacle at 1.5 m
    let obs = v["obstacles"].as_array().unwrap();
    assert_eq!(obs.len(), 1, "{obs:?}");
    assert!((obs[0]["distance_m"].as_f64().unwrap() - 1.5).abs() < 0.02);
}

#[test]
fn config_overrides_defaults() {
    let dir_tmp = tempfile::tempdir().unwrap();
    let dir = dir_tmp.path().to_path_buf();
    let cfg = dir.join("slow.toml");
    std::fs::write(&cfg, "[controller]\nv_lin_max = 0.31\na_lin_max = 5.0\n").unwrap();
    let out = pia(&["step", "--input", "examples/step/situation.json", "--config", cfg.to_str().unwrap()]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!((v["cmd_vel"]["linear"].as_f64().unwrap() - 0.31).abs() < 1e-12);
    std::fs::write(&cfg, "[controller]\nv_lin_max = -1\n").unwrap();
    let out = pia(&["step", "--input", "examples/step/situation.json", "--config", cfg.to_str().unwrap()]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("controller.v_lin_max"));
    assert!(out.stdout.is_empty());
}

#[test]
fn bad_input_names_the_field_and_prints_nothing_on_stdout() {
    let dir_tmp = tempfile::tempdir().unwrap();
    let dir = dir_tmp.path().to_path_buf();
    let cases = [
        (r#"{"robot": {"x": 0, "y": 0}, "goal": {"x": 1, "y": 0}, "obstacles": []}"#, "yaw"),
        (r#"{"robot": {"x": 0, "y": 0, "yaw": 0}, "goal": {"x": 1, "y": "NaN"}, "obstacles": []}"#, "goal.y"),
        (r#"{"robot": {"x": 0, "y": 0, "yaw": 0}, "goal": {"x": 1, "y": 0}, "obstacles": [], "buttons": ["fly"]}"#, "buttons[0]"),
        (
            r#"{"robot": {"x": 0, "y": 0, "yaw": 0}, "goal": {"x": 1, "y": 0}, "scan": {"angle_min": 0, "angle_increment": 0.1, "range_min": -1, "range_max": 5, "ranges": [1]}}"#,
            "scan.range_min",
        ),
        (r#"{"robot": {"x": 0, "y": 0, "yaw": 0}, "goal": {"x": 1, "y": 0}, "map": "nope.toml"}"#, "map"),
        (r#"{"robot": {"x": 0, "y": 0, "yaw": 0}, "goal": {"x": 1, "y": 0}, "obstacles": [[1, 2, 3]]}"#, "obstacles[0]"),
        ("{ not json", "input"),
    ];
    for (k, (doc, field)) in cases.iter().enumerate() {
        let f = dir.join(format!("bad{k}.json"));
        std::fs::write(&f, doc).unwrap();
        let out = pia(&["step", "--input", f.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "case {k}: {err}");
        assert!(out.stdout.is_empty(), "case {k}: stdout not empty");
        assert!(err.contains(field), "case {k}: {err:?} should name {field}");
    }
}

#[test]
fn params_prints_the_papers_defaults() {
    let out = pia(&["params"]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(text.contains("w_att = 1.01") && text.contains("kp = -2.0") && text.contains("kd = -0.35"), "{text}");
}

#[test]
fn a_closed_or_full_stdout_is_an_error_with_a_message_not_a_panic() {
    let run = |stdout: std::process::Stdio| {
        Command::new(env!("CARGO_BIN_EXE_pia"))
            .args(["step", "--input", "examples/step/situation.json"])
            .current_dir(root())
            .stdout(stdout)
            .stderr(std::process::Stdio::piped())
            .output()
            .expect("run pia")
    };
    // A reader that went away (`pia step ... | head -c0`).
    let (reader, writer) = std::io::pipe().unwrap();
    drop(reader);
    let out = run(writer.into());
    assert_eq!(out.status.code(), Some(1), "stderr: {}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stderr).contains("writing to stdout"), "{}", String::from_utf8_lossy(&out.stderr));
    // A full disk.
    if let Ok(full) = std::fs::OpenOptions::new().write(true).open("/dev/full") {
        let out = run(full.into());
        assert_eq!(out.status.code(), Some(1), "stderr: {}", String::from_utf8_lossy(&out.stderr));
        assert!(String::from_utf8_lossy(&out.stderr).contains("writing to stdout"));
    }
}

#[test]
fn the_input_must_be_one_bounded_regular_file_holding_one_document() {
    for path in [".", "/dev/zero"] {
        let out = pia(&["step", "--input", path]);
        assert_eq!(out.status.code(), Some(1));
        assert!(String::from_utf8_lossy(&out.stderr).contains("not a regular file"), "{}", String::from_utf8_lossy(&out.stderr));
        assert!(out.stdout.is_empty());
    }
    let dir_tmp = tempfile::tempdir().unwrap();
    let dir = dir_tmp.path().to_path_buf();
    let doc = std::fs::read_to_string(root().join("examples/step/situation.json")).unwrap();
    let two = dir.join("two.json");
    std::fs::write(&two, format!("{doc}\n{doc}")).unwrap();
    let out = pia(&["step", "--input", two.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("after the document"), "{}", String::from_utf8_lossy(&out.stderr));
    let _ = std::fs::remove_dir_all(&dir);
}
