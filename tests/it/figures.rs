//! Every raw-results file under `docs/figures/` and `docs/ab_*/` says what made it: it
//! carries its own `command`, `date` and `machine`, or `docs/figures/index.json` lists it
//! with them. And every figure file a page of the docs names exists.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use serde_json::Value;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn files_under(dir: &Path, ext: &str, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            files_under(&p, ext, out);
        } else if p.extension().is_some_and(|x| x == ext) {
            out.push(p);
        }
    }
}

fn rel(p: &Path) -> String {
    p.strip_prefix(root()).unwrap().to_string_lossy().into_owned()
}

#[test]
fn every_figure_file_names_the_command_the_machine_and_the_date_that_made_it() {
    let index: Value = serde_json::from_str(&std::fs::read_to_string(root().join("docs/figures/index.json")).unwrap()).unwrap();
    let mut listed = BTreeSet::new();
    for f in index["figures"].as_array().unwrap() {
        for k in ["name", "command", "date", "quoted_in"] {
            assert!(f[k].as_str().is_some_and(|s| !s.is_empty()), "index entry without {k}: {f}");
        }
        for file in f["files"].as_array().unwrap() {
            let file = file.as_str().unwrap();
            assert!(root().join(file).is_file(), "index.json lists {file}, which is not there");
            listed.insert(file.to_owned());
        }
    }
    let mut files = Vec::new();
    files_under(&root().join("docs/figures"), "json", &mut files);
    for d in std::fs::read_dir(root().join("docs")).unwrap() {
        let d = d.unwrap().path();
        if d.is_dir() && d.file_name().is_some_and(|n| n.to_string_lossy().starts_with("ab_")) {
            files_under(&d, "json", &mut files);
        }
    }
    let mut unexplained = Vec::new();
    for p in &files {
        let name = rel(p);
        if name == "docs/figures/index.json" || listed.contains(&name) {
            continue;
        }
        let v: Value = serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap_or(Value::Null);
        let describes_itself = ["command", "date", "machine"].iter().all(|k| !v[k].is_null());
        if !describes_itself {
            unexplained.push(name);
        }
    }
    assert!(files.len() > 40, "{} figure files found", files.len());
    assert_eq!(unexplained, Vec::<String>::new(), "figure files with no command, date and machine, and not in index.json");
}

#[test]
fn every_figure_file_the_docs_name_exists() {
    let mut pages = vec![root().join("README.md"), root().join("ARCHITECTURE.md")];
    files_under(&root().join("docs"), "md", &mut pages);
    let mut missing = Vec::new();
    for page in &pages {
        let text = std::fs::read_to_string(page).unwrap();
        for (i, _) in text.match_indices("docs/figures/") {
            let tail = &text[i..];
            let end = tail.find(|c: char| c.is_whitespace() || "`)]'\",;".contains(c)).unwrap_or(tail.len());
            let path = tail[..end].trim_end_matches(['.', ':']);
            let is_file = Path::new(path)
                .extension()
                .is_some_and(|e| ["json", "png", "md", "sh", "log", "csv"].contains(&&*e.to_string_lossy()));
            if is_file && !path.contains('{') && !path.contains('*') && !root().join(path).exists() {
                missing.push(format!("{}: {path}", rel(page)));
            }
        }
    }
    assert_eq!(missing, Vec::<String>::new(), "figure files the docs name that are not in the repository");
}

