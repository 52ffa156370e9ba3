#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
//! End to end on loopback: `pia sim --live`, `pia serve` and `pia control` as three
//! processes over Zenoh.
//!
//! No test depends on timing: each opens its own rendezvous (a Zenoh session of the
//! test on a free loopback port; the processes connect to it, then to each other), or,
//! on the secure wire, its own `pia secure init` folder (the lab the router, the others
//! its clients over mutual TLS, the test watching as the observer),
//! waits for conditions it can see on the wire — never for a fixed time — and the
//! lock-step runs are compared exactly with the in-process run of the same seed. The
//! processes are killed when a test ends, passes or fails.

use crate::common;

use std::path::Path;
use std::process::Command;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use pia_msgs::{
    ButtonCommand, Clock, ForcePrediction, Header, LaserScan, Odometry, PoseStamped, RosMessage, RunMessage, Time, Wrench,
    WrenchStamped,
};
use serde_json::Value;
use zenoh::Wait;

use common::*;

#[test]
fn scenario_6_in_lock_step_on_the_secure_wire_equals_the_in_process_run() {
    lock_step_equals_the_in_process_run(Lab::secure("goal-secure"));
}

#[test]
fn scenario_6_in_lock_step_on_loopback_peers_equals_the_in_process_run() {
    lock_step_equals_the_in_process_run(Lab::new("goal"));
}

/// A model that reads the partner's position and the controller's plan: the service
/// subscribes to their topics too, waits for each tick's plan, and the run is the
/// in-process run's, prediction for prediction.
#[test]
fn a_model_with_the_partner_and_the_plan_in_lock_step_equals_the_in_process_run() {
    lock_step_with(Lab::new("goal-inputs"), model_with_inputs(), "e2e-inputs");
}

/// The three processes in lock-step repeat the in-process run of the same seed measure
/// for measure, and every count is exact: nothing is lost or waited out on the wire.
fn lock_step_equals_the_in_process_run(lab: Lab) {
    lock_step_with(lab, model(), "e2e-untrained");
}

fn lock_step_with(lab: Lab, model: &Path, model_id: &str) {
    let mut s = lab.sim("tiago", 0, "predictor", &["--wait-for-predictor"]);
    let predictions = lab.watch(&lab.keys_of("tiago").keys.prediction).joined();
    let mut p = lab.serve_model(model, &[]);
    let mut c = lab.control("tiago", "predictor");
    let (reference, ref_predictions) = in_process_with(model, 0, "predictor");
    assert!(s.wait(PATIENCE), "sim failed: see {}", lab.dir.display());
    c.interrupt();
    p.interrupt();
    let r = lab.result("tiago");
    assert_eq!(r["result"]["outcome"], "goal", "{r:#}");
    assert_same_run(&r, &reference, "live vs in-process");
    let live = &r["live"];
    let ticks = live["ticks"].as_u64().unwrap();
    // Lock-step: nothing timed out, every tick was answered, and the counts are exact.
    for k in ["command_timeouts", "prediction_timeouts", "bad_commands", "bad_protocol"] {
        assert_eq!(live[k], 0, "{k}: {r:#}");
    }
    assert_eq!(live["prediction_answers"].as_u64().unwrap(), ticks, "{r:#}");
    assert_eq!(live["predictions"].as_u64().unwrap(), ref_predictions, "{r:#}");
    assert!(ref_predictions > 50 && ref_predictions < ticks, "{ref_predictions} of {ticks}");
    let ctl = json(&lab.dir.join("control_tiago.json"));
    assert_eq!(ctl["process"]["lockstep_timeouts"], 0, "{ctl:#}");
    assert_eq!(ctl["node"]["ticks"].as_u64().unwrap(), ticks, "{ctl:#}");
    assert_eq!(ctl["node"]["prediction_used"].as_u64().unwrap(), reference.node.prediction_used, "{ctl:#}");
    assert_eq!(ctl["node"]["stale_prediction"].as_u64().unwrap(), reference.node.stale_prediction, "{ctl:#}");
    assert_eq!(ctl["node"]["predictor_lost"], 0, "{ctl:#}");
    let served = json(&lab.dir.join("serve.json"));
    assert_eq!(served["bad_cdr"], 0);
    assert_eq!(served["non_finite"], 0);
    assert_eq!(served["predictions"].as_u64().unwrap(), ref_predictions, "{served:#}");
    // What the lab recorded is what went over the wire: every prediction, with its model id.
    assert_eq!(predictions.count.load(Ordering::SeqCst), ref_predictions);
    let msgs = messages(&lab.dir.join("sim_tiago"));
    let preds: Vec<&ForcePrediction> =
        msgs.iter().filter_map(|(_, m)| if let RunMessage::Prediction(p) = m { Some(p) } else { None }).collect();
    assert_eq!(preds.len() as u64, ref_predictions);
    assert!(preds.iter().all(|p| p.model_id == model_id && p.force_x.len() == 10));
    assert_eq!(msgs.iter().filter(|(_, m)| matches!(m, RunMessage::CmdVel(_))).count() as u64, ticks);
}

