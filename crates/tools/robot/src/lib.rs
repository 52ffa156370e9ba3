//! The robot's own processes, with no simulator and no recording format in their graph:
//! the controller (`control`: the force model, the buttons and the predictions merged,
//! `cmd_vel` out) and the predictor service (`serve`), as clap commands over
//! [`pia_live`]. The `pia-robot` binary is these two alone, for a robot's computer;
//! `pia control` and `pia serve` are the same commands in the full toolkit.
//!
//! `.ci/run` checks that this crate's dependency tree holds no `pia-sim`, no recordings
//! crate and no recording format.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use pia_control::{ControlConfig, ControlConfigError};
use pia_live::{ControlOptions, KeysFlag, LiveError, Mode, RobotKeys, RosDistro, ServeOptions, ZenohOptions};
use pia_model::DeviceName;
use pia_msgs::{Condition, Topics};

/// Why a robot's process did not start or stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    /// A flag's value out of range.
    #[error("{0}")]
    Flag(String),
    /// A file that cannot be read (missing, not a regular file, too large, not UTF-8).
    #[error(transparent)]
    File(#[from] pia_files::FileError),
    /// A TOML file that does not parse as what it should hold.
    #[error("in {}: {source}", path.display())]
    Toml {
        /// The file.
        path: PathBuf,
        /// Why.
        source: Box<toml::de::Error>,
    },
    /// A controller configuration that does not parse or validate.
    #[error("in {}: {source}", path.display())]
    Config {
        /// The file.
        path: PathBuf,
        /// Why.
        source: ControlConfigError,
    },
    /// The device Burn runs on.
    #[error(transparent)]
    Device(#[from] pia_model::ModelError),
    /// A model folder that does not load.
    #[error(transparent)]
    Bundle(#[from] pia_inference::BundleError),
    /// A model the service cannot serve.
    #[error(transparent)]
    Service(#[from] pia_inference::ServiceError),
    /// A scenario that does not load or whose map does not build.
    #[error(transparent)]
    Scenario(#[from] pia_control::ScenarioError),
    /// Node settings or parameters that do not validate.
    #[error(transparent)]
    Setup(#[from] pia_control::SetupError),
    /// Keys that cannot be formed from the robot's name and topics.
    #[error(transparent)]
    Key(#[from] pia_msgs::KeyError),
    /// The wire: a session that does not open, a process that failed on it.
    #[error(transparent)]
    Live(#[from] LiveError),
    /// The live view.
    #[error(transparent)]
    View(#[from] pia_view::ViewError),
    /// A report that cannot be encoded.
    #[error("encoding the report: {0}")]
    Json(#[from] serde_json::Error),
    /// A report that cannot be written.
    #[error("writing {}: {source}", path.display())]
    Report {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
}

/// The robot's two processes.
#[derive(Debug, Clone, clap::Subcommand)]
pub enum RobotCommand {
    /// The predictor service: frames from each robot's topics, a force prediction per tick.
    Serve(ServeArgs),
    /// The controller: the force model, the buttons and the predictions merged, `cmd_vel` out.
    Control(ControlArgs),
}

impl RobotCommand {
    /// Runs the command until Ctrl-C or SIGTERM.
    ///
    /// # Errors
    /// As [`serve`] and [`control`].
    pub fn run(&self) -> Result<(), RobotError> {
        match self {
            RobotCommand::Serve(a) => serve(a),
            RobotCommand::Control(a) => control(a),
        }
    }
}

/// How a process joins Zenoh (every live command takes these).
#[derive(Debug, Clone, clap::Args)]
pub struct ZenohArgs {
    /// Zenoh endpoint to connect to, e.g. `tcp/192.168.1.10:7447` (a robot's zenoh-bridge-ros2dds or a zenohd router). Repeatable.
    #[arg(long, value_name = "ENDPOINT")]
    pub connect: Vec<String>,
    /// Zenoh endpoint to listen on, e.g. `tcp/127.0.0.1:7447`. Repeatable.
    #[arg(long, value_name = "ENDPOINT")]
    pub listen: Vec<String>,
    /// A Zenoh JSON5 configuration file (TLS, access control, ...); --connect/--listen/--mode override it.
    #[arg(long, value_name = "FILE")]
    pub zenoh_config: Option<PathBuf>,
    /// Zenoh mode: a peer, a client (of a router) or a router.
    #[arg(long, value_enum, default_value_t = Mode::Peer)]
    pub mode: Mode,
    /// Accept endpoints beyond loopback without a secure configuration: any process that
    /// reaches them may then drive the robot (a warning says so). Secure instead: `pia secure init`.
    #[arg(long)]
    pub insecure: bool,
    /// How ROS 2 topics appear as keys: `bridge` (zenoh-bridge-ros2dds: `tiago/scan`) or
    /// `rmw_zenoh` (a ROS 2 graph on rmw_zenoh_cpp, Jazzy and later: `0/tiago/scan/<type>/<hash>`,
    /// every sample with its attachment, pia's nodes in `ros2 node list`).
    #[arg(long, value_name = "STYLE", value_enum, default_value_t = KeysFlag::Bridge)]
    pub keys: KeysFlag,
    /// The ROS domain (`ROS_DOMAIN_ID`) of rmw_zenoh's keys and tokens.
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub domain_id: u32,
    /// The robot's ROS 2 distribution, for rmw_zenoh's keys: `jazzy` and later carry type
    /// hashes; `humble` (rmw_zenoh 0.1.x) writes `TypeHashNotSupported` instead, and the two
    /// do not match each other.
    #[arg(long, value_name = "DISTRO", value_enum, default_value_t = RosDistro::Jazzy)]
    pub ros_distro: RosDistro,
}

impl ZenohArgs {
    /// The key style of `--keys` and `--domain-id`.
    pub fn key_style(&self) -> pia_msgs::KeyStyle {
        self.keys.style(self.domain_id, self.ros_distro)
    }

    /// The options, with `default_listen` (listen, else connect, on
    /// [`pia_live::DEFAULT_ENDPOINT`]) when neither endpoint nor file is given.
    pub fn options(&self, default_listen: bool) -> ZenohOptions {
        let mut o = ZenohOptions {
            mode: self.mode,
            connect: self.connect.clone(),
            listen: self.listen.clone(),
            config_file: self.zenoh_config.clone(),
            insecure: self.insecure,
        };
        if o.connect.is_empty() && o.listen.is_empty() && o.config_file.is_none() {
            if default_listen {
                o.listen.push(pia_live::DEFAULT_ENDPOINT.into());
            } else {
                o.connect.push(pia_live::DEFAULT_ENDPOINT.into());
            }
        }
        // A process that connects also listens on a free loopback port, so peers
        // that meet through the same endpoint can connect to each other (gossip).
        if o.listen.is_empty() && o.config_file.is_none() && self.mode == Mode::Peer {
            o.listen.push("tcp/127.0.0.1:0".into());
        }
        o
    }
}

/// Topic names: the defaults, or a TOML file naming some of them.
///
/// # Errors
/// [`RobotError`] for a file that cannot be read or parsed.
pub fn load_topics(path: Option<&Path>) -> Result<Topics, RobotError> {
    path.map_or_else(|| Ok(Topics::default()), toml_file)
}

/// A TOML file read as `T` (a regular file of a bounded size, [`pia_files::Kind::Config`]).
///
/// # Errors
/// [`RobotError::File`] or [`RobotError::Toml`].
pub fn toml_file<T: serde::de::DeserializeOwned>(p: &Path) -> Result<T, RobotError> {
    let text = pia_files::read_text(p, pia_files::Kind::Config)?;
    toml::from_str(&text).map_err(|e| RobotError::Toml { path: p.to_owned(), source: Box::new(e) })
}

/// `stop`, set on Ctrl-C or SIGTERM too.
pub fn stop_flag(stop: Arc<AtomicBool>) -> Arc<AtomicBool> {
    let s = stop.clone();
    if let Err(e) = ctrlc::set_handler(move || s.store(true, Ordering::Relaxed)) {
        tracing::warn!(%e, "no Ctrl-C handler: stop the process with a signal");
    }
    stop
}

/// `serve`: the predictor service.
#[derive(Debug, Clone, clap::Args)]
pub struct ServeArgs {
    /// The model artifact folder (`pia train --out`); its dataset_manifest.json says how frames are built.
    #[arg(long, value_name = "DIR", default_value = "trained-model")]
    pub model: PathBuf,
    /// A robot to serve (its keys are `<robot>/scan`, ...). Repeatable; none: discover robots by key.
    #[arg(long = "robot", value_name = "NAME")]
    pub robots: Vec<String>,
    /// The service's name: its liveliness token is `pia/predictor/<name>/<zid>` (its Zenoh identity: services with one name still differ).
    #[arg(long, default_value = "default")]
    pub name: String,
    /// Forget a robot after this many seconds without input (a lock-step robot: after 60 s at least).
    #[arg(long, default_value_t = 5.0)]
    pub quiet_timeout_s: f64,
    /// How fast each robot's covariances follow its own misses (online calibration per run; 0: the model's own, never adapted).
    #[arg(long, default_value_t = pia_model::ADAPTATION_RATE)]
    pub adaptation_rate: f64,
    /// Topic names as TOML (`scan = "/scan_raw"`, ...); keys follow them.
    #[arg(long, value_name = "FILE")]
    pub topics: Option<PathBuf>,
    /// Where Burn runs: the CPU, or an NVIDIA GPU in a build with the `cuda` feature.
    #[arg(long, value_enum, default_value_t = DeviceName::Cpu)]
    pub device: DeviceName,
    /// Write the service's counters as JSON here when it stops.
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
    /// How it joins Zenoh.
    #[command(flatten)]
    pub zenoh: ZenohArgs,
}

/// Loads the model and the window config saved beside it.
///
/// # Errors
/// [`RobotError`] for a timeout or rate out of range, a device that does not start, or
/// a model folder that does not load.
pub fn load_service(
    model: &Path,
    device: DeviceName,
    quiet_timeout_s: f64,
    rate: f64,
) -> Result<pia_inference::Service, RobotError> {
    if !(quiet_timeout_s.is_finite() && quiet_timeout_s > 0.0) {
        return Err(RobotError::Flag(format!("--quiet-timeout-s must be positive, not {quiet_timeout_s}")));
    }
    if !(rate.is_finite() && rate >= 0.0) {
        return Err(RobotError::Flag(format!("--adaptation-rate must be a number ≥ 0, not {rate}")));
    }
    let device = device.device()?;
    let bundle = pia_inference::Bundle::load(model, &device)?;
    if bundle.manifest.is_none() {
        tracing::warn!("{} has no {}: frames use the default window config", model.display(), pia_window::DATASET_MANIFEST_FILE);
    }
    let cfg = pia_inference::ServiceConfig { quiet_timeout_s, covariance_adaptation_rate: rate, ..Default::default() };
    Ok(pia_inference::Service::new(bundle.artifact, bundle.window, cfg)?)
}

/// Runs `serve` until Ctrl-C or SIGTERM.
///
/// # Errors
/// [`RobotError`] for a model that does not load, a Zenoh session that does not open,
/// or a report that cannot be written.
pub fn serve(a: &ServeArgs) -> Result<(), RobotError> {
    let service = load_service(&a.model, a.device, a.quiet_timeout_s, a.adaptation_rate)?;
    let opts = ServeOptions {
        robots: a.robots.clone(),
        topics: load_topics(a.topics.as_deref())?,
        name: a.name.clone(),
        style: a.zenoh.key_style(),
        ..ServeOptions::default()
    };
    let session = a.zenoh.options(false).open()?;
    let stop = stop_flag(Arc::default());
    let counters = pia_live::run_service(&session, service, &opts, &stop)?;
    if let Some(p) = &a.report {
        write_report(p, &serde_json::to_value(counters)?)?;
    }
    Ok(())
}

fn write_report(path: &Path, report: &serde_json::Value) -> Result<(), RobotError> {
    std::fs::write(path, serde_json::to_string_pretty(report)?)
        .map_err(|source| RobotError::Report { path: path.to_owned(), source })
}

/// `control`: the controller process.
#[derive(Debug, Clone, clap::Args)]
pub struct ControlArgs {
    /// The robot (its keys are `<robot>/scan`, `<robot>/cmd_vel`, ...).
    #[arg(long, default_value = "tiago")]
    pub robot: String,
    /// The scenario whose map and goal the controller uses: 1–6, exp1–exp6, a scenario
    /// file, or `ros`: the goal from `<robot>/goal_pose` (RViz's goal tool), the map from
    /// `<robot>/map` (map_server's), the localisation from `/tf`'s map → odom.
    #[arg(long, default_value = "6")]
    pub scenario: String,
    /// With `--scenario ros`: the goal and the map at the root (`/goal_pose`, `/map`), not
    /// under the robot's namespace.
    #[arg(long)]
    pub global_map_goal: bool,
    /// What is merged: baseline (force model alone), predictor, buttons, both, ask (both,
    /// and the robot asks the person on `<robot>/pia/request` near a decision point when
    /// the prediction cannot tell the route); or paper, leader, follower.
    #[arg(long, value_enum, default_value_t = Condition::Both)]
    pub condition: Condition,
    /// With `--condition ask`: ask when the most likely route's probability under the
    /// predicted force's distribution is below 1 − this (0 ≤ it < 1; default 0.3, or the
    /// config's `[episode.node] ask_threshold`). A prediction without a covariance (a
    /// model saved without one) gives no distribution, and the robot never asks.
    #[arg(long, value_name = "P")]
    pub ask_threshold: Option<f64>,
    /// Follow the simulated clock on `<robot>/clock` (with `pia sim --live`) instead of the system clock.
    #[arg(long)]
    pub sim_time: bool,
    /// The controller's config TOML: `[params]` (the force model) and `[node]` (timeouts, laser mount, asking); or the lab's (`pia simulate --config`), whose `[episode]` params, node and laser mount it reads. Default: the paper's parameters, TIAGo's mount.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Topic names as TOML; keys follow them.
    #[arg(long, value_name = "FILE")]
    pub topics: Option<PathBuf>,
    /// Write the controller's counters as JSON here when it stops (with --view, the view's too).
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
    /// How it joins Zenoh.
    #[command(flatten)]
    pub zenoh: ZenohArgs,
    /// What the controller takes in and puts out, live (its own view: on a robot).
    #[command(flatten)]
    pub view: pia_view::ViewArgs,
}

/// The configuration `--config` names ([`ControlConfig::from_toml_str`]), or the defaults.
///
/// # Errors
/// [`RobotError`] for a file that cannot be read, does not parse or does not validate.
pub fn load_control_config(path: Option<&Path>) -> Result<ControlConfig, RobotError> {
    let Some(p) = path else { return Ok(ControlConfig::default()) };
    let text = pia_files::read_text(p, pia_files::Kind::Config)?;
    ControlConfig::from_toml_str(&text).map_err(|source| RobotError::Config { path: p.to_owned(), source })
}

/// Runs `control` until Ctrl-C or SIGTERM: its node set up by pia-control alone, as
/// the lab's runs set theirs up.
///
/// # Errors
/// [`RobotError`] for flags or a configuration out of range, a scenario that does not
/// load, a Zenoh session or a view that does not open, or a report that cannot be written.
pub fn control(a: &ControlArgs) -> Result<(), RobotError> {
    let name = a.condition;
    let mut cfg = load_control_config(a.config.as_deref())?;
    if let Some(p) = a.ask_threshold {
        if !(0.0..1.0).contains(&p) {
            return Err(RobotError::Flag(format!("--ask-threshold {p}: must be at least 0 and below 1")));
        }
        cfg.node.ask_threshold = p;
    }
    let ros = a.scenario == "ros";
    if !ros && a.global_map_goal {
        return Err(RobotError::Flag("--global-map-goal takes the map and goal from ROS: use it with --scenario ros".into()));
    }
    let (params, node_cfg) = (&cfg.params, &cfg.node);
    let scn = if ros { None } else { Some(pia_control::Scenario::load(&a.scenario)?) };
    let setup = match &scn {
        None => pia_control::RunCondition::without_scenario(name).node_setup(params, node_cfg),
        Some(s) => s.node_setup(&pia_control::RunCondition::resolve(name, s), params, node_cfg)?,
    };
    let node = setup.build()?;
    let topics = load_topics(a.topics.as_deref())?;
    let mut keys = RobotKeys::styled(&a.robot, &topics, a.zenoh.key_style())?;
    if a.global_map_goal {
        keys = keys.with_global_map_goal()?;
    }
    let session = a.zenoh.options(false).open_for_robot(&a.robot)?;
    let stop = stop_flag(Arc::default());
    let fixed = scn.as_ref().map(pia_view::ViewStatic::of_scenario).transpose()?.unwrap_or_default();
    let view = a.view.start(a.zenoh.zenoh_config.as_deref(), &topics, fixed, false)?.map(Arc::new);
    let tap = view.clone().map(|v| pia_live::Tap(Arc::new(move |t, m| v.send(t, m))));
    let opts = ControlOptions { sim_time: a.sim_time, ros_inputs: ros, tap, ..Default::default() };
    let mut report = serde_json::to_value(pia_live::run_controller(&session, node, &keys, &opts, &stop)?)?;
    report["view"] = serde_json::to_value(view.map(|v| v.report()))?;
    if let Some(p) = &a.report {
        write_report(p, &report)?;
    }
    Ok(())
}
