//! The predictor service's I/O-free core: typed messages in (each robot topic's
//! [`RunMessage`], [`Service::on_message`], and its clock, [`Service::on_clock`]; the
//! transport decodes them with the one decoder, as the controller's does), frames on the 10 Hz grid built
//! with the training windows' own transform ([`pia_window::frame_scalars`],
//! [`pia_window::rasterise`] straight to the occupied cells the encoder reads), the
//! [`StreamingPredictor`], and `pia_msgs/ForcePrediction` out. Time comes from the
//! clock it is given ([`Service::with_clock`]; the system's monotonic clock by default).
//!
//! A robot's frame for a control tick is assembled when the controller's
//! environment force for that tick arrives (`<robot>/pia/env_force`, stamped
//! with the tick): the newest scan, odometry and wrist reading within the
//! dataset's skew of the stamp, the latched goal. A sensor message or a tick's
//! environment force lost for at most the dataset's repair limit is held over, as
//! the windows are repaired; a longer gap restarts the robot's window (counted). Nothing is dropped silently:
//! every refusal is counted in [`ServiceCounters`] and returned as an [`InputError`].

use std::collections::{BTreeMap, VecDeque};
use std::time::Instant;

use nalgebra::Vector3;
use pia_forcemodel::{Pose2, Vec2};
use pia_model::{Artifact, HORIZON, Prediction};
use pia_msgs::{CdrError, Clock, ClockGuard, ForcePrediction, Header, LaserScan, RosMessage, RunMessage, Time};
use pia_window::{InputGroup, OdomSample, WindowConfig, frame_scalars, partner_inputs, plan_inputs, rasterise};
use serde::{Deserialize, Serialize};

pub use crate::clock::ServiceClock;
pub use crate::counters::{ServiceCounters, TickResolution};
use crate::input::{Input, InputError, InputKind, ServiceError};
use crate::streaming::{InferenceError, StreamingPredictor};
mod frames;

/// The largest payload the service takes on a robot's input key [bytes]: a scan of the
/// most beams the force model takes is 33 kB; anything past this is refused unread.
pub const MAX_INPUT_BYTES: usize = 1 << 20;

/// The service's settings (saved with its logs; every field has a default).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ServiceConfig {
    /// A robot with no input for this long is forgotten [s].
    pub quiet_timeout_s: f64,
    /// A lock-step robot is forgotten only after this long without input [s]: its lab
    /// may hold a tick for its step timeout while a peer hangs (10 s by default), and
    /// forgetting it then would lose its lock-step pacing for the rest of the run.
    pub lockstep_quiet_timeout_s: f64,
    /// The most robots served at once. When all slots are taken, a new name takes the
    /// slot of the least established robot without a full sensor set (counted as
    /// `evicted`); robots with a full sensor set are never pushed out, and a new name is
    /// refused (counted) only when every slot holds one.
    pub max_robots: usize,
    /// A message stamped further ahead than this of the robot's clock as the service
    /// follows it (its `/clock`, else this machine's wall clock) is refused [s].
    pub future_tolerance_s: f64,
    /// The largest step a robot's `/clock` may take at once [s] (three readings in a row
    /// from a new time are taken: a lab that restarted).
    pub max_clock_step_s: f64,
    /// The learning rate of each robot's online calibration of its covariances
    /// (`pia_model::AdaptiveScale`; 0: the model's own calibration, never adapted).
    pub covariance_adaptation_rate: f64,
}

impl Default for ServiceConfig {
    fn default() -> Self {
        Self {
            quiet_timeout_s: 5.0,
            lockstep_quiet_timeout_s: 60.0,
            max_robots: 1024,
            future_tolerance_s: 0.5,
            max_clock_step_s: 2.0,
            covariance_adaptation_rate: pia_model::ADAPTATION_RATE,
        }
    }
}

/// The most tick resolutions kept for [`Service::take_resolved`] (the oldest go first, counted).
const MAX_RESOLVED: usize = 4096;

