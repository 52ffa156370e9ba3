//! A model with the optional inputs (the partner's position, the robot's plan) is served
//! with the inputs its training windows hold, computed from the same topics as they
//! arrive, and predicts what it predicts offline; what such a robot lacks is a counted gap.

use burn::tensor::Device;
use pia_dataset::{InputGroup, WindowConfig, WindowSet};
use pia_inference::{InputError, InputKind, Service, ServiceConfig, WindowFrame};
use pia_model::{Artifact, CnnLstmConfig, CnnLstmPredictor, Predictor, WindowBatch};
use pia_msgs::{PoseStamped, RosMessage, RunMessage, StringMsg};

use crate::service::{run_messages, windows_with};

const BOTH: [InputGroup; 2] = [InputGroup::Partner, InputGroup::Plan];

/// An untrained network for `groups`, normalising as `set` does.
fn artifact_for(set: &WindowSet, groups: &[InputGroup]) -> Artifact {
    let device = Device::flex();
    device.seed(5);
    let cfg = set.config();
    let mut config = CnnLstmConfig::new().with_map_cells(cfg.map_cells);
    config.scalar_features = set.frame_width();
    let mut a = Artifact::untrained(config.clone(), "with-inputs", pia_dataset::LAYOUT_VERSION, &device);
    let norm = set.normalisation().unwrap().clone();
    a.predictor = CnnLstmPredictor::new(config.init(&device), cfg.map_cells, norm.clone(), device);
    a.meta.normalisation = norm;
    a.meta.inputs = groups.to_vec();
    a.meta.input_normalisation = set.input_normalisation().cloned();
    a
}

#[test]
fn the_partner_and_the_plan_are_served_as_the_windows_hold_them_and_predict_as_offline() {
    let messages = run_messages();
    let dir = tempfile::tempdir().unwrap();
    let (set, cfg) = windows_with(&messages, dir.path(), BOTH.to_vec());
    assert!(set.len() > 50 && set.input_width() == 5, "{} windows, {} inputs", set.len(), set.input_width());
    let artifact = artifact_for(&set, &BOTH);
    let predictor = artifact.predictor.clone();
    let mut svc = Service::new(artifact, cfg.clone(), ServiceConfig::default()).unwrap();
    assert_eq!(svc.input_kinds().len(), 8);

    // The run's messages one by one, as CDR payloads; a prediction after every frame.
    let mut frames = Vec::new();
    let mut served = Vec::new();
    for (_, m) in &messages {
        let Some(k) = InputKind::of(m) else { continue };
        if svc.on_payload("r", k, &m.encode().unwrap()).unwrap() {
            frames.push(svc.newest_frame("r").unwrap().clone());
            let p = svc.predict(&["r".to_string()]).unwrap();
            served.push(p.into_iter().next().map(|(_, p)| p));
        }
    }
    let c = svc.counters();
    assert_eq!((c.bad_cdr, c.non_finite, c.out_of_order, c.gaps), (0, 0, 0, 0), "{c:?}");

    // Every window's frames are consecutive service frames: the scalars and the five
    // inputs bit for bit; the service's prediction at its last frame is the model's
    // offline prediction of the window.
    let width = set.frame_width();
    for w in 0..set.len() {
        let scalars = set.raw_past_scalars(w).unwrap();
        let inputs = set.raw_past_inputs(w).unwrap();
        let start = frames.iter().position(|f| f.scalars == scalars[0]).unwrap_or_else(|| panic!("window {w}'s first frame"));
        for (k, s) in scalars.iter().enumerate() {
            let f = &frames[start + k];
            assert_eq!(&f.scalars, s, "window {w} frame {k}");
            assert_eq!(f.inputs, inputs[k * 5..(k + 1) * 5], "window {w} frame {k}'s inputs");
        }
        let batch = set.batch(&[w]).unwrap();
        let past: Vec<f32> = set.raw_past_force(w).unwrap().into_iter().flatten().collect();
        let view = WindowBatch {
            cells: None,
            batch: 1,
            map_cells: cfg.map_cells,
            maps: &batch.maps,
            scalars: &batch.scalars,
            width,
            past_force: &past,
        };
        let offline = &predictor.predict(&view).unwrap()[0];
        let live = served[start + cfg.past - 1].as_ref().unwrap_or_else(|| panic!("window {w}: no prediction"));
        for k in 0..10 {
            let d = (live.force_x[k] - offline.force[k][0]).abs().max((live.force_y[k] - offline.force[k][1]).abs());
            assert!(d < 1e-4, "window {w} step {k}: {} vs {:?}", live.force_x[k], offline.force[k]);
        }
    }
    // The inputs vary over the run: they are read, not zeros.
    let xs: Vec<f32> = frames.iter().map(|f| f.inputs[0]).collect();
    assert!(xs.iter().any(|x| (x - xs[0]).abs() > 0.05), "the partner's x never moves");

    // The on-demand path takes the same window with its inputs, and refuses it without them.
    let last = set.len() - 1;
    let scalars = set.raw_past_scalars(last).unwrap();
    let inputs = set.raw_past_inputs(last).unwrap();
    let window: Vec<WindowFrame> = (0..cfg.past)
        .map(|k| WindowFrame {
            occupied: set.occupied_cells(last, k).unwrap(),
            scalars: scalars[k],
            inputs: inputs[k * 5..(k + 1) * 5].to_vec(),
        })
        .collect();
    let start = frames.iter().position(|f| f.scalars == scalars[0]).unwrap();
    let streamed = served[start + cfg.past - 1].as_ref().unwrap();
    let queried = svc.predict_window(&window).unwrap();
    for k in 0..10 {
        assert!((queried.force_x[k] - streamed.force_x[k]).abs() < 1e-4, "step {k}");
    }
    let bare: Vec<WindowFrame> = window.iter().map(|f| WindowFrame { inputs: Vec::new(), ..f.clone() }).collect();
    let e = svc.predict_window(&bare).unwrap_err();
    assert!(e.to_string().contains("0 optional inputs, the model reads 5"), "{e}");
}

