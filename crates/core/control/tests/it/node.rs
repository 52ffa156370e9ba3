//! The controller node's safety fallbacks and merging rules.

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)]

use pia_control::{Condition, ControlNode, Fallback, NodeConfig, NodeError};
use pia_forcemodel::{Map, Params, Vec2};
use pia_msgs::{ButtonCommand, ForcePrediction, Header, Odometry, Quaternion, Time, Vector3, Wrench, WrenchStamped};
use proptest::prelude::*;

use crate::common;
use common::{scan, t};

fn odom(s: f64, x: f64, y: f64, yaw: f64) -> Odometry {
    let mut o = Odometry { header: Header::new(t(s), "odom"), ..Odometry::default() };
    o.pose.pose.position.x = x;
    o.pose.pose.position.y = y;
    o.pose.pose.orientation = Quaternion::from_yaw(yaw);
    o
}

fn wrench(s: f64, fx: f64, fy: f64) -> WrenchStamped {
    WrenchStamped {
        header: Header::new(t(s), "wrist_right_ft_link"),
        wrench: Wrench { force: Vector3::new(fx, fy, -0.75 * 9.80665), torque: Vector3::new(0.0, 0.0, 0.0) },
    }
}

fn prediction(s: f64, fx: f32, fy: f32) -> ForcePrediction {
    ForcePrediction {
        header: Header::new(t(s), "base_footprint"),
        dt_s: 0.1,
        horizon: 10,
        force_x: vec![fx; 10],
        force_y: vec![fy; 10],
        model_id: "test".into(),
        ..ForcePrediction::default()
    }
}

fn node(condition: Condition, map: Option<Map>) -> ControlNode {
    let mut n = ControlNode::new(Params::default(), map, NodeConfig { condition, ..NodeConfig::default() });
    n.set_goal(Vec2::new(5.0, 0.0));
    n
}

fn feed(n: &mut ControlNode, s: f64) {
    n.on_scan(&scan(s)).unwrap();
    n.on_odom(&odom(s, 0.0, 0.0, 0.0)).unwrap();
    n.on_wrench(&wrench(s, 2.0, 0.0)).unwrap();
}

#[test]
fn moves_with_fresh_sensors_and_stops_when_they_go_stale() {
    let mut n = node(Condition::Baseline, None);
    feed(&mut n, 0.0);
    let out = n.tick(0.1);
    assert!(out.fallback.is_none());
    assert!(out.twist.linear.x > 0.0);
    // 0.35 s after the last scan and odometry: older than 300 ms → zero velocity
    let out = n.tick(0.35);
    assert_eq!(out.twist.linear.x, 0.0);
    assert_eq!(out.twist.angular.z, 0.0);
    assert!(matches!(&out.fallback, Some(Fallback::StaleSensor { sensor, .. }) if sensor == "scan"), "{:?}", out.fallback);
    assert_eq!(n.counters().stale_sensor, 1);
    // a fresh scan but stale odometry still stops
    n.on_scan(&scan(0.4)).unwrap();
    let out = n.tick(0.45);
    assert!(matches!(&out.fallback, Some(Fallback::StaleSensor { sensor, .. }) if sensor == "odom"), "{:?}", out.fallback);
}

#[test]
fn no_goal_no_motion() {
    let mut n = ControlNode::new(Params::default(), None, NodeConfig::default());
    feed(&mut n, 0.0);
    let out = n.tick(0.0);
    assert_eq!(out.fallback, Some(Fallback::NoGoal));
    assert_eq!(out.twist.linear.x, 0.0);
}

