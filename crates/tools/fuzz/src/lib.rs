//! Fuzz targets for the parsers that take hostile input, and a mutational driver that
//! runs on the stable toolchain (no sanitizer runtime or nightly needed).
//!
//! Each [`Target`] takes arbitrary bytes and must return, never panic; some also check
//! an oracle (a step's command is finite and within the velocity limits; every skipped
//! region of a recording lies inside the file). [`campaign`] mutates a corpus
//! (bit flips, interesting integers in place, insertions, deletions, duplications,
//! splices, truncation) and reports every input that panicked. The committed corpus is
//! `crates/tools/fuzz/corpus/<target>/`; inputs that once failed are kept in `crates/tools/fuzz/regressions/<target>/`
//! and replayed by the tests.

pub mod files;

use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;
use std::time::{Duration, Instant};

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A parser under test.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Target {
    /// Every wire message type's CDR decoder (the first byte picks the type).
    Cdr,
    /// The recording readers: MCAP bytes (plain, zstd or lz4 chunks) as a run with every
    /// message decoded, record by record, and through the summary's indexes.
    Mcap,
    /// The window-set loader: a manifest and its binary (the first 4 bytes give the manifest's
    /// length); for a set with optional inputs the binary is a u32 length, `windows.bin`, then `inputs.bin`.
    Window,
    /// `pia step`'s situation document, then one controller step on it.
    Step,
    /// A rosbag2 folder (`metadata.yaml` and its splits), packed ([`files::pack`]).
    Bag,
    /// A bare sqlite3 storage file (`.db3`).
    Sqlite,
    /// An HDF5 file of the public dataset's layout, imported into windows.
    H5,
    /// A lab's log sheet (CSV).
    Sheet,
    /// A TOML config (the first byte picks which of eight).
    Config,
    /// A model artifact folder, packed.
    Model,
    /// The predictor service's query payload, answered by an untrained model.
    Query,
}

impl Target {
    /// Every target.
    pub const ALL: [Target; 11] = [
        Target::Cdr,
        Target::Mcap,
        Target::Window,
        Target::Step,
        Target::Bag,
        Target::Sqlite,
        Target::H5,
        Target::Sheet,
        Target::Config,
        Target::Model,
        Target::Query,
    ];

    /// Its folder name under `corpus/` and `regressions/`.
    pub fn name(self) -> &'static str {
        match self {
            Target::Cdr => "cdr",
            Target::Mcap => "mcap",
            Target::Window => "window",
            Target::Step => "step",
            Target::Bag => "bag",
            Target::Sqlite => "sqlite",
            Target::H5 => "h5",
            Target::Sheet => "sheet",
            Target::Config => "config",
            Target::Model => "model",
            Target::Query => "query",
        }
    }

    /// Runs the target on one input. `Err` is an oracle's failure (a panic propagates).
    ///
    /// # Errors
    /// A description of the broken property.
    pub fn run(self, data: &[u8]) -> Result<(), String> {
        match self {
            Target::Cdr => cdr(data),
            Target::Mcap => mcap(data),
            Target::Window => window(data),
            Target::Step => step(data),
            Target::Bag => files::bag(data),
            Target::Sqlite => files::sqlite(data),
            Target::H5 => files::h5(data),
            Target::Sheet => files::sheet(data),
            Target::Config => files::config(data),
            Target::Model => files::model(data),
            Target::Query => files::query(data),
        }
    }
}

fn cdr(data: &[u8]) -> Result<(), String> {
    use pia_msgs::*;
    let Some((&which, payload)) = data.split_first() else { return Ok(()) };
    // The result is dropped: refusing is fine, panicking is not.
    match which % 13 {
        0 => drop(LaserScan::decode(payload)),
        1 => drop(Odometry::decode(payload)),
        2 => drop(WrenchStamped::decode(payload)),
        3 => drop(PoseStamped::decode(payload)),
        4 => drop(Twist::decode(payload)),
        5 => drop(Clock::decode(payload)),
        6 => drop(ButtonCommand::decode(payload)),
        7 => {
            if let Ok(p) = ForcePrediction::decode(payload) {
                let _ = p.validate();
            }
        }
        8 => drop(TFMessage::decode(payload)),
        9 => drop(StringMsg::decode(payload)),
        10 => drop(RunInfo::decode(payload)),
        11 => {
            if let Ok(c) = ButtonCommand::decode(payload) {
                let _ = c.button();
            }
        }
        _ => {
            if let Ok(r) = IntentionRequest::decode(payload) {
                let _ = (r.validate(), r.buttons());
            }
        }
    }
    Ok(())
}