#[derive(Debug, Default)]
struct RobotState {
    scans: VecDeque<(u64, LaserScan)>,
    odom: VecDeque<OdomSample>,
    wrench: VecDeque<(u64, Vector3<f64>)>,
    goal: Option<(u64, Vec2)>,
    env_newest: Option<u64>,
    /// A tick whose environment force came before one of its sensor messages: `(stamp, env, since)`.
    pending: Option<(u64, Vec2, Instant)>,
    /// The newest simulated clock [ns].
    clock: Option<u64>,
    /// The robot's lab runs lock-step: its clock closes each tick's sensor messages.
    lockstep: bool,
    /// The run its lab announced.
    run: Option<String>,
    last_frame: Option<u64>,
    /// The environment force of the newest frame (held over a skipped tick).
    last_env: Option<Vec2>,
    last_seen: Option<Instant>,
    newest: Option<AssembledFrame>,
    /// The partner's positions (odometry frame) by stamp, for a model with the partner's inputs.
    human: VecDeque<(u64, Vec2)>,
    /// The controller's plans by tick (waypoint, route), for a model with the plan's inputs.
    plans: VecDeque<(u64, Vec2, Vec<Vec2>)>,
    /// The newest tick whose diagnostics came, with a plan or without.
    diag_newest: Option<u64>,
    /// The input kinds seen (bit per [`InputKind`]).
    kinds: u8,
    /// The robot's `/clock` as followed (plausible steps only).
    clock_guard: Option<ClockGuard>,
}

/// The kinds a robot with a full sensor set sends (its clock is optional).
const FULL_SET: u8 = (1 << InputKind::Scan as u8)
    | (1 << InputKind::WristFt as u8)
    | (1 << InputKind::Odom as u8)
    | (1 << InputKind::EnvForce as u8)
    | (1 << InputKind::Goal as u8);

impl RobotState {
    fn full_set(&self) -> bool {
        self.kinds & FULL_SET == FULL_SET
    }

    /// The messages of the tick at `t`: the newest odometry, wrist reading and scan (and
    /// partner position, for `groups` with the partner) at or before `t + skew`, and not
    /// older than `t − limit`; the plan likewise within `plan_limit`. Else what is missing.
    fn picks(&self, groups: &[InputGroup], t: u64, skew: u64, limit: u64, plan_limit: u64) -> Result<Picks, Missing> {
        fn pick<T>(q: &VecDeque<T>, time: impl Fn(&T) -> u64, t: u64, skew: u64, limit: u64) -> Option<usize> {
            let i = q.iter().rposition(|m| time(m) <= t + skew)?;
            (time(&q[i]) + limit >= t).then_some(i)
        }
        let sensor = |found: Option<usize>, what| found.ok_or(Missing::Sensor(what));
        let odom = sensor(pick(&self.odom, |o| o.t, t, skew, limit), "odometry")?;
        let wrench = sensor(pick(&self.wrench, |w| w.0, t, skew, limit), "wrist force")?;
        let scan = sensor(pick(&self.scans, |s| s.0, t, skew, limit), "scan")?;
        let human = match groups.contains(&InputGroup::Partner) {
            true => Some(sensor(pick(&self.human, |h| h.0, t, skew, limit), "partner position")?),
            false => None,
        };
        let plan = match groups.contains(&InputGroup::Plan) {
            true => Some(pick(&self.plans, |p| p.0, t, skew, plan_limit).ok_or(Missing::Plan)?),
            false => None,
        };
        Ok(Picks { odom, wrench, scan, human, plan })
    }

    /// True once the plan of the tick at `t` can no longer come: its diagnostics (or a
    /// later tick's) are in.
    fn plan_final(&self, t: u64, skew: u64) -> bool {
        self.diag_newest.is_some_and(|d| d + skew >= t)
    }
}

/// The indices of one tick's messages in a robot's queues.
#[derive(Debug, Clone, Copy)]
struct Picks {
    odom: usize,
    wrench: usize,
    scan: usize,
    /// The partner's position, for a model with the partner's inputs.
    human: Option<usize>,
    /// The plan, for a model with the plan's inputs.
    plan: Option<usize>,
}

