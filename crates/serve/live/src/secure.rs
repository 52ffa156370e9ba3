//! A secure wire: a local certificate authority, a certificate per role and one
//! Zenoh configuration per role, with mutual TLS on every link and access control
//! on key expressions (`pia secure init`).
//!
//! The robot's role (the simulated lab, or a robot's bridge) is a Zenoh **router**
//! listening on one TLS endpoint; every other role is a **client** that only
//! connects, so every message passes the router, and the router's access rules say
//! who may put what. Zenoh does not hand an application the sender's certificate:
//! the rules *are* the mechanism. The lab obeys `cmd_vel` because only a client
//! holding the `control` certificate may put it.
//!
//! | role | may put (per robot `R`) |
//! |---|---|
//! | `robot` | sensors (`R/scan`, `R/wrist_right_ft`, odometry, tf), poses, run info, `R/clock`, the lab's hello |
//! | `control` | `R/cmd_vel`, the environment force, the goal, diagnostics, intention requests, hello answers; the controller token `pia/controller/R/*` |
//! | `serve` | predictions, tick answers, hello answers, its farewell `pia/farewell/*`; the token `pia/predictor/*`; answers `pia/predict` |
//! | `handle` | `R/pia/buttons` |
//! | `operator` | goals and maps from ROS (`R/goal_pose`, `R/map`) |
//! | `observer` | nothing: it only subscribes and queries |
//!
//! Everything not allowed is denied (`default_permission: "deny"`). Any holder of
//! a certificate of this folder's authority may subscribe to and query every key;
//! a process without one cannot join (mutual TLS). The router's own local session
//! is not filtered by Zenoh (its rules act on links): the robot is trusted, and
//! the simulated lab publishes the presses of the handle it simulates itself.
//!
//! The files are plain Zenoh 1.x configurations with absolute paths (JSON, which is
//! JSON5), usable by any Zenoh client, Python's included.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

use pia_msgs::{KeyError, Topics, topic_to_key};
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};

use crate::keys::{
    CONTROLLER_TOKEN_PREFIX, FAREWELL_PREFIX, PREDICT_QUERY_KEY, PREDICTOR_TOKEN_PREFIX, SYNC_ACK_SUFFIX, SYNC_SUFFIX,
};

/// The default endpoint the robot's role listens on.
pub const DEFAULT_SECURE_ENDPOINT: &str = "tls/127.0.0.1:7447";
/// The folder's description, beside the certificates.
pub const MANIFEST_FILE: &str = "secure.json";
const MANIFEST_VERSION: u32 = 1;

/// An identity on the wire (the part a process plays): one certificate (its common name
/// is the identity's name) and one configuration file each.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Identity {
    /// The simulated lab or the robot's bridge: the router, publishes sensors and the clock.
    Robot,
    /// The predictor service.
    Serve,
    /// The controller process: the only one that drives the base.
    Control,
    /// The handle's buttons (explicit intention).
    Handle,
    /// Goals and maps from ROS (an operator's tools).
    Operator,
    /// Read-only: recorders and dashboards.
    Observer,
}

impl Identity {
    /// Every role.
    pub const ALL: [Identity; 6] =
        [Identity::Robot, Identity::Serve, Identity::Control, Identity::Handle, Identity::Operator, Identity::Observer];

    /// Its name: the certificate's common name and the file stem.
    pub fn name(self) -> &'static str {
        match self {
            Identity::Robot => "robot",
            Identity::Serve => "serve",
            Identity::Control => "control",
            Identity::Handle => "handle",
            Identity::Operator => "operator",
            Identity::Observer => "observer",
        }
    }

    /// The role of a name.
    pub fn from_name(name: &str) -> Option<Identity> {
        Identity::ALL.into_iter().find(|r| r.name() == name)
    }

    /// Its Zenoh configuration file in `dir`.
    pub fn config_path(self, dir: &Path) -> PathBuf {
        dir.join(format!("{}.json5", self.name()))
    }
}

