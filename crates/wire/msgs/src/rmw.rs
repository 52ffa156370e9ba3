//! rmw_zenoh's wire: what a ROS 2 node on `RMW_IMPLEMENTATION=rmw_zenoh_cpp`
//! (Jazzy, Kilted, Rolling) expects of a Zenoh peer, built from the schemas this
//! crate owns.
//!
//! - [`type_hash`]: the RIHS01 type hash of REP-2016, computed like rosidl's
//!   `rosidl_generator_type_description` from the `.msg` text: the type
//!   description as JSON (fields in declaration order without default values or
//!   constants, referenced types sorted by name), its SHA-256.
//! - [`topic_key`]: the topic key, `<domain>/<topic>/<pkg>::msg::dds_::<Type>_/<hash>`.
//! - [`Attachment`]: the 33 bytes every sample carries (sequence number, source
//!   time, publisher GID); a subscriber of rmw_zenoh drops a sample without it.
//! - [`node_token`], [`endpoint_token`], [`Qos`]: the liveliness tokens
//!   `ros2 node list` and `ros2 topic list` read (`@ros2_lv/...`), and the
//!   [`gid`] rmw_zenoh derives from them.
//!
//! Sources: rmw_zenoh's `docs/design.md`, `liveliness_utils.cpp`,
//! `attachment_helpers.cpp`; rosidl's `type_description` generator. The hashes
//! are checked against Python rosbags' (`crates/wire/msgs/tests/fixtures/rmw/`).

use sha2::{Digest, Sha256};

use crate::message::MessageSchema;

/// Why a schema, a name or an attachment does not fit rmw_zenoh's wire.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum RmwError {
    /// A `.msg` line that is not `TYPE NAME [DEFAULT]` or a constant.
    #[error("{type_name}: line {line}: {reason}")]
    Definition {
        /// The message type.
        type_name: String,
        /// The line, 1-based.
        line: usize,
        /// What is wrong.
        reason: String,
    },
    /// A field's message type that the schema does not list as a dependency.
    #[error("{type_name}: field {field} uses {nested}, which is not among its dependencies")]
    Unresolved {
        /// The message type.
        type_name: String,
        /// The field.
        field: String,
        /// The type it names.
        nested: String,
    },
    /// A type name that is not `pkg/msg/Type`.
    #[error("type name {0:?}: expected pkg/msg/Type")]
    TypeName(String),
    /// A topic or node name that makes no key (empty, `//`, a wildcard, whitespace).
    #[error("name {name:?}: {reason}")]
    Name {
        /// The name.
        name: String,
        /// Why.
        reason: &'static str,
    },
    /// An attachment of the wrong size or GID length.
    #[error("attachment: {0}")]
    Attachment(String),
}

/// rosidl's field type ids (`type_description_interfaces/msg/FieldType`).
mod type_id {
    pub const NESTED: u8 = 1;
    pub const INT8: u8 = 2;
    pub const UINT8: u8 = 3;
    pub const INT16: u8 = 4;
    pub const UINT16: u8 = 5;
    pub const INT32: u8 = 6;
    pub const UINT32: u8 = 7;
    pub const INT64: u8 = 8;
    pub const UINT64: u8 = 9;
    pub const FLOAT: u8 = 10;
    pub const DOUBLE: u8 = 11;
    pub const BOOLEAN: u8 = 15;
    pub const BYTE: u8 = 16;
    pub const STRING: u8 = 17;
    pub const WSTRING: u8 = 18;
    pub const BOUNDED_STRING: u8 = 21;
    pub const BOUNDED_WSTRING: u8 = 22;
    /// Added for a fixed array, a bounded and an unbounded sequence.
    pub const ARRAY: u8 = 48;
    pub const BOUNDED_SEQUENCE: u8 = 96;
    pub const UNBOUNDED_SEQUENCE: u8 = 144;
}

