//! The live latency benchmark: from a sensor message's publication to the
//! prediction's arrival at a subscriber (where a controller would be), on
//! loopback, for N simulated robots at 10 Hz, with the service's own inference
//! time beside it so the transport's share is visible.
//!
//! Two Zenoh sessions in one process, connected over TCP on loopback: the
//! service (the real [`run_service`] loop) and a load generator that replays
//! recorded sensor messages of a simulated run for every robot, each robot at
//! its own phase of the 100 ms period, and subscribes to every prediction.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use pia_inference::{Service, ServiceCounters};
use pia_msgs::{ForcePrediction, RosMessage, RunMessage, Time, Topics};
use serde::{Deserialize, Serialize};
use zenoh::Session;
use zenoh::Wait;
use zenoh::pubsub::Publisher;

use crate::serve::{ServeOptions, run_service};
use crate::{LiveError, ZenohOptions, wait_for_peers};

/// One benchmark case.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LatencyOptions {
    /// Simulated robots.
    pub robots: usize,
    /// Seconds of load measured after the warm-up (see [`LatencyReport::warmup_s`]).
    pub seconds: f64,
    /// Loopback port of the service's session.
    pub port: u16,
    /// Spread the robots' ticks over the period (robots are not synchronised); false: all at once.
    pub stagger: bool,
}

/// What one case measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LatencyReport {
    /// The case.
    pub options: LatencyOptions,
    /// Ticks published (robots × ticks), after the warm-up.
    pub ticks: u64,
    /// Of those, ticks whose prediction arrived before the robot's next tick.
    pub on_time: u64,
    /// Ticks whose prediction never came or came after the next tick.
    pub missed: u64,
    /// Latency from the tick's first sensor message (scan) publication to the prediction's arrival [ms].
    pub latency_p50_ms: f64,
    /// 99th percentile [ms].
    pub latency_p99_ms: f64,
    /// Maximum [ms].
    pub latency_max_ms: f64,
    /// The model's own time per prediction (frame encoding + its share of the LSTM batch), median [ms].
    pub inference_p50_ms: f64,
    /// 99th percentile of the model's time [ms].
    pub inference_p99_ms: f64,
    /// The warm-up before the measured ticks [s]: until every robot had its first
    /// prediction (its window full), at least [`WARMUP_MIN_TICKS`], at most [`WARMUP_MAX_TICKS`].
    #[serde(default)]
    pub warmup_s: f64,
    /// Sensor messages the robots put, warm-up included.
    #[serde(default)]
    pub inputs_sent: u64,
    /// Of those, messages the service never received (dropped by a full
    /// transmission queue: Zenoh drops data rather than block): each costs its tick's
    /// frame a held-over reading, or, for the environment force, the tick.
    #[serde(default)]
    pub inputs_lost: u64,
    /// The service's counters at the end of the case.
    pub service_counters: pia_inference::ServiceCounters,
}

impl LatencyReport {
    /// The header of [`LatencyReport::row`]'s table.
    pub const HEADER: &'static str =
        " robots    ticks   missed  inputs lost  repaired    p50 [ms]    p99 [ms]    max [ms]     model p50     model p99";

    /// One line of the terminal's table: a tick whose inputs were lost is missed unless
    /// the service predicted it from a repaired frame (`repaired`: frames with a reading
    /// held over, warm-up included).
    pub fn row(&self) -> String {
        format!(
            "{:>7} {:>8} {:>8} {:>12} {:>9} {:>11.2} {:>11.2} {:>11.2} {:>10.2} ms {:>10.2} ms",
            self.options.robots,
            self.ticks,
            self.missed,
            self.inputs_lost,
            self.service_counters.repaired,
            self.latency_p50_ms,
            self.latency_p99_ms,
            self.latency_max_ms,
            self.inference_p50_ms,
            self.inference_p99_ms
        )
    }
}

fn percentile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() as f64 - 1.0) * q).round() as usize;
    sorted[i.min(sorted.len() - 1)]
}

/// The fewest warm-up ticks: a window's 2 s, the soonest any robot can be predicted.
pub const WARMUP_MIN_TICKS: u64 = 20;
/// The most warm-up ticks (10 s): a case whose robots are not all predicted by then is
/// measured anyway, and their misses count.
pub const WARMUP_MAX_TICKS: u64 = 100;