/// Why a secure folder could not be made or used.
#[derive(Debug, thiserror::Error)]
pub enum SecureError {
    /// A file could not be written or a folder made.
    #[error("{}", path.display())]
    Io {
        /// The path.
        path: PathBuf,
        /// What the OS said.
        #[source]
        source: std::io::Error,
    },
    /// A file of the folder could not be read.
    #[error(transparent)]
    File(#[from] pia_files::FileError),
    /// A certificate or key could not be made, or one in the folder could not be read.
    #[error("certificate {what}")]
    Cert {
        /// Which.
        what: String,
        /// rcgen's reason.
        #[source]
        source: rcgen::Error,
    },
    /// The folder's `secure.json` is not one pia wrote, or disagrees with the request.
    #[error("{}: {reason}", path.display())]
    Manifest {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A process of a robot the folder's access rules do not cover: every key it
    /// (or its controller) puts would be denied, and the run would go nowhere.
    #[error(
        "the secure folder {} covers the robots {covered:?}, not {robot:?}: the router would deny {robot:?}'s keys. Add it (every certificate is kept): pia secure init {} --robot {robot}",
        dir.display(), dir.display()
    )]
    RobotNotCovered {
        /// The folder.
        dir: PathBuf,
        /// The robot asked for.
        robot: String,
        /// The robots its rules cover.
        covered: Vec<String>,
    },
    /// A robot name that makes no Zenoh key.
    #[error("robot name")]
    Key(#[from] KeyError),
    /// The endpoint to listen on is not `tls/HOST:PORT`.
    #[error("listen endpoint {0:?}: expected tls/HOST:PORT")]
    Endpoint(String),
}

/// What `secure.json` records: the robots the rules cover and the router's endpoint.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SecureManifest {
    /// Format version.
    pub version: u32,
    /// The robots (key namespaces) the access rules cover.
    pub robots: Vec<String>,
    /// The endpoint the robot's role listens on and every other role connects to.
    pub listen: String,
    /// Days each certificate is valid from when it was made.
    pub validity_days: u32,
}

/// The folder's `secure.json`, if it has one.
///
/// # Errors
/// [`SecureError::File`] for an unreadable one, [`SecureError::Manifest`] for one pia
/// did not write (or of another version).
pub fn read_manifest(dir: &Path) -> Result<Option<SecureManifest>, SecureError> {
    let path = dir.join(MANIFEST_FILE);
    let Some(text) = pia_files::read_text_if_exists(&path, pia_files::Kind::Config)? else {
        return Ok(None);
    };
    let m: SecureManifest =
        serde_json::from_str(&text).map_err(|e| SecureError::Manifest { path: path.clone(), reason: e.to_string() })?;
    if m.version != MANIFEST_VERSION {
        return Err(SecureError::Manifest {
            path,
            reason: format!("version {} (this build writes {MANIFEST_VERSION})", m.version),
        });
    }
    Ok(Some(m))
}

/// Checks that a role file of a `pia secure init` folder covers `robot`: its
/// `secure.json` lists the robots the router's rules let publish. A configuration
/// outside such a folder (written by hand) is not judged.
///
/// # Errors
/// [`SecureError::RobotNotCovered`]; as [`read_manifest`].
pub fn check_robot(config_file: &Path, robot: &str) -> Result<(), SecureError> {
    let dir = match config_file.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    match read_manifest(dir)? {
        Some(m) if !m.robots.iter().any(|r| r == robot) => {
            Err(SecureError::RobotNotCovered { dir: dir.to_owned(), robot: robot.to_owned(), covered: m.robots })
        }
        _ => Ok(()),
    }
}

/// What to make.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct InitOptions {
    /// Robots to add (namespaces); none adds `tiago` to a new folder.
    pub robots: Vec<String>,
    /// The robot's TLS endpoint; `None` keeps the folder's (or [`DEFAULT_SECURE_ENDPOINT`]).
    pub listen: Option<String>,
    /// Validity of new certificates, days.
    pub validity_days: u32,
}

impl Default for InitOptions {
    fn default() -> Self {
        InitOptions { robots: Vec::new(), listen: None, validity_days: 365 }
    }
}

/// What `init` did.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct InitReport {
    /// The folder.
    pub dir: PathBuf,
    /// Certificates made now (`ca`, role names).
    pub created: Vec<String>,
    /// Certificates kept as they were.
    pub kept: Vec<String>,
    /// The robots the rules now cover.
    pub robots: Vec<String>,
    /// The router's endpoint.
    pub listen: String,
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> SecureError + '_ {
    move |source| SecureError::Io { path: path.to_owned(), source }
}

