#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
//! The statistics against reference values computed by scipy 1.17 / statsmodels 0.15 /
//! pingouin 0.7 (`tests/reference/make_reference.py` → `tests/reference/reference.json`).
//! P-values must agree to 1e-6 absolute, statistics to 1e-9 relative.

use std::sync::OnceLock;

use pia_experiments::stats::{
    RankMethod, TukeyRun, analyse_measure, anova_power, mann_whitney_u, min_detectable_effect_anova,
    min_detectable_effect_paired, one_way_anova, paired_t_power, repeated_measures_anova, shapiro_wilk, studentized_range_cdf,
    studentized_range_ppf, studentized_range_sf, tukey_hsd, wilcoxon_signed_rank,
};
use serde_json::Value;

const P_TOL: f64 = 1e-6;
const REL_TOL: f64 = 1e-9;

fn reference() -> &'static Value {
    static REF: OnceLock<Value> = OnceLock::new();
    REF.get_or_init(|| serde_json::from_str(include_str!("../reference/reference.json")).unwrap())
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap()
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array().unwrap().iter().map(f).collect()
}

fn close_p(what: &str, got: f64, want: f64) {
    assert!((got - want).abs() <= P_TOL, "{what}: p = {got:e}, reference {want:e}");
}

fn close_rel(what: &str, got: f64, want: f64) {
    let scale = want.abs().max(1e-300);
    assert!((got - want).abs() <= REL_TOL * scale.max(1.0e-3), "{what}: {got:.15e}, reference {want:.15e}");
}

fn method(name: &str) -> RankMethod {
    match name {
        "exact" => RankMethod::Exact,
        "exact_permutation" => RankMethod::ExactPermutation,
        "asymptotic" => RankMethod::Asymptotic,
        other => panic!("unknown method {other}"),
    }
}

/// Independent dataset `name` as (condition, values) in the JSON's order.
fn independent(name: &str) -> Vec<(String, Vec<f64>)> {
    reference()["independent"][name].as_object().unwrap().iter().map(|(k, v)| (k.clone(), floats(v))).collect()
}

fn as_refs(groups: &[(String, Vec<f64>)]) -> Vec<(&str, &[f64])> {
    groups.iter().map(|(n, v)| (n.as_str(), v.as_slice())).collect()
}

#[test]
fn shapiro_wilk_matches_scipy() {
    let cases = reference()["shapiro"].as_array().unwrap();
    assert!(cases.len() >= 20);
    for c in cases {
        let name = c["name"].as_str().unwrap();
        let r = shapiro_wilk(&floats(&c["x"])).unwrap();
        close_rel(&format!("shapiro {name} W"), r.w, f(&c["w"]));
        close_p(&format!("shapiro {name}"), r.p, f(&c["p"]));
    }
}

#[test]
fn one_way_anova_matches_scipy() {
    for c in reference()["anova"].as_array().unwrap() {
        let name = c["dataset"].as_str().unwrap();
        // The JSON object's keys are sorted by serde_json; ANOVA does not depend on order.
        let groups = independent(name);
        let r = one_way_anova(&as_refs(&groups)).unwrap();
        close_rel(&format!("anova {name} F"), r.f, f(&c["f"]));
        close_rel(&format!("anova {name} eta2"), r.eta2, f(&c["eta2"]));
        assert_eq!(r.df_between, f(&c["df_between"]));
        assert_eq!(r.df_within, f(&c["df_within"]));
        close_p(&format!("anova {name}"), r.p, f(&c["p"]));
    }
}

#[test]
fn tukey_hsd_matches_scipy() {
    for c in reference()["tukey"].as_array().unwrap() {
        let name = c["dataset"].as_str().unwrap();
        let groups = independent(name);
        let pairs = tukey_hsd(&as_refs(&groups)).unwrap();
        for want in c["pairs"].as_array().unwrap() {
            let (a, b) = (want["a"].as_str().unwrap(), want["b"].as_str().unwrap());
            // Find the pair in either orientation (serde_json sorts the group names).
            let (got, sign) = pairs
                .iter()
                .find_map(|p| {
                    if p.a == a && p.b == b {
                        Some((p, 1.0))
                    } else if p.a == b && p.b == a {
                        Some((p, -1.0))
                    } else {
                        None
                    }
                })
                .unwrap();
            let what = format!("tukey {name} {a}-{b}");
            close_rel(&format!("{what} diff"), sign * got.diff, f(&want["diff"]));
            close_p(&what, got.p, f(&want["p"]));
            let (lo, hi) = if sign > 0.0 { (got.ci_low, got.ci_high) } else { (-got.ci_high, -got.ci_low) };
            assert!((lo - f(&want["ci_low"])).abs() < 1e-7, "{what} ci_low {lo} vs {}", want["ci_low"]);
            assert!((hi - f(&want["ci_high"])).abs() < 1e-7, "{what} ci_high {hi} vs {}", want["ci_high"]);
        }
    }
}

