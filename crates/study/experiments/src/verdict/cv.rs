//! `pia cv`: leave-volunteers-out cross-validation of a training configuration.
//!
//! The volunteers are shuffled and dealt into K folds. For each fold and seed the
//! fold's volunteers are held out; of the rest, a block of validation volunteers,
//! rotated with the seed, stops training early and tunes the ridge; the others train.
//! Every predictor is scored on the held-out volunteers only ([`super::score`]); each
//! volunteer is held out once per seed. A fold's finished result is kept on disk
//! (`fold<k>/seed<s>/result.json`), so an interrupted campaign resumes.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use burn::module::Module;
use burn::tensor::Device;
use pia_dataset::{LAYOUT_VERSION, Split, Splits, WindowSet};
use pia_model::{Artifact, Drift, Persistence, Predictor};
use pia_training::TrainConfig;
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use super::job::{VerdictError, ordered, write_json};
use super::{SkillTable, VolunteerScore, skill_table};

/// How to cross-validate (saved in `cv.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CvConfig {
    /// Folds of held-out volunteers.
    pub folds: usize,
    /// Training seeds (weights and batch order); each fold is trained once per seed.
    pub seeds: Vec<u64>,
    /// Validation volunteers per fold and seed (0: a sixth of the volunteers left
    /// after the fold's, at least 1).
    pub val_volunteers: usize,
    /// Seed of the shuffle that deals volunteers into folds.
    pub shuffle_seed: u64,
}

impl Default for CvConfig {
    fn default() -> Self {
        CvConfig { folds: 6, seeds: vec![7, 8, 9], val_volunteers: 0, shuffle_seed: 0 }
    }
}

/// One fold's volunteers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FoldPlan {
    /// The fold (0-based).
    pub fold: usize,
    /// Its held-out volunteers, sorted.
    pub test: Vec<String>,
    /// The validation volunteers for each seed (in [`CvConfig::seeds`]' order), sorted.
    pub val: Vec<Vec<String>>,
}

impl FoldPlan {
    /// The splits of seed number `s`: the fold's volunteers to test, the seed's to
    /// validation, everyone else to training.
    pub fn splits(&self, all: &[String], s: usize) -> Splits {
        let val = &self.val[s];
        let train = all.iter().filter(|v| !self.test.contains(v) && !val.contains(v)).cloned().collect();
        Splits { train, val: val.clone(), test: self.test.clone() }
    }
}

/// Deals `volunteers` (distinct, any order) into folds.
///
/// # Errors
/// [`VerdictError::Refused`] with fewer than 2 folds, no seed, or too few volunteers
/// for each fold to leave one to validate and one to train.
pub fn plan(volunteers: &[String], cfg: &CvConfig) -> Result<Vec<FoldPlan>, VerdictError> {
    let mut order: Vec<String> = volunteers.to_vec();
    order.sort();
    order.dedup();
    let n = order.len();
    if cfg.folds < 2 || cfg.seeds.is_empty() {
        return Err(VerdictError::Refused(format!(
            "{} folds and {} seeds: need ≥ 2 folds and a seed",
            cfg.folds,
            cfg.seeds.len()
        )));
    }
    let smallest_rest = n - n.div_ceil(cfg.folds);
    let n_val = if cfg.val_volunteers > 0 { cfg.val_volunteers } else { (smallest_rest / 6).max(1) };
    if n < cfg.folds || smallest_rest < n_val + 1 {
        return Err(VerdictError::Refused(format!(
            "{n} volunteers cannot make {} folds with {n_val} validation and at least 1 training volunteer each",
            cfg.folds
        )));
    }
    order.shuffle(&mut ChaCha8Rng::seed_from_u64(cfg.shuffle_seed));
    Ok((0..cfg.folds)
        .map(|f| {
            let mut test: Vec<String> = order.iter().skip(f).step_by(cfg.folds).cloned().collect();
            let rest: Vec<&String> = order.iter().filter(|v| !test.contains(v)).collect();
            let val = (0..cfg.seeds.len())
                .map(|s| {
                    let mut v: Vec<String> = (0..n_val).map(|j| rest[(s * n_val + j) % rest.len()].clone()).collect();
                    v.sort();
                    v
                })
                .collect();
            test.sort();
            FoldPlan { fold: f, test, val }
        })
        .collect())
}