#[test]
fn stale_or_lost_predictions_fall_back_to_the_force_model() {
    let map = Map::from_toml_str("[map]\nwidth_m = 12.0\nheight_m = 12.0\nwalls = [[2.0, 6.0, 9.0, 6.0]]\n").unwrap();
    let mut n =
        ControlNode::new(Params::default(), Some(map), NodeConfig { condition: Condition::Predictor, ..NodeConfig::default() });
    n.set_goal(Vec2::new(5.5, 9.0));
    let feed_at = |n: &mut ControlNode, s: f64| {
        n.on_scan(&scan(s)).unwrap();
        n.on_odom(&odom(s, 5.5, 3.0, std::f64::consts::FRAC_PI_2)).unwrap();
    };
    feed_at(&mut n, 0.0);
    // no prediction yet
    let out = n.tick(0.0);
    assert!(matches!(out.fallback, Some(Fallback::StalePrediction { .. })));
    assert!(out.hint.is_none() && out.twist.linear.x >= 0.0);
    // a fresh prediction pointing to the robot's right (−y in the base frame) gives a hint
    n.on_prediction(&prediction(0.05, 0.0, -6.0)).unwrap();
    feed_at(&mut n, 0.1);
    let out = n.tick(0.1);
    let hint = out.hint.expect("a hint from a fresh prediction");
    assert!(hint.x > 5.5 + 0.9, "robot faces +y, its right is +x: {hint}");
    assert_eq!(n.counters().prediction_used, 1);
    // 250 ms later the same prediction is too old
    feed_at(&mut n, 0.3);
    let out = n.tick(0.3);
    assert!(matches!(out.fallback, Some(Fallback::StalePrediction { age_s }) if age_s > 0.2));
    assert!(out.hint.is_none());
    // liveliness lost: the force model alone, and the robot still moves
    n.on_prediction(&prediction(0.35, 0.0, -6.0)).unwrap();
    n.set_predictor_alive(false);
    feed_at(&mut n, 0.4);
    let out = n.tick(0.4);
    assert_eq!(out.fallback, Some(Fallback::PredictorLost));
    assert!(out.hint.is_none());
    assert!(out.diagnostics.is_some());
    assert_eq!(n.counters().predictor_lost, 1);
}

#[test]
fn buttons_only_count_in_conditions_with_buttons() {
    let press = ButtonCommand::new(Header::new(t(0.0), "handle"), pia_msgs::Button::TakeControl, 0.0, "handle");
    let mut n = node(Condition::Baseline, None);
    n.on_button(&press).unwrap();
    feed(&mut n, 0.0);
    let out = n.tick(0.0);
    assert_eq!(n.counters().ignored_buttons, 1);
    assert!(out.diagnostics.unwrap().intentions.is_empty());
    let mut n = node(Condition::Buttons, None);
    n.on_button(&press).unwrap();
    feed(&mut n, 0.0);
    let out = n.tick(0.0);
    assert_eq!(out.diagnostics.unwrap().intentions.len(), 1);
    let mut bad = press.clone();
    bad.command = 42;
    assert_eq!(n.on_button(&bad), Err(NodeError::UnknownButton(42)));
    assert_eq!(n.counters().malformed, 1);
}

#[test]
fn out_of_order_and_non_finite_messages_are_dropped_and_counted() {
    let mut n = node(Condition::Baseline, None);
    feed(&mut n, 1.0);
    assert!(matches!(n.on_scan(&scan(0.5)), Err(NodeError::OutOfOrder { .. })));
    assert!(matches!(n.on_wrench(&wrench(0.5, 1.0, 0.0)), Err(NodeError::OutOfOrder { .. })));
    assert!(matches!(n.on_wrench(&wrench(1.1, f64::NAN, 0.0)), Err(NodeError::NotFinite { .. })));
    assert!(matches!(n.on_odom(&odom(1.1, f64::INFINITY, 0.0, 0.0)), Err(NodeError::NotFinite { .. })));
    let mut p = prediction(1.1, 1.0, 0.0);
    p.force_x.pop();
    assert!(matches!(n.on_prediction(&p), Err(NodeError::BadPrediction(_))));
    let c = n.counters();
    assert_eq!((c.out_of_order, c.malformed), (2, 3));
    // the newest good data still drives the robot
    let out = n.tick(1.1);
    assert!(out.fallback.is_none() && out.twist.linear.x > 0.0);
}

