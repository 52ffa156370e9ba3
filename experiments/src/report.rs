//! The A/B report: `report.md`, a self-contained `report.html` (figures embedded) and the
//! figures as PNG in `figures/`.
//!
//! Contents: the analogue of the paper's Table 1 (Exp. 3 vs 4, when the plan has both),
//! Table 2 (objective measures per condition) with the statistics and their tests named,
//! Fig. 10 (mean force over normalised time), Fig. 14 (role percentages), the trajectories
//! per condition, and which of the hypotheses H1 and H4–H6 the simulated cohort supports,
//! each decided by a named test at α = 0.05. Every figure states the plan, the cohort size
//! and the seed. Nothing here is tuned to the paper: the verdicts are what the runs give.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use pia_sim::Scenario;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::runner::{PlanResults, RunRecord, role_names};
use crate::stats::{ALPHA, MeasureStats, TukeyRun, wilcoxon_signed_rank};

const FONT: &str = "sans-serif";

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
    #[error("figure {figure}: {reason}")]
    Figure {
        /// The figure's file.
        figure: String,
        /// What went wrong.
        reason: String,
    },
    /// The embedded font does not load.
    #[error("the embedded font assets/DejaVuSans.ttf does not load")]
    Font,
    /// A scenario of the plan cannot be loaded.
    #[error("scenario {0}")]
    Scenario(String),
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

fn register_font() -> Result<(), ReportError> {
    static OK: OnceLock<bool> = OnceLock::new();
    let ok = *OK.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, include_bytes!("../../assets/DejaVuSans.ttf")).is_ok()
    });
    if ok { Ok(()) } else { Err(ReportError::Font) }
}

fn font(size: u32) -> TextStyle<'static> {
    TextStyle::from((FONT, size).into_font()).color(&BLACK)
}

fn fig_err(figure: &str) -> impl Fn(String) -> ReportError + '_ {
    move |reason| ReportError::Figure { figure: figure.to_owned(), reason }
}

/// The caption suffix every figure carries.
fn provenance(r: &PlanResults) -> String {
    format!("plan {}, cohort n = {}, seed {}", r.plan.name, r.plan.cohort.size, r.plan.cohort.seed)
}

fn colour(condition: &str, index: usize) -> RGBColor {
    match condition {
        "baseline" => RGBColor(110, 110, 110),
        "predictor" => RGBColor(31, 119, 180),
        "buttons" => RGBColor(230, 120, 20),
        "both" => RGBColor(44, 160, 44),
        "exp3" => RGBColor(214, 39, 40),
        "exp4" => RGBColor(31, 119, 180),
        _ => {
            let c = Palette99::pick(index).to_rgba();
            RGBColor(c.0, c.1, c.2)
        }
    }
}

fn role_colour(role: &str) -> RGBColor {
    match role {
        "collaborative" => RGBColor(44, 160, 44),
        "neutral" => RGBColor(170, 170, 170),
        "adversarial" => RGBColor(214, 39, 40),
        "leader" => RGBColor(148, 103, 189),
        "follower" => RGBColor(31, 119, 180),
        _ => RGBColor(0, 0, 0),
    }
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len();
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let m = v.iter().sum::<f64>() / n as f64;
    let sd = if n > 1 { (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt() } else { f64::NAN };
    (m, sd)
}

fn fmt_num(x: f64, digits: usize) -> String {
    if x.is_finite() { format!("{x:.digits$}") } else { "–".to_owned() }
}

fn fmt_p(p: f64) -> String {
    if !p.is_finite() {
        "–".to_owned()
    } else if p < 0.001 {
        "< 0.001".to_owned()
    } else {
        format!("{p:.3}")
    }
}

fn records_of<'a>(r: &'a PlanResults, condition: &str) -> Vec<&'a RunRecord> {
    r.records.iter().filter(|x| x.scheduled.condition == condition).collect()
}

/// `f` of every run of `condition`.
fn values(r: &PlanResults, condition: &str, f: impl Fn(&RunRecord) -> f64) -> Vec<f64> {
    records_of(r, condition).into_iter().map(f).collect()
}

/// A measure by name, from a run.
fn measure_of(rec: &RunRecord, measure: &str) -> f64 {
    crate::runner::measure_value(&rec.result, measure).unwrap_or(f64::NAN)
}

/// A paired comparison a − b of `measure` over the volunteers who did both (per-volunteer means).
#[derive(Debug, Clone, Copy)]
struct Paired {
    n: usize,
    mean_diff: f64,
    w: f64,
    p: f64,
}

