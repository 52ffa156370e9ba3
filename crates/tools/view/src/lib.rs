//! A live view of a run in Foxglove (or Lichtblick): a read-only Foxglove WebSocket
//! server in the process that publishes, at the control rate,
//!
//! - every topic of the run as its ROS 2 message (`ros2msg` schema, CDR as on the
//!   wire): the scan, odometry, `/tf` and `/tf_static`, the wrist wrench, the command,
//!   buttons, predictions, `IntentionRequest`s, poses, and the map as
//!   `nav_msgs/OccupancyGrid` on `/map`;
//! - `/pia/scene` (`foxglove.SceneUpdate`, map frame): the human's, the environment's and
//!   the task's force as arrows at the robot, the predicted next second of force with its
//!   90 % region, the waypoint, the approach governor's point, the human's body, the goal
//!   and the decision points ([`scene`]);
//! - `/pia/state`: the controller's state per tick as typed JSON with its JSON schema
//!   ([`state`]).
//!
//! The view never costs the robot: [`View::send`] puts a message in a bounded queue and
//! returns (when it is full the oldest is dropped and counted); one thread of its own
//! encodes and publishes. The server advertises no capability: a client cannot publish,
//! call services or set parameters. It binds to the loopback unless told otherwise and
//! serves TLS (`wss://`) when given a certificate.

#[cfg(feature = "args")]
pub mod args;
#[cfg(feature = "cli")]
pub mod cli;
pub mod scene;
pub mod state;

use std::collections::{BTreeMap, VecDeque};
use std::net::SocketAddr;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use foxglove::messages::SceneUpdate;
use foxglove::websocket::{ServerListener, TlsIdentity};
use foxglove::{Channel, Context, PartialMetadata, RawChannel, Schema, WebSocketServer, WebSocketServerHandle};
use pia_msgs::{ForcePrediction, OccupancyGrid, RosMessage, RunMessage, TickDiagnostics, TopicKind, Topics};
use serde::Serialize;

#[cfg(feature = "args")]
pub use args::ViewArgs;
#[cfg(feature = "cli")]
pub use cli::{ExportArgs, ExportError, Exported};
pub use scene::{Planar, SceneInput};

/// The address `--view` binds to when given without one (Foxglove's default).
pub const DEFAULT_VIEW_ADDR: &str = "127.0.0.1:8765";
/// The map's topic.
pub const MAP_TOPIC: &str = "/map";
/// The scene's topic.
pub const SCENE_TOPIC: &str = "/pia/scene";
/// The typed state's topic.
pub const STATE_TOPIC: &str = "/pia/state";

/// Why the view could not start.
#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    /// The server did not start (the address is taken, the certificate is not PEM, ...).
    #[error("the Foxglove view on {addr}")]
    Server {
        /// The address asked for.
        addr: SocketAddr,
        /// The SDK's reason.
        #[source]
        source: foxglove::FoxgloveError,
    },
    /// A channel could not be made.
    #[error("the Foxglove channel {topic}")]
    Channel {
        /// Its topic.
        topic: String,
        /// The SDK's reason.
        #[source]
        source: foxglove::FoxgloveError,
    },
    /// A bind address off the loopback without `allow_remote`.
    #[error(
        "the view binds to {0}, which is not a loopback address: say so explicitly (--view-remote) to serve beyond this machine"
    )]
    NotLoopback(SocketAddr),
    /// A queue of no messages.
    #[error("the view's queue must hold at least one message")]
    EmptyQueue,
    /// A certificate or key beside a secure configuration that cannot be read.
    #[error(transparent)]
    File(#[from] pia_files::FileError),
    /// The MCAP of [`export`] could not be written.
    #[error("writing the view's MCAP {}", path.display())]
    Mcap {
        /// The file.
        path: std::path::PathBuf,
        /// The SDK's reason.
        #[source]
        source: foxglove::FoxgloveError,
    },
}

/// The link that opens the view at `ws_url` in the Foxglove app (one click).
pub fn app_url(ws_url: &str) -> String {
    foxglove::AppUrl::new().with_websocket(ws_url).to_string()
}

/// A server's TLS identity: a PEM certificate and its PKCS#8 key (never printed).
#[derive(Clone)]
pub struct TlsPem {
    /// The certificate (PEM).
    pub cert: Vec<u8>,
    /// The private key (PEM, PKCS#8).
    pub key: Vec<u8>,
}

