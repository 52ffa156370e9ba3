//! The predictor service's I/O-free core: typed messages in ([`ServiceInput`]; the
//! transport decodes them, as the controller's does), frames on the 10 Hz grid built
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
use pia_msgs::{CdrError, ClockGuard, ForcePrediction, Header, LaserScan, Time};
use pia_window::{OdomSample, WindowConfig, frame_scalars, rasterise};
use serde::{Deserialize, Serialize};

pub use crate::clock::ServiceClock;
pub use crate::counters::{ServiceCounters, TickResolution};
use crate::input::{InputError, InputKind, ServiceError, ServiceInput};
use crate::streaming::{InferenceError, StreamingPredictor};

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

    /// The odometry, wrist reading and scan for the tick at `t`: the newest of each at
    /// or before `t + skew`, and not older than `t − limit`; else the topic missing.
    fn picks(&self, t: u64, skew: u64, limit: u64) -> Result<(usize, usize, usize), &'static str> {
        fn pick<T>(q: &VecDeque<T>, time: impl Fn(&T) -> u64, t: u64, skew: u64, limit: u64) -> Option<usize> {
            let i = q.iter().rposition(|m| time(m) <= t + skew)?;
            (time(&q[i]) + limit >= t).then_some(i)
        }
        let io = pick(&self.odom, |o| o.t, t, skew, limit).ok_or("odometry")?;
        let iw = pick(&self.wrench, |w| w.0, t, skew, limit).ok_or("wrist force")?;
        let is = pick(&self.scans, |s| s.0, t, skew, limit).ok_or("scan")?;
        Ok((io, iw, is))
    }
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
}

impl AssembledFrame {
    /// Occupied cells, ascending (straight from the packed bits: a byte at a time,
    /// most of a grid's bytes are empty).
    pub fn occupied_cells(&self) -> Vec<usize> {
        let mut out = Vec::new();
        for (i, &byte) in self.packed.iter().enumerate() {
            let mut b = byte;
            while b != 0 {
                out.push(i * 8 + b.trailing_zeros() as usize);
                b &= b - 1;
            }
        }
        out
    }
}