/// One field of a type description.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldDescription {
    /// The field's name.
    pub name: String,
    /// rosidl's type id (element type plus 48, 96 or 144 for arrays and sequences).
    pub type_id: u8,
    /// Array size or sequence bound (0 otherwise).
    pub capacity: u64,
    /// String bound (0 when unbounded or not a string).
    pub string_capacity: u64,
    /// `pkg/msg/Type` of a nested message (empty otherwise).
    pub nested_type_name: String,
}

fn primitive(t: &str) -> Option<u8> {
    use type_id::*;
    Some(match t {
        "bool" => BOOLEAN,
        "byte" => BYTE,
        // `.msg`'s char is an unsigned 8-bit integer in ROS 2.
        "char" | "uint8" => UINT8,
        "int8" => INT8,
        "int16" => INT16,
        "uint16" => UINT16,
        "int32" => INT32,
        "uint32" => UINT32,
        "int64" => INT64,
        "uint64" => UINT64,
        "float32" => FLOAT,
        "float64" => DOUBLE,
        "string" => STRING,
        "wstring" => WSTRING,
        _ => return None,
    })
}

/// The package of `pkg/msg/Type`.
fn package(type_name: &str) -> Result<&str, RmwError> {
    match type_name.split('/').collect::<Vec<_>>()[..] {
        [pkg, "msg", name] if !pkg.is_empty() && !name.is_empty() => Ok(pkg),
        _ => Err(RmwError::TypeName(type_name.to_owned())),
    }
}

/// The fields of a `.msg` definition, in declaration order: constants
/// (`TYPE NAME=VALUE`), comments and default values left out, as rosidl's
/// type description has them. A message without fields gets rosidl's
/// `uint8 structure_needs_at_least_one_member`.
///
/// # Errors
/// [`RmwError::Definition`] for a line that is not a field or a constant,
/// [`RmwError::TypeName`] for a bad `type_name`.
pub fn fields(type_name: &str, definition: &str) -> Result<Vec<FieldDescription>, RmwError> {
    let pkg = package(type_name)?;
    let bad = |line: usize, reason: String| RmwError::Definition { type_name: type_name.to_owned(), line, reason };
    let mut out = Vec::new();
    for (i, raw) in definition.lines().enumerate() {
        let line = raw.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let (ty, rest) = line.split_once(char::is_whitespace).ok_or_else(|| bad(i + 1, format!("{line:?}: no field name")))?;
        let rest = rest.trim_start();
        let name_end = rest.find(|c: char| c.is_whitespace() || c == '=').unwrap_or(rest.len());
        let (name, after) = rest.split_at(name_end);
        if after.trim_start().starts_with('=') {
            continue; // a constant: not part of the description
        }
        if name.is_empty() || !name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(bad(i + 1, format!("field name {name:?}")));
        }
        out.push(field_type(ty, pkg).map_err(|r| bad(i + 1, r))?.named(name));
    }
    if out.is_empty() {
        out.push(FieldDescription {
            name: "structure_needs_at_least_one_member".into(),
            type_id: type_id::UINT8,
            capacity: 0,
            string_capacity: 0,
            nested_type_name: String::new(),
        });
    }
    Ok(out)
}

impl FieldDescription {
    fn named(mut self, name: &str) -> Self {
        self.name = name.to_owned();
        self
    }
}

fn number(s: &str, what: &str) -> Result<u64, String> {
    s.parse::<u64>().ok().filter(|&n| n > 0).ok_or_else(|| format!("{what} {s:?}"))
}

