//! The service builds exactly the frames the training windows hold, from the
//! same messages arriving one by one as CDR payloads; bad input is counted.

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use burn::tensor::Device;
use pia_dataset::{WindowConfig, WindowSet};
use pia_inference::{InputError, InputKind, Service, ServiceConfig};
use pia_model::{Artifact, CnnLstmConfig};
use pia_msgs::{RosMessage, RunMessage, Topics, WrenchStamped};
use pia_recordings::{Recorder, RecorderOptions, RunMetadata};
use pia_sim::{Condition, EpisodeOptions, RunCondition, RunId, Scenario, cohort};

fn service(cells: usize, window: WindowConfig) -> Service {
    let device = Device::flex();
    device.seed(3);
    let artifact = Artifact::untrained(CnnLstmConfig::new().with_map_cells(cells), "t", pia_dataset::LAYOUT_VERSION, &device);
    Service::new(artifact, window, ServiceConfig::default()).unwrap()
}

fn kind(m: &RunMessage) -> Option<InputKind> {
    Some(match m {
        RunMessage::Scan(_) => InputKind::Scan,
        RunMessage::WristFt(_) => InputKind::WristFt,
        RunMessage::Odom(_) => InputKind::Odom,
        RunMessage::EnvForce(_) => InputKind::EnvForce,
        RunMessage::Goal(_) => InputKind::Goal,
        _ => return None,
    })
}

#[test]
fn service_frames_equal_the_training_windows_frames() {
    // One recorded run of scenario 6.
    let messages = run_messages();
    let dir = tempfile::tempdir().unwrap();
    let (set, cfg) = windows_of(&messages, dir.path());
    assert!(set.len() > 50, "{} windows", set.len());

    // The same messages, one by one, as the service receives them.
    let mut svc = service(cfg.map_cells, cfg.clone());
    let mut frames = Vec::new();
    for (_, m) in &messages {
        let Some(k) = kind(m) else { continue };
        // A tick still waiting when the next one's force comes (its scan was lost) is
        // assembled first, as the serving loop's flush does: one frame per call here.
        if k == InputKind::EnvForce && !svc.flush_pending(std::time::Duration::ZERO).is_empty() {
            frames.push(svc.newest_frame("r").unwrap().clone());
        }
        if svc.on_payload("r", k, &m.encode().unwrap()).unwrap() {
            frames.push(svc.newest_frame("r").unwrap().clone());
        }
    }
    let c = svc.counters();
    assert_eq!((c.bad_cdr, c.non_finite, c.out_of_order), (0, 0, 0), "{c:?}");
    assert!(frames.len() as u64 >= set.runs()[0].frames - 1, "{} frames vs {}", frames.len(), set.runs()[0].frames);

    // Every window's 20 frames are 20 consecutive service frames, bit for bit.
    for w in 0..set.len() {
        let scalars = set.raw_past_scalars(w).unwrap();
        let start = frames.iter().position(|f| f.scalars == scalars[0]).unwrap_or_else(|| panic!("window {w}'s first frame"));
        for (k, s) in scalars.iter().enumerate() {
            let f = &frames[start + k];
            assert_eq!(&f.scalars, s, "window {w} frame {k}");
            assert_eq!(f.occupied_cells(), set.occupied_cells(w, k).unwrap(), "window {w} frame {k} grid");
        }
    }
    // And the service predicts once the window is full.
    assert!(svc.ready("r"));
    let p = svc.predict(&["r".to_string()]).unwrap();
    assert_eq!(p.len(), 1);
    assert_eq!(p[0].1.force_x.len(), 10);
    assert!(p[0].1.inference_time_ms > 0.0);
}

