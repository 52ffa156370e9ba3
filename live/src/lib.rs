//! pia on the wire: the Zenoh adapters around the I/O-free cores.
//!
//! - [`serve`]: the predictor service ([`pia_inference::Service`]) — inputs per
//!   robot in, `pia_msgs/ForcePrediction` out, a queryable for on-demand windows,
//!   a liveliness token.
//! - [`control`]: the controller process ([`pia_control::ControlNode`]) — sensors,
//!   buttons and predictions in, `cmd_vel`, environment force, goal and
//!   diagnostics out; follows the predictor's liveliness.
//! - [`sim`]: the simulated lab ([`pia_sim::World`]) as a robot on the wire.
//! - [`net`]: the Zenoh session (embedded default: peer mode on loopback,
//!   multicast scouting off), [`keys`]: a robot's keys.
//!
//! Every payload is CDR bytes exactly as ROS 2 puts them on the wire
//! (zenoh-bridge-ros2dds), so the same controller runs against the simulated
//! lab and a real robot's bridge.

pub mod bench;
pub mod control;
pub mod keys;
pub mod lockstep;
pub mod net;
pub mod serve;
pub mod sim;

pub use bench::{LatencyOptions, LatencyReport, latency, recorded_ticks};
pub use control::{ControlCounters, ControlOptions, ControlReport, run_controller};
pub use keys::{CONTROLLER_TOKEN_PREFIX, PREDICT_QUERY_KEY, PREDICTOR_TOKEN_PREFIX, RobotKeys, predictor_of, robot_of};
pub use lockstep::{Pacing, PeerRole, SyncAck, SyncHello, TickStatus};
pub use net::{DEFAULT_ENDPOINT, Mode, ZenohOptions, open_rendezvous, wait_for_peers};
pub use serve::{ServeOptions, run_service};
pub use sim::{SimLiveCounters, SimLiveOptions, run_live_episode};

/// Why a live process cannot go on.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LiveError {
    /// A bad setting (a Zenoh config value, a key).
    #[error("configuration: {0}")]
    Config(String),
    /// Zenoh refused (an endpoint in use, a key that cannot be declared, ...).
    #[error("zenoh: {0}")]
    Zenoh(String),
    /// The predictor service failed.
    #[error("predictor: {0}")]
    Service(String),
}

impl From<pia_inference::ServiceError> for LiveError {
    fn from(e: pia_inference::ServiceError) -> Self {
        LiveError::Service(e.to_string())
    }
}
