//! The lab's synchronisation protocol on the wire: its messages are typed once in
//! [`pia_msgs::protocol`] (the hello, the answers, the per-tick status); this module
//! re-exports them for the adapters.

pub use pia_msgs::protocol::{
    Pacing, PeerRole, SAME_TICK_NS, SyncAck, SyncError, SyncHello, TickStatus, decode, encode, tick_answered,
};

/// Seconds as a duration; negative or NaN → zero, too large → a day.
pub(crate) fn secs(s: f64) -> std::time::Duration {
    std::time::Duration::try_from_secs_f64(s.clamp(0.0, 86_400.0)).unwrap_or(std::time::Duration::ZERO)
}