pub(crate) fn json(rel: &str) -> Value {
    serde_json::from_str(&std::fs::read_to_string(root().join(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"))).unwrap()
}

/// A skill (a fraction) as the README writes it: `+17.2 %`.
pub(crate) fn pct(v: &Value) -> String {
    format!("{:+.1} %", 100.0 * v.as_f64().unwrap())
}

/// `[+11.3, +22.2]`.
pub(crate) fn interval(ci: &Value) -> String {
    format!("[{:+.1}, {:+.1}]", 100.0 * ci[0].as_f64().unwrap(), 100.0 * ci[1].as_f64().unwrap())
}

/// The README's results paragraph, recomputed from the committed raw results: a rerun that
/// moves a figure fails here until the README says the new one.
#[test]
fn the_readme_s_results_are_the_committed_figures() {
    let readme = page("README.md");
    let says = |text: &str| assert!(readme.contains(text), "the README does not say {text:?}, which its figure file holds");
    let outcomes = |file: &str| {
        let runs = json(file)["runs"].as_array().unwrap().clone();
        let count = |o: &str| runs.iter().filter(|r| r["outcome"] == o).count();
        (count("goal"), count("collision"), runs)
    };
    // pia's partnership controller on its seven cohorts; the paper's controller on two.
    // Each scenario's mean speed change per 0.1 s, the lowest and the highest over the files.
    let speed_range = |files: &[String]| {
        let mut means = Vec::new();
        for file in files {
            let (_, _, runs) = outcomes(file);
            for scn in 1..=6 {
                let of: Vec<f64> = runs
                    .iter()
                    .filter(|r| r["scenario"] == format!("exp{scn}"))
                    .map(|r| r["partnership"]["speed_change_mps"].as_f64().unwrap())
                    .collect();
                means.push(of.iter().sum::<f64>() / of.len() as f64);
            }
        }
        let (lo, hi) = means.iter().fold((f64::INFINITY, 0.0f64), |(l, h), s| (l.min(*s), h.max(*s)));
        format!("{lo:.3}–{hi:.3}")
    };
    let pia: Vec<String> = [7, 11, 13, 17, 21, 23, 29].map(|s| format!("docs/figures/partnership-pia-seed{s}.json")).into();
    let (mut goals, mut collisions, mut total) = (0, 0, 0);
    for file in &pia {
        let (g, c, runs) = outcomes(file);
        (goals, collisions, total) = (goals + g, collisions + c, total + runs.len());
    }
    assert_eq!(collisions, 0);
    says(&format!("reaches the goal in {goals} of {total} runs with no collision"));
    says(&format!("changes by {} m/s per 0.1 s", speed_range(&pia)));
    let paper: Vec<String> = [7, 11].map(|s| format!("docs/figures/partnership-paper-seed{s}.json")).into();
    let (g7, c7, _) = outcomes(&paper[0]);
    let (g11, c11, _) = outcomes(&paper[1]);
    says(&format!("against {g7} and {g11} of 120 with {} collisions", c7 + c11));
    says(&format!("(the paper's {})", speed_range(&paper)));
    // The predictor: cross-validated (step 9 is 1 s), then the fresh cohort scored once.
    let cv = json("docs/figures/predictor-select/cv.json");
    let row = |base: &str| {
        cv["rows"].as_array().unwrap().iter().find(|r| r["model"] == "cnn_lstm" && r["base"] == base).unwrap()["skill"][9].clone()
    };
    let (lin, per) = (row("linear"), row("persistence"));
    says(&format!("{} {} against the tuned ridge", pct(&lin["value"]), interval(&lin["ci95"])));
    says(&format!("{} {} against persistence", pct(&per["value"]), interval(&per["ci95"])));
    let fresh = json("docs/figures/predictor-select/fresh6b_evaluation.json");
    let f = |base: &str| pct(&fresh["skill"]["cnn_lstm"][base][9]["value"]);
    says(&format!("{} and {}", f("linear"), f("persistence")));
    // The ablations on the same folds: the network without the map, the MLP baseline.
    let skill_of = |file: &str, model: &str| {
        let cv = json(file);
        let row = cv["rows"].as_array().unwrap().iter().find(|r| r["model"] == model && r["base"] == "linear").unwrap().clone();
        pct(&row["skill"][9]["value"])
    };
    says(&format!(
        "the network does as well ({} against the ridge)",
        skill_of("docs/figures/predictor-nomap/cv.json", "cnn_lstm")
    ));
    says(&format!("the same scalars is {}", skill_of("docs/figures/predictor-mlp/cv.json", "mlp")));
    // Trained on all six scenarios, against the ridge on each one's held-out volunteers.
    let six: Vec<f64> = (1..=6)
        .map(|s| {
            json(&format!("docs/figures/predictor-six/evaluation_exp{s}.json"))["skill"]["cnn_lstm"]["linear"][9]["value"]
                .as_f64()
                .unwrap()
        })
        .collect();
    assert!(six.iter().all(|s| *s > 0.0), "{six:?}");
    let (lo, hi) = six.iter().fold((f64::INFINITY, 0.0f64), |(l, h), s| (l.min(*s), h.max(*s)));
    says(&format!("by {:.0}–{:.0} %", 100.0 * lo, 100.0 * hi));
}

/// The ablation table of `docs/predictor-ablation.md` and `rows.json` are what `rows.py`
/// makes from the committed campaigns' `cv.json` now: a campaign rerun, or a row typed by
/// hand, fails here until the table and the file are made again.
#[test]
fn the_ablation_table_is_the_committed_campaigns() {
    let script = root().join("docs/figures/predictor-rows/rows.py");
    let run = |args: &[&str]| {
        let o = std::process::Command::new("python3").arg(&script).args(args).output().expect("python3 runs rows.py");
        assert!(o.status.success(), "rows.py {args:?}: {}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8(o.stdout).unwrap()
    };
    let table = run(&["--markdown"]);
    assert!(table.lines().count() >= 6, "{table}");
    let page = std::fs::read_to_string(root().join("docs/predictor-ablation.md")).unwrap();
    assert!(page.contains(table.trim_end()), "docs/predictor-ablation.md's table is not rows.py's:\n{table}");
    let made: Value = serde_json::from_str(&run(&[])).unwrap();
    assert_eq!(made, json("docs/figures/predictor-rows/rows.json"), "rows.json is not what rows.py makes");
}

/// `1234567` as the docs write it: `1,234,567`.
fn thousands(n: u64) -> String {
    let digits = n.to_string();
    let mut out = String::new();
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i).is_multiple_of(3) {
            out.push(',');
        }
        out.push(c);
    }
    out
}

/// A page's text with its whitespace folded (a figure may be wrapped across lines).
pub(crate) fn page(rel: &str) -> String {
    std::fs::read_to_string(root().join(rel)).unwrap().split_whitespace().collect::<Vec<_>>().join(" ")
}

/// `docs/ci.md`'s table of clean-clone runs is `docs/figures/ci/runs.json`: each measured
/// run's row names its commit, its wall time in seconds and minutes, the size of `target/`
/// after it, and, where the row counts them, its test binaries.
#[test]
fn the_ci_page_s_runs_are_runs_json() {
    let text = std::fs::read_to_string(root().join("docs/ci.md")).unwrap();
    let runs = json("docs/figures/ci/runs.json")["runs"].as_array().unwrap().clone();
    let mut checked = 0;
    for r in runs.iter().filter(|r| r["target"].is_string()) {
        let commit = r["commit"].as_str().unwrap();
        let row = text
            .lines()
            .find(|l| l.starts_with('|') && l.contains(&format!("`{commit}`")))
            .unwrap_or_else(|| panic!("docs/ci.md has no row for run {commit}"));
        let seconds = r["seconds"].as_u64().unwrap();
        let says = |s: String| assert!(row.contains(&s), "docs/ci.md's row for {commit} does not say {s:?}: {row}");
        says(format!("{} s ({:.1} min)", thousands(seconds), seconds as f64 / 60.0));
        says(format!("{} GB", r["target"].as_str().unwrap().trim_end_matches('G')));
        if let Some(n) = r["test_binaries"].as_u64()
            && row.contains("test binaries")
        {
            says(format!("{n} test binaries"));
        }
        checked += 1;
    }
    assert!(checked >= 10, "{checked} runs checked");
}

/// `docs/hardening.md`'s soak tables are the soak files it names: wall time and episodes,
/// faults, ticks and commands, the largest commanded speeds and the service's resident
/// memory (MiB, as `soak.py` fits its growth), recomputed from each file.
#[test]
fn the_soak_tables_are_the_soak_files() {
    let text = page("docs/hardening.md");
    let mut files: Vec<String> = text
        .split(|c: char| c.is_whitespace() || c == '`' || c == '(' || c == ')' || c == ';' || c == ',')
        .filter(|w| w.starts_with("docs/figures/soak/soak-") && w.ends_with(".json"))
        .map(str::to_owned)
        .collect();
    files.sort();
    files.dedup();
    assert!(files.len() >= 2, "{files:?}");
    for file in &files {
        let d = json(file);
        let says = |s: String| assert!(text.contains(&s), "docs/hardening.md does not say {s:?}, which {file} holds");
        let wall = d["wall_s"].as_f64().unwrap();
        says(format!("{} s ({:.1} min), {} episodes", thousands(wall.round() as u64), wall / 60.0, d["episodes"]));
        says(format!("**{}**", d["faults"]));
        let (ticks, recorded) = (d["ticks"].as_u64().unwrap(), d["recorded_ticks"].as_u64().unwrap());
        assert_eq!(ticks, recorded, "{file}: a tick lost from the recordings");
        says(format!("{},", thousands(ticks)));
        says(format!("{} commands taken", thousands(d["commands"].as_u64().unwrap())));
        says(format!("forward at most {:.2} m/s", d["max_forward_mps"].as_f64().unwrap()));
        says(format!("backward {:.2}", d["max_backward_mps"].as_f64().unwrap()));
        says(format!("turning {:.2} rad/s", d["max_turn_radps"].as_f64().unwrap()));
        let rss: Vec<f64> =
            d["rss_kb"]["serve"].as_array().unwrap().iter().filter_map(|p| p[1].as_f64()).filter(|kb| *kb > 0.0).collect();
        let (lo, hi) = rss.iter().fold((f64::INFINITY, 0.0f64), |(l, h), kb| (l.min(*kb / 1024.0), h.max(*kb / 1024.0)));
        let growth = d["rss_growth_mb_per_h"]["serve"].as_f64().unwrap();
        let signed = format!("{growth:+.1}").replace('-', "−");
        says(format!("the service {lo:.1}–{hi:.1} MiB, fitted growth {signed} MiB/h"));
    }
}

/// The inputs table of `docs/predictor-ablation.md` is what `inputs.py --table` makes
/// from the committed `inputs.json`: a rerun of the measurement, or a cell typed by hand,
/// fails here until the page says the new figures.
#[test]
fn the_inputs_table_is_the_committed_measurement() {
    let script = root().join("docs/figures/predictor-inputs/inputs.py");
    let data = root().join("docs/figures/predictor-inputs/inputs.json");
    let o =
        std::process::Command::new("python3").arg(&script).arg("--table").arg(&data).output().expect("python3 runs inputs.py");
    assert!(o.status.success(), "inputs.py --table: {}", String::from_utf8_lossy(&o.stderr));
    let table = String::from_utf8(o.stdout).unwrap();
    assert_eq!(table.lines().count(), 7, "{table}");
    let page = std::fs::read_to_string(root().join("docs/predictor-ablation.md")).unwrap();
    assert!(page.contains(table.trim_end()), "docs/predictor-ablation.md's inputs table is not inputs.py's:\n{table}");
}

/// `docs/performance.md`'s force-model and simulated-lab tables are
/// `docs/figures/criterion/criterion.json`: each criterion figure, the real-time factor,
/// the recording throughputs and the timed `pia simulate`, as the page rounds them.
#[test]
fn the_performance_tables_are_the_criterion_file() {
    let text = page("docs/performance.md");
    let d = json("docs/figures/criterion/criterion.json");
    let b = &d["benches"];
    let says = |s: String| assert!(text.contains(&s), "docs/performance.md does not say {s:?}, which criterion.json holds");
    let us = |k: &str| b[k]["typical_ns"].as_f64().unwrap() / 1e3;
    let step = us("controller_step_666_beams_planner_cached");
    says(format!("| {step:.1} µs ({:.2} % of the 100 ms cycle", step / 1e3));
    says(format!("| {:.1} µs |", us("controller_step_666_beams_planner_cached_paper_strict")));
    says(format!("| {:.1} µs |", us("perception_666_beams")));
    says(format!("| {:.0} µs |", us("controller_step_with_replan")));
    says(format!("| {:.2} µs |", us("controller_step_points_no_map")));
    let sim = &b["simulate/exp6_baseline_run_no_sink"];
    let messages = thousands(sim["messages"].as_u64().unwrap());
    says(format!("({:.1} simulated s, {messages} messages;", sim["simulated_s"].as_f64().unwrap()));
    says(format!(
        "| {:.1} ms → {:.0}× real time",
        us("simulate/exp6_baseline_run_no_sink") / 1e3,
        sim["real_time_factor"].as_f64().unwrap()
    ));
    let rec = &b["record/exp6_run_to_mcap_in_memory"];
    says(format!("| {:.0} MiB/s ({:.2} MB per", rec["mib_per_s"].as_f64().unwrap(), rec["bytes"].as_f64().unwrap() / 1e6));
    let file = &b["recording_600s_run_file"];
    says(format!("| {} MB/s write, {} MB/s read and decode", file["write_mb_per_s"], file["read_decode_mb_per_s"]));
    let cli = &b["pia_simulate_13x3"];
    says(format!("({} runs, MCAPs written) | {:.1} s wall", cli["runs"], cli["wall_s"].as_f64().unwrap()));
}

/// `docs/performance.md`'s serving-tick table (with and without the optional inputs) is
/// the range of `docs/figures/serving_tick.json`'s runs, per model and thread count.
#[test]
fn the_serving_tick_table_is_its_runs() {
    let text = page("docs/performance.md");
    let d = json("docs/figures/serving_tick.json");
    let mut means: std::collections::BTreeMap<String, Vec<f64>> = Default::default();
    for run in d["runs"].as_array().unwrap() {
        if let Some(printed) = run["printed_low_mid_high_us"].as_object() {
            for (bench, v) in printed {
                means.entry(bench.clone()).or_default().push(v[1].as_f64().unwrap());
            }
        }
        for r in run["results"].as_array().into_iter().flatten() {
            means.entry(r["bench"].as_str().unwrap().to_owned()).or_default().push(r["mean_us"].as_f64().unwrap());
        }
    }
    let range = |k: &str| {
        let xs = &means[k];
        assert_eq!(xs.len(), 4, "{k}: four runs");
        let (lo, hi) = xs.iter().fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)));
        assert!(hi < d["goal_us"].as_f64().unwrap(), "{k}: {hi} µs, over the goal");
        format!("{lo:.0}–{hi:.0} µs")
    };
    for (model, key) in
        [("the twelve scalars a frame", "plain"), ("with the partner's position and the plan (17 a frame)", "inputs")]
    {
        let row = format!("| {model} | {} | {} |", range(&format!("{key}_1t")), range(&format!("{key}_2t")));
        assert!(text.contains(&row), "docs/performance.md does not say {row:?}");
    }
}

