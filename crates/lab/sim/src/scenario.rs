//! The scenarios of Fig. 7 as editable data files (`scenarios/*.toml`) and the
//! experimental conditions a run can be given.

use std::fmt;
use std::path::{Path, PathBuf};
use std::str::FromStr;

use pia_control::Condition;
use pia_forcemodel::{Map, MapSpec, RobotRole, Vec2};
use serde::{Deserialize, Serialize};

use crate::error::SimError;

/// Which explicit-intention buttons the handle offers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ButtonSet {
    /// No buttons.
    #[default]
    None,
    /// Round 1: take control, not this path, change configuration.
    Round1,
    /// Round 2: left, middle, right.
    Round2,
}

/// The start, goal and time limit of a scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Task {
    /// Robot start `[x, y, yaw]`.
    pub start: [f64; 3],
    /// The task's goal `[x, y]`.
    pub goal: [f64; 2],
    /// The run ends with `timeout` after this long [s].
    pub timeout_s: f64,
}

/// A forbidden-pass sign: only the human perceives it (the robot cannot read signs).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sign {
    /// Where it stands [m].
    pub position: [f64; 2],
    /// The human treats a disk of this radius around it as impassable [m].
    pub radius_m: f64,
    /// The decision point whose option it blocks.
    pub decision: usize,
    /// The option it blocks.
    pub option: String,
}

/// The paper's condition of a scenario: buttons and the robot's role.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioCondition {
    /// Buttons on the handle.
    pub buttons: ButtonSet,
    /// The robot's role.
    pub robot_role: RobotRole,
}

/// A scenario file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name (`exp1` … `exp6`).
    pub name: String,
    /// What it is for.
    pub description: String,
    /// Start, goal and timeout.
    pub task: Task,
    /// The paper's condition.
    pub condition: ScenarioCondition,
    /// Walls, boxes, decision points.
    pub map: MapSpec,
    /// Signs only the human sees.
    #[serde(default)]
    pub signs: Vec<Sign>,
    /// The assistant removes the signs of the other options when the pair comes this close to a chosen option's first via point [m].
    #[serde(default = "default_commit")]
    pub commit_radius_m: f64,
}

fn default_commit() -> f64 {
    1.5
}

const BUILTIN: [(&str, &str); 6] = [
    ("exp1", include_str!("../../../../scenarios/exp1.toml")),
    ("exp2", include_str!("../../../../scenarios/exp2.toml")),
    ("exp3", include_str!("../../../../scenarios/exp3.toml")),
    ("exp4", include_str!("../../../../scenarios/exp4.toml")),
    ("exp5", include_str!("../../../../scenarios/exp5.toml")),
    ("exp6", include_str!("../../../../scenarios/exp6.toml")),
];

impl Scenario {
    /// Parses and validates a scenario file's text.
    pub fn from_toml_str(text: &str) -> Result<Self, SimError> {
        let s: Scenario =
            toml::from_str(text).map_err(|e| SimError::ScenarioToml { path: PathBuf::new(), source: Box::new(e) })?;
        s.validate()?;
        Ok(s)
    }

    /// Reads a scenario file.
    pub fn from_file(path: &Path) -> Result<Self, SimError> {
        // A scenario holds its map: the map's cap.
        let text = pia_files::read_text(path, pia_files::Kind::Map).map_err(SimError::ScenarioFile)?;
        Self::from_toml_str(&text).map_err(|e| match e {
            SimError::ScenarioToml { source, .. } => SimError::ScenarioToml { path: path.to_owned(), source },
            SimError::Scenario(m) => SimError::Scenario(format!("{}: {m}", path.display())),
            e => e,
        })
    }

    /// A built-in scenario by number (`1`…`6`) or name (`exp1`…`exp6`), else a file path.
    pub fn load(which: &str) -> Result<Self, SimError> {
        let name =
            if which.len() == 1 && which.chars().all(|c| c.is_ascii_digit()) { format!("exp{which}") } else { which.to_string() };
        if let Some((_, text)) = BUILTIN.iter().find(|(n, _)| *n == name) {
            return Self::from_toml_str(text);
        }
        let p = Path::new(which);
        if p.exists() {
            return Self::from_file(p);
        }
        Err(SimError::Scenario(format!("no scenario {which:?}: use 1–6, exp1–exp6, or a path to a scenario file")))
    }

    /// Every built-in scenario.
    pub fn builtins() -> Result<Vec<Self>, SimError> {
        BUILTIN.iter().map(|(_, t)| Self::from_toml_str(t)).collect()
    }

    /// The map, validated.
    pub fn build_map(&self) -> Result<Map, SimError> {
        Map::new(self.map.clone()).map_err(|source| SimError::Map { scenario: self.name.clone(), source })
    }

