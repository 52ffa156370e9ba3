#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
//! A run cut short (its writer died) or damaged keeps every message of its
//! complete chunks, then reports one `Truncated`; no input makes reading panic.

use crate::common;

use std::cell::RefCell;
use std::io::{Cursor, Seek, SeekFrom, Write};
use std::rc::Rc;

use common::*;
use pia_msgs::Topics;
use pia_recordings::*;
use proptest::prelude::*;

fn options() -> RecorderOptions {
    RecorderOptions { flush_period_ns: SECOND, chunk_size: None, ..RecorderOptions::default() }
}

/// Five seconds of messages with a 1 s flush period: five chunks, chunk `k`
/// holding the messages of second `k`.
struct Fixture {
    topics: Topics,
    written: Vec<Stamped>,
    bytes: Vec<u8>,
    /// Offset just after each chunk record.
    chunk_ends: Vec<usize>,
    /// Offset of each chunk record.
    chunk_starts: Vec<usize>,
}

fn fixture() -> &'static Fixture {
    static FIXTURE: std::sync::OnceLock<Fixture> = std::sync::OnceLock::new();
    FIXTURE.get_or_init(make_fixture)
}

fn make_fixture() -> Fixture {
    let topics = Topics::default();
    let written = timeline(&topics, 5);
    let bytes = record(&written, options());
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let chunks = &summary.chunk_indexes;
    assert_eq!(chunks.len(), 5);
    for (k, chunk) in chunks.iter().enumerate() {
        assert_eq!(chunk.message_start_time, k as u64 * SECOND);
        assert_eq!(chunk.message_end_time, k as u64 * SECOND + 950 * MS);
    }
    Fixture {
        topics,
        written,
        chunk_starts: chunks.iter().map(|c| c.chunk_start_offset as usize).collect(),
        chunk_ends: chunks.iter().map(|c| (c.chunk_start_offset + c.chunk_length) as usize).collect(),
        bytes,
    }
}

impl Fixture {
    /// The messages written before second `seconds`.
    fn before(&self, seconds: u64) -> Vec<Stamped> {
        self.written.iter().filter(|s| s.log_time_ns < seconds * SECOND).cloned().collect()
    }

    /// Reads `bytes[..cut]` and checks it gives exactly `expected`, then one
    /// `Truncated` with `chunks` complete chunks.
    fn check_cut(&self, cut: usize, expected: &[Stamped], chunks: u64) {
        self.check_bytes(self.bytes[..cut].to_vec(), expected, chunks);
    }

    /// Reads `bytes` (a cut or crashed run) and checks it gives exactly
    /// `expected`, then one `Truncated` with `chunks` complete chunks.
    fn check_bytes(&self, bytes: Vec<u8>, expected: &[Stamped], chunks: u64) {
        let cut = bytes.len();
        let run = RunReader::from_bytes(bytes).unwrap();
        assert!(!run.is_complete(), "cut at {cut}");
        assert_eq!(run.complete_chunks(), chunks, "cut at {cut}");
        let items: Vec<Result<Stamped, ReadError>> = run.messages(&self.topics).collect();
        let (last, messages) = items.split_last().unwrap();
        let messages: Vec<Stamped> = messages.iter().map(|m| m.as_ref().unwrap().clone()).collect();
        assert_eq!(messages, expected, "cut at {cut}");
        match last {
            Err(ReadError::Truncated { complete_chunks, messages_recovered, detail }) => {
                assert_eq!(*complete_chunks, chunks, "cut at {cut}: {detail}");
                assert_eq!(*messages_recovered, expected.len() as u64, "cut at {cut}: {detail}");
                assert!(!detail.is_empty());
            }
            other => panic!("cut at {cut}: last item {other:?}"),
        }
        assert!(matches!(run.check_complete(), Err(ReadError::Truncated { .. })));
        // The metadata record comes before any chunk.
        if cut >= self.chunk_starts[0] {
            assert_eq!(run.metadata(), Some(&meta()));
        }
    }
}

#[test]
fn the_flush_period_cuts_chunks() {
    let f = fixture();
    let run = RunReader::from_bytes(f.bytes.clone()).unwrap();
    assert!(run.is_complete());
    assert_eq!(run.complete_chunks(), 5);
    assert_eq!(run.message_count(), f.written.len() as u64);
}

