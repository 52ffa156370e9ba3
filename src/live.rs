//! `pia serve`, `pia control`, `pia sim`: the three live processes, thin over `pia-live`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, Result};
use clap::Args;
use pia_live::{ControlOptions, KeysFlag, Mode, RobotKeys, RosDistro, ServeOptions, SimLiveOptions, ZenohOptions};
use pia_msgs::Topics;
use pia_recordings::{EpisodeRecorder, RunMetadata};
use pia_sim::{Condition, RunCondition, RunId, Scenario, World, cohort};
use serde::Serialize;

/// How a process joins Zenoh (every live command takes these).
#[derive(Debug, Clone, Args)]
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
    fn key_style(&self) -> pia_msgs::KeyStyle {
        self.keys.style(self.domain_id, self.ros_distro)
    }

    /// The options, with `default` (listen or connect) when neither endpoint nor file is given.
    fn options(&self, default_listen: bool) -> Result<ZenohOptions> {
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
        Ok(o)
    }
}

/// Topic names: the defaults, or a TOML file naming some of them.
fn load_topics(path: Option<&Path>) -> Result<Topics> {
    path.map_or_else(|| Ok(Topics::default()), crate::cli::toml_file)
}

/// `stop`, set on Ctrl-C or SIGTERM too.
fn stop_flag(stop: Arc<AtomicBool>) -> Arc<AtomicBool> {
    let s = stop.clone();
    if let Err(e) = ctrlc::set_handler(move || s.store(true, Ordering::Relaxed)) {
        tracing::warn!(%e, "no Ctrl-C handler: stop the process with a signal");
    }
    stop
}

/// `pia serve`.
#[derive(Debug, Clone, Args)]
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
    #[arg(long, value_enum, default_value_t = crate::learn::DeviceName::Cpu)]
    pub device: crate::learn::DeviceName,
    /// Write the service's counters as JSON here when it stops.
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
    #[command(flatten)]
    pub zenoh: ZenohArgs,
}

/// Loads the model and the window config saved beside it.
pub fn load_service(
    model: &Path,
    device: crate::learn::DeviceName,
    quiet_timeout_s: f64,
    rate: f64,
) -> Result<pia_inference::Service> {
    anyhow::ensure!(quiet_timeout_s.is_finite() && quiet_timeout_s > 0.0, "--quiet-timeout-s must be positive");
    anyhow::ensure!(rate.is_finite() && rate >= 0.0, "--adaptation-rate must be a number ≥ 0, not {rate}");
    let device = device.device()?;
    let bundle = pia_inference::Bundle::load(model, &device)?;
    if bundle.manifest.is_none() {
        tracing::warn!("{} has no {}: frames use the default window config", model.display(), pia_dataset::DATASET_MANIFEST_FILE);
    }
    let cfg = pia_inference::ServiceConfig { quiet_timeout_s, covariance_adaptation_rate: rate, ..Default::default() };
    Ok(pia_inference::Service::new(bundle.artifact, bundle.window, cfg)?)
}

/// Runs `pia serve`.
pub fn serve(a: &ServeArgs) -> Result<()> {
    let service = load_service(&a.model, a.device, a.quiet_timeout_s, a.adaptation_rate)?;
    let opts = ServeOptions {
        robots: a.robots.clone(),
        topics: load_topics(a.topics.as_deref())?,
        name: a.name.clone(),
        style: a.zenoh.key_style(),
        ..ServeOptions::default()
    };
    let session = a.zenoh.options(false)?.open()?;
    let stop = stop_flag(Arc::default());
    let counters = pia_live::run_service(&session, service, &opts, &stop)?;
    if let Some(p) = &a.report {
        std::fs::write(p, serde_json::to_string_pretty(&counters)?).with_context(|| format!("writing {}", p.display()))?;
    }
    Ok(())
}

/// `pia control`.
#[derive(Debug, Clone, Args)]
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
    /// Simulation config TOML ([episode]: force model, node timeouts) as `pia simulate --config`.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Topic names as TOML; keys follow them.
    #[arg(long, value_name = "FILE")]
    pub topics: Option<PathBuf>,
    /// Write the controller's counters as JSON here when it stops (with --view, the view's too).
    #[arg(long, value_name = "FILE")]
    pub report: Option<PathBuf>,
    #[command(flatten)]
    pub zenoh: ZenohArgs,
    /// What the controller takes in and puts out, live (its own view: on a robot).
    #[command(flatten)]
    pub view: pia_view::ViewArgs,
}

