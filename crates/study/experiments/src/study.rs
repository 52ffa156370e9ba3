//! Studies with people: a plan's schedule for the lab (`schedule.csv`), the
//! questionnaire templates (`questionnaire.csv`, `final.csv`) and reading back what
//! the volunteers answered.
//!
//! The schedule is [`crate::schedule`]'s — the same counterbalancing and the same run
//! names as `pia ab` — so a simulated round can stand in for the lab's. Volunteers are
//! anonymous IDs (`v01`, …): the files hold the IDs, the conditions and the answers,
//! and a column the format does not name (a name, an age, a comment) is refused rather
//! than carried into the results.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

use crate::plan::{Plan, PlanError, ScheduledRun, schedule};
use crate::runner::csv_text;

/// The paper's 7-point Likert items (Appendix A; q9 and q10 from its second round),
/// asked after every run: 1 = definitely disagree, 7 = definitely agree.
pub const LIKERT_ITEMS: [(&str, &str); 10] = [
    ("q1", "The human–robot team worked fluently together."),
    ("q2", "The robot contributed positively to fluency of the interaction."),
    ("q3", "I had to bear the brunt to make the human–robot team better."),
    ("q4", "I was the most important team member on the team."),
    ("q5", "The robot contributed positively to the team performance."),
    ("q6", "The robot contributed equally to the team performance."),
    ("q7", "I trusted the robot to do the right thing at the right time."),
    ("q8", "The robot was trustworthy."),
    ("q9", "The robot proposed good solutions to complete the task."),
    ("q10", "I felt comfortable accompanying the robot."),
];

/// Items worded against the robot: agreeing is a worse rating of it. Reported as
/// worded (not reversed), and said so.
pub const AGAINST_ROBOT: [&str; 2] = ["q3", "q4"];

/// The A-vs-B choice items of Appendix A on a graduated scale (the paper's own
/// proposal, Sec. 7): −3 = A much more, 0 = a draw, 3 = B much more. A is the
/// condition of the pair the volunteer did first (`pref_vs`), B the row's.
pub const PREFERENCE_ITEMS: [(&str, &str); 6] = [
    ("pref_safer", "Which one do you consider safer?"),
    ("pref_easier", "Which one do you consider easier to execute?"),
    ("pref_agile", "Which one do you consider more agile?"),
    ("pref_fluid", "Which one do you consider more fluid?"),
    ("pref_natural", "Which one do you consider more natural?"),
    ("pref_two_humans", "Which one do you consider more like two humans?"),
];

/// The end-of-round items (the paper's Fig. 13), 1–7: how useful it is to indicate
/// one's intention explicitly.
pub const FINAL_ITEMS: [(&str, &str); 5] = [
    ("final_complex", "Indicating my intention explicitly is necessary to solve complex situations."),
    ("final_misunderstandings", "Indicating my intention explicitly is necessary to avoid misunderstandings."),
    ("final_communication", "Indicating my intention explicitly facilitates communication with the robot."),
    ("final_trust", "Indicating my intention explicitly lets me trust the robot more."),
    ("final_safety", "Indicating my intention explicitly makes me feel safer."),
];

/// The neutral value of the 1–7 scale.
pub const LIKERT_NEUTRAL: f64 = 4.0;

/// Why a study file could not be written or read.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// The plan is not valid.
    #[error(transparent)]
    Plan(#[from] PlanError),
    /// A file could not be read.
    #[error(transparent)]
    Read(#[from] pia_files::FileError),
    /// A file could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// Why.
        source: std::io::Error,
    },
    /// A file does not hold what it must (the line is 1-based, the header is line 1).
    #[error("{path}:{line}: {reason}")]
    Format {
        /// The file.
        path: String,
        /// The line.
        line: usize,
        /// What is wrong.
        reason: String,
    },
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> StudyError + '_ {
    move |source| StudyError::Io { path: path.display().to_string(), source }
}

