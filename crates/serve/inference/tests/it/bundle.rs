//! A model folder: the window manifest beside it gives the frame; a bad one is refused with the reason.

use std::path::Path;

use burn::tensor::Device;
use pia_inference::{Bundle, BundleError};
use pia_model::{Artifact, CnnLstmConfig};
use pia_window::{DATASET_MANIFEST_FILE, TargetFrame, WindowConfig};

use std::error::Error as _;

fn saved(dir: &Path) {
    let device = Device::flex();
    let a = Artifact::untrained(CnnLstmConfig::new().with_map_cells(20), "b", pia_window::LAYOUT_VERSION, &device);
    let model = a.predictor.model().clone();
    Artifact::save(dir, &model, &a.config, &a.meta, None).expect("save");
}

#[test]
fn the_manifest_beside_the_model_gives_the_window_config() {
    let tmp = std::env::temp_dir().join(format!("pia-bundle-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&tmp);
    let device = Device::flex();
    assert!(matches!(Bundle::load(&tmp, &device), Err(BundleError::Missing(_))));
    saved(&tmp);
    let b = Bundle::load(&tmp, &device).expect("no manifest");
    // A folder that does not say holds a model of the only targets before the key: own.
    let own = WindowConfig { target_frame: TargetFrame::Own, ..WindowConfig::default() };
    assert_eq!((b.window.clone(), b.manifest.clone()), (own, None));
    let m = tmp.join(DATASET_MANIFEST_FILE);
    std::fs::write(&m, r#"{"layout_version": 2, "config": {"map_cells": 20, "map_resolution_m": 0.25}}"#).expect("write");
    let b = Bundle::load(&tmp, &device).expect("manifest");
    assert_eq!((b.window.map_cells, b.window.map_resolution_m, b.manifest), (20, 0.25, Some(m.clone())));
    assert_eq!(b.window.target_frame, TargetFrame::Own, "a manifest written before the key existed");
    std::fs::write(&m, r#"{"layout_version": 2, "config": {"target_frame": "at_t"}}"#).expect("write");
    assert_eq!(Bundle::load(&tmp, &device).expect("at t").window.target_frame, TargetFrame::AtT);
    for (text, needle) in [
        (r#"{"layout_version": 1, "config": {}}"#, "window layout 1"),
        (r#"{"layout_version": 2}"#, "no `config`"),
        (r#"{"config": {"map_cells": "many"}}"#, "its `config`"),
        ("{", "not JSON"),
    ] {
        std::fs::write(&m, text).expect("write");
        let e = Bundle::load(&tmp, &device).expect_err(text);
        assert!(e.to_string().contains(needle), "{text}: {e}");
    }
    std::fs::remove_file(tmp.join("artifact.json")).expect("rm");
    let e = Bundle::load(&tmp, &device).expect_err("no artifact");
    assert!(e.source().is_some_and(|s| s.to_string().contains("artifact.json")), "{e}: {:?}", e.source());
    std::fs::remove_dir_all(&tmp).expect("clean");
}
