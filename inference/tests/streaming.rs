//! The streaming predictor gives the same predictions as the full-window model,
//! batches robots independently, and rejects bad frames with a count.

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use burn::tensor::Device;
use pia_inference::{FrameInput, InferenceError, StreamingPredictor};
use pia_model::{
    CnnLstmConfig, CnnLstmPredictor, HORIZON, LINEAR_FEATURES, LinearAr, Normalisation, PAST, Predictor, SCALARS, WindowBatch,
};

const CELLS: usize = 16;

fn predictor() -> CnnLstmPredictor {
    let device = Device::flex();
    device.seed(9);
    let model = CnnLstmConfig::new().with_map_cells(CELLS).init(&device);
    let mut norm = Normalisation { mean: [0.5; SCALARS], std: [2.0; SCALARS], frames: 0 };
    norm.std[pia_window::HUMAN_FORCE].fill(3.0);
    CnnLstmPredictor::new(model, CELLS, norm, device)
}

fn frame(seed: usize, k: usize) -> (Vec<f32>, [f32; SCALARS]) {
    let grid = (0..CELLS * CELLS).map(|i| if (i + 3 * k + seed).is_multiple_of(11) { 1.0 } else { 0.0 }).collect();
    let mut s = [0.0; SCALARS];
    for (i, v) in s.iter_mut().enumerate() {
        *v = ((i + k + seed) % 7) as f32 - 3.0;
    }
    (grid, s)
}

/// The same network as a residual over a linear model (the training default).
fn predictor_over_linear() -> CnnLstmPredictor {
    let weights = (0..LINEAR_FEATURES * HORIZON * 2).map(|i| ((i % 13) as f64 - 6.0) * 0.02).collect();
    predictor().with_linear_base(LinearAr { weights, samples: 100 }).unwrap()
}

#[test]
fn streaming_equals_the_full_window_and_robots_batch_independently() {
    for p in [predictor(), predictor_over_linear()] {
        streaming_equals_the_full_window(p);
    }
}

fn streaming_equals_the_full_window(p: CnnLstmPredictor) {
    let mut sp = StreamingPredictor::new(p.clone(), CELLS);
    // 25 frames for robot a (the window slides), 20 for b.
    for k in 0..25 {
        let (g, s) = frame(0, k);
        sp.push_frame("a", &FrameInput { stamp_ns: (k as u64 + 1) * 100_000_000, grid: &g, scalars: s }).unwrap();
        if k >= 5 {
            let (g, s) = frame(1, k);
            sp.push_frame("b", &FrameInput { stamp_ns: (k as u64 + 1) * 100_000_000, grid: &g, scalars: s }).unwrap();
        }
        if k < 19 {
            assert!(sp.predict(&["a"]).unwrap().is_empty(), "no prediction before 20 frames");
        }
    }
    let both = sp.predict(&["a", "b", "nobody"]).unwrap();
    assert_eq!(both.len(), 2);
    // The full-window model on the same last 20 frames of each robot.
    for (robot, seed, first) in [("a", 0usize, 5usize), ("b", 1, 5)] {
        let mut maps = Vec::new();
        let mut scalars = Vec::new();
        let mut past = Vec::new();
        for k in first..first + PAST {
            let (g, s) = frame(seed, k);
            maps.extend(g);
            scalars.extend(p.norm().apply(&s));
            past.extend([s[0], s[1]]);
        }
        let full =
            p.predict(&WindowBatch { batch: 1, map_cells: CELLS, maps: &maps, scalars: &scalars, past_force: &past }).unwrap();
        let got = &both.iter().find(|(r, _, _)| r == robot).unwrap().2;
        for k in 0..10 {
            for d in 0..2 {
                assert!(
                    (got.force[k][d] - full[0].force[k][d]).abs() < 1e-4,
                    "{robot} step {k}: {:?} vs {:?}",
                    got.force[k],
                    full[0].force[k]
                );
            }
        }
    }
    // Batched alone or together: the same prediction.
    let alone = sp.predict(&["b"]).unwrap();
    assert_eq!(alone[0].2, both.iter().find(|(r, _, _)| r == "b").unwrap().2);
    assert_eq!(sp.stats().frames, 45);
}

#[test]
fn bad_frames_are_rejected_and_counted_and_quiet_robots_forgotten() {
    let mut sp = StreamingPredictor::new(predictor(), CELLS);
    let (g, s) = frame(0, 0);
    sp.push_frame("a", &FrameInput { stamp_ns: 200, grid: &g, scalars: s }).unwrap();
    let e = sp.push_frame("a", &FrameInput { stamp_ns: 100, grid: &g, scalars: s }).unwrap_err();
    assert!(matches!(e, InferenceError::OutOfOrder { .. }));
    let mut nan = s;
    nan[3] = f32::NAN;
    assert!(matches!(
        sp.push_frame("a", &FrameInput { stamp_ns: 300, grid: &g, scalars: nan }),
        Err(InferenceError::NotFinite { .. })
    ));
    assert!(matches!(
        sp.push_frame("a", &FrameInput { stamp_ns: 300, grid: &g[1..], scalars: s }),
        Err(InferenceError::GridSize { .. })
    ));
    assert_eq!(sp.stats().rejected, 3);
    assert_eq!(sp.stats().frames, 1);
    sp.push_frame("b", &FrameInput { stamp_ns: 5_000_000_000, grid: &g, scalars: s }).unwrap();
    assert_eq!(sp.forget_quiet(5_100_000_000, 2_000_000_000), vec!["a".to_string()]);
    assert_eq!(sp.robots(), vec!["b".to_string()]);
}

#[test]
fn frames_given_as_occupied_cells_predict_as_dense_grids() {
    // One network for both (the backend's RNG is process-global: tests in parallel
    // would draw two different ones).
    let p = predictor();
    let mut dense = StreamingPredictor::new(p.clone(), CELLS);
    let mut sparse = StreamingPredictor::new(p, CELLS);
    for k in 0..20 {
        let (g, s) = frame(0, k);
        let t = (k as u64 + 1) * 100_000_000;
        dense.push_frame("a", &FrameInput { stamp_ns: t, grid: &g, scalars: s }).unwrap();
        let occupied: Vec<usize> = g.iter().enumerate().filter(|(_, v)| **v == 1.0).map(|(i, _)| i).collect();
        sparse.push_occupied("a", t, &occupied, s).unwrap();
    }
    assert_eq!(dense.predict(&["a"]).unwrap(), sparse.predict(&["a"]).unwrap());
    // A cell outside the grid is refused and counted, the window kept.
    let e = sparse.push_occupied("a", 3_000_000_000, &[CELLS * CELLS], [0.0; SCALARS]).unwrap_err();
    assert!(e.to_string().contains(&format!("{}", CELLS * CELLS)), "{e}");
    assert!(sparse.ready("a"));
}
