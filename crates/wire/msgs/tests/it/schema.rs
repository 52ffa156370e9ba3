//! `ros2msg` schema text, and definitions that cannot drift from the Rust types.

// Test helpers outside #[test] fns may unwrap too (clippy.toml only covers #[test]).
#![allow(clippy::unwrap_used)]

use std::collections::BTreeSet;
use std::fmt;

use pia_msgs::*;
use serde::Serialize;
use serde::de::{self, IgnoredAny, MapAccess, Visitor};

fn count(haystack: &str, needle: &str) -> usize {
    haystack.matches(needle).count()
}

#[test]
fn separator_is_80_equals() {
    assert_eq!(SCHEMA_SEPARATOR.len(), 80);
    assert!(SCHEMA_SEPARATOR.chars().all(|c| c == '='));
}

#[test]
fn wrench_stamped_schema() {
    let text = WrenchStamped::schema_text();
    for name in [
        "MSG: std_msgs/Header\n",
        "MSG: builtin_interfaces/Time\n",
        "MSG: geometry_msgs/Wrench\n",
        "MSG: geometry_msgs/Vector3\n",
    ] {
        assert_eq!(count(&text, name), 1, "{name} in\n{text}");
    }
    assert_eq!(count(&text, "MSG: "), 4);
    let sep = "=".repeat(80);
    assert_eq!(count(&text, &sep), 4);
    // Every separator is a whole line of exactly 80 '='.
    let lines: Vec<&str> = text.lines().collect();
    for (i, line) in lines.iter().enumerate() {
        if line.starts_with('=') {
            assert_eq!(*line, sep);
            assert!(lines[i + 1].starts_with("MSG: "));
        }
    }
    let expected = format!(
        "std_msgs/Header header\nWrench wrench\n\
         {sep}\nMSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n\
         {sep}\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n\
         {sep}\nMSG: geometry_msgs/Wrench\nVector3 force\nVector3 torque\n\
         {sep}\nMSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n"
    );
    assert_eq!(text, expected);
}

#[test]
fn odometry_schema_lists_each_dependency_once() {
    let text = Odometry::schema_text();
    for name in [
        "std_msgs/Header",
        "builtin_interfaces/Time",
        "geometry_msgs/PoseWithCovariance",
        "geometry_msgs/Pose",
        "geometry_msgs/Point",
        "geometry_msgs/Quaternion",
        "geometry_msgs/TwistWithCovariance",
        "geometry_msgs/Twist",
        "geometry_msgs/Vector3",
    ] {
        assert_eq!(count(&text, &format!("MSG: {name}\n")), 1, "{name}");
    }
    assert_eq!(count(&text, "MSG: "), 9);
    assert!(text.starts_with(<Odometry as RosMessage>::DEFINITION));
}

#[test]
fn leaf_and_pia_schemas() {
    assert_eq!(Time::schema_text(), "int32 sec\nuint32 nanosec\n");
    let text = TFMessage::schema_text();
    assert!(text.starts_with("geometry_msgs/TransformStamped[] transforms\n"));
    assert_eq!(count(&text, "MSG: "), 6);
    for ty in [ButtonCommand::schema_text(), ForcePrediction::schema_text(), RunInfo::schema_text()] {
        assert_eq!(count(&ty, "MSG: std_msgs/Header\n"), 1);
        assert_eq!(count(&ty, "MSG: builtin_interfaces/Time\n"), 1);
        assert_eq!(count(&ty, "MSG: "), 2);
    }
    assert_eq!(<ButtonCommand as RosMessage>::DEFINITION, include_str!("../../msg/ButtonCommand.msg"));
    assert_eq!(ButtonCommand::TYPE_NAME, "pia_msgs/msg/ButtonCommand");
    assert_eq!(ForcePrediction::TYPE_NAME, "pia_msgs/msg/ForcePrediction");
    assert_eq!(RunInfo::TYPE_NAME, "pia_msgs/msg/RunInfo");
    assert_eq!(LaserScan::TYPE_NAME, "sensor_msgs/msg/LaserScan");
    assert_eq!(StringMsg::schema_text(), "string data\n");
    assert_eq!(StringMsg::TYPE_NAME, "std_msgs/msg/String");
}

const PRIMITIVES: &[&str] = &[
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "uint64",
    "string", "wstring",
];

