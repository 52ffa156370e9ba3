//! The study's part of the report: the volunteers' answers (the paper's Fig. 11, 13,
//! 15 and 16 and their statistics) and what is still missing.

use std::fmt::Write as _;
use std::path::Path;

use super::{ReportError, ReportFiles, fmt_num, fmt_p, io, p_is};
use crate::analyze::{AgainstValue, Analysis, stars};
use crate::labels::{BOTH, BUTTONS, PREDICTOR};
use crate::runner::PlanResults;
use crate::stats::{MeasureStats, TukeyRun};
use crate::study::{AGAINST_ROBOT, FINAL_ITEMS, LIKERT_ITEMS, PREFERENCE_ITEMS};

fn mean_sd_n(m: &MeasureStats, condition: &str) -> String {
    match m.groups.get(condition) {
        Some(d) if d.n > 0 => {
            format!("{} ± {} ({})", fmt_num(d.mean.unwrap_or(f64::NAN), 2), fmt_num(d.sd.unwrap_or(f64::NAN), 2), d.n)
        }
        _ => "–".into(),
    }
}

fn against_cells(a: &AgainstValue) -> String {
    let t = a.t_test.map_or("–".into(), |t| format!("t({}) = {}, {}", t.df, fmt_num(t.t, 2), p_is(t.p)));
    let f = a
        .paper_anova
        .map_or("–".into(), |f| format!("F = {}, df = {}, {}", fmt_num(f.f, 2), f.df_between + f.df_within, p_is(f.p)));
    let w = a.wilcoxon.as_ref().map_or("–".into(), |w| format!("W = {}, {}", fmt_num(w.w, 1), p_is(w.p)));
    format!("{} | {} ± {} | {t} | {f} | {w}", a.n, fmt_num(a.mean.unwrap_or(f64::NAN), 2), fmt_num(a.sd.unwrap_or(f64::NAN), 2))
}

/// The verdicts the answers allow on H3, H4 and H6, each by a named rule at α = 0.05.
fn verdicts(a: &Analysis) -> Vec<String> {
    let mut out = Vec::new();
    let finals: Vec<&AgainstValue> = a.neutral.iter().filter(|x| x.group == "final").collect();
    if finals.is_empty() {
        out.push("**H3** (humans understand that their explicit intention is needed): not testable — no end-of-round answers (`final.csv`).".into());
    } else {
        let ok = finals.iter().all(|x| x.paper_anova.is_some_and(|f| f.p < 0.05) && x.mean.is_some_and(|m| m > 4.0));
        out.push(format!(
            "**H3** (humans understand that their explicit intention is needed): {} — rule: every end-of-round item above the neutral 4 by the paper's ANOVA at p < 0.05 ({} items).",
            if ok { "supported" } else { "not supported" },
            finals.len()
        ));
    }
    let conditions = a.results.plan.condition_names();
    // The preference items of `from` against `to`: (items significantly toward `to` by
    // the one-sample t-test at p < 0.05, items, their mean preference toward `to`).
    let toward = |from: &str, to: &str| -> Option<(usize, usize, f64)> {
        let (i, j) = (conditions.iter().position(|c| c == from)?, conditions.iter().position(|c| c == to)?);
        // A pair is named in plan order, positive toward its second condition.
        let (pair, sign) = if i < j { (format!("{from}_vs_{to}"), 1.0) } else { (format!("{to}_vs_{from}"), -1.0) };
        let items: Vec<&AgainstValue> = a.preferences.iter().filter(|x| x.group == pair).collect();
        if items.is_empty() {
            return None;
        }
        let sig = items.iter().filter(|x| x.t_test.is_some_and(|t| t.p < 0.05 && t.t * sign > 0.0)).count();
        let mean = items.iter().filter_map(|x| x.mean).sum::<f64>() / items.len() as f64;
        Some((sig, items.len(), mean * sign))
    };
    match toward(PREDICTOR, BUTTONS) {
        Some((sig, n, mean)) => out.push(format!(
            "**H4** (humans prefer to state their intention explicitly): {} — rule: a majority of the {n} preference items toward buttons over predictor by a one-sample t-test against 0 at p < 0.05 ({sig} of {n}; mean preference {} toward buttons).",
            if sig * 2 > n { "supported" } else { "not supported" },
            fmt_num(mean, 2)
        )),
        None => out.push("**H4**: not testable — no preferences between predictor and buttons.".into()),
    }
    let against_both: Vec<(usize, usize, f64)> =
        conditions.iter().filter(|c| c.as_str() != BOTH).filter_map(|o| toward(o, BOTH)).collect();
    let (tested, held) = (against_both.len(), against_both.iter().all(|(sig, n, _)| sig * 2 > *n));
    out.push(if tested == 0 {
        "**H6** (humans prefer a system with both kinds of intention): not testable — no preferences involving both.".into()
    } else {
        format!(
            "**H6** (humans prefer a system with both kinds of intention): {} — rule: against each condition it was compared with ({tested}), a majority of the preference items toward both at p < 0.05.",
            if held { "supported" } else { "not supported" }
        )
    });
    out
}

