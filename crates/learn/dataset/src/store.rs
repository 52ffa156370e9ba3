//! A window set on disk: `manifest.json` and `windows.bin`.
//!
//! # `windows.bin` (little endian, [`LAYOUT_VERSION`] 2: twelve scalars a frame; version 1 had eight and is refused)
//!
//! | bytes | field |
//! |---|---|
//! | 8 | magic `PIAWIN\0\n` |
//! | 4 | layout version (u32) |
//! | 4 × 5 | past, future, map_cells, map_bytes per frame, scalars per frame (u32) |
//! | 8 × 2 | frames, windows (u64) |
//! | frames × map_bytes | bit-packed maps (cell `i` = byte `i / 8`, bit `i % 8`) |
//! | frames × 12 × 4 | scalars (f32, [`SCALAR_FEATURES`](crate::SCALAR_FEATURES) order) |
//! | windows × 12 | first frame (u32), run (u32), split (u8: 0 train, 1 val, 2 test), 3 zero bytes |
//! | windows × future × 2 × 4 | future human force (f32) |
//! | windows × future × 2 × 4 | future velocity (f32) |
//! | 4 | CRC-32 (IEEE) of every byte before it |
//!
//! # `inputs.bin` (only for a set with optional inputs, [`WindowConfig::inputs`])
//!
//! | bytes | field |
//! |---|---|
//! | 8 | magic `PIAINP\0\n` |
//! | 4 | layout version (u32) |
//! | 4 | inputs per frame (u32, the manifest's `input_names`) |
//! | 8 | frames (u64, as `windows.bin`'s) |
//! | frames × inputs × 4 | raw inputs (f32), frame by frame in `windows.bin`'s order |
//! | 4 | CRC-32 (IEEE) of every byte before it |
//!
//! A set without inputs has no `inputs.bin` and its manifest no `input_names`: it is
//! written byte for byte as before they existed.
//!
//! Loading checks the magic, the version, the header against the manifest,
//! the length the header implies, the CRC, and every window's frame and run
//! index, so a damaged or cut file is a [`WindowError::Corrupt`] naming
//! what is wrong, never a panic.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::split::Splits;
use crate::window_error::WindowError;
use crate::window_set::{Counts, RunSummary, Window, WindowSet};
use pia_window::{InputNormalisation, Normalisation};
use pia_window::{N_SCALARS, SCALAR_FEATURES, Split, WINDOW_INDEX_BYTES, WindowConfig};

/// Version of the on-disk window layout (manifest and binary file): the
/// contract's own [`pia_window::LAYOUT_VERSION`]. A set of another version is
/// refused by [`WindowSet::load`]: rebuild it.
pub use pia_window::LAYOUT_VERSION;

/// File name of the manifest in a window set's folder.
pub const MANIFEST_FILE: &str = "manifest.json";

pub use pia_window::DATASET_MANIFEST_FILE;

/// File name of the binary frames and windows in a window set's folder.
pub const BINARY_FILE: &str = "windows.bin";

/// File name of the optional inputs of a set that has them, beside [`BINARY_FILE`].
pub const INPUTS_FILE: &str = "inputs.bin";

const MAGIC: [u8; 8] = *b"PIAWIN\0\n";
const INPUTS_MAGIC: [u8; 8] = *b"PIAINP\0\n";
const INPUTS_HEADER_BYTES: usize = 8 + 4 + 4 + 8;
const HEADER_BYTES: usize = 8 + 4 + 4 * 5 + 8 * 2;

/// How the maps are indexed, written into the manifest for readers.
pub const MAP_INDEX_DOC: &str = "cell ix * map_cells + iy; ix along the robot's heading (x forward, 0 = map_cells/2 cells behind), \
     iy to its left (0 = map_cells/2 cells to its right); bit-packed, cell i = byte i/8, bit i%8; 1 = occupied";

/// Memory a window set takes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MemoryUse {
    /// Bytes per stored frame (packed map + scalars).
    pub frame_bytes: u64,
    /// Bytes per window besides its frames (index entry + targets).
    pub window_bytes: u64,
    /// Frames stored.
    pub frames: u64,
    /// Windows.
    pub windows: u64,
    /// `frames × frame_bytes + windows × window_bytes`.
    pub total_bytes: u64,
}