fn cert(what: &str) -> impl FnOnce(rcgen::Error) -> SecureError + '_ {
    move |source| SecureError::Cert { what: what.to_owned(), source }
}

/// Writes `text` to `path`, readable by its owner only when `secret`.
fn write(path: &Path, text: &str, secret: bool) -> Result<(), SecureError> {
    use std::io::Write as _;
    let mut o = std::fs::OpenOptions::new();
    o.write(true).create(true).truncate(true);
    #[cfg(unix)]
    if secret {
        use std::os::unix::fs::OpenOptionsExt as _;
        o.mode(0o600);
    }
    let _ = secret;
    o.open(path).and_then(|mut f| f.write_all(text.as_bytes())).map_err(io(path))
}

/// The host of a `tls/HOST:PORT` endpoint (brackets of an IPv6 address removed).
fn endpoint_host(endpoint: &str) -> Result<String, SecureError> {
    match crate::net::endpoint_parts(endpoint) {
        Some(("tls", host, Some(port))) if !host.is_empty() && port.parse::<u16>().is_ok() => Ok(host.to_owned()),
        _ => Err(SecureError::Endpoint(endpoint.to_owned())),
    }
}

fn validity(params: &mut rcgen::CertificateParams, days: u32) {
    let now = time::OffsetDateTime::now_utc();
    // A day of slack for clocks that differ between machines.
    params.not_before = now - time::Duration::days(1);
    params.not_after = now + time::Duration::days(i64::from(days.max(1)));
}

