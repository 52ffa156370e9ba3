//! `pia simulate`: a seeded cohort of simulated volunteers through a scenario, one
//! ROS 2 MCAP per run, and `manifest.json` of what was produced.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use indicatif::{ProgressBar, ProgressStyle};
use pia_dataset::{Recorder, RecorderOptions, RunMetadata};
use pia_msgs::Topics;
use pia_sim::{
    ConditionName, EpisodeOptions, EpisodeResult, PlausibilitySummary, RunCondition, RunId, RunPlausibility, Scenario,
    TraitRanges, Volunteer, cohort, run_episode,
};
use serde::{Deserialize, Serialize};

/// Everything a simulation is configured by, saved as `config.toml` beside the runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(default, deny_unknown_fields)]
pub struct SimConfig {
    /// Force model, node, pair, sensors and timing.
    pub episode: EpisodeOptions,
    /// The ranges volunteers' traits are drawn from.
    pub trait_ranges: TraitRanges,
}

impl SimConfig {
    /// Reads a TOML config (missing keys take their defaults) and validates it.
    pub fn load(path: Option<&Path>) -> Result<Self> {
        let cfg: SimConfig = match path {
            None => SimConfig::default(),
            Some(p) => {
                let text = std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
                toml::from_str(&text).with_context(|| format!("in {}", p.display()))?
            }
        };
        cfg.episode.params.validate()?;
        cfg.trait_ranges.validate()?;
        Ok(cfg)
    }
}

/// What `pia simulate` was asked to do (validated flags).
#[derive(Debug, Clone)]
pub struct SimulateJob {
    /// The scenario.
    pub scenario: Scenario,
    /// Volunteers in the cohort.
    pub volunteers: usize,
    /// Runs per volunteer.
    pub runs: usize,
    /// Seed of the cohort and of every run.
    pub seed: u64,
    /// The condition of every run.
    pub condition: ConditionName,
    /// Output folder.
    pub out: PathBuf,
    /// Worker threads.
    pub jobs: usize,
    /// Configuration.
    pub config: SimConfig,
    /// Show a progress bar.
    pub progress: bool,
}

/// One run in `manifest.json` (the contract's keys, then extras).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ManifestRun {
    /// The MCAP file, relative to the manifest.
    pub file: String,
    /// Scenario name.
    pub scenario: String,
    /// Volunteer id.
    pub volunteer: String,
    /// Run number of this volunteer (1-based).
    pub run: usize,
    /// Condition label.
    pub condition: String,
    /// The run's seed.
    pub seed: u64,
    /// `goal` | `collision` | `timeout`.
    pub outcome: String,
    /// Duration [s].
    pub duration_s: f64,
    /// Robot path length [m].
    pub path_length_m: f64,
    /// Mean human force [N].
    pub mean_force_n: f64,
    /// Max human force [N].
    pub max_force_n: f64,
    /// Mean force over the last 25 % [N].
    pub mean_force_last25_n: f64,
    /// Button presses.
    pub button_presses: u32,
    /// Fraction of ticks per role.
    pub role_fraction: BTreeMap<String, f64>,
    /// Ticks with a safety fallback.
    pub fallbacks: u64,
    /// Seconds the human's body touched a wall.
    pub human_contact_s: f64,
    /// Seconds the bar touched a wall.
    pub bar_contact_s: f64,
    /// The human's route at each decision point.
    pub routes: Vec<String>,
    /// Messages recorded.
    pub messages: u64,
    /// File size [bytes].
    pub bytes: u64,
}

/// `manifest.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Every run, in (volunteer, run) order.
    pub runs: Vec<ManifestRun>,
    /// The scenario.
    pub scenario: String,
    /// The condition requested.
    pub condition: String,
    /// Cohort seed.
    pub seed: u64,
    /// Volunteers.
    pub volunteers: usize,
    /// Runs per volunteer.
    pub runs_per_volunteer: usize,
    /// pia's version.
    pub pia_version: String,
    /// The simulated volunteers' motion and force over the cohort (pooled).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub human: Option<PlausibilitySummary>,
}

pub use pia_sim::run_seed;

/// A recorded run's manifest row and its human's plausibility measures.
type RunRow = (ManifestRun, RunPlausibility);

/// Runs one episode and records it; returns its manifest row.
pub fn record_run(
    scn: &Scenario,
    v: &Volunteer,
    cond: &RunCondition,
    run: usize,
    seed: u64,
    opts: &EpisodeOptions,
    dir: &Path,
) -> Result<(ManifestRun, EpisodeResult)> {
    let label = cond.label(scn);
    let file = format!("{}_{}_{}_r{}.mcap", scn.name, cond.name, v.id, run);
    let path = dir.join(&file);
    let meta = RunMetadata {
        scenario: scn.name.clone(),
        volunteer: v.id.clone(),
        condition: label.clone(),
        seed,
        extra: BTreeMap::from([
            ("run".to_string(), run.to_string()),
            ("pia_version".to_string(), env!("CARGO_PKG_VERSION").to_string()),
        ]),
    };
    let topics = Topics::default();
    let mut rec = Recorder::create(&path, &meta, RecorderOptions::for_topics(&topics))
        .with_context(|| format!("creating {}", path.display()))?;
    let id = RunId { volunteer: v.id.clone(), condition: label.clone(), seed };
    let mut write_err = None;
    let result = run_episode(scn, v, cond, &id, opts, None, &mut |t, m| {
        if write_err.is_none()
            && let Err(e) = rec.write_run(&topics, t, &m)
        {
            write_err = Some(e);
        }
    })?;
    if let Some(e) = write_err {
        return Err(e).with_context(|| format!("recording {}", path.display()));
    }
    let outcome = BTreeMap::from([
        ("outcome".to_string(), result.outcome.as_str().to_string()),
        ("duration_s".to_string(), format!("{:.3}", result.duration_s)),
        ("mean_force_n".to_string(), format!("{:.4}", result.mean_force_n)),
        ("button_presses".to_string(), result.button_presses.to_string()),
    ]);
    rec.add_metadata("pia_outcome", &outcome)?;
    let stats = rec.finish().with_context(|| format!("finishing {}", path.display()))?;
    let row = ManifestRun {
        file,
        scenario: scn.name.clone(),
        volunteer: v.id.clone(),
        run,
        condition: label,
        seed,
        outcome: result.outcome.as_str().to_string(),
        duration_s: result.duration_s,
        path_length_m: result.path_length_m,
        mean_force_n: result.mean_force_n,
        max_force_n: result.max_force_n,
        mean_force_last25_n: result.mean_force_last25_n,
        button_presses: result.button_presses,
        role_fraction: result.role_fraction.clone(),
        fallbacks: result.fallbacks,
        human_contact_s: result.human_contact_s,
        bar_contact_s: result.bar_contact_s,
        routes: result.routes.clone(),
        messages: stats.messages,
        bytes: stats.file_bytes,
    };
    Ok((row, result))
}