/// A `.msg` field type (`float64[36]`, `string<=8[]`, `std_msgs/Header`) in package `pkg`.
fn field_type(ty: &str, pkg: &str) -> Result<FieldDescription, String> {
    let (base, offset, capacity) = match ty.split_once('[') {
        None => (ty, 0, 0),
        Some((base, rest)) => {
            let inner = rest.strip_suffix(']').ok_or_else(|| format!("array type {ty:?}"))?;
            if inner.is_empty() {
                (base, type_id::UNBOUNDED_SEQUENCE, 0)
            } else if let Some(b) = inner.strip_prefix("<=") {
                (base, type_id::BOUNDED_SEQUENCE, number(b, "sequence bound")?)
            } else {
                (base, type_id::ARRAY, number(inner, "array size")?)
            }
        }
    };
    let (id, string_capacity, nested) = if let Some(b) = base.strip_prefix("string<=") {
        (type_id::BOUNDED_STRING, number(b, "string bound")?, String::new())
    } else if let Some(b) = base.strip_prefix("wstring<=") {
        (type_id::BOUNDED_WSTRING, number(b, "string bound")?, String::new())
    } else if let Some(id) = primitive(base) {
        (id, 0, String::new())
    } else {
        let nested = match base.split('/').collect::<Vec<_>>()[..] {
            [p, n] => format!("{p}/msg/{n}"),
            [p, "msg", n] => format!("{p}/msg/{n}"),
            [n] => format!("{pkg}/msg/{n}"),
            _ => return Err(format!("type {base:?}")),
        };
        let ok = |s: &str| !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '/');
        if !ok(&nested) {
            return Err(format!("type {base:?}"));
        }
        (type_id::NESTED, 0, nested)
    };
    Ok(FieldDescription { name: String::new(), type_id: id + offset, capacity, string_capacity, nested_type_name: nested })
}

/// A JSON string as Python's `json.dumps(ensure_ascii=True)` writes it.
fn json_string(s: &str, out: &mut String) {
    out.push('"');
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            '\r' => out.push_str("\\r"),
            '\t' => out.push_str("\\t"),
            c if (c as u32) < 0x20 || (c as u32) > 0x7e => {
                let mut buf = [0u16; 2];
                for u in c.encode_utf16(&mut buf) {
                    out.push_str(&format!("\\u{u:04x}"));
                }
            }
            c => out.push(c),
        }
    }
    out.push('"');
}

fn description_json(type_name: &str, fields: &[FieldDescription], out: &mut String) {
    out.push_str("{\"type_name\": ");
    json_string(type_name, out);
    out.push_str(", \"fields\": [");
    for (i, f) in fields.iter().enumerate() {
        if i > 0 {
            out.push_str(", ");
        }
        out.push_str("{\"name\": ");
        json_string(&f.name, out);
        out.push_str(&format!(
            ", \"type\": {{\"type_id\": {}, \"capacity\": {}, \"string_capacity\": {}, \"nested_type_name\": ",
            f.type_id, f.capacity, f.string_capacity
        ));
        json_string(&f.nested_type_name, out);
        out.push_str("}}");
    }
    out.push_str("]}");
}

/// The hashable type description of `schema`, as rosidl serialises it before hashing:
/// `{"type_description": {...}, "referenced_type_descriptions": [...]}` with every
/// type the fields use, transitively, sorted by name, default values left out,
/// `json.dumps` with `separators=(", ", ": ")`.
///
/// # Errors
/// As [`fields`]; [`RmwError::Unresolved`] for a nested type that is not among the
/// schema's dependencies.
pub fn type_description_json(schema: &MessageSchema) -> Result<String, RmwError> {
    let mut deps = schema.all_dependencies();
    deps.sort_by(|a, b| a.type_name.cmp(b.type_name));
    let known: Vec<&str> = deps.iter().map(|d| d.type_name).collect();
    let described = |s: &MessageSchema| -> Result<Vec<FieldDescription>, RmwError> {
        let f = fields(s.type_name, s.definition)?;
        for field in &f {
            if !field.nested_type_name.is_empty() && !known.contains(&field.nested_type_name.as_str()) {
                return Err(RmwError::Unresolved {
                    type_name: s.type_name.to_owned(),
                    field: field.name.clone(),
                    nested: field.nested_type_name.clone(),
                });
            }
        }
        Ok(f)
    };
    let mut out = String::from("{\"type_description\": ");
    description_json(schema.type_name, &described(schema)?, &mut out);
    out.push_str(", \"referenced_type_descriptions\": [");
    for (i, d) in deps.iter().enumerate() {
        if i > 0 {
            out.push_str(", ");
        }
        description_json(d.type_name, &described(d)?, &mut out);
    }
    out.push_str("]}");
    Ok(out)
}