#[test]
fn studentized_range_matches_scipy() {
    for c in reference()["ptukey"].as_array().unwrap() {
        let (q, k, df) = (f(&c["q"]), f(&c["k"]), f(&c["df"]));
        let cdf = studentized_range_cdf(q, k, df).unwrap();
        let sf = studentized_range_sf(q, k, df).unwrap();
        // Held to 1e-9, tighter than the p-value contract.
        assert!((cdf - f(&c["cdf"])).abs() < 1e-9, "cdf({q}, {k}, {df}) = {cdf:e} vs {}", c["cdf"]);
        assert!((sf - f(&c["sf"])).abs() < 1e-9, "sf({q}, {k}, {df}) = {sf:e} vs {}", c["sf"]);
    }
    for c in reference()["ptukey_ppf"].as_array().unwrap() {
        let (p, k, df) = (f(&c["prob"]), f(&c["k"]), f(&c["df"]));
        let q = studentized_range_ppf(p, k, df).unwrap();
        assert!((q - f(&c["q"])).abs() < 1e-7 * f(&c["q"]), "ppf({p}, {k}, {df}) = {q} vs {}", c["q"]);
    }
}

#[test]
fn mann_whitney_matches_scipy() {
    for c in reference()["mann_whitney"].as_array().unwrap() {
        let name = c["name"].as_str().unwrap();
        let r = mann_whitney_u(&floats(&c["a"]), &floats(&c["b"])).unwrap();
        assert_eq!(r.method, method(c["method"].as_str().unwrap()), "{name}");
        close_rel(&format!("mwu {name} U"), r.u, f(&c["u"]));
        close_p(&format!("mwu {name}"), r.p, f(&c["p"]));
    }
}

#[test]
fn wilcoxon_matches_scipy() {
    for c in reference()["wilcoxon"].as_array().unwrap() {
        let name = c["name"].as_str().unwrap();
        let r = wilcoxon_signed_rank(&floats(&c["d"])).unwrap();
        assert_eq!(r.method, method(c["method"].as_str().unwrap()), "{name}");
        close_rel(&format!("wilcoxon {name} W"), r.w, f(&c["w"]));
        close_p(&format!("wilcoxon {name}"), r.p, f(&c["p"]));
    }
}

fn paired_matrix(name: &str) -> (Vec<String>, Vec<String>, Vec<Vec<f64>>) {
    let d = &reference()["paired"][name];
    let strings = |v: &Value| v.as_array().unwrap().iter().map(|s| s.as_str().unwrap().to_owned()).collect::<Vec<_>>();
    let rows = d["matrix"].as_array().unwrap().iter().map(floats).collect();
    (strings(&d["subjects"]), strings(&d["conditions"]), rows)
}

#[test]
fn repeated_measures_matches_numpy_statsmodels_pingouin() {
    for c in reference()["rm_anova"].as_array().unwrap() {
        let name = c["dataset"].as_str().unwrap();
        let (_, _, rows) = paired_matrix(name);
        let r = repeated_measures_anova(&rows).unwrap();
        close_rel(&format!("rm {name} F"), r.f, f(&c["f"]));
        close_rel(&format!("rm {name} F (statsmodels)"), r.f, f(&c["statsmodels_f"]));
        close_rel(&format!("rm {name} partial eta2"), r.partial_eta2, f(&c["partial_eta2"]));
        close_rel(&format!("rm {name} GG epsilon"), r.gg_epsilon, f(&c["pingouin_eps"]));
        assert_eq!((r.df_conditions, r.df_error), (f(&c["df_conditions"]), f(&c["df_error"])));
        close_p(&format!("rm {name}"), r.p, f(&c["statsmodels_p"]));
        close_p(&format!("rm {name} GG"), r.p_gg, f(&c["pingouin_p_gg"]));
        assert_eq!(r.n_subjects, rows.len());
    }
}

