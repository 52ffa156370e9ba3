//! The live view (`pia sim --live --view`) seen by an independent Foxglove client:
//! `@foxglove/ws-protocol` on Node.js (`tests/node/view_client.mjs`, installed by
//! `.ci/run` with `npm ci`), decoding ROS 2 payloads with
//! `@foxglove/rosmsg2-serialization` and scene updates with protobufjs, each from the
//! schema the server advertised. A missing Node.js or package fails the test: the
//! interoperability evidence never silently disappears.

use crate::common;

use std::collections::BTreeMap;
use std::io::Write;
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use pia_msgs::{RunMessage, TickDiagnostics};
use serde_json::Value;

use common::*;

/// The periodic topics: one message per control tick (events — buttons, requests, the
/// run's info — are advertised but come when they happen).
const PERIODIC: [&str; 15] = [
    "/scan",
    "/wrist_right_ft",
    "/mobile_base_controller/odom",
    "/cmd_vel",
    "/tf",
    "/tf_static",
    "/pia/env_force",
    "/pia/goal",
    "/pia/prediction",
    "/pia/diagnostics",
    "/pia/human_pose",
    "/pia/robot_pose",
    "/map",
    "/pia/scene",
    "/pia/state",
];

fn node_client() -> PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/node");
    assert!(
        dir.join("node_modules/@foxglove/ws-protocol").is_dir(),
        "the independent Foxglove client is not installed: run `npm ci` in {} (.ci/run does)",
        dir.display()
    );
    dir.join("view_client.mjs")
}

fn client(script: &Path, url: &str, out: &Path, mode: &str) -> Child {
    Command::new("node")
        .arg(script)
        .args([url, out.to_str().unwrap(), "300", mode])
        .stdout(Stdio::null())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("node (Node.js) must be installed for the Foxglove client")
}