/// One tick's messages of the run (at log time `t`), and the service for both inputs.
fn one_tick() -> (Vec<RunMessage>, Service) {
    let messages = run_messages();
    let dir = tempfile::tempdir().unwrap();
    let (set, cfg) = windows_with(&messages, dir.path(), BOTH.to_vec());
    let t = messages.iter().filter(|(_, m)| matches!(m, RunMessage::EnvForce(_))).nth(5).unwrap().0;
    let tick = messages.into_iter().filter(|(at, _)| *at == t).map(|(_, m)| m).collect();
    (tick, Service::new(artifact_for(&set, &BOTH), cfg, ServiceConfig::default()).unwrap())
}

/// `m` as its payload (a message of a topic no service reads: not sent).
fn feed(svc: &mut Service, m: &RunMessage) -> Result<bool, InputError> {
    match InputKind::of(m) {
        Some(k) => svc.on_payload("r", k, &m.encode().unwrap()),
        None => Ok(false),
    }
}

#[test]
fn a_tick_waits_for_its_plan_and_a_robot_without_a_partner_tracker_is_a_counted_gap() {
    let (tick, mut svc) = one_tick();
    svc.begin_run("r", "run", true).unwrap();
    let is = |m: &RunMessage, k: InputKind| InputKind::of(m) == Some(k);
    // Sensors, the clock that closes them, the environment force and the goal: the
    // tick still waits for the controller's diagnostics, which carry its plan.
    let clock = pia_msgs::Clock { clock: tick.iter().find_map(RunMessage::stamp).unwrap() };
    for m in tick.iter().filter(|m| !is(m, InputKind::Diagnostics)) {
        assert_eq!(feed(&mut svc, m), Ok(false), "{:?}", m.kind());
    }
    assert_eq!(svc.on_payload("r", InputKind::Clock, &clock.encode().unwrap()), Ok(false));
    assert!(svc.take_resolved().is_empty(), "the tick must wait for its plan");
    let diag = tick.iter().find(|m| is(m, InputKind::Diagnostics)).unwrap();
    assert_eq!(feed(&mut svc, diag), Ok(true));
    let f = svc.newest_frame("r").unwrap();
    assert_eq!(f.inputs.len(), 5);
    assert!(f.inputs[4] > 0.0, "a plan has length left: {:?}", f.inputs);

    // Diagnostics that do not parse are counted and refused.
    let junk = RunMessage::Diagnostics(StringMsg { data: "{not json".into() });
    assert!(matches!(feed(&mut svc, &junk), Err(InputError::Unparsable { .. })));
    assert_eq!(svc.counters().bad_cdr, 1);

    // A robot that never sends the partner's position: each tick, once final, is a gap
    // naming what is missing; no frame is made up.
    let (tick, mut svc) = one_tick();
    svc.begin_run("r", "run", true).unwrap();
    for m in tick.iter().filter(|m| !is(m, InputKind::HumanPose)) {
        let _ = feed(&mut svc, m);
    }
    let e = svc.on_payload("r", InputKind::Clock, &clock.encode().unwrap()).unwrap_err();
    assert!(matches!(e, InputError::Gap { missing: "partner position", .. }), "{e}");
    assert_eq!((svc.counters().gaps, svc.counters().frames), (1, 0));
    let r = svc.take_resolved();
    assert!(r.len() == 1 && !r[0].frame && r[0].reason.as_deref().unwrap().contains("partner position"), "{r:?}");

    // A partner's position that is not a number is refused.
    let mut p = PoseStamped::default();
    p.header.stamp = clock.clock;
    p.pose.position.x = f64::NAN;
    let e = svc.on_payload("r", InputKind::HumanPose, &p.encode().unwrap()).unwrap_err();
    assert!(matches!(e, InputError::NonFinite { .. }), "{e}");
}

