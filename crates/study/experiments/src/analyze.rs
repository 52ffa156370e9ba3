//! `pia ab analyze`: a study's recordings and answers analysed together.
//!
//! Each scheduled run's recording (a file or a rosbag2 folder, every form
//! [`pia_recordings::RunReader`] reads) gives the same objective measures as a
//! simulated run, measured from the log alone; the questionnaires give the Likert
//! items per condition, the preferences per pair and the end-of-round items. The
//! results are `results.csv` (one row per run, the answers of its volunteer and
//! condition beside it), `stats.json` (the objective measures and one entry per
//! item, each with the same statistics policy) and the report. What is missing — a
//! recording not there or unreadable, an answer not given — is listed (`missing.csv`
//! and the report), never dropped silently; run it again as the lab's runs come in.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use pia_forcemodel::Vec2;
use pia_msgs::{RunMessage, TickDiagnostics, Topics};
use pia_recordings::{ReadError, RunReader};
use pia_sim::{EpisodeResult, Outcome, RequestTally};
use serde::{Deserialize, Serialize};

use crate::plan::Plan;
use crate::runner::{PlanResults, RunRecord, StatsFile, compute_stats, csv_header, csv_text, results_rows};
use crate::stats::{ALPHA, MeasureStats, StatsError, analyse_measure, one_way_anova, wilcoxon_signed_rank};
use crate::study::{
    FINAL_ITEMS, LIKERT_ITEMS, LIKERT_NEUTRAL, PREFERENCE_ITEMS, Questionnaires, ScheduleRow, StudyError, read_questionnaires,
    read_schedule,
};

/// What a run's recording gave.
#[derive(Debug, Clone)]
pub struct RecordingMeasures {
    /// The measures, as a simulated run's.
    pub result: EpisodeResult,
    /// The seed in its `pia_run` metadata, if any (0 otherwise).
    pub seed: u64,
    /// Something worth knowing (cut short, messages that did not decode).
    pub notes: Vec<String>,
}

/// The objective measures of one recording, from the log alone: the outcome (its
/// `pia_outcome` record or last `/pia/run_info`), the duration (the outcome's, else
/// first to last message), the robot's path length (`/pia/robot_pose`, else the
/// odometry's pose), the human force's mean, maximum and mean over the last 25 % of
/// the run (`/wrist_right_ft`, each message's |(f_x, f_y)|), the roles and safety
/// fallbacks (`/pia/diagnostics` per control tick, a tick being a `/cmd_vel`), the
/// presses (`/pia/buttons`) and the robot's questions (`/pia/request`).
///
/// # Errors
/// A recording that cannot be opened, has no wrist force, or no outcome.
pub fn measure_recording(path: &Path) -> Result<RecordingMeasures, String> {
    measure_recording_as(path, None)
}

