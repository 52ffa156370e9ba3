#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]
//! Several services on one Zenoh network (a router, every service and the robots its
//! clients): each robot served by exactly one, the robots of a service that stops
//! taken over by the others at once (their windows kept warm by the runner-up), and
//! never two predictions for one tick.

use pia_inference::Service;
use pia_live::{FleetOptions, fleet, recorded_ticks};

fn services(n: usize) -> Vec<Service> {
    (0..n).map(|i| Service::untrained(&format!("untrained-s{i}")).unwrap()).collect()
}

#[test]
fn three_services_share_the_robots_and_hand_over_without_duplicates() {
    let load = recorded_ticks(200).unwrap();
    let opts = FleetOptions::stopping_first(30, 6.0, 3.0);
    let r = fleet(services(3), &load, &opts).unwrap();
    assert_eq!(r.duplicates, 0, "never two predictions for one tick: {r:?}");
    // Every service served some of the robots (rendezvous: about a third each).
    assert!(r.predictions.iter().all(|p| *p > 0), "{r:?}");
    // Nothing is lost by design, the hand-over included: a runner-up frames its robots'
    // ticks and, when their server goes, predicts the newest one nobody answered
    // (`handed_over`, at most one per robot). What a loaded machine may still lose is
    // counted where it is lost: a tick shed by its server a period behind, a handed
    // robot's newest tick that its runner-up found late (so not handed over: at most one
    // per handed robot: fewer than the 30), or an input the load generator's session
    // dropped (each loses at most its tick).
    let late_at_handover = r.shed_kept.min(30);
    assert!(r.unanswered <= r.shed + late_at_handover + r.inputs_lost, "ticks never predicted and not accounted for: {r:?}");
    assert!(r.handed_over <= 30, "more than one tick per handed robot: {r:?}");
    // The stopped service's robots went on being predicted by the others within 1 s.
    let handover = r.handover_s.expect("a service was stopped");
    assert!(handover < 1.0, "hand-over took {handover} s: {r:?}");
    // Late (over 100 ms, counted as missed) is the scheduler's, not the design's: 30 robots
    // and three services on a 2-core machine shared with the other tests; 5 % bounds it.
    assert!(r.missed <= r.ticks / 20, "{} of {} ticks missed: {r:?}", r.missed, r.ticks);
}

#[test]
fn one_service_alone_serves_every_robot() {
    let load = recorded_ticks(200).unwrap();
    let opts = FleetOptions::stopping_first(10, 3.0, 99.0);
    let r = fleet(services(1), &load, &opts).unwrap();
    assert_eq!((r.duplicates, r.handover_s), (0, None));
    assert_eq!((r.missed, r.unanswered), (0, 0), "{r:?}");
    assert!(r.predictions[0] >= r.ticks, "{r:?}");
}

