//! Evaluation of the CNN-LSTM and both baselines on a split (`evaluation.json`).

use std::collections::BTreeMap;

use pia_model::{AdaptiveScale, HORIZON, Predictor};
use serde::{Deserialize, Serialize};

use crate::calibration::{Calibration, CalibrationAccumulator};
use crate::error::TrainError;
use crate::metrics::{HorizonMetrics, MetricsAccumulator};
use crate::source::{BatchBuffers, Split, WindowSource};

/// One predictor's result.
pub type PredictorEval = HorizonMetrics;

/// The `evaluation.json` contract.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// The split evaluated.
    pub split: String,
    /// Windows evaluated.
    pub windows: usize,
    /// Success tolerance [N].
    pub tolerance_n: f64,
    /// By predictor name: `cnn_lstm`, `persistence`, `linear`.
    pub predictors: BTreeMap<String, PredictorEval>,
    /// By predictor name, for those whose predictions carry a covariance: how well
    /// their predicted distributions cover the truth ([`Calibration`]).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub calibration: BTreeMap<String, Calibration>,
}

/// Evaluates `predictors` on a split, batch by batch, their covariances adapted
/// per run at [`pia_model::ADAPTATION_RATE`] as the service adapts them
/// ([`evaluate_adapted`]).
pub fn evaluate(
    src: &dyn WindowSource,
    split: Split,
    predictors: &[&dyn Predictor],
    tolerance_n: f64,
    batch: usize,
) -> Result<Evaluation, TrainError> {
    evaluate_adapted(src, split, predictors, tolerance_n, batch, pia_model::ADAPTATION_RATE)
}

/// Evaluates `predictors` on a split. A predictor's covariances are calibrated
/// online per run as a robot's service calibrates them ([`AdaptiveScale`] at
/// `rate`; 0 keeps the model's own): the runs' windows in time order, each
/// prediction scaled by what the truths of its run's earlier predictions showed by
/// its time. The calibration measures are of those predictions; `fixed_*` of the
/// same predictions unadapted.
pub fn evaluate_adapted(
    src: &dyn WindowSource,
    split: Split,
    predictors: &[&dyn Predictor],
    tolerance_n: f64,
    batch: usize,
    rate: f64,
) -> Result<Evaluation, TrainError> {
    let idx = src.indices(split);
    evaluate_windows(src, &idx, split.as_str(), predictors, tolerance_n, batch, rate).map(|(e, _)| e)
}

/// Each window's error norm at each horizon step [N], one row per window in the
/// order evaluated.
pub type WindowErrors = Vec<[f32; HORIZON]>;

/// [`evaluate_adapted`] on any windows `idx` (named `name` in the result, e.g. a
/// split or `all`), with each predictor's error norm per window and step (the
/// per-volunteer figures are built from them).
///
/// # Errors
/// No windows, a predictor that fails, runs whose windows are out of time order.
pub fn evaluate_windows(
    src: &dyn WindowSource,
    idx: &[usize],
    name: &str,
    predictors: &[&dyn Predictor],
    tolerance_n: f64,
    batch: usize,
    rate: f64,
) -> Result<(Evaluation, Vec<WindowErrors>), TrainError> {
    if idx.is_empty() {
        return Err(TrainError::Data(format!("the {name} windows are none")));
    }
    let mut errors: Vec<WindowErrors> = predictors.iter().map(|_| Vec::with_capacity(idx.len())).collect();
    let mut accs: Vec<MetricsAccumulator> = predictors.iter().map(|_| MetricsAccumulator::new(tolerance_n)).collect();
    let mut cals: Vec<CalibrationAccumulator> = predictors.iter().map(|_| CalibrationAccumulator::default()).collect();
    let mut fixed: Vec<CalibrationAccumulator> = predictors.iter().map(|_| CalibrationAccumulator::default()).collect();
    let mut streams: Vec<BTreeMap<u32, (u64, AdaptiveScale)>> = predictors.iter().map(|_| BTreeMap::new()).collect();
    let adapting = rate > 0.0 && idx.iter().all(|&w| src.stream_position(w).is_some());
    let mut buf = BatchBuffers::default();
    for chunk in idx.chunks(batch.max(1)) {
        src.fill(chunk, &mut buf)?;
        let view = buf.view(src.map_cells());
        for (i, p) in predictors.iter().enumerate() {
            let mut preds = p.predict(&view)?;
            accs[i].add(&preds, &buf.targets);
            for (pred, truth) in preds.iter().zip(buf.targets.chunks_exact(HORIZON * 2)) {
                errors[i]
                    .push(std::array::from_fn(|k| (pred.force[k][0] - truth[k * 2]).hypot(pred.force[k][1] - truth[k * 2 + 1])));
            }
            if !adapting {
                cals[i].add(&preds, &buf.targets);
                continue;
            }
            fixed[i].add(&preds, &buf.targets);
            for ((pred, &w), truth) in preds.iter_mut().zip(chunk).zip(buf.targets.chunks(HORIZON * 2)) {
                let Some((run, position)) = src.stream_position(w) else { continue };
                let (last, stream) = streams[i].entry(run).or_insert_with(|| (position, AdaptiveScale::new(rate, 1, 0.9)));
                if position < *last {
                    return Err(TrainError::Data(format!("run {run}'s windows are not in time order ({position} after {last})")));
                }
                *last = position;
                stream.predicted(position, pred, Some(truth));
            }
            cals[i].add(&preds, &buf.targets);
        }
    }
    let calibration = predictors
        .iter()
        .zip(cals.iter().zip(&fixed))
        .filter_map(|(p, (c, f))| {
            let mut c = c.finish()?;
            if let Some(f) = f.finish() {
                (c.fixed_coverage_90, c.fixed_nll, c.adaptation_rate) = (f.coverage_90, f.nll, rate);
            }
            Some((p.name().to_string(), c))
        })
        .collect();
    let predictors = predictors.iter().zip(&accs).map(|(p, a)| (p.name().to_string(), a.finish())).collect();
    Ok((Evaluation { split: name.into(), windows: idx.len(), tolerance_n, predictors, calibration }, errors))
}
