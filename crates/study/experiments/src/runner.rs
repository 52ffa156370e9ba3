//! Running a plan: every scheduled run through a [`RunExecutor`] (in-process by default),
//! each run's MCAP kept in `OUT/runs/`, and `results.csv`, `stats.json` and `plan.toml`
//! written next to them.
//!
//! The in-process executor ([`InProcess`]) runs [`pia_sim::run_episode`] — the same
//! `Controller::step` as the live controller — with the predictor in the loop through
//! [`ServiceHook`] (the `pia serve` core, fed the run's own messages as CDR). Runs are
//! independent and seeded, so they run in parallel and the table does not depend on the
//! number of threads. A live executor (through `pia serve` / `pia control` over Zenoh)
//! implements the same trait outside this crate.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use pia_inference::{Service, ServiceConfig};
use pia_msgs::{ForcePrediction, RunMessage, Topics};
use pia_recordings::{EpisodeRecorder, RunMetadata, RunOutcome};
use pia_sim::{EpisodeResult, Observation, PredictorHook, RunCondition, RunId, Scenario, SimError, Volunteer};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::plan::{Plan, PlanError, ScheduledRun, schedule};
use crate::stats::{MeasureStats, StatsError, analyse_measure};

/// The `results.csv` columns every table has first (the contract).
pub const CONTRACT_COLUMNS: [&str; 9] = [
    "volunteer",
    "condition",
    "order",
    "outcome",
    "duration_s",
    "path_length_m",
    "mean_force_n",
    "max_force_n",
    "mean_force_last25_n",
];

/// The measures analysed in `stats.json`, in order.
pub const MEASURES: [&str; 5] = ["duration_s", "path_length_m", "mean_force_n", "max_force_n", "mean_force_last25_n"];

/// The value of one of [`MEASURES`] in a run's result.
pub fn measure_value(result: &EpisodeResult, measure: &str) -> Option<f64> {
    match measure {
        "duration_s" => Some(result.duration_s),
        "path_length_m" => Some(result.path_length_m),
        "mean_force_n" => Some(result.mean_force_n),
        "max_force_n" => Some(result.max_force_n),
        "mean_force_last25_n" => Some(result.mean_force_last25_n),
        // Counted, not among MEASURES' analyses; the hypotheses compare them too.
        "button_presses" => Some(f64::from(result.button_presses)),
        "requests" => Some(f64::from(result.requests.made)),
        _ => None,
    }
}

/// The roles, in the order of the `role_*_pct` columns.
pub fn role_names() -> Vec<&'static str> {
    pia_forcemodel::Role::ALL.iter().map(|r| r.as_str()).collect()
}

