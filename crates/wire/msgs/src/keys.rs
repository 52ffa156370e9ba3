//! ROS 2 topic names and the Zenoh key expressions they map to.

use serde::{Deserialize, Serialize};

/// Why a topic (or namespace) cannot become a Zenoh key expression.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum KeyError {
    /// The topic is empty (or only `/`).
    #[error("empty topic name {topic:?}")]
    EmptyTopic {
        /// The topic as given.
        topic: String,
    },
    /// Two `/` in a row, or a trailing `/`: Zenoh keys have no empty chunks.
    #[error("{what} {name:?} has an empty chunk (`//` or a trailing `/`)")]
    EmptyChunk {
        /// `"topic"` or `"namespace"`.
        what: &'static str,
        /// The name as given.
        name: String,
    },
    /// A character a concrete Zenoh key cannot hold: the wildcards and
    /// reserved `*`, `$`, `?`, `#`, the verbatim-chunk marker `@`,
    /// whitespace or a control character.
    #[error("{what} {name:?} contains {ch:?}, which a Zenoh key expression cannot hold")]
    ForbiddenChar {
        /// `"topic"` or `"namespace"`.
        what: &'static str,
        /// The name as given.
        name: String,
        /// The offending character.
        ch: char,
    },
    /// A message type rmw_zenoh's wire cannot name (a schema that does not hash).
    #[error("the type of {topic:?}: {reason}")]
    Type {
        /// The topic.
        topic: String,
        /// Why.
        reason: String,
    },
}

/// How ROS 2 topics appear as Zenoh keys.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "style")]
pub enum KeyStyle {
    /// zenoh-bridge-ros2dds: `tiago/scan` (the namespace, then the topic).
    #[default]
    Bridge,
    /// rmw_zenoh (ROS 2 Jazzy and later on `RMW_IMPLEMENTATION=rmw_zenoh_cpp`):
    /// `<domain>/tiago/scan/sensor_msgs::msg::dds_::LaserScan_/RIHS01_…`.
    RmwZenoh {
        /// The ROS domain (`ROS_DOMAIN_ID`).
        domain: u32,
        /// Humble's rmw_zenoh (0.1.x): `TypeHashNotSupported` in place of the type hash.
        #[serde(default)]
        humble: bool,
    },
}

impl KeyStyle {
    /// The parts of the key of `topic` around its namespace: `(before, after)`, so the
    /// key under namespace `ns` is `before + ns + after` (with `ns` empty: `before +
    /// after` without the `/`). `schema` is the topic's ROS 2 type; a key pia keeps to
    /// itself (the lock-step protocol, `None`) is in the bridge's form in both styles.
    ///
    /// # Errors
    /// [`KeyError`] for a topic that makes no key, [`KeyError::Type`] for a schema
    /// that does not hash.
    pub fn parts(self, topic: &str, schema: Option<&crate::MessageSchema>) -> Result<(String, String), KeyError> {
        let body = topic_to_key(None, topic)?;
        match (self, schema) {
            (KeyStyle::RmwZenoh { domain, humble }, Some(schema)) => {
                let ty = |e: crate::rmw::RmwError| KeyError::Type { topic: topic.to_owned(), reason: e.to_string() };
                let dds = crate::rmw::dds_type_name(schema.type_name).map_err(ty)?;
                let hash = crate::rmw::hash_segment(schema, humble).map_err(ty)?;
                Ok((format!("{domain}/"), format!("/{body}/{dds}/{hash}")))
            }
            _ => Ok((String::new(), format!("/{body}"))),
        }
    }

