//! `pia simulate`: a seeded cohort of simulated volunteers through a scenario
//! ([`pia_experiments::cohort`]), with a progress bar.

use anyhow::Result;
pub use pia_experiments::cohort::{Manifest, SimConfig, SimulateJob, run_seed};

/// Records the cohort `job` asks for, showing a progress bar on the terminal.
pub fn simulate(job: &SimulateJob) -> Result<Manifest> {
    let bar = crate::progress((job.volunteers * job.runs) as u64, "simulating runs");
    let result = pia_experiments::cohort::simulate(job, &|row| {
        bar.set_message(format!("{} {} {}", row.volunteer, row.run, row.outcome));
        bar.inc(1);
    });
    bar.finish_and_clear();
    Ok(result?)
}
