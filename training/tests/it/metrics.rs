//! The per-horizon metrics, by hand.

use pia_model::{HORIZON, Prediction};
use pia_training::MetricsAccumulator;

#[test]
fn by_hand() {
    // One window: prediction (3, 0) everywhere, truth (0, 4) at every step:
    // error norm = 5 N, direction 90°.
    let p = Prediction { force: [[3.0, 0.0]; HORIZON], velocity: None, covariance: None };
    let t: Vec<f32> = (0..HORIZON).flat_map(|_| [0.0, 4.0]).collect();
    let mut a = MetricsAccumulator::new(5.0);
    a.add(std::slice::from_ref(&p), &t);
    // a second, perfect window
    let p2 = Prediction { force: [[0.0, 4.0]; HORIZON], velocity: None, covariance: None };
    a.add(&[p2], &t);
    let m = a.finish();
    assert!((m.mae_n[0] - 2.5).abs() < 1e-12); // (5 + 0) / 2
    assert!((m.rmse_n[9] - (25.0f64 / 2.0).sqrt()).abs() < 1e-12);
    assert!((m.direction_err_deg[3] - 45.0).abs() < 1e-9); // (90 + 0) / 2
    assert_eq!(m.success_rate[0], 1.0); // 5 ≤ 5 and 0 ≤ 5
    let mut b = MetricsAccumulator::new(4.9);
    b.add(&[p], &t);
    assert_eq!(b.finish().success_rate[0], 0.0);
}
