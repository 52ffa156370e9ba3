//! `pia simulate`: a seeded cohort of simulated volunteers through a scenario
//! ([`pia_experiments::cohort`]), with a progress bar.

use anyhow::Result;
use indicatif::{ProgressBar, ProgressStyle};
pub use pia_experiments::cohort::{Manifest, SimConfig, SimulateJob, run_seed};

/// Records the cohort `job` asks for, showing a progress bar on the terminal.
pub fn simulate(job: &SimulateJob) -> Result<Manifest> {
    let bar = ProgressBar::new((job.volunteers * job.runs) as u64);
    bar.set_style(
        ProgressStyle::with_template("{spinner} simulating [{bar:30}] {pos}/{len} runs {elapsed} (eta {eta}) {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let result = pia_experiments::cohort::simulate(job, &|row| {
        bar.set_message(format!("{} {} {}", row.volunteer, row.run, row.outcome));
        bar.inc(1);
    });
    bar.finish_and_clear();
    Ok(result?)
}