/// [`measure_recording`] with the lab's own record of the outcome (`goal`,
/// `collision`, `timeout`: `schedule.csv`'s optional `outcome` column), which wins
/// over the recording's (noted when they disagree) and stands in for a recording
/// that has none (a bag from the robot's own recorder).
///
/// # Errors
/// As [`measure_recording`]; an outcome that is not one of the three.
///
/// Why it is long: one pass over a recording's messages measuring every objective
/// measure of a run (outcome, duration, path, forces, roles, presses) as `pia ab`
/// measures its own runs.
pub fn measure_recording_as(path: &Path, lab_outcome: Option<&str>) -> Result<RecordingMeasures, String> {
    let reader = RunReader::open(path).map_err(|e| e.to_string())?;
    let mut notes = Vec::new();
    let meta = reader.metadata_records();
    let mut outcome = meta.get(pia_recordings::OUTCOME_METADATA).and_then(pia_recordings::RunOutcome::from_map);
    let seed = meta.get("pia_run").and_then(|m| m.get("seed")).and_then(|s| s.parse().ok()).unwrap_or(0);
    let (mut first, mut last) = (u64::MAX, 0u64);
    let mut forces = Vec::new();
    let (mut pose_path, mut odom_path) = (Vec::new(), Vec::new());
    let (mut ticks, mut presses, mut requests, mut bad) = (0u64, 0u32, 0u32, 0usize);
    let mut roles: BTreeMap<String, u64> = BTreeMap::new();
    let (mut diag_ok, mut diag_fallback, mut diag_all) = (0u64, 0u64, 0u64);
    let mut info_outcome = None;
    for m in reader.messages(&Topics::default()) {
        let s = match m {
            Ok(s) => s,
            Err(ReadError::Truncated { .. }) => {
                notes.push("the recording is cut short: measured on what it holds".into());
                continue;
            }
            Err(_) => {
                bad += 1;
                continue;
            }
        };
        first = first.min(s.log_time_ns);
        last = last.max(s.log_time_ns);
        let t = s.log_time_ns as f64 * 1e-9;
        match &s.msg {
            RunMessage::WristFt(w) => forces.push(Vec2::new(w.wrench.force.x, w.wrench.force.y).norm()),
            RunMessage::RobotPose(p) => pose_path.push([t, p.pose.position.x, p.pose.position.y]),
            RunMessage::Odom(o) => odom_path.push([t, o.pose.pose.position.x, o.pose.pose.position.y]),
            RunMessage::CmdVel(_) => ticks += 1,
            RunMessage::Buttons(_) => presses += 1,
            RunMessage::Request(_) => requests += 1,
            RunMessage::Diagnostics(d) => match TickDiagnostics::from_json(&d.data) {
                Ok(v) => {
                    diag_all += 1;
                    if let Some(state) = &v.state {
                        *roles.entry(state.role.as_str().to_owned()).or_default() += 1;
                    }
                    if v.fallback.is_some() {
                        diag_fallback += 1;
                    } else {
                        diag_ok += 1;
                    }
                }
                Err(_) => bad += 1,
            },
            RunMessage::RunInfo(i) if !i.outcome.is_empty() => info_outcome = Some(i.outcome.clone()),
            _ => {}
        }
    }
    if bad > 0 {
        notes.push(format!("{bad} message(s) did not decode and were left out"));
    }
    if forces.is_empty() {
        return Err("no human force (/wrist_right_ft) in the recording".into());
    }
    let recorded = outcome.as_ref().map(|o| o.outcome.clone()).or(info_outcome);
    if let (Some(lab), Some(rec)) = (lab_outcome, recorded.as_deref())
        && lab != rec
    {
        notes.push(format!("the schedule says {lab}, the recording {rec}: the schedule's is used"));
    }
    let name = lab_outcome.map(str::to_owned).or(recorded);
    let outcome_kind = match name.as_deref() {
        Some("goal") => Outcome::Goal,
        Some("collision") => Outcome::Collision,
        Some("timeout") => Outcome::Timeout,
        Some(other) => return Err(format!("outcome {other:?} is not goal, collision or timeout")),
        None => {
            return Err(
                "no outcome recorded (pia_outcome metadata or /pia/run_info): give it in schedule.csv's outcome column".into()
            );
        }
    };
    let duration_s = match outcome.take() {
        Some(o) if o.duration_s.is_finite() && o.duration_s >= 0.0 => o.duration_s,
        _ => last.saturating_sub(first) as f64 * 1e-9,
    };
    let trajectory = if pose_path.is_empty() { odom_path } else { pose_path };
    let path_length_m = trajectory.windows(2).map(|w| (w[1][1] - w[0][1]).hypot(w[1][2] - w[0][2])).sum();
    let (mean, max, mean_last) = pia_sim::force_measures(&forces);
    let tick_count = ticks.max(diag_all).max(1) as f64;
    let role_fraction = roles.into_iter().map(|(r, c)| (r, c as f64 / tick_count)).collect();
    let fallbacks = diag_fallback + ticks.saturating_sub(diag_ok + diag_fallback);
    let result = EpisodeResult {
        outcome: outcome_kind,
        contact: None,
        duration_s,
        path_length_m,
        mean_force_n: mean,
        max_force_n: max,
        mean_force_last25_n: mean_last,
        role_fraction,
        button_presses: presses,
        human_contact_s: 0.0,
        bar_contact_s: 0.0,
        fallbacks,
        node: Default::default(),
        routes: Vec::new(),
        sign_seen_s: None,
        presses: Vec::new(),
        requests: RequestTally { made: requests, ..Default::default() },
        trajectory,
        force_series: forces,
        plausibility: Default::default(),
        partnership: None,
    };
    Ok(RecordingMeasures { result, seed, notes })
}

