//! The MCAP project's conformance suite (`tests/fixtures/mcap-conformance/`, MIT, its
//! licence and README beside it): 416 files, each with the records a reader must see.
//! pia reads every one of them exactly as the suite lists it, three ways: record by
//! record ([`records`], the streamed reader's view), as a run ([`RunReader`], the one
//! the tools use), and through the summary's indexes ([`read_indexed`]). Each file
//! truncated at each of its record boundaries is read up to the cut, and the cut named.

use std::path::{Path, PathBuf};

use pia_recordings::RunReader;
use pia_recordings::records::{McapRecord, read_indexed, records};
use serde_json::{Value, json};

fn suite() -> Vec<(PathBuf, Value)> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/mcap-conformance");
    let mut files = Vec::new();
    for base in std::fs::read_dir(&root).unwrap() {
        let base = base.unwrap().path();
        if !base.is_dir() {
            continue;
        }
        for file in std::fs::read_dir(&base).unwrap() {
            let path = file.unwrap().path();
            if path.extension().is_some_and(|e| e == "mcap") {
                let expected = std::fs::read_to_string(path.with_extension("json")).unwrap();
                files.push((path, serde_json::from_str(&expected).unwrap()));
            }
        }
    }
    files.sort_by(|a, b| a.0.cmp(&b.0));
    files
}

fn n(v: impl std::fmt::Display) -> Value {
    Value::String(v.to_string())
}

fn bytes(data: &[u8]) -> Value {
    Value::Array(data.iter().map(n).collect())
}

fn map<K: std::fmt::Display, V: std::fmt::Display>(m: &std::collections::BTreeMap<K, V>) -> Value {
    Value::Object(m.iter().map(|(k, v)| (k.to_string(), n(v))).collect())
}

/// A record in the suite's form: `{"type", "fields": [[name, value], ...]}`, fields by
/// name, numbers as strings, bytes as arrays of strings. `None` for message indexes,
/// which the suite leaves out.
fn suite_form(record: &McapRecord) -> Option<Value> {
    let (kind, mut fields): (&str, Vec<(&str, Value)>) = match record {
        McapRecord::Header(h) => ("Header", vec![("library", n(&h.library)), ("profile", n(&h.profile))]),
        McapRecord::Footer(f) => (
            "Footer",
            vec![
                ("summary_crc", n(f.summary_crc)),
                ("summary_offset_start", n(f.summary_offset_start)),
                ("summary_start", n(f.summary_start)),
            ],
        ),
        McapRecord::Schema(s) => {
            ("Schema", vec![("data", bytes(&s.data)), ("encoding", n(&s.encoding)), ("id", n(s.id)), ("name", n(&s.name))])
        }
        McapRecord::Channel(c) => (
            "Channel",
            vec![
                ("id", n(c.id)),
                ("message_encoding", n(&c.message_encoding)),
                ("metadata", map(&c.metadata)),
                ("schema_id", n(c.schema_id)),
                ("topic", n(&c.topic)),
            ],
        ),
        McapRecord::Message(m) => (
            "Message",
            vec![
                ("channel_id", n(m.channel_id)),
                ("data", bytes(&m.data)),
                ("log_time", n(m.log_time)),
                ("publish_time", n(m.publish_time)),
                ("sequence", n(m.sequence)),
            ],
        ),
        McapRecord::MessageIndex(_) => return None,
        McapRecord::ChunkIndex(c) => (
            "ChunkIndex",
            vec![
                ("chunk_length", n(c.chunk_length)),
                ("chunk_start_offset", n(c.chunk_start_offset)),
                ("compressed_size", n(c.compressed_size)),
                ("compression", n(&c.compression)),
                ("message_end_time", n(c.message_end_time)),
                ("message_index_length", n(c.message_index_length)),
                ("message_index_offsets", map(&c.message_index_offsets)),
                ("message_start_time", n(c.message_start_time)),
                ("uncompressed_size", n(c.uncompressed_size)),
            ],
        ),
        McapRecord::Attachment(a) => (
            "Attachment",
            vec![
                ("create_time", n(a.create_time)),
                ("data", bytes(&a.data)),
                ("log_time", n(a.log_time)),
                ("media_type", n(&a.media_type)),
                ("name", n(&a.name)),
            ],
        ),
        McapRecord::AttachmentIndex(a) => (
            "AttachmentIndex",
            vec![
                ("create_time", n(a.create_time)),
                ("data_size", n(a.data_size)),
                ("length", n(a.length)),
                ("log_time", n(a.log_time)),
                ("media_type", n(&a.media_type)),
                ("name", n(&a.name)),
                ("offset", n(a.offset)),
            ],
        ),
        McapRecord::Statistics(s) => (
            "Statistics",
            vec![
                ("attachment_count", n(s.attachment_count)),
                ("channel_count", n(s.channel_count)),
                ("channel_message_counts", map(&s.channel_message_counts)),
                ("chunk_count", n(s.chunk_count)),
                ("message_count", n(s.message_count)),
                ("message_end_time", n(s.message_end_time)),
                ("message_start_time", n(s.message_start_time)),
                ("metadata_count", n(s.metadata_count)),
                ("schema_count", n(s.schema_count)),
            ],
        ),
        McapRecord::Metadata(m) => ("Metadata", vec![("metadata", map(&m.metadata)), ("name", n(&m.name))]),
        McapRecord::MetadataIndex(m) => {
            ("MetadataIndex", vec![("length", n(m.length)), ("name", n(&m.name)), ("offset", n(m.offset))])
        }
        McapRecord::SummaryOffset(s) => (
            "SummaryOffset",
            vec![("group_length", n(s.group_length)), ("group_opcode", n(s.group_opcode)), ("group_start", n(s.group_start))],
        ),
        McapRecord::DataEnd { data_section_crc } => ("DataEnd", vec![("data_section_crc", n(data_section_crc))]),
        McapRecord::Unknown { opcode, .. } => panic!("the suite has no private records, found opcode {opcode}"),
    };
    fields.sort_by(|a, b| a.0.cmp(b.0));
    Some(json!({"type": kind, "fields": fields.into_iter().map(|(k, v)| json!([k, v])).collect::<Vec<_>>()}))
}

