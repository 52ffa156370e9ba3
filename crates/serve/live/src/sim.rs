//! `pia sim --live`: the simulated lab as a Zenoh peer. Publishes the sensors of a
//! TIAGo as zenoh-bridge-ros2dds would (CDR payloads on `<robot>/scan`, ...),
//! the simulated clock on `<robot>/clock`, and the volunteer's buttons; consumes
//! `<robot>/cmd_vel`; records every message of the session to MCAP.
//!
//! Two pacings:
//! - **lock-step** (`rate = 0`, the default for tests and the demo): before the
//!   first tick the lab says hello ([`crate::lockstep`]) until the controller (and,
//!   with `wait_for_predictor`, a predictor service the controller sees too) has
//!   answered. Each tick then publishes its sensors and clock and waits for the
//!   controller's command and diagnostics of that tick and, while a predictor
//!   serving the robot is alive and `wait_prediction` is set, for the service's
//!   answer to that tick ([`TickStatus`], after its prediction). Nothing waits on
//!   wall time: the run computes what [`pia_sim::run_episode`] computes, however
//!   loaded the machine. A peer's lost liveliness ends the waits at once;
//!   `step_timeout_s` only bounds a peer that hangs (counted).
//! - **real time × rate**: ticks follow the wall clock; the lab never waits.
//!
//! Either way the base's watchdog runs in simulated time: no `cmd_vel` for
//! [`pia_sim::PairConfig::watchdog_s`] and the base stops.

use std::collections::{BTreeMap, BTreeSet};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use pia_msgs::rmw::Qos;
use pia_msgs::{Clock, ForcePrediction, RosMessage, RunMessage, StringMsg, Time, TopicKind, Topics, Twist};
use pia_sim::{EpisodeResult, Outcome, World};
use serde::{Deserialize, Serialize};
use zenoh::qos::CongestionControl;
use zenoh::sample::SampleKind;
use zenoh::{Session, Wait};

use crate::LiveError;
use crate::keys::{PREDICTOR_TOKEN_PREFIX, RobotKeys, predictor_of};
use crate::lockstep::{self, Pacing, PeerRole, SAME_TICK_NS, SyncAck, SyncHello, TickStatus, secs, tick_answered};
use crate::presence::{Graph, Outlet, WireStats};

/// How the live lab runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimLiveOptions {
    /// 0: lock-step; otherwise the real-time factor (1 = real time, 2 = twice as fast).
    pub rate: f64,
    /// Lock-step: the most wall time a tick waits for a peer whose liveliness is still
    /// present (a hung process) [s]. A dead peer's lost token ends the wait at once.
    pub step_timeout_s: f64,
    /// Lock-step: also wait for the predictor service's answer to each tick.
    pub wait_prediction: bool,
    /// Wait this long for the peers to answer the hello before the first tick [s].
    pub startup_timeout_s: f64,
    /// Also wait for a predictor service (answering the hello, seen by the controller) before the first tick.
    pub wait_for_predictor: bool,
}

impl Default for SimLiveOptions {
    fn default() -> Self {
        Self { rate: 0.0, step_timeout_s: 10.0, wait_prediction: true, startup_timeout_s: 60.0, wait_for_predictor: false }
    }
}