fn format_err(path: &Path, line: usize, reason: impl Into<String>) -> StudyError {
    StudyError::Format { path: path.display().to_string(), line, reason: reason.into() }
}

/// One row of `schedule.csv`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ScheduleRow {
    /// The anonymous volunteer ID.
    pub volunteer: String,
    /// Position in the volunteer's session (1-based).
    pub order: usize,
    /// The plan's condition.
    pub condition: String,
    /// The condition's scenario.
    pub scenario: String,
    /// Repetition of the condition (0-based, as `pia ab`'s `_r<N>`).
    pub repetition: usize,
    /// Where the run's recording is saved, under the recordings folder: the name
    /// `pia ab` gives its simulated run of the same plan.
    pub recording: String,
    /// The lab's record of how the run ended (`goal`, `collision`, `timeout`), from
    /// the optional `outcome` column: it wins over the recording's own.
    pub outcome: Option<String>,
}

/// The columns of `schedule.csv`.
pub const SCHEDULE_COLUMNS: [&str; 6] = ["volunteer", "order", "condition", "scenario", "repetition", "recording"];

impl ScheduleRow {
    fn of(run: &ScheduledRun) -> Self {
        Self {
            volunteer: run.volunteer.clone(),
            order: run.order,
            condition: run.condition.clone(),
            scenario: run.scenario.clone(),
            repetition: run.repetition,
            recording: run.file_name(),
            outcome: None,
        }
    }

    /// The run in a plan's schedule this row is.
    pub fn scheduled(&self, volunteer_index: usize) -> ScheduledRun {
        ScheduledRun {
            volunteer: self.volunteer.clone(),
            volunteer_index,
            condition: self.condition.clone(),
            order: self.order,
            repetition: self.repetition,
            scenario: self.scenario.clone(),
        }
    }
}

/// The schedule of `plan` for a lab: one row per run, volunteer by volunteer, in
/// session order.
pub fn schedule_rows(plan: &Plan) -> Result<Vec<ScheduleRow>, StudyError> {
    Ok(schedule(plan)?.iter().map(ScheduleRow::of).collect())
}

/// For each volunteer, the conditions in the order they first do them.
fn session_orders(rows: &[ScheduleRow]) -> BTreeMap<String, Vec<String>> {
    let mut sorted: Vec<&ScheduleRow> = rows.iter().collect();
    sorted.sort_by_key(|r| (r.volunteer.clone(), r.order));
    let mut out: BTreeMap<String, Vec<String>> = BTreeMap::new();
    for r in sorted {
        let v = out.entry(r.volunteer.clone()).or_default();
        if !v.contains(&r.condition) {
            v.push(r.condition.clone());
        }
    }
    out
}

/// The files `write_study` made.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StudyFiles {
    /// `plan.toml`: the plan as scheduled (what `pia ab analyze` reads).
    pub plan: PathBuf,
    /// `schedule.csv`.
    pub schedule: PathBuf,
    /// `questionnaire.csv` (template).
    pub questionnaire: PathBuf,
    /// `final.csv` (template).
    pub final_items: PathBuf,
    /// `items.md`: every item's text, for the printed questionnaire.
    pub items: PathBuf,
}

impl StudyFiles {
    /// What was written, for the terminal.
    pub fn summary(&self, plan: &Plan) -> String {
        let runs = schedule(plan).map_or(0, |s| s.len());
        format!(
            "study {}: {runs} runs for {} volunteers in {}\nanswers go in {} and {} (items: {})",
            plan.name,
            plan.cohort.size,
            self.schedule.display(),
            self.questionnaire.display(),
            self.final_items.display(),
            self.items.display()
        )
    }
}

