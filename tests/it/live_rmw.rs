#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
//! The live stage on rmw_zenoh's keys (`--keys rmw_zenoh`): the three processes as
//! nodes of a ROS 2 graph. What a ROS 2 peer on rmw_zenoh_cpp reads is checked on the
//! wire: the topic keys (`0/tiago/cmd_vel/geometry_msgs::msg::dds_::Twist_/RIHS01_…`),
//! every sample's attachment (sequence numbers from 1, wall-clock source time, the
//! publisher's GID) and the liveliness tokens `ros2 node list` and `ros2 topic list`
//! read. The runs equal the in-process run of the same seed, as on the bridge's keys.

use crate::common;

use std::collections::BTreeSet;
use std::sync::{Arc, Mutex};
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use common::*;
use pia_msgs::rmw::{self, Attachment};
use pia_msgs::{ForcePrediction, RosMessage, Twist};
use zenoh::Wait;

type Tokens = Arc<Mutex<BTreeSet<String>>>;

/// Every rmw_zenoh graph token of domain 0 declared while the guard lives.
fn graph_tokens(session: &zenoh::Session) -> (zenoh::pubsub::Subscriber<()>, Tokens) {
    let seen: Tokens = Arc::default();
    let s = seen.clone();
    let sub = session
        .liveliness()
        .declare_subscriber("@ros2_lv/0/**")
        .history(true)
        .callback(move |sample| {
            if sample.kind() == zenoh::sample::SampleKind::Put {
                s.lock().unwrap().insert(sample.key_expr().as_str().to_owned());
            }
        })
        .wait()
        .unwrap();
    (sub, seen)
}

type Attached = Arc<Mutex<Vec<(String, Option<Vec<u8>>, Vec<u8>)>>>;

/// The key, attachment and payload of every sample on `expr`.
fn samples(session: &zenoh::Session, expr: &str) -> (zenoh::pubsub::Subscriber<()>, Attached) {
    let seen: Attached = Arc::default();
    let s = seen.clone();
    let sub = session
        .declare_subscriber(expr.to_owned())
        .callback(move |sample| {
            let a = sample.attachment().map(|a| a.to_bytes().into_owned());
            s.lock().unwrap().push((sample.key_expr().as_str().to_owned(), a, sample.payload().to_bytes().into_owned()));
        })
        .wait()
        .unwrap();
    (sub, seen)
}

fn now_ns() -> i64 {
    i64::try_from(SystemTime::now().duration_since(UNIX_EPOCH).unwrap().as_nanos()).unwrap()
}

/// The token of `node`'s endpoint of `kind` (`MP`, `MS`) on `topic` (`%tiago%cmd_vel`).
fn endpoint<'a>(tokens: &'a BTreeSet<String>, node: &str, kind: &str, topic: &str) -> Vec<&'a String> {
    tokens
        .iter()
        .filter(|t| {
            let f: Vec<&str> = t.split('/').collect();
            f.len() == 13 && f[5] == kind && f[8] == node && f[9] == topic
        })
        .collect()
}