/// One fold and seed's result (`fold<k>/seed<s>/result.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FoldResult {
    /// The fold.
    pub fold: usize,
    /// The seed.
    pub seed: u64,
    /// Its held-out volunteers' figures.
    pub per_volunteer: Vec<VolunteerScore>,
    /// The same over parts of their windows (`reached_goal`, `not_reached_goal`,
    /// `near_decision`, `away_from_decision`; a volunteer without windows in a part
    /// is not in it).
    #[serde(default)]
    pub subsets: BTreeMap<String, Vec<VolunteerScore>>,
    /// The best epoch (0: the start, the ridge itself).
    pub best_epoch: usize,
    /// Epochs run (after epoch 0).
    pub epochs: usize,
    /// Optimiser steps.
    pub steps: usize,
    /// Training wall time [s].
    pub train_seconds: f64,
    /// Training windows.
    pub train_windows: usize,
    /// The ridge's chosen λ.
    pub ridge: Option<f64>,
    /// The network's parameters.
    pub parameters: usize,
    /// The MLP baseline's kept epoch and epochs run (absent: scored before it existed).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mlp_epochs: Option<(usize, usize)>,
}

/// A row of the cross-validated figures: one predictor against one base.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CvRow {
    /// The predictor.
    pub model: String,
    /// The base.
    pub base: String,
    /// Skill per step over every held-out volunteer (each volunteer's MAE averaged over seeds).
    pub skill: Vec<super::SkillStat>,
    /// Skill at 1 s per seed.
    pub per_seed_1s: Vec<f64>,
    /// Skill at 1 s per fold (the fold's volunteers, seeds averaged).
    pub per_fold_1s: Vec<f64>,
    /// Folds whose skill at 1 s is above 0.
    pub folds_won: usize,
}

/// `cv.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CvReport {
    /// How it was run.
    pub cv: CvConfig,
    /// The training configuration every fold used.
    pub train: serde_json::Value,
    /// The folds.
    pub plan: Vec<FoldPlan>,
    /// Every fold and seed.
    pub results: Vec<FoldResult>,
    /// Each volunteer's MAE per step per predictor, averaged over seeds.
    pub per_volunteer: Vec<VolunteerScore>,
    /// Every predictor against each base.
    pub rows: Vec<CvRow>,
    /// The same rows over parts of the windows ([`FoldResult::subsets`]).
    #[serde(default)]
    pub subset_rows: BTreeMap<String, Vec<CvRow>>,
}

/// Seed-averaged volunteers' scores of `results`.
/// Which of a result's volunteer lists to summarise.
type Pick<'a> = &'a dyn Fn(&FoldResult) -> &[VolunteerScore];

fn average(results: &[&FoldResult], pick: Pick<'_>) -> Vec<VolunteerScore> {
    let mut by: BTreeMap<&str, Vec<&VolunteerScore>> = BTreeMap::new();
    for r in results {
        for v in pick(r) {
            by.entry(&v.volunteer).or_default().push(v);
        }
    }
    by.into_iter()
        .map(|(name, rows)| {
            let k = rows.len() as f64;
            let mut mae: BTreeMap<String, Vec<f64>> = BTreeMap::new();
            for r in &rows {
                for (p, m) in &r.mae_n {
                    let e = mae.entry(p.clone()).or_insert_with(|| vec![0.0; m.len()]);
                    for (a, b) in e.iter_mut().zip(m) {
                        *a += b / k;
                    }
                }
            }
            VolunteerScore {
                volunteer: name.to_owned(),
                runs: rows[0].runs,
                windows: rows[0].windows,
                outcomes: rows[0].outcomes.clone(),
                mae_n: mae,
            }
        })
        .collect()
}

fn names_of(v: &[VolunteerScore]) -> Vec<String> {
    v.first().map(|s| s.mae_n.keys().cloned().collect()).unwrap_or_default()
}