/// `manifest.json` of a window set: what it holds, how it was made, and the
/// statistics a trainer needs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WindowManifest {
    /// [`LAYOUT_VERSION`] of the writer.
    pub layout_version: u32,
    /// `pia-windows`.
    pub format: String,
    /// The binary file, relative to the manifest ([`BINARY_FILE`]).
    pub binary_file: String,
    /// Its size (bytes).
    pub binary_bytes: u64,
    /// The config the windows were built with (an absent `target_frame` is `own`:
    /// [`pia_window::deserialize_stored`]).
    #[serde(deserialize_with = "pia_window::deserialize_stored")]
    pub config: WindowConfig,
    /// The scalar features, in order.
    pub scalar_features: Vec<String>,
    /// How the map cells are indexed.
    pub map_index: String,
    /// Normalisation statistics (training split), if any.
    pub normalisation: Option<Normalisation>,
    /// The optional inputs of each frame, in order, in [`INPUTS_FILE`] (none: no file).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub input_names: Vec<String>,
    /// The optional inputs' statistics (training split).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub input_normalisation: Option<InputNormalisation>,
    /// The volunteers of each split.
    pub splits: Splits,
    /// Every run (or imported file).
    pub runs: Vec<RunSummary>,
    /// The counts.
    pub counts: Counts,
    /// Memory per window, amortised over the shared frames (bytes).
    pub bytes_per_window: f64,
    /// Memory in detail.
    pub memory: MemoryUse,
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> WindowError + '_ {
    move |source| WindowError::Io { path: path.to_owned(), source }
}

/// Reads the manifest of the window set in `dir`, checking its layout version first.
///
/// # Errors
/// [`WindowError::Io`], [`WindowError::Json`], [`WindowError::LayoutVersion`].
pub fn read_manifest(dir: &Path) -> Result<WindowManifest, WindowError> {
    let path = dir.join(MANIFEST_FILE);
    let text = pia_files::read(&path, pia_files::Kind::Document)?;
    parse_manifest(&text, path)
}

fn parse_manifest(text: &[u8], path: PathBuf) -> Result<WindowManifest, WindowError> {
    let value: serde_json::Value =
        serde_json::from_slice(text).map_err(|source| WindowError::Json { path: path.clone(), source })?;
    let found = value.get("layout_version").and_then(serde_json::Value::as_u64);
    if found != Some(u64::from(LAYOUT_VERSION)) {
        return Err(WindowError::LayoutVersion { path, found: found.unwrap_or(0), expected: LAYOUT_VERSION });
    }
    serde_json::from_value(value).map_err(|source| WindowError::Json { path, source })
}

/// A little-endian reader over a byte slice that reports the field it failed on.
struct Cursor<'a> {
    bytes: &'a [u8],
    pos: usize,
    path: &'a Path,
}

impl<'a> Cursor<'a> {
    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], WindowError> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.bytes.len()).ok_or_else(|| WindowError::Corrupt {
            path: self.path.to_owned(),
            detail: format!("the file ends at byte {} inside the {what}", self.bytes.len()),
        })?;
        let s = &self.bytes[self.pos..end];
        self.pos = end;
        Ok(s)
    }

    fn u32(&mut self, what: &str) -> Result<u32, WindowError> {
        let b = self.take(4, what)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }

    fn u64(&mut self, what: &str) -> Result<u64, WindowError> {
        let b = self.take(8, what)?;
        let mut a = [0u8; 8];
        a.copy_from_slice(b);
        Ok(u64::from_le_bytes(a))
    }

    fn f32s(&mut self, n: usize, what: &str) -> Result<Vec<f32>, WindowError> {
        let bytes = n.checked_mul(4).ok_or_else(|| corrupt(self.path, format!("{what}: {n} values overflow")))?;
        let b = self.take(bytes, what)?;
        Ok(b.chunks_exact(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect())
    }
}

fn corrupt(path: &Path, detail: String) -> WindowError {
    WindowError::Corrupt { path: path.to_owned(), detail }
}

impl WindowSet {
    /// The manifest of this set (as [`save`](WindowSet::save) writes it).
    pub fn manifest(&self) -> WindowManifest {
        WindowManifest {
            layout_version: LAYOUT_VERSION,
            format: "pia-windows".into(),
            binary_file: BINARY_FILE.into(),
            binary_bytes: self.binary_len() as u64,
            config: self.config.clone(),
            scalar_features: SCALAR_FEATURES.iter().map(|s| (*s).to_owned()).collect(),
            map_index: MAP_INDEX_DOC.into(),
            normalisation: self.normalisation.clone(),
            input_names: pia_window::input_names(&self.config.inputs).into_iter().map(str::to_owned).collect(),
            input_normalisation: self.input_normalisation.clone(),
            splits: self.splits.clone(),
            runs: self.runs.clone(),
            counts: self.counts(),
            bytes_per_window: self.bytes_per_window(),
            memory: MemoryUse {
                frame_bytes: self.config.frame_bytes() as u64,
                window_bytes: self.config.window_bytes() as u64,
                frames: self.scalars.len() as u64,
                windows: self.windows.len() as u64,
                total_bytes: self.memory_bytes(),
            },
        }
    }

