//! Every message a pia robot's topics carry, as one typed enum keyed by the configured topic names.

use std::collections::BTreeMap;

use crate::{
    ButtonCommand, CdrError, ForcePrediction, IntentionRequest, LaserScan, MessageSchema, Odometry, PoseStamped, RosMessage,
    RunInfo, StringMsg, TFMessage, Time, Topics, Twist, WrenchStamped,
};

/// A decoded message of one of a robot's topics (recorded in a run, or on the wire).
#[derive(Debug, Clone, PartialEq)]
pub enum RunMessage {
    /// [`Topics::scan`]: `sensor_msgs/msg/LaserScan`.
    Scan(LaserScan),
    /// [`Topics::wrist_ft`]: `geometry_msgs/msg/WrenchStamped`.
    WristFt(WrenchStamped),
    /// [`Topics::odom`]: `nav_msgs/msg/Odometry` (boxed: two 6×6 covariances).
    Odom(Box<Odometry>),
    /// [`Topics::cmd_vel`]: `geometry_msgs/msg/Twist`.
    CmdVel(Twist),
    /// [`Topics::tf`]: `tf2_msgs/msg/TFMessage`.
    Tf(TFMessage),
    /// [`Topics::tf_static`]: `tf2_msgs/msg/TFMessage`.
    TfStatic(TFMessage),
    /// [`Topics::env_force`]: `geometry_msgs/msg/WrenchStamped`.
    EnvForce(WrenchStamped),
    /// [`Topics::goal`]: `geometry_msgs/msg/PoseStamped`.
    Goal(PoseStamped),
    /// [`Topics::buttons`]: `pia_msgs/msg/ButtonCommand`.
    Buttons(ButtonCommand),
    /// [`Topics::prediction`]: `pia_msgs/msg/ForcePrediction`.
    Prediction(ForcePrediction),
    /// [`Topics::request`]: `pia_msgs/msg/IntentionRequest`.
    Request(IntentionRequest),
    /// [`Topics::human_pose`]: `geometry_msgs/msg/PoseStamped`.
    HumanPose(PoseStamped),
    /// [`Topics::robot_pose`]: `geometry_msgs/msg/PoseStamped`.
    RobotPose(PoseStamped),
    /// [`Topics::run_info`]: `pia_msgs/msg/RunInfo`.
    RunInfo(RunInfo),
    /// [`Topics::diagnostics`]: `std_msgs/msg/String` holding JSON text.
    Diagnostics(StringMsg),
    /// A topic that is none of [`Topics`]; not decoded.
    Other {
        /// The topic.
        topic: String,
        /// Its channel's schema name (empty when it has none).
        schema_name: String,
    },
}

impl RunMessage {
    /// The header stamp, for the messages that have a header.
    pub fn stamp(&self) -> Option<Time> {
        Some(match self {
            RunMessage::Scan(m) => m.header.stamp,
            RunMessage::WristFt(m) | RunMessage::EnvForce(m) => m.header.stamp,
            RunMessage::Odom(m) => m.header.stamp,
            RunMessage::Goal(m) | RunMessage::HumanPose(m) | RunMessage::RobotPose(m) => m.header.stamp,
            RunMessage::Buttons(m) => m.header.stamp,
            RunMessage::Prediction(m) => m.header.stamp,
            RunMessage::Request(m) => m.header.stamp,
            _ => return None,
        })
    }

    /// The topic kind of this message (`None` for [`RunMessage::Other`]).
    pub fn kind(&self) -> Option<TopicKind> {
        Some(match self {
            RunMessage::Scan(_) => TopicKind::Scan,
            RunMessage::WristFt(_) => TopicKind::WristFt,
            RunMessage::Odom(_) => TopicKind::Odom,
            RunMessage::CmdVel(_) => TopicKind::CmdVel,
            RunMessage::Tf(_) => TopicKind::Tf,
            RunMessage::TfStatic(_) => TopicKind::TfStatic,
            RunMessage::EnvForce(_) => TopicKind::EnvForce,
            RunMessage::Goal(_) => TopicKind::Goal,
            RunMessage::Buttons(_) => TopicKind::Buttons,
            RunMessage::Prediction(_) => TopicKind::Prediction,
            RunMessage::Request(_) => TopicKind::Request,
            RunMessage::HumanPose(_) => TopicKind::HumanPose,
            RunMessage::RobotPose(_) => TopicKind::RobotPose,
            RunMessage::RunInfo(_) => TopicKind::RunInfo,
            RunMessage::Diagnostics(_) => TopicKind::Diagnostics,
            RunMessage::Other { .. } => return None,
        })
    }