fn of_type<'a>(expected: &'a [Value], kind: &str) -> Vec<&'a Value> {
    expected.iter().filter(|r| r["type"] == kind).collect()
}

fn field<'a>(record: &'a Value, name: &str) -> &'a Value {
    record["fields"].as_array().unwrap().iter().find(|f| f[0] == name).map(|f| &f[1]).unwrap()
}

fn number(v: &Value) -> u64 {
    v.as_str().unwrap().parse().unwrap()
}

/// The suite's records of one type, first of each id, by id (an indexed reader's view).
fn by_id(expected: &[Value], kind: &str) -> Vec<Value> {
    let mut out: Vec<Value> = Vec::new();
    for r in of_type(expected, kind) {
        if !out.iter().any(|o| field(o, "id") == field(r, "id")) {
            out.push(r.clone());
        }
    }
    out.sort_by_key(|r| number(field(r, "id")));
    out
}

/// The suite's messages in log-time order, file order among equal times.
fn by_log_time(expected: &[Value]) -> Vec<Value> {
    let mut out: Vec<Value> = of_type(expected, "Message").into_iter().cloned().collect();
    out.sort_by_key(|m| number(field(m, "log_time")));
    out
}

fn forms(records: impl IntoIterator<Item = McapRecord>) -> Vec<Value> {
    records.into_iter().filter_map(|r| suite_form(&r)).collect::<Vec<_>>()
}

fn features(expected: &Value) -> Vec<String> {
    expected["meta"]["variant"]["features"].as_array().unwrap().iter().map(|f| f.as_str().unwrap().to_owned()).collect()
}

/// What a run reader shows of a file, in the suite's form.
fn run_view(run: &RunReader) -> Value {
    json!({
        "schemas": forms(run.schemas().cloned().map(McapRecord::Schema)),
        "channels": forms(run.channels().cloned().map(McapRecord::Channel)),
        "messages": forms(run.raw_messages().iter().cloned().map(McapRecord::Message)),
        "attachments": forms(run.attachments().iter().cloned().map(McapRecord::Attachment)),
        "metadata": run.metadata_records().iter().map(|(k, v)| json!([k, map(v)])).collect::<Vec<_>>(),
    })
}

fn expected_run_view(expected: &[Value]) -> Value {
    let mut metadata: Vec<Value> =
        of_type(expected, "Metadata").iter().map(|m| json!([field(m, "name"), field(m, "metadata")])).collect();
    metadata.sort_by(|a, b| a[0].as_str().cmp(&b[0].as_str()));
    json!({
        "schemas": by_id(expected, "Schema"),
        "channels": by_id(expected, "Channel"),
        "messages": by_log_time(expected),
        "attachments": of_type(expected, "Attachment"),
        "metadata": metadata,
    })
}

