//! Calibration of probabilistic force predictions: the `calibration` object of
//! `evaluation.json`.
//!
//! A prediction with a covariance is a Gaussian per horizon step. For a true force at
//! squared Mahalanobis distance `d²` from the predicted mean, the smallest
//! highest-density region that holds it has probability `1 − exp(−d²/2)` (the χ² law
//! with two degrees of freedom), so the truth lies inside the `p` region when
//! `d² ≤ −2 ln(1 − p)`; inside the 90 % region when `d² ≤ 4.605`.

pub use pia_model::mahalanobis2;
use pia_model::{
    Calibrated, CoverageScaleFit, HORIZON, Prediction, Predictor, ResidualCovarianceFit, StepCovariance, StepScale, region_bound,
    residuals, scale_covariance,
};
use serde::{Deserialize, Serialize};

use crate::error::TrainError;
use crate::source::{BatchBuffers, Split, WindowSource};

/// Nominal levels of the reliability curve.
pub const LEVELS: [f64; 11] = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 0.95, 0.99];

/// One predictor's calibration on a split.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    /// Per step, the fraction of windows whose true force lies inside the predicted
    /// 90 % region (well calibrated: 0.90).
    pub coverage_90: Vec<f64>,
    /// Per step, the mean negative log-likelihood of the true force under the
    /// predicted Gaussian [nats; the density in N⁻²]: lower is better, and it
    /// punishes both overconfidence and vagueness (a proper scoring rule).
    pub nll: Vec<f64>,
    /// The reliability curve's nominal levels ([`LEVELS`]).
    pub levels: Vec<f64>,
    /// The observed coverage at each level, every step pooled.
    pub coverage: Vec<f64>,
    /// Windows whose prediction carried a usable covariance.
    pub windows: usize,
    /// Windows whose covariance was not finite or not positive definite: counted
    /// here, left out of the measures.
    pub invalid: usize,
    /// The learning rate of the online calibration per run these measures are of
    /// (`pia_model::AdaptiveScale`; 0: the predictor's own covariances).
    #[serde(default)]
    pub adaptation_rate: f64,
    /// Per step, `coverage_90` of the same predictions before the online
    /// calibration (the model's own covariance; empty when not adapted).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub fixed_coverage_90: Vec<f64>,
    /// Per step, `nll` before the online calibration (empty when not adapted).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub fixed_nll: Vec<f64>,
}

/// Accumulates calibration window by window.
#[derive(Debug, Clone, Default)]
pub struct CalibrationAccumulator {
    n: usize,
    invalid: usize,
    inside_90: [usize; HORIZON],
    nll: [f64; HORIZON],
    inside: [usize; LEVELS.len()],
}

impl CalibrationAccumulator {
    /// Adds predictions and their targets `B × 10 × 2` [N]; predictions without a
    /// covariance are not counted.
    pub fn add(&mut self, preds: &[Prediction], targets: &[f32]) {
        let bound = region_bound;
        for (i, p) in preds.iter().enumerate() {
            let Some(cov) = &p.covariance else { continue };
            let Some(t) = targets.get(i * HORIZON * 2..(i + 1) * HORIZON * 2) else { continue };
            let steps: Option<Vec<(f64, f64)>> = residuals(p, t).iter().zip(cov).map(|(e, c)| mahalanobis2(*e, *c)).collect();
            let Some(steps) = steps else {
                self.invalid += 1;
                continue;
            };
            for (k, (d2, ln_det)) in steps.into_iter().enumerate() {
                if d2 <= bound(0.9) {
                    self.inside_90[k] += 1;
                }
                self.nll[k] += 0.5 * d2 + 0.5 * ln_det + (2.0 * std::f64::consts::PI).ln();
                for (c, level) in self.inside.iter_mut().zip(LEVELS) {
                    if d2 <= bound(level) {
                        *c += 1;
                    }
                }
            }
            self.n += 1;
        }
    }

    /// The measures, or `None` when no prediction carried a usable covariance.
    pub fn finish(&self) -> Option<Calibration> {
        if self.n == 0 && self.invalid == 0 {
            return None;
        }
        let n = self.n.max(1) as f64;
        Some(Calibration {
            coverage_90: self.inside_90.iter().map(|c| *c as f64 / n).collect(),
            nll: self.nll.iter().map(|s| if self.n > 0 { s / n } else { f64::NAN }).collect(),
            levels: LEVELS.to_vec(),
            coverage: self.inside.iter().map(|c| *c as f64 / (n * HORIZON as f64)).collect(),
            windows: self.n,
            invalid: self.invalid,
            adaptation_rate: 0.0,
            fixed_coverage_90: Vec::new(),
            fixed_nll: Vec::new(),
        })
    }
}