    fn binary_len(&self) -> usize {
        let (f, w) = (self.scalars.len(), self.windows.len());
        HEADER_BYTES
            + f * self.config.map_bytes()
            + f * N_SCALARS * 4
            + w * WINDOW_INDEX_BYTES
            + 2 * w * self.config.future * 2 * 4
            + 4
    }

    /// The bytes of `windows.bin`.
    pub(crate) fn to_binary(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(self.binary_len());
        let c = &self.config;
        out.extend_from_slice(&MAGIC);
        for v in [LAYOUT_VERSION, c.past as u32, c.future as u32, c.map_cells as u32, c.map_bytes() as u32, N_SCALARS as u32] {
            out.extend_from_slice(&v.to_le_bytes());
        }
        out.extend_from_slice(&(self.scalars.len() as u64).to_le_bytes());
        out.extend_from_slice(&(self.windows.len() as u64).to_le_bytes());
        out.extend_from_slice(&self.maps);
        for s in &self.scalars {
            for v in s {
                out.extend_from_slice(&v.to_le_bytes());
            }
        }
        for w in &self.windows {
            out.extend_from_slice(&w.first_frame.to_le_bytes());
            out.extend_from_slice(&w.run.to_le_bytes());
            out.extend_from_slice(&[w.split.code(), 0, 0, 0]);
        }
        for v in self.future_force.iter().chain(&self.future_velocity) {
            out.extend_from_slice(&v.to_le_bytes());
        }
        let crc = crc32fast::hash(&out);
        out.extend_from_slice(&crc.to_le_bytes());
        out
    }

    /// The bytes of `inputs.bin` (see the module's documentation).
    pub(crate) fn inputs_binary(&self) -> Vec<u8> {
        let mut out = Vec::with_capacity(INPUTS_HEADER_BYTES + self.inputs.len() * 4 + 4);
        out.extend_from_slice(&INPUTS_MAGIC);
        out.extend_from_slice(&LAYOUT_VERSION.to_le_bytes());
        out.extend_from_slice(&(self.config.input_width() as u32).to_le_bytes());
        out.extend_from_slice(&(self.scalars.len() as u64).to_le_bytes());
        for v in &self.inputs {
            out.extend_from_slice(&v.to_le_bytes());
        }
        let crc = crc32fast::hash(&out);
        out.extend_from_slice(&crc.to_le_bytes());
        out
    }

    /// Writes the set into the folder `dir` (created if needed):
    /// [`MANIFEST_FILE`] and [`BINARY_FILE`] (and [`INPUTS_FILE`] for a set with optional
    /// inputs), replacing any set there.
    ///
    /// # Errors
    /// [`WindowError::Io`] naming the path.
    pub fn save(&self, dir: &Path) -> Result<(), WindowError> {
        std::fs::create_dir_all(dir).map_err(io(dir))?;
        let bin = dir.join(BINARY_FILE);
        std::fs::write(&bin, self.to_binary()).map_err(io(&bin))?;
        let inputs = dir.join(INPUTS_FILE);
        if self.config.input_width() > 0 {
            std::fs::write(&inputs, self.inputs_binary()).map_err(io(&inputs))?;
        } else if inputs.exists() {
            std::fs::remove_file(&inputs).map_err(io(&inputs))?;
        }
        let path = dir.join(MANIFEST_FILE);
        let text =
            serde_json::to_string_pretty(&self.manifest()).map_err(|source| WindowError::Json { path: path.clone(), source })?;
        std::fs::write(&path, text + "\n").map_err(io(&path))
    }