fn mcap(data: &[u8]) -> Result<(), String> {
    // Record by record and through the index: damage is named inside the file.
    let len = data.len() as u64;
    let streamed = pia_recordings::records::records(data).filter_map(Result::err).map(|d| d.offset);
    if let Some(offset) = streamed.chain(pia_recordings::records::read_indexed(data).err().map(|d| d.offset)).find(|&o| o > len) {
        return Err(format!("damage named at offset {offset} of a {len}-byte file"));
    }
    let Ok(run) = pia_recordings::RunReader::from_bytes(data.to_vec()) else { return Ok(()) };
    let _ = (run.topics(), run.check_complete(), run.metadata(), run.duration_ns());
    every_message_answers(&run)?;
    for s in run.skipped() {
        if s.offset.saturating_add(s.bytes) > data.len() as u64 {
            return Err(format!("skipped region {s:?} past the end of {} bytes", data.len()));
        }
    }
    Ok(())
}

/// A run that opens answers every message (decoded or a named error), and one
/// `Truncated` at most after them.
pub(crate) fn every_message_answers(run: &pia_recordings::RunReader) -> Result<(), String> {
    let n = run.messages(&pia_msgs::Topics::default()).count() as u64;
    if n > run.message_count() + 1 {
        return Err(format!("{n} items for {} messages", run.message_count()));
    }
    Ok(())
}

fn window(data: &[u8]) -> Result<(), String> {
    let Some((manifest, binary)) = prefixed(data) else { return Ok(()) };
    // A set without optional inputs: the rest is its windows.bin.
    if let Ok(set) = pia_dataset::WindowSet::from_bytes(manifest, binary) {
        answers(&set)?;
    }
    // A set with them: the rest is a u32 length, its windows.bin, then its inputs.bin.
    if let Some((windows, inputs)) = prefixed(binary)
        && let Ok(set) = pia_dataset::WindowSet::from_bytes_with_inputs(manifest, windows, Some(inputs))
    {
        answers(&set)?;
    }
    Ok(())
}

/// The window set an input of the `window` target holds, read as the target reads it: a
/// set without optional inputs, or one with them (a seed's check that it loads whole).
///
/// # Errors
/// Both readings' errors.
pub fn window_seed(data: &[u8]) -> Result<pia_dataset::WindowSet, String> {
    let (manifest, binary) = prefixed(data).ok_or("no manifest length")?;
    pia_dataset::WindowSet::from_bytes(manifest, binary).or_else(|plain| {
        let (windows, inputs) = prefixed(binary).ok_or(format!("{plain}; no windows.bin length"))?;
        pia_dataset::WindowSet::from_bytes_with_inputs(manifest, windows, Some(inputs))
            .map_err(|e| format!("{plain}; read with inputs: {e}"))
    })
}

/// `data` split after the part its first 4 bytes (u32 LE) give the length of (cut at its
/// end); `None` for fewer than 4 bytes.
fn prefixed(data: &[u8]) -> Option<(&[u8], &[u8])> {
    let (len, rest) = data.split_first_chunk::<4>()?;
    Some(rest.split_at((u32::from_le_bytes(*len) as usize).min(rest.len())))
}

/// A set that loads answers every window (its scalars, its inputs, its targets).
fn answers(set: &pia_dataset::WindowSet) -> Result<(), String> {
    for w in 0..set.len().min(64) {
        set.raw_past_scalars(w).map_err(|e| format!("window {w} of a loaded set: {e}"))?;
        set.future_force(w).map_err(|e| format!("window {w}'s targets: {e}"))?;
        if set.input_width() > 0 {
            set.raw_past_inputs(w).map_err(|e| format!("window {w}'s inputs: {e}"))?;
        }
    }
    Ok(())
}

fn step(data: &[u8]) -> Result<(), String> {
    let Ok(text) = std::str::from_utf8(data) else { return Ok(()) };
    // No map file is read: the base folder holds none.
    let Ok(step) = pia_control::Step::parse(text, Path::new("/nonexistent")) else { return Ok(()) };
    let params = pia_forcemodel::Params::default();
    let mut c = pia_forcemodel::Controller::new(params.clone(), step.map);
    let (cmd, _) = c.step(&step.inputs, step.dt_s);
    if !pia_forcemodel::within_limits(&cmd, &params) {
        return Err(format!("command {cmd:?} outside the limits"));
    }
    Ok(())
}

/// Integers that find edge cases in lengths and counts.
const INTERESTING: [u64; 12] = [0, 1, 2, 0x7F, 0x80, 0xFF, 0xFFFF, 0x7FFF_FFFF, 0x8000_0000, 0xFFFF_FFFF, u64::MAX / 2, u64::MAX];