/// What a tick lacks.
#[derive(Debug, Clone, Copy)]
enum Missing {
    /// A message from the robot.
    Sensor(&'static str),
    /// The controller's plan (its diagnostics).
    Plan,
}

/// The newest frame assembled for a robot, as the model saw it (for checks and diagnostics).
#[derive(Debug, Clone, PartialEq)]
pub struct AssembledFrame {
    /// The tick's stamp [ns].
    pub stamp_ns: u64,
    /// The raw scalars ([`pia_window::SCALAR_FEATURES`] order).
    pub scalars: [f32; pia_model::SCALARS],
    /// The bit-packed occupancy grid (cell `ix · cells + iy`, as the windows store it).
    pub packed: Vec<u8>,
    /// The optional inputs, raw (the window config's `inputs`, in
    /// [`pia_window::input_names`] order; empty for a model without them).
    pub inputs: Vec<f32>,
}

impl AssembledFrame {
    /// Occupied cells, ascending ([`pia_window::occupied_cells`]).
    pub fn occupied_cells(&self) -> Vec<usize> {
        let mut out = Vec::new();
        pia_window::occupied_cells(&self.packed, self.packed.len() * 8, &mut out);
        out
    }
}

/// The messages of each kind kept per robot.
const KEEP: usize = 8;

/// The most points of a plan's route the service takes (pia's planner gives a few
/// dozen; a route of more is refused, counted as `implausible`): with the eight plans a
/// robot, at most 128 kB of routes each.
pub const MAX_PLAN_POINTS: usize = 1024;

/// Which missing messages of a tick can no longer come.
#[derive(Debug, Clone, Copy)]
struct Finality {
    /// The scan, odometry and wrist force (from the robot).
    sensors: bool,
    /// The goal (from the controller, after the environment force).
    goal: bool,
}

fn push_bounded<T>(q: &mut VecDeque<T>, v: T) {
    if q.len() == KEEP {
        q.pop_front();
    }
    q.push_back(v);
}

/// The predictor service's core: one per process, any number of robots.
#[derive(Debug)]
pub struct Service {
    cfg: ServiceConfig,
    window: WindowConfig,
    model_id: String,
    stream: StreamingPredictor,
    robots: BTreeMap<String, RobotState>,
    counters: ServiceCounters,
    bits: Vec<u8>,
    encode_ms: BTreeMap<String, f64>,
    resolved: VecDeque<TickResolution>,
    clock: ServiceClock,
}

fn stamp_ns(t: &Time) -> i64 {
    t.to_nanos()
}

fn finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

impl Service {
    /// A service for an untrained CNN-LSTM of the default size on the CPU, called
    /// `model_id` (its predictions carry it): benchmarks and dry runs — the work per
    /// tick does not depend on the weights.
    ///
    /// # Errors
    /// As [`Service::new`].
    pub fn untrained(model_id: &str) -> Result<Self, ServiceError> {
        let device = burn::tensor::Device::flex();
        let artifact = Artifact::untrained(pia_model::CnnLstmConfig::new(), model_id, pia_window::LAYOUT_VERSION, &device);
        Self::new(artifact, WindowConfig::default(), ServiceConfig::default())
    }

