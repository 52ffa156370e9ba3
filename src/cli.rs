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
    /// The input is a JSON file (see examples/step/ and docs/step.md for every key).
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
        /// Buttons and robot role: paper (the scenario's own condition), baseline, buttons, leader,
        /// follower (predictor, both and ask need a model: `pia ab`).
        #[arg(long, value_enum, default_value_t = pia_sim::Condition::Paper)]
        condition: pia_sim::Condition,
        /// Output folder (created); MCAPs, manifest.json, config.toml and cohort.json go there.
        #[arg(long, default_value = "data")]
        out: PathBuf,
        /// Worker threads (default: the number of cores).
        #[arg(long)]
        jobs: Option<usize>,
        /// Simulation config as TOML: [episode] (force model, sensors, pair) and [trait_ranges].
        #[arg(long, value_name = "FILE")]
        config: Option<PathBuf>,
        /// Run the paper's controller exactly: [partnership] (the force filter, roles as states, the route yield, the sweep limit) and controller.approach_governor off.
        #[arg(long)]
        paper_strict: bool,
    },
    /// Summarise a run file: topics, counts, rates, duration, metadata, outcome.
    Inspect {
        /// The recording: an MCAP or sqlite3 (.db3) file, or a rosbag2 folder (metadata.yaml and its splits).
        run: PathBuf,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Plot a run: the map with both agents' trajectories, signs and button presses, and the human force over time.
    Plot {
        /// The recording: an MCAP or sqlite3 (.db3) file, or a rosbag2 folder (metadata.yaml and its splits).
        run: PathBuf,
        /// The PNG to write.
        #[arg(long, value_name = "FILE", default_value = "run.png")]
        out: PathBuf,
    },
    /// Write a recorded run's view to an MCAP: its topics, /map, and per tick /pia/scene and /pia/state, as `--view` shows them live (docs/foxglove/pia.json opens it).
    View(pia_view::ExportArgs),
    /// Training windows: build them from recorded runs, or import the public HDF5 dataset.
    Dataset {
        /// What to do with the windows.
        #[command(subcommand)]
        action: DatasetAction,
    },
    /// Train the CNN-LSTM intent predictor on a window folder (the epoch --keep names is the model).
    Train(crate::learn::TrainArgs),
    /// Leave-volunteers-out cross-validation of a training configuration: cv.json, cv.md and a figure.
    ///
    /// The volunteers are dealt into --folds folds; each fold is held out once per --seeds seed while a
    /// rotating block of the others validates (early stopping, the ridge's λ) and the rest train. Every
    /// predictor (CNN-LSTM, ridge, drift, persistence) is scored per held-out volunteer, each run weighted
    /// equally; skill = 1 − exp(mean ln(MAE/MAE_base)) with a bootstrap interval over volunteers. Finished
    /// folds are kept: rerunning the command resumes.
    Cv(crate::learn::CvArgs),
    /// Score the CNN-LSTM and the baselines per volunteer and horizon step: evaluation.json and figures.
    ///
    /// Each volunteer's runs are weighted equally; the skill against persistence, drift and the ridge is
    /// 1 − exp(mean over volunteers of ln(MAE/MAE_base)) with a 95 % bootstrap interval over volunteers
    /// and a Wilcoxon test; runs that reached the goal or not, and windows near a decision point or
    /// not, are scored apart. With --model, the model's own normalisation and ridge are used.
    Evaluate {
        /// The model artifact folder (omit with --baselines-only).
        #[arg(long, value_name = "DIR", required_unless_present = "baselines_only")]
        model: Option<PathBuf>,
        /// The windows folder.
        #[arg(long, value_name = "DIR")]
        data: PathBuf,
        /// Which windows to score: train, val, test, or all (a set the model never saw: a fresh
        /// cohort, a lab's recordings; needs --model, whose normalisation and baselines are used).
        #[arg(long, value_enum, default_value = "test")]
        split: pia_experiments::verdict::job::Selection,
        /// Output folder.
        #[arg(long, value_name = "DIR", default_value = "eval")]
        out: PathBuf,
        /// A prediction succeeds when its error norm is within this many newtons.
        #[arg(long, default_value_t = 2.0)]
        tolerance_n: f64,
        /// Evaluate only persistence and the linear baseline (no model needed).
        #[arg(long)]
        baselines_only: bool,
        /// Where Burn runs: the CPU, or an NVIDIA GPU in a build with the `cuda` feature.
        #[arg(long, value_enum, default_value_t = crate::learn::DeviceName::Cpu)]
        device: crate::learn::DeviceName,
    },
    /// The predictor service on Zenoh: per robot, the last 2 s of inputs in, a ForcePrediction out at each control tick.
    ///
    /// Subscribes `<robot>/{scan, wrist_right_ft, mobile_base_controller/odom, pia/env_force, pia/goal}`,
    /// publishes `<robot>/pia/prediction`, answers `pia/predict` queries (a JSON window), and holds the
    /// liveliness token `pia/predictor/<name>/<zid>`. Bad input is counted and dropped, never fatal.
    Serve(pia_robot::ServeArgs),
    /// The controller process on Zenoh: the force model at 10 Hz, merged with the buttons and the fresh prediction.
    ///
    /// Subscribes `<robot>/{scan, mobile_base_controller/odom, wrist_right_ft, pia/buttons, pia/prediction}`,
    /// publishes `<robot>/cmd_vel` (geometry_msgs/Twist, CDR), `<robot>/pia/env_force`, `<robot>/pia/goal`
    /// and `<robot>/pia/diagnostics`. No scan or odometry for 300 ms: zero velocity; a prediction older than
    /// 200 ms or a predictor whose liveliness is lost: the force model alone.
    Control(pia_robot::ControlArgs),
    /// The main job end to end on embedded defaults: simulate, build windows, train, evaluate, then run live over Zenoh.
    ///
    /// Simulates a cohort in scenario 6, trains a small CNN-LSTM, evaluates it against persistence and the
    /// linear baseline, and drives the simulated robot through scenario 6 with `pia serve` and `pia control`
    /// as separate processes on loopback (peer mode, no router). Prints where everything is.
    Demo(crate::demo::DemoArgs),
    /// One simulated run: with --live, the lab as a TIAGo on Zenoh (sensors and /clock out, cmd_vel in), recorded to MCAP.
    Sim(crate::live::SimArgs),
    /// A/B-compare baseline, predictor, buttons and both as the paper's experiments do: runs, statistics, report.
    ///
    /// Runs a plan (round1: Exp. 1–5; round2: scenario 6 with the four conditions, counterbalanced) on a
    /// simulated cohort, keeps every run's MCAP, and writes results.csv, stats.json (Shapiro–Wilk, ANOVA,
    /// repeated measures, Tukey HSD, Mann–Whitney U, Wilcoxon) and report.md / report.html with figures.
    Ab(crate::ab::AbArgs),
    /// Benchmarks that need the whole system (the component benchmarks are criterion: `cargo bench`).
    Bench {
        /// Which benchmark.
        #[command(subcommand)]
        which: BenchWhich,
    },
    /// Print the parameters (the paper's defaults, or FILE's values) as TOML.
    Params {
        /// A TOML file to validate and print with every default filled in.
        #[arg(long, value_name = "FILE")]
        config: Option<PathBuf>,
        /// The paper's controller exactly: [partnership] (the force filter, roles as states, the route yield, the sweep limit) and controller.approach_governor off.
        #[arg(long)]
        paper_strict: bool,
    },
    /// A secure wire for the live processes (see docs/security.md).
    Secure {
        /// What to do.
        #[command(subcommand)]
        action: SecureAction,
    },
}

