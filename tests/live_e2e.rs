#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
//! End to end on loopback: `pia sim --live`, `pia serve` and `pia control` as three
//! processes over Zenoh, each test on its own ports.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use pia_dataset::RunReader;
use pia_msgs::{
    ButtonCommand, Clock, ForcePrediction, Header, LaserScan, Odometry, PoseStamped, RosMessage, RunMessage, Time, Topics,
    Wrench, WrenchStamped,
};
use serde_json::Value;
use zenoh::Wait;

const PIA: &str = env!("CARGO_BIN_EXE_pia");

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pia-live-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// An untrained CNN-LSTM artifact (the plumbing does not care what it learned).
fn model() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        use burn::tensor::Device;
        use pia_model::{ARTIFACT_VERSION, Artifact, ArtifactMeta, CnnLstmConfig, Normalisation};
        let dir = tmp("model");
        let device = Device::flex();
        let cfg = CnnLstmConfig::new();
        let model = cfg.init(&device);
        let meta = ArtifactMeta {
            artifact_version: ARTIFACT_VERSION,
            layout_version: pia_dataset::LAYOUT_VERSION,
            model_id: "e2e-untrained".into(),
            normalisation: Normalisation {
                scalar_mean: [0.0; 8],
                scalar_std: [5.0, 5.0, 1.0, 1.0, 0.5, 0.5, 5.0, 2.0],
                force_std: [5.0, 5.0],
                velocity_mean: [0.0; 2],
                velocity_std: [1.0; 2],
            },
            map_cells: 100,
            notes: Value::Null,
        };
        Artifact::save(&dir, &model, &cfg, &meta, None).unwrap();
        dir
    })
}

struct Proc {
    name: &'static str,
    child: Child,
}

impl Proc {
    fn spawn(name: &'static str, dir: &Path, args: &[&str]) -> Proc {
        let log = std::fs::File::create(dir.join(format!("{name}.log"))).unwrap();
        let child = Command::new(PIA)
            .arg("-v")
            .args(args)
            .stdout(Stdio::null())
            .stderr(log)
            .spawn()
            .unwrap_or_else(|e| panic!("starting {name}: {e}"));
        Proc { name, child }
    }

    fn alive(&mut self) -> bool {
        self.child.try_wait().unwrap().is_none()
    }

    fn kill9(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }

    /// SIGINT (the process writes its report and exits), then wait.
    fn interrupt(&mut self) {
        let _ = Command::new("kill").args(["-INT", &self.child.id().to_string()]).status();
        let start = Instant::now();
        while start.elapsed() < Duration::from_secs(10) {
            if !self.alive() {
                return;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        panic!("{} did not stop on SIGINT", self.name);
    }

    fn wait(&mut self, timeout: Duration) -> bool {
        let start = Instant::now();
        while start.elapsed() < timeout {
            if let Some(s) = self.child.try_wait().unwrap() {
                return s.success();
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        self.kill9();
        panic!("{} did not finish within {timeout:?}", self.name);
    }
}

impl Drop for Proc {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

fn ep(port: u16) -> String {
    format!("tcp/127.0.0.1:{port}")
}

fn serve(dir: &Path, port: u16, extra: &[&str]) -> Proc {
    let report = dir.join("serve.json");
    let mut args = vec!["serve", "--model", model().to_str().unwrap(), "--report", report.to_str().unwrap()];
    let e = ep(port);
    args.extend(["--connect", &e]);
    args.extend(extra);
    Proc::spawn("serve", dir, &args)
}

fn control(dir: &Path, port: u16, robot: &str, condition: &str) -> Proc {
    let report = dir.join(format!("control_{robot}.json"));
    let e = ep(port);
    let args =
        ["control", "--robot", robot, "--scenario", "6", "--condition", condition, "--sim-time", "--connect", &e, "--report"];
    let mut args = args.to_vec();
    args.push(report.to_str().unwrap());
    Proc::spawn(if robot == "b" { "control_b" } else { "control" }, dir, &args)
}

fn sim(dir: &Path, listen: u16, robot: &str, condition: &str, extra: &[&str]) -> Proc {
    let out = dir.join(format!("sim_{robot}"));
    let e = ep(listen);
    let mut args = vec![
        "sim",
        "--live",
        "--robot",
        robot,
        "--scenario",
        "6",
        "--condition",
        condition,
        "--out",
        out.to_str().unwrap(),
        "--listen",
        &e,
    ];
    args.extend(extra);
    Proc::spawn(if robot == "b" { "sim_b" } else { "sim" }, dir, &args)
}

fn messages(dir: &Path) -> Vec<(u64, RunMessage)> {
    let mcap = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).find(|p| p.extension().is_some_and(|x| x == "mcap"));
    let reader = RunReader::open(&mcap.expect("an MCAP")).unwrap();
    reader.messages(&Topics::default()).map(|m| m.unwrap()).map(|m| (m.log_time_ns, m.msg)).collect()
}

#[test]
fn scenario_6_reaches_the_goal_with_the_predictor_in_the_loop() {
    let dir = tmp("goal");
    let port = 27411;
    let mut s = sim(&dir, port, "tiago", "predictor", &["--wait-for-predictor"]);
    let mut p = serve(&dir, port, &[]);
    let mut c = control(&dir, port, "tiago", "predictor");
    assert!(s.wait(Duration::from_secs(180)), "sim failed: see {}", dir.display());
    c.interrupt();
    p.interrupt();
    let r = json(&dir.join("sim_tiago/result.json"));
    assert_eq!(r["result"]["outcome"], "goal", "{r:#}");
    let ticks = r["live"]["ticks"].as_u64().unwrap();
    let predictions = r["live"]["predictions"].as_u64().unwrap();
    // Every tick after the first 2 s window has its prediction.
    assert!(predictions + 25 >= ticks && predictions > 50, "{predictions} predictions for {ticks} ticks");
    let ctl = json(&dir.join("control_tiago.json"));
    assert!(ctl["node"]["prediction_used"].as_u64().unwrap() > 50, "{ctl:#}");
    let served = json(&dir.join("serve.json"));
    assert_eq!(served["bad_cdr"], 0);
    assert_eq!(served["non_finite"], 0);
    // The session was recorded: sensors, commands and predictions with their model id.
    let msgs = messages(&dir.join("sim_tiago"));
    let preds: Vec<&ForcePrediction> =
        msgs.iter().filter_map(|(_, m)| if let RunMessage::Prediction(p) = m { Some(p) } else { None }).collect();
    assert_eq!(preds.len() as u64, predictions);
    assert!(preds.iter().all(|p| p.model_id == "e2e-untrained" && p.force_x.len() == 10));
    assert!(msgs.iter().filter(|(_, m)| matches!(m, RunMessage::CmdVel(_))).count() as u64 >= ticks);
}

#[test]
fn killing_the_service_mid_run_leaves_the_force_model_in_charge() {
    let dir = tmp("kill-serve");
    let port = 27421;
    let mut s = sim(&dir, port, "tiago", "predictor", &["--wait-for-predictor", "--rate", "4"]);
    let mut p = serve(&dir, port, &[]);
    let mut c = control(&dir, port, "tiago", "predictor");
    // Wait until predictions flow (2 s of simulated time at 4× and the start-up), then kill the service.
    let start = Instant::now();
    std::thread::sleep(Duration::from_millis(2500));
    assert!(s.alive(), "the run ended before the service could be killed");
    p.kill9();
    assert!(s.wait(Duration::from_secs(120)));
    c.interrupt();
    assert!(start.elapsed() > Duration::from_secs(3));
    let r = json(&dir.join("sim_tiago/result.json"));
    assert_eq!(r["result"]["outcome"], "goal", "{r:#}");
    let ticks = r["live"]["ticks"].as_u64().unwrap();
    let predictions = r["live"]["predictions"].as_u64().unwrap();
    assert!(predictions > 0 && predictions + 40 < ticks, "{predictions} predictions of {ticks} ticks");
    let ctl = json(&dir.join("control_tiago.json"));
    assert!(ctl["process"]["predictor_lost"].as_u64().unwrap() >= 1, "{ctl:#}");
    assert!(ctl["node"]["predictor_lost"].as_u64().unwrap() > 10, "{ctl:#}");
}

#[test]
fn stopping_the_controller_stops_the_robot_within_its_watchdog() {
    let dir = tmp("kill-control");
    let port = 27431;
    let mut s = sim(&dir, port, "tiago", "baseline", &["--rate", "4", "--timeout-s", "14"]);
    let mut c = control(&dir, port, "tiago", "baseline");
    std::thread::sleep(Duration::from_millis(1800));
    assert!(s.alive());
    c.kill9();
    assert!(s.wait(Duration::from_secs(60)));
    let r = json(&dir.join("sim_tiago/result.json"));
    assert_eq!(r["result"]["outcome"], "timeout", "{r:#}");
    assert!(r["live"]["watchdog_ticks"].as_u64().unwrap() > 10);
    let msgs = messages(&dir.join("sim_tiago"));
    let last_cmd = msgs.iter().filter(|(_, m)| matches!(m, RunMessage::CmdVel(_))).map(|(t, _)| *t).max().unwrap();
    let odom: Vec<(f64, f64, f64)> = msgs
        .iter()
        .filter_map(|(t, m)| match m {
            RunMessage::Odom(o) => Some(((*t as f64 - last_cmd as f64) * 1e-9, o.twist.twist.linear.x, o.twist.twist.angular.z)),
            _ => None,
        })
        .collect();
    // Moving before the controller died, ...
    assert!(odom.iter().any(|&(dt, v, _)| dt < 0.0 && v.abs() > 0.1), "the robot never moved");
    // ... and at rest from the watchdog (0.5 s) plus the braking time on.
    let after: Vec<_> = odom.iter().filter(|(dt, _, _)| *dt > 0.5 + 1.0).collect();
    assert!(after.len() > 20, "the run went on after the controller died");
    assert!(after.iter().all(|(_, v, w)| v.abs() < 1e-3 && w.abs() < 1e-3), "{:?}", &after[..3]);
}

fn nan_wrench() -> WrenchStamped {
    let mut w = WrenchStamped {
        header: Header::new(Time::new(1, 0), "wrist"),
        wrench: Wrench { force: pia_msgs::Vector3::new(f64::NAN, 0.0, 0.0), torque: pia_msgs::Vector3::new(0.0, 0.0, 0.0) },
    };
    w.wrench.force.y = f64::INFINITY;
    w
}

#[test]
fn garbage_and_nan_on_every_key_are_counted_and_survived() {
    let dir = tmp("garbage");
    let port = 27441;
    let session = pia_live::ZenohOptions::listening(&ep(port)).open().unwrap();
    let mut p = serve(&dir, port, &["--robot", "tiago"]);
    let mut c = control(&dir, port, "tiago", "both");
    assert!(pia_live::wait_for_peers(&session, 2, Duration::from_secs(30)) >= 2);
    std::thread::sleep(Duration::from_millis(700));
    let keys = pia_live::RobotKeys::new("tiago", &Topics::default()).unwrap();
    let k = &keys.keys;
    let put = |key: &str, bytes: Vec<u8>| session.put(key, bytes).wait().unwrap();
    let garbage: Vec<Vec<u8>> = vec![vec![], vec![0xff; 3], vec![0x00, 0x01, 0x00, 0x00, 0xde, 0xad], (0..=255u8).collect()];
    let mut odom = Odometry::default();
    odom.header.stamp = Time::new(2, 0);
    odom.pose.pose.position.x = f64::NAN;
    let mut scan = LaserScan { angle_min: f32::NAN, ..Default::default() };
    scan.header.stamp = Time::new(2, 0);
    let mut goal = PoseStamped::default();
    goal.pose.position.y = f64::NAN;
    let mut pred =
        ForcePrediction { horizon: 10, dt_s: 0.1, force_x: vec![f32::NAN; 10], force_y: vec![0.0; 10], ..Default::default() };
    pred.header.stamp = Time::new(2, 0);
    let nan_msgs: Vec<(&str, Vec<u8>)> = vec![
        (&k.scan, scan.encode().unwrap()),
        (&k.wrist_ft, nan_wrench().encode().unwrap()),
        (&k.odom, odom.encode().unwrap()),
        (&k.env_force, nan_wrench().encode().unwrap()),
        (&k.goal, goal.encode().unwrap()),
        (&k.prediction, pred.encode().unwrap()),
        (&k.buttons, ButtonCommand { command: 99, ..Default::default() }.encode().unwrap()),
    ];
    let every_key = [&k.scan, &k.wrist_ft, &k.odom, &k.env_force, &k.goal, &k.buttons, &k.prediction, &k.human_pose, &keys.clock];
    for key in every_key {
        for g in &garbage {
            put(key, g.clone());
        }
    }
    for (key, bytes) in &nan_msgs {
        put(key, bytes.clone());
    }
    // A wrong schema: a clock on the scan key, a scan on the clock key.
    put(&k.scan, Clock { clock: Time::new(3, 0) }.encode().unwrap());
    std::thread::sleep(Duration::from_millis(1500));
    assert!(p.alive() && c.alive(), "a process died on bad input");
    // The queryable: a whole window gives a prediction, a malformed one an error reply.
    let frames: Vec<Value> = (0..20)
        .map(|k| serde_json::json!({ "occupied": [k * 100 + 50, 5050], "scalars": [1.0, 0.5, 0.2, 0.0, 0.3, 0.0, 4.0, 0.1] }))
        .collect();
    let ask = |body: Vec<u8>| {
        let replies = session.get(pia_live::PREDICT_QUERY_KEY).payload(body).timeout(Duration::from_secs(10)).wait().unwrap();
        let reply = replies.recv().expect("a reply");
        reply.result().map(|s| s.payload().to_bytes().into_owned()).map_err(|e| e.payload().try_to_string().unwrap().into_owned())
    };
    let ok = ask(serde_json::to_vec(&serde_json::json!({ "frames": frames })).unwrap()).expect("a prediction");
    let pred = ForcePrediction::decode(&ok).unwrap();
    assert_eq!((pred.horizon, pred.force_x.len(), pred.model_id.as_str()), (10, 10, "e2e-untrained"));
    assert!(pred.force_x.iter().chain(&pred.force_y).all(|f| f.is_finite()));
    let err = ask(serde_json::to_vec(&serde_json::json!({ "frames": &frames[..3] })).unwrap()).unwrap_err();
    assert!(err.contains("20 frames"), "{err}");
    assert!(ask(b"not json".to_vec()).unwrap_err().contains("not a window"));
    p.interrupt();
    c.interrupt();
    let served = json(&dir.join("serve.json"));
    // Five keys × four garbage payloads, plus the wrong schema: none decodes.
    assert!(served["bad_cdr"].as_u64().unwrap() >= 5 * 3, "{served:#}");
    assert!(served["non_finite"].as_u64().unwrap() >= 5, "{served:#}");
    assert_eq!(served["frames"], 0);
    let ctl = json(&dir.join("control_tiago.json"));
    assert!(ctl["process"]["bad_cdr"].as_u64().unwrap() >= 6 * 3, "{ctl:#}");
    assert!(ctl["process"]["refused"].as_u64().unwrap() >= 4, "{ctl:#}");
}

#[test]
fn two_robots_served_by_one_service_get_their_own_predictions() {
    let dir = tmp("two");
    let (pa, pb) = (27451, 27452);
    let mut sa = sim(&dir, pa, "a", "predictor", &["--wait-for-predictor", "--volunteer", "0"]);
    let pb_ep = ep(pa);
    let mut sb = sim(&dir, pb, "b", "predictor", &["--wait-for-predictor", "--volunteer", "1", "--connect", &pb_ep]);
    let mut p = serve(&dir, pa, &[]);
    let mut ca = control(&dir, pa, "a", "predictor");
    let mut cb = control(&dir, pb, "b", "predictor");
    assert!(sa.wait(Duration::from_secs(240)));
    assert!(sb.wait(Duration::from_secs(240)));
    ca.interrupt();
    cb.interrupt();
    p.interrupt();
    let first_pred = |robot: &str| {
        let r = json(&dir.join(format!("sim_{robot}/result.json")));
        let n = r["live"]["predictions"].as_u64().unwrap();
        assert!(n > 50, "robot {robot}: {n} predictions");
        messages(&dir.join(format!("sim_{robot}")))
            .into_iter()
            .filter_map(|(_, m)| if let RunMessage::Prediction(p) = m { Some(p) } else { None })
            .collect::<Vec<_>>()
    };
    let (a, b) = (first_pred("a"), first_pred("b"));
    // Same tick stamps, different people: different predictions.
    let pa0 = a.iter().find(|p| p.header.stamp == Time::new(5, 0)).expect("a's prediction at 5 s");
    let pb0 = b.iter().find(|p| p.header.stamp == Time::new(5, 0)).expect("b's prediction at 5 s");
    assert_ne!(pa0.force_x, pb0.force_x);
    let served = json(&dir.join("serve.json"));
    assert!(served["predictions"].as_u64().unwrap() as usize >= a.len() + b.len(), "{served:#}");
}