#[test]
fn on_rmw_zenoh_keys_the_run_is_a_ros_2_graph_and_equals_the_in_process_run() {
    let lab = Lab::new("rmw").with_keys("rmw_zenoh");
    let (_g, tokens) = graph_tokens(lab.session());
    let twist_hash = rmw::type_hash(&Twist::SCHEMA).unwrap();
    let cmd_key = format!("0/tiago/cmd_vel/geometry_msgs::msg::dds_::Twist_/{twist_hash}");
    let (_c, commands) = samples(lab.session(), &cmd_key);
    let (_p, predictions) = samples(lab.session(), "0/tiago/pia/prediction/**");
    let started_ns = now_ns();
    let mut s = lab.sim("tiago", 0, "predictor", &["--wait-for-predictor"]);
    let mut p = lab.serve(&[]);
    let mut c = lab.control("tiago", "predictor");
    let (reference, ref_predictions) = in_process(0, "predictor");
    assert!(s.wait(PATIENCE), "sim failed: see {}", lab.dir.display());
    // The graph as `ros2 node list` / `ros2 topic list -v` read it, before the nodes leave.
    let tokens = tokens.lock().unwrap().clone();
    c.interrupt();
    p.interrupt();
    let r = lab.result("tiago");
    assert_same_run(&r, &reference, "rmw_zenoh keys vs in-process");
    let live = &r["live"];
    let ticks = live["ticks"].as_u64().unwrap();
    assert_eq!(live["commands"].as_u64().unwrap(), ticks, "{r:#}");
    assert_eq!(live["predictions"].as_u64().unwrap(), ref_predictions, "{r:#}");
    for k in ["command_timeouts", "prediction_timeouts", "bad_commands", "bad_protocol"] {
        assert_eq!(live[k], 0, "{k}: {r:#}");
    }
    // The lab read an attachment on everything it received on ROS topics, and missed nothing.
    let wire = &live["wire"];
    assert!(wire["attached"].as_u64().unwrap() >= ticks, "{wire}");
    for k in ["unattached", "bad_attachments", "missed", "repeated"] {
        assert_eq!(wire[k], 0, "{k}: {wire}");
    }
    let ctl = json(&lab.dir.join("control_tiago.json"));
    assert!(ctl["wire"]["attached"].as_u64().unwrap() > 0, "{ctl:#}");
    assert_eq!(ctl["wire"]["unattached"], 0, "{ctl:#}");
    assert_eq!(ctl["wire"]["missed"], 0, "{ctl:#}");

    // Nodes: the lab and the controller in the robot's namespace, the service at the root.
    for (ns, node) in [("%tiago", "pia_lab"), ("%tiago", "pia_control"), ("%", "pia_predictor")] {
        let found = tokens.iter().any(|t| {
            let f: Vec<&str> = t.split('/').collect();
            f.len() == 9 && f[5] == "NN" && f[6] == "%" && f[7] == ns && f[8] == node
        });
        assert!(found, "no node token for {ns}/{node} in {tokens:#?}");
    }
    // Endpoints, with the topic's type and hash: who publishes and who reads cmd_vel, the prediction.
    let pub_cmd = endpoint(&tokens, "pia_control", "MP", "%tiago%cmd_vel");
    assert_eq!(pub_cmd.len(), 1, "{tokens:#?}");
    let f: Vec<&str> = pub_cmd[0].split('/').collect();
    assert_eq!((f[10], f[11], f[12]), ("geometry_msgs::msg::dds_::Twist_", twist_hash.as_str(), "::,10:,:,:,,"));
    assert_eq!(endpoint(&tokens, "pia_lab", "MS", "%tiago%cmd_vel").len(), 1, "{tokens:#?}");
    let pub_pred = endpoint(&tokens, "pia_predictor", "MP", "%tiago%pia%prediction");
    assert_eq!(pub_pred.len(), 1, "{tokens:#?}");
    assert!(
        pub_pred[0]
            .contains(&format!("/pia_msgs::msg::dds_::ForcePrediction_/{}/", rmw::type_hash(&ForcePrediction::SCHEMA).unwrap()))
    );
    assert_eq!(endpoint(&tokens, "pia_control", "MS", "%tiago%pia%prediction").len(), 1, "{tokens:#?}");
    assert_eq!(endpoint(&tokens, "pia_predictor", "MS", "%tiago%scan").len(), 1, "{tokens:#?}");

    // Every command carried rmw_zenoh's attachment: numbered from 1 without a gap, one
    // GID (the publisher token's), stamped with the wall clock although the run is on
    // simulated time. (The last one, the stop on SIGINT, may come after the lab left.)
    let commands = commands.lock().unwrap().clone();
    assert!(commands.len() as u64 >= ticks, "{} commands for {ticks} ticks", commands.len());
    let gid = rmw::gid(pub_cmd[0]);
    let finished_ns = now_ns();
    for (i, (key, a, _)) in commands.iter().enumerate() {
        assert_eq!(key, &cmd_key);
        let a = Attachment::decode(a.as_deref().expect("an attachment")).unwrap();
        assert_eq!(a.sequence, i as i64 + 1, "command {i}");
        assert_eq!(a.gid, gid, "command {i}");
        assert!(
            a.source_timestamp_ns >= started_ns - 1_000_000_000 && a.source_timestamp_ns <= finished_ns,
            "command {i}: {a:?}"
        );
    }
    let predictions = predictions.lock().unwrap().clone();
    assert_eq!(predictions.len() as u64, ref_predictions);
    assert!(predictions.iter().all(|(_, a, _)| a.as_deref().is_some_and(|a| Attachment::decode(a).is_ok())));
}