#[test]
fn the_ask_condition_in_lock_step_equals_the_in_process_run() {
    // The uncertain model leaves every decision point in doubt: the controller asks on
    // the wire, the lab's volunteer hears and answers, and the run repeats the
    // in-process one, requests and answers included.
    let lab = Lab::new("ask");
    let mut s = lab.sim("tiago", 1, "ask", &["--wait-for-predictor"]);
    let mut p = lab.serve_model(model_uncertain(), &[]);
    let mut c = lab.control("tiago", "ask");
    let (reference, _) = in_process_with(model_uncertain(), 1, "ask");
    assert!(s.wait(PATIENCE), "sim failed: see {}", lab.dir.display());
    c.interrupt();
    p.interrupt();
    assert!(reference.requests.made > 0, "the uncertain model made no request: {:?}", reference.requests);
    assert_eq!(reference.requests.made as u64, reference.node.requests);
    let r = lab.result("tiago");
    assert_same_run(&r, &reference, "ask: live vs in-process");
    let tally: pia_sim::RequestTally = serde_json::from_value(r["result"]["requests"].clone()).unwrap();
    assert_eq!(tally, reference.requests, "{r:#}");
    let ctl = json(&lab.dir.join("control_tiago.json"));
    for k in ["requests", "answered", "late_answers", "lapsed", "unneeded", "stray_replies"] {
        let want = serde_json::to_value(reference.node).unwrap()[k].clone();
        assert_eq!(ctl["node"][k], want, "{k}: {ctl:#}");
    }
    // Every request is recorded, well formed, with its id, and each answer names one.
    let msgs = messages(&lab.dir.join("sim_tiago"));
    let ids: Vec<u32> = msgs.iter().filter_map(|(_, m)| if let RunMessage::Request(q) = m { Some(q.id) } else { None }).collect();
    assert_eq!(ids, (1..=reference.requests.made).collect::<Vec<_>>());
    let replies = msgs.iter().filter(|(_, m)| matches!(m, RunMessage::Buttons(b) if b.in_reply_to != 0)).count() as u32;
    assert_eq!(replies, reference.requests.answered + reference.requests.late);
}

#[test]
fn killing_the_service_mid_run_leaves_the_force_model_in_charge() {
    let lab = Lab::secure("kill-serve");
    let mut s = lab.sim("tiago", 0, "predictor", &["--wait-for-predictor"]);
    let predictions = lab.watch(&lab.keys_of("tiago").keys.prediction).joined();
    let mut p = lab.serve(&[]);
    let mut c = lab.control("tiago", "predictor");
    // Predictions flow (the window is full), then the service dies.
    wait_until("five predictions", || predictions.count.load(Ordering::SeqCst) >= 5 || !s.alive());
    assert!(s.alive(), "the run ended before the service could be killed");
    p.kill9();
    assert!(s.wait(PATIENCE));
    c.interrupt();
    let r = lab.result("tiago");
    assert_eq!(r["result"]["outcome"], "goal", "{r:#}");
    let live = &r["live"];
    let ticks = live["ticks"].as_u64().unwrap();
    let n = live["predictions"].as_u64().unwrap();
    // The watcher saw five; a SIGKILL can land between the deliveries to the watcher and
    // to the lab (they are sent to one by one), so the lab may have one fewer.
    assert!(n >= 4 && n + 40 < ticks, "{n} predictions of {ticks} ticks");
    // The death was seen (liveliness), not waited out.
    assert_eq!(live["prediction_timeouts"], 0, "{r:#}");
    assert_eq!(live["command_timeouts"], 0, "{r:#}");
    let ctl = json(&lab.dir.join("control_tiago.json"));
    assert!(ctl["process"]["predictor_lost"].as_u64().unwrap() >= 1, "{ctl:#}");
    assert_eq!(ctl["process"]["lockstep_timeouts"], 0, "{ctl:#}");
    // Every tick after the loss ran on the force model alone.
    assert!(ctl["node"]["predictor_lost"].as_u64().unwrap() + n + 20 >= ticks, "{ctl:#}");
}

