//! A point predictor made probabilistic: a Gaussian per horizon step centred on its
//! prediction, whose covariance is the second moment of its residuals on held-out
//! windows. The baselines get their uncertainty this way, so that they and the
//! CNN-LSTM are compared on the same calibration measures.

use crate::error::ModelError;
use crate::predictor::{HORIZON, Prediction, Predictor, WindowBatch};

/// A covariance per horizon step, `[xx, xy, yy]` [N²].
pub type StepCovariance = [[f32; 3]; HORIZON];

/// A factor per horizon step that a covariance is multiplied by.
pub type StepScale = [f32; HORIZON];

/// The squared Mahalanobis distance bound of the `p` region of a 2-D Gaussian
/// (χ² with two degrees of freedom): `−2 ln(1 − p)`; 4.605 for 90 %.
pub fn region_bound(p: f64) -> f64 {
    -2.0 * (1.0 - p).ln()
}

/// `d²` and `ln det` of error `e` under covariance `[xx, xy, yy]`; `None` when the
/// covariance is not positive definite or a value is not finite.
pub fn mahalanobis2(e: [f64; 2], c: [f32; 3]) -> Option<(f64, f64)> {
    let [xx, xy, yy] = c.map(f64::from);
    let det = xx * yy - xy * xy;
    if !(xx > 0.0 && yy > 0.0 && det > 0.0 && det.is_finite() && e.iter().all(|v| v.is_finite())) {
        return None;
    }
    let d2 = (yy * e[0] * e[0] - 2.0 * xy * e[0] * e[1] + xx * e[1] * e[1]) / det;
    Some((d2, det.ln()))
}

/// Targets `B × 10 × 2` for `B` predictions, or the error that says they are not.
fn check_targets(preds: &[Prediction], targets: &[f32]) -> Result<(), ModelError> {
    if targets.len() == preds.len() * HORIZON * 2 {
        return Ok(());
    }
    Err(ModelError::Shape(format!(
        "{} target values for {} predictions (expected {})",
        targets.len(),
        preds.len(),
        preds.len() * HORIZON * 2
    )))
}

/// The residuals `truth − prediction` per step of one window, from its targets
/// `10 × 2` [N].
pub fn residuals(p: &Prediction, targets: &[f32]) -> [[f64; 2]; HORIZON] {
    std::array::from_fn(|k| [0, 1].map(|d| f64::from(targets[k * 2 + d]) - f64::from(p.force[k][d])))
}

/// Multiplies each step's covariance by its factor.
pub fn scale_covariance(cov: &mut StepCovariance, scale: &StepScale) {
    for (c, s) in cov.iter_mut().zip(scale) {
        for v in c.iter_mut() {
            *v *= s;
        }
    }
}

/// Fits the factor per step that makes a predictor's `level` regions hold exactly
/// that fraction of held-out windows (split conformal calibration of the region's
/// size; the shape and the window-to-window spread of each covariance stay the
/// predictor's own). With `d²` the squared Mahalanobis distance of each truth under
/// its predicted covariance, the factor is the `⌈(n + 1)·level⌉`-th smallest `d²`
/// over the χ² bound of `level`.
#[derive(Debug, Clone, Default)]
pub struct CoverageScaleFit {
    d2: [Vec<f64>; HORIZON],
    skipped: usize,
}

impl CoverageScaleFit {
    /// Adds predictions and their targets `B × 10 × 2` [N]. A prediction without a
    /// usable covariance (none, or not positive definite at a step), or a target
    /// that is not finite, is skipped and counted.
    pub fn add(&mut self, preds: &[Prediction], targets: &[f32]) -> Result<(), ModelError> {
        check_targets(preds, targets)?;
        for (i, p) in preds.iter().enumerate() {
            match &p.covariance {
                Some(cov) => self.add_residuals(&residuals(p, &targets[i * HORIZON * 2..(i + 1) * HORIZON * 2]), cov),
                None => self.skipped += 1,
            }
        }
        Ok(())
    }