    /// A service for `artifact`, assembling frames as `window` (the training
    /// dataset's config, saved beside the model as `dataset_manifest.json`) says.
    ///
    /// # Errors
    /// [`ServiceError::GridMismatch`] when the model was trained on other grids;
    /// [`ServiceError::Settings`] for a `covariance_adaptation_rate` that is not a
    /// number ≥ 0.
    pub fn new(artifact: Artifact, window: WindowConfig, cfg: ServiceConfig) -> Result<Self, ServiceError> {
        window.validate().map_err(ServiceError::Config)?;
        let rate = cfg.covariance_adaptation_rate;
        if !(rate.is_finite() && rate >= 0.0) {
            return Err(ServiceError::Settings(format!("covariance_adaptation_rate must be a number ≥ 0, not {rate}")));
        }
        if artifact.meta.map_cells != window.map_cells {
            return Err(ServiceError::GridMismatch { model: artifact.meta.map_cells, config: window.map_cells });
        }
        // The model's window is the contract's; a config of other lengths or another
        // period would assemble windows it was never trained on.
        if window.past != pia_window::PAST || window.future != pia_window::HORIZON || window.dt_s != pia_window::DT_S {
            return Err(ServiceError::WindowMismatch(format!(
                "the window config has past {}, future {}, dt {} s; the model reads {} past frames and predicts {} at {} s",
                window.past,
                window.future,
                window.dt_s,
                pia_window::PAST,
                pia_window::HORIZON,
                pia_window::DT_S
            )));
        }
        // The optional inputs (the partner's position, the plan) are the model's: its
        // windows' config must make the same, and it must carry their statistics (the
        // network's width is checked against them by `StreamingPredictor::with_inputs`).
        if artifact.meta.inputs != window.inputs {
            return Err(ServiceError::WindowMismatch(format!(
                "the model reads the optional inputs {:?}, its window config makes {:?}",
                artifact.meta.inputs, window.inputs
            )));
        }
        let input_norm = match (&artifact.meta.input_normalisation, window.inputs.is_empty()) {
            (_, true) => None,
            (Some(n), false) if n.is_valid_for(window.input_width()) => Some(n.clone()),
            (_, false) => {
                return Err(ServiceError::WindowMismatch(format!(
                    "the model reads the optional inputs {:?} without valid statistics for their {} values",
                    window.inputs,
                    window.input_width()
                )));
            }
        };
        let cells = window.map_cells;
        let model_id = artifact.meta.model_id.clone();
        Ok(Self {
            cfg,
            bits: vec![0; window.map_bytes()],
            window,
            model_id,
            stream: StreamingPredictor::new(artifact.predictor, cells).with_inputs(input_norm)?.with_adaptation_rate(rate),
            robots: BTreeMap::new(),
            counters: ServiceCounters::default(),
            encode_ms: BTreeMap::new(),
            resolved: VecDeque::new(),
            clock: ServiceClock::system(),
        })
    }

    /// The service reading `clock` instead of the system's monotonic clock.
    pub fn with_clock(mut self, clock: ServiceClock) -> Self {
        self.clock = clock;
        self
    }

    /// What happened so far.
    pub fn counters(&self) -> ServiceCounters {
        self.counters
    }

    /// How long a robot's window takes to fill: its past frames' span.
    pub fn window_span(&self) -> std::time::Duration {
        std::time::Duration::from_nanos(self.window.dt_ns() * self.window.past as u64)
    }

    /// The input kinds this service reads: the frame's scalars, its grid and the clock,
    /// and those of the model's optional inputs ([`InputKind::of_group`]). A transport
    /// subscribes to these; the others are not read ([`Service::on_message`]).
    pub fn input_kinds(&self) -> Vec<InputKind> {
        let mut kinds = InputKind::BASE.to_vec();
        kinds.extend(self.window.inputs.iter().map(|g| InputKind::of_group(*g)));
        kinds
    }

    /// True if this service reads `kind` ([`Service::input_kinds`]).
    pub fn reads(&self, kind: InputKind) -> bool {
        InputKind::BASE.contains(&kind) || self.window.inputs.iter().any(|g| InputKind::of_group(*g) == kind)
    }

    /// The model's id (in every prediction).
    pub fn model_id(&self) -> &str {
        &self.model_id
    }

    /// The robots the service knows.
    pub fn robots(&self) -> Vec<String> {
        self.robots.keys().cloned().collect()
    }

    /// The newest frame assembled for `robot`.
    pub fn newest_frame(&self, robot: &str) -> Option<&AssembledFrame> {
        self.robots.get(robot).and_then(|s| s.newest.as_ref())
    }

    /// True if `robot` has a full 2 s window.
    pub fn ready(&self, robot: &str) -> bool {
        self.stream.ready(robot)
    }