/// `pia secure` actions.
#[derive(Debug, Subcommand)]
pub enum SecureAction {
    /// Make or extend a secure folder: a local certificate authority, a certificate per
    /// role (robot, serve, control, handle, operator, observer) and one Zenoh
    /// configuration per role (`DIR/<role>.json5`): mutual TLS on every link, and access
    /// rules on keys (only control may put cmd_vel, only handle may put buttons, ...).
    /// Give each process its role's file with --zenoh-config. Re-running adds robots or
    /// missing roles and keeps every certificate that exists.
    Init {
        /// The folder to make or extend.
        dir: PathBuf,
        /// A robot (key namespace) the access rules cover. Repeatable; a new folder without one covers `tiago`.
        #[arg(long = "robot", value_name = "NAME")]
        robots: Vec<String>,
        /// The TLS endpoint the robot's role (the router) listens on and every other role
        /// connects to [default: tls/127.0.0.1:7447, or the folder's].
        #[arg(long, value_name = "ENDPOINT")]
        listen: Option<String>,
        /// Validity of new certificates [days].
        #[arg(long, default_value_t = 365)]
        days: u32,
    },
}

/// `pia bench` benchmarks.
#[derive(Debug, Subcommand)]
pub enum BenchWhich {
    /// Latency from a sensor message's publication to the prediction's arrival, on loopback, for N robots at 10 Hz.
    Live(crate::live::BenchLiveArgs),
    /// Several services sharing robots on loopback, one stopped mid-run: latency, misses, duplicates, hand-over time.
    Fleet(crate::live::BenchFleetArgs),
}

