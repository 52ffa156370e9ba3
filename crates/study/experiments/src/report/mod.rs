//! The A/B report: `report.md`, a self-contained `report.html` (figures embedded) and the
//! figures as PNG in `figures/`.
//!
//! Contents: the analogue of the paper's Table 1 (Exp. 3 vs 4, when the plan has both),
//! Table 2 (objective measures per condition) with the statistics and their tests named,
//! Fig. 10 (mean force over normalised time), Fig. 14 (role percentages), the trajectories
//! per condition, and which of the hypotheses H1 and H4–H7 the simulated cohort supports,
//! each decided by a named test at α = 0.05. Every figure states the plan, the cohort size
//! and the seed. Nothing here is tuned to the paper: the verdicts are what the runs give.
//!
//! The report is split by concern: [`verdicts`] decides the hypotheses, [`markdown`]
//! writes `report.md`, [`html`] renders it (pulldown-cmark) with the figures embedded
//! (base64), and the figures themselves are [`crate::viz`]'s.

mod html;
mod markdown;
mod study;
mod verdicts;

use std::path::{Path, PathBuf};

use pia_forcemodel::Role;
use pia_sim::Scenario;

use crate::runner::{PlanResults, RunRecord};

pub use verdicts::hypotheses;

/// Why the report could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// A file or folder could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// A figure could not be drawn.
    #[error(transparent)]
    Figure(#[from] crate::viz::VizError),
    /// A scenario of the plan cannot be loaded.
    #[error("scenario {name}")]
    Scenario {
        /// The plan's scenario.
        name: String,
        /// Why it does not load.
        #[source]
        source: pia_sim::ScenarioError,
    },
}

/// The files the report wrote.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ReportFiles {
    /// `report.md`.
    pub markdown: PathBuf,
    /// `report.html` (self-contained).
    pub html: PathBuf,
    /// The figures (PNG).
    pub figures: Vec<PathBuf>,
}

/// A hypothesis' verdict.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    /// `H1`, `H4`, …
    pub id: &'static str,
    /// The hypothesis as the paper states it.
    pub statement: &'static str,
    /// `Some(true)`: supported; `Some(false)`: not supported; `None`: not testable with this plan.
    pub supported: Option<bool>,
    /// The rule and the tests behind the verdict.
    pub evidence: Vec<String>,
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> ReportError + '_ {
    move |source| ReportError::Io { path: path.display().to_string(), source }
}

/// The caption suffix every figure carries.
fn provenance(r: &PlanResults) -> String {
    format!("plan {}, cohort n = {}, seed {}", r.plan.name, r.plan.cohort.size, r.plan.cohort.seed)
}

pub(crate) fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len();
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let m = v.iter().sum::<f64>() / n as f64;
    let sd = if n > 1 { (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt() } else { f64::NAN };
    (m, sd)
}

pub(crate) fn fmt_num(x: f64, digits: usize) -> String {
    if x.is_finite() { format!("{x:.digits$}") } else { "–".to_owned() }
}

/// One line per hypothesis: `H1: supported — <statement>`.
pub fn verdict_lines(r: &PlanResults) -> Vec<String> {
    hypotheses(r)
        .into_iter()
        .map(|v| {
            let verdict = match v.supported {
                Some(true) => "supported",
                Some(false) => "not supported",
                None => "not testable here",
            };
            format!("{}: {verdict} — {}", v.id, v.statement)
        })
        .collect()
}

/// `p = 0.012`, or `p < 0.001` (never `p = < 0.001`).
pub(crate) fn p_is(p: f64) -> String {
    if p.is_finite() && p < 0.001 { "p < 0.001".to_owned() } else { format!("p = {}", fmt_p(p)) }
}

/// Writes a study's report (`pia ab analyze`): [`write_report`]'s, then the
/// volunteers' answers with their statistics and figures, and what is missing.
///
/// # Errors
/// As [`write_report`].
pub fn write_study_report(r: &PlanResults, a: &crate::analyze::Analysis, out_dir: &Path) -> Result<ReportFiles, ReportError> {
    study::write(r, a, out_dir)
}

pub(crate) fn fmt_p(p: f64) -> String {
    if !p.is_finite() {
        "–".to_owned()
    } else if p < 0.001 {
        "< 0.001".to_owned()
    } else {
        format!("{p:.3}")
    }
}

pub(crate) fn records_of<'a>(r: &'a PlanResults, condition: &str) -> Vec<&'a RunRecord> {
    r.records.iter().filter(|x| x.scheduled.condition == condition).collect()
}

/// `f` of every run of `condition`.
pub(crate) fn values(r: &PlanResults, condition: &str, f: impl Fn(&RunRecord) -> f64) -> Vec<f64> {
    records_of(r, condition).into_iter().map(f).collect()
}

/// A measure by name, from a run.
pub(crate) fn measure_of(rec: &RunRecord, measure: &str) -> f64 {
    crate::runner::measure_value(&rec.result, measure).unwrap_or(f64::NAN)
}

pub(crate) fn has(r: &PlanResults, c: &str) -> bool {
    r.plan.condition(c).is_some()
}