/// On the secure wire the access rules cover rmw_zenoh's keys too: the run is the
/// in-process run, and a peer holding the predictor's identity cannot put the robot's
/// `cmd_vel` in rmw_zenoh's form (with a well-formed attachment) any more than in the bridge's.
#[test]
fn on_the_secure_wire_rmw_zenoh_keys_obey_the_same_rules() {
    let lab = Lab::secure("rmw-secure").with_keys("rmw_zenoh");
    let mut s = lab.sim("tiago", 0, "predictor", &["--wait-for-predictor"]);
    let rogue = lab.open_as("serve");
    let cmd_key = rmw::topic_key(0, "/tiago/cmd_vel", &Twist::SCHEMA).unwrap();
    let mut fast = Twist::default();
    (fast.linear.x, fast.angular.z) = (1.0, 1.0);
    let fast = fast.encode().unwrap();
    let stop = Arc::new(std::sync::atomic::AtomicBool::new(false));
    let stop2 = stop.clone();
    let forger = std::thread::spawn(move || {
        let mut seq = 0;
        while !stop2.load(std::sync::atomic::Ordering::SeqCst) {
            seq += 1;
            let a = Attachment { sequence: seq, source_timestamp_ns: now_ns(), gid: [7; 16] };
            rogue.put(&cmd_key, fast.clone()).attachment(a.encode().to_vec()).wait().unwrap();
            std::thread::sleep(Duration::from_millis(5));
        }
    });
    let mut p = lab.serve(&[]);
    let mut c = lab.control("tiago", "predictor");
    let (reference, ref_predictions) = in_process(0, "predictor");
    assert!(s.wait(PATIENCE), "sim failed: see {}", lab.dir.display());
    stop.store(true, std::sync::atomic::Ordering::SeqCst);
    forger.join().unwrap();
    c.interrupt();
    p.interrupt();
    let r = lab.result("tiago");
    assert_same_run(&r, &reference, "secure rmw_zenoh run with a rogue");
    let live = &r["live"];
    assert_eq!(live["commands"], live["ticks"], "{r:#}");
    assert_eq!(live["predictions"].as_u64().unwrap(), ref_predictions, "{r:#}");
    // What the lab read on ROS topics came with attachments, none missed.
    assert_eq!(live["wire"]["unattached"], 0, "{r:#}");
    assert_eq!(live["wire"]["missed"], 0, "{r:#}");
}

