//! A process's presence on the wire in its key style. With zenoh-bridge-ros2dds's
//! keys this is plain Zenoh. With rmw_zenoh's, every sample a publisher puts carries
//! rmw_zenoh's attachment (sequence number, source time, GID), every subscription reads
//! it (gaps counted), and the process holds the liveliness tokens of its node and of
//! each publisher and subscription, so `ros2 node list` and `ros2 topic list -v` on
//! the robot show it with the right types.
//!
//! Samples are read whatever their attachment: the topic's type comes from the key
//! (its hash is of pia's own schema), so nothing waits for a peer's tokens.

use std::sync::atomic::{AtomicI64, AtomicU32, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};

use pia_msgs::rmw::{self, Attachment, EndpointKind, NodeIdentity, Qos, SequenceTracker};
use pia_msgs::{KeyStyle, MessageSchema};
use serde::{Deserialize, Serialize};
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::Publisher;
use zenoh::qos::CongestionControl;
use zenoh::sample::Sample;
use zenoh::{Session, Wait};

use crate::LiveError;

/// What a process's subscriptions saw of rmw_zenoh's attachments.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct WireStats {
    /// Samples with a well-formed attachment.
    pub attached: u64,
    /// Samples without one (zenoh-bridge-ros2dds, or a plain Zenoh peer).
    pub unattached: u64,
    /// Attachments that did not decode (read anyway: the payload is judged on its own).
    pub bad_attachments: u64,
    /// Samples missed: gaps in a publisher's sequence numbers.
    pub missed: u64,
    /// Samples whose sequence number was not above their publisher's last.
    pub repeated: u64,
}

#[derive(Debug, Default)]
struct Counters {
    attached: AtomicU64,
    unattached: AtomicU64,
    bad: AtomicU64,
    tracker: Mutex<SequenceTracker>,
}

/// A process on the wire: its key style, its node's identity on the ROS 2 graph
/// (rmw_zenoh only) and the tokens it holds.
pub struct Graph {
    session: Session,
    style: KeyStyle,
    node: Option<NodeIdentity>,
    next_entity: AtomicU32,
    tokens: Mutex<Vec<LivelinessToken>>,
    counters: Arc<Counters>,
}

/// A sample's source time: the wall clock, ns since the Unix epoch (rmw_zenoh's
/// attachment carries it so, also under simulated time).
fn wall_ns() -> i64 {
    let d = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap_or_default();
    i64::try_from(d.as_nanos()).unwrap_or(i64::MAX)
}

impl Graph {
    /// The process's node `name` in `namespace` (`/tiago`; `/` for none). With
    /// rmw_zenoh's keys it declares the node's liveliness token.
    ///
    /// # Errors
    /// [`LiveError::Rmw`] for a name that makes no token; [`LiveError::Zenoh`].
    pub fn new(session: &Session, style: KeyStyle, namespace: &str, name: &str) -> Result<Graph, LiveError> {
        let node = match style {
            KeyStyle::Bridge => None,
            KeyStyle::RmwZenoh { domain, humble } => {
                let ns = namespace.trim_matches('/');
                Some(NodeIdentity {
                    domain,
                    zid: session.zid().to_string(),
                    node_id: 0,
                    namespace: if ns.is_empty() { "/".into() } else { format!("/{ns}") },
                    name: name.to_owned(),
                    humble,
                })
            }
        };
        let g = Graph {
            session: session.clone(),
            style,
            node,
            next_entity: AtomicU32::new(1),
            tokens: Mutex::new(Vec::new()),
            counters: Arc::default(),
        };
        if let Some(n) = &g.node {
            g.hold(rmw::node_token(n)?)?;
        }
        Ok(g)
    }

    /// The key style.
    pub fn style(&self) -> KeyStyle {
        self.style
    }

    /// The session.
    pub fn session(&self) -> &Session {
        &self.session
    }