    /// The key of `topic` under `namespace` (see [`KeyStyle::parts`]).
    ///
    /// # Errors
    /// As [`KeyStyle::parts`]; the namespace as [`topic_to_key`] checks it.
    pub fn key(self, namespace: Option<&str>, topic: &str, schema: Option<&crate::MessageSchema>) -> Result<String, KeyError> {
        let (before, after) = self.parts(topic, schema)?;
        let ns = match namespace {
            Some(ns) if !ns.trim_matches('/').is_empty() => {
                let prefix = ns.trim_matches('/');
                check_chunks("namespace", ns, prefix)?;
                prefix
            }
            _ => return Ok(format!("{before}{}", &after[1..])),
        };
        Ok(format!("{before}{ns}{after}"))
    }

    /// The key expression of `topic` under every one-chunk namespace (`*/scan`,
    /// `0/*/scan/…`), and the function that reads the namespace back from a key.
    ///
    /// # Errors
    /// As [`KeyStyle::parts`].
    pub fn any_robot(self, topic: &str, schema: Option<&crate::MessageSchema>) -> Result<RobotPattern, KeyError> {
        let (before, after) = self.parts(topic, schema)?;
        Ok(RobotPattern { expr: format!("{before}*{after}"), before, after })
    }
}

/// A topic's key under any robot's namespace ([`KeyStyle::any_robot`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RobotPattern {
    /// The key expression (`*` for the namespace).
    pub expr: String,
    before: String,
    after: String,
}

impl RobotPattern {
    /// The robot (one chunk) a key matching [`RobotPattern::expr`] belongs to.
    pub fn robot_of(&self, key: &str) -> Option<String> {
        let robot = key.strip_prefix(&self.before)?.strip_suffix(&self.after)?;
        (!robot.is_empty() && !robot.contains('/')).then(|| robot.to_owned())
    }
}

/// Checks `body` (a name with its leading `/` already stripped) as one or
/// more Zenoh key chunks.
fn check_chunks(what: &'static str, name: &str, body: &str) -> Result<(), KeyError> {
    if let Some(ch) = body.chars().find(|&c| matches!(c, '*' | '$' | '?' | '#' | '@') || c.is_whitespace() || c.is_control()) {
        return Err(KeyError::ForbiddenChar { what, name: name.to_owned(), ch });
    }
    if body.split('/').any(str::is_empty) {
        return Err(KeyError::EmptyChunk { what, name: name.to_owned() });
    }
    Ok(())
}

/// The Zenoh key zenoh-bridge-ros2dds uses for a ROS 2 topic: the topic
/// without its leading `/`, prefixed with the bridge's namespace (without
/// its leading and trailing `/`) when there is one.
///
/// `/scan` → `scan`; with namespace `/tiago`: `tiago/scan`, and
/// `/pia/env_force` → `tiago/pia/env_force`. A namespace of `None`, `""` or
/// `"/"` adds nothing.
///
/// # Errors
/// [`KeyError`] for an empty topic, an empty chunk (`a//b`, `scan/`) or a
/// character a Zenoh key cannot hold, in the topic or the namespace.
pub fn topic_to_key(namespace: Option<&str>, topic: &str) -> Result<String, KeyError> {
    let body = topic.strip_prefix('/').unwrap_or(topic);
    if body.is_empty() {
        return Err(KeyError::EmptyTopic { topic: topic.to_owned() });
    }
    check_chunks("topic", topic, body)?;
    match namespace.map(|ns| (ns, ns.trim_matches('/'))) {
        Some((ns, prefix)) if !prefix.is_empty() => {
            check_chunks("namespace", ns, prefix)?;
            Ok(format!("{prefix}/{body}"))
        }
        _ => Ok(body.to_owned()),
    }
}

