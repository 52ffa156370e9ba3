use super::*;
use crate::{LaserScan, RosMessage, Twist};

#[test]
fn field_types_follow_rosidl() {
    let f = fields(
            "p/msg/T",
            "# comment\nfloat64[36] covariance\nstring<=8[] names\nuint8[<=4] small\nchar c\nbyte b\nT2 nested\nint32 X=3\nstring S = \"a # b\"\nfloat64 w 1.0\n",
        )
        .unwrap();
    fn t(f: &FieldDescription) -> (&str, u8, u64, u64, &str) {
        (f.name.as_str(), f.type_id, f.capacity, f.string_capacity, f.nested_type_name.as_str())
    }
    let got: Vec<_> = f.iter().map(t).collect();
    assert_eq!(
        got,
        [
            ("covariance", 11 + 48, 36, 0, ""),
            ("names", 21 + 144, 0, 8, ""),
            ("small", 3 + 96, 4, 0, ""),
            ("c", 3, 0, 0, ""),
            ("b", 16, 0, 0, ""),
            ("nested", 1, 0, 0, "p/msg/T2"),
            ("w", 11, 0, 0, ""),
        ]
    );
    assert_eq!(fields("p/msg/Empty", "# nothing\nint8 K=1\n").unwrap()[0].name, "structure_needs_at_least_one_member");
    for bad in ["float64[0] x", "float64[x] y", "float64", "uint8 bad-name", "a/b/c/d x", "string<=0 s"] {
        assert!(matches!(fields("p/msg/T", bad), Err(RmwError::Definition { line: 1, .. })), "{bad}");
    }
    assert!(matches!(fields("nopackage", "int8 x"), Err(RmwError::TypeName(_))));
}

#[test]
fn the_published_hashes_of_twist_and_laserscan() {
    assert_eq!(type_hash(&Twist::SCHEMA).unwrap(), "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a");
    assert_eq!(type_hash(&LaserScan::SCHEMA).unwrap(), "RIHS01_64c191398013af96509d518dac71d5164f9382553fce5c1f8cca5be7924bd828");
}

#[test]
fn keys_and_tokens_have_rmw_zenohs_shape() {
    assert_eq!(
        topic_key(0, "/tiago/scan", &LaserScan::SCHEMA).unwrap(),
        "0/tiago/scan/sensor_msgs::msg::dds_::LaserScan_/RIHS01_64c191398013af96509d518dac71d5164f9382553fce5c1f8cca5be7924bd828"
    );
    for bad in ["", "/", "//a", "a/", "a b", "a*"] {
        assert!(matches!(topic_key(0, bad, &Twist::SCHEMA), Err(RmwError::Name { .. })), "{bad:?}");
    }
    let node = NodeIdentity {
        domain: 0,
        zid: "aa".into(),
        node_id: 0,
        namespace: "/tiago".into(),
        name: "pia_control".into(),
        humble: false,
    };
    assert_eq!(node_token(&node).unwrap(), "@ros2_lv/0/aa/0/0/NN/%/%tiago/pia_control");
    let t = endpoint_token(&node, 3, EndpointKind::Publisher, "/tiago/cmd_vel", &Twist::SCHEMA, Qos::DEFAULT).unwrap();
    assert_eq!(
        t,
        "@ros2_lv/0/aa/0/3/MP/%/%tiago/pia_control/%tiago%cmd_vel/geometry_msgs::msg::dds_::Twist_/RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a/::,10:,:,:,,"
    );
    let root = NodeIdentity { namespace: "/".into(), ..node.clone() };
    assert_eq!(node_token(&root).unwrap(), "@ros2_lv/0/aa/0/0/NN/%/%/pia_control");
    assert_eq!(Qos::SENSOR_DATA.keyexpr(), "2::,5:,:,:,,");
    assert_eq!(Qos::LATCHED.keyexpr(), ":1:,1:,:,:,,");
    assert_eq!(Qos { depth: 42, ..Qos::DEFAULT }.keyexpr(), "::,:,:,:,,");
    assert!(node_token(&NodeIdentity { name: "a/b".into(), ..node }).is_err());
    assert_ne!(gid("a"), gid("b"));
}

#[test]
fn attachments_round_trip_and_bad_ones_are_refused() {
    let a = Attachment { sequence: 7, source_timestamp_ns: 1_700_000_000_123_456_789, gid: [9; 16] };
    let b = a.encode();
    assert_eq!(b.len(), 33);
    assert_eq!(&b[..8], &7i64.to_le_bytes());
    assert_eq!(b[16], 0x10);
    assert_eq!(Attachment::decode(&b).unwrap(), a);
    assert!(Attachment::decode(&b[..32]).is_err());
    let mut wrong = b;
    wrong[16] = 15;
    assert!(Attachment::decode(&wrong).is_err());
}

#[test]
fn sequence_gaps_and_repeats_are_counted() {
    let mut t = SequenceTracker::default();
    let at = |sequence, g| Attachment { sequence, source_timestamp_ns: 0, gid: [g; 16] };
    assert!(t.observe(&at(1, 1)));
    assert!(t.observe(&at(2, 1)));
    assert!(t.observe(&at(5, 1)));
    assert!(!t.observe(&at(4, 1)));
    assert!(t.observe(&at(10, 2)));
    assert_eq!((t.missed, t.repeated), (2, 1));
    for g in 0..=255u8 {
        t.observe(&at(1, g));
    }
    assert!(t.last.len() <= SequenceTracker::MAX_PUBLISHERS);
}
