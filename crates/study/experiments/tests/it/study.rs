#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
//! Studies with people (`pia ab schedule` / `pia ab analyze`): the schedule's
//! counterbalancing and names, the analysis of a folder made from a simulated round
//! plus seeded answers against scipy (`reference/study/make_study_reference.py`), and
//! what is missing or malformed named, never dropped.

use std::path::{Path, PathBuf};

use crate::common;
use common::tiny_model;

use pia_experiments::analyze::{AgainstValue, Analysis, analyze_study, measure_recording, write_analysis};
use pia_experiments::plan::Plan;
use pia_experiments::runner::{PlanResults, RunOptions, run_plan};
use pia_experiments::study::{read_questionnaires, read_schedule, write_study};
use serde_json::Value;

fn fixtures() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/reference/study")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pia-study-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn plan(model: &Path) -> Plan {
    let mut p = Plan::load(&fixtures().join("plan.toml").display().to_string()).unwrap();
    p.model = model.display().to_string();
    p
}

/// The study folder with the fixture's answers, and the simulated round's recordings.
fn study_with_round(root: &Path) -> (PathBuf, PlanResults) {
    let model = root.join("model");
    tiny_model(&model);
    let p = plan(&model);
    let round = run_plan(&p, &root.join("sim"), &RunOptions { jobs: Some(2), progress: None }).unwrap();
    let study = root.join("study");
    write_study(&p, &study).unwrap();
    for f in ["questionnaire.csv", "final.csv"] {
        std::fs::copy(fixtures().join(f), study.join(f)).unwrap();
    }
    (study, round)
}

fn reference() -> Value {
    serde_json::from_str(&std::fs::read_to_string(fixtures().join("study_reference.json")).unwrap()).unwrap()
}

fn close(a: f64, b: f64, what: &str) {
    assert!((a - b).abs() <= 1e-9 * b.abs().max(1e-3), "{what}: pia {a} vs scipy {b}");
}

fn check_against(x: &AgainstValue, r: &Value, what: &str) {
    assert_eq!(x.n as u64, r["n"].as_u64().unwrap(), "{what}: n");
    close(x.mean.unwrap(), r["mean"].as_f64().unwrap(), &format!("{what} mean"));
    close(x.sd.unwrap(), r["sd"].as_f64().unwrap(), &format!("{what} sd"));
    let t = x.t_test.unwrap();
    close(t.t, r["t"].as_f64().unwrap(), &format!("{what} t"));
    close(t.p, r["t_p"].as_f64().unwrap(), &format!("{what} t p"));
    let f = x.paper_anova.unwrap();
    close(f.f, r["f"].as_f64().unwrap(), &format!("{what} paper F"));
    close(f.p, r["f_p"].as_f64().unwrap(), &format!("{what} paper p"));
    if let Some(w) = r.get("w") {
        let ours = x.wilcoxon.as_ref().unwrap();
        close(ours.w, w.as_f64().unwrap(), &format!("{what} W"));
        close(ours.p, r["w_p"].as_f64().unwrap(), &format!("{what} W p"));
    }
}

