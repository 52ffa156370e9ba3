//! The targets whose input is a file or a folder (a rosbag2 bag, an SQLite database, an
//! HDF5 file, a log sheet, a TOML config, a model artifact) and the predictor's query.
//!
//! A folder's input is packed: entries of `[name length: u8][name][data length: u32
//! LE][data]`, written into a fresh folder per input (names reduced to `[A-Za-z0-9._-]`,
//! so nothing is written outside it). [`pack`] makes a seed from a folder.

use std::cell::RefCell;
use std::path::{Path, PathBuf};

/// A folder of this thread's own, emptied before each input, removed when the thread ends.
struct Scratch(PathBuf);

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Where the scratch folders go: memory (`/dev/shm`) where the machine has it, else the
/// temporary folder.
fn scratch_root() -> PathBuf {
    let shm = Path::new("/dev/shm");
    if shm.is_dir() { shm.to_owned() } else { std::env::temp_dir() }
}

thread_local! {
    static SCRATCH: Scratch = Scratch(scratch_root().join(format!(
        "pia-fuzz-{}-{:?}",
        std::process::id(),
        std::thread::current().id()
    ).replace(['(', ')'], "")));
    static SERVICE: RefCell<Option<pia_inference::Service>> = const { RefCell::new(None) };
}

/// This thread's scratch folder, emptied.
fn scratch() -> Result<PathBuf, String> {
    let dir = SCRATCH.with(|s| s.0.clone());
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).map_err(|e| format!("the fuzzer's scratch folder {}: {e}", dir.display()))?;
    Ok(dir)
}

/// Writes `data` as the file `name` in a fresh scratch folder.
fn one_file(name: &str, data: &[u8]) -> Result<PathBuf, String> {
    let path = scratch()?.join(name);
    std::fs::write(&path, data).map_err(|e| format!("writing {}: {e}", path.display()))?;
    Ok(path)
}

/// A packed folder's entries (as many as parse; a cut entry keeps what it has).
pub fn unpack(mut data: &[u8]) -> Vec<(String, &[u8])> {
    let mut out = Vec::new();
    while let Some((&n, rest)) = data.split_first() {
        let Some((name, rest)) = rest.split_at_checked(usize::from(n)) else { break };
        let Some((len, rest)) = rest.split_first_chunk::<4>() else { break };
        let len = (u32::from_le_bytes(*len) as usize).min(rest.len());
        let (body, rest) = rest.split_at(len);
        let mut name: String =
            String::from_utf8_lossy(name).chars().filter(|c| c.is_ascii_alphanumeric() || "._-".contains(*c)).collect();
        if name.is_empty() || name.chars().all(|c| c == '.') {
            name = format!("f{}", out.len());
        }
        out.push((name, body));
        data = rest;
    }
    out
}

/// A folder's files packed as one input (the seeds of the folder targets).
///
/// # Errors
/// The folder or a file cannot be read, or a name is over 255 bytes.
pub fn pack(dir: &Path) -> std::io::Result<Vec<u8>> {
    let mut paths: Vec<PathBuf> = std::fs::read_dir(dir)?.filter_map(Result::ok).map(|e| e.path()).collect();
    paths.sort();
    let mut out = Vec::new();
    for p in paths.iter().filter(|p| p.is_file()) {
        let name = p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let n = u8::try_from(name.len()).map_err(|_| std::io::Error::other(format!("{name}: name too long")))?;
        let data = std::fs::read(p)?;
        out.push(n);
        out.extend_from_slice(name.as_bytes());
        out.extend_from_slice(&u32::try_from(data.len()).map_err(std::io::Error::other)?.to_le_bytes());
        out.extend_from_slice(&data);
    }
    Ok(out)
}

/// Writes a packed folder into a fresh scratch folder.
fn folder(data: &[u8]) -> Result<PathBuf, String> {
    let dir = scratch()?;
    unpack_into(&dir, data).map_err(|e| format!("writing into {}: {e}", dir.display()))?;
    Ok(dir)
}

/// Writes a packed folder's entries ([`unpack`]) as files into `dir`.
///
/// # Errors
/// A file cannot be written.
pub fn unpack_into(dir: &Path, data: &[u8]) -> std::io::Result<()> {
    unpack(data).into_iter().try_for_each(|(name, body)| std::fs::write(dir.join(name), body))
}

/// A recording that opens answers every message (decoded or a named error).
fn read_recording(path: &Path) -> Result<(), String> {
    match pia_recordings::RunReader::open(path) {
        Ok(run) => crate::every_message_answers(&run),
        Err(_) => Ok(()),
    }
}

/// A rosbag2 folder: `metadata.yaml` and its splits (MCAP or sqlite3, either compressed).
pub(crate) fn bag(data: &[u8]) -> Result<(), String> {
    read_recording(&folder(data)?)
}

/// A bare sqlite3 storage file (`.db3`).
pub(crate) fn sqlite(data: &[u8]) -> Result<(), String> {
    read_recording(&one_file("run.db3", data)?)
}

/// The public dataset's HDF5 layout, imported into windows; a set that imports answers its windows.
pub(crate) fn h5(data: &[u8]) -> Result<(), String> {
    h5_imported_windows(data).map(|_| ())
}

