//! MCAP records framed from bytes, read through the streamed reader
//! (`pia_recordings::records::records`): a record cut inside its prefix or its body, a
//! length of 2⁶⁴ − 1, a string longer than its record and a map with a key twice are each
//! one named damage at the right offset, after every record before it, never an
//! allocation or a panic.

use pia_recordings::records::{Header, McapRecord, RecordDamage, records};

use crate::common::{mcap_record as record, mcap_string as string};

const MAGIC: &[u8] = b"\x89MCAP0\r\n";

fn header() -> Vec<u8> {
    record(0x01, &[string("ros2"), string("x")].concat())
}

/// The file's records up to its damage, and the damage.
fn read(bytes: &[u8]) -> (Vec<McapRecord>, RecordDamage) {
    let mut good = Vec::new();
    for r in records(bytes) {
        match r {
            Ok(r) => good.push(r),
            Err(d) => return (good, d),
        }
    }
    panic!("no damage in a file without a footer: {good:?}");
}

#[test]
fn frames_records_and_reports_cuts() {
    let mut buf = MAGIC.to_vec();
    buf.extend(header());
    let data_end_at = buf.len();
    assert_eq!(data_end_at, 8 + 9 + 13);
    buf.extend(record(0x0f, &[0, 0, 0, 0]));
    let (good, damage) = read(&buf);
    assert_eq!(
        good,
        [McapRecord::Header(Header { profile: "ros2".into(), library: "x".into() }), McapRecord::DataEnd { data_section_crc: 0 }]
    );
    assert_eq!(damage.offset, buf.len() as u64);
    assert!(damage.detail.contains("ends before its footer"), "{damage}");
    // Cut inside the data end's body: the header, then the cut, named.
    let (good, damage) = read(&buf[..buf.len() - 1]);
    assert_eq!(good.len(), 1);
    assert_eq!(damage.offset, data_end_at as u64);
    assert!(damage.detail.contains("data end record at offset 30 needs 4 bytes, 3 left"), "{damage}");
    // Cut inside its 9-byte prefix.
    let (_, damage) = read(&buf[..data_end_at + 3]);
    assert!(damage.detail.contains("cut inside"), "{damage}");
}

#[test]
fn huge_lengths_are_errors_not_allocations() {
    let mut buf = MAGIC.to_vec();
    buf.push(0x05);
    buf.extend_from_slice(&u64::MAX.to_le_bytes());
    let (good, damage) = read(&buf);
    assert!(good.is_empty() && damage.offset == 8 && damage.detail.contains("needs"), "{damage}");
    // A header whose string claims 4 GiB inside a 7-byte record.
    let mut buf = MAGIC.to_vec();
    buf.extend(record(0x01, &[0xff, 0xff, 0xff, 0xff, b'a', b'b', b'c']));
    let (good, damage) = read(&buf);
    assert!(good.is_empty() && damage.offset == 8 && damage.detail.contains("header record too short"), "{damage}");
    // A metadata map whose stated length runs past its pairs.
    let mut map = 12u32.to_le_bytes().to_vec();
    map.extend(string("k"));
    map.extend(string("v"));
    map.extend_from_slice(&[0, 0]);
    let mut body = string("m");
    body.extend(map);
    let mut buf = MAGIC.to_vec();
    buf.extend(header());
    let at = buf.len() as u64;
    buf.extend(record(0x0c, &body));
    let (good, damage) = read(&buf);
    assert!(good.len() == 1 && damage.offset == at && damage.detail.contains("metadata record"), "{damage}");
}

#[test]
fn duplicate_map_keys_are_errors() {
    let pairs = [string("k"), string("a"), string("k"), string("b")].concat();
    let mut body = string("m");
    body.extend((pairs.len() as u32).to_le_bytes());
    body.extend(pairs);
    let mut buf = MAGIC.to_vec();
    buf.extend(header());
    buf.extend(record(0x0c, &body));
    let (good, damage) = read(&buf);
    assert_eq!(good.len(), 1);
    assert!(damage.detail.contains("duplicate key \"k\""), "{damage}");
}
