#![allow(clippy::unwrap_used, clippy::expect_used)]

use pia_msgs::{Configuration, ControllerState, PlanStatus, Role, TickDiagnostics, Velocity};

use super::*;
use crate::scene::{CHI2_2_90, METRES_PER_NEWTON, force_arrow, prediction_entity, scene};

fn tick(t: f64) -> TickDiagnostics {
    TickDiagnostics {
        schema: pia_msgs::DIAGNOSTICS_SCHEMA_VERSION,
        t,
        cmd: Velocity { linear: 0.2, angular: 0.0 },
        fallback: None,
        hint: Some([0.0, 1.0]),
        state: Some(ControllerState {
            role: Role::Collaborative,
            i_im: 0.9,
            phi_deg: Some(10.0),
            human_force_c: [3.0, 4.0],
            env_force_norm: [0.0, -2.0],
            task_force_norm: [1.0, 1.0],
            waypoint: Some([2.0, 0.0]),
            path: vec![[2.0, 0.0], [4.0, 1.0]],
            plan: PlanStatus::Ok,
            yielded_route: None,
            configuration: Configuration::SideBySide,
            intentions: vec![pia_msgs::Button::Left],
            stop: None,
            approach_limit: Some(0.3),
            approach_point: Some([1.0, 0.0]),
            partner_behind: false,
            virtual_obstacles: vec![[3.0, 1.0, 0.4]],
            subgoals: vec![[4.0, 2.0], [6.0, 2.0]],
        }),
    }
}

fn yaw_of(p: &foxglove::messages::Pose) -> f64 {
    let q = p.orientation.as_ref().unwrap();
    2.0 * q.z.atan2(q.w)
}

#[test]
fn a_force_is_an_arrow_as_long_and_as_turned_as_the_force_with_its_newtons_as_metadata() {
    let e = force_arrow("human_force", 1.5, [1.0, 2.0], [3.0, 4.0], (1.0, 0.0, 0.0));
    let a = &e.arrows[0];
    assert!((a.shaft_length + a.head_length - 5.0 * METRES_PER_NEWTON).abs() < 1e-12);
    assert!((yaw_of(a.pose.as_ref().unwrap()) - 4f64.atan2(3.0)).abs() < 1e-12);
    let at = a.pose.as_ref().unwrap().position.as_ref().unwrap();
    assert_eq!((at.x, at.y), (1.0, 2.0));
    let md: Vec<(&str, f64)> = e.metadata.iter().map(|kv| (kv.key.as_str(), kv.value.parse().unwrap())).collect();
    assert_eq!(md, [("fx_n", 3.0), ("fy_n", 4.0)]);
    let ts = e.timestamp.unwrap();
    assert_eq!((ts.sec(), ts.nsec()), (1, 500_000_000));
    // No force: no arrow, the value still said; a non-finite force draws nothing.
    assert!(force_arrow("f", 0.0, [0.0, 0.0], [0.0, 0.0], (1.0, 0.0, 0.0)).arrows.is_empty());
    assert!(force_arrow("f", 0.0, [0.0, 0.0], [f64::NAN, 1.0], (1.0, 0.0, 0.0)).arrows.is_empty());
}

#[test]
fn the_prediction_is_turned_into_the_map_frame_with_each_steps_90_percent_ellipse() {
    let p = ForcePrediction {
        force_x: vec![10.0, 20.0],
        force_y: vec![0.0, 0.0],
        covariance_xx: vec![4.0, 4.0],
        covariance_xy: vec![0.0, 0.0],
        covariance_yy: vec![1.0, 1.0],
        ..ForcePrediction::default()
    };
    // The robot faces +y: a forward force points along the map's +y.
    let robot = Planar { x: 1.0, y: 1.0, yaw: std::f64::consts::FRAC_PI_2 };
    let e = prediction_entity(0.0, robot, &p);
    let tips = &e.lines[0].points;
    assert_eq!(tips.len(), 3);
    assert!((tips[2].x - 1.0).abs() < 1e-9 && (tips[2].y - (1.0 + 20.0 * METRES_PER_NEWTON)).abs() < 1e-9);
    // Each step's region: semi-axes √(χ²·λ) along the turned eigen-axes (σx² = 4 now along y).
    assert_eq!(e.lines.len(), 3);
    let ring = &e.lines[1].points;
    let (cx, cy) = (tips[1].x, tips[1].y);
    let far = ring.iter().map(|q| ((q.x - cx).powi(2) + (q.y - cy).powi(2)).sqrt()).fold(0.0, f64::max);
    assert!((far - (4.0 * CHI2_2_90).sqrt() * METRES_PER_NEWTON).abs() < 1e-9, "{far}");
    let along_y = ring.iter().map(|q| (q.y - cy).abs()).fold(0.0, f64::max);
    assert!((along_y - far).abs() < 1e-9, "the long axis is the map's y");
    // Without covariances, the path alone.
    let bare = ForcePrediction { force_x: vec![1.0], force_y: vec![1.0], ..ForcePrediction::default() };
    assert_eq!(prediction_entity(0.0, robot, &bare).lines.len(), 1);
}