/// The windows an HDF5 input imports into, each answered (0 for a file the importer
/// refuses with an error; `Err` only for a window that does not answer).
///
/// # Errors
/// The scratch file not written, or a window of an imported set that does not answer.
pub fn h5_imported_windows(data: &[u8]) -> Result<usize, String> {
    let path = one_file("public.h5", data)?;
    // The public files' targets are each in its own tick's frame (the default, at t, is refused).
    let cfg = pia_dataset::WindowConfig { target_frame: pia_dataset::TargetFrame::Own, ..Default::default() };
    let Ok(set) = pia_dataset::import_h5(&path, pia_dataset::Split::Train, &cfg) else { return Ok(0) };
    for w in 0..set.len().min(16) {
        set.raw_past_scalars(w).map_err(|e| format!("window {w} of an imported set: {e}"))?;
    }
    Ok(set.len())
}

/// A lab's log sheet (CSV), beside two (empty) recordings its rows may name.
pub(crate) fn sheet(data: &[u8]) -> Result<(), String> {
    let path = one_file("sheet.csv", data)?;
    for name in ["run1.mcap", "run2.mcap"] {
        std::fs::write(path.with_file_name(name), b"").map_err(|e| format!("writing {name}: {e}"))?;
    }
    let _ = pia_dataset::Sheet::read(&path);
    Ok(())
}

/// A TOML config, the first byte choosing which: force-model parameters, a scenario's
/// map, a scenario, a window config, topics, an A/B plan, a cohort's simulation config, a
/// controller's config.
pub(crate) fn config(data: &[u8]) -> Result<(), String> {
    let Some((&kind, text)) = data.split_first() else { return Ok(()) };
    let Ok(text) = std::str::from_utf8(text) else { return Ok(()) };
    let _ = parse_config(kind, text)?;
    Ok(())
}

/// Parses and validates `text` as config `kind` (see [`config`]): `Ok(Err(reason))` for a
/// config refused; `Err` only when the fuzzer itself cannot run.
///
/// # Errors
/// The scratch folder cannot be written (the cohort config is read from a file).
pub fn parse_config(kind: u8, text: &str) -> Result<Result<(), String>, String> {
    let e = |e: &dyn std::fmt::Display| e.to_string();
    Ok(match kind % 8 {
        0 => pia_forcemodel::Params::from_toml_str(text).map(drop).map_err(|x| e(&x)),
        1 => pia_forcemodel::Map::from_toml_str(text).map(drop).map_err(|x| e(&x)),
        2 => pia_sim::Scenario::from_toml_str(text).map(drop).map_err(|x| e(&x)),
        3 => toml::from_str::<pia_dataset::WindowConfig>(text).map_err(|x| e(&x)).and_then(|c| c.validate().map_err(|x| e(&x))),
        4 => toml::from_str::<pia_msgs::Topics>(text).map(drop).map_err(|x| e(&x)),
        5 => pia_experiments::Plan::from_toml_str(text, "fuzz").map(drop).map_err(|x| e(&x)),
        6 => {
            let path = one_file("cohort.toml", text.as_bytes())?;
            pia_experiments::cohort::SimConfig::load(Some(&path)).map(drop).map_err(|x| e(&x))
        }
        _ => pia_control::ControlConfig::from_toml_str(text).map(drop).map_err(|x| e(&x)),
    })
}

/// A model artifact folder (`artifact.json`, `model_config.json`, `model.bpk`,
/// `linear.json`): it loads or is a named error, never an abort on a forged size.
pub(crate) fn model(data: &[u8]) -> Result<(), String> {
    let dir = folder(data)?;
    let _ = pia_model::Artifact::load(&dir, pia_dataset::LAYOUT_VERSION, &burn::tensor::Device::flex());
    Ok(())
}

/// The predictor service's query (`pia/predict`'s payload) on an untrained model: a
/// window it answers gives a finite prediction of the contract's horizon.
pub(crate) fn query(data: &[u8]) -> Result<(), String> {
    SERVICE.with(|cell| {
        let mut slot = cell.borrow_mut();
        if slot.is_none() {
            let device = burn::tensor::Device::flex();
            let artifact =
                pia_model::Artifact::untrained(pia_model::CnnLstmConfig::new(), "fuzz", pia_dataset::LAYOUT_VERSION, &device);
            let cfg = pia_dataset::WindowConfig::default();
            let svc = pia_inference::Service::new(artifact, cfg, pia_inference::ServiceConfig::default())
                .map_err(|e| format!("the fuzzer's service: {e}"))?;
            *slot = Some(svc);
        }
        let Some(svc) = slot.as_mut() else { return Ok(()) };
        let Ok(p) = svc.answer_query(data) else { return Ok(()) };
        let finite = p.force_x.iter().chain(&p.force_y).chain(&p.covariance_xx).chain(&p.covariance_yy).all(|v| v.is_finite());
        if p.force_x.len() != pia_window::HORIZON || !finite {
            return Err(format!("an answered query's prediction: {} steps, finite: {finite}", p.force_x.len()));
        }
        Ok(())
    })
}
