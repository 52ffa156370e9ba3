//! A point predictor made probabilistic: a Gaussian per horizon step centred on its
//! prediction, whose covariance is the second moment of its residuals on held-out
//! windows. The baselines get their uncertainty this way, so that they and the
//! CNN-LSTM are compared on the same calibration measures.

use crate::error::ModelError;
use crate::predictor::{HORIZON, Prediction, Predictor, WindowBatch};

/// A covariance per horizon step, `[xx, xy, yy]` [N²].
pub type StepCovariance = [[f32; 3]; HORIZON];

/// True if `[xx, xy, yy]` is a finite, positive definite 2 × 2 covariance.
pub fn positive_definite(c: [f32; 3]) -> bool {
    let [xx, xy, yy] = c.map(f64::from);
    [xx, xy, yy].iter().all(|v| v.is_finite()) && xx > 0.0 && yy > 0.0 && xx * yy - xy * xy > 0.0
}

/// `inner`'s predictions with a fixed covariance per step (the predictor's own, when
/// it gives one, is kept).
pub struct Calibrated<'a> {
    inner: &'a dyn Predictor,
    covariance: StepCovariance,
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
        Ok(Self { inner, covariance })
    }

    /// The covariance per step.
    pub fn covariance(&self) -> &StepCovariance {
        &self.covariance
    }
}

impl Predictor for Calibrated<'_> {
    fn name(&self) -> &'static str {
        self.inner.name()
    }

    fn predict(&self, batch: &WindowBatch<'_>) -> Result<Vec<Prediction>, ModelError> {
        let mut preds = self.inner.predict(batch)?;
        for p in &mut preds {
            p.covariance.get_or_insert(self.covariance);
        }
        Ok(preds)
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
        if targets.len() != preds.len() * HORIZON * 2 {
            return Err(ModelError::Shape(format!(
                "{} target values for {} predictions (expected {})",
                targets.len(),
                preds.len(),
                preds.len() * HORIZON * 2
            )));
        }
        for (i, p) in preds.iter().enumerate() {
            let mut e = [[0.0f64; 2]; HORIZON];
            for (k, ek) in e.iter_mut().enumerate() {
                for d in 0..2 {
                    ek[d] = f64::from(targets[(i * HORIZON + k) * 2 + d]) - f64::from(p.force[k][d]);
                }
            }
            if e.iter().flatten().any(|v| !v.is_finite()) {
                return Err(ModelError::Shape(format!("window {i}: a residual is not finite")));
            }
            for (s, [x, y]) in self.sums.iter_mut().zip(e) {
                s[0] += x * x;
                s[1] += x * y;
                s[2] += y * y;
            }
            self.n += 1;
        }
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
        let batch = WindowBatch { batch: 1, map_cells: 2, maps: &maps, scalars: &scalars, past_force: &past };
        let out = cal.predict(&batch).unwrap();
        assert_eq!(out[0].force[4], [2.0, -1.0]);
        assert_eq!(out[0].covariance.unwrap()[4], [1.1, 1.0, 2.1]);
        assert_eq!(cal.name(), "persistence");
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
