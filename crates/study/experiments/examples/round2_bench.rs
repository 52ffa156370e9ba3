//! Wall time of a plan in-process (default: `round2`, 18 volunteers × 4 conditions, the
//! predictor in the loop), then its report.
//!
//! `cargo run --release -p pia-experiments --example round2_bench -- [PLAN] [OUT] [MODEL]`
//! from the workspace root (the plan's `model = "model"` is relative to it; MODEL overrides it).

use std::path::PathBuf;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let plan_name = args.first().map_or("round2", String::as_str);
    let out = PathBuf::from(args.get(1).map_or("target-helper/round2-bench", String::as_str));
    let mut plan = pia_experiments::Plan::load(plan_name)?;
    if let Some(m) = args.get(2) {
        plan.model = m.clone();
    }
    let progress = |done: usize, total: usize| eprint!("\r{done}/{total} runs");
    let start = Instant::now();
    let res = pia_experiments::run_plan(&plan, &out, &pia_experiments::RunOptions { jobs: None, progress: Some(&progress) })?;
    let runs_s = start.elapsed().as_secs_f64();
    let report_start = Instant::now();
    pia_experiments::write_report(&res, &out)?;
    eprintln!();
    println!(
        "plan {}: {} runs in {runs_s:.2} s ({} threads); report in {:.2} s; out {}",
        plan.name,
        res.records.len(),
        std::thread::available_parallelism().map_or(1, |n| n.get()),
        report_start.elapsed().as_secs_f64(),
        out.display()
    );
    Ok(())
}
