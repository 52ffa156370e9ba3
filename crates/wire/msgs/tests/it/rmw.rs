//! rmw_zenoh's wire checked against independent implementations: the RIHS01 type
//! hash of every message pia speaks against Python rosbags' (`fixtures/rmw/`, made by
//! `make_type_hashes.py`), the hashes REP-2016 publishes, and the key and token shapes
//! of rmw_zenoh's design document.

#![allow(clippy::unwrap_used, missing_docs)]

use std::collections::BTreeMap;

use pia_msgs::rmw::{self, Attachment, EndpointKind, NodeIdentity, Qos};
use pia_msgs::*;

fn rosbags_hashes() -> BTreeMap<String, String> {
    let text = include_str!("../fixtures/rmw/type_hashes.json");
    let v: serde_json::Value = serde_json::from_str(text).unwrap();
    serde_json::from_value(v["hashes"].clone()).unwrap()
}

#[test]
fn every_type_pia_speaks_hashes_as_rosbags_does() {
    let want = rosbags_hashes();
    for schema in ALL_SCHEMAS {
        let expected = want.get(schema.type_name).unwrap_or_else(|| panic!("{} is not in the fixture", schema.type_name));
        assert_eq!(&rmw::type_hash(schema).unwrap(), expected, "{}", schema.type_name);
    }
}

#[test]
fn the_hashes_rep_2016_publishes() {
    for (schema, hash) in [
        (&<Twist as RosMessage>::SCHEMA, "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a"),
        (&<LaserScan as RosMessage>::SCHEMA, "RIHS01_64c191398013af96509d518dac71d5164f9382553fce5c1f8cca5be7924bd828"),
        (&<StringMsg as RosMessage>::SCHEMA, "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18"),
    ] {
        assert_eq!(rmw::type_hash(schema).unwrap(), hash, "{}", schema.type_name);
    }
}

/// A changed definition changes the hash (the hash is of the definition, not of the name).
#[test]
fn a_changed_field_changes_the_hash() {
    let twist = <Twist as RosMessage>::SCHEMA;
    let renamed = MessageSchema { definition: "Vector3 linear\nVector3 rotation\n", ..twist };
    assert_ne!(rmw::type_hash(&renamed).unwrap(), rmw::type_hash(&twist).unwrap());
    // A nested type the schema does not declare is an error, not a wrong hash.
    let orphan = MessageSchema { definition: "Vector3 linear\nAccel a\n", ..twist };
    assert!(matches!(rmw::type_hash(&orphan), Err(rmw::RmwError::Unresolved { .. })));
}

/// design.md's examples: `<domain>/<topic>/<type>/<hash>` and the tokens' fields.
#[test]
fn keys_and_tokens_as_rmw_zenohs_design_writes_them() {
    let key = rmw::topic_key(2, "/tiago/cmd_vel", &<Twist as RosMessage>::SCHEMA).unwrap();
    let parts: Vec<&str> = key.split('/').collect();
    assert_eq!(parts[..4], ["2", "tiago", "cmd_vel", "geometry_msgs::msg::dds_::Twist_"]);
    assert!(parts[4].starts_with("RIHS01_") && parts[4].len() == 7 + 64);
    let node = NodeIdentity {
        domain: 2,
        zid: "8b7c".into(),
        node_id: 1,
        namespace: "/tiago".into(),
        name: "pia_lab".into(),
        humble: false,
    };
    let token = rmw::endpoint_token(
        &node,
        4,
        EndpointKind::Subscription,
        "/tiago/scan",
        &<LaserScan as RosMessage>::SCHEMA,
        Qos::SENSOR_DATA,
    )
    .unwrap();
    let f: Vec<&str> = token.split('/').collect();
    // admin space, domain, zid, node id, entity id, kind, enclave, namespace, node, topic, type, hash, qos
    assert_eq!(f.len(), 13, "{token}");
    assert_eq!(f[..10], ["@ros2_lv", "2", "8b7c", "1", "4", "MS", "%", "%tiago", "pia_lab", "%tiago%scan"]);
    assert_eq!(f[10], "sensor_msgs::msg::dds_::LaserScan_");
    assert_eq!(f[12], "2::,5:,:,:,,");
    // Humble's graph writes no hash.
    let humble = NodeIdentity { humble: true, ..node.clone() };
    let t = rmw::endpoint_token(
        &humble,
        4,
        EndpointKind::Subscription,
        "/tiago/scan",
        &<LaserScan as RosMessage>::SCHEMA,
        Qos::SENSOR_DATA,
    )
    .unwrap();
    assert_eq!(t.split('/').nth(11), Some(rmw::HUMBLE_TYPE_HASH));
    // The GID is stable per token, and the attachment carries it.
    let a = Attachment { sequence: 1, source_timestamp_ns: 5, gid: rmw::gid(&token) };
    assert_eq!(Attachment::decode(&a.encode()).unwrap().gid, rmw::gid(&token));
}