/// `pia dataset` actions.
#[derive(Debug, Subcommand)]
pub enum DatasetAction {
    /// Build windows from a folder of recordings (ours, or a real robot's with a topic map in --config).
    Build {
        /// Folder of recordings: *.mcap (uncompressed, zstd or lz4 chunks), *.db3, their
        /// .zstd forms, and rosbag2 folders (metadata.yaml with MCAP or sqlite3 splits);
        /// or one rosbag2 folder. Give this or --runs-table.
        #[arg(long, value_name = "DIR", required_unless_present = "runs_table", conflicts_with = "runs_table")]
        runs: Option<PathBuf>,
        /// A lab's log sheet (CSV) listing the recordings instead: columns `file` (a bag
        /// folder or file, relative to the sheet) and `volunteer` required; `goal_x`,
        /// `goal_y` (odometry frame, m; used for recordings without a goal topic),
        /// `scenario`, `run`, `condition` optional; other columns are ignored and named.
        /// The sheet's volunteer and scenario win over a recording's own metadata.
        #[arg(long, value_name = "SHEET.csv")]
        runs_table: Option<PathBuf>,
        /// Output windows folder (replaced).
        #[arg(long, value_name = "DIR", default_value = "windows")]
        out: PathBuf,
        /// Window config as TOML (grid, gap policy, splits, topics, sensor frame).
        #[arg(long, value_name = "FILE")]
        config: Option<PathBuf>,
    },
    /// Import one file of the authors' public HDF5 dataset as one split.
    ImportH5 {
        /// The .h5 file (train_dataset.h5, val_dataset.h5 or test_dataset.h5).
        file: PathBuf,
        /// The split it is: train, val or test.
        #[arg(long, value_enum)]
        split: pia_dataset::Split,
        /// Output windows folder (added to if it exists).
        #[arg(long, value_name = "DIR", default_value = "windows")]
        out: PathBuf,
        /// Window config as TOML. Without `target_frame` in it (or without a file) the
        /// targets are imported in their own ticks' frames (`own`), as the files hold them.
        #[arg(long, value_name = "FILE")]
        config: Option<PathBuf>,
    },
}

pub use pia_robot::toml_file;

/// Loads and validates a parameter file, or the defaults.
pub fn load_params(path: Option<&PathBuf>) -> Result<Params> {
    match path {
        None => Ok(Params::default()),
        Some(p) => {
            let text = pia_files::read_text(p, pia_files::Kind::Config)?;
            Params::from_toml_str(&text).with_context(|| format!("in {}", p.display()))
        }
    }
}