    /// Adds one window's residuals under covariance `cov` (skipped and counted when a
    /// step's covariance is not positive definite or a value is not finite).
    pub fn add_residuals(&mut self, e: &[[f64; 2]; HORIZON], cov: &StepCovariance) {
        let steps: Option<Vec<f64>> = e.iter().zip(cov).map(|(e, c)| mahalanobis2(*e, *c).map(|(d2, _)| d2)).collect();
        match steps {
            Some(steps) => self.d2.iter_mut().zip(steps).for_each(|(v, d2)| v.push(d2)),
            None => self.skipped += 1,
        }
    }

    /// Windows that gave a distance at every step.
    pub fn windows(&self) -> usize {
        self.d2[0].len()
    }

    /// Windows skipped (no usable covariance or truth).
    pub fn skipped(&self) -> usize {
        self.skipped
    }

    /// The factor per step for regions of probability `level` (in (0, 1)); an error
    /// with no windows. A factor is at least 1e-6, so a predictor exact on these
    /// windows still gives a proper density.
    pub fn finish(&self, level: f64) -> Result<StepScale, ModelError> {
        let n = self.windows();
        if n == 0 || !(level > 0.0 && level < 1.0) {
            return Err(ModelError::Shape(format!("no windows (or level {level} outside (0, 1)) to fit a covariance scale on")));
        }
        let rank = (((n + 1) as f64 * level).ceil() as usize).clamp(1, n) - 1;
        let mut out = [1.0f32; HORIZON];
        for (o, d2) in out.iter_mut().zip(&self.d2) {
            let mut v = d2.clone();
            v.sort_unstable_by(f64::total_cmp);
            *o = ((v[rank] / region_bound(level)) as f32).max(1e-6);
        }
        Ok(out)
    }
}

/// True if `[xx, xy, yy]` is a finite, positive definite 2 × 2 covariance.
pub fn positive_definite(c: [f32; 3]) -> bool {
    let [xx, xy, yy] = c.map(f64::from);
    [xx, xy, yy].iter().all(|v| v.is_finite()) && xx > 0.0 && yy > 0.0 && xx * yy - xy * xy > 0.0
}

/// `inner`'s predictions with a fixed covariance per step (the predictor's own, when
/// it gives one, is kept).
pub struct Calibrated<'a> {
    inner: &'a dyn Predictor,
    covariance: Option<StepCovariance>,
}

impl<'a> Calibrated<'a> {
    /// Wraps `inner`; every step's covariance must be positive definite.
    pub fn new(inner: &'a dyn Predictor, covariance: StepCovariance) -> Result<Self, ModelError> {
        if let Some(k) = covariance.iter().position(|c| !positive_definite(*c)) {
            return Err(ModelError::Shape(format!(
                "{}'s covariance at step {} is not positive definite: {:?}",
                inner.name(),
                k + 1,
                covariance[k]
            )));
        }
        Ok(Self { inner, covariance: Some(covariance) })
    }

    /// `inner` as it is: a predictor that carries its own covariance
    /// ([`Predictor::carries_covariance`]).
    pub fn own(inner: &'a dyn Predictor) -> Self {
        Self { inner, covariance: None }
    }

    /// The covariance per step it attaches (`None`: the predictor's own).
    pub fn covariance(&self) -> Option<&StepCovariance> {
        self.covariance.as_ref()
    }
}

impl Predictor for Calibrated<'_> {
    fn name(&self) -> &'static str {
        self.inner.name()
    }

    fn predict(&self, batch: &WindowBatch<'_>) -> Result<Vec<Prediction>, ModelError> {
        let mut preds = self.inner.predict(batch)?;
        if let Some(cov) = self.covariance {
            for p in &mut preds {
                p.covariance.get_or_insert(cov);
            }
        }
        Ok(preds)
    }

    fn carries_covariance(&self) -> bool {
        self.covariance.is_some() || self.inner.carries_covariance()
    }
}

