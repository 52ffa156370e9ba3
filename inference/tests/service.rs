//! The service builds exactly the frames the training windows hold, from the
//! same messages arriving one by one as CDR payloads; bad input is counted.

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use burn::tensor::Device;
use pia_dataset::{Recorder, RecorderOptions, RunMetadata, WindowConfig, WindowSet};
use pia_inference::{InputError, InputKind, Service, ServiceConfig};
use pia_model::{Artifact, CnnLstmConfig};
use pia_msgs::{RosMessage, RunMessage, Topics, WrenchStamped};
use pia_sim::{ConditionName, EpisodeOptions, RunCondition, RunId, Scenario, cohort};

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
    let scn = Scenario::load("6").unwrap();
    let v = &cohort(1, 5, &Default::default()).unwrap()[0];
    let cond = RunCondition::resolve(ConditionName::Baseline, &scn);
    let id = RunId { volunteer: v.id.clone(), condition: "baseline".into(), seed: 11 };
    let dir = std::env::temp_dir().join(format!("pia-service-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("run.mcap");
    let topics = Topics::default();
    let meta = RunMetadata {
        scenario: scn.name.clone(),
        volunteer: v.id.clone(),
        condition: "baseline".into(),
        seed: 11,
        extra: Default::default(),
    };
    let mut rec = Recorder::create(&path, &meta, RecorderOptions::for_topics(&topics)).unwrap();
    let mut messages = Vec::new();
    pia_sim::run_episode(&scn, v, &cond, &id, &EpisodeOptions::default(), None, &mut |t, m| {
        rec.write_run(&topics, t, &m).unwrap();
        messages.push(m);
    })
    .unwrap();
    rec.finish().unwrap();
    let cfg = WindowConfig { train_fraction: 1.0, val_fraction: 0.0, test_fraction: 0.0, ..WindowConfig::default() };
    let set = WindowSet::build_from_runs(&[&path], &cfg).unwrap();
    assert!(set.len() > 50, "{} windows", set.len());

    // The same messages, one by one, as the service receives them.
    let mut svc = service(cfg.map_cells, cfg.clone());
    let mut frames = Vec::new();
    for m in &messages {
        let Some(k) = kind(m) else { continue };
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
}

#[test]
fn a_robot_that_goes_quiet_is_forgotten() {
    let window = WindowConfig { map_cells: 20, ..WindowConfig::default() };
    let device = Device::flex();
    let artifact = Artifact::untrained(CnnLstmConfig::new().with_map_cells(20), "t", 1, &device);
    let cfg = ServiceConfig { quiet_timeout_s: 0.05, ..ServiceConfig::default() };
    let mut svc = Service::new(artifact, window, cfg).unwrap();
    let mut w = WrenchStamped::default();
    for (robot, sec) in [("quiet", 1), ("busy", 1)] {
        w.header.stamp = pia_msgs::Time::new(sec, 0);
        svc.on_payload(robot, InputKind::WristFt, &w.encode().unwrap()).unwrap();
    }
    std::thread::sleep(std::time::Duration::from_millis(80));
    w.header.stamp = pia_msgs::Time::new(2, 0);
    svc.on_payload("busy", InputKind::WristFt, &w.encode().unwrap()).unwrap();
    assert_eq!(svc.forget_quiet(), vec!["quiet".to_string()]);
    assert_eq!(svc.robots(), vec!["busy".to_string()]);
    assert_eq!(svc.counters().forgotten, 1);
}
