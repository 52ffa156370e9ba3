//! What the predictor service counts, and what became of each tick.

use serde::{Deserialize, Serialize};

/// Counts of everything the service received and refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct ServiceCounters {
    /// Payloads received (those refused, dropped or not kept included).
    pub received: u64,
    /// Payloads that did not decode as the key's message type (wrong schema, garbage).
    pub bad_cdr: u64,
    /// Messages with NaN or infinite values where a number is required.
    pub non_finite: u64,
    /// Messages with values no robot reports (`pia_forcemodel::LIMITS`: a coordinate past
    /// 10 km, a force past 1 kN, a speed past the limits), as the windows refuse them.
    #[serde(default)]
    pub implausible: u64,
    /// Messages older than the newest of their kind for the robot (late or out of order).
    pub out_of_order: u64,
    /// Messages from a robot beyond `max_robots`.
    pub refused_robots: u64,
    /// Frames assembled and encoded.
    pub frames: u64,
    /// Ticks whose frame could not be assembled (a sensor missing beyond repair): the window restarts.
    pub gaps: u64,
    /// Frames with a sensor message held over from an earlier tick, and ticks whose lost
    /// environment force was filled in with the held one (repair).
    pub repaired: u64,
    /// Predictions made.
    pub predictions: u64,
    /// Robots forgotten after going quiet.
    pub forgotten: u64,
    /// Tick resolutions dropped because nobody took them ([`Service::take_resolved`]).
    pub resolutions_dropped: u64,
    /// Robots whose lab announced a new run under a known name (their state started afresh).
    pub runs_restarted: u64,
    /// Messages stamped ahead of the robot's clock by more than the tolerance (refused).
    #[serde(default)]
    pub future_stamps: u64,
    /// Stamps that are not times (nanoseconds ≥ 10⁹, negative seconds; refused).
    #[serde(default)]
    pub bad_stamps: u64,
    /// `/clock` readings refused (a step back, or a jump beyond `max_clock_step_s`).
    #[serde(default)]
    pub clock_refused: u64,
    /// Payloads over [`MAX_INPUT_BYTES`] (refused unread).
    #[serde(default)]
    pub too_large: u64,
    /// Robots without a full sensor set whose slot went to a new name.
    #[serde(default)]
    pub evicted: u64,
    /// Payloads the transport dropped before the service saw them (its queue was full: a flood).
    #[serde(default)]
    pub queue_dropped: u64,
    /// Real-time robots' ticks framed but not predicted: their inputs had waited past a
    /// period in the transport's queue (the service was behind, and the robot's next
    /// tick, already waiting, supersedes the prediction).
    #[serde(default)]
    pub shed: u64,
    /// The same for a robot this service only keeps for a hand-over (a runner-up's: its
    /// server answers the tick; a late one cannot be handed over).
    #[serde(default)]
    pub shed_kept: u64,
    /// Ticks predicted at a hand-over: a robot's newest tick, framed while its server
    /// still counted, that no service had answered when the server went.
    #[serde(default)]
    pub handed_over: u64,
    /// Payloads of robots this service neither serves nor keeps for a hand-over (a
    /// fleet's other services' robots): taken off the wire and let go unread.
    #[serde(default)]
    pub not_kept: u64,
}

/// What became of one tick (one environment force) of a robot: the service's answer
/// that a lock-step lab and controller wait for.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TickResolution {
    /// The robot.
    pub robot: String,
    /// The tick's stamp [ns].
    pub stamp_ns: u64,
    /// A frame was pushed into the robot's window (a prediction follows if the window is full).
    pub frame: bool,
    /// Why no frame, when none.
    pub reason: Option<String>,
}
