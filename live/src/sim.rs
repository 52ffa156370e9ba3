//! `pia sim --live`: the simulated lab as a Zenoh peer. Publishes the sensors of a
//! TIAGo as zenoh-bridge-ros2dds would (CDR payloads on `<robot>/scan`, ...),
//! the simulated clock on `<robot>/clock`, and the volunteer's buttons; consumes
//! `<robot>/cmd_vel`; records every message of the session to MCAP.
//!
//! Two pacings:
//! - **lock-step** (`rate = 0`, the default for tests and the demo): after each
//!   tick's sensors and clock, the lab waits for the controller's `cmd_vel` (and,
//!   while a predictor is alive and `wait_prediction` is set, for the prediction
//!   of that tick) up to `step_timeout_s` of wall time, then integrates the
//!   physics. As fast as the three processes go, and repeatable.
//! - **real time × rate**: ticks follow the wall clock; the lab never waits.
//!
//! Either way the base's watchdog runs in simulated time: no `cmd_vel` for
//! [`pia_sim::PairConfig::watchdog_s`] and the base stops.

use std::collections::BTreeMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use pia_msgs::{Clock, ForcePrediction, RosMessage, RunMessage, StringMsg, Time, TopicKind, Topics, Twist, topic_to_key};
use pia_sim::{EpisodeResult, Outcome, World};
use serde::{Deserialize, Serialize};
use zenoh::sample::SampleKind;
use zenoh::{Session, Wait};

use crate::LiveError;
use crate::keys::{PREDICTOR_TOKEN_PREFIX, RobotKeys};

/// How the live lab runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimLiveOptions {
    /// 0: lock-step; otherwise the real-time factor (1 = real time, 2 = twice as fast).
    pub rate: f64,
    /// Lock-step: the most wall time to wait for the controller (and predictor) per tick [s]
    /// (longer than the controller's and the service's worst tick).
    pub step_timeout_s: f64,
    /// Lock-step: also wait for the prediction of each tick while a predictor is alive.
    pub wait_prediction: bool,
    /// Wait this long for the controller's liveliness token before the first tick [s].
    pub startup_timeout_s: f64,
    /// Also wait for a predictor's token before the first tick (up to `startup_timeout_s`).
    pub wait_for_predictor: bool,
}

impl Default for SimLiveOptions {
    fn default() -> Self {
        Self { rate: 0.0, step_timeout_s: 0.25, wait_prediction: true, startup_timeout_s: 30.0, wait_for_predictor: false }
    }
}

/// What the live lab saw of the other processes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct SimLiveCounters {
    /// Ticks simulated.
    pub ticks: u64,
    /// `cmd_vel` messages applied.
    pub commands: u64,
    /// `cmd_vel` payloads refused (garbage, NaN).
    pub bad_commands: u64,
    /// Ticks (lock-step) whose command did not come in time.
    pub command_timeouts: u64,
    /// Predictions received.
    pub predictions: u64,
    /// Ticks (lock-step) whose prediction did not come in time.
    pub prediction_timeouts: u64,
    /// Ticks at which the base's watchdog had stopped it (no fresh command).
    pub watchdog_ticks: u64,
}

/// Frames in the predictor's window (2 s at 10 Hz).
const PAST_FRAMES: u64 = 20;

enum Event {
    Cmd(Vec<u8>),
    Other(TopicKind, Vec<u8>),
    Controller(bool),
    Predictor(bool),
}

/// Sink for every message of the session, with its log time [ns].
pub type Record<'a> = dyn FnMut(u64, &RunMessage) + 'a;