/// Makes (or extends) the secure folder `dir`: the authority (`ca.pem`, `ca.key`)
/// if it has none, a certificate and key per role it lacks, and every role's
/// configuration for the union of its robots and `opts.robots`. Certificates that
/// exist are kept, so processes holding them are not invalidated.
///
/// # Errors
/// [`SecureError`] naming the file or value at fault.
pub fn init(dir: &Path, opts: &InitOptions) -> Result<InitReport, SecureError> {
    std::fs::create_dir_all(dir).map_err(io(dir))?;
    let dir = std::fs::canonicalize(dir).map_err(io(dir))?;
    let manifest_path = dir.join(MANIFEST_FILE);
    let old = read_manifest(&dir)?;
    let listen = match (&opts.listen, &old) {
        (Some(l), Some(m)) if *l != m.listen => {
            return Err(SecureError::Manifest {
                path: manifest_path,
                reason: format!(
                    "the folder's router listens on {}; a new endpoint ({l}) would need a new robot certificate (use a new folder)",
                    m.listen
                ),
            });
        }
        (Some(l), _) => l.clone(),
        (None, Some(m)) => m.listen.clone(),
        (None, None) => DEFAULT_SECURE_ENDPOINT.to_owned(),
    };
    let host = endpoint_host(&listen)?;
    let mut robots: BTreeSet<String> = old.as_ref().map(|m| m.robots.iter().cloned().collect()).unwrap_or_default();
    robots.extend(opts.robots.iter().cloned());
    if robots.is_empty() {
        robots.insert("tiago".to_owned());
    }
    let robots: Vec<String> = robots.into_iter().collect();
    // Every robot name must make keys before anything is written.
    for r in &robots {
        topic_to_key(Some(r), "scan")?;
    }

    let mut created = Vec::new();
    let mut kept = Vec::new();
    let (ca_pem, ca_key) = (dir.join("ca.pem"), dir.join("ca.key"));
    let issuer = if ca_pem.exists() && ca_key.exists() {
        kept.push("ca".to_owned());
        let key = rcgen::KeyPair::from_pem(&pia_files::read_text(&ca_key, pia_files::Kind::Config)?).map_err(cert("ca.key"))?;
        rcgen::Issuer::from_ca_cert_pem(&pia_files::read_text(&ca_pem, pia_files::Kind::Config)?, key).map_err(cert("ca.pem"))?
    } else {
        let mut p = rcgen::CertificateParams::new(Vec::<String>::new()).map_err(cert("ca"))?;
        p.is_ca = rcgen::IsCa::Ca(rcgen::BasicConstraints::Unconstrained);
        p.key_usages = vec![rcgen::KeyUsagePurpose::KeyCertSign, rcgen::KeyUsagePurpose::CrlSign];
        p.distinguished_name.push(rcgen::DnType::CommonName, "pia local authority");
        validity(&mut p, opts.validity_days.max(3650));
        let key = rcgen::KeyPair::generate().map_err(cert("ca"))?;
        let c = p.self_signed(&key).map_err(cert("ca"))?;
        write(&ca_pem, &c.pem(), false)?;
        write(&ca_key, &key.serialize_pem(), true)?;
        created.push("ca".to_owned());
        rcgen::Issuer::new(p, key)
    };
    for role in Identity::ALL {
        let (pem, key_path) = (dir.join(format!("{}.pem", role.name())), dir.join(format!("{}.key", role.name())));
        if pem.exists() && key_path.exists() {
            kept.push(role.name().to_owned());
            continue;
        }
        // The router's certificate names the host it is reached at (clients verify it);
        // the others name loopback too, so a role's file also serves a local listener.
        let mut sans: Vec<String> = vec![host.clone(), "127.0.0.1".into(), "localhost".into()];
        sans.dedup();
        let mut p = rcgen::CertificateParams::new(sans).map_err(cert(role.name()))?;
        p.distinguished_name.push(rcgen::DnType::CommonName, role.name());
        p.extended_key_usages = vec![rcgen::ExtendedKeyUsagePurpose::ServerAuth, rcgen::ExtendedKeyUsagePurpose::ClientAuth];
        validity(&mut p, opts.validity_days);
        let key = rcgen::KeyPair::generate().map_err(cert(role.name()))?;
        let c = p.signed_by(&key, &issuer).map_err(cert(role.name()))?;
        write(&pem, &c.pem(), false)?;
        write(&key_path, &key.serialize_pem(), true)?;
        created.push(role.name().to_owned());
    }
    for role in Identity::ALL {
        let cfg = role_config(role, &dir, &listen, &robots)?;
        let text = serde_json::to_string_pretty(&cfg)
            .map_err(|e| SecureError::Manifest { path: role.config_path(&dir), reason: e.to_string() })?;
        write(&role.config_path(&dir), &(text + "\n"), false)?;
    }
    let validity_days = old.as_ref().map_or(opts.validity_days, |m| m.validity_days);
    let m = SecureManifest { version: MANIFEST_VERSION, robots: robots.clone(), listen: listen.clone(), validity_days };
    let text = serde_json::to_string_pretty(&m)
        .map_err(|e| SecureError::Manifest { path: manifest_path.clone(), reason: e.to_string() })?;
    write(&manifest_path, &(text + "\n"), false)?;
    Ok(InitReport { dir, created, kept, robots, listen })
}

/// The keys `role` may put for `robot` (ingress at the router): each ROS topic in both
/// key styles (zenoh-bridge-ros2dds's `R/cmd_vel`, and rmw_zenoh's `*/R/cmd_vel/*/*`: any
/// domain, the topic's type and hash), pia's protocol keys as they are.
///
/// # Errors
/// [`SecureError::Key`] for a robot name that makes no key.
pub fn role_puts(role: Identity, robot: &str) -> Result<Vec<String>, SecureError> {
    let mut keys = Vec::new();
    for (key, ros) in role_puts_bridge(role, robot)? {
        if ros {
            keys.push(format!("*/{key}/*/*"));
        }
        keys.push(key);
    }
    Ok(keys)
}