    /// Reads the set [`save`](WindowSet::save) wrote into `dir`.
    ///
    /// # Errors
    /// [`WindowError::LayoutVersion`] naming both versions for a set of
    /// another version; [`WindowError::Corrupt`] for a damaged, cut or
    /// inconsistent binary file; [`WindowError::Io`], [`WindowError::Json`],
    /// [`WindowError::Config`].
    pub fn load(dir: &Path) -> Result<WindowSet, WindowError> {
        let manifest = read_manifest(dir)?;
        manifest.config.validate()?;
        let path: PathBuf = dir.join(&manifest.binary_file);
        let bytes = pia_files::read(&path, pia_files::Kind::Recording)?;
        let mut set = WindowSet::from_binary(&bytes, &path, manifest.clone())?;
        if set.config.input_width() > 0 {
            let path = dir.join(INPUTS_FILE);
            let bytes = pia_files::read(&path, pia_files::Kind::Recording)?;
            set.read_inputs(&bytes, &path, &manifest)?;
        }
        Ok(set)
    }

    /// Reads `inputs.bin`'s bytes into the set, checked against the manifest and the
    /// frames already read.
    fn read_inputs(&mut self, bytes: &[u8], path: &Path, m: &WindowManifest) -> Result<(), WindowError> {
        let bad = |detail: String| corrupt(path, detail);
        let width = self.config.input_width();
        let names: Vec<&str> = pia_window::input_names(&self.config.inputs);
        if m.input_names.iter().map(String::as_str).ne(names.iter().copied()) {
            return Err(bad(format!("the manifest names the inputs {:?}, its config's groups give {names:?}", m.input_names)));
        }
        if !m.input_normalisation.as_ref().is_none_or(|n| n.is_valid_for(width)) {
            return Err(bad(format!("the manifest's input normalisation is not {width} finite means and positive deviations")));
        }
        let mut cur = Cursor { bytes, pos: 0, path };
        if cur.take(8, "magic")? != INPUTS_MAGIC {
            return Err(bad("it does not start with the magic PIAINP (not a pia inputs file)".into()));
        }
        let (version, w, frames) = (cur.u32("header")?, cur.u32("header")?, cur.u64("header")?);
        if version != LAYOUT_VERSION {
            return Err(WindowError::LayoutVersion {
                path: path.to_owned(),
                found: u64::from(version),
                expected: LAYOUT_VERSION,
            });
        }
        if w as usize != width || frames != self.scalars.len() as u64 {
            return Err(bad(format!("{w} inputs × {frames} frames, the set has {width} × {}", self.scalars.len())));
        }
        let want_len = INPUTS_HEADER_BYTES as u128 + u128::from(frames) * width as u128 * 4 + 4;
        if want_len != bytes.len() as u128 {
            return Err(bad(format!("{} bytes, but its header needs {want_len}", bytes.len())));
        }
        let body = bytes.len() - 4;
        let saved = u32::from_le_bytes([bytes[body], bytes[body + 1], bytes[body + 2], bytes[body + 3]]);
        if saved != crc32fast::hash(&bytes[..body]) {
            return Err(bad("CRC mismatch: the file was changed or damaged".into()));
        }
        self.inputs = cur.f32s(frames as usize * width, "inputs")?;
        self.input_normalisation = m.input_normalisation.clone();
        Ok(())
    }

    /// The loader on bytes in memory: a manifest's JSON and its `windows.bin`, checked as
    /// [`load`](WindowSet::load) checks them (errors name `windows.bin`).
    ///
    /// # Errors
    /// As [`WindowSet::load`].
    pub fn from_bytes(manifest: &[u8], binary: &[u8]) -> Result<WindowSet, WindowError> {
        WindowSet::from_bytes_with_inputs(manifest, binary, None)
    }

    /// [`from_bytes`](WindowSet::from_bytes) with the set's `inputs.bin` too, for a set
    /// with optional inputs (errors name the file at fault).
    ///
    /// # Errors
    /// As [`WindowSet::load`]; [`WindowError::Corrupt`] for a set with inputs given none,
    /// or inputs given for a set without them.
    pub fn from_bytes_with_inputs(manifest: &[u8], binary: &[u8], inputs: Option<&[u8]>) -> Result<WindowSet, WindowError> {
        let m = parse_manifest(manifest, PathBuf::from(MANIFEST_FILE))?;
        m.config.validate()?;
        match (m.config.input_width(), inputs) {
            (0, None) => WindowSet::from_binary(binary, Path::new(BINARY_FILE), m),
            (0, Some(_)) => Err(corrupt(
                Path::new(INPUTS_FILE),
                "given, but the manifest's config names no optional inputs: it is another set's".into(),
            )),
            (_, None) => Err(corrupt(
                Path::new(MANIFEST_FILE),
                format!("a set with optional inputs has its {INPUTS_FILE} beside it: load it from its folder"),
            )),
            (_, Some(inputs)) => {
                let mut set = WindowSet::from_binary(binary, Path::new(BINARY_FILE), m.clone())?;
                set.read_inputs(inputs, Path::new(INPUTS_FILE), &m)?;
                Ok(set)
            }
        }
    }

