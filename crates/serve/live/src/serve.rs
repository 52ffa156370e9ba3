//! `pia serve`: the predictor service on Zenoh. Subscribes to every robot's
//! inputs, feeds them to the I/O-free [`pia_inference::Service`], and publishes
//! `pia_msgs/ForcePrediction` on `<robot>/pia/prediction`. Robots whose frames
//! complete in the same pass are predicted in one batch.
//!
//! A robot whose lab says hello in lock-step ([`crate::lockstep`]) is answered:
//! the service acknowledges the hello, closes each of its ticks on its clock (no
//! wall-time wait), and publishes a [`TickStatus`] after every tick's prediction or
//! its absence, so the lab and the controller know when the tick is complete.

use std::collections::{BTreeMap, BTreeSet};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use pia_inference::{InputKind, MAX_INPUT_BYTES, Service, ServiceCounters};
use pia_msgs::rmw::Qos;
use pia_msgs::{Clock, ForcePrediction, KeyStyle, MessageSchema, RosMessage, Topics};
use serde::{Deserialize, Serialize};
use zenoh::qos::CongestionControl;
use zenoh::query::Query;
use zenoh::{Session, Wait};

use crate::LiveError;
use crate::fleet::{Farewell, Handover, Membership};
use crate::keys::member_of;
use crate::keys::{
    CLOCK_SUFFIX, FAREWELL_PREFIX, PREDICT_QUERY_KEY, PREDICTION_STATUS_SUFFIX, PREDICTOR_TOKEN_PREFIX, SYNC_ACK_SUFFIX,
    SYNC_SUFFIX,
};
use crate::lockstep::{self, Pacing, PeerRole, SyncAck, SyncHello, TickStatus};
use crate::presence::{Graph, Outlet};
mod watchdog;
pub use watchdog::STALL_LIMIT;
use watchdog::Watchdog;

/// What the service serves.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ServeOptions {
    /// The robots to serve; empty: discover every robot by key (`<robot>/scan`, one key chunk per robot name).
    pub robots: Vec<String>,
    /// Topic names (the keys are `<robot>/<topic without its leading />`).
    pub topics: Topics,
    /// The service's name (its liveliness token is `pia/predictor/<name>/<zid>`, the zid its session's).
    pub name: String,
    /// Log the counters every this many seconds (0: never).
    pub log_every_s: f64,
    /// How the robots' topics appear as keys (zenoh-bridge-ros2dds or rmw_zenoh).
    pub style: KeyStyle,
    /// How long a hand-over waits, after a service's token went, for its farewell (what
    /// it answered last) before it gives up on it [s] ([`crate::fleet::HANDOVER_GRACE`]:
    /// 0.02 s, a LAN's; more over a WAN or several routers).
    pub handover_grace_s: f64,
}

impl Default for ServeOptions {
    fn default() -> Self {
        Self {
            robots: Vec::new(),
            topics: Topics::default(),
            name: "default".into(),
            log_every_s: 10.0,
            style: KeyStyle::Bridge,
            handover_grace_s: crate::fleet::HANDOVER_GRACE.as_secs_f64(),
        }
    }
}

/// The largest farewell read [bytes] (about 30 bytes per robot served).
const MAX_FAREWELL_BYTES: usize = 1 << 20;

/// The most robots whose subscriptions the service announces on the ROS 2 graph
/// (rmw_zenoh): invented robot names cannot grow its tokens.
const MAX_ANNOUNCED_ROBOTS: usize = 256;

/// The inputs the service subscribes to per robot, those of `kinds` (what its model
/// reads, [`Service::input_kinds`]): kind, topic, ROS type.
fn inputs<'a>(t: &'a Topics, kinds: &[InputKind]) -> Vec<(InputKind, &'a str, &'static MessageSchema)> {
    kinds
        .iter()
        .map(|&kind| match kind.topic_kind() {
            Some(topic) => (kind, topic.topic(t), topic.schema()),
            None => (kind, CLOCK_SUFFIX, &<Clock as RosMessage>::SCHEMA),
        })
        .collect()
}

/// `/robot/topic`, the fully qualified name.
fn full(robot: &str, topic: &str) -> String {
    format!("/{}/{}", robot.trim_matches('/'), topic.trim_start_matches('/'))
}

/// How long a tick of a robot in real time waits for a sensor message that has not
/// come yet (a lock-step robot's ticks close on its clock instead).
const PENDING_WAIT: Duration = Duration::from_millis(60);