/// What the live lab saw of the other processes.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct SimLiveCounters {
    /// Ticks simulated.
    pub ticks: u64,
    /// `cmd_vel` messages applied.
    pub commands: u64,
    /// `cmd_vel` payloads refused (garbage, NaN).
    pub bad_commands: u64,
    /// Ticks (lock-step) whose command and diagnostics did not come before the step timeout.
    pub command_timeouts: u64,
    /// Predictions received.
    pub predictions: u64,
    /// Ticks (lock-step) whose prediction answer did not come before the step timeout.
    pub prediction_timeouts: u64,
    /// Ticks (lock-step) the predictor service answered ([`TickStatus`]).
    pub prediction_answers: u64,
    /// Ticks at which the base's watchdog had stopped it (no fresh command).
    pub watchdog_ticks: u64,
    /// Hellos sent.
    pub hellos: u64,
    /// Protocol messages (hello answers, tick answers, diagnostics) that did not decode.
    pub bad_protocol: u64,
    /// Tick answers and diagnostics stamped ahead of the lab's own clock (forged: the lab
    /// is the clock), refused so they never stand for a tick not yet run.
    #[serde(default)]
    pub future_stamps: u64,
    /// Times the last controller's liveliness token disappeared; the base was stopped
    /// at once each time (not at its watchdog).
    #[serde(default)]
    pub controller_lost: u64,
    /// When the controller was first lost [s, simulated].
    #[serde(default)]
    pub controller_lost_at_s: Option<f64>,
    /// The most controllers alive at once for this robot (each holds its own token,
    /// `pia/controller/<robot>/<id>`). More than one: the base is stopped and their
    /// commands refused until one is left.
    #[serde(default)]
    pub controllers_max: u64,
    /// When a second controller was first seen [s, simulated].
    #[serde(default)]
    pub two_controllers_at_s: Option<f64>,
    /// Commands refused because two controllers were alive.
    #[serde(default)]
    pub commands_refused_two_controllers: u64,
    /// Controller tokens, predictor tokens or predictor names past what the lab tracks
    /// ([`MAX_CONTROLLER_TOKENS`], [`MAX_PREDICTOR_NAMES`]), refused: invented ones
    /// cannot grow its memory.
    #[serde(default)]
    pub names_refused: u64,
    /// rmw_zenoh's attachments on what the lab received (all zero with the bridge's keys).
    #[serde(default)]
    pub wire: WireStats,
}

/// The cell size of the map the lab publishes as a ROS robot's map_server would [m].
const ROS_MAP_RESOLUTION_M: f64 = 0.05;

/// The most controller tokens the lab tracks for its robot (invented ones are bounded).
pub const MAX_CONTROLLER_TOKENS: usize = 16;
/// The most predictor service names the lab tracks (tokens and hello answers).
pub const MAX_PREDICTOR_NAMES: usize = 64;

enum Event {
    Cmd(Vec<u8>),
    Other(TopicKind, Vec<u8>),
    Ack(Vec<u8>),
    Status(Vec<u8>),
    Controller(String, bool),
    Predictor(String, bool),
}

/// Sink for every message of the session, with its log time [ns].
pub type Record<'a> = dyn FnMut(u64, &RunMessage) + 'a;