/// A member that holds a token and answers nothing (a service whose loop has ended
/// before its token goes): the real service frames the ticks of the robots it owns and
/// leaves them to it; when it says farewell and its token goes, the newest tick of each
/// that it did not answer is predicted at once, before the robot's next tick, and
/// exactly once.
#[test]
fn when_a_silent_server_goes_its_robots_newest_ticks_are_answered_at_once() {
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::time::{Duration, Instant};

    use pia_live::fleet::score;
    use pia_live::{PREDICTOR_TOKEN_PREFIX, RobotLoad, ServeOptions, ZenohOptions, run_service, services_seen};
    use zenoh::Wait;

    let port = pia_live::free_loopback_port().unwrap();
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let _hub = ZenohOptions { mode: pia_live::Mode::Router, ..ZenohOptions::listening(&endpoint) }.open().unwrap();
    let client = || ZenohOptions { mode: pia_live::Mode::Client, ..ZenohOptions::connecting(&endpoint) }.open().unwrap();
    let silent_session = client();
    let silent = silent_session.liveliness().declare_token(format!("{PREDICTOR_TOKEN_PREFIX}/silent/0")).wait().unwrap();
    let (service_session, stop) = (client(), Arc::new(AtomicBool::new(false)));
    let s2 = stop.clone();
    let serve_opts = ServeOptions { log_every_s: 0.0, name: "real".into(), ..ServeOptions::default() };
    let service = Service::untrained("untrained-real").unwrap();
    let thread = std::thread::spawn(move || run_service(&service_session, service, &serve_opts, &s2));
    // The robots' session with the largest transmission queue Zenoh allows, as the fleet
    // bench's: 16 robots' bursts on one session would otherwise drop inputs when its
    // thread waits for a core (a tick that never reaches the service).
    let mut robots_config =
        ZenohOptions { mode: pia_live::Mode::Client, ..ZenohOptions::connecting(&endpoint) }.checked_config().unwrap();
    robots_config.insert_json5("transport/link/tx/queue/size/data", "16").unwrap();
    let robots_session = zenoh::open(robots_config).wait().unwrap();
    let deadline = Instant::now() + Duration::from_secs(10);
    let members = loop {
        let m = services_seen(&robots_session);
        if m.len() == 2 || Instant::now() > deadline {
            break m;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    assert_eq!(members.len(), 2, "{members:?}");
    let names: Vec<String> = (0..16).map(|i| format!("s{i:02}")).collect();
    // Who serves each robot while both count: the highest rendezvous score.
    let owner = |r: &str| members.iter().max_by_key(|m| (score(m, r), m.as_str())).cloned().unwrap();
    let silents: Vec<usize> = (0..names.len()).filter(|&i| owner(&names[i]) == "silent/0").collect();
    assert!(silents.len() >= 2 && silents.len() < names.len(), "both members serve some of the robots: {silents:?}");
    let load = RobotLoad::new(&robots_session, names.clone(), recorded_ticks(60).unwrap()).unwrap();
    // 4 s of ticks (both count from 2.3 s), then the silent member's token goes 30 ms
    // after the last robot's tick 40 and 70 ms before tick 41.
    let start = Instant::now();
    let tick = |k: u64| {
        let due = start + Duration::from_millis(100 * k);
        std::thread::sleep(due.saturating_duration_since(Instant::now()));
        (0..names.len()).for_each(|r| {
            let _ = load.publish(k, r);
        });
    };
    (0..=40).for_each(tick);
    // The silent member answers one robot's tick 40 itself as it goes (its last
    // prediction), then says so in its farewell, which its token's withdrawal may
    // overtake: that tick must not be predicted again, the others' must be.
    let answered_robot = silents[0];
    std::thread::sleep(Duration::from_millis(20));
    let last = pia_msgs::ForcePrediction {
        header: pia_msgs::Header {
            stamp: pia_msgs::Time::from_nanos(RobotLoad::stamp_of(40) as u64).unwrap(),
            frame_id: "base_link".into(),
        },
        dt_s: 0.1,
        horizon: 10,
        force_x: vec![0.0; 10],
        force_y: vec![0.0; 10],
        model_id: "silent".into(),
        ..Default::default()
    };
    let key = pia_msgs::Topics::default().keys(Some(&names[answered_robot])).unwrap().prediction;
    silent_session.put(key, pia_msgs::RosMessage::encode(&last).unwrap()).wait().unwrap();
    let mut farewell = pia_live::fleet::Farewell::default();
    farewell.last_answered.insert(names[answered_robot].clone(), RobotLoad::stamp_of(40) as u64);
    for &r in &silents[1..] {
        farewell.last_answered.insert(names[r].clone(), RobotLoad::stamp_of(29) as u64);
    }
    let farewell_key = format!("{}/silent/0", pia_live::keys::FAREWELL_PREFIX);
    silent_session.put(farewell_key, serde_json::to_vec(&farewell).unwrap()).wait().unwrap();
    std::thread::sleep(Duration::from_millis(10));
    silent.undeclare().wait().unwrap();
    let gone = Instant::now();
    (41..=45).for_each(tick);
    // Until the answers stop coming (300 ms without one, at most 3 s): a late answer is
    // an answer; beside the other tests on two cores the last ticks' can take longer
    // than a period. A tick never answered stays missing.
    let (mut n, mut since, waited) = (load.arrivals().len(), Instant::now(), Instant::now());
    while since.elapsed() < Duration::from_millis(300) && waited.elapsed() < Duration::from_secs(3) {
        std::thread::sleep(Duration::from_millis(50));
        let now = load.arrivals().len();
        if now != n {
            (n, since) = (now, Instant::now());
        }
    }
    stop.store(true, Ordering::Relaxed);
    let counters = thread.join().unwrap().unwrap();
    let arrivals = load.arrivals();
    let of =
        |r: usize, k: u64| arrivals.iter().filter(|a| a.robot == r && a.stamp_ns == RobotLoad::stamp_of(k)).collect::<Vec<_>>();
    // A tick the service found a period late in its queue is shed (counted), by design;
    // on this 2-core machine beside the other tests it happens. Every other tick is
    // answered exactly once.
    let mut missing = 0;
    let mut handed_missing = 0;
    let last_answer: Vec<&str> = of(answered_robot, 40).iter().map(|a| a.model_id.as_str()).collect();
    assert_eq!(last_answer, ["silent"], "the tick its server answered as it went is not predicted again");
    for &r in &silents {
        assert!((30..40).all(|k| of(r, k).is_empty()), "robot {r}: its silent server's ticks are left to it");
        let handed = of(r, 40);
        if r == answered_robot {
            continue;
        }
        assert!(handed.len() <= 1, "robot {r}: tick 40 answered twice: {handed:?}");
        if let Some(h) = handed.first() {
            let after = h.at.saturating_duration_since(gone);
            let next = of(r, 41).first().map(|a| a.at);
            assert!(next.is_none_or(|n| h.at < n), "robot {r}: its newest tick answered at the hand-over, before the next");
            assert!(after < Duration::from_millis(170), "robot {r}: answered {after:?} after the token went");
        } else {
            handed_missing += 1;
        }
        for k in 41..=45 {
            assert!(of(r, k).len() <= 1, "robot {r}: tick {k} answered twice");
            missing += usize::from(of(r, k).is_empty());
        }
    }
    for r in (0..names.len()).filter(|r| !silents.contains(r)) {
        for k in 30..=45 {
            assert!(of(r, k).len() <= 1, "robot {r}: tick {k} answered twice");
            missing += usize::from(of(r, k).is_empty());
        }
    }
    // Its own robots' late ticks are `shed`; a silent server's robot's late tick 40 was
    // kept, not served, so it is `shed_kept` (and cannot be handed over).
    assert!(missing as u64 <= counters.shed, "every tick of its own not answered was shed: {missing}, {counters:?}");
    assert!(
        handed_missing as u64 <= counters.shed_kept,
        "every handed tick not answered was found late: {handed_missing}, {counters:?}"
    );
    // Each handed robot's tick 40 once at most (it may also have been framed after the
    // token went, and then predicted as the robot's own), and at least one through the
    // hand-over: without it, every silent robot's tick 40 would be missing.
    assert!(counters.handed_over >= 1 && counters.handed_over < silents.len() as u64, "{counters:?}");
}
