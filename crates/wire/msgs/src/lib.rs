//! pia's wire: ROS 2 message types, their CDR codec, ros2msg schemas, topic names and Zenoh key expressions.
//!
//! - [`to_cdr`] / [`from_cdr`]: plain CDR (XCDR1, little endian), the
//!   4-byte encapsulation header included, byte-exact with what ROS 2,
//!   zenoh-bridge-ros2dds and MCAP's `cdr` encoding carry.
//! - [`RosMessage`]: every message type's ROS 2 name, `.msg` definition,
//!   `ros2msg` schema text ([`RosMessage::schema_text`]) and
//!   [`encode`](RosMessage::encode) / [`decode`](RosMessage::decode).
//! - Standard types: [`Time`], [`Header`], [`StringMsg`] (`std_msgs/String`), [`LaserScan`], the
//!   `geometry_msgs` ([`WrenchStamped`], [`Twist`], [`PoseStamped`], ...),
//!   [`Odometry`], [`TFMessage`]; pia's own (`pia_msgs`, `.msg` files in
//!   `crates/wire/msgs/msg/`): [`ButtonCommand`], [`ForcePrediction`], [`RunInfo`].
//! - [`TickDiagnostics`]: `/pia/diagnostics`, the controller's state at one tick, with
//!   its vocabulary ([`Role`], [`Configuration`], [`PlanStatus`], [`StopReason`], [`Fallback`]).
//! - [`Topics`], [`Keys`], [`topic_to_key`]: topic names and the Zenoh keys
//!   zenoh-bridge-ros2dds gives them.
//! - [`rmw`]: rmw_zenoh's wire — RIHS01 type hashes from these schemas, its topic
//!   keys, sample attachments and the liveliness tokens of the ROS 2 graph.
//!
//! # Wire format
//!
//! Plain CDR as ROS 2 uses it: the header `00 01 00 00` (`CDR_LE`);
//! primitives aligned to their size, counted from after the header;
//! strings as a `u32` length counting the NUL, the bytes, the NUL;
//! sequences as a `u32` count and the elements; fixed arrays
//! (`float64[36]`) as bare elements; fields in `.msg` order. Decoding
//! ignores the two option bytes, accepts up to 3 zero bytes of end padding
//! (CycloneDDS pads to a multiple of 4), and rejects big-endian CDR, XCDR2
//! and parameter lists ([`CdrError::UnsupportedEncapsulation`]). It never
//! panics on any input.
//!
//! ```
//! use pia_msgs::{Header, RosMessage, Time, Twist};
//!
//! let cmd = Twist::planar(0.3, 0.1);
//! let bytes = cmd.encode()?;
//! assert_eq!(bytes[..4], [0x00, 0x01, 0x00, 0x00]);
//! assert_eq!(bytes.len(), 4 + 6 * 8);
//! assert_eq!(Twist::decode(&bytes)?, cmd);
//! assert!(Twist::schema_text().contains("MSG: geometry_msgs/Vector3"));
//! # Ok::<(), pia_msgs::CdrError>(())
//! ```

mod builtin_interfaces;
mod cdr;
mod clock_guard;
mod condition;
mod diagnostics;
mod geometry_msgs;
mod keys;
mod message;
mod nav_msgs;
mod pia_msgs;
pub mod protocol;
pub mod rmw;
mod sensor_msgs;
mod std_msgs;
mod tf2_msgs;
mod topic_message;

pub use builtin_interfaces::{Time, TimeError};
pub use cdr::{CDR_LE_HEADER, CdrError, ENCAPSULATION_HEADER_LEN, from_cdr, to_cdr};
pub use clock_guard::{ClockGuard, ClockJump};
pub use condition::{Condition, UnknownCondition};
pub use diagnostics::{
    Configuration, ControllerState, DIAGNOSTICS_SCHEMA_VERSION, Fallback, PlanStatus, Role, StopReason, TickDiagnostics, Velocity,
};
pub use geometry_msgs::{
    Point, Pose, PoseStamped, PoseWithCovariance, Quaternion, Transform, TransformStamped, Twist, TwistStamped,
    TwistWithCovariance, Vector3, Wrench, WrenchStamped,
};
pub use keys::{KeyError, KeyStyle, Keys, RobotPattern, Topics, topic_to_key};
pub use message::{MessageSchema, RosMessage, SCHEMA_SEPARATOR};
pub use nav_msgs::{MapMetaData, OccupancyGrid, Odometry};
pub use pia_msgs::{
    Button, ButtonCommand, ButtonError, ForcePrediction, ForcePredictionError, IntentionRequest, IntentionRequestError, Outcome,
    RunInfo,
};
pub use sensor_msgs::LaserScan;
pub use std_msgs::{Clock, Header, StringMsg};
pub use tf2_msgs::TFMessage;
pub use topic_message::{RunMessage, TopicKind};

/// The schema of every message type this crate defines, standard types
/// first (for registering schemas up front, e.g. in an MCAP writer).
pub const ALL_SCHEMAS: &[&MessageSchema] = &[
    &<Time as RosMessage>::SCHEMA,
    &<Header as RosMessage>::SCHEMA,
    &<StringMsg as RosMessage>::SCHEMA,
    &<LaserScan as RosMessage>::SCHEMA,
    &<Vector3 as RosMessage>::SCHEMA,
    &<Point as RosMessage>::SCHEMA,
    &<Quaternion as RosMessage>::SCHEMA,
    &<Pose as RosMessage>::SCHEMA,
    &<PoseStamped as RosMessage>::SCHEMA,
    &<PoseWithCovariance as RosMessage>::SCHEMA,
    &<Twist as RosMessage>::SCHEMA,
    &<TwistStamped as RosMessage>::SCHEMA,
    &<TwistWithCovariance as RosMessage>::SCHEMA,
    &<Wrench as RosMessage>::SCHEMA,
    &<WrenchStamped as RosMessage>::SCHEMA,
    &<Transform as RosMessage>::SCHEMA,
    &<TransformStamped as RosMessage>::SCHEMA,
    &<Odometry as RosMessage>::SCHEMA,
    &<MapMetaData as RosMessage>::SCHEMA,
    &<OccupancyGrid as RosMessage>::SCHEMA,
    &<TFMessage as RosMessage>::SCHEMA,
    &<ButtonCommand as RosMessage>::SCHEMA,
    &<ForcePrediction as RosMessage>::SCHEMA,
    &<IntentionRequest as RosMessage>::SCHEMA,
    &<RunInfo as RosMessage>::SCHEMA,
];
