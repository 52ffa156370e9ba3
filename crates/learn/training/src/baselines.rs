//! The baselines fitted on a split the way the network is: the ridge over the whole
//! history with its λ chosen on the validation volunteers ([`fit_ridge`]).

use pia_model::{HORIZON, LinearAr, LinearArFit, LinearFeatures, Predictor};
use serde::{Deserialize, Serialize};

use crate::error::TrainError;
use crate::metrics::{GroupedErrors, SelectBy, step_error};
use crate::source::{BatchBuffers, WindowSource};

/// The λ grid the ridge is tuned over (per window, see [`LinearArFit::finish`]).
pub const RIDGE_GRID: [f64; 9] = [1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 3e-2, 1e-1, 3e-1];

/// How the ridge's λ was chosen (saved in `training.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RidgeChoice {
    /// The chosen λ.
    pub ridge: f64,
    /// Each λ tried with its validation error at 1 s [N], the figure the training's
    /// `select_by` names (`null`: the fit failed).
    pub tried: Vec<(f64, Option<f64>)>,
}

/// A ridge fitted on the training windows, its λ chosen on the validation windows.
#[derive(Debug, Clone, PartialEq)]
pub struct TunedRidge {
    /// The model at the chosen λ.
    pub model: LinearAr,
    /// How λ was chosen.
    pub choice: RidgeChoice,
}

/// Fits the ridge over `features` on `train` windows for each λ of `grid` and keeps
/// the one whose validation error at 1 s (the last step) on `val` is lowest, by the
/// figure `by` names ([`SelectBy`]). With no validation windows the first λ that fits
/// is kept.
///
/// # Errors
/// Too few training windows for the features, no λ that fits, or [`SelectBy::Volunteers`]
/// on windows whose volunteers the source does not know.
pub fn fit_ridge(
    src: &dyn WindowSource,
    train: &[usize],
    val: &[usize],
    features: LinearFeatures,
    grid: &[f64],
    by: SelectBy,
) -> Result<TunedRidge, TrainError> {
    let mut fit = LinearArFit::for_width(features, src.frame_width());
    let mut buf = BatchBuffers::default();
    for chunk in train.chunks(256) {
        src.fill(chunk, &mut buf)?;
        fit.add(&buf.view(src.map_cells()), &buf.targets)?;
    }
    let mut models = Vec::new();
    let mut last_error = None;
    for &l in grid {
        match fit.finish(l) {
            Ok(m) => models.push((l, Some(m))),
            Err(e) => {
                models.push((l, None));
                last_error = Some(e);
            }
        }
    }
    let mut errors = vec![GroupedErrors::default(); models.len()];
    for chunk in val.chunks(256) {
        src.fill(chunk, &mut buf)?;
        let view = buf.view(src.map_cells());
        for ((_, m), errors) in models.iter().zip(&mut errors) {
            let Some(m) = m else { continue };
            for (i, p) in m.predict(&view)?.iter().enumerate() {
                errors.add(src.volunteer_run(chunk[i]), step_error(p, &buf.targets, i, HORIZON - 1));
            }
        }
    }
    let mut tried: Vec<(f64, Option<f64>)> = Vec::with_capacity(models.len());
    for ((l, m), e) in models.iter().zip(&errors) {
        tried.push((*l, if m.is_some() && !val.is_empty() { Some(e.figure(by)?) } else { m.as_ref().map(|_| 0.0) }));
    }
    let best = tried
        .iter()
        .enumerate()
        .filter_map(|(i, (_, mae))| mae.filter(|m| m.is_finite()).map(|m| (i, m)))
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i);
    let Some(best) = best else {
        return Err(last_error.map_or_else(|| TrainError::Data("no ridge λ to try".into()), TrainError::Model));
    };
    let (ridge, model) = models.swap_remove(best);
    let model = model.ok_or_else(|| TrainError::Data("the chosen ridge did not fit".into()))?;
    Ok(TunedRidge { model, choice: RidgeChoice { ridge, tried } })
}