/// One mutation of `input` (a corpus entry), possibly spliced with `other`.
pub fn mutate(rng: &mut ChaCha8Rng, input: &[u8], other: &[u8]) -> Vec<u8> {
    let mut v = input.to_vec();
    for _ in 0..rng.random_range(1..=4) {
        let len = v.len();
        match rng.random_range(0..8) {
            0 if len > 0 => {
                let i = rng.random_range(0..len);
                v[i] ^= 1 << rng.random_range(0..8);
            }
            1 if len > 0 => {
                let i = rng.random_range(0..len);
                v[i] = rng.random();
            }
            2 if len >= 8 => {
                // An interesting integer, 1, 2, 4 or 8 bytes little-endian, in place.
                let width = [1usize, 2, 4, 8][rng.random_range(0..4)];
                let i = rng.random_range(0..=len - width);
                let x = INTERESTING[rng.random_range(0..INTERESTING.len())].to_le_bytes();
                v[i..i + width].copy_from_slice(&x[..width]);
            }
            3 => {
                let i = rng.random_range(0..=len);
                let n = rng.random_range(1..=16);
                let bytes: Vec<u8> = (0..n).map(|_| rng.random()).collect();
                v.splice(i..i, bytes);
            }
            4 if len > 0 => {
                let i = rng.random_range(0..len);
                let n = rng.random_range(1..=(len - i).min(256));
                v.drain(i..i + n);
            }
            5 if len > 0 => {
                let i = rng.random_range(0..len);
                let n = rng.random_range(1..=(len - i).min(256));
                let copy = v[i..i + n].to_vec();
                let at = rng.random_range(0..=len);
                v.splice(at..at, copy);
            }
            6 if !other.is_empty() => {
                let cut = rng.random_range(0..=len);
                let from = rng.random_range(0..other.len());
                v.truncate(cut);
                v.extend_from_slice(&other[from..]);
            }
            7 if len > 0 => v.truncate(rng.random_range(0..len)),
            _ => {}
        }
    }
    v
}

/// An input that failed, and how.
#[derive(Debug, Clone)]
pub struct Failure {
    /// The input.
    pub input: Vec<u8>,
    /// The panic's message or the oracle's.
    pub message: String,
}

/// What a campaign did.
#[derive(Debug, Clone)]
pub struct Report {
    /// The target.
    pub target: Target,
    /// Inputs run.
    pub execs: u64,
    /// Wall time.
    pub elapsed: Duration,
    /// Failures (the first 20 kept).
    pub failures: Vec<Failure>,
    /// Failures in all.
    pub failed: u64,
}

/// Runs `target` on one input, catching a panic.
///
/// # Errors
/// The failure's message.
pub fn run_caught(target: Target, data: &[u8]) -> Result<(), String> {
    match catch_unwind(AssertUnwindSafe(|| target.run(data))) {
        Ok(r) => r,
        Err(p) => Err(p
            .downcast_ref::<String>()
            .cloned()
            .or_else(|| p.downcast_ref::<&str>().map(|s| (*s).to_string()))
            .unwrap_or_else(|| "a panic".into())),
    }
}

/// Mutates `corpus` for up to `execs` inputs or `budget` of wall time, whichever comes first.
pub fn campaign(target: Target, corpus: &[Vec<u8>], execs: u64, budget: Duration, seed: u64) -> Report {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let start = Instant::now();
    let mut report = Report { target, execs: 0, elapsed: Duration::ZERO, failures: Vec::new(), failed: 0 };
    let empty = [Vec::new()];
    let corpus = if corpus.is_empty() { &empty[..] } else { corpus };
    // Every seed as it is, then mutations.
    for input in corpus {
        record(&mut report, input, run_caught(target, input));
    }
    while report.execs < execs && start.elapsed() < budget {
        let a = &corpus[rng.random_range(0..corpus.len())];
        let b = &corpus[rng.random_range(0..corpus.len())];
        let input = mutate(&mut rng, a, b);
        let r = run_caught(target, &input);
        record(&mut report, &input, r);
    }
    report.elapsed = start.elapsed();
    report
}

fn record(report: &mut Report, input: &[u8], r: Result<(), String>) {
    report.execs += 1;
    if let Err(message) = r {
        report.failed += 1;
        if report.failures.len() < 20 {
            report.failures.push(Failure { input: input.to_vec(), message });
        }
    }
}

/// The files of a folder, sorted by name (none if it is missing).
pub fn read_dir_files(dir: &Path) -> Vec<Vec<u8>> {
    let Ok(entries) = std::fs::read_dir(dir) else { return Vec::new() };
    let mut paths: Vec<_> = entries.filter_map(Result::ok).map(|e| e.path()).filter(|p| p.is_file()).collect();
    paths.sort();
    paths.iter().filter_map(|p| std::fs::read(p).ok()).collect()
}