macro_rules! topics {
    ($($field:ident = $default:literal: $doc:literal;)*) => {
        /// The ROS 2 topics pia uses. Every field has a default, so a TOML or
        /// JSON table that names only some topics overrides only those.
        #[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
        #[serde(default, deny_unknown_fields)]
        pub struct Topics {
            $(
                #[doc = $doc]
                #[doc = concat!("\n\nDefault `", $default, "`.")]
                pub $field: String,
            )*
        }

        impl Default for Topics {
            fn default() -> Self {
                Topics { $($field: $default.to_owned(),)* }
            }
        }

        /// The Zenoh key of each of [`Topics`] for one robot namespace, as
        /// [`topic_to_key`] maps them.
        #[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
        pub struct Keys {
            $(
                #[doc = concat!("Key of ", $doc)]
                pub $field: String,
            )*
        }

        impl Topics {
            /// `(field name, topic)` of every topic, in declaration order.
            pub fn entries(&self) -> Vec<(&'static str, &str)> {
                vec![$((stringify!($field), self.$field.as_str()),)*]
            }

            /// Every topic's Zenoh key under `namespace` (see [`topic_to_key`]).
            ///
            /// # Errors
            /// The first topic (or the namespace) that [`topic_to_key`] refuses.
            pub fn keys(&self, namespace: Option<&str>) -> Result<Keys, KeyError> {
                Ok(Keys { $($field: topic_to_key(namespace, &self.$field)?,)* })
            }

            /// Every topic's key under `namespace` in `style`, each with its type
            /// ([`crate::TopicKind::schema`]).
            ///
            /// # Errors
            /// As [`KeyStyle::key`].
            pub fn keys_in(&self, namespace: Option<&str>, style: KeyStyle) -> Result<Keys, KeyError> {
                let kinds = crate::TopicKind::map(self);
                let key = |topic: &str| style.key(namespace, topic, kinds.get(topic).map(|k| k.schema()));
                Ok(Keys { $($field: key(&self.$field)?,)* })
            }
        }

        impl Keys {
            /// `(field name, key)` of every key, in declaration order.
            pub fn entries(&self) -> Vec<(&'static str, &str)> {
                vec![$((stringify!($field), self.$field.as_str()),)*]
            }
        }
    };
}