/// `docs/fleet.md`'s table of `pia bench fleet` runs is `docs/figures/bench_fleet.json`, and
/// `docs/performance.md`'s tables of `pia bench live` at 1, 10 and 100 robots and at
/// 100–750 are `docs/figures/bench_live.json` and `bench_live_fleet.json`: each run's
/// row, as the page rounds it.
#[test]
fn the_bench_tables_are_their_files() {
    let fleet = std::fs::read_to_string(root().join("docs/fleet.md")).unwrap();
    let runs = json("docs/figures/bench_fleet.json").as_array().unwrap().clone();
    assert!(runs.len() >= 4, "{runs:?}");
    for r in &runs {
        let n = |k: &str| r[k].as_u64().unwrap();
        let preds: Vec<String> = r["predictions"].as_array().unwrap().iter().map(|p| thousands(p.as_u64().unwrap())).collect();
        let row = format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.2} / {:.2} ms | {:.0} ms |",
            r["services"],
            r["options"]["robots"],
            thousands(n("ticks")),
            preds.join(" / "),
            n("duplicates"),
            n("missed"),
            n("unanswered"),
            n("handed_over"),
            n("inputs_lost"),
            r["latency_p50_ms"].as_f64().unwrap(),
            r["latency_p99_ms"].as_f64().unwrap(),
            r["handover_s"].as_f64().unwrap() * 1e3,
        );
        assert!(fleet.contains(&row), "docs/fleet.md has no row {row:?}, which bench_fleet.json holds");
    }
    let perf = std::fs::read_to_string(root().join("docs/performance.md")).unwrap();
    for r in json("docs/figures/bench_live.json").as_array().unwrap() {
        let ms = |k: &str| r[k].as_f64().unwrap();
        let row = format!(
            "| {} | {} | {} | (not counted then) | {} | {:.2} ms | {:.2} ms | {:.2} ms | {:.2} / {:.2} ms |",
            r["options"]["robots"],
            thousands(r["ticks"].as_u64().unwrap()),
            r["missed"],
            r["service_counters"]["repaired"],
            ms("latency_p50_ms"),
            ms("latency_p99_ms"),
            ms("latency_max_ms"),
            ms("inference_p50_ms"),
            ms("inference_p99_ms"),
        );
        assert!(perf.contains(&row), "docs/performance.md has no row {row:?}, which bench_live.json holds");
    }
    // Many robots: three significant figures (two decimals under 10 ms, one above), the
    // inputs lost in bold where there were any.
    let sig = |v: f64| if v < 10.0 { format!("{v:.2}") } else { format!("{v:.1}") };
    for r in json("docs/figures/bench_live_fleet.json").as_array().unwrap() {
        let ms = |k: &str| sig(r[k].as_f64().unwrap());
        let lost = r["inputs_lost"].as_u64().unwrap();
        let lost = if lost == 0 { "0".to_owned() } else { format!("**{}**", thousands(lost)) };
        let row = format!(
            "| {} | {} | {} | {lost} of {} | {} | {} ms | {} ms | {} ms | {} / {} ms |",
            r["options"]["robots"],
            thousands(r["ticks"].as_u64().unwrap()),
            r["missed"],
            thousands(r["inputs_sent"].as_u64().unwrap()),
            thousands(r["service_counters"]["repaired"].as_u64().unwrap()),
            ms("latency_p50_ms"),
            ms("latency_p99_ms"),
            ms("latency_max_ms"),
            ms("inference_p50_ms"),
            ms("inference_p99_ms"),
        );
        assert!(perf.contains(&row), "docs/performance.md has no row {row:?}, which bench_live_fleet.json holds");
    }
}