/// Runs `pia control`: its node set up by pia-control alone, as the lab's runs set theirs up.
pub fn control(a: &ControlArgs) -> Result<()> {
    let name = a.condition;
    let mut sim_cfg = crate::simulate::SimConfig::load(a.config.as_deref())?;
    if let Some(p) = a.ask_threshold {
        anyhow::ensure!((0.0..1.0).contains(&p), "--ask-threshold {p}: must be at least 0 and below 1");
        sim_cfg.episode.node.ask_threshold = p;
    }
    let ros = a.scenario == "ros";
    anyhow::ensure!(ros || !a.global_map_goal, "--global-map-goal takes the map and goal from ROS: use it with --scenario ros");
    let (params, node_cfg) = (&sim_cfg.episode.params, sim_cfg.episode.node_config());
    let scn = if ros { None } else { Some(pia_control::Scenario::load(&a.scenario)?) };
    let setup = match &scn {
        None => pia_control::RunCondition::without_scenario(name).node_setup(params, &node_cfg),
        Some(s) => s.node_setup(&pia_control::RunCondition::resolve(name, s), params, &node_cfg)?,
    };
    let node = setup.build()?;
    let topics = load_topics(a.topics.as_deref())?;
    let mut keys = RobotKeys::styled(&a.robot, &topics, a.zenoh.key_style())?;
    if a.global_map_goal {
        keys = keys.with_global_map_goal()?;
    }
    let session = a.zenoh.options(false)?.open_for_robot(&a.robot)?;
    let stop = stop_flag(Arc::default());
    let fixed = scn.as_ref().map(pia_view::ViewStatic::of_scenario).transpose()?.unwrap_or_default();
    let view = a.view.start(a.zenoh.zenoh_config.as_deref(), &topics, fixed, false)?.map(Arc::new);
    let tap = view.clone().map(|v| pia_live::Tap(Arc::new(move |t, m| v.send(t, m))));
    let opts = ControlOptions { sim_time: a.sim_time, ros_inputs: ros, tap, ..Default::default() };
    let mut report = serde_json::to_value(pia_live::run_controller(&session, node, &keys, &opts, &stop)?)?;
    report["view"] = serde_json::to_value(view.map(|v| v.report()))?;
    if let Some(p) = &a.report {
        std::fs::write(p, serde_json::to_string_pretty(&report)?).with_context(|| format!("writing {}", p.display()))?;
    }
    Ok(())
}

/// `pia sim`.
#[derive(Debug, Clone, Args)]
pub struct SimArgs {
    /// Run the lab as a robot on Zenoh (sensors out, cmd_vel in); without it the run is in-process.
    #[arg(long)]
    pub live: bool,
    /// The robot's name (its keys are `<robot>/scan`, ...).
    #[arg(long, default_value = "tiago")]
    pub robot: String,
    /// Scenario: 1–6, exp1–exp6, or a scenario file.
    #[arg(long, default_value = "6")]
    pub scenario: String,
    /// The volunteer: an index into the cohort drawn with --seed (0-based).
    #[arg(long, default_value_t = 0)]
    pub volunteer: usize,
    /// Cohort seed (as `pia simulate --seed`).
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
    /// Run number (the run's seed derives from the volunteer's seed, the run and the scenario).
    #[arg(long, default_value_t = 0)]
    pub run: usize,
    /// The run's seed, overriding the one derived from the volunteer, the run and the scenario.
    #[arg(long)]
    pub run_seed: Option<u64>,
    /// The condition (which buttons the volunteer has; the controller's own flag says what it merges): baseline, predictor, buttons, both, ask, paper, leader or follower.
    #[arg(long, value_enum, default_value_t = Condition::Both)]
    pub condition: Condition,
    /// 0: lock-step with the controller (as fast as the processes go, repeatable); else the real-time factor.
    #[arg(long, default_value_t = 0.0)]
    pub rate: f64,
    /// Lock-step: the most wall time a tick waits for a peer that is still alive but does not answer (a hung process) [s]. A peer that dies ends the wait at once (its liveliness token goes).
    #[arg(long, default_value_t = 10.0)]
    pub step_timeout_s: f64,
    /// End the run as a timeout after this many simulated seconds (default: the scenario's own).
    #[arg(long)]
    pub timeout_s: Option<f64>,
    /// Before the first tick, wait (up to a minute) for a predictor service that answers the lab's hello and that the controller sees too: needed for a repeatable run with the predictor.
    #[arg(long)]
    pub wait_for_predictor: bool,
    /// Simulation config TOML as `pia simulate --config`.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Output folder: the session's MCAP and result.json.
    #[arg(long, value_name = "DIR", default_value = "live-run")]
    pub out: PathBuf,
    /// Topic names as TOML; keys follow them.
    #[arg(long, value_name = "FILE")]
    pub topics: Option<PathBuf>,
    #[command(flatten)]
    pub zenoh: ZenohArgs,
    /// With --view the run is held to real time, so it can be watched.
    #[command(flatten)]
    pub view: pia_view::ViewArgs,
}

