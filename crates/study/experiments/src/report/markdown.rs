//! `report.md`: the tables, the statistics with their tests named, the figures and the verdicts.

use std::fmt::Write as _;

use super::verdicts::{anova_line, paired};
use super::{Verdict, fmt_num, fmt_p, mean_sd, measure_of, p_is, provenance, values};
use crate::runner::{PlanResults, role_names};
use crate::stats::{MeasureStats, TukeyRun};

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
            Some(r) => format!("{c}: W = {}, {}", fmt_num(r.w, 3), p_is(r.p)),
            None => format!("{c}: –"),
        })
        .collect();
    let _ = writeln!(md, "- Shapiro–Wilk normality per condition: {}", shapiro.join("; "));
    match &s.anova {
        Some(a) => {
            let _ = writeln!(md, "- One-way ANOVA (between subjects, as the paper): {}", anova_line(a));
        }
        None => {
            let _ = writeln!(md, "- One-way ANOVA: not computed");
        }
    }
    if let Some(rm) = &s.repeated_measures {
        let _ = writeln!(
            md,
            "- Repeated-measures ANOVA (within subjects, {} volunteers): F = {}, df = ({}, {}), {}, Greenhouse–Geisser ε = {}, p_GG {}, partial η² = {}",
            rm.n_subjects,
            fmt_num(rm.f, 3),
            rm.df_conditions,
            rm.df_error,
            p_is(rm.p),
            fmt_num(rm.gg_epsilon, 3),
            p_is(rm.p_gg).trim_start_matches('p').trim_start(),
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
            s.tukey.iter().map(|t| format!("{} − {} = {} ({})", t.a, t.b, fmt_num(t.diff, 3), p_is(t.p))).collect();
        let _ = writeln!(md, "- Tukey HSD: {}", pairs.join("; "));
    }
    if !s.mann_whitney.is_empty() {
        let pairs: Vec<String> =
            s.mann_whitney.iter().map(|t| format!("{} vs {}: U = {}, {}", t.a, t.b, fmt_num(t.u, 1), p_is(t.p))).collect();
        let _ = writeln!(md, "- Mann–Whitney U (pairs with a non-normal group): {}", pairs.join("; "));
    }
    if !s.wilcoxon.is_empty() {
        let pairs: Vec<String> =
            s.wilcoxon.iter().map(|t| format!("{} vs {}: W = {}, {}", t.a, t.b, fmt_num(t.w, 1), p_is(t.p))).collect();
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

/// Why it is long: it writes the report's sections in the order they are read, each a
/// few lines of text around the tables it formats; splitting it would scatter one
/// document's layout over many functions.
pub(super) fn markdown(r: &PlanResults, fig10: &[String], verdicts: &[Verdict]) -> String {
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

    if p.condition(crate::labels::ASK).is_some() {
        md.push_str("## Asking when unsure\n\n| Condition | requests per run | button presses per run |\n|---|---|---|\n");
        for c in p.condition_names() {
            let (rq, rq_sd) = mean_sd(&values(r, &c, |x| f64::from(x.result.requests.made)));
            let (bp, bp_sd) = mean_sd(&values(r, &c, |x| f64::from(x.result.button_presses)));
            md.push_str(&table_row(&[
                c.clone(),
                format!("{} ({})", fmt_num(rq, 2), fmt_num(rq_sd, 2)),
                format!("{} ({})", fmt_num(bp, 2), fmt_num(bp_sd, 2)),
            ]));
        }
        let _ = writeln!(
            md,
            "\nMean (sd) per run. Under `ask` the robot asks near a decision point when the predicted force cannot tell the route; an answer is a route button press, counted among the presses; {}.\n",
            provenance(r)
        );
    }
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