impl std::fmt::Debug for TlsPem {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TlsPem").field("cert_bytes", &self.cert.len()).field("key", &"<redacted>").finish()
    }
}

/// The TLS identity `pia secure init` wrote beside a role's Zenoh configuration
/// (`<role>.pem` and `<role>.key` next to `<role>.json5`); `None` when there is none
/// (an insecure or a hand-written configuration).
///
/// # Errors
/// [`ViewError::File`] when the files are there but cannot be read.
pub fn tls_beside(config: &std::path::Path) -> Result<Option<TlsPem>, ViewError> {
    let (cert, key) = (config.with_extension("pem"), config.with_extension("key"));
    if !(cert.is_file() && key.is_file()) {
        return Ok(None);
    }
    let read = |p: &std::path::Path| pia_files::read_text(p, pia_files::Kind::Config).map(String::into_bytes);
    Ok(Some(TlsPem { cert: read(&cert)?, key: read(&key)? }))
}

/// How the view is served.
#[derive(Debug, Clone)]
pub struct ViewOptions {
    /// Where it listens (port 0: a free one).
    pub addr: SocketAddr,
    /// Allow an address off the loopback.
    pub allow_remote: bool,
    /// PEM certificate and PKCS#8 key: serve `wss://` only.
    pub tls: Option<TlsPem>,
    /// The messages the queue holds before it drops the oldest.
    pub queue: usize,
    /// The messages the server keeps for each client that falls behind before it drops
    /// that client's oldest (counted in [`ViewReport::client_dropped`]).
    pub client_backlog: usize,
    /// The robot's topic names.
    pub topics: Topics,
    /// Hold the sender back to real time (a simulated run that would go faster than
    /// anyone can watch): each message waits until the wall clock reaches its stamp.
    pub real_time: bool,
    /// Queue and publish messages while no client is connected (a test of the
    /// publishing path). By default a view nobody watches takes only `/tf_static` (sent
    /// once, republished to clients that join) and counts the rest as
    /// [`ViewReport::unwatched`]: it costs the loop no copy.
    pub publish_unwatched: bool,
}

impl Default for ViewOptions {
    fn default() -> Self {
        Self {
            addr: SocketAddr::from(([127, 0, 0, 1], 8765)),
            allow_remote: false,
            tls: None,
            queue: 1024,
            client_backlog: 1024,
            topics: Topics::default(),
            real_time: false,
            publish_unwatched: false,
        }
    }
}

/// What the view knows from the start: the map and its decision points.
#[derive(Debug, Clone, Default)]
pub struct ViewStatic {
    /// The map as `nav_msgs/OccupancyGrid` (map frame).
    pub map: Option<OccupancyGrid>,
    /// The decision points [m].
    pub decisions: Vec<[f64; 2]>,
}

/// The view's counts (in the process's report).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct ViewReport {
    /// Messages handed to the view.
    pub sent: u64,
    /// Messages dropped because the queue was full (the oldest go).
    pub dropped: u64,
    /// Messages published (the ROS 2 topics, the map, the scene and the state).
    pub published: u64,
    /// Ticks drawn (scene updates from a tick's diagnostics).
    pub ticks: u64,
    /// Scenes drawn from odometry where no tick's diagnostics had come for a second
    /// (a recording without the controller's, or the run's first messages).
    #[serde(default)]
    pub odometry_scenes: u64,
    /// `/pia/diagnostics` texts that were no tick's diagnostics (not drawn).
    pub bad_diagnostics: u64,
    /// Messages that could not be encoded.
    pub encode_errors: u64,
    /// Messages a slow client's outbox dropped (its oldest; the SDK keeps a bounded
    /// backlog per client), over all clients.
    pub client_dropped: u64,
    /// Clients disconnected for sending what is not the protocol.
    pub bad_clients: u64,
    /// Clients that connected.
    pub connects: u64,
    /// Clients that went.
    pub disconnects: u64,
    /// Messages handed over while no client was connected: not queued (see
    /// [`ViewOptions::publish_unwatched`]).
    pub unwatched: u64,
}

#[derive(Default)]
struct Counters {
    sent: AtomicU64,
    dropped: AtomicU64,
    published: AtomicU64,
    ticks: AtomicU64,
    odometry_scenes: AtomicU64,
    bad_diagnostics: AtomicU64,
    encode_errors: AtomicU64,
    client_dropped: AtomicU64,
    bad_clients: AtomicU64,
    connects: AtomicU64,
    disconnects: AtomicU64,
    unwatched: AtomicU64,
}