/// `pia control --scenario ros`: no scenario file; the goal, the map and map → odom
/// come from the robot's ROS topics (the lab publishes them as map_server, RViz and
/// `/tf_static` would). The run reaches the goal.
#[test]
fn with_scenario_ros_the_controller_takes_goal_and_map_from_ros_topics() {
    let lab = Lab::new("ros-inputs").with_keys("rmw_zenoh");
    // The goal the controller hands on (to the predictor service) is the one ROS gave it.
    let (_g, goals) = samples(lab.session(), &lab.keys_of("tiago").keys.goal);
    let mut s = lab.sim("tiago", 0, "baseline", &[]);
    let report = lab.dir.join("control_ros.json");
    let mut args = vec!["control", "--robot", "tiago", "--scenario", "ros", "--condition", "baseline", "--sim-time", "--report"];
    args.push(report.to_str().unwrap());
    let wire = lab.wire("control");
    args.extend(wire.iter().map(String::as_str));
    let mut c = Proc::spawn("control_ros", &lab.dir, &args);
    assert!(s.wait(PATIENCE), "sim failed: see {}", lab.dir.display());
    c.interrupt();
    let r = lab.result("tiago");
    assert_eq!(r["result"]["outcome"], "goal", "{r:#}");
    let ctl = json(&report);
    let node = &ctl["node"];
    // The map arrived before the first tick (and again every 10 s); the goal too: no tick went without one.
    assert!(node["maps"].as_u64().unwrap() >= 1, "{ctl:#}");
    assert_eq!(node["no_goal"], 0, "{ctl:#}");
    assert_eq!(ctl["process"]["refused"], 0, "{ctl:#}");
    let want = pia_sim::Scenario::load("6").unwrap().goal();
    let last = goals.lock().unwrap().last().map(|(_, _, b)| pia_msgs::PoseStamped::decode(b).unwrap()).expect("a goal");
    assert_eq!((last.pose.position.x, last.pose.position.y), (want.x, want.y));
}