/// A skill cell as `pia cv`'s `cv.md` writes it: `+17.2 % [+11.3, +22.2]`.
pub(crate) fn skill_cell(s: &Value) -> String {
    let (v, ci) = (s["value"].as_f64().unwrap(), &s["ci95"]);
    let lo_hi = (ci[0].as_f64().unwrap(), ci[1].as_f64().unwrap());
    format!("{:+.1} % [{:+.1}, {:+.1}]", 100.0 * v, 100.0 * lo_hi.0, 100.0 * lo_hi.1)
}

/// Whether a table cell is a skill with its interval.
fn is_skill_cell(c: &str) -> bool {
    let Some((v, ci)) = c.split_once(" % [") else { return false };
    let num = |s: &str| s.len() >= 4 && (s.starts_with('+') || s.starts_with('-')) && s[1..].parse::<f64>().is_ok();
    let Some((lo, hi)) = ci.strip_suffix(']').and_then(|x| x.split_once(", ")) else { return false };
    num(v) && num(lo) && num(hi)
}

/// Every cross-validation row a page of the docs quotes (predictor, base, then the skill
/// at 0.1, 0.5 and 1 s with intervals) is a row of a committed campaign's `cv.json`, and
/// every campaign's `cv.md` is its `cv.json`: a figure typed by hand, or left behind by a
/// rerun, fails here.
#[test]
fn every_cross_validation_row_the_docs_quote_is_a_committed_campaign_s() {
    let mut rendered = BTreeSet::new();
    let mut campaigns = 0;
    let mut files = Vec::new();
    files_under(&root().join("docs/figures"), "json", &mut files);
    for file in files {
        let cv: Value = serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
        let Some(rows) = cv["rows"].as_array().filter(|r| r.first().is_some_and(|r| r["skill"][0]["ci95"].is_array())) else {
            continue;
        };
        campaigns += 1;
        let md = std::fs::read_to_string(file.with_extension("md")).unwrap_or_default();
        for row in rows {
            let s = &row["skill"];
            let line = format!(
                "| {} | {} | {} | {} | {} |",
                row["model"].as_str().unwrap(),
                row["base"].as_str().unwrap(),
                skill_cell(&s[0]),
                skill_cell(&s[4]),
                skill_cell(&s[9])
            );
            assert!(md.is_empty() || md.contains(&line), "{}'s .md lacks its row {line}", rel(&file));
            rendered.insert(line);
        }
    }
    assert!(campaigns >= 6, "{campaigns} campaigns");
    let mut quoted = 0;
    let mut pages = vec![root().join("README.md")];
    files_under(&root().join("docs"), "md", &mut pages);
    for page in &pages {
        for line in std::fs::read_to_string(page).unwrap().lines() {
            let cells: Vec<&str> = line.split('|').map(str::trim).collect();
            if cells.len() < 7 || !cells[3..6].iter().all(|c| is_skill_cell(c)) {
                continue;
            }
            let row = format!("| {} |", cells[1..6].join(" | "));
            assert!(rendered.contains(&row), "{}: {row} is in no committed cv.json", rel(page));
            quoted += 1;
        }
    }
    assert!(quoted >= 30, "{quoted} rows quoted");
}