/// The longest one pass of the service loop gathers inputs before it predicts the
/// robots that are due (their batch), however much more is waiting.
const MAX_PASS: Duration = Duration::from_millis(2);

/// How long a real-time robot's input may have waited in the queue for its tick still
/// to be predicted: a period (10 Hz).
const SHED_AFTER: Duration = Duration::from_millis(100);

/// The most payload bytes waiting between the transport's callbacks and the service
/// loop; a flood beyond it is dropped at the callback (counted), so no peer can make
/// the service's memory grow without bound.
const MAX_QUEUED_BYTES: usize = 64 << 20;

/// The largest `pia/predict` query payload taken [bytes] (a full window of 20 frames
/// with every cell occupied is about 150 kB of JSON).
pub const MAX_QUERY_BYTES: usize = 1 << 20;

/// What waits in the queue, shared with the callbacks.
#[derive(Default)]
struct Queue {
    bytes: std::sync::atomic::AtomicUsize,
    dropped: std::sync::atomic::AtomicU64,
}

impl Queue {
    /// Reserves room for `n` bytes; false (and counted) when the queue is full.
    fn reserve(&self, n: usize) -> bool {
        if self.bytes.fetch_add(n, Ordering::Relaxed) + n > MAX_QUEUED_BYTES {
            self.bytes.fetch_sub(n, Ordering::Relaxed);
            self.dropped.fetch_add(1, Ordering::Relaxed);
            return false;
        }
        true
    }

    fn release(&self, n: usize) {
        self.bytes.fetch_sub(n, Ordering::Relaxed);
    }
}

enum Event {
    Input {
        robot: String,
        kind: InputKind,
        payload: Vec<u8>,
        /// When the transport handed it over.
        at: Instant,
    },
    /// A service's token appeared or went (`<name>/<zid>`).
    Member {
        member: String,
        alive: bool,
    },
    Oversize {
        robot: String,
        kind: InputKind,
        bytes: usize,
    },
    Hello {
        robot: String,
        payload: Vec<u8>,
    },
    Query(Query),
    /// A stopping service's farewell (`<name>/<zid>`).
    Farewell {
        member: String,
        farewell: crate::fleet::Farewell,
    },
}

/// Per-robot publishers: predictions and tick answers; and the robot's input keys,
/// declared so that the routing tables hold them (a key no table holds is matched
/// against every declaration for every message: measured, 300 robots spent a third
/// of a core there and missed 97 % of their ticks).
#[derive(Default)]
struct Outputs {
    prediction: BTreeMap<String, Outlet>,
    status: BTreeMap<String, Outlet>,
    inputs: BTreeMap<String, Vec<zenoh::key_expr::KeyExpr<'static>>>,
}

/// Declares `robot`'s input keys once (see [`Outputs`]); a key that cannot be declared
/// is left to Zenoh's matching, which still delivers it.
fn declare_inputs(session: &Session, out: &mut Outputs, robot: &str, opts: &ServeOptions, kinds: &[InputKind]) {
    if out.inputs.contains_key(robot) {
        return;
    }
    let mut keys = Vec::new();
    for (_, topic, schema) in inputs(&opts.topics, kinds) {
        let Ok(key) = opts.style.key(Some(robot), topic, Some(schema)) else { continue };
        match session.declare_keyexpr(key).wait() {
            Ok(k) => keys.push(k),
            Err(e) => tracing::debug!(%robot, %e, "declaring an input key failed"),
        }
    }
    out.inputs.insert(robot.to_owned(), keys);
}