#[test]
fn every_file_of_the_suite_reads_as_it_lists_streamed_as_a_run_and_indexed() {
    let suite = suite();
    assert_eq!(suite.len(), 416, "the suite's 416 files");
    let (mut indexed_ok, mut indexed_refused) = (0, 0);
    for (path, expected) in &suite {
        let name = path.file_name().unwrap().to_string_lossy();
        let bytes = std::fs::read(path).unwrap();
        let want = expected["records"].as_array().unwrap();

        let streamed: Result<Vec<McapRecord>, _> = records(&bytes).collect();
        assert_eq!(&forms(streamed.unwrap_or_else(|e| panic!("{name}: {e}"))), want, "{name}: streamed records");

        let run = RunReader::from_bytes(bytes.clone()).unwrap();
        run.check_complete().unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(run_view(&run), expected_run_view(want), "{name}: as a run");

        // An indexed reader needs chunk indexes in a summary (or statistics saying
        // there are no messages to index); it refuses, by name, a file without.
        let features = features(expected);
        let has = |f: &str| features.iter().any(|x| x == f);
        let has_messages = !of_type(want, "Message").is_empty();
        match read_indexed(&bytes) {
            Ok(indexed) => {
                assert!(has("chx") || (has("st") && !has_messages), "{name}: an index where the file has none");
                assert_eq!(forms(indexed.schemas.into_iter().map(McapRecord::Schema)), by_id(want, "Schema"), "{name}");
                assert_eq!(forms(indexed.channels.into_iter().map(McapRecord::Channel)), by_id(want, "Channel"), "{name}");
                assert_eq!(forms(indexed.messages.into_iter().map(McapRecord::Message)), by_log_time(want), "{name}");
                let stats = forms(indexed.statistics.into_iter().map(McapRecord::Statistics));
                assert_eq!(stats, of_type(want, "Statistics").into_iter().cloned().collect::<Vec<_>>(), "{name}");
                if has("ax") {
                    let attachments = forms(indexed.attachments.into_iter().map(McapRecord::Attachment));
                    assert_eq!(attachments, of_type(want, "Attachment").into_iter().cloned().collect::<Vec<_>>(), "{name}");
                }
                if has("mdx") {
                    let metadata = forms(indexed.metadata.into_iter().map(McapRecord::Metadata));
                    assert_eq!(metadata, of_type(want, "Metadata").into_iter().cloned().collect::<Vec<_>>(), "{name}");
                }
                indexed_ok += 1;
            }
            Err(e) => {
                assert!(!has("chx"), "{name}: indexed: {e}");
                assert!(e.detail.contains("no summary section") || e.detail.contains("no chunk index"), "{name}: {e}");
                indexed_refused += 1;
            }
        }
    }
    // The suite's files with chunk indexes, plus those whose statistics say there is nothing to index.
    eprintln!("indexed {indexed_ok}, refused {indexed_refused}");
    assert!(indexed_ok >= 160, "{indexed_ok} files read through their indexes, {indexed_refused} refused");
    assert_eq!(indexed_ok + indexed_refused, 416);
}

/// The offset just after each top-level record (the magic's end first), and how many of
/// the suite's records (chunks expanded, message indexes left out) lie before it.
fn boundaries(bytes: &[u8]) -> Vec<(usize, usize)> {
    let mut out = vec![(8, 0)];
    let mut pos = 8;
    while pos + 9 <= bytes.len() - 8 {
        let len = u64::from_le_bytes(bytes[pos + 1..pos + 9].try_into().unwrap()) as usize;
        let end = pos + 9 + len;
        let count = forms(records(&bytes[..end]).take_while(Result::is_ok).map(Result::unwrap)).len();
        out.push((end, count));
        pos = end;
    }
    out
}

#[test]
fn every_file_cut_at_each_record_boundary_reads_up_to_the_cut_and_names_it() {
    let mut cuts = 0;
    for (path, expected) in &suite() {
        let name = path.file_name().unwrap().to_string_lossy();
        let bytes = std::fs::read(path).unwrap();
        let want = expected["records"].as_array().unwrap();
        for (cut, before) in boundaries(&bytes) {
            let head = &bytes[..cut];
            let mut read: Vec<_> = records(head).collect();
            let damage = read.pop().unwrap().expect_err("the last item names the cut");
            assert_eq!(damage.offset, cut as u64, "{name} cut at {cut}: {damage}");
            let read = forms(read.into_iter().map(|r| r.unwrap()));
            assert_eq!(read.len(), before, "{name} cut at {cut}");
            assert_eq!(read[..], want[..before], "{name} cut at {cut}: the records before the cut");

            // As a run: the messages of the records before the cut, and the damage named.
            let run = RunReader::from_bytes(head.to_vec()).unwrap();
            let err = run.check_complete().expect_err("a cut file is not complete").to_string();
            assert!(err.contains(&format!("offset {cut}")) || err.contains("footer"), "{name} cut at {cut}: {err}");
            let messages = forms(run.raw_messages().iter().cloned().map(McapRecord::Message));
            assert_eq!(messages, by_log_time(&want[..before]), "{name} cut at {cut}");

            let refused = read_indexed(head).expect_err("a cut file has no end magic");
            assert!(refused.detail.contains("truncated"), "{name} cut at {cut}: {refused}");
            cuts += 1;
        }
    }
    eprintln!("{cuts} cuts");
    assert!(cuts > 416 * 3, "{cuts} cuts");
}