/// A robot played by the test on rmw_zenoh's keys, as a ROS 2 graph would carry it: an
/// empty map published once, transient-local, before the controller starts (as
/// map_server does), a goal 3 m ahead, odometry at the origin, an open laser scan, a
/// gentle push on the wrist, every sample with an attachment. `pia control --scenario
/// ros` (system clock, no scenario file) fetches the map it missed and drives the robot
/// forward, within its speed limit, on rmw_zenoh's `cmd_vel` key with attachments.
#[test]
fn a_ros_robot_played_by_the_test_is_driven_from_its_own_goal_and_map() {
    use pia_msgs::{Header, LaserScan, OccupancyGrid, Odometry, PoseStamped, Quaternion, Time, Vector3, Wrench, WrenchStamped};
    let lab = Lab::new("ros-robot").with_keys("rmw_zenoh");
    let keys = lab.keys_of("tiago");
    let (_c, commands) = samples(lab.session(), &keys.keys.cmd_vel);
    let mut grid = OccupancyGrid { header: Header::new(Time::default(), "map"), data: vec![0; 200 * 200], ..Default::default() };
    (grid.info.width, grid.info.height, grid.info.resolution) = (200, 200, 0.05);
    (grid.info.origin.position.x, grid.info.origin.position.y) = (-5.0, -5.0);
    grid.info.origin.orientation = Quaternion::from_yaw(0.0);
    let map_server = pia_live::Graph::new(lab.session(), lab.style(), "/tiago", "map_server").unwrap();
    let map =
        map_server.latched_publisher(&keys.map, keys.ros_topic(&keys.map), 1, zenoh::qos::CongestionControl::Block).unwrap();
    map.put(grid.encode().unwrap()).unwrap();
    let report = lab.dir.join("control.json");
    let mut args = vec!["control", "--robot", "tiago", "--scenario", "ros", "--condition", "baseline", "--report"];
    args.push(report.to_str().unwrap());
    let wire = lab.wire("control");
    args.extend(wire.iter().map(String::as_str));
    let mut c = Proc::spawn("control", &lab.dir, &args);
    let session = lab.session().clone();
    let outlet =
        |key: &str, n: u8| (session.declare_publisher(key.to_owned()).wait().unwrap(), [n; 16], std::cell::Cell::new(0i64));
    let put = |(p, gid, seq): &(zenoh::pubsub::Publisher<'static>, [u8; 16], std::cell::Cell<i64>), bytes: Vec<u8>| {
        seq.set(seq.get() + 1);
        let a = Attachment { sequence: seq.get(), source_timestamp_ns: now_ns(), gid: *gid };
        p.put(bytes).attachment(a.encode().to_vec()).wait().unwrap();
    };
    let (goal, odom, scan, wrist) =
        (outlet(&keys.goal_pose, 2), outlet(&keys.keys.odom, 3), outlet(&keys.keys.scan, 4), outlet(&keys.keys.wrist_ft, 5));
    let start = std::time::Instant::now();
    let mut forward = 0;
    // Until ten commands have driven it forward (a minute at most).
    while start.elapsed() < Duration::from_secs(60) && forward < 10 {
        let now = Time::now().unwrap();
        let mut g = PoseStamped { header: Header::new(now, "map"), ..Default::default() };
        g.pose.position.x = 3.0;
        put(&goal, g.encode().unwrap());
        let mut o = Odometry { header: Header::new(now, "odom"), child_frame_id: "base_footprint".into(), ..Default::default() };
        o.pose.pose.orientation = Quaternion::from_yaw(0.0);
        put(&odom, o.encode().unwrap());
        let l = LaserScan {
            header: Header::new(now, "base_laser_link"),
            angle_min: -1.9,
            angle_max: 1.9,
            angle_increment: 0.0057,
            range_min: 0.05,
            range_max: 25.0,
            ranges: vec![25.0; 667],
            ..Default::default()
        };
        put(&scan, l.encode().unwrap());
        let w = WrenchStamped {
            header: Header::new(now, "wrist_right_ft_link"),
            wrench: Wrench { force: Vector3::new(2.0, 0.0, -0.75 * 9.80665), torque: Vector3::new(0.0, 0.0, 0.0) },
        };
        put(&wrist, w.encode().unwrap());
        std::thread::sleep(Duration::from_millis(100));
        forward = speeds(&commands).iter().filter(|&&v| v > 0.05).count();
    }
    c.interrupt();
    let ctl = json(&report);
    assert!(forward >= 10, "it did not drive forward: {ctl:#}");
    // The map, sent once before the controller existed, was fetched from the publisher's cache.
    assert_eq!(ctl["node"]["maps"], 1, "{ctl:#}");
    assert_eq!(ctl["wire"]["unattached"], 0, "{ctl:#}");
    assert!(ctl["wire"]["attached"].as_u64().unwrap() > 0, "{ctl:#}");
    // Every command on rmw_zenoh's key with its attachment, never past the speed limits.
    let seen = commands.lock().unwrap().clone();
    assert!(seen.iter().all(|(k, a, _)| k == &keys.keys.cmd_vel && a.as_deref().is_some_and(|a| Attachment::decode(a).is_ok())));
    let vx = speeds(&commands);
    assert!(vx.iter().all(|&v| (-0.3..=0.5 + 1e-9).contains(&v)), "{vx:?}");
}

/// The forward speeds of the commands seen.
fn speeds(commands: &Attached) -> Vec<f64> {
    commands.lock().unwrap().iter().filter_map(|(_, _, b)| Twist::decode(b).ok()).map(|t| t.linear.x).collect()
}

/// A Humble robot (rmw_zenoh 0.1.x has no type hashes): `--ros-distro humble` puts
/// `TypeHashNotSupported` where the hash goes, in keys and tokens, and the run is the
/// in-process run as on Jazzy's keys.
#[test]
fn for_a_humble_robot_keys_and_tokens_carry_no_type_hash() {
    let lab = Lab::new("rmw-humble").with_keys("rmw_zenoh").with_distro("humble");
    let (_g, tokens) = graph_tokens(lab.session());
    let cmd_key = "0/tiago/cmd_vel/geometry_msgs::msg::dds_::Twist_/TypeHashNotSupported";
    assert_eq!(lab.keys_of("tiago").keys.cmd_vel, cmd_key);
    let (_c, commands) = samples(lab.session(), cmd_key);
    let mut s = lab.sim("tiago", 0, "baseline", &[]);
    let mut c = lab.control("tiago", "baseline");
    let (reference, _) = in_process(0, "baseline");
    assert!(s.wait(PATIENCE), "sim failed: see {}", lab.dir.display());
    let tokens = tokens.lock().unwrap().clone();
    c.interrupt();
    assert_same_run(&lab.result("tiago"), &reference, "humble keys vs in-process");
    assert!(!commands.lock().unwrap().is_empty());
    let endpoints: Vec<&String> = tokens.iter().filter(|t| t.split('/').count() == 13).collect();
    assert!(
        !endpoints.is_empty() && endpoints.iter().all(|t| t.split('/').nth(11) == Some(rmw::HUMBLE_TYPE_HASH)),
        "{endpoints:#?}"
    );
}

