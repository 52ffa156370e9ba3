//! `pia control`: the controller process on Zenoh. Runs the I/O-free
//! [`ControlNode`] (the force model's `Controller::step` with the staleness
//! fallbacks) at 10 Hz on the robot's scan, odometry, wrist force, buttons and
//! the newest fresh prediction; publishes `cmd_vel`, the environment force and
//! goal the predictor needs, and diagnostics.
//!
//! Time: with `sim_time` the node follows `<robot>/clock` (the simulated lab's
//! clock; a tick at each 100 ms boundary the clock crosses), else the system clock
//! (ROS time) with a 10 Hz timer.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use pia_control::{ControlNode, NodeCounters};
use pia_forcemodel::{Pose2, Vec2};
use pia_msgs::{
    ButtonCommand, Clock, ForcePrediction, LaserScan, Odometry, PoseStamped, RosMessage, StringMsg, Time, Twist, WrenchStamped,
};
use serde::{Deserialize, Serialize};
use zenoh::sample::SampleKind;
use zenoh::{Session, Wait};

use crate::LiveError;
use crate::keys::{PREDICTOR_TOKEN_PREFIX, RobotKeys};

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
}

/// The controller's report when it stops.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct ControlReport {
    /// The process's counters.
    pub process: ControlCounters,
    /// The node's counters.
    pub node: NodeCounters,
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
}

impl Default for ControlOptions {
    fn default() -> Self {
        Self { sim_time: false, period_s: 0.1, log_every_s: 10.0 }
    }
}

enum Event {
    Scan(Vec<u8>),
    Odom(Vec<u8>),
    Wrist(Vec<u8>),
    Buttons(Vec<u8>),
    Prediction(Vec<u8>),
    HumanPose(Vec<u8>),
    Clock(Vec<u8>),
    Predictor { alive: bool },
}