#[test]
fn the_schedule_is_counterbalanced_and_names_runs_as_pia_ab() {
    let root = tmp("schedule");
    let p = plan(&root.join("no-model"));
    let files = write_study(&p, &root.join("s")).unwrap();
    // The committed schedule (what the scipy reference was drawn for) is still pia's.
    let want = std::fs::read_to_string(fixtures().join("schedule.csv")).unwrap();
    assert_eq!(std::fs::read_to_string(&files.schedule).unwrap(), want);
    let rows = read_schedule(&files.schedule, &p).unwrap();
    assert_eq!(rows.len(), 6 * 4);
    let mut predictor_first = 0;
    for v in 1..=6 {
        let id = format!("v{v:02}");
        let mine: Vec<_> = rows.iter().filter(|r| r.volunteer == id).collect();
        let order: Vec<&str> = mine.iter().map(|r| r.condition.as_str()).collect();
        assert_eq!((order[0], order[3]), ("baseline", "both"), "{id}: baseline first, both last");
        assert_eq!(mine.iter().map(|r| r.order).collect::<Vec<_>>(), vec![1, 2, 3, 4]);
        if order[1] == "predictor" {
            predictor_first += 1;
            assert_eq!(v % 2, 1, "{id}: even index (v01, v03, …) does predictor first");
        }
        for r in &mine {
            assert_eq!(r.recording, format!("{}_{:02}_{}_r0.mcap", r.volunteer, r.order, r.condition));
        }
    }
    assert_eq!(predictor_first, 3, "the block's two orders are balanced, 3/3");
    // The template: pref_vs is the condition done before, blank on the first.
    let q = std::fs::read_to_string(&files.questionnaire).unwrap();
    let lines: Vec<&str> = q.lines().collect();
    assert!(lines[0].starts_with("volunteer,condition,q1,") && lines[0].contains(",pref_vs,pref_safer,"));
    assert_eq!(lines.len(), 1 + 24);
    assert!(lines[1].starts_with("v01,baseline,") && lines[1].split(',').nth(12) == Some(""));
    assert_eq!(lines[6].split(',').nth(12), Some("baseline"), "{}", lines[6]);
    assert_eq!(lines[7].split(',').nth(12), Some("buttons"), "v02 did buttons, then predictor: {}", lines[7]);
    assert_eq!(std::fs::read_to_string(&files.final_items).unwrap().lines().count(), 7);
    assert!(std::fs::read_to_string(&files.items).unwrap().contains("I was the most important team member"));
    // Answers are never overwritten.
    let e = write_study(&p, &root.join("s")).unwrap_err().to_string();
    assert!(e.contains("questionnaire.csv") && e.contains("not overwritten"), "{e}");
}

