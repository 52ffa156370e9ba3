//! `/pia/diagnostics` as one typed struct: what the controller writes reads back,
//! older recordings' forms still read, and text that is no tick's diagnostics is refused.

use std::borrow::Cow;

use pia_msgs::{
    Button, Configuration, ControllerState, DIAGNOSTICS_SCHEMA_VERSION, Fallback, PlanStatus, Role, StopReason, TickDiagnostics,
    Velocity,
};

fn state() -> ControllerState {
    ControllerState {
        role: Role::Adversarial,
        i_im: -0.4,
        phi_deg: Some(171.0),
        human_force_c: [-3.0, 0.5],
        env_force_norm: [0.1, -0.2],
        task_force_norm: [1.0, 0.0],
        waypoint: Some([2.0, 1.0]),
        path: vec![[2.0, 0.0], [4.0, 1.0]],
        plan: PlanStatus::Ok,
        yielded_route: Some("left".into()),
        configuration: Configuration::HumanBehind,
        intentions: vec![Button::NotThisPath, Button::Left],
        stop: Some(StopReason::Adversarial { for_s: 2.5 }),
        approach_limit: Some(0.2),
        approach_point: Some([1.5, 0.0]),
        partner_behind: true,
        virtual_obstacles: vec![[1.0, 2.0, 0.3]],
        subgoals: vec![[3.0, 1.0]],
    }
}

#[test]
fn a_full_tick_round_trips_with_its_schema_version() {
    let d = TickDiagnostics {
        schema: DIAGNOSTICS_SCHEMA_VERSION,
        t: 12.3,
        cmd: Velocity { linear: 0.25, angular: -0.1 },
        fallback: Some(Fallback::StalePrediction { age_s: 0.31 }),
        hint: Some([0.0, 1.0]),
        state: Some(state()),
    };
    let text = d.to_json();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    // The wire names readers and ROS tools see.
    assert_eq!(v["role"], "adversarial");
    assert_eq!(v["configuration"], "human_behind");
    assert_eq!(v["intentions"], serde_json::json!(["not_this_path", "left"]));
    assert_eq!(v["fallback"]["fallback"], "stale_prediction");
    assert_eq!(v["stop"]["reason"], "adversarial");
    assert_eq!(v["cmd"]["linear"], 0.25);
    assert_eq!(v["schema"], DIAGNOSTICS_SCHEMA_VERSION);
    assert_eq!(TickDiagnostics::from_json(&text).unwrap(), d);
}

#[test]
fn a_tick_stopped_before_the_model_ran_has_no_state_and_an_infinite_age_survives_json() {
    let d = TickDiagnostics {
        schema: DIAGNOSTICS_SCHEMA_VERSION,
        t: 0.3,
        cmd: Velocity::default(),
        fallback: Some(Fallback::StaleSensor { sensor: Cow::Borrowed("odom"), age_s: f64::INFINITY }),
        hint: None,
        state: None,
    };
    let text = d.to_json();
    assert!(!text.contains("role"), "{text}");
    assert!(text.contains("\"age_s\":null"), "{text}");
    let back = TickDiagnostics::from_json(&text).unwrap();
    assert_eq!(back.state, None);
    match back.fallback {
        Some(Fallback::StaleSensor { sensor, age_s }) => {
            assert_eq!(sensor, "odom");
            assert_eq!(age_s, f64::INFINITY);
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn every_infinite_duration_of_a_fallback_or_stop_reads_back() {
    // JSON has no infinity: a prediction never received, a clock ahead without bound.
    for f in [
        Fallback::StalePrediction { age_s: f64::INFINITY },
        Fallback::ClockAhead { sensor: Cow::Borrowed("scan"), ahead_s: f64::INFINITY },
    ] {
        let d = TickDiagnostics {
            schema: DIAGNOSTICS_SCHEMA_VERSION,
            t: 1.0,
            cmd: Velocity::default(),
            fallback: Some(f.clone()),
            hint: None,
            state: Some(ControllerState { stop: Some(StopReason::Adversarial { for_s: f64::INFINITY }), ..state() }),
        };
        assert_eq!(TickDiagnostics::from_json(&d.to_json()).unwrap(), d, "{}", d.to_json());
    }
}

#[test]
fn recordings_from_before_the_schema_version_still_read() {
    // The live controller's fallback tick wrote the command as a pair and no version.
    let old = r#"{"t":1.5,"fallback":{"fallback":"no_goal"},"cmd":[0.0,0.0]}"#;
    let d = TickDiagnostics::from_json(old).unwrap();
    assert_eq!((d.schema, d.t, d.cmd, d.state), (0, 1.5, Velocity::default(), None));
    assert_eq!(d.fallback, Some(Fallback::NoGoal));
    // A full tick from before `partner_behind`, `approach_*` and `schema` existed.
    let old = r#"{"t":2.0,"role":"collaborative","i_im":0.9,"phi_deg":null,"human_force_c":[1.0,0.0],
        "env_force_norm":[0.0,0.0],"task_force_norm":[1.0,0.0],"waypoint":null,"plan":"no_map",
        "yielded_route":null,"configuration":"side_by_side","intentions":[],"stop":null,"fallback":null,
        "hint":null,"cmd":{"linear":0.3,"angular":0.0}}"#;
    let d = TickDiagnostics::from_json(old).unwrap();
    let s = d.state.unwrap();
    assert_eq!((s.role, s.plan, s.partner_behind, s.approach_limit), (Role::Collaborative, PlanStatus::NoMap, false, None));
}

#[test]
fn text_that_is_no_ticks_diagnostics_is_refused() {
    for bad in [
        "",
        "not json",
        "[]",
        r#"{"fallback":null}"#,                                                       // no time
        r#"{"t":"soon","cmd":{"linear":0,"angular":0}}"#,                             // time of the wrong type
        r#"{"t":1,"cmd":{"linear":0,"angular":0},"fallback":{"fallback":"meteor"}}"#, // unknown fallback
        r#"{"t":1,"cmd":[1,2,3]}"#,                                                   // a command that is neither form
    ] {
        assert!(TickDiagnostics::from_json(bad).is_err(), "accepted {bad:?}");
    }
    // An unknown role leaves the tick without a state rather than with a made-up one.
    let d = TickDiagnostics::from_json(
        r#"{"t":1,"cmd":{"linear":0,"angular":0},"fallback":null,"role":"boss","i_im":0,"human_force_c":[0,0],
            "env_force_norm":[0,0],"task_force_norm":[0,0],"plan":"ok"}"#,
    )
    .unwrap();
    assert_eq!(d.state, None);
    assert_eq!(Role::from_name("boss"), None);
    assert_eq!(Role::ALL.map(|r| Role::from_name(r.as_str())), Role::ALL.map(Some));
}
