//! `pia evaluate`: a model and the baselines on any window set, with the model's own
//! normalisation and baselines, scored per volunteer (`evaluation.json`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use burn::tensor::Device;
use pia_dataset::{LAYOUT_VERSION, Split, WindowSet};
use pia_model::{Artifact, Drift, LinearAr, LinearFeatures, Normalisation, Persistence, Predictor};
use pia_training::{Evaluation, RidgeChoice};
use pia_window::{Feature, N_SCALARS};
use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::{DECISION_RADIUS_M, Verdict, WindowInfo, score};

/// What can stop an evaluation or a cross-validation.
#[derive(Debug, Error)]
pub enum VerdictError {
    /// The windows could not be read or split.
    #[error("windows")]
    Windows(#[from] pia_dataset::WindowError),
    /// The model could not be loaded or failed.
    #[error("model")]
    Model(#[from] pia_model::ModelError),
    /// Training or evaluation failed.
    #[error("training or evaluation")]
    Train(#[from] pia_training::TrainError),
    /// The model cannot take these windows, or the request cannot be honoured.
    #[error("{0}")]
    Refused(String),
    /// A file could not be written.
    #[error("{}", path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        #[source]
        source: std::io::Error,
    },
    /// A JSON file could not be written or read.
    #[error("{}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// What serde said.
        #[source]
        source: serde_json::Error,
    },
    /// A figure could not be drawn.
    #[error("figure")]
    Figure(#[from] crate::viz::VizError),
}

pub(crate) fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<(), VerdictError> {
    let text = serde_json::to_string_pretty(value).map_err(|source| VerdictError::Json { path: path.to_owned(), source })?;
    std::fs::write(path, text).map_err(|source| VerdictError::File { path: path.to_owned(), source })
}

/// Which windows to score: one split, or every window (a set the model never saw).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Selection {
    /// One split's windows.
    Split(Split),
    /// All the set's windows.
    All,
}

impl Selection {
    /// The windows' indices.
    pub fn indices(self, set: &WindowSet) -> Vec<usize> {
        match self {
            Selection::Split(s) => set.indices(s),
            Selection::All => (0..set.len()).collect(),
        }
    }

    /// `train`, `val`, `test` or `all`.
    pub fn as_str(self) -> &'static str {
        match self {
            Selection::Split(s) => s.as_str(),
            Selection::All => "all",
        }
    }
}

/// `--split`: `train`, `val`, `test` or `all`.
#[cfg(feature = "clap")]
impl clap::ValueEnum for Selection {
    fn value_variants<'a>() -> &'a [Self] {
        &[Selection::Split(Split::Train), Selection::Split(Split::Val), Selection::Split(Split::Test), Selection::All]
    }

    fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
        Some(match self {
            Selection::Split(s) => clap::ValueEnum::to_possible_value(s)?,
            Selection::All => clap::builder::PossibleValue::new("all"),
        })
    }
}

/// Where the linear baseline and the input statistics came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// `model` (the artifact's, from its training split) or `windows` (the set's own
    /// training split: no model given).
    pub normalisation: String,
    /// `model` or `fitted` (on the set's training split, λ on its validation split).
    pub linear: String,
    /// The linear baseline's features.
    pub linear_features: LinearFeatures,
    /// How its λ was chosen, when fitted here.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ridge: Option<RidgeChoice>,
}

/// `evaluation.json`: the pooled figures of [`Evaluation`] (over windows, kept for
/// the calibration measures), the per-volunteer [`Verdict`] and where the
/// normalisation and baselines came from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvaluationFile {
    /// Pooled over windows.
    #[serde(flatten)]
    pub pooled: Evaluation,
    /// Per volunteer.
    #[serde(flatten)]
    pub verdict: Verdict,
    /// Provenance of the statistics and the baselines.
    pub provenance: Provenance,
}

/// Features whose statistics a model's and a window set's must roughly share:
/// forces and velocities (a set in other units, or of another robot, fails here);
/// pose and goal depend on the map and are not compared.
const COMPARED: [Feature; 6] = [
    Feature::HumanForceX,
    Feature::HumanForceY,
    Feature::EnvForceX,
    Feature::EnvForceY,
    Feature::VelocityLinear,
    Feature::VelocityAngular,
];
/// A feature's deviation in the set over the model's beyond which (or below whose
/// inverse) the set is refused.
pub const STD_RATIO_LIMIT: f32 = 20.0;

