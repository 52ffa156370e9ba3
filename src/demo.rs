//! `pia demo`: the main job end to end on embedded defaults — simulate a cohort,
//! build windows, train a small model, evaluate it, then run the three live
//! processes (service, controller, simulated robot) over Zenoh on loopback.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use clap::Args;
use pia_experiments::verdict::job::Selection;

/// `pia demo`.
#[derive(Debug, Clone, Args)]
pub struct DemoArgs {
    /// Output folder (default: a new `pia-demo-<time>` folder in the current one).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Simulated volunteers to train on (scenario 6, baseline condition).
    #[arg(long, default_value_t = 10)]
    pub volunteers: usize,
    /// Runs per volunteer.
    #[arg(long, default_value_t = 2)]
    pub runs: usize,
    /// Seed of the cohort, the runs and the training.
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
    /// Training epochs.
    #[arg(long, default_value_t = 4)]
    pub epochs: usize,
    /// Training windows drawn per epoch (0: all).
    #[arg(long, default_value_t = 4096)]
    pub max_train_windows: usize,
    /// The live run's condition: predictor, both or ask.
    #[arg(long, value_enum, default_value_t = pia_sim::Condition::Both)]
    pub condition: pia_sim::Condition,
    /// The loopback port the live processes meet at (0: a free one).
    #[arg(long, default_value_t = 0)]
    pub port: u16,
    /// The live run in Foxglove (`pia sim --view`): it then runs in real time.
    #[command(flatten)]
    pub view: pia_view::ViewArgs,
}

struct Spawned(Child);

impl Spawned {
    fn stop(&mut self) {
        interrupt(&mut self.0);
    }
}

