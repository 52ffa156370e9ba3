#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
//! The in-process runner: the same plan and seed give the same table (predictor in the
//! loop, any number of threads), failed runs are kept as rows, `results.csv` keeps its
//! contract, and the report is written.

use std::path::{Path, PathBuf};

use crate::common;
use common::{tiny_model, tiny_model_with};

use pia_experiments::plan::Plan;
use pia_experiments::runner::{CONTRACT_COLUMNS, RunOptions, RunnerError, run_plan};

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pia-exp-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn tiny_plan(model: &Path, timeout_s: f64) -> Plan {
    let text = format!(
        r#"
name = "tiny"
round = 2
order = "counterbalanced"
counterbalance = ["predictor", "buttons"]
model = "{}"
[cohort]
size = 2
seed = 7
[episode]
timeout_s = {timeout_s}
[[conditions]]
name = "baseline"
scenario = "exp6"
condition = "baseline"
[[conditions]]
name = "predictor"
scenario = "exp6"
condition = "predictor"
[[conditions]]
name = "buttons"
scenario = "exp6"
condition = "buttons"
[[conditions]]
name = "both"
scenario = "exp6"
condition = "both"
"#,
        model.display()
    );
    Plan::from_toml_str(&text, "tiny").unwrap()
}

fn rows(csv: &str) -> Vec<Vec<String>> {
    csv.lines().map(|l| l.split(',').map(str::to_owned).collect()).collect()
}

#[test]
fn same_plan_same_table_with_the_predictor_in_the_loop() {
    let root = tmp("determinism");
    let model = root.join("model");
    tiny_model(&model);
    let plan = tiny_plan(&model, 25.0);
    let progress = std::sync::atomic::AtomicUsize::new(0);
    let cb = |done: usize, total: usize| {
        assert!(done <= total);
        progress.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
    };
    let a = run_plan(&plan, &root.join("a"), &RunOptions { jobs: Some(2), progress: Some(&cb) }).unwrap();
    let b = run_plan(&plan, &root.join("b"), &RunOptions { jobs: Some(1), progress: None }).unwrap();
    assert_eq!(progress.load(std::sync::atomic::Ordering::SeqCst), 8);
    assert_eq!(b.records.len(), 8);
    let csv_a = std::fs::read_to_string(root.join("a/results.csv")).unwrap();
    let csv_b = std::fs::read_to_string(root.join("b/results.csv")).unwrap();
    assert_eq!(csv_a, csv_b, "same plan and seed, 2 threads vs 1: identical results.csv");
    let stats_a = std::fs::read_to_string(root.join("a/stats.json")).unwrap();
    assert_eq!(stats_a, std::fs::read_to_string(root.join("b/stats.json")).unwrap());

    // The contract: one header row, then one row per run.
    let t = rows(&csv_a);
    assert_eq!(&t[0][..CONTRACT_COLUMNS.len()], &CONTRACT_COLUMNS.map(String::from)[..]);
    assert_eq!(t.len(), 1 + 8);
    assert!(t.iter().all(|r| r.len() == t[0].len()));
    let col = |name: &str| t[0].iter().position(|h| h == name).unwrap();
    for name in ["role_collaborative_pct", "button_presses", "fallbacks", "file"] {
        col(name);
    }
    let conds: Vec<&str> = t[1..].iter().map(|r| r[1].as_str()).collect();
    assert_eq!(conds, ["baseline", "predictor", "buttons", "both", "baseline", "buttons", "predictor", "both"]);
    assert_eq!(t[2][col("order")], "2");
    // The predictor was in the loop where the condition says so, and only there.
    for r in &a.records {
        let p = r.predictor.map_or(0, |p| p.predictions);
        if r.scheduled.condition == "predictor" || r.scheduled.condition == "both" {
            assert!(p > 0, "{}: no predictions", r.file);
        } else {
            assert!(r.predictor.is_none());
        }
        assert!(root.join("a").join(&r.file).is_file(), "MCAP kept: {}", r.file);
        assert!(!r.result.force_series.is_empty() && !r.result.trajectory.is_empty());
    }
    // stats.json: one entry per measure, four conditions each.
    let v: serde_json::Value = serde_json::from_str(&stats_a).unwrap();
    let measures = v["measures"].as_array().unwrap();
    assert_eq!(measures.len(), 5);
    for m in measures {
        assert_eq!(m["groups"].as_object().map_or_else(|| m["groups"].as_array().unwrap().len(), |o| o.len()), 4);
        assert!(m.get("anova").is_some() && m.get("repeated_measures").is_some());
    }
    // plan.toml is the plan as run.
    let saved = Plan::from_toml_str(&std::fs::read_to_string(root.join("a/plan.toml")).unwrap(), "saved").unwrap();
    assert_eq!(saved, plan);

    // The report.
    let files = pia_experiments::report::write_report(&a, &root.join("a")).unwrap();
    let md = std::fs::read_to_string(&files.markdown).unwrap();
    for needle in ["Table 2", "Fig. 10", "Fig. 14", "Trajectories", "### H1", "### H4", "### H5", "### H6", "seed 7"] {
        assert!(md.contains(needle), "report.md lacks {needle}");
    }
    let html = std::fs::read_to_string(&files.html).unwrap();
    assert!(html.contains("data:image/png;base64,"), "figures embedded");
    assert_eq!(files.figures.len(), 3);
    for f in &files.figures {
        assert!(std::fs::metadata(f).unwrap().len() > 1000, "{}", f.display());
    }
    if std::env::var_os("PIA_KEEP_TEST_OUTPUT").is_none() {
        let _ = std::fs::remove_dir_all(&root);
    }
}

