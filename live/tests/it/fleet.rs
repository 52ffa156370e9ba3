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
    let opts = FleetOptions { robots: 30, seconds: 6.0, port: 0, stop_first_after_s: 3.0 };
    let r = fleet(services(3), &load, &opts).unwrap();
    assert_eq!(r.duplicates, 0, "never two predictions for one tick: {r:?}");
    // Every service served some of the robots (rendezvous: about a third each).
    assert!(r.predictions.iter().all(|p| *p > 0), "{r:?}");
    // Outside the hand-over nothing is lost: every tick that got no prediction at all is
    // one of the stopped service's robots from one period before its stop to 3 s after,
    // and at most one per robot. (Not zero: a runner-up frames a robot's tick but
    // predicts only once it has seen the stopped service's token go, and the stopping
    // service may take a tick in and never answer it; a loaded machine has shown one such
    // tick in two of four full test runs.)
    assert_eq!(r.unanswered, r.missed_in_handover, "ticks never predicted outside the hand-over: {r:?}");
    assert!(r.unanswered <= 10, "more than one unanswered tick per handed robot (about a third of 30): {r:?}");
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
    let opts = FleetOptions { robots: 10, seconds: 3.0, port: 0, stop_first_after_s: 99.0 };
    let r = fleet(services(1), &load, &opts).unwrap();
    assert_eq!((r.duplicates, r.handover_s), (0, None));
    assert_eq!((r.missed, r.unanswered), (0, 0), "{r:?}");
    assert!(r.predictions[0] >= r.ticks, "{r:?}");
}