#[test]
fn a_tick_the_controller_answers_without_a_force_is_not_waited_for() {
    // Every scan lost: the controller stops on stale sensors each tick and publishes no
    // environment force, so the service owes no answer; the lab must not wait for one
    // (once it did, 5 s a tick, and the service forgot the robot meanwhile).
    let lab = Lab::secure("no-env");
    let cfg = lab.dir.join("blind.toml");
    std::fs::write(&cfg, "[episode.sensors]\nframe_drop = 1.0\n").unwrap();
    let args = ["--wait-for-predictor", "--config", cfg.to_str().unwrap(), "--timeout-s", "3", "--step-timeout-s", "5"];
    let mut s = lab.sim("tiago", 0, "predictor", &args);
    let mut p = lab.serve(&[]);
    let mut c = lab.control("tiago", "predictor");
    let started = std::time::Instant::now();
    assert!(s.wait(PATIENCE), "sim failed: see {}", lab.dir.display());
    c.interrupt();
    p.interrupt();
    let r = lab.result("tiago");
    assert_eq!(r["result"]["outcome"], "timeout", "{r:#}");
    let live = &r["live"];
    assert_eq!(live["prediction_timeouts"], 0, "{r:#}");
    assert_eq!(live["command_timeouts"], 0, "{r:#}");
    assert_eq!(live["prediction_answers"], 0, "{r:#}");
    assert!(live["ticks"].as_u64().unwrap() >= 30, "{r:#}");
    // 31 ticks at 5 s a wait would be minutes.
    assert!(started.elapsed() < Duration::from_secs(60), "{:?}", started.elapsed());
    let ctl = json(&lab.dir.join("control_tiago.json"));
    assert_eq!(ctl["process"]["lockstep_timeouts"], 0, "{ctl:#}");
    assert_eq!(ctl["node"]["stale_sensor"], ctl["node"]["ticks"], "{ctl:#}");
}

#[test]
fn stopping_the_controller_stops_the_robot_within_its_watchdog() {
    let lab = Lab::secure("kill-control");
    let odom = lab.watch(&lab.keys_of("tiago").keys.odom);
    let commands = lab.watch(&lab.keys_of("tiago").keys.cmd_vel);
    // Real time (× 4): the lab does not wait for anyone; its watchdog runs in simulated time.
    let mut s = lab.sim("tiago", 0, "baseline", &["--rate", "4", "--timeout-s", "14"]);
    let mut c = lab.control("tiago", "baseline");
    // Two seconds of commands, and the robot under way.
    wait_until("the robot moving", || {
        let b = odom.newest.lock().unwrap().clone();
        (commands.count.load(Ordering::SeqCst) >= 20 && Odometry::decode(&b).is_ok_and(|o| o.twist.twist.linear.x > 0.1))
            || !s.alive()
    });
    assert!(s.alive(), "the run ended before the controller could be killed");
    c.kill9();
    assert!(s.wait(PATIENCE));
    let r = lab.result("tiago");
    assert_eq!(r["result"]["outcome"], "timeout", "{r:#}");
    assert!(r["live"]["watchdog_ticks"].as_u64().unwrap() > 10);
    let msgs = messages(&lab.dir.join("sim_tiago"));
    let last_cmd = msgs.iter().filter(|(_, m)| matches!(m, RunMessage::CmdVel(_))).map(|(t, _)| *t).max().unwrap();
    let odom: Vec<(f64, f64, f64)> = msgs
        .iter()
        .filter_map(|(t, m)| match m {
            RunMessage::Odom(o) => Some(((*t as f64 - last_cmd as f64) * 1e-9, o.twist.twist.linear.x, o.twist.twist.angular.z)),
            _ => None,
        })
        .collect();
    // The lab saw the controller's liveliness go and stopped the base then, not at its watchdog.
    assert_eq!(r["live"]["controller_lost"], 1, "{r:#}");
    let lost_s = r["live"]["controller_lost_at_s"].as_f64().unwrap();
    assert!(lost_s - last_cmd as f64 * 1e-9 < 0.5, "stopped at {lost_s} s, last command at {} s", last_cmd as f64 * 1e-9);
    // Moving before the controller died, ...
    assert!(odom.iter().any(|&(dt, v, _)| dt < 0.0 && v.abs() > 0.1), "the robot never moved");
    // ... and at rest from the watchdog (0.5 s) plus the braking time on.
    let after: Vec<_> = odom.iter().filter(|(dt, _, _)| *dt > 0.5 + 1.0).collect();
    assert!(after.len() > 20, "the run went on after the controller died");
    assert!(after.iter().all(|(_, v, w)| v.abs() < 1e-3 && w.abs() < 1e-3), "{:?}", &after[..3]);
}

