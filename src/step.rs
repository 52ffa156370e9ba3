//! `pia step`: one PIA cycle on one situation read from JSON ([`pia_control::Step`]).

use std::path::Path;

use anyhow::{Context, Result};
use pia_forcemodel::{Controller, Diagnostics, Params};

/// Parses, validates and runs one step from a JSON file.
pub fn run_file(path: &Path, params: Params) -> Result<Diagnostics> {
    let text = read_document(path)?;
    let base = path.parent().unwrap_or_else(|| Path::new("."));
    run_str(&text, base, params).with_context(|| format!("in {}", path.display()))
}

/// Parses, validates and runs one step from JSON text; `base` resolves a relative `map` path.
pub fn run_str(text: &str, base: &Path, params: Params) -> Result<Diagnostics> {
    let step = pia_control::Step::parse(text, base)?;
    let mut controller = Controller::new(params, step.map);
    let (_, diag) = controller.step(&step.inputs, step.dt_s);
    if let Some(stop) = &diag.stop {
        // The inputs were validated; a stop here is the adversarial rule, which is a result, not an error.
        tracing::info!(?stop, "controller commanded a stop");
    }
    Ok(diag)
}

/// The most a situation document may hold [bytes] (a scan of the most beams is ~100 kB).
const MAX_DOCUMENT_BYTES: u64 = 16 << 20;

/// Reads a situation document: a regular file (a device or a pipe would read for ever) of
/// bounded size.
fn read_document(path: &Path) -> Result<String> {
    use std::io::Read as _;
    let meta = std::fs::metadata(path).with_context(|| format!("reading {}", path.display()))?;
    anyhow::ensure!(meta.is_file(), "{} is not a regular file (a folder, a device or a pipe)", path.display());
    anyhow::ensure!(
        meta.len() <= MAX_DOCUMENT_BYTES,
        "{} has {} bytes, more than the {MAX_DOCUMENT_BYTES} a situation document may have",
        path.display(),
        meta.len()
    );
    let mut text = String::new();
    std::fs::File::open(path)
        .and_then(|f| f.take(MAX_DOCUMENT_BYTES + 1).read_to_string(&mut text))
        .with_context(|| format!("reading {}", path.display()))?;
    anyhow::ensure!(text.len() as u64 <= MAX_DOCUMENT_BYTES, "{} grew while it was read", path.display());
    Ok(text)
}
