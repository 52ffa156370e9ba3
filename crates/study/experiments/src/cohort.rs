//! A seeded cohort of simulated volunteers through a scenario: one ROS 2 MCAP per run
//! (the one [`EpisodeRecorder`]), and `manifest.json` of what was produced (`pia simulate`,
//! `pia demo`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use pia_msgs::Topics;
use pia_recordings::{EpisodeRecorder, RunMetadata};
use pia_sim::{
    Condition, EpisodeOptions, EpisodeResult, PartnershipSummary, PlausibilitySummary, RunCondition, RunId, RunPartnership,
    RunPlausibility, Scenario, SimError, TraitRanges, Volunteer, cohort, run_episode,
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
    ///
    /// # Errors
    /// [`CohortError::Config`] for a file that cannot be read or parsed, or values out of range.
    pub fn load(path: Option<&Path>) -> Result<Self, CohortError> {
        let cfg: SimConfig = match path {
            None => SimConfig::default(),
            Some(p) => {
                let text = pia_files::read_text(p, pia_files::Kind::Config).map_err(CohortError::ConfigRead)?;
                toml::from_str(&text).map_err(|e| CohortError::ConfigToml { path: p.to_owned(), source: Box::new(e) })?
            }
        };
        let path = path.map(Path::to_owned).unwrap_or_default();
        cfg.episode.params.validate().map_err(|e| CohortError::Config { path: path.clone(), source: Box::new(e) })?;
        cfg.trait_ranges.validate().map_err(|e| CohortError::Config { path, source: Box::new(e) })?;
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
    pub condition: Condition,
    /// Output folder.
    pub out: PathBuf,
    /// Worker threads.
    pub jobs: usize,
    /// Configuration.
    pub config: SimConfig,
}

impl Manifest {
    /// What `pia simulate` prints when the cohort is recorded in `wall_s` seconds of
    /// wall time: runs, goals, the real-time factor, where the manifest is, and the
    /// cohort's human and partnership measures.
    pub fn report(&self, wall_s: f64, manifest: &Path) -> String {
        let goals = self.runs.iter().filter(|r| r.outcome == pia_msgs::Outcome::Goal.as_str()).count();
        let sim_s: f64 = self.runs.iter().map(|r| r.duration_s).sum();
        let mut s = format!(
            "{} runs of {} ({goals} reached the goal) in {wall_s:.1} s wall ({:.0}× real time): {}\n",
            self.runs.len(),
            self.scenario,
            sim_s / wall_s.max(1e-9),
            manifest.display()
        );
        if let Some(h) = &self.human {
            s.push_str(&format!("the simulated volunteers, over the cohort:\n{}", h.render()));
        }
        if let Some(p) = &self.partnership {
            s.push_str(&format!("the partnership, mean over the runs:\n{}", p.render()));
        }
        s
    }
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
    /// The pair's partnership over the cohort (each run weighted equally): role changes,
    /// time in each role, opposition, the commanded speed's steadiness.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub partnership: Option<PartnershipSummary>,
}

pub use pia_sim::run_seed;

/// A recorded run's manifest row and its human's plausibility measures.
type RunRow = (ManifestRun, RunPlausibility, Option<RunPartnership>);

/// Why a cohort could not be simulated or recorded.
#[derive(Debug, thiserror::Error)]
pub enum CohortError {
    /// The simulation config file cannot be read.
    #[error("simulation config")]
    ConfigRead(#[source] pia_files::FileError),
    /// The simulation config is not one (TOML, fields).
    #[error("simulation config {}: {source}", path.display())]
    ConfigToml {
        /// The file.
        path: PathBuf,
        /// What the parser said.
        #[source]
        source: Box<toml::de::Error>,
    },
    /// The simulation config's values cannot be used (force model or trait ranges).
    #[error("simulation config {}: {source}", path.display())]
    Config {
        /// The file (empty: the defaults).
        path: PathBuf,
        /// What refused them.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// The job cannot be run as asked.
    #[error("{0}")]
    Job(String),
    /// The simulator refused the cohort or a run.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// A run's file could not be written.
    #[error("recording {}", path.display())]
    Record {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: pia_recordings::RecordError,
    },
    /// The manifest, config or cohort could not be written.
    #[error("writing {}", path.display())]
    Write {
        /// The file or folder.
        path: PathBuf,
        /// What failed (the OS, or the serialiser).
        #[source]
        source: Box<dyn std::error::Error + Send + Sync>,
    },
    /// Some runs failed (each named); the others are recorded.
    #[error("{} of {total} runs failed:\n  {}", failures.len(), failures.join("\n  "))]
    Runs {
        /// `volunteer V run R: why`, one per failed run.
        failures: Vec<String>,
        /// Runs asked for.
        total: usize,
    },
}

/// Runs one episode and records it; returns its manifest row.
pub fn record_run(
    scn: &Scenario,
    v: &Volunteer,
    cond: &RunCondition,
    run: usize,
    seed: u64,
    opts: &EpisodeOptions,
    dir: &Path,
) -> Result<(ManifestRun, EpisodeResult), CohortError> {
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
    let record_err = |source| CohortError::Record { path: path.clone(), source };
    let mut rec = EpisodeRecorder::create(&path, &meta, &Topics::default()).map_err(record_err)?;
    let id = RunId { volunteer: v.id.clone(), condition: label.clone(), seed };
    let result = run_episode(scn, v, cond, &id, opts, None, &mut |t, m| {
        rec.record(t, &m);
    })?;
    let stats = rec.finish(&crate::runner::run_outcome(&result)).map_err(record_err)?;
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

/// Runs the cohort on `job.jobs` threads and writes, beside the runs,
/// `manifest.json`, `config.toml` and `cohort.json`; `on_run` hears of each recorded
/// run as it ends (a progress bar).
///
/// # Errors
/// [`CohortError`]: a job that cannot run as asked, a simulator or write error, or
/// [`CohortError::Runs`] naming every failed run (the others are recorded).
pub fn simulate(job: &SimulateJob, on_run: &(dyn Fn(&ManifestRun) + Sync)) -> Result<Manifest, CohortError> {
    if job.volunteers == 0 || job.runs == 0 {
        return Err(CohortError::Job("--volunteers and --runs must be at least 1".into()));
    }
    let write_err =
        |path: &Path, e: Box<dyn std::error::Error + Send + Sync>| CohortError::Write { path: path.to_owned(), source: e };
    std::fs::create_dir_all(&job.out).map_err(|e| write_err(&job.out, Box::new(e)))?;
    let vols = cohort(job.volunteers, job.seed, &job.config.trait_ranges)?;
    let cond = RunCondition::resolve(job.condition, &job.scenario);
    if cond.predictor {
        return Err(CohortError::Job(format!(
            "--condition {} needs a predictor in the loop; `pia simulate` records runs without one (use baseline or buttons)",
            job.condition
        )));
    }
    let tasks: Vec<(usize, usize)> = (0..vols.len()).flat_map(|v| (1..=job.runs).map(move |r| (v, r))).collect();
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<Result<RunRow, CohortError>>>> = Mutex::new((0..tasks.len()).map(|_| None).collect());
    let started = Instant::now();
    std::thread::scope(|s| {
        for w in 0..job.jobs.max(1).min(tasks.len()) {
            let (tasks, vols, next, results, cond) = (&tasks, &vols, &next, &results, &cond);
            let builder = std::thread::Builder::new().name(format!("pia-sim-{w}"));
            let spawned = builder.spawn_scoped(s, move || {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(&(vi, run)) = tasks.get(i) else { break };
                    let v = &vols[vi];
                    let seed = run_seed(v.seed, run, &job.scenario.name);
                    let r = record_run(&job.scenario, v, cond, run, seed, &job.config.episode, &job.out)
                        .map(|(row, res)| (row, res.plausibility, res.partnership));
                    if let Ok((row, _, _)) = &r {
                        on_run(row);
                    }
                    if let Ok(mut g) = results.lock() {
                        g[i] = Some(r);
                    }
                }
            });
            if let Err(e) = spawned {
                tracing::error!("could not start a worker thread: {e}");
            }
        }
    });
    let wall = started.elapsed().as_secs_f64();
    let mut runs = Vec::with_capacity(tasks.len());
    let mut failures = Vec::new();
    let mut human = RunPlausibility::default();
    let mut partnership = Vec::new();
    let results = results.into_inner().map_err(|_| CohortError::Job("a worker thread panicked".into()))?;
    for (i, r) in results.into_iter().enumerate() {
        match r {
            Some(Ok((row, p, q))) => {
                runs.push(row);
                human.merge(&p);
                partnership.extend(q);
            }
            Some(Err(e)) => failures.push(format!("volunteer {} run {}: {}", vols[tasks[i].0].id, tasks[i].1, chain(&e))),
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
        partnership: (!partnership.is_empty()).then(|| PartnershipSummary::of(&partnership)),
    };
    type Serialised = Result<String, Box<dyn std::error::Error + Send + Sync>>;
    let texts: [(&str, Serialised); 3] = [
        ("manifest.json", serde_json::to_string_pretty(&manifest).map_err(Into::into)),
        ("config.toml", toml::to_string_pretty(&job.config).map_err(Into::into)),
        ("cohort.json", serde_json::to_string_pretty(&vols).map_err(Into::into)),
    ];
    for (name, text) in texts {
        let path = job.out.join(name);
        let text = text.map_err(|e| write_err(&path, e))?;
        std::fs::write(&path, text).map_err(|e| write_err(&path, Box::new(e)))?;
    }
    let sim_s: f64 = manifest.runs.iter().map(|r| r.duration_s).sum();
    tracing::info!(runs = manifest.runs.len(), wall_s = wall, sim_s, "simulated {:.0}× real time", sim_s / wall.max(1e-9));
    if !failures.is_empty() {
        return Err(CohortError::Runs { failures, total: tasks.len() });
    }
    Ok(manifest)
}

/// An error and its sources, `: `-separated.
fn chain(e: &dyn std::error::Error) -> String {
    let mut s = e.to_string();
    let mut source = e.source();
    while let Some(x) = source {
        s.push_str(": ");
        s.push_str(&x.to_string());
        source = x.source();
    }
    s
}