/// Writes a study folder for `plan`: `plan.toml`, `schedule.csv`, and the templates
/// `questionnaire.csv` (one row per volunteer and condition, in session order; the
/// preference items' `pref_vs` names the condition done before, blank on a
/// volunteer's first), `final.csv` (one row per volunteer) and `items.md`. Existing
/// questionnaires are never overwritten (they may hold answers): an error says so.
pub fn write_study(plan: &Plan, dir: &Path) -> Result<StudyFiles, StudyError> {
    let rows = schedule_rows(plan)?;
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let files = StudyFiles {
        plan: dir.join("plan.toml"),
        schedule: dir.join("schedule.csv"),
        questionnaire: dir.join("questionnaire.csv"),
        final_items: dir.join("final.csv"),
        items: dir.join("items.md"),
    };
    for answers in [&files.questionnaire, &files.final_items] {
        if answers.exists() {
            return Err(format_err(answers, 0, "exists and may hold answers: not overwritten (move it away to start afresh)"));
        }
    }
    std::fs::write(&files.plan, plan.to_toml_string()?).map_err(io(&files.plan))?;

    let schedule: Vec<Vec<String>> = rows
        .iter()
        .map(|r| {
            let (order, repetition) = (r.order.to_string(), r.repetition.to_string());
            vec![r.volunteer.clone(), order, r.condition.clone(), r.scenario.clone(), repetition, r.recording.clone()]
        })
        .collect();
    let s = csv_text(&SCHEDULE_COLUMNS, &schedule);
    std::fs::write(&files.schedule, s).map_err(io(&files.schedule))?;

    let mut q = Vec::new();
    for (volunteer, conditions) in session_orders(&rows) {
        for (i, c) in conditions.iter().enumerate() {
            let vs = if i == 0 { String::new() } else { conditions[i - 1].clone() };
            let mut row = vec![volunteer.clone(), c.clone()];
            row.extend(std::iter::repeat_n(String::new(), LIKERT_ITEMS.len()));
            row.push(vs);
            row.extend(std::iter::repeat_n(String::new(), PREFERENCE_ITEMS.len()));
            q.push(row);
        }
    }
    let q = csv_text(&questionnaire_header(), &q);
    std::fs::write(&files.questionnaire, q).map_err(io(&files.questionnaire))?;

    let finals: Vec<Vec<String>> = session_orders(&rows)
        .keys()
        .map(|v| std::iter::once(v.clone()).chain(std::iter::repeat_n(String::new(), FINAL_ITEMS.len())).collect())
        .collect();
    let f = csv_text(&final_header(), &finals);
    std::fs::write(&files.final_items, f).map_err(io(&files.final_items))?;
    std::fs::write(&files.items, items_markdown(plan)).map_err(io(&files.items))?;
    Ok(files)
}

/// The columns of `questionnaire.csv`.
pub fn questionnaire_header() -> Vec<&'static str> {
    let mut h = vec!["volunteer", "condition"];
    h.extend(LIKERT_ITEMS.iter().map(|(k, _)| *k));
    h.push("pref_vs");
    h.extend(PREFERENCE_ITEMS.iter().map(|(k, _)| *k));
    h
}

/// The columns of `final.csv`.
pub fn final_header() -> Vec<&'static str> {
    let mut h = vec!["volunteer"];
    h.extend(FINAL_ITEMS.iter().map(|(k, _)| *k));
    h
}

/// Every item's text, as the lab prints it.
pub fn items_markdown(plan: &Plan) -> String {
    let mut s = format!(
        "# Questionnaire of plan {}\n\nAfter every run: to what extent do you agree or disagree with the following statements? (1: definitely disagree, 7: definitely agree)\n\n",
        plan.name
    );
    for (k, t) in LIKERT_ITEMS {
        let against = if AGAINST_ROBOT.contains(&k) { " *(worded against the robot: reported as worded)*" } else { "" };
        s += &format!("- **{k}** {t}{against}\n");
    }
    s += "\nFrom a volunteer's second condition on, comparing it (B) with the condition done just before (A, `pref_vs`): −3 = A much more, 0 = the same, 3 = B much more.\n\n";
    for (k, t) in PREFERENCE_ITEMS {
        s += &format!("- **{k}** {t}\n");
    }
    s += "\nAt the end of the round (1: totally disagree, 7: totally agree):\n\n";
    for (k, t) in FINAL_ITEMS {
        s += &format!("- **{k}** {t}\n");
    }
    s
}