/// The rows of [`CvReport`] from the results.
pub fn summarise(cfg: &CvConfig, results: &[FoldResult], pick: Pick<'_>) -> (Vec<VolunteerScore>, Vec<CvRow>) {
    let all: Vec<&FoldResult> = results.iter().collect();
    let vols = average(&all, pick);
    let names = names_of(&vols);
    let table: SkillTable = skill_table(&names, &vols);
    let at_1s = |t: &SkillTable, m: &str, b: &str| t.get(m).and_then(|x| x.get(b)).map_or(f64::NAN, |s| s[s.len() - 1].value);
    let per_seed: Vec<SkillTable> = cfg
        .seeds
        .iter()
        .map(|s| {
            let v = average(&results.iter().filter(|r| r.seed == *s).collect::<Vec<_>>(), pick);
            skill_table(&names_of(&v), &v)
        })
        .collect();
    let per_fold: Vec<SkillTable> = (0..cfg.folds)
        .map(|f| {
            let v = average(&results.iter().filter(|r| r.fold == f).collect::<Vec<_>>(), pick);
            skill_table(&names_of(&v), &v)
        })
        .collect();
    let mut rows = Vec::new();
    for model in ordered(table.keys()) {
        for (base, skill) in &table[model] {
            let per_fold_1s: Vec<f64> = per_fold.iter().map(|t| at_1s(t, model, base)).collect();
            rows.push(CvRow {
                model: model.clone(),
                base: base.clone(),
                skill: skill.clone(),
                per_seed_1s: per_seed.iter().map(|t| at_1s(t, model, base)).collect(),
                folds_won: per_fold_1s.iter().filter(|s| **s > 0.0).count(),
                per_fold_1s,
            });
        }
    }
    (vols, rows)
}

/// What [`cross_validate`] tells its caller as it goes.
#[derive(Debug, Clone, PartialEq)]
pub enum CvEvent {
    /// A fold and seed starts training (`done` of `total` finished before it).
    Start {
        /// The fold.
        fold: usize,
        /// The seed.
        seed: u64,
        /// Finished so far.
        done: usize,
        /// All of them.
        total: usize,
    },
    /// A fold and seed was already done on disk.
    Resumed {
        /// The fold.
        fold: usize,
        /// The seed.
        seed: u64,
    },
    /// An epoch ended.
    Epoch(pia_training::EpochReport),
}

/// Settings added after trainings were saved whose value then was the only behaviour
/// there was, which is their default: a saved config without one trained with it
/// (section, key, value).
fn always_was() -> [(&'static str, &'static str, serde_json::Value); 2] {
    [("model", "map_input", serde_json::Value::Bool(true)), ("model", "map_pool", serde_json::Value::from(1))]
}

/// A finished fold is kept only if its model was trained as this campaign trains: a
/// `train_config.json` beside it that differs in a setting (or lacks one, made before the
/// setting existed, unless [`always_was`] says what it then was) is refused, so one
/// campaign never mixes two trainings. A fold whose model folder has no config (a result
/// brought in by hand) is taken as it is.
fn same_training(model_dir: &Path, tc: &TrainConfig) -> Result<(), VerdictError> {
    let path = model_dir.join("train_config.json");
    let Ok(text) = std::fs::read_to_string(&path) else { return Ok(()) };
    let mut saved: serde_json::Value =
        serde_json::from_str(&text).map_err(|source| VerdictError::Json { path: path.clone(), source })?;
    for (section, key, was) in always_was() {
        if let Some(s) = saved.get_mut(section).and_then(|s| s.as_object_mut()) {
            s.entry(key).or_insert(was);
        }
    }
    let now = serde_json::to_value(tc).map_err(|source| VerdictError::Json { path: path.clone(), source })?;
    let (Some(saved), Some(now)) = (saved.as_object(), now.as_object()) else {
        return Err(VerdictError::Refused(format!("{}: not a training configuration", path.display())));
    };
    let differ: Vec<&str> = now.iter().filter(|(k, v)| saved.get(*k) != Some(*v)).map(|(k, _)| k.as_str()).collect();
    if differ.is_empty() {
        return Ok(());
    }
    Err(VerdictError::Refused(format!(
        "{}: this fold was trained with another configuration ({} differ or are missing); remove its folder or choose another --out",
        path.display(),
        differ.join(", ")
    )))
}