/// Why a plan could not be run.
#[derive(Debug, thiserror::Error)]
pub enum RunnerError {
    /// The plan is unusable.
    #[error(transparent)]
    Plan(#[from] PlanError),
    /// The simulator refused a run (scenario, cohort).
    #[error("simulation: {0}")]
    Sim(#[from] SimError),
    /// The predictor's model is missing or unusable.
    #[error("model {path}: {reason}")]
    Model {
        /// The model folder.
        path: String,
        /// What is wrong.
        reason: String,
        /// The error underneath (loading the bundle, starting the service).
        #[source]
        source: Option<Box<dyn std::error::Error + Send + Sync>>,
    },
    /// A run's MCAP could not be written.
    #[error("recording {path}")]
    Record {
        /// The file.
        path: String,
        /// What went wrong.
        #[source]
        source: pia_recordings::RecordError,
    },
    /// A file or folder could not be written.
    #[error("{path}: {source}")]
    Io {
        /// The file or folder.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The statistics could not be computed (malformed input).
    #[error("statistics: {0}")]
    Stats(#[from] StatsError),
    /// A run failed in an executor (a live executor's transport, for example).
    #[error("run {volunteer}/{condition}: {reason}")]
    Executor {
        /// The volunteer.
        volunteer: String,
        /// The condition.
        condition: String,
        /// What went wrong.
        reason: String,
    },
    /// The statistics could not be serialised.
    #[error("report: serialising the statistics")]
    Report(#[source] serde_json::Error),
    /// The thread pool could not be built.
    #[error("threads")]
    Threads(#[source] rayon::ThreadPoolBuildError),
}

pub(crate) fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> RunnerError + '_ {
    move |source| RunnerError::Io { path: path.display().to_string(), source }
}

/// What an executor gets for one run.
#[derive(Debug, Clone, Copy)]
pub struct RunContext<'a> {
    /// The plan.
    pub plan: &'a Plan,
    /// The run in the schedule.
    pub scheduled: &'a ScheduledRun,
    /// The run's scenario.
    pub scenario: &'a Scenario,
    /// The simulated volunteer.
    pub volunteer: &'a Volunteer,
    /// The sim's condition (buttons, role, predictor).
    pub condition: &'a RunCondition,
    /// The run's seed ([`run_seed`]).
    pub seed: u64,
    /// Where the run's MCAP must be written.
    pub mcap_path: &'a Path,
}

/// The predictor's counters for a run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct PredictorCounters {
    /// Predictions made.
    pub predictions: u64,
    /// Inputs the service refused (bad CDR, out of order, …).
    pub refused_inputs: u64,
    /// Model failures.
    pub model_errors: u64,
}

/// What an executor returns for one run.
#[derive(Debug, Clone)]
pub struct RunOutput {
    /// The outcome and measures (with trajectory and force series).
    pub result: EpisodeResult,
    /// The predictor's counters, in predictor conditions.
    pub predictor: Option<PredictorCounters>,
}

/// Runs one scheduled run and records its MCAP at [`RunContext::mcap_path`].
///
/// A run that ends in a collision or a timeout is a successful execution (its outcome says
/// so); an `Err` is for runs that could not be executed at all.
pub trait RunExecutor: Sync {
    /// A short name (`in-process`, `live`), written in `stats.json`.
    fn name(&self) -> &str;

    /// Whether runs may execute concurrently (`false` for a live executor with one robot).
    fn parallel(&self) -> bool {
        true
    }

    /// Executes one run.
    ///
    /// # Errors
    /// Whatever prevents the run from being executed or recorded.
    fn execute(&self, ctx: &RunContext<'_>) -> Result<RunOutput, RunnerError>;
}

/// One row of `results.csv`, with the run's series for the figures.
#[derive(Debug, Clone)]
pub struct RunRecord {
    /// The run in the schedule.
    pub scheduled: ScheduledRun,
    /// The scenario's own name (`exp6`).
    pub scenario_name: String,
    /// The run's seed.
    pub seed: u64,
    /// The MCAP, relative to the output folder (`runs/…`).
    pub file: String,
    /// The outcome and measures.
    pub result: EpisodeResult,
    /// The predictor's counters, in predictor conditions.
    pub predictor: Option<PredictorCounters>,
}

/// Options of [`run_plan`].
#[derive(Clone, Copy, Default)]
pub struct RunOptions<'a> {
    /// Worker threads (`None`: every core).
    pub jobs: Option<usize>,
    /// Called after each run with (runs done, runs in all).
    pub progress: Option<&'a (dyn Fn(usize, usize) + Sync)>,
}

impl std::fmt::Debug for RunOptions<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("RunOptions").field("jobs", &self.jobs).field("progress", &self.progress.is_some()).finish()
    }
}

/// Outcome counts of one condition.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct OutcomeCounts {
    /// The condition.
    pub condition: String,
    /// Runs that reached the goal.
    pub goal: usize,
    /// Runs that ended in a collision.
    pub collision: usize,
    /// Runs that timed out.
    pub timeout: usize,
}