#[test]
fn analyse_measure_paired_end_to_end() {
    for c in reference()["rm_anova"].as_array().unwrap() {
        let name = c["dataset"].as_str().unwrap();
        let (subjects, conditions, rows) = paired_matrix(name);
        let groups: Vec<(String, Vec<f64>)> =
            conditions.iter().enumerate().map(|(j, cn)| (cn.clone(), rows.iter().map(|r| r[j]).collect())).collect();
        let ids = vec![subjects.clone(); conditions.len()];
        let s = analyse_measure(name, &groups, Some(&ids)).unwrap();
        let rm = s.repeated_measures.unwrap();
        close_p(&format!("{name} rm p"), rm.p, f(&c["p"]));
        close_p(&format!("{name} rm p_gg"), rm.p_gg, f(&c["p_gg"]));
        assert_eq!(rm.n_dropped, 0);
        let anova = s.anova.unwrap();
        close_p(&format!("{name} between anova"), anova.p, f(&c["between_anova"]["p"]));
        assert_eq!(s.tukey_run == TukeyRun::Performed, anova.p < 0.05);
        let mut any_non_normal = false;
        for (cond, want) in c["shapiro"].as_object().unwrap() {
            let got = s.shapiro.get(cond).unwrap().unwrap();
            close_p(&format!("{name} shapiro {cond}"), got.p, f(&want["p"]));
            any_non_normal |= got.p < 0.05;
        }
        // Non-parametric pairs: every listed pair must match scipy.
        for pair in &s.wilcoxon {
            let want =
                c["pairs"].as_array().unwrap().iter().find(|p| p["a"] == pair.a.as_str() && p["b"] == pair.b.as_str()).unwrap();
            close_p(&format!("{name} wilcoxon {}-{}", pair.a, pair.b), pair.p, f(&want["wilcoxon_p"]));
            close_rel("w", pair.w, f(&want["wilcoxon_w"]));
        }
        for pair in &s.mann_whitney {
            let want =
                c["pairs"].as_array().unwrap().iter().find(|p| p["a"] == pair.a.as_str() && p["b"] == pair.b.as_str()).unwrap();
            close_p(&format!("{name} mwu {}-{}", pair.a, pair.b), pair.p, f(&want["mwu_p"]));
            close_rel("u", pair.u, f(&want["mwu_u"]));
        }
        assert_eq!(any_non_normal, !s.mann_whitney.is_empty(), "{name}");
        assert_eq!(s.mann_whitney.len(), s.wilcoxon.len());
        let mde = s.min_detectable_effect.unwrap();
        assert_eq!(mde.n_pairs, Some(subjects.len()));
        let json = serde_json::to_string(&s).unwrap();
        assert!(!json.contains("NaN") && !json.contains("inf"));
    }
}

#[test]
fn analyse_measure_drops_incomplete_subjects() {
    let c = &reference()["rm_anova_dropped"];
    let (subjects, conditions, rows) = paired_matrix("time");
    let drop_subject = c["drop_subject"].as_str().unwrap();
    let drop_condition = c["drop_condition"].as_str().unwrap();
    let mut groups = Vec::new();
    let mut ids = Vec::new();
    for (j, cn) in conditions.iter().enumerate() {
        let keep: Vec<usize> = (0..subjects.len()).filter(|&i| !(cn == drop_condition && subjects[i] == drop_subject)).collect();
        groups.push((cn.clone(), keep.iter().map(|&i| rows[i][j]).collect::<Vec<_>>()));
        ids.push(keep.iter().map(|&i| subjects[i].clone()).collect::<Vec<_>>());
    }
    let s = analyse_measure("time", &groups, Some(&ids)).unwrap();
    let rm = s.repeated_measures.unwrap();
    assert_eq!((rm.n_subjects, rm.n_dropped), (subjects.len() - 1, 1));
    close_rel("dropped F", rm.f, f(&c["f"]));
    close_p("dropped p", rm.p, f(&c["p"]));
    close_p("dropped p_gg", rm.p_gg, f(&c["p_gg"]));
    close_rel("dropped eps", rm.gg_epsilon, f(&c["gg_epsilon"]));
    assert!(s.notes.iter().any(|n| n.contains("dropped")));
}

#[test]
fn power_matches_statsmodels() {
    let p = &reference()["power"];
    for c in p["anova_mde"].as_array().unwrap() {
        let (k, n) = (c["k"].as_u64().unwrap() as usize, c["n_per_group"].as_u64().unwrap() as usize);
        let es = min_detectable_effect_anova(k, n, 0.05, 0.8).unwrap();
        assert!((es - f(&c["brentq_f"])).abs() < 1e-9, "anova mde k={k} n={n}: {es} vs {}", c["brentq_f"]);
        assert!((es - f(&c["statsmodels_f"])).abs() < 1e-6, "anova mde vs statsmodels");
    }
    for c in p["paired_mde"].as_array().unwrap() {
        let n = c["n_pairs"].as_u64().unwrap() as usize;
        let es = min_detectable_effect_paired(n, 0.05, 0.8).unwrap();
        assert!((es - f(&c["brentq_dz"])).abs() < 1e-9, "paired mde n={n}: {es} vs {}", c["brentq_dz"]);
        // statsmodels' own solver stops at about 4e-7.
        assert!((es - f(&c["statsmodels_dz"])).abs() < 1e-6, "paired mde vs statsmodels");
    }
    for c in p["power"].as_array().unwrap() {
        let es = f(&c["effect"]);
        let got = if c["kind"] == "anova" {
            anova_power(es, c["k"].as_u64().unwrap() as usize, c["n_per_group"].as_u64().unwrap() as usize, 0.05).unwrap()
        } else {
            paired_t_power(es, c["n_pairs"].as_u64().unwrap() as usize, 0.05).unwrap()
        };
        assert!((got - f(&c["power"])).abs() < 1e-9, "power {c}: {got}");
    }
}