#[test]
fn a_service_without_the_inputs_reads_neither_topic_and_a_model_s_inputs_must_be_its_windows() {
    let (tick, _) = one_tick();
    let device = Device::flex();
    let plain = Artifact::untrained(CnnLstmConfig::new(), "plain", pia_dataset::LAYOUT_VERSION, &device);
    let mut svc = Service::new(plain, WindowConfig::default(), ServiceConfig::default()).unwrap();
    assert_eq!(svc.input_kinds(), InputKind::BASE.to_vec());
    for m in tick.iter().filter(|m| matches!(m, RunMessage::HumanPose(_) | RunMessage::Diagnostics(_))) {
        assert_eq!(feed(&mut svc, m), Ok(false));
        assert_eq!(svc.on_message("r", m.clone()), Ok(false));
    }
    assert_eq!(svc.counters().received, 0, "not read, not counted");

    // A model with inputs and a window config without them (or the other way), a model
    // without their statistics, or a network of another width: refused with the reason.
    let messages = run_messages();
    let dir = tempfile::tempdir().unwrap();
    let (set, cfg) = windows_with(&messages, dir.path(), BOTH.to_vec());
    let e = Service::new(artifact_for(&set, &BOTH), WindowConfig::default(), ServiceConfig::default()).unwrap_err();
    assert!(e.to_string().contains("its window config makes []"), "{e}");
    let e = Service::new(artifact_for(&set, &[InputGroup::Partner]), cfg.clone(), ServiceConfig::default()).unwrap_err();
    assert!(e.to_string().contains("optional inputs [Partner]"), "{e}");
    let mut a = artifact_for(&set, &BOTH);
    a.meta.input_normalisation = None;
    let e = Service::new(a, cfg.clone(), ServiceConfig::default()).unwrap_err();
    assert!(e.to_string().contains("without valid statistics"), "{e}");
    let mut a = Artifact::untrained(CnnLstmConfig::new(), "narrow", pia_dataset::LAYOUT_VERSION, &device);
    a.meta.inputs = BOTH.to_vec();
    a.meta.input_normalisation = set.input_normalisation().cloned();
    let e = Service::new(a, cfg, ServiceConfig::default()).unwrap_err();
    assert!(e.to_string().contains("the network reads 12 values a frame"), "{e}");
}

#[test]
fn an_implausible_partner_or_plan_is_refused_and_counted() {
    let (tick, mut svc) = one_tick();
    let stamp = tick.iter().find_map(RunMessage::stamp).unwrap();
    let mut p = PoseStamped::default();
    p.header.stamp = stamp;
    p.pose.position.x = 3.0e4;
    let e = feed(&mut svc, &RunMessage::HumanPose(p)).unwrap_err();
    assert!(matches!(e, InputError::Implausible { .. }), "{e}");
    // A plan whose route runs 1,000 km away.
    let diag = tick.iter().find_map(|m| if let RunMessage::Diagnostics(d) = m { Some(d.data.clone()) } else { None }).unwrap();
    let mut v: serde_json::Value = serde_json::from_str(&diag).unwrap();
    v["path"] = serde_json::json!([[1.0, 2.0], [1.0e6, 2.0]]);
    let e = feed(&mut svc, &RunMessage::Diagnostics(StringMsg { data: v.to_string() })).unwrap_err();
    assert!(matches!(e, InputError::Implausible { .. }), "{e}");
    // Diagnostics stamped at a time that is not one.
    v["path"] = serde_json::json!([]);
    v["t"] = serde_json::json!(-5.0);
    let e = feed(&mut svc, &RunMessage::Diagnostics(StringMsg { data: v.to_string() })).unwrap_err();
    assert!(matches!(e, InputError::BadStamp { .. }), "{e}");
    // A route of more points than any planner gives: refused unread.
    v["t"] = serde_json::json!(stamp.to_secs_f64());
    v["path"] = serde_json::json!(vec![[1.0, 2.0]; pia_inference::MAX_PLAN_POINTS + 1]);
    let e = feed(&mut svc, &RunMessage::Diagnostics(StringMsg { data: v.to_string() })).unwrap_err();
    assert!(e.to_string().contains("plan of 1025 points"), "{e}");
    let c = svc.counters();
    assert_eq!((c.implausible, c.bad_stamps, c.frames), (3, 1, 0), "{c:?}");
}