#[test]
fn the_scene_shows_what_the_tick_knew_and_nothing_it_did_not() {
    let d = tick(2.0);
    let decisions = [[5.0, 0.0]];
    let full = SceneInput {
        stamp_s: None,
        tick: Some(&d),
        robot: Some(Planar::default()),
        human: Some(Planar { x: -0.5, y: 0.6, yaw: 0.0 }),
        prediction: None,
        goal: Some([9.0, 0.0]),
        decisions: &decisions,
    };
    let ids: Vec<String> = scene(&full).entities.into_iter().map(|e| e.id).collect();
    for id in
        ["robot", "human_force", "env_force", "task_force", "waypoint", "state", "button_effects", "human", "goal_and_decisions"]
    {
        assert!(ids.contains(&id.to_string()), "{id}: {ids:?}");
    }
    // The buttons' effects where they are: the virtual obstacle's disk, the route's vias.
    let effects = scene(&full).entities.into_iter().find(|e| e.id == "button_effects").unwrap();
    let c = &effects.cylinders[0];
    let at = c.pose.as_ref().unwrap().position.as_ref().unwrap();
    assert_eq!((at.x, at.y, c.size.as_ref().unwrap().x), (3.0, 1.0, 0.8));
    let vias: Vec<(f64, f64)> =
        effects.spheres.iter().map(|s| s.pose.as_ref().unwrap().position.as_ref().unwrap()).map(|p| (p.x, p.y)).collect();
    assert_eq!(vias, [(4.0, 2.0), (6.0, 2.0)]);
    // The planner's whole route from the robot on, beside the line to the waypoint.
    let w = scene(&full).entities.into_iter().find(|e| e.id == "waypoint").unwrap();
    let route: Vec<Vec<(f64, f64)>> = w.lines.iter().map(|l| l.points.iter().map(|p| (p.x, p.y)).collect()).collect();
    assert_eq!(route, [vec![(0.0, 0.0), (2.0, 0.0)], vec![(0.0, 0.0), (2.0, 0.0), (4.0, 1.0)]]);
    assert!(!ids.contains(&"prediction".to_string()));
    // A fallback tick (no state) and no known robot pose: no forces drawn, no guesses.
    let mut bare = tick(2.1);
    bare.state = None;
    let ids: Vec<String> =
        scene(&SceneInput { tick: Some(&bare), ..SceneInput::default() }).entities.into_iter().map(|e| e.id).collect();
    assert_eq!(ids, ["goal_and_decisions"]);
}

#[test]
fn the_state_schema_describes_every_field_the_diagnostics_write() {
    let schema: serde_json::Value = serde_json::from_str(state::STATE_SCHEMA).unwrap();
    let props = schema["properties"].as_object().unwrap();
    let written: serde_json::Value = serde_json::from_str(&tick(1.0).to_json()).unwrap();
    for key in written.as_object().unwrap().keys() {
        assert!(props.contains_key(key), "{key} is written but not in the schema");
    }
    for key in props.keys() {
        assert!(written.get(key).is_some(), "{key} is in the schema but never written");
    }
    // Each enum lists exactly the wire names.
    let roles: Vec<&str> = schema["properties"]["role"]["enum"].as_array().unwrap().iter().map(|v| v.as_str().unwrap()).collect();
    assert_eq!(roles, Role::ALL.map(|r| r.as_str()));
    let buttons: Vec<&str> =
        schema["properties"]["intentions"]["items"]["enum"].as_array().unwrap().iter().map(|v| v.as_str().unwrap()).collect();
    assert_eq!(buttons, pia_msgs::Button::ALL.map(|b| b.as_str()));
}

#[test]
fn a_view_binds_to_the_loopback_unless_told_and_refuses_an_empty_queue() {
    let remote = ViewOptions { addr: "0.0.0.0:0".parse().unwrap(), ..ViewOptions::default() };
    assert!(matches!(View::start(&remote, ViewStatic::default()), Err(ViewError::NotLoopback(_))));
    let empty = ViewOptions { addr: "127.0.0.1:0".parse().unwrap(), queue: 0, ..ViewOptions::default() };
    assert!(matches!(View::start(&empty, ViewStatic::default()), Err(ViewError::EmptyQueue)));
}

