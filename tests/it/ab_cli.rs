#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
//! `pia ab`: a plan in-process and the same plan through the live processes over
//! Zenoh give the same table, since both run the same controller on the same lab.

use std::path::{Path, PathBuf};
use std::process::Command;

const PIA: &str = env!("CARGO_BIN_EXE_pia");

/// A test's folder, removed when the test ends, passed or failed (a round-2 run
/// writes some 300 MB of MCAPs).
struct TempDir(PathBuf);

impl std::ops::Deref for TempDir {
    type Target = PathBuf;
    fn deref(&self) -> &PathBuf {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn tmp(name: &str) -> TempDir {
    let d = std::env::temp_dir().join(format!("pia-ab-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    TempDir(d)
}

fn rows(dir: &Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(dir.join("results.csv")).unwrap();
    text.lines().map(|l| l.split(',').map(str::to_string).collect()).collect()
}

#[test]
fn live_and_in_process_runs_of_a_plan_agree() {
    let dir = tmp("plan");
    let plan = dir.join("plan.toml");
    std::fs::write(
        &plan,
        r#"
name = "tiny"
round = 2
order = "counterbalanced"
counterbalance = ["baseline", "buttons"]
runs_per_condition = 1
model = ""

[cohort]
size = 2
seed = 5

[[conditions]]
name = "baseline"
scenario = "exp6"
condition = "baseline"

[[conditions]]
name = "buttons"
scenario = "exp6"
condition = "buttons"
"#,
    )
    .unwrap();
    let run = |out: &Path, live: bool| {
        let mut c = Command::new(PIA);
        c.args(["ab", "--plan", plan.to_str().unwrap(), "--out", out.to_str().unwrap()]);
        if live {
            c.arg("--live");
        }
        let o = c.output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8(o.stdout).unwrap()
    };
    let (a, b) = (dir.join("in-process"), dir.join("live"));
    let text = run(&a, false);
    assert!(text.contains("4 runs (in-process)"), "{text}");
    assert!(run(&b, true).contains("4 runs (live over Zenoh)"));
    let (ra, rb) = (rows(&a), rows(&b));
    assert_eq!(ra.len(), 5, "a header and 4 rows");
    assert_eq!(ra[0], rb[0]);
    let col = |name: &str| ra[0].iter().position(|c| c == name).unwrap();
    // Counterbalanced: v01 baseline first, v02 buttons first.
    assert_eq!((ra[1][col("volunteer")].as_str(), ra[1][col("condition")].as_str()), ("v01", "baseline"));
    assert_eq!((ra[3][col("volunteer")].as_str(), ra[3][col("condition")].as_str()), ("v02", "buttons"));
    // The same table, run for run and column for column.
    assert_same_table(&a, &b);
    for d in [&a, &b] {
        for f in ["stats.json", "report.md", "report.html", "plan.toml"] {
            assert!(d.join(f).is_file(), "{}/{f}", d.display());
        }
        assert_eq!(std::fs::read_dir(d.join("runs")).unwrap().count(), 4);
    }
}

/// Both tables are the same, byte for byte; a difference names its row and column.
fn assert_same_table(a: &Path, b: &Path) {
    let (ra, rb) = (rows(a), rows(b));
    assert_eq!(ra.len(), rb.len(), "row counts");
    assert_eq!(ra[0], rb[0], "headers");
    let mut diffs = Vec::new();
    for (x, y) in ra[1..].iter().zip(&rb[1..]) {
        for (i, name) in ra[0].iter().enumerate() {
            if x[i] != y[i] {
                diffs.push(format!("{} {}: {name} in-process {} vs live {}", x[0], x[1], x[i], y[i]));
            }
        }
    }
    assert!(diffs.is_empty(), "{} differences:\n{}", diffs.len(), diffs.join("\n"));
    // The statistics too, all but the executor's name.
    let stats = |d: &Path| {
        let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join("stats.json")).unwrap()).unwrap();
        v.as_object_mut().unwrap().remove("executor").expect("stats.json names its executor");
        v
    };
    assert_eq!(stats(a), stats(b), "stats.json");
}

fn ok(args: &[&str]) -> String {
    let o = Command::new(PIA).args(args).output().unwrap();
    assert!(o.status.success(), "pia {}: {}", args.join(" "), String::from_utf8_lossy(&o.stderr));
    String::from_utf8(o.stdout).unwrap()
}

/// The paper's round 2 (18 volunteers × baseline, predictor, buttons, both) with a trained
/// CNN-LSTM in the loop: the in-process runner and the three live processes over Zenoh
/// give the same table, every run and every column (the predictor's hints included).
#[test]
fn round_2_with_a_trained_model_is_the_same_live_and_in_process() {
    let dir = tmp("round2");
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let (runs, win, model) = (dir.join("runs"), dir.join("windows"), dir.join("model"));
    ok(&["simulate", "--scenario", "6", "--volunteers", "4", "--runs", "1", "--seed", "3", "--out", &s(&runs)]);
    ok(&["dataset", "build", "--runs", &s(&runs), "--out", &s(&win)]);
    ok(&[
        "train",
        "--data",
        &s(&win),
        "--out",
        &s(&model),
        "--epochs",
        "2",
        "--max-train-windows",
        "128",
        "--max-val-windows",
        "64",
        "--batch-size",
        "16",
    ]);
    let (a, b) = (dir.join("in-process"), dir.join("live"));
    let text = ok(&["ab", "--plan", "round2", "--model", &s(&model), "--out", &s(&a)]);
    assert!(text.contains("72 runs (in-process)"), "{text}");
    let text = ok(&["ab", "--plan", "round2", "--model", &s(&model), "--out", &s(&b), "--live"]);
    assert!(text.contains("72 runs (live over Zenoh)"), "{text}");
    assert_same_table(&a, &b);
    // The predictor was in the loop: its runs have predictions, and they differ from the baseline's.
    let r = rows(&a);
    let col = |name: &str| r[0].iter().position(|c| c == name).unwrap();
    let predicted: Vec<&Vec<String>> = r[1..].iter().filter(|x| x[col("condition")] == "predictor").collect();
    assert_eq!(predicted.len(), 18);
    assert!(predicted.iter().all(|x| x[col("predictions")].parse::<u64>().unwrap() > 50), "{predicted:?}");
}

/// `--paper-strict` runs the plan with the paper's controller exactly and says so in the
/// plan it saves; pia's controller and the paper's then give different runs.
#[test]
fn paper_strict_runs_the_papers_controller_and_records_it() {
    let dir = tmp("strict");
    let s = |p: &Path| p.to_str().unwrap().to_string();
    let (pia, paper) = (dir.join("pia"), dir.join("paper"));
    for (out, strict) in [(&pia, false), (&paper, true)] {
        let mut args = vec!["ab", "--plan", "round1", "--volunteers", "2", "--out"];
        let out = s(out);
        args.push(&out);
        if strict {
            args.push("--paper-strict");
        }
        ok(&args);
    }
    let params = |d: &Path| pia_experiments::Plan::load(d.join("plan.toml").to_str().unwrap()).unwrap().episode.params;
    assert_eq!(params(&paper), pia_forcemodel::Params::paper_strict());
    assert!(!params(&pia).is_paper_strict());
    let (a, b) = (rows(&pia), rows(&paper));
    assert_eq!(a.len(), 11, "a header and 2 volunteers × 5 experiments");
    let col = a[0].iter().position(|c| c == "duration_s").unwrap();
    let differ = a[1..].iter().zip(&b[1..]).filter(|(x, y)| x[col] != y[col]).count();
    assert!(differ >= 5, "the two controllers gave the same duration in {} of 10 runs", 10 - differ);
}