/// A comparison of a subset of the conditions (round 1: Exp. 3 vs 4, the paper's Table 1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// Its name (`exp3_vs_exp4`).
    pub name: String,
    /// The conditions compared.
    pub conditions: Vec<String>,
    /// One entry per measure.
    pub measures: Vec<MeasureStats>,
}

/// `stats.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StatsFile {
    /// The plan's name.
    pub plan: String,
    /// The paper's round.
    pub round: u32,
    /// Volunteers.
    pub cohort_size: usize,
    /// The cohort's seed.
    pub seed: u64,
    /// Which executor ran the plan.
    pub executor: String,
    /// The conditions, in plan order.
    pub conditions: Vec<String>,
    /// Outcomes per condition (every run is analysed, whatever its outcome).
    pub outcomes: Vec<OutcomeCounts>,
    /// One entry per measure over every condition, within subjects (subjects = volunteers).
    pub measures: Vec<MeasureStats>,
    /// Comparisons of subsets of the conditions.
    pub comparisons: Vec<Comparison>,
    /// Anything worth knowing about the analysis.
    pub notes: Vec<String>,
}

impl StatsFile {
    /// The entry of `measure` over every condition.
    pub fn measure(&self, measure: &str) -> Option<&MeasureStats> {
        self.measures.iter().find(|m| m.measure == measure)
    }

    /// The comparison called `name`.
    pub fn comparison(&self, name: &str) -> Option<&Comparison> {
        self.comparisons.iter().find(|c| c.name == name)
    }
}

/// A plan's results: every run's record (sorted by volunteer, then order) and the statistics.
#[derive(Debug, Clone)]
pub struct PlanResults {
    /// The plan as run.
    pub plan: Plan,
    /// One record per run.
    pub records: Vec<RunRecord>,
    /// `stats.json`.
    pub stats: StatsFile,
    /// The output folder.
    pub out_dir: PathBuf,
    /// Wall time of the runs [s].
    pub wall_s: f64,
}

pub use pia_sim::run_seed;

/// The seed of a scheduled run: [`run_seed`] of the volunteer's seed, the repetition and
/// `"<scenario>:<condition>"` — independent of the run's position, so counterbalancing
/// changes the order, not the draws.
pub fn scheduled_seed(volunteer: &Volunteer, run: &ScheduledRun) -> u64 {
    run_seed(volunteer.seed, run.repetition, &format!("{}:{}", run.scenario, run.condition))
}

/// The predictor service in the loop: sees the run's messages as CDR, as `pia serve` would,
/// and hands the newest prediction to the next tick.
#[derive(Debug)]
pub struct ServiceHook {
    service: Service,
    robot: String,
    latest: Option<ForcePrediction>,
    counters: PredictorCounters,
}

impl ServiceHook {
    /// A hook around a service, for robot `robot`.
    pub fn new(service: Service, robot: &str) -> Self {
        Self { service, robot: robot.to_owned(), latest: None, counters: PredictorCounters::default() }
    }

    /// Loads the model artifact in `dir` and the window config saved beside it
    /// (`dataset_manifest.json`, its `config`; the default config if absent).
    ///
    /// # Errors
    /// [`RunnerError::Model`] for a missing or unusable model.
    pub fn load(dir: &Path, robot: &str) -> Result<Self, RunnerError> {
        let model_err = |reason: &str, source: Box<dyn std::error::Error + Send + Sync>| RunnerError::Model {
            path: dir.display().to_string(),
            reason: reason.to_owned(),
            source: Some(source),
        };
        let bundle = pia_inference::Bundle::load(dir, &burn::tensor::Device::flex())
            .map_err(|e| model_err("cannot be loaded (train one with `pia train`, or set `model` in the plan)", Box::new(e)))?;
        let service = Service::new(bundle.artifact, bundle.window, ServiceConfig::default())
            .map_err(|e| model_err("the service refuses it", Box::new(e)))?;
        Ok(Self::new(service, robot))
    }

    /// The counters so far.
    pub fn counters(&self) -> PredictorCounters {
        self.counters
    }