/// `role_puts` in the bridge's style, each key with whether it is a ROS topic.
fn role_puts_bridge(role: Identity, robot: &str) -> Result<Vec<(String, bool)>, SecureError> {
    let k = Topics::default().keys(Some(robot))?;
    let key = |suffix: &str| topic_to_key(Some(robot), suffix);
    let own = |suffix: &str| key(suffix).map(|k| (k, false));
    let ros = |keys: Vec<String>| keys.into_iter().map(|k| (k, true));
    Ok(match role {
        Identity::Robot => ros(vec![
            k.scan,
            k.wrist_ft,
            k.odom,
            k.tf,
            k.tf_static,
            k.human_pose,
            k.robot_pose,
            k.run_info,
            key(crate::keys::CLOCK_SUFFIX)?,
        ])
        .chain([own(SYNC_SUFFIX)?])
        .collect(),
        Identity::Control => {
            ros(vec![k.cmd_vel, k.env_force, k.goal, k.diagnostics, k.request]).chain([own(SYNC_ACK_SUFFIX)?]).collect()
        }
        Identity::Serve => {
            ros(vec![k.prediction]).chain([own(crate::keys::PREDICTION_STATUS_SUFFIX)?, own(SYNC_ACK_SUFFIX)?]).collect()
        }
        Identity::Handle => ros(vec![k.buttons]).collect(),
        // The robot's goal and map, and the root ones (`--global-map-goal`).
        Identity::Operator => ros(vec![key("goal_pose")?, key("map")?, "goal_pose".into(), "map".into()]).collect(),
        Identity::Observer => Vec::new(),
    })
}

/// The liveliness tokens of the ROS 2 graph (rmw_zenoh: nodes, publishers,
/// subscriptions). Every role but the observer may declare them: a token shows a
/// node in `ros2 node list`; it commands nothing.
const ROS_GRAPH_TOKENS: &str = "@ros2_lv/**";

fn rule(id: &str, messages: &[&str], flow: &str, keys: &[String]) -> Value {
    json!({ "id": id, "messages": messages, "flows": [flow], "permission": "allow", "key_exprs": keys })
}

/// The router's access control for `robots`: deny by default; every member reads;
/// each role puts only its keys.
///
/// # Errors
/// [`SecureError::Key`] for a robot name that makes no key.
pub fn access_control(robots: &[String]) -> Result<Value, SecureError> {
    let all = vec!["**".to_owned()];
    let mut rules = vec![
        // Any member may subscribe and query (liveliness included) …
        rule(
            "member-reads",
            &["declare_subscriber", "declare_liveliness_subscriber", "liveliness_query", "query"],
            "ingress",
            &all,
        ),
        // … and the router delivers data, answers and declarations to every member.
        rule(
            "deliver",
            &[
                "put",
                "delete",
                "reply",
                "query",
                "liveliness_token",
                "declare_subscriber",
                "declare_queryable",
                "declare_liveliness_subscriber",
                "liveliness_query",
            ],
            "egress",
            &all,
        ),
    ];
    let mut policies = vec![json!({ "rules": ["member-reads", "deliver"], "subjects": ["member"] })];
    for role in Identity::ALL {
        let mut keys = Vec::new();
        for r in robots {
            keys.extend(role_puts(role, r)?);
        }
        if role == Identity::Serve {
            // A stopping service's farewell (what it answered last), for the fleet's hand-over.
            keys.push(format!("{FAREWELL_PREFIX}/**"));
        }
        let mut ids = Vec::new();
        if !keys.is_empty() {
            let id = format!("{}-puts", role.name());
            rules.push(rule(&id, &["put", "delete"], "ingress", &keys));
            ids.push(id);
        }
        let mut tokens: Vec<String> = match role {
            Identity::Control => robots
                .iter()
                .flat_map(|r| [format!("{CONTROLLER_TOKEN_PREFIX}/{r}"), format!("{CONTROLLER_TOKEN_PREFIX}/{r}/**")])
                .collect(),
            Identity::Serve => vec![format!("{PREDICTOR_TOKEN_PREFIX}/**")],
            _ => Vec::new(),
        };
        if role != Identity::Observer {
            tokens.push(ROS_GRAPH_TOKENS.to_owned());
        }
        if !tokens.is_empty() {
            let id = format!("{}-tokens", role.name());
            rules.push(rule(&id, &["liveliness_token"], "ingress", &tokens));
            ids.push(id);
        }
        if role == Identity::Serve {
            rules.push(rule("serve-answers", &["declare_queryable", "reply"], "ingress", &[PREDICT_QUERY_KEY.to_owned()]));
            ids.push("serve-answers".into());
        }
        if !ids.is_empty() {
            policies.push(json!({ "rules": ids, "subjects": [role.name()] }));
        }
    }
    let mut subjects = vec![json!({ "id": "member", "cert_common_names": Identity::ALL.map(Identity::name) })];
    subjects.extend(Identity::ALL.map(|r| json!({ "id": r.name(), "cert_common_names": [r.name()] })));
    Ok(json!({
        "enabled": true,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    }))
}