fn paired(r: &PlanResults, measure: &str, a: &str, b: &str) -> Option<Paired> {
    let by_v = |c: &str| {
        let mut m: BTreeMap<usize, (f64, usize)> = BTreeMap::new();
        for rec in records_of(r, c) {
            let e = m.entry(rec.scheduled.volunteer_index).or_insert((0.0, 0));
            e.0 += measure_of(rec, measure);
            e.1 += 1;
        }
        m.into_iter().map(|(k, (s, n))| (k, s / n as f64)).collect::<BTreeMap<_, _>>()
    };
    let (ma, mb) = (by_v(a), by_v(b));
    let diffs: Vec<f64> = ma.iter().filter_map(|(k, va)| mb.get(k).map(|vb| va - vb)).collect();
    if diffs.is_empty() {
        return None;
    }
    let mean_diff = diffs.iter().sum::<f64>() / diffs.len() as f64;
    let (w, p) = match wilcoxon_signed_rank(&diffs) {
        Ok(t) => (t.w, t.p),
        Err(_) => (f64::NAN, 1.0),
    };
    Some(Paired { n: diffs.len(), mean_diff, w, p })
}

fn paired_line(measure: &str, a: &str, b: &str, t: &Paired) -> String {
    format!(
        "{measure}: {a} − {b} = {} (mean of {} paired differences), Wilcoxon signed-rank W = {}, p = {}",
        fmt_num(t.mean_diff, 3),
        t.n,
        fmt_num(t.w, 1),
        fmt_p(t.p)
    )
}

/// True if `a` is significantly lower than `b` on `measure` (paired Wilcoxon, α).
fn lower(r: &PlanResults, measure: &str, a: &str, b: &str, evidence: &mut Vec<String>) -> bool {
    match paired(r, measure, a, b) {
        Some(t) => {
            evidence.push(paired_line(measure, a, b, &t));
            t.mean_diff < 0.0 && t.p < ALPHA
        }
        None => {
            evidence.push(format!("{measure}: no volunteer has both {a} and {b}"));
            false
        }
    }
}

fn has(r: &PlanResults, c: &str) -> bool {
    r.plan.condition(c).is_some()
}

const H1: &str = "Allowing humans to explicitly state their intention allows for a reduction in their effort.";
const H4: &str = "Humans prefer to state their intention explicitly rather than the robot try to infer it.";
const H5: &str = "A system that takes into account both types of intention improves multiple parameters of effective HRI over just considering either type of intent separately.";
const H6: &str = "Humans prefer a system that takes into account both types of intentions.";

/// The verdicts on H1 and H4–H6 from the objective measures of the runs.
///
/// The rules (each test two-sided at α = 0.05, lower = better for every measure):
/// - H1 — round 1: mean force lower in Exp. 4 than in Exp. 3 by the one-way ANOVA the paper
///   uses for Table 1; round 2: mean force lower with `buttons` than with `baseline`
///   (paired Wilcoxon signed-rank).
/// - H4 (proxy: a preference cannot be simulated) — mean force lower with `buttons` than with
///   `predictor` (paired Wilcoxon).
/// - H5 — `both` better than `predictor` and better than `buttons`, each on at least two of
///   the five measures (paired Wilcoxon).
/// - H6 (proxy) — `both` has a lower mean force than every other condition (paired Wilcoxon).
pub fn hypotheses(r: &PlanResults) -> Vec<Verdict> {
    let mut out = Vec::new();
    // H1
    let mut ev = Vec::new();
    let h1 = if has(r, "exp3") && has(r, "exp4") {
        ev.push("rule: mean force lower in exp4 than in exp3, one-way ANOVA (the paper's Table 1 test) p < 0.05".into());
        let cmp = r.stats.comparison("exp3_vs_exp4");
        let stats = cmp.and_then(|c| c.measures.iter().find(|m| m.measure == "mean_force_n"));
        let (m3, _) = mean_sd(&values(r, "exp3", |x| x.result.mean_force_n));
        let (m4, _) = mean_sd(&values(r, "exp4", |x| x.result.mean_force_n));
        ev.push(format!("mean force: exp3 {} N, exp4 {} N", fmt_num(m3, 2), fmt_num(m4, 2)));
        let anova_ok = match stats.and_then(|s| s.anova) {
            Some(a) => {
                ev.push(format!(
                    "one-way ANOVA F = {}, df = ({}, {}), p = {}, η² = {}",
                    fmt_num(a.f, 3),
                    a.df_between,
                    a.df_within,
                    fmt_p(a.p),
                    fmt_num(a.eta2, 3)
                ));
                a.p < ALPHA
            }
            None => {
                ev.push("one-way ANOVA not computed".into());
                false
            }
        };
        if let Some(t) = paired(r, "mean_force_n", "exp4", "exp3") {
            ev.push(format!("also: {}", paired_line("mean_force_n", "exp4", "exp3", &t)));
        }
        Some(anova_ok && m4 < m3)
    } else if has(r, "buttons") && has(r, "baseline") {
        ev.push("rule: mean force lower with buttons than with baseline, paired Wilcoxon signed-rank p < 0.05".into());
        let ok = lower(r, "mean_force_n", "buttons", "baseline", &mut ev);
        if has(r, "predictor")
            && let Some(t) = paired(r, "mean_force_n", "buttons", "predictor")
        {
            ev.push(format!("also (the paper's round-2 pair): {}", paired_line("mean_force_n", "buttons", "predictor", &t)));
        }
        Some(ok)
    } else {
        ev.push("not testable: the plan has neither exp3/exp4 nor buttons/baseline".into());
        None
    };
    out.push(Verdict { id: "H1", statement: H1, supported: h1, evidence: ev });

    let round2 = ["baseline", "predictor", "buttons", "both"].iter().all(|c| has(r, c));
    // H4
    let mut ev = Vec::new();
    let h4 = if has(r, "buttons") && has(r, "predictor") {
        ev.push(
            "proxy (simulated volunteers state no preference): mean force lower with buttons than with predictor, paired Wilcoxon p < 0.05"
                .into(),
        );
        Some(lower(r, "mean_force_n", "buttons", "predictor", &mut ev))
    } else {
        ev.push("not testable: needs the round-2 conditions predictor and buttons".into());
        None
    };
    out.push(Verdict { id: "H4", statement: H4, supported: h4, evidence: ev });
    // H5
    let mut ev = Vec::new();
    let h5 = if round2 {
        ev.push("rule: both better (lower) than predictor and than buttons, each on at least two of the five measures, paired Wilcoxon p < 0.05".into());
        let mut ok = true;
        for other in ["predictor", "buttons"] {
            let better = crate::runner::MEASURES.iter().filter(|m| lower(r, m, "both", other, &mut ev)).count();
            ev.push(format!("both better than {other} on {better} of 5 measures"));
            ok &= better >= 2;
        }
        Some(ok)
    } else {
        ev.push("not testable: needs the round-2 conditions".into());
        None
    };
    out.push(Verdict { id: "H5", statement: H5, supported: h5, evidence: ev });
    // H6
    let mut ev = Vec::new();
    let h6 = if round2 {
        ev.push("proxy (no preference can be simulated): mean force lower with both than with each other condition, paired Wilcoxon p < 0.05".into());
        let mut ok = true;
        for other in ["baseline", "predictor", "buttons"] {
            ok &= lower(r, "mean_force_n", "both", other, &mut ev);
        }
        Some(ok)
    } else {
        ev.push("not testable: needs the round-2 conditions".into());
        None
    };
    out.push(Verdict { id: "H6", statement: H6, supported: h6, evidence: ev });
    out
}