/// Runs the service until `stop` is set; returns its counters.
///
/// # Errors
/// [`LiveError`] if a key cannot be declared or the model fails.
///
/// Why it is long: the service's event loop: its subscriptions, queryable, token and
/// publishers must live as long as the loop, and each pass (drain for at most 2 ms,
/// frame, predict, publish, the fleet's settling and hand-over) reads one per-robot
/// state; each event's work is in `publish`, `answer_hello`, `housekeeping` and
/// `answer_query`.
pub fn run_service(
    session: &Session,
    mut service: Service,
    opts: &ServeOptions,
    stop: &Arc<AtomicBool>,
) -> Result<ServiceCounters, LiveError> {
    let (tx, rx) = mpsc::channel::<Event>();
    let queue = Arc::new(Queue::default());
    let mut subscribers = Vec::new();
    let graph = Graph::new(session, opts.style, "/", "pia_predictor")?;
    let mut announced = BTreeSet::new();
    // What the model reads: a model with the partner's or the plan's inputs adds their topics.
    let kinds = service.input_kinds();
    for r in &opts.robots {
        announce(&graph, &mut announced, r, opts, &kinds);
    }
    // Every robot (`*`: one key chunk) or the ones asked for; the pattern reads the robot back.
    let exprs_of = |topic: &str, schema: Option<&MessageSchema>| -> Result<(pia_msgs::RobotPattern, Vec<String>), LiveError> {
        let pattern = opts.style.any_robot(topic, schema)?;
        let exprs: Vec<String> = if opts.robots.is_empty() {
            vec![pattern.expr.clone()]
        } else {
            opts.robots.iter().map(|r| opts.style.key(Some(r), topic, schema)).collect::<Result<_, _>>()?
        };
        Ok((pattern, exprs))
    };
    for (kind, topic, schema) in inputs(&opts.topics, &kinds) {
        let (pattern, exprs) = exprs_of(topic, Some(schema))?;
        for expr in exprs {
            let tx = tx.clone();
            let pattern = pattern.clone();
            let queue = Arc::clone(&queue);
            // One subscription for many robots: their tokens are declared per robot (`announce`).
            let inlet = graph.inlet();
            let sub = session
                .declare_subscriber(expr.clone())
                .callback(move |sample| {
                    let Some(robot) = pattern.robot_of(sample.key_expr().as_str()) else { return };
                    inlet.check(&sample);
                    let bytes = sample.payload().len();
                    // Refused unread: neither copied nor queued.
                    if bytes > MAX_INPUT_BYTES {
                        let _ = tx.send(Event::Oversize { robot, kind, bytes });
                    } else if queue.reserve(bytes) {
                        let payload = sample.payload().to_bytes().into_owned();
                        let _ = tx.send(Event::Input { robot, kind, payload, at: Instant::now() });
                    }
                })
                .wait()
                .map_err(|e| LiveError::zenoh(format!("subscribing {expr}"), e))?;
            subscribers.push(sub);
        }
    }
    let qtx = tx.clone();
    let _queryable = session
        .declare_queryable(PREDICT_QUERY_KEY)
        .callback(move |q| {
            let _ = qtx.send(Event::Query(q));
        })
        .wait()
        .map_err(|e| LiveError::zenoh(format!("declaring {PREDICT_QUERY_KEY}"), e))?;
    // The hello last: a lab that is answered knows every subscription above reached it.
    let (hello_pattern, hello_exprs) = exprs_of(SYNC_SUFFIX, None)?;
    for expr in hello_exprs {
        let tx = tx.clone();
        let pattern = hello_pattern.clone();
        let sub = session
            .declare_subscriber(expr.clone())
            .callback(move |sample| {
                if let Some(robot) = pattern.robot_of(sample.key_expr().as_str()) {
                    let _ = tx.send(Event::Hello { robot, payload: sample.payload().to_bytes().into_owned() });
                }
            })
            .wait()
            .map_err(|e| LiveError::zenoh(format!("subscribing {expr}"), e))?;
        subscribers.push(sub);
    }
    // The other services' farewells: what each answered last as it stopped.
    let ftx = tx.clone();
    let _farewells = session
        .declare_subscriber(format!("{FAREWELL_PREFIX}/**"))
        .allowed_origin(zenoh::sample::Locality::Remote)
        .callback(move |sample| {
            let Some(member) = sample.key_expr().as_str().strip_prefix(FAREWELL_PREFIX).and_then(|m| m.strip_prefix('/')) else {
                return;
            };
            // A farewell too large or that does not parse hands nothing over (no tick is then predicted twice).
            if sample.payload().len() > MAX_FAREWELL_BYTES {
                return;
            }
            match serde_json::from_slice::<Farewell>(&sample.payload().to_bytes()) {
                Ok(farewell) => {
                    let _ = ftx.send(Event::Farewell { member: member.to_owned(), farewell });
                }
                Err(e) => tracing::warn!(%member, %e, "a farewell that is not one: ignored"),
            }
        })
        .wait()
        .map_err(|e| LiveError::zenoh("watching the other services' farewells", e))?;
    // The fleet: every service's token, this one's under its own Zenoh identity.
    let me = format!("{}/{}", opts.name, session.zid());
    // Settling for a window's span: a new member's windows are full when it starts.
    let mut fleet = Membership::new(me.clone()).with_settle(service.window_span().max(crate::fleet::MARGIN));
    let mtx = tx.clone();
    let _members = session
        .liveliness()
        .declare_subscriber(format!("{PREDICTOR_TOKEN_PREFIX}/**"))
        .history(true)
        .callback(move |s| {
            if let Some(member) = member_of(s.key_expr().as_str()) {
                let _ = mtx.send(Event::Member { member, alive: s.kind() == zenoh::sample::SampleKind::Put });
            }
        })
        .wait()
        .map_err(|e| LiveError::zenoh("watching the other services", e))?;
    let token_key = format!("{PREDICTOR_TOKEN_PREFIX}/{me}");
    let watchdog = Watchdog::start(session, &token_key)?;
    fleet.join(Instant::now());
    tracing::info!(model = service.model_id(), token = %token_key, "predictor service up");
    let mut out = Outputs::default();
    let mut last_log = Instant::now();
    let mut last_forget = Instant::now();
    let mut errors_logged: u64 = 0;
    let grace = Duration::try_from_secs_f64(opts.handover_grace_s).unwrap_or(crate::fleet::HANDOVER_GRACE);
    let mut handover = Handover::with_grace(grace.min(Duration::from_secs(1)));
    while !stop.load(Ordering::Relaxed) {
        // A token given up (the loop stalled, or the session lost its links) took this
        // service out of the fleet; declared again, it is a new member, which serves
        // nothing until settled.
        match watchdog.beat() {
            Some(true) => {
                fleet.withdraw();
                fleet.join(Instant::now());
                tracing::warn!("the service rejoined the fleet");
            }
            Some(false) => fleet.withdraw(),
            None => {}
        }
        // A real-time robot's tick waiting for a late sensor message is assembled after PENDING_WAIT with what there is.
        let wait = if service.has_pending() { PENDING_WAIT } else { Duration::from_millis(50) };
        let wait = handover.wait(Instant::now()).map_or(wait, |w| w.min(wait));
        let mut due: BTreeSet<String> = BTreeSet::new();
        let first = match rx.recv_timeout(wait) {
            Ok(e) => Some(e),
            Err(mpsc::RecvTimeoutError::Timeout) => None,
            Err(mpsc::RecvTimeoutError::Disconnected) => break,
        };
        // Drain what is waiting, so robots due together share one forward pass; a pass
        // ends after MAX_PASS even if more keeps coming (under load the queue is never
        // empty, and the robots already due would wait for the next lull).
        for e in pass(&rx, first, MAX_PASS) {
            match e {
                Event::Oversize { robot, kind, bytes } => {
                    let err = service.refuse_oversize(&robot, kind, bytes);
                    errors_logged += 1;
                    if errors_logged <= 20 || errors_logged.is_multiple_of(100) {
                        tracing::warn!(%err, "input dropped");
                    }
                }
                Event::Member { member, alive } => {
                    if !alive && member != fleet.me() {
                        // The ticks framed so far in this pass are published while the leaving
                        // member still counts: those of its robots are left to it, and answered
                        // here only through the hand-over's grace and check.
                        publish_now(&graph, &mut service, &mut due, opts, &mut out, (&fleet, &watchdog, &mut handover))?;
                        handover.member_left(&member, Instant::now());
                    }
                    fleet.saw(&member, alive, Instant::now());
                }
                Event::Farewell { member, farewell } => handover.farewell(&member, farewell),
                Event::Input { robot, kind, payload, at } => {
                    queue.release(payload.len());
                    // Another pair of services' robot (a lock-step lab's robot is every
                    // answering service's): not kept.
                    if !service.is_lockstep(&robot) && !fleet.keeps(&robot, Instant::now()) {
                        service.count_not_kept();
                        continue;
                    }
                    declare_inputs(session, &mut out, &robot, opts, &kinds);
                    // A robot's next tick in the same pass: predict the one due before its window
                    // moves on, so every tick gets its prediction.
                    if kind == InputKind::EnvForce && due.contains(&robot) {
                        publish_now(&graph, &mut service, &mut due, opts, &mut out, (&fleet, &watchdog, &mut handover))?;
                    }
                    // Decoded by the one decoder every transport and reader calls.
                    let taken = service.on_payload(&robot, kind, &payload);
                    match taken {
                        // A real-time robot's tick whose input waited past a period: the
                        // service is behind and the robot's next tick is already queued.
                        // Its frame is in the window; its prediction would come too late
                        // to matter, and skipping it is how a backlog drains.
                        Ok(true) if at.elapsed() > SHED_AFTER && !service.is_lockstep(&robot) => {
                            // Another member's robot, kept for a hand-over: its server answers it.
                            let now = Instant::now();
                            service.count_shed(fleet.owner(&robot, now).is_some() && !fleet.owns(&robot, now))
                        }
                        Ok(true) => {
                            due.insert(robot);
                        }
                        Ok(false) => {}
                        Err(err) => {
                            errors_logged += 1;
                            // Every refusal is counted; the first ones and then every 100th are logged.
                            if errors_logged <= 20 || errors_logged.is_multiple_of(100) {
                                tracing::warn!(%err, "input dropped");
                            }
                        }
                    }
                }
                Event::Hello { robot, payload } => {
                    announce(&graph, &mut announced, &robot, opts, &kinds);
                    answer_hello(&graph, &mut service, &robot, &payload, opts);
                }
                Event::Query(q) => answer_query(&mut service, &q),
            }
        }
        due.extend(service.flush_pending(PENDING_WAIT));
        // A server stopped: the newest tick of each robot it handed here, if it had not answered it.
        let now = Instant::now();
        let handed: BTreeSet<String> = handover
            .take_due(
                now,
                SHED_AFTER,
                |r| !service.is_lockstep(r) && fleet.owns(r, now),
                |r| service.newest_frame(r).map(|f| f.stamp_ns),
            )
            .into_iter()
            .collect();
        due.extend(handed.iter().cloned());
        // Also answers the ticks resolved without a frame.
        let due: Vec<String> = due.into_iter().collect();
        publish(&graph, &mut service, &due, opts, &mut out, (&fleet, &watchdog, &mut handover, &handed))?;
        service.count_queue_drops(queue.dropped.swap(0, Ordering::Relaxed));
        if housekeeping(&mut service, &mut last_forget, &mut last_log, opts, &mut out) {
            // Robots forgotten or evicted are no longer left to anyone.
            handover.retain(|r| service.newest_frame(r).is_some());
        }
    }
    service.count_queue_drops(queue.dropped.swap(0, Ordering::Relaxed));
    // Its last answers, before its token goes (when this returns): its runner-ups answer
    // the ticks it took in and never answered.
    if fleet.is_joined() {
        match serde_json::to_vec(&handover.own_farewell()) {
            Ok(bytes) => {
                if let Err(e) = session.put(format!("{FAREWELL_PREFIX}/{me}"), bytes).wait() {
                    tracing::warn!(%e, "saying farewell failed: the fleet's hand-over may lose a tick");
                }
            }
            Err(e) => tracing::warn!(%e, "encoding the farewell failed"),
        }
    }
    let c = service.counters();
    tracing::info!(?c, "predictor service stopped");
    Ok(c)
}