    fn hold(&self, token: String) -> Result<(), LiveError> {
        let t = self
            .session
            .liveliness()
            .declare_token(token.clone())
            .wait()
            .map_err(|e| LiveError::zenoh(format!("liveliness {token}"), e))?;
        self.tokens.lock().unwrap_or_else(std::sync::PoisonError::into_inner).push(t);
        Ok(())
    }

    /// Declares an endpoint's token (rmw_zenoh, a ROS topic): returns it.
    fn endpoint(
        &self,
        kind: EndpointKind,
        ros: Option<(String, &'static MessageSchema)>,
        qos: Qos,
    ) -> Result<Option<String>, LiveError> {
        let (Some(node), Some((topic, schema))) = (&self.node, ros) else { return Ok(None) };
        let id = self.next_entity.fetch_add(1, Ordering::Relaxed);
        let token = rmw::endpoint_token(node, id, kind, &topic, schema, qos)?;
        self.hold(token.clone())?;
        Ok(Some(token))
    }

    /// A publisher on `key`. `ros` is its ROS topic and type (`None` for pia's own
    /// protocol keys): with rmw_zenoh's keys the publisher's token is declared and every
    /// sample it puts carries the attachment.
    ///
    /// # Errors
    /// [`LiveError::Zenoh`], [`LiveError::Rmw`].
    pub fn publisher(
        &self,
        key: &str,
        ros: Option<(String, &'static MessageSchema)>,
        qos: Qos,
        cc: CongestionControl,
    ) -> Result<Outlet, LiveError> {
        // The key declared first, so that the routing tables hold it and cache its route
        // (an undeclared key is matched against every declaration on every put).
        let key_expr = match self.session.declare_keyexpr(key.to_owned()).wait() {
            Ok(k) => k,
            Err(_) => {
                zenoh::key_expr::KeyExpr::try_from(key.to_owned()).map_err(|e| LiveError::zenoh(format!("publisher {key}"), e))?
            }
        };
        let publisher = self
            .session
            .declare_publisher(key_expr)
            .congestion_control(cc)
            .wait()
            .map_err(|e| LiveError::zenoh(format!("publisher {key}"), e))?;
        self.outlet(Sink::Plain(publisher), ros, qos)
    }

    /// A publisher's outlet: its token declared (rmw_zenoh, a ROS topic) and its GID taken from it.
    fn outlet(&self, publisher: Sink, ros: Option<(String, &'static MessageSchema)>, qos: Qos) -> Result<Outlet, LiveError> {
        let token = self.endpoint(EndpointKind::Publisher, ros, qos)?;
        Ok(Outlet { publisher, attach: token.map(|t| (rmw::gid(&t), AtomicI64::new(0))) })
    }

    /// A transient-local publisher (a map, static transforms): its last `depth` samples
    /// are kept for subscribers that come later and ask (zenoh-ext's advanced publisher,
    /// as rmw_zenoh makes transient-local publishers), otherwise as [`Graph::publisher`].
    ///
    /// # Errors
    /// As [`Graph::publisher`].
    pub fn latched_publisher(
        &self,
        key: &str,
        ros: Option<(String, &'static MessageSchema)>,
        depth: usize,
        cc: CongestionControl,
    ) -> Result<Outlet, LiveError> {
        use zenoh_ext::{AdvancedPublisherBuilderExt as _, CacheConfig};
        // The key declared first, so that the routing tables hold it and cache its route
        // (an undeclared key is matched against every declaration on every put).
        let key_expr = match self.session.declare_keyexpr(key.to_owned()).wait() {
            Ok(k) => k,
            Err(_) => {
                zenoh::key_expr::KeyExpr::try_from(key.to_owned()).map_err(|e| LiveError::zenoh(format!("publisher {key}"), e))?
            }
        };
        let publisher = self
            .session
            .declare_publisher(key_expr)
            .congestion_control(cc)
            .cache(CacheConfig::default().max_samples(depth.max(1)))
            .publisher_detection()
            .wait()
            .map_err(|e| LiveError::zenoh(format!("publisher {key}"), e))?;
        let qos = Qos { depth: u32::try_from(depth).unwrap_or(u32::MAX), ..Qos::LATCHED };
        self.outlet(Sink::Latched(publisher), ros, qos)
    }

    /// A subscription's reader of attachments; with rmw_zenoh's keys and a ROS topic
    /// (`ros`, `None` for pia's own protocol keys) its token is declared too.
    ///
    /// # Errors
    /// As [`Graph::publisher`].
    pub fn subscribed(&self, ros: Option<(String, &'static MessageSchema)>, qos: Qos) -> Result<Inlet, LiveError> {
        let counted = self.node.is_some() && ros.is_some();
        self.endpoint(EndpointKind::Subscription, ros, qos)?;
        Ok(Inlet { counters: Arc::clone(&self.counters), rmw: counted })
    }

    /// A reader of attachments for a subscription whose tokens are declared elsewhere
    /// (one key expression for many robots): it counts with rmw_zenoh's keys.
    pub fn inlet(&self) -> Inlet {
        Inlet { counters: Arc::clone(&self.counters), rmw: self.node.is_some() }
    }

    /// What the subscriptions saw.
    pub fn stats(&self) -> WireStats {
        let c = &self.counters;
        let t = c.tracker.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        WireStats {
            attached: c.attached.load(Ordering::Relaxed),
            unattached: c.unattached.load(Ordering::Relaxed),
            bad_attachments: c.bad.load(Ordering::Relaxed),
            missed: t.missed,
            repeated: t.repeated,
        }
    }
}

/// A publisher that attaches rmw_zenoh's attachment when its graph speaks rmw_zenoh.
pub struct Outlet {
    publisher: Sink,
    attach: Option<([u8; 16], AtomicI64)>,
}

enum Sink {
    Plain(Publisher<'static>),
    Latched(zenoh_ext::AdvancedPublisher<'static>),
}

impl Outlet {
    /// Puts `bytes` (CDR), with the attachment: the next sequence number, now.
    ///
    /// # Errors
    /// Zenoh's.
    pub fn put(&self, bytes: Vec<u8>) -> zenoh::Result<()> {
        let attachment = self.attach.as_ref().map(|(gid, seq)| {
            let a = Attachment { sequence: seq.fetch_add(1, Ordering::Relaxed) + 1, source_timestamp_ns: wall_ns(), gid: *gid };
            a.encode().to_vec()
        });
        match &self.publisher {
            Sink::Plain(p) => p.put(bytes).attachment(attachment).wait(),
            Sink::Latched(p) => p.put(bytes).attachment(attachment).wait(),
        }
    }

    /// Its key.
    pub fn key(&self) -> &str {
        match &self.publisher {
            Sink::Plain(p) => p.key_expr().as_str(),
            Sink::Latched(p) => p.key_expr().as_str(),
        }
    }
}

/// Reads the attachments of a process's samples (cheap to clone into callbacks).
#[derive(Debug, Clone)]
pub struct Inlet {
    counters: Arc<Counters>,
    rmw: bool,
}

impl Inlet {
    /// Records `sample`'s attachment (rmw_zenoh's keys only). The sample is read
    /// whatever it says: a missing or malformed attachment is counted, not fatal.
    pub fn check(&self, sample: &Sample) {
        if !self.rmw {
            return;
        }
        let c = &self.counters;
        match sample.attachment().map(|a| Attachment::decode(&a.to_bytes())) {
            None => {
                c.unattached.fetch_add(1, Ordering::Relaxed);
            }
            Some(Err(_)) => {
                c.bad.fetch_add(1, Ordering::Relaxed);
            }
            Some(Ok(a)) => {
                c.attached.fetch_add(1, Ordering::Relaxed);
                c.tracker.lock().unwrap_or_else(std::sync::PoisonError::into_inner).observe(&a);
            }
        }
    }
}
