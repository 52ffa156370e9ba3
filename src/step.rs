//! `pia step`: one PIA cycle on one situation read from JSON ([`pia_control::Step`]).

use std::path::Path;

use anyhow::{Context, Result};
use pia_forcemodel::{Controller, Diagnostics, Params};

/// Reads (a bounded regular file), validates and runs one step.
pub fn run_file(path: &Path, params: Params) -> Result<Diagnostics> {
    let step = pia_control::Step::read(path).with_context(|| format!("in {}", path.display()))?;
    let mut controller = Controller::new(params, step.map);
    let (_, diag) = controller.step(&step.inputs, step.dt_s);
    if let Some(stop) = &diag.stop {
        // The inputs were validated; a stop here is the adversarial rule, which is a result, not an error.
        tracing::info!(?stop, "controller commanded a stop");
    }
    Ok(diag)
}