/// What `pia sim` writes in result.json.
#[derive(Debug, Serialize)]
pub struct SimReport {
    /// The MCAP.
    pub file: String,
    /// The run's measures.
    pub result: pia_sim::EpisodeResult,
    /// What the lab saw on the wire (live only).
    pub live: Option<pia_live::SimLiveCounters>,
    /// What the live view published (with --view).
    pub view: Option<pia_view::ViewReport>,
}

/// Runs `pia sim`.
pub fn sim(a: &SimArgs) -> Result<SimReport> {
    let scn = Scenario::load(&a.scenario)?;
    let cond = RunCondition::resolve(a.condition, &scn);
    let mut cfg = crate::simulate::SimConfig::load(a.config.as_deref())?;
    if let Some(t) = a.timeout_s {
        anyhow::ensure!(t.is_finite() && t > 0.0, "--timeout-s must be positive");
        cfg.episode.timeout_s = Some(t);
    }
    let vols = cohort(a.volunteer + 1, a.seed, &cfg.trait_ranges)?;
    let v = vols.get(a.volunteer).context("--volunteer is beyond the cohort")?;
    let seed = a.run_seed.unwrap_or_else(|| crate::simulate::run_seed(v.seed, a.run, &scn.name));
    let label = cond.label(&scn);
    let id = RunId { volunteer: v.id.clone(), condition: label.clone(), seed };
    let topics = load_topics(a.topics.as_deref())?;
    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    let file = format!("{}_{}_{}_r{}{}.mcap", scn.name, cond.name, v.id, a.run, if a.live { "_live" } else { "" });
    let path = a.out.join(&file);
    let meta = RunMetadata {
        scenario: scn.name.clone(),
        volunteer: v.id.clone(),
        condition: label,
        seed,
        extra: BTreeMap::from([
            ("run".to_string(), a.run.to_string()),
            ("live".to_string(), a.live.to_string()),
            ("pia_version".to_string(), env!("CARGO_PKG_VERSION").to_string()),
        ]),
    };
    let mut rec = EpisodeRecorder::create(&path, &meta, &topics).with_context(|| format!("creating {}", path.display()))?;
    let view = a.view.start(a.zenoh.zenoh_config.as_deref(), &topics, pia_view::ViewStatic::of_scenario(&scn)?, true)?;
    // A recording that fails (a full disk) ends a live episode: the robot is not driven unrecorded.
    let halt = Arc::<AtomicBool>::default();
    let mut record = |t: u64, m: &pia_msgs::RunMessage| {
        if let Some(v) = &view {
            v.send_copy(t, m);
        }
        if !rec.record(t, m) {
            halt.store(true, Ordering::Relaxed);
        }
    };
    let (result, live) = if a.live {
        let keys = RobotKeys::styled(&a.robot, &topics, a.zenoh.key_style())?;
        let session = a.zenoh.options(true)?.open_for_robot(&a.robot)?;
        let stop = stop_flag(halt.clone());
        let world = World::new(&scn, v, &cond, &id, &cfg.episode)?;
        let opts = SimLiveOptions {
            rate: a.rate.max(0.0),
            step_timeout_s: a.step_timeout_s,
            wait_for_predictor: a.wait_for_predictor,
            // Only a run whose controller uses the prediction waits for it.
            wait_prediction: cond.predictor,
            ..Default::default()
        };
        let (r, c) = pia_live::run_live_episode(&session, world, &keys, &topics, &opts, &stop, &mut record)?;
        (r, Some(c))
    } else {
        let r = pia_sim::run_episode(&scn, v, &cond, &id, &cfg.episode, None, &mut |t, m| record(t, &m))?;
        (r, None)
    };
    rec.finish(&pia_experiments::run_outcome(&result)).with_context(|| format!("recording {}", path.display()))?;
    let report = SimReport { file, result, live, view: view.map(pia_view::View::stop) };
    let json = a.out.join("result.json");
    std::fs::write(&json, serde_json::to_string_pretty(&report)?).with_context(|| format!("writing {}", json.display()))?;
    Ok(report)
}

