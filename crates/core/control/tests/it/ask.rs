//! The `ask` condition: when the node asks, how often, and how answers are counted.

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use pia_control::ask::{favourite, horizon_mean, route_probabilities};
use pia_control::{Condition, ControlNode, NodeConfig};
use pia_forcemodel::{Button, Map, Params, Pose2, Vec2};
use pia_msgs::{ButtonCommand, ForcePrediction, Header, Odometry, Quaternion, Vector3, Wrench, WrenchStamped};

use crate::common;
use common::{scan, t};

/// A 12 × 8 m room with one decision point 2 m ahead of the robot: left or right.
fn map() -> Map {
    Map::from_toml_str(
        "[map]\nwidth_m = 12.0\nheight_m = 8.0\n\
         [[map.decisions]]\nat = [3.0, 4.0]\noptions = { left = [[4.0, 5.5]], right = [[4.0, 2.5]] }\n",
    )
    .unwrap()
}

fn node(condition: Condition) -> ControlNode {
    let mut n = ControlNode::new(Params::default(), Some(map()), NodeConfig { condition, ..NodeConfig::default() });
    n.set_goal(Vec2::new(10.0, 4.0));
    n
}

fn sensors(n: &mut ControlNode, s: f64, x: f64) {
    n.set_clock(s);
    n.on_scan(&scan(s)).unwrap();
    let mut o = Odometry { header: Header::new(t(s), "odom"), ..Odometry::default() };
    o.pose.pose.position.x = x;
    o.pose.pose.position.y = 4.0;
    o.pose.pose.orientation = Quaternion::from_yaw(0.0);
    n.on_odom(&o).unwrap();
    let w = WrenchStamped {
        header: Header::new(t(s), "wrist_right_ft_link"),
        wrench: Wrench { force: Vector3::new(2.0, 0.0, -7.4), torque: Vector3::new(0.0, 0.0, 0.0) },
    };
    n.on_wrench(&w).unwrap();
}

/// Straight ahead (6 N) and `fy` N to the left, with a sideways deviation `sy` N.
fn prediction(s: f64, fy: f32, sy: f32, covariance: bool) -> ForcePrediction {
    let cov = |v: f32| if covariance { vec![v; 10] } else { vec![] };
    ForcePrediction {
        header: Header::new(t(s), "base_footprint"),
        dt_s: 0.1,
        horizon: 10,
        force_x: vec![6.0; 10],
        force_y: vec![fy; 10],
        model_id: "test".into(),
        covariance_xx: cov(0.25),
        covariance_xy: cov(0.0),
        covariance_yy: cov(sy * sy),
        ..ForcePrediction::default()
    }
}

/// One tick at `s` with the robot at `x`; the request it made, if any.
fn tick(n: &mut ControlNode, s: f64, x: f64, p: &ForcePrediction) -> Option<pia_msgs::IntentionRequest> {
    sensors(n, s, x);
    let mut p = p.clone();
    p.header.stamp = t(s);
    n.on_prediction(&p).unwrap();
    n.tick(s).request
}

/// The probability the node computes for the most likely option.
fn p_best(fy: f64, sy: f64) -> f64 {
    let from = Vec2::new(1.0, 4.0);
    let dirs =
        [(Vec2::new(4.0, 5.5) - from).try_normalize(0.0).unwrap(), (Vec2::new(4.0, 2.5) - from).try_normalize(0.0).unwrap()];
    let p = route_probabilities(Vec2::new(6.0, fy), [0.25, 0.0, sy * sy], &dirs, 2.0).unwrap();
    p[0].max(p[1])
}

#[test]
fn a_request_goes_out_exactly_when_the_threshold_is_crossed() {
    // Hand values: the force points left when its y exceeds 6 × tan(angle of the
    // bisector) = 0 here (the options are symmetric), so p(left) = Φ(fy / sy):
    // fy = 1 N, sy = 1.5 N → Φ(0.667) = 0.75 (sure enough at the default 0.3:
    // 0.75 ≥ 0.7); sy = 2.5 N → Φ(0.4) = 0.66 (ask).
    assert!((p_best(1.0, 1.5) - 0.7475).abs() < 0.02, "{}", p_best(1.0, 1.5));
    assert!((p_best(1.0, 2.5) - 0.6554).abs() < 0.02, "{}", p_best(1.0, 2.5));
    for sy in [0.5, 1.0, 1.5, 1.8, 1.95, 2.05, 2.2, 2.5, 4.0, 10.0] {
        let mut n = node(Condition::Ask);
        let req = tick(&mut n, 0.1, 1.0, &prediction(0.1, 1.0, sy, true));
        let want = 1.0 - p_best(1.0, f64::from(sy)) > 0.3;
        assert_eq!(req.is_some(), want, "sy {sy}: p_best {}", p_best(1.0, f64::from(sy)));
        assert_eq!(n.counters().requests, u64::from(want));
        if let Some(r) = req {
            assert_eq!(r.validate(), Ok(()));
            assert_eq!((r.id, r.options.clone(), r.deadline_s), (1, vec!["left".to_string(), "right".into()], 3.0));
            assert_eq!(r.header.stamp, t(0.1));
            assert!(r.question.contains("left or right"), "{}", r.question);
        }
    }
    // The threshold is the user's: at 0.2 the robot asks at sy = 1.5 (1 − 0.75 > 0.2).
    let mut n = ControlNode::new(
        Params::default(),
        Some(map()),
        NodeConfig { condition: Condition::Ask, ask_threshold: 0.2, ..NodeConfig::default() },
    );
    n.set_goal(Vec2::new(10.0, 4.0));
    assert!(tick(&mut n, 0.1, 1.0, &prediction(0.1, 1.0, 1.5, true)).is_some());
}

