//! `pia step`'s situation document: one PIA cycle's inputs as JSON — the robot's
//! pose and velocity, the goal, the obstacles (points, a `LaserScan`'s fields or a map
//! file), the human's force and position, button names and a plan hint — parsed,
//! checked field by field and turned into the force model's [`Inputs`].
//!
//! ```
//! use pia_control::Step;
//! let doc = r#"{"robot": {"x": 0, "y": 0, "yaw": 0}, "goal": {"x": 3, "y": 0}, "obstacles": []}"#;
//! let step = Step::parse(doc, std::path::Path::new(".")).expect("a valid document");
//! assert_eq!(step.dt_s, 0.1);
//! let bad = Step::parse(r#"{"robot": {"x": 0, "y": 0, "yaw": 0}, "goal": {"x": 3, "y": 0}}"#, ".".as_ref());
//! assert!(bad.expect_err("no obstacles").to_string().contains("obstacles, scan, map"));
//! ```

use std::path::{Path, PathBuf};

use pia_forcemodel::{Button, ButtonPress, HumanInput, Inputs, Map, ObstacleInput, Pose2, Scan, Vec2};
use serde::Deserialize;

/// Why a situation document is refused.
#[derive(Debug, thiserror::Error)]
pub enum StepError {
    /// Not JSON, or a field is missing, unknown or of the wrong type (`path` names it).
    #[error("{path}: {message}")]
    Json {
        /// Where in the document (`robot.y`, `input` for the whole).
        path: String,
        /// What the parser said.
        message: String,
    },
    /// The document's file cannot be read, or is not a bounded regular file.
    #[error("the situation document")]
    Read(#[from] pia_files::FileError),
    /// A number that must be finite is not.
    #[error("{field}: must be a finite number, got {value}")]
    NotFinite {
        /// The field.
        field: String,
        /// Its value.
        value: f64,
    },
    /// A field's value is not acceptable.
    #[error("{field}: {reason}")]
    Invalid {
        /// The field (or the fields that conflict).
        field: String,
        /// Why.
        reason: String,
    },
    /// The map file does not load.
    #[error("map: {}", path.display())]
    Map {
        /// The file.
        path: PathBuf,
        /// Why.
        #[source]
        source: pia_forcemodel::MapError,
    },
    /// A button name is none of the handle's.
    #[error("buttons[{index}]: {source}")]
    Button {
        /// Its position in `buttons`.
        index: usize,
        /// Why.
        #[source]
        source: pia_msgs::ButtonError,
    },
    /// The inputs as a whole fail the force model's own checks.
    #[error(transparent)]
    Inputs(#[from] pia_forcemodel::InputError),
}

fn invalid(field: &str, reason: String) -> StepError {
    StepError::Invalid { field: field.to_owned(), reason }
}

fn finite(field: &str, v: f64) -> Result<(), StepError> {
    if v.is_finite() { Ok(()) } else { Err(StepError::NotFinite { field: field.to_owned(), value: v }) }
}

/// One cycle's inputs, checked.
#[derive(Debug, Clone)]
pub struct Step {
    /// The force model's inputs.
    pub inputs: Inputs,
    /// The step's period \[s\] (default 0.1).
    pub dt_s: f64,
    /// The map the document names, loaded (the global planner uses it).
    pub map: Option<Map>,
}

impl Step {
    /// Reads and parses a situation document from a file: a regular file (a device or
    /// a pipe would read for ever) of at most 16 MiB (`pia_files::Kind::Document`; a
    /// scan of the most beams is ~100 kB); a relative `map` path is taken from the
    /// file's folder.
    ///
    /// # Errors
    /// [`StepError::Read`] for a file that cannot be read, is not a regular file or is
    /// too large; as [`Step::parse`].
    pub fn read(path: &Path) -> Result<Step, StepError> {
        let text = pia_files::read_text(path, pia_files::Kind::Document)?;
        Step::parse(&text, path.parent().unwrap_or_else(|| Path::new(".")))
    }

    /// Parses and checks a situation document; `base` resolves a relative `map` path.
    ///
    /// # Errors
    /// [`StepError`] naming the first field that is missing, unknown, of the wrong
    /// type, not finite or out of range.
    pub fn parse(text: &str, base: &Path) -> Result<Step, StepError> {
        let mut de = serde_json::Deserializer::from_str(text);
        let input: StepIn = serde_path_to_error::deserialize(&mut de).map_err(|e| {
            let path = e.path().to_string();
            let path = if path == "." || path == "?" { "input".to_string() } else { path };
            StepError::Json { path, message: e.inner().to_string() }
        })?;
        // One document: anything but whitespace after it is an error, not ignored.
        de.end().map_err(|e| StepError::Json { path: "input".into(), message: format!("after the document: {e}") })?;
        build(input, base)
    }
}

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

fn build(i: StepIn, base: &Path) -> Result<Step, StepError> {
    finite("time_s", i.time_s)?;
    let dt = i.dt_s.unwrap_or(0.1);
    finite("dt_s", dt)?;
    if dt <= 0.0 || dt > 1.0 {
        return Err(invalid("dt_s", format!("must be in (0, 1] s, got {dt}")));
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
            Some(Map::from_file(&p).map_err(|source| StepError::Map { path: p, source })?)
        }
        None => None,
    };
    let obstacles = match (i.obstacles, i.scan) {
        (Some(_), Some(_)) => return Err(invalid("obstacles, scan", "give one of them, not both".into())),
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
            None => {
                return Err(invalid(
                    "obstacles, scan, map",
                    "give at least one of them (an empty list `\"obstacles\": []` for open space)".into(),
                ));
            }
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
        let button: Button = b.parse().map_err(|source| StepError::Button { index: k, source })?;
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
    pia_forcemodel::validate(&inputs, dt)?;
    Ok(Step { inputs, dt_s: dt, map })
}

fn scan(s: ScanIn) -> Result<Scan, StepError> {
    finite("scan.angle_min", s.angle_min)?;
    finite("scan.angle_increment", s.angle_increment)?;
    finite("scan.range_min", s.range_min)?;
    finite("scan.range_max", s.range_max)?;
    if s.range_min < 0.0 {
        return Err(invalid("scan.range_min", format!("a distance cannot be negative, got {}", s.range_min)));
    }
    if s.range_max <= s.range_min {
        return Err(invalid("scan.range_max", format!("must exceed range_min ({} <= {})", s.range_max, s.range_min)));
    }
    if let Some(amax) = s.angle_max {
        finite("scan.angle_max", amax)?;
        let expect = s.angle_min + s.angle_increment * (s.ranges.len().saturating_sub(1)) as f64;
        if (amax - expect).abs() > s.angle_increment.abs().max(1e-6) {
            return Err(invalid(
                "scan.angle_max",
                format!("{amax} disagrees with angle_min + angle_increment·(n−1) = {expect} for {} ranges", s.ranges.len()),
            ));
        }
    }
    let mut ranges = Vec::with_capacity(s.ranges.len());
    for (k, r) in s.ranges.iter().enumerate() {
        match r {
            // null = no return (JSON has no NaN/inf): kept as "no return", like ROS drivers' inf.
            None => ranges.push(f32::INFINITY),
            Some(v) if v.is_finite() && *v < 0.0 => {
                return Err(invalid(&format!("scan.ranges[{k}]"), format!("a distance cannot be negative, got {v}")));
            }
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