    /// The topic this message goes on under `topics` (for [`RunMessage::Other`], its own).
    pub fn topic<'a>(&'a self, topics: &'a Topics) -> &'a str {
        match self.kind() {
            Some(k) => k.topic(topics),
            None => match self {
                RunMessage::Other { topic, .. } => topic,
                _ => "",
            },
        }
    }

    /// CDR bytes of the message, header included (`Other` has none: an error).
    pub fn encode(&self) -> Result<Vec<u8>, CdrError> {
        match self {
            RunMessage::Scan(m) => m.encode(),
            RunMessage::WristFt(m) | RunMessage::EnvForce(m) => m.encode(),
            RunMessage::Odom(m) => m.encode(),
            RunMessage::CmdVel(m) => m.encode(),
            RunMessage::Tf(m) | RunMessage::TfStatic(m) => m.encode(),
            RunMessage::Goal(m) | RunMessage::HumanPose(m) | RunMessage::RobotPose(m) => m.encode(),
            RunMessage::Buttons(m) => m.encode(),
            RunMessage::Prediction(m) => m.encode(),
            RunMessage::Request(m) => m.encode(),
            RunMessage::RunInfo(m) => m.encode(),
            RunMessage::Diagnostics(m) => m.encode(),
            RunMessage::Other { .. } => Err(CdrError::Unsupported("an undecoded message has no CDR form")),
        }
    }

    /// The ROS 2 type name of the message (for [`RunMessage::Other`], its schema name).
    pub fn type_name(&self) -> &str {
        match self {
            RunMessage::Scan(_) => LaserScan::TYPE_NAME,
            RunMessage::WristFt(_) | RunMessage::EnvForce(_) => WrenchStamped::TYPE_NAME,
            RunMessage::Odom(_) => Odometry::TYPE_NAME,
            RunMessage::CmdVel(_) => Twist::TYPE_NAME,
            RunMessage::Tf(_) | RunMessage::TfStatic(_) => TFMessage::TYPE_NAME,
            RunMessage::Goal(_) | RunMessage::HumanPose(_) | RunMessage::RobotPose(_) => PoseStamped::TYPE_NAME,
            RunMessage::Buttons(_) => ButtonCommand::TYPE_NAME,
            RunMessage::Prediction(_) => ForcePrediction::TYPE_NAME,
            RunMessage::Request(_) => IntentionRequest::TYPE_NAME,
            RunMessage::RunInfo(_) => RunInfo::TYPE_NAME,
            RunMessage::Diagnostics(_) => StringMsg::TYPE_NAME,
            RunMessage::Other { schema_name, .. } => schema_name,
        }
    }
}

/// Which of [`Topics`] a topic is, and so which type it must carry.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
#[allow(missing_docs)]
pub enum TopicKind {
    Scan,
    WristFt,
    Odom,
    CmdVel,
    Tf,
    TfStatic,
    EnvForce,
    Goal,
    Buttons,
    Prediction,
    Request,
    HumanPose,
    RobotPose,
    RunInfo,
    Diagnostics,
}

impl TopicKind {
    /// Every kind, in [`Topics`]' order.
    pub const ALL: [TopicKind; 15] = [
        TopicKind::Scan,
        TopicKind::WristFt,
        TopicKind::Odom,
        TopicKind::CmdVel,
        TopicKind::Tf,
        TopicKind::TfStatic,
        TopicKind::EnvForce,
        TopicKind::Goal,
        TopicKind::Buttons,
        TopicKind::Prediction,
        TopicKind::Request,
        TopicKind::HumanPose,
        TopicKind::RobotPose,
        TopicKind::RunInfo,
        TopicKind::Diagnostics,
    ];

