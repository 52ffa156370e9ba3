//! The baselines every figure compares against: persistence, drift (the last
//! second's trend) and a ridge autoregressive model fitted by least squares.

use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};

use crate::error::ModelError;
use crate::predictor::{HORIZON, PAST, Prediction, Predictor, SCALARS, WindowBatch};

/// The force history's length against the batch size (the two baselines that read
/// only the force).
fn check_past_force(batch: &WindowBatch<'_>) -> Result<(), ModelError> {
    if batch.past_force.len() != batch.batch * PAST * 2 {
        return Err(ModelError::Shape(format!("past_force has {} values for {} windows", batch.past_force.len(), batch.batch)));
    }
    Ok(())
}

/// The last measured force held for the whole horizon.
#[derive(Debug, Clone, Copy, Default)]
pub struct Persistence;

impl Predictor for Persistence {
    fn name(&self) -> &'static str {
        "persistence"
    }

    fn predict(&self, batch: &WindowBatch<'_>) -> Result<Vec<Prediction>, ModelError> {
        check_past_force(batch)?;
        Ok((0..batch.batch)
            .map(|i| Prediction { force: [batch.last_force(i); HORIZON], velocity: None, covariance: None })
            .collect())
    }
}

/// The last second's trend extrapolated: `f(t + k) = f(t) + k · (f(t) − f(t − 1 s)) / 1 s`
/// (a forecaster's "drift" baseline).
#[derive(Debug, Clone, Copy, Default)]
pub struct Drift;

/// Frames the drift's trend is taken over: the last second at 10 Hz.
pub const DRIFT_FRAMES: usize = 10;

impl Predictor for Drift {
    fn name(&self) -> &'static str {
        "drift"
    }

    fn predict(&self, batch: &WindowBatch<'_>) -> Result<Vec<Prediction>, ModelError> {
        check_past_force(batch)?;
        Ok((0..batch.batch)
            .map(|i| {
                let last = batch.last_force(i);
                let o = (i * PAST + PAST - 1 - DRIFT_FRAMES) * 2;
                let slope = [0, 1].map(|d| (last[d] - batch.past_force[o + d]) / DRIFT_FRAMES as f32);
                let force = std::array::from_fn(|k| [0, 1].map(|d| last[d] + slope[d] * (k + 1) as f32));
                Prediction { force, velocity: None, covariance: None }
            })
            .collect())
    }
}

/// What the linear model sees of a window.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LinearFeatures {
    /// The 20 past forces relative to the last one, the last one, the last frame's
    /// scalars and a constant ([`LINEAR_FEATURES`]): the first linear baseline
    /// (an artifact's `linear.json` without `features` is one).
    #[default]
    LastFrame,
    /// The 20 past forces relative to the last one, the last one, every scalar of
    /// every one of the 20 frames, and a constant ([`HISTORY_FEATURES`]): the ridge a
    /// forecaster would fit over the whole history, `pia`'s baseline.
    History,
}

/// Features of [`LinearFeatures::LastFrame`].
pub const LINEAR_FEATURES: usize = PAST * 2 + SCALARS + 1;
/// Features of [`LinearFeatures::History`].
pub const HISTORY_FEATURES: usize = PAST * 2 + PAST * SCALARS + 1;

impl LinearFeatures {
    /// How many features, for windows of the contract's [`SCALARS`] a frame.
    pub fn count(self) -> usize {
        self.count_for(SCALARS)
    }

    /// How many features, for windows of `width` values a frame ([`WindowBatch::width`]:
    /// the scalars and any optional inputs).
    pub fn count_for(self, width: usize) -> usize {
        match self {
            LinearFeatures::LastFrame => PAST * 2 + width + 1,
            LinearFeatures::History => PAST * 2 + PAST * width + 1,
        }
    }

    /// Window `i`'s features into `out` (`count()` long; the constant last). The
    /// inputs' shapes are the caller's to check (`past_force` and `scalars` of the batch).
    pub fn write(self, batch: &WindowBatch<'_>, i: usize, out: &mut [f64]) {
        let last = batch.last_force(i);
        for k in 0..PAST {
            for d in 0..2 {
                out[k * 2 + d] = f64::from(batch.past_force[(i * PAST + k) * 2 + d] - last[d]);
            }
        }
        // the last force itself (relative features lose it)
        out[(PAST - 1) * 2] = f64::from(last[0]);
        out[(PAST - 1) * 2 + 1] = f64::from(last[1]);
        let frames = match self {
            LinearFeatures::LastFrame => PAST - 1..PAST,
            LinearFeatures::History => 0..PAST,
        };
        let w = batch.width;
        let scalars = &batch.scalars[(i * PAST + frames.start) * w..(i * PAST + frames.end) * w];
        for (o, v) in out[PAST * 2..].iter_mut().zip(scalars) {
            *o = f64::from(*v);
        }
        let n = out.len();
        out[n - 1] = 1.0;
    }
}