/// Runs the cohort in parallel and writes the manifest and the config beside the runs.
pub fn simulate(job: &SimulateJob) -> Result<Manifest> {
    if job.volunteers == 0 || job.runs == 0 {
        bail!("--volunteers and --runs must be at least 1");
    }
    std::fs::create_dir_all(&job.out).with_context(|| format!("creating {}", job.out.display()))?;
    let vols = cohort(job.volunteers, job.seed, &job.config.trait_ranges)?;
    let cond = RunCondition::resolve(job.condition, &job.scenario);
    if cond.predictor {
        bail!(
            "--condition {} needs a predictor in the loop; `pia simulate` records runs without one (use baseline or buttons)",
            job.condition
        );
    }
    let tasks: Vec<(usize, usize)> = (0..vols.len()).flat_map(|v| (1..=job.runs).map(move |r| (v, r))).collect();
    let bar = if job.progress { ProgressBar::new(tasks.len() as u64) } else { ProgressBar::hidden() };
    bar.set_style(
        ProgressStyle::with_template("{spinner} simulating [{bar:30}] {pos}/{len} runs {elapsed} (eta {eta}) {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<Result<RunRow>>>> = Mutex::new((0..tasks.len()).map(|_| None).collect());
    let started = Instant::now();
    std::thread::scope(|s| {
        for w in 0..job.jobs.max(1).min(tasks.len()) {
            let (tasks, vols, next, results, bar, cond) = (&tasks, &vols, &next, &results, &bar, &cond);
            let builder = std::thread::Builder::new().name(format!("pia-sim-{w}"));
            let spawned = builder.spawn_scoped(s, move || {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(&(vi, run)) = tasks.get(i) else { break };
                    let v = &vols[vi];
                    let seed = run_seed(v.seed, run, &job.scenario.name);
                    let r = record_run(&job.scenario, v, cond, run, seed, &job.config.episode, &job.out)
                        .map(|(row, res)| (row, res.plausibility));
                    if let Ok((row, _)) = &r {
                        bar.set_message(format!("{} {} {}", row.volunteer, row.run, row.outcome));
                    }
                    if let Ok(mut g) = results.lock() {
                        g[i] = Some(r);
                    }
                    bar.inc(1);
                }
            });
            if let Err(e) = spawned {
                tracing::error!("could not start a worker thread: {e}");
            }
        }
    });
    bar.finish_and_clear();
    let wall = started.elapsed().as_secs_f64();
    let mut runs = Vec::with_capacity(tasks.len());
    let mut failures = Vec::new();
    let mut human = RunPlausibility::default();
    for (i, r) in results.into_inner().map_err(|_| anyhow::anyhow!("a worker panicked"))?.into_iter().enumerate() {
        match r {
            Some(Ok((row, p))) => {
                runs.push(row);
                human.merge(&p);
            }
            Some(Err(e)) => failures.push(format!("volunteer {} run {}: {e:#}", vols[tasks[i].0].id, tasks[i].1)),
            None => failures.push(format!("volunteer {} run {}: not run", vols[tasks[i].0].id, tasks[i].1)),
        }
    }
    let manifest = Manifest {
        runs,
        scenario: job.scenario.name.clone(),
        condition: cond.label(&job.scenario),
        seed: job.seed,
        volunteers: job.volunteers,
        runs_per_volunteer: job.runs,
        pia_version: env!("CARGO_PKG_VERSION").to_string(),
        human: (human.summary().runs > 0).then(|| human.summary()),
    };
    std::fs::write(job.out.join("manifest.json"), serde_json::to_string_pretty(&manifest)?)?;
    std::fs::write(job.out.join("config.toml"), toml::to_string_pretty(&job.config)?)?;
    std::fs::write(job.out.join("cohort.json"), serde_json::to_string_pretty(&vols)?)?;
    let sim_s: f64 = manifest.runs.iter().map(|r| r.duration_s).sum();
    tracing::info!(runs = manifest.runs.len(), wall_s = wall, sim_s, "simulated {:.0}× real time", sim_s / wall.max(1e-9));
    if !failures.is_empty() {
        bail!("{} of {} runs failed:\n  {}", failures.len(), tasks.len(), failures.join("\n  "));
    }
    Ok(manifest)
}
