//! The CLI-facing steps: [`build_dir`], [`build_from_sheet`], [`import_h5_to_dir`] and their [`WindowReport`].

use std::collections::BTreeMap;
use std::fmt;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::h5::import_h5;
use crate::sheet::Sheet;
use crate::split::Splits;
use crate::store::MANIFEST_FILE;
use crate::window_error::WindowError;
use crate::window_set::{Counts, RunFacts, WindowSet};
use pia_window::{Split, WindowConfig};

/// What a build or import produced, for printing (its [`Display`](fmt::Display)) or as JSON.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WindowReport {
    /// The folder the window set was written to.
    pub out: PathBuf,
    /// Windows per split, gaps dropped and repaired, frames missing each topic, ...
    pub counts: Counts,
    /// The volunteers of each split.
    pub splits: Splits,
    /// The runs whose file was truncated.
    pub truncated_runs: Vec<String>,
    /// Memory per window, amortised over the shared frames (bytes).
    pub bytes_per_window: f64,
    /// Memory of the whole set (bytes).
    pub memory_bytes: u64,
    /// Whether the set has normalisation statistics.
    pub normalised: bool,
    /// Columns of the log sheet that pia does not use (ignored).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub ignored_columns: Vec<String>,
    /// Each run's notes (a sheet that disagrees with the recording, a goal from the sheet), by run.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub notes: Vec<String>,
}

impl WindowReport {
    /// The report of `set`, written to `out`.
    pub fn of(set: &WindowSet, out: &Path) -> WindowReport {
        WindowReport {
            out: out.to_owned(),
            counts: set.counts(),
            splits: set.splits().clone(),
            truncated_runs: set.runs().iter().filter(|r| r.truncated).map(|r| r.file.clone()).collect(),
            bytes_per_window: set.bytes_per_window(),
            memory_bytes: set.memory_bytes(),
            normalised: set.normalisation().is_some(),
            ignored_columns: Vec::new(),
            notes: set.runs().iter().flat_map(|r| r.notes.iter().map(move |n| format!("{}: {n}", r.file))).collect(),
        }
    }
}

impl fmt::Display for WindowReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let c = &self.counts;
        writeln!(f, "window set: {}", self.out.display())?;
        writeln!(
            f,
            "  runs: {} ({} truncated, {} without windows), frames {} ({} stored)",
            c.runs, c.runs_truncated, c.runs_without_windows, c.frames, c.frames_stored
        )?;
        writeln!(f, "  windows: {} (train {}, val {}, test {})", c.windows, c.windows_train, c.windows_val, c.windows_test)?;
        writeln!(
            f,
            "  gaps: {} windows dropped, {} kept repaired ({} frames repaired)",
            c.dropped_for_gaps, c.repaired, c.frames_repaired
        )?;
        let missing: Vec<String> = c.frames_missing.iter().filter(|(_, n)| **n > 0).map(|(t, n)| format!("{t} {n}")).collect();
        writeln!(f, "  frames missing a topic: {}", if missing.is_empty() { "none".into() } else { missing.join(", ") })?;
        if c.undecodable_messages > 0 {
            writeln!(f, "  undecodable messages skipped: {}", c.undecodable_messages)?;
        }
        if c.implausible_messages > 0 {
            writeln!(f, "  implausible messages skipped (beyond the plausibility limits): {}", c.implausible_messages)?;
        }
        if c.stamps_off > 0 {
            writeln!(f, "  messages whose stamp is over a minute from their log time (log time used): {}", c.stamps_off)?;
        }
        for r in &self.truncated_runs {
            writeln!(f, "  truncated run (recovered part used): {r}")?;
        }
        if !self.ignored_columns.is_empty() {
            writeln!(f, "  log sheet columns ignored: {}", self.ignored_columns.join(", "))?;
        }
        for n in &self.notes {
            writeln!(f, "  note: {n}")?;
        }
        for split in Split::ALL {
            writeln!(f, "  {split} volunteers: [{}]", self.splits.get(split).join(", "))?;
        }
        writeln!(
            f,
            "  memory: {:.1} MB, {:.0} bytes per window (frames shared)",
            self.memory_bytes as f64 / 1e6,
            self.bytes_per_window
        )?;
        write!(f, "  normalisation: {}", if self.normalised { "from the training split" } else { "none (no training windows)" })
    }
}

/// Volunteer and scenario of each run file named in a runs folder's `manifest.json`.
fn manifest_lookup(dir: &Path) -> Result<BTreeMap<String, (String, String)>, WindowError> {
    let path = dir.join(MANIFEST_FILE);
    let Some(text) = pia_files::read_text_if_exists(&path, pia_files::Kind::Document)? else {
        return Ok(BTreeMap::new());
    };
    let value: serde_json::Value = serde_json::from_str(&text).map_err(|source| WindowError::Json { path, source })?;
    let runs = value.get("runs").and_then(serde_json::Value::as_array).map(Vec::as_slice).unwrap_or_default();
    let field = |r: &serde_json::Value, k: &str| r.get(k).and_then(serde_json::Value::as_str).map(str::to_owned);
    Ok(runs
        .iter()
        .filter_map(|r| Some((field(r, "file")?, (field(r, "volunteer")?, field(r, "scenario").unwrap_or_default()))))
        .collect())
}

fn same_dir(a: &Path, b: &Path) -> bool {
    match (a.canonicalize(), b.canonicalize()) {
        (Ok(x), Ok(y)) => x == y,
        _ => false,
    }
}