impl Counters {
    fn report(&self) -> ViewReport {
        let g = |a: &AtomicU64| a.load(Ordering::Relaxed);
        ViewReport {
            sent: g(&self.sent),
            dropped: g(&self.dropped),
            published: g(&self.published),
            ticks: g(&self.ticks),
            odometry_scenes: g(&self.odometry_scenes),
            bad_diagnostics: g(&self.bad_diagnostics),
            encode_errors: g(&self.encode_errors),
            client_dropped: g(&self.client_dropped),
            bad_clients: g(&self.bad_clients),
            connects: g(&self.connects),
            disconnects: g(&self.disconnects),
            unwatched: g(&self.unwatched),
        }
    }
}

struct Listener(Arc<Counters>);

impl ServerListener for Listener {
    fn on_client_connect(&self) {
        self.0.connects.fetch_add(1, Ordering::Relaxed);
    }
    fn on_client_disconnect(&self) {
        self.0.disconnects.fetch_add(1, Ordering::Relaxed);
    }
    fn on_invalid_message(&self) {
        self.0.bad_clients.fetch_add(1, Ordering::Relaxed);
    }
    fn on_messages_dropped(&self, count: usize) {
        self.0.client_dropped.fetch_add(count as u64, Ordering::Relaxed);
    }
}

/// What waits for the publishing thread: (the run's stamp, the wall time it was handed
/// over [ns], the message), and whether the view is closing.
type Pending = (VecDeque<(u64, u64, RunMessage)>, bool);

struct Queue {
    items: Mutex<Pending>,
    cap: usize,
}

/// A running view. Dropping it stops the server.
pub struct View {
    queue: Arc<Queue>,
    counters: Arc<Counters>,
    worker: Option<JoinHandle<()>>,
    server: Option<WebSocketServerHandle>,
    url: String,
    real_time: bool,
    publish_unwatched: bool,
    start: Mutex<Option<(Instant, u64)>>,
}

impl std::fmt::Debug for View {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("View").field("url", &self.url).field("report", &self.report()).finish()
    }
}

