//! Arbitrary bytes never make a decoder panic: every input is Ok or Err.

// Test helpers outside #[test] fns may unwrap too (clippy.toml only covers #[test]).
#![allow(clippy::unwrap_used)]

use crate::common;

use common::*;
use pia_msgs::*;
use proptest::collection::vec;
use proptest::prelude::*;

/// Decodes `bytes` as every message type; a panic fails the test.
fn decode_all(bytes: &[u8]) {
    fn one<T: RosMessage>(bytes: &[u8]) {
        // Either result is fine; an Ok must re-encode.
        if let Ok(msg) = T::decode(bytes) {
            assert!(msg.encode().is_ok(), "{}", T::TYPE_NAME);
        }
    }
    one::<Time>(bytes);
    one::<Header>(bytes);
    one::<StringMsg>(bytes);
    one::<LaserScan>(bytes);
    one::<Vector3>(bytes);
    one::<Point>(bytes);
    one::<Quaternion>(bytes);
    one::<Pose>(bytes);
    one::<PoseStamped>(bytes);
    one::<PoseWithCovariance>(bytes);
    one::<Twist>(bytes);
    one::<TwistStamped>(bytes);
    one::<TwistWithCovariance>(bytes);
    one::<Wrench>(bytes);
    one::<WrenchStamped>(bytes);
    one::<Transform>(bytes);
    one::<TransformStamped>(bytes);
    one::<Odometry>(bytes);
    one::<TFMessage>(bytes);
    one::<ButtonCommand>(bytes);
    one::<ForcePrediction>(bytes);
    one::<IntentionRequest>(bytes);
    one::<RunInfo>(bytes);
}

/// Valid encodings of a few types, to mutate.
fn valid_payloads() -> impl Strategy<Value = Vec<u8>> {
    prop_oneof![
        laser_scan().prop_map(|m| m.encode().unwrap()),
        odometry().prop_map(|m| m.encode().unwrap()),
        tf_message().prop_map(|m| m.encode().unwrap()),
        force_prediction().prop_map(|m| m.encode().unwrap()),
        run_info().prop_map(|m| m.encode().unwrap()),
        button_command().prop_map(|m| m.encode().unwrap()),
        intention_request().prop_map(|m| m.encode().unwrap()),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn random_bytes(bytes in vec(any::<u8>(), 0..512)) {
        decode_all(&bytes);
    }

    #[test]
    fn random_bytes_after_a_valid_header(body in vec(any::<u8>(), 0..512)) {
        let mut bytes = CDR_LE_HEADER.to_vec();
        bytes.extend_from_slice(&body);
        decode_all(&bytes);
    }

    #[test]
    fn small_numbers_after_a_valid_header(body in vec(prop_oneof![Just(0u8), 1u8..8, any::<u8>()], 0..256)) {
        // Mostly small bytes, so length prefixes are often plausible.
        let mut bytes = CDR_LE_HEADER.to_vec();
        bytes.extend_from_slice(&body);
        decode_all(&bytes);
    }

    #[test]
    fn mutated_valid_payloads(
        payload in valid_payloads(),
        edits in vec((any::<prop::sample::Index>(), any::<u8>()), 1..6),
        cut in any::<prop::sample::Index>(),
    ) {
        let mut bytes = payload;
        for (at, value) in edits {
            let i = at.index(bytes.len());
            bytes[i] = value;
        }
        decode_all(&bytes);
        let len = cut.index(bytes.len() + 1);
        decode_all(&bytes[..len]);
    }
}