/// Builds the windows of every recording in `runs_dir` (sorted by name: `*.mcap`,
/// `*.db3`, their `.zstd` forms, and rosbag2 folders, see [`crate::is_recording`];
/// `runs_dir` itself when it is a rosbag2 folder) and writes them to `out` (see
/// [`WindowSet::save`]), replacing a set there.
///
/// A run's volunteer and scenario come from its `pia_run` metadata; for a
/// run without it, from the folder's `manifest.json` (as `pia simulate`
/// writes it) when there is one. The manifest is optional.
///
/// # Errors
/// [`WindowError::NoRuns`]; [`WindowError::OutIsRunsDir`]; as
/// [`WindowSet::build_from_runs`] and [`WindowSet::save`].
pub fn build_dir(runs_dir: &Path, out: &Path, cfg: &WindowConfig) -> Result<WindowReport, WindowError> {
    cfg.validate()?;
    if same_dir(runs_dir, out) {
        return Err(WindowError::OutIsRunsDir { dir: out.to_owned() });
    }
    let mut paths = Vec::new();
    // A rosbag2 folder given as the runs folder is one recording (its split files are not runs of their own).
    let entries = if pia_recordings::is_recording(runs_dir) {
        paths.push(runs_dir.to_owned());
        Vec::new()
    } else {
        std::fs::read_dir(runs_dir).map_err(|source| WindowError::Io { path: runs_dir.to_owned(), source })?.collect::<Vec<_>>()
    };
    for entry in entries {
        let entry = entry.map_err(|source| WindowError::Io { path: runs_dir.to_owned(), source })?;
        let path = entry.path();
        if pia_recordings::is_recording(&path) {
            paths.push(path);
        }
    }
    if paths.is_empty() {
        return Err(WindowError::NoRuns { dir: runs_dir.to_owned() });
    }
    paths.sort();
    let rows = manifest_lookup(runs_dir)?;
    let lookup = |p: &Path| {
        p.file_name().and_then(|n| rows.get(n.to_string_lossy().as_ref())).map(|(volunteer, scenario)| RunFacts {
            volunteer: volunteer.clone(),
            scenario: scenario.clone(),
            goal: None,
            authoritative: false,
            source: "manifest.json".into(),
            map: None,
        })
    };
    let set = WindowSet::build_with(&paths, cfg, &lookup)?;
    set.save(out)?;
    Ok(WindowReport::of(&set, out))
}

/// Builds the windows of the recordings a lab's log sheet lists ([`Sheet`]: `file`,
/// `volunteer`, optionally `goal_x`, `goal_y`, `scenario`, `run`, `condition`) and
/// writes them to `out`. The sheet's volunteer and scenario win over a recording's
/// own `pia_run` metadata (noted in the run's summary); its goal is used for a
/// recording without a goal topic. Columns pia does not use are named in the report.
///
/// # Errors
/// As [`Sheet::read`], [`WindowSet::build_from_runs`] and [`WindowSet::save`];
/// [`WindowError::OutIsRunsDir`] when `out` is the sheet's folder.
pub fn build_from_sheet(sheet: &Path, out: &Path, cfg: &WindowConfig) -> Result<WindowReport, WindowError> {
    build_from_sheet_with_maps(sheet, out, cfg, &|_| None)
}

/// [`build_from_sheet`] with `maps` giving the map of a row's `scenario` (the CLI
/// resolves scenario names and files), used when a recording's environment force
/// is recomputed.
///
/// # Errors
/// As [`build_from_sheet`].
pub fn build_from_sheet_with_maps(
    sheet: &Path,
    out: &Path,
    cfg: &WindowConfig,
    maps: &dyn Fn(&str) -> Option<pia_forcemodel::Map>,
) -> Result<WindowReport, WindowError> {
    cfg.validate()?;
    let table = Sheet::read(sheet)?;
    if let Some(dir) = sheet.parent()
        && same_dir(dir, out)
    {
        return Err(WindowError::OutIsRunsDir { dir: out.to_owned() });
    }
    let paths: Vec<PathBuf> = table.rows.iter().map(|r| r.file.clone()).collect();
    let lookup = |p: &Path| {
        table.rows.iter().find(|r| r.file == p).map(|r| RunFacts {
            volunteer: r.volunteer.clone(),
            scenario: r.scenario.clone(),
            goal: r.goal,
            authoritative: true,
            source: format!("log sheet line {}", r.line),
            map: maps(&r.scenario),
        })
    };
    let set = WindowSet::build_with(&paths, cfg, &lookup)?;
    set.save(out)?;
    let mut report = WindowReport::of(&set, out);
    report.ignored_columns = table.ignored_columns;
    Ok(report)
}

/// Imports one file of the public dataset as `split` ([`import_h5`]) into
/// the window set in `out`: a new set if `out` holds none; otherwise the
/// import is merged into it ([`WindowSet::merge`]), replacing an earlier
/// import of the same file name, so `train_dataset.h5`, `val_dataset.h5`
/// and `test_dataset.h5` imported into one folder make one set with the
/// three splits and the training file's normalisation.
///
/// # Errors
/// As [`import_h5`], [`WindowSet::load`] (of the set already in `out`),
/// [`WindowSet::merge`] and [`WindowSet::save`].
pub fn import_h5_to_dir(file: &Path, split: Split, out: &Path, cfg: &WindowConfig) -> Result<WindowReport, WindowError> {
    let imported = import_h5(file, split, cfg)?;
    let set = if out.join(MANIFEST_FILE).exists() {
        let mut existing = WindowSet::load(out)?;
        for r in imported.runs() {
            existing = existing.without_volunteer(&r.volunteer);
        }
        WindowSet::merge(existing, imported)?
    } else {
        imported
    };
    set.save(out)?;
    Ok(WindowReport::of(&set, out))
}