    fn predict_now(&mut self) {
        match self.service.predict(std::slice::from_ref(&self.robot)) {
            Ok(preds) => {
                if let Some((_, p)) = preds.into_iter().next() {
                    self.counters.predictions += 1;
                    self.latest = Some(p);
                }
            }
            Err(_) => self.counters.model_errors += 1,
        }
    }
}

impl PredictorHook for ServiceHook {
    fn predict(&mut self, _obs: &Observation<'_>) -> Option<ForcePrediction> {
        self.latest.take()
    }

    fn observe(&mut self, _log_time_ns: u64, msg: &RunMessage) {
        // The tick's last message: a frame still waiting (its scan was lost) is
        // assembled now with the scan held over, as `pia serve` does after its short wait.
        if let RunMessage::CmdVel(_) = msg {
            if !self.service.flush_pending(std::time::Duration::ZERO).is_empty() {
                self.predict_now();
            }
            return;
        }
        // In process the messages stay typed: no CDR between the lab and the service.
        // Not read (a topic no model reads, or an optional input this model lacks): not copied.
        let Some(_) = pia_inference::InputKind::of(msg).filter(|k| self.service.reads(*k)) else { return };
        match self.service.on_message(&self.robot, msg.clone()) {
            Ok(true) => self.predict_now(),
            Ok(false) => {}
            Err(_) => self.counters.refused_inputs += 1,
        }
        // The ticks' answers matter to a lock-step lab on the wire, not here.
        let _ = self.service.take_resolved();
    }
}

/// The in-process executor: [`pia_sim::run_episode`] with the predictor service in the loop.
#[derive(Debug, Clone, Default)]
pub struct InProcess {
    model: Option<PathBuf>,
}

impl InProcess {
    /// An executor for `plan`: checks the plan's model once when a condition needs it.
    ///
    /// # Errors
    /// [`RunnerError::Model`] when a predictor condition has no usable model.
    pub fn for_plan(plan: &Plan) -> Result<Self, RunnerError> {
        if !plan.needs_predictor()? {
            return Ok(Self { model: plan.model_path() });
        }
        let Some(model) = plan.model_path() else {
            return Err(RunnerError::Model {
                path: String::new(),
                reason: format!("plan {} has predictor conditions but no `model`", plan.name),
                source: None,
            });
        };
        ServiceHook::load(&model, "robot")?;
        Ok(Self { model: Some(model) })
    }

    /// An executor with an explicit model folder (overriding the plan's).
    pub fn with_model(model: Option<PathBuf>) -> Self {
        Self { model }
    }
}

impl RunExecutor for InProcess {
    fn name(&self) -> &str {
        "in-process"
    }

    fn execute(&self, ctx: &RunContext<'_>) -> Result<RunOutput, RunnerError> {
        let s = ctx.scheduled;
        let mut hook = if ctx.condition.predictor {
            let Some(model) = &self.model else {
                return Err(RunnerError::Model {
                    path: String::new(),
                    reason: format!("condition {} needs a predictor model", s.condition),
                    source: None,
                });
            };
            Some(ServiceHook::load(model, &s.volunteer)?)
        } else {
            None
        };
        let path = ctx.mcap_path;
        let rec_err = |source: pia_recordings::RecordError| RunnerError::Record { path: path.display().to_string(), source };
        let meta = RunMetadata {
            scenario: ctx.scenario.name.clone(),
            volunteer: s.volunteer.clone(),
            condition: s.condition.clone(),
            seed: ctx.seed,
            extra: BTreeMap::from([
                ("plan".to_string(), ctx.plan.name.clone()),
                ("order".to_string(), s.order.to_string()),
                ("repetition".to_string(), s.repetition.to_string()),
                ("sim_condition".to_string(), ctx.condition.label(ctx.scenario)),
                ("pia_version".to_string(), env!("CARGO_PKG_VERSION").to_string()),
            ]),
        };
        let mut rec = EpisodeRecorder::create(path, &meta, &Topics::default()).map_err(rec_err)?;
        let id = RunId { volunteer: s.volunteer.clone(), condition: s.condition.clone(), seed: ctx.seed };
        let result = pia_sim::run_episode(
            ctx.scenario,
            ctx.volunteer,
            ctx.condition,
            &id,
            &ctx.plan.episode,
            hook.as_mut().map(|h| h as &mut dyn PredictorHook),
            &mut |t, m| {
                rec.record(t, &m);
            },
        )?;
        rec.finish(&run_outcome(&result)).map_err(rec_err)?;
        Ok(RunOutput { result, predictor: hook.map(|h| h.counters()) })
    }
}

