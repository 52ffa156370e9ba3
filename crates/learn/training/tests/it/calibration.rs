//! Calibration of probabilistic predictions: coverage at each level, by hand and on Gaussian errors.

use pia_model::{HORIZON, Prediction};
use pia_training::*;

fn pred(cov: [f32; 3]) -> Prediction {
    Prediction { force: [[1.0, -1.0]; HORIZON], velocity: None, covariance: Some([cov; HORIZON]) }
}

#[test]
fn by_hand() {
    // Σ = diag(4, 1): the truth (1 + 4, −1) is at d² = 16/4 = 4 (inside 90 %:
    // 4 ≤ 4.605), (1, −1 + 2.2) at d² = 4.84 (outside).
    let t_in: Vec<f32> = (0..HORIZON).flat_map(|_| [5.0, -1.0]).collect();
    let t_out: Vec<f32> = (0..HORIZON).flat_map(|_| [1.0, 1.2]).collect();
    let mut a = CalibrationAccumulator::default();
    a.add(&[pred([4.0, 0.0, 1.0])], &t_in);
    a.add(&[pred([4.0, 0.0, 1.0])], &t_out);
    let c = a.finish().unwrap();
    assert_eq!(c.windows, 2);
    assert_eq!(c.coverage_90, vec![0.5; HORIZON]);
    // NLL = ½ d² + ½ ln 4 + ln 2π, averaged over d² = 4 and 4.84.
    let want = 0.5 * (4.0 + 4.84) / 2.0 + 0.5 * 4f64.ln() + (2.0 * std::f64::consts::PI).ln();
    assert!((c.nll[3] - want).abs() < 1e-5, "{} vs {want}", c.nll[3]);
    // Level 0.8 (d² ≤ 3.22): neither; level 0.95 (d² ≤ 5.99): both.
    assert_eq!(c.coverage[7], 0.0);
    assert_eq!(c.coverage[9], 1.0);
    // A correlated covariance: [[2, 1], [1, 2]], e = (1, 1) → d² = 2/3.
    let (d2, ln_det) = mahalanobis2([1.0, 1.0], [2.0, 1.0, 2.0]).unwrap();
    assert!((d2 - 2.0 / 3.0).abs() < 1e-12 && (ln_det - 3f64.ln()).abs() < 1e-12);
}

#[test]
fn gaussian_errors_are_covered_at_their_levels() {
    // Errors drawn from the predicted Gaussian itself: coverage ≈ nominal at
    // every level, and the NLL ≈ its expectation 1 + ½ ln det Σ + ln 2π.
    let (xx, xy, yy) = (4.0f64, 1.2f64, 1.0f64);
    let l11 = xx.sqrt();
    let l21 = xy / l11;
    let l22 = (yy - l21 * l21).sqrt();
    let mut s = 99u64;
    let mut uniform = || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((s >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    };
    let mut a = CalibrationAccumulator::default();
    let n = 20_000;
    for _ in 0..n {
        let mut t = Vec::with_capacity(HORIZON * 2);
        for _ in 0..HORIZON {
            let (u1, u2) = (uniform(), uniform());
            let r = (-2.0 * u1.ln()).sqrt();
            let (z1, z2) = (r * (std::f64::consts::TAU * u2).cos(), r * (std::f64::consts::TAU * u2).sin());
            t.push((1.0 + l11 * z1) as f32);
            t.push((-1.0 + l21 * z1 + l22 * z2) as f32);
        }
        a.add(&[pred([xx as f32, xy as f32, yy as f32])], &t);
    }
    let c = a.finish().unwrap();
    for cov in &c.coverage_90 {
        assert!((cov - 0.9).abs() < 0.01, "coverage_90 {cov}");
    }
    for (level, cov) in c.levels.iter().zip(&c.coverage) {
        assert!((cov - level).abs() < 0.01, "level {level}: {cov}");
    }
    let want = 1.0 + 0.5 * (xx * yy - xy * xy).ln() + (2.0 * std::f64::consts::PI).ln();
    for nll in &c.nll {
        assert!((nll - want).abs() < 0.03, "nll {nll} vs {want}");
    }
    // A covariance that is too small is overconfident: coverage falls.
    let mut b = CalibrationAccumulator::default();
    let t: Vec<f32> = (0..HORIZON).flat_map(|_| [3.0, -1.0]).collect();
    b.add(&[pred([1.0, 0.0, 1.0])], &t); // d² = 4: inside
    b.add(&[pred([0.25, 0.0, 0.25])], &t); // d² = 16: outside
    assert_eq!(b.finish().unwrap().coverage_90[0], 0.5);
}

#[test]
fn unusable_covariances_are_counted_and_point_predictions_ignored() {
    let t: Vec<f32> = vec![0.0; HORIZON * 2];
    let mut a = CalibrationAccumulator::default();
    a.add(&[Prediction { force: [[0.0; 2]; HORIZON], velocity: None, covariance: None }], &t);
    assert!(a.finish().is_none(), "a point predictor has no calibration");
    a.add(&[pred([1.0, 2.0, 1.0])], &t); // not positive definite
    a.add(&[pred([f32::NAN, 0.0, 1.0])], &t);
    a.add(&[pred([1.0, 0.0, 1.0])], &t);
    let c = a.finish().unwrap();
    assert_eq!((c.windows, c.invalid), (1, 2));
    assert_eq!(c.coverage_90[0], 1.0);
}