/// Accumulates the normal equations of a ridge least-squares fit batch by batch,
/// so the training set never has to be held as one matrix.
#[derive(Debug, Clone)]
pub struct LinearArFit {
    features: LinearFeatures,
    width: usize,
    xtx: DMatrix<f64>,
    xty: DMatrix<f64>,
    n: usize,
}

impl Default for LinearArFit {
    fn default() -> Self {
        Self::new(LinearFeatures::LastFrame)
    }
}

impl LinearArFit {
    /// An empty fit over `features` of windows of the contract's [`SCALARS`] a frame.
    pub fn new(features: LinearFeatures) -> Self {
        Self::for_width(features, SCALARS)
    }

    /// An empty fit over `features` of windows of `width` values a frame (the scalars
    /// and the set's optional inputs).
    pub fn for_width(features: LinearFeatures, width: usize) -> Self {
        let f = features.count_for(width);
        Self { features, width, xtx: DMatrix::zeros(f, f), xty: DMatrix::zeros(f, HORIZON * 2), n: 0 }
    }

    /// Adds a batch with its targets `B × 10 × 2` (future force, N).
    pub fn add(&mut self, batch: &WindowBatch<'_>, targets: &[f32]) -> Result<(), ModelError> {
        if targets.len() != batch.batch * HORIZON * 2 {
            return Err(ModelError::Shape(format!("targets have {} values for {} windows", targets.len(), batch.batch)));
        }
        check_inputs(batch, self.width)?;
        let f = self.features.count_for(self.width);
        let mut x = vec![0.0; f];
        for i in 0..batch.batch {
            self.features.write(batch, i, &mut x);
            let last = batch.last_force(i);
            let xv = DVector::from_column_slice(&x);
            self.xtx.syger(1.0, &xv, &xv, 1.0);
            for o in 0..HORIZON * 2 {
                let y = f64::from(targets[i * HORIZON * 2 + o] - last[o % 2]);
                self.xty.column_mut(o).axpy(y, &xv, 1.0);
            }
            self.n += 1;
        }
        Ok(())
    }

    /// Windows added so far.
    pub fn samples(&self) -> usize {
        self.n
    }

    /// Solves `(XᵀX + λ n I) W = XᵀY` (`λ` per window; the constant is penalised too).
    pub fn finish(&self, ridge: f64) -> Result<LinearAr, ModelError> {
        let f = self.features.count_for(self.width);
        // Fewer windows than features are fine with a penalty, none are not.
        if self.n == 0 || (self.n < f && ridge == 0.0) {
            return Err(ModelError::Fit(format!("{} windows are too few for {} features without a ridge", self.n, f)));
        }
        if !(ridge.is_finite() && ridge >= 0.0) {
            return Err(ModelError::Fit(format!("the ridge λ must be finite and not negative, not {ridge}")));
        }
        // syger filled the lower triangle: mirror it.
        let mut a = self.xtx.clone();
        a.fill_upper_triangle_with_lower_triangle();
        let a = a + DMatrix::identity(f, f) * (ridge * self.n as f64).max(1e-12);
        let chol = a.cholesky().ok_or_else(|| ModelError::Fit("the normal equations are not positive definite".into()))?;
        let w = chol.solve(&self.xty);
        Ok(LinearAr {
            weights: w.iter().copied().collect(),
            samples: self.n,
            features: self.features,
            ridge: Some(ridge),
            width: self.width,
        })
    }
}

fn check_inputs(batch: &WindowBatch<'_>, width: usize) -> Result<(), ModelError> {
    if batch.width != width {
        return Err(ModelError::Shape(format!("windows of {} values a frame; the linear model takes {width}", batch.width)));
    }
    if batch.past_force.len() != batch.batch * PAST * 2 || batch.scalars.len() != batch.batch * PAST * width {
        return Err(ModelError::Shape("past_force or scalars do not match the batch size".into()));
    }
    Ok(())
}

fn contract_width() -> usize {
    SCALARS
}

fn is_contract_width(w: &usize) -> bool {
    *w == SCALARS
}