/// Refuses windows whose forces or velocities a model's statistics cannot take:
/// a deviation [`STD_RATIO_LIMIT`] times the model's or more (or less), or a mean
/// more than 10 of the model's deviations away (mN for N, deg/s for rad/s).
pub fn check_statistics(model: &Normalisation, set: &WindowSet, idx: &[usize]) -> Result<(), VerdictError> {
    let mut frames = Vec::new();
    for &w in idx.iter().step_by((idx.len() / 2000).max(1)) {
        frames.extend(set.raw_past_scalars(w)?);
    }
    let Some(own) = Normalisation::from_frames(frames.iter()) else { return Ok(()) };
    let (mm, ms, om, os) = (&model.mean, &model.std, &own.mean, &own.std);
    for f in COMPARED {
        let i = f.index();
        if i >= N_SCALARS || ms[i] <= 1e-6 || os[i] <= 1e-6 {
            continue;
        }
        let ratio = os[i] / ms[i];
        let shift = (om[i] - mm[i]).abs() / ms[i];
        if !(1.0 / STD_RATIO_LIMIT..=STD_RATIO_LIMIT).contains(&ratio) || shift > 10.0 {
            return Err(VerdictError::Refused(format!(
                "the windows' {} (mean {:.3}, sd {:.3}) is not what the model was trained on (mean {:.3}, sd {:.3}): other units or another robot?",
                f.name(),
                om[i],
                os[i],
                mm[i],
                ms[i]
            )));
        }
    }
    Ok(())
}

/// Each window's volunteer, run, outcome and nearness to a decision point (from its
/// scenario's map where the scenario is a built-in or a file that loads).
pub fn window_info(set: &WindowSet, idx: &[usize]) -> Result<Vec<WindowInfo>, VerdictError> {
    let mut decisions: BTreeMap<String, Option<Vec<[f64; 2]>>> = BTreeMap::new();
    let (px, py) = (Feature::PoseX.index(), Feature::PoseY.index());
    idx.iter()
        .map(|&w| {
            let run = set.run_of(w)?;
            let window = set.window(w)?;
            let points = decisions.entry(run.scenario.clone()).or_insert_with(|| {
                let s = pia_sim::Scenario::load(&run.scenario).ok()?;
                let d: Vec<[f64; 2]> = s.map.decisions.iter().map(|d| d.at).collect();
                (!d.is_empty()).then_some(d)
            });
            let near_decision = match points {
                Some(points) => {
                    let last = *set.raw_past_scalars(w)?.last().ok_or_else(|| VerdictError::Refused("an empty window".into()))?;
                    let (x, y) = (f64::from(last[px]), f64::from(last[py]));
                    Some(points.iter().any(|p| (p[0] - x).hypot(p[1] - y) <= DECISION_RADIUS_M))
                }
                None => None,
            };
            Ok(WindowInfo { volunteer: run.volunteer.clone(), run: window.run, outcome: run.outcome.clone(), near_decision })
        })
        .collect()
}

/// An evaluation's result: the file written and where.
#[derive(Debug, Clone)]
pub struct Evaluated {
    /// `evaluation.json`'s content.
    pub file: EvaluationFile,
    /// The files written.
    pub written: Vec<PathBuf>,
}

