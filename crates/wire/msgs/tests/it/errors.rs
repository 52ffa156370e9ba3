//! Decoding errors name the problem.

// Test helpers outside #[test] fns may unwrap too (clippy.toml only covers #[test]).
#![allow(clippy::unwrap_used)]

use pia_msgs::{Button, CdrError, Header, LaserScan, RosMessage, Time, Twist, Vector3, Wrench, WrenchStamped, from_cdr, to_cdr};

fn wrench_bytes() -> Vec<u8> {
    WrenchStamped {
        header: Header::new(Time::new(10, 500), "wrist"),
        wrench: Wrench { force: Vector3::new(1.0, -2.0, 0.5), torque: Vector3::new(0.0, 3.0, -0.25) },
    }
    .encode()
    .unwrap()
}

#[test]
fn missing_header() {
    assert_eq!(Twist::decode(&[]), Err(CdrError::MissingHeader { len: 0 }));
    assert_eq!(Twist::decode(&[0x00, 0x01, 0x00]), Err(CdrError::MissingHeader { len: 3 }));
}

#[test]
fn bad_and_unsupported_headers() {
    let mut bytes = wrench_bytes();
    bytes[0] = 0x01;
    let err = WrenchStamped::decode(&bytes).unwrap_err();
    assert_eq!(err, CdrError::BadHeader { bytes: [0x01, 0x01, 0x00, 0x00] });
    assert!(err.to_string().contains("[01, 01, 00, 00]"), "{err}");

    bytes[0] = 0x00;
    bytes[1] = 0x42;
    assert_eq!(WrenchStamped::decode(&bytes), Err(CdrError::BadHeader { bytes: [0x00, 0x42, 0x00, 0x00] }));

    bytes[1] = 0x00;
    assert_eq!(
        WrenchStamped::decode(&bytes),
        Err(CdrError::UnsupportedEncapsulation { kind: "CDR_BE", bytes: [0x00, 0x00, 0x00, 0x00] })
    );
    bytes[1] = 0x07;
    assert!(matches!(WrenchStamped::decode(&bytes), Err(CdrError::UnsupportedEncapsulation { kind: "CDR2_LE", .. })));
    bytes[1] = 0x03;
    assert!(matches!(WrenchStamped::decode(&bytes), Err(CdrError::UnsupportedEncapsulation { kind: "PL_CDR_LE", .. })));
}

#[test]
fn option_bytes_are_ignored() {
    let mut bytes = wrench_bytes();
    bytes[2] = 0x12;
    bytes[3] = 0x34;
    assert!(WrenchStamped::decode(&bytes).is_ok());
}

#[test]
fn every_truncation_is_an_error() {
    let bytes = wrench_bytes();
    for len in 0..bytes.len() {
        let err = WrenchStamped::decode(&bytes[..len]).unwrap_err();
        assert!(
            matches!(err, CdrError::MissingHeader { .. } | CdrError::TooShort { .. } | CdrError::LengthExceedsBuffer { .. }),
            "{len}: {err}"
        );
    }
}

#[test]
fn truncated_inside_padding() {
    // Body cut at 20: the string ends at 18, force.x needs 6 bytes of
    // padding and 8 of data from body offset 18 (buffer offset 22).
    let bytes = wrench_bytes();
    assert_eq!(WrenchStamped::decode(&bytes[..4 + 20]), Err(CdrError::TooShort { needed: 14, offset: 22, remaining: 2 }));
    // Cut inside torque.z (body 64..72).
    assert_eq!(WrenchStamped::decode(&bytes[..4 + 70]), Err(CdrError::TooShort { needed: 8, offset: 4 + 64, remaining: 6 }));
}

#[test]
fn string_length_exceeding_the_buffer() {
    let mut bytes = wrench_bytes();
    // frame_id length at body offset 8 = buffer offset 12.
    bytes[12..16].copy_from_slice(&1000u32.to_le_bytes());
    assert_eq!(
        WrenchStamped::decode(&bytes),
        Err(CdrError::LengthExceedsBuffer { what: "string", length: 1000, offset: 12, remaining: bytes.len() - 16 })
    );
    bytes[12..16].copy_from_slice(&u32::MAX.to_le_bytes());
    assert!(matches!(WrenchStamped::decode(&bytes), Err(CdrError::LengthExceedsBuffer { what: "string", length: u32::MAX, .. })));
}

