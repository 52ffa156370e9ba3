//! Evaluation of the CNN-LSTM and both baselines on a split (`evaluation.json`).

use std::collections::BTreeMap;

use pia_model::Predictor;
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

/// Evaluates `predictors` on a split, batch by batch.
pub fn evaluate(
    src: &dyn WindowSource,
    split: Split,
    predictors: &[&dyn Predictor],
    tolerance_n: f64,
    batch: usize,
) -> Result<Evaluation, TrainError> {
    let idx = src.indices(split);
    if idx.is_empty() {
        return Err(TrainError::Data(format!("the {} split has no windows", split.as_str())));
    }
    let mut accs: Vec<MetricsAccumulator> = predictors.iter().map(|_| MetricsAccumulator::new(tolerance_n)).collect();
    let mut cals: Vec<CalibrationAccumulator> = predictors.iter().map(|_| CalibrationAccumulator::default()).collect();
    let mut buf = BatchBuffers::default();
    for chunk in idx.chunks(batch.max(1)) {
        src.fill(chunk, &mut buf)?;
        let view = buf.view(src.map_cells());
        for ((p, acc), cal) in predictors.iter().zip(accs.iter_mut()).zip(cals.iter_mut()) {
            let preds = p.predict(&view)?;
            acc.add(&preds, &buf.targets);
            cal.add(&preds, &buf.targets);
        }
    }
    let calibration = predictors.iter().zip(&cals).filter_map(|(p, c)| Some((p.name().to_string(), c.finish()?))).collect();
    let predictors = predictors.iter().zip(&accs).map(|(p, a)| (p.name().to_string(), a.finish())).collect();
    Ok(Evaluation { split: split.as_str().into(), windows: idx.len(), tolerance_n, predictors, calibration })
}