#[test]
fn the_ask_plan_runs_in_process_with_requests_and_its_hypothesis() {
    let root = tmp("ask");
    let model = root.join("model");
    tiny_model_with(&model, true);
    let mut plan = Plan::load("ask").unwrap();
    plan.cohort.size = 3;
    plan.episode.timeout_s = Some(40.0);
    plan.model = model.to_string_lossy().into_owned();
    let res = run_plan(&plan, &root.join("out"), &RunOptions::default()).unwrap();
    assert_eq!(res.records.len(), 12);
    let t = rows(&std::fs::read_to_string(root.join("out/results.csv")).unwrap());
    let col = |name: &str| t[0].iter().position(|h| h == name).unwrap();
    let (rq, cond) = (col("requests"), col("condition"));
    let asked: u64 = t[1..].iter().filter(|r| r[cond] == "ask").map(|r| r[rq].parse::<u64>().unwrap()).sum();
    assert!(asked > 0, "no request in any ask run: {t:?}");
    assert!(t[1..].iter().filter(|r| r[cond] != "ask").all(|r| r[rq] == "0"), "requests outside ask: {t:?}");
    for r in res.records.iter().filter(|r| r.scheduled.condition == "ask") {
        let q = r.result.requests;
        assert_eq!(q.made, q.answered + q.late + q.ignored, "{q:?}");
        assert_eq!(u64::from(q.made), r.result.node.requests);
    }
    let verdicts = pia_experiments::report::hypotheses(&res);
    let h7 = verdicts.iter().find(|v| v.id == "H7").unwrap();
    assert!(h7.supported.is_some(), "{h7:?}");
    assert!(h7.evidence.iter().any(|e| e.contains(&format!("requests: {asked} in 3 ask runs"))), "{:?}", h7.evidence);
    let files = pia_experiments::report::write_report(&res, &root.join("out")).unwrap();
    let md = std::fs::read_to_string(files.markdown).unwrap();
    assert!(md.contains("### H7") && md.contains("Asking when unsure"), "{md}");
    if std::env::var_os("PIA_KEEP_TEST_OUTPUT").is_none() {
        let _ = std::fs::remove_dir_all(&root);
    }
}

#[test]
fn failed_runs_are_kept_as_rows() {
    let root = tmp("timeout");
    let mut plan = tiny_plan(Path::new("/nonexistent"), 1.0);
    plan.conditions.retain(|c| c.name == "baseline" || c.name == "buttons");
    plan.order = pia_experiments::plan::OrderPolicy::Fixed;
    plan.counterbalance.clear();
    plan.model.clear();
    let res = run_plan(&plan, &root, &RunOptions::default()).unwrap();
    assert_eq!(res.records.len(), 4);
    let t = rows(&std::fs::read_to_string(root.join("results.csv")).unwrap());
    assert_eq!(t.len(), 5);
    assert!(t[1..].iter().all(|r| r[3] == "timeout"), "{t:?}");
    assert_eq!(res.stats.outcomes.iter().map(|o| o.timeout).sum::<usize>(), 4);
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn predictor_conditions_need_a_model() {
    let root = tmp("nomodel");
    let plan = tiny_plan(&root.join("missing"), 1.0);
    let e = run_plan(&plan, &root.join("out"), &RunOptions::default()).unwrap_err();
    assert!(matches!(e, RunnerError::Model { .. }), "{e}");
    assert!(e.to_string().contains("missing"), "{e}");
    let mut plan = plan;
    plan.model.clear();
    let e = run_plan(&plan, &root.join("out"), &RunOptions::default()).unwrap_err();
    assert!(e.to_string().contains("no `model`"), "{e}");
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn round1_report_has_the_table1_analogue() {
    let root = tmp("round1");
    let mut plan = Plan::load("round1").unwrap();
    plan.cohort.size = 3;
    plan.episode.timeout_s = Some(4.0);
    let res = run_plan(&plan, &root, &RunOptions::default()).unwrap();
    assert_eq!(res.records.len(), 15);
    let conds: Vec<&str> = res.records.iter().take(5).map(|r| r.scheduled.condition.as_str()).collect();
    assert_eq!(conds, ["exp1", "exp2", "exp3", "exp4", "exp5"]);
    let cmp = res.stats.comparison("exp3_vs_exp4").unwrap();
    assert_eq!(cmp.measures.len(), 5);
    let files = pia_experiments::report::write_report(&res, &root).unwrap();
    let md = std::fs::read_to_string(files.markdown).unwrap();
    assert!(md.contains("Table 1 analogue") && md.contains("Exp. 3 vs Exp. 4"), "{md}");
    assert!(md.contains("### H4 — **not tested**"), "round 1 cannot test H4");
    assert!(md.contains("exp3 vs exp4"), "Fig. 10 compares Exp. 3 and 4");
    let _ = std::fs::remove_dir_all(&root);
}
