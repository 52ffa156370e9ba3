//! `std_msgs/msg/Header` and `std_msgs/msg/String`.

use serde::{Deserialize, Serialize};

use crate::builtin_interfaces::Time;
use crate::message::ros_message;

/// `std_msgs/msg/Header`: when and in which frame (ROS 2 has no `seq`).
#[derive(Debug, Clone, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub struct Header {
    /// When the data was acquired.
    pub stamp: Time,
    /// The coordinate frame the data is expressed in.
    pub frame_id: String,
}

impl Header {
    /// A header with the given stamp and frame.
    pub fn new(stamp: Time, frame_id: impl Into<String>) -> Self {
        Header { stamp, frame_id: frame_id.into() }
    }
}

ros_message!(Header, "std_msgs/msg/Header", "builtin_interfaces/Time stamp\nstring frame_id\n", [Time]);

/// `std_msgs/msg/String`: one UTF-8 string (pia's diagnostics carry JSON
/// text in it). Named `StringMsg` so it does not shadow [`String`].
#[derive(Debug, Clone, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub struct StringMsg {
    /// The text.
    pub data: String,
}

impl StringMsg {
    /// A message carrying `data`.
    pub fn new(data: impl Into<String>) -> Self {
        StringMsg { data: data.into() }
    }
}

ros_message!(StringMsg, "std_msgs/msg/String", "string data\n", []);

/// `rosgraph_msgs/msg/Clock`: the simulated time a ROS 2 graph follows with
/// `use_sim_time` (published on `/clock`).
#[derive(Debug, Clone, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub struct Clock {
    /// The current simulated time.
    pub clock: Time,
}

ros_message!(Clock, "rosgraph_msgs/msg/Clock", "builtin_interfaces/Time clock\n", [Time]);