    /// Topic name → kind for `topics` (the first kind wins if two share a name).
    pub fn map(topics: &Topics) -> BTreeMap<String, TopicKind> {
        let mut map = BTreeMap::new();
        for kind in TopicKind::ALL {
            map.entry(kind.topic(topics).to_owned()).or_insert(kind);
        }
        map
    }

    /// The topic name of this kind under `topics`.
    pub fn topic(self, topics: &Topics) -> &str {
        match self {
            TopicKind::Scan => &topics.scan,
            TopicKind::WristFt => &topics.wrist_ft,
            TopicKind::Odom => &topics.odom,
            TopicKind::CmdVel => &topics.cmd_vel,
            TopicKind::Tf => &topics.tf,
            TopicKind::TfStatic => &topics.tf_static,
            TopicKind::EnvForce => &topics.env_force,
            TopicKind::Goal => &topics.goal,
            TopicKind::Buttons => &topics.buttons,
            TopicKind::Prediction => &topics.prediction,
            TopicKind::Request => &topics.request,
            TopicKind::HumanPose => &topics.human_pose,
            TopicKind::RobotPose => &topics.robot_pose,
            TopicKind::RunInfo => &topics.run_info,
            TopicKind::Diagnostics => &topics.diagnostics,
        }
    }

    /// The durability the topic is offered with, decided here for every publisher and
    /// recorder: `/tf_static` and the run's info are latched (transient local: a late
    /// joiner gets the last), every other topic is volatile.
    pub fn durability(self) -> crate::rmw::Durability {
        match self {
            TopicKind::TfStatic | TopicKind::RunInfo => crate::rmw::Durability::TransientLocal,
            _ => crate::rmw::Durability::Volatile,
        }
    }