const KEEP: usize = 8;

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
        let cells = window.map_cells;
        let model_id = artifact.meta.model_id.clone();
        Ok(Self {
            cfg,
            bits: vec![0; window.map_bytes()],
            window,
            model_id,
            stream: StreamingPredictor::new(artifact.predictor, cells).with_adaptation_rate(rate),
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

    /// Takes one input of `robot`. Returns `true` when it completed the robot's
    /// frame for a tick (the robot is due for a prediction).
    ///
    /// # Errors
    /// [`InputError`] for a refused input (counted; the robot's state is kept).
    pub fn on_input(&mut self, robot: &str, input: ServiceInput) -> Result<bool, InputError> {
        self.counters.received += 1;
        self.admit(robot)?;
        self.check_stamp(robot, &input)?;
        let kind = input.kind();
        let r = self.store(robot, input);
        if r.is_ok()
            && let Some(st) = self.robots.get_mut(robot)
        {
            st.kinds |= 1 << kind as u8;
        }
        match &r {
            Err(InputError::NonFinite { .. }) => self.counters.non_finite += 1,
            Err(InputError::OutOfOrder { .. }) => self.counters.out_of_order += 1,
            _ => {}
        }
        r
    }

    /// Makes room for `robot` if it is new and every slot is taken.
    fn admit(&mut self, robot: &str) -> Result<(), InputError> {
        if self.robots.contains_key(robot) || self.robots.len() < self.cfg.max_robots {
            return Ok(());
        }
        let victim = self
            .robots
            .iter()
            .filter(|(_, s)| !s.full_set())
            .min_by_key(|(_, s)| (s.kinds.count_ones(), s.last_seen))
            .map(|(r, _)| r.clone());
        match victim {
            Some(v) => {
                self.robots.remove(&v);
                self.stream.reset(&v);
                self.encode_ms.remove(&v);
                self.counters.evicted += 1;
                Ok(())
            }
            None => {
                self.counters.refused_robots += 1;
                Err(InputError::TooManyRobots { robot: robot.into(), max: self.cfg.max_robots })
            }
        }
    }

    /// Checks an input's stamp against the robot's clock as this service follows it: a
    /// valid time, not ahead by more than the tolerance. A `/clock` reading moves that
    /// clock only by plausible steps.
    fn check_stamp(&mut self, robot: &str, input: &ServiceInput) -> Result<(), InputError> {
        let kind = input.kind().as_str();
        let stamp = match input {
            ServiceInput::Scan(m) => m.header.stamp,
            ServiceInput::WristFt(m) | ServiceInput::EnvForce(m) => m.header.stamp,
            ServiceInput::Odom(m) => m.header.stamp,
            ServiceInput::Goal(m) => m.header.stamp,
            ServiceInput::Clock(c) => c.clock,
        };
        if let Err(source) = stamp.validate() {
            self.counters.bad_stamps += 1;
            return Err(InputError::BadStamp { robot: robot.into(), kind, source });
        }
        let step = self.cfg.max_clock_step_s;
        // Admitted already; a robot's name is copied only when it is new (every input comes here).
        if !self.robots.contains_key(robot) {
            self.robots.insert(robot.to_string(), RobotState::default());
        }
        let Some(state) = self.robots.get_mut(robot) else { return Ok(()) };
        if let ServiceInput::Clock(c) = input {
            let guard = state.clock_guard.get_or_insert_with(|| ClockGuard::new(step, 3));
            return match guard.accept(c.clock.to_secs_f64()) {
                Ok(_) => Ok(()),
                Err(source) => {
                    self.counters.clock_refused += 1;
                    Err(InputError::Clock { robot: robot.into(), source })
                }
            };
        }
        if matches!(input, ServiceInput::Goal(_)) {
            return Ok(()); // latched: its stamp orders nothing
        }
        let reference = match state.clock_guard.as_ref().and_then(ClockGuard::now) {
            Some(t) => Some((t * 1e9) as i64),
            None => self.clock.wall_ns(),
        };
        let tolerance = (self.cfg.future_tolerance_s * 1e9) as i64;
        if let Some(r) = reference
            && stamp.to_nanos() - r > tolerance
        {
            self.counters.future_stamps += 1;
            return Err(InputError::FromTheFuture {
                robot: robot.into(),
                kind,
                ahead_s: (stamp.to_nanos() - r) as f64 * 1e-9,
                clock: if state.clock_guard.is_some() { "its /clock" } else { "this machine's clock" },
            });
        }
        Ok(())
    }

    /// Counts a tick framed but not predicted: the transport's adapter found it late
    /// ([`ServiceCounters::shed`]).
    pub fn count_shed(&mut self) {
        self.counters.shed += 1;
    }

    /// Counts a payload of a robot this service neither serves nor keeps
    /// ([`ServiceCounters::not_kept`]).
    pub fn count_not_kept(&mut self) {
        self.counters.received += 1;
        self.counters.not_kept += 1;
    }

    /// Counts `n` ticks predicted at a hand-over ([`ServiceCounters::handed_over`]).
    pub fn count_handed_over(&mut self, n: usize) {
        self.counters.handed_over += n as u64;
    }

    /// Counts `n` payloads its transport dropped unread (a full queue: a flood).
    pub fn count_queue_drops(&mut self, n: u64) {
        self.counters.received += n;
        self.counters.queue_dropped += n;
    }

    /// Counts a payload of `robot`'s `kind` key over [`MAX_INPUT_BYTES`], refused unread.
    pub fn refuse_oversize(&mut self, robot: &str, kind: InputKind, bytes: usize) -> InputError {
        self.counters.received += 1;
        self.counters.too_large += 1;
        InputError::TooLarge { robot: robot.into(), kind: kind.as_str(), bytes, max: MAX_INPUT_BYTES }
    }

    /// Counts a payload of `robot`'s `kind` key that its transport could not decode
    /// and returns the refusal (the robot's state is kept).
    pub fn refuse_payload(&mut self, robot: &str, kind: InputKind, source: CdrError) -> InputError {
        self.counters.received += 1;
        self.counters.bad_cdr += 1;
        InputError::BadCdr { robot: robot.into(), kind: kind.as_str(), source }
    }

    /// Decodes a CDR payload of `robot`'s `kind` key ([`ServiceInput::decode`]) and
    /// takes it ([`Service::on_input`]) or refuses it ([`Service::refuse_payload`]):
    /// what a transport adapter does with each sample.
    ///
    /// # Errors
    /// As [`Service::on_input`]; [`InputError::BadCdr`] for a payload that does not decode.
    pub fn on_payload(&mut self, robot: &str, kind: InputKind, payload: &[u8]) -> Result<bool, InputError> {
        if payload.len() > MAX_INPUT_BYTES {
            return Err(self.refuse_oversize(robot, kind, payload.len()));
        }
        match ServiceInput::decode(kind, payload) {
            Ok(input) => self.on_input(robot, input),
            Err(e) => Err(self.refuse_payload(robot, kind, e)),
        }
    }

    fn store(&mut self, robot: &str, input: ServiceInput) -> Result<bool, InputError> {
        let name = input.kind().as_str();
        let nonfinite = |field: &str| InputError::NonFinite { robot: robot.into(), kind: name, field: field.into() };
        let order = |stamp: i64, newest: u64| InputError::OutOfOrder {
            robot: robot.into(),
            kind: name,
            stamp_ns: stamp,
            newest_ns: i64::try_from(newest).unwrap_or(i64::MAX),
        };
        let check_order = |stamp: i64, newest: Option<u64>| -> Result<u64, InputError> {
            match (u64::try_from(stamp), newest) {
                (Err(_), n) => Err(order(stamp, n.unwrap_or(0))),
                (Ok(s), Some(n)) if s <= n => Err(order(stamp, n)),
                (Ok(s), _) => Ok(s),
            }
        };
        let state = self.robots.entry(robot.to_string()).or_default();
        state.last_seen = Some(self.clock.now());
        match input {
            ServiceInput::Scan(s) => {
                if !(s.angle_min.is_finite() && s.angle_increment.is_finite()) {
                    return Err(nonfinite("angle"));
                }
                let t = check_order(stamp_ns(&s.header.stamp), state.scans.back().map(|x| x.0))?;
                push_bounded(&mut state.scans, (t, s));
                self.try_pending(robot, false)
            }
            ServiceInput::WristFt(w) => {
                let f = &w.wrench.force;
                if !finite(&[f.x, f.y, f.z]) {
                    return Err(nonfinite("force"));
                }
                let t = check_order(stamp_ns(&w.header.stamp), state.wrench.back().map(|x| x.0))?;
                push_bounded(&mut state.wrench, (t, Vector3::new(f.x, f.y, f.z)));
                self.try_pending(robot, false)
            }
            ServiceInput::Odom(o) => {
                let p = &o.pose.pose;
                let pose = Pose2::new(p.position.x, p.position.y, p.orientation.yaw());
                let (linear, angular) = (o.twist.twist.linear.x, o.twist.twist.angular.z);
                if !finite(&[pose.x, pose.y, pose.yaw, linear, angular]) {
                    return Err(nonfinite("pose or twist"));
                }
                let t = check_order(stamp_ns(&o.header.stamp), state.odom.back().map(|x| x.t))?;
                push_bounded(&mut state.odom, OdomSample { t, pose, linear, angular });
                self.try_pending(robot, false)
            }
            ServiceInput::Goal(g) => {
                let v = Vec2::new(g.pose.position.x, g.pose.position.y);
                if !finite(&[v.x, v.y]) {
                    return Err(nonfinite("position"));
                }
                // The goal is latched: a re-sent goal with an older stamp still replaces it.
                let t = u64::try_from(stamp_ns(&g.header.stamp)).unwrap_or(0);
                state.goal = Some((t, v));
                self.try_pending(robot, false)
            }
            ServiceInput::EnvForce(w) => {
                let e = Vec2::new(w.wrench.force.x, w.wrench.force.y);
                let stamp = stamp_ns(&w.header.stamp);
                let checked = if finite(&[e.x, e.y]) { check_order(stamp, state.env_newest) } else { Err(nonfinite("force")) };
                let t = match checked {
                    Ok(t) => t,
                    Err(err) => {
                        // The tick is answered all the same: nobody waits for it in vain.
                        if let Ok(s) = u64::try_from(stamp) {
                            self.resolve(robot, s, Some(err.to_string()));
                        }
                        return Err(err);
                    }
                };
                state.env_newest = Some(t);
                // The tick before, if still waiting, is assembled with what there is.
                let earlier = self.try_pending(robot, true);
                if let Some(st) = self.robots.get_mut(robot) {
                    st.pending = Some((t, e, self.clock.now()));
                }
                let now = self.try_pending(robot, false)?;
                Ok(now || earlier.unwrap_or(false))
            }
            ServiceInput::Clock(c) => {
                let t = check_order(stamp_ns(&c.clock), state.clock)?;
                state.clock = Some(t);
                self.try_pending(robot, false)
            }
        }
    }

    /// Assembles `robot`'s pending tick if it can: `Ok(true)` when a frame was pushed.
    /// Not `forced`: a missing message may still come, so the tick keeps waiting —
    /// except that a lock-step robot's clock at or past the tick says its sensor
    /// messages are all in. The goal comes from the controller right after its
    /// environment force, so only `forced` gives up on it.
    fn try_pending(&mut self, robot: &str, forced: bool) -> Result<bool, InputError> {
        let Some(state) = self.robots.get(robot) else { return Ok(false) };
        let Some((t, env, _)) = state.pending else { return Ok(false) };
        let sensors_final = forced || (state.lockstep && state.clock.is_some_and(|c| c >= t));
        let r = self.assemble(robot, t, env, Finality { sensors: sensors_final, goal: forced });
        match &r {
            Ok(None) => return Ok(false),
            Err(InputError::Gap { .. }) => self.counters.gaps += 1,
            Err(InputError::BadFrame { .. }) => self.counters.non_finite += 1,
            _ => {}
        }
        if let Some(s) = self.robots.get_mut(robot) {
            s.pending = None;
        }
        self.resolve(robot, t, r.as_ref().err().map(ToString::to_string));
        r.map(|pushed| pushed.is_some())
    }

    /// Assembles every pending tick that has waited longer than `max_wait` with
    /// what there is (a lost scan is held over, as the windows repair it). Returns
    /// the robots whose frame was pushed (due for a prediction); refusals are counted.
    pub fn flush_pending(&mut self, max_wait: std::time::Duration) -> Vec<String> {
        let now = self.clock.now();
        let waiting: Vec<String> = self
            .robots
            .iter()
            .filter(|(_, s)| {
                !s.lockstep && s.pending.is_some_and(|(_, _, since)| now.saturating_duration_since(since) >= max_wait)
            })
            .map(|(r, _)| r.clone())
            .collect();
        waiting.into_iter().filter(|r| matches!(self.try_pending(r, true), Ok(true))).collect()
    }

    /// True if some robot's tick waits for a sensor message on wall time (lock-step robots never do).
    pub fn has_pending(&self) -> bool {
        self.robots.values().any(|s| !s.lockstep && s.pending.is_some())
    }

    /// Builds and encodes `robot`'s frame for the tick at `t`; `Ok(None)` when a
    /// message is missing that may still come (`fin` says which cannot).
    ///
    /// As the training windows are repaired ([`pia_window::GapPolicy::Repair`]), a
    /// sensor message lost for at most `max_repair_frames` ticks is held over (once the
    /// tick is final), and so is a tick whose environment force never came: the
    /// skipped frames are filled with the held force and the sensors of their time,
    /// so one lost message does not restart the window (2 s without predictions).
    fn assemble(&mut self, robot: &str, t: u64, env: Vec2, fin: Finality) -> Result<Option<()>, InputError> {
        let (dt, skew) = (self.window.dt_ns(), self.window.skew_ns());
        let repairable = self.window.gap_policy == pia_window::GapPolicy::Repair;
        let repair_ns = dt * self.window.max_repair_frames as u64 + skew;
        let limit = if repairable && fin.sensors { repair_ns } else { skew };
        let Some(state) = self.robots.get_mut(robot) else { return Ok(None) };
        let (picked, goal) = match (state.picks(t, skew, limit), state.goal) {
            (Ok(p), Some((_, goal))) => (p, goal),
            (r, _) => {
                let (missing, last) = match r {
                    Err(topic) => (topic, fin.sensors),
                    Ok(_) => ("goal", fin.goal),
                };
                if !last {
                    return Ok(None);
                }
                state.last_frame = None;
                self.stream.forget(robot);
                return Err(InputError::Gap { robot: robot.into(), stamp_ns: t, missing });
            }
        };
        // A skipped tick leaves a hole in the window: filled as above, or else the
        // window restarts, as the windows never span longer gaps.
        if let Some(last) = state.last_frame
            && t > last + dt + skew
        {
            let skipped = (t - last + dt / 2) / dt - 1;
            let fill = match state.last_env {
                Some(held) if repairable && skipped as usize <= self.window.max_repair_frames => (1..=skipped)
                    .map(|m| state.picks(last + m * dt, skew, repair_ns).map(|p| (last + m * dt, p)))
                    .collect::<Result<Vec<_>, _>>()
                    .ok()
                    .map(|ticks| (held, ticks)),
                _ => None,
            };
            match fill {
                Some((held, ticks)) => {
                    for (tm, p) in ticks {
                        self.push_frame(robot, tm, held, goal, p)?;
                        self.counters.repaired += 1;
                    }
                }
                None => {
                    state.last_frame = None;
                    self.stream.forget(robot);
                    self.counters.gaps += 1;
                }
            }
        }
        if self.push_frame(robot, t, env, goal, picked)? {
            self.counters.repaired += 1;
        }
        Ok(Some(()))
    }

    /// Encodes and pushes `robot`'s frame at `t` from the sensor messages at `(odometry,
    /// wrist, scan)` ([`RobotState::picks`]); true if one of them was held over (older
    /// than the skew).
    fn push_frame(
        &mut self,
        robot: &str,
        t: u64,
        env: Vec2,
        goal: Vec2,
        (io, iw, is): (usize, usize, usize),
    ) -> Result<bool, InputError> {
        let skew = self.window.skew_ns();
        let Some(state) = self.robots.get_mut(robot) else { return Ok(false) };
        let held = state.odom[io].t + skew < t || state.wrench[iw].0 + skew < t || state.scans[is].0 + skew < t;
        let odom = state.odom[io];
        let prev = io.checked_sub(1).map(|i| state.odom[i]);
        let scalars = frame_scalars(&odom, prev.as_ref(), state.wrench[iw].1, env, goal, &self.window)
            .map_err(|field| InputError::BadFrame { robot: robot.into(), stamp_ns: t, field: field.into() })?;
        self.bits.fill(0);
        rasterise(&state.scans[is].1, &self.window, &mut self.bits).map_err(|field| InputError::BadFrame {
            robot: robot.into(),
            stamp_ns: t,
            field: field.into(),
        })?;
        state.last_frame = Some(t);
        state.last_env = Some(env);
        let frame = AssembledFrame { stamp_ns: t, scalars, packed: self.bits.clone() };
        let occupied = frame.occupied_cells();
        state.newest = Some(frame);
        let start = self.clock.now();
        self.stream.push_occupied(robot, t, &occupied, scalars)?;
        self.encode_ms.insert(robot.to_string(), self.clock.now().saturating_duration_since(start).as_secs_f64() * 1e3);
        self.counters.frames += 1;
        Ok(held)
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
            if let Err(e) = self.stream.push_occupied(QUERY, stamp, &f.occupied, f.scalars) {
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
    /// "scalars": [...]}, ...]}` oldest first (see [`predict_window`](Self::predict_window)).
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