/// `pia bench live`.
#[derive(Debug, Clone, Args)]
pub struct BenchLiveArgs {
    /// Robot counts to measure, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "1,10,100")]
    pub robots: Vec<usize>,
    /// Seconds of load per case, measured after the warm-up (until every robot is predicted: 2 to 10 s).
    #[arg(long, default_value_t = 10.0)]
    pub seconds: f64,
    /// The model artifact to serve (default: an untrained CNN-LSTM of the default size: same cost).
    #[arg(long, value_name = "DIR")]
    pub model: Option<PathBuf>,
    /// Publish every robot's tick at the same instant instead of spreading them over the period.
    #[arg(long)]
    pub synchronised: bool,
    /// First loopback port (one per case).
    #[arg(long, default_value_t = 17800)]
    pub port: u16,
    /// Write the reports as JSON here.
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

/// `pia bench fleet` (the report as JSON on stdout).
#[derive(Debug, Clone, Args)]
pub struct BenchFleetArgs {
    /// Services sharing the robots (each its own Zenoh session; the first is stopped mid-run).
    #[arg(long, default_value_t = 2)]
    pub services: usize,
    /// Robots.
    #[arg(long, default_value_t = 100)]
    pub robots: usize,
    /// Seconds of load, measured after the warm-up (until every robot is predicted: 2 to 10 s).
    #[arg(long, default_value_t = 10.0)]
    pub seconds: f64,
    /// Seconds into the load at which the first service stops (past --seconds: never).
    #[arg(long, default_value_t = 5.0)]
    pub stop_after: f64,
}

/// Runs `pia bench fleet`.
pub fn bench_fleet(a: &BenchFleetArgs) -> Result<()> {
    let services =
        (0..a.services).map(|i| pia_inference::Service::untrained(&format!("untrained-s{i}"))).collect::<Result<Vec<_>, _>>()?;
    let opts = pia_live::FleetOptions::stopping_first(a.robots, a.seconds, a.stop_after);
    let r = pia_live::bench::fleet(services, &pia_live::recorded_ticks(400)?, &opts)?;
    outln!("{}", serde_json::to_string_pretty(&r)?)
}

/// Runs `pia bench live`.
pub fn bench_live(a: &BenchLiveArgs) -> Result<()> {
    anyhow::ensure!(a.seconds.is_finite() && a.seconds > 0.0, "--seconds must be positive");
    let load = pia_live::recorded_ticks(400)?;
    let mut reports = Vec::new();
    outln!("{}", pia_live::LatencyReport::HEADER)?;
    for (i, &n) in a.robots.iter().enumerate() {
        anyhow::ensure!(n > 0, "--robots: a case needs at least one robot");
        let service = match &a.model {
            Some(m) => load_service(m, crate::learn::DeviceName::Cpu, 5.0, pia_model::ADAPTATION_RATE)?,
            None => pia_inference::Service::untrained("untrained")?,
        };
        let opts = pia_live::LatencyOptions { robots: n, seconds: a.seconds, port: a.port + i as u16, stagger: !a.synchronised };
        let r = pia_live::latency(service, &load, &opts)?;
        outln!("{}", r.row())?;
        reports.push(r);
    }
    if let Some(p) = &a.out {
        std::fs::write(p, serde_json::to_string_pretty(&reports)?).with_context(|| format!("writing {}", p.display()))?;
    }
    Ok(())
}
