//! `pia evaluate`'s calibration adapts each run's covariances online, as the
//! service does: on a constructed case of two partners — one whose errors are three
//! times the predicted spread, one whose are a third of it — the model's one
//! covariance covers 0.23 and 1.0 of them, the adapted ones about 0.9 each.

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use pia_model::{HORIZON, ModelError, PAST, Prediction, Predictor, SCALARS, WindowBatch, region_bound};
use pia_training::{BatchBuffers, Split, TrainError, WindowSource, evaluate_adapted};

use crate::common;
use common::normal;

const CELLS: usize = 4;
/// Windows per run; run 0's errors have σ = 3 N, run 1's σ = 0.33 N.
const PER_RUN: usize = 1_500;
const SIGMA: [f64; 2] = [3.0, 1.0 / 3.0];

/// Two runs in the test split, each's windows in time order unless `reversed`
/// (run 0's then run backwards).
struct TwoPartners {
    reversed: bool,
}

impl WindowSource for TwoPartners {
    fn map_cells(&self) -> usize {
        CELLS
    }
    fn indices(&self, split: Split) -> Vec<usize> {
        match split {
            Split::Test => (0..2 * PER_RUN).collect(),
            _ => Vec::new(),
        }
    }
    fn fill(&self, windows: &[usize], buf: &mut BatchBuffers) -> Result<(), TrainError> {
        let b = windows.len();
        buf.batch = b;
        buf.maps = vec![0.0; b * PAST * CELLS * CELLS];
        buf.scalars = vec![0.0; b * PAST * SCALARS];
        buf.past_force = vec![0.0; b * PAST * 2];
        buf.future_velocity = vec![0.0; b * HORIZON * 2];
        buf.targets =
            windows.iter().flat_map(|&w| (0..HORIZON * 2).map(move |j| (SIGMA[w / PER_RUN] * normal(w, j)) as f32)).collect();
        Ok(())
    }
    fn stream_position(&self, w: usize) -> Option<(u32, u64)> {
        let (run, i) = (w / PER_RUN, (w % PER_RUN) as u64);
        let i = if self.reversed && run == 0 { PER_RUN as u64 - i } else { i };
        Some((run as u32, 100 + i))
    }
}

/// Predicts zero with covariance I at every step.
struct Unit;

impl Predictor for Unit {
    fn name(&self) -> &'static str {
        "unit"
    }
    fn predict(&self, batch: &WindowBatch<'_>) -> Result<Vec<Prediction>, ModelError> {
        let p = Prediction { force: [[0.0; 2]; HORIZON], velocity: None, covariance: Some([[1.0, 0.0, 1.0]; HORIZON]) };
        Ok(vec![p; batch.batch])
    }
    fn carries_covariance(&self) -> bool {
        true
    }
}

#[test]
fn each_run_is_calibrated_online_and_the_models_own_is_kept_beside() {
    let src = TwoPartners { reversed: false };
    let ev = evaluate_adapted(&src, Split::Test, &[&Unit], 1.0, 64, 0.1).unwrap();
    let c = &ev.calibration["unit"];
    assert_eq!((c.windows, c.adaptation_rate), (2 * PER_RUN, 0.1));
    // The model's covariance: P(χ²₂ ≤ 4.605 / σ²) per run, averaged.
    let want: f64 = SIGMA.iter().map(|s| 1.0 - (-region_bound(0.9) / (2.0 * s * s)).exp()).sum::<f64>() / 2.0;
    for (k, f) in c.fixed_coverage_90.iter().enumerate() {
        assert!((f - want).abs() < 0.03, "step {k}: fixed coverage {f} vs {want}");
    }
    // Adapted: each run near 90 %, so the pool is too, at every step, and the log
    // score is better than the model's own at every step.
    for (k, a) in c.coverage_90.iter().enumerate() {
        assert!((0.86..=0.94).contains(a), "step {k}: adapted coverage {a}");
        assert!(c.nll[k] < c.fixed_nll[k], "step {k}: nll {} vs fixed {}", c.nll[k], c.fixed_nll[k]);
    }
    // The point metrics are not touched by the calibration.
    let fixed = evaluate_adapted(&src, Split::Test, &[&Unit], 1.0, 64, 0.0).unwrap();
    assert_eq!(fixed.predictors["unit"].mae_n, ev.predictors["unit"].mae_n);
    // Rate 0: the model's own covariances, no `fixed_*` beside them.
    let f = &fixed.calibration["unit"];
    assert_eq!(f.coverage_90, c.fixed_coverage_90);
    assert!(f.fixed_coverage_90.is_empty() && f.adaptation_rate == 0.0);
    // Batching does not change what each prediction learnt from.
    let one = evaluate_adapted(&src, Split::Test, &[&Unit], 1.0, 7, 0.1).unwrap();
    assert_eq!(one.calibration["unit"].coverage_90, c.coverage_90);
}

#[test]
fn windows_out_of_time_order_are_an_error() {
    let e = evaluate_adapted(&TwoPartners { reversed: true }, Split::Test, &[&Unit], 1.0, 64, 0.1).unwrap_err();
    assert!(e.to_string().contains("not in time order"), "{e}");
}