/// The events of one pass of the service loop: `first`, then those waiting, until none
/// is or `budget` has passed since the pass began.
fn pass<T>(rx: &mpsc::Receiver<T>, first: Option<T>, budget: Duration) -> impl Iterator<Item = T> + '_ {
    let start = Instant::now();
    let more = first.is_some();
    first.into_iter().chain(std::iter::from_fn(move || if more && start.elapsed() < budget { rx.try_recv().ok() } else { None }))
}

/// A robot's publisher on `key`, declared on first use. A lock-step robot's block
/// rather than drop under congestion: its lab waits for every answer.
fn publisher<'a>(
    graph: &Graph,
    map: &'a mut BTreeMap<String, Outlet>,
    robot: &str,
    topic: &str,
    schema: Option<&'static MessageSchema>,
    lockstep: bool,
) -> Option<&'a Outlet> {
    if !map.contains_key(robot) {
        let key = match graph.style().key(Some(robot), topic, schema) {
            Ok(k) => k,
            Err(e) => {
                tracing::warn!(%robot, %e, "no key for robot");
                return None;
            }
        };
        let cc = if lockstep { CongestionControl::Block } else { CongestionControl::Drop };
        match graph.publisher(&key, schema.map(|s| (full(robot, topic), s)), Qos::DEFAULT, cc) {
            Ok(p) => {
                map.insert(robot.to_string(), p);
            }
            Err(e) => {
                tracing::warn!(%robot, %key, %e, "declaring a publisher failed");
                return None;
            }
        }
    }
    map.get(robot)
}