#[test]
fn a_lost_force_odometry_or_wrist_message_is_held_as_the_windows_hold_it() {
    let mut messages = run_messages();
    // Lose one tick's environment force (the tick's trigger: it never closes), later an
    // odometry message, later a wrist reading, later two forces in a row (the repair limit).
    let env_ticks: Vec<u64> = messages.iter().filter(|(_, m)| matches!(m, RunMessage::EnvForce(_))).map(|(t, _)| *t).collect();
    let lose = |n: usize| env_ticks[n];
    let (env_at, odom_at, wrist_at, twice) = (lose(40), lose(75), lose(110), [lose(150), lose(151)]);
    messages.retain(|(t, m)| match m {
        RunMessage::EnvForce(_) => *t != env_at && !twice.contains(t),
        RunMessage::Odom(_) => *t != odom_at,
        RunMessage::WristFt(_) => *t != wrist_at,
        _ => true,
    });
    let dir = tempfile::tempdir().unwrap();
    let (set, cfg) = windows_of(&messages, dir.path());
    assert!(set.counts().repaired > 0, "the windows hold the lost messages");

    // The service, message by message; its prediction after every tick.
    let mut svc = service(cfg.map_cells, cfg.clone());
    let mut served: Vec<Vec<f32>> = Vec::new();
    let mut predict = |svc: &mut Service| {
        if svc.ready("r") {
            served.push(svc.predict(&["r".to_string()]).unwrap()[0].1.force_x.clone());
        }
    };
    for (_, m) in &messages {
        let Some(k) = kind(m) else { continue };
        if k == InputKind::EnvForce && !svc.flush_pending(std::time::Duration::ZERO).is_empty() {
            predict(&mut svc);
        }
        if svc.on_payload("r", k, &m.encode().unwrap()).unwrap() {
            predict(&mut svc);
        }
    }
    let c = svc.counters();
    assert_eq!(c.gaps, 0, "no loss restarted the window: {c:?}");
    assert!(c.repaired >= 5, "{c:?}");
    // Every training window, repaired frames included, is a window the service predicted
    // from: the same prediction, bit for bit. (But those that end at a tick whose force
    // was lost: that tick is filled in only when the next one closes, and predicted then.)
    let dt = cfg.dt_ns();
    let mut compared = 0;
    for w in 0..set.len() {
        let end = (u64::from(set.window(w).unwrap().first_frame) + cfg.past as u64 - 1) * dt;
        if [env_at, twice[0], twice[1]].iter().any(|&t| t.abs_diff(end) < dt / 2) {
            continue;
        }
        compared += 1;
        let scalars = set.raw_past_scalars(w).unwrap();
        let frames: Vec<pia_inference::WindowFrame> = scalars
            .iter()
            .enumerate()
            .map(|(k, s)| pia_inference::WindowFrame {
                occupied: set.occupied_cells(w, k).unwrap(),
                scalars: *s,
                inputs: Vec::new(),
            })
            .collect();
        let want = svc.predict_window(&frames).unwrap().force_x;
        assert!(served.contains(&want), "window {w} of {}: no served prediction matches", set.len());
    }
    assert!(compared + 3 >= set.len() && compared > 100, "{compared} of {}", set.len());
}

