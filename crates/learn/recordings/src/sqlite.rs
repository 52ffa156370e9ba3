//! rosbag2's sqlite3 storage (`.db3`, Humble's default): tables
//! `topics(id, name, type, serialization_format, offered_qos_profiles)` and
//! `messages(id, topic_id, timestamp, data)`, and since Iron
//! `message_definitions(topic_type, encoding, encoded_message_definition, ...)`.
//!
//! The database is opened read-only with bundled SQLite (no system library). A
//! database whose pages end early (a recorder that died) keeps the rows read before
//! the damage and is reported as truncated, like an MCAP cut short.

use std::collections::BTreeMap;
use std::path::Path;

use rusqlite::{Connection, OpenFlags};

use crate::read::{ReadError, RunReader, TableTopic};

fn err(path: &Path, reason: impl std::fmt::Display) -> ReadError {
    ReadError::Sqlite { path: path.to_owned(), reason: reason.to_string() }
}

/// Reads the database whose bytes are `bytes` (read from, or decompressed from, `path`).
pub(crate) fn read(path: &Path, bytes: &[u8]) -> Result<RunReader, ReadError> {
    // SQLite reads files: the bytes go to a private temporary copy, so a file
    // being written, a decompressed split and a file on disk are read the same way.
    let tmp = TempDb::write(bytes).map_err(|source| ReadError::Io { path: std::env::temp_dir(), source })?;
    let conn = Connection::open_with_flags(&tmp.0, OpenFlags::SQLITE_OPEN_READ_ONLY | OpenFlags::SQLITE_OPEN_NO_MUTEX).map_err(
        |source| ReadError::SqliteDb { path: path.to_owned(), what: "opening the database", source: Box::new(source) },
    )?;
    let topics = read_topics(&conn).map_err(|source| ReadError::SqliteDb {
        path: path.to_owned(),
        what: "reading the topics table",
        source: Box::new(source),
    })?;
    if topics.is_empty() {
        return Err(err(path, "the topics table is empty: not a recording"));
    }
    let by_id: BTreeMap<i64, u16> = topics.iter().map(|t| (t.0, t.1.id)).collect();
    let mut messages = Vec::new();
    let mut damage = None;
    let mut unknown_topic = 0u64;
    match conn.prepare("SELECT topic_id, timestamp, data FROM messages ORDER BY timestamp, id") {
        Err(e) => damage = Some(format!("the messages table cannot be read: {e}")),
        Ok(mut stmt) => match stmt.query([]) {
            Err(e) => damage = Some(format!("the messages table cannot be read: {e}")),
            Ok(mut rows) => loop {
                match rows.next() {
                    Ok(None) => break,
                    Ok(Some(row)) => {
                        let parsed =
                            (|| -> rusqlite::Result<(i64, i64, Vec<u8>)> { Ok((row.get(0)?, row.get(1)?, row.get(2)?)) })();
                        match parsed {
                            Ok((topic_id, ts, data)) => match (by_id.get(&topic_id), u64::try_from(ts)) {
                                (Some(&channel), Ok(t)) => messages.push((channel, t, data)),
                                (None, _) => unknown_topic += 1,
                                (_, Err(_)) => {
                                    damage = Some(format!("a message with negative timestamp {ts}"));
                                    break;
                                }
                            },
                            Err(e) => {
                                damage = Some(format!("a message row does not read: {e}"));
                                break;
                            }
                        }
                    }
                    Err(e) => {
                        damage = Some(format!("after {} messages: {e}", messages.len()));
                        break;
                    }
                }
            },
        },
    }
    if damage.is_none()
        && let Some(expected) = header_size(bytes)
        && (bytes.len() as u64) < expected
    {
        damage =
            Some(format!("the file has {} bytes, its header says {expected}: cut short (the rows read are kept)", bytes.len()));
    }
    if unknown_topic > 0 && damage.is_none() {
        damage = Some(format!("{unknown_topic} messages name a topic id the topics table does not have"));
    }
    let definitions = read_definitions(&conn);
    let topics = topics
        .into_iter()
        .map(|(_, mut t)| {
            t.definition = definitions.get(&t.type_name).cloned();
            t
        })
        .collect();
    Ok(RunReader::from_tables("rosbag2 sqlite3", topics, messages, damage))
}