    /// The schema of the type the topic carries.
    pub fn schema(self) -> &'static MessageSchema {
        match self {
            TopicKind::Scan => &<LaserScan as RosMessage>::SCHEMA,
            TopicKind::WristFt | TopicKind::EnvForce => &<WrenchStamped as RosMessage>::SCHEMA,
            TopicKind::Odom => &<Odometry as RosMessage>::SCHEMA,
            TopicKind::CmdVel => &<Twist as RosMessage>::SCHEMA,
            TopicKind::Tf | TopicKind::TfStatic => &<TFMessage as RosMessage>::SCHEMA,
            TopicKind::Goal | TopicKind::HumanPose | TopicKind::RobotPose => &<PoseStamped as RosMessage>::SCHEMA,
            TopicKind::Buttons => &<ButtonCommand as RosMessage>::SCHEMA,
            TopicKind::Prediction => &<ForcePrediction as RosMessage>::SCHEMA,
            TopicKind::Request => &<IntentionRequest as RosMessage>::SCHEMA,
            TopicKind::RunInfo => &<RunInfo as RosMessage>::SCHEMA,
            TopicKind::Diagnostics => &<StringMsg as RosMessage>::SCHEMA,
        }
    }

    /// The schema name (ROS 2 type name) the topic must carry.
    pub fn type_name(self) -> &'static str {
        match self {
            TopicKind::Scan => LaserScan::TYPE_NAME,
            TopicKind::WristFt | TopicKind::EnvForce => WrenchStamped::TYPE_NAME,
            TopicKind::Odom => Odometry::TYPE_NAME,
            TopicKind::CmdVel => Twist::TYPE_NAME,
            TopicKind::Tf | TopicKind::TfStatic => TFMessage::TYPE_NAME,
            TopicKind::Goal | TopicKind::HumanPose | TopicKind::RobotPose => PoseStamped::TYPE_NAME,
            TopicKind::Buttons => ButtonCommand::TYPE_NAME,
            TopicKind::Prediction => ForcePrediction::TYPE_NAME,
            TopicKind::Request => IntentionRequest::TYPE_NAME,
            TopicKind::RunInfo => RunInfo::TYPE_NAME,
            TopicKind::Diagnostics => StringMsg::TYPE_NAME,
        }
    }

    /// Decodes CDR bytes as this kind's type.
    pub fn decode(self, cdr: &[u8]) -> Result<RunMessage, CdrError> {
        Ok(match self {
            TopicKind::Scan => RunMessage::Scan(LaserScan::decode(cdr)?),
            TopicKind::WristFt => RunMessage::WristFt(WrenchStamped::decode(cdr)?),
            TopicKind::Odom => RunMessage::Odom(Box::new(Odometry::decode(cdr)?)),
            TopicKind::CmdVel => RunMessage::CmdVel(Twist::decode(cdr)?),
            TopicKind::Tf => RunMessage::Tf(TFMessage::decode(cdr)?),
            TopicKind::TfStatic => RunMessage::TfStatic(TFMessage::decode(cdr)?),
            TopicKind::EnvForce => RunMessage::EnvForce(WrenchStamped::decode(cdr)?),
            TopicKind::Goal => RunMessage::Goal(PoseStamped::decode(cdr)?),
            TopicKind::Buttons => RunMessage::Buttons(ButtonCommand::decode(cdr)?),
            TopicKind::Prediction => RunMessage::Prediction(ForcePrediction::decode(cdr)?),
            TopicKind::Request => RunMessage::Request(IntentionRequest::decode(cdr)?),
            TopicKind::HumanPose => RunMessage::HumanPose(PoseStamped::decode(cdr)?),
            TopicKind::RobotPose => RunMessage::RobotPose(PoseStamped::decode(cdr)?),
            TopicKind::RunInfo => RunMessage::RunInfo(RunInfo::decode(cdr)?),
            TopicKind::Diagnostics => RunMessage::Diagnostics(StringMsg::decode(cdr)?),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_lists_every_kind_once_and_each_names_its_own_topic() {
        let t = Topics::default();
        let map = TopicKind::map(&t);
        assert_eq!(map.len(), TopicKind::ALL.len());
        for k in TopicKind::ALL {
            assert_eq!(map[k.topic(&t)], k);
        }
    }

    #[test]
    fn every_topic_has_a_kind_and_the_kind_decodes_its_type() {
        let topics = Topics::default();
        let map = TopicKind::map(&topics);
        assert_eq!(map.len(), topics.entries().len());
        for (_, topic) in topics.entries() {
            let kind = map[topic];
            let decoded = match kind {
                TopicKind::Scan => kind.decode(&LaserScan::default().encode().unwrap()),
                TopicKind::WristFt | TopicKind::EnvForce => kind.decode(&WrenchStamped::default().encode().unwrap()),
                TopicKind::Odom => kind.decode(&Odometry::default().encode().unwrap()),
                TopicKind::CmdVel => kind.decode(&Twist::default().encode().unwrap()),
                TopicKind::Tf | TopicKind::TfStatic => kind.decode(&TFMessage::default().encode().unwrap()),
                TopicKind::Goal | TopicKind::HumanPose | TopicKind::RobotPose => {
                    kind.decode(&PoseStamped::default().encode().unwrap())
                }
                TopicKind::Buttons => kind.decode(&ButtonCommand::default().encode().unwrap()),
                TopicKind::Prediction => kind.decode(&ForcePrediction::default().encode().unwrap()),
                TopicKind::Request => kind.decode(&IntentionRequest::default().encode().unwrap()),
                TopicKind::RunInfo => kind.decode(&RunInfo::default().encode().unwrap()),
                TopicKind::Diagnostics => kind.decode(&StringMsg::default().encode().unwrap()),
            }
            .unwrap();
            assert_eq!(decoded.type_name(), kind.type_name(), "{topic}");
            assert_eq!(decoded.topic(&topics), topic);
            assert_eq!(decoded.encode().unwrap(), decoded_bytes(&decoded));
        }
    }

    fn decoded_bytes(m: &RunMessage) -> Vec<u8> {
        let kind = m.kind().unwrap();
        let bytes = m.encode().unwrap();
        assert_eq!(&kind.decode(&bytes).unwrap(), m);
        bytes
    }

    #[test]
    fn shared_topic_names_keep_the_first_kind() {
        let topics = Topics { tf_static: "/tf".into(), ..Topics::default() };
        assert_eq!(TopicKind::map(&topics)["/tf"], TopicKind::Tf);
    }
}