proptest! {
    /// Whatever arrives (garbage values, any order), the command is finite and within limits.
    #[test]
    fn any_message_sequence_keeps_the_limits(
        events in prop::collection::vec((0u8..6, -5.0f64..5.0, prop_oneof![-50.0f64..50.0, Just(f64::NAN)], -50.0f64..50.0), 1..60)
    ) {
        let p = Params::default();
        let mut n = node(Condition::Both, None);
        let mut now = 0.0;
        for (kind, dt, a, b) in events {
            now += dt.abs() * 0.05;
            let _ = match kind {
                0 => n.on_scan(&scan(now)),
                1 => n.on_odom(&odom(now, a, b, a)),
                2 => n.on_wrench(&wrench(now, a, b)),
                3 => n.on_prediction(&prediction(now, a as f32, b as f32)),
                4 => n.on_button(&ButtonCommand { command: (a.abs() as u8) % 8, ..ButtonCommand::default() }),
                _ => Ok(()),
            };
            let out = n.tick(now);
            let (v, w) = (out.twist.linear.x, out.twist.angular.z);
            prop_assert!(v.is_finite() && w.is_finite());
            prop_assert!(v <= p.controller.v_lin_max + 1e-9 && v >= -p.controller.v_lin_back_max - 1e-9);
            prop_assert!(w.abs() <= p.controller.v_ang_max + 1e-9);
        }
    }
}

#[test]
fn button_wire_codes_round_trip() {
    // The force model's buttons are the wire's: one mapping, in pia-msgs.
    for b in pia_forcemodel::Button::ALL {
        assert_eq!(pia_msgs::Button::try_from(b.code()), Ok(b));
    }
    assert!(pia_msgs::Button::try_from(6).is_err());
}

#[test]
fn stamps_from_the_future_are_refused_and_never_become_the_newest() {
    let mut n = node(Condition::Both, None);
    n.set_predictor_alive(true);
    feed(&mut n, 1.0);
    n.tick(1.0);
    // One forged far-future stamp per input: refused, counted, and the clock goes on.
    let far = 2.0e9;
    assert!(matches!(n.on_scan(&scan(far)), Err(NodeError::FromTheFuture { topic: "scan", .. })));
    assert!(matches!(n.on_odom(&odom(far, 0.0, 0.0, 0.0)), Err(NodeError::FromTheFuture { .. })));
    assert!(matches!(n.on_wrench(&wrench(far, 1.0, 0.0)), Err(NodeError::FromTheFuture { .. })));
    assert!(matches!(n.on_prediction(&prediction(far, 30.0, 0.0)), Err(NodeError::FromTheFuture { .. })));
    let mut b = ButtonCommand { command: 1, ..ButtonCommand::default() };
    b.header.stamp = t(far);
    assert!(matches!(n.on_button(&b), Err(NodeError::FromTheFuture { topic: "buttons", .. })));
    assert_eq!(n.counters().future_stamps, 5);
    // The genuine messages of the next tick are still taken (the forged ones did not become "the newest").
    feed(&mut n, 1.1);
    n.on_prediction(&prediction(1.1, 3.0, 0.0)).unwrap();
    let out = n.tick(1.1);
    assert!(out.fallback.is_none() && out.twist.linear.x > 0.0, "{:?}", out.fallback);
    // Within the tolerance (a sensor before its tick's clock): kept.
    n.on_scan(&scan(1.1 + 0.4)).unwrap();
}

#[test]
fn nanoseconds_of_a_second_or_more_are_not_a_stamp() {
    let mut n = node(Condition::Baseline, None);
    let mut s = scan(1.0);
    s.header.stamp = Time::new(1, 1_500_000_000);
    assert!(matches!(n.on_scan(&s), Err(NodeError::BadStamp { topic: "scan", .. })));
    let mut o = odom(1.0, 0.0, 0.0, 0.0);
    o.header.stamp = Time::new(-3, 0);
    assert!(matches!(n.on_odom(&o), Err(NodeError::BadStamp { .. })));
    assert_eq!(n.counters().malformed, 2);
}