#[test]
fn a_simulated_round_with_seeded_answers_matches_scipy_and_its_own_measures() {
    let root = tmp("analyze");
    let (study, round) = study_with_round(&root);
    let a: Analysis = analyze_study(&study, &root.join("sim/runs")).unwrap();
    assert!(a.missing.is_empty(), "{:?}", a.missing);
    assert_eq!(a.results.records.len(), 24);

    // The measures from the recordings are the simulated runs' own.
    for (ours, sim) in a.results.records.iter().zip(&round.records) {
        assert_eq!(sim.file, format!("runs/{}", ours.file), "the schedule's recording is pia ab's run");
        let (o, s) = (&ours.result, &sim.result);
        assert_eq!(o.outcome, s.outcome, "{}", ours.file);
        assert_eq!(o.mean_force_n, s.mean_force_n, "{}", ours.file);
        assert_eq!(o.max_force_n, s.max_force_n);
        assert_eq!(o.mean_force_last25_n, s.mean_force_last25_n);
        assert!((o.duration_s - s.duration_s).abs() < 1e-9, "{} vs {}", o.duration_s, s.duration_s);
        assert!(
            (o.path_length_m - s.path_length_m).abs() <= 0.02 * s.path_length_m + 0.01,
            "{}: path {} vs {}",
            ours.file,
            o.path_length_m,
            s.path_length_m
        );
        assert_eq!(o.button_presses, s.button_presses);
        assert_eq!(o.fallbacks, s.fallbacks, "{}", ours.file);
        for (role, share) in &s.role_fraction {
            let mine = o.role_fraction.get(role).copied().unwrap_or(0.0);
            assert!((mine - share).abs() < 1e-9, "{}: role {role} {mine} vs {share}", ours.file);
        }
    }

    // The items against scipy.
    let r = reference();
    for (k, want) in r["items"].as_object().unwrap() {
        let m = a.items.iter().find(|m| &m.measure == k).unwrap();
        let an = m.anova.unwrap();
        close(an.f, want["anova_f"].as_f64().unwrap(), &format!("{k} F"));
        close(an.p, want["anova_p"].as_f64().unwrap(), &format!("{k} p"));
        let rm = m.repeated_measures.unwrap();
        close(rm.f, want["rm_f"].as_f64().unwrap(), &format!("{k} RM F"));
        close(rm.p, want["rm_p"].as_f64().unwrap(), &format!("{k} RM p"));
        for (c, sw) in want["shapiro"].as_object().unwrap() {
            let ours = m.shapiro.get(c).unwrap().unwrap();
            assert!((ours.w - sw[0].as_f64().unwrap()).abs() < 1e-6, "{k} {c} W");
            assert!((ours.p - sw[1].as_f64().unwrap()).abs() < 1e-5, "{k} {c} Shapiro p");
        }
        match want.get("tukey") {
            Some(t) => {
                for (pair, p) in t.as_object().unwrap() {
                    let (x, y) = pair.split_once('-').unwrap();
                    let ours = m.tukey.iter().find(|t| t.a == x && t.b == y).unwrap();
                    assert!((ours.p - p.as_f64().unwrap()).abs() < 1e-6, "{k} Tukey {pair}: {} vs {p}", ours.p);
                }
            }
            None => assert!(m.tukey.is_empty(), "{k}: no Tukey after a non-significant ANOVA"),
        }
        for (c, want) in want.as_object().map(|_| r["neutral"][k].as_object().unwrap()).unwrap() {
            let x = a.neutral.iter().find(|x| &x.item == k && &x.group == c).unwrap();
            check_against(x, want, &format!("{k} {c} vs 4"));
        }
    }
    for (k, want) in r["final"].as_object().unwrap() {
        let x = a.neutral.iter().find(|x| &x.item == k && x.group == "final").unwrap();
        check_against(x, want, k);
    }
    let mut n_pref = 0;
    for (pair, items) in r["preferences"].as_object().unwrap() {
        for (k, want) in items.as_object().unwrap() {
            let x = a.preferences.iter().find(|x| &x.item == k && &x.group == pair).unwrap();
            check_against(x, want, &format!("{pair} {k}"));
            n_pref += 1;
        }
    }
    assert!(n_pref >= 20, "{n_pref} preference tests checked");

    // The files: full precision, the items in stats.json, the report.
    let out = root.join("report");
    let files = write_analysis(&a, &out).unwrap();
    let stats: Value = serde_json::from_str(&std::fs::read_to_string(&files.stats).unwrap()).unwrap();
    let entries = stats["measures"].as_array().unwrap();
    for k in 1..=10 {
        let e = entries.iter().find(|e| e["measure"] == format!("q{k}")).unwrap();
        assert!(e["anova"]["f"].as_f64().is_some() && e["anova"]["p"].as_f64().is_some());
    }
    assert_eq!(stats["runs_measured"], 24);
    let csv = std::fs::read_to_string(&files.results).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    assert_eq!(header.last(), Some(&"q10"));
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    // The one-way ANOVA recomputed from results.csv is stats.json's, to the last digit.
    let mut groups: std::collections::BTreeMap<String, Vec<f64>> = Default::default();
    for line in csv.lines().skip(1) {
        let cells: Vec<&str> = line.split(',').collect();
        groups.entry(cells[col("condition")].to_owned()).or_default().push(cells[col("mean_force_n")].parse().unwrap());
    }
    let g: Vec<(&str, &[f64])> = groups.iter().map(|(k, v)| (k.as_str(), v.as_slice())).collect();
    let f = pia_experiments::stats::one_way_anova(&g).unwrap().f;
    let e = entries.iter().find(|e| e["measure"] == "mean_force_n").unwrap();
    // (to float rounding: the sums run in another order; 4 decimals were off by ~1e-5)
    let want = e["anova"]["f"].as_f64().unwrap();
    assert!((f - want).abs() <= 1e-12 * want.abs(), "results.csv keeps full precision: {f} vs {want}");
    let md = std::fs::read_to_string(&files.report.markdown).unwrap();
    assert!(md.contains("## The volunteers' answers") && md.contains("worded against the robot"));
    assert!(md.contains("**H3**") && md.contains("**H4**") && md.contains("**H6**"));
    assert!(!md.contains("p = <"), "p-values below 0.001 print as p < 0.001");
    for fig in ["fig16_items.png", "fig13_final.png", "fig15_preferences.png"] {
        assert!(out.join("figures").join(fig).exists(), "{fig}");
    }
    assert_eq!(std::fs::read_to_string(&files.missing).unwrap().lines().count(), 1, "nothing missing: the header only");
}