/// The database's size from its header (page size × page count), when the header's
/// page count is valid (SQLite ≥ 3.7.0 keeps it so).
fn header_size(bytes: &[u8]) -> Option<u64> {
    let h = bytes.get(..100)?;
    let page_size = match u16::from_be_bytes([h[16], h[17]]) {
        1 => 65_536,
        n => u64::from(n),
    };
    let pages = u64::from(u32::from_be_bytes([h[28], h[29], h[30], h[31]]));
    let valid = h[24..28] == h[92..96] && pages > 0;
    valid.then_some(page_size * pages)
}

fn read_topics(conn: &Connection) -> rusqlite::Result<Vec<(i64, TableTopic)>> {
    // The columns by name from the schema, as values (rusqlite's `column_names` panics
    // on a name that is not UTF-8); then a query naming the columns found.
    let mut info = conn.prepare("SELECT name FROM pragma_table_info('topics') ORDER BY cid")?;
    let names: Vec<String> = info
        .query_map([], |r| {
            Ok(match r.get_ref(0)? {
                rusqlite::types::ValueRef::Text(b) | rusqlite::types::ValueRef::Blob(b) => {
                    String::from_utf8_lossy(b).into_owned()
                }
                _ => String::new(),
            })
        })?
        .collect::<Result<_, _>>()?;
    let known = ["id", "name", "type", "serialization_format", "offered_qos_profiles", "type_description_hash"];
    let present: Vec<&str> = known.into_iter().filter(|k| names.iter().any(|n| n == k)).collect();
    let col = |n: &str| present.iter().position(|c| *c == n);
    let (Some(id), Some(name), Some(ty), Some(fmt)) = (col("id"), col("name"), col("type"), col("serialization_format")) else {
        return Err(rusqlite::Error::InvalidColumnName(format!("topics has columns [{}]", names.join(", "))));
    };
    let mut stmt = conn.prepare(&format!("SELECT {} FROM topics ORDER BY id", present.join(", ")))?;
    let qos = col("offered_qos_profiles");
    let hash = col("type_description_hash");
    let mut out = Vec::new();
    let mut rows = stmt.query([])?;
    while let Some(row) = rows.next()? {
        let n = out.len();
        let channel = u16::try_from(n + 1).map_err(|_| rusqlite::Error::InvalidQuery)?;
        let mut metadata = BTreeMap::new();
        if let Some(q) = qos {
            metadata.insert("offered_qos_profiles".to_owned(), row.get::<_, Option<String>>(q)?.unwrap_or_default());
        }
        if let Some(h) = hash
            && let Some(v) = row.get::<_, Option<String>>(h)?
        {
            metadata.insert("topic_type_hash".to_owned(), v);
        }
        out.push((
            row.get::<_, i64>(id)?,
            TableTopic {
                id: channel,
                name: row.get(name)?,
                type_name: row.get(ty)?,
                encoding: row.get(fmt)?,
                metadata,
                definition: None,
            },
        ));
    }
    Ok(out)
}

/// `message_definitions` (Iron and later): the `ros2msg` text of each type. Older
/// bags have no such table: no text, which pia does not need to decode.
fn read_definitions(conn: &Connection) -> BTreeMap<String, (String, Vec<u8>)> {
    let mut out = BTreeMap::new();
    let Ok(mut stmt) = conn.prepare("SELECT topic_type, encoding, encoded_message_definition FROM message_definitions") else {
        return out;
    };
    let Ok(mut rows) = stmt.query([]) else { return out };
    while let Ok(Some(row)) = rows.next() {
        if let (Ok(ty), Ok(enc), Ok(text)) = (row.get::<_, String>(0), row.get::<_, String>(1), row.get::<_, String>(2)) {
            out.insert(ty, (enc, text.into_bytes()));
        }
    }
    out
}

/// A temporary database file, removed when dropped.
struct TempDb(std::path::PathBuf);

impl TempDb {
    fn write(bytes: &[u8]) -> std::io::Result<TempDb> {
        use std::sync::atomic::{AtomicU64, Ordering};
        static NEXT: AtomicU64 = AtomicU64::new(0);
        let n = NEXT.fetch_add(1, Ordering::Relaxed);
        let path = std::env::temp_dir().join(format!("pia-db3-{}-{n}.db3", std::process::id()));
        std::fs::write(&path, bytes)?;
        Ok(TempDb(path))
    }
}

impl Drop for TempDb {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}
