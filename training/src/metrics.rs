//! Per-horizon error measures of force predictions (the `evaluation.json` contract).

use pia_model::{HORIZON, Prediction};
use serde::{Deserialize, Serialize};

/// Below this true-force magnitude the direction error is not defined [N].
pub const DIRECTION_MIN_N: f32 = 1.0;

/// One predictor's measures, one value per horizon step (0.1 s … 1.0 s).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HorizonMetrics {
    /// Mean absolute error of the force, the Euclidean norm of the 2-D error [N].
    pub mae_n: Vec<f64>,
    /// Root mean square of that norm [N].
    pub rmse_n: Vec<f64>,
    /// Mean angle between predicted and true force [deg] (steps where |true| ≥ 1 N).
    pub direction_err_deg: Vec<f64>,
    /// Fraction of windows whose error norm is within the tolerance.
    pub success_rate: Vec<f64>,
}

/// Accumulates errors window by window.
#[derive(Debug, Clone)]
pub struct MetricsAccumulator {
    tolerance_n: f64,
    n: usize,
    abs: [f64; HORIZON],
    sq: [f64; HORIZON],
    dir: [f64; HORIZON],
    dir_n: [usize; HORIZON],
    ok: [usize; HORIZON],
}

impl MetricsAccumulator {
    /// A new accumulator with the success tolerance [N].
    pub fn new(tolerance_n: f64) -> Self {
        Self {
            tolerance_n,
            n: 0,
            abs: [0.0; HORIZON],
            sq: [0.0; HORIZON],
            dir: [0.0; HORIZON],
            dir_n: [0; HORIZON],
            ok: [0; HORIZON],
        }
    }

    /// Adds predictions and their targets `B × 10 × 2` [N].
    pub fn add(&mut self, preds: &[Prediction], targets: &[f32]) {
        for (i, p) in preds.iter().enumerate() {
            for k in 0..HORIZON {
                let t = [targets[(i * HORIZON + k) * 2], targets[(i * HORIZON + k) * 2 + 1]];
                let e = (f64::from(p.force[k][0] - t[0])).hypot(f64::from(p.force[k][1] - t[1]));
                self.abs[k] += e;
                self.sq[k] += e * e;
                if e <= self.tolerance_n {
                    self.ok[k] += 1;
                }
                let tn = t[0].hypot(t[1]);
                let pn = p.force[k][0].hypot(p.force[k][1]);
                if tn >= DIRECTION_MIN_N && pn > 1e-6 {
                    let cos = (f64::from(p.force[k][0] * t[0] + p.force[k][1] * t[1]) / (f64::from(tn) * f64::from(pn)))
                        .clamp(-1.0, 1.0);
                    self.dir[k] += cos.acos().to_degrees();
                    self.dir_n[k] += 1;
                }
            }
            self.n += 1;
        }
    }

    /// Windows added.
    pub fn windows(&self) -> usize {
        self.n
    }

    /// The measures.
    pub fn finish(&self) -> HorizonMetrics {
        let n = self.n.max(1) as f64;
        HorizonMetrics {
            mae_n: self.abs.iter().map(|a| a / n).collect(),
            rmse_n: self.sq.iter().map(|s| (s / n).sqrt()).collect(),
            direction_err_deg: self
                .dir
                .iter()
                .zip(&self.dir_n)
                .map(|(d, c)| if *c > 0 { d / *c as f64 } else { f64::NAN })
                .collect(),
            success_rate: self.ok.iter().map(|o| *o as f64 / n).collect(),
        }
    }
}