#[test]
fn a_disk_that_fills_mid_run_ends_the_episode_named_and_keeps_what_was_flushed() {
    let lab = Lab::new("disk-full");
    let commands = lab.watch(&lab.keys_of("tiago").keys.cmd_vel);
    // Lock-step: the 256 KiB the run file may take fill a few seconds into the run (a
    // whole run is ~1.4 MB), wherever the machine's speed puts them.
    let mut s = lab.sim_limited("tiago", 0, "baseline", &[], Some(256));
    let mut c = lab.control("tiago", "baseline");
    let (reference, _) = in_process(0, "baseline");
    assert!(!s.wait(PATIENCE), "the run succeeded past its file's limit: see {}", lab.dir.display());
    c.interrupt();
    let log = std::fs::read_to_string(lab.dir.join("sim_tiago.log")).unwrap();
    // Named: the file, when the recording stopped, why.
    let at = log.split("the recording stopped at t = ").nth(1).unwrap_or_else(|| panic!("unnamed: {log}"));
    let t_stop: f64 = at.split(' ').next().unwrap().parse().unwrap();
    assert!(log.contains(".mcap") && log.contains("File too large"), "{log}");
    assert!(t_stop > 0.5 && t_stop < reference.duration_s - 2.0, "stopped at {t_stop} s of {} s", reference.duration_s);
    assert!(!lab.dir.join("sim_tiago/result.json").exists(), "a result was written for an unrecorded run");
    // The episode ended there: the controller was asked for no tick after it (one tick of slack: the
    // failing write may be the tick's last message).
    let ticks_at_stop = (t_stop / 0.1).round() as u64;
    let commanded = commands.count.load(Ordering::SeqCst);
    assert!(commanded <= ticks_at_stop + 2, "{commanded} commands, the recording stopped at tick {ticks_at_stop}");
    // The file keeps every complete chunk: the messages before the stop, in order, none after it.
    let mcap = std::fs::read_dir(lab.dir.join("sim_tiago")).unwrap().map(|e| e.unwrap().path()).next().unwrap();
    let reader = pia_recordings::RunReader::open(&mcap).unwrap();
    let kept: Vec<u64> = reader.messages(&pia_msgs::Topics::default()).map_while(Result::ok).map(|m| m.log_time_ns).collect();
    assert!(kept.len() > 100, "{} messages kept", kept.len());
    assert!(kept.windows(2).all(|w| w[0] <= w[1]) && (*kept.last().unwrap() as f64) * 1e-9 <= t_stop + 1e-6);
}

fn nan_wrench() -> WrenchStamped {
    let mut w = WrenchStamped {
        header: Header::new(Time::new(1, 0), "wrist"),
        wrench: Wrench { force: pia_msgs::Vector3::new(f64::NAN, 0.0, 0.0), torque: pia_msgs::Vector3::new(0.0, 0.0, 0.0) },
    };
    w.wrench.force.y = f64::INFINITY;
    w
}

