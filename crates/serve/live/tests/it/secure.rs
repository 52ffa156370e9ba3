//! The secure wire, on real Zenoh sessions over mutual TLS on loopback: the files
//! `pia secure init` writes are the only configuration. A process without a
//! certificate of the folder's authority cannot join; one holding the predictor's
//! identity is connected (its predictions arrive) yet cannot drive the base, press
//! the buttons or pose as the controller.

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use std::path::Path;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use pia_live::secure::{Identity, InitOptions, init};
use zenoh::Wait;

fn free_tls_endpoint() -> String {
    format!("tls/127.0.0.1:{}", pia_live::free_loopback_port().unwrap())
}

fn open(dir: &Path, role: Identity) -> zenoh::Session {
    let c = zenoh::Config::from_file(role.config_path(dir)).unwrap();
    zenoh::open(c).wait().unwrap_or_else(|e| panic!("{}: {e}", role.name()))
}

type Seen = Arc<Mutex<Vec<String>>>;

fn collect(session: &zenoh::Session, key: &str) -> (zenoh::pubsub::Subscriber<()>, Seen) {
    let seen: Seen = Arc::default();
    let s = seen.clone();
    let sub = session
        .declare_subscriber(key)
        .callback(move |sample| s.lock().unwrap().push(String::from_utf8_lossy(&sample.payload().to_bytes()).into_owned()))
        .wait()
        .unwrap();
    (sub, seen)
}

/// Puts `text` on `key` every 20 ms until `done` or 20 s.
fn put_until(session: &zenoh::Session, key: &str, text: &str, done: impl Fn() -> bool) -> bool {
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs(20) {
        session.put(key, text).wait().unwrap();
        std::thread::sleep(Duration::from_millis(20));
        if done() {
            return true;
        }
    }
    false
}

/// A secure folder on a free port (kept while the guard lives) and its robot: the router.
fn secure_robot() -> (tempfile::TempDir, std::path::PathBuf, zenoh::Session) {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("secure");
    init(&dir, &InitOptions { listen: Some(free_tls_endpoint()), ..Default::default() }).unwrap();
    let robot = open(&dir, Identity::Robot);
    (tmp, dir, robot)
}

fn has(seen: &Seen, text: &str) -> bool {
    seen.lock().unwrap().iter().any(|s| s == text)
}

#[test]
fn only_the_right_roles_put_their_keys_and_strangers_cannot_join() {
    let (tmp, dir, robot) = secure_robot();
    let (_c, cmd) = collect(&robot, "tiago/cmd_vel");
    let (_b, buttons) = collect(&robot, "tiago/pia/buttons");
    let (_p, predictions) = collect(&robot, "tiago/pia/prediction");
    let tokens: Seen = Arc::default();
    let t = tokens.clone();
    let _l = robot
        .liveliness()
        .declare_subscriber("pia/controller/tiago/**")
        .callback(move |s| t.lock().unwrap().push(s.key_expr().as_str().to_owned()))
        .wait()
        .unwrap();

    let serve = open(&dir, Identity::Serve);
    let control = open(&dir, Identity::Control);
    let handle = open(&dir, Identity::Handle);

    // The predictor's identity is connected: its own key arrives …
    assert!(put_until(&serve, "tiago/pia/prediction", "serve", || has(&predictions, "serve")), "serve never connected");
    // … and for as long as it takes the controller to get through, it also tries the
    // base, the buttons and the controller's token.
    let _forged = serve.liveliness().declare_token("pia/controller/tiago/forged").wait().unwrap();
    assert!(put_until(&control, "tiago/cmd_vel", "control", || {
        serve.put("tiago/cmd_vel", "serve").wait().unwrap();
        serve.put("tiago/pia/buttons", "serve").wait().unwrap();
        has(&cmd, "control")
    }));
    assert!(put_until(&handle, "tiago/pia/buttons", "handle", || has(&buttons, "handle")));
    // The controller's own token is seen, the forged one never.
    let _token = control.liveliness().declare_token("pia/controller/tiago/ctl").wait().unwrap();
    let start = Instant::now();
    while !tokens.lock().unwrap().iter().any(|k| k.ends_with("/ctl")) && start.elapsed() < Duration::from_secs(20) {
        std::thread::sleep(Duration::from_millis(20));
    }
    // The denied puts had every chance to arrive: the allowed ones after them did.
    for _ in 0..20 {
        serve.put("tiago/cmd_vel", "serve").wait().unwrap();
        control.put("tiago/pia/buttons", "control").wait().unwrap();
    }
    assert!(put_until(&control, "tiago/cmd_vel", "control-last", || has(&cmd, "control-last")));
    std::thread::sleep(Duration::from_millis(200));
    assert!(!has(&cmd, "serve"), "the predictor's identity drove the base: {:?}", cmd.lock().unwrap());
    assert!(
        !has(&buttons, "serve") && !has(&buttons, "control"),
        "buttons from a role not the handle: {:?}",
        buttons.lock().unwrap()
    );
    let seen_tokens = tokens.lock().unwrap().clone();
    assert!(seen_tokens.iter().any(|k| k.ends_with("/ctl")), "{seen_tokens:?}");
    assert!(!seen_tokens.iter().any(|k| k.ends_with("/forged")), "a forged controller token: {seen_tokens:?}");

    // A stranger: TLS to the same endpoint, trusting the authority, but no certificate.
    let endpoint: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(Identity::Control.config_path(&dir)).unwrap()).unwrap();
    let endpoint = endpoint["connect"]["endpoints"][0].as_str().unwrap().to_owned();
    let mut c = zenoh::Config::default();
    c.insert_json5("mode", "\"client\"").unwrap();
    c.insert_json5("connect/endpoints", &format!("[\"{endpoint}\"]")).unwrap();
    c.insert_json5("connect/timeout_ms", "2000").unwrap();
    c.insert_json5("connect/exit_on_failure", "true").unwrap();
    c.insert_json5("scouting/multicast/enabled", "false").unwrap();
    c.insert_json5("transport/link/tls/root_ca_certificate", &format!("\"{}\"", dir.join("ca.pem").display())).unwrap();
    assert!(zenoh::open(c.clone()).wait().is_err(), "a client without a certificate joined");
    // Another authority's certificate is refused too.
    let other = tmp.path().join("other");
    init(&other, &InitOptions::default()).unwrap();
    c.insert_json5("transport/link/tls/enable_mtls", "true").unwrap();
    c.insert_json5("transport/link/tls/connect_certificate", &format!("\"{}\"", other.join("control.pem").display())).unwrap();
    c.insert_json5("transport/link/tls/connect_private_key", &format!("\"{}\"", other.join("control.key").display())).unwrap();
    assert!(zenoh::open(c).wait().is_err(), "a certificate of another authority joined");
}

