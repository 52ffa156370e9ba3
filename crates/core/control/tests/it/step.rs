//! `pia step`'s document: a missing field named, bad values refused by name, scan nulls as no returns.

use std::path::Path;

use pia_control::{Step, StepError};

use pia_forcemodel::{Diagnostics, Params};

fn run(text: &str) -> Result<Diagnostics, StepError> {
    let step = Step::parse(text, Path::new("."))?;
    let mut c = pia_forcemodel::Controller::new(Params::default(), step.map.clone());
    Ok(c.step(&step.inputs, step.dt_s).1)
}

#[test]
fn names_the_missing_field() {
    let e = run(r#"{"robot": {"x": 0, "yaw": 0}, "goal": {"x": 1, "y": 0}, "obstacles": []}"#).unwrap_err();
    assert!(format!("{e:#}").contains("robot") && format!("{e:#}").contains("`y`"), "{e:#}");
}

#[test]
fn rejects_unknown_button_negative_range_and_overflow() {
    let e =
        run(r#"{"robot": {"x": 0, "y": 0, "yaw": 0}, "goal": {"x": 1, "y": 0}, "obstacles": [], "buttons": ["left", "jump"]}"#)
            .unwrap_err();
    assert!(format!("{e:#}").contains("buttons[1]") && format!("{e:#}").contains("jump"), "{e:#}");
    let e = run(r#"{"robot": {"x": 0, "y": 0, "yaw": 0}, "goal": {"x": 1, "y": 0}, "scan": {"angle_min": 0, "angle_increment": 0.1, "range_max": 5, "ranges": [1.0, -2.0]}}"#).unwrap_err();
    assert!(format!("{e:#}").contains("scan.ranges[1]"), "{e:#}");
    let e = run(r#"{"robot": {"x": 1e999, "y": 0, "yaw": 0}, "goal": {"x": 1, "y": 0}, "obstacles": []}"#).unwrap_err();
    assert!(format!("{e:#}").contains("robot.x") || format!("{e:#}").contains("out of range"), "{e:#}");
    let e = run(r#"{"robot": {"x": 0, "y": 0, "yaw": 0}, "goal": {"x": 1, "y": 0}}"#).unwrap_err();
    assert!(format!("{e:#}").contains("obstacles, scan, map"), "{e:#}");
    let e = run(r#"{"robot": {"x": 0, "y": 0, "yaw": 0}, "goal": {"x": 1, "y": 0}, "obstacles": [], "wat": 1}"#).unwrap_err();
    assert!(format!("{e:#}").contains("wat"), "{e:#}");
}

#[test]
fn one_document_and_plausible_values_only() {
    let ok = r#"{"robot": {"x": 0, "y": 0, "yaw": 0}, "goal": {"x": 1, "y": 0}, "obstacles": []}"#;
    assert!(run(ok).is_ok());
    assert!(run(&format!("{ok}  \n\t")).is_ok(), "trailing whitespace is fine");
    for garbage in ["x", "{}", "[1]", "\u{0}", "}"] {
        let e = run(&format!("{ok}{garbage}")).unwrap_err();
        assert!(format!("{e:#}").contains("after the document"), "{garbage:?}: {e:#}");
    }
    // Finite but absurd: refused by name, never a NaN output.
    for (doc, field) in [
        (r#"{"robot": {"x": 1e300, "y": 0, "yaw": 0}, "goal": {"x": 1, "y": 0}, "obstacles": []}"#, "robot.x"),
        (
            r#"{"robot": {"x": 0, "y": 0, "yaw": 0}, "goal": {"x": 1, "y": 0}, "obstacles": [], "human_force": [1e308, 0]}"#,
            "human_force[0]",
        ),
        (r#"{"robot": {"x": 0, "y": 0, "yaw": 0, "linear": 1e200}, "goal": {"x": 1, "y": 0}, "obstacles": []}"#, "robot.linear"),
        (r#"{"robot": {"x": 0, "y": 0, "yaw": 0}, "goal": {"x": 1, "y": 0}, "obstacles": [[1e250, 1]]}"#, "obstacles[0].x"),
        (
            r#"{"robot": {"x": 0, "y": 0, "yaw": 0}, "goal": {"x": 1, "y": 0}, "obstacles": [], "plan_hint": [0, -1e20]}"#,
            "plan_hint.y",
        ),
    ] {
        let e = run(doc).unwrap_err();
        assert!(format!("{e:#}").contains(field) && format!("{e:#}").contains("beyond"), "{field}: {e:#}");
    }
    // Just within the limits: a finite answer.
    let d = run(r#"{"robot": {"x": 9999, "y": -9999, "yaw": 0, "linear": 5}, "goal": {"x": -9999, "y": 9999}, "obstacles": [[9999, 9999]], "human_force": [1000, -1000]}"#).unwrap();
    assert!(d.human_force_c.x.is_finite() && d.env_force_norm.x.is_finite() && d.task_force_robot.x.is_finite());
    // Too many beams, too many presses.
    let beams = vec!["1.0"; pia_forcemodel::LIMITS.beams + 1].join(",");
    let e = run(&format!(r#"{{"robot": {{"x": 0, "y": 0, "yaw": 0}}, "goal": {{"x": 1, "y": 0}}, "scan": {{"angle_min": 0, "angle_increment": 0.0001, "range_max": 5, "ranges": [{beams}]}}}}"#)).unwrap_err();
    assert!(format!("{e:#}").contains("beams"), "{e:#}");
    let presses = vec!["\"left\""; pia_forcemodel::LIMITS.buttons + 1].join(",");
    let e = run(&format!(
        r#"{{"robot": {{"x": 0, "y": 0, "yaw": 0}}, "goal": {{"x": 1, "y": 0}}, "obstacles": [], "buttons": [{presses}]}}"#
    ))
    .unwrap_err();
    assert!(format!("{e:#}").contains("presses"), "{e:#}");
}

#[test]
fn scan_nulls_are_no_returns() {
    let d = run(r#"{"robot": {"x": 0, "y": 0, "yaw": 0}, "goal": {"x": 3, "y": 0}, "scan": {"angle_min": -0.1, "angle_increment": 0.1, "range_max": 5, "ranges": [1.0, null, 1.0]}}"#).unwrap();
    assert_eq!(d.perception.unwrap().beams, 3);
    assert_eq!(d.perception.unwrap().in_range, 2);
}
