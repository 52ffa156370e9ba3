//! `pia-fuzz`: runs the fuzz targets' mutational campaigns and writes what failed.

use std::path::PathBuf;
use std::time::Duration;

use anyhow::Result;
use clap::Parser;
use pia_fuzz::{Target, campaign, read_dir_files};

/// Fuzz pia's parsers of hostile input on the stable toolchain.
#[derive(Parser)]
#[command(version)]
struct Args {
    /// Targets to run (all if none).
    #[arg(long, value_enum)]
    target: Vec<Target>,
    /// Inputs per target at most.
    #[arg(long, default_value_t = 1_000_000)]
    execs: u64,
    /// Wall time per target at most [s].
    #[arg(long, default_value_t = 60.0)]
    seconds: f64,
    /// Seed of the mutations.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// The corpus folder (one sub-folder per target).
    #[arg(long, default_value = "crates/tools/fuzz/corpus")]
    corpus: PathBuf,
    /// Where failing inputs are written (one sub-folder per target).
    #[arg(long, default_value = "crates/tools/fuzz/crashes")]
    crashes: PathBuf,
    /// Also write each target's figures (inputs, wall time, seeds, failures) as JSON to this file.
    #[arg(long, value_name = "FILE")]
    json: Option<PathBuf>,
}

fn main() -> Result<()> {
    let a = Args::parse();
    let targets = if a.target.is_empty() { Target::ALL.to_vec() } else { a.target.clone() };
    let budget = Duration::try_from_secs_f64(a.seconds).map_err(|e| anyhow::anyhow!("--seconds {}: {e}", a.seconds))?;
    let mut failed = 0;
    let mut rows = Vec::new();
    for t in targets {
        let corpus = read_dir_files(&a.corpus.join(t.name()));
        let r = campaign(t, &corpus, a.execs, budget, a.seed);
        println!(
            "{:<7} {:>11} inputs in {:>7.1} s ({:>9.0}/s), {} seeds, {} failed",
            t.name(),
            r.execs,
            r.elapsed.as_secs_f64(),
            r.execs as f64 / r.elapsed.as_secs_f64().max(1e-9),
            corpus.len(),
            r.failed
        );
        for (i, f) in r.failures.iter().enumerate() {
            let dir = a.crashes.join(t.name());
            std::fs::create_dir_all(&dir)?;
            let path = dir.join(format!("seed{}-{i}.bin", a.seed));
            std::fs::write(&path, &f.input)?;
            println!("  {}: {}", path.display(), f.message);
        }
        failed += r.failed;
        rows.push(serde_json::json!({
            "target": t.name(),
            "inputs": r.execs,
            "wall_s": r.elapsed.as_secs_f64(),
            "inputs_per_s": r.execs as f64 / r.elapsed.as_secs_f64().max(1e-9),
            "seeds": corpus.len(),
            "failed": r.failed,
            "first_failures": r.failures.iter().map(|f| f.message.clone()).collect::<Vec<_>>(),
        }));
        if let Some(path) = &a.json {
            // Written after every target, so a campaign cut short keeps what it ran.
            let doc = serde_json::json!({"seed": a.seed, "execs_cap": a.execs, "seconds_cap": a.seconds, "targets": rows});
            std::fs::write(path, serde_json::to_string_pretty(&doc)?)?;
        }
    }
    anyhow::ensure!(failed == 0, "{failed} inputs failed");
    Ok(())
}