/// A volunteer ID: 1–32 letters, digits, `_` or `-` (anonymous by construction: no
/// spaces, so no "first last").
pub fn valid_volunteer_id(id: &str) -> bool {
    (1..=32).contains(&id.len()) && id.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
}

/// A CSV file's rows as column → value, with the 1-based line of each; the header
/// must hold exactly `required` plus any of `optional`, nothing else.
/// A CSV row as column → cell, with its 1-based line.
type Row = (usize, BTreeMap<String, String>);

fn read_table(path: &Path, required: &[&str], optional: &[&str]) -> Result<Vec<Row>, StudyError> {
    let text = pia_files::read_text(path, pia_files::Kind::Document)?;
    // RFC 4180 (quoted cells may hold commas, quotes and line breaks); cells trimmed; a
    // row of another width is named below with its line, not dropped.
    let bytes = text.trim_start_matches('\u{feff}').as_bytes();
    let mut reader = csv::ReaderBuilder::new().has_headers(false).flexible(true).trim(csv::Trim::All).from_reader(bytes);
    // A record's position is where its read began, blank lines before it included: its
    // own line is past them.
    let line_of = |p: &csv::Position| {
        let rest = bytes.get(p.byte() as usize..).unwrap_or_default();
        p.line() as usize + rest.iter().take_while(|c| matches!(c, b'\n' | b'\r')).filter(|c| **c == b'\n').count()
    };
    let mut records = Vec::new();
    for r in reader.records() {
        let r = r.map_err(|e| format_err(path, e.position().map_or(0, line_of), format!("not CSV: {e}")))?;
        let line = r.position().map_or(0, line_of);
        if r.iter().all(str::is_empty) {
            continue;
        }
        records.push((line, r.iter().map(str::to_owned).collect::<Vec<String>>()));
    }
    let mut records = records.into_iter();
    let Some((_, cols)) = records.next() else {
        return Err(format_err(path, 1, "empty: no header"));
    };
    let mut seen = BTreeSet::new();
    for c in &cols {
        if !required.contains(&c.as_str()) && !optional.contains(&c.as_str()) {
            return Err(format_err(
                path,
                1,
                format!("unknown column {c:?}: the file holds only {} (nothing personal is stored)", required.join(", ")),
            ));
        }
        if !seen.insert(c.as_str()) {
            return Err(format_err(path, 1, format!("column {c:?} twice")));
        }
    }
    if let Some(m) = required.iter().find(|r| !seen.contains(**r)) {
        return Err(format_err(path, 1, format!("no column {m:?}")));
    }
    let mut rows = Vec::new();
    for (line, cells) in records {
        if cells.len() != cols.len() {
            return Err(format_err(path, line, format!("{} cells, the header has {}", cells.len(), cols.len())));
        }
        rows.push((line, cols.iter().cloned().zip(cells).collect()));
    }
    Ok(rows)
}