/// Runs `node` (its goal set) for one robot until `stop` is set.
///
/// # Errors
/// [`LiveError`] if a key cannot be declared.
pub fn run_controller(
    session: &Session,
    mut node: ControlNode,
    keys: &RobotKeys,
    opts: &ControlOptions,
    stop: &Arc<AtomicBool>,
) -> Result<ControlReport, LiveError> {
    let (tx, rx) = mpsc::channel::<Event>();
    let k = &keys.keys;
    let mut subs = Vec::new();
    type Wrap = fn(Vec<u8>) -> Event;
    let inputs: [(&str, Wrap); 7] = [
        (&k.scan, Event::Scan),
        (&k.odom, Event::Odom),
        (&k.wrist_ft, Event::Wrist),
        (&k.buttons, Event::Buttons),
        (&k.prediction, Event::Prediction),
        (&k.human_pose, Event::HumanPose),
        (&keys.clock, Event::Clock),
    ];
    for (key, wrap) in inputs {
        let tx = tx.clone();
        let sub = session
            .declare_subscriber(key.to_string())
            .callback(move |s| {
                let _ = tx.send(wrap(s.payload().to_bytes().into_owned()));
            })
            .wait()
            .map_err(|e| LiveError::Zenoh(format!("subscribing {key}: {e}")))?;
        subs.push(sub);
    }
    let ltx = tx.clone();
    let predictor_expr = format!("{PREDICTOR_TOKEN_PREFIX}/**");
    let _live = session
        .liveliness()
        .declare_subscriber(&predictor_expr)
        .history(true)
        .callback(move |s| {
            let _ = ltx.send(Event::Predictor { alive: s.kind() == SampleKind::Put });
        })
        .wait()
        .map_err(|e| LiveError::Zenoh(format!("liveliness {predictor_expr}: {e}")))?;
    let token_key = keys.controller_token();
    let _token = session
        .liveliness()
        .declare_token(&token_key)
        .wait()
        .map_err(|e| LiveError::Zenoh(format!("liveliness {token_key}: {e}")))?;
    let publisher = |key: &str| {
        session.declare_publisher(key.to_string()).wait().map_err(|e| LiveError::Zenoh(format!("publisher {key}: {e}")))
    };
    let pub_cmd = publisher(&k.cmd_vel)?;
    let pub_env = publisher(&k.env_force)?;
    let pub_goal = publisher(&k.goal)?;
    let pub_diag = publisher(&k.diagnostics)?;
    // The predictor is alive only while some service's token is present.
    let mut alive_tokens: i64 = 0;
    node.set_predictor_alive(false);
    let mut counters = ControlCounters::default();
    let period = opts.period_s.max(1e-3);
    let mut next_tick: Option<f64> = None;
    let wall_start = Instant::now();
    let mut last_log = Instant::now();
    let goal = node.goal().unwrap_or_else(Vec2::zeros);
    tracing::info!(robot = %keys.robot, sim_time = opts.sim_time, token = %token_key, "controller up");
    while !stop.load(Ordering::Relaxed) {
        // In wall time, wait at most until the next tick.
        let wait = if opts.sim_time {
            Duration::from_millis(50)
        } else {
            let now = wall_start.elapsed().as_secs_f64();
            let due = next_tick.unwrap_or(now);
            Duration::from_micros(((due - now).max(0.0) * 1e6) as u64)
        };
        let mut tick_at: Option<f64> = None;
        match rx.recv_timeout(wait) {
            Ok(ev) => {
                let mut handle = |ev: Event, tick_at: &mut Option<f64>| match ev {
                    Event::Scan(b) => feed(&mut counters, LaserScan::decode(&b), |m| node.on_scan(&m)),
                    Event::Odom(b) => feed(&mut counters, Odometry::decode(&b), |m| node.on_odom(&m)),
                    Event::Wrist(b) => feed(&mut counters, WrenchStamped::decode(&b), |m| node.on_wrench(&m)),
                    Event::Buttons(b) => feed(&mut counters, ButtonCommand::decode(&b), |m| node.on_button(&m)),
                    Event::Prediction(b) => feed(&mut counters, ForcePrediction::decode(&b), |m| node.on_prediction(&m)),
                    Event::HumanPose(b) => feed(&mut counters, PoseStamped::decode(&b), |m| node.on_human_pose(&m)),
                    Event::Clock(b) => match Clock::decode(&b) {
                        Ok(c) if opts.sim_time => {
                            let t = c.clock.to_secs_f64();
                            if t.is_finite() {
                                let due = next_tick.unwrap_or(t);
                                if t + 1e-9 >= due {
                                    // On the tick grid exactly as the in-process run computes it
                                    // (k · period), so both make the same time comparisons.
                                    *tick_at = Some((t / period).round() * period);
                                    next_tick = Some(((t + 1e-9) / period).floor() * period + period);
                                }
                            }
                        }
                        Ok(_) => {}
                        Err(_) => counters.bad_cdr += 1,
                    },
                    Event::Predictor { alive } => {
                        alive_tokens += if alive { 1 } else { -1 };
                        alive_tokens = alive_tokens.max(0);
                        if !alive {
                            counters.predictor_lost += 1;
                            tracing::warn!("predictor liveliness lost");
                        }
                        node.set_predictor_alive(alive_tokens > 0);
                    }
                };
                handle(ev, &mut tick_at);
                while let Ok(ev) = rx.try_recv() {
                    handle(ev, &mut tick_at);
                }
            }
            Err(mpsc::RecvTimeoutError::Timeout) => {}
            Err(mpsc::RecvTimeoutError::Disconnected) => break,
        }
        if !opts.sim_time {
            let now = wall_start.elapsed().as_secs_f64();
            let due = *next_tick.get_or_insert(now);
            if now + 1e-6 >= due {
                tick_at = Some(Time::now().map(|t| t.to_secs_f64()).unwrap_or(0.0));
                // Keep the 10 Hz grid; a late tick does not make the next one early.
                next_tick = Some((due + period).max(now));
            }
        }
        let Some(now) = tick_at else { continue };
        let out = node.tick(now);
        counters.ticks += 1;
        if let Some(f) = &out.fallback {
            counters.fallback_ticks += 1;
            if counters.fallback_ticks <= 5 || counters.fallback_ticks.is_multiple_of(100) {
                tracing::warn!(?f, "fallback");
            }
        }
        let stamp = Time::from_secs_f64(now).unwrap_or_default();
        let mut put = |p: &zenoh::pubsub::Publisher<'_>, bytes: Result<Vec<u8>, pia_msgs::CdrError>| {
            let sent = bytes.map_err(|e| e.to_string()).and_then(|b| p.put(b).wait().map_err(|e| e.to_string()));
            if sent.is_err() {
                counters.publish_errors += 1;
            }
        };
        put(&pub_cmd, out.twist.encode());
        if let Some(d) = &out.diagnostics {
            let env = pia_sim::env_force_msg(d, now);
            put(&pub_env, env.encode());
            let mut g = pia_sim::pose_stamped(&Pose2::new(goal.x, goal.y, 0.0), now);
            g.header.stamp = stamp;
            put(&pub_goal, g.encode());
            let text = pia_sim::diagnostics_json(d, out.fallback.as_ref(), out.hint);
            put(&pub_diag, StringMsg { data: text }.encode());
        } else {
            let text = serde_json::json!({ "fallback": out.fallback, "cmd": [0.0, 0.0] }).to_string();
            put(&pub_diag, StringMsg { data: text }.encode());
        }
        if opts.log_every_s > 0.0 && last_log.elapsed().as_secs_f64() >= opts.log_every_s {
            tracing::info!(?counters, node = ?node.counters(), "controller");
            last_log = Instant::now();
        }
    }
    // Leave the base stopped.
    if let Ok(b) = Twist::default().encode() {
        let _ = pub_cmd.put(b).wait();
    }
    let report = ControlReport { process: counters, node: node.counters() };
    tracing::info!(?report, "controller stopped");
    Ok(report)
}

fn feed<M>(
    counters: &mut ControlCounters,
    decoded: Result<M, pia_msgs::CdrError>,
    apply: impl FnOnce(M) -> Result<(), pia_control::NodeError>,
) {
    match decoded {
        Ok(m) => {
            if let Err(e) = apply(m) {
                counters.refused += 1;
                if counters.refused <= 20 || counters.refused.is_multiple_of(100) {
                    tracing::warn!(%e, "input refused");
                }
            }
        }
        Err(e) => {
            counters.bad_cdr += 1;
            if counters.bad_cdr <= 20 || counters.bad_cdr.is_multiple_of(100) {
                tracing::warn!(%e, "payload does not decode");
            }
        }
    }
}
