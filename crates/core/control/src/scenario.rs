//! The scenarios of Fig. 7 as editable data files (`scenarios/*.toml`) and the
//! experimental conditions a run can be given: the arena (walls, boxes, decision points),
//! the task (start, goal, time limit) and the paper's condition, below the lab, so that a
//! controller is set up from a scenario without the simulator ([`Scenario::node_setup`]).
//! The signs and the commit radius are the simulated person's (the lab reads them; the
//! robot cannot read signs).

use std::path::{Path, PathBuf};

use pia_forcemodel::{Map, MapSpec, Params, RobotRole, Vec2};
use serde::{Deserialize, Serialize};

use crate::node::{Condition, NodeConfig};
use crate::setup::NodeSetup;

/// A scenario that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// A scenario that cannot be used (unknown name, inconsistent values).
    #[error("scenario: {0}")]
    Invalid(String),
    /// A scenario file that cannot be read, or is not a bounded regular file.
    #[error("scenario")]
    File(#[source] pia_files::FileError),
    /// A scenario file that is not a scenario (TOML, fields).
    #[error("scenario {}: {source}", path.display())]
    Toml {
        /// The file (empty for a built-in text).
        path: PathBuf,
        /// What the parser said.
        #[source]
        source: Box<toml::de::Error>,
    },
    /// A scenario's map that does not build.
    #[error("scenario {scenario}: its map")]
    Map {
        /// The scenario.
        scenario: String,
        /// Why.
        #[source]
        source: pia_forcemodel::MapError,
    },
}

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
    pub fn from_toml_str(text: &str) -> Result<Self, ScenarioError> {
        let s: Scenario = toml::from_str(text).map_err(|e| ScenarioError::Toml { path: PathBuf::new(), source: Box::new(e) })?;
        s.validate()?;
        Ok(s)
    }

    /// Reads a scenario file.
    pub fn from_file(path: &Path) -> Result<Self, ScenarioError> {
        // A scenario holds its map: the map's cap.
        let text = pia_files::read_text(path, pia_files::Kind::Map).map_err(ScenarioError::File)?;
        Self::from_toml_str(&text).map_err(|e| match e {
            ScenarioError::Toml { source, .. } => ScenarioError::Toml { path: path.to_owned(), source },
            ScenarioError::Invalid(m) => ScenarioError::Invalid(format!("{}: {m}", path.display())),
            e => e,
        })
    }

    /// A built-in scenario by number (`1`…`6`) or name (`exp1`…`exp6`), else a file path.
    pub fn load(which: &str) -> Result<Self, ScenarioError> {
        let name =
            if which.len() == 1 && which.chars().all(|c| c.is_ascii_digit()) { format!("exp{which}") } else { which.to_string() };
        if let Some((_, text)) = BUILTIN.iter().find(|(n, _)| *n == name) {
            return Self::from_toml_str(text);
        }
        let p = Path::new(which);
        if p.exists() {
            return Self::from_file(p);
        }
        Err(ScenarioError::Invalid(format!("no scenario {which:?}: use 1–6, exp1–exp6, or a path to a scenario file")))
    }

    /// Every built-in scenario.
    pub fn builtins() -> Result<Vec<Self>, ScenarioError> {
        BUILTIN.iter().map(|(_, t)| Self::from_toml_str(t)).collect()
    }

    /// The map, validated.
    pub fn build_map(&self) -> Result<Map, ScenarioError> {
        Map::new(self.map.clone()).map_err(|source| ScenarioError::Map { scenario: self.name.clone(), source })
    }

    /// The controller's [`NodeSetup`] in this scenario: `condition`'s
    /// ([`RunCondition::node_setup`]) with the scenario's map and goal.
    ///
    /// # Errors
    /// [`ScenarioError::Map`] for a map that does not build.
    pub fn node_setup(&self, condition: &RunCondition, params: &Params, node: &NodeConfig) -> Result<NodeSetup, ScenarioError> {
        let mut setup = condition.node_setup(params, node);
        setup.map = Some(self.build_map()?);
        setup.goal = Some(self.goal());
        Ok(setup)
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

    fn validate(&self) -> Result<(), ScenarioError> {
        let bad = |m: String| Err(ScenarioError::Invalid(format!("{}: {m}", self.name)));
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
    pub name: Condition,
    /// Buttons available.
    pub buttons: ButtonSet,
    /// The robot's role.
    pub robot_role: RobotRole,
    /// Whether a predictor is in the loop (needs a predictor hook).
    pub predictor: bool,
}

impl RunCondition {
    /// Resolves a condition name for a scenario. `buttons`/`both` use the scenario's
    /// button set (round 2's left/middle/right where the scenario has decision
    /// points with those options, else round 1).
    pub fn resolve(name: Condition, scenario: &Scenario) -> Self {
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
            Condition::Paper => c(own.buttons, own.robot_role, false),
            Condition::Baseline => c(ButtonSet::None, RobotRole::Collaborative, false),
            Condition::Predictor => c(ButtonSet::None, RobotRole::Collaborative, true),
            Condition::Buttons => c(button_set, RobotRole::Collaborative, false),
            Condition::Both | Condition::Ask => c(button_set, RobotRole::Collaborative, true),
            Condition::Leader => c(ButtonSet::None, RobotRole::Leader, false),
            Condition::Follower => c(ButtonSet::None, RobotRole::Follower, false),
        }
    }

    /// The condition `name` for a robot without a scenario (`--scenario ros`: the goal
    /// and the map come from ROS): as [`RunCondition::resolve`], with round 1's buttons
    /// where the condition has buttons, and `paper` as `baseline`.
    pub fn without_scenario(name: Condition) -> Self {
        let c = |buttons, robot_role, predictor| RunCondition { name, buttons, robot_role, predictor };
        match name {
            Condition::Paper | Condition::Baseline => c(ButtonSet::None, RobotRole::Collaborative, false),
            Condition::Predictor => c(ButtonSet::None, RobotRole::Collaborative, true),
            Condition::Buttons => c(ButtonSet::Round1, RobotRole::Collaborative, false),
            Condition::Both | Condition::Ask => c(ButtonSet::Round1, RobotRole::Collaborative, true),
            Condition::Leader => c(ButtonSet::None, RobotRole::Leader, false),
            Condition::Follower => c(ButtonSet::None, RobotRole::Follower, false),
        }
    }

    /// The controller node's condition (what it merges).
    pub fn node_condition(&self) -> Condition {
        match (self.predictor, self.buttons != ButtonSet::None) {
            (true, true) if self.name == Condition::Ask => Condition::Ask,
            (false, false) => Condition::Baseline,
            (true, false) => Condition::Predictor,
            (false, true) => Condition::Buttons,
            (true, true) => Condition::Both,
        }
    }

    /// The plain [`NodeSetup`] of this condition (no map, no goal): `params` with the
    /// condition's robot role, `node` with what the condition merges
    /// ([`RunCondition::node_condition`]).
    pub fn node_setup(&self, params: &Params, node: &NodeConfig) -> NodeSetup {
        let mut params = params.clone();
        params.situation.robot_role = self.robot_role;
        let mut node = node.clone();
        node.condition = self.node_condition();
        NodeSetup { params, node, map: None, goal: None }
    }

    /// The label for manifests: the scenario's name for `paper`, else the condition's.
    pub fn label(&self, scenario: &Scenario) -> String {
        match self.name {
            Condition::Paper => scenario.name.clone(),
            n => n.as_str().to_string(),
        }
    }
}
