//! Hostile input to the predictor service: stamps from the future, forged clocks,
//! oversized payloads and peers that invent robot names.

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use burn::tensor::Device;
use pia_dataset::WindowConfig;
use pia_inference::{InputError, InputKind, MAX_INPUT_BYTES, Service, ServiceClock, ServiceConfig};
use pia_model::{Artifact, CnnLstmConfig};
use pia_msgs::{Clock, Header, LaserScan, Odometry, PoseStamped, RunMessage, Time, Twist, WrenchStamped};

/// A service whose wall clock reads `wall_s`.
fn service(cfg: ServiceConfig, wall_s: f64) -> Service {
    let window = WindowConfig { map_cells: 20, ..WindowConfig::default() };
    let artifact =
        Artifact::untrained(CnnLstmConfig::new().with_map_cells(20), "t", pia_dataset::LAYOUT_VERSION, &Device::flex());
    let wall = (wall_s * 1e9) as i64;
    Service::new(artifact, window, cfg).unwrap().with_clock(ServiceClock::system().with_wall(move || Some(wall)))
}

fn wrench(s: f64) -> WrenchStamped {
    WrenchStamped { header: Header::new(Time::from_secs_f64(s).unwrap(), "wrist"), ..WrenchStamped::default() }
}

fn clock(s: f64) -> Clock {
    Clock { clock: Time::from_secs_f64(s).unwrap() }
}

/// One message of every sensor kind for the tick at `s`.
fn full_set(s: f64) -> Vec<RunMessage> {
    let stamp = Time::from_secs_f64(s).unwrap();
    let scan = LaserScan {
        header: Header::new(stamp, "base_laser_link"),
        angle_min: -1.0,
        angle_increment: 0.1,
        range_max: 10.0,
        ranges: vec![2.0; 21],
        ..LaserScan::default()
    };
    let odom = Odometry { header: Header::new(stamp, "odom"), ..Odometry::default() };
    let goal = PoseStamped { header: Header::new(stamp, "map"), ..PoseStamped::default() };
    vec![
        RunMessage::Scan(scan),
        RunMessage::WristFt(wrench(s)),
        RunMessage::Odom(Box::new(odom)),
        RunMessage::Goal(goal),
        RunMessage::EnvForce(wrench(s)),
    ]
}

#[test]
fn a_message_of_a_topic_the_service_does_not_read_is_neither_counted_nor_kept() {
    let mut svc = service(ServiceConfig::default(), 1000.0);
    assert_eq!(svc.on_message("r", RunMessage::CmdVel(Twist::default())), Ok(false));
    assert_eq!(svc.on_message("r", RunMessage::HumanPose(PoseStamped::default())), Ok(false));
    assert_eq!(svc.counters().received, 0);
    // Every kind it reads is one of its inputs, the clock none of the robot's topics.
    for m in full_set(1000.0) {
        assert!(InputKind::of(&m).is_some(), "{m:?}");
    }
    assert_eq!(InputKind::of(&RunMessage::CmdVel(Twist::default())), None);
    assert_eq!(InputKind::Clock.topic_kind(), None);
    svc.on_message("r", RunMessage::WristFt(wrench(1000.0))).unwrap();
    assert_eq!(svc.counters().received, 1);
}

#[test]
fn a_far_future_stamp_is_refused_on_the_wall_clock_and_does_not_become_the_newest() {
    let mut svc = service(ServiceConfig::default(), 1000.0);
    svc.on_message("r", RunMessage::WristFt(wrench(1000.0))).unwrap();
    let e = svc.on_message("r", RunMessage::WristFt(wrench(2.0e9))).unwrap_err();
    assert!(matches!(e, InputError::FromTheFuture { .. }), "{e}");
    assert!(e.to_string().contains("this machine's clock"), "{e}");
    // The next genuine message is in order: the forged one never became the newest.
    svc.on_message("r", RunMessage::WristFt(wrench(1000.1))).unwrap();
    // Within the tolerance: taken.
    svc.on_message("r", RunMessage::WristFt(wrench(1000.4))).unwrap();
    assert_eq!(svc.counters().future_stamps, 1);
    assert_eq!(svc.counters().out_of_order, 0);
}

#[test]
fn nanoseconds_past_a_second_are_not_extra_seconds() {
    let mut svc = service(ServiceConfig::default(), 1000.0);
    let mut w = wrench(1.0);
    w.header.stamp = Time::new(1, 4_000_000_000);
    let e = svc.on_message("r", RunMessage::WristFt(w)).unwrap_err();
    assert!(matches!(e, InputError::BadStamp { .. }) && std::error::Error::source(&e).is_some(), "{e}");
    assert_eq!(svc.counters().bad_stamps, 1);
}