/// A skill with its interval as the prose tables write it: `+8.3 % [−4.2, +19.2]` (the
/// minus sign typeset), bold when `bold`.
fn typeset_skill(s: &Value, bold: bool) -> String {
    let f = |v: f64| format!("{:+.1}", 100.0 * v).replace('-', "−");
    let value = format!("{} %", f(s["value"].as_f64().unwrap()));
    let value = if bold { format!("**{value}**") } else { value };
    format!("{value} [{}, {}]", f(s["ci95"][0].as_f64().unwrap()), f(s["ci95"][1].as_f64().unwrap()))
}

/// The mean over volunteers of `predictor`'s MAE at 1 s in an `evaluation.json`.
fn mean_mae_1s(ev: &Value, predictor: &str) -> f64 {
    let vols = ev["per_volunteer"].as_array().unwrap();
    vols.iter().map(|v| v["mae_n"][predictor][9].as_f64().unwrap()).sum::<f64>() / vols.len() as f64
}

/// The fresh cohorts' tables and the six scenarios' table in `docs/predictor-ablation.md`
/// are their committed `evaluation.json` files: each row's MAE at 1 s (the mean over
/// volunteers), the CNN-LSTM's skill against it with its interval, and the volunteers it
/// serves better.
#[test]
fn the_fresh_cohorts_and_the_six_scenarios_tables_are_their_evaluation_files() {
    let text = page("docs/predictor-ablation.md");
    let says = |row: String| assert!(text.contains(&row), "docs/predictor-ablation.md lacks {row}");
    for file in [
        "docs/figures/predictor-fresh/evaluation.json",
        "docs/figures/predictor-fresh-2026-12-23/evaluation.json",
        "docs/figures/predictor-select/fresh6b_evaluation.json",
    ] {
        let ev = json(file);
        says(format!("| CNN-LSTM | {:.2} N | — | — |", mean_mae_1s(&ev, "cnn_lstm")));
        for (name, base, bold) in [("ridge", "linear", true), ("persistence", "persistence", true), ("drift", "drift", false)] {
            let s = &ev["skill"]["cnn_lstm"][base][9];
            says(format!(
                "| {name} | {:.2} N | {} | {} / {} |",
                mean_mae_1s(&ev, base),
                typeset_skill(s, bold),
                s["better"],
                s["volunteers"]
            ));
        }
    }
    for e in 1..=6 {
        let ev = json(&format!("docs/figures/predictor-six/evaluation_exp{e}.json"));
        let (ridge, pers) = (&ev["skill"]["cnn_lstm"]["linear"][9], &ev["skill"]["cnn_lstm"]["persistence"][9]);
        says(format!(
            "| exp{e} ({}) | {:.2} N | {:.2} N | {:.2} N | {} | {} | {} / {} |",
            thousands(ev["windows"].as_u64().unwrap()),
            mean_mae_1s(&ev, "cnn_lstm"),
            mean_mae_1s(&ev, "linear"),
            mean_mae_1s(&ev, "persistence"),
            typeset_skill(ridge, true),
            typeset_skill(pers, false),
            ridge["better"],
            ridge["volunteers"]
        ));
    }
}