/// The `pia_outcome` record of an episode (every recorder of runs writes this one).
pub fn run_outcome(r: &EpisodeResult) -> RunOutcome {
    RunOutcome {
        outcome: r.outcome.as_str().to_owned(),
        duration_s: r.duration_s,
        mean_force_n: r.mean_force_n,
        button_presses: r.button_presses as usize,
    }
}

/// Runs `plan` in-process into `out_dir` (see [`run_plan_with`]).
///
/// # Errors
/// As [`run_plan_with`]; [`RunnerError::Model`] when a predictor condition lacks a model.
pub fn run_plan(plan: &Plan, out_dir: &Path, opts: &RunOptions<'_>) -> Result<PlanResults, RunnerError> {
    let exec = InProcess::for_plan(plan)?;
    run_plan_with(plan, out_dir, &exec, opts)
}

/// Runs every scheduled run of `plan` with `executor` and writes, in `out_dir`:
/// `plan.toml` (the plan as run), `runs/*.mcap` (every run), `results.csv` (one row per
/// run, failed runs included) and `stats.json`.
///
/// # Errors
/// A plan, model, simulation, recording or I/O error; the first failing run stops the plan.
pub fn run_plan_with(
    plan: &Plan,
    out_dir: &Path,
    executor: &dyn RunExecutor,
    opts: &RunOptions<'_>,
) -> Result<PlanResults, RunnerError> {
    let runs = schedule(plan)?;
    let volunteers = pia_sim::cohort(plan.cohort.size, plan.cohort.seed, &plan.cohort.trait_ranges)?;
    let mut resolved: BTreeMap<String, (Scenario, RunCondition)> = BTreeMap::new();
    for c in &plan.conditions {
        resolved.insert(c.name.clone(), plan.resolve(&c.name)?);
    }
    let runs_dir = out_dir.join("runs");
    std::fs::create_dir_all(&runs_dir).map_err(io_err(&runs_dir))?;
    let plan_path = out_dir.join("plan.toml");
    std::fs::write(&plan_path, plan.to_toml_string()?).map_err(io_err(&plan_path))?;

    let total = runs.len();
    let done = AtomicUsize::new(0);
    let one = |s: &ScheduledRun| -> Result<RunRecord, RunnerError> {
        let plan_err = |reason: String| RunnerError::Plan(PlanError::Invalid { name: plan.name.clone(), reason });
        let volunteer =
            volunteers.get(s.volunteer_index).ok_or_else(|| plan_err(format!("no volunteer {} in the cohort", s.volunteer)))?;
        let (scenario, condition) =
            resolved.get(&s.condition).ok_or_else(|| plan_err(format!("no condition {}", s.condition)))?;
        let seed = scheduled_seed(volunteer, s);
        let file = s.file_name();
        let mcap_path = runs_dir.join(&file);
        let ctx = RunContext { plan, scheduled: s, scenario, volunteer, condition, seed, mcap_path: &mcap_path };
        let out = executor.execute(&ctx)?;
        let n = done.fetch_add(1, Ordering::SeqCst) + 1;
        if let Some(p) = opts.progress {
            p(n, total);
        }
        Ok(RunRecord {
            scheduled: s.clone(),
            scenario_name: scenario.name.clone(),
            seed,
            file: format!("runs/{file}"),
            result: out.result,
            predictor: out.predictor,
        })
    };

    let start = std::time::Instant::now();
    let jobs = if executor.parallel() {
        opts.jobs.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get())).max(1)
    } else {
        1
    };
    let results: Vec<Result<RunRecord, RunnerError>> = if jobs == 1 {
        runs.iter().map(one).collect()
    } else {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(jobs).build().map_err(RunnerError::Threads)?;
        pool.install(|| runs.par_iter().map(one).collect())
    };
    let wall_s = start.elapsed().as_secs_f64();
    let mut records = results.into_iter().collect::<Result<Vec<_>, _>>()?;
    records.sort_by_key(|r| (r.scheduled.volunteer_index, r.scheduled.order));

    let csv_path = out_dir.join("results.csv");
    std::fs::write(&csv_path, results_csv(&records)).map_err(io_err(&csv_path))?;
    let stats = compute_stats(plan, &records, executor.name())?;
    let stats_path = out_dir.join("stats.json");
    let json = serde_json::to_string_pretty(&stats).map_err(RunnerError::Report)?;
    std::fs::write(&stats_path, json + "\n").map_err(io_err(&stats_path))?;
    Ok(PlanResults { plan: plan.clone(), records, stats, out_dir: out_dir.to_path_buf(), wall_s })
}