/// Accumulates a point predictor's residuals `e = truth − prediction` per step and
/// gives their second moment `E[e eᵀ]`: the covariance of a Gaussian centred on the
/// prediction that matches its errors (its bias included, as a forecast's must).
#[derive(Debug, Clone, Default)]
pub struct ResidualCovarianceFit {
    n: usize,
    sums: [[f64; 3]; HORIZON],
}

impl ResidualCovarianceFit {
    /// Adds predictions and their targets `B × 10 × 2` [N]; a window with a value that
    /// is not finite is an error (it would poison every sum).
    pub fn add(&mut self, preds: &[Prediction], targets: &[f32]) -> Result<(), ModelError> {
        check_targets(preds, targets)?;
        for (i, p) in preds.iter().enumerate() {
            self.add_residuals(&residuals(p, &targets[i * HORIZON * 2..(i + 1) * HORIZON * 2]))
                .map_err(|e| ModelError::Shape(format!("window {i}: {e}")))?;
        }
        Ok(())
    }

    /// Adds one window's residuals; a value that is not finite is an error.
    pub fn add_residuals(&mut self, e: &[[f64; 2]; HORIZON]) -> Result<(), ModelError> {
        if e.iter().flatten().any(|v| !v.is_finite()) {
            return Err(ModelError::Shape("a residual is not finite".into()));
        }
        for (s, [x, y]) in self.sums.iter_mut().zip(e) {
            s[0] += x * x;
            s[1] += x * y;
            s[2] += y * y;
        }
        self.n += 1;
        Ok(())
    }

    /// Windows added.
    pub fn windows(&self) -> usize {
        self.n
    }