/// `docs/partnership.md`'s tables and `docs/simulated-human.md`'s are what
/// `partnership_table.py` renders from the committed per-run files now: every row it
/// renders from each file is on the page, so a rerun or a figure typed by hand fails here.
#[test]
fn the_partnership_tables_are_the_committed_runs() {
    let script = root().join("docs/figures/partnership_table.py");
    let render = |args: &[&str]| {
        let o =
            std::process::Command::new("python3").arg(&script).args(args).output().expect("python3 runs partnership_table.py");
        assert!(o.status.success(), "partnership_table.py {args:?}: {}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8(o.stdout).unwrap()
    };
    let page = std::fs::read_to_string(root().join("docs/partnership.md")).unwrap();
    let mut files = Vec::new();
    files_under(&root().join("docs/figures"), "json", &mut files);
    let files: Vec<String> =
        files.iter().map(|f| rel(f)).filter(|f| f.contains("/partnership-") && f.contains("-seed")).collect();
    assert!(files.len() >= 9, "{files:?}");
    let mut rows = 0;
    for file in &files {
        for line in render(&[&root().join(file).to_string_lossy()]).lines().filter(|l| l.starts_with("| exp")) {
            assert!(page.contains(line), "docs/partnership.md lacks {file}'s row {line}");
            rows += 1;
        }
    }
    assert!(rows >= 9 * 6, "{rows} rows");
    let human = std::fs::read_to_string(root().join("docs/simulated-human.md")).unwrap();
    let seed7 = root().join("docs/figures/partnership-pia-seed7.json");
    let table = render(&["--human", &seed7.to_string_lossy()]);
    let lines: Vec<&str> = table.lines().filter(|l| l.starts_with("| ") && !l.starts_with("|---")).collect();
    assert!(lines.len() >= 6, "{table}");
    for line in lines {
        assert!(human.contains(line), "docs/simulated-human.md lacks the row {line}");
    }
}