/// Reads `schedule.csv` (with, optionally, an `outcome` column the lab fills in);
/// every condition must be the plan's, every ID anonymous, every (volunteer, order)
/// and recording once.
pub fn read_schedule(path: &Path, plan: &Plan) -> Result<Vec<ScheduleRow>, StudyError> {
    let mut out: Vec<ScheduleRow> = Vec::new();
    let mut keys = BTreeSet::new();
    let mut recordings = BTreeSet::new();
    for (line, row) in read_table(path, &SCHEDULE_COLUMNS, &["outcome"])? {
        let get = |k: &str| row.get(k).cloned().unwrap_or_default();
        let num = |k: &str| {
            get(k).parse::<usize>().map_err(|_| format_err(path, line, format!("{k} {:?} is not a whole number", get(k))))
        };
        let r = ScheduleRow {
            volunteer: get("volunteer"),
            order: num("order")?,
            condition: get("condition"),
            scenario: get("scenario"),
            repetition: num("repetition")?,
            recording: get("recording"),
            outcome: Some(get("outcome")).filter(|o| !o.is_empty()),
        };
        if let Some(o) = &r.outcome
            && !["goal", "collision", "timeout"].contains(&o.as_str())
        {
            return Err(format_err(path, line, format!("outcome {o:?}: goal, collision or timeout (or blank)")));
        }
        if !valid_volunteer_id(&r.volunteer) {
            return Err(format_err(
                path,
                line,
                format!("volunteer {:?}: an anonymous ID of letters, digits, _ or -", r.volunteer),
            ));
        }
        if plan.condition(&r.condition).is_none() {
            return Err(format_err(path, line, format!("condition {:?} is not in plan {}", r.condition, plan.name)));
        }
        if r.recording.is_empty() || Path::new(&r.recording).is_absolute() || r.recording.split(['/', '\\']).any(|p| p == "..") {
            return Err(format_err(
                path,
                line,
                format!("recording {:?}: a relative path inside the recordings folder", r.recording),
            ));
        }
        if !keys.insert((r.volunteer.clone(), r.order)) {
            return Err(format_err(path, line, format!("{} has order {} twice", r.volunteer, r.order)));
        }
        if !recordings.insert(r.recording.clone()) {
            return Err(format_err(path, line, format!("recording {:?} is scheduled twice", r.recording)));
        }
        out.push(r);
    }
    if out.is_empty() {
        return Err(format_err(path, 1, "no runs scheduled"));
    }
    Ok(out)
}

/// One volunteer's answers after one condition.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Answers {
    /// The Likert items by key (`q1` …); a blank cell is absent.
    pub likert: BTreeMap<String, f64>,
    /// The condition the preferences compare this one against (A), if any.
    pub pref_vs: Option<String>,
    /// The preference items by key; a blank cell is absent.
    pub preferences: BTreeMap<String, f64>,
}

/// What the volunteers answered.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Questionnaires {
    /// By (volunteer, condition).
    pub after_runs: BTreeMap<(String, String), Answers>,
    /// The end-of-round items by volunteer, then key.
    pub final_items: BTreeMap<String, BTreeMap<String, f64>>,
}

fn answer(path: &Path, line: usize, key: &str, cell: &str, range: (i32, i32)) -> Result<Option<f64>, StudyError> {
    if cell.is_empty() {
        return Ok(None);
    }
    match cell.parse::<i32>() {
        Ok(v) if (range.0..=range.1).contains(&v) => Ok(Some(f64::from(v))),
        _ => Err(format_err(path, line, format!("{key} = {cell:?}: a whole number from {} to {} (or blank)", range.0, range.1))),
    }
}