#[test]
fn what_is_missing_is_named_and_the_rest_analysed() {
    let root = tmp("missing");
    let (study, _) = study_with_round(&root);
    let runs = root.join("sim/runs");
    std::fs::remove_file(runs.join("v02_03_predictor_r0.mcap")).unwrap();
    let cut = runs.join("v03_02_predictor_r0.mcap");
    let bytes = std::fs::read(&cut).unwrap();
    std::fs::write(&cut, &bytes[..100]).unwrap();
    // One answer blank, one volunteer's row for a condition gone, one final item blank.
    let q = std::fs::read_to_string(study.join("questionnaire.csv")).unwrap();
    let mut lines: Vec<String> = q.lines().map(str::to_owned).collect();
    let i = lines.iter().position(|l| l.starts_with("v04,buttons,")).unwrap();
    let mut cells: Vec<String> = lines[i].split(',').map(str::to_owned).collect();
    cells[2] = String::new(); // q1
    lines[i] = cells.join(",");
    lines.retain(|l| !l.starts_with("v05,both,"));
    std::fs::write(study.join("questionnaire.csv"), lines.join("\n") + "\n").unwrap();
    let f: Vec<String> = std::fs::read_to_string(study.join("final.csv"))
        .unwrap()
        .lines()
        .map(|l| match l.strip_prefix("v06,") {
            Some(rest) => format!("v06,,{}", rest.split_once(',').unwrap().1), // final_complex blank
            None => l.to_owned(),
        })
        .collect();
    let f = f.join("\n") + "\n";
    std::fs::write(study.join("final.csv"), f).unwrap();

    // The lab's own outcome column wins over the recording's.
    let sched = std::fs::read_to_string(study.join("schedule.csv")).unwrap();
    let sched: Vec<String> = sched
        .lines()
        .enumerate()
        .map(|(i, l)| match i {
            0 => format!("{l},outcome"),
            1 => format!("{l},timeout"),
            _ => format!("{l},"),
        })
        .collect();
    std::fs::write(study.join("schedule.csv"), sched.join("\n") + "\n").unwrap();

    let a = analyze_study(&study, &runs).unwrap();
    let first = a.results.records.iter().find(|r| r.scheduled.volunteer == "v01" && r.scheduled.order == 1).unwrap();
    assert_eq!(first.result.outcome, pia_sim::Outcome::Timeout, "the schedule's outcome is used");
    let kinds: Vec<(String, String, String)> =
        a.missing.iter().map(|m| (m.kind.clone(), m.volunteer.clone(), m.condition.clone())).collect();
    assert!(kinds.contains(&("recording".into(), "v02".into(), "predictor".into())), "{kinds:?}");
    let unreadable = a.missing.iter().find(|m| m.kind == "unreadable").unwrap();
    assert!(unreadable.volunteer == "v03" && unreadable.what.contains("v03_02_predictor_r0.mcap"), "{unreadable:?}");
    assert!(a.missing.iter().any(|m| m.kind == "answer" && m.volunteer == "v04" && m.condition == "buttons" && m.what == "q1"));
    assert!(a.missing.iter().any(|m| m.kind == "answers" && m.volunteer == "v05" && m.condition == "both"));
    assert!(a.missing.iter().any(|m| m.kind == "final" && m.volunteer == "v06" && m.what == "final_complex"), "{:?}", a.missing);
    assert_eq!(a.results.records.len(), 22, "the other runs are analysed");
    let q1 = a.items.iter().find(|m| m.measure == "q1").unwrap();
    assert_eq!(q1.groups.get("buttons").unwrap().n, 5);
    assert_eq!(q1.groups.get("both").unwrap().n, 5);
    let out = root.join("report");
    let files = write_analysis(&a, &out).unwrap();
    let missing = std::fs::read_to_string(&files.missing).unwrap();
    assert_eq!(missing.lines().count(), 1 + a.missing.len());
    let md = std::fs::read_to_string(&files.report.markdown).unwrap();
    assert!(md.contains("### Still missing") && md.contains("v02_03_predictor_r0.mcap"));
}

