//! The hypotheses' verdicts (H1, H4–H7), each decided by a named test at α = 0.05.

use std::collections::BTreeMap;

use super::{Verdict, fmt_num, has, mean_sd, measure_of, p_is, records_of, values};
use crate::labels::{ASK, BASELINE, BOTH, BUTTONS, PREDICTOR};
use crate::runner::PlanResults;
use crate::stats::{ALPHA, AnovaResult, wilcoxon_signed_rank};

/// A paired comparison a − b of `measure` over the volunteers who did both (per-volunteer means).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Paired {
    n: usize,
    mean_diff: f64,
    w: f64,
    /// Two-sided p of the paired Wilcoxon signed-rank test.
    pub(crate) p: f64,
}

pub(crate) fn paired(r: &PlanResults, measure: &str, a: &str, b: &str) -> Option<Paired> {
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

/// `F = …, df = (…, …), p = …, η² = …`: one ANOVA, as the verdicts and the report print it.
pub(crate) fn anova_line(a: &AnovaResult) -> String {
    format!("F = {}, df = ({}, {}), {}, η² = {}", fmt_num(a.f, 3), a.df_between, a.df_within, p_is(a.p), fmt_num(a.eta2, 3))
}

fn paired_line(measure: &str, a: &str, b: &str, t: &Paired) -> String {
    format!(
        "{measure}: {a} − {b} = {} (mean of {} paired differences), Wilcoxon signed-rank W = {}, {}",
        fmt_num(t.mean_diff, 3),
        t.n,
        fmt_num(t.w, 1),
        p_is(t.p)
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

const H1: &str = "Allowing humans to explicitly state their intention allows for a reduction in their effort.";
const H4: &str = "Humans prefer to state their intention explicitly rather than the robot try to infer it.";
const H5: &str = "A system that takes into account both types of intention improves multiple parameters of effective HRI over just considering either type of intent separately.";
const H6: &str = "Humans prefer a system that takes into account both types of intentions.";
const H7: &str = "Asking when unsure lowers the human's effort or the presses they need, compared with both.";

/// The verdicts on H1 and H4–H7 from the objective measures of the runs.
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
/// - H7 — `ask` has a lower mean force or fewer button presses than `both`
///   (paired Wilcoxon), with the requests made, answered, late, ignored and unneeded.
///
/// Why it is long: one block per hypothesis (H1, H4–H7), each a test and its verdict
/// text, in the paper's order.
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
                ev.push(format!("one-way ANOVA {}", anova_line(&a)));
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
    } else if has(r, BUTTONS) && has(r, BASELINE) {
        ev.push("rule: mean force lower with buttons than with baseline, paired Wilcoxon signed-rank p < 0.05".into());
        let ok = lower(r, "mean_force_n", BUTTONS, BASELINE, &mut ev);
        if has(r, PREDICTOR)
            && let Some(t) = paired(r, "mean_force_n", BUTTONS, PREDICTOR)
        {
            ev.push(format!("also (the paper's round-2 pair): {}", paired_line("mean_force_n", BUTTONS, PREDICTOR, &t)));
        }
        Some(ok)
    } else {
        ev.push("not testable: the plan has neither exp3/exp4 nor buttons/baseline".into());
        None
    };
    out.push(Verdict { id: "H1", statement: H1, supported: h1, evidence: ev });

    let round2 = [BASELINE, PREDICTOR, BUTTONS, BOTH].iter().all(|c| has(r, c));
    // H4
    let mut ev = Vec::new();
    let h4 = if has(r, BUTTONS) && has(r, PREDICTOR) {
        ev.push(
            "proxy (simulated volunteers state no preference): mean force lower with buttons than with predictor, paired Wilcoxon p < 0.05"
                .into(),
        );
        Some(lower(r, "mean_force_n", BUTTONS, PREDICTOR, &mut ev))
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
        for other in [PREDICTOR, BUTTONS] {
            let better = crate::runner::MEASURES.iter().filter(|m| lower(r, m, BOTH, other, &mut ev)).count();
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
        for other in [BASELINE, PREDICTOR, BUTTONS] {
            ok &= lower(r, "mean_force_n", BOTH, other, &mut ev);
        }
        Some(ok)
    } else {
        ev.push("not testable: needs the round-2 conditions".into());
        None
    };
    out.push(Verdict { id: "H6", statement: H6, supported: h6, evidence: ev });
    // H7
    let mut ev = Vec::new();
    let h7 = if has(r, ASK) && has(r, BOTH) {
        ev.push("rule: mean force or button presses lower with ask than with both, paired Wilcoxon p < 0.05".into());
        let force = lower(r, "mean_force_n", ASK, BOTH, &mut ev);
        let presses = lower(r, "button_presses", ASK, BOTH, &mut ev);
        let c = records_of(r, ASK).iter().fold([0u64; 6], |a, x| {
            let (q, n) = (&x.result.requests, &x.result.node);
            [
                a[0] + u64::from(q.made),
                a[1] + u64::from(q.answered),
                a[2] + u64::from(q.late),
                a[3] + u64::from(q.ignored),
                a[4] + n.unneeded,
                a[5] + 1,
            ]
        });
        let [made, answered, late, ignored, unneeded, runs] = c;
        ev.push(format!(
            "requests: {made} in {runs} ask runs; answered in time {answered}, late {late}, ignored {ignored}; unneeded (the answer was the route the prediction found most likely, as the controller counted) {unneeded}"
        ));
        Some(force || presses)
    } else {
        ev.push("not testable: needs the conditions ask and both (`pia ab --plan ask`)".into());
        None
    };
    out.push(Verdict { id: "H7", statement: H7, supported: h7, evidence: ev });
    out
}