/// Something a study still lacks.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Missing {
    /// `recording`, `unreadable`, `answers`, `answer`, `final`.
    pub kind: String,
    /// The volunteer.
    pub volunteer: String,
    /// The condition (empty for the end-of-round items).
    pub condition: String,
    /// What exactly (a path, an item, the reason).
    pub what: String,
}

/// An item's answers against a fixed value (the scale's neutral 4, or 0 for a
/// preference).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AgainstValue {
    /// The item (`q1`, `final_trust`, `pref_safer`).
    pub item: String,
    /// Whose answers: a condition, `final`, or a pair `a_vs_b` (positive = b preferred).
    pub group: String,
    /// The value tested against.
    pub value: f64,
    /// Answers.
    pub n: usize,
    /// Their mean; null without answers.
    pub mean: Option<f64>,
    /// Their standard deviation (n − 1); null below 2 answers.
    pub sd: Option<f64>,
    /// One-sample t-test (two-sided): t, its df and p; null when it cannot be computed.
    pub t_test: Option<TTest>,
    /// The paper's H3 method: a one-way ANOVA of the answers against a hypothetical
    /// group at the value with the same variance (the answers shifted to it).
    pub paper_anova: Option<crate::stats::AnovaResult>,
    /// Wilcoxon signed-rank of the answers − value (zeros dropped).
    pub wilcoxon: Option<crate::stats::WilcoxonResult>,
    /// Why a test is null.
    pub notes: Vec<String>,
}

/// A one-sample t-test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TTest {
    /// t = (mean − value) / (sd / √n).
    pub t: f64,
    /// n − 1.
    pub df: f64,
    /// Two-sided p.
    pub p: f64,
}

/// `values` against `value`: the one-sample t-test, the paper's ANOVA and Wilcoxon.
pub fn against_value(item: &str, group: &str, values: &[f64], value: f64) -> AgainstValue {
    let d = crate::stats::describe(values);
    let mut notes = Vec::new();
    let mean = d.mean.unwrap_or(value);
    let shifted: Vec<f64> = values.iter().map(|v| v - mean + value).collect();
    let paper_anova = match one_way_anova(&[("answers", values), ("neutral", &shifted)]) {
        Ok(a) => Some(a),
        Err(e) => {
            notes.push(format!("paper's anova not computed: {e}"));
            None
        }
    };
    let t_test = if let Some(sd) = d.sd.filter(|sd| *sd > 0.0 && sd.is_finite()) {
        let t = (mean - value) / (sd / (values.len() as f64).sqrt());
        let df = (values.len() - 1) as f64;
        crate::stats::f_sf(t * t, 1.0, df).ok().map(|p| TTest { t, df, p })
    } else {
        notes.push("t-test not computed: fewer than 2 answers or no spread".into());
        None
    };
    let diffs: Vec<f64> = values.iter().map(|v| v - value).collect();
    let wilcoxon = match wilcoxon_signed_rank(&diffs) {
        Ok(w) => Some(w),
        Err(e) => {
            notes.push(format!("wilcoxon not computed: {e}"));
            None
        }
    };
    AgainstValue {
        item: item.to_owned(),
        group: group.to_owned(),
        value,
        n: values.len(),
        mean: d.mean,
        sd: d.sd,
        t_test,
        paper_anova,
        wilcoxon,
        notes,
    }
}

