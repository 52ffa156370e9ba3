//! The predictor's verdict per volunteer: each run's windows averaged first, each
//! volunteer's runs weighted equally, the cohort's figures as statistics over
//! volunteers (never over windows, which overlap and are autocorrelated).
//!
//! - [`score`]: per-window errors → [`Verdict`] (`per_volunteer`, `skill`, subsets);
//! - [`job::evaluate`]: `pia evaluate` (a model on any window set, with its own
//!   normalisation and baselines);
//! - [`cv::cross_validate`]: `pia cv`, leave-volunteers-out cross-validation.

pub mod cv;
pub mod job;

use std::collections::BTreeMap;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use pia_model::HORIZON;

/// The predictors every other is measured against, when present.
pub const BASES: [&str; 4] = ["persistence", "drift", "linear", "mlp"];
/// Bootstrap resamples of the volunteers for a skill's interval.
pub const BOOTSTRAP: usize = 10_000;
/// The bootstrap's seed (fixed: the same errors give the same interval).
pub const BOOTSTRAP_SEED: u64 = 0x5eed_0fb0_0700;
/// Windows whose robot is this close to a decision point are "near" it [m].
pub const DECISION_RADIUS_M: f64 = 1.5;

/// What the scorer knows of one evaluated window.
#[derive(Debug, Clone, PartialEq)]
pub struct WindowInfo {
    /// Its volunteer.
    pub volunteer: String,
    /// Its run (an index unique within the set).
    pub run: u32,
    /// How its run ended, where recorded.
    pub outcome: Option<String>,
    /// Whether the robot was within [`DECISION_RADIUS_M`] of a decision point at
    /// the window's last past frame; `None` where the scenario has no decision points
    /// or is not known.
    pub near_decision: Option<bool>,
}

/// One volunteer's figures (`evaluation.json`'s `per_volunteer`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct VolunteerScore {
    /// The volunteer.
    pub volunteer: String,
    /// Runs with windows.
    pub runs: usize,
    /// Windows.
    pub windows: usize,
    /// Runs by outcome (`goal`, `timeout`, ..., `unknown`).
    pub outcomes: BTreeMap<String, usize>,
    /// By predictor, the MAE per horizon step [N]: each run's windows averaged,
    /// then the runs averaged.
    pub mae_n: BTreeMap<String, Vec<f64>>,
}

/// A predictor's skill against a base at one horizon step, over volunteers.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SkillStat {
    /// `1 − exp(mean over volunteers of ln(MAE_model / MAE_base))`: 0.2 is 20 %
    /// less error than the base for the typical volunteer.
    pub value: f64,
    /// Its 95 % interval, percentile bootstrap over volunteers ([`BOOTSTRAP`]).
    pub ci95: [f64; 2],
    /// Two-sided Wilcoxon signed-rank test of the volunteers' log ratios
    /// (`None` with fewer than 2 volunteers or all ratios 1).
    pub wilcoxon_p: Option<f64>,
    /// Volunteers in it.
    pub volunteers: usize,
    /// Volunteers for whom the model's error is below the base's.
    pub better: usize,
}

/// By predictor, by base, one [`SkillStat`] per horizon step.
pub type SkillTable = BTreeMap<String, BTreeMap<String, Vec<SkillStat>>>;

/// The figures of a part of the windows (runs that reached the goal, windows near a
/// decision point, ...).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Subset {
    /// Volunteers with windows in it.
    pub volunteers: usize,
    /// Runs with windows in it.
    pub runs: usize,
    /// Windows in it.
    pub windows: usize,
    /// By predictor, the MAE per step averaged over volunteers [N].
    pub mae_n: BTreeMap<String, Vec<f64>>,
    /// Skills as in [`Verdict::skill`].
    pub skill: SkillTable,
}

/// The per-volunteer verdict (`evaluation.json`'s `per_volunteer`, `mae_n`,
/// `skill` and `subsets`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Verdict {
    /// Each volunteer's figures.
    pub per_volunteer: Vec<VolunteerScore>,
    /// By predictor, the MAE per step averaged over volunteers [N].
    pub mae_n: BTreeMap<String, Vec<f64>>,
    /// Every predictor against each base of [`BASES`] it is not.
    pub skill: SkillTable,
    /// `reached_goal`, `not_reached_goal`, `near_decision`, `away_from_decision`
    /// (those with windows).
    pub subsets: BTreeMap<String, Subset>,
}

type Keep = fn(&WindowInfo) -> bool;

/// The parts of the windows scored apart, by name.
pub(crate) const PARTS: [(&str, Keep); 4] = [
    ("reached_goal", |w| w.outcome.as_deref() == Some(pia_msgs::Outcome::Goal.as_str())),
    ("not_reached_goal", |w| w.outcome.as_deref().is_some_and(|o| o != pia_msgs::Outcome::Goal.as_str())),
    ("near_decision", |w| w.near_decision == Some(true)),
    ("away_from_decision", |w| w.near_decision == Some(false)),
];