/// Cross-validates `train_cfg` over `set`'s volunteers into `out` (`cv.json`,
/// `cv.md`, `skill_per_volunteer.png`, and `fold<k>/seed<s>/` with each model and
/// its result).
///
/// # Errors
/// A plan that cannot be made, a finished fold trained with another configuration, a
/// fold that cannot train, files that cannot be written.
pub fn cross_validate(
    set: &WindowSet,
    train_cfg: &TrainConfig,
    cfg: &CvConfig,
    out: &Path,
    device: &Device,
    on_event: &mut dyn FnMut(CvEvent),
) -> Result<CvReport, VerdictError> {
    // Trained as `train` trains it: the network sized by the windows (their inputs too).
    let sized = train_cfg.for_width(set.frame_width());
    let train_cfg = &sized;
    let volunteers: Vec<String> = {
        let mut v: Vec<String> = set.runs().iter().map(|r| r.volunteer.clone()).collect();
        v.sort();
        v.dedup();
        v
    };
    let folds = plan(&volunteers, cfg)?;
    let total = folds.len() * cfg.seeds.len();
    let mut results = Vec::new();
    for f in &folds {
        for (s, &seed) in cfg.seeds.iter().enumerate() {
            let dir = fold_dir(out, f.fold, seed);
            let result_path = dir.join("result.json");
            let model_dir = dir.join("model");
            let mut tc = train_cfg.clone();
            tc.seed = seed;
            if let Ok(text) = std::fs::read_to_string(&result_path)
                && let Ok(mut r) = serde_json::from_str::<FoldResult>(&text)
            {
                same_training(&model_dir, &tc)?;
                // A result from before the subsets or the MLP were kept: scored again from
                // its saved model (the MLP fitted as a new fold's is).
                if r.subsets.is_empty() || r.mlp_epochs.is_none() || r.per_volunteer.iter().any(|v| !v.mae_n.contains_key("mlp"))
                {
                    let fold_set = set.clone().with_splits(f.splits(&volunteers, s))?;
                    let (per_volunteer, subsets, _, mlp_epochs) = score_fold(&fold_set, &model_dir, &tc, device)?;
                    (r.per_volunteer, r.subsets, r.mlp_epochs) = (per_volunteer, subsets, Some(mlp_epochs));
                    write_json(&result_path, &r)?;
                }
                on_event(CvEvent::Resumed { fold: f.fold, seed });
                results.push(r);
                continue;
            }
            on_event(CvEvent::Start { fold: f.fold, seed, done: results.len(), total });
            let fold_set = set.clone().with_splits(f.splits(&volunteers, s))?;
            let norm = fold_set.normalisation().cloned().ok_or_else(|| VerdictError::Refused("no normalisation".into()))?;
            let started = std::time::Instant::now();
            let rep = pia_training::train(&fold_set, &norm, LAYOUT_VERSION, &tc, &model_dir, false, device, &mut |e, _| {
                on_event(CvEvent::Epoch(e.clone()))
            })?;
            let train_seconds = started.elapsed().as_secs_f64();
            let (per_volunteer, subsets, parameters, mlp_epochs) = score_fold(&fold_set, &model_dir, &tc, device)?;
            let r = FoldResult {
                fold: f.fold,
                seed,
                per_volunteer,
                subsets,
                best_epoch: rep.best_epoch,
                epochs: rep.epochs.iter().filter(|e| e.epoch > 0).count(),
                steps: rep.steps,
                train_seconds,
                train_windows: rep.train_windows,
                ridge: rep.ridge.as_ref().map(|c| c.ridge),
                parameters,
                mlp_epochs: Some(mlp_epochs),
            };
            write_json(&result_path, &r)?;
            results.push(r);
        }
    }
    let (per_volunteer, rows) = summarise(cfg, &results, &|r| &r.per_volunteer);
    let parts: std::collections::BTreeSet<String> = results.iter().flat_map(|r| r.subsets.keys().cloned()).collect();
    let subset_rows = parts
        .into_iter()
        .map(|p| {
            let rows = summarise(cfg, &results, &|r| r.subsets.get(&p).map_or(&[][..], |v| v.as_slice())).1;
            (p.clone(), rows)
        })
        .collect();
    let train = serde_json::to_value(train_cfg).map_err(|source| VerdictError::Json { path: out.join("cv.json"), source })?;
    let report = CvReport { cv: cfg.clone(), train, plan: folds, results, per_volunteer, rows, subset_rows };
    std::fs::create_dir_all(out).map_err(|source| VerdictError::File { path: out.to_owned(), source })?;
    write_json(&out.join("cv.json"), &report)?;
    let md = out.join("cv.md");
    std::fs::write(&md, render(&report)).map_err(|source| VerdictError::File { path: md, source })?;
    plot_volunteers(&report, &out.join("skill_per_volunteer.png"))?;
    Ok(report)
}

