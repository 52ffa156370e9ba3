//! Opening a Zenoh session: the embedded default (peer mode on loopback,
//! multicast scouting off, no router), or a router / a robot's bridge.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};
use zenoh::{Session, Wait};

use crate::LiveError;

/// The default endpoint of a lab on one machine: the simulated robot listens
/// here, as zenoh-bridge-ros2dds does on a robot; the service and the
/// controller connect to it.
pub const DEFAULT_ENDPOINT: &str = "tcp/127.0.0.1:7447";

/// Zenoh mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mode {
    /// A peer (the embedded default).
    #[default]
    Peer,
    /// A client of a router (zenohd, or a robot's zenoh-bridge-ros2dds).
    Client,
    /// A router (what the bridge on a robot runs).
    Router,
}

impl Mode {
    fn as_str(self) -> &'static str {
        match self {
            Mode::Peer => "peer",
            Mode::Client => "client",
            Mode::Router => "router",
        }
    }
}

/// How a pia process joins Zenoh.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ZenohOptions {
    /// Peer, client or router.
    pub mode: Mode,
    /// Endpoints to connect to (`tcp/HOST:7447`).
    pub connect: Vec<String>,
    /// Endpoints to listen on.
    pub listen: Vec<String>,
    /// A Zenoh JSON5 configuration file; the fields above override its values when given.
    pub config_file: Option<PathBuf>,
}

fn json_list(v: &[String]) -> String {
    serde_json::to_string(v).unwrap_or_else(|_| "[]".into())
}

impl ZenohOptions {
    /// Listens on `endpoint` (the process others connect to).
    pub fn listening(endpoint: &str) -> Self {
        ZenohOptions { listen: vec![endpoint.into()], ..Default::default() }
    }

    /// Connects to `endpoint`.
    pub fn connecting(endpoint: &str) -> Self {
        ZenohOptions { connect: vec![endpoint.into()], ..Default::default() }
    }

    /// The Zenoh configuration: the file's (if any), then mode, endpoints,
    /// multicast scouting off, gossip on (peers that connect to one peer find
    /// each other through it), and timestamps on.
    ///
    /// # Errors
    /// [`LiveError::Config`] for an unreadable file or a value Zenoh refuses.
    pub fn config(&self) -> Result<zenoh::Config, LiveError> {
        let mut c = match &self.config_file {
            Some(p) => {
                // Zenoh opens the file itself: a bounded regular file first (a pipe would block it).
                pia_files::check(p, pia_files::Kind::Config)?;
                zenoh::Config::from_file(p).map_err(|source| LiveError::Config { what: p.display().to_string(), source })?
            }
            None => zenoh::Config::default(),
        };
        let mut set =
            |k: &str, v: String| c.insert_json5(k, &v).map_err(|source| LiveError::Config { what: format!("{k} = {v}"), source });
        if self.config_file.is_none() || self.mode != Mode::Peer {
            set("mode", format!("\"{}\"", self.mode.as_str()))?;
        }
        if self.config_file.is_none() {
            set("scouting/multicast/enabled", "false".into())?;
            set("scouting/gossip/enabled", "true".into())?;
            // Only the endpoints given: no listening on every interface by default.
            set("listen/endpoints", json_list(&self.listen))?;
        } else if !self.listen.is_empty() {
            set("listen/endpoints", json_list(&self.listen))?;
        }
        if !self.connect.is_empty() {
            set("connect/endpoints", json_list(&self.connect))?;
            // Keep retrying a peer that is not up yet (processes start in any order).
            set("connect/timeout_ms", "-1".into())?;
            set("connect/exit_on_failure", "false".into())?;
        }
        Ok(c)
    }

    /// Opens the session.
    ///
    /// # Errors
    /// [`LiveError::Config`] or [`LiveError::Zenoh`] (an endpoint in use, ...).
    pub fn open(&self) -> Result<Session, LiveError> {
        let c = self.config()?;
        zenoh::open(c).wait().map_err(|e| LiveError::zenoh("opening the session", e))
    }
}

/// Waits until the session has at least `n` peers (or routers), up to `timeout`.
/// Returns the count reached.
pub fn wait_for_peers(session: &Session, n: usize, timeout: Duration) -> usize {
    let start = Instant::now();
    loop {
        let peers = session.info().peers_zid().wait().count() + session.info().routers_zid().wait().count();
        if peers >= n || start.elapsed() >= timeout {
            return peers;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Opens a peer session listening on `tcp/127.0.0.1:<port>` for the other processes of a
/// lab on one machine to meet at (a rendezvous: with gossip they then connect to each
/// other directly). Port 0 picks a free one, trying again if another process takes it
/// between the probe and the listen, so two labs (two test suites) never collide.
/// Returns the session and its endpoint.
///
/// # Errors
/// [`LiveError::NoFreePort`] when no port could be listened on.
pub fn open_rendezvous(port: u16) -> Result<(Session, String), LiveError> {
    if port != 0 {
        let endpoint = format!("tcp/127.0.0.1:{port}");
        return Ok((ZenohOptions::listening(&endpoint).open()?, endpoint));
    }
    let mut last: Box<dyn std::error::Error + Send + Sync> = "no attempt".into();
    for _ in 0..20 {
        let probe = std::net::TcpListener::bind("127.0.0.1:0").and_then(|l| l.local_addr());
        let port = match probe {
            Ok(a) => a.port(),
            Err(e) => {
                last = e.into();
                continue;
            }
        };
        let endpoint = format!("tcp/127.0.0.1:{port}");
        match ZenohOptions::listening(&endpoint).open() {
            Ok(s) => return Ok((s, endpoint)),
            Err(e) => last = e.into(),
        }
    }
    Err(LiveError::NoFreePort { source: last })
}