/// Scores `model` (or only the baselines) on the windows `selection` picks of the set
/// in `data`, writing `evaluation.json`, `error_vs_horizon.png` and `reliability.png`
/// into `out`. With a model its normalisation and its own linear baseline are used
/// and the set's statistics are checked against them ([`check_statistics`]); a
/// layout or grid it cannot take is refused. Without a model the baselines are
/// fitted on the set's training split (λ on its validation split), which `all`
/// would score on their own training windows: refused.
///
/// # Errors
/// [`VerdictError::Refused`] with the reason, or what loading, predicting or writing met.
///
/// Why it is long: `pia evaluate` as one sequence: the model and its own baselines
/// loaded and checked against the set, every predictor scored per window, calibrated
/// and written with its figures.
pub fn evaluate(
    model: Option<&Path>,
    data: &Path,
    selection: Selection,
    out: &Path,
    tolerance_n: f64,
    device: &Device,
) -> Result<Evaluated, VerdictError> {
    let set = WindowSet::load(data)?;
    let artifact = model.map(|m| Artifact::load(m, LAYOUT_VERSION, device)).transpose()?;
    let idx = selection.indices(&set);
    if idx.is_empty() {
        return Err(VerdictError::Refused(format!("{}: no windows in the {} split", data.display(), selection.as_str())));
    }
    let (set, linear, provenance) = match &artifact {
        Some(a) => {
            if a.meta.map_cells != set.config().map_cells {
                return Err(VerdictError::Refused(format!(
                    "the model takes {0} × {0} maps, the windows have {1} × {1}",
                    a.meta.map_cells,
                    set.config().map_cells
                )));
            }
            if let Some(m) = model.map(|m| m.join(pia_dataset::DATASET_MANIFEST_FILE)).filter(|p| p.exists()) {
                let text = pia_files::read_text(&m, pia_files::Kind::Document)
                    .map_err(|e| VerdictError::Refused(format!("{}: {e}", m.display())))?;
                let trained: pia_dataset::WindowManifest =
                    serde_json::from_str(&text).map_err(|source| VerdictError::Json { path: m.clone(), source })?;
                if trained.config.target_frame != set.config().target_frame {
                    return Err(VerdictError::Refused(format!(
                        "the model predicts the future forces in the {} frame, the windows' targets are in the {} frame",
                        trained.config.target_frame.as_str(),
                        set.config().target_frame.as_str()
                    )));
                }
                if !trained.config.same_layout(set.config()) {
                    return Err(VerdictError::Refused(format!(
                        "the windows' layout (past {}, future {}, dt {} s, map {} cells of {} m) is not the model's (past {}, future {}, dt {} s, map {} cells of {} m)",
                        set.config().past,
                        set.config().future,
                        set.config().dt_s,
                        set.config().map_cells,
                        set.config().map_resolution_m,
                        trained.config.past,
                        trained.config.future,
                        trained.config.dt_s,
                        trained.config.map_cells,
                        trained.config.map_resolution_m
                    )));
                }
            }
            if a.meta.inputs != set.config().inputs {
                return Err(VerdictError::Refused(format!(
                    "the model reads the optional inputs {:?}, the windows have {:?}",
                    a.meta.inputs,
                    set.config().inputs
                )));
            }
            check_statistics(&a.meta.normalisation, &set, &idx)?;
            let linear = match &a.linear {
                Some(l) => l.clone(),
                None => return Err(VerdictError::Refused("the model has no linear.json: retrain it".into())),
            };
            let p = Provenance {
                normalisation: "model".into(),
                linear: "model".into(),
                linear_features: linear.features,
                ridge: None,
            };
            let set = set.with_normalisation(&a.meta.normalisation).with_input_normalisation(a.meta.input_normalisation.as_ref());
            (set, linear, p)
        }
        None => {
            if selection == Selection::All {
                return Err(VerdictError::Refused(
                    "--split all needs --model: baselines fitted on these windows would be scored on their own training windows"
                        .into(),
                ));
            }
            if set.normalisation().is_none() {
                return Err(VerdictError::Refused(format!(
                    "{}: the windows have no training split to fit the baselines and normalise on",
                    data.display()
                )));
            }
            let tuned = pia_training::fit_ridge(
                &set,
                &set.indices(Split::Train),
                &set.indices(Split::Val),
                LinearFeatures::History,
                &pia_training::RIDGE_GRID,
                // As `pia evaluate` always has: λ by the validation windows' MAE.
                pia_training::SelectBy::Windows,
            )?;
            let p = Provenance {
                normalisation: "windows".into(),
                linear: "fitted".into(),
                linear_features: tuned.model.features,
                ridge: Some(tuned.choice),
            };
            (set, tuned.model, p)
        }
    };
    let linear: LinearAr = linear;
    let mut points: Vec<&dyn Predictor> = Vec::new();
    if let Some(a) = &artifact {
        points.push(&a.predictor);
    }
    points.extend([&Persistence as &dyn Predictor, &Drift, &linear]);
    // Each point predictor as a Gaussian per step, fitted on windows outside the
    // scored ones (none for `all`: the predictions stay as they come).
    let calibrated = match selection {
        Selection::Split(s) => pia_training::calibrate(&set, s, &points, 64)?,
        Selection::All => None,
    };
    let preds: Vec<&dyn Predictor> = match &calibrated {
        Some(c) => c.iter().map(|c| c as &dyn Predictor).collect(),
        None => points,
    };
    let (pooled, errors) =
        pia_training::evaluate_windows(&set, &idx, selection.as_str(), &preds, tolerance_n, 64, pia_model::ADAPTATION_RATE)?;
    let names: Vec<String> = preds.iter().map(|p| p.name().to_owned()).collect();
    let verdict = score(&names, &errors, &window_info(&set, &idx)?);
    let file = EvaluationFile { pooled, verdict, provenance };
    std::fs::create_dir_all(out).map_err(|source| VerdictError::File { path: out.to_owned(), source })?;
    let written = vec![out.join("evaluation.json"), out.join("error_vs_horizon.png"), out.join("reliability.png")];
    write_json(&written[0], &file)?;
    plot_horizon(&file, &written[1], data)?;
    plot_reliability(&file.pooled, &written[2], data)?;
    Ok(Evaluated { file, written })
}

/// The order figures and tables list predictors in.
pub const ORDER: [&str; 5] = ["cnn_lstm", "linear", "mlp", "drift", "persistence"];