    fn from_binary(bytes: &[u8], path: &Path, m: WindowManifest) -> Result<WindowSet, WindowError> {
        let bad = |detail: String| corrupt(path, detail);
        let mut cur = Cursor { bytes, pos: 0, path };
        if cur.take(8, "magic")? != MAGIC {
            return Err(bad("it does not start with the magic PIAWIN (not a pia window file)".into()));
        }
        let version = cur.u32("header")?;
        if version != LAYOUT_VERSION {
            return Err(WindowError::LayoutVersion {
                path: path.to_owned(),
                found: u64::from(version),
                expected: LAYOUT_VERSION,
            });
        }
        let c = &m.config;
        let header = [cur.u32("header")?, cur.u32("header")?, cur.u32("header")?, cur.u32("header")?, cur.u32("header")?];
        let expected = [c.past, c.future, c.map_cells, c.map_bytes(), N_SCALARS].map(|v| v as u64);
        let names = ["past", "future", "map_cells", "map_bytes", "scalars"];
        for ((name, got), want) in names.iter().zip(header).zip(expected) {
            if u64::from(got) != want {
                return Err(bad(format!("header {name} = {got}, the manifest's config says {want}")));
            }
        }
        let (frames, windows) = (cur.u64("header")?, cur.u64("header")?);
        if windows != m.counts.windows || frames != m.counts.frames_stored {
            return Err(bad(format!(
                "{frames} frames and {windows} windows, the manifest says {} and {}",
                m.counts.frames_stored, m.counts.windows
            )));
        }
        let (f, w) = (u128::from(frames), u128::from(windows));
        let want_len = HEADER_BYTES as u128
            + f * (c.map_bytes() + N_SCALARS * 4) as u128
            + w * (WINDOW_INDEX_BYTES + 2 * c.future * 2 * 4) as u128
            + 4;
        if want_len != bytes.len() as u128 {
            return Err(bad(format!(
                "{} bytes, but its header ({frames} frames, {windows} windows) needs {want_len}{}",
                bytes.len(),
                if (bytes.len() as u128) < want_len { " (truncated)" } else { "" }
            )));
        }
        let body = bytes.len() - 4;
        let saved = u32::from_le_bytes([bytes[body], bytes[body + 1], bytes[body + 2], bytes[body + 3]]);
        let computed = crc32fast::hash(&bytes[..body]);
        if saved != computed {
            return Err(bad(format!(
                "CRC mismatch (saved {saved:08x}, computed {computed:08x}): the file was changed or damaged"
            )));
        }
        // The length check bounds every count below by the file's size.
        let (frames, windows) = (frames as usize, windows as usize);
        let maps = cur.take(frames * c.map_bytes(), "maps")?.to_vec();
        let flat = cur.f32s(frames * N_SCALARS, "scalars")?;
        let scalars: Vec<[f32; N_SCALARS]> = flat.chunks_exact(N_SCALARS).map(|s| std::array::from_fn(|j| s[j])).collect();
        let mut index = Vec::with_capacity(windows);
        for i in 0..windows {
            let (first_frame, run) = (cur.u32("windows")?, cur.u32("windows")?);
            let tail = cur.take(4, "windows")?;
            let split = Split::from_code(tail[0]).ok_or_else(|| bad(format!("window {i} has split code {}", tail[0])))?;
            if first_frame as usize + c.past > frames {
                return Err(bad(format!(
                    "window {i} starts at frame {first_frame}; {} past frames pass the {frames} frames",
                    c.past
                )));
            }
            let r = m
                .runs
                .get(run as usize)
                .ok_or_else(|| bad(format!("window {i} names run {run}; the manifest lists {}", m.runs.len())))?;
            if r.split != split {
                return Err(bad(format!("window {i} is in the {split} split, its run {} in {}", r.file, r.split)));
            }
            index.push(Window { first_frame, run, split });
        }
        let n = windows * c.future * 2;
        let future_force = cur.f32s(n, "future force")?;
        let future_velocity = cur.f32s(n, "future velocity")?;
        Ok(WindowSet {
            config: m.config,
            maps,
            scalars,
            windows: index,
            future_force,
            future_velocity,
            runs: m.runs,
            splits: m.splits,
            normalisation: m.normalisation,
            inputs: Vec::new(),
            input_normalisation: None,
        })
    }
}