/// SIGINT so the process writes its report, then SIGKILL if it lingers past 5 s.
pub(crate) fn interrupt(child: &mut Child) {
    let _ = Command::new("kill").args(["-INT", &child.id().to_string()]).status();
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(5) {
        if matches!(child.try_wait(), Ok(Some(_))) {
            return;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let _ = child.kill();
    let _ = child.wait();
}

impl Drop for Spawned {
    fn drop(&mut self) {
        if matches!(self.0.try_wait(), Ok(None)) {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
}

fn spawn(exe: &Path, args: &[&str], log: &Path) -> Result<Spawned> {
    let file = std::fs::File::create(log).with_context(|| format!("creating {}", log.display()))?;
    let child = Command::new(exe)
        .arg("-v")
        .args(args)
        .stdout(Stdio::null())
        .stderr(file)
        .spawn()
        .with_context(|| format!("starting {} {}", exe.display(), args.join(" ")))?;
    Ok(Spawned(child))
}

/// Runs the demo.
///
/// Why it is long: it is the demo's five steps in order (simulate, windows, train,
/// evaluate, the live run over mutual TLS), each printing its line; the work of each is
/// the command it names.
pub fn demo(a: &DemoArgs) -> Result<()> {
    let started = Instant::now();
    let out = match &a.out {
        Some(o) => o.clone(),
        None => {
            let secs = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_secs());
            PathBuf::from(format!("pia-demo-{secs}"))
        }
    };
    use pia_sim::Condition::{Ask, Both, Predictor};
    anyhow::ensure!(matches!(a.condition, Predictor | Both | Ask), "--condition must be predictor, both or ask");
    std::fs::create_dir_all(&out).with_context(|| format!("creating {}", out.display()))?;
    let (data, windows, model, eval, live) =
        (out.join("data"), out.join("windows"), out.join("model"), out.join("eval"), out.join("live"));

    outln!("[1/5] simulating {} volunteers × {} runs of scenario 6 (baseline) → {}", a.volunteers, a.runs, data.display())?;
    let job = crate::simulate::SimulateJob {
        scenario: pia_sim::Scenario::load("6")?,
        volunteers: a.volunteers,
        runs: a.runs,
        seed: a.seed,
        condition: pia_sim::Condition::Baseline,
        out: data.clone(),
        jobs: std::thread::available_parallelism().map_or(1, |n| n.get()),
        config: crate::simulate::SimConfig::load(None)?,
    };
    let m = crate::simulate::simulate(&job)?;
    outln!(
        "      {} runs, {} reached the goal",
        m.runs.len(),
        m.runs.iter().filter(|r| r.outcome == pia_msgs::Outcome::Goal.as_str()).count()
    )?;

    outln!("[2/5] building training windows → {}", windows.display())?;
    crate::learn::dataset_build(&data, &windows, &pia_dataset::WindowConfig::default())?;

    outln!("[3/5] training the CNN-LSTM ({} epochs × {} windows) → {}", a.epochs, a.max_train_windows, model.display())?;
    let mut cfg = pia_training::TrainConfig::new(pia_model::CnnLstmConfig::new());
    cfg.epochs = a.epochs;
    cfg.seed = a.seed;
    cfg.max_train_windows = a.max_train_windows;
    cfg.max_val_windows = 256;
    crate::learn::train_cmd(&windows, &model, &cfg, false, crate::learn::DeviceName::Cpu)?;

    outln!("[4/5] evaluating per volunteer against persistence, drift and the ridge → {}", eval.display())?;
    crate::learn::evaluate_cmd(
        Some(&model),
        &windows,
        Selection::Split(pia_dataset::Split::Test),
        &eval,
        2.0,
        crate::learn::DeviceName::Cpu,
    )?;

    // The secure wire (a fresh folder each run): the lab is the router, the others connect over mutual TLS.
    let port = if a.port == 0 { pia_live::free_loopback_port()? } else { a.port };
    let (endpoint, secure) = (format!("tls/127.0.0.1:{port}"), live.join("secure"));
    let _ = std::fs::remove_dir_all(&secure);
    let secure =
        pia_live::secure::init(&secure, &pia_live::InitOptions { listen: Some(endpoint.clone()), ..Default::default() })?.dir;
    let role = |r: pia_live::Identity| r.config_path(&secure).to_string_lossy().to_string();
    let (robot_cfg, serve_cfg, control_cfg) =
        (role(pia_live::Identity::Robot), role(pia_live::Identity::Serve), role(pia_live::Identity::Control));
    outln!("[5/5] live on Zenoh, mutual TLS ({endpoint}): pia sim --live, pia serve, pia control ({})", a.condition)?;
    let exe = std::env::current_exe().context("locating the pia binary")?;
    let (model_s, live_s) = (model.to_string_lossy().to_string(), live.to_string_lossy().to_string());
    let serve_report = live.join("serve.json").to_string_lossy().to_string();
    let control_report = live.join("control.json").to_string_lossy().to_string();
    let view = a.view.view.map(|v| v.to_string());
    if let Some(v) = &view {
        let link = pia_view::app_url(&format!("ws://{v}"));
        outln!("      live view: {link} (or ws://{v} in Foxglove or Lichtblick; layout docs/foxglove/pia.json)")?;
    }
    let mut sim = spawn(
        &exe,
        &[
            "sim",
            "--live",
            "--scenario",
            "6",
            "--condition",
            a.condition.as_str(),
            "--volunteer",
            "0",
            "--seed",
            &(a.seed + 1000).to_string(),
            "--zenoh-config",
            &robot_cfg,
            "--wait-for-predictor",
            "--out",
            &live_s,
        ]
        .into_iter()
        .chain(view.iter().flat_map(|v| ["--view", v.as_str()]))
        .chain(a.view.view_remote.then_some("--view-remote"))
        .collect::<Vec<_>>(),
        &live.join("sim.log"),
    )?;
    let mut serve = spawn(
        &exe,
        &["serve", "--model", &model_s, "--zenoh-config", &serve_cfg, "--report", &serve_report],
        &live.join("serve.log"),
    )?;
    let mut control = spawn(
        &exe,
        &[
            "control",
            "--scenario",
            "6",
            "--condition",
            a.condition.as_str(),
            "--sim-time",
            "--zenoh-config",
            &control_cfg,
            "--report",
            &control_report,
        ],
        &live.join("control.log"),
    )?;
    let deadline = Instant::now() + Duration::from_secs(300);
    let status = loop {
        if let Some(s) = sim.0.try_wait()? {
            break s;
        }
        anyhow::ensure!(Instant::now() < deadline, "the live run took over 5 minutes: see {}", live.join("sim.log").display());
        std::thread::sleep(Duration::from_millis(50));
    };
    control.stop();
    serve.stop();
    anyhow::ensure!(status.success(), "the live run failed: see {}", live.join("sim.log").display());
    let result: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(live.join("result.json"))?)?;
    let file = result["file"].as_str().unwrap_or_default().to_string();
    let png = live.join("run.png");
    pia_experiments::viz::plot_run(&live.join(&file), &png)?;
    let r = &result["result"];
    let l = &result["live"];
    out!("\n")?;
    outln!(
        "live run: {} in {:.1} s simulated, mean force {:.2} N, {} ticks, {} predictions, {} fallback ticks",
        r["outcome"].as_str().unwrap_or("?"),
        r["duration_s"].as_f64().unwrap_or(0.0),
        r["mean_force_n"].as_f64().unwrap_or(0.0),
        l["ticks"],
        l["predictions"],
        r["fallbacks"]
    )?;
    outln!("done in {:.0} s. Files:", started.elapsed().as_secs_f64())?;
    outln!("  runs:        {}", data.join("manifest.json").display())?;
    outln!("  windows:     {}", windows.display())?;
    outln!("  model:       {}", model.display())?;
    outln!("  evaluation:  {} and {}", eval.join("evaluation.json").display(), eval.join("error_vs_horizon.png").display())?;
    outln!("  live run:    {} (plot {})", live.join(&file).display(), png.display())?;
    outln!("  live logs:   {} (service, controller, sim; counters in serve.json, control.json)", live.display())?;
    Ok(())
}