#[test]
fn insecure_endpoints_beyond_loopback_are_refused_unless_asked_for() {
    let o = pia_live::ZenohOptions { connect: vec!["tcp/192.0.2.7:7447".into()], ..Default::default() };
    let e = o.checked_config().unwrap_err();
    assert!(matches!(&e, pia_live::LiveError::Insecure { endpoint } if endpoint == "tcp/192.0.2.7:7447"), "{e}");
    assert!(e.to_string().contains("--insecure"), "{e}");
    let o = pia_live::ZenohOptions { insecure: true, ..o };
    assert!(o.checked_config().is_ok());
    // Loopback needs no flag; listening on every interface does.
    let o = pia_live::ZenohOptions {
        listen: vec!["tcp/[::1]:0".into()],
        connect: vec!["tcp/localhost:7447".into()],
        ..Default::default()
    };
    assert!(o.checked_config().is_ok());
    let o = pia_live::ZenohOptions { listen: vec!["tcp/0.0.0.0:7447".into()], ..Default::default() };
    assert!(matches!(o.checked_config(), Err(pia_live::LiveError::Insecure { .. })));
    // A role file of a secure folder is secure wherever it points.
    let tmp = tempfile::tempdir().unwrap();
    init(tmp.path(), &InitOptions { listen: Some("tls/192.0.2.7:7447".into()), ..Default::default() }).unwrap();
    let o = pia_live::ZenohOptions { config_file: Some(Identity::Control.config_path(tmp.path())), ..Default::default() };
    let c = o.checked_config().unwrap();
    assert!(pia_live::net::WireSecurity::of(&c).secure);
}

