//! A lab's log sheet: the CSV that says, for each recording, who the volunteer was
//! (and optionally the goal, the scenario, the run and the condition).
//!
//! Columns (a header row names them, in any order; names are case-insensitive):
//! - `file` (required): a recording (bag folder or file), relative to the sheet;
//! - `volunteer` (required, non-empty);
//! - `goal_x`, `goal_y` [m] (odometry frame, both or neither): the goal, used when a
//!   recording has no goal topic;
//! - `scenario`, `run`, `condition`: kept with the run.
//!
//! Unknown columns are ignored and named in the report.
//!
//! **Which wins**: the sheet's `volunteer` and `scenario` win over a recording's own
//! `pia_run` metadata (the log is the lab's record of who was there); each
//! disagreement is noted in the run's summary. A recording's goal topic wins over the
//! sheet's `goal_x`/`goal_y` (the robot's live goal, which may move), which are used
//! only for a recording without one.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use crate::window_error::WindowError;

/// One row of a log sheet.
#[derive(Debug, Clone, PartialEq)]
pub struct SheetRow {
    /// 1-based line number in the CSV (the header is line 1).
    pub line: u64,
    /// The recording, resolved against the sheet's folder.
    pub file: PathBuf,
    /// The volunteer.
    pub volunteer: String,
    /// The goal in the odometry frame [m], when the sheet gives one.
    pub goal: Option<[f64; 2]>,
    /// The scenario (empty when the column is absent or the cell empty).
    pub scenario: String,
    /// The run (as written).
    pub run: String,
    /// The condition (as written).
    pub condition: String,
}

/// A log sheet read whole.
#[derive(Debug, Clone, PartialEq)]
pub struct Sheet {
    /// The CSV file.
    pub path: PathBuf,
    /// Its rows, in file order.
    pub rows: Vec<SheetRow>,
    /// Columns pia does not use, as written in the header.
    pub ignored_columns: Vec<String>,
}

const KNOWN: [&str; 7] = ["file", "volunteer", "goal_x", "goal_y", "scenario", "run", "condition"];

fn bad(sheet: &Path, line: u64, reason: impl Into<String>) -> WindowError {
    WindowError::Sheet { sheet: sheet.to_owned(), line, reason: reason.into() }
}

impl Sheet {
    /// Reads and checks a sheet: every row names an existing recording and a
    /// volunteer; goals are finite numbers, given as a pair; no recording twice.
    ///
    /// # Errors
    /// [`WindowError::Io`] if the file cannot be read; [`WindowError::Sheet`] naming
    /// the line for anything wrong in it.
    pub fn read(path: &Path) -> Result<Sheet, WindowError> {
        let text = pia_files::read(path, pia_files::Kind::Document)?;
        let base = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let mut rdr = csv::ReaderBuilder::new().flexible(false).trim(csv::Trim::All).from_reader(text.as_slice());
        let header: Vec<String> =
            rdr.headers().map_err(|e| bad(path, 1, format!("the header row: {e}")))?.iter().map(str::to_owned).collect();
        let lower: Vec<String> = header.iter().map(|h| h.to_ascii_lowercase()).collect();
        let col = |name: &str| lower.iter().position(|h| h == name);
        let mut seen_cols = BTreeSet::new();
        for h in &lower {
            if KNOWN.contains(&h.as_str()) && !seen_cols.insert(h.clone()) {
                return Err(bad(path, 1, format!("column {h:?} appears twice")));
            }
        }
        let (Some(c_file), Some(c_vol)) = (col("file"), col("volunteer")) else {
            return Err(bad(path, 1, format!("needs columns file and volunteer; it has [{}]", header.join(", "))));
        };
        let (c_gx, c_gy) = (col("goal_x"), col("goal_y"));
        if c_gx.is_some() != c_gy.is_some() {
            return Err(bad(path, 1, "goal_x and goal_y come together"));
        }
        let ignored_columns =
            header.iter().zip(&lower).filter(|(_, l)| !KNOWN.contains(&l.as_str())).map(|(h, _)| h.clone()).collect();
        let mut rows = Vec::new();
        let mut files = BTreeSet::new();
        for record in rdr.records() {
            let record = record.map_err(|source| {
                let line = source.position().map_or(0, csv::Position::line);
                WindowError::SheetCsv { sheet: path.to_owned(), line, source }
            })?;
            let line = record.position().map_or(0, csv::Position::line);
            let cell = |c: Option<usize>| c.and_then(|i| record.get(i)).unwrap_or_default().to_owned();
            if record.iter().all(str::is_empty) {
                continue; // a blank line
            }
            let file_cell = cell(Some(c_file));
            if file_cell.is_empty() {
                return Err(bad(path, line, "no file"));
            }
            let file = base.join(&file_cell);
            if !file.exists() {
                return Err(bad(path, line, format!("recording {file_cell:?} does not exist (looked for {})", file.display())));
            }
            if !files.insert(file.clone()) {
                return Err(bad(path, line, format!("recording {file_cell:?} is listed twice")));
            }
            let volunteer = cell(Some(c_vol));
            if volunteer.is_empty() {
                return Err(bad(path, line, format!("recording {file_cell:?} has no volunteer")));
            }
            let goal = match (cell(c_gx), cell(c_gy)) {
                (x, y) if x.is_empty() && y.is_empty() => None,
                (x, y) => {
                    let num = |name: &str, v: &str| -> Result<f64, WindowError> {
                        let n: f64 = v.parse().map_err(|_| bad(path, line, format!("{name} {v:?} is not a number")))?;
                        if n.is_finite() { Ok(n) } else { Err(bad(path, line, format!("{name} {v:?} is not finite"))) }
                    };
                    if x.is_empty() || y.is_empty() {
                        return Err(bad(path, line, "goal_x and goal_y come together"));
                    }
                    Some([num("goal_x", &x)?, num("goal_y", &y)?])
                }
            };
            rows.push(SheetRow {
                line,
                file,
                volunteer,
                goal,
                scenario: cell(col("scenario")),
                run: cell(col("run")),
                condition: cell(col("condition")),
            });
        }
        if rows.is_empty() {
            return Err(bad(path, 1, "lists no recordings"));
        }
        Ok(Sheet { path: path.to_owned(), rows, ignored_columns })
    }
}
