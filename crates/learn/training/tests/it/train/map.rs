//! The map's ablations on the synthetic task whose push only the map shows: the
//! network without the map, and its encoder pooled by region.

use burn::tensor::Device;
use pia_model::{Artifact, HORIZON, Predictor};
use pia_training::{BatchBuffers, Split, WindowSource, evaluate, train};

use super::{CELLS, HiddenPush, RNG, Synthetic, cfg, norm, tmp};

#[test]
fn without_the_map_the_network_cannot_see_what_only_the_map_says() {
    let _g = RNG.lock().unwrap_or_else(|e| e.into_inner());
    let src = HiddenPush(Synthetic { n: 400 });
    let device = Device::flex();
    let out_tmp = tmp("nomap");
    let out = out_tmp.path().join("out").to_path_buf();
    let mut c = cfg(20);
    c.model.map_input = false;
    train(&src, &norm(), 1, &c, &out, false, &device, &mut |_, _| {}).unwrap();
    let a = Artifact::load(&out, 1, &device).unwrap();
    assert!(!a.config.map_input && !a.predictor.model().reads_map());
    // Its predictions are the same with every grid emptied.
    let mut buf = BatchBuffers::default();
    src.fill(&[3, 8, 41, 77], &mut buf).unwrap();
    let with_maps = a.predictor.predict(&buf.view(CELLS)).unwrap();
    buf.maps.fill(0.0);
    assert_eq!(with_maps, a.predictor.predict(&buf.view(CELLS)).unwrap());
    // The future push's sign is in the map alone (a fair coin to anything else), so
    // the half of its 0.4–4 N the map model learns stays out of reach: the map model
    // of the test above gets under 0.7 × the ridge's error.
    let linear = a.linear.clone().unwrap();
    let preds: Vec<&dyn Predictor> = vec![&a.predictor, &linear];
    let ev = evaluate(&src, Split::Test, &preds, 1.0, 64).unwrap();
    let mae = |n: &str| ev.predictors[n].mae_n[HORIZON - 1];
    assert!(mae("cnn_lstm") > 0.85 * mae("linear"), "cnn {} vs linear {}", mae("cnn_lstm"), mae("linear"));
}

#[test]
fn a_map_pooled_by_region_learns_where_the_obstacle_is() {
    let _g = RNG.lock().unwrap_or_else(|e| e.into_inner());
    // The future push's sign is whether the obstacle cell is in the grid's top or bottom
    // half: where it is, not whether it is there. On the same 8 epochs the encoder pooled
    // into 2 × 2 regions (its whole 2 × 2 output on a 12-cell grid, top and bottom
    // apart) learns it, and global average pooling does not yet (measured 0.23 and 1.00
    // × the ridge's error at 1 s; the test above needs 20 epochs to find it globally).
    let src = HiddenPush(Synthetic { n: 400 });
    let device = Device::flex();
    let skill = |pool: usize| {
        let out_tmp = tmp("pool");
        let out = out_tmp.path().join("out").to_path_buf();
        let mut c = cfg(8);
        c.model.map_pool = pool;
        train(&src, &norm(), 1, &c, &out, false, &device, &mut |_, _| {}).unwrap();
        let a = Artifact::load(&out, 1, &device).unwrap();
        assert_eq!((a.config.map_pool, a.predictor.model().map_pool()), (pool, pool), "saved and loaded as trained");
        let linear = a.linear.clone().unwrap();
        let preds: Vec<&dyn Predictor> = vec![&a.predictor, &linear];
        let ev = evaluate(&src, Split::Test, &preds, 1.0, 64).unwrap();
        ev.predictors["cnn_lstm"].mae_n[HORIZON - 1] / ev.predictors["linear"].mae_n[HORIZON - 1]
    };
    let (pooled, global) = (skill(2), skill(1));
    assert!(pooled < 0.5 && global > 0.9, "pooled {pooled} vs global {global} × the ridge");
}

#[test]
fn sizes_the_network_cannot_be_built_with_are_an_error_not_a_panic() {
    let src = HiddenPush(Synthetic { n: 40 });
    for (what, change) in [
        ("map_pool 0", (|c: &mut pia_training::TrainConfig| c.model.map_pool = 0) as fn(&mut pia_training::TrainConfig)),
        ("map_pool finer than the encoder's output", |c| c.model.map_pool = 3),
        ("hidden 0", |c| c.model.hidden = 0),
    ] {
        let out_tmp = tmp("sizes");
        let mut c = cfg(1);
        change(&mut c);
        let e = train(&src, &norm(), 1, &c, &out_tmp.path().join("out"), false, &Device::flex(), &mut |_, _| {}).unwrap_err();
        assert!(e.to_string().contains("the model's sizes"), "{what}: {e}");
    }
}
