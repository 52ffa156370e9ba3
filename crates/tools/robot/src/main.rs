//! `pia-robot`: the controller and the predictor service for a robot's computer, built
//! with no simulator and no recording format (`pia-robot --help`).

use std::process::ExitCode;

use clap::Parser;

/// The robot's own processes of pia: `control` (the controller) and `serve` (the
/// predictor service), the same commands as `pia control` and `pia serve`.
#[derive(Debug, Parser)]
#[command(name = "pia-robot", version)]
struct Cli {
    /// More log output: -v info, -vv debug, -vvv trace (default: warnings; `PIA_LOG` overrides).
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    verbose: u8,
    #[command(subcommand)]
    command: pia_robot::RobotCommand,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let default = ["warn", "info", "debug", "trace"][usize::from(cli.verbose.min(3))];
    let filter =
        tracing_subscriber::EnvFilter::try_from_env("PIA_LOG").unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(default));
    tracing_subscriber::fmt().with_env_filter(filter).with_writer(std::io::stderr).with_target(false).init();
    match cli.command.run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            use std::io::Write as _;
            let _ = writeln!(std::io::stderr().lock(), "error: {e}");
            ExitCode::FAILURE
        }
    }
}