#[test]
fn cut_after_a_chunk_keeps_that_chunk() {
    let f = fixture();
    for (k, &end) in f.chunk_ends.iter().enumerate() {
        let seconds = k as u64 + 1;
        f.check_cut(end, &f.before(seconds), seconds);
        // Right after the chunk, or one byte into its message indexes: the same.
        f.check_cut(end + 1, &f.before(seconds), seconds);
    }
    // After the second flush's chunk, in words.
    f.check_cut(f.chunk_ends[1], &f.before(2), 2);
}

#[test]
fn cut_inside_a_chunk_loses_only_that_chunk() {
    let f = fixture();
    for (k, (&start, &end)) in f.chunk_starts.iter().zip(&f.chunk_ends).enumerate() {
        let seconds = k as u64;
        for cut in [start + 1, start + 9, (start + end) / 2, end - 1] {
            f.check_cut(cut, &f.before(seconds), seconds);
        }
    }
}

#[test]
fn cut_in_the_summary_or_footer_keeps_every_message() {
    let f = fixture();
    let len = f.bytes.len();
    let footer_start = len - 8 - (9 + 20);
    // In the last chunk's message indexes, the data end, the summary, the footer, the end magic.
    let after_chunks = f.chunk_ends[4] + 1;
    for cut in [after_chunks, (after_chunks + footer_start) / 2, footer_start, footer_start + 10, len - 8, len - 1] {
        f.check_cut(cut, &f.written, 5);
    }
    // Bytes after the end magic are damage too.
    let mut longer = f.bytes.clone();
    longer.push(0);
    let run = RunReader::from_bytes(longer).unwrap();
    assert!(!run.is_complete());
    assert_eq!(run.message_count(), f.written.len() as u64);
}

#[test]
fn cut_before_any_chunk() {
    let f = fixture();
    let first = f.chunk_starts[0];
    for cut in [8, 9, 20, first - 1, first] {
        f.check_cut(cut, &[], 0);
    }
    // Inside the magic, or nothing at all: still a truncated run, not "not an MCAP".
    for cut in [0, 1, 7] {
        let run = RunReader::from_bytes(f.bytes[..cut].to_vec()).unwrap();
        assert!(!run.is_complete());
        assert_eq!(run.metadata(), None);
        let items: Vec<_> = run.messages(&f.topics).collect();
        assert!(matches!(items[..], [Err(ReadError::Truncated { complete_chunks: 0, messages_recovered: 0, .. })]));
    }
}

/// The messages written outside second `k` (chunk `k` lost).
fn without_second(f: &Fixture, k: u64) -> Vec<Stamped> {
    f.written.iter().filter(|s| s.log_time_ns / SECOND != k).cloned().collect()
}

fn decoded(f: &Fixture, run: &RunReader) -> Vec<Stamped> {
    run.messages(&f.topics).filter_map(Result::ok).collect()
}

#[test]
fn a_damaged_chunk_is_skipped_and_the_chunks_after_it_are_read() {
    let f = fixture();
    // A byte inside the third chunk's messages: its CRC fails; the chunks after it still count.
    let mut bytes = f.bytes.clone();
    let at = (f.chunk_starts[2] + f.chunk_ends[2]) / 2;
    bytes[at] ^= 0x40;
    let run = RunReader::from_bytes(bytes).unwrap();
    assert_eq!(run.complete_chunks(), 4, "{:?}", run.skipped());
    assert_eq!(decoded(f, &run), without_second(f, 2));
    assert_eq!(run.skipped().len(), 1);
    assert_eq!(run.skipped()[0].offset, f.chunk_starts[2] as u64);
    // Up to the next chunk: its message indexes go with it.
    assert_eq!(run.skipped()[0].bytes, (f.chunk_starts[3] - f.chunk_starts[2]) as u64);
    assert!(run.skipped()[0].reason.contains("CRC mismatch"), "{:?}", run.skipped());
    let err = run.check_complete().unwrap_err();
    assert!(err.to_string().contains("CRC mismatch") && err.to_string().contains("skipped"), "{err}");
    // A flipped bit in the chunk's record length: framing is lost, found again at the next sound chunk.
    for bit in [0x01u8, 0x10, 0x80] {
        let mut bytes = f.bytes.clone();
        bytes[f.chunk_starts[2] + 1 + 4] ^= bit;
        let run = RunReader::from_bytes(bytes).unwrap();
        assert_eq!(decoded(f, &run), without_second(f, 2), "bit {bit:#x}: {:?}", run.skipped());
        assert_eq!(run.skipped()[0].offset, f.chunk_starts[2] as u64, "{:?}", run.skipped());
        assert!(!run.is_complete());
    }
    // Garbage between two chunks: skipped, named, nothing lost.
    let mut bytes = f.bytes[..f.chunk_starts[2]].to_vec();
    bytes.extend_from_slice(&[0x42; 300]);
    bytes.extend_from_slice(&f.bytes[f.chunk_starts[2]..]);
    let run = RunReader::from_bytes(bytes).unwrap();
    assert_eq!(decoded(f, &run), f.written);
    assert_eq!((run.skipped()[0].offset, run.skipped()[0].bytes), (f.chunk_starts[2] as u64, 300));
    // A byte of the metadata record (outside any chunk): the data section CRC fails.
    let mut bytes = f.bytes.clone();
    let key = bytes.windows(8).position(|w| w == b"scenario").unwrap();
    bytes[key] = b'S';
    let run = RunReader::from_bytes(bytes).unwrap();
    assert_eq!(run.message_count(), f.written.len() as u64);
    let err = run.check_complete().unwrap_err();
    assert!(err.to_string().contains("data section CRC"), "{err}");
}