/// Writes `report.md`, `report.html` and `figures/*.png` into `out_dir`.
///
/// # Errors
/// [`ReportError`] for a file that cannot be written or a figure that cannot be drawn.
pub fn write_report(r: &PlanResults, out_dir: &Path) -> Result<ReportFiles, ReportError> {
    register_font()?;
    let fig_dir = out_dir.join("figures");
    std::fs::create_dir_all(&fig_dir).map_err(io(&fig_dir))?;
    let mut figures = Vec::new();

    let fig10_conditions: Vec<String> =
        if has(r, "exp3") && has(r, "exp4") { vec!["exp3".into(), "exp4".into()] } else { r.plan.condition_names() };
    let f = fig_dir.join("fig10_force_normalised_time.png");
    force_figure(r, &fig10_conditions, &f)?;
    figures.push(f);
    let f = fig_dir.join("fig14_roles.png");
    roles_figure(r, &r.plan.condition_names(), &f)?;
    figures.push(f);
    let f = fig_dir.join("trajectories.png");
    trajectories_figure(r, &f)?;
    figures.push(f);

    let verdicts = hypotheses(r);
    let md = markdown(r, &fig10_conditions, &verdicts);
    let md_path = out_dir.join("report.md");
    std::fs::write(&md_path, &md).map_err(io(&md_path))?;
    let html = to_html(&md, out_dir, &format!("pia A/B report — {}", r.plan.name));
    let html_path = out_dir.join("report.html");
    std::fs::write(&html_path, html).map_err(io(&html_path))?;
    Ok(ReportFiles { markdown: md_path, html: html_path, figures })
}

fn table_row(cells: &[String]) -> String {
    format!("| {} |\n", cells.join(" | "))
}

fn measure_label(m: &str) -> &'static str {
    match m {
        "duration_s" => "Duration [s]",
        "path_length_m" => "Path length [m]",
        "mean_force_n" => "Mean force [N]",
        "max_force_n" => "Max force [N]",
        "mean_force_last25_n" => "Mean force last 25 % [N]",
        _ => "?",
    }
}