#[test]
fn bad_payloads_are_counted_and_refused_without_touching_the_window() {
    let mut svc = service(20, WindowConfig { map_cells: 20, ..WindowConfig::default() });
    assert!(matches!(svc.on_payload("r", InputKind::Scan, b"garbage"), Err(InputError::BadCdr { .. })));
    let mut w = WrenchStamped::default();
    w.header.stamp = pia_msgs::Time::new(1, 0);
    w.wrench.force.x = f64::NAN;
    assert!(matches!(svc.on_payload("r", InputKind::WristFt, &w.encode().unwrap()), Err(InputError::NonFinite { .. })));
    w.wrench.force.x = 1.0;
    assert_eq!(svc.on_payload("r", InputKind::WristFt, &w.encode().unwrap()), Ok(false));
    // The same stamp again is out of order.
    assert!(matches!(svc.on_payload("r", InputKind::WristFt, &w.encode().unwrap()), Err(InputError::OutOfOrder { .. })));
    // An environment force with no odometry: the tick waits, then (flushed) is a gap.
    assert_eq!(svc.on_payload("r", InputKind::EnvForce, &w.encode().unwrap()), Ok(false));
    assert!(svc.has_pending());
    assert!(svc.flush_pending(std::time::Duration::ZERO).is_empty());
    let c = svc.counters();
    assert_eq!((c.received, c.bad_cdr, c.non_finite, c.out_of_order, c.gaps, c.frames), (5, 1, 1, 1, 1, 0), "{c:?}");
    // A model trained on other grids is refused.
    let device = Device::flex();
    let config = CnnLstmConfig::new().with_map_cells(20);
    let artifact = Artifact::untrained(config, "t", 1, &device);
    let e = Service::new(artifact, WindowConfig::default(), ServiceConfig::default()).unwrap_err();
    assert!(e.to_string().contains("20 × 20"), "{e}");
    // So is a window of other lengths or another period than the contract's.
    for window in [
        WindowConfig { past: 30, ..WindowConfig::default() },
        WindowConfig { future: 5, ..WindowConfig::default() },
        WindowConfig { dt_s: 0.05, max_skew_s: 0.025, ..WindowConfig::default() },
    ] {
        let artifact = Artifact::untrained(CnnLstmConfig::new(), "t", 1, &device);
        let e = Service::new(artifact, window, ServiceConfig::default()).unwrap_err();
        assert!(e.to_string().contains("the model reads 20 past frames and predicts 10"), "{e}");
    }
    // And a rate of online calibration that is not a number ≥ 0.
    for rate in [-0.1, f64::NAN, f64::INFINITY] {
        let artifact = Artifact::untrained(CnnLstmConfig::new(), "t", 1, &device);
        let cfg = ServiceConfig { covariance_adaptation_rate: rate, ..ServiceConfig::default() };
        let e = Service::new(artifact, WindowConfig::default(), cfg).unwrap_err();
        assert!(e.to_string().contains("covariance_adaptation_rate"), "{rate}: {e}");
    }
}

#[test]
fn a_robot_that_goes_quiet_is_forgotten() {
    let window = WindowConfig { map_cells: 20, ..WindowConfig::default() };
    let device = Device::flex();
    let artifact = Artifact::untrained(CnnLstmConfig::new().with_map_cells(20), "t", 1, &device);
    let cfg = ServiceConfig { quiet_timeout_s: 0.05, lockstep_quiet_timeout_s: 0.5, ..ServiceConfig::default() };
    let mut svc = Service::new(artifact, window, cfg).unwrap();
    // A lock-step robot whose lab holds a tick (a peer hangs) is kept longer.
    svc.begin_run("held", "run", true).unwrap();
    let mut w = WrenchStamped::default();
    for (robot, sec) in [("quiet", 1), ("busy", 1), ("held", 1)] {
        w.header.stamp = pia_msgs::Time::new(sec, 0);
        svc.on_payload(robot, InputKind::WristFt, &w.encode().unwrap()).unwrap();
    }
    std::thread::sleep(std::time::Duration::from_millis(80));
    w.header.stamp = pia_msgs::Time::new(2, 0);
    svc.on_payload("busy", InputKind::WristFt, &w.encode().unwrap()).unwrap();
    assert_eq!(svc.forget_quiet(), vec!["quiet".to_string()]);
    assert_eq!(svc.robots(), vec!["busy".to_string(), "held".to_string()]);
    assert!(svc.is_lockstep("held"));
    assert_eq!(svc.counters().forgotten, 1);
    // ... but not for ever.
    std::thread::sleep(std::time::Duration::from_millis(500));
    w.header.stamp = pia_msgs::Time::new(3, 0);
    svc.on_payload("busy", InputKind::WristFt, &w.encode().unwrap()).unwrap();
    assert_eq!(svc.forget_quiet(), vec!["held".to_string()]);
    assert_eq!(svc.counters().forgotten, 2);
}

/// `messages` recorded as one run (`dir/run.mcap`) and built into windows, all in one split.
fn windows_of(messages: &[(u64, RunMessage)], dir: &std::path::Path) -> (WindowSet, WindowConfig) {
    windows_with(messages, dir, Vec::new())
}