/// The Zenoh configuration of `role` in the secure folder `dir` (absolute paths):
/// the robot's role a router listening on `listen` with the access rules, every
/// other role a client connecting to it; mutual TLS on every link, multicast
/// scouting off.
///
/// # Errors
/// [`SecureError::Key`] for a robot name that makes no key.
pub fn role_config(role: Identity, dir: &Path, listen: &str, robots: &[String]) -> Result<Value, SecureError> {
    let path = |f: String| dir.join(f).display().to_string();
    let (cert, key) = (path(format!("{}.pem", role.name())), path(format!("{}.key", role.name())));
    let ca = path("ca.pem".into());
    let mut c = json!({
        "scouting": { "multicast": { "enabled": false }, "gossip": { "enabled": false } },
        "timestamping": { "enabled": { "router": true, "peer": true, "client": true } },
    });
    if role == Identity::Robot {
        c["mode"] = json!("router");
        c["listen"] = json!({ "endpoints": [listen] });
        c["transport"] = json!({ "link": { "tls": {
            "root_ca_certificate": ca,
            "listen_certificate": cert,
            "listen_private_key": key,
            "connect_certificate": cert,
            "connect_private_key": key,
            "enable_mtls": true,
        } } });
        c["access_control"] = access_control(robots)?;
    } else {
        c["mode"] = json!("client");
        c["connect"] = json!({ "endpoints": [listen], "timeout_ms": -1, "exit_on_failure": false });
        c["listen"] = json!({ "endpoints": [] });
        c["transport"] = json!({ "link": { "tls": {
            "root_ca_certificate": ca,
            "connect_certificate": cert,
            "connect_private_key": key,
            "enable_mtls": true,
            "verify_name_on_connect": true,
        } } });
    }
    Ok(c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn endpoints_must_be_tls_with_a_port() {
        assert_eq!(endpoint_host("tls/127.0.0.1:7447").unwrap(), "127.0.0.1");
        assert_eq!(endpoint_host("tls/[::1]:7447").unwrap(), "::1");
        assert_eq!(endpoint_host("tls/robot.local:7447").unwrap(), "robot.local");
        for bad in ["tcp/127.0.0.1:7447", "tls/127.0.0.1", "tls/:7447", "tls/h:99999"] {
            assert!(matches!(endpoint_host(bad), Err(SecureError::Endpoint(_))), "{bad}");
        }
    }

    #[test]
    fn only_control_puts_cmd_vel_and_only_handle_puts_buttons() {
        let acl = access_control(&["tiago".into()]).unwrap();
        assert_eq!(acl["default_permission"], "deny");
        let rules = acl["rules"].as_array().unwrap();
        let putters = |key: &str| -> Vec<String> {
            rules
                .iter()
                .filter(|r| r["flows"][0] == "ingress" && r["messages"].as_array().unwrap().iter().any(|m| m == "put"))
                .filter(|r| r["key_exprs"].as_array().unwrap().iter().any(|k| k == key))
                .map(|r| r["id"].as_str().unwrap().to_owned())
                .collect()
        };
        assert_eq!(putters("tiago/cmd_vel"), ["control-puts"]);
        assert_eq!(putters("tiago/pia/buttons"), ["handle-puts"]);
        assert_eq!(putters("tiago/pia/diagnostics"), ["control-puts"]);
        assert_eq!(putters("tiago/pia/prediction"), ["serve-puts"]);
        assert_eq!(putters("tiago/clock"), ["robot-puts"]);
        // rmw_zenoh's keys of the same topics (any domain, the topic's type and hash).
        assert_eq!(putters("*/tiago/cmd_vel/*/*"), ["control-puts"]);
        assert_eq!(putters("*/tiago/pia/buttons/*/*"), ["handle-puts"]);
        assert_eq!(putters("*/tiago/scan/*/*"), ["robot-puts"]);
        // pia's protocol keys have no ROS type: one form only.
        assert!(putters("*/tiago/pia/sync_ack/*/*").is_empty());
        // No ingress put on everything, for anyone.
        assert!(putters("**").is_empty());
        // The observer is in no policy of its own.
        let policies = acl["policies"].as_array().unwrap();
        assert!(!policies.iter().any(|p| p["subjects"].as_array().unwrap().iter().any(|s| s == "observer")));
    }

    #[test]
    fn a_robot_the_folder_does_not_cover_is_refused_before_it_joins() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("secure");
        init(&dir, &InitOptions::default()).unwrap();
        for role in [Identity::Robot, Identity::Control] {
            check_robot(&role.config_path(&dir), "tiago").unwrap();
            match check_robot(&role.config_path(&dir), "late") {
                Err(e @ SecureError::RobotNotCovered { .. }) => {
                    let text = e.to_string();
                    assert!(text.contains("[\"tiago\"]") && text.contains("--robot late"), "{text}");
                }
                other => panic!("{other:?}"),
            }
        }
        init(&dir, &InitOptions { robots: vec!["late".into()], ..Default::default() }).unwrap();
        check_robot(&Identity::Control.config_path(&dir), "late").unwrap();
        // A hand-written configuration (no secure.json beside it) is not judged …
        let own = tmp.path().join("own.json5");
        std::fs::write(&own, "{}").unwrap();
        check_robot(&own, "anyone").unwrap();
        // … and a secure.json pia did not write is an error, not a pass.
        std::fs::write(dir.join(MANIFEST_FILE), "{\"robots\": 3}").unwrap();
        assert!(matches!(check_robot(&Identity::Control.config_path(&dir), "tiago"), Err(SecureError::Manifest { .. })));
    }

    #[test]
    fn init_makes_every_role_and_a_rerun_keeps_them() {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("secure");
        let r = init(&dir, &InitOptions::default()).unwrap();
        assert_eq!(r.created.len(), 1 + Identity::ALL.len());
        assert_eq!(r.robots, ["tiago"]);
        for role in Identity::ALL {
            let v: Value = serde_json::from_str(&std::fs::read_to_string(role.config_path(&dir)).unwrap()).unwrap();
            let tls = &v["transport"]["link"]["tls"];
            assert_eq!(tls["enable_mtls"], true, "{}", role.name());
            assert!(Path::new(tls["root_ca_certificate"].as_str().unwrap()).is_absolute());
            assert_eq!(v["mode"], if role == Identity::Robot { "router" } else { "client" });
        }
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt as _;
            let mode = std::fs::metadata(dir.join("control.key")).unwrap().permissions().mode();
            assert_eq!(mode & 0o077, 0, "a key is readable by its owner only: {mode:o}");
        }
        let before = std::fs::read_to_string(dir.join("control.pem")).unwrap();
        let r2 = init(&dir, &InitOptions { robots: vec!["r2".into()], ..Default::default() }).unwrap();
        assert!(r2.created.is_empty(), "{r2:?}");
        assert_eq!(r2.robots, ["r2", "tiago"]);
        assert_eq!(std::fs::read_to_string(dir.join("control.pem")).unwrap(), before);
        let robot: Value = serde_json::from_str(&std::fs::read_to_string(Identity::Robot.config_path(&dir)).unwrap()).unwrap();
        assert!(robot["access_control"].to_string().contains("r2/cmd_vel"));
        // A removed role's certificate is made again, the others kept.
        std::fs::remove_file(dir.join("handle.pem")).unwrap();
        let r3 = init(&dir, &InitOptions::default()).unwrap();
        assert_eq!(r3.created, ["handle"]);
        // Another endpoint for the same folder is refused, not silently applied.
        let e = init(&dir, &InitOptions { listen: Some("tls/10.0.0.2:7447".into()), ..Default::default() }).unwrap_err();
        assert!(matches!(e, SecureError::Manifest { .. }), "{e}");
        // A robot name that makes no key writes nothing.
        assert!(matches!(
            init(&tmp.path().join("other"), &InitOptions { robots: vec!["a//b".into()], ..Default::default() }),
            Err(SecureError::Key(_))
        ));
    }
}