/// Whether the warm-up ends before tick `k`: `predicted` of `robots` have had their first
/// prediction. A service that starts with hundreds of robots at once spends its first
/// ticks declaring their keys, and a frame lost then delays a window by its 2 s: the
/// benchmarks measure the steady state after that (the warm-up's length is reported).
fn warmed_up(k: u64, predicted: usize, robots: usize) -> bool {
    k >= WARMUP_MAX_TICKS || (k >= WARMUP_MIN_TICKS && predicted >= robots)
}

/// Sleeps until robot `r`'s slot of tick `k`: robots spread over the 100 ms period,
/// `spread` slots of it (1: all at the tick's start).
fn sleep_until_slot(start: Instant, k: u64, r: usize, spread: usize) {
    let period = Duration::from_millis(100);
    let when = start + period * (k as u32) + period.mul_f64((r % spread.max(1)) as f64 / spread.max(1) as f64);
    let now = Instant::now();
    if when > now {
        std::thread::sleep(when - now);
    }
}

/// One tick's inputs of a recorded run, CDR-encoded, in publication order.
pub type TickPayloads = Vec<(&'static str, Vec<u8>)>;

/// Records `ticks` ticks of scenario 6 with a typical volunteer (sensors, and the
/// controller's environment force and goal) as the load to replay.
///
/// # Errors
/// [`LiveError::Sim`] if the simulation fails, [`LiveError::NoCompleteTick`] if it gives no complete tick.
pub fn recorded_ticks(ticks: usize) -> Result<Vec<TickPayloads>, LiveError> {
    let scn = pia_sim::Scenario::load("6").map_err(|e| LiveError::from(pia_sim::SimError::from(e)))?;
    let vol =
        pia_sim::Volunteer { id: "bench".into(), seed: 1, traits: pia_sim::Traits::typical(&pia_sim::TraitRanges::default()) };
    let cond = pia_sim::RunCondition::resolve(pia_sim::Condition::Baseline, &scn);
    let id = pia_sim::RunId { volunteer: "bench".into(), condition: pia_sim::Condition::Baseline.as_str().into(), seed: 1 };
    let mut by_tick: BTreeMap<u64, TickPayloads> = BTreeMap::new();
    let mut sink = |t: u64, m: RunMessage| {
        let name = match &m {
            RunMessage::Scan(_) => "scan",
            RunMessage::WristFt(_) => "wrist_ft",
            RunMessage::Odom(_) => "odom",
            RunMessage::Goal(_) if t > 0 => "goal",
            RunMessage::EnvForce(_) => "env_force",
            _ => return,
        };
        if let Ok(b) = m.encode() {
            by_tick.entry(t).or_default().push((name, b));
        }
    };
    pia_sim::run_episode(&scn, &vol, &cond, &id, &pia_sim::EpisodeOptions::default(), None, &mut sink)
        .map_err(LiveError::from)?;
    // Complete ticks only (a lost scan frame would make a gap), in order: sensors, goal, then the trigger.
    let order = ["scan", "wrist_ft", "odom", "goal", "env_force"];
    let mut out: Vec<TickPayloads> = by_tick
        .into_values()
        .filter(|v| order.iter().all(|n| v.iter().any(|(m, _)| m == n)))
        .map(|mut v| {
            v.sort_by_key(|(n, _)| order.iter().position(|o| o == n));
            v
        })
        .collect();
    out.truncate(ticks);
    if out.is_empty() {
        return Err(LiveError::NoCompleteTick);
    }
    Ok(out)
}

/// Restamps a CDR message's header (every input type starts with a header): the stamp is
/// the first 8 bytes after the 4-byte encapsulation.
fn restamp(cdr: &mut [u8], stamp: Time) {
    if cdr.len() >= 12 {
        cdr[4..8].copy_from_slice(&stamp.sec.to_le_bytes());
        cdr[8..12].copy_from_slice(&stamp.nanosec.to_le_bytes());
    }
}

/// The predictor services whose tokens `session` sees now (`<name>/<zid>` each, sorted).
pub fn services_seen(session: &Session) -> Vec<String> {
    let mut v: Vec<String> = session
        .liveliness()
        .get(format!("{}/**", crate::PREDICTOR_TOKEN_PREFIX))
        .wait()
        .map(|r| {
            r.iter().filter_map(|reply| reply.result().ok().and_then(|s| crate::keys::member_of(s.key_expr().as_str()))).collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// One prediction as a robot's controller received it.
#[derive(Debug, Clone, PartialEq)]
pub struct Arrival {
    /// The robot (its index in [`RobotLoad::names`]).
    pub robot: usize,
    /// The prediction's stamp, its tick's [ns].
    pub stamp_ns: i64,
    /// The model that made it (which service, when each serves its own).
    pub model_id: String,
    /// When it arrived.
    pub at: Instant,
    /// The service's own time for it [ms].
    pub inference_ms: f32,
}

/// Simulated robots on one Zenoh session at 10 Hz: each replays recorded sensor
/// messages on its own keys (declared, as each robot's own session would hold them:
/// one session publishing for hundreds of robots would otherwise match every put;
/// dropping rather than blocking when the link is full, Zenoh's default for data and a
/// robot's sensors': a message dropped shows as a missed tick), and records every
/// prediction its controller would receive.
pub struct RobotLoad {
    names: Vec<String>,
    pubs: Vec<Vec<(&'static str, Publisher<'static>)>>,
    _subs: Vec<zenoh::pubsub::Subscriber<()>>,
    arrivals: Arc<Mutex<Vec<Arrival>>>,
    predicted: Arc<AtomicUsize>,
    load: Vec<TickPayloads>,
    sent: AtomicU64,
}

impl RobotLoad {
    /// Declares `names`' publishers and prediction subscribers on `session`.
    ///
    /// # Errors
    /// [`LiveError::Zenoh`] if a key cannot be declared; [`LiveError::NoCompleteTick`] for an empty `load`.
    pub fn new(session: &Session, names: Vec<String>, load: Vec<TickPayloads>) -> Result<Self, LiveError> {
        if load.is_empty() {
            return Err(LiveError::NoCompleteTick);
        }
        let topics = Topics::default();
        let arrivals = Arc::new(Mutex::new(Vec::new()));
        let predicted = Arc::new(AtomicUsize::new(0));
        let (mut pubs, mut subs) = (Vec::new(), Vec::new());
        for (r, n) in names.iter().enumerate() {
            let keys = topics.keys(Some(n)).map_err(LiveError::from)?;
            let (arrivals, predicted, first) = (arrivals.clone(), predicted.clone(), AtomicBool::new(true));
            let sub = session
                .declare_subscriber(keys.prediction.clone())
                .callback(move |s| {
                    let at = Instant::now();
                    if let Ok(p) = ForcePrediction::decode(&s.payload().to_bytes())
                        && let Ok(mut v) = arrivals.lock()
                    {
                        let (stamp_ns, inference_ms) = (p.header.stamp.to_nanos(), p.inference_time_ms);
                        v.push(Arrival { robot: r, stamp_ns, model_id: p.model_id, at, inference_ms });
                        if first.swap(false, Ordering::Relaxed) {
                            predicted.fetch_add(1, Ordering::Relaxed);
                        }
                    }
                })
                .wait()
                .map_err(|e| LiveError::zenoh("subscribing the predictions", e))?;
            subs.push(sub);
            let mut mine = Vec::new();
            for (name, key) in [
                ("scan", keys.scan),
                ("wrist_ft", keys.wrist_ft),
                ("odom", keys.odom),
                ("goal", keys.goal),
                ("env_force", keys.env_force),
            ] {
                let key = session.declare_keyexpr(key).wait().map_err(|e| LiveError::zenoh(format!("key {name}"), e))?;
                let p = session.declare_publisher(key).wait().map_err(|e| LiveError::zenoh(format!("publisher {name}"), e))?;
                mine.push((name, p));
            }
            pubs.push(mine);
        }
        Ok(Self { names, pubs, _subs: subs, arrivals, predicted, load, sent: AtomicU64::new(0) })
    }

    /// The robots' names.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// The stamp of tick `k` [ns] (ticks from 0, stamps from 100 ms).
    pub fn stamp_of(k: u64) -> i64 {
        ((k + 1) * 100_000_000) as i64
    }

    /// Publishes robot `r`'s tick `k` (a recorded tick, restamped); returns when.
    pub fn publish(&self, k: u64, r: usize) -> Instant {
        let stamp = Time::from_nanos(Self::stamp_of(k) as u64).unwrap_or_default();
        let tick = &self.load[(k as usize + r * 7) % self.load.len()];
        let at = Instant::now();
        for (name, cdr) in tick {
            let mut b = cdr.clone();
            restamp(&mut b, stamp);
            if let Some((_, p)) = self.pubs.get(r).and_then(|m| m.iter().find(|(n, _)| n == name)) {
                let _ = p.put(b).wait();
                self.sent.fetch_add(1, Ordering::Relaxed);
            }
        }
        at
    }

    /// Messages put so far (warm-up included).
    pub fn sent(&self) -> u64 {
        self.sent.load(Ordering::Relaxed)
    }

    /// Robots that have had a prediction.
    pub fn predicted(&self) -> usize {
        self.predicted.load(Ordering::Relaxed)
    }

    /// Every prediction received so far, in arrival order.
    pub fn arrivals(&self) -> Vec<Arrival> {
        self.arrivals.lock().map(|v| v.clone()).unwrap_or_default()
    }

    /// Drives every robot at 10 Hz (spread over the period, or all at a tick's start):
    /// a warm-up until every robot has been predicted ([`WARMUP_MIN_TICKS`] to
    /// [`WARMUP_MAX_TICKS`]), then `measured` ticks, `before(m)` running before the
    /// robots of measured tick `m`. Returns the warm-up's ticks and when each measured
    /// tick was published, by (robot, stamp).
    pub fn drive(&self, measured: u64, spread: bool, mut before: impl FnMut(u64)) -> (u64, BTreeMap<(usize, i64), Instant>) {
        let n = self.names.len();
        let mut published = BTreeMap::new();
        let start = Instant::now() + Duration::from_millis(50);
        let mut warmup = None;
        let mut k = 0u64;
        while warmup.is_none_or(|w| k < w + measured) {
            if warmup.is_none() && warmed_up(k, self.predicted(), n) {
                warmup = Some(k);
            }
            if let Some(w) = warmup {
                before(k - w);
            }
            for r in 0..n {
                sleep_until_slot(start, k, r, if spread { n } else { 1 });
                let at = self.publish(k, r);
                if warmup.is_some() {
                    published.insert((r, Self::stamp_of(k)), at);
                }
            }
            k += 1;
        }
        (warmup.unwrap_or(0), published)
    }
}

/// The simulated robots' session. Hundreds of robots on one session share its
/// transmission queue, where each robot's own session would have one of its own:
/// with Zenoh's default of 2 batches the load generator dropped whole ticks (a
/// robot's five messages in a row) whenever its sending thread waited for a core —
/// measured at 500 robots: messages lost in 4 of 8 runs, up to 950, and 16 ticks
/// missed for it — a loss robots on their own sessions would not share. It gets the
/// largest queue Zenoh allows (16 batches): no message lost in 7 of those 8 runs'
/// counterparts ([`LatencyReport::inputs_lost`] counts them).
fn robots_session(opts: ZenohOptions) -> Result<Session, LiveError> {
    let mut c = opts.checked_config()?;
    c.insert_json5("transport/link/tx/queue/size/data", "16")
        .map_err(|source| LiveError::Config { what: "transport/link/tx/queue/size/data = 16".into(), source })?;
    zenoh::open(c).wait().map_err(|e| LiveError::zenoh("opening the robots' session", e))
}

/// Runs one case against `service`.
///
/// # Errors
/// [`LiveError`] if a session cannot be opened or a key declared.
pub fn latency(service: Service, load: &[TickPayloads], opts: &LatencyOptions) -> Result<LatencyReport, LiveError> {
    let endpoint = format!("tcp/127.0.0.1:{}", opts.port);
    let service_session = ZenohOptions::listening(&endpoint).open()?;
    // The robots' side: one session for every robot (measured: a session per 100 robots
    // was slower on two cores, each session bringing its own threads).
    let robots_side = robots_session(ZenohOptions::connecting(&endpoint))?;
    if wait_for_peers(&robots_side, 1, Duration::from_secs(10)) < 1 {
        return Err(LiveError::Unreachable { endpoint });
    }
    let stop = Arc::new(AtomicBool::new(false));
    let serve_opts = ServeOptions { log_every_s: 0.0, ..Default::default() };
    let s2 = stop.clone();
    let service_thread = std::thread::Builder::new()
        .name("serve".into())
        .spawn(move || run_service(&service_session, service, &serve_opts, &s2))
        .map_err(|_| LiveError::Panicked("service"))?;
    // Each robot's controller subscribes to its own prediction key, as `pia control` does.
    let names: Vec<String> = (0..opts.robots).map(|i| format!("r{i:03}")).collect();
    let robots = RobotLoad::new(&robots_side, names, load.to_vec())?;
    // Let the subscriptions propagate before the clock starts.
    std::thread::sleep(Duration::from_millis(500));
    let measured = (opts.seconds * 10.0).ceil() as u64;
    let (warmup_ticks, published) = robots.drive(measured, opts.stagger, |_| {});
    std::thread::sleep(Duration::from_millis(500));
    stop.store(true, Ordering::Relaxed);
    let counters = service_thread.join().map_err(|_| LiveError::Panicked("service"))??;
    let (mut lat, mut inf, mut on_time) = (Vec::new(), Vec::new(), 0u64);
    for a in robots.arrivals() {
        if let Some(sent) = published.get(&(a.robot, a.stamp_ns)) {
            let l = a.at.saturating_duration_since(*sent).as_secs_f64() * 1e3;
            lat.push(l);
            inf.push(f64::from(a.inference_ms));
            on_time += u64::from(l < 100.0);
        }
    }
    lat.sort_by(f64::total_cmp);
    inf.sort_by(f64::total_cmp);
    let (ticks, sent) = (published.len() as u64, robots.sent());
    Ok(LatencyReport {
        options: opts.clone(),
        ticks,
        on_time,
        missed: ticks - on_time.min(ticks),
        latency_p50_ms: percentile(&lat, 0.5),
        latency_p99_ms: percentile(&lat, 0.99),
        latency_max_ms: lat.last().copied().unwrap_or(f64::NAN),
        inference_p50_ms: percentile(&inf, 0.5),
        inference_p99_ms: percentile(&inf, 0.99),
        warmup_s: warmup_ticks as f64 / 10.0,
        inputs_sent: sent,
        inputs_lost: sent.saturating_sub(counters.received),
        service_counters: counters,
    })
}

/// One case of the fleet benchmark.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FleetOptions {
    /// Simulated robots.
    pub robots: usize,
    /// Seconds of load measured after the warm-up (see [`LatencyReport::warmup_s`]).
    pub seconds: f64,
    /// Loopback port of the hub the services and the robots connect to (0: a free one).
    pub port: u16,
    /// Seconds into the measured load at which the first service is stopped (none if past the end).
    pub stop_first_after_s: f64,
}

impl FleetOptions {
    /// `robots` robots for `seconds`, the first service stopped `stop_first_after_s` in
    /// (its session closed at once), on a free port.
    pub fn stopping_first(robots: usize, seconds: f64, stop_first_after_s: f64) -> Self {
        FleetOptions { robots, seconds, port: 0, stop_first_after_s }
    }
}

/// What the fleet benchmark measured.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FleetReport {
    /// The case.
    pub options: FleetOptions,
    /// Services at the start.
    pub services: usize,
    /// Ticks published after the warm-up (robots × ticks).
    pub ticks: u64,
    /// Predictions received, per service (by its model id), in service order.
    pub predictions: Vec<u64>,
    /// Ticks with a prediction from more than one service (must be 0).
    pub duplicates: u64,
    /// Ticks without a prediction before the robot's next tick.
    pub missed: u64,
    /// Of those, ticks that got no prediction at all (lost, not late).
    #[serde(default)]
    pub unanswered: u64,
    /// Of the missed, ticks of the stopped service's robots from one period before its
    /// stop to 3 s after it (the hand-over).
    pub missed_in_handover: u64,
    /// Latency p50 / p99 of the predictions that came [ms].
    pub latency_p50_ms: f64,
    /// 99th percentile [ms].
    pub latency_p99_ms: f64,
    /// From the stop to the first prediction from another service, the slowest of the
    /// stopped service's robots [s] (null without a stop).
    pub handover_s: Option<f64>,
    /// Ticks the services predicted at the hand-over (a robot's newest tick that its
    /// leaving server had not answered), over all services.
    #[serde(default)]
    pub handed_over: u64,
    /// Inputs the robots put that a service running to the end never received (the
    /// largest over those services; lost on the way, as [`LatencyReport::inputs_lost`]).
    #[serde(default)]
    pub inputs_lost: u64,
    /// Ticks the services framed but did not predict because their inputs had waited
    /// past a period in the queue (a service behind: [`ServiceCounters::shed`]), summed
    /// over the robots each served.
    #[serde(default)]
    pub shed: u64,
    /// The same for robots a service only kept for a hand-over
    /// ([`ServiceCounters::shed_kept`]), summed: each costs a tick only if it was a handed
    /// robot's newest when its server went.
    #[serde(default)]
    pub shed_kept: u64,
    /// The warm-up before the measured ticks [s] (as [`LatencyReport::warmup_s`]).
    #[serde(default)]
    pub warmup_s: f64,
}

/// Several services (each its own Zenoh session, as separate `pia serve` would be)
/// sharing `opts.robots` robots on one loopback hub; the first is stopped mid-run
/// (its session closed: its token goes at once). Every prediction is recorded with
/// the service that made it (its model id).
///
/// # Errors
/// [`LiveError`] if a session cannot be opened or a key declared.
///
/// Why it is long: one benchmark run end to end: the router, the services and the
/// robots set up, the first service stopped half-way, then every prediction scored
/// against the ticks (duplicates, misses, the hand-over's latency) from one record.
pub fn fleet(services: Vec<Service>, load: &[TickPayloads], opts: &FleetOptions) -> Result<FleetReport, LiveError> {
    if services.is_empty() || opts.robots == 0 || load.is_empty() || !(opts.seconds.is_finite() && opts.seconds > 0.0) {
        return Err(LiveError::zenoh("the fleet bench", "needs a service, a robot, a recorded tick and seconds > 0".into()));
    }
    // A router (as `zenohd` on a site's machine), every service and the robots its clients:
    // the router carries the data and every service's token to the others.
    let port = if opts.port == 0 {
        crate::net::free_loopback_port().map_err(|e| LiveError::zenoh("a free port", Box::new(e)))?
    } else {
        opts.port
    };
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let _router = ZenohOptions { mode: crate::Mode::Router, ..ZenohOptions::listening(&endpoint) }.open()?;
    let client = || ZenohOptions { mode: crate::Mode::Client, ..ZenohOptions::connecting(&endpoint) }.open();
    let ids: Vec<String> = services.iter().map(|s| s.model_id().to_owned()).collect();
    let n_services = services.len();
    let mut running = Vec::new();
    for (i, service) in services.into_iter().enumerate() {
        let session = client()?;
        let stop = Arc::new(AtomicBool::new(false));
        let s2 = stop.clone();
        let serve_opts = ServeOptions { log_every_s: 0.0, name: format!("bench{i}"), ..Default::default() };
        let thread = std::thread::Builder::new()
            .name(format!("serve{i}"))
            .spawn(move || {
                let r = run_service(&session, service, &serve_opts, &s2);
                let _ = session.close().wait();
                r
            })
            .map_err(|_| LiveError::Panicked("service"))?;
        running.push((stop, Some(thread)));
    }
    let robots_side = robots_session(ZenohOptions { mode: crate::Mode::Client, ..ZenohOptions::connecting(&endpoint) })?;
    // Every service's token at the robots' side: the fleet is up.
    let deadline = Instant::now() + Duration::from_secs(10);
    loop {
        if services_seen(&robots_side).len() >= n_services {
            break;
        }
        if Instant::now() > deadline {
            return Err(LiveError::Unreachable { endpoint });
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let names: Vec<String> = (0..opts.robots).map(|i| format!("f{i:03}")).collect();
    let robots = RobotLoad::new(&robots_side, names, load.to_vec())?;
    std::thread::sleep(Duration::from_millis(500));
    let measured = (opts.seconds * 10.0).ceil() as u64;
    let stop_after = (opts.stop_first_after_s * 10.0).round().max(0.0) as u64;
    let mut stopped_at: Option<Instant> = None;
    let mut counters: Vec<(usize, ServiceCounters)> = Vec::new();
    let mut join = |i: usize, t: std::thread::JoinHandle<Result<ServiceCounters, LiveError>>| {
        if let Ok(Ok(c)) = t.join() {
            counters.push((i, c));
        }
    };
    let (warmup_ticks, published) = robots.drive(measured, true, |m| {
        if m == stop_after {
            if let Some((stop, thread)) = running.first_mut() {
                stop.store(true, Ordering::Relaxed);
                if let Some(t) = thread.take() {
                    join(0, t);
                }
            }
            stopped_at = Some(Instant::now());
        }
    });
    std::thread::sleep(Duration::from_millis(500));
    for (i, (stop, thread)) in running.iter_mut().enumerate() {
        stop.store(true, Ordering::Relaxed);
        if let Some(t) = thread.take() {
            join(i, t);
        }
    }
    let handed_over = counters.iter().map(|(_, c)| c.handed_over).sum();
    let shed = counters.iter().map(|(_, c)| c.shed).sum();
    let shed_kept = counters.iter().map(|(_, c)| c.shed_kept).sum();
    // The first service stopped mid-run if its stop came before the end.
    let ran_to_the_end = |i: usize| i > 0 || stopped_at.is_none();
    let sent = robots.sent();
    let inputs_lost =
        counters.iter().filter(|(i, _)| ran_to_the_end(*i)).map(|(_, c)| sent.saturating_sub(c.received)).max().unwrap_or(0);
    let seen: Vec<(usize, i64, usize, Instant)> = robots
        .arrivals()
        .into_iter()
        .filter_map(|a| ids.iter().position(|m| *m == a.model_id).map(|who| (a.robot, a.stamp_ns, who, a.at)))
        .collect();
    let mut by_tick: BTreeMap<(usize, i64), Vec<(usize, Instant)>> = BTreeMap::new();
    for (r, stamp, who, at) in &seen {
        by_tick.entry((*r, *stamp)).or_default().push((*who, *at));
    }
    let mut predictions = vec![0u64; n_services];
    seen.iter().for_each(|(_, _, who, _)| predictions[*who] += 1);
    // The stopped service's robots: those it predicted before its stop.
    let first_robots: std::collections::BTreeSet<usize> =
        seen.iter().filter(|(_, _, who, at)| *who == 0 && stopped_at.is_none_or(|s| *at < s)).map(|(r, ..)| *r).collect();
    let (mut lat, mut missed, mut missed_handover, mut duplicates, mut unanswered) = (Vec::new(), 0u64, 0u64, 0u64, 0u64);
    for (key, sent) in &published {
        match by_tick.get(key) {
            Some(v) => {
                duplicates += u64::from(v.len() > 1);
                let l = v[0].1.saturating_duration_since(*sent).as_secs_f64() * 1e3;
                if l >= 100.0 {
                    missed += 1;
                }
                lat.push(l);
            }
            None => {
                missed += 1;
                unanswered += 1;
                // The hand-over: from one period before the stop (a tick the stopping
                // service took in but never answered) to 3 s after it.
                if let Some(s) = stopped_at
                    && first_robots.contains(&key.0)
                    && sent.saturating_duration_since(s) < Duration::from_secs(3)
                    && s.checked_sub(Duration::from_millis(100)).is_none_or(|from| *sent >= from)
                {
                    missed_handover += 1;
                }
            }
        }
    }
    let handover_s = stopped_at.map(|s| {
        first_robots
            .iter()
            .map(|r| {
                seen.iter()
                    .filter(|(rr, _, who, at)| rr == r && *who != 0 && *at >= s)
                    .map(|(.., at)| at.duration_since(s).as_secs_f64())
                    .fold(f64::INFINITY, f64::min)
            })
            .fold(0.0, f64::max)
    });
    lat.sort_by(f64::total_cmp);
    Ok(FleetReport {
        options: opts.clone(),
        services: n_services,
        ticks: published.len() as u64,
        predictions,
        duplicates,
        missed,
        unanswered,
        missed_in_handover: missed_handover,
        latency_p50_ms: percentile(&lat, 0.5),
        latency_p99_ms: percentile(&lat, 0.99),
        handover_s,
        handed_over,
        inputs_lost,
        shed,
        shed_kept,
        warmup_s: warmup_ticks as f64 / 10.0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_warm_up_lasts_a_window_until_every_robot_is_predicted_and_at_most_ten_seconds() {
        assert!(!warmed_up(WARMUP_MIN_TICKS - 1, 5, 5), "never before a window's 2 s");
        assert!(warmed_up(WARMUP_MIN_TICKS, 5, 5));
        assert!(!warmed_up(WARMUP_MIN_TICKS + 30, 4, 5), "a robot not yet predicted holds it");
        assert!(warmed_up(WARMUP_MAX_TICKS, 0, 5), "but not past its limit");
    }
}