/// [`windows_of`] with the optional `inputs`.
pub(crate) fn windows_with(
    messages: &[(u64, RunMessage)],
    dir: &std::path::Path,
    inputs: Vec<pia_dataset::InputGroup>,
) -> (WindowSet, WindowConfig) {
    let path = dir.join("run.mcap");
    let topics = Topics::default();
    let meta = RunMetadata {
        scenario: "6".into(),
        volunteer: "v".into(),
        condition: "baseline".into(),
        seed: 11,
        extra: Default::default(),
    };
    let mut rec = Recorder::create(&path, &meta, RecorderOptions::for_topics(&topics)).unwrap();
    for (t, m) in messages {
        rec.write_run(&topics, *t, m).unwrap();
    }
    rec.finish().unwrap();
    let cfg = WindowConfig { train_fraction: 1.0, val_fraction: 0.0, test_fraction: 0.0, inputs, ..WindowConfig::default() };
    (WindowSet::build_from_runs(&[&path], &cfg).unwrap(), cfg)
}

/// One recorded run of scenario 6: every message with its log time.
pub(crate) fn run_messages() -> Vec<(u64, RunMessage)> {
    let scn = Scenario::load("6").unwrap();
    let v = &cohort(1, 5, &Default::default()).unwrap()[0];
    let cond = RunCondition::resolve(Condition::Baseline, &scn);
    let id = RunId { volunteer: v.id.clone(), condition: "baseline".into(), seed: 11 };
    let mut messages = Vec::new();
    pia_sim::run_episode(&scn, v, &cond, &id, &EpisodeOptions::default(), None, &mut |t, m| messages.push((t, m))).unwrap();
    messages
}

/// A frame's content as the model saw it.
fn frame_of(svc: &Service) -> (u64, Vec<f32>, Vec<u8>) {
    let f = svc.newest_frame("r").unwrap();
    (f.stamp_ns, f.scalars.to_vec(), f.packed.clone())
}