#[test]
fn garbage_after_the_end_is_named_and_the_run_is_whole() {
    let f = fixture();
    let mut bytes = f.bytes.clone();
    bytes.extend_from_slice(b"appended by a careless tool");
    let run = RunReader::from_bytes(bytes).unwrap();
    assert!(run.skipped().is_empty() && !run.is_complete());
    assert_eq!(run.trailing_bytes(), 27);
    let err = run.check_complete().unwrap_err();
    assert!(err.to_string().contains("27 bytes of garbage after the end magic"), "{err}");
    assert_eq!(decoded(f, &run), f.written);
}

/// A writer whose bytes the test can read while the recorder still holds it.
#[derive(Clone, Default)]
struct Shared(Rc<RefCell<Cursor<Vec<u8>>>>);

impl Write for Shared {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.0.borrow_mut().write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl Seek for Shared {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        self.0.borrow_mut().seek(pos)
    }
}

#[test]
fn a_recorder_killed_mid_run_keeps_everything_before_its_last_flush() {
    let f = fixture();
    let shared = Shared::default();
    let mut rec = Recorder::new(shared.clone(), &meta(), options()).unwrap();
    for s in f.written.iter().filter(|s| s.log_time_ns < 2 * SECOND + 500 * MS) {
        write(&mut rec, s);
    }
    // What is on disk when the process dies now: the chunk of [2 s, 2.5 s) is open.
    let on_disk = shared.0.borrow().get_ref().clone();
    assert!(on_disk.len() > f.chunk_ends[1]);
    f.check_bytes(on_disk.clone(), &f.before(2), 2);
    let run = RunReader::from_bytes(on_disk).unwrap();
    run.require_topics(&[&f.topics.scan, &f.topics.odom]).unwrap();
    // An explicit flush makes the open chunk safe too.
    rec.flush().unwrap();
    let flushed = shared.0.borrow().get_ref().clone();
    let expected: Vec<Stamped> = f.written.iter().filter(|s| s.log_time_ns < 2 * SECOND + 500 * MS).cloned().collect();
    f.check_bytes(flushed, &expected, 3);
    drop(rec);
}

