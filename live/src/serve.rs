//! `pia serve`: the predictor service on Zenoh. Subscribes to every robot's
//! inputs, feeds them to the I/O-free [`pia_inference::Service`], and publishes
//! `pia_msgs/ForcePrediction` on `<robot>/pia/prediction`. Robots whose frames
//! complete in the same pass are predicted in one batch.

use std::collections::{BTreeMap, BTreeSet};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use pia_inference::{InputKind, Service, ServiceCounters, WindowFrame};
use pia_msgs::{RosMessage, Topics, topic_to_key};
use serde::{Deserialize, Serialize};
use zenoh::query::Query;
use zenoh::{Session, Wait};

use crate::LiveError;
use crate::keys::{PREDICT_QUERY_KEY, PREDICTOR_TOKEN_PREFIX, robot_of};

/// What the service serves.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ServeOptions {
    /// The robots to serve; empty: discover every robot by key (`<robot>/scan`, one key chunk per robot name).
    pub robots: Vec<String>,
    /// Topic names (the keys are `<robot>/<topic without its leading />`).
    pub topics: Topics,
    /// The service's name (its liveliness token is `pia/predictor/<name>`).
    pub name: String,
    /// Log the counters every this many seconds (0: never).
    pub log_every_s: f64,
}

impl Default for ServeOptions {
    fn default() -> Self {
        Self { robots: Vec::new(), topics: Topics::default(), name: "default".into(), log_every_s: 10.0 }
    }
}

/// How long a tick waits for a sensor message that has not come yet.
const PENDING_WAIT: Duration = Duration::from_millis(60);

enum Event {
    Input { robot: String, kind: InputKind, payload: Vec<u8> },
    Query(Query),
}