/// Says hello on `robot`'s sync key until the controller and a predictor have answered
/// this very hello: every subscription of both has then reached the test's session,
/// and every message the test sent before it has reached them.
fn handshake(lab: &Lab, robot: &str, seq: &mut u64) {
    let keys = lab.keys_of(robot);
    let seen = Arc::new(Mutex::new(std::collections::BTreeSet::new()));
    let s2 = seen.clone();
    let _sub = lab
        .session()
        .declare_subscriber(keys.sync_ack.clone())
        .callback(move |s| {
            if let Ok(a) = pia_live::lockstep::decode::<pia_live::SyncAck>(&s.payload().to_bytes(), "ack") {
                s2.lock().unwrap().insert((a.seq, a.role == pia_live::PeerRole::Controller));
            }
        })
        .wait()
        .unwrap();
    let start = Instant::now();
    loop {
        *seq += 1;
        let hello = pia_live::SyncHello { seq: *seq, pacing: pia_live::Pacing::Realtime, rate: 1.0, run: "garbage-test".into() };
        lab.session().put(&keys.sync, pia_live::lockstep::encode(&hello).unwrap()).wait().unwrap();
        std::thread::sleep(Duration::from_millis(20));
        let s = seen.lock().unwrap();
        if s.contains(&(*seq, true)) && s.contains(&(*seq, false)) {
            break;
        }
        assert!(start.elapsed() < PATIENCE, "no answer to hello {seq}: {:?}", *s);
    }
}

