//! Decoded run messages with their log time (the enum itself is the wire crate's).

pub use pia_msgs::{RunMessage, TopicKind};

/// One message of a run with its log time and topic.
#[derive(Debug, Clone, PartialEq)]
pub struct Stamped {
    /// MCAP log time, ns.
    pub log_time_ns: u64,
    /// The topic it was recorded on.
    pub topic: String,
    /// The decoded message.
    pub msg: RunMessage,
}