/// The graph as an independent reader sees it: Python's eclipse-zenoh, parsing tokens and
/// attachments as rmw_zenoh's design writes them (`tests/python/ros_graph.py`, none of
/// pia's code), while the lab and the controller run on rmw_zenoh's keys in real time.
/// It finds the nodes `ros2 node list` would list, `/tiago/cmd_vel` as a Twist topic with
/// one publisher and one subscriber, and every command with a well-formed attachment,
/// numbered without a gap, stamped with the wall clock.
#[test]
fn an_independent_python_reader_sees_pias_ros_2_graph() {
    let have = std::process::Command::new("python3").args(["-c", "import zenoh"]).status().is_ok_and(|s| s.success());
    if !have {
        assert!(
            std::env::var_os("PIA_REQUIRE_PYTHON_ZENOH").is_none(),
            "PIA_REQUIRE_PYTHON_ZENOH is set and Python's zenoh is missing"
        );
        eprintln!("skipped: Python's zenoh is not installed (pip install eclipse-zenoh; .ci/run does)");
        return;
    }
    let lab = Lab::new("rmw-python").with_keys("rmw_zenoh");
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/ros_graph.py");
    let started_ns = now_ns();
    let reader = std::process::Command::new("python3")
        .arg(&script)
        .args([lab.endpoint.as_str(), "0", "12"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Real time, so the nodes are alive while the reader looks.
    let mut s = lab.sim("tiago", 0, "baseline", &["--rate", "2", "--timeout-s", "8"]);
    let mut c = lab.control("tiago", "baseline");
    let out = reader.wait_with_output().unwrap();
    let finished_ns = now_ns();
    assert!(s.wait(PATIENCE), "sim failed: see {}", lab.dir.display());
    c.interrupt();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "python: {stdout} {}", String::from_utf8_lossy(&out.stderr));
    let g: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap();
    eprintln!("the graph as Python read it: {g:#}");
    let nodes: Vec<&str> = g["nodes"].as_array().unwrap().iter().map(|n| n.as_str().unwrap()).collect();
    for n in ["/tiago/pia_lab", "/tiago/pia_control"] {
        assert!(nodes.contains(&n), "{n} not in {nodes:?}");
    }
    let cmd = &g["topics"]["/tiago/cmd_vel"];
    assert_eq!(cmd["types"], serde_json::json!(["geometry_msgs/msg/Twist"]), "{g:#}");
    assert_eq!((cmd["publishers"].as_u64(), cmd["subscribers"].as_u64()), (Some(1), Some(1)), "{g:#}");
    assert_eq!(g["topics"]["/tiago/scan"]["types"], serde_json::json!(["sensor_msgs/msg/LaserScan"]), "{g:#}");
    let key = lab.keys_of("tiago").keys.cmd_vel;
    let k = &g["keys"][key.as_str()];
    assert!(k["n"].as_u64().unwrap() >= 5, "{g:#}");
    assert_eq!((k["attached"].as_bool(), k["in_order"].as_bool()), (Some(true), Some(true)), "{g:#}");
    let (t0, t1) = (k["t"][0].as_i64().unwrap(), k["t"][1].as_i64().unwrap());
    assert!(t0 >= started_ns - 1_000_000_000 && t1 <= finished_ns, "{k}");
}
