//! The two baselines every figure compares against: persistence and a linear
//! autoregressive model fitted by least squares.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::error::ModelError;
use crate::predictor::{HORIZON, PAST, Prediction, Predictor, SCALARS, WindowBatch};

/// The last measured force held for the whole horizon.
#[derive(Debug, Clone, Copy, Default)]
pub struct Persistence;

impl Predictor for Persistence {
    fn name(&self) -> &'static str {
        "persistence"
    }

    fn predict(&self, batch: &WindowBatch<'_>) -> Result<Vec<Prediction>, ModelError> {
        if batch.past_force.len() != batch.batch * PAST * 2 {
            return Err(ModelError::Shape(format!(
                "past_force has {} values for {} windows",
                batch.past_force.len(),
                batch.batch
            )));
        }
        Ok((0..batch.batch)
            .map(|i| Prediction { force: [batch.last_force(i); HORIZON], velocity: None, covariance: None })
            .collect())
    }
}

/// Features of the linear model: the 20 past forces relative to the last one, the
/// last step's 8 normalised scalars, and a constant.
pub const LINEAR_FEATURES: usize = PAST * 2 + SCALARS + 1;

fn features(batch: &WindowBatch<'_>, i: usize, out: &mut [f64; LINEAR_FEATURES]) {
    let last = batch.last_force(i);
    for k in 0..PAST {
        for d in 0..2 {
            out[k * 2 + d] = f64::from(batch.past_force[(i * PAST + k) * 2 + d] - last[d]);
        }
    }
    // the last force itself (relative features lose it)
    out[(PAST - 1) * 2] = f64::from(last[0]);
    out[(PAST - 1) * 2 + 1] = f64::from(last[1]);
    for s in 0..SCALARS {
        out[PAST * 2 + s] = f64::from(batch.scalars[(i * PAST + PAST - 1) * SCALARS + s]);
    }
    out[LINEAR_FEATURES - 1] = 1.0;
}

/// Accumulates the normal equations of a ridge least-squares fit batch by batch,
/// so the training set never has to be held as one matrix.
#[derive(Debug, Clone)]
pub struct LinearArFit {
    xtx: DMatrix<f64>,
    xty: DMatrix<f64>,
    n: usize,
}

impl Default for LinearArFit {
    fn default() -> Self {
        Self { xtx: DMatrix::zeros(LINEAR_FEATURES, LINEAR_FEATURES), xty: DMatrix::zeros(LINEAR_FEATURES, HORIZON * 2), n: 0 }
    }
}

impl LinearArFit {
    /// Adds a batch with its targets `B × 10 × 2` (future force, N).
    pub fn add(&mut self, batch: &WindowBatch<'_>, targets: &[f32]) -> Result<(), ModelError> {
        if targets.len() != batch.batch * HORIZON * 2 {
            return Err(ModelError::Shape(format!("targets have {} values for {} windows", targets.len(), batch.batch)));
        }
        let mut x = [0.0; LINEAR_FEATURES];
        for i in 0..batch.batch {
            features(batch, i, &mut x);
            let last = batch.last_force(i);
            let xv = DVector::from_column_slice(&x);
            self.xtx += &xv * xv.transpose();
            for o in 0..HORIZON * 2 {
                let y = f64::from(targets[i * HORIZON * 2 + o] - last[o % 2]);
                for (f, xf) in x.iter().enumerate() {
                    self.xty[(f, o)] += xf * y;
                }
            }
            self.n += 1;
        }
        Ok(())
    }

    /// Windows added so far.
    pub fn samples(&self) -> usize {
        self.n
    }

    /// Solves `(XᵀX + λ I) W = XᵀY`.
    pub fn finish(self, ridge: f64) -> Result<LinearAr, ModelError> {
        if self.n < LINEAR_FEATURES {
            return Err(ModelError::Fit(format!("{} windows are too few for {} features", self.n, LINEAR_FEATURES)));
        }
        let a = &self.xtx + DMatrix::identity(LINEAR_FEATURES, LINEAR_FEATURES) * (ridge * self.n as f64);
        let chol = a.cholesky().ok_or_else(|| ModelError::Fit("the normal equations are not positive definite".into()))?;
        let w = chol.solve(&self.xty);
        Ok(LinearAr { weights: w.iter().copied().collect(), samples: self.n })
    }
}

/// A linear autoregressive predictor: future force minus the last force as a linear
/// function of the past forces and the last step's scalars.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LinearAr {
    /// Column-major `LINEAR_FEATURES × 20` weights.
    pub weights: Vec<f64>,
    /// Windows it was fitted on.
    pub samples: usize,
}