/// What `pia ab analyze` found.
#[derive(Debug, Clone)]
pub struct Analysis {
    /// The recordings' results, as a plan's (objective measures; `stats` also holds
    /// the items).
    pub results: PlanResults,
    /// The items against the scale's neutral value, per condition, and the end-of-round items.
    pub neutral: Vec<AgainstValue>,
    /// The preferences against 0, per pair of conditions.
    pub preferences: Vec<AgainstValue>,
    /// The Likert items' entries (also in `stats.json`'s `measures`).
    pub items: Vec<MeasureStats>,
    /// What is still missing.
    pub missing: Vec<Missing>,
    /// Runs scheduled.
    pub scheduled: usize,
    /// The questionnaires as read.
    pub answers: Questionnaires,
}

/// `stats.json` of a study: the plan's file plus the items' tests and what is missing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StudyStats {
    /// The objective measures and, after them in `measures`, one entry per Likert item.
    #[serde(flatten)]
    pub stats: StatsFile,
    /// Items against the neutral value (per condition) and the end-of-round items.
    pub neutral: Vec<AgainstValue>,
    /// Preferences against 0, per pair.
    pub preferences: Vec<AgainstValue>,
    /// Runs scheduled, and runs measured.
    pub runs_scheduled: usize,
    /// Runs whose recording was measured.
    pub runs_measured: usize,
    /// What is still missing.
    pub missing: Vec<Missing>,
}

fn volunteer_indices(rows: &[ScheduleRow]) -> BTreeMap<String, usize> {
    let ids: BTreeSet<&str> = rows.iter().map(|r| r.volunteer.as_str()).collect();
    ids.into_iter().enumerate().map(|(i, v)| (v.to_owned(), i)).collect()
}