fn finish(mut c: Child) {
    let start = Instant::now();
    while c.try_wait().unwrap().is_none() {
        assert!(start.elapsed() < Duration::from_secs(60), "the Foxglove client did not see the server go");
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// The rate [Hz] of a topic's arrivals, its first and last second left out (the run's
/// start and end).
fn rate(recv_ms: &[f64]) -> f64 {
    let (first, last) = (recv_ms[0], recv_ms[recv_ms.len() - 1]);
    let inner: Vec<f64> = recv_ms.iter().copied().filter(|&t| t >= first + 1000.0 && t <= last - 1000.0).collect();
    (inner.len() as f64 - 1.0) / ((inner[inner.len() - 1] - inner[0]) / 1000.0)
}

#[test]
fn a_foxglove_client_sees_every_channel_of_a_lock_step_run_at_the_control_rate() {
    let script = node_client();
    let lab = Lab::new("view");
    let port = pia_live::free_loopback_port().unwrap();
    let addr = format!("127.0.0.1:{port}");
    let mut s = lab.sim("tiago", 0, "predictor", &["--wait-for-predictor", "--view", &addr, "--timeout-s", "12"]);
    wait_until("the view to listen", || TcpStream::connect(&addr).is_ok());
    let url = format!("ws://{addr}");
    let (out, stalled) = (lab.dir.join("view_client.json"), lab.dir.join("view_stalled.json"));
    // (The stalled client's file is written only if it were to see the end: it is not read.)
    let viewer = client(&script, &url, &out, "read");
    // A viewer that stops reading, and a peer that sends garbage: neither may cost the run.
    let mut staller = client(&script, &url, &stalled, "stall");
    let mut garbage = TcpStream::connect(&addr).unwrap();
    let _ = garbage.write_all(b"GET / HTTP/1.1\r\nUpgrade: websocket\r\n\r\n\x00\xff\xfe garbage \x81\x05hello");
    // The controller's own view (on a robot: what it took in and put out).
    let ctl_addr = format!("127.0.0.1:{}", pia_live::free_loopback_port().unwrap());
    let mut c = lab.control_with("tiago", "predictor", &["--view", &ctl_addr]);
    wait_until("the controller's view to listen", || TcpStream::connect(&ctl_addr).is_ok());
    let ctl_out = lab.dir.join("view_controller.json");
    let ctl_viewer = client(&script, &format!("ws://{ctl_addr}"), &ctl_out, "read");
    // The run starts once the lab sees the predictor: start it only when both viewers
    // have subscribed, so they see every tick.
    let ready = |p: &Path| p.with_file_name(format!("{}.ready", p.file_name().unwrap().to_str().unwrap())).exists();
    wait_until("both viewers to subscribe", || ready(&out) && ready(&ctl_out));
    let mut p = lab.serve(&[]);
    assert!(s.wait(PATIENCE), "sim failed: see {}", lab.dir.display());
    c.interrupt();
    p.interrupt();
    finish(viewer);
    finish(ctl_viewer);
    // The stalled client does not read the server's close either.
    let _ = staller.kill();
    let _ = staller.wait();
    drop(garbage);

    let r = lab.result("tiago");
    let live = &r["live"];
    let ticks = live["ticks"].as_u64().unwrap();
    assert!(ticks >= 110, "{r:#}");
    // Lock-step: the stalled viewer and the garbage cost the robot nothing.
    for k in ["command_timeouts", "prediction_timeouts", "bad_commands", "bad_protocol"] {
        assert_eq!(live[k], 0, "{k}: {r:#}");
    }
    let view = &r["view"];
    assert_eq!(view["bad_diagnostics"], 0, "{view:#}");
    assert_eq!(view["encode_errors"], 0, "{view:#}");
    assert_eq!(view["ticks"].as_u64().unwrap(), ticks, "one scene per tick: {view:#}");
    assert!(view["connects"].as_u64().unwrap() >= 2, "{view:#}");

    let v = json(&out);
    assert_eq!(v["reason"], "closed", "the client stays until the server goes: {v:#}");
    assert_eq!(v["errors"], Value::Array(vec![]), "{v:#}");
    // Read-only: the server offers a client nothing to publish, call or set.
    assert_eq!(v["serverInfo"]["capabilities"], Value::Array(vec![]), "{v:#}");
    let advertised: BTreeMap<String, &Value> =
        v["advertised"].as_array().unwrap().iter().map(|c| (c["topic"].as_str().unwrap().to_string(), c)).collect();
    for t in PERIODIC.iter().chain(&["/pia/buttons", "/pia/request", "/pia/run_info"]) {
        assert!(advertised.contains_key(*t), "{t} not advertised: {:?}", advertised.keys());
    }
    for (t, c) in &advertised {
        let (enc, schema_enc) = (c["encoding"].as_str().unwrap(), c["schemaEncoding"].as_str().unwrap());
        match t.as_str() {
            "/pia/scene" => {
                assert_eq!((enc, schema_enc, c["schemaName"].as_str().unwrap()), ("protobuf", "protobuf", "foxglove.SceneUpdate"))
            }
            "/pia/state" => assert_eq!((enc, schema_enc), ("json", "jsonschema")),
            _ => assert_eq!((enc, schema_enc), ("cdr", "ros2msg"), "{t}"),
        }
    }
    let topics = &v["topics"];
    for t in PERIODIC {
        let s = &topics[t];
        assert_eq!(s["decodeErrors"], 0, "{t}: {s:#}");
        let recv: Vec<f64> =
            s["recvMs"].as_array().unwrap_or_else(|| panic!("nothing on {t}")).iter().map(|x| x.as_f64().unwrap()).collect();
        let hz = rate(&recv);
        // The view holds the run to real time at the control rate, 10 Hz; 10 % is the
        // issue's tolerance for a scheduler's jitter on a loaded machine.
        assert!((9.0..=11.0).contains(&hz), "{t}: {hz:.2} Hz over {} messages", recv.len());
    }
    // Decoded payloads carry what the run's messages carry.
    assert_eq!(topics["/scan"]["samples"][0]["ranges"], 666, "{:#}", topics["/scan"]);
    let map = &topics["/map"]["samples"][0];
    assert!(map["width"].as_u64().unwrap() > 10 && map["height"].as_u64().unwrap() > 10, "{map:#}");

    // The scene's arrows and the state are the recorded diagnostics of the same ticks.
    let recorded: BTreeMap<u64, TickDiagnostics> = messages(&lab.dir.join("sim_tiago"))
        .into_iter()
        .filter_map(|(_, m)| if let RunMessage::Diagnostics(d) = m { TickDiagnostics::from_json(&d.data).ok() } else { None })
        .map(|d| ((d.t * 1e3).round() as u64, d))
        .collect();
    assert_scene_is_the_recorded_ticks(topics, &recorded, ticks * 9 / 10);

    // The controller's view: what it received and what it sent, at the control rate.
    let ctl = json(&lab.dir.join("control_tiago.json"));
    assert_eq!(ctl["view"]["ticks"].as_u64().unwrap(), ticks, "{ctl:#}");
    assert_eq!(ctl["view"]["dropped"], 0, "{ctl:#}");
    let v = json(&ctl_out);
    assert_eq!((&v["reason"], &v["errors"]), (&Value::from("closed"), &Value::Array(vec![])), "{v:#}");
    let topics = &v["topics"];
    for t in [
        "/scan",
        "/wrist_right_ft",
        "/mobile_base_controller/odom",
        "/pia/prediction",
        "/cmd_vel",
        "/pia/env_force",
        "/pia/goal",
        "/pia/diagnostics",
        "/map",
        "/pia/scene",
        "/pia/state",
    ] {
        let s = &topics[t];
        assert_eq!(s["decodeErrors"], 0, "controller {t}: {s:#}");
        let recv: Vec<f64> = s["recvMs"]
            .as_array()
            .unwrap_or_else(|| panic!("nothing on the controller's {t}"))
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        let hz = rate(&recv);
        assert!((9.0..=11.0).contains(&hz), "controller {t}: {hz:.2} Hz over {} messages", recv.len());
    }
    assert_scene_is_the_recorded_ticks(topics, &recorded, ticks * 8 / 10);

    // The same run's view after the fact (`pia view RUN`), read by @mcap/core: the live
    // view's channels, and every recorded tick's scene and state (none dropped here).
    assert_recorded_view_is_the_live_one(&lab.dir.join("sim_tiago"), &advertised, &recorded);
}

/// `pia view` on the run in `dir`, read by an independent MCAP reader
/// (`tests/node/mcap_view.mjs`, `@mcap/core`).
fn assert_recorded_view_is_the_live_one(dir: &Path, live: &BTreeMap<String, &Value>, recorded: &BTreeMap<u64, TickDiagnostics>) {
    let run = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).find(|p| p.extension().is_some_and(|x| x == "mcap"));
    let (run, out) = (run.expect("the run's MCAP"), dir.join("recorded.view.mcap"));
    let o = Command::new(PIA).arg("view").arg(&run).arg("--out").arg(&out).output().unwrap();
    assert!(o.status.success(), "pia view: {}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(text.contains(&format!("{} ticks of scene and state (0 not decoded", recorded.len())), "{text}");
    let summary = dir.join("recorded_view.json");
    let script = node_client().with_file_name("mcap_view.mjs");
    let s = Command::new("node").arg(&script).arg(&out).arg(&summary).status().expect("node (Node.js) must be installed");
    assert!(s.success(), "the MCAP reader failed");
    let v = json(&summary);
    assert_eq!(v["errors"], Value::Array(vec![]), "{v:#}");
    // Every channel as the live view advertises it (a channel with no message, an event
    // that never came, is not in the file), and every periodic one there.
    let channels: BTreeMap<String, &Value> =
        v["advertised"].as_array().unwrap().iter().map(|c| (c["topic"].as_str().unwrap().to_owned(), c)).collect();
    for (t, c) in &channels {
        let l = live.get(t).unwrap_or_else(|| panic!("{t} is not a channel of the live view"));
        for k in ["encoding", "schemaName", "schemaEncoding"] {
            assert_eq!(c[k], l[k], "{t}: {k}");
        }
    }
    for t in PERIODIC {
        assert!(channels.contains_key(t), "{t} missing from the recorded view: {:?}", channels.keys());
    }
    let topics = &v["topics"];
    let n = recorded.len() as u64;
    for t in ["/pia/scene", "/pia/state", "/pia/diagnostics"] {
        assert_eq!(topics[t]["count"].as_u64(), Some(n), "{t}: one per recorded tick");
        assert_eq!(topics[t]["decodeErrors"], 0, "{t}");
    }
    assert_eq!(topics["/map"]["count"], 1, "the map once");
    assert_scene_is_the_recorded_ticks(topics, recorded, n);
}

/// Each scene's three force arrows (value, length, direction) and each state's role
/// equal the recorded diagnostics of the same tick; at least `least` ticks reached the
/// client, most with a 10-step prediction.
fn assert_scene_is_the_recorded_ticks(topics: &Value, recorded: &BTreeMap<u64, TickDiagnostics>, least: u64) {
    let scene = topics["/pia/scene"]["samples"].as_array().unwrap();
    let mut matched = 0;
    let mut predicted = 0;
    for sample in scene {
        let t = sample["t"].as_f64().unwrap();
        let d = &recorded[&((t * 1e3).round() as u64)];
        let st = d.state.as_ref().unwrap();
        for (id, f) in [("human", st.human_force_c), ("env", st.env_force_norm), ("task", st.task_force_norm)] {
            let a = &sample[id];
            assert_eq!([a["fx"].as_f64().unwrap(), a["fy"].as_f64().unwrap()], f, "{id} at t = {t}");
            let n = f[0].hypot(f[1]);
            if n > 1e-3 {
                assert!(
                    (a["length"].as_f64().unwrap() - n * pia_view::scene::METRES_PER_NEWTON).abs() < 1e-9,
                    "{id} length at {t}"
                );
                let dyaw =
                    (a["yaw"].as_f64().unwrap() - f[1].atan2(f[0]) + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU);
                assert!((dyaw - std::f64::consts::PI).abs() < 1e-6, "{id} direction at {t}");
            }
        }
        predicted += usize::from(sample["prediction"]["points"].as_u64().unwrap_or(0) == 11);
        matched += 1;
    }
    assert!(matched as u64 >= least, "{matched} ticks drawn reached the client, expected {least}");
    assert!(predicted > matched / 2, "{predicted} of {matched} scenes had a 10-step prediction");
    for sample in topics["/pia/state"]["samples"].as_array().unwrap() {
        let t = sample["t"].as_f64().unwrap();
        let d = &recorded[&((t * 1e3).round() as u64)];
        assert_eq!(sample["role"].as_str().unwrap(), d.state.as_ref().unwrap().role.as_str(), "role at {t}");
    }
}

#[test]
fn a_stalled_client_costs_a_counted_drop_and_a_client_sending_garbage_is_disconnected() {
    let script = node_client();
    let dir = tmp("view-clients");
    // A small per-client backlog so the stalled client's outbox fills within the test.
    let opts = pia_view::ViewOptions { addr: "127.0.0.1:0".parse().unwrap(), client_backlog: 8, ..Default::default() };
    let view = pia_view::View::start(&opts, pia_view::ViewStatic::default()).unwrap();
    let (stalled, garbage) = (dir.path().join("stalled.json"), dir.path().join("garbage.json"));
    let mut staller = client(&script, view.url(), &stalled, "stall");
    let bad = client(&script, view.url(), &garbage, "garbage");
    wait_until("both clients to connect", || view.report().connects >= 2);
    finish(bad);
    let g = json(&garbage);
    assert_eq!(g["reason"], "closed", "the server closes on garbage: {g:#}");
    std::thread::sleep(Duration::from_millis(500)); // the staller subscribes, then stops reading
    let scan =
        RunMessage::Scan(pia_msgs::LaserScan { ranges: vec![1.0; 666], intensities: vec![0.0; 666], ..Default::default() });
    for i in 0..6000u64 {
        view.send(i, scan.clone());
        if i % 500 == 499 {
            std::thread::sleep(Duration::from_millis(20));
        }
    }
    std::thread::sleep(Duration::from_millis(200));
    let r = view.stop();
    let _ = staller.kill();
    let _ = staller.wait();
    assert_eq!(r.bad_clients, 1, "{r:?}");
    // Every scan was published or counted as dropped by the view's own queue (bursts of
    // 500 outrun a debug build's publishing thread), and the stalled client's outbox
    // dropped its oldest, counted (26 MB of scans outgrow the loopback's socket buffers).
    assert_eq!((r.sent, r.dropped + r.published), (6000, 6000), "{r:?}");
    assert!(r.published > 0 && r.client_dropped > 0, "{r:?}");
}

#[test]
fn beyond_the_loopback_on_the_secure_wire_the_view_serves_wss_with_the_roles_certificate() {
    let script = node_client();
    let dir = tmp("view-secure");
    let secure = dir.path().join("secure");
    assert!(Command::new(PIA).args(["secure", "init"]).arg(&secure).status().unwrap().success());
    let addr = format!("127.0.0.1:{}", pia_live::free_loopback_port().unwrap());
    let robot = secure.join("robot.json5");
    let out = dir.path().join("run");
    let args = ["sim", "--scenario", "6", "--condition", "baseline", "--timeout-s", "4", "--view", &addr, "--view-remote"];
    let mut s = Proc::spawn(
        "sim",
        dir.path(),
        &[&args[..], &["--zenoh-config", robot.to_str().unwrap(), "--out", out.to_str().unwrap()]].concat(),
    );
    wait_until("the view to listen", || TcpStream::connect(&addr).is_ok());
    let run = |url: &str, file: &str| {
        let path = dir.path().join(file);
        let mut c = Command::new("node");
        c.arg(&script).args([url, path.to_str().unwrap(), "60", "read"]).env("PIA_VIEW_CA", secure.join("ca.pem"));
        (c.stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap(), path)
    };
    let (tls, tls_out) = run(&format!("wss://{addr}"), "wss.json");
    let (plain, plain_out) = run(&format!("ws://{addr}"), "ws.json");
    finish(plain);
    assert!(s.wait(PATIENCE), "sim failed");
    finish(tls);
    // Verified against the folder's authority (the certificate names 127.0.0.1): the run arrives.
    let v = json(&tls_out);
    assert_eq!((&v["serverInfo"]["name"], &v["errors"]), (&Value::from("pia"), &Value::Array(vec![])), "{v:#}");
    assert!(v["topics"]["/scan"]["count"].as_u64().unwrap() > 10, "{v:#}");
    // Plain ws:// to it gets no view.
    let p = json(&plain_out);
    assert!(p["serverInfo"].is_null() && !p["errors"].as_array().unwrap().is_empty(), "{p:#}");
}
