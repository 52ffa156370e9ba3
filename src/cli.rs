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
        Command::Params { config } => {
            let params = load_params(config.as_ref())?;
            print!("{}", params.to_toml_string()?);
            Ok(())
        }
    }
}