/// A fold's saved model and its ridge, the MLP (fitted here on the fold's training
/// volunteers, its epoch kept by the training's `select_by` on its validation ones, seeded
/// by the fold's seed), drift and persistence scored on the fold's held-out volunteers:
/// their figures over all their windows, over each part, the network's parameters and
/// the MLP's kept epoch and epochs run.
#[allow(clippy::type_complexity)]
fn score_fold(
    fold_set: &WindowSet,
    model_dir: &Path,
    tc: &TrainConfig,
    device: &Device,
) -> Result<(Vec<VolunteerScore>, BTreeMap<String, Vec<VolunteerScore>>, usize, (usize, usize)), VerdictError> {
    let a = Artifact::load(model_dir, LAYOUT_VERSION, device)?;
    let linear = a.linear.clone().ok_or_else(|| VerdictError::Refused("the fold's model has no linear.json".into()))?;
    let mlp_cfg = pia_training::MlpConfig { seed: tc.seed, ..Default::default() };
    let (train, val) = (fold_set.indices(Split::Train), fold_set.indices(Split::Val));
    let mlp = pia_training::fit_mlp(fold_set, &train, &val, &mlp_cfg, tc.select_by)?;
    let preds: [&dyn Predictor; 5] = [&a.predictor, &linear, &mlp, &Drift, &Persistence];
    let idx = fold_set.indices(Split::Test);
    let (_, errors) = pia_training::evaluate_windows(fold_set, &idx, "test", &preds, 2.0, 64, 0.0)?;
    let names: Vec<String> = preds.iter().map(|p| p.name().to_owned()).collect();
    let info = super::job::window_info(fold_set, &idx)?;
    let v = super::score(&names, &errors, &info);
    let subsets = super::PARTS
        .iter()
        .map(|(name, keep)| ((*name).to_owned(), super::per_volunteer(&names, &errors, &info, keep)))
        .filter(|(_, v)| !v.is_empty())
        .collect();
    Ok((v.per_volunteer, subsets, a.predictor.model().num_params(), (mlp.kept_epoch, mlp.epochs)))
}

/// `cv.md`: each predictor against each base at 0.1, 0.5 and 1 s with its interval,
/// folds won, the spread over seeds, and the training's cost.
pub fn render(r: &CvReport) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let n_vol = r.per_volunteer.len();
    let _ = writeln!(
        s,
        "# Cross-validation: {} folds × {} seeds, {n_vol} volunteers held out once per seed\n",
        r.cv.folds,
        r.cv.seeds.len()
    );
    let _ = writeln!(
        s,
        "Skill = 1 − exp(mean over volunteers of ln(MAE_model / MAE_base)), each volunteer's runs weighted equally and its MAE averaged over seeds; [95 % interval, bootstrap over volunteers]; p: Wilcoxon signed-rank over volunteers.\n"
    );
    let _ = writeln!(s, "| predictor | vs | skill @0.1 s | skill @0.5 s | skill @1 s | p @1 s | folds won | seeds' range @1 s |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
    let pct = |x: &super::SkillStat| format!("{:+.1} % [{:+.1}, {:+.1}]", x.value * 100.0, x.ci95[0] * 100.0, x.ci95[1] * 100.0);
    for row in &r.rows {
        let (lo, hi) = row.per_seed_1s.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(*v), b.max(*v)));
        let k = row.skill.len();
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {}/{} | {:+.1} … {:+.1} % |",
            row.model,
            row.base,
            pct(&row.skill[0]),
            pct(&row.skill[k / 2 - 1]),
            pct(&row.skill[k - 1]),
            row.skill[k - 1].wilcoxon_p.map_or("-".into(), |p| format!("{p:.3}")),
            row.folds_won,
            row.per_fold_1s.len(),
            lo * 100.0,
            hi * 100.0
        );
    }
    if !r.subset_rows.is_empty() {
        let _ = writeln!(s, "\nBy part of the held-out windows, at 1 s (a volunteer counts in a part where it has windows):\n");
        let _ = writeln!(s, "| part | predictor | vs | volunteers | skill @1 s | p | folds won |");
        let _ = writeln!(s, "|---|---|---|---|---|---|---|");
        for (part, rows) in &r.subset_rows {
            for row in rows.iter().filter(|x| x.model == "cnn_lstm" || (x.model == "linear" && x.base == "persistence")) {
                let k = &row.skill[row.skill.len() - 1];
                let _ = writeln!(
                    s,
                    "| {part} | {} | {} | {} | {} | {} | {}/{} |",
                    row.model,
                    row.base,
                    k.volunteers,
                    pct(k),
                    k.wilcoxon_p.map_or("-".into(), |p| format!("{p:.3}")),
                    row.folds_won,
                    row.per_fold_1s.iter().filter(|v| v.is_finite()).count()
                );
            }
        }
    }
    let mean = |f: &dyn Fn(&FoldResult) -> f64| r.results.iter().map(f).sum::<f64>() / r.results.len().max(1) as f64;
    let _ = writeln!(
        s,
        "\nTraining per fold and seed (mean of {}): {:.0} optimiser steps, {:.1} epochs (best {:.1}), {:.0} s, {:.0} training windows, {} parameters; ridge λ {}.",
        r.results.len(),
        mean(&|x| x.steps as f64),
        mean(&|x| x.epochs as f64),
        mean(&|x| x.best_epoch as f64),
        mean(&|x| x.train_seconds),
        mean(&|x| x.train_windows as f64),
        r.results.first().map_or(0, |x| x.parameters),
        {
            let mut l: Vec<String> = r.results.iter().filter_map(|x| x.ridge.map(|v| format!("{v:e}"))).collect();
            l.sort();
            l.dedup();
            l.join(", ")
        }
    );
    s
}