#[test]
fn a_lock_step_robot_closes_each_tick_on_its_clock_without_waiting_on_wall_time() {
    let mut messages = run_messages();
    // Lose one tick's scan, as the LiDAR does now and then.
    let lost_at = messages.iter().filter(|(_, m)| matches!(m, RunMessage::Scan(_))).nth(40).unwrap().0;
    messages.retain(|(t, m)| !(matches!(m, RunMessage::Scan(_)) && *t == lost_at));
    let cfg = WindowConfig::default();

    // The in-process order: a tick's messages, then (at its command) the flush.
    let mut reference = service(cfg.map_cells, cfg.clone());
    let mut want = Vec::new();
    for (_, m) in &messages {
        if matches!(m, RunMessage::CmdVel(_)) {
            if !reference.flush_pending(std::time::Duration::ZERO).is_empty() {
                want.push(frame_of(&reference));
            }
            continue;
        }
        let Some(k) = kind(m) else { continue };
        if reference.on_payload("r", k, &m.encode().unwrap()).unwrap() {
            want.push(frame_of(&reference));
        }
    }

    // The wire's lock-step order: the lab's sensors and clock, then the controller's
    // environment force and goal, and never a wall-time flush.
    let mut svc = service(cfg.map_cells, cfg.clone());
    svc.begin_run("r", "run-1", true).unwrap();
    let mut got = Vec::new();
    let mut ticks = 0;
    let mut groups: Vec<(u64, Vec<&RunMessage>)> = Vec::new();
    for (t, m) in &messages {
        match groups.last_mut() {
            Some((gt, g)) if gt == t => g.push(m),
            _ => groups.push((*t, vec![m])),
        }
    }
    for (t, group) in &groups {
        let (lab, controller): (Vec<&RunMessage>, Vec<&RunMessage>) =
            group.iter().copied().partition(|m| matches!(m, RunMessage::Scan(_) | RunMessage::WristFt(_) | RunMessage::Odom(_)));
        for m in lab {
            assert!(!svc.on_payload("r", kind(m).unwrap(), &m.encode().unwrap()).unwrap());
        }
        let clock = pia_msgs::Clock { clock: pia_msgs::Time::from_nanos(*t).unwrap() };
        if svc.on_payload("r", InputKind::Clock, &clock.encode().unwrap()).unwrap() {
            got.push(frame_of(&svc));
        }
        for m in controller {
            let Some(k) = kind(m) else { continue };
            ticks += u64::from(k == InputKind::EnvForce);
            if svc.on_payload("r", k, &m.encode().unwrap()).unwrap() {
                got.push(frame_of(&svc));
            }
        }
        assert!(!svc.has_pending(), "a lock-step tick never waits on wall time");
    }
    assert_eq!(got.len(), want.len());
    assert!(got == want, "the same frames, bit for bit");
    let c = svc.counters();
    // The scan removed here and any the LiDAR lost by itself (ticks with a force but no scan).
    let lost = groups
        .iter()
        .filter(|(_, g)| {
            g.iter().any(|m| matches!(m, RunMessage::EnvForce(_))) && !g.iter().any(|m| matches!(m, RunMessage::Scan(_)))
        })
        .count() as u64;
    assert!(lost >= 1);
    assert_eq!((c.repaired, c.gaps, c.out_of_order, c.bad_cdr), (lost, 0, 0, 0), "{c:?}");
    // Every tick is answered exactly once, each with its frame.
    let resolved = svc.take_resolved();
    assert_eq!(resolved.len() as u64, ticks);
    assert!(resolved.iter().all(|r| r.frame && r.robot == "r" && r.reason.is_none()));
    assert!(resolved.windows(2).all(|w| w[1].stamp_ns == w[0].stamp_ns + 100_000_000));
    assert!(svc.take_resolved().is_empty());

    // A new run under the same name starts afresh: its stamps from 0 are not "out of order".
    svc.begin_run("r", "run-1", true).unwrap();
    assert_eq!(svc.counters().runs_restarted, 0, "the same run again is no restart");
    svc.begin_run("r", "run-2", true).unwrap();
    assert!(!svc.ready("r"));
    let mut again = 0;
    for (t, group) in groups.iter().take(30) {
        for m in group.iter().filter(|m| kind(m).is_some_and(|k| k != InputKind::EnvForce && k != InputKind::Goal)) {
            svc.on_payload("r", kind(m).unwrap(), &m.encode().unwrap()).unwrap();
        }
        let clock = pia_msgs::Clock { clock: pia_msgs::Time::from_nanos(*t).unwrap() };
        svc.on_payload("r", InputKind::Clock, &clock.encode().unwrap()).unwrap();
        for m in group.iter().filter(|m| matches!(m, RunMessage::EnvForce(_) | RunMessage::Goal(_))) {
            again += u64::from(svc.on_payload("r", kind(m).unwrap(), &m.encode().unwrap()).unwrap());
        }
    }
    let c = svc.counters();
    assert_eq!((c.runs_restarted, c.out_of_order), (1, 0), "{c:?}");
    assert_eq!(again, 30);
    assert!(svc.ready("r"));
}

#[test]
fn a_lock_step_tick_waits_for_its_clock_and_its_goal_and_refusals_are_answered() {
    let messages = run_messages();
    let cfg = WindowConfig::default();
    let mut svc = service(cfg.map_cells, cfg.clone());
    svc.begin_run("r", "run", true).unwrap();
    let first: Vec<&RunMessage> = messages.iter().filter(|(t, _)| *t == 0).map(|(_, m)| m).collect();
    // The tick's environment force before any sensor message: it waits (no wall time involved).
    let env = first.iter().find(|m| matches!(m, RunMessage::EnvForce(_))).unwrap();
    assert!(!svc.on_payload("r", InputKind::EnvForce, &env.encode().unwrap()).unwrap());
    assert!(!svc.has_pending() && svc.take_resolved().is_empty());
    for m in first.iter().filter(|m| matches!(m, RunMessage::Scan(_) | RunMessage::WristFt(_) | RunMessage::Odom(_))) {
        assert!(!svc.on_payload("r", kind(m).unwrap(), &m.encode().unwrap()).unwrap());
    }
    // The clock closes the sensors, but the goal (the controller's, after its force) may still come.
    let clock = pia_msgs::Clock { clock: pia_msgs::Time::from_nanos(0).unwrap() };
    assert!(!svc.on_payload("r", InputKind::Clock, &clock.encode().unwrap()).unwrap());
    assert!(svc.take_resolved().is_empty());
    let goal = first.iter().find(|m| matches!(m, RunMessage::Goal(_))).unwrap();
    assert!(svc.on_payload("r", InputKind::Goal, &goal.encode().unwrap()).unwrap());
    let r = svc.take_resolved();
    assert_eq!((r.len(), r[0].stamp_ns, r[0].frame), (1, 0, true));
    // A clock that goes back is refused; an environment force that cannot be used is answered all the same.
    assert!(matches!(svc.on_payload("r", InputKind::Clock, &clock.encode().unwrap()), Err(InputError::OutOfOrder { .. })));
    let mut bad = WrenchStamped::default();
    bad.header.stamp = pia_msgs::Time::new(0, 100_000_000);
    bad.wrench.force.x = f64::NAN;
    assert!(matches!(svc.on_payload("r", InputKind::EnvForce, &bad.encode().unwrap()), Err(InputError::NonFinite { .. })));
    let r = svc.take_resolved();
    assert_eq!((r.len(), r[0].stamp_ns, r[0].frame), (1, 100_000_000, false));
    assert!(r[0].reason.as_deref().unwrap().contains("non-finite"), "{r:?}");
}