/// The files are plain Zenoh configurations: Python's eclipse-zenoh (an independent
/// implementation of the client, with its own TLS stack build) joins with them as
/// they are. Its control identity drives; its observer identity cannot.
#[test]
fn an_independent_python_zenoh_client_joins_with_the_files_as_they_are() {
    let have = std::process::Command::new("python3").args(["-c", "import zenoh"]).status().is_ok_and(|s| s.success());
    if !have {
        assert!(
            std::env::var_os("PIA_REQUIRE_PYTHON_ZENOH").is_none(),
            "PIA_REQUIRE_PYTHON_ZENOH is set and Python's zenoh is missing (pip install eclipse-zenoh)"
        );
        eprintln!("skipped: Python's zenoh is not installed (pip install eclipse-zenoh; .ci/run does)");
        return;
    }
    let (_tmp, dir, robot) = secure_robot();
    let (_c, cmd) = collect(&robot, "tiago/cmd_vel");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/secure_peer.py");
    let mut child = std::process::Command::new("python3")
        .arg(&script)
        .arg(&dir)
        .arg("tiago")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    let status = loop {
        robot.put("tiago/scan", "scan-from-rust").wait().unwrap();
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(start.elapsed() < Duration::from_secs(120), "the Python client did not finish");
        std::thread::sleep(Duration::from_millis(20));
    };
    let out = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(status.success(), "python: {stdout} {}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap();
    assert!(v["scan"].as_u64().unwrap() >= 1, "{v}");
    assert!(has(&cmd, "python-control-last"), "Python's control identity never drove: {:?}", cmd.lock().unwrap());
    assert!(!has(&cmd, "python-observer"), "Python's observer identity drove the base");
}

/// A link's first messages are judged like the rest: a peer that puts the moment its
/// session opens (before anything else) gets nothing through either.
#[test]
fn the_first_messages_of_a_new_link_are_denied_too() {
    let (_tmp, dir, robot) = secure_robot();
    let (_c, cmd) = collect(&robot, "tiago/cmd_vel");
    let (_p, predictions) = collect(&robot, "tiago/pia/prediction");
    for i in 0..10 {
        let serve = open(&dir, Identity::Serve);
        for _ in 0..50 {
            serve.put("tiago/cmd_vel", format!("early-{i}")).wait().unwrap();
        }
        let mark = format!("connected-{i}");
        assert!(put_until(&serve, "tiago/pia/prediction", &mark, || has(&predictions, &mark)));
        serve.close().wait().unwrap();
    }
    std::thread::sleep(Duration::from_millis(200));
    assert!(cmd.lock().unwrap().is_empty(), "early puts got through: {:?}", cmd.lock().unwrap());
}

/// Sequence numbers seen on a key, in arrival order.
fn collect_seq(session: &zenoh::Session, key: &str) -> (zenoh::pubsub::Subscriber<()>, Arc<Mutex<Vec<u64>>>) {
    let seen: Arc<Mutex<Vec<u64>>> = Arc::default();
    let s = seen.clone();
    let sub = session
        .declare_subscriber(key)
        .callback(move |sample| {
            let b = sample.payload().to_bytes();
            s.lock().unwrap().push(u64::from_le_bytes(b[..8].try_into().unwrap()));
        })
        .wait()
        .unwrap();
    (sub, seen)
}

/// Puts `n` numbered 1 KiB messages on `key`, blocking when the link's queue is full.
fn flood(session: &zenoh::Session, key: &str, n: u64) {
    let p = session.declare_publisher(key.to_string()).congestion_control(zenoh::qos::CongestionControl::Block).wait().unwrap();
    let mut payload = vec![0u8; 1024];
    for i in 0..n {
        payload[..8].copy_from_slice(&i.to_le_bytes());
        p.put(payload.clone()).wait().unwrap();
    }
}

/// A TLS link carries traffic both ways at once without dropping. Zenoh 1.10.2's TLS
/// link read and wrote one rustls stream from two tasks at once; a write that met a
/// read in progress failed ("handshake not complete"), the link was closed and what
/// was queued on it lost — on the lab's wire, a lost prediction or a tick waited out.
/// pia builds a patched zenoh-link-tls (vendor/README.md); this is its regression test.
#[test]
fn a_tls_link_loaded_both_ways_loses_nothing() {
    const N: u64 = 50_000;
    let (_tmp, dir, robot) = secure_robot();
    let control = open(&dir, Identity::Control);
    let (_a, at_robot) = collect_seq(&robot, "tiago/cmd_vel");
    let (_b, at_control) = collect_seq(&control, "tiago/scan");
    // Both subscriptions known to the other side before the flood starts.
    let ready = |seen: &Arc<Mutex<Vec<u64>>>| !seen.lock().unwrap().is_empty();
    let start = Instant::now();
    while !(ready(&at_robot) && ready(&at_control)) {
        assert!(start.elapsed() < Duration::from_secs(20), "the link never carried a message");
        control.put("tiago/cmd_vel", u64::MAX.to_le_bytes().to_vec()).wait().unwrap();
        robot.put("tiago/scan", u64::MAX.to_le_bytes().to_vec()).wait().unwrap();
        std::thread::sleep(Duration::from_millis(20));
    }
    let up = std::thread::spawn(move || {
        flood(&control, "tiago/cmd_vel", N);
        control
    });
    flood(&robot, "tiago/scan", N);
    let control = up.join().unwrap();
    let done = |seen: &Arc<Mutex<Vec<u64>>>| seen.lock().unwrap().iter().filter(|&&i| i != u64::MAX).count() as u64 >= N;
    let start = Instant::now();
    while !(done(&at_robot) && done(&at_control)) && start.elapsed() < Duration::from_secs(30) {
        std::thread::sleep(Duration::from_millis(20));
    }
    for (what, seen) in [("control → robot", &at_robot), ("robot → control", &at_control)] {
        let got: Vec<u64> = seen.lock().unwrap().iter().copied().filter(|&i| i != u64::MAX).collect();
        let expected: Vec<u64> = (0..N).collect();
        if got != expected {
            let first_gap = got.iter().zip(0..).find(|(g, i)| **g != *i).map(|(g, i)| (i, *g));
            panic!("{what}: {} of {N} arrived, in order up to {first_gap:?} (expected, got)", got.len());
        }
    }
    drop(control);
}