/// Runs a parsed command line.
///
/// Why it is long: one `match` arm per command, each a few lines handing its flags to
/// the crate that does the work.
pub fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Step { input, config, compact } => {
            let params = load_params(config.as_ref())?;
            let out = crate::step::run_file(&input, params)?;
            let text = if compact { serde_json::to_string(&out)? } else { serde_json::to_string_pretty(&out)? };
            outln!("{text}")?;
            Ok(())
        }
        Command::Simulate { scenario, volunteers, runs, seed, condition, out, jobs, config, paper_strict } => {
            let mut config = crate::simulate::SimConfig::load(config.as_deref())?;
            if paper_strict {
                config.episode.params.make_paper_strict();
            }
            let job = crate::simulate::SimulateJob {
                scenario: pia_sim::Scenario::load(&scenario)?,
                volunteers,
                runs,
                seed,
                condition,
                out: out.clone(),
                jobs: jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())),
                config,
            };
            let started = std::time::Instant::now();
            let m = crate::simulate::simulate(&job)?;
            out!("{}", m.report(started.elapsed().as_secs_f64(), &out.join("manifest.json")))?;
            Ok(())
        }
        Command::Inspect { run, json } => {
            let i = pia_experiments::inspect(&run).with_context(|| format!("reading {}", run.display()))?;
            if json {
                outln!("{}", serde_json::to_string_pretty(&i)?)?;
            } else {
                out!("{}", pia_experiments::render_inspection(&i))?;
            }
            Ok(())
        }
        Command::Plot { run, out } => {
            let s = pia_experiments::viz::plot_run(&run, &out)?;
            outln!("{}: {s:?}", out.display())?;
            Ok(())
        }
        Command::View(a) => Ok(outln!("{}", a.run()?)?),
        Command::Dataset { action } => match action {
            DatasetAction::Build { runs, runs_table, out, config } => {
                let cfg = crate::learn::window_config(config.as_deref())?;
                match (runs, runs_table) {
                    (_, Some(sheet)) => crate::learn::dataset_build_sheet(&sheet, &out, &cfg),
                    (Some(runs), None) => crate::learn::dataset_build(&runs, &out, &cfg),
                    (None, None) => anyhow::bail!("give --runs DIR or --runs-table SHEET.csv"),
                }
            }
            DatasetAction::ImportH5 { file, split, out, config } => {
                crate::learn::dataset_import(&file, split, &out, &crate::learn::import_window_config(config.as_deref())?)
            }
        },
        Command::Train(a) => crate::learn::train_cmd(&a.data, &a.out, &a.config()?, a.resume, a.device),
        Command::Cv(a) => crate::learn::cv_cmd(&a),
        Command::Evaluate { model, data, split, out, tolerance_n, baselines_only, device } => {
            if !(tolerance_n.is_finite() && tolerance_n > 0.0) {
                anyhow::bail!("--tolerance-n must be positive");
            }
            let model = if baselines_only { None } else { model };
            crate::learn::evaluate_cmd(model.as_deref(), &data, split, &out, tolerance_n, device).map(|_| ())
        }
        Command::Demo(a) => crate::demo::demo(&a),
        Command::Ab(a) => crate::ab::ab(&a),
        Command::Bench { which: BenchWhich::Live(a) } => crate::live::bench_live(&a),
        Command::Bench { which: BenchWhich::Fleet(a) } => crate::live::bench_fleet(&a),
        Command::Serve(a) => Ok(pia_robot::serve(&a)?),
        Command::Control(a) => Ok(pia_robot::control(&a)?),
        Command::Sim(a) => {
            let r = crate::live::sim(&a)?;
            outln!(
                "{}: {} in {:.1} s, mean force {:.2} N: {}",
                r.result.outcome.as_str(),
                a.scenario,
                r.result.duration_s,
                r.result.mean_force_n,
                a.out.join(&r.file).display()
            )?;
            Ok(())
        }
        Command::Secure { action: SecureAction::Init { dir, robots, listen, days } } => {
            let r = pia_live::secure::init(&dir, &pia_live::InitOptions { robots, listen, validity_days: days })?;
            outln!(
                "{}: made {:?}, kept {:?}; robots {:?}; the robot's role listens on {}",
                r.dir.display(),
                r.created,
                r.kept,
                r.robots,
                r.listen
            )?;
            outln!(
                "give each process its role's file: --zenoh-config {}",
                pia_live::Identity::Control.config_path(&r.dir).display()
            )?;
            Ok(())
        }
        Command::Params { config, paper_strict } => {
            let mut params = load_params(config.as_ref())?;
            if paper_strict {
                params.make_paper_strict();
            }
            out!("{}", params.to_annotated_toml()?)?;
            Ok(())
        }
    }
}