/// The RIHS01 type hash of `schema`: `RIHS01_` and the SHA-256 of
/// [`type_description_json`], in lowercase hex.
///
/// ```
/// use pia_msgs::{RosMessage, Twist, rmw};
/// assert_eq!(
///     rmw::type_hash(&Twist::SCHEMA).unwrap(),
///     "RIHS01_9c45bf16fe0983d80e3cfe750d6835843d265a9a6c46bd2e609fcddde6fb8d2a"
/// );
/// ```
///
/// # Errors
/// As [`type_description_json`].
pub fn type_hash(schema: &MessageSchema) -> Result<String, RmwError> {
    let digest = Sha256::digest(type_description_json(schema)?.as_bytes());
    let mut s = String::from("RIHS01_");
    for b in digest {
        s.push_str(&format!("{b:02x}"));
    }
    Ok(s)
}

/// The DDS-style type name rmw_zenoh puts in keys: `sensor_msgs/msg/LaserScan` →
/// `sensor_msgs::msg::dds_::LaserScan_`.
///
/// # Errors
/// [`RmwError::TypeName`].
pub fn dds_type_name(type_name: &str) -> Result<String, RmwError> {
    let pkg = package(type_name)?;
    let name = &type_name[pkg.len() + "/msg/".len()..];
    Ok(format!("{pkg}::msg::dds_::{name}_"))
}

/// A fully qualified ROS 2 name (`/tiago/scan`) checked for a key: leading `/`
/// required or added, no trailing `/`, no empty chunk, no character a Zenoh
/// key cannot hold. Returns it without the leading `/`.
fn key_body(name: &str) -> Result<&str, RmwError> {
    let body = name.strip_prefix('/').unwrap_or(name);
    let bad = |reason| Err(RmwError::Name { name: name.to_owned(), reason });
    if body.is_empty() {
        return bad("empty");
    }
    if body.split('/').any(str::is_empty) {
        return bad("an empty chunk (`//` or a trailing `/`)");
    }
    if !body.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '/') {
        return bad("only letters, digits, `_` and `/` make a ROS 2 name");
    }
    Ok(body)
}

/// What Humble's rmw_zenoh (0.1.x) writes where later ones write the type hash:
/// Humble has no type hashes, and its keys and tokens do not match newer peers'.
pub const HUMBLE_TYPE_HASH: &str = "TypeHashNotSupported";

/// The type-hash segment of keys and tokens: the RIHS01 hash, or Humble's placeholder.
///
/// # Errors
/// As [`type_hash`].
pub fn hash_segment(schema: &MessageSchema, humble: bool) -> Result<String, RmwError> {
    if humble { Ok(HUMBLE_TYPE_HASH.to_owned()) } else { type_hash(schema) }
}

/// The key rmw_zenoh publishes a topic on: `0/tiago/scan/sensor_msgs::msg::dds_::LaserScan_/RIHS01_…`.
///
/// # Errors
/// [`RmwError::Name`] for a topic that is no ROS 2 name; as [`type_hash`].
pub fn topic_key(domain: u32, topic: &str, schema: &MessageSchema) -> Result<String, RmwError> {
    Ok(format!("{domain}/{}/{}/{}", key_body(topic)?, dds_type_name(schema.type_name)?, type_hash(schema)?))
}

/// The liveliness-token form of a name: every `/` written `%` (an empty name, or `/`, is `%`).
pub fn mangle(name: &str) -> String {
    if name.is_empty() { "%".into() } else { name.replace('/', "%") }
}

/// rmw_zenoh's reliability.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Reliability {
    /// Every sample delivered (rmw_zenoh's default).
    Reliable,
    /// Samples may be dropped (sensor data).
    BestEffort,
}

/// rmw_zenoh's durability.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Durability {
    /// Late joiners get nothing (the default).
    Volatile,
    /// Late joiners get the last samples (maps, `/tf_static`).
    TransientLocal,
}