/// `(type, name)` of each field line of a `.msg` text (constants skipped).
fn fields(definition: &str) -> Vec<(String, String)> {
    definition
        .lines()
        .map(|l| l.split('#').next().unwrap_or_default().trim())
        .filter(|l| !l.is_empty())
        .filter_map(|l| {
            let mut words = l.split_whitespace();
            let ty = words.next()?;
            let name = words.next()?;
            (!name.contains('=') && !l.contains('=')).then(|| (ty.to_owned(), name.to_owned()))
        })
        .collect()
}

/// The full name (`pkg/msg/Name`) of a non-primitive field type, resolving
/// same-package names.
fn resolve(field_type: &str, package: &str) -> Option<String> {
    let base = field_type.split('[').next().unwrap_or_default();
    let base = base.split("<=").next().unwrap_or_default();
    if PRIMITIVES.contains(&base) {
        return None;
    }
    Some(match base.split_once('/') {
        Some((pkg, name)) => format!("{pkg}/msg/{name}"),
        None => format!("{package}/msg/{base}"),
    })
}

#[test]
fn every_schema_dependency_matches_its_field_types() {
    let names: BTreeSet<&str> = ALL_SCHEMAS.iter().map(|s| s.type_name).collect();
    assert_eq!(names.len(), ALL_SCHEMAS.len(), "duplicate type names");
    for schema in ALL_SCHEMAS {
        let package = schema.type_name.split('/').next().unwrap();
        assert!(schema.type_name.contains("/msg/"), "{}", schema.type_name);
        let used: BTreeSet<String> = fields(schema.definition).iter().filter_map(|(ty, _)| resolve(ty, package)).collect();
        let declared: BTreeSet<String> = schema.dependencies.iter().map(|d| d.type_name.to_owned()).collect();
        assert_eq!(used, declared, "{}", schema.type_name);
        for dep in schema.dependencies {
            assert!(names.contains(dep.type_name), "{}", dep.type_name);
        }
    }
}

/// The top-level keys of a JSON object, in order.
fn json_keys(json: &str) -> Vec<String> {
    struct Keys;
    impl<'de> Visitor<'de> for Keys {
        type Value = Vec<String>;
        fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            f.write_str("an object")
        }
        fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Vec<String>, A::Error> {
            let mut keys = Vec::new();
            while let Some(key) = map.next_key::<String>()? {
                map.next_value::<IgnoredAny>()?;
                keys.push(key);
            }
            Ok(keys)
        }
    }
    let mut de = serde_json::Deserializer::from_str(json);
    de::Deserializer::deserialize_map(&mut de, Keys).unwrap()
}

/// The field names of the `.msg` text equal the Rust struct's, in order.
fn check_fields<T: RosMessage + Default + Serialize>() {
    let json = serde_json::to_string(&T::default()).unwrap();
    let rust: Vec<String> = json_keys(&json);
    let msg: Vec<String> = fields(T::DEFINITION).into_iter().map(|(_, n)| n).collect();
    assert_eq!(rust, msg, "{}", T::TYPE_NAME);
}

#[test]
fn msg_field_names_match_the_rust_structs() {
    check_fields::<Time>();
    check_fields::<Header>();
    check_fields::<StringMsg>();
    check_fields::<LaserScan>();
    check_fields::<Vector3>();
    check_fields::<Point>();
    check_fields::<Quaternion>();
    check_fields::<Pose>();
    check_fields::<PoseStamped>();
    check_fields::<PoseWithCovariance>();
    check_fields::<Twist>();
    check_fields::<TwistStamped>();
    check_fields::<TwistWithCovariance>();
    check_fields::<Wrench>();
    check_fields::<WrenchStamped>();
    check_fields::<Transform>();
    check_fields::<TransformStamped>();
    check_fields::<Odometry>();
    check_fields::<MapMetaData>();
    check_fields::<OccupancyGrid>();
    check_fields::<TFMessage>();
    check_fields::<ButtonCommand>();
    check_fields::<ForcePrediction>();
    check_fields::<IntentionRequest>();
    check_fields::<RunInfo>();
}

#[test]
fn all_schemas_lists_every_type() {
    assert_eq!(ALL_SCHEMAS.len(), 25);
    assert_eq!(
        ALL_SCHEMAS.iter().find(|s| s.type_name == "geometry_msgs/msg/WrenchStamped").unwrap().schema_text(),
        WrenchStamped::schema_text()
    );
    assert_eq!(<Header as RosMessage>::SCHEMA.short_name(), "std_msgs/Header");
}