/// The study's markdown section.
fn markdown(a: &Analysis, figures: &[&str]) -> String {
    let conditions = a.results.plan.condition_names();
    let mut s = String::new();
    let _ = writeln!(s, "\n## The volunteers' answers\n");
    let _ = writeln!(
        s,
        "{} of {} scheduled runs measured from their recordings; {} thing(s) still missing{}.\n",
        a.results.records.len(),
        a.scheduled,
        a.missing.len(),
        if a.missing.is_empty() { "" } else { " (below and in `missing.csv`)" }
    );
    let _ = writeln!(
        s,
        "Each item is analysed as the objective measures are: per condition Shapiro–Wilk, the one-way ANOVA (as the paper), the repeated-measures ANOVA over the volunteers who answered every condition, Tukey HSD after a significant ANOVA, and Mann–Whitney U / Wilcoxon signed-rank for every pair involving a group that is not normal. **q3 and q4 are worded against the robot** (agreeing rates the robot worse) and are reported as worded, not reversed.\n"
    );
    let _ = writeln!(s, "| item | text | {} | ANOVA F, p | RM ANOVA p | pairs |", conditions.join(" | "));
    let _ = writeln!(s, "|---|---|{}---|---|---|", "---|".repeat(conditions.len()));
    for m in &a.items {
        let text = LIKERT_ITEMS.iter().find(|(k, _)| *k == m.measure).map_or("", |(_, t)| *t);
        let text =
            if AGAINST_ROBOT.contains(&m.measure.as_str()) { format!("{text} *(against the robot)*") } else { text.to_owned() };
        let cells: Vec<String> = conditions.iter().map(|c| mean_sd_n(m, c)).collect();
        let anova = m.anova.map_or("–".into(), |x| format!("{}, {}", fmt_num(x.f, 3), p_is(x.p)));
        let rm = m.repeated_measures.map_or("–".into(), |x| fmt_p(x.p));
        let mut pairs: Vec<String> = Vec::new();
        if m.tukey_run == TukeyRun::Performed {
            pairs.extend(m.tukey.iter().filter(|t| t.p < 0.05).map(|t| format!("Tukey {}–{} {}", t.a, t.b, p_is(t.p))));
        }
        pairs.extend(m.wilcoxon.iter().filter(|t| t.p < 0.05).map(|t| format!("Wilcoxon {}–{} {}", t.a, t.b, p_is(t.p))));
        let _ = writeln!(
            s,
            "| {} | {text} | {} | {anova} | {rm} | {} |",
            m.measure,
            cells.join(" | "),
            if pairs.is_empty() { "–".into() } else { pairs.join("; ") }
        );
    }
    let _ = writeln!(s, "\n### Items against the scale's neutral value (4)\n");
    let _ = writeln!(
        s,
        "The paper's H3 method (a one-way ANOVA against a hypothetical group answering 4 with the same variance), the one-sample t-test and the Wilcoxon signed-rank test of the answers − 4.\n"
    );
    let _ = writeln!(s, "| item | group | n | mean ± sd | t-test | paper's ANOVA | Wilcoxon |\n|---|---|---|---|---|---|---|");
    for x in &a.neutral {
        let _ = writeln!(s, "| {} | {} | {} |", x.item, x.group, against_cells(x));
    }
    let finals: Vec<&AgainstValue> = a.neutral.iter().filter(|x| x.group == "final").collect();
    if !finals.is_empty() {
        let _ = writeln!(s, "\nEnd-of-round items (Fig. 13):\n");
        for (k, t) in FINAL_ITEMS {
            let _ = writeln!(s, "- **{k}**: {t}");
        }
    }
    let _ = writeln!(s, "\n### Preferences (−3 … 3, against 0)\n");
    if a.preferences.is_empty() {
        let _ = writeln!(s, "No preference answers yet.");
    } else {
        let _ = writeln!(
            s,
            "For a pair `a_vs_b` (plan order), positive means b preferred; each answer is oriented from the volunteer's A (done first) and B.\n"
        );
        let _ = writeln!(s, "| item | pair | n | mean ± sd | t-test | paper's ANOVA | Wilcoxon |\n|---|---|---|---|---|---|---|");
        for x in &a.preferences {
            let text = PREFERENCE_ITEMS.iter().find(|(k, _)| *k == x.item).map_or("", |(_, t)| *t);
            let _ = writeln!(s, "| {} ({text}) | {} | {} |", x.item, x.group, against_cells(x));
        }
    }
    let _ = writeln!(s, "\n### Hypotheses judged by the answers\n");
    for v in verdicts(a) {
        let _ = writeln!(s, "- {v}");
    }
    for f in figures {
        let _ = writeln!(s, "\n![{f}](figures/{f})");
    }
    if !a.missing.is_empty() {
        let _ = writeln!(s, "\n### Still missing\n\n| kind | volunteer | condition | what |\n|---|---|---|---|");
        for m in &a.missing {
            let _ = writeln!(s, "| {} | {} | {} | {} |", m.kind, m.volunteer, m.condition, m.what.replace('|', "\\|"));
        }
    }
    s
}