/// CSV text of a header and rows (RFC 4180: a cell is quoted only when it holds a comma,
/// a quote or a line break; `\n` ends each row).
pub fn csv_text<H: AsRef<str>>(header: &[H], rows: &[Vec<String>]) -> String {
    // Flexible (a row's width is the caller's: every row here is built from the header's
    // columns), into memory and from UTF-8 cells: none of the writer's errors (I/O,
    // unequal lengths, invalid UTF-8) can occur, so none is dropped here.
    let mut w = csv::WriterBuilder::new().flexible(true).terminator(csv::Terminator::Any(b'\n')).from_writer(Vec::new());
    let _ = w.write_record(header.iter().map(AsRef::as_ref));
    for r in rows {
        let _ = w.write_record(r);
    }
    String::from_utf8(w.into_inner().unwrap_or_default()).unwrap_or_default()
}

/// The header of `results.csv`: the contract columns, then the extras.
pub fn csv_header() -> Vec<String> {
    let mut h: Vec<String> = CONTRACT_COLUMNS.iter().map(|s| (*s).to_owned()).collect();
    h.extend(role_names().iter().map(|r| format!("role_{r}_pct")));
    h.extend(
        ["button_presses", "requests", "fallbacks", "scenario", "repetition", "seed", "contact", "predictions", "file"]
            .iter()
            .map(|s| (*s).to_owned()),
    );
    h
}

/// `results.csv`'s text: one header row, then one row per record, in the given order.
pub fn results_csv(records: &[RunRecord]) -> String {
    csv_text(&csv_header(), &results_rows(records))
}

/// `results.csv`'s rows, one per record, in the given order ([`csv_header`]'s columns).
pub fn results_rows(records: &[RunRecord]) -> Vec<Vec<String>> {
    let mut rows = Vec::with_capacity(records.len());
    for r in records {
        let e = &r.result;
        let s = &r.scheduled;
        let mut row = vec![
            s.volunteer.clone(),
            s.condition.clone(),
            s.order.to_string(),
            e.outcome.as_str().to_owned(),
            // Full precision (the shortest form that reads back to the same f64), so
            // that stats.json can be recomputed from the table exactly.
            e.duration_s.to_string(),
            e.path_length_m.to_string(),
            e.mean_force_n.to_string(),
            e.max_force_n.to_string(),
            e.mean_force_last25_n.to_string(),
        ];
        for role in role_names() {
            row.push((100.0 * e.role_fraction.get(role).copied().unwrap_or(0.0)).to_string());
        }
        row.push(e.button_presses.to_string());
        row.push(e.requests.made.to_string());
        row.push(e.fallbacks.to_string());
        row.push(r.scenario_name.clone());
        row.push(s.repetition.to_string());
        row.push(r.seed.to_string());
        row.push(e.contact.clone().unwrap_or_default());
        row.push(r.predictor.map_or(String::new(), |p| p.predictions.to_string()));
        row.push(r.file.clone());
        rows.push(row);
    }
    rows
}