/// Reads the study folder (`plan.toml`, `schedule.csv`, `questionnaire.csv`,
/// `final.csv`), measures every scheduled recording under `recordings` and computes
/// the statistics. Nothing is written.
///
/// # Errors
/// A study file that is missing or malformed ([`StudyError`]), or statistics that
/// cannot be computed from well-formed input.
///
/// Why it is long: it joins a study's four files and its recordings in one pass (each
/// scheduled run measured, each answer matched to its run and condition) and checks
/// what is missing as it goes.
pub fn analyze_study(study: &Path, recordings: &Path) -> Result<Analysis, StudyError> {
    let plan = Plan::load(&study.join("plan.toml").display().to_string())?;
    let rows = read_schedule(&study.join("schedule.csv"), &plan)?;
    let answers = read_questionnaires(study, &rows)?;
    let index = volunteer_indices(&rows);
    let mut missing = Vec::new();
    let mut records = Vec::new();
    // Each condition's scenario name, loaded once (not per run).
    let mut scenario_names = BTreeMap::new();
    for c in &plan.conditions {
        scenario_names.insert(c.name.clone(), plan.resolve(&c.name)?.0.name);
    }
    for r in &rows {
        let path = recordings.join(&r.recording);
        let miss = |kind: &str, what: String| Missing {
            kind: kind.into(),
            volunteer: r.volunteer.clone(),
            condition: r.condition.clone(),
            what,
        };
        if !path.exists() {
            missing.push(miss("recording", path.display().to_string()));
            continue;
        }
        match measure_recording_as(&path, r.outcome.as_deref()) {
            Ok(m) => {
                for n in &m.notes {
                    tracing::warn!(recording = %path.display(), "{n}");
                }
                records.push(RunRecord {
                    scheduled: r.scheduled(index[&r.volunteer]),
                    scenario_name: scenario_names.get(&r.condition).cloned().unwrap_or_default(),
                    seed: m.seed,
                    file: r.recording.clone(),
                    result: m.result,
                    predictor: None,
                });
            }
            Err(why) => missing.push(miss("unreadable", format!("{}: {why}", path.display()))),
        }
    }
    records.sort_by_key(|r| (r.scheduled.volunteer_index, r.scheduled.order));
    let conditions = plan.condition_names();
    // Answers: every scheduled (volunteer, condition) and every item.
    let mut pairs: BTreeSet<(String, String)> = BTreeSet::new();
    for r in &rows {
        pairs.insert((r.volunteer.clone(), r.condition.clone()));
    }
    for (v, c) in &pairs {
        match answers.after_runs.get(&(v.clone(), c.clone())) {
            None => missing.push(Missing {
                kind: "answers".into(),
                volunteer: v.clone(),
                condition: c.clone(),
                what: "no row in questionnaire.csv".into(),
            }),
            Some(a) => {
                for (k, _) in LIKERT_ITEMS {
                    if !a.likert.contains_key(k) {
                        missing.push(Missing {
                            kind: "answer".into(),
                            volunteer: v.clone(),
                            condition: c.clone(),
                            what: k.into(),
                        });
                    }
                }
            }
        }
    }
    let volunteers: BTreeSet<&String> = pairs.iter().map(|(v, _)| v).collect();
    if !answers.final_items.is_empty() {
        for v in &volunteers {
            let have = answers.final_items.get(*v);
            for (k, _) in FINAL_ITEMS {
                if have.is_none_or(|h| !h.contains_key(k)) {
                    missing.push(Missing {
                        kind: "final".into(),
                        volunteer: (*v).clone(),
                        condition: String::new(),
                        what: k.into(),
                    });
                }
            }
        }
    }

    let mut stats = compute_stats(&plan, &records, "recordings").map_err(|e| StudyError::Format {
        path: recordings.display().to_string(),
        line: 0,
        reason: e.to_string(),
    })?;
    let stats_err = |e: StatsError| StudyError::Format {
        path: study.join("questionnaire.csv").display().to_string(),
        line: 0,
        reason: e.to_string(),
    };
    let mut items = Vec::new();
    let mut neutral = Vec::new();
    for (k, _) in LIKERT_ITEMS {
        let mut groups = Vec::new();
        let mut subjects = Vec::new();
        for c in &conditions {
            let (vals, subj): (Vec<f64>, Vec<String>) = answers
                .after_runs
                .iter()
                .filter(|((_, cond), _)| cond == c)
                .filter_map(|((v, _), a)| a.likert.get(k).map(|x| (*x, v.clone())))
                .unzip();
            if !vals.is_empty() {
                neutral.push(against_value(k, c, &vals, LIKERT_NEUTRAL));
            }
            groups.push((c.clone(), vals));
            subjects.push(subj);
        }
        if groups.iter().all(|(_, v)| v.is_empty()) {
            continue;
        }
        items.push(analyse_measure(k, &groups, Some(&subjects)).map_err(stats_err)?);
    }
    for (k, _) in FINAL_ITEMS {
        let vals: Vec<f64> = answers.final_items.values().filter_map(|m| m.get(k).copied()).collect();
        if !vals.is_empty() {
            neutral.push(against_value(k, "final", &vals, LIKERT_NEUTRAL));
        }
    }
    let mut preferences = Vec::new();
    for (i, a) in conditions.iter().enumerate() {
        for b in &conditions[i + 1..] {
            for (k, _) in PREFERENCE_ITEMS {
                // Positive: b preferred (the row's condition is B, its pref_vs A).
                let vals: Vec<f64> = answers
                    .after_runs
                    .iter()
                    .filter_map(|((_, cond), ans)| {
                        let v = *ans.preferences.get(k)?;
                        match (ans.pref_vs.as_deref(), cond.as_str()) {
                            (Some(x), y) if x == a && y == b => Some(v),
                            (Some(x), y) if x == b && y == a => Some(-v),
                            _ => None,
                        }
                    })
                    .collect();
                if !vals.is_empty() {
                    preferences.push(against_value(k, &format!("{a}_vs_{b}"), &vals, 0.0));
                }
            }
        }
    }
    stats.measures.extend(items.iter().cloned());
    stats.notes.push("q1 … q10: each value is a volunteer's answer after the condition (1–7); q3 and q4 are worded against the robot and reported as worded".into());
    missing.sort();
    let results = PlanResults { plan, records, stats, out_dir: PathBuf::new(), wall_s: 0.0 };
    Ok(Analysis { results, neutral, preferences, items, missing, scheduled: rows.len(), answers })
}

