//! Why training windows could not be built, imported, saved or loaded: [`WindowError`].

use std::path::PathBuf;

use pia_recordings::ReadError;
use pia_window::Split;

/// Why training windows could not be built, imported, saved, loaded or batched.
#[derive(Debug, thiserror::Error)]
pub enum WindowError {
    /// The [`WindowConfig`](crate::WindowConfig) does not hold (a value out of range, or
    /// force-model parameters the force model refuses).
    #[error(transparent)]
    Config(#[from] pia_window::ConfigError),
    /// A split name that is none of `train`, `val`, `test`.
    #[error(transparent)]
    UnknownSplit(#[from] pia_window::UnknownSplit),
    /// A file or folder could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The path.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// An input file that is missing, not a regular file or larger than its kind may be.
    #[error(transparent)]
    File(#[from] pia_files::FileError),
    /// A run file could not be read (not MCAP, compressed, a topic with the wrong schema).
    #[error("run {}: {source}", path.display())]
    Read {
        /// The run file.
        path: PathBuf,
        /// The reader's error.
        source: ReadError,
    },
    /// A run has no message at all on a topic that windows need.
    #[error(
        "run {run} has no messages on {topic} (needed for the windows); configure `topics` if the robot names it differently"
    )]
    MissingTopic {
        /// The topic.
        topic: String,
        /// The run file.
        run: String,
    },
    /// A log sheet (`--runs-table`) with a bad line.
    #[error("log sheet {}, line {line}: {reason}", sheet.display())]
    Sheet {
        /// The CSV file.
        sheet: PathBuf,
        /// The line (1 is the header; 0 when unknown).
        line: u64,
        /// What is wrong.
        reason: String,
    },
    /// A log sheet that is not CSV (a row of another width, bytes that are not UTF-8).
    #[error("{}, line {line}: not a CSV row", sheet.display())]
    SheetCsv {
        /// The CSV file.
        sheet: PathBuf,
        /// The line (0 when unknown).
        line: u64,
        /// What the CSV reader said.
        #[source]
        source: csv::Error,
    },
    /// A run has no volunteer: no `pia_run` metadata and no row in the folder's `manifest.json`.
    #[error(
        "run {run} names no volunteer (no pia_run metadata, no row in manifest.json; give a log sheet with --runs-table): windows are split by volunteer"
    )]
    MissingVolunteer {
        /// The run file.
        run: String,
    },
    /// A value is NaN or infinite.
    #[error("{field} is not finite in {run} at {at}")]
    NonFinite {
        /// The run file (or HDF5 file and case).
        run: String,
        /// Where: the grid time and frame, or the HDF5 frame index.
        at: String,
        /// The quantity.
        field: String,
    },
    /// A run spans more grid frames than a window set can hold (a bad odometry stamp?).
    #[error("run {run} spans {frames} grid frames (first to last odometry message); at most {max}")]
    TooManyFrames {
        /// The run file.
        run: String,
        /// Grid frames it would have.
        frames: u64,
        /// The most accepted.
        max: u64,
    },
    /// The output folder of a build is the runs folder (its `manifest.json` would be overwritten).
    #[error("the window set's folder {} is the runs folder: choose another --out (its manifest.json would replace the runs')", dir.display())]
    OutIsRunsDir {
        /// The folder.
        dir: PathBuf,
    },
    /// A folder holds no run files.
    #[error("no recordings in {} (*.mcap, *.db3, their .zstd forms, or rosbag2 folders with metadata.yaml)", dir.display())]
    NoRuns {
        /// The folder.
        dir: PathBuf,
    },
    /// A split that the fractions require would have no volunteer.
    #[error(
        "the {split} split would have no volunteer ({volunteers} volunteers in all, fractions train/val/test {fractions:?}); \
         record more volunteers or set {split}_fraction = 0"
    )]
    EmptySplit {
        /// The split.
        split: Split,
        /// Volunteers in all.
        volunteers: usize,
        /// The configured fractions.
        fractions: [f64; 3],
    },
    /// Two sets to merge put one volunteer in different splits.
    #[error("volunteer {volunteer} is in the {first} split of one set and the {second} split of the other")]
    VolunteerInTwoSplits {
        /// The volunteer.
        volunteer: String,
        /// Its split in the first set.
        first: Split,
        /// Its split in the second set.
        second: Split,
    },
    /// A new split of a set leaves out a volunteer it has runs of, or names one twice.
    #[error("a new split of the windows: {detail}")]
    BadSplits {
        /// What is wrong.
        detail: String,
    },
    /// Two sets to merge have different window layouts.
    #[error("window sets differ in layout: {detail}")]
    Incompatible {
        /// What differs.
        detail: String,
    },
    /// A JSON file (manifest) does not parse.
    #[error("{}: {source}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// The parser's error.
        source: serde_json::Error,
    },
    /// A window set on disk has another layout version.
    #[error("{}: window layout version {found}, this pia reads version {expected}; rebuild the windows", path.display())]
    LayoutVersion {
        /// The manifest.
        path: PathBuf,
        /// Its version.
        found: u64,
        /// [`LAYOUT_VERSION`](crate::LAYOUT_VERSION).
        expected: u32,
    },
    /// The binary file of a window set is corrupt or truncated, or disagrees with the manifest.
    #[error("{}: corrupt window file: {detail}", path.display())]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        detail: String,
    },
    /// An HDF5 file could not be read.
    #[error("{}: HDF5: {what}", path.display())]
    H5 {
        /// The file.
        path: PathBuf,
        /// The object read (group or dataset path).
        what: String,
        /// The reader's reason.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync + 'static>,
    },
    /// An HDF5 dataset has another shape than the layout needs.
    #[error("{}: case {case}: dataset {dataset} has shape {found:?}, expected {expected:?}", path.display())]
    H5Shape {
        /// The file.
        path: PathBuf,
        /// The case (sample group).
        case: String,
        /// The dataset's path, e.g. `/17/X/Human_force`.
        dataset: String,
        /// Its shape.
        found: Vec<u64>,
        /// The shape needed.
        expected: Vec<u64>,
    },
    /// An HDF5 file holds no case groups.
    #[error("{}: no sample groups (<case_id>/X, <case_id>/Y) in the file", path.display())]
    H5Empty {
        /// The file.
        path: PathBuf,
    },
    /// A batch buffer has the wrong length.
    #[error("batch buffer {buffer} has {found} elements, expected {expected}")]
    BatchShape {
        /// The buffer (`maps`, `scalars`, `targets`, `future_velocity`).
        buffer: &'static str,
        /// Elements needed.
        expected: usize,
        /// Elements given.
        found: usize,
    },
    /// A window index past the end of the set.
    #[error("window {index} does not exist: the set has {len} windows")]
    WindowIndex {
        /// The index.
        index: usize,
        /// Windows in the set.
        len: usize,
    },
    /// A frame index within a window past its past frames.
    #[error("frame {frame} does not exist: windows have {past} past frames")]
    FrameIndex {
        /// The frame asked for.
        frame: usize,
        /// Past frames per window.
        past: usize,
    },
    /// Scalars cannot be normalised: the set has no training windows and no
    /// statistics were given ([`WindowSet::with_normalisation`](crate::WindowSet::with_normalisation)).
    #[error("no normalisation statistics: the set has no training windows; take them from a training set (with_normalisation)")]
    NoNormalisation,
}
