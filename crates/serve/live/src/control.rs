//! `pia control`: the controller process on Zenoh. Runs the I/O-free
//! [`ControlNode`] (the force model's `Controller::step` with the staleness
//! fallbacks) at 10 Hz on the robot's scan, odometry, wrist force, buttons and
//! the newest fresh prediction; publishes `cmd_vel`, the environment force and
//! goal the predictor needs, and diagnostics (the tick's time in `"t"`, last).
//!
//! Time: with `sim_time` the node follows `<robot>/clock` (the simulated lab's
//! clock; a tick at each 100 ms boundary the clock crosses), else the system clock
//! (ROS time) with a 10 Hz timer.
//!
//! Lock-step ([`crate::lockstep`]): the controller answers the lab's hello, listing
//! the predictor services it sees serving the robot. When the lab paces in
//! lock-step and the condition uses the predictor, a tick first waits for the
//! service's answer to the previous tick (and its prediction, if it made one), so the
//! prediction of tick *k* is used at tick *k* + 1 exactly as in the in-process run.
//! The wait ends at once when no serving service is alive; `lockstep_timeout_s`
//! bounds a hung one (counted).

use std::collections::{BTreeMap, BTreeSet};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use pia_control::{ControlNode, NodeCounters};
use pia_forcemodel::{Pose2, Vec2};
use pia_msgs::{
    Clock, ClockGuard, OccupancyGrid, Odometry, PoseStamped, RosMessage, RunMessage, StringMsg, TFMessage, Time, TopicKind, Twist,
};
use serde::{Deserialize, Serialize};
use zenoh::qos::CongestionControl;
use zenoh::sample::SampleKind;
use zenoh::{Session, Wait};

use crate::LiveError;
use crate::keys::{PREDICTOR_TOKEN_PREFIX, RobotKeys, predictor_of};
use crate::lockstep::{self, Pacing, PeerRole, SyncAck, SyncHello, TickStatus, secs, tick_answered};
use crate::presence::{Graph, Outlet, WireStats};
use pia_msgs::rmw::Qos;

/// The most predictor services one controller tracks (names from answers and tokens);
/// more are refused and counted, so invented names cannot grow its memory.
const MAX_SERVICES: usize = 64;

/// Counts of the controller process beyond the node's own.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct ControlCounters {
    /// Payloads that did not decode as their key's type (counted, dropped).
    pub bad_cdr: u64,
    /// Messages the node refused (NaN, out of order, malformed; counted, dropped).
    pub refused: u64,
    /// Ticks run.
    pub ticks: u64,
    /// Ticks whose command was a safety fallback.
    pub fallback_ticks: u64,
    /// Times the predictor's liveliness was lost.
    pub predictor_lost: u64,
    /// Publications that failed.
    pub publish_errors: u64,
    /// Hellos of the lab answered.
    pub hellos: u64,
    /// Lock-step ticks that waited for the service's answer to the previous tick.
    pub lockstep_waits: u64,
    /// Lock-step ticks whose service answer did not come within `lockstep_timeout_s`.
    pub lockstep_timeouts: u64,
    /// `/clock` readings refused (a bad stamp, a step back, a jump beyond `max_clock_step_s`).
    #[serde(default)]
    pub clock_refused: u64,
}

/// The controller's report when it stops.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct ControlReport {
    /// The process's counters.
    pub process: ControlCounters,
    /// The node's counters.
    pub node: NodeCounters,
    /// rmw_zenoh's attachments on what it received (all zero with the bridge's keys).
    #[serde(default)]
    pub wire: WireStats,
}