#[test]
fn garbage_and_nan_on_every_key_are_counted_and_survived() {
    let lab = Lab::new("garbage");
    let mut p = lab.serve(&["--robot", "tiago"]);
    let mut c = lab.control("tiago", "both");
    let mut seq = 0;
    handshake(&lab, "tiago", &mut seq);
    let keys = lab.keys_of("tiago");
    let k = &keys.keys;
    let put = |key: &str, bytes: Vec<u8>| lab.session().put(key, bytes).wait().unwrap();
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
    // A wrong schema: a clock on the scan key.
    let clock_on_scan = Clock { clock: Time::new(3, 0) }.encode().unwrap();
    put(&k.scan, clock_on_scan.clone());
    // Both have handled everything above once they answer the next hello (one link each, in order).
    handshake(&lab, "tiago", &mut seq);
    assert!(p.alive() && c.alive(), "a process died on bad input");
    // The queryable: a whole window gives a prediction, a malformed one an error reply.
    let frames: Vec<Value> = (0..20)
        .map(|k| serde_json::json!({ "occupied": [k * 100 + 50, 5050], "scalars": [1.0, 0.5, 0.2, 0.0, 0.3, 0.0, 4.0, 0.1, 2.0, 3.0, 1.0, 0.0] }))
        .collect();
    let ask = |body: Vec<u8>| {
        let replies =
            lab.session().get(pia_live::PREDICT_QUERY_KEY).payload(body).timeout(Duration::from_secs(60)).wait().unwrap();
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
    // A query past the size limit is refused without being read.
    let huge = ask(vec![b' '; pia_live::MAX_QUERY_BYTES + 1]).unwrap_err();
    assert!(huge.contains("over the") && huge.contains("refused unread"), "{huge}");
    p.interrupt();
    c.interrupt();
    // Exactly the payloads that do not decode as their key's type are counted as such.
    let fails = |key: &str, b: &[u8]| -> bool {
        match key {
            x if x == k.scan => LaserScan::decode(b).is_err(),
            x if x == k.wrist_ft || x == k.env_force => WrenchStamped::decode(b).is_err(),
            x if x == k.odom => Odometry::decode(b).is_err(),
            x if x == k.goal || x == k.human_pose => PoseStamped::decode(b).is_err(),
            x if x == k.buttons => ButtonCommand::decode(b).is_err(),
            x if x == k.prediction => ForcePrediction::decode(b).is_err(),
            x if x == keys.clock => Clock::decode(b).is_err(),
            _ => unreachable!(),
        }
    };
    let bad_on = |subscribed: &[&String]| -> u64 {
        let mut n = 0;
        for key in subscribed {
            n += garbage.iter().filter(|g| fails(key, g)).count() as u64;
        }
        n + u64::from(subscribed.contains(&&k.scan) && fails(&k.scan, &clock_on_scan))
    };
    let served = json(&lab.dir.join("serve.json"));
    let service_keys = [&k.scan, &k.wrist_ft, &k.odom, &k.env_force, &k.goal, &keys.clock];
    assert_eq!(served["bad_cdr"].as_u64().unwrap(), bad_on(&service_keys), "{served:#}");
    // NaN scan angle, wrist, odometry, environment force and goal.
    assert!(served["non_finite"].as_u64().unwrap() >= 5, "{served:#}");
    assert_eq!(served["frames"], 0);
    let ctl = json(&lab.dir.join("control_tiago.json"));
    let control_keys = [&k.scan, &k.wrist_ft, &k.odom, &k.buttons, &k.prediction, &k.human_pose, &keys.clock];
    assert_eq!(ctl["process"]["bad_cdr"].as_u64().unwrap(), bad_on(&control_keys), "{ctl:#}");
    // NaN scan, wrist, odometry, prediction; the unknown button.
    assert!(ctl["process"]["refused"].as_u64().unwrap() >= 5, "{ctl:#}");
}

#[test]
fn two_robots_served_by_one_service_get_their_own_predictions() {
    let lab = Lab::new("two");
    let mut sa = lab.sim("a", 0, "predictor", &["--wait-for-predictor"]);
    let mut sb = lab.sim("b", 1, "predictor", &["--wait-for-predictor"]);
    let mut p = lab.serve(&[]);
    let mut ca = lab.control("a", "predictor");
    let mut cb = lab.control("b", "predictor");
    let (ref_a, np_a) = in_process(0, "predictor");
    let (ref_b, np_b) = in_process(1, "predictor");
    assert!(sa.wait(PATIENCE));
    assert!(sb.wait(PATIENCE));
    ca.interrupt();
    cb.interrupt();
    p.interrupt();
    // Each robot's run is the in-process run of its own volunteer: no crosstalk.
    assert_same_run(&lab.result("a"), &ref_a, "robot a");
    assert_same_run(&lab.result("b"), &ref_b, "robot b");
    assert_eq!(lab.result("a")["live"]["predictions"].as_u64().unwrap(), np_a);
    assert_eq!(lab.result("b")["live"]["predictions"].as_u64().unwrap(), np_b);
    let preds = |robot: &str| {
        messages(&lab.dir.join(format!("sim_{robot}")))
            .into_iter()
            .filter_map(|(_, m)| if let RunMessage::Prediction(p) = m { Some(p) } else { None })
            .collect::<Vec<_>>()
    };
    let (a, b) = (preds("a"), preds("b"));
    // Same tick stamps, different people: different predictions.
    let pa0 = a.iter().find(|p| p.header.stamp == Time::new(5, 0)).expect("a's prediction at 5 s");
    let pb0 = b.iter().find(|p| p.header.stamp == Time::new(5, 0)).expect("b's prediction at 5 s");
    assert_ne!(pa0.force_x, pb0.force_x);
    let served = json(&lab.dir.join("serve.json"));
    assert_eq!(served["predictions"].as_u64().unwrap(), np_a + np_b, "{served:#}");
}

/// A robot's lab that starts long after the service, and one that comes back under the
/// same name after its first run: both are discovered and served from their first tick.
#[test]
fn a_robot_that_appears_late_or_comes_back_is_served_from_its_first_tick() {
    // On the secure wire the lab is the router: the service waits, connecting, until the
    // first lab is up, and reconnects when the second one is.
    let lab = Lab::secure_for("late", "late");
    let mut p = lab.serve(&[]);
    std::thread::sleep(Duration::from_secs(2));
    let (reference, np) = in_process(0, "predictor");
    for round in 0..2 {
        let mut c = lab.control("late", "predictor");
        let mut s = lab.sim("late", 0, "predictor", &["--wait-for-predictor"]);
        assert!(s.wait(PATIENCE), "round {round}");
        c.interrupt();
        let r = lab.result("late");
        assert_same_run(&r, &reference, &format!("round {round}"));
        assert_eq!(r["live"]["predictions"].as_u64().unwrap(), np, "round {round}");
    }
    p.interrupt();
    let served = json(&lab.dir.join("serve.json"));
    assert_eq!(served["predictions"].as_u64().unwrap(), 2 * np, "{served:#}");
    assert_eq!(served["out_of_order"], 0, "{served:#}");
}

#[test]
fn on_the_secure_wire_a_peer_with_the_predictors_identity_changes_nothing() {
    let lab = Lab::secure("secure");
    let mut s = lab.sim("tiago", 0, "predictor", &["--wait-for-predictor"]);
    // A connected peer holding the predictor's identity (it may publish predictions)
    // drives the base at twice the controller's limits at 200 Hz, presses buttons,
    // forges diagnostics and declares a controller's token — from before the run
    // starts (the lab waits for the service and the controller) to its end.
    let rogue = lab.open_as("serve");
    let (stop, sent) = (Arc::new(std::sync::atomic::AtomicBool::new(false)), Arc::new(AtomicU64::new(0)));
    let (stop2, sent2) = (stop.clone(), sent.clone());
    let k = lab.keys_of("tiago").keys;
    // And at every tick: a forged command the moment the lab's scan arrives (when the
    // controller computes its own), counted exactly.
    let per_tick = Arc::new(AtomicU64::new(0));
    let _answer = {
        let (per_tick, sender, cmd) = (per_tick.clone(), rogue.clone(), k.cmd_vel.clone());
        let mut fast = pia_msgs::Twist::default();
        (fast.linear.x, fast.angular.z) = (1.0, 1.0);
        let fast = fast.encode().unwrap();
        rogue
            .declare_subscriber(k.scan.clone())
            .callback(move |_| {
                if sender.put(&cmd, fast.clone()).wait().is_ok() {
                    per_tick.fetch_add(1, Ordering::SeqCst);
                }
            })
            .wait()
            .unwrap()
    };
    let forger = std::thread::spawn(move || {
        let _token = rogue.liveliness().declare_token("pia/controller/tiago/rogue").wait().unwrap();
        let mut fast = pia_msgs::Twist::default();
        (fast.linear.x, fast.angular.z) = (1.0, 1.0);
        let fast = fast.encode().unwrap();
        let press = ButtonCommand { command: ButtonCommand::NOT_THIS_PATH, source: "rogue".into(), ..Default::default() };
        let press = press.encode().unwrap();
        while !stop2.load(Ordering::SeqCst) {
            let n = sent2.fetch_add(1, Ordering::SeqCst);
            rogue.put(&k.cmd_vel, fast.clone()).wait().unwrap();
            if n.is_multiple_of(20) {
                rogue.put(&k.buttons, press.clone()).wait().unwrap();
                rogue.put(&k.diagnostics, b"forged".to_vec()).wait().unwrap();
            }
            std::thread::sleep(Duration::from_millis(5));
        }
    });
    wait_until("the rogue under way", || sent.load(Ordering::SeqCst) >= 20);
    let mut p = lab.serve(&[]);
    let mut c = lab.control("tiago", "predictor");
    let before = sent.load(Ordering::SeqCst);
    let (reference, ref_predictions) = in_process(0, "predictor");
    assert!(s.wait(PATIENCE), "sim failed: see {}", lab.dir.display());
    let during = sent.load(Ordering::SeqCst) - before;
    stop.store(true, Ordering::SeqCst);
    forger.join().unwrap();
    c.interrupt();
    p.interrupt();
    // The rogue was still sending once the run was under way (a count of its timed loop
    // would be the scheduler's: 99 in one clean-clone CI run, ~400 in another).
    assert!(during > 0, "the rogue sent nothing during the run");
    let r = lab.result("tiago");
    let ticks = r["live"]["ticks"].as_u64().unwrap();
    assert!(per_tick.load(Ordering::SeqCst) >= ticks, "forged {} answers to {ticks} ticks", per_tick.load(Ordering::SeqCst));
    // Nothing forged got in: the run is the in-process run of the same seed, measure for
    // measure, with one command per tick, every one the controller's; the lab saw one
    // controller, decoded every diagnostic it recorded, waited out nothing, and holds
    // exactly the predictions the service made.
    assert_same_run(&r, &reference, "secure run with a rogue");
    let live = &r["live"];
    assert_eq!(live["commands"], live["ticks"], "{r:#}");
    for k in ["bad_commands", "bad_protocol", "commands_refused_two_controllers", "command_timeouts", "prediction_timeouts"] {
        assert_eq!(live[k], 0, "{k}: {r:#}");
    }
    assert_eq!(live["controllers_max"], 1, "the forged controller token was seen: {r:#}");
    assert!(ref_predictions > 50);
    assert_eq!(live["predictions"].as_u64().unwrap(), ref_predictions, "{r:#}");
    let served = json(&lab.dir.join("serve.json"));
    assert_eq!(served["predictions"].as_u64().unwrap(), ref_predictions, "{served:#}");
    let msgs = messages(&lab.dir.join("sim_tiago"));
    let fastest = msgs
        .iter()
        .filter_map(|(_, m)| if let RunMessage::CmdVel(t) = m { Some(t.linear.x.abs()) } else { None })
        .fold(0.0, f64::max);
    assert!(fastest < 1.0, "a command at {fastest} m/s was followed");
}

#[test]
fn a_second_controller_for_one_robot_stops_the_base() {
    // Both hold the control identity: the secure wire lets either command, the lab
    // must notice there are two.
    let lab = Lab::secure("two-controllers");
    // Real time (lock-step would finish before a second process is up).
    let mut s = lab.sim("tiago", 0, "baseline", &["--rate", "1", "--timeout-s", "12"]);
    let clock = lab.watch(&lab.keys_of("tiago").clock);
    let mut c1 = lab.control("tiago", "baseline");
    wait_until("the run to start", || clock.count.load(Ordering::SeqCst) > 5);
    let mut c2 = lab.control_named("control_second", "tiago", "baseline", &lab.dir.join("control_second.json"));
    assert!(s.wait(PATIENCE), "sim failed: see {}", lab.dir.display());
    c1.interrupt();
    c2.interrupt();
    let r = lab.result("tiago");
    let live = &r["live"];
    assert_eq!(live["controllers_max"], 2, "{r:#}");
    assert!(live["two_controllers_at_s"].as_f64().is_some(), "{r:#}");
    assert!(live["commands_refused_two_controllers"].as_u64().unwrap() > 0, "{r:#}");
    // From a moment after the second appeared, the base did not move.
    let from_ns = ((live["two_controllers_at_s"].as_f64().unwrap() + 0.5) * 1e9) as u64;
    let xs: Vec<f64> = messages(&lab.dir.join("sim_tiago"))
        .iter()
        .filter(|(t, _)| *t >= from_ns)
        .filter_map(|(_, m)| if let RunMessage::RobotPose(p) = m { Some(p.pose.position.x) } else { None })
        .collect();
    assert!(xs.len() > 10, "{} poses after the second controller", xs.len());
    let moved = xs.iter().fold(0.0f64, |m, x| m.max((x - xs[0]).abs()));
    assert!(moved < 0.01, "the base moved {moved} m with two controllers");
}

/// A lab or controller for a robot the secure folder does not cover would be denied every
/// key it puts and go nowhere, silently: both refuse to start, and say how to add it.
#[test]
fn a_robot_the_secure_folder_does_not_cover_is_refused_with_the_fix() {
    let lab = Lab::secure("not-covered");
    let (robot_cfg, control_cfg) = (lab.wire("robot"), lab.wire("control"));
    let out = lab.dir.join("sim_nobody");
    let sim = ["sim", "--live", "--robot", "nobody", "--scenario", "6", "--out", out.to_str().unwrap()];
    let control = ["control", "--robot", "nobody", "--scenario", "6", "--sim-time"];
    for (what, args, wire) in [("sim", &sim[..], &robot_cfg), ("control", &control[..], &control_cfg)] {
        let o = Command::new(PIA).args(args).args(wire).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success(), "{what} started for a robot the rules do not cover");
        assert!(err.contains("not \"nobody\"") && err.contains("--robot nobody"), "{what}: {err}");
    }
}