/// The QoS an endpoint advertises in its token.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    /// Reliability.
    pub reliability: Reliability,
    /// Durability.
    pub durability: Durability,
    /// History depth (keep last).
    pub depth: u32,
}

impl Qos {
    /// rclcpp's default for topics: reliable, volatile, keep last 10.
    pub const DEFAULT: Qos = Qos { reliability: Reliability::Reliable, durability: Durability::Volatile, depth: 10 };
    /// `rclcpp::SensorDataQoS`: best effort, volatile, keep last 5.
    pub const SENSOR_DATA: Qos = Qos { reliability: Reliability::BestEffort, durability: Durability::Volatile, depth: 5 };
    /// A latched topic (map_server's `/map`, `/tf_static`): reliable, transient local, keep last 1.
    pub const LATCHED: Qos = Qos { reliability: Reliability::Reliable, durability: Durability::TransientLocal, depth: 1 };

    /// The token's QoS field (`qos_to_keyexpr`): each value left empty when it is
    /// rmw_zenoh's default (reliable, volatile, keep last 42, infinite deadline and
    /// lifespan, automatic liveliness), the enums as rmw's numbers.
    pub fn keyexpr(&self) -> String {
        let reliability = match self.reliability {
            Reliability::Reliable => String::new(),
            Reliability::BestEffort => "2".into(),
        };
        let durability = match self.durability {
            Durability::Volatile => String::new(),
            Durability::TransientLocal => "1".into(),
        };
        let depth = if self.depth == 42 { String::new() } else { self.depth.to_string() };
        format!("{reliability}:{durability}:,{depth}:,:,:,,")
    }
}

/// An endpoint's kind in its token.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EndpointKind {
    /// A publisher (`MP`).
    Publisher,
    /// A subscription (`MS`).
    Subscription,
}

/// A node of pia on the ROS 2 graph: what its tokens carry.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeIdentity {
    /// The ROS domain (`ROS_DOMAIN_ID`).
    pub domain: u32,
    /// The Zenoh session's id, as rmw_zenoh writes it (lowercase hex).
    pub zid: String,
    /// The node's id within the session.
    pub node_id: u32,
    /// The node's namespace (`/tiago`; `/` for none).
    pub namespace: String,
    /// The node's name (`pia_control`).
    pub name: String,
    /// A Humble graph: tokens carry [`HUMBLE_TYPE_HASH`] instead of the type hash.
    pub humble: bool,
}

impl NodeIdentity {
    fn prefix(&self, entity_id: u32, kind: &str) -> Result<String, RmwError> {
        if self.name.is_empty() || !self.name.chars().all(|c| c.is_ascii_alphanumeric() || c == '_') {
            return Err(RmwError::Name { name: self.name.clone(), reason: "a node name is letters, digits and `_`" });
        }
        if self.namespace != "/" {
            key_body(&self.namespace)?;
        }
        // The enclave is `/` (no security enclave), written `%` like an empty namespace.
        Ok(format!(
            "@ros2_lv/{}/{}/{}/{entity_id}/{kind}/%/{}/{}",
            self.domain,
            self.zid,
            self.node_id,
            mangle(if self.namespace == "/" { "" } else { &self.namespace }),
            self.name
        ))
    }
}

/// The node's liveliness token: `@ros2_lv/<domain>/<zid>/<nid>/<nid>/NN/%/<namespace>/<name>`.
///
/// # Errors
/// [`RmwError::Name`] for a node name or namespace that makes no key.
pub fn node_token(node: &NodeIdentity) -> Result<String, RmwError> {
    node.prefix(node.node_id, "NN")
}