#[test]
fn none_when_the_predictor_is_sure_and_at_most_once_per_decision() {
    // Sure (sy = 0.5 N: p = Φ(2) = 0.98) all the way past the decision point: never.
    let mut n = node(Condition::Ask);
    for k in 1..=30 {
        let s = 0.1 * f64::from(k);
        assert!(tick(&mut n, s, 1.0 + 0.1 * f64::from(k), &prediction(s, 1.0, 0.5, true)).is_none(), "tick {k}");
    }
    assert_eq!(n.counters().requests, 0);
    // Unsure for 3 s: one request, on the first tick in range, none after.
    let mut n = node(Condition::Ask);
    let asked: Vec<u32> = (1..=30)
        .filter_map(|k| {
            let s = 0.1 * f64::from(k);
            tick(&mut n, s, 1.0 + 0.05 * f64::from(k), &prediction(s, 0.0, 3.0, true)).map(|r| r.id)
        })
        .collect();
    assert_eq!(asked, [1]);
    assert_eq!(n.counters().requests, 1);
}

#[test]
fn none_far_from_a_decision_behind_it_without_a_covariance_or_outside_ask() {
    let unsure = |s| prediction(s, 0.0, 3.0, true);
    // 3 m away (radius 2.5 m), and past it (behind the robot).
    for x in [0.0, 3.5] {
        let mut n = node(Condition::Ask);
        assert!(tick(&mut n, 0.1, x, &unsure(0.1)).is_none(), "x {x}");
    }
    // A point prediction carries no uncertainty: the node cannot tell, and does not ask.
    let mut n = node(Condition::Ask);
    assert!(tick(&mut n, 0.1, 1.0, &prediction(0.1, 0.0, 3.0, false)).is_none());
    // `both` never asks; nor does a stale prediction.
    let mut n = node(Condition::Both);
    assert!(tick(&mut n, 0.1, 1.0, &unsure(0.1)).is_none());
    let mut n = node(Condition::Ask);
    sensors(&mut n, 0.5, 1.0);
    n.on_prediction(&unsure(0.1)).unwrap();
    let out = n.tick(0.5);
    assert!(out.request.is_none() && out.fallback.is_some());
    // A route already pressed for: nothing to ask, then or after the press's validity
    // has run out (the person has said it).
    let mut n = node(Condition::Ask);
    sensors(&mut n, 0.05, 1.0);
    n.on_button(&ButtonCommand::new(Header::new(t(0.05), "handle"), Button::Left, 1.0, "handle")).unwrap();
    assert!(tick(&mut n, 0.1, 1.0, &unsure(0.1)).is_none());
    for k in 2..=40 {
        let s = 0.1 * f64::from(k);
        assert!(tick(&mut n, s, 1.0, &unsure(s)).is_none(), "asked at {s} s after an unasked press");
    }
    assert_eq!(n.counters().requests, 0);
}

fn reply(s: f64, button: Button, id: u32) -> ButtonCommand {
    ButtonCommand::new(Header::new(t(s), "handle"), button, 0.0, "handle").replying_to(id)
}