/// The study's figures: Fig. 11/16 (items per condition), Fig. 13 (end-of-round
/// items), Fig. 15 (preferences per pair).
fn figures(a: &Analysis, dir: &Path, prov: &str) -> Result<Vec<(String, std::path::PathBuf)>, ReportError> {
    let mut out = Vec::new();
    let conditions = a.results.plan.condition_names();
    if !a.items.is_empty() {
        let groups: Vec<String> = a.items.iter().map(|m| m.measure.clone()).collect();
        let series: Vec<crate::viz::BarSeries> = conditions
            .iter()
            .map(|c| crate::viz::BarSeries {
                name: c.clone(),
                values: a
                    .items
                    .iter()
                    .map(|m| m.groups.get(c).map_or((f64::NAN, f64::NAN), |d| (d.mean.unwrap_or(f64::NAN), d.sd.unwrap_or(0.0))))
                    .collect(),
            })
            .collect();
        let marks: Vec<String> = a.items.iter().map(|m| stars(m.anova.map_or(1.0, |x| x.p)).to_owned()).collect();
        let f = dir.join("fig16_items.png");
        let cap = format!("Items per condition, 1–7, ANOVA stars ({prov})");
        crate::viz::grouped_bars(&groups, &series, (1.0, 7.0), "answer (1–7)", Some(4.0), &marks, &cap, &f)?;
        out.push(("fig16_items.png".to_owned(), f));
    }
    let finals: Vec<&AgainstValue> = a.neutral.iter().filter(|x| x.group == "final").collect();
    if !finals.is_empty() {
        let groups: Vec<String> = finals.iter().map(|x| x.item.trim_start_matches("final_").to_owned()).collect();
        let series = vec![crate::viz::BarSeries {
            name: "end of round".into(),
            values: finals.iter().map(|x| (x.mean.unwrap_or(f64::NAN), x.sd.unwrap_or(0.0))).collect(),
        }];
        let marks: Vec<String> = finals.iter().map(|x| stars(x.paper_anova.map_or(1.0, |f| f.p)).to_owned()).collect();
        let f = dir.join("fig13_final.png");
        let cap = format!("Usefulness of explicit intention, against 4 ({prov})");
        crate::viz::grouped_bars(&groups, &series, (1.0, 7.0), "answer (1–7)", Some(4.0), &marks, &cap, &f)?;
        out.push(("fig13_final.png".to_owned(), f));
    }
    if !a.preferences.is_empty() {
        let groups: Vec<String> = PREFERENCE_ITEMS.iter().map(|(k, _)| k.trim_start_matches("pref_").to_owned()).collect();
        let pairs: Vec<String> = {
            let mut p: Vec<String> = a.preferences.iter().map(|x| x.group.clone()).collect();
            p.dedup();
            p
        };
        let series: Vec<crate::viz::BarSeries> = pairs
            .iter()
            .map(|p| crate::viz::BarSeries {
                name: p.clone(),
                values: PREFERENCE_ITEMS
                    .iter()
                    .map(|(k, _)| {
                        a.preferences
                            .iter()
                            .find(|x| &x.group == p && x.item == *k)
                            .map_or((f64::NAN, f64::NAN), |x| (x.mean.unwrap_or(f64::NAN), x.sd.unwrap_or(0.0)))
                    })
                    .collect(),
            })
            .collect();
        let f = dir.join("fig15_preferences.png");
        let cap = format!("Preferences a_vs_b, −3 (a) … 3 (b) ({prov})");
        crate::viz::grouped_bars(&groups, &series, (-3.0, 3.0), "preference", Some(0.0), &[], &cap, &f)?;
        out.push(("fig15_preferences.png".to_owned(), f));
    }
    Ok(out)
}

/// The report of a study: the objective part as `pia ab` writes it, then the answers.
pub(crate) fn write(r: &PlanResults, a: &Analysis, out_dir: &Path) -> Result<ReportFiles, ReportError> {
    let mut files = super::write_report(r, out_dir)?;
    let prov = super::provenance(r);
    let figs = figures(a, &out_dir.join("figures"), &prov)?;
    let names: Vec<&str> = figs.iter().map(|(n, _)| n.as_str()).collect();
    let mut md = std::fs::read_to_string(&files.markdown).map_err(io(&files.markdown))?;
    md.push_str(&markdown(a, &names));
    std::fs::write(&files.markdown, &md).map_err(io(&files.markdown))?;
    let html = super::html::to_html(&md, out_dir, &format!("pia study report — {}", r.plan.name));
    std::fs::write(&files.html, html).map_err(io(&files.html))?;
    files.figures.extend(figs.into_iter().map(|(_, p)| p));
    Ok(files)
}