/// Per condition (plan order): (values, subjects) of `measure`, one value per volunteer
/// (the mean of their repetitions).
fn per_subject(records: &[RunRecord], conditions: &[String], measure: &str) -> Vec<(String, Vec<f64>, Vec<String>)> {
    conditions
        .iter()
        .map(|c| {
            let mut by_v: BTreeMap<usize, (String, f64, usize)> = BTreeMap::new();
            for r in records.iter().filter(|r| &r.scheduled.condition == c) {
                if let Some(v) = measure_value(&r.result, measure) {
                    let e = by_v.entry(r.scheduled.volunteer_index).or_insert((r.scheduled.volunteer.clone(), 0.0, 0));
                    e.1 += v;
                    e.2 += 1;
                }
            }
            let (vals, subj): (Vec<f64>, Vec<String>) = by_v.into_values().map(|(id, sum, n)| (sum / n as f64, id)).unzip();
            (c.clone(), vals, subj)
        })
        .collect()
}

fn analyse(records: &[RunRecord], conditions: &[String]) -> Result<Vec<MeasureStats>, RunnerError> {
    MEASURES
        .iter()
        .map(|m| {
            let data = per_subject(records, conditions, m);
            let groups: Vec<(String, Vec<f64>)> = data.iter().map(|(c, v, _)| (c.clone(), v.clone())).collect();
            let subjects: Vec<Vec<String>> = data.into_iter().map(|(_, _, s)| s).collect();
            Ok(analyse_measure(m, &groups, Some(&subjects))?)
        })
        .collect()
}

/// The statistics of a plan's records (`stats.json`).
///
/// # Errors
/// [`RunnerError::Stats`] for malformed input (a non-finite measure).
pub fn compute_stats(plan: &Plan, records: &[RunRecord], executor: &str) -> Result<StatsFile, RunnerError> {
    let conditions = plan.condition_names();
    let outcomes = conditions
        .iter()
        .map(|c| {
            let of =
                |o: pia_sim::Outcome| records.iter().filter(|r| &r.scheduled.condition == c && r.result.outcome == o).count();
            OutcomeCounts {
                condition: c.clone(),
                goal: of(pia_sim::Outcome::Goal),
                collision: of(pia_sim::Outcome::Collision),
                timeout: of(pia_sim::Outcome::Timeout),
            }
        })
        .collect();
    let measures = analyse(records, &conditions)?;
    let mut comparisons = Vec::new();
    if plan.condition("exp3").is_some() && plan.condition("exp4").is_some() {
        let pair = vec!["exp3".to_owned(), "exp4".to_owned()];
        comparisons.push(Comparison { name: "exp3_vs_exp4".into(), measures: analyse(records, &pair)?, conditions: pair });
    }
    let mut notes = vec![
        "every run is analysed whatever its outcome; a timed-out run's duration is the timeout".to_owned(),
        "subjects = volunteers: the repeated-measures ANOVA and Wilcoxon tests pair a volunteer's conditions".to_owned(),
    ];
    if plan.runs_per_condition > 1 {
        notes.push(format!("each value is a volunteer's mean over {} runs of the condition", plan.runs_per_condition));
    }
    Ok(StatsFile {
        plan: plan.name.clone(),
        round: plan.round,
        cohort_size: plan.cohort.size,
        seed: plan.cohort.seed,
        executor: executor.to_owned(),
        conditions,
        outcomes,
        measures,
        comparisons,
        notes,
    })
}