    /// Start pose.
    pub fn start(&self) -> pia_forcemodel::Pose2 {
        let [x, y, yaw] = self.task.start;
        pia_forcemodel::Pose2::new(x, y, yaw)
    }

    /// Goal.
    pub fn goal(&self) -> Vec2 {
        Vec2::from(self.task.goal)
    }

    fn validate(&self) -> Result<(), SimError> {
        let bad = |m: String| Err(SimError::Scenario(format!("{}: {m}", self.name)));
        if self.task.start.iter().chain(&self.task.goal).any(|v| !v.is_finite()) {
            return bad("task.start and task.goal must be finite".into());
        }
        if !(self.task.timeout_s.is_finite() && self.task.timeout_s > 0.0 && self.task.timeout_s <= 3600.0) {
            return bad("task.timeout_s must be in (0, 3600]".into());
        }
        let map = self.build_map()?;
        for (name, p) in [("start", Vec2::new(self.task.start[0], self.task.start[1])), ("goal", self.goal())] {
            if map.distance_to_solid(&p) < 0.3 {
                return bad(format!("task.{name} is inside or touching a wall"));
            }
        }
        for (i, s) in self.signs.iter().enumerate() {
            let Some(d) = self.map.decisions.get(s.decision) else {
                return bad(format!("signs[{i}].decision {} does not exist", s.decision));
            };
            if !d.options.contains_key(&s.option) {
                return bad(format!("signs[{i}].option {:?} is not an option of decision {}", s.option, s.decision));
            }
            if !(s.radius_m.is_finite() && s.radius_m > 0.0) || s.position.iter().any(|v| !v.is_finite()) {
                return bad(format!("signs[{i}] needs a finite position and a positive radius_m"));
            }
        }
        Ok(())
    }
}

/// The condition of one run: buttons, the robot's role, and the predictor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct RunCondition {
    /// The name written in manifests and tables.
    pub name: ConditionName,
    /// Buttons available.
    pub buttons: ButtonSet,
    /// The robot's role.
    pub robot_role: RobotRole,
    /// Whether a predictor is in the loop (needs a predictor hook).
    pub predictor: bool,
}

/// How a condition is named on the command line and in results.
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, PartialOrd, Ord)]
#[serde(rename_all = "snake_case")]
pub enum ConditionName {
    /// The paper's condition for the scenario (Exp. 1–6).
    Paper,
    /// Round 2 baseline: no predictor, no buttons.
    Baseline,
    /// Round 2: predictor, no buttons.
    Predictor,
    /// Round 2: buttons, no predictor.
    Buttons,
    /// Round 2: both.
    Both,
    /// Both, and the robot asks when unsure.
    Ask,
    /// The robot leads (Exp. 1).
    Leader,
    /// The robot follows (Exp. 2).
    Follower,
}

impl ConditionName {
    /// Every name.
    pub const ALL: [ConditionName; 8] = [
        ConditionName::Paper,
        ConditionName::Baseline,
        ConditionName::Predictor,
        ConditionName::Buttons,
        ConditionName::Both,
        ConditionName::Ask,
        ConditionName::Leader,
        ConditionName::Follower,
    ];

    /// The snake_case name (a run's condition label, but for [`ConditionName::Paper`],
    /// whose label is its scenario's).
    pub const fn as_str(&self) -> &'static str {
        match self {
            ConditionName::Paper => "paper",
            ConditionName::Baseline => "baseline",
            ConditionName::Predictor => "predictor",
            ConditionName::Buttons => "buttons",
            ConditionName::Both => "both",
            ConditionName::Ask => "ask",
            ConditionName::Leader => "leader",
            ConditionName::Follower => "follower",
        }
    }
}

impl fmt::Display for ConditionName {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for ConditionName {
    type Err = SimError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        ConditionName::ALL.iter().copied().find(|c| c.as_str() == s).ok_or_else(|| {
            SimError::Scenario(format!(
                "unknown condition {s:?}: expected paper, baseline, predictor, buttons, both, ask, leader or follower"
            ))
        })
    }
}

