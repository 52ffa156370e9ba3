//! `pia step`: one PIA cycle on one situation read from JSON ([`pia_control::Step`]).

use std::path::Path;

use anyhow::{Context, Result};
use pia_forcemodel::{Controller, Diagnostics, Params};

/// Parses, validates and runs one step from a JSON file.
pub fn run_file(path: &Path, params: Params) -> Result<Diagnostics> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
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