    /// `robot`'s lab announces run `run` (`pia sim --live`'s hello). A run id other
    /// than the robot's current one is a new run under a known name: its state (window,
    /// queues, newest stamps) starts afresh, counted in `runs_restarted`, so a lab that
    /// restarts is served from its first tick instead of refused as out of order.
    /// `lockstep`: the lab's clock closes each tick's sensor messages, so a tick is
    /// assembled as soon as its environment force and the clock of its time are in,
    /// never after a wall-time wait ([`Service::flush_pending`] skips it).
    ///
    /// # Errors
    /// [`InputError::TooManyRobots`] for a robot beyond `max_robots`.
    pub fn begin_run(&mut self, robot: &str, run: &str, lockstep: bool) -> Result<(), InputError> {
        self.admit(robot)?;
        let state = self.robots.entry(robot.to_string()).or_default();
        if state.run.as_deref() != Some(run) {
            if state.run.is_some() || state.env_newest.is_some() {
                *state = RobotState::default();
                self.stream.reset(robot);
                self.encode_ms.remove(robot);
                self.counters.runs_restarted += 1;
            }
            state.run = Some(run.to_string());
        }
        state.lockstep = lockstep;
        state.last_seen = Some(self.clock.now());
        Ok(())
    }

    /// True if `robot` is lock-step.
    pub fn is_lockstep(&self, robot: &str) -> bool {
        self.robots.get(robot).is_some_and(|s| s.lockstep)
    }

    /// The ticks resolved since the last call, oldest first: every environment force
    /// whose stamp could be read ends here once, with a frame or with the reason
    /// it has none (the newest [`MAX_RESOLVED`] are kept).
    pub fn take_resolved(&mut self) -> Vec<TickResolution> {
        self.resolved.drain(..).collect()
    }

    fn resolve(&mut self, robot: &str, stamp_ns: u64, reason: Option<String>) {
        if self.resolved.len() == MAX_RESOLVED {
            self.resolved.pop_front();
            self.counters.resolutions_dropped += 1;
        }
        self.resolved.push_back(TickResolution { robot: robot.to_string(), stamp_ns, frame: reason.is_none(), reason });
    }

    /// Predicts every robot of `due` with a full window, in one batched pass.
    /// Each prediction's stamp is its newest frame's; its inference time is
    /// the robot's frame encoding plus the batch's LSTM pass.
    ///
    /// # Errors
    /// [`ServiceError::Model`] if the model fails.
    pub fn predict(&mut self, due: &[String]) -> Result<Vec<(String, ForcePrediction)>, ServiceError> {
        let refs: Vec<&str> = due.iter().map(String::as_str).collect();
        let start = self.clock.now();
        let preds = self.stream.predict(&refs)?;
        let lstm_ms = self.clock.now().saturating_duration_since(start).as_secs_f64() * 1e3;
        self.counters.predictions += preds.len() as u64;
        Ok(preds
            .into_iter()
            .map(|(robot, stamp, p)| {
                let ms = lstm_ms + self.encode_ms.get(&robot).copied().unwrap_or(0.0);
                let msg = to_message(&p, stamp, &self.model_id, ms as f32);
                (robot, msg)
            })
            .collect())
    }

    /// Predicts one window given whole (the queryable's on-demand path), without
    /// touching any robot's stream: `frames` oldest first, each `(occupied cells, raw scalars)`.
    ///
    /// # Errors
    /// [`ServiceError::Model`] for a window of the wrong length or bad values.
    pub fn predict_window(&mut self, frames: &[WindowFrame]) -> Result<ForcePrediction, ServiceError> {
        let past = self.window.past;
        if frames.len() != past {
            return Err(ServiceError::Model(InferenceError::Window(format!(
                "a window has {past} frames, the query gave {}",
                frames.len()
            ))));
        }
        const QUERY: &str = "\u{0}query";
        self.stream.reset(QUERY);
        let start = self.clock.now();
        let mut result = Ok(());
        for (k, f) in frames.iter().enumerate() {
            let stamp = (k as u64 + 1) * self.window.dt_ns();
            if let Err(e) = self.stream.push_occupied_with(QUERY, stamp, &f.occupied, f.scalars, &f.inputs) {
                result = Err(e);
                break;
            }
        }
        let out = result.and_then(|()| self.stream.predict(&[QUERY]));
        self.stream.reset(QUERY);
        let preds = out?;
        let (_, _, p) = preds.into_iter().next().ok_or_else(|| InferenceError::Window("no prediction for the window".into()))?;
        let ms = self.clock.now().saturating_duration_since(start).as_secs_f64() * 1e3;
        Ok(to_message(&p, 0, &self.model_id, ms as f32))
    }