fn stats_block(s: &MeasureStats, md: &mut String) {
    let _ = writeln!(md, "**{}** (`{}`)\n", measure_label(&s.measure), s.measure);
    let shapiro: Vec<String> = s
        .shapiro
        .0
        .iter()
        .map(|(c, r)| match r {
            Some(r) => format!("{c}: W = {}, p = {}", fmt_num(r.w, 3), fmt_p(r.p)),
            None => format!("{c}: –"),
        })
        .collect();
    let _ = writeln!(md, "- Shapiro–Wilk normality per condition: {}", shapiro.join("; "));
    match &s.anova {
        Some(a) => {
            let _ = writeln!(
                md,
                "- One-way ANOVA (between subjects, as the paper): F = {}, df = ({}, {}), p = {}, η² = {}",
                fmt_num(a.f, 3),
                a.df_between,
                a.df_within,
                fmt_p(a.p),
                fmt_num(a.eta2, 3)
            );
        }
        None => {
            let _ = writeln!(md, "- One-way ANOVA: not computed");
        }
    }
    if let Some(rm) = &s.repeated_measures {
        let _ = writeln!(
            md,
            "- Repeated-measures ANOVA (within subjects, {} volunteers): F = {}, df = ({}, {}), p = {}, Greenhouse–Geisser ε = {}, p_GG = {}, partial η² = {}",
            rm.n_subjects,
            fmt_num(rm.f, 3),
            rm.df_conditions,
            rm.df_error,
            fmt_p(rm.p),
            fmt_num(rm.gg_epsilon, 3),
            fmt_p(rm.p_gg),
            fmt_num(rm.partial_eta2, 3)
        );
    }
    if s.tukey.is_empty() {
        let why = match s.tukey_run {
            TukeyRun::Performed => "no pairs",
            TukeyRun::NotSignificant => "the ANOVA is not significant",
            TukeyRun::NoAnova => "no ANOVA",
            TukeyRun::Failed => "failed; see stats.json notes",
        };
        let _ = writeln!(md, "- Tukey HSD: not run ({why})");
    } else {
        let pairs: Vec<String> =
            s.tukey.iter().map(|t| format!("{} − {} = {} (p = {})", t.a, t.b, fmt_num(t.diff, 3), fmt_p(t.p))).collect();
        let _ = writeln!(md, "- Tukey HSD: {}", pairs.join("; "));
    }
    if !s.mann_whitney.is_empty() {
        let pairs: Vec<String> =
            s.mann_whitney.iter().map(|t| format!("{} vs {}: U = {}, p = {}", t.a, t.b, fmt_num(t.u, 1), fmt_p(t.p))).collect();
        let _ = writeln!(md, "- Mann–Whitney U (pairs with a non-normal group): {}", pairs.join("; "));
    }
    if !s.wilcoxon.is_empty() {
        let pairs: Vec<String> =
            s.wilcoxon.iter().map(|t| format!("{} vs {}: W = {}, p = {}", t.a, t.b, fmt_num(t.w, 1), fmt_p(t.p))).collect();
        let _ = writeln!(md, "- Wilcoxon signed-rank (same pairs, paired by volunteer): {}", pairs.join("; "));
    }
    if let Some(e) = &s.min_detectable_effect
        && let Some(f) = e.anova_f
    {
        let _ = writeln!(
            md,
            "- Smallest effect detectable with power {} at α = {}: Cohen's f = {} (η² = {})",
            e.power,
            e.alpha,
            fmt_num(f, 3),
            fmt_num(f * f / (1.0 + f * f), 3)
        );
    }
    md.push('\n');
}