/// Writes `report.md`, `report.html` and `figures/*.png` into `out_dir`.
///
/// # Errors
/// [`ReportError`] for a file that cannot be written or a figure that cannot be drawn.
pub fn write_report(r: &PlanResults, out_dir: &Path) -> Result<ReportFiles, ReportError> {
    let fig_dir = out_dir.join("figures");
    std::fs::create_dir_all(&fig_dir).map_err(io(&fig_dir))?;
    let mut figures = Vec::new();

    let fig10_conditions: Vec<String> =
        if has(r, "exp3") && has(r, "exp4") { vec!["exp3".into(), "exp4".into()] } else { r.plan.condition_names() };
    let f = fig_dir.join("fig10_force_normalised_time.png");
    let caption = format!("Mean force over normalised time ({})", provenance(r));
    crate::viz::force_over_time(&force_curves(r, &fig10_conditions), &caption, &f)?;
    figures.push(f);
    let f = fig_dir.join("fig14_roles.png");
    let conditions = r.plan.condition_names();
    let shares: Vec<[f64; 5]> = conditions.iter().map(|c| role_shares(r, c)).collect();
    crate::viz::role_shares(&conditions, &shares, &format!("Roles per condition ({})", provenance(r)), &f)?;
    figures.push(f);
    let f = fig_dir.join("trajectories.png");
    let caption = format!("Robot trajectories per condition ({})", provenance(r));
    crate::viz::trajectories(&trajectory_panels(r)?, &caption, &f)?;
    figures.push(f);

    let verdicts = hypotheses(r);
    let md = markdown::markdown(r, &fig10_conditions, &verdicts);
    let md_path = out_dir.join("report.md");
    std::fs::write(&md_path, &md).map_err(io(&md_path))?;
    let html = html::to_html(&md, out_dir, &format!("pia A/B report — {}", r.plan.name));
    let html_path = out_dir.join("report.html");
    std::fs::write(&html_path, html).map_err(io(&html_path))?;
    Ok(ReportFiles { markdown: md_path, html: html_path, figures })
}

// ---------------------------------------------------------------- figures' series

/// Resamples `series` to `n` points over normalised time 0..1 (linear interpolation).
pub fn resample(series: &[f64], n: usize) -> Vec<f64> {
    if series.is_empty() || n == 0 {
        return Vec::new();
    }
    if series.len() == 1 || n == 1 {
        return vec![series[0]; n];
    }
    let last = (series.len() - 1) as f64;
    (0..n)
        .map(|i| {
            let x = i as f64 / (n - 1) as f64 * last;
            let k = (x.floor() as usize).min(series.len() - 2);
            let f = x - k as f64;
            series[k] * (1.0 - f) + series[k + 1] * f
        })
        .collect()
}

/// Fig. 10's curves: each condition's runs resampled to 101 points of normalised time,
/// their mean and sd.
fn force_curves(r: &PlanResults, conditions: &[String]) -> Vec<crate::viz::ForceCurve> {
    const N: usize = 101;
    conditions
        .iter()
        .map(|c| {
            let runs = records_of(r, c);
            let rs: Vec<Vec<f64>> = runs.iter().map(|x| resample(&x.result.force_series, N)).filter(|v| !v.is_empty()).collect();
            let (mean, sd): (Vec<f64>, Vec<f64>) = (0..N)
                .map(|i| {
                    let col: Vec<f64> = rs.iter().map(|v| v[i]).collect();
                    let (mu, sd) = mean_sd(&col);
                    (mu, if sd.is_finite() { sd } else { 0.0 })
                })
                .unzip();
            crate::viz::ForceCurve { condition: c.clone(), runs: runs.len(), mean, sd }
        })
        .collect()
}

/// Fig. 14's bars: a condition's mean share of control ticks [%] per role, in [`Role::ALL`] order.
fn role_shares(r: &PlanResults, condition: &str) -> [f64; 5] {
    Role::ALL.map(|role| {
        mean_sd(&values(r, condition, |rec| 100.0 * rec.result.role_fraction.get(role.as_str()).copied().unwrap_or(0.0))).0
    })
}

/// One panel per condition: its scenario's map and every run's robot path.
fn trajectory_panels(r: &PlanResults) -> Result<Vec<crate::viz::TrajectoryPanel>, ReportError> {
    r.plan
        .conditions
        .iter()
        .map(|c| {
            let scenario =
                Scenario::load(&c.scenario).map_err(|source| ReportError::Scenario { name: c.scenario.clone(), source })?;
            let runs: Vec<&RunRecord> = records_of(r, &c.name);
            let title = format!("{} ({}, {} runs)", c.name, scenario.name, runs.len());
            let runs = runs
                .iter()
                .map(|rec| crate::viz::TrajectoryRun {
                    points: rec.result.trajectory.iter().map(|p| (p[1], p[2])).collect(),
                    reached_goal: rec.result.outcome == pia_sim::Outcome::Goal,
                })
                .collect();
            Ok(crate::viz::TrajectoryPanel { title, scenario, runs })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resample_keeps_ends_and_interpolates() {
        let r = resample(&[0.0, 10.0], 5);
        assert_eq!(r, vec![0.0, 2.5, 5.0, 7.5, 10.0]);
        assert_eq!(resample(&[3.0], 3), vec![3.0; 3]);
        assert!(resample(&[], 3).is_empty());
    }
}
