//! `pia ab`: the paper's experiments as one command — a plan, its cohort and
//! conditions, every run kept, `results.csv`, `stats.json` and the report.
//! In-process by default; `--live` runs each run through the real `pia serve`,
//! `pia control` and `pia sim --live` processes over Zenoh on loopback.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

use anyhow::{Context, Result};
use clap::Args;
use pia_experiments::{Plan, RunContext, RunExecutor, RunOptions, RunOutput, RunnerError};

use crate::demo::interrupt;

/// `pia ab`.
#[derive(Debug, Clone, Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct AbArgs {
    /// A study with people instead of a simulated round: `schedule` its runs and questionnaires, `analyze` what came back.
    #[command(subcommand)]
    pub study: Option<Study>,
    /// The plan: round1, round2, ask (shipped, see crates/study/experiments/plans/; ask: baseline, predictor, both and ask) or a plan TOML file.
    #[arg(long, default_value = "round2")]
    pub plan: String,
    /// Output folder: plan.toml, runs/*.mcap, results.csv, stats.json, report.md, report.html, figures/.
    #[arg(long, value_name = "DIR", default_value = "report")]
    pub out: PathBuf,
    /// The predictor's model artifact (overrides the plan's `model`).
    #[arg(long, value_name = "DIR")]
    pub model: Option<PathBuf>,
    /// Cohort size (overrides the plan's).
    #[arg(long)]
    pub volunteers: Option<usize>,
    /// Cohort seed (overrides the plan's).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Worker threads for the in-process runs (default: every core).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Run every run through the live processes (pia serve, pia control, pia sim --live) over Zenoh, one at a time.
    #[arg(long)]
    pub live: bool,
    /// With --live: the loopback port the live processes meet at (0: a free one).
    #[arg(long, default_value_t = 0)]
    pub port: u16,
    /// The paper's controller exactly: [partnership] (the force filter, roles as states, the route yield, the sweep limit) and the approach governor off, to compare it with pia's.
    #[arg(long)]
    pub paper_strict: bool,
}

/// `pia ab schedule` / `pia ab analyze`.
#[derive(Debug, Clone, clap::Subcommand)]
pub enum Study {
    /// Writes STUDY/: plan.toml, schedule.csv (who does which condition in which order, and the name each recording is saved under: pia ab's), questionnaire.csv and final.csv (templates), items.md (the items' texts).
    Schedule {
        /// The plan: round1, round2, ask or a plan TOML file (the same counterbalancing and seeds as pia ab).
        #[arg(long, default_value = "round2")]
        plan: String,
        /// The study folder to write.
        #[arg(long, value_name = "STUDY")]
        out: PathBuf,
        /// Cohort size (overrides the plan's).
        #[arg(long)]
        volunteers: Option<usize>,
    },
    /// Measures the recordings named in STUDY/schedule.csv, merges the questionnaires and writes results.csv, stats.json, missing.csv and the report; run it again as runs come in.
    Analyze {
        /// The study folder (from `pia ab schedule`, with the answers filled in).
        study: PathBuf,
        /// The folder the recordings are under (schedule.csv's `recording` is a path inside it: a file or a rosbag2 folder).
        #[arg(long, value_name = "DIR")]
        recordings: PathBuf,
        /// Where to write the analysis.
        #[arg(long, value_name = "REPORT", default_value = "study-report")]
        out: PathBuf,
    },
}

fn study(s: &Study) -> Result<()> {
    match s {
        Study::Schedule { plan, out, volunteers } => {
            let mut p = Plan::load(plan)?;
            p.cohort.size = volunteers.unwrap_or(p.cohort.size);
            outln!("{}", pia_experiments::study::write_study(&p, out)?.summary(&p))
        }
        Study::Analyze { study, recordings, out } => {
            let a = pia_experiments::analyze::analyze_study(study, recordings)?;
            outln!("{}", pia_experiments::analyze::write_analysis(&a, out)?.summary(&a))
        }
    }
}