/// A linear autoregressive predictor: future force minus the last force as a linear
/// function of the past forces and the scalars ([`LinearFeatures`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LinearAr {
    /// Column-major `features × 20` weights.
    pub weights: Vec<f64>,
    /// Windows it was fitted on.
    pub samples: usize,
    /// What it sees of a window (absent in a file: [`LinearFeatures::LastFrame`]).
    #[serde(default)]
    pub features: LinearFeatures,
    /// The ridge λ it was fitted with, where known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ridge: Option<f64>,
    /// Values per frame it reads: the contract's [`SCALARS`] (not written then), or
    /// those and the optional inputs of the windows it was fitted on.
    #[serde(default = "contract_width", skip_serializing_if = "is_contract_width")]
    pub width: usize,
}

impl LinearAr {
    /// Checks the weights: `features × 20` of them, all finite.
    pub fn check(&self) -> Result<(), ModelError> {
        let want = self.features.count_for(self.width) * HORIZON * 2;
        if self.weights.len() != want {
            return Err(ModelError::Shape(format!("linear model has {} weights, expected {want}", self.weights.len())));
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
        let f = self.features.count_for(self.width);
        if self.weights.len() != f * HORIZON * 2 {
            return Err(ModelError::Shape(format!("linear model has {} weights", self.weights.len())));
        }
        check_inputs(batch, self.width)?;
        let mut x = vec![0.0; f];
        Ok((0..batch.batch)
            .map(|i| {
                self.features.write(batch, i, &mut x);
                let last = batch.last_force(i);
                let mut force = [[0.0f32; 2]; HORIZON];
                for o in 0..HORIZON * 2 {
                    let col = &self.weights[o * f..(o + 1) * f];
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
        WindowBatch { cells: None, batch: b, map_cells: 1, maps, scalars, width: SCALARS, past_force: past }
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
    fn drift_extrapolates_the_last_seconds_trend() {
        // x ramps at 0.5 N per step; y is flat but for a step 5 frames ago (a trend of 0.2 N/step over 1 s).
        let mut past = Vec::new();
        for k in 0..PAST {
            past.extend([0.5 * k as f32, if k >= PAST - 5 { 2.0 } else { 0.0 }]);
        }
        let scal = vec![0.0; PAST * SCALARS];
        let maps = vec![0.0; PAST];
        let p = Drift.predict(&batch_of(&past, &scal, &maps, 1)).unwrap();
        let last = 0.5 * (PAST - 1) as f32;
        for k in 0..HORIZON {
            assert!((p[0].force[k][0] - (last + 0.5 * (k + 1) as f32)).abs() < 1e-5);
            assert!((p[0].force[k][1] - (2.0 + 0.2 * (k + 1) as f32)).abs() < 1e-5, "{:?}", p[0].force[k]);
        }
        assert!(Drift.predict(&batch_of(&past[..10], &scal, &maps, 1)).is_err());
    }

    #[test]
    fn the_history_ridge_reads_every_frames_scalars_and_the_last_frame_model_cannot() {
        // The future force is a scalar's value 15 frames back: only the history sees it.
        let n = 300;
        let (mut past, mut scal, mut targets) = (Vec::new(), Vec::new(), Vec::new());
        for i in 0..n {
            past.extend(std::iter::repeat_n(0.0f32, PAST * 2));
            for k in 0..PAST {
                for s in 0..SCALARS {
                    scal.push(((i * 31 + k * 7 + s * 3) % 23) as f32 / 23.0 - 0.5);
                }
            }
            let cue = scal[(i * PAST + 4) * SCALARS + 2];
            for _ in 0..HORIZON {
                targets.extend([3.0 * cue, -cue]);
            }
        }
        let maps = vec![0.0; n * PAST];
        let b = batch_of(&past, &scal, &maps, n);
        let mae = |features| {
            let mut fit = LinearArFit::new(features);
            fit.add(&b, &targets).unwrap();
            let m = fit.finish(1e-8).unwrap();
            assert_eq!(m.features, features);
            m.check().unwrap();
            let p = m.predict(&b).unwrap();
            p.iter().enumerate().map(|(i, p)| (p.force[9][0] - targets[(i * HORIZON + 9) * 2]).abs()).sum::<f32>() / n as f32
        };
        assert!(mae(LinearFeatures::History) < 1e-3);
        assert!(mae(LinearFeatures::LastFrame) > 0.1);
        // A file without `features` is the last-frame model; a bad λ is refused.
        let old: LinearAr = serde_json::from_str(r#"{"weights": [], "samples": 0}"#).unwrap();
        assert_eq!(old.features, LinearFeatures::LastFrame);
        assert!(LinearArFit::new(LinearFeatures::History).finish(f64::NAN).is_err());
    }

    #[test]
    fn too_few_windows_is_an_error() {
        let e = LinearArFit::default().finish(1e-3).unwrap_err();
        assert!(e.to_string().contains("too few"));
    }
}