/// Each volunteer's MAE per step per predictor over the windows `keep` selects:
/// runs' windows averaged, then runs averaged. `errors[p][i]` is predictor `p`'s error
/// on window `i` of `info`.
pub(crate) fn per_volunteer(
    names: &[String],
    errors: &[Vec<[f32; HORIZON]>],
    info: &[WindowInfo],
    keep: &dyn Fn(&WindowInfo) -> bool,
) -> Vec<VolunteerScore> {
    // volunteer → run → (windows, outcome, sums[p][k])
    type Runs = BTreeMap<u32, (usize, Option<String>, Vec<[f64; HORIZON]>)>;
    let mut by: BTreeMap<&str, Runs> = BTreeMap::new();
    for (i, w) in info.iter().enumerate().filter(|(_, w)| keep(w)) {
        let run = by
            .entry(w.volunteer.as_str())
            .or_default()
            .entry(w.run)
            .or_insert_with(|| (0, w.outcome.clone(), vec![[0.0; HORIZON]; names.len()]));
        run.0 += 1;
        for (sums, e) in run.2.iter_mut().zip(errors) {
            for (sum, v) in sums.iter_mut().zip(&e[i]) {
                *sum += f64::from(*v);
            }
        }
    }
    by.into_iter()
        .map(|(v, runs)| {
            let mut mae = vec![[0.0; HORIZON]; names.len()];
            let mut outcomes = BTreeMap::new();
            let mut windows = 0;
            for (n, outcome, sums) in runs.values() {
                windows += n;
                *outcomes.entry(outcome.clone().unwrap_or_else(|| "unknown".into())).or_insert(0) += 1;
                for (m, s) in mae.iter_mut().zip(sums) {
                    for k in 0..HORIZON {
                        m[k] += s[k] / *n as f64 / runs.len() as f64;
                    }
                }
            }
            VolunteerScore {
                volunteer: v.to_owned(),
                runs: runs.len(),
                windows,
                outcomes,
                mae_n: names.iter().cloned().zip(mae.into_iter().map(|m| m.to_vec())).collect(),
            }
        })
        .collect()
}

/// Skill from volunteers' log ratios `ln(MAE_model / MAE_base)` (non-finite ones
/// left out): value, bootstrap interval and Wilcoxon test.
pub fn skill_of(log_ratios: &[f64]) -> Option<SkillStat> {
    let r: Vec<f64> = log_ratios.iter().copied().filter(|v| v.is_finite()).collect();
    if r.is_empty() {
        return None;
    }
    let n = r.len();
    let skill = |mean: f64| 1.0 - mean.exp();
    let mean = r.iter().sum::<f64>() / n as f64;
    let mut rng = ChaCha8Rng::seed_from_u64(BOOTSTRAP_SEED);
    let mut boots: Vec<f64> =
        (0..BOOTSTRAP).map(|_| skill((0..n).map(|_| r[rng.random_range(0..n)]).sum::<f64>() / n as f64)).collect();
    boots.sort_by(f64::total_cmp);
    let q = |p: f64| boots[((p * (BOOTSTRAP - 1) as f64).round() as usize).min(BOOTSTRAP - 1)];
    let wilcoxon_p = (n >= 2).then(|| crate::stats::wilcoxon_signed_rank(&r).ok().map(|w| w.p)).flatten();
    Some(SkillStat {
        value: skill(mean),
        ci95: [q(0.025), q(0.975)],
        wilcoxon_p,
        volunteers: n,
        better: r.iter().filter(|v| **v < 0.0).count(),
    })
}

/// The skill table of volunteers' scores: each predictor against each base of
/// [`BASES`] present (not itself), per step.
pub fn skill_table(names: &[String], vols: &[VolunteerScore]) -> SkillTable {
    let mut table = SkillTable::new();
    for model in names {
        for base in BASES.iter().filter(|b| names.iter().any(|n| n == *b) && *b != model) {
            let steps: Vec<SkillStat> = (0..HORIZON)
                .filter_map(|k| {
                    let r: Vec<f64> = vols.iter().map(|v| (v.mae_n[model][k] / v.mae_n[*base][k]).ln()).collect();
                    skill_of(&r)
                })
                .collect();
            if steps.len() == HORIZON {
                table.entry(model.clone()).or_default().insert((*base).to_owned(), steps);
            }
        }
    }
    table
}

fn mean_over(names: &[String], vols: &[VolunteerScore]) -> BTreeMap<String, Vec<f64>> {
    names
        .iter()
        .map(|n| {
            let m = (0..HORIZON).map(|k| vols.iter().map(|v| v.mae_n[n][k]).sum::<f64>() / vols.len().max(1) as f64).collect();
            (n.clone(), m)
        })
        .collect()
}