/// Runs one episode of `world` on the wire until it ends or `stop` is set.
///
/// # Errors
/// [`LiveError`] if a key cannot be declared.
pub fn run_live_episode(
    session: &Session,
    mut world: World,
    keys: &RobotKeys,
    topics: &Topics,
    opts: &SimLiveOptions,
    stop: &Arc<AtomicBool>,
    record: &mut Record<'_>,
) -> Result<(EpisodeResult, SimLiveCounters), LiveError> {
    let (tx, rx) = mpsc::channel::<Event>();
    let k = &keys.keys;
    let zerr = |what: &str, e: zenoh::Error| LiveError::Zenoh(format!("{what}: {e}"));
    let ctx = tx.clone();
    let _cmd_sub = session
        .declare_subscriber(k.cmd_vel.clone())
        .callback(move |s| {
            let _ = ctx.send(Event::Cmd(s.payload().to_bytes().into_owned()));
        })
        .wait()
        .map_err(|e| zerr(&k.cmd_vel, e))?;
    let mut subs = Vec::new();
    for (kind, key) in [
        (TopicKind::EnvForce, &k.env_force),
        (TopicKind::Goal, &k.goal),
        (TopicKind::Prediction, &k.prediction),
        (TopicKind::Diagnostics, &k.diagnostics),
    ] {
        let tx = tx.clone();
        subs.push(
            session
                .declare_subscriber(key.clone())
                .callback(move |s| {
                    let _ = tx.send(Event::Other(kind, s.payload().to_bytes().into_owned()));
                })
                .wait()
                .map_err(|e| zerr(key, e))?,
        );
    }
    let ltx = tx.clone();
    let controller_key = keys.controller_token();
    let _ctl_live = session
        .liveliness()
        .declare_subscriber(&controller_key)
        .history(true)
        .callback(move |s| {
            let _ = ltx.send(Event::Controller(s.kind() == SampleKind::Put));
        })
        .wait()
        .map_err(|e| zerr(&controller_key, e))?;
    let ptx = tx.clone();
    let _pred_live = session
        .liveliness()
        .declare_subscriber(format!("{PREDICTOR_TOKEN_PREFIX}/**"))
        .history(true)
        .callback(move |s| {
            let _ = ptx.send(Event::Predictor(s.kind() == SampleKind::Put));
        })
        .wait()
        .map_err(|e| zerr(PREDICTOR_TOKEN_PREFIX, e))?;
    let mut publishers: BTreeMap<TopicKind, zenoh::pubsub::Publisher<'static>> = BTreeMap::new();
    for kind in [
        TopicKind::Scan,
        TopicKind::WristFt,
        TopicKind::Odom,
        TopicKind::Tf,
        TopicKind::TfStatic,
        TopicKind::Buttons,
        TopicKind::HumanPose,
        TopicKind::RobotPose,
        TopicKind::RunInfo,
    ] {
        let key = topic_to_key(Some(&keys.robot), kind.topic(topics)).map_err(|e| LiveError::Config(e.to_string()))?;
        publishers.insert(kind, session.declare_publisher(key.clone()).wait().map_err(|e| zerr(&key, e))?);
    }
    let clock_pub = session.declare_publisher(keys.clock.clone()).wait().map_err(|e| zerr(&keys.clock, e))?;

    let mut st = State { expect_after: PAST_FRAMES - 1, ..State::default() };
    // Start once the controller (and, if asked, a predictor) is up.
    let start = Instant::now();
    while start.elapsed().as_secs_f64() < opts.startup_timeout_s && !stop.load(Ordering::Relaxed) {
        st.drain(&rx, &mut world, record, Duration::from_millis(20));
        if st.controllers > 0 && (!opts.wait_for_predictor || st.predictors > 0) {
            break;
        }
    }
    if st.controllers == 0 {
        tracing::warn!("no controller came up: the robot will stand still (watchdog)");
    }
    // The tokens arrive with the peers' declarations; give the subscriptions of a
    // service reached through a third peer a moment to settle before the first tick.
    if opts.wait_for_predictor && st.predictors > 0 {
        let settle = Instant::now() + Duration::from_millis(200);
        while Instant::now() < settle {
            st.drain(&rx, &mut world, record, settle.saturating_duration_since(Instant::now()));
        }
    }
    let publish = |publishers: &BTreeMap<TopicKind, zenoh::pubsub::Publisher<'static>>, m: &RunMessage| {
        if let (Some(kind), Ok(bytes)) = (m.kind(), m.encode())
            && let Some(p) = publishers.get(&kind)
            && let Err(e) = p.put(bytes).wait()
        {
            tracing::warn!(%e, "publishing failed");
        }
    };
    for m in world.preamble() {
        record(0, &m);
        publish(&publishers, &m);
    }
    let wall0 = Instant::now();
    let dt = 0.1;
    let outcome = loop {
        if stop.load(Ordering::Relaxed) {
            break Outcome::Timeout;
        }
        let sensed = world.sense();
        let tn = world.time_ns();
        for m in sensed.messages() {
            record(tn, &m);
            publish(&publishers, &m);
        }
        if let Ok(b) = (Clock { clock: Time::from_nanos(tn).unwrap_or_default() }).encode()
            && let Err(e) = clock_pub.put(b).wait()
        {
            tracing::warn!(%e, "publishing the clock failed");
        }
        st.counters.ticks += 1;
        let commands_before = st.counters.commands;
        if opts.rate <= 0.0 {
            // Lock-step: this tick's command, then (while a predictor lives) its prediction.
            let deadline = Instant::now() + secs(opts.step_timeout_s);
            while st.counters.commands == commands_before && Instant::now() < deadline && st.controllers > 0 {
                st.drain(&rx, &mut world, record, deadline.saturating_duration_since(Instant::now()));
            }
            if st.counters.commands == commands_before {
                st.counters.command_timeouts += 1;
            }
            // Wait for this tick's prediction only while predictions flow: none comes
            // before the service has 2 s of frames, nor for a while after a gap.
            if opts.wait_prediction && st.counters.ticks > st.expect_after {
                let late = |st: &State| st.newest_prediction_ns.is_none_or(|p| p < tn);
                while st.predictors > 0 && late(&st) && Instant::now() < deadline {
                    st.drain(&rx, &mut world, record, deadline.saturating_duration_since(Instant::now()));
                }
                if late(&st) {
                    st.counters.prediction_timeouts += 1;
                    // A gap restarts the service's window: the next prediction is 2 s away.
                    st.expect_after = st.counters.ticks + PAST_FRAMES;
                }
            }
        } else {
            let due = wall0 + secs((world.time() + dt) / opts.rate);
            while Instant::now() < due {
                st.drain(&rx, &mut world, record, due.saturating_duration_since(Instant::now()));
            }
        }
        st.drain(&rx, &mut world, record, Duration::ZERO);
        if world.command_age_s() > 0.5 {
            st.counters.watchdog_ticks += 1;
        }
        if let Some(o) = world.end() {
            break o;
        }
        if let Some(o) = world.advance() {
            break o;
        }
    };
    let (last, result) = world.finish(outcome, pia_control::NodeCounters::default());
    record(pia_msgs::Time::from_secs_f64(result.duration_s).map(|t| t.to_nanos().max(0) as u64).unwrap_or(0), &last);
    publish(&publishers, &last);
    Ok((result, st.counters))
}