/// Runs `pia ab`.
pub fn ab(a: &AbArgs) -> Result<()> {
    if let Some(s) = &a.study {
        return study(s);
    }
    let mut plan = Plan::load(&a.plan)?;
    if let Some(m) = &a.model {
        plan.model = m.to_string_lossy().into_owned();
    }
    if let Some(n) = a.volunteers {
        plan.cohort.size = n;
    }
    if let Some(s) = a.seed {
        plan.cohort.seed = s;
    }
    if a.paper_strict {
        plan.episode.params.make_paper_strict();
    }
    plan.validate()?;
    let total = pia_experiments::schedule(&plan)?.len();
    let bar = crate::progress(total as u64, "runs");
    bar.set_message(if a.live { "live" } else { "in-process" });
    let progress = |done: usize, _total: usize| bar.set_position(done as u64);
    let opts = RunOptions { jobs: a.jobs, progress: Some(&progress) };
    let started = Instant::now();
    let results = if a.live {
        let live = LiveRuns::start(&plan, &a.out, a.port)?;
        let r = pia_experiments::run_plan_with(&plan, &a.out, &live, &opts);
        live.stop();
        r?
    } else {
        pia_experiments::run_plan(&plan, &a.out, &opts)?
    };
    bar.finish_and_clear();
    let runs_s = started.elapsed().as_secs_f64();
    let files = pia_experiments::write_report(&results, &a.out)?;
    outln!(
        "plan {}: {} runs ({}) in {runs_s:.1} s, {} volunteers, seed {}",
        plan.name,
        results.records.len(),
        if a.live { "live over Zenoh" } else { "in-process" },
        plan.cohort.size,
        plan.cohort.seed
    )?;
    for line in pia_experiments::report::verdict_lines(&results) {
        outln!("  {line}")?;
    }
    outln!(
        "results: {}, {}; report: {} and {}",
        a.out.join("results.csv").display(),
        a.out.join("stats.json").display(),
        files.markdown.display(),
        files.html.display()
    )?;
    Ok(())
}

/// The live executor: one `pia serve` for the whole plan; per run, a `pia control`
/// and a `pia sim --live` for a robot of its own (`ab<N>`), on loopback.
struct LiveRuns {
    exe: PathBuf,
    endpoint: String,
    work: PathBuf,
    serve: Mutex<Option<Child>>,
    next: Mutex<u32>,
    /// The loopback hub every process connects to (peers find each other through it).
    _hub: zenoh::Session,
}

impl LiveRuns {
    fn start(plan: &Plan, out: &Path, port: u16) -> Result<LiveRuns> {
        let exe = std::env::current_exe().context("locating the pia binary")?;
        let work = out.join("live");
        std::fs::create_dir_all(&work).with_context(|| format!("creating {}", work.display()))?;
        let (hub, endpoint) = pia_live::open_rendezvous(port)?;
        let serve = if plan.needs_predictor()? {
            let log = std::fs::File::create(work.join("serve.log"))?;
            let report = work.join("serve.json");
            let child = Command::new(&exe)
                .args(["-v", "serve", "--model", &plan.model, "--connect", &endpoint, "--report"])
                .arg(&report)
                .stdout(Stdio::null())
                .stderr(log)
                .spawn()
                .context("starting pia serve")?;
            Some(child)
        } else {
            None
        };
        Ok(LiveRuns { exe, endpoint, work, serve: Mutex::new(serve), next: Mutex::new(0), _hub: hub })
    }

    fn stop(&self) {
        if let Ok(mut s) = self.serve.lock()
            && let Some(child) = s.as_mut()
        {
            interrupt(child);
        }
    }

