//! The robot's own processes (`pia-robot`, and `pia control` / `pia serve`, the same
//! code) read their configuration with no simulator: the controller's form, or the lab's
//! file, of which they take what the lab's node would be given.

use std::process::Command;

use pia_control::{ControlConfig, ControlConfigError};
use pia_experiments::cohort::SimConfig;

/// A lab config with every part the controller shares changed from its default.
fn lab_config() -> SimConfig {
    let mut sim = SimConfig::default();
    sim.episode.params.controller.v_lin_max = 0.35;
    sim.episode.params.controller.kp = -1.5;
    sim.episode.node.sensor_timeout_s = 0.45;
    sim.episode.node.ask_threshold = 0.2;
    sim.episode.node.laser_mount = [9.0, 9.0, 9.0]; // the lab overrides it with the sensors' mount
    sim.episode.sensors.laser_mount = [0.25, -0.01, 0.02];
    sim.episode.pair.bar_length_m += 0.1; // the lab's alone
    sim
}

#[test]
fn the_lab_s_config_gives_the_controller_the_node_and_parameters_the_lab_s_runs_get() {
    let sim = lab_config();
    let cfg = ControlConfig::from_toml_str(&toml::to_string(&sim).unwrap()).unwrap();
    assert_eq!(cfg.params, sim.episode.params);
    assert_eq!(cfg.node, sim.episode.node_config());
    assert_eq!(cfg.node.laser_mount, [0.25, -0.01, 0.02], "the laser where the lab mounts it");
    assert_ne!(cfg, ControlConfig::default(), "the file was read, not defaulted");
    // A lab file without [episode.sensors] mounts the laser where the lab's default does.
    let mut bare = toml::Table::new();
    bare.insert("episode".into(), toml::Value::Table(toml::from_str("[node]\nsensor_timeout_s = 0.4").unwrap()));
    let cfg = ControlConfig::from_toml_str(&toml::to_string(&bare).unwrap()).unwrap();
    assert_eq!(cfg.node, pia_control::NodeConfig { sensor_timeout_s: 0.4, ..SimConfig::default().episode.node_config() });
}

#[test]
fn the_controller_s_own_form_reads_back_what_was_written_and_refuses_what_it_does_not_know() {
    let sim = lab_config();
    let own = ControlConfig { params: sim.episode.params.clone(), node: sim.episode.node_config() };
    assert_eq!(ControlConfig::from_toml_str(&toml::to_string(&own).unwrap()).unwrap(), own);
    assert_eq!(ControlConfig::from_toml_str("").unwrap(), ControlConfig::default());
    for (text, says) in [
        ("[node]\nsensor_timeout = 0.3", "unknown field `sensor_timeout`"),
        ("[pair]\nbar_length_m = 1.0", "unknown field `pair`"),
        ("[episode.node]\nsensor_timout_s = 0.3", "unknown field `sensor_timout_s`"),
        ("[params.controller]\nrate_hz = -10.0", "rate_hz"),
        ("[episode.params.controller]\nv_lin_max = nan", "v_lin_max"),
        ("[node]\nask_threshold = \"high\"", "ask_threshold"),
        ("[episode]\n[node]\nsensor_timeout_s = 0.3", "not both"),
        ("not toml at all = = =", "expected"),
    ] {
        let e = ControlConfig::from_toml_str(text).expect_err(text).to_string();
        assert!(e.contains(says), "{text:?}: {e}");
    }
    assert!(matches!(ControlConfig::from_toml_str("[episode]\n[params]"), Err(ControlConfigError::Mixed(_))));
}

#[test]
fn pia_control_refuses_a_config_out_of_range_naming_the_file_before_it_joins_the_wire() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("lab.toml");
    std::fs::write(&f, "[episode.params.controller]\nv_lin_max = -1.0\n").unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_pia"))
        .args(["control", "--robot", "nobody", "--connect", "tcp/127.0.0.1:9", "--config", f.to_str().unwrap()])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains(&f.display().to_string()) && stderr.contains("v_lin_max"), "{stderr}");
}

#[test]
fn the_controller_config_docs_live_md_shows_is_read_as_it_says() {
    let page = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/live.md")).unwrap();
    let after = &page[page.find("in its own form").expect("the section")..];
    let block = after.split("```toml\n").nth(1).and_then(|b| b.split("```").next()).expect("a toml block");
    let cfg = ControlConfig::from_toml_str(block).unwrap();
    assert_eq!(cfg.params.controller.v_lin_max, 0.4);
    assert_eq!(cfg.node.laser_mount, [0.202, 0.0, 0.0]);
    assert_eq!(cfg.node.sensor_timeout_s, 0.3);
}