/// How the controller runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControlOptions {
    /// Follow `<robot>/clock` instead of the system clock.
    pub sim_time: bool,
    /// Control period [s].
    pub period_s: f64,
    /// Log the counters every this many seconds (0: never).
    pub log_every_s: f64,
    /// Lock-step: the most wall time a tick waits for a hung service's answer [s].
    pub lockstep_timeout_s: f64,
    /// With `sim_time`: the largest step the followed clock may take at once [s];
    /// a further reading is refused unless three in a row continue from it.
    pub max_clock_step_s: f64,
    /// Take the goal, the map and the localisation from ROS (`--scenario ros`): the
    /// robot's `goal_pose` and `map`, and `/tf`'s map → odom.
    pub ros_inputs: bool,
    /// Where a copy of every input the controller took and every output it put goes
    /// (a live view); not part of a configuration file.
    #[serde(skip)]
    pub tap: Option<Tap>,
}

/// A copy of the controller's messages for a watcher (`pia control --view`): it must
/// return at once (the view queues and drops, never blocks).
#[derive(Clone)]
pub struct Tap(pub Arc<TapFn>);

/// What a [`Tap`] calls: the message's stamp [ns] (0 without a header) and the message,
/// handed over (the controller is done with it: the watcher keeps it, no copy is made).
pub type TapFn = dyn Fn(u64, RunMessage) + Send + Sync;

impl Tap {
    fn see(&self, m: RunMessage) {
        let t = m.stamp().and_then(|s| u64::try_from(s.to_nanos()).ok()).unwrap_or(0);
        (self.0)(t, m);
    }
}

impl std::fmt::Debug for Tap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Tap")
    }
}

impl PartialEq for Tap {
    fn eq(&self, other: &Self) -> bool {
        Arc::ptr_eq(&self.0, &other.0)
    }
}

impl Default for ControlOptions {
    fn default() -> Self {
        Self {
            sim_time: false,
            period_s: 0.1,
            log_every_s: 10.0,
            lockstep_timeout_s: 10.0,
            max_clock_step_s: 2.0,
            ros_inputs: false,
            tap: None,
        }
    }
}

/// The map → odom transform in a `/tf` or `/tf_static` message, if it has one (finite).
fn map_to_odom(tf: &TFMessage) -> Option<Pose2> {
    tf.transforms
        .iter()
        .rev()
        .find_map(|t| {
            let parent = t.header.frame_id.trim_start_matches('/');
            let child = t.child_frame_id.trim_start_matches('/');
            (parent == "map" && child == "odom").then(|| {
                let (v, q) = (&t.transform.translation, &t.transform.rotation);
                Pose2::new(v.x, v.y, q.yaw())
            })
        })
        .filter(|p| p.x.is_finite() && p.y.is_finite() && p.yaw.is_finite())
}

/// Odometry in the map's frame: its pose moved by map → odom (the twist is in the
/// base's frame and stays as it is).
fn in_map_frame(mut o: Odometry, t: Option<Pose2>) -> Odometry {
    let Some(t) = t else { return o };
    let p = &mut o.pose.pose;
    let (c, s) = (t.yaw.cos(), t.yaw.sin());
    let (x, y) = (p.position.x, p.position.y);
    (p.position.x, p.position.y) = (t.x + c * x - s * y, t.y + s * x + c * y);
    p.orientation = pia_msgs::Quaternion::from_yaw(p.orientation.yaw() + t.yaw);
    o.header.frame_id = "map".into();
    o
}

enum Event {
    /// A robot topic's payload, decoded by its kind ([`TopicKind::decode`]).
    Topic(TopicKind, Vec<u8>),
    Clock(Vec<u8>),
    Hello(Vec<u8>),
    Ack(Vec<u8>),
    Status(Vec<u8>),
    Map(Vec<u8>),
    GoalPose(Vec<u8>),
    Predictor {
        name: String,
        alive: bool,
    },
}

/// The controller process's state around its node.
struct ControllerProcess<'a> {
    node: ControlNode,
    opts: &'a ControlOptions,
    counters: ControlCounters,
    /// Liveliness tokens per predictor service.
    tokens: BTreeMap<String, i64>,
    /// Services that answered this robot's hello.
    serving: BTreeSet<String>,
    pacing: Option<Pacing>,
    next_tick: Option<f64>,
    /// The stamp of the last environment force published [ns].
    last_env_ns: Option<u64>,
    newest_status: Option<TickStatus>,
    newest_prediction_ns: Option<u64>,
    ack: Outlet,
    robot: String,
    clock: ClockGuard,
    /// A burst of refused inputs is being logged: only its first is.
    refusing: bool,
    /// map → odom from `/tf` (`--scenario ros`).
    map_odom: Option<Pose2>,
}

