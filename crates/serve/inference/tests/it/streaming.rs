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
    predictor()
        .with_linear_base(LinearAr {
            weights,
            samples: 100,
            features: Default::default(),
            ridge: None,
            width: pia_model::SCALARS,
        })
        .unwrap()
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
        sp.push_frame("a", &FrameInput { stamp_ns: (k as u64 + 1) * 100_000_000, grid: &g, scalars: s, inputs: &[] }).unwrap();
        if k >= 5 {
            let (g, s) = frame(1, k);
            sp.push_frame("b", &FrameInput { stamp_ns: (k as u64 + 1) * 100_000_000, grid: &g, scalars: s, inputs: &[] })
                .unwrap();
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
        let full = p
            .predict(&WindowBatch {
                cells: None,
                batch: 1,
                map_cells: CELLS,
                maps: &maps,
                scalars: &scalars,
                width: pia_model::SCALARS,
                past_force: &past,
            })
            .unwrap();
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
    sp.push_frame("a", &FrameInput { stamp_ns: 200, grid: &g, scalars: s, inputs: &[] }).unwrap();
    let e = sp.push_frame("a", &FrameInput { stamp_ns: 100, grid: &g, scalars: s, inputs: &[] }).unwrap_err();
    assert!(matches!(e, InferenceError::OutOfOrder { .. }));
    let mut nan = s;
    nan[3] = f32::NAN;
    assert!(matches!(
        sp.push_frame("a", &FrameInput { stamp_ns: 300, grid: &g, scalars: nan, inputs: &[] }),
        Err(InferenceError::NotFinite { .. })
    ));
    assert!(matches!(
        sp.push_frame("a", &FrameInput { stamp_ns: 300, grid: &g[1..], scalars: s, inputs: &[] }),
        Err(InferenceError::GridSize { .. })
    ));
    assert_eq!(sp.stats().rejected, 3);
    assert_eq!(sp.stats().frames, 1);
    sp.push_frame("b", &FrameInput { stamp_ns: 5_000_000_000, grid: &g, scalars: s, inputs: &[] }).unwrap();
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
        dense.push_frame("a", &FrameInput { stamp_ns: t, grid: &g, scalars: s, inputs: &[] }).unwrap();
        let occupied: Vec<usize> = g.iter().enumerate().filter(|(_, v)| **v == 1.0).map(|(i, _)| i).collect();
        sparse.push_occupied("a", t, &occupied, s).unwrap();
    }
    assert_eq!(dense.predict(&["a"]).unwrap(), sparse.predict(&["a"]).unwrap());
    // A cell outside the grid is refused and counted, the window kept.
    let e = sparse.push_occupied("a", 3_000_000_000, &[CELLS * CELLS], [0.0; SCALARS]).unwrap_err();
    assert!(e.to_string().contains(&format!("{}", CELLS * CELLS)), "{e}");
    assert!(sparse.ready("a"));
}

/// A robot whose human pushes far from what the model predicts: its covariances
/// widen from its own misses, learnt only from truths already seen (a step's scale
/// moves only once a frame at that step's time has arrived); another robot's stay
/// the model's; a gap keeps the adaptation, a new run ([`StreamingPredictor::reset`])
/// starts from the model's again, and a rate of 0 never adapts.
#[test]
fn each_robots_covariance_adapts_to_its_own_misses_and_only_from_the_past() {
    let cov = [[0.5f32, 0.1, 0.4]; HORIZON];
    let p = predictor().with_fixed_covariance(cov).unwrap();
    let dt = 100_000_000u64;
    let run = |sp: &mut StreamingPredictor, robot: &str, push: f32, ticks: std::ops::Range<u64>| {
        let mut last = None;
        for k in ticks {
            let (g, mut s) = frame(0, k as usize);
            if push != 0.0 {
                // A push that grows by `push` every frame: each step's truth is
                // far outside a 0.5 N² region around a forecast from the past.
                s[pia_window::HUMAN_FORCE.start] = push * k as f32;
                s[pia_window::HUMAN_FORCE.start + 1] = -push * k as f32;
            }
            sp.push_frame(robot, &FrameInput { stamp_ns: (k + 1) * dt, grid: &g, scalars: s, inputs: &[] }).unwrap();
            last = sp.predict(&[robot]).unwrap().pop();
        }
        last
    };
    let mut sp = StreamingPredictor::new(p.clone(), CELLS);
    // 20 frames: the first prediction, at the model's own covariance.
    let first = run(&mut sp, "a", 10.0, 0..20).unwrap();
    assert_eq!(first.2.covariance.unwrap(), cov);
    // One frame later only step 0's truth has come: only its scale moved.
    run(&mut sp, "a", 10.0, 20..21);
    let s = sp.covariance_scale("a").unwrap();
    assert!(s[0] > 1.0 && s[1..].iter().all(|v| *v == 1.0), "{s:?}");
    // Ten seconds of misses: every step widened (to its limit), the covariance on
    // the wire with it.
    let last = run(&mut sp, "a", 10.0, 21..120).unwrap();
    let s = sp.covariance_scale("a").unwrap();
    assert!(s.iter().all(|v| (v.ln() - pia_model::ADAPTATION_LIMIT).abs() < 1e-9), "{s:?}");
    for (k, c) in last.2.covariance.unwrap().iter().enumerate() {
        assert!((f64::from(c[0]) / 0.5 - s[k]).abs() / s[k] < 0.2, "step {k}: {c:?} vs scale {}", s[k]);
    }
    // Robot b, pushing nothing, on the same service: its own scale.
    run(&mut sp, "b", 0.0, 0..25);
    assert!(sp.covariance_scale("b").unwrap()[0] < s[0]);
    // A gap restarts the window and keeps the adaptation; a new run does not.
    sp.forget("a");
    assert_eq!(sp.covariance_scale("a"), Some(s));
    sp.reset("a");
    assert_eq!(sp.covariance_scale("a"), None);
    let fresh = run(&mut sp, "a", 10.0, 200..220).unwrap();
    assert_eq!(fresh.2.covariance.unwrap(), cov);
    // A rate of 0: the model's covariance whatever happens.
    let mut fixed = StreamingPredictor::new(p, CELLS).with_adaptation_rate(0.0);
    let last = run(&mut fixed, "a", 10.0, 0..60).unwrap();
    assert_eq!(last.2.covariance.unwrap(), cov);
}
