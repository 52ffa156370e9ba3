//! pia on the wire: the Zenoh adapters around the I/O-free cores.
//!
//! - [`serve`]: the predictor service ([`pia_inference::Service`]) — inputs per
//!   robot in, `pia_msgs/ForcePrediction` out, a queryable for on-demand windows,
//!   a liveliness token.
//! - [`control`]: the controller process ([`pia_control::ControlNode`]) — sensors,
//!   buttons and predictions in, `cmd_vel`, environment force, goal and
//!   diagnostics out; follows the predictor's liveliness.
//! - `sim` (feature `lab`, on by default): the simulated lab (`pia_sim::World`) as a
//!   robot on the wire; `bench`, the latency and fleet benches that replay its runs.
//! - [`presence`]: a process in its key style (zenoh-bridge-ros2dds's, or rmw_zenoh's with
//!   attachments and the ROS 2 graph's liveliness tokens).
//! - [`net`]: the Zenoh session (embedded default: peer mode on loopback,
//!   multicast scouting off), [`keys`]: a robot's keys.
//! - [`secure`]: `pia secure init` — a local authority, a certificate per role and
//!   per-role Zenoh configurations with mutual TLS and access rules.
//!
//! Every payload is CDR bytes exactly as ROS 2 puts them on the wire
//! (zenoh-bridge-ros2dds), so the same controller runs against the simulated
//! lab and a real robot's bridge.

#[cfg(feature = "lab")]
pub mod bench;
pub mod control;
pub mod fleet;
pub mod keys;
pub mod lockstep;
pub mod net;
pub mod presence;
pub mod secure;
pub mod serve;
#[cfg(feature = "lab")]
pub mod sim;

#[cfg(feature = "lab")]
pub use bench::{
    Arrival, FleetOptions, FleetReport, LatencyOptions, LatencyReport, RobotLoad, fleet, latency, recorded_ticks, services_seen,
};
pub use control::{ControlCounters, ControlOptions, ControlReport, Tap, TapFn, run_controller};
pub use keys::{CONTROLLER_TOKEN_PREFIX, PREDICT_QUERY_KEY, PREDICTOR_TOKEN_PREFIX, RobotKeys, predictor_of};
pub use lockstep::{Pacing, PeerRole, SyncAck, SyncHello, TickStatus};
pub use net::{
    DEFAULT_ENDPOINT, KeysFlag, Mode, RosDistro, WireSecurity, ZenohOptions, free_loopback_port, open_rendezvous, wait_for_peers,
};
pub use presence::{Graph, Inlet, Outlet, WireStats};
pub use secure::{DEFAULT_SECURE_ENDPOINT, Identity, InitOptions, InitReport, SecureError, SecureManifest};
pub use serve::{MAX_QUERY_BYTES, ServeOptions, run_service};
#[cfg(feature = "lab")]
pub use sim::{SimLiveCounters, SimLiveOptions, run_live_episode};

/// Why a live process cannot go on. Every variant keeps the error it came from
/// as its [`source`](std::error::Error::source), so `{:#}` prints the whole chain.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    /// A Zenoh configuration that cannot be read, or a value Zenoh refuses.
    #[error("zenoh configuration: {what}")]
    Config {
        /// The file or the `key = value` set.
        what: String,
        /// Zenoh's reason.
        #[source]
        source: zenoh::Error,
    },
    /// A file given to the live processes (a Zenoh config) that is missing, not a
    /// regular file or larger than a configuration may be.
    #[error(transparent)]
    File(#[from] pia_files::FileError),
    /// A secure folder's role file that does not fit the process (a robot its rules do not cover).
    #[error(transparent)]
    Secure(#[from] SecureError),
    /// Endpoints beyond loopback without a secure configuration, and no `insecure`.
    #[error(
        "{endpoint} is beyond loopback and the configuration is not secure: any process that reaches it could drive the robot. Use a `pia secure init` role file (--zenoh-config), or pass --insecure to accept it"
    )]
    Insecure {
        /// The first such endpoint.
        endpoint: String,
    },
    /// A name or type rmw_zenoh's graph cannot carry.
    #[error("rmw_zenoh")]
    Rmw(#[from] pia_msgs::rmw::RmwError),
    /// A topic that makes no Zenoh key.
    #[error("a topic's key")]
    Key(#[from] pia_msgs::KeyError),
    /// Zenoh refused (an endpoint in use, a key that cannot be declared, ...).
    #[error("zenoh: {what}")]
    Zenoh {
        /// What was being done (`subscribing KEY`, `opening the session`, ...).
        what: String,
        /// Zenoh's reason.
        #[source]
        source: zenoh::Error,
    },
    /// No loopback port could be listened on (20 tries).
    #[error("no free loopback port to listen on")]
    NoFreePort {
        /// The last try's reason.
        #[source]
        source: Box<dyn std::error::Error + Send + Sync + 'static>,
    },
    /// A message that cannot be encoded.
    #[error("encoding {what}")]
    Encode {
        /// The message.
        what: &'static str,
        /// The encoder's reason.
        #[source]
        source: pia_msgs::CdrError,
    },
    /// The predictor service failed.
    #[error("predictor")]
    Service(#[from] pia_inference::ServiceError),
    /// The simulated lab refused a scenario or a run.
    #[cfg(feature = "lab")]
    #[error("the simulated lab")]
    Sim(#[from] pia_sim::SimError),
    /// The bench's recorded run has no complete tick to replay.
    #[error("the recorded run has no complete tick")]
    NoCompleteTick,
    /// The bench's load generator did not meet the service.
    #[error("the load generator could not reach {endpoint}")]
    Unreachable {
        /// The service's endpoint.
        endpoint: String,
    },
    /// A worker thread panicked (its message is in the log).
    #[error("the {0} thread panicked")]
    Panicked(&'static str),
}

impl LiveError {
    /// A Zenoh failure while doing `what`.
    pub(crate) fn zenoh(what: impl Into<String>, source: zenoh::Error) -> Self {
        LiveError::Zenoh { what: what.into(), source }
    }
}