impl ControllerProcess<'_> {
    fn alive_serving(&self) -> Vec<String> {
        self.serving.iter().filter(|n| self.tokens.get(*n).is_some_and(|&c| c > 0)).cloned().collect()
    }

    /// Gives the node a robot topic's message (a refusal is counted).
    fn take(&mut self, m: &RunMessage) {
        let c = &mut (&mut self.counters, &mut self.refusing);
        match m {
            RunMessage::Scan(m) => feed(c, Ok(m), |m| self.node.on_scan(m)),
            RunMessage::Odom(m) => {
                let t = self.map_odom;
                feed(c, Ok(m), |m| self.node.on_odom(&in_map_frame(Odometry::clone(m), t)));
            }
            RunMessage::WristFt(m) => feed(c, Ok(m), |m| self.node.on_wrench(m)),
            RunMessage::Buttons(m) => feed(c, Ok(m), |m| self.node.on_button(m)),
            RunMessage::HumanPose(m) => feed(c, Ok(m), |m| self.node.on_human_pose(m)),
            RunMessage::Prediction(m) => {
                let newest = &mut self.newest_prediction_ns;
                feed(c, Ok(m), |m| {
                    let r = self.node.on_prediction(m);
                    if r.is_ok() {
                        let s = u64::try_from(m.header.stamp.to_nanos()).unwrap_or(0);
                        *newest = Some(newest.unwrap_or(0).max(s));
                    }
                    r
                });
            }
            RunMessage::Tf(tf) | RunMessage::TfStatic(tf) => {
                if let Some(t) = map_to_odom(tf) {
                    self.map_odom = Some(t);
                }
            }
            _ => {}
        }
    }

    /// Handles one event; returns a tick time when the clock crossed a tick.
    ///
    /// Why it is long: one `match` over the controller process's events (inputs, the
    /// clock, hellos, tick answers, tokens), each arm a few lines judged on the same
    /// clock and state.
    fn handle(&mut self, ev: Event) -> Option<f64> {
        // Every input is judged on this process's clock: the system clock, or the lab's
        // clock as followed (a sender's stamp alone never moves it).
        if !self.opts.sim_time
            && let Ok(now) = Time::now()
        {
            self.node.set_clock(now.to_secs_f64());
        }
        let c = &mut (&mut self.counters, &mut self.refusing);
        match ev {
            Event::Topic(kind, b) => match kind.decode(&b) {
                Ok(m) => {
                    self.take(&m);
                    // The watcher gets the input once the node has it, without a copy.
                    if let Some(tap) = &self.opts.tap {
                        tap.see(m);
                    }
                }
                Err(e) => feed(c, Err::<(), _>(e), |()| Ok(())),
            },
            Event::Map(b) => feed(c, OccupancyGrid::decode(&b), |m| self.node.on_map(&m)),
            Event::GoalPose(b) => feed(c, PoseStamped::decode(&b), |m| self.node.on_goal_pose(&m)),
            Event::Clock(b) => match Clock::decode(&b) {
                Ok(clock) if self.opts.sim_time => {
                    let taken = match clock.clock.validate() {
                        Ok(t) => self.clock.accept(t.to_secs_f64()).map_err(|e| e.to_string()),
                        Err(e) => Err(e.to_string()),
                    };
                    let t = match taken {
                        Ok(t) => t,
                        Err(e) => {
                            self.counters.clock_refused += 1;
                            if self.counters.clock_refused <= 5 || self.counters.clock_refused.is_multiple_of(100) {
                                tracing::warn!(%e, refused = self.counters.clock_refused, "clock reading refused");
                            }
                            return None;
                        }
                    };
                    self.node.set_clock(t);
                    let period = self.opts.period_s.max(1e-3);
                    {
                        let due = self.next_tick.unwrap_or(t);
                        if t + 1e-9 >= due {
                            self.next_tick = Some(((t + 1e-9) / period).floor() * period + period);
                            // On the tick grid exactly as the in-process run computes it
                            // (k · period), so both make the same time comparisons.
                            return Some((t / period).round() * period);
                        }
                    }
                }
                Ok(_) => {}
                Err(_) => c.0.bad_cdr += 1,
            },
            Event::Hello(b) => match lockstep::decode::<SyncHello>(&b, "hello") {
                Ok(h) => {
                    self.pacing = Some(h.pacing);
                    let ack = SyncAck {
                        seq: h.seq,
                        role: PeerRole::Controller,
                        name: self.robot.clone(),
                        predictors: self.alive_serving(),
                    };
                    let sent = lockstep::encode(&ack)
                        .map_err(|e| e.to_string())
                        .and_then(|b| self.ack.put(b).map_err(|e| e.to_string()));
                    match sent {
                        Ok(()) => self.counters.hellos += 1,
                        Err(e) => {
                            self.counters.publish_errors += 1;
                            tracing::warn!(%e, "answering the hello failed");
                        }
                    }
                }
                Err(e) => {
                    c.0.bad_cdr += 1;
                    tracing::warn!(%e, "hello refused");
                }
            },
            Event::Ack(b) => match lockstep::decode::<SyncAck>(&b, "hello answer") {
                Ok(a) if a.role == PeerRole::Predictor => {
                    // Hellos and their answers carry no time (a sequence number only); what a
                    // forger can do is invent names: bounded, so memory cannot grow with them.
                    if self.serving.contains(&a.name) || (self.serving.len() < MAX_SERVICES && a.name.len() <= 256) {
                        self.serving.insert(a.name);
                    } else {
                        c.0.refused += 1;
                    }
                }
                Ok(_) => {}
                Err(_) => c.0.bad_cdr += 1,
            },
            Event::Status(b) => match lockstep::decode::<TickStatus>(&b, "tick status") {
                Ok(s) => {
                    // A tick answer stamped beyond the followed clock answers no tick yet run.
                    let ahead = self.clock.now().is_some_and(|now| s.stamp_ns as f64 * 1e-9 > now + self.opts.period_s.max(1e-3));
                    if ahead {
                        c.0.refused += 1;
                    } else if self.newest_status.as_ref().is_none_or(|n| s.stamp_ns >= n.stamp_ns) {
                        self.newest_status = Some(s);
                    }
                }
                Err(_) => c.0.bad_cdr += 1,
            },
            Event::Predictor { name, alive } => {
                if !self.tokens.contains_key(&name) && self.tokens.len() >= MAX_SERVICES {
                    c.0.refused += 1;
                    return None;
                }
                let n = self.tokens.entry(name.clone()).or_default();
                *n = (*n + if alive { 1 } else { -1 }).max(0);
                if *n == 0 {
                    self.tokens.remove(&name);
                }
                if !alive {
                    c.0.predictor_lost += 1;
                    tracing::warn!("predictor liveliness lost");
                }
                let any = self.tokens.values().any(|&n| n > 0);
                self.node.set_predictor_alive(any);
            }
        }
        None
    }

    /// Lock-step and the condition uses the predictor: a serving service owes an
    /// answer to the last tick.
    fn owed_answer(&self) -> Option<u64> {
        if self.pacing != Some(Pacing::Lockstep) || !self.node.config().condition.uses_predictor() {
            return None;
        }
        let e = self.last_env_ns?;
        if self.alive_serving().is_empty() {
            return None;
        }
        (!tick_answered(self.newest_status.as_ref(), self.newest_prediction_ns, e)).then_some(e)
    }
}