impl RunCondition {
    /// Resolves a condition name for a scenario. `buttons`/`both` use the scenario's
    /// button set (round 2's left/middle/right where the scenario has decision
    /// points with those options, else round 1).
    pub fn resolve(name: ConditionName, scenario: &Scenario) -> Self {
        let own = scenario.condition;
        let button_set = if own.buttons != ButtonSet::None {
            own.buttons
        } else if scenario.map.decisions.iter().any(|d| d.options.contains_key("middle")) {
            ButtonSet::Round2
        } else {
            ButtonSet::Round1
        };
        let c = |buttons, robot_role, predictor| RunCondition { name, buttons, robot_role, predictor };
        match name {
            ConditionName::Paper => c(own.buttons, own.robot_role, false),
            ConditionName::Baseline => c(ButtonSet::None, RobotRole::Collaborative, false),
            ConditionName::Predictor => c(ButtonSet::None, RobotRole::Collaborative, true),
            ConditionName::Buttons => c(button_set, RobotRole::Collaborative, false),
            ConditionName::Both | ConditionName::Ask => c(button_set, RobotRole::Collaborative, true),
            ConditionName::Leader => c(ButtonSet::None, RobotRole::Leader, false),
            ConditionName::Follower => c(ButtonSet::None, RobotRole::Follower, false),
        }
    }

    /// The condition `name` for a robot without a scenario (`--scenario ros`: the goal
    /// and the map come from ROS): as [`RunCondition::resolve`], with round 1's buttons
    /// where the condition has buttons, and `paper` as `baseline`.
    pub fn without_scenario(name: ConditionName) -> Self {
        let c = |buttons, robot_role, predictor| RunCondition { name, buttons, robot_role, predictor };
        match name {
            ConditionName::Paper | ConditionName::Baseline => c(ButtonSet::None, RobotRole::Collaborative, false),
            ConditionName::Predictor => c(ButtonSet::None, RobotRole::Collaborative, true),
            ConditionName::Buttons => c(ButtonSet::Round1, RobotRole::Collaborative, false),
            ConditionName::Both | ConditionName::Ask => c(ButtonSet::Round1, RobotRole::Collaborative, true),
            ConditionName::Leader => c(ButtonSet::None, RobotRole::Leader, false),
            ConditionName::Follower => c(ButtonSet::None, RobotRole::Follower, false),
        }
    }

    /// The controller node's condition (what it merges).
    pub fn node_condition(&self) -> Condition {
        match (self.predictor, self.buttons != ButtonSet::None) {
            (true, true) if self.name == ConditionName::Ask => Condition::Ask,
            (false, false) => Condition::Baseline,
            (true, false) => Condition::Predictor,
            (false, true) => Condition::Buttons,
            (true, true) => Condition::Both,
        }
    }

    /// The label for manifests: the scenario's name for `paper`, else the condition's.
    pub fn label(&self, scenario: &Scenario) -> String {
        match self.name {
            ConditionName::Paper => scenario.name.clone(),
            n => n.as_str().to_string(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn builtins_parse_and_validate() {
        let all = Scenario::builtins().unwrap();
        assert_eq!(all.len(), 6);
        assert_eq!(Scenario::load("6").unwrap().name, "exp6");
        assert_eq!(Scenario::load("exp3").unwrap().signs.len(), 2);
        let e = Scenario::load("9").unwrap_err();
        assert!(e.to_string().contains("no scenario"));
    }

    #[test]
    fn exp6_has_at_least_eight_routes() {
        let s = Scenario::load("exp6").unwrap();
        let routes: usize = s.map.decisions.iter().map(|d| d.options.len()).product();
        assert!(routes >= 8, "{routes}");
        assert!(s.map.decisions.len() >= 2);
    }

    #[test]
    fn bad_scenarios_are_named() {
        let mut text = include_str!("../../../../scenarios/exp3.toml")
            .replace("decision = 0\noption = \"left\"", "decision = 4\noption = \"left\"");
        let e = Scenario::from_toml_str(&text).unwrap_err();
        assert!(e.to_string().contains("signs[0].decision"), "{e}");
        text = include_str!("../../../../scenarios/exp1.toml").replace("start = [0.8, 2.85, 0.0]", "start = [3.0, 2.85, 0.0]");
        let e = Scenario::from_toml_str(&text).unwrap_err();
        assert!(e.to_string().contains("task.start"), "{e}");
    }

    #[test]
    fn conditions_resolve() {
        let s6 = Scenario::load("6").unwrap();
        let b = RunCondition::resolve(ConditionName::Buttons, &s6);
        assert_eq!(b.buttons, ButtonSet::Round2);
        assert_eq!(b.node_condition(), Condition::Buttons);
        assert_eq!(RunCondition::resolve(ConditionName::Both, &s6).node_condition(), Condition::Both);
        let s4 = Scenario::load("4").unwrap();
        let p = RunCondition::resolve(ConditionName::Paper, &s4);
        assert_eq!((p.buttons, p.label(&s4)), (ButtonSet::Round1, "exp4".to_string()));
        assert_eq!(RunCondition::resolve(ConditionName::Leader, &s4).robot_role, RobotRole::Leader);
    }
}