/// Announces on the ROS 2 graph (rmw_zenoh) the service's subscriptions for `robot`, once.
fn announce(graph: &Graph, announced: &mut BTreeSet<String>, robot: &str, opts: &ServeOptions, kinds: &[InputKind]) {
    if graph.style() == KeyStyle::Bridge || announced.contains(robot) || announced.len() >= MAX_ANNOUNCED_ROBOTS {
        return;
    }
    announced.insert(robot.to_owned());
    for (_, topic, schema) in inputs(&opts.topics, kinds) {
        if let Err(e) = graph.subscribed(Some((full(robot, topic), schema)), Qos::DEFAULT) {
            tracing::warn!(%robot, %e, "announcing a subscription failed");
        }
    }
}

/// Predicts `due` in one batch and publishes each robot's prediction, then the
/// answer of every tick resolved so far (lock-step robots only), each after its prediction.
fn publish(
    graph: &Graph,
    service: &mut Service,
    due: &[String],
    opts: &ServeOptions,
    out: &mut Outputs,
    (fleet, watchdog, handover, handed): (&Membership, &Watchdog, &mut Handover, &BTreeSet<String>),
) -> Result<(), LiveError> {
    let mut predicted: BTreeSet<(String, u64)> = BTreeSet::new();
    // A robot whose window is kept warm for a hand-over (this service is its runner-up)
    // is framed, not predicted: left to its server, unless that server goes first.
    let now = Instant::now();
    let (mine, left): (Vec<String>, Vec<String>) =
        due.iter().cloned().partition(|r| service.is_lockstep(r) || fleet.owns(r, now));
    for r in &left {
        if let (Some(f), Some(server)) = (service.newest_frame(r), fleet.owner(r, now)) {
            handover.left_to_server(r, f.stamp_ns, server, now);
        }
    }
    let preds = if mine.is_empty() { Vec::new() } else { service.predict(&mine)? };
    for (robot, msg) in preds {
        predicted.insert((robot.clone(), u64::try_from(msg.header.stamp.to_nanos()).unwrap_or(0)));
        let lockstep = service.is_lockstep(&robot);
        // Checked right before the put: a robot handed to another service meanwhile
        // gets no second prediction for its tick from this one.
        if !lockstep && (watchdog.gave_up() || !fleet.owns(&robot, Instant::now())) {
            continue;
        }
        let schema = Some(&<ForcePrediction as RosMessage>::SCHEMA);
        let Some(p) = publisher(graph, &mut out.prediction, &robot, &opts.topics.prediction, schema, lockstep) else { continue };
        let bytes = msg.encode().map_err(|e| LiveError::Encode { what: "a prediction", source: e })?;
        match p.put(bytes) {
            Err(e) => tracing::warn!(%robot, %e, "publishing a prediction failed"),
            Ok(()) => {
                if let Ok(stamp) = u64::try_from(msg.header.stamp.to_nanos()) {
                    handover.answered_here(&robot, stamp);
                }
                if handed.contains(&robot) {
                    tracing::debug!(%robot, "hand-over: the tick its stopping service left, predicted");
                    service.count_handed_over(1);
                }
            }
        }
    }
    for r in service.take_resolved() {
        if !service.is_lockstep(&r.robot) {
            continue;
        }
        let was_predicted = r.frame && predicted.contains(&(r.robot.clone(), r.stamp_ns));
        let reason = match (&r.reason, was_predicted) {
            (_, true) => None,
            (Some(why), false) => Some(why.clone()),
            (None, false) => Some("the window is not full yet".into()),
        };
        let status = TickStatus { stamp_ns: r.stamp_ns, predicted: was_predicted, reason, service: opts.name.clone() };
        let Some(p) = publisher(graph, &mut out.status, &r.robot, PREDICTION_STATUS_SUFFIX, None, true) else { continue };
        match lockstep::encode(&status) {
            Ok(bytes) => {
                if let Err(e) = p.put(bytes) {
                    tracing::warn!(robot = %r.robot, %e, "publishing a tick status failed");
                }
            }
            Err(e) => tracing::warn!(%e, "encoding a tick status failed"),
        }
    }
    Ok(())
}

