//! `pia sim` and the live benches, thin over `pia-live`; `pia serve` and `pia control` are
//! the robot's own commands ([`pia_robot`]).

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, Result};
use clap::Args;
use pia_live::{RobotKeys, SimLiveOptions};
use pia_recordings::{EpisodeRecorder, RunMetadata};
use pia_robot::{ZenohArgs, load_service, load_topics, stop_flag};
use pia_sim::{Condition, RunCondition, RunId, Scenario, World, cohort};
use serde::Serialize;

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
        let session = a.zenoh.options(true).open_for_robot(&a.robot)?;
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
