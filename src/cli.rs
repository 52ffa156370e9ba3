//! Command-line flags (stage one: raw flags) and their dispatch.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use pia_forcemodel::Params;

/// pia — a robot partner, not a tool, for carrying an object together with a person.
///
/// Implements the Perception–Intention–Action cycle (Domínguez-Vidal & Sanfeliu):
/// a social-force model of the environment, the human's implicit and explicit
/// intention, situation awareness and a PD controller to velocity commands.
#[derive(Debug, Parser)]
#[command(name = "pia", version, about, long_about)]
pub struct Cli {
    /// More log output on stderr (-v info, -vv debug, -vvv trace). PIA_LOG overrides (e.g. PIA_LOG=pia=debug).
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    pub verbose: u8,
    /// What to do.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run one PIA cycle on one situation and print every intermediate quantity as JSON.
    ///
    /// The input is a JSON file (see examples/step/ and the README for every key).
    /// SI units, world frame, angles in radians unless a key says `_deg`. On bad
    /// input, an error naming the field goes to stderr, nothing to stdout, and the
    /// exit code is 1.
    Step {
        /// The situation: a JSON file with `robot`, `goal`, and `obstacles`, `scan` or `map`.
        #[arg(long, value_name = "FILE")]
        input: PathBuf,
        /// Parameters as TOML; missing keys take the paper's defaults (see `pia params`).
        #[arg(long, value_name = "FILE")]
        config: Option<PathBuf>,
        /// Print compact JSON on one line instead of pretty-printed.
        #[arg(long)]
        compact: bool,
    },
    /// Simulate a cohort of volunteers through a scenario: one ROS 2 MCAP per run and manifest.json.
    ///
    /// Runs in parallel across cores; the same arguments give the same files.
    Simulate {
        /// Scenario: 1–6 (the paper's Fig. 7), exp1–exp6, or a scenario file.
        #[arg(long, default_value = "6")]
        scenario: String,
        /// Number of simulated volunteers in the cohort.
        #[arg(long, default_value_t = 13)]
        volunteers: usize,
        /// Runs per volunteer.
        #[arg(long, default_value_t = 3)]
        runs: usize,
        /// Seed of the cohort and of every run.
        #[arg(long, default_value_t = 7)]
        seed: u64,
        /// Buttons and robot role: paper (the scenario's own condition), baseline, buttons, leader, follower.
        #[arg(long, default_value = "paper")]
        condition: String,
        /// Output folder (created); MCAPs, manifest.json, config.toml and cohort.json go there.
        #[arg(long, default_value = "data")]
        out: PathBuf,
        /// Worker threads (default: the number of cores).
        #[arg(long)]
        jobs: Option<usize>,
        /// Simulation config as TOML: [episode] (force model, sensors, pair) and [trait_ranges].
        #[arg(long, value_name = "FILE")]
        config: Option<PathBuf>,
    },
    /// Summarise a run file: topics, counts, rates, duration, metadata, outcome.
    Inspect {
        /// The run (MCAP).
        run: PathBuf,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Plot a run: the map with both agents' trajectories, signs and button presses, and the human force over time.
    Plot {
        /// The run (MCAP).
        run: PathBuf,
        /// The PNG to write.
        #[arg(long, value_name = "FILE", default_value = "run.png")]
        out: PathBuf,
    },
    /// Print the parameters (the paper's defaults, or FILE's values) as TOML.
    Params {
        /// A TOML file to validate and print with every default filled in.
        #[arg(long, value_name = "FILE")]
        config: Option<PathBuf>,
    },
}

/// Loads and validates a parameter file, or the defaults.
pub fn load_params(path: Option<&PathBuf>) -> Result<Params> {
    match path {
        None => Ok(Params::default()),
        Some(p) => {
            let text = std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
            Params::from_toml_str(&text).with_context(|| format!("in {}", p.display()))
        }
    }
}

/// Runs a parsed command line.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Step { input, config, compact } => {
            let params = load_params(config.as_ref())?;
            let out = crate::step::run_file(&input, params)?;
            let text = if compact { serde_json::to_string(&out)? } else { serde_json::to_string_pretty(&out)? };
            println!("{text}");
            Ok(())
        }
        Command::Simulate { scenario, volunteers, runs, seed, condition, out, jobs, config } => {
            let job = crate::simulate::SimulateJob {
                scenario: pia_sim::Scenario::load(&scenario)?,
                volunteers,
                runs,
                seed,
                condition: condition.parse()?,
                out: out.clone(),
                jobs: jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())),
                config: crate::simulate::SimConfig::load(config.as_deref())?,
                progress: true,
            };
            let started = std::time::Instant::now();
            let m = crate::simulate::simulate(&job)?;
            let wall = started.elapsed().as_secs_f64();
            let goals = m.runs.iter().filter(|r| r.outcome == "goal").count();
            let sim_s: f64 = m.runs.iter().map(|r| r.duration_s).sum();
            println!(
                "{} runs of {} ({} reached the goal) in {:.1} s wall ({:.0}× real time): {}",
                m.runs.len(),
                m.scenario,
                goals,
                wall,
                sim_s / wall.max(1e-9),
                out.join("manifest.json").display()
            );
            Ok(())
        }
        Command::Inspect { run, json } => {
            let i = crate::inspect::inspect(&run)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&i)?);
            } else {
                print!("{}", crate::inspect::render(&i));
            }
            Ok(())
        }
        Command::Plot { run, out } => {
            let s = crate::plot::plot_run(&run, &out)?;
            println!("{}: {s:?}", out.display());
            Ok(())
        }
        Command::Params { config } => {
            let params = load_params(config.as_ref())?;
            print!("{}", params.to_toml_string()?);
            Ok(())
        }
    }
}