impl LinearAr {
    /// Checks the weights: [`LINEAR_FEATURES`] × 20 of them, all finite.
    pub fn check(&self) -> Result<(), ModelError> {
        if self.weights.len() != LINEAR_FEATURES * HORIZON * 2 {
            return Err(ModelError::Shape(format!(
                "linear model has {} weights, expected {}",
                self.weights.len(),
                LINEAR_FEATURES * HORIZON * 2
            )));
        }
        if let Some(i) = self.weights.iter().position(|w| !w.is_finite()) {
            return Err(ModelError::Fit(format!("linear model weight {i} is {}", self.weights[i])));
        }
        Ok(())
    }
}

impl Predictor for LinearAr {
    fn name(&self) -> &'static str {
        "linear"
    }

    fn predict(&self, batch: &WindowBatch<'_>) -> Result<Vec<Prediction>, ModelError> {
        if self.weights.len() != LINEAR_FEATURES * HORIZON * 2 {
            return Err(ModelError::Shape(format!("linear model has {} weights", self.weights.len())));
        }
        if batch.past_force.len() != batch.batch * PAST * 2 || batch.scalars.len() != batch.batch * PAST * SCALARS {
            return Err(ModelError::Shape("past_force or scalars do not match the batch size".into()));
        }
        let mut x = [0.0; LINEAR_FEATURES];
        Ok((0..batch.batch)
            .map(|i| {
                features(batch, i, &mut x);
                let last = batch.last_force(i);
                let mut force = [[0.0f32; 2]; HORIZON];
                for o in 0..HORIZON * 2 {
                    let col = &self.weights[o * LINEAR_FEATURES..(o + 1) * LINEAR_FEATURES];
                    let y: f64 = col.iter().zip(&x).map(|(w, v)| w * v).sum();
                    force[o / 2][o % 2] = last[o % 2] + y as f32;
                }
                Prediction { force, velocity: None, covariance: None }
            })
            .collect())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn batch_of<'a>(past: &'a [f32], scalars: &'a [f32], maps: &'a [f32], b: usize) -> WindowBatch<'a> {
        WindowBatch { batch: b, map_cells: 1, maps, scalars, past_force: past }
    }

    #[test]
    fn persistence_holds_the_last_force() {
        let mut past = vec![0.0; PAST * 2];
        past[(PAST - 1) * 2] = 3.0;
        past[(PAST - 1) * 2 + 1] = -1.0;
        let scal = vec![0.0; PAST * SCALARS];
        let maps = vec![0.0; PAST];
        let p = Persistence.predict(&batch_of(&past, &scal, &maps, 1)).unwrap();
        assert!(p[0].force.iter().all(|f| *f == [3.0, -1.0]));
    }

    #[test]
    fn linear_fit_recovers_a_linear_trend() {
        // Forces ramp at 0.5 N per step along x: the future continues the ramp.
        let mut fit = LinearArFit::default();
        let n = 200;
        let mut past = Vec::new();
        let mut targets = Vec::new();
        for i in 0..n {
            let start = (i % 17) as f32 * 0.3 - 2.0;
            let slope = ((i % 7) as f32 - 3.0) * 0.1;
            for k in 0..PAST {
                past.extend([start + slope * k as f32, 0.2 * slope * k as f32]);
            }
            for k in 0..HORIZON {
                let kk = (PAST + k) as f32;
                targets.extend([start + slope * kk, 0.2 * slope * kk]);
            }
        }
        let scal = vec![0.0; n * PAST * SCALARS];
        let maps = vec![0.0; n * PAST];
        let b = batch_of(&past, &scal, &maps, n);
        fit.add(&b, &targets).unwrap();
        let m = fit.finish(1e-9).unwrap();
        let pred = m.predict(&b).unwrap();
        for (i, p) in pred.iter().enumerate() {
            for k in 0..HORIZON {
                let t = [targets[(i * HORIZON + k) * 2], targets[(i * HORIZON + k) * 2 + 1]];
                assert!((p.force[k][0] - t[0]).abs() < 1e-3 && (p.force[k][1] - t[1]).abs() < 1e-3, "{:?} vs {t:?}", p.force[k]);
            }
        }
        // Persistence is wrong on a ramp; the linear model is not.
        let per = Persistence.predict(&b).unwrap();
        assert!((per[1].force[9][0] - targets[(HORIZON + 9) * 2]).abs() > 0.5);
    }

    #[test]
    fn too_few_windows_is_an_error() {
        let e = LinearArFit::default().finish(1e-3).unwrap_err();
        assert!(e.to_string().contains("too few"));
    }
}