/// The covariance per step of `predictor`'s residuals on windows `idx`, with a floor
/// of 0.01 N², scaled by [`fit_scale`] on the same windows so that its 90 % region
/// holds 90 % of them: a fixed Gaussian fitted to heavy-tailed errors by their second
/// moment alone over-covers (measured: 0.95–0.99 at 90 %).
pub fn fit_covariance(
    src: &dyn WindowSource,
    idx: &[usize],
    predictor: &dyn Predictor,
    batch: usize,
) -> Result<StepCovariance, TrainError> {
    if idx.is_empty() {
        return Err(TrainError::Data("no windows to calibrate on".into()));
    }
    // One pass: the residuals are kept, and the scale is fitted on them under the
    // covariance they gave (not by predicting every window again).
    let mut fit = ResidualCovarianceFit::default();
    let mut kept = Vec::with_capacity(idx.len());
    let mut buf = BatchBuffers::default();
    for chunk in idx.chunks(batch.max(1)) {
        src.fill(chunk, &mut buf)?;
        for (i, p) in predictor.predict(&buf.view(src.map_cells()))?.iter().enumerate() {
            let Some(t) = buf.targets.get(i * HORIZON * 2..(i + 1) * HORIZON * 2) else {
                return Err(TrainError::Data(format!("{} targets for a batch of {}", buf.targets.len(), chunk.len())));
            };
            let e = residuals(p, t);
            fit.add_residuals(&e)?;
            kept.push(e);
        }
    }
    let mut cov = fit.finish(0.01)?;
    let mut scale = CoverageScaleFit::default();
    kept.iter().for_each(|e| scale.add_residuals(e, &cov));
    scale_covariance(&mut cov, &scale.finish(0.9)?);
    Ok(cov)
}

/// The windows a calibration judged on `evaluated` is fitted on: every volunteer of
/// the training and validation splits but `evaluated`'s, never the test split's.
/// Pooled, not the validation split alone: with the two volunteers a small study
/// holds out for it, the volunteers' differences outweighed the training split's
/// in-sample optimism (measured on the quick start: the uncertainty head scaled on
/// validation alone covered 0.65–0.975 of the test volunteers at 90 %, NLL 4.65 at
/// 1 s; unscaled, 0.86–0.99 and 4.06).
pub fn calibration_windows(src: &dyn WindowSource, evaluated: Split) -> Vec<usize> {
    [Split::Train, Split::Val].into_iter().filter(|s| *s != evaluated).flat_map(|s| src.indices(s)).collect()
}

/// The factor per step that makes `predictor`'s 90 % regions hold 90 % of windows
/// `idx` ([`CoverageScaleFit`]); every prediction must carry a covariance.
pub fn fit_scale(
    src: &dyn WindowSource,
    idx: &[usize],
    predictor: &dyn Predictor,
    batch: usize,
) -> Result<StepScale, TrainError> {
    let mut fit = CoverageScaleFit::default();
    let mut buf = BatchBuffers::default();
    for chunk in idx.chunks(batch.max(1)) {
        src.fill(chunk, &mut buf)?;
        fit.add(&predictor.predict(&buf.view(src.map_cells()))?, &buf.targets)?;
    }
    if fit.skipped() > 0 {
        return Err(TrainError::Data(format!(
            "{} of {} windows gave no usable covariance to calibrate",
            fit.skipped(),
            fit.skipped() + fit.windows()
        )));
    }
    Ok(fit.finish(0.9)?)
}

/// Each of `points` as a Gaussian per step ([`Calibrated`]) with the covariance of
/// its residuals on [`calibration_windows`] (never on `evaluated`, the split the
/// result will be judged on); a predictor that carries its own covariance (a trained
/// model's calibration) is left as it is. `None` when there are no such windows.
pub fn calibrate<'a>(
    src: &dyn WindowSource,
    evaluated: Split,
    points: &[&'a dyn Predictor],
    batch: usize,
) -> Result<Option<Vec<Calibrated<'a>>>, TrainError> {
    let idx = calibration_windows(src, evaluated);
    if idx.is_empty() {
        return Ok(None);
    }
    let calibrated = points
        .iter()
        .map(|p| match p.carries_covariance() {
            true => Ok(Calibrated::own(*p)),
            false => Ok(Calibrated::new(*p, fit_covariance(src, &idx, *p, batch)?)?),
        })
        .collect::<Result<Vec<_>, TrainError>>()?;
    Ok(Some(calibrated))
}