/// Publishes the robots framed so far in this pass ([`publish`]) and empties `due`:
/// before a robot's next tick moves its window on, or before a member stops counting.
fn publish_now(
    graph: &Graph,
    service: &mut Service,
    due: &mut BTreeSet<String>,
    opts: &ServeOptions,
    out: &mut Outputs,
    (fleet, watchdog, handover): (&Membership, &Watchdog, &mut Handover),
) -> Result<(), LiveError> {
    let batch: Vec<String> = std::mem::take(due).into_iter().collect();
    publish(graph, service, &batch, opts, out, (fleet, watchdog, handover, &BTreeSet::new()))
}

/// A lab's hello: the robot's pacing noted, the hello acknowledged.
fn answer_hello(graph: &Graph, service: &mut Service, robot: &str, payload: &[u8], opts: &ServeOptions) {
    let hello = match lockstep::decode::<SyncHello>(payload, "hello") {
        Ok(h) => h,
        Err(e) => {
            tracing::warn!(%robot, %e, "hello refused");
            return;
        }
    };
    if let Err(e) = service.begin_run(robot, &hello.run, hello.pacing == Pacing::Lockstep) {
        tracing::warn!(%robot, %e, "hello refused");
        return;
    }
    let ack = SyncAck { seq: hello.seq, role: PeerRole::Predictor, name: opts.name.clone(), predictors: Vec::new() };
    let key = match graph.style().key(Some(robot), SYNC_ACK_SUFFIX, None) {
        Ok(k) => k,
        Err(e) => {
            tracing::warn!(%robot, %e, "no key to answer the hello on");
            return;
        }
    };
    let sent = lockstep::encode(&ack)
        .map_err(|e| e.to_string())
        .and_then(|b| graph.session().put(key, b).congestion_control(CongestionControl::Block).wait().map_err(|e| e.to_string()));
    if let Err(e) = sent {
        tracing::warn!(%robot, %e, "answering a hello failed");
    }
}