/// Runs the service until `stop` is set; returns its counters.
///
/// # Errors
/// [`LiveError`] if a key cannot be declared or the model fails.
pub fn run_service(
    session: &Session,
    mut service: Service,
    opts: &ServeOptions,
    stop: &Arc<AtomicBool>,
) -> Result<ServiceCounters, LiveError> {
    let (tx, rx) = mpsc::channel::<Event>();
    let mut subscribers = Vec::new();
    let t = &opts.topics;
    for (kind, topic) in [
        (InputKind::Scan, &t.scan),
        (InputKind::WristFt, &t.wrist_ft),
        (InputKind::Odom, &t.odom),
        (InputKind::EnvForce, &t.env_force),
        (InputKind::Goal, &t.goal),
    ] {
        let suffix = topic_to_key(None, topic).map_err(|e| LiveError::Config(e.to_string()))?;
        let exprs: Vec<String> = if opts.robots.is_empty() {
            vec![format!("*/{suffix}")]
        } else {
            opts.robots
                .iter()
                .map(|r| topic_to_key(Some(r), topic))
                .collect::<Result<_, _>>()
                .map_err(|e| LiveError::Config(e.to_string()))?
        };
        for expr in exprs {
            let tx = tx.clone();
            let suffix = suffix.clone();
            let sub = session
                .declare_subscriber(expr.clone())
                .callback(move |sample| {
                    if let Some(robot) = robot_of(sample.key_expr().as_str(), &suffix) {
                        let _ = tx.send(Event::Input { robot, kind, payload: sample.payload().to_bytes().into_owned() });
                    }
                })
                .wait()
                .map_err(|e| LiveError::Zenoh(format!("subscribing {expr}: {e}")))?;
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
        .map_err(|e| LiveError::Zenoh(format!("declaring {PREDICT_QUERY_KEY}: {e}")))?;
    let token_key = format!("{PREDICTOR_TOKEN_PREFIX}/{}", opts.name);
    let _token = session
        .liveliness()
        .declare_token(&token_key)
        .wait()
        .map_err(|e| LiveError::Zenoh(format!("liveliness {token_key}: {e}")))?;
    tracing::info!(model = service.model_id(), token = %token_key, "predictor service up");
    let mut publishers: BTreeMap<String, zenoh::pubsub::Publisher<'static>> = BTreeMap::new();
    let mut last_log = Instant::now();
    let mut last_forget = Instant::now();
    let mut errors_logged: u64 = 0;
    while !stop.load(Ordering::Relaxed) {
        // A tick waiting for a late sensor message is assembled after PENDING_WAIT with what there is.
        let wait = if service.has_pending() { PENDING_WAIT } else { Duration::from_millis(50) };
        let mut due: BTreeSet<String> = BTreeSet::new();
        let first = match rx.recv_timeout(wait) {
            Ok(e) => Some(e),
            Err(mpsc::RecvTimeoutError::Timeout) => None,
            Err(mpsc::RecvTimeoutError::Disconnected) => break,
        };
        // Drain what is waiting, so robots due together share one forward pass.
        let mut event = first;
        while let Some(e) = event.take() {
            match e {
                Event::Input { robot, kind, payload } => {
                    // A robot's next tick in the same pass: predict the one due before its window
                    // moves on, so every tick gets its prediction.
                    if kind == InputKind::EnvForce && due.contains(&robot) {
                        let batch: Vec<String> = std::mem::take(&mut due).into_iter().collect();
                        publish(session, &mut service, &batch, opts, &mut publishers)?;
                    }
                    match service.on_payload(&robot, kind, &payload) {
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
                Event::Query(q) => answer_query(&mut service, &q),
            }
            event = rx.try_recv().ok();
        }
        due.extend(service.flush_pending(PENDING_WAIT));
        if due.is_empty() {
            housekeeping(&mut service, &mut last_forget, &mut last_log, opts, &mut publishers);
            continue;
        }
        let due: Vec<String> = due.into_iter().collect();
        publish(session, &mut service, &due, opts, &mut publishers)?;
        housekeeping(&mut service, &mut last_forget, &mut last_log, opts, &mut publishers);
    }
    let c = service.counters();
    tracing::info!(?c, "predictor service stopped");
    Ok(c)
}

/// Predicts `due` in one batch and publishes each robot's prediction.
fn publish(
    session: &Session,
    service: &mut Service,
    due: &[String],
    opts: &ServeOptions,
    publishers: &mut BTreeMap<String, zenoh::pubsub::Publisher<'static>>,
) -> Result<(), LiveError> {
    for (robot, msg) in service.predict(due)? {
        let key = match topic_to_key(Some(&robot), &opts.topics.prediction) {
            Ok(k) => k,
            Err(e) => {
                tracing::warn!(%robot, %e, "no prediction key for robot");
                continue;
            }
        };
        if !publishers.contains_key(&robot) {
            let p =
                session.declare_publisher(key.clone()).wait().map_err(|e| LiveError::Zenoh(format!("publisher {key}: {e}")))?;
            publishers.insert(robot.clone(), p);
        }
        let bytes = msg.encode().map_err(|e| LiveError::Zenoh(format!("encoding a prediction: {e}")))?;
        if let Some(p) = publishers.get(&robot)
            && let Err(e) = p.put(bytes).wait()
        {
            tracing::warn!(%robot, %e, "publishing a prediction failed");
        }
    }
    Ok(())
}

fn housekeeping(
    service: &mut Service,
    last_forget: &mut Instant,
    last_log: &mut Instant,
    opts: &ServeOptions,
    publishers: &mut BTreeMap<String, zenoh::pubsub::Publisher<'static>>,
) {
    if last_forget.elapsed() >= Duration::from_secs(1) {
        for r in service.forget_quiet() {
            tracing::info!(robot = %r, "robot went quiet: forgotten");
            publishers.remove(&r);
        }
        *last_forget = Instant::now();
    }
    if opts.log_every_s > 0.0 && last_log.elapsed().as_secs_f64() >= opts.log_every_s {
        tracing::info!(counters = ?service.counters(), robots = service.robots().len(), "predictor service");
        *last_log = Instant::now();
    }
}

/// A query on `pia/predict`: a JSON window (`{"frames": [{"occupied": [...], "scalars": [8]}, ... 20]}`)
/// answered with the `pia_msgs/ForcePrediction` CDR bytes, or an error reply in text.
fn answer_query(service: &mut Service, q: &Query) {
    #[derive(Deserialize)]
    struct Window {
        frames: Vec<WindowFrame>,
    }
    let body = q.payload().map(|p| p.to_bytes().into_owned()).unwrap_or_default();
    let result = serde_json::from_slice::<Window>(&body)
        .map_err(|e| format!("the query's payload is not a window: {e}"))
        .and_then(|w| service.predict_window(&w.frames).map_err(|e| e.to_string()))
        .and_then(|p| p.encode().map_err(|e| e.to_string()));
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
