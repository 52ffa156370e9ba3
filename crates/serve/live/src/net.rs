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

/// `--keys`: how ROS 2 topics appear as Zenoh keys.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum KeysFlag {
    /// zenoh-bridge-ros2dds's: `tiago/scan`.
    #[default]
    Bridge,
    /// rmw_zenoh's: `0/tiago/scan/<type>/<hash>`, with each sample's attachment.
    #[cfg_attr(feature = "clap", value(name = "rmw_zenoh"))]
    RmwZenoh,
}

/// `--ros-distro`: the robot's ROS 2 distribution, for rmw_zenoh's keys.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum RosDistro {
    /// Humble (rmw_zenoh 0.1.x: no type hashes).
    Humble,
    /// Jazzy.
    #[default]
    Jazzy,
    /// Kilted.
    Kilted,
    /// Rolling.
    Rolling,
}

impl KeysFlag {
    /// The key style of this choice on ROS domain `domain` of `distro`.
    pub fn style(self, domain: u32, distro: RosDistro) -> pia_msgs::KeyStyle {
        match self {
            KeysFlag::RmwZenoh => pia_msgs::KeyStyle::RmwZenoh { domain, humble: distro == RosDistro::Humble },
            KeysFlag::Bridge => pia_msgs::KeyStyle::Bridge,
        }
    }
}

/// Zenoh mode.
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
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
    /// Accept endpoints beyond loopback without a secure configuration (mutual TLS).
    pub insecure: bool,
}

/// An endpoint's parts (`proto/host:port[#…|?…]`): the protocol, the host (an IPv6
/// address without its brackets) and the port text, if any.
pub(crate) fn endpoint_parts(endpoint: &str) -> Option<(&str, &str, Option<&str>)> {
    let (proto, rest) = endpoint.split_once('/')?;
    let rest = rest.split(['#', '?']).next().unwrap_or(rest);
    let (host, port) = match rest.rsplit_once(':') {
        Some((h, p)) => (h, Some(p)),
        None => (rest, None),
    };
    Some((proto, host.trim_start_matches('[').trim_end_matches(']'), port))
}

/// Whether an endpoint stays on this machine.
fn is_loopback(endpoint: &str) -> bool {
    endpoint_parts(endpoint)
        .is_some_and(|(_, host, _)| host == "localhost" || host.parse::<std::net::IpAddr>().is_ok_and(|ip| ip.is_loopback()))
}

/// A loopback TCP port free a moment ago (the OS's pick; another process may take it
/// before it is listened on).
///
/// # Errors
/// The OS's, when no port could be bound.
pub fn free_loopback_port() -> std::io::Result<u16> {
    std::net::TcpListener::bind("127.0.0.1:0").and_then(|l| l.local_addr()).map(|a| a.port())
}

/// Every string in a JSON value (endpoint lists may be lists or maps by mode).
fn strings(v: &serde_json::Value, out: &mut Vec<String>) {
    match v {
        serde_json::Value::String(s) => out.push(s.clone()),
        serde_json::Value::Array(a) => a.iter().for_each(|x| strings(x, out)),
        serde_json::Value::Object(o) => o.values().for_each(|x| strings(x, out)),
        _ => {}
    }
}

/// How secure a configuration is: mutual TLS on every endpoint, or not.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct WireSecurity {
    /// Mutual TLS is on and every endpoint is `tls/` (or `quic/`).
    pub secure: bool,
    /// The endpoints (connect and listen).
    pub endpoints: Vec<String>,
}

impl WireSecurity {
    /// Reads a configuration's security.
    pub fn of(c: &zenoh::Config) -> WireSecurity {
        let json = |k: &str| c.get_json(k).ok().and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok());
        let mut endpoints = Vec::new();
        for k in ["connect/endpoints", "listen/endpoints"] {
            if let Some(v) = json(k) {
                strings(&v, &mut endpoints);
            }
        }
        let mtls = json("transport/link/tls/enable_mtls").is_some_and(|v| v == serde_json::Value::Bool(true));
        let tls_only = endpoints.iter().all(|e| e.starts_with("tls/") || e.starts_with("quic/"));
        WireSecurity { secure: mtls && tls_only && !endpoints.is_empty(), endpoints }
    }

    /// The first endpoint beyond loopback, if any.
    pub fn beyond_loopback(&self) -> Option<&str> {
        self.endpoints.iter().map(String::as_str).find(|e| !is_loopback(e))
    }
}

static INSECURE_WARNED: std::sync::Once = std::sync::Once::new();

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
            // Samples carry timestamps (a transient-local publisher's cache orders by them).
            set("timestamping/enabled", "{ router: true, peer: true, client: true }".into())?;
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

    /// The configuration, checked: without mutual TLS on every endpoint, endpoints
    /// beyond loopback are refused unless `insecure`, and the process says once that
    /// any local process may publish to the robot.
    ///
    /// # Errors
    /// As [`ZenohOptions::config`]; [`LiveError::Insecure`].
    pub fn checked_config(&self) -> Result<zenoh::Config, LiveError> {
        let c = self.config()?;
        let sec = WireSecurity::of(&c);
        if !sec.secure {
            let beyond = sec.beyond_loopback().map(str::to_owned);
            if let (Some(endpoint), false) = (&beyond, self.insecure) {
                return Err(LiveError::Insecure { endpoint: endpoint.clone() });
            }
            INSECURE_WARNED.call_once(|| match &beyond {
                Some(e) => tracing::warn!(
                    endpoint = %e,
                    "--insecure: no mutual TLS, and {e} is beyond loopback: any process that reaches it may publish to the robot"
                ),
                None => tracing::warn!(
                    "no secure configuration: the wire stays on loopback, and any local process may publish to the robot (pia secure init makes one)"
                ),
            });
        }
        Ok(c)
    }

    /// Opens the session (with [`ZenohOptions::checked_config`]).
    ///
    /// # Errors
    /// [`LiveError::Config`], [`LiveError::Insecure`] or [`LiveError::Zenoh`] (an endpoint in use, ...).
    pub fn open(&self) -> Result<Session, LiveError> {
        let c = self.checked_config()?;
        zenoh::open(c).wait().map_err(|e| LiveError::zenoh("opening the session", e))
    }
}

impl ZenohOptions {
    /// Opens the session of `robot`'s lab or controller: as [`ZenohOptions::open`], after
    /// checking that the rules of a `pia secure init` folder's role file cover `robot`
    /// (else every key it puts would be denied, silently).
    ///
    /// # Errors
    /// [`LiveError::Secure`]; as [`ZenohOptions::open`].
    pub fn open_for_robot(&self, robot: &str) -> Result<Session, LiveError> {
        if let Some(f) = &self.config_file {
            crate::secure::check_robot(f, robot)?;
        }
        self.open()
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
        let port = match free_loopback_port() {
            Ok(p) => p,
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