/// Forgets the robots gone quiet (once a second; returns whether it looked) and logs
/// the counters.
fn housekeeping(
    service: &mut Service,
    last_forget: &mut Instant,
    last_log: &mut Instant,
    opts: &ServeOptions,
    out: &mut Outputs,
) -> bool {
    let looked = last_forget.elapsed() >= Duration::from_secs(1);
    if looked {
        for r in &service.forget_quiet() {
            tracing::info!(robot = %r, "robot went quiet: forgotten");
            out.prediction.remove(r);
            out.status.remove(r);
            out.inputs.remove(r);
        }
        *last_forget = Instant::now();
    }
    if opts.log_every_s > 0.0 && last_log.elapsed().as_secs_f64() >= opts.log_every_s {
        tracing::info!(counters = ?service.counters(), robots = service.robots().len(), "predictor service");
        *last_log = Instant::now();
    }
    looked
}

/// A query on `pia/predict`: a JSON window (`{"frames": [{"occupied": [...], "scalars": [12]}, ... 20]}`, the scalars in the window contract's order)
/// answered with the `pia_msgs/ForcePrediction` CDR bytes, or an error reply in text.
fn answer_query(service: &mut Service, q: &Query) {
    let size = q.payload().map_or(0, |p| p.len());
    if size > MAX_QUERY_BYTES {
        let reason = format!("the query's payload is {size} bytes, over the {MAX_QUERY_BYTES}-byte limit; refused unread");
        tracing::warn!(%reason, "query refused");
        if let Err(e) = q.reply_err(reason).wait() {
            tracing::warn!(%e, "answering a query failed");
        }
        return;
    }
    let body = q.payload().map(|p| p.to_bytes().into_owned()).unwrap_or_default();
    let result = service.answer_query(&body).map_err(|e| e.to_string()).and_then(|p| p.encode().map_err(|e| e.to_string()));
    let sent = match result {
        Ok(bytes) => q.reply(q.key_expr().clone(), bytes).wait(),
        Err(reason) => {
            tracing::warn!(%reason, "query refused");
            q.reply_err(reason).wait()
        }
    };
    if let Err(e) = sent {
        tracing::warn!(%e, "answering a query failed");
    }
}

#[cfg(test)]
mod tests;
#[cfg(test)]
mod watchdog_tests;