/// Runs `node` (its goal set) for one robot until `stop` is set.
///
/// # Errors
/// [`LiveError`] if a key cannot be declared.
///
/// Why it is long: the controller process's subscriptions, token and publishers must
/// outlive its 10 Hz loop; each message is handled by `ControllerProcess::handle`, and the loop
/// only paces the ticks and publishes their outputs.
pub fn run_controller(
    session: &Session,
    node: ControlNode,
    keys: &RobotKeys,
    opts: &ControlOptions,
    stop: &Arc<AtomicBool>,
) -> Result<ControlReport, LiveError> {
    let (tx, rx) = mpsc::channel::<Event>();
    let k = &keys.keys;
    let graph = Graph::new(session, keys.style, &keys.robot, "pia_control")?;
    let mut subs = Vec::new();
    type Wrap = fn(Vec<u8>) -> Event;
    // The hello last: a lab that is answered knows every subscription before it reached it.
    let inputs: [(&str, Wrap); 10] = [
        (&k.scan, |b| Event::Topic(TopicKind::Scan, b)),
        (&k.odom, |b| Event::Topic(TopicKind::Odom, b)),
        (&k.wrist_ft, |b| Event::Topic(TopicKind::WristFt, b)),
        (&k.buttons, |b| Event::Topic(TopicKind::Buttons, b)),
        (&k.prediction, |b| Event::Topic(TopicKind::Prediction, b)),
        (&k.human_pose, |b| Event::Topic(TopicKind::HumanPose, b)),
        (&keys.clock, Event::Clock),
        (&keys.sync_ack, Event::Ack),
        (&keys.prediction_status, Event::Status),
        (&keys.sync, Event::Hello),
    ];
    let ros_inputs: Vec<(&str, Wrap)> = if opts.ros_inputs {
        vec![
            (&keys.goal_pose, Event::GoalPose),
            (&k.tf, |b| Event::Topic(TopicKind::Tf, b)),
            (&k.tf_static, |b| Event::Topic(TopicKind::TfStatic, b)),
        ]
    } else {
        Vec::new()
    };
    // The map is transient-local (map_server publishes it once): what the publishers keep
    // is asked for, now and from any publisher that appears later.
    let _map_sub = if opts.ros_inputs {
        use zenoh_ext::{AdvancedSubscriberBuilderExt as _, HistoryConfig};
        let tx = tx.clone();
        let inlet = graph.subscribed(keys.ros_topic(&keys.map), Qos::LATCHED)?;
        let sub = session
            .declare_subscriber(keys.map.clone())
            .callback(move |s| {
                inlet.check(&s);
                let _ = tx.send(Event::Map(s.payload().to_bytes().into_owned()));
            })
            .history(HistoryConfig::default().detect_late_publishers().max_samples(1))
            .wait()
            .map_err(|e| LiveError::zenoh(format!("subscribing {}", keys.map), e))?;
        Some(sub)
    } else {
        None
    };
    // The ROS inputs first, the hello (the last of `inputs`) last.
    for (key, wrap) in ros_inputs.into_iter().chain(inputs) {
        let tx = tx.clone();
        let inlet = graph.subscribed(keys.ros_topic(key), Qos::DEFAULT)?;
        let sub = session
            .declare_subscriber(key.to_string())
            .callback(move |s| {
                inlet.check(&s);
                let _ = tx.send(wrap(s.payload().to_bytes().into_owned()));
            })
            .wait()
            .map_err(|e| LiveError::zenoh(format!("subscribing {key}"), e))?;
        subs.push(sub);
    }
    let ltx = tx.clone();
    let predictor_expr = format!("{PREDICTOR_TOKEN_PREFIX}/**");
    let _live = session
        .liveliness()
        .declare_subscriber(&predictor_expr)
        .history(true)
        .callback(move |s| {
            if let Some(name) = predictor_of(s.key_expr().as_str()) {
                let _ = ltx.send(Event::Predictor { name, alive: s.kind() == SampleKind::Put });
            }
        })
        .wait()
        .map_err(|e| LiveError::zenoh(format!("liveliness {predictor_expr}"), e))?;
    // Its own token under the robot's, so the lab sees a second controller as a second.
    let token_key = format!("{}/{}", keys.controller_token(), session.zid());
    let _token = session
        .liveliness()
        .declare_token(&token_key)
        .wait()
        .map_err(|e| LiveError::zenoh(format!("liveliness {token_key}"), e))?;
    // On simulated time (a lab) nothing may be lost: block rather than drop under congestion.
    // On a robot a fresh command beats a complete history: drop.
    let cc = if opts.sim_time { CongestionControl::Block } else { CongestionControl::Drop };
    let publisher = |key: &str| graph.publisher(key, keys.ros_topic(key), Qos::DEFAULT, cc);
    let pub_cmd = publisher(&k.cmd_vel)?;
    let pub_env = publisher(&k.env_force)?;
    let pub_goal = publisher(&k.goal)?;
    let pub_diag = publisher(&k.diagnostics)?;
    let pub_request = publisher(&k.request)?;
    let mut p = ControllerProcess {
        node,
        opts,
        counters: ControlCounters::default(),
        tokens: BTreeMap::new(),
        serving: BTreeSet::new(),
        pacing: None,
        next_tick: None,
        last_env_ns: None,
        newest_status: None,
        newest_prediction_ns: None,
        ack: publisher(&keys.sync_ack)?,
        robot: keys.robot.clone(),
        clock: ClockGuard::new(opts.max_clock_step_s, 3),
        refusing: false,
        map_odom: None,
    };
    // The predictor is alive only while some service's token is present.
    p.node.set_predictor_alive(false);
    let period = opts.period_s.max(1e-3);
    let wall_start = Instant::now();
    let mut last_log = Instant::now();
    let goal = p.node.goal().unwrap_or_else(Vec2::zeros);
    tracing::info!(robot = %keys.robot, sim_time = opts.sim_time, token = %token_key, "controller up");
    while !stop.load(Ordering::Relaxed) {
        // In wall time, wait at most until the next tick.
        let wait = if opts.sim_time {
            Duration::from_millis(50)
        } else {
            let now = wall_start.elapsed().as_secs_f64();
            let due = p.next_tick.unwrap_or(now);
            Duration::from_micros(((due - now).max(0.0) * 1e6) as u64)
        };
        let mut tick_at: Option<f64> = None;
        match rx.recv_timeout(wait) {
            Ok(ev) => {
                tick_at = p.handle(ev).or(tick_at);
                while let Ok(ev) = rx.try_recv() {
                    tick_at = p.handle(ev).or(tick_at);
                }
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {}
            Err(mpsc::RecvTimeoutError::Disconnected) => break,
        }
        if !opts.sim_time {
            let now = wall_start.elapsed().as_secs_f64();
            let due = *p.next_tick.get_or_insert(now);
            if now + 1e-6 >= due {
                tick_at = Some(Time::now().map(|t| t.to_secs_f64()).unwrap_or(0.0));
                // Keep the 10 Hz grid; a late tick does not make the next one early.
                p.next_tick = Some((due + period).max(now));
            }
        }
        let Some(now) = tick_at else { continue };
        // Lock-step: the previous tick's prediction (or the service's word that there is none) first.
        if let Some(owed) = p.owed_answer() {
            p.counters.lockstep_waits += 1;
            let deadline = Instant::now() + secs(opts.lockstep_timeout_s);
            while p.owed_answer().is_some() && Instant::now() < deadline && !stop.load(Ordering::Relaxed) {
                match rx.recv_timeout(deadline.saturating_duration_since(Instant::now()).min(Duration::from_millis(50))) {
                    Ok(ev) => {
                        // A clock in lock-step comes only after this tick's command: none can arrive here.
                        let _ = p.handle(ev);
                    }
                    Err(mpsc::RecvTimeoutError::Timeout) => {}
                    Err(mpsc::RecvTimeoutError::Disconnected) => break,
                }
            }
            if p.owed_answer().is_some() {
                p.counters.lockstep_timeouts += 1;
                tracing::warn!(tick_ns = owed, "the predictor service did not answer the last tick in time");
            }
        }
        let out = p.node.tick(now);
        p.counters.ticks += 1;
        if let Some(f) = &out.fallback {
            p.counters.fallback_ticks += 1;
            if p.counters.fallback_ticks <= 5 || p.counters.fallback_ticks.is_multiple_of(100) {
                tracing::warn!(?f, "fallback");
            }
        }
        let stamp = Time::from_secs_f64(now).unwrap_or_default();
        let mut failed = 0;
        let mut put = |pb: &Outlet, bytes: Result<Vec<u8>, pia_msgs::CdrError>| {
            let sent = bytes.map_err(|e| e.to_string()).and_then(|b| pb.put(b).map_err(|e| e.to_string()));
            if sent.is_err() {
                failed += 1;
            }
        };
        put(&pub_cmd, out.twist.encode());
        // A question for the person (`ask`), before this tick's diagnostics: the lab
        // hears it before it steps.
        if let Some(r) = &out.request {
            tracing::info!(id = r.id, question = %r.question, "asking");
            put(&pub_request, r.encode());
        }
        // A watcher (the tap) sees exactly what was published, in the same order.
        let tap = opts.tap.as_ref();
        if let Some(tap) = tap {
            tap.see(RunMessage::CmdVel(out.twist));
        }
        if let Some(d) = &out.diagnostics {
            let env = pia_control::env_force_msg(d, now);
            put(&pub_env, env.encode());
            // The goal in force now (from ROS it may have changed since the start).
            let goal = p.node.goal().unwrap_or(goal);
            let mut g = pia_control::goal_pose(goal, now);
            g.header.stamp = stamp;
            put(&pub_goal, g.encode());
            p.last_env_ns = u64::try_from(env.header.stamp.to_nanos()).ok();
            if let Some(tap) = tap {
                tap.see(RunMessage::EnvForce(env));
                tap.see(RunMessage::Goal(g));
            }
        }
        let text = pia_control::tick_diagnostics(now, out.diagnostics.as_ref(), out.fallback.as_ref(), out.hint).to_json();
        let diag = StringMsg { data: text };
        put(&pub_diag, diag.encode());
        if let Some(tap) = tap {
            tap.see(RunMessage::Diagnostics(diag));
        }
        p.counters.publish_errors += failed;
        if opts.log_every_s > 0.0 && last_log.elapsed().as_secs_f64() >= opts.log_every_s {
            tracing::info!(counters = ?p.counters, node = ?p.node.counters(), "controller");
            last_log = Instant::now();
        }
    }
    // What arrived before the stop is counted too.
    while let Ok(ev) = rx.try_recv() {
        let _ = p.handle(ev);
    }
    // Leave the base stopped.
    if let Ok(b) = Twist::default().encode() {
        let _ = pub_cmd.put(b);
    }
    let report = ControlReport { process: p.counters, node: p.node.counters(), wire: graph.stats() };
    tracing::info!(?report, "controller stopped");
    Ok(report)
}

/// Decodes and applies one input; a refusal is counted, and logged once per burst
/// (the first refusal after an accepted input) and every 100th.
fn feed<M>(
    (counters, refusing): &mut (&mut ControlCounters, &mut bool),
    decoded: Result<M, pia_msgs::CdrError>,
    apply: impl FnOnce(M) -> Result<(), pia_control::NodeError>,
) {
    match decoded {
        Ok(m) => match apply(m) {
            Ok(()) => **refusing = false,
            Err(e) => {
                counters.refused += 1;
                if !**refusing || counters.refused.is_multiple_of(100) {
                    tracing::warn!(%e, refused = counters.refused, "input refused");
                }
                **refusing = true;
            }
        },
        Err(e) => {
            counters.bad_cdr += 1;
            if counters.bad_cdr <= 20 || counters.bad_cdr.is_multiple_of(100) {
                tracing::warn!(%e, "payload does not decode");
            }
        }
    }
}

#[cfg(test)]
mod tests;
