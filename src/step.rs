//! `pia step`: one PIA cycle on one situation read from JSON.

use std::path::Path;

use anyhow::{Context, Result, bail};
use pia_forcemodel::{
    Button, ButtonPress, Controller, Diagnostics, HumanInput, Inputs, Map, ObstacleInput, Params, Pose2, Scan, Vec2,
};
use serde::Deserialize;

/// The robot's state in a step input.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RobotIn {
    x: f64,
    y: f64,
    yaw: f64,
    #[serde(default)]
    linear: f64,
    #[serde(default)]
    angular: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PointIn {
    x: f64,
    y: f64,
}

/// A LaserScan's fields, robot frame (sensor at the base origin unless `mount` says otherwise).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ScanIn {
    angle_min: f64,
    angle_increment: f64,
    #[serde(default)]
    angle_max: Option<f64>,
    #[serde(default)]
    range_min: f64,
    range_max: f64,
    ranges: Vec<Option<f64>>,
    #[serde(default)]
    mount: Option<RobotMount>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RobotMount {
    x: f64,
    y: f64,
    yaw: f64,
}

/// The whole input document of `pia step`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct StepIn {
    #[serde(default)]
    time_s: f64,
    #[serde(default)]
    dt_s: Option<f64>,
    robot: RobotIn,
    goal: PointIn,
    #[serde(default)]
    obstacles: Option<Vec<[f64; 2]>>,
    #[serde(default)]
    scan: Option<ScanIn>,
    #[serde(default)]
    map: Option<String>,
    #[serde(default)]
    human_force: Option<[f64; 2]>,
    #[serde(default)]
    human: Option<PointIn>,
    #[serde(default)]
    buttons: Vec<String>,
    #[serde(default)]
    plan_hint: Option<[f64; 2]>,
}

fn finite(field: &str, v: f64) -> Result<()> {
    if !v.is_finite() {
        bail!("{field}: must be a finite number, got {v}");
    }
    Ok(())
}

/// Parses, validates and runs one step from a JSON file.
pub fn run_file(path: &Path, params: Params) -> Result<Diagnostics> {
    let text = std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let base = path.parent().unwrap_or_else(|| Path::new("."));
    run_str(&text, base, params).with_context(|| format!("in {}", path.display()))
}

/// Parses, validates and runs one step from JSON text; `base` resolves a relative `map` path.
pub fn run_str(text: &str, base: &Path, params: Params) -> Result<Diagnostics> {
    let de = &mut serde_json::Deserializer::from_str(text);
    let input: StepIn = serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        anyhow::anyhow!("{}: {}", if path == "." || path == "?" { "input".to_string() } else { path }, e.inner())
    })?;
    let (inputs, dt, map) = build(input, base)?;
    let mut controller = Controller::new(params, map);
    let (_, diag) = controller.step(&inputs, dt);
    if let Some(stop) = &diag.stop {
        // validate() already ran in build(); a stop here is the adversarial rule, which is a result, not an error.
        tracing::info!(?stop, "controller commanded a stop");
    }
    Ok(diag)
}

fn build(i: StepIn, base: &Path) -> Result<(Inputs, f64, Option<Map>)> {
    finite("time_s", i.time_s)?;
    let dt = i.dt_s.unwrap_or(0.1);
    finite("dt_s", dt)?;
    if dt <= 0.0 || dt > 1.0 {
        bail!("dt_s: must be in (0, 1] s, got {dt}");
    }
    for (k, v) in [
        ("robot.x", i.robot.x),
        ("robot.y", i.robot.y),
        ("robot.yaw", i.robot.yaw),
        ("robot.linear", i.robot.linear),
        ("robot.angular", i.robot.angular),
        ("goal.x", i.goal.x),
        ("goal.y", i.goal.y),
    ] {
        finite(k, v)?;
    }
    let pose = Pose2::new(i.robot.x, i.robot.y, i.robot.yaw);
    let map = match &i.map {
        Some(m) => {
            let p = base.join(m);
            Some(Map::from_file(&p).with_context(|| format!("map: {}", p.display()))?)
        }
        None => None,
    };
    let obstacles = match (i.obstacles, i.scan) {
        (Some(_), Some(_)) => bail!("obstacles, scan: give one of them, not both"),
        (Some(pts), None) => {
            for (k, p) in pts.iter().enumerate() {
                finite(&format!("obstacles[{k}][0]"), p[0])?;
                finite(&format!("obstacles[{k}][1]"), p[1])?;
            }
            ObstacleInput::Points(pts.iter().map(|p| Vec2::new(p[0], p[1])).collect())
        }
        (None, Some(s)) => ObstacleInput::Scans(vec![scan(s)?]),
        (None, None) => match &map {
            Some(m) => ObstacleInput::Scans(vec![m.tiago_scan(&pose)]),
            None => bail!("obstacles, scan, map: give at least one of them (an empty list `\"obstacles\": []` for open space)"),
        },
    };
    let human = match i.human_force {
        Some([fx, fy]) => {
            finite("human_force[0]", fx)?;
            finite("human_force[1]", fy)?;
            HumanInput::AtC(Vec2::new(fx, fy))
        }
        None => HumanInput::None,
    };
    let human_position = match i.human {
        Some(h) => {
            finite("human.x", h.x)?;
            finite("human.y", h.y)?;
            Some(Vec2::new(h.x, h.y))
        }
        None => None,
    };
    let mut buttons = Vec::new();
    for (k, b) in i.buttons.iter().enumerate() {
        let button: Button = b.parse().with_context(|| format!("buttons[{k}]"))?;
        buttons.push(ButtonPress { button, validity_s: None });
    }
    let plan_hint = match i.plan_hint {
        Some([x, y]) => {
            finite("plan_hint[0]", x)?;
            finite("plan_hint[1]", y)?;
            Some(Vec2::new(x, y))
        }
        None => None,
    };
    let inputs = Inputs {
        time_s: i.time_s,
        pose,
        velocity: pia_forcemodel::Command { linear: i.robot.linear, angular: i.robot.angular },
        goal: Vec2::new(i.goal.x, i.goal.y),
        obstacles,
        human,
        human_position,
        buttons,
        plan_hint,
    };
    pia_forcemodel::validate(&inputs, dt).map_err(anyhow::Error::from)?;
    Ok((inputs, dt, map))
}