fn markdown(r: &PlanResults, fig10: &[String], verdicts: &[Verdict]) -> String {
    let p = &r.plan;
    let mut md = String::new();
    let _ = writeln!(md, "# A/B report: plan `{}` (round {})\n", p.name, p.round);
    let _ = writeln!(md, "{}\n", p.description);
    let _ = writeln!(
        md,
        "Simulated cohort: **{} volunteers**, cohort seed **{}**, {} run(s) per condition, executor `{}`, {} runs in {:.1} s. \
         Order: {}{}. Predictor model: `{}`. Results are what the simulation gives; nothing is tuned to the paper.\n",
        p.cohort.size,
        p.cohort.seed,
        p.runs_per_condition,
        r.stats.executor,
        r.records.len(),
        r.wall_s,
        match p.order {
            crate::plan::OrderPolicy::Fixed => "fixed (plan order)",
            crate::plan::OrderPolicy::Counterbalanced => "counterbalanced",
        },
        if p.counterbalance.is_empty() {
            String::new()
        } else {
            format!(" ({} rotated across volunteers)", p.counterbalance.join(", "))
        },
        if p.model.is_empty() { "none" } else { &p.model },
    );
    let _ = writeln!(md, "Files: `results.csv` (one row per run), `stats.json`, `plan.toml`, `runs/*.mcap`.\n");

    md.push_str("## Outcomes\n\n");
    md.push_str(&table_row(&["condition".into(), "goal".into(), "collision".into(), "timeout".into()]));
    md.push_str("|---|---|---|---|\n");
    for o in &r.stats.outcomes {
        md.push_str(&table_row(&[o.condition.clone(), o.goal.to_string(), o.collision.to_string(), o.timeout.to_string()]));
    }
    md.push('\n');

    if let Some(cmp) = r.stats.comparison("exp3_vs_exp4") {
        let _ = writeln!(md, "## Table 1 analogue: Exp. 3 vs Exp. 4 ({})\n", provenance(r));
        md.push_str("Objective measures only (the paper's subjective rows come from questionnaires the simulation has not). Mean (sd); p from the one-way ANOVA, as in the paper, and from the paired Wilcoxon signed-rank test.\n\n");
        md.push_str(&table_row(&[
            "Measurement".into(),
            "Exp. 3".into(),
            "Exp. 4".into(),
            "ANOVA p".into(),
            "F (df), η²".into(),
            "Wilcoxon p".into(),
        ]));
        md.push_str("|---|---|---|---|---|---|\n");
        for m in ["mean_force_n", "max_force_n", "mean_force_last25_n"] {
            let cell = |c: &str| {
                let (mu, sd) = mean_sd(&values(r, c, |x| measure_of(x, m)));
                format!("{} ({})", fmt_num(mu, 2), fmt_num(sd, 2))
            };
            let s = cmp.measures.iter().find(|s| s.measure == m);
            let (pa, fa) = match s.and_then(|s| s.anova) {
                Some(a) => {
                    (fmt_p(a.p), format!("{} ({}, {}), {}", fmt_num(a.f, 2), a.df_between, a.df_within, fmt_num(a.eta2, 3)))
                }
                None => ("–".into(), "–".into()),
            };
            let pw = paired(r, m, "exp3", "exp4").map_or("–".into(), |t| fmt_p(t.p));
            md.push_str(&table_row(&[measure_label(m).into(), cell("exp3"), cell("exp4"), pa, fa, pw]));
        }
        md.push('\n');
    }

    let _ = writeln!(md, "## Table 2 analogue: objective measures per condition ({})\n", provenance(r));
    md.push_str("Mean (sd) over the runs of each condition.\n\n");
    let mut head = vec!["Condition".to_owned()];
    head.extend(crate::runner::MEASURES.iter().map(|m| measure_label(m).to_owned()));
    head.push("Button presses".into());
    head.push("Fallback ticks".into());
    md.push_str(&table_row(&head));
    md.push_str(&format!("|{}\n", "---|".repeat(head.len())));
    for c in p.condition_names() {
        let mut row = vec![c.clone()];
        for m in crate::runner::MEASURES {
            let (mu, sd) = mean_sd(&values(r, &c, |x| measure_of(x, m)));
            row.push(format!("{} ({})", fmt_num(mu, 2), fmt_num(sd, 2)));
        }
        let (b, _) = mean_sd(&values(r, &c, |x| f64::from(x.result.button_presses)));
        let (fb, _) = mean_sd(&values(r, &c, |x| x.result.fallbacks as f64));
        row.push(fmt_num(b, 2));
        row.push(fmt_num(fb, 1));
        md.push_str(&table_row(&row));
    }
    md.push('\n');

    md.push_str("## Statistics\n\n");
    md.push_str("Per measure, over every condition, at α = 0.05 (the policy of `stats.json`: Shapiro–Wilk per condition; one-way ANOVA; Tukey HSD only after a significant ANOVA; Mann–Whitney U and Wilcoxon signed-rank for pairs involving a non-normal condition; repeated-measures ANOVA with volunteers as subjects).\n\n");
    for s in &r.stats.measures {
        stats_block(s, &mut md);
    }

    let _ = writeln!(md, "## Fig. 10 analogue: force over normalised time\n");
    let _ = writeln!(
        md,
        "![Fig. 10 analogue](figures/fig10_force_normalised_time.png)\n\nMean human force magnitude (band: ± 1 sd across runs) over the run's normalised time (each run resampled to 101 points), {}; {}.\n",
        fig10.join(" vs "),
        provenance(r)
    );
    let _ = writeln!(md, "## Fig. 14 analogue: roles per condition\n");
    md.push_str(&table_row(&{
        let mut h = vec!["Condition".to_owned()];
        h.extend(role_names().iter().map(|r| format!("{r} [%]")));
        h
    }));
    md.push_str(&format!("|{}\n", "---|".repeat(role_names().len() + 1)));
    for c in p.condition_names() {
        let mut row = vec![c.clone()];
        for role in role_names() {
            let (mu, sd) = mean_sd(&values(r, &c, |x| 100.0 * x.result.role_fraction.get(role).copied().unwrap_or(0.0)));
            row.push(format!("{} ({})", fmt_num(mu, 1), fmt_num(sd, 1)));
        }
        md.push_str(&table_row(&row));
    }
    let _ = writeln!(
        md,
        "\n![Fig. 14 analogue](figures/fig14_roles.png)\n\nMean percentage of control ticks in each role of the human as the robot classified it (mean (sd) in the table), {}.\n",
        provenance(r)
    );
    let _ = writeln!(md, "## Trajectories per condition\n");
    let _ = writeln!(
        md,
        "![Trajectories](figures/trajectories.png)\n\nThe robot's path of every run, one panel per condition, over the scenario's walls and boxes; a cross marks a run that did not reach the goal; {}.\n",
        provenance(r)
    );

    md.push_str("## Hypotheses\n\n");
    md.push_str("Only the objective measures can be simulated: H4 and H6 are about preferences, which the paper measured with questionnaires, so they are judged here through an objective proxy (stated with each). Tests are two-sided at α = 0.05 and not adjusted for multiple comparisons.\n\n");
    for v in verdicts {
        let verdict = match v.supported {
            Some(true) => "**supported**",
            Some(false) => "**not supported**",
            None => "**not tested** by this plan",
        };
        let _ = writeln!(md, "### {} — {}\n\n> {}\n", v.id, verdict, v.statement);
        for e in &v.evidence {
            let _ = writeln!(md, "- {e}");
        }
        md.push('\n');
    }
    if !r.stats.notes.is_empty() {
        md.push_str("## Notes\n\n");
        for n in &r.stats.notes {
            let _ = writeln!(md, "- {n}");
        }
        md.push('\n');
    }
    md
}