#[test]
fn messages_held_before_the_clock_was_known_are_judged_at_the_first_tick() {
    let mut n = node(Condition::Baseline, None);
    // No clock yet: taken, but at the first tick they are a day ahead and dropped.
    feed(&mut n, 86_400.0);
    let out = n.tick(1.0);
    assert!(matches!(out.fallback, Some(Fallback::StaleSensor { .. })), "{:?}", out.fallback);
    assert_eq!(n.counters().future_stamps, 3);
    feed(&mut n, 1.05);
    assert!(n.tick(1.1).fallback.is_none());
}

#[test]
fn a_robot_clock_running_ahead_is_named_with_its_offset() {
    let mut n = node(Condition::Baseline, None);
    n.tick(100.0);
    // The robot's clock runs 5 s ahead (no NTP): every sensor message is refused...
    for k in 0..5 {
        let now = 100.0 + 0.1 * f64::from(k);
        n.set_clock(now);
        let _ = n.on_scan(&scan(now + 5.0));
        let _ = n.on_odom(&odom(now + 5.0, 0.0, 0.0, 0.0));
        let out = n.tick(now);
        assert_eq!(out.twist.linear.x, 0.0);
        // ... and the node says why, with the offset, instead of a plain stale sensor.
        if k > 0 {
            match out.fallback {
                Some(Fallback::ClockAhead { ahead_s, .. }) => assert!((ahead_s - 5.0).abs() < 0.01, "{ahead_s}"),
                other => panic!("{other:?}"),
            }
        }
    }
}

#[test]
fn implausible_values_and_press_floods_are_refused() {
    let mut n = node(Condition::Buttons, None);
    feed(&mut n, 1.0);
    assert!(matches!(n.on_wrench(&wrench(1.01, 1.0e308, 0.0)), Err(NodeError::Implausible { field: "wrench.force", .. })));
    assert!(matches!(n.on_odom(&odom(1.01, 1.0e20, 0.0, 0.0)), Err(NodeError::Implausible { .. })));
    let mut o = odom(1.01, 0.0, 0.0, 0.0);
    o.twist.twist.linear.x = 300.0;
    assert!(matches!(n.on_odom(&o), Err(NodeError::Implausible { field: "twist.linear.x", .. })));
    assert!(matches!(n.on_prediction(&prediction(1.01, 1.0e30, 0.0)), Err(NodeError::Implausible { .. })));
    let mut s = scan(1.01);
    s.ranges = vec![1.0; pia_forcemodel::LIMITS.beams + 1];
    assert!(matches!(n.on_scan(&s), Err(NodeError::BadScan(_))));
    assert_eq!(n.counters().implausible, 4);
    let press = ButtonCommand { command: 1, header: Header::new(t(1.0), "handle"), ..ButtonCommand::default() };
    let taken = (0..1000).filter(|_| n.on_button(&press).is_ok()).count();
    assert_eq!(taken, pia_forcemodel::LIMITS.buttons);
    // The robot still drives on the plausible data.
    let out = n.tick(1.05);
    assert!(out.fallback.is_none() && out.twist.linear.x.is_finite());
}

#[test]
fn the_config_keeps_the_future_tolerance_above_one_period() {
    let rate = Params::default().controller.rate_hz;
    assert!(NodeConfig::default().validate(rate).is_ok());
    let e = NodeConfig { future_tolerance_s: 0.05, ..NodeConfig::default() }.validate(rate).unwrap_err();
    assert_eq!(e.field, "future_tolerance_s");
    assert!(NodeConfig { sensor_timeout_s: f64::NAN, ..NodeConfig::default() }.validate(rate).is_err());
}