/// The significance stars of `p` (`*` < 0.05, `**` < 0.01, `***` < 0.001).
pub fn stars(p: f64) -> &'static str {
    if !p.is_finite() || p >= ALPHA {
        ""
    } else if p < 0.001 {
        "***"
    } else if p < 0.01 {
        "**"
    } else {
        "*"
    }
}

/// The files [`write_analysis`] wrote.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AnalysisFiles {
    /// `results.csv`.
    pub results: PathBuf,
    /// `stats.json`.
    pub stats: PathBuf,
    /// `missing.csv`.
    pub missing: PathBuf,
    /// The report (`report.md`, `report.html`, figures).
    pub report: crate::report::ReportFiles,
}

impl AnalysisFiles {
    /// What was found and written, for the terminal.
    pub fn summary(&self, a: &Analysis) -> String {
        format!(
            "{} of {} runs measured; {} missing ({})\nresults: {}, {}; report: {}",
            a.results.records.len(),
            a.scheduled,
            a.missing.len(),
            self.missing.display(),
            self.results.display(),
            self.stats.display(),
            self.report.markdown.display()
        )
    }
}

fn write_io(path: &Path) -> impl FnOnce(std::io::Error) -> StudyError + '_ {
    move |source| StudyError::Io { path: path.display().to_string(), source }
}

/// `results.csv` of a study: `pia ab`'s columns, then each Likert item's answer of the
/// run's volunteer after its condition (blank when not given).
pub fn study_results_csv(records: &[RunRecord], answers: &Questionnaires) -> String {
    let mut header = csv_header();
    header.extend(LIKERT_ITEMS.iter().map(|(k, _)| (*k).to_owned()));
    let mut rows = results_rows(records);
    for (row, r) in rows.iter_mut().zip(records) {
        let a = answers.after_runs.get(&(r.scheduled.volunteer.clone(), r.scheduled.condition.clone()));
        row.extend(LIKERT_ITEMS.iter().map(|(k, _)| a.and_then(|a| a.likert.get(*k)).map_or(String::new(), |v| v.to_string())));
    }
    csv_text(&header, &rows)
}

/// Writes `results.csv`, `stats.json`, `missing.csv` and the report into `out`.
///
/// # Errors
/// A file that cannot be written, a figure that cannot be drawn.
pub fn write_analysis(a: &Analysis, out: &Path) -> Result<AnalysisFiles, StudyError> {
    std::fs::create_dir_all(out).map_err(write_io(out))?;
    let results = out.join("results.csv");
    std::fs::write(&results, study_results_csv(&a.results.records, &a.answers)).map_err(write_io(&results))?;
    let stats = out.join("stats.json");
    let file = StudyStats {
        stats: a.results.stats.clone(),
        neutral: a.neutral.clone(),
        preferences: a.preferences.clone(),
        runs_scheduled: a.scheduled,
        runs_measured: a.results.records.len(),
        missing: a.missing.clone(),
    };
    let json = serde_json::to_string_pretty(&file).map_err(|e| StudyError::Format {
        path: stats.display().to_string(),
        line: 0,
        reason: e.to_string(),
    })?;
    std::fs::write(&stats, json + "\n").map_err(write_io(&stats))?;
    let missing = out.join("missing.csv");
    let mut m = String::from("kind,volunteer,condition,what\n");
    for x in &a.missing {
        m += &format!("{},{},{},\"{}\"\n", x.kind, x.volunteer, x.condition, x.what.replace('"', "\"\""));
    }
    std::fs::write(&missing, m).map_err(write_io(&missing))?;
    let mut results_for_report = a.results.clone();
    results_for_report.out_dir = out.to_path_buf();
    let report = crate::report::write_study_report(&results_for_report, a, out).map_err(|e| StudyError::Format {
        path: out.display().to_string(),
        line: 0,
        reason: e.to_string(),
    })?;
    Ok(AnalysisFiles { results, stats, missing, report })
}