fn scan(s: ScanIn) -> Result<Scan> {
    finite("scan.angle_min", s.angle_min)?;
    finite("scan.angle_increment", s.angle_increment)?;
    finite("scan.range_min", s.range_min)?;
    finite("scan.range_max", s.range_max)?;
    if s.range_min < 0.0 {
        bail!("scan.range_min: a distance cannot be negative, got {}", s.range_min);
    }
    if s.range_max <= s.range_min {
        bail!("scan.range_max: must exceed range_min ({} <= {})", s.range_max, s.range_min);
    }
    if let Some(amax) = s.angle_max {
        finite("scan.angle_max", amax)?;
        let expect = s.angle_min + s.angle_increment * (s.ranges.len().saturating_sub(1)) as f64;
        if (amax - expect).abs() > s.angle_increment.abs().max(1e-6) {
            bail!(
                "scan.angle_max: {amax} disagrees with angle_min + angle_increment·(n−1) = {expect} for {} ranges",
                s.ranges.len()
            );
        }
    }
    let mut ranges = Vec::with_capacity(s.ranges.len());
    for (k, r) in s.ranges.iter().enumerate() {
        match r {
            // null = no return (JSON has no NaN/inf): kept as "no return", like ROS drivers' inf.
            None => ranges.push(f32::INFINITY),
            Some(v) if v.is_finite() && *v < 0.0 => bail!("scan.ranges[{k}]: a distance cannot be negative, got {v}"),
            Some(v) => ranges.push(*v as f32),
        }
    }
    let mount = match s.mount {
        Some(m) => {
            finite("scan.mount.x", m.x)?;
            finite("scan.mount.y", m.y)?;
            finite("scan.mount.yaw", m.yaw)?;
            Pose2::new(m.x, m.y, m.yaw)
        }
        None => Pose2::default(),
    };
    Ok(Scan {
        angle_min: s.angle_min,
        angle_increment: s.angle_increment,
        range_min: s.range_min,
        range_max: s.range_max,
        ranges,
        mount,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(text: &str) -> Result<Diagnostics> {
        run_str(text, Path::new("."), Params::default())
    }

    #[test]
    fn names_the_missing_field() {
        let e = run(r#"{"robot": {"x": 0, "yaw": 0}, "goal": {"x": 1, "y": 0}, "obstacles": []}"#).unwrap_err();
        assert!(format!("{e:#}").contains("robot") && format!("{e:#}").contains("`y`"), "{e:#}");
    }

    #[test]
    fn rejects_unknown_button_negative_range_and_overflow() {
        let e = run(
            r#"{"robot": {"x": 0, "y": 0, "yaw": 0}, "goal": {"x": 1, "y": 0}, "obstacles": [], "buttons": ["left", "jump"]}"#,
        )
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
    fn scan_nulls_are_no_returns() {
        let d = run(r#"{"robot": {"x": 0, "y": 0, "yaw": 0}, "goal": {"x": 3, "y": 0}, "scan": {"angle_min": -0.1, "angle_increment": 0.1, "range_max": 5, "ranges": [1.0, null, 1.0]}}"#).unwrap();
        assert_eq!(d.perception.unwrap().beams, 3);
        assert_eq!(d.perception.unwrap().in_range, 2);
    }
}
