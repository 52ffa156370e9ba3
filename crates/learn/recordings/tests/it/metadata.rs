//! A run's metadata records and the QoS profiles written beside each channel: each
//! record round-trips through its key/value map, a malformed one reads as none, and the
//! offered QoS text is rosbag2's.

use std::collections::BTreeMap;

use pia_recordings::{Durability, RunMetadata, RunOutcome, offered_qos_profiles};

#[test]
fn volatile_profile_text() {
    let expected = "\
- history: 1
  depth: 10
  reliability: 1
  durability: 2
  deadline:
    sec: 9223372036
    nsec: 854775807
  lifespan:
    sec: 9223372036
    nsec: 854775807
  liveliness: 1
  liveliness_lease_duration:
    sec: 9223372036
    nsec: 854775807
  avoid_ros_namespace_conventions: false";
    assert_eq!(offered_qos_profiles(Durability::Volatile), expected);
}

#[test]
fn transient_local_differs_only_in_durability() {
    let latched = offered_qos_profiles(Durability::TransientLocal);
    assert!(latched.contains("\n  durability: 1\n"));
    assert_eq!(latched.replace("durability: 1", "durability: 2"), offered_qos_profiles(Durability::Volatile));
}

#[test]
fn an_outcome_round_trips_through_its_map() {
    let o = RunOutcome { outcome: "goal".into(), duration_s: 12.3456, mean_force_n: 2.5, button_presses: 3 };
    let m = o.to_map();
    assert_eq!(m["duration_s"], "12.346");
    assert_eq!(m["mean_force_n"], "2.5000");
    let back = RunOutcome::from_map(&m).expect("outcome");
    assert_eq!((back.outcome.as_str(), back.duration_s, back.mean_force_n, back.button_presses), ("goal", 12.346, 2.5, 3));
    let old = BTreeMap::from([("outcome".to_string(), "timeout".to_string())]);
    let back = RunOutcome::from_map(&old).expect("old record");
    assert!(back.duration_s.is_nan() && back.button_presses == 0);
    assert!(RunOutcome::from_map(&BTreeMap::new()).is_none());
}

#[test]
fn map_round_trip() {
    let meta = RunMetadata {
        scenario: "corridor".into(),
        volunteer: "v07".into(),
        condition: "pia".into(),
        seed: u64::MAX,
        extra: BTreeMap::from([("robot".to_string(), "tiago".to_string())]),
    };
    let map = meta.to_map();
    assert_eq!(map["seed"], "18446744073709551615");
    assert_eq!(map["robot"], "tiago");
    assert_eq!(map.len(), 5);
    assert_eq!(RunMetadata::from_map(&map), Some(meta));
}

#[test]
fn malformed_maps_are_none() {
    let mut map = RunMetadata::default().to_map();
    assert_eq!(RunMetadata::from_map(&map), Some(RunMetadata::default()));
    map.insert("seed".into(), "-1".into());
    assert_eq!(RunMetadata::from_map(&map), None);
    map.remove("seed");
    assert_eq!(RunMetadata::from_map(&map), None);
}

#[test]
fn a_reserved_extra_key_loses_to_its_field_in_the_map() {
    // (A recorder refuses such metadata outright: roundtrip::reserved_metadata_names_are_refused.)
    let mut meta = RunMetadata::default();
    meta.extra.insert("seed".into(), "3".into());
    assert_eq!(meta.to_map()["seed"], "0");
}