#[test]
fn sequence_count_exceeding_the_buffer() {
    let scan = LaserScan { ranges: vec![1.0, 2.0], ..LaserScan::default() };
    let mut bytes = scan.encode().unwrap();
    // Empty frame_id: header is 8 + 4 + 1 bytes, padded to 16; then
    // 7 float32 to 44; ranges count at body 44 = buffer 48.
    assert_eq!(&bytes[48..52], [2, 0, 0, 0]);
    bytes[48..52].copy_from_slice(&u32::MAX.to_le_bytes());
    assert!(matches!(
        LaserScan::decode(&bytes),
        Err(CdrError::LengthExceedsBuffer { what: "sequence", length: u32::MAX, offset: 48, .. })
    ));
    // A count within the buffer but too large for its elements.
    bytes[48..52].copy_from_slice(&5u32.to_le_bytes());
    assert!(matches!(LaserScan::decode(&bytes), Err(CdrError::TooShort { .. })));
}

#[test]
fn string_without_nul() {
    let mut bytes = wrench_bytes();
    // "wrist\0" at buffer 16..22: replace the NUL.
    bytes[21] = b'X';
    assert_eq!(WrenchStamped::decode(&bytes), Err(CdrError::StringNotNulTerminated { offset: 12 }));
}

#[test]
fn string_not_utf8() {
    let mut bytes = wrench_bytes();
    bytes[16] = 0xff;
    bytes[17] = 0xfe;
    assert!(matches!(WrenchStamped::decode(&bytes), Err(CdrError::InvalidUtf8 { offset: 12, .. })));
}

#[test]
fn zero_length_string_reads_as_empty() {
    // Not standard (the NUL is always counted) but seen in the wild.
    let bytes = [0, 1, 0, 0, 0, 0, 0, 0];
    assert_eq!(from_cdr::<String>(&bytes).unwrap(), "");
}

#[test]
fn trailing_bytes() {
    let mut bytes = Twist::default().encode().unwrap();
    bytes.extend_from_slice(&[0, 0, 0, 0]);
    assert_eq!(Twist::decode(&bytes), Err(CdrError::TrailingBytes { count: 4, offset: 52 }));
    // Up to 3 zero bytes padding to a multiple of 4 are fine, others not.
    let mut bytes = to_cdr(&7u8).unwrap();
    bytes.extend_from_slice(&[0, 0, 0]);
    assert_eq!(from_cdr::<u8>(&bytes), Ok(7));
    bytes[5] = 1;
    assert_eq!(from_cdr::<u8>(&bytes), Err(CdrError::TrailingBytes { count: 3, offset: 5 }));
    let mut bytes = to_cdr(&7u8).unwrap();
    bytes.push(0);
    assert!(matches!(from_cdr::<u8>(&bytes), Err(CdrError::TrailingBytes { count: 1, .. })));
}

#[test]
fn bools() {
    assert_eq!(from_cdr::<bool>(&[0, 1, 0, 0, 1]), Ok(true));
    assert_eq!(to_cdr(&true).unwrap(), [0, 1, 0, 0, 1]);
    assert_eq!(from_cdr::<bool>(&[0, 1, 0, 0, 2]), Err(CdrError::InvalidBool { value: 2, offset: 4 }));
}

#[test]
fn unsupported_constructs() {
    assert_eq!(to_cdr(&Some(1u8)), Err(CdrError::Unsupported("Option")));
    assert_eq!(to_cdr(&'x'), Err(CdrError::Unsupported("char")));
    assert!(matches!(from_cdr::<serde_json::Value>(&[0, 1, 0, 0, 1]), Err(CdrError::Unsupported(_))));
    assert!(matches!(from_cdr::<Option<u8>>(&[0, 1, 0, 0, 1]), Err(CdrError::Unsupported(_))));
}

#[test]
fn enums_are_u32_indices() {
    assert_eq!(to_cdr(&Button::Left).unwrap(), [0, 1, 0, 0, 3, 0, 0, 0]);
    assert_eq!(from_cdr::<Button>(&[0, 1, 0, 0, 5, 0, 0, 0]), Ok(Button::Right));
    assert!(matches!(from_cdr::<Button>(&[0, 1, 0, 0, 9, 0, 0, 0]), Err(CdrError::Message(_))));
}

#[test]
fn error_messages_are_readable() {
    let err = WrenchStamped::decode(&wrench_bytes()[..24]).unwrap_err();
    assert_eq!(err.to_string(), "CDR payload too short: 14 bytes needed at offset 22, 2 left");
}
