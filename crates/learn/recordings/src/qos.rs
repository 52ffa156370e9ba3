//! The `offered_qos_profiles` channel metadata rosbag2 reads and writes.

/// The channel metadata key rosbag2 stores a topic's offered QoS under.
pub const QOS_METADATA_KEY: &str = "offered_qos_profiles";

/// Durability of a recorded topic's offered QoS profile: the wire's, one type
/// ([`pia_msgs::TopicKind::durability`] says which topics are latched).
pub use pia_msgs::rmw::Durability;

/// The `offered_qos_profiles` YAML of one publisher: keep last 10,
/// reliable, the given durability, infinite deadline, lifespan and lease,
/// automatic liveliness.
///
/// The policies are written as integers (`rmw_qos_*_policy_t` values), the
/// form rosbag2 writes up to metadata version 8 (Humble, which TIAGo
/// runs) and that newer rosbag2 still detects and reads; the layout is
/// yaml-cpp's `Dump` of rosbag2's node: a one-element list, keys in
/// rosbag2's order, no trailing newline.
pub fn offered_qos_profiles(durability: Durability) -> String {
    // rmw: KEEP_LAST = 1, RELIABLE = 1, TRANSIENT_LOCAL = 1, VOLATILE = 2, AUTOMATIC = 1.
    let durability = match durability {
        Durability::TransientLocal => 1,
        Durability::Volatile => 2,
    };
    // RMW_DURATION_INFINITE as rosbag2 dumps it.
    let infinite = "\n    sec: 9223372036\n    nsec: 854775807";
    format!(
        "- history: 1\n  depth: 10\n  reliability: 1\n  durability: {durability}\n  deadline:{infinite}\n  lifespan:{infinite}\n  \
         liveliness: 1\n  liveliness_lease_duration:{infinite}\n  avoid_ros_namespace_conventions: false"
    )
}