#[test]
fn every_message_is_published_or_counted_as_dropped_and_bad_diagnostics_are_counted() {
    let opts = ViewOptions { addr: "127.0.0.1:0".parse().unwrap(), queue: 4, publish_unwatched: true, ..ViewOptions::default() };
    let v = View::start(&opts, ViewStatic::default()).unwrap();
    assert!(v.url().starts_with("ws://127.0.0.1:") && !v.url().ends_with(":0"), "{}", v.url());
    let good = RunMessage::Diagnostics(pia_msgs::StringMsg { data: tick(0.1).to_json() });
    let bad = RunMessage::Diagnostics(pia_msgs::StringMsg { data: "{\"t\": \"not a tick\"}".into() });
    // Bursts of ten (a bad one last) faster than the publishing thread looks: the
    // queue of four keeps the newest of each burst and drops the rest.
    for i in 0..2000u64 {
        v.send(i, if i % 10 == 9 { bad.clone() } else { good.clone() });
        if i % 10 == 9 {
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
    }
    let r = v.stop();
    assert_eq!(r.sent, 2000);
    // Each diagnostics message that was not dropped is drawn or counted as bad: nothing
    // vanishes between the queue and the wire.
    assert_eq!(r.ticks + r.bad_diagnostics + r.dropped, 2000, "{r:?}");
    assert!(r.ticks > 0 && r.bad_diagnostics > 0 && r.dropped > 0, "{r:?}");
    assert_eq!(r.encode_errors, 0);
}

#[test]
fn a_view_nobody_watches_queues_nothing_but_the_static_transforms() {
    let v = View::start(&ViewOptions { addr: "127.0.0.1:0".parse().unwrap(), ..ViewOptions::default() }, ViewStatic::default())
        .unwrap();
    let good = RunMessage::Diagnostics(pia_msgs::StringMsg { data: tick(0.1).to_json() });
    let tf_static = RunMessage::TfStatic(pia_msgs::TFMessage { transforms: vec![] });
    v.send(0, tf_static);
    for i in 1..=100u64 {
        v.send(i, good.clone());
    }
    let r = v.stop();
    assert_eq!((r.sent, r.unwatched, r.ticks, r.dropped), (101, 100, 0, 0), "{r:?}");
    assert_eq!(r.published, 1, "the static transforms, kept for a client that joins: {r:?}");
}

#[test]
fn the_layout_names_only_topics_and_fields_the_view_publishes() {
    let layout: serde_json::Value = serde_json::from_str(include_str!("../../../../docs/foxglove/pia.json")).unwrap();
    let topics = Topics::default();
    let mut known: Vec<String> = TopicKind::ALL.iter().map(|k| k.topic(&topics).to_string()).collect();
    known.extend([MAP_TOPIC, SCENE_TOPIC, STATE_TOPIC].map(String::from));
    let schema: serde_json::Value = serde_json::from_str(state::STATE_SCHEMA).unwrap();
    let mut paths = 0;
    for (id, panel) in layout["configById"].as_object().unwrap() {
        let mut refs: Vec<String> = panel["paths"]
            .as_array()
            .map_or(Vec::new(), |ps| ps.iter().map(|p| p["value"].as_str().unwrap().to_string()).collect());
        refs.extend(panel["topicPath"].as_str().map(String::from));
        refs.extend(panel["topics"].as_object().map_or(Vec::new(), |t| t.keys().cloned().collect()));
        for r in refs {
            let topic = r.split('.').next().unwrap();
            assert!(known.iter().any(|k| k == topic), "{id}: {r} is no topic the view publishes");
            if topic == STATE_TOPIC
                && let Some(field) = r.split('.').nth(1)
            {
                let field = field.split('[').next().unwrap();
                assert!(schema["properties"].get(field).is_some(), "{id}: {r} is no field of the state");
            }
            paths += 1;
        }
    }
    assert!(paths > 10, "{paths}");
}

#[test]
fn a_recording_without_diagnostics_is_drawn_from_its_odometry_and_one_with_them_per_tick() {
    let odom = |t_ns: u64| {
        let mut o = pia_msgs::Odometry::default();
        o.header.stamp = pia_msgs::Time::from_nanos(t_ns).unwrap();
        o.pose.pose.position.x = t_ns as f64 * 1e-9;
        RunMessage::Odom(Box::new(o))
    };
    let dir = std::env::temp_dir().join(format!("pia-view-odom-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // A lab's bag: 3 s of odometry at 10 Hz and nothing of the controller's.
    let bag: Vec<(u64, RunMessage)> = (1..=30u64).map(|k| (k * 100_000_000, odom(k * 100_000_000))).collect();
    let r = export(bag, &Topics::default(), &ViewStatic::default(), &dir.join("bag.mcap")).unwrap();
    // Once a second has passed without a tick's (from the first odometry on): from the
    // 12th message on.
    assert_eq!((r.ticks, r.odometry_scenes, r.bad_diagnostics), (0, 19, 0), "a scene per odometry message: {r:?}");
    // A pia run: each tick's diagnostics beside its odometry: one scene per tick.
    let run: Vec<(u64, RunMessage)> = (1..=30u64)
        .flat_map(|k| {
            let t = k * 100_000_000;
            [(t, odom(t)), (t, RunMessage::Diagnostics(pia_msgs::StringMsg { data: tick(t as f64 * 1e-9).to_json() }))]
        })
        .collect();
    let r = export(run, &Topics::default(), &ViewStatic::default(), &dir.join("run.mcap")).unwrap();
    assert_eq!((r.ticks, r.odometry_scenes), (30, 0), "{r:?}");
    let _ = std::fs::remove_dir_all(&dir);
}