#[test]
fn a_robot_with_a_clock_is_judged_on_it_and_its_clock_moves_by_plausible_steps() {
    let mut svc = service(ServiceConfig::default(), 1.7e9);
    svc.begin_run("r", "run", true).unwrap();
    svc.on_clock("r", clock(10.0)).unwrap();
    // One forged far-future reading: refused, the followed clock stays.
    assert!(matches!(svc.on_clock("r", clock(1.0e9)).unwrap_err(), InputError::Clock { .. }));
    svc.on_clock("r", clock(10.1)).unwrap();
    // A sensor before its tick's clock (within the tolerance) is taken; one 60 s ahead is not,
    // although it is far behind this machine's wall clock.
    svc.on_message("r", RunMessage::WristFt(wrench(10.2))).unwrap();
    let e = svc.on_message("r", RunMessage::WristFt(wrench(70.0))).unwrap_err();
    assert!(e.to_string().contains("its /clock"), "{e}");
    let c = svc.counters();
    assert_eq!((c.clock_refused, c.future_stamps), (1, 1), "{c:?}");
}

#[test]
fn an_oversized_payload_is_refused_unread() {
    let mut svc = service(ServiceConfig::default(), 1000.0);
    let huge = vec![0u8; MAX_INPUT_BYTES + 1];
    let e = svc.on_payload("r", InputKind::Scan, &huge).unwrap_err();
    assert!(matches!(e, InputError::TooLarge { .. }), "{e}");
    assert_eq!((svc.counters().too_large, svc.counters().bad_cdr), (1, 0));
    assert!(svc.robots().is_empty(), "an oversized payload takes no robot slot");
}

#[test]
fn invented_robot_names_never_push_out_a_robot_with_a_full_sensor_set() {
    let cfg = ServiceConfig { max_robots: 4, ..ServiceConfig::default() };
    let mut svc = service(cfg, 1000.0);
    for robot in ["tiago1", "tiago2"] {
        for input in full_set(999.0) {
            let _ = svc.on_message(robot, input);
        }
    }
    // A peer inventing a name per message fills the free slots, then churns them.
    for k in 0..500 {
        let robot = format!("ghost{k}");
        svc.on_message(&robot, RunMessage::WristFt(wrench(999.0))).unwrap();
        assert!(svc.robots().len() <= 4);
    }
    let robots = svc.robots();
    assert!(robots.contains(&"tiago1".to_string()) && robots.contains(&"tiago2".to_string()), "{robots:?}");
    assert_eq!(svc.counters().evicted, 498);
    // Slots full of robots with full sensor sets: a new name is refused, counted.
    for robot in ["tiago3", "tiago4"] {
        for input in full_set(999.1) {
            let _ = svc.on_message(robot, input);
        }
    }
    let e = svc.on_message("ghost", RunMessage::WristFt(wrench(999.2))).unwrap_err();
    assert!(matches!(e, InputError::TooManyRobots { .. }), "{e}");
    assert_eq!(svc.counters().refused_robots, 1);
}

/// Values no robot reports (a pose 100 km away, 50 m/s, a 10 kN push) are refused and
/// counted on every topic, as the windows refuse them: a frame the model serves never
/// holds what no training window could.
#[test]
fn implausible_values_are_refused_and_counted_as_the_windows_refuse_them() {
    let mut svc = service(ServiceConfig::default(), 1000.0);
    let stamp = Time::from_secs_f64(1000.0).unwrap();
    let mut far = Odometry { header: Header::new(stamp, "odom"), ..Odometry::default() };
    far.pose.pose.position.x = 1.0e5;
    let mut fast = Odometry { header: Header::new(stamp, "odom"), ..Odometry::default() };
    fast.twist.twist.linear.x = 50.0;
    let mut push = wrench(1000.0);
    push.wrench.force.x = 1.0e4;
    let mut goal = PoseStamped { header: Header::new(stamp, "map"), ..PoseStamped::default() };
    goal.pose.position.y = -2.0e4;
    let hostile = [
        RunMessage::Odom(Box::new(far)),
        RunMessage::Odom(Box::new(fast)),
        RunMessage::WristFt(push.clone()),
        RunMessage::EnvForce(push),
        RunMessage::Goal(goal),
    ];
    for (k, m) in hostile.into_iter().enumerate() {
        let e = svc.on_message("r", m).unwrap_err();
        assert!(matches!(e, InputError::Implausible { .. }), "{e}");
        assert_eq!(svc.counters().implausible, k as u64 + 1);
    }
    // The refused environment force's tick is answered all the same.
    assert!(svc.take_resolved().iter().any(|r| !r.frame && r.reason.as_deref().is_some_and(|s| s.contains("implausible"))));
    // The same values within the limits are taken.
    for m in full_set(1000.0) {
        assert!(svc.on_message("r", m).is_ok());
    }
    assert_eq!((svc.counters().implausible, svc.counters().frames), (5, 1));
}