    /// Answers a query's payload: a JSON window, `{"frames": [{"occupied": [...],
    /// "scalars": [...]}, ...]}` oldest first, each frame with its `"inputs": [...]` for a
    /// model with optional inputs (see [`predict_window`](Self::predict_window)).
    ///
    /// # Errors
    /// [`ServiceError::BadQuery`] for a payload that is not such a window; as
    /// [`predict_window`](Self::predict_window) for one the model refuses.
    pub fn answer_query(&mut self, payload: &[u8]) -> Result<ForcePrediction, ServiceError> {
        #[derive(Deserialize)]
        struct Window {
            frames: Vec<WindowFrame>,
        }
        let window: Window = serde_json::from_slice(payload).map_err(|e| ServiceError::BadQuery(e.to_string()))?;
        self.predict_window(&window.frames)
    }

    /// Forgets robots with no input for the configured timeout; returns them.
    pub fn forget_quiet(&mut self) -> Vec<String> {
        let (timeout, lockstep_timeout) =
            (self.cfg.quiet_timeout_s, self.cfg.lockstep_quiet_timeout_s.max(self.cfg.quiet_timeout_s));
        let now = self.clock.now();
        let quiet: Vec<String> = self
            .robots
            .iter()
            .filter(|(_, s)| {
                let limit = if s.lockstep { lockstep_timeout } else { timeout };
                s.last_seen.is_none_or(|t| now.saturating_duration_since(t).as_secs_f64() > limit)
            })
            .map(|(r, _)| r.clone())
            .collect();
        for r in &quiet {
            self.robots.remove(r);
            self.stream.reset(r);
            self.encode_ms.remove(r);
        }
        self.counters.forgotten += quiet.len() as u64;
        quiet
    }
}

/// One frame of an on-demand window: occupied cell indices (`ix · cells + iy`) and the raw scalars.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WindowFrame {
    /// Occupied cells.
    pub occupied: Vec<usize>,
    /// Raw scalars in the window contract's [`Feature`](pia_window::Feature) order.
    pub scalars: [f32; pia_model::SCALARS],
    /// The model's optional inputs, raw, in [`pia_window::input_names`] order (absent:
    /// none, for a model without them).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub inputs: Vec<f32>,
}

/// A prediction as its wire message.
pub fn to_message(p: &Prediction, stamp_ns: u64, model_id: &str, inference_ms: f32) -> ForcePrediction {
    let stamp = Time::from_nanos(stamp_ns).unwrap_or_default();
    let (vl, va) = match &p.velocity {
        Some(v) => (v.iter().map(|s| s[0]).collect(), v.iter().map(|s| s[1]).collect()),
        None => (Vec::new(), Vec::new()),
    };
    ForcePrediction {
        header: Header::new(stamp, "base_footprint"),
        dt_s: pia_window::DT_S as f32,
        horizon: HORIZON as u32,
        force_x: p.force.iter().map(|f| f[0]).collect(),
        force_y: p.force.iter().map(|f| f[1]).collect(),
        velocity_linear: vl,
        velocity_angular: va,
        model_id: model_id.to_string(),
        inference_time_ms: inference_ms,
        covariance_xx: component(p, 0),
        covariance_xy: component(p, 1),
        covariance_yy: component(p, 2),
    }
}

/// One component of the prediction's covariance per step (empty without one).
fn component(p: &Prediction, i: usize) -> Vec<f32> {
    p.covariance.iter().flat_map(|c| c.iter().map(move |s| s[i])).collect()
}
