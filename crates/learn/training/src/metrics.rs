//! Per-horizon error measures of force predictions (the `evaluation.json` contract).

use std::collections::BTreeMap;

use pia_model::{HORIZON, Prediction};
use serde::{Deserialize, Serialize};

use crate::error::TrainError;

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
                let e = step_error(p, targets, i, k);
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

/// What the validation statistic that picks the kept epoch and the ridge's λ weighs.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum SelectBy {
    /// The MAE at 1 s over the validation windows: a long run's windows outweigh a
    /// short one's, and a volunteer with large errors outweighs the rest.
    Windows,
    /// The verdict's own statistic (the default): each run's MAE at 1 s over its
    /// windows, a volunteer's runs averaged (weighted equally), the geometric mean over
    /// volunteers. Of two models, the one it ranks lower has the positive skill `pia
    /// evaluate` reports over the same volunteers.
    #[default]
    Volunteers,
}

/// Errors at one horizon step, window by window, grouped by run and the run's
/// volunteer: the figure over windows and the figure over volunteers.
#[derive(Debug, Clone, Default)]
pub struct GroupedErrors {
    /// Per run: its volunteer, the sum of its windows' errors, its windows.
    runs: BTreeMap<u32, (String, f64, usize)>,
    sum: f64,
    windows: usize,
    ungrouped: usize,
}

impl GroupedErrors {
    /// Adds one window's error [N] with its `(volunteer, run)`; `None`: a window whose
    /// volunteer is unknown (it counts over windows only, and the figure over
    /// volunteers is then not defined).
    pub fn add(&mut self, group: Option<(&str, u32)>, error_n: f64) {
        self.sum += error_n;
        self.windows += 1;
        match group {
            Some((volunteer, run)) => {
                let e = self.runs.entry(run).or_insert_with(|| (volunteer.to_owned(), 0.0, 0));
                e.1 += error_n;
                e.2 += 1;
            }
            None => self.ungrouped += 1,
        }
    }

    /// The mean over windows [N] (NaN with none).
    pub fn over_windows(&self) -> f64 {
        if self.windows == 0 { f64::NAN } else { self.sum / self.windows as f64 }
    }

    /// The geometric mean over volunteers of each volunteer's mean over their runs of
    /// the run's mean error [N]; `None` with no windows or one whose volunteer is
    /// unknown. A volunteer served perfectly counts as 1 µN, not as −∞; a NaN error
    /// makes the figure NaN (never the best).
    pub fn over_volunteers(&self) -> Option<f64> {
        if self.ungrouped > 0 || self.runs.is_empty() {
            return None;
        }
        let mut volunteers: BTreeMap<&str, (f64, usize)> = BTreeMap::new();
        for (volunteer, sum, n) in self.runs.values() {
            let v = volunteers.entry(volunteer.as_str()).or_default();
            v.0 += sum / *n as f64;
            v.1 += 1;
        }
        let ln: f64 = volunteers
            .values()
            .map(|(s, runs)| s / *runs as f64)
            .map(|m| if m.is_nan() { f64::NAN } else { m.max(1e-6).ln() })
            .sum();
        Some((ln / volunteers.len() as f64).exp())
    }

    /// The figure `by` names.
    ///
    /// # Errors
    /// [`TrainError::Data`] for [`SelectBy::Volunteers`] when a window's volunteer is unknown.
    pub fn figure(&self, by: SelectBy) -> Result<f64, TrainError> {
        match by {
            SelectBy::Windows => Ok(self.over_windows()),
            SelectBy::Volunteers => self.over_volunteers().ok_or_else(|| {
                TrainError::Data(
                    "selecting by volunteers needs every validation window's volunteer and run, which the windows do not give"
                        .into(),
                )
            }),
        }
    }
}

/// The Euclidean norm of window `i`'s force error at horizon step `k` [N]
/// (`targets` as in [`MetricsAccumulator::add`]).
pub fn step_error(p: &Prediction, targets: &[f32], i: usize, k: usize) -> f64 {
    let t = (i * HORIZON + k) * 2;
    f64::from(p.force[k][0] - targets[t]).hypot(f64::from(p.force[k][1] - targets[t + 1]))
}