fn goal_pose(s: f64, frame: &str, x: f64, y: f64) -> pia_msgs::PoseStamped {
    let mut g = pia_msgs::PoseStamped { header: Header::new(t(s), frame), ..Default::default() };
    (g.pose.position.x, g.pose.position.y) = (x, y);
    g
}

/// An empty 4 × 4 m grid at origin (-2, -2) with a wall of cells across x = 0 from y = -2 to y = 1.
fn grid() -> pia_msgs::OccupancyGrid {
    let (w, h, r) = (40u32, 40u32, 0.1f32);
    let mut data = vec![0i8; (w * h) as usize];
    for j in 0..30 {
        data[j * w as usize + 20] = 100;
    }
    let mut g = pia_msgs::OccupancyGrid { header: Header::new(t(0.0), "map"), data, ..Default::default() };
    (g.info.width, g.info.height, g.info.resolution) = (w, h, r);
    (g.info.origin.position.x, g.info.origin.position.y) = (-2.0, -2.0);
    g.info.origin.orientation = Quaternion::from_yaw(0.0);
    g
}

/// `--scenario ros`: no goal, no motion; the goal and the map come from ROS messages,
/// checked like every other input.
#[test]
fn the_goal_and_the_map_from_ros() {
    let mut n = ControlNode::new(Params::default(), None, NodeConfig::default());
    n.on_scan(&scan(1.0)).unwrap();
    n.on_odom(&odom(1.0, -1.0, -1.0, 0.0)).unwrap();
    assert_eq!(n.tick(1.0).fallback, Some(Fallback::NoGoal));
    // A goal in another frame, or not finite, or beyond the plausible, is refused and counted.
    assert!(matches!(n.on_goal_pose(&goal_pose(1.0, "odom", 1.0, -1.0)), Err(NodeError::Frame { .. })));
    assert!(matches!(n.on_goal_pose(&goal_pose(1.0, "map", f64::NAN, 0.0)), Err(NodeError::NotFinite { .. })));
    assert!(n.on_goal_pose(&goal_pose(1.0, "map", 1e9, 0.0)).is_err());
    assert_eq!(n.goal(), None);
    n.on_goal_pose(&goal_pose(1.0, "map", 1.0, -1.0)).unwrap();
    assert_eq!(n.goal(), Some(Vec2::new(1.0, -1.0)));
    // A grid whose cells do not match its size makes no map.
    let mut bad = grid();
    bad.data.pop();
    assert!(matches!(n.on_map(&bad), Err(NodeError::BadMap(_))));
    assert!(n.controller().map().is_none());
    n.on_map(&grid()).unwrap();
    let map = n.controller().map().expect("the map");
    assert_eq!(map.spec().origin, [-2.0, -2.0]);
    // The wall's cells are solid in the map's frame; the goal side is free.
    assert_eq!(map.distance_to_solid(&Vec2::new(0.05, -1.0)), 0.0);
    assert!(map.distance_to_solid(&Vec2::new(1.0, -1.0)) > 0.5);
    let c = n.counters();
    assert_eq!((c.maps, c.malformed, c.implausible), (1, 3, 1));
    // With both, the node drives.
    n.on_scan(&scan(1.1)).unwrap();
    n.on_odom(&odom(1.1, -1.0, -1.0, 0.0)).unwrap();
    assert_eq!(n.tick(1.1).fallback, None);
}