/// Invented predictor names cannot grow the lab's memory: a peer holding the predictor's
/// identity declares 100 service tokens; the lab tracks 64, counts the rest refused, and
/// the run goes on.
#[test]
fn invented_predictor_tokens_are_bounded() {
    let lab = Lab::secure("tokens");
    let mut s = lab.sim("tiago", 0, "baseline", &["--timeout-s", "3"]);
    let rogue = lab.open_as("serve");
    let tokens: Vec<_> =
        (0..100).map(|i| rogue.liveliness().declare_token(format!("pia/predictor/invented{i}")).wait().unwrap()).collect();
    let mut c = lab.control("tiago", "baseline");
    assert!(s.wait(PATIENCE), "sim failed: see {}", lab.dir.display());
    c.interrupt();
    drop(tokens);
    let r = lab.result("tiago");
    let live = &r["live"];
    assert_eq!(live["names_refused"].as_u64().unwrap(), 100 - pia_live::sim::MAX_PREDICTOR_NAMES as u64, "{r:#}");
    assert_eq!(live["controllers_max"], 1, "{r:#}");
    assert!(live["ticks"].as_u64().unwrap() >= 30, "{r:#}");
}

/// A rate of online calibration that is not a number ≥ 0 is refused before anything
/// starts, with the flag named.
#[test]
fn a_bad_adaptation_rate_is_refused() {
    for bad in ["-0.1", "NaN", "inf"] {
        let flag = format!("--adaptation-rate={bad}");
        let o = Command::new(PIA).args(["serve", "--model", "no-such-model", &flag]).output().unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains("--adaptation-rate"), "{bad}: {err}");
    }
}