/// Runs one episode of `world` on the wire until it ends or `stop` is set.
///
/// # Errors
/// [`LiveError`] if a key cannot be declared.
///
/// Why it is long: the lab's side of the wire for one episode: its publishers and
/// subscriptions live for the episode, and each tick (lock-step or real time) senses,
/// publishes, waits for the controller and advances the world in that order; what
/// arrives is handled in `drain`.
pub fn run_live_episode(
    session: &Session,
    mut world: World,
    keys: &RobotKeys,
    topics: &Topics,
    opts: &SimLiveOptions,
    stop: &Arc<AtomicBool>,
    record: &mut Record<'_>,
) -> Result<(EpisodeResult, SimLiveCounters), LiveError> {
    let lockstep = opts.rate <= 0.0;
    let (tx, rx) = mpsc::channel::<Event>();
    let k = &keys.keys;
    let zerr = |what: &str, e: zenoh::Error| LiveError::zenoh(what, e);
    let graph = Graph::new(session, keys.style, &keys.robot, "pia_lab")?;
    let mut subs = Vec::new();
    let ctx = tx.clone();
    let inlet = graph.subscribed(keys.ros_topic(&k.cmd_vel), Qos::DEFAULT)?;
    subs.push(
        session
            .declare_subscriber(k.cmd_vel.clone())
            .callback(move |s| {
                inlet.check(&s);
                let _ = ctx.send(Event::Cmd(s.payload().to_bytes().into_owned()));
            })
            .wait()
            .map_err(|e| zerr(&k.cmd_vel, e))?,
    );
    for (kind, key) in [
        (TopicKind::EnvForce, &k.env_force),
        (TopicKind::Goal, &k.goal),
        (TopicKind::Prediction, &k.prediction),
        (TopicKind::Diagnostics, &k.diagnostics),
        (TopicKind::Request, &k.request),
    ] {
        let tx = tx.clone();
        let inlet = graph.subscribed(keys.ros_topic(key), Qos::DEFAULT)?;
        subs.push(
            session
                .declare_subscriber(key.clone())
                .callback(move |s| {
                    inlet.check(&s);
                    let _ = tx.send(Event::Other(kind, s.payload().to_bytes().into_owned()));
                })
                .wait()
                .map_err(|e| zerr(key, e))?,
        );
    }
    type Wrap = fn(Vec<u8>) -> Event;
    for (key, wrap) in [(&keys.sync_ack, Event::Ack as Wrap), (&keys.prediction_status, Event::Status as Wrap)] {
        let tx = tx.clone();
        subs.push(
            session
                .declare_subscriber(key.clone())
                .callback(move |s| {
                    let _ = tx.send(wrap(s.payload().to_bytes().into_owned()));
                })
                .wait()
                .map_err(|e| zerr(key, e))?,
        );
    }
    let ltx = tx.clone();
    // Each controller holds its own token under the robot's (`…/<id>`): two are seen as two.
    let controller_key = format!("{}/**", keys.controller_token());
    let _ctl_live = session
        .liveliness()
        .declare_subscriber(&controller_key)
        .history(true)
        .callback(move |s| {
            let _ = ltx.send(Event::Controller(s.key_expr().as_str().to_owned(), s.kind() == SampleKind::Put));
        })
        .wait()
        .map_err(|e| zerr(&controller_key, e))?;
    let ptx = tx.clone();
    let _pred_live = session
        .liveliness()
        .declare_subscriber(format!("{PREDICTOR_TOKEN_PREFIX}/**"))
        .history(true)
        .callback(move |s| {
            if let Some(name) = predictor_of(s.key_expr().as_str()) {
                let _ = ptx.send(Event::Predictor(name, s.kind() == SampleKind::Put));
            }
        })
        .wait()
        .map_err(|e| zerr(PREDICTOR_TOKEN_PREFIX, e))?;
    // In lock-step nothing may be lost: publishers block rather than drop under congestion.
    let cc = if lockstep { CongestionControl::Block } else { CongestionControl::Drop };
    let declare_as = |key: &str, durability: pia_msgs::rmw::Durability| {
        let qos = if durability == pia_msgs::rmw::Durability::TransientLocal { Qos::LATCHED } else { Qos::DEFAULT };
        graph.publisher(key, keys.ros_topic(key), qos, cc)
    };
    let declare = |key: &str| declare_as(key, pia_msgs::rmw::Durability::Volatile);
    let mut publishers: BTreeMap<TopicKind, Outlet> = BTreeMap::new();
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
        let key = keys.style.key(Some(&keys.robot), kind.topic(topics), Some(kind.schema())).map_err(LiveError::from)?;
        publishers.insert(kind, declare_as(&key, kind.durability())?);
    }
    let clock_pub = declare(&keys.clock)?;
    // The map and the goal as a ROS robot has them (map_server, RViz), for a controller
    // that takes them from ROS (`--scenario ros`): sent first and again every 10 s, as
    // nothing here keeps them for a late joiner.
    let map_pub = match graph.latched_publisher(&keys.map, keys.ros_topic(&keys.map), 1, cc) {
        Ok(p) => p,
        Err(e) => {
            // A configuration without timestamps (a cache needs them): the map is still sent every 10 s.
            tracing::warn!(%e, "the map cannot be kept for late subscribers");
            graph.publisher(&keys.map, keys.ros_topic(&keys.map), Qos::LATCHED, cc)?
        }
    };
    let goal_pub = declare(&keys.goal_pose)?;
    let ros_map = pia_sim::occupancy_grid(world.map(), ROS_MAP_RESOLUTION_M, 0.0).encode();
    let g = world.goal();
    let send_map_goal = |t: f64| {
        let goal = pia_sim::pose_stamped(&pia_forcemodel::Pose2::new(g.x, g.y, 0.0), t).encode();
        for (p, b) in [(&map_pub, ros_map.clone()), (&goal_pub, goal)] {
            if let Err(e) = b.map_err(|e| e.to_string()).and_then(|b| p.put(b).map_err(|e| e.to_string())) {
                tracing::warn!(key = p.key(), %e, "publishing the map or goal failed");
            }
        }
    };
    let hello_pub = declare(&keys.sync)?;

    let mut st = State {
        pacing: if lockstep { Pacing::Lockstep } else { Pacing::Realtime },
        rate: opts.rate.max(0.0),
        run: session.zid().to_string(),
        ..State::default()
    };
    // Start once the controller (and, if asked, a predictor it sees too) has answered the hello.
    let start = Instant::now();
    let mut next_hello = Instant::now();
    while start.elapsed().as_secs_f64() < opts.startup_timeout_s && !stop.load(Ordering::Relaxed) {
        if Instant::now() >= next_hello {
            st.hello(&hello_pub);
            next_hello = Instant::now() + Duration::from_millis(25);
        }
        st.drain(&rx, &mut world, record, Duration::from_millis(5));
        if st.ready(opts.wait_for_predictor) {
            break;
        }
    }
    if !st.ready(opts.wait_for_predictor) {
        if st.controller_ack.is_none() {
            tracing::warn!("no controller answered: the robot will stand still (watchdog)");
        } else {
            tracing::warn!(
                predictors = ?st.acked_predictors,
                controller_sees = ?st.controller_ack.as_ref().map(|a| &a.predictors),
                "no predictor service answered that the controller sees: the run starts without one"
            );
        }
    }
    tracing::info!(
        waited_s = start.elapsed().as_secs_f64(),
        hellos = st.counters.hellos,
        predictors = ?st.acked_predictors,
        "peers answered: first tick"
    );
    let publish = |publishers: &BTreeMap<TopicKind, Outlet>, m: &RunMessage| {
        if let (Some(kind), Ok(bytes)) = (m.kind(), m.encode())
            && let Some(p) = publishers.get(&kind)
            && let Err(e) = p.put(bytes)
        {
            tracing::warn!(%e, "publishing failed");
        }
    };
    for m in world.preamble() {
        record(0, &m);
        publish(&publishers, &m);
    }
    send_map_goal(0.0);
    let wall0 = Instant::now();
    let dt = 0.1;
    let outcome = loop {
        if stop.load(Ordering::Relaxed) {
            break Outcome::Timeout;
        }
        // A peer that appeared since the last tick learns the pacing before this tick's messages.
        if st.rehello {
            st.hello(&hello_pub);
        }
        let sensed = world.sense();
        let tn = world.time_ns();
        for m in sensed.messages() {
            record(tn, &m);
            publish(&publishers, &m);
        }
        if let Ok(b) = (Clock { clock: Time::from_nanos(tn).unwrap_or_default() }).encode()
            && let Err(e) = clock_pub.put(b)
        {
            tracing::warn!(%e, "publishing the clock failed");
        }
        st.counters.ticks += 1;
        if st.counters.ticks.is_multiple_of(100) {
            send_map_goal(world.time());
        }
        if lockstep {
            let deadline = Instant::now() + secs(opts.step_timeout_s);
            // This tick's command and diagnostics (published together, the diagnostics last).
            let commanded = |st: &State| st.newest_diag_ns.is_some_and(|d| d + SAME_TICK_NS >= tn);
            while !commanded(&st) && st.controllers() == 1 && Instant::now() < deadline {
                st.drain(&rx, &mut world, record, deadline.saturating_duration_since(Instant::now()));
            }
            if !commanded(&st) && st.controllers() == 1 {
                st.counters.command_timeouts += 1;
                tracing::warn!(tick = st.counters.ticks, "the controller did not answer in time");
            }
            // The service's answer to this tick (after its prediction, if any) — if the
            // controller gave it this tick's environment force to answer.
            let env_sent = st.newest_env_diag_ns.is_some_and(|d| d + SAME_TICK_NS >= tn);
            if opts.wait_prediction && env_sent {
                while st.serving() && !st.answered(tn) && Instant::now() < deadline {
                    st.drain(&rx, &mut world, record, deadline.saturating_duration_since(Instant::now()));
                }
                if st.serving() && !st.answered(tn) {
                    st.counters.prediction_timeouts += 1;
                    tracing::warn!(tick = st.counters.ticks, "the predictor service did not answer in time");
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
    st.counters.wire = graph.stats();
    Ok((result, st.counters))
}

#[derive(Default)]
struct State {
    counters: SimLiveCounters,
    pacing: Pacing,
    rate: f64,
    /// This run's id (the lab session's Zenoh id).
    run: String,
    /// The controllers' liveliness tokens alive.
    controllers: BTreeSet<String>,
    /// Liveliness tokens per predictor service name.
    predictors: BTreeMap<String, i64>,
    /// Predictor services that answered a hello for this robot.
    acked_predictors: BTreeSet<String>,
    /// The controller's newest answer.
    controller_ack: Option<SyncAck>,
    hello_seq: u64,
    /// A peer appeared: say hello again before the next tick.
    rehello: bool,
    newest_prediction_ns: Option<u64>,
    newest_status: Option<TickStatus>,
    newest_diag_ns: Option<u64>,
    /// The newest tick whose diagnostics came with an environment force (a tick the
    /// controller answered with a fallback and no force gives the service nothing to
    /// answer, so nobody waits for it).
    newest_env_diag_ns: Option<u64>,
}

impl State {
    /// `stamp_ns` if it is not ahead of the lab's clock `now_ns` by more than a tick
    /// (the lab is the clock: a later stamp is forged); counted otherwise.
    fn not_ahead(&mut self, stamp_ns: i64, now_ns: u64) -> Option<u64> {
        const TICK_NS: u64 = 100_000_000;
        match u64::try_from(stamp_ns) {
            Ok(t) if t <= now_ns.saturating_add(TICK_NS) => Some(t),
            _ => {
                self.counters.future_stamps += 1;
                None
            }
        }
    }

    fn hello(&mut self, publisher: &Outlet) {
        self.hello_seq += 1;
        self.rehello = false;
        let hello = SyncHello { seq: self.hello_seq, pacing: self.pacing, rate: self.rate, run: self.run.clone() };
        match lockstep::encode(&hello) {
            Ok(b) => {
                if let Err(e) = publisher.put(b) {
                    tracing::warn!(%e, "publishing the hello failed");
                }
                self.counters.hellos += 1;
            }
            Err(e) => tracing::warn!(%e, "encoding the hello failed"),
        }
    }

    /// The controllers alive.
    fn controllers(&self) -> usize {
        self.controllers.len()
    }

    /// A predictor service that answered this robot's hello is alive.
    fn serving(&self) -> bool {
        self.acked_predictors.iter().any(|n| self.predictors.get(n).is_some_and(|&c| c > 0))
    }

    /// The controller answered and, if `predictor`, sees a service that answered too.
    fn ready(&self, predictor: bool) -> bool {
        let Some(ack) = &self.controller_ack else { return false };
        if self.controllers() != 1 {
            return false;
        }
        !predictor
            || ack.predictors.iter().any(|n| self.acked_predictors.contains(n) && self.predictors.get(n).is_some_and(|&c| c > 0))
    }

    /// The service answered the tick at `tn` (and its prediction, if it made one, is in).
    fn answered(&self, tn: u64) -> bool {
        tick_answered(self.newest_status.as_ref(), self.newest_prediction_ns, tn)
    }

    /// Handles what has arrived, waiting up to `wait` for the first event.
    ///
    /// Why it is long: one `match` over the lab's events (commands, answers, questions,
    /// tokens appearing and going), each arm a few lines of bookkeeping on the same
    /// episode state.
    fn drain(&mut self, rx: &mpsc::Receiver<Event>, world: &mut World, record: &mut Record<'_>, wait: Duration) {
        let mut next = if wait.is_zero() { rx.try_recv().ok() } else { rx.recv_timeout(wait).ok() };
        while let Some(ev) = next.take() {
            let tn = world.time_ns();
            match ev {
                // Two controllers: follow neither (the base stays stopped).
                Event::Cmd(_) if self.controllers() > 1 => self.counters.commands_refused_two_controllers += 1,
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
                            let s = u64::try_from(p.header.stamp.to_nanos()).unwrap_or(0);
                            self.newest_prediction_ns = Some(self.newest_prediction_ns.unwrap_or(0).max(s));
                            RunMessage::Prediction(p)
                        }),
                        TopicKind::Diagnostics => StringMsg::decode(&b).map(|d| {
                            match pia_msgs::TickDiagnostics::from_json(&d.data) {
                                Ok(v) => {
                                    if let Some(state) = &v.state {
                                        world.record_role(state.role);
                                    }
                                    world.record_tick(v.fallback.is_some());
                                    if let Ok(t) = Time::from_secs_f64(v.t)
                                        && let Some(t) = self.not_ahead(t.to_nanos(), world.time_ns())
                                    {
                                        self.newest_diag_ns = Some(self.newest_diag_ns.unwrap_or(0).max(t));
                                        if v.state.is_some() {
                                            self.newest_env_diag_ns = Some(self.newest_env_diag_ns.unwrap_or(0).max(t));
                                        }
                                    }
                                }
                                Err(_) => self.counters.bad_protocol += 1,
                            }
                            RunMessage::Diagnostics(d)
                        }),
                        TopicKind::EnvForce => pia_msgs::WrenchStamped::decode(&b).map(RunMessage::EnvForce),
                        TopicKind::Goal => pia_msgs::PoseStamped::decode(&b).map(RunMessage::Goal),
                        // The controller's question: the volunteer hears it before the next step.
                        TopicKind::Request => pia_msgs::IntentionRequest::decode(&b).map(|r| {
                            world.hear(&r);
                            RunMessage::Request(r)
                        }),
                        _ => continue,
                    };
                    if let Ok(m) = decoded {
                        record(tn, &m);
                    }
                }
                Event::Ack(b) => match lockstep::decode::<SyncAck>(&b, "hello answer") {
                    Ok(a) => match a.role {
                        PeerRole::Controller => self.controller_ack = Some(a),
                        PeerRole::Predictor => {
                            if self.acked_predictors.contains(&a.name) || self.acked_predictors.len() < MAX_PREDICTOR_NAMES {
                                self.acked_predictors.insert(a.name);
                            } else {
                                self.counters.names_refused += 1;
                            }
                        }
                    },
                    Err(_) => self.counters.bad_protocol += 1,
                },
                Event::Status(b) => match lockstep::decode::<TickStatus>(&b, "tick status") {
                    Ok(s) => {
                        if self.not_ahead(i64::try_from(s.stamp_ns).unwrap_or(i64::MAX), world.time_ns()).is_some() {
                            self.counters.prediction_answers += 1;
                            if self.newest_status.as_ref().is_none_or(|n| s.stamp_ns >= n.stamp_ns) {
                                self.newest_status = Some(s);
                            }
                        }
                    }
                    Err(_) => self.counters.bad_protocol += 1,
                },
                Event::Controller(token, alive) => {
                    let before = self.controllers();
                    if !alive {
                        self.controllers.remove(&token);
                    } else if self.controllers.len() < MAX_CONTROLLER_TOKENS {
                        self.controllers.insert(token);
                    } else if !self.controllers.contains(&token) {
                        self.counters.names_refused += 1;
                    }
                    self.rehello |= alive;
                    let now = self.controllers();
                    self.counters.controllers_max = self.counters.controllers_max.max(now as u64);
                    if now > 1 && before <= 1 {
                        world.stop_base();
                        self.counters.two_controllers_at_s.get_or_insert(world.time());
                        tracing::error!(
                            t = world.time(),
                            controllers = now,
                            "two controllers for one robot: base stopped, following neither"
                        );
                    }
                    if before > 0 && now == 0 {
                        // Its last command must not drive the base until the watchdog.
                        world.stop_base();
                        self.counters.controller_lost += 1;
                        self.counters.controller_lost_at_s.get_or_insert(world.time());
                        tracing::warn!(t = world.time(), "the controller's liveliness is lost: base stopped");
                    }
                }
                Event::Predictor(name, alive) => {
                    if let Some(c) = self.predictors.get_mut(&name) {
                        *c = (*c + if alive { 1 } else { -1 }).max(0);
                    } else if !alive {
                        // The end of a token never seen (or refused): nothing to forget.
                    } else if self.predictors.len() < MAX_PREDICTOR_NAMES {
                        self.predictors.insert(name, 1);
                    } else {
                        self.counters.names_refused += 1;
                    }
                    self.rehello |= alive;
                }
            }
            next = rx.try_recv().ok();
        }
    }
}