/// `skill_per_volunteer.png`: each volunteer's skill at 1 s of the CNN-LSTM against
/// the ridge (bars, ± the spread over seeds), the cohort's skill dashed.
fn plot_volunteers(r: &CvReport, path: &Path) -> Result<(), VerdictError> {
    let Some(row) = r.rows.iter().find(|x| x.model == "cnn_lstm" && x.base == "linear") else { return Ok(()) };
    let k = row.skill.len() - 1;
    let ratio = |v: &VolunteerScore| 1.0 - v.mae_n["cnn_lstm"][k] / v.mae_n["linear"][k];
    let groups: Vec<String> = r.per_volunteer.iter().map(|v| v.volunteer.clone()).collect();
    let values: Vec<(f64, f64)> = r
        .per_volunteer
        .iter()
        .map(|v| {
            let per: Vec<f64> = r
                .results
                .iter()
                .flat_map(|x| x.per_volunteer.iter().filter(|p| p.volunteer == v.volunteer))
                .map(&ratio)
                .collect();
            let m = per.iter().sum::<f64>() / per.len().max(1) as f64;
            let sd = (per.iter().map(|x| (x - m).powi(2)).sum::<f64>() / per.len().max(1) as f64).sqrt();
            (ratio(v), sd)
        })
        .collect();
    let lo = values.iter().map(|v| v.0 - v.1).fold(-0.1, f64::min);
    let hi = values.iter().map(|v| v.0 + v.1).fold(0.1, f64::max);
    let s = &row.skill[k];
    let caption = format!(
        "CNN-LSTM vs ridge at 1 s per held-out volunteer · cohort {:+.1} % [{:+.1}, {:+.1}] (dashed)",
        s.value * 100.0,
        s.ci95[0] * 100.0,
        s.ci95[1] * 100.0
    );
    let series = [crate::viz::BarSeries { name: "1 − MAE_cnn / MAE_ridge".into(), values }];
    crate::viz::grouped_bars(&groups, &series, (lo, hi), "skill", Some(s.value), &[], &caption, path)?;
    Ok(())
}

/// The folder of one fold and seed.
pub fn fold_dir(out: &Path, fold: usize, seed: u64) -> PathBuf {
    out.join(format!("fold{fold}")).join(format!("seed{seed}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn folds_hold_each_volunteer_out_once_and_rotate_validation_with_the_seed() {
        let vols: Vec<String> = (0..24).map(|i| format!("v{i:02}")).collect();
        let cfg = CvConfig::default();
        let p = plan(&vols, &cfg).unwrap();
        assert_eq!(p.len(), 6);
        let mut held: Vec<&String> = p.iter().flat_map(|f| &f.test).collect();
        held.sort();
        assert_eq!(held, vols.iter().collect::<Vec<_>>());
        for f in &p {
            assert_eq!(f.test.len(), 4);
            for s in 0..3 {
                let sp = f.splits(&vols, s);
                assert_eq!(sp.val.len(), 20 / 6);
                assert!(sp.val.iter().all(|v| !f.test.contains(v)));
                assert_eq!(sp.train.len() + sp.val.len() + sp.test.len(), 24);
            }
            assert_ne!(f.val[0], f.val[1], "validation rotates with the seed");
        }
        // Another shuffle seed deals other folds; too few volunteers are refused.
        let q = plan(&vols, &CvConfig { shuffle_seed: 1, ..cfg.clone() }).unwrap();
        assert_ne!(p[0].test, q[0].test);
        assert!(plan(&vols[..5], &cfg).is_err());
        assert!(plan(&vols, &CvConfig { folds: 1, ..cfg }).is_err());
    }
}