#[test]
fn the_published_diagnostics_carry_the_ticks_state_or_say_it_had_none() {
    let mut n = node(Condition::Baseline, None);
    feed(&mut n, 0.0);
    let out = n.tick(0.1);
    let d = out.diagnostics.as_ref().unwrap();
    let text = pia_control::tick_diagnostics(0.1, Some(d), out.fallback.as_ref(), out.hint).to_json();
    let back = pia_msgs::TickDiagnostics::from_json(&text).unwrap();
    let s = back.state.unwrap();
    assert_eq!((back.t, back.cmd, s.role, s.plan), (0.1, d.cmd_vel, d.role, d.plan));
    assert_eq!(s.human_force_c, [d.human_force_c.x, d.human_force_c.y]);
    // The planner's whole route, the waypoint on it.
    assert!(!s.path.is_empty(), "a route to the goal: {text}");
    assert_eq!(s.path, d.path.iter().map(|p| [p.x, p.y]).collect::<Vec<_>>());
    assert!(s.waypoint.is_some_and(|w| s.path.contains(&w)), "{text}");
    assert!(back.cmd.linear > 0.0 && back.cmd.linear == out.twist.linear.x);
    // Stale sensors: the node stopped before the model ran.
    let out = n.tick(0.5);
    assert!(out.diagnostics.is_none());
    let text = pia_control::tick_diagnostics(0.5, None, out.fallback.as_ref(), out.hint).to_json();
    let back = pia_msgs::TickDiagnostics::from_json(&text).unwrap();
    assert_eq!((back.state, back.cmd), (None, pia_msgs::Velocity::default()));
    assert!(matches!(back.fallback, Some(Fallback::StaleSensor { .. })), "{text}");
    // The environment force and the goal as the node publishes them.
    let env = pia_control::env_force_msg(d, 0.1);
    assert_eq!((env.wrench.force.x, env.wrench.force.y), (d.env_force_norm.x, d.env_force_norm.y));
    assert_eq!(env.header.frame_id, pia_control::MAP_FRAME);
    let g = pia_control::goal_pose(Vec2::new(5.0, -1.0), 0.1);
    assert_eq!((g.pose.position.x, g.pose.position.y, g.pose.orientation.w), (5.0, -1.0, 1.0));
}

#[test]
fn a_node_setup_builds_the_node_or_says_what_is_wrong() {
    use pia_control::{NodeSetup, SetupError};
    let n = NodeSetup { goal: Some(Vec2::new(4.0, 1.0)), ..NodeSetup::default() }.build().unwrap();
    assert_eq!(n.goal(), Some(Vec2::new(4.0, 1.0)));
    assert_eq!(NodeSetup::default().build().unwrap().goal(), None);
    let e = NodeSetup { goal: Some(Vec2::new(f64::NAN, 0.0)), ..NodeSetup::default() }.build().unwrap_err();
    assert!(matches!(e, SetupError::Goal { .. }), "{e}");
    let mut params = Params::default();
    params.controller.v_lin_max = -1.0;
    let e = NodeSetup { params, ..NodeSetup::default() }.build().unwrap_err();
    assert!(matches!(e, SetupError::Params(_)), "{e}");
    let node = NodeConfig { ask_threshold: 1.5, ..NodeConfig::default() };
    let e = NodeSetup { node, ..NodeSetup::default() }.build().unwrap_err();
    assert!(matches!(e, SetupError::Node(_)), "{e}");
}

#[test]
fn round_one_conditions_set_the_role_and_paper_is_refused() {
    use pia_control::{Condition, NodeSetup, SetupError};
    use pia_forcemodel::RobotRole;
    let built = |condition| {
        let node = NodeConfig { condition, ..NodeConfig::default() };
        NodeSetup { node, ..NodeSetup::default() }.build()
    };
    let role = |c| built(c).unwrap().controller().params().situation.robot_role;
    assert_eq!(role(Condition::Leader), RobotRole::Leader);
    assert_eq!(role(Condition::Follower), RobotRole::Follower);
    assert_eq!(role(Condition::Both), Params::default().situation.robot_role);
    for c in [Condition::Leader, Condition::Follower] {
        assert!(!c.uses_predictor() && !c.uses_buttons(), "{c} merges as baseline");
    }
    let e = built(Condition::Paper).unwrap_err();
    assert!(matches!(&e, SetupError::Node(n) if n.field == "condition"), "{e}");
    assert!(e.to_string().contains("scenario's own condition"), "{e}");
}