#[test]
fn the_injected_clock_decides_who_is_quiet_without_waiting() {
    use std::sync::Arc;
    use std::sync::atomic::{AtomicU64, Ordering};
    let base = std::time::Instant::now();
    let ms = Arc::new(AtomicU64::new(0));
    let clock = {
        let ms = ms.clone();
        pia_inference::ServiceClock::from_fn(move || base + std::time::Duration::from_millis(ms.load(Ordering::Relaxed)))
    };
    let window = WindowConfig { map_cells: 20, ..WindowConfig::default() };
    let artifact = Artifact::untrained(CnnLstmConfig::new().with_map_cells(20), "t", 1, &Device::flex());
    let cfg = ServiceConfig { quiet_timeout_s: 5.0, ..ServiceConfig::default() };
    let mut svc = Service::new(artifact, window, cfg).unwrap().with_clock(clock);
    let mut w = WrenchStamped::default();
    w.header.stamp = pia_msgs::Time::new(1, 0);
    // Typed input, as the transport hands it over.
    svc.on_message("a", pia_msgs::RunMessage::WristFt(w.clone())).unwrap();
    ms.store(4_000, Ordering::Relaxed);
    w.header.stamp = pia_msgs::Time::new(2, 0);
    svc.on_message("b", pia_msgs::RunMessage::WristFt(w.clone())).unwrap();
    assert!(svc.forget_quiet().is_empty(), "4 s of the clock: nobody is quiet yet");
    ms.store(5_500, Ordering::Relaxed);
    assert_eq!(svc.forget_quiet(), vec!["a".to_string()], "a was last heard 5.5 s ago by the clock, b 1.5 s ago");
    // A payload the transport could not decode is counted as the service's own refusal.
    let e = svc.refuse_payload("b", InputKind::Odom, pia_msgs::Odometry::decode(b"xx").unwrap_err());
    assert!(matches!(e, InputError::BadCdr { .. }) && std::error::Error::source(&e).is_some(), "{e}");
    assert_eq!((svc.counters().received, svc.counters().bad_cdr), (3, 1));
}

#[test]
fn a_prediction_goes_on_the_wire_with_its_covariance() {
    use pia_model::{HORIZON, Prediction};
    let cov: [[f32; 3]; HORIZON] = std::array::from_fn(|k| [1.0 + k as f32, 0.25, 2.0]);
    let p = Prediction { force: [[3.0, -1.0]; HORIZON], velocity: None, covariance: Some(cov) };
    let m = pia_inference::to_message(&p, 1_500_000_000, "m", 0.2);
    assert_eq!(m.validate(), Ok(()));
    assert_eq!(m.covariance().unwrap(), cov.to_vec());
    assert_eq!(m.covariance_xx[9], 10.0);
    // Without one, the three series are empty (and the message still validates).
    let m = pia_inference::to_message(&Prediction { covariance: None, ..p }, 1_500_000_000, "m", 0.2);
    assert!(m.covariance_xx.is_empty() && m.covariance_xy.is_empty() && m.covariance_yy.is_empty());
    assert_eq!(m.validate(), Ok(()));
}