// ---------------------------------------------------------------- HTML

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// Inline Markdown: `code`, **bold**.
fn inline(s: &str) -> String {
    let mut out = String::new();
    let mut code = false;
    let mut bold = false;
    let e = escape(s);
    let mut chars = e.chars().peekable();
    while let Some(c) = chars.next() {
        if c == '`' {
            out.push_str(if code { "</code>" } else { "<code>" });
            code = !code;
        } else if c == '*' && chars.peek() == Some(&'*') && !code {
            chars.next();
            out.push_str(if bold { "</strong>" } else { "<strong>" });
            bold = !bold;
        } else {
            out.push(c);
        }
    }
    out
}

fn base64(data: &[u8]) -> String {
    const T: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(data.len().div_ceil(3) * 4);
    for chunk in data.chunks(3) {
        let b = [chunk[0], chunk.get(1).copied().unwrap_or(0), chunk.get(2).copied().unwrap_or(0)];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for i in 0..4 {
            if i <= chunk.len() {
                out.push(char::from(T[((n >> (18 - 6 * i)) & 63) as usize]));
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// The Markdown subset written by [`markdown`] as a self-contained HTML page (images embedded).
fn to_html(md: &str, base: &Path, title: &str) -> String {
    let mut html = format!(
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>{}</title>\n<style>body{{font-family:sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;line-height:1.45}}table{{border-collapse:collapse;margin:1em 0}}td,th{{border:1px solid #bbb;padding:4px 8px;text-align:left}}th{{background:#eee}}img{{max-width:100%}}blockquote{{border-left:4px solid #ccc;margin:0;padding-left:1em;color:#444}}code{{background:#f3f3f3}}</style></head><body>\n",
        escape(title)
    );
    let mut in_list = false;
    let mut in_table = false;
    let mut header_done = false;
    for line in md.lines() {
        let t = line.trim_end();
        if !t.starts_with("- ") && in_list {
            html.push_str("</ul>\n");
            in_list = false;
        }
        if !t.starts_with('|') && in_table {
            html.push_str("</table>\n");
            in_table = false;
        }
        if let Some(h) = t.strip_prefix("### ") {
            let _ = writeln!(html, "<h3>{}</h3>", inline(h));
        } else if let Some(h) = t.strip_prefix("## ") {
            let _ = writeln!(html, "<h2>{}</h2>", inline(h));
        } else if let Some(h) = t.strip_prefix("# ") {
            let _ = writeln!(html, "<h1>{}</h1>", inline(h));
        } else if let Some(q) = t.strip_prefix("> ") {
            let _ = writeln!(html, "<blockquote>{}</blockquote>", inline(q));
        } else if let Some(item) = t.strip_prefix("- ") {
            if !in_list {
                html.push_str("<ul>\n");
                in_list = true;
            }
            let _ = writeln!(html, "<li>{}</li>", inline(item));
        } else if t.starts_with('|') {
            if !in_table {
                html.push_str("<table>\n");
                in_table = true;
                header_done = false;
            }
            let cells: Vec<&str> = t.trim_matches('|').split('|').map(str::trim).collect();
            if cells.iter().all(|c| c.chars().all(|ch| ch == '-')) {
                header_done = true;
                continue;
            }
            let tag = if header_done { "td" } else { "th" };
            html.push_str("<tr>");
            for c in cells {
                let _ = write!(html, "<{tag}>{}</{tag}>", inline(c));
            }
            html.push_str("</tr>\n");
        } else if let Some(rest) = t.strip_prefix("![") {
            let (alt, src) = match rest.split_once("](") {
                Some((a, s)) => (a, s.trim_end_matches(')')),
                None => (rest, ""),
            };
            let img = match std::fs::read(base.join(src)) {
                Ok(bytes) => format!("data:image/png;base64,{}", base64(&bytes)),
                Err(_) => src.to_owned(),
            };
            let _ = writeln!(html, "<p><img alt=\"{}\" src=\"{img}\"></p>", escape(alt));
        } else if !t.is_empty() {
            let _ = writeln!(html, "<p>{}</p>", inline(t));
        }
    }
    if in_list {
        html.push_str("</ul>\n");
    }
    if in_table {
        html.push_str("</table>\n");
    }
    html.push_str("</body></html>\n");
    html
}

// ---------------------------------------------------------------- figures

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

fn force_figure(r: &PlanResults, conditions: &[String], path: &Path) -> Result<(), ReportError> {
    let name = path.display().to_string();
    let e = fig_err(&name);
    const N: usize = 101;
    let curves: Vec<(String, Vec<f64>, Vec<f64>)> = conditions
        .iter()
        .map(|c| {
            let rs: Vec<Vec<f64>> =
                records_of(r, c).iter().map(|x| resample(&x.result.force_series, N)).filter(|v| !v.is_empty()).collect();
            let (m, s): (Vec<f64>, Vec<f64>) = (0..N)
                .map(|i| {
                    let col: Vec<f64> = rs.iter().map(|v| v[i]).collect();
                    let (mu, sd) = mean_sd(&col);
                    (mu, if sd.is_finite() { sd } else { 0.0 })
                })
                .unzip();
            (c.clone(), m, s)
        })
        .collect();
    let ymax =
        curves.iter().flat_map(|(_, m, s)| m.iter().zip(s).map(|(a, b)| a + b)).filter(|v| v.is_finite()).fold(1.0_f64, f64::max)
            * 1.1;
    let root = BitMapBackend::new(path, (1000, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(format!("Mean force over normalised time ({})", provenance(r)), font(18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(0.0..100.0, 0.0..ymax)
        .map_err(|x| e(x.to_string()))?;
    chart
        .configure_mesh()
        .x_desc("normalised time [% of the run]")
        .y_desc("human force |f_h| [N]")
        .label_style(font(13))
        .axis_desc_style(font(14))
        .draw()
        .map_err(|x| e(x.to_string()))?;
    for (i, (c, m, s)) in curves.iter().enumerate() {
        if m.iter().any(|v| !v.is_finite()) {
            continue;
        }
        let col = colour(c, i);
        let mut band: Vec<(f64, f64)> = (0..N).map(|k| (k as f64, m[k] + s[k])).collect();
        band.extend((0..N).rev().map(|k| (k as f64, (m[k] - s[k]).max(0.0))));
        chart.draw_series(std::iter::once(Polygon::new(band, col.mix(0.15).filled()))).map_err(|x| e(x.to_string()))?;
        chart
            .draw_series(LineSeries::new((0..N).map(|k| (k as f64, m[k])), col.stroke_width(3)))
            .map_err(|x| e(x.to_string()))?
            .label(format!("{c} (n = {})", records_of(r, c).len()))
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], col.stroke_width(3)));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(font(14))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(|x| e(x.to_string()))?;
    root.present().map_err(|x| e(x.to_string()))?;
    Ok(())
}

fn roles_figure(r: &PlanResults, conditions: &[String], path: &Path) -> Result<(), ReportError> {
    let name = path.display().to_string();
    let e = fig_err(&name);
    let roles = role_names();
    let n = conditions.len();
    let root = BitMapBackend::new(path, (1000, 600)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
    let names = conditions.to_vec();
    let mut chart = ChartBuilder::on(&root)
        .caption(format!("Roles per condition ({})", provenance(r)), font(18))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(55)
        .build_cartesian_2d(-0.6..(n as f64 - 0.4 + 0.9), 0.0..100.0)
        .map_err(|x| e(x.to_string()))?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_labels(n * 4 + 4)
        .y_labels(11)
        .light_line_style(TRANSPARENT)
        .x_label_formatter(&|x: &f64| {
            let k = x.round();
            if (x - k).abs() < 1e-6 && k >= 0.0 && (k as usize) < names.len() { names[k as usize].clone() } else { String::new() }
        })
        .y_desc("share of control ticks [%]")
        .label_style(font(13))
        .axis_desc_style(font(14))
        .draw()
        .map_err(|x| e(x.to_string()))?;
    for role in &roles {
        let col = role_colour(role);
        let mut first = true;
        for (i, c) in conditions.iter().enumerate() {
            let below: f64 = roles
                .iter()
                .take_while(|x| *x != role)
                .map(|x| mean_sd(&values(r, c, |rec| 100.0 * rec.result.role_fraction.get(*x).copied().unwrap_or(0.0))).0)
                .filter(|v| v.is_finite())
                .sum();
            let (mu, _) = mean_sd(&values(r, c, |rec| 100.0 * rec.result.role_fraction.get(*role).copied().unwrap_or(0.0)));
            if !mu.is_finite() {
                continue;
            }
            let x = i as f64;
            let series = chart
                .draw_series(std::iter::once(Rectangle::new([(x - 0.35, below), (x + 0.35, below + mu)], col.filled())))
                .map_err(|x| e(x.to_string()))?;
            if first {
                series.label(*role).legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 14, y + 6)], col.filled()));
                first = false;
            }
        }
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(font(14))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(|x| e(x.to_string()))?;
    root.present().map_err(|x| e(x.to_string()))?;
    Ok(())
}

fn map_panel(
    area: &DrawingArea<BitMapBackend<'_>, Shift>,
    scn: &Scenario,
    title: &str,
    runs: &[&RunRecord],
    err: &dyn Fn(String) -> ReportError,
) -> Result<(), ReportError> {
    let m = &scn.map;
    let mut chart = ChartBuilder::on(area)
        .caption(title, font(15))
        .margin(8)
        .x_label_area_size(28)
        .y_label_area_size(36)
        .build_cartesian_2d(-0.2..m.width_m + 0.2, -0.2..m.height_m + 0.2)
        .map_err(|x| err(x.to_string()))?;
    chart
        .configure_mesh()
        .label_style(font(11))
        .bold_line_style(BLACK.mix(0.06))
        .light_line_style(TRANSPARENT)
        .draw()
        .map_err(|x| err(x.to_string()))?;
    let wall = RGBColor(60, 60, 60);
    let mut walls = m.walls.clone();
    if m.boundary_walls {
        let (w, h) = (m.width_m, m.height_m);
        walls.extend([[0.0, 0.0, w, 0.0], [w, 0.0, w, h], [w, h, 0.0, h], [0.0, h, 0.0, 0.0]]);
    }
    chart
        .draw_series(walls.iter().map(|w| PathElement::new(vec![(w[0], w[1]), (w[2], w[3])], wall.stroke_width(3))))
        .map_err(|x| err(x.to_string()))?;
    chart
        .draw_series(m.boxes.iter().map(|b| Rectangle::new([(b[0], b[1]), (b[2], b[3])], RGBColor(180, 180, 180).filled())))
        .map_err(|x| err(x.to_string()))?;
    for s in &scn.signs {
        chart
            .draw_series(std::iter::once(Circle::new((s.position[0], s.position[1]), 5, RED.filled())))
            .map_err(|x| err(x.to_string()))?;
    }
    for (i, rec) in runs.iter().enumerate() {
        let c = Palette99::pick(i).mix(0.7);
        let pts: Vec<(f64, f64)> = rec.result.trajectory.iter().map(|p| (p[1], p[2])).collect();
        chart.draw_series(LineSeries::new(pts.iter().copied(), c.stroke_width(1))).map_err(|x| err(x.to_string()))?;
        if rec.result.outcome != pia_sim::Outcome::Goal
            && let Some(&end) = pts.last()
        {
            chart.draw_series(std::iter::once(Cross::new(end, 6, RED.stroke_width(2)))).map_err(|x| err(x.to_string()))?;
        }
    }
    let (sx, sy) = (scn.task.start[0], scn.task.start[1]);
    let (gx, gy) = (scn.task.goal[0], scn.task.goal[1]);
    chart
        .draw_series([
            EmptyElement::at((sx, sy)) + Circle::new((0, 0), 5, BLUE.filled()) + Text::new("start", (6, -6), font(11)),
            EmptyElement::at((gx, gy)) + Circle::new((0, 0), 5, GREEN.filled()) + Text::new("goal", (6, -6), font(11)),
        ])
        .map_err(|x| err(x.to_string()))?;
    Ok(())
}

fn trajectories_figure(r: &PlanResults, path: &Path) -> Result<(), ReportError> {
    let name = path.display().to_string();
    let e = fig_err(&name);
    let conds = &r.plan.conditions;
    let n = conds.len().max(1);
    let cols = n.min(3);
    let rows = n.div_ceil(cols);
    let (pw, ph) = (520_u32, 420_u32);
    let root = BitMapBackend::new(path, (pw * cols as u32, ph * rows as u32 + 40)).into_drawing_area();
    root.fill(&WHITE).map_err(|x| e(x.to_string()))?;
    let (top, body) = root.split_vertically(40);
    top.draw(&Text::new(format!("Robot trajectories per condition ({})", provenance(r)), (10, 10), font(18)))
        .map_err(|x| e(x.to_string()))?;
    let panels = body.split_evenly((rows, cols));
    for (c, area) in conds.iter().zip(panels.iter()) {
        let scn = Scenario::load(&c.scenario).map_err(|x| ReportError::Scenario(x.to_string()))?;
        let runs = records_of(r, &c.name);
        let title = format!("{} ({}, {} runs)", c.name, scn.name, runs.len());
        map_panel(area, &scn, &title, &runs, &e)?;
    }
    root.present().map_err(|x| e(x.to_string()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn base64_matches_rfc4648() {
        assert_eq!(base64(b""), "");
        assert_eq!(base64(b"f"), "Zg==");
        assert_eq!(base64(b"fo"), "Zm8=");
        assert_eq!(base64(b"foo"), "Zm9v");
        assert_eq!(base64(b"foobar"), "Zm9vYmFy");
    }

    #[test]
    fn resample_keeps_ends_and_interpolates() {
        let r = resample(&[0.0, 10.0], 5);
        assert_eq!(r, vec![0.0, 2.5, 5.0, 7.5, 10.0]);
        assert_eq!(resample(&[3.0], 3), vec![3.0; 3]);
        assert!(resample(&[], 3).is_empty());
    }

    #[test]
    fn html_renders_tables_and_lists() {
        let h = to_html("# T\n\n| a | b |\n|---|---|\n| 1 | **2** |\n\n- x `y`\n", Path::new("."), "t");
        assert!(h.contains("<th>a</th>") && h.contains("<td><strong>2</strong></td>") && h.contains("<li>x <code>y</code></li>"));
    }
}