/// Names sorted by [`ORDER`], others after.
pub fn ordered<'a>(names: impl Iterator<Item = &'a String>) -> Vec<&'a String> {
    let mut v: Vec<&String> = names.collect();
    v.sort_by_key(|n| ORDER.iter().position(|o| o == n).unwrap_or(ORDER.len()));
    v
}

/// `error_vs_horizon.png`: each predictor's MAE per step averaged over volunteers,
/// and its pooled success rate.
fn plot_horizon(file: &EvaluationFile, path: &Path, data: &Path) -> Result<(), VerdictError> {
    let ev = &file.pooled;
    let title = format!(
        "{} windows of {} · {} volunteers · MAE over volunteers · success within {} N",
        ev.split,
        data.display(),
        file.verdict.per_volunteer.len(),
        ev.tolerance_n
    );
    let series: Vec<crate::viz::HorizonSeries> = ordered(ev.predictors.keys())
        .into_iter()
        .map(|n| crate::viz::HorizonSeries {
            name: n.clone(),
            mae_n: file.verdict.mae_n.get(n).cloned().unwrap_or_else(|| ev.predictors[n].mae_n.clone()),
            success_rate: ev.predictors[n].success_rate.clone(),
        })
        .collect();
    Ok(crate::viz::plot_horizon(&series, pia_window::DT_S, &title, path)?)
}

/// `reliability.png`: each calibrated predictor's coverage against its nominal level,
/// and its 90 % region's coverage per horizon step.
fn plot_reliability(ev: &Evaluation, path: &Path, data: &Path) -> Result<(), VerdictError> {
    let title = format!("calibration on the {} windows of {} · {} windows", ev.split, data.display(), ev.windows);
    let series: Vec<crate::viz::ReliabilitySeries> = ev
        .calibration
        .iter()
        .map(|(n, c)| crate::viz::ReliabilitySeries {
            name: n.clone(),
            levels: c.levels.clone(),
            coverage: c.coverage.clone(),
            coverage_90: c.coverage_90.clone(),
            fixed_coverage_90: c.fixed_coverage_90.clone(),
        })
        .collect();
    Ok(crate::viz::plot_reliability(&series, pia_window::DT_S, &title, path)?)
}

/// The text `pia evaluate` prints: per predictor the MAE at 0.1 and 1 s over
/// volunteers, and the CNN-LSTM's skill at 1 s against each base with its interval
/// (the ridge's, without a model).
pub fn render(file: &EvaluationFile) -> String {
    use std::fmt::Write as _;
    let v = &file.verdict;
    let mut s = String::new();
    let ev = &file.pooled;
    let _ = writeln!(
        s,
        "{} windows ({} split) of {} volunteers, {} runs; MAE per volunteer, runs weighted equally",
        ev.windows,
        ev.split,
        v.per_volunteer.len(),
        v.per_volunteer.iter().map(|p| p.runs).sum::<usize>()
    );
    let _ = writeln!(s, "{:<12} {:>10} {:>10} {:>12}", "predictor", "MAE@0.1s", "MAE@1s", "success@1s");
    for n in ordered(v.mae_n.keys()) {
        let m = &v.mae_n[n];
        let ok = ev.predictors.get(n).map_or(f64::NAN, |p| p.success_rate[9] * 100.0);
        let _ = writeln!(s, "{n:<12} {:>9.3}N {:>9.3}N {:>11.1}%", m[0], m[9], ok);
    }
    // The learned model against each base (without one, the ridge against the others);
    // every pair is in evaluation.json.
    let lead = if v.skill.contains_key("cnn_lstm") { "cnn_lstm" } else { "linear" };
    for model in ordered(v.skill.keys()).into_iter().filter(|m| *m == lead) {
        for (base, steps) in &v.skill[model] {
            let k = &steps[9];
            let p = k.wilcoxon_p.map_or("-".to_owned(), |p| format!("{p:.3}"));
            let _ = writeln!(
                s,
                "skill at 1 s of {model} vs {base}: {:+.1} % [{:+.1}, {:+.1}] (better for {}/{} volunteers, Wilcoxon p {p})",
                k.value * 100.0,
                k.ci95[0] * 100.0,
                k.ci95[1] * 100.0,
                k.better,
                k.volunteers
            );
        }
    }
    for (name, c) in &ev.calibration {
        let (a, b, nll) = (c.coverage_90[0] * 100.0, c.coverage_90[9] * 100.0, c.nll[9]);
        let _ = writeln!(s, "{name:<12} 90 % region covers {a:.1}% at 0.1 s, {b:.1}% at 1 s; NLL@1s {nll:.2}");
    }
    s
}