/// An endpoint's liveliness token:
/// `@ros2_lv/<domain>/<zid>/<nid>/<eid>/<MP|MS>/%/<namespace>/<node>/<topic>/<type>/<hash>/<qos>`,
/// the topic fully qualified with `/` as `%`.
///
/// # Errors
/// As [`node_token`] and [`topic_key`].
pub fn endpoint_token(
    node: &NodeIdentity,
    entity_id: u32,
    kind: EndpointKind,
    topic: &str,
    schema: &MessageSchema,
    qos: Qos,
) -> Result<String, RmwError> {
    let kind = match kind {
        EndpointKind::Publisher => "MP",
        EndpointKind::Subscription => "MS",
    };
    let topic = format!("/{}", key_body(topic)?);
    Ok(format!(
        "{}/{}/{}/{}/{}",
        node.prefix(entity_id, kind)?,
        mangle(&topic),
        dds_type_name(schema.type_name)?,
        hash_segment(schema, node.humble)?,
        qos.keyexpr()
    ))
}

/// The GID rmw_zenoh gives an entity: the XXH3 128-bit hash of its liveliness
/// token, low 64 bits then high 64 bits, little endian.
pub fn gid(token: &str) -> [u8; 16] {
    xxhash_rust::xxh3::xxh3_128(token.as_bytes()).to_le_bytes()
}

/// The attachment of every rmw_zenoh sample: sequence number, source time and the
/// publisher's GID, serialised as zenoh-ext does (`i64` LE, `i64` LE, the GID's
/// length `16` as one byte, the 16 bytes).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Attachment {
    /// The publisher's sequence number: 1 for its first sample, +1 for each.
    pub sequence: i64,
    /// When the sample was published, ns since the Unix epoch (wall clock, also in simulated time).
    pub source_timestamp_ns: i64,
    /// The publisher's GID.
    pub gid: [u8; 16],
}

impl Attachment {
    /// Its encoded size.
    pub const LEN: usize = 8 + 8 + 1 + 16;

    /// The 33 bytes.
    pub fn encode(&self) -> [u8; Self::LEN] {
        let mut b = [0u8; Self::LEN];
        b[..8].copy_from_slice(&self.sequence.to_le_bytes());
        b[8..16].copy_from_slice(&self.source_timestamp_ns.to_le_bytes());
        b[16] = 16;
        b[17..].copy_from_slice(&self.gid);
        b
    }

    /// Reads one.
    ///
    /// # Errors
    /// [`RmwError::Attachment`] for another size or a GID length other than 16.
    pub fn decode(b: &[u8]) -> Result<Attachment, RmwError> {
        if b.len() != Self::LEN {
            return Err(RmwError::Attachment(format!("{} bytes, expected {}", b.len(), Self::LEN)));
        }
        if b[16] != 16 {
            return Err(RmwError::Attachment(format!("GID length {}, expected 16", b[16])));
        }
        let i64_at = |o: usize| {
            let mut x = [0u8; 8];
            x.copy_from_slice(&b[o..o + 8]);
            i64::from_le_bytes(x)
        };
        let mut gid = [0u8; 16];
        gid.copy_from_slice(&b[17..]);
        Ok(Attachment { sequence: i64_at(0), source_timestamp_ns: i64_at(8), gid })
    }
}

/// Follows one publisher's sequence numbers: how many samples were missed,
/// and which arrived again or out of order.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct SequenceTracker {
    last: std::collections::BTreeMap<[u8; 16], i64>,
    /// Samples missed (gaps in a publisher's sequence numbers).
    pub missed: u64,
    /// Samples whose number was not above the last one seen from their publisher.
    pub repeated: u64,
}

impl SequenceTracker {
    /// The most publishers followed; past it, new ones are not (an invented GID
    /// cannot grow the tracker).
    pub const MAX_PUBLISHERS: usize = 256;

    /// Records `a`; false when it repeats or precedes a number already seen.
    pub fn observe(&mut self, a: &Attachment) -> bool {
        match self.last.get_mut(&a.gid) {
            Some(last) if a.sequence <= *last => {
                self.repeated += 1;
                false
            }
            Some(last) => {
                self.missed += u64::try_from(a.sequence - *last - 1).unwrap_or(0);
                *last = a.sequence;
                true
            }
            None => {
                if self.last.len() < Self::MAX_PUBLISHERS {
                    self.last.insert(a.gid, a.sequence);
                }
                true
            }
        }
    }
}

#[cfg(test)]
mod tests;