#[test]
fn answers_are_counted_in_time_late_unneeded_lapsed_and_stray() {
    // Leaning left (fy = 1 N, sy = 3 N: p(left) = Φ(1/3) = 0.63, asked; it leads the
    // right by more than the favourite's margin): the favoured answer is left.
    let mut n = node(Condition::Ask);
    let r = tick(&mut n, 0.1, 1.0, &prediction(0.1, 1.0, 3.0, true)).unwrap();
    n.set_clock(1.5);
    n.on_button(&reply(1.5, Button::Left, r.id)).unwrap();
    let c = n.counters();
    assert_eq!((c.requests, c.answered, c.late_answers, c.unneeded, c.lapsed, c.stray_replies), (1, 1, 0, 1, 0, 0));
    // The same request answered twice, and an id never asked: stray.
    n.set_clock(1.6);
    n.on_button(&reply(1.6, Button::Right, r.id)).unwrap();
    n.on_button(&reply(1.6, Button::Right, 9)).unwrap();
    assert_eq!(n.counters().stray_replies, 2);
    // The answer steers like any route press: the route intention is in force next tick.
    sensors(&mut n, 1.6, 1.0);
    let out = n.tick(1.6);
    assert!(out.diagnostics.unwrap().intentions.iter().any(|a| matches!(a.button, Button::Left | Button::Right)));

    // Unanswered past the 3 s deadline: lapsed; then answered late (and against the
    // prediction: needed).
    let mut n = node(Condition::Ask);
    let r = tick(&mut n, 0.1, 1.0, &prediction(0.1, 1.0, 3.0, true)).unwrap();
    sensors(&mut n, 3.2, 1.0);
    n.tick(3.2);
    assert_eq!(n.counters().lapsed, 1);
    n.set_clock(3.3);
    n.on_button(&reply(3.3, Button::Right, r.id)).unwrap();
    let c = n.counters();
    assert_eq!((c.answered, c.late_answers, c.unneeded, c.lapsed), (0, 1, 0, 1));
}

// The route probabilities, the favourite and the horizon mean, by hand.

#[test]
fn probabilities_split_by_direction_and_spread() {
    let dirs = [Vec2::new(0.0, 1.0), Vec2::new(0.0, -1.0)];
    // A firm push to the left with a small spread: left, surely.
    let p = route_probabilities(Vec2::new(5.0, 6.0), [1.0, 0.0, 1.0], &dirs, 2.0).unwrap();
    assert!(p[0] > 0.999 && (p[0] + p[1] - 1.0).abs() < 1e-12, "{p:?}");
    // Straight ahead, spread sideways: an even split.
    let p = route_probabilities(Vec2::new(8.0, 0.0), [1.0, 0.0, 9.0], &dirs, 2.0).unwrap();
    assert!((p[0] - 0.5).abs() < 1e-9, "{p:?}");
    // No force (under the minimum) with little spread: every option equally.
    let p = route_probabilities(Vec2::zeros(), [0.01, 0.0, 0.01], &dirs, 2.0).unwrap();
    assert!((p[0] - 0.5).abs() < 1e-9);
    // A point prediction (Σ = 0) is sure of its side; bad input gives none.
    assert_eq!(route_probabilities(Vec2::new(0.0, -3.0), [0.0; 3], &dirs, 2.0).unwrap(), vec![0.0, 1.0]);
    assert!(route_probabilities(Vec2::new(f64::NAN, 0.0), [1.0, 0.0, 1.0], &dirs, 2.0).is_none());
    assert!(route_probabilities(Vec2::zeros(), [1.0, 2.0, 1.0], &dirs, 2.0).is_none());
    assert!(route_probabilities(Vec2::zeros(), [1.0, 0.0, 1.0], &[], 2.0).is_none());
    // The probability of the left matches the normal law: mean y = 1 σ → Φ(1) = 0.8413
    // (the grid's step sets the error).
    let p = route_probabilities(Vec2::new(10.0, 1.0), [0.04, 0.0, 1.0], &dirs, 0.0).unwrap();
    assert!((p[0] - 0.8413).abs() < 0.01, "{p:?}");
}

#[test]
fn a_favourite_leads_by_the_margin() {
    assert_eq!(favourite(&[0.62, 0.38]), Some(0));
    assert_eq!(favourite(&[0.3, 0.25, 0.45]), Some(2));
    assert_eq!(favourite(&[0.52, 0.48]), None);
    assert_eq!(favourite(&[0.5, 0.5]), None);
    assert_eq!(favourite(&[]), None);
}

#[test]
fn the_mean_turns_with_the_heading() {
    let pred = ForcePrediction {
        horizon: 2,
        dt_s: 0.1,
        force_x: vec![2.0, 4.0],
        force_y: vec![0.0, 0.0],
        covariance_xx: vec![4.0, 4.0],
        covariance_xy: vec![0.0, 0.0],
        covariance_yy: vec![1.0, 1.0],
        ..Default::default()
    };
    let pose = Pose2::new(0.0, 0.0, std::f64::consts::FRAC_PI_2);
    let (m, c) = horizon_mean(&pred, &pose, false).unwrap();
    assert!((m - Vec2::new(0.0, 3.0)).norm() < 1e-9);
    assert!((c[0] - 1.0).abs() < 1e-9 && c[1].abs() < 1e-9 && (c[2] - 4.0).abs() < 1e-9, "{c:?}");
    assert_eq!(horizon_mean(&pred, &pose, true).unwrap().0, Vec2::new(3.0, 0.0));
    assert!(horizon_mean(&ForcePrediction { covariance_xx: vec![], ..pred }, &pose, false).is_none());
}