/// Reads `questionnaire.csv` and, when present, `final.csv` of a study folder. Every
/// (volunteer, condition) must be scheduled and listed once; Likert answers are whole
/// numbers 1–7, preferences −3–3, blank when not given; `pref_vs` must name a condition
/// the volunteer did before this one.
pub fn read_questionnaires(dir: &Path, rows: &[ScheduleRow]) -> Result<Questionnaires, StudyError> {
    let orders = session_orders(rows);
    let mut out = Questionnaires::default();
    let path = dir.join("questionnaire.csv");
    if path.exists() {
        let req = ["volunteer", "condition"];
        let optional: Vec<&str> = questionnaire_header().into_iter().skip(2).collect();
        for (line, row) in read_table(&path, &req, &optional)? {
            let volunteer = row["volunteer"].clone();
            let condition = row["condition"].clone();
            let Some(done) = orders.get(&volunteer) else {
                return Err(format_err(&path, line, format!("volunteer {volunteer:?} is not in schedule.csv")));
            };
            let Some(pos) = done.iter().position(|c| *c == condition) else {
                return Err(format_err(&path, line, format!("{volunteer} is not scheduled for condition {condition:?}")));
            };
            let mut a = Answers::default();
            for (k, _) in LIKERT_ITEMS {
                if let Some(v) = answer(&path, line, k, row.get(k).map_or("", String::as_str), (1, 7))? {
                    a.likert.insert(k.to_owned(), v);
                }
            }
            for (k, _) in PREFERENCE_ITEMS {
                if let Some(v) = answer(&path, line, k, row.get(k).map_or("", String::as_str), (-3, 3))? {
                    a.preferences.insert(k.to_owned(), v);
                }
            }
            let vs = row.get("pref_vs").cloned().unwrap_or_default();
            if !vs.is_empty() {
                if !done[..pos].contains(&vs) {
                    return Err(format_err(
                        &path,
                        line,
                        format!("pref_vs {vs:?}: not a condition {volunteer} did before {condition}"),
                    ));
                }
                a.pref_vs = Some(vs);
            } else if !a.preferences.is_empty() {
                return Err(format_err(&path, line, "preferences given without pref_vs (the condition they compare against)"));
            }
            if out.after_runs.insert((volunteer.clone(), condition.clone()), a).is_some() {
                return Err(format_err(&path, line, format!("{volunteer} answered for {condition} twice")));
            }
        }
    }
    let path = dir.join("final.csv");
    if path.exists() {
        let optional: Vec<&str> = FINAL_ITEMS.iter().map(|(k, _)| *k).collect();
        for (line, row) in read_table(&path, &["volunteer"], &optional)? {
            let volunteer = row["volunteer"].clone();
            if !orders.contains_key(&volunteer) {
                return Err(format_err(&path, line, format!("volunteer {volunteer:?} is not in schedule.csv")));
            }
            let mut items = BTreeMap::new();
            for (k, _) in FINAL_ITEMS {
                if let Some(v) = answer(&path, line, k, row.get(k).map_or("", String::as_str), (1, 7))? {
                    items.insert(k.to_owned(), v);
                }
            }
            if out.final_items.insert(volunteer.clone(), items).is_some() {
                return Err(format_err(&path, line, format!("{volunteer} listed twice")));
            }
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn csv_cells_and_ids() {
        // RFC 4180 both ways: a cell with a comma, a quote and a line break, a BOM, a
        // blank line; each row keeps the line it starts on.
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("t.csv");
        let header = vec!["volunteer".to_owned(), "note".to_owned()];
        let rows = vec![vec!["v01".to_owned(), "a, \"b\"\nc".to_owned()], vec!["v02".to_owned(), String::new()]];
        let text = csv_text(&header, &rows);
        assert_eq!(text, "volunteer,note\nv01,\"a, \"\"b\"\"\nc\"\nv02,\n");
        std::fs::write(&path, format!("\u{feff}{}\n  \n{}", text.replace("\nv02", "\n\nv02"), "v03 , x \n")).unwrap();
        let got = read_table(&path, &["volunteer", "note"], &[]).unwrap();
        let cells: Vec<(usize, Vec<&str>)> =
            got.iter().map(|(l, r)| (*l, vec![r["volunteer"].as_str(), r["note"].as_str()])).collect();
        assert_eq!(cells, vec![(2, vec!["v01", "a, \"b\"\nc"]), (5, vec!["v02", ""]), (8, vec!["v03", "x"])]);
        // A row of another width is named with its line, never dropped or padded.
        std::fs::write(&path, "volunteer,note\nv01,x\nv02\n").unwrap();
        let e = read_table(&path, &["volunteer", "note"], &[]).unwrap_err().to_string();
        assert!(e.contains(":3") && e.contains("1 cells, the header has 2"), "{e}");
        assert!(valid_volunteer_id("v01") && valid_volunteer_id("lab-3_p12"));
        assert!(!valid_volunteer_id("Ana Lopez") && !valid_volunteer_id("") && !valid_volunteer_id(&"x".repeat(33)));
    }
}