    /// The covariance per step, with `floor_n2` [N²] added to each variance so that
    /// a predictor that was exact on these windows still gives a proper density.
    pub fn finish(&self, floor_n2: f64) -> Result<StepCovariance, ModelError> {
        if self.n == 0 {
            return Err(ModelError::Shape("no windows to fit a residual covariance on".into()));
        }
        let n = self.n as f64;
        let floor = floor_n2.max(0.0);
        Ok(self.sums.map(|[xx, xy, yy]| [(xx / n + floor) as f32, (xy / n) as f32, (yy / n + floor) as f32]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Persistence;

    #[test]
    fn the_coverage_scale_is_the_conformal_quantile_over_the_bound() {
        // Unit covariance, errors (r, 0) for r = 1..=9 at step k scaled by (k + 1):
        // d² = r² (k + 1)². With n = 9 and level 0.8, rank ⌈10 · 0.8⌉ = 8 → d² = 64 (k + 1)².
        let preds: Vec<Prediction> = (0..9)
            .map(|_| Prediction { force: [[0.0, 0.0]; HORIZON], velocity: None, covariance: Some([[1.0, 0.0, 1.0]; HORIZON]) })
            .collect();
        let targets: Vec<f32> = (1..=9).flat_map(|r| (0..HORIZON).flat_map(move |k| [r as f32 * (k + 1) as f32, 0.0])).collect();
        let mut fit = CoverageScaleFit::default();
        fit.add(&preds, &targets).unwrap();
        // A window without a covariance and one that is not positive definite: skipped, counted.
        let none = Prediction { force: [[0.0; 2]; HORIZON], velocity: None, covariance: None };
        let singular = Prediction { covariance: Some([[1.0, 1.0, 1.0]; HORIZON]), ..none.clone() };
        fit.add(&[none, singular], &targets[..HORIZON * 4]).unwrap();
        assert_eq!((fit.windows(), fit.skipped()), (9, 2));
        let scale = fit.finish(0.8).unwrap();
        for (k, s) in scale.iter().enumerate() {
            let want = 64.0 * ((k + 1) as f64).powi(2) / region_bound(0.8);
            assert!((f64::from(*s) - want).abs() < 1e-3 * want, "step {k}: {s} vs {want}");
        }
        // Scaled, exactly 8 of the 9 windows lie inside the 80 % region at every step.
        for k in 0..HORIZON {
            let mut c = [[1.0, 0.0, 1.0]; HORIZON];
            scale_covariance(&mut c, &scale);
            let inside = (1..=9)
                .filter(|r| {
                    let e = [f64::from(*r) * (k + 1) as f64, 0.0];
                    mahalanobis2(e, c[k]).unwrap().0 <= region_bound(0.8) * (1.0 + 1e-6)
                })
                .count();
            assert_eq!(inside, 8, "step {k}");
        }
        assert!(fit.finish(1.0).is_err() && CoverageScaleFit::default().finish(0.9).is_err());
        assert!(fit.add(&preds, &targets[..3]).is_err());
    }

    #[test]
    fn the_fit_is_the_residuals_second_moment_and_the_wrapper_attaches_it() {
        let p = |f: [f32; 2]| Prediction { force: [f; HORIZON], velocity: None, covariance: None };
        let preds = [p([0.0, 0.0]), p([1.0, 1.0])];
        // Residuals: (1, 2) and (−1, 0) at every step → E[xx] = 1, E[xy] = 1, E[yy] = 2.
        let targets: Vec<f32> = (0..HORIZON).flat_map(|_| [1.0, 2.0]).chain((0..HORIZON).flat_map(|_| [0.0, 1.0])).collect();
        let mut fit = ResidualCovarianceFit::default();
        fit.add(&preds, &targets).unwrap();
        assert_eq!(fit.windows(), 2);
        let c = fit.finish(0.0).unwrap();
        assert_eq!(c[0], [1.0, 1.0, 2.0]);
        assert_eq!(fit.finish(0.5).unwrap()[9], [1.5, 1.0, 2.5]);
        // Shapes and values that cannot be used are errors.
        assert!(fit.add(&preds, &targets[..5]).is_err());
        let mut bad = targets.clone();
        bad[3] = f32::NAN;
        assert!(fit.add(&preds, &bad).unwrap_err().to_string().contains("not finite"));
        assert!(ResidualCovarianceFit::default().finish(0.1).is_err());

        let cal = Calibrated::new(&Persistence, fit.finish(0.1).unwrap()).unwrap();
        let past: Vec<f32> = (0..crate::PAST).flat_map(|_| [2.0, -1.0]).collect();
        let scalars = vec![0.0; crate::PAST * crate::SCALARS];
        let maps = vec![0.0; crate::PAST * 4];
        let batch = WindowBatch {
            cells: None,
            batch: 1,
            map_cells: 2,
            maps: &maps,
            scalars: &scalars,
            width: crate::SCALARS,
            past_force: &past,
        };
        let out = cal.predict(&batch).unwrap();
        assert_eq!(out[0].force[4], [2.0, -1.0]);
        assert_eq!(out[0].covariance.unwrap()[4], [1.1, 1.0, 2.1]);
        assert_eq!(cal.name(), "persistence");
        assert!(cal.carries_covariance() && !Persistence.carries_covariance());
        // `own` attaches nothing: a point predictor stays a point predictor.
        let own = Calibrated::own(&Persistence);
        assert!(own.covariance().is_none() && !own.carries_covariance());
        assert_eq!(own.predict(&batch).unwrap()[0].covariance, None);
    }

    #[test]
    fn a_covariance_that_is_not_positive_definite_is_refused() {
        let mut c = [[1.0, 0.0, 1.0]; HORIZON];
        assert!(Calibrated::new(&Persistence, c).is_ok());
        c[3] = [1.0, 1.0, 1.0]; // singular
        let e = Calibrated::new(&Persistence, c).err().unwrap();
        assert!(e.to_string().contains("step 4"), "{e}");
        c[3] = [1.0, 0.0, f32::NAN];
        assert!(Calibrated::new(&Persistence, c).is_err());
        assert!(!positive_definite([-1.0, 0.0, 1.0]));
    }
}