#[test]
fn a_failing_writer_stops_the_recorder_and_keeps_what_was_flushed() {
    /// Shares its bytes with the test; accepts `budget` bytes, then fails.
    struct Failing {
        shared: Shared,
        budget: usize,
    }
    impl Write for Failing {
        fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
            let position = self.shared.0.borrow().position() as usize;
            if position + buf.len() > self.budget {
                return Err(std::io::Error::other("disk full"));
            }
            self.shared.write(buf)
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }
    impl Seek for Failing {
        fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
            self.shared.seek(pos)
        }
    }
    let f = fixture();
    let shared = Shared::default();
    // The disk fills up inside the third chunk.
    let budget = (f.chunk_starts[2] + f.chunk_ends[2]) / 2;
    let mut rec = Recorder::new(Failing { shared: shared.clone(), budget }, &meta(), options()).unwrap();
    let mut failed = None;
    for s in &f.written {
        let result = match &s.msg {
            RunMessage::Scan(m) => rec.write(&s.topic, s.log_time_ns, m),
            RunMessage::Odom(m) => rec.write(&s.topic, s.log_time_ns, m.as_ref()),
            RunMessage::WristFt(m) => rec.write(&s.topic, s.log_time_ns, m),
            RunMessage::CmdVel(m) => rec.write(&s.topic, s.log_time_ns, m),
            other => panic!("{other:?}"),
        };
        if let Err(err) = result {
            failed = Some(err);
            break;
        }
    }
    let err = failed.expect("the budget runs out");
    assert!(matches!(err, RecordError::Io(ref e) if e.to_string() == "disk full"), "{err:?}");
    // Every later call is refused, small writes included; dropping does not panic.
    assert!(matches!(rec.write("/cmd_vel", 9 * SECOND, &pia_msgs::Twist::default()), Err(RecordError::Stopped)));
    assert!(matches!(rec.flush(), Err(RecordError::Stopped)));
    assert!(matches!(rec.add_metadata(OUTCOME_METADATA, &Default::default()), Err(RecordError::Stopped)));
    assert!(matches!(rec.finish(), Err(RecordError::Stopped)));
    // The file holds the two chunks flushed before the disk filled up.
    let on_disk = shared.0.borrow().get_ref().clone();
    f.check_bytes(on_disk, &f.before(2), 2);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Any cut of a valid file: the complete chunks' messages, then Truncated.
    #[test]
    fn any_cut_recovers_the_complete_chunks(cut in 0usize..1_000_000) {
        let f = fixture();
        let cut = cut % (f.bytes.len() + 1);
        let run = RunReader::from_bytes(f.bytes[..cut].to_vec()).unwrap();
        let chunks = f.chunk_ends.iter().filter(|&&end| end <= cut).count() as u64;
        prop_assert_eq!(run.complete_chunks(), chunks);
        prop_assert_eq!(run.message_count(), f.before(chunks).len() as u64);
        let items: Vec<_> = run.messages(&f.topics).collect();
        let errors = items.iter().filter(|i| i.is_err()).count();
        if cut == f.bytes.len() {
            prop_assert!(run.is_complete());
            prop_assert_eq!(errors, 0);
        } else {
            prop_assert_eq!(errors, 1);
            let truncated_last = matches!(items.last(), Some(Err(ReadError::Truncated { .. })));
            prop_assert!(truncated_last);
        }
    }
}

fn small_fixture() -> Vec<u8> {
    static BYTES: std::sync::OnceLock<Vec<u8>> = std::sync::OnceLock::new();
    BYTES.get_or_init(make_small_fixture).clone()
}

fn make_small_fixture() -> Vec<u8> {
    let topics = Topics::default();
    let mut written = one_of_each(&topics, 0, 0);
    written.extend(one_of_each(&topics, 600 * MS, 1));
    written.extend(one_of_each(&topics, 1200 * MS, 2));
    record(&written, RecorderOptions { flush_period_ns: 500 * MS, ..RecorderOptions::default() })
}

/// Reads `bytes` and walks every message: any result but a panic is fine.
fn read_all(bytes: Vec<u8>) {
    if let Ok(run) = RunReader::from_bytes(bytes) {
        let _ = run.topics();
        let _ = run.duration_ns();
        let _ = run.require_topics(&["/scan"]);
        let n = run.messages(&Topics::default()).count() as u64;
        assert!(n >= run.message_count());
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..2048), magic in any::<bool>()) {
        let mut input = if magic { mcap::MAGIC.to_vec() } else { Vec::new() };
        input.extend(bytes);
        read_all(input);
    }

    #[test]
    fn mutated_and_cut_files_never_panic(
        edits in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 0..8),
        cut in any::<prop::sample::Index>(),
    ) {
        let mut bytes = small_fixture();
        for (at, value) in edits {
            let i = at.index(bytes.len());
            bytes[i] = value;
        }
        let len = cut.index(bytes.len() + 1);
        bytes.truncate(len);
        read_all(bytes);
    }

    /// Records made of random opcodes and lengths after a valid header.
    #[test]
    fn random_records_never_panic(
        records in proptest::collection::vec((0u8..0x12, proptest::collection::vec(any::<u8>(), 0..64)), 0..12),
    ) {
        let mut bytes = small_fixture();
        let header_end = 8 + 9 + u64::from_le_bytes(bytes[9..17].try_into().unwrap()) as usize;
        bytes.truncate(header_end);
        for (opcode, body) in records {
            bytes.push(opcode);
            bytes.extend((body.len() as u64).to_le_bytes());
            bytes.extend(body);
        }
        read_all(bytes);
    }
}