topics! {
    scan = "/scan": "the laser scans (`sensor_msgs/LaserScan`).";
    wrist_ft = "/wrist_right_ft": "the wrist force/torque sensor (`geometry_msgs/WrenchStamped`).";
    odom = "/mobile_base_controller/odom": "the base odometry (`nav_msgs/Odometry`).";
    cmd_vel = "/cmd_vel": "the base velocity command (`geometry_msgs/Twist`).";
    tf = "/tf": "the transforms (`tf2_msgs/TFMessage`).";
    tf_static = "/tf_static": "the static transforms (`tf2_msgs/TFMessage`).";
    env_force = "/pia/env_force": "the environment force pia computes (`geometry_msgs/WrenchStamped`).";
    goal = "/pia/goal": "the goal (`geometry_msgs/PoseStamped`).";
    buttons = "/pia/buttons": "the handle's buttons (`pia_msgs/ButtonCommand`).";
    prediction = "/pia/prediction": "the human force prediction (`pia_msgs/ForcePrediction`).";
    request = "/pia/request": "the robot's questions to the person (`pia_msgs/IntentionRequest`).";
    human_pose = "/pia/human_pose": "the person's pose (`geometry_msgs/PoseStamped`).";
    robot_pose = "/pia/robot_pose": "the robot's pose (`geometry_msgs/PoseStamped`).";
    run_info = "/pia/run_info": "the run metadata (`pia_msgs/RunInfo`).";
    diagnostics = "/pia/diagnostics": "pia's diagnostics.";
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn both_key_styles_and_their_robot_patterns() {
        use crate::{LaserScan, RosMessage};
        let scan = Some(&<LaserScan as RosMessage>::SCHEMA);
        assert_eq!(KeyStyle::Bridge.key(Some("tiago"), "/scan", scan).unwrap(), "tiago/scan");
        assert_eq!(KeyStyle::Bridge.key(None, "/scan", scan).unwrap(), "scan");
        let rmw = KeyStyle::RmwZenoh { domain: 3, humble: false };
        let humble = KeyStyle::RmwZenoh { domain: 0, humble: true };
        assert_eq!(
            humble.key(Some("tiago"), "/scan", scan).unwrap(),
            "0/tiago/scan/sensor_msgs::msg::dds_::LaserScan_/TypeHashNotSupported"
        );
        let k = rmw.key(Some("/tiago"), "/scan", scan).unwrap();
        assert!(k.starts_with("3/tiago/scan/sensor_msgs::msg::dds_::LaserScan_/RIHS01_64c19139"), "{k}");
        assert!(rmw.key(None, "/scan", scan).unwrap().starts_with("3/scan/sensor_msgs"));
        // pia's own keys keep the bridge's form.
        assert_eq!(rmw.key(Some("tiago"), "pia/sync", None).unwrap(), "tiago/pia/sync");
        for style in [KeyStyle::Bridge, rmw] {
            let p = style.any_robot("/scan", scan).unwrap();
            assert_eq!(p.robot_of(&style.key(Some("tiago"), "/scan", scan).unwrap()).as_deref(), Some("tiago"));
            assert_eq!(p.robot_of(&style.key(Some("a/b"), "/scan", scan).unwrap()), None);
            assert_eq!(p.robot_of("unrelated"), None);
        }
        assert!(rmw.key(Some("ti*go"), "/scan", scan).is_err());
        let keys = Topics::default().keys_in(Some("tiago"), rmw).unwrap();
        assert!(keys.cmd_vel.starts_with("3/tiago/cmd_vel/geometry_msgs::msg::dds_::Twist_/RIHS01_9c45bf16"), "{}", keys.cmd_vel);
        assert!(keys.buttons.contains("/pia_msgs::msg::dds_::ButtonCommand_/"), "{}", keys.buttons);
        assert_eq!(
            Topics::default().keys_in(Some("tiago"), KeyStyle::Bridge).unwrap(),
            Topics::default().keys(Some("tiago")).unwrap()
        );
    }

    #[test]
    fn no_namespace_strips_the_leading_slash() {
        assert_eq!(topic_to_key(None, "/scan").unwrap(), "scan");
        assert_eq!(topic_to_key(None, "/mobile_base_controller/odom").unwrap(), "mobile_base_controller/odom");
        // A relative name maps the same way.
        assert_eq!(topic_to_key(None, "scan").unwrap(), "scan");
        assert_eq!(topic_to_key(Some(""), "/scan").unwrap(), "scan");
        assert_eq!(topic_to_key(Some("/"), "/scan").unwrap(), "scan");
    }

    #[test]
    fn namespace_prefixes_without_slashes() {
        assert_eq!(topic_to_key(Some("/tiago"), "/scan").unwrap(), "tiago/scan");
        assert_eq!(topic_to_key(Some("tiago"), "/scan").unwrap(), "tiago/scan");
        assert_eq!(topic_to_key(Some("/tiago/"), "/scan").unwrap(), "tiago/scan");
        assert_eq!(topic_to_key(Some("/tiago"), "/pia/env_force").unwrap(), "tiago/pia/env_force");
        assert_eq!(topic_to_key(Some("/lab/tiago"), "/cmd_vel").unwrap(), "lab/tiago/cmd_vel");
    }

    #[test]
    fn empty_topics_are_rejected() {
        assert!(matches!(topic_to_key(None, ""), Err(KeyError::EmptyTopic { .. })));
        assert!(matches!(topic_to_key(Some("/tiago"), "/"), Err(KeyError::EmptyTopic { .. })));
    }

    #[test]
    fn empty_chunks_are_rejected() {
        for topic in ["/a//b", "//scan", "/scan/", "a/"] {
            assert_eq!(topic_to_key(None, topic), Err(KeyError::EmptyChunk { what: "topic", name: topic.into() }), "{topic}");
        }
        assert_eq!(topic_to_key(Some("/a//b"), "/scan"), Err(KeyError::EmptyChunk { what: "namespace", name: "/a//b".into() }));
    }

    #[test]
    fn forbidden_characters_are_rejected() {
        for ch in ['*', '$', '?', '#', '@', ' ', '\n'] {
            let topic = format!("/sc{ch}an");
            assert_eq!(topic_to_key(None, &topic), Err(KeyError::ForbiddenChar { what: "topic", name: topic.clone(), ch }));
        }
        assert!(matches!(topic_to_key(None, "/**"), Err(KeyError::ForbiddenChar { ch: '*', .. })));
        assert_eq!(
            topic_to_key(Some("/robot*"), "/scan"),
            Err(KeyError::ForbiddenChar { what: "namespace", name: "/robot*".into(), ch: '*' })
        );
    }

    #[test]
    fn default_topics() {
        let t = Topics::default();
        assert_eq!(t.scan, "/scan");
        assert_eq!(t.wrist_ft, "/wrist_right_ft");
        assert_eq!(t.odom, "/mobile_base_controller/odom");
        assert_eq!(t.cmd_vel, "/cmd_vel");
        assert_eq!(t.tf, "/tf");
        assert_eq!(t.tf_static, "/tf_static");
        assert_eq!(t.env_force, "/pia/env_force");
        assert_eq!(t.goal, "/pia/goal");
        assert_eq!(t.buttons, "/pia/buttons");
        assert_eq!(t.prediction, "/pia/prediction");
        assert_eq!(t.human_pose, "/pia/human_pose");
        assert_eq!(t.robot_pose, "/pia/robot_pose");
        assert_eq!(t.run_info, "/pia/run_info");
        assert_eq!(t.diagnostics, "/pia/diagnostics");
        assert_eq!(t.request, "/pia/request");
        assert_eq!(t.entries().len(), 15);
    }

    #[test]
    fn keys_for_a_namespace() {
        let keys = Topics::default().keys(Some("/tiago")).unwrap();
        assert_eq!(keys.scan, "tiago/scan");
        assert_eq!(keys.wrist_ft, "tiago/wrist_right_ft");
        assert_eq!(keys.odom, "tiago/mobile_base_controller/odom");
        assert_eq!(keys.cmd_vel, "tiago/cmd_vel");
        assert_eq!(keys.env_force, "tiago/pia/env_force");
        assert_eq!(keys.diagnostics, "tiago/pia/diagnostics");
        for ((field, topic), (key_field, key)) in Topics::default().entries().into_iter().zip(keys.entries()) {
            assert_eq!(field, key_field);
            assert_eq!(key, format!("tiago{topic}"));
        }
        let plain = Topics::default().keys(None).unwrap();
        assert_eq!(plain.scan, "scan");
        assert_eq!(plain.tf_static, "tf_static");
    }

    #[test]
    fn keys_report_a_bad_topic() {
        let topics = Topics { scan: "/bad//scan".into(), ..Topics::default() };
        assert!(matches!(topics.keys(None), Err(KeyError::EmptyChunk { .. })));
    }

    #[test]
    fn partial_json_overrides_only_some() {
        let t: Topics = serde_json::from_str(r#"{"scan": "/base_scan", "cmd_vel": "/nav_vel"}"#).unwrap();
        assert_eq!(t.scan, "/base_scan");
        assert_eq!(t.cmd_vel, "/nav_vel");
        assert_eq!(t.odom, Topics::default().odom);
        assert_eq!(Topics { scan: "/scan".into(), cmd_vel: "/cmd_vel".into(), ..t }, Topics::default());
        assert!(serde_json::from_str::<Topics>(r#"{"scna": "/x"}"#).is_err());
    }

    #[test]
    fn partial_toml_overrides_only_some() {
        let t: Topics = toml::from_str("wrist_ft = \"/wrist_left_ft\"\n").unwrap();
        assert_eq!(t.wrist_ft, "/wrist_left_ft");
        assert_eq!(t.scan, "/scan");
        let empty: Topics = toml::from_str("").unwrap();
        assert_eq!(empty, Topics::default());
    }
}