#[derive(Default)]
struct State {
    counters: SimLiveCounters,
    controllers: i64,
    predictors: i64,
    newest_prediction_ns: Option<u64>,
    /// Predictions are expected once this many ticks have run (the service needs 2 s of frames first).
    expect_after: u64,
}

impl State {
    /// Handles what has arrived, waiting up to `wait` for the first event.
    fn drain(&mut self, rx: &mpsc::Receiver<Event>, world: &mut World, record: &mut Record<'_>, wait: Duration) {
        let mut next = if wait.is_zero() { rx.try_recv().ok() } else { rx.recv_timeout(wait).ok() };
        while let Some(ev) = next.take() {
            let tn = world.time_ns();
            match ev {
                Event::Cmd(b) => match Twist::decode(&b) {
                    Ok(tw) if world.command([tw.linear.x, tw.angular.z]) => {
                        self.counters.commands += 1;
                        record(tn, &RunMessage::CmdVel(tw));
                    }
                    _ => self.counters.bad_commands += 1,
                },
                Event::Other(kind, b) => {
                    let decoded = match kind {
                        TopicKind::Prediction => ForcePrediction::decode(&b).map(|p| {
                            self.counters.predictions += 1;
                            self.expect_after = self.expect_after.min(self.counters.ticks.saturating_sub(1));
                            let s = p.header.stamp.to_nanos();
                            self.newest_prediction_ns = Some(self.newest_prediction_ns.unwrap_or(0).max(s.max(0) as u64));
                            RunMessage::Prediction(p)
                        }),
                        TopicKind::Diagnostics => StringMsg::decode(&b).map(|d| {
                            if let Ok(v) = serde_json::from_str::<serde_json::Value>(&d.data) {
                                if let Some(role) = v.get("role").and_then(|r| r.as_str()) {
                                    world.record_role(role);
                                }
                                world.record_tick(v.get("fallback").is_some_and(|f| !f.is_null()));
                            }
                            RunMessage::Diagnostics(d)
                        }),
                        TopicKind::EnvForce => pia_msgs::WrenchStamped::decode(&b).map(RunMessage::EnvForce),
                        TopicKind::Goal => pia_msgs::PoseStamped::decode(&b).map(RunMessage::Goal),
                        _ => continue,
                    };
                    if let Ok(m) = decoded {
                        record(tn, &m);
                    }
                }
                Event::Controller(alive) => self.controllers = (self.controllers + if alive { 1 } else { -1 }).max(0),
                Event::Predictor(alive) => self.predictors = (self.predictors + if alive { 1 } else { -1 }).max(0),
            }
            next = rx.try_recv().ok();
        }
    }
}

/// Seconds as a duration; negative or NaN → zero, too large → a day.
fn secs(s: f64) -> Duration {
    Duration::try_from_secs_f64(s.clamp(0.0, 86_400.0)).unwrap_or(Duration::ZERO)
}