/// The verdict of predictors `names` from their per-window errors (`errors[p][i]`
/// for window `i` of `info`).
pub fn score(names: &[String], errors: &[Vec<[f32; HORIZON]>], info: &[WindowInfo]) -> Verdict {
    let vols = per_volunteer(names, errors, info, &|_| true);
    let mut subsets = BTreeMap::new();
    for (name, keep) in PARTS {
        let v = per_volunteer(names, errors, info, &keep);
        if v.is_empty() {
            continue;
        }
        subsets.insert(
            name.to_owned(),
            Subset {
                volunteers: v.len(),
                runs: v.iter().map(|s| s.runs).sum(),
                windows: v.iter().map(|s| s.windows).sum(),
                mae_n: mean_over(names, &v),
                skill: skill_table(names, &v),
            },
        );
    }
    Verdict { mae_n: mean_over(names, &vols), skill: skill_table(names, &vols), per_volunteer: vols, subsets }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn w(v: &str, run: u32, outcome: &str) -> WindowInfo {
        WindowInfo { volunteer: v.into(), run, outcome: Some(outcome.into()), near_decision: Some(run.is_multiple_of(2)) }
    }

    #[test]
    fn runs_are_weighted_equally_and_skill_is_a_geometric_mean_over_volunteers() {
        // Volunteer a: run 0 has 1 window (model 1 N, base 2 N), run 1 has 3 windows
        // (model 3 N, base 3 N): per run 1 and 3 → mean 2 N; base (2 + 3) / 2 = 2.5 N.
        // Volunteer b: one run, model 1 N, base 4 N.
        let names = vec!["cnn_lstm".to_string(), "persistence".to_string()];
        let info = vec![w("a", 0, "goal"), w("a", 1, "timeout"), w("a", 1, "timeout"), w("a", 1, "timeout"), w("b", 2, "goal")];
        let model = vec![[1.0; HORIZON], [3.0; HORIZON], [3.0; HORIZON], [3.0; HORIZON], [1.0; HORIZON]];
        let base = vec![[2.0; HORIZON], [3.0; HORIZON], [3.0; HORIZON], [3.0; HORIZON], [4.0; HORIZON]];
        let v = score(&names, &[model, base], &info);
        assert_eq!(v.per_volunteer.len(), 2);
        let a = &v.per_volunteer[0];
        assert_eq!((a.runs, a.windows), (2, 4));
        assert_eq!(a.outcomes, BTreeMap::from([("goal".into(), 1), ("timeout".into(), 1)]));
        assert!((a.mae_n["cnn_lstm"][0] - 2.0).abs() < 1e-12 && (a.mae_n["persistence"][9] - 2.5).abs() < 1e-12);
        // skill = 1 − exp(mean(ln(2/2.5), ln(1/4)))
        let want = 1.0 - (((2.0f64 / 2.5).ln() + 0.25f64.ln()) / 2.0).exp();
        let s = v.skill["cnn_lstm"]["persistence"][9];
        assert!((s.value - want).abs() < 1e-12, "{} vs {want}", s.value);
        assert_eq!((s.volunteers, s.better), (2, 2));
        assert!(s.ci95[0] <= s.value && s.value <= s.ci95[1]);
        // persistence is not scored against itself; nor against a base that is absent.
        assert!(!v.skill.contains_key("persistence") && !v.skill["cnn_lstm"].contains_key("linear"));
        // The runs that reached the goal: a's run 0 and b's run.
        let g = &v.subsets["reached_goal"];
        assert_eq!((g.volunteers, g.runs, g.windows), (2, 2, 2));
        assert!((g.mae_n["cnn_lstm"][0] - 1.0).abs() < 1e-12);
        assert_eq!(v.subsets["not_reached_goal"].volunteers, 1);
        assert_eq!(v.subsets["near_decision"].windows, 2); // runs 0 and 2
    }

    #[test]
    fn the_interval_is_over_volunteers_and_tightens_with_more_of_them() {
        // Log ratios spread around ln 0.8 (skill 0.2).
        let few: Vec<f64> = (0..6).map(|i| (0.8f64).ln() + 0.3 * ((i % 3) as f64 - 1.0)).collect();
        let many: Vec<f64> = (0..60).map(|i| (0.8f64).ln() + 0.3 * ((i % 3) as f64 - 1.0)).collect();
        let (a, b) = (skill_of(&few).unwrap(), skill_of(&many).unwrap());
        assert!((a.value - 0.2).abs() < 1e-9 && (b.value - 0.2).abs() < 1e-9);
        assert!(b.ci95[1] - b.ci95[0] < 0.6 * (a.ci95[1] - a.ci95[0]), "{:?} vs {:?}", a.ci95, b.ci95);
        assert!(b.wilcoxon_p.unwrap() < 1e-3 && a.wilcoxon_p.unwrap() > b.wilcoxon_p.unwrap());
        // Non-finite ratios (a zero MAE) are left out, not propagated.
        let mut bad = few.clone();
        bad.push(f64::NAN);
        bad.push(f64::NEG_INFINITY);
        assert_eq!(skill_of(&bad).unwrap().volunteers, 6);
        assert!(skill_of(&[f64::NAN]).is_none());
    }
}