    /// Why it is long: one A/B run through the live processes in order: its
    /// configuration, the three processes started, the run awaited, and its result read
    /// back from the recording as a lab's would be.
    fn run(&self, ctx: &RunContext<'_>) -> Result<RunOutput> {
        let n = {
            let mut g = self.next.lock().map_err(|_| anyhow::anyhow!("lock poisoned"))?;
            *g += 1;
            *g
        };
        let robot = format!("ab{n}");
        let dir = self.work.join(&robot);
        std::fs::create_dir_all(&dir)?;
        // The run's whole configuration, as the in-process runner uses it.
        let cfg =
            crate::simulate::SimConfig { episode: ctx.plan.episode.clone(), trait_ranges: ctx.plan.cohort.trait_ranges.clone() };
        let cfg_path = dir.join("config.toml");
        std::fs::write(&cfg_path, toml::to_string(&cfg)?)?;
        let cond = ctx.condition.name.as_str();
        let scenario = ctx.scheduled.scenario.as_str();
        let cfg_s = cfg_path.to_string_lossy().to_string();
        let spawn = |name: &str, args: &[&str]| -> Result<Child> {
            let log = std::fs::File::create(dir.join(format!("{name}.log")))?;
            Command::new(&self.exe)
                .arg("-v")
                .args(args)
                .stdout(Stdio::null())
                .stderr(log)
                .spawn()
                .with_context(|| format!("starting pia {name}"))
        };
        let (idx, cohort_seed, run_seed) =
            (ctx.scheduled.volunteer_index.to_string(), ctx.plan.cohort.seed.to_string(), ctx.seed.to_string());
        let dir_s = dir.to_string_lossy().to_string();
        let mut sim_args = vec![
            "sim",
            "--live",
            "--robot",
            &robot,
            "--scenario",
            scenario,
            "--condition",
            cond,
            "--volunteer",
            &idx,
            "--seed",
            &cohort_seed,
            "--run-seed",
            &run_seed,
            "--config",
            &cfg_s,
            "--out",
            &dir_s,
            "--connect",
            &self.endpoint,
        ];
        if ctx.condition.predictor {
            sim_args.push("--wait-for-predictor");
        }
        let mut sim = spawn("sim", &sim_args)?;
        let mut control = spawn(
            "control",
            &[
                "control",
                "--robot",
                &robot,
                "--scenario",
                scenario,
                "--condition",
                cond,
                "--sim-time",
                "--config",
                &cfg_s,
                "--connect",
                &self.endpoint,
            ],
        )?;
        let deadline = Instant::now() + Duration::from_secs(600);
        let status = loop {
            if let Some(s) = sim.try_wait()? {
                break s;
            }
            if Instant::now() > deadline {
                let _ = sim.kill();
                break sim.wait()?;
            }
            std::thread::sleep(Duration::from_millis(10));
        };
        interrupt(&mut control);
        anyhow::ensure!(status.success(), "pia sim --live failed: see {}", dir.join("sim.log").display());
        let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("result.json"))?)?;
        let mcap = dir.join(report["file"].as_str().unwrap_or_default());
        let mut result: pia_sim::EpisodeResult = serde_json::from_value(report["result"].clone())?;
        // The series the figures need are not in result.json: read them back from the run's MCAP,
        // as a lab's recording is read (the force as `World::sense` computes it, to the last bit).
        let logged = pia_experiments::analyze::measure_recording(&mcap)
            .map_err(|e| anyhow::anyhow!("reading {}: {e}", mcap.display()))?
            .result;
        (result.trajectory, result.force_series) = (logged.trajectory, logged.force_series);
        std::fs::rename(&mcap, ctx.mcap_path).or_else(|_| std::fs::copy(&mcap, ctx.mcap_path).map(|_| ()))?;
        let predictions = report["live"]["predictions"].as_u64().unwrap_or(0);
        let predictor = ctx.condition.predictor.then_some(pia_experiments::runner::PredictorCounters {
            predictions,
            refused_inputs: 0,
            model_errors: 0,
        });
        Ok(RunOutput { result, predictor })
    }
}

impl RunExecutor for LiveRuns {
    fn name(&self) -> &str {
        "live"
    }

    fn parallel(&self) -> bool {
        false
    }

    fn execute(&self, ctx: &RunContext<'_>) -> Result<RunOutput, RunnerError> {
        self.run(ctx).map_err(|e| RunnerError::Executor {
            volunteer: ctx.scheduled.volunteer.clone(),
            condition: ctx.scheduled.condition.clone(),
            reason: format!("{e:#}"),
        })
    }
}
