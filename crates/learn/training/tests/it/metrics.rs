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

#[test]
fn the_figure_over_volunteers_weighs_runs_then_volunteers_equally() {
    use pia_training::{GroupedErrors, SelectBy};
    let mut g = GroupedErrors::default();
    // Volunteer a: a long run of 100 windows at 1 N and a short one of 1 window at 3 N
    // (their runs average 2 N); volunteer b: one window at 8 N.
    for _ in 0..100 {
        g.add(Some(("a", 0)), 1.0);
    }
    g.add(Some(("a", 5)), 3.0);
    g.add(Some(("b", 2)), 8.0);
    assert!((g.over_windows() - 111.0 / 102.0).abs() < 1e-12);
    // exp((ln 2 + ln 8) / 2) = 4.
    assert!((g.over_volunteers().unwrap() - 4.0).abs() < 1e-12);
    assert_eq!(g.figure(SelectBy::Windows).unwrap(), g.over_windows());
    assert_eq!(g.figure(SelectBy::Volunteers).unwrap(), g.over_volunteers().unwrap());
    // A perfect volunteer is floored, not −∞.
    g.add(Some(("c", 9)), 0.0);
    assert!(g.over_volunteers().unwrap() > 0.0);
    // A NaN error (a diverged model) makes the figure NaN, never the lowest.
    let mut nan = g.clone();
    nan.add(Some(("d", 11)), f64::NAN);
    assert!(nan.over_volunteers().unwrap().is_nan());
    // One window whose volunteer is unknown: no figure over volunteers, and selecting
    // by them is an error that says why.
    g.add(None, 1.0);
    assert_eq!(g.over_volunteers(), None);
    let e = g.figure(SelectBy::Volunteers).unwrap_err().to_string();
    assert!(e.contains("volunteer"), "{e}");
    assert!(GroupedErrors::default().over_volunteers().is_none());
}