#[test]
fn malformed_answers_are_refused_with_their_line() {
    let root = tmp("bad");
    let p = plan(&root.join("no-model"));
    let study = root.join("s");
    write_study(&p, &study).unwrap();
    let rows = read_schedule(&study.join("schedule.csv"), &p).unwrap();
    let good = std::fs::read_to_string(fixtures().join("questionnaire.csv")).unwrap();
    let cases: Vec<(String, &str)> = vec![
        (good.replacen("v01,baseline,3,", "v01,baseline,8,", 1), "q1 = \"8\""),
        (good.replacen("v01,baseline,3,", "v01,baseline,3.5,", 1), "whole number"),
        (good.replacen("v01,baseline,3,", "v01,baseline,abc,", 1), "whole number"),
        (good.replacen("volunteer,condition,", "volunteer,name,condition,", 1), "unknown column \"name\""),
        (good.clone() + good.lines().nth(1).unwrap() + "\n", "twice"),
        (good.replacen("v01,predictor,", "v09,predictor,", 1), "not in schedule.csv"),
        (good.replacen("v01,buttons,", "v01,exp4,", 1), "not scheduled for condition"),
        (good.replacen(",predictor,2,-1", ",both,2,-1", 1), "not a condition v01 did before"),
        (good.replacen(",baseline,2,1,2,2,3,2", ",,2,1,2,2,3,2", 1), "without pref_vs"),
        (good.replacen(",4,6,5,6,4,6,5,4,5,4,baseline", ",4,6,5,6,4,6,5,4,5,baseline", 1), "cells"),
    ];
    for (text, want) in cases {
        std::fs::write(study.join("questionnaire.csv"), &text).unwrap();
        let e = read_questionnaires(&study, &rows).unwrap_err().to_string();
        assert!(e.contains(want) && e.contains("questionnaire.csv:"), "want {want:?} in {e}");
    }
    // The schedule too: a name, a condition the plan lacks, a path out of the folder.
    let s = std::fs::read_to_string(study.join("schedule.csv")).unwrap();
    for (text, want) in [
        (s.replacen("v01,1,", "Ana Lopez,1,", 1), "anonymous ID"),
        (s.replacen(",baseline,exp6,0,v01", ",exp9,exp6,0,v01", 1), "not in plan"),
        (s.replacen("v01_01_baseline_r0.mcap", "../../etc/passwd", 1), "inside the recordings folder"),
        (s.replacen("v01,2,", "v01,1,", 1), "order 1 twice"),
        (s.replacen("recording\n", "recording,outcome\n", 1).replace(".mcap\n", ".mcap,crashed\n"), "goal, collision or timeout"),
    ] {
        std::fs::write(study.join("schedule.csv"), &text).unwrap();
        let e = read_schedule(&study.join("schedule.csv"), &p).unwrap_err().to_string();
        assert!(e.contains(want), "want {want:?} in {e}");
    }
    // A recording that is not one is a reason, not a panic.
    std::fs::write(root.join("junk.mcap"), b"not an mcap at all").unwrap();
    assert!(measure_recording(&root.join("junk.mcap")).is_err());
}