fn wall_ns() -> u64 {
    SystemTime::now().duration_since(UNIX_EPOCH).map_or(0, |d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
}

impl View {
    /// Starts the server and its publishing thread.
    ///
    /// # Errors
    /// [`ViewError`] when the address is not the loopback's (without `allow_remote`), the
    /// queue is empty, or the server or a channel cannot be made.
    pub fn start(opts: &ViewOptions, fixed: ViewStatic) -> Result<View, ViewError> {
        if !opts.allow_remote && !opts.addr.ip().is_loopback() {
            return Err(ViewError::NotLoopback(opts.addr));
        }
        if opts.queue == 0 {
            return Err(ViewError::EmptyQueue);
        }
        let ctx = Context::new();
        let counters = Arc::new(Counters::default());
        let channels = Channels::new(&ctx, &opts.topics)?;
        let mut server = WebSocketServer::new()
            .name("pia")
            .context(&ctx)
            .bind(opts.addr.ip().to_string(), opts.addr.port())
            .capabilities([])
            .message_backlog_size(opts.client_backlog.max(1))
            .listener(Arc::new(Listener(counters.clone())));
        let scheme = if let Some(tls) = &opts.tls {
            server = server.tls(TlsIdentity { cert: tls.cert.clone(), key: tls.key.clone() });
            "wss"
        } else {
            "ws"
        };
        let handle = server.start_blocking().map_err(|source| ViewError::Server { addr: opts.addr, source })?;
        let url = format!("{scheme}://{}:{}", opts.addr.ip(), handle.port());
        let queue = Arc::new(Queue { items: Mutex::new((VecDeque::with_capacity(opts.queue), false)), cap: opts.queue });
        let worker = {
            let (queue, counters) = (queue.clone(), counters.clone());
            std::thread::Builder::new()
                .name("pia-view".into())
                .spawn(move || publish_loop(&queue, &counters, channels, fixed))
                .ok()
        };
        Ok(View {
            queue,
            counters,
            worker,
            server: Some(handle),
            url,
            real_time: opts.real_time,
            publish_unwatched: opts.publish_unwatched,
            start: Mutex::new(None),
        })
    }

    /// The view of a command's `--view ADDR`: on the loopback (`remote` `None`) plain
    /// `ws://`; beyond it (`remote` `Some`, with the process's Zenoh configuration) `wss://`
    /// with the certificate `pia secure init` wrote beside a secure configuration — a
    /// browser's Foxglove cannot trust pia's private authority, and nothing off the
    /// machine reaches the loopback. Logs the address and the link that opens it.
    ///
    /// # Errors
    /// As [`View::start`] and [`tls_beside`].
    pub fn start_for(
        addr: SocketAddr,
        remote: Option<Option<&std::path::Path>>,
        topics: &Topics,
        fixed: ViewStatic,
        real_time: bool,
    ) -> Result<View, ViewError> {
        let tls = remote.flatten().map(tls_beside).transpose()?.flatten();
        let opts = ViewOptions {
            addr,
            allow_remote: remote.is_some(),
            tls,
            topics: topics.clone(),
            real_time,
            ..ViewOptions::default()
        };
        let v = View::start(&opts, fixed)?;
        tracing::info!(url = v.url(), app = %v.app_url(), "live view: open the url in Foxglove or Lichtblick");
        Ok(v)
    }

    /// The address to connect to (`ws://host:port`, or `wss://`).
    pub fn url(&self) -> &str {
        &self.url
    }

    /// The link that opens the view in the Foxglove app.
    pub fn app_url(&self) -> String {
        app_url(&self.url)
    }

    /// Hands the view a message of the run stamped `t_ns` (the run's clock): the view
    /// keeps it, so a loop that is done with its message copies nothing (a loop that
    /// still needs it calls [`View::send_copy`]). Never blocks on a client: a full queue
    /// drops its oldest message (counted). With `real_time`, waits until the wall clock
    /// reaches the stamp (at most 1 s a call).
    pub fn send(&self, t_ns: u64, msg: RunMessage) {
        if self.admit(t_ns, &msg) {
            self.enqueue(t_ns, msg);
        }
    }

    /// [`View::send`] for a loop that still needs its message: the view copies it, and
    /// only when someone watches (or the message is kept for a client that joins).
    pub fn send_copy(&self, t_ns: u64, msg: &RunMessage) {
        if self.admit(t_ns, msg) {
            self.enqueue(t_ns, msg.clone());
        }
    }

    /// Paces and counts a message; false when nobody watches and it is not kept (counted
    /// as `unwatched`).
    fn admit(&self, t_ns: u64, msg: &RunMessage) -> bool {
        if self.real_time {
            self.pace(t_ns);
        }
        self.counters.sent.fetch_add(1, Ordering::Relaxed);
        let c = &self.counters;
        let watched = c.connects.load(Ordering::Relaxed) > c.disconnects.load(Ordering::Relaxed);
        if !(watched || self.publish_unwatched || matches!(msg, RunMessage::TfStatic(_))) {
            c.unwatched.fetch_add(1, Ordering::Relaxed);
            return false;
        }
        true
    }

    fn enqueue(&self, t_ns: u64, msg: RunMessage) {
        let mut q = self.queue.items.lock().unwrap_or_else(PoisonError::into_inner);
        if q.0.len() >= self.queue.cap {
            q.0.pop_front();
            self.counters.dropped.fetch_add(1, Ordering::Relaxed);
        }
        q.0.push_back((t_ns, wall_ns(), msg));
    }

    fn pace(&self, t_ns: u64) {
        let mut s = self.start.lock().unwrap_or_else(PoisonError::into_inner);
        let (t0, s0) = *s.get_or_insert((Instant::now(), t_ns));
        drop(s);
        let due = Duration::from_nanos(t_ns.saturating_sub(s0));
        let now = t0.elapsed();
        if due > now {
            std::thread::sleep((due - now).min(Duration::from_secs(1)));
        }
    }

    /// The counts so far.
    pub fn report(&self) -> ViewReport {
        self.counters.report()
    }

    /// Publishes what is queued, stops the server and returns the counts.
    pub fn stop(mut self) -> ViewReport {
        self.shutdown();
        self.counters.report()
    }

    fn shutdown(&mut self) {
        self.queue.items.lock().unwrap_or_else(PoisonError::into_inner).1 = true;
        if let Some(w) = self.worker.take() {
            let _ = w.join();
        }
        if let Some(s) = self.server.take() {
            let _ = s.stop();
        }
    }
}

impl Drop for View {
    fn drop(&mut self) {
        self.shutdown();
    }
}

/// Writes the view of a recorded run to the MCAP `out` (replaced if it exists): every
/// topic the live view publishes — the run's ROS 2 topics as they were recorded, `/map`,
/// and per tick `/pia/scene` and `/pia/state` — each message at its log time, so the
/// layout `docs/foxglove/pia.json` opens it as it opens the live view. `messages` in
/// log-time order. The map is written once, at the first tick (the live view sends it
/// and `/tf_static` every tick for the clients that join late).
///
/// # Errors
/// [`ViewError::Mcap`] when the file cannot be written; [`ViewError::Channel`].
pub fn export(
    messages: impl IntoIterator<Item = (u64, RunMessage)>,
    topics: &Topics,
    fixed: &ViewStatic,
    out: &std::path::Path,
) -> Result<ViewReport, ViewError> {
    let mcap = |source| ViewError::Mcap { path: out.to_owned(), source };
    let file = std::fs::File::create(out).map_err(|e| mcap(e.into()))?;
    let ctx = Context::new();
    let channels = Channels::new(&ctx, topics)?;
    let writer = foxglove::McapWriter::new().context(&ctx).create(std::io::BufWriter::new(file)).map_err(mcap)?;
    let counters = Counters::default();
    let mut seen = Seen { replay: true, ..Seen::default() };
    let map_bytes = fixed.map.as_ref().and_then(|m| m.encode().ok());
    for (t, msg) in messages {
        counters.sent.fetch_add(1, Ordering::Relaxed);
        publish_one(&counters, &channels, fixed, map_bytes.as_deref(), &mut seen, (t, t, msg));
    }
    writer.close().map_err(mcap)?;
    Ok(counters.report())
}

struct Channels {
    /// The context the channels and the server's client sinks belong to: dropping it
    /// closes every channel.
    _ctx: Arc<Context>,
    topics: BTreeMap<TopicKind, Arc<RawChannel>>,
    map: Arc<RawChannel>,
    state: Arc<RawChannel>,
    scene: Channel<SceneUpdate>,
}

impl Channels {
    fn new(ctx: &Arc<Context>, topics: &Topics) -> Result<Channels, ViewError> {
        let raw = |topic: &str, encoding: &str, schema: Schema| {
            ctx.channel_builder(topic)
                .message_encoding(encoding)
                .schema(schema)
                .build_raw()
                .map_err(|source| ViewError::Channel { topic: topic.to_string(), source })
        };
        let ros2 = |s: &pia_msgs::MessageSchema| Schema::new(s.type_name, "ros2msg", s.schema_text().into_bytes());
        let mut by_kind = BTreeMap::new();
        for k in TopicKind::ALL {
            let topic = k.topic(topics);
            // Two kinds on one topic (a user's topic file): the first keeps it.
            if by_kind.values().any(|c: &Arc<RawChannel>| c.topic() == topic) {
                continue;
            }
            by_kind.insert(k, raw(topic, "cdr", ros2(k.schema()))?);
        }
        let map = raw(MAP_TOPIC, "cdr", ros2(&<OccupancyGrid as RosMessage>::SCHEMA))?;
        let state =
            raw(STATE_TOPIC, "json", Schema::new(state::STATE_SCHEMA_NAME, "jsonschema", state::STATE_SCHEMA.as_bytes()))?;
        let scene = ctx.channel_builder(SCENE_TOPIC).build::<SceneUpdate>();
        Ok(Channels { _ctx: ctx.clone(), topics: by_kind, map, state, scene })
    }
}

/// What the publishing thread remembers between ticks.
#[derive(Default)]
struct Seen {
    robot_mocap: Option<Planar>,
    robot_odom: Option<Planar>,
    human: Option<Planar>,
    prediction: Option<ForcePrediction>,
    goal: Option<[f64; 2]>,
    /// `/tf_static` as received, encoded once (published again each tick).
    tf_static: Option<Vec<u8>>,
    /// When the last tick's diagnostics were handed over [ns].
    last_tick: Option<u64>,
    /// When the first odometry was handed over [ns].
    first_odom: Option<u64>,
    /// A recording's view ([`export`]): the map once, `/tf_static` as recorded only.
    replay: bool,
    /// The map has been published.
    map_sent: bool,
}

fn planar(p: &pia_msgs::Pose) -> Option<Planar> {
    let out = Planar { x: p.position.x, y: p.position.y, yaw: p.orientation.yaw() };
    (out.x.is_finite() && out.y.is_finite() && out.yaw.is_finite()).then_some(out)
}

fn publish_loop(queue: &Queue, counters: &Counters, ch: Channels, fixed: ViewStatic) {
    let map_bytes = fixed.map.as_ref().and_then(|m| m.encode().ok());
    let mut seen = Seen::default();
    // The publishing thread looks at the queue every POLL: a sender never wakes it (no
    // system call on the control loop's path), and a tick waits at most POLL to go out.
    let mut batch = VecDeque::new();
    loop {
        let closing = {
            let mut q = queue.items.lock().unwrap_or_else(PoisonError::into_inner);
            std::mem::swap(&mut q.0, &mut batch);
            q.1
        };
        if batch.is_empty() {
            if closing {
                return;
            }
            std::thread::sleep(POLL);
            continue;
        }
        for item in batch.drain(..) {
            publish_one(counters, &ch, &fixed, map_bytes.as_deref(), &mut seen, item);
        }
    }
}

/// How often the publishing thread takes what was queued.
const POLL: Duration = Duration::from_millis(2);

/// After this long without a tick's diagnostics the scene is drawn from the odometry [ns].
const NO_DIAGNOSTICS_NS: u64 = 1_000_000_000;

fn publish_one(
    counters: &Counters,
    ch: &Channels,
    fixed: &ViewStatic,
    map_bytes: Option<&[u8]>,
    seen: &mut Seen,
    (_t, handed, msg): (u64, u64, RunMessage),
) {
    // Log time: when the message was handed to the view (a client's latency counts the queue).
    let meta = || PartialMetadata { log_time: Some(handed) };
    let publish = |c: &RawChannel, bytes: &[u8]| {
        c.log_with_meta(bytes, meta());
        counters.published.fetch_add(1, Ordering::Relaxed);
    };
    match &msg {
        RunMessage::RobotPose(p) => seen.robot_mocap = planar(&p.pose),
        RunMessage::Odom(o) => {
            seen.robot_odom = planar(&o.pose.pose);
            seen.first_odom.get_or_insert(handed);
        }
        RunMessage::HumanPose(p) => seen.human = planar(&p.pose),
        RunMessage::Prediction(p) => seen.prediction = Some(p.clone()),
        RunMessage::Goal(g) => seen.goal = Some([g.pose.position.x, g.pose.position.y]),
        RunMessage::TfStatic(t) => seen.tf_static = t.encode().ok(),
        _ => {}
    }
    if let Some(kind) = msg.kind()
        && let Some(c) = ch.topics.get(&kind)
    {
        match msg.encode() {
            Ok(b) => publish(c, &b),
            Err(_) => {
                counters.encode_errors.fetch_add(1, Ordering::Relaxed);
            }
        }
    }
    let (tick, stamp_s) = match &msg {
        RunMessage::Diagnostics(text) => {
            let Ok(tick) = TickDiagnostics::from_json(&text.data) else {
                counters.bad_diagnostics.fetch_add(1, Ordering::Relaxed);
                return;
            };
            // The text as received (it parsed as a tick's diagnostics): no second serialisation.
            publish(&ch.state, text.data.as_bytes());
            seen.last_tick = Some(handed);
            (Some(tick), None)
        }
        // No tick's diagnostics for a second (a lab's bag, a robot driven by its own
        // stack, a controller gone): the scene is drawn at each odometry message from
        // what is known — the robot, the person, the prediction, the goal.
        RunMessage::Odom(o)
            if handed.saturating_sub(seen.last_tick.or(seen.first_odom).unwrap_or(handed)) > NO_DIAGNOSTICS_NS =>
        {
            (None, Some(o.header.stamp.to_nanos() as f64 * 1e-9))
        }
        _ => return,
    };
    // The tick's scene, and what a client that joins late needs again: the map and the
    // static transforms.
    let input = SceneInput {
        tick: tick.as_ref(),
        stamp_s,
        robot: seen.robot_mocap.or(seen.robot_odom),
        human: seen.human,
        prediction: seen.prediction.as_ref(),
        goal: seen.goal,
        decisions: &fixed.decisions,
    };
    ch.scene.log_with_meta(&scene::scene(&input), meta());
    counters.published.fetch_add(1, Ordering::Relaxed);
    let drawn = if tick.is_some() { &counters.ticks } else { &counters.odometry_scenes };
    drawn.fetch_add(1, Ordering::Relaxed);
    if let Some(b) = map_bytes.filter(|_| !(seen.replay && seen.map_sent)) {
        publish(&ch.map, b);
        seen.map_sent = true;
    }
    if let (Some(b), Some(c), false) = (&seen.tf_static, ch.topics.get(&TopicKind::TfStatic), seen.replay) {
        publish(c, b);
    }
}

#[cfg(test)]
mod tests;
