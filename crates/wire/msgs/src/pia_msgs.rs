//! pia's own messages, package `pia_msgs`; their `.msg` files live in
//! `crates/wire/msgs/msg/` and are compiled in with `include_str!`.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::message::ros_message;
use crate::std_msgs::Header;

/// `pia_msgs/msg/ButtonCommand`: a press of one of the handle's buttons.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ButtonCommand {
    /// Stamp: when the button was pressed.
    pub header: Header,
    /// A [`Button`] code (one of the associated constants).
    pub command: u8,
    /// How long the command stays valid, s (0 = the controller's default).
    pub validity_s: f32,
    /// Where the command came from, e.g. `"handle"`.
    pub source: String,
    /// The [`IntentionRequest::id`] this press answers; 0 when unsolicited (a
    /// message recorded before the field existed decodes as 0).
    #[serde(default)]
    pub in_reply_to: u32,
}

impl ButtonCommand {
    /// `command` code of [`Button::TakeControl`].
    pub const TAKE_CONTROL: u8 = 0;
    /// `command` code of [`Button::NotThisPath`].
    pub const NOT_THIS_PATH: u8 = 1;
    /// `command` code of [`Button::ChangeConfiguration`].
    pub const CHANGE_CONFIGURATION: u8 = 2;
    /// `command` code of [`Button::Left`].
    pub const LEFT: u8 = 3;
    /// `command` code of [`Button::Middle`].
    pub const MIDDLE: u8 = 4;
    /// `command` code of [`Button::Right`].
    pub const RIGHT: u8 = 5;

    /// A command for `button`.
    pub fn new(header: Header, button: Button, validity_s: f32, source: impl Into<String>) -> Self {
        ButtonCommand { header, command: button.code(), validity_s, source: source.into(), in_reply_to: 0 }
    }

    /// The same press as the answer to request `id`.
    pub fn replying_to(self, id: u32) -> Self {
        ButtonCommand { in_reply_to: id, ..self }
    }

    /// The button the `command` code names.
    ///
    /// # Errors
    /// [`ButtonError::UnknownCode`] for a code no button has.
    pub fn button(&self) -> Result<Button, ButtonError> {
        Button::try_from(self.command)
    }
}

/// A button of the handle, as [`ButtonCommand::command`] codes it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Button {
    /// Take control: the person leads (code 0).
    TakeControl,
    /// Not this path: replan (code 1).
    NotThisPath,
    /// Change the carrying configuration (code 2).
    ChangeConfiguration,
    /// Left (code 3).
    Left,
    /// Middle (code 4).
    Middle,
    /// Right (code 5).
    Right,
}

impl Button {
    /// Every button, in code order.
    pub const ALL: [Button; 6] =
        [Button::TakeControl, Button::NotThisPath, Button::ChangeConfiguration, Button::Left, Button::Middle, Button::Right];

    /// The button's `command` code.
    pub const fn code(self) -> u8 {
        match self {
            Button::TakeControl => ButtonCommand::TAKE_CONTROL,
            Button::NotThisPath => ButtonCommand::NOT_THIS_PATH,
            Button::ChangeConfiguration => ButtonCommand::CHANGE_CONFIGURATION,
            Button::Left => ButtonCommand::LEFT,
            Button::Middle => ButtonCommand::MIDDLE,
            Button::Right => ButtonCommand::RIGHT,
        }
    }

    /// The button's name: `take_control`, `not_this_path`,
    /// `change_configuration`, `left`, `middle` or `right`.
    pub const fn as_str(self) -> &'static str {
        match self {
            Button::TakeControl => "take_control",
            Button::NotThisPath => "not_this_path",
            Button::ChangeConfiguration => "change_configuration",
            Button::Left => "left",
            Button::Middle => "middle",
            Button::Right => "right",
        }
    }
}

impl fmt::Display for Button {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A name or code that is no [`Button`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ButtonError {
    /// Parsing (`FromStr`) got a name no button has.
    #[error("unknown button `{name}`; valid buttons: {}", valid_names())]
    UnknownName {
        /// The name given.
        name: String,
    },
    /// `TryFrom<u8>` got a code no button has.
    #[error("unknown button code {code}; valid codes: 0..=5 ({})", valid_names())]
    UnknownCode {
        /// The code given.
        code: u8,
    },
}

fn valid_names() -> String {
    Button::ALL.map(Button::as_str).join(", ")
}

impl FromStr for Button {
    type Err = ButtonError;

    /// Parses a button name ([`Button::as_str`]), ignoring ASCII case, so
    /// the `.msg` constant names (`TAKE_CONTROL`) parse too.
    fn from_str(s: &str) -> Result<Self, ButtonError> {
        Button::ALL
            .into_iter()
            .find(|b| b.as_str().eq_ignore_ascii_case(s.trim()))
            .ok_or_else(|| ButtonError::UnknownName { name: s.to_owned() })
    }
}

impl TryFrom<u8> for Button {
    type Error = ButtonError;

    fn try_from(code: u8) -> Result<Self, ButtonError> {
        Button::ALL.into_iter().find(|b| b.code() == code).ok_or(ButtonError::UnknownCode { code })
    }
}

impl From<Button> for u8 {
    fn from(button: Button) -> u8 {
        button.code()
    }
}

/// `pia_msgs/msg/ForcePrediction`: the human force the model predicts over
/// its horizon.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct ForcePrediction {
    /// Stamp: the stamp of the newest input the prediction used.
    pub header: Header,
    /// Time between horizon steps, s (0.1 for the PIA model).
    pub dt_s: f32,
    /// Number of steps predicted (10 for the PIA model).
    pub horizon: u32,
    /// Predicted human force along x at frame C, N, one per step.
    pub force_x: Vec<f32>,
    /// Predicted human force along y at frame C, N, one per step.
    pub force_y: Vec<f32>,
    /// Predicted linear velocity, m/s, one per step; empty when not predicted.
    pub velocity_linear: Vec<f32>,
    /// Predicted angular velocity, rad/s, one per step; empty when not predicted.
    pub velocity_angular: Vec<f32>,
    /// Which model (and weights) made the prediction.
    pub model_id: String,
    /// How long the inference took, ms.
    pub inference_time_ms: f32,
    /// Covariance of the force per step, xx component, N²; empty when the model
    /// gives none (as in a message recorded before the field existed).
    #[serde(default)]
    pub covariance_xx: Vec<f32>,
    /// Covariance per step, xy component, N².
    #[serde(default)]
    pub covariance_xy: Vec<f32>,
    /// Covariance per step, yy component, N².
    #[serde(default)]
    pub covariance_yy: Vec<f32>,
}

/// Why a [`ForcePrediction`] is not well formed.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum ForcePredictionError {
    /// `horizon` is 0.
    #[error("force prediction has a horizon of 0 steps")]
    ZeroHorizon,
    /// `dt_s` is not a finite positive number.
    #[error("force prediction dt_s {dt_s} is not a finite positive number")]
    InvalidDt {
        /// The value found.
        dt_s: f32,
    },
    /// A force series does not have `horizon` values.
    #[error("force prediction {field} has {len} values, horizon is {horizon}")]
    ForceLength {
        /// `"force_x"` or `"force_y"`.
        field: &'static str,
        /// Its length.
        len: usize,
        /// The horizon.
        horizon: u32,
    },
    /// A velocity series is neither empty nor `horizon` long.
    #[error("force prediction {field} has {len} values: must be empty or horizon ({horizon}) long")]
    VelocityLength {
        /// `"velocity_linear"` or `"velocity_angular"`.
        field: &'static str,
        /// Its length.
        len: usize,
        /// The horizon.
        horizon: u32,
    },
    /// A value is NaN or infinite.
    #[error("force prediction {field}[{index}] is not finite ({value})")]
    NotFinite {
        /// The series.
        field: &'static str,
        /// Index in it.
        index: usize,
        /// The value found.
        value: f32,
    },
    /// The covariance series are not all empty or all `horizon` long.
    #[error("force prediction covariance has {xx}, {xy} and {yy} values: all empty or all horizon ({horizon}) long")]
    CovarianceLength {
        /// Length of `covariance_xx`.
        xx: usize,
        /// Length of `covariance_xy`.
        xy: usize,
        /// Length of `covariance_yy`.
        yy: usize,
        /// The horizon.
        horizon: u32,
    },
    /// A step's covariance is not positive definite.
    #[error("force prediction covariance at step {index} is not positive definite ([{xx}, {xy}, {yy}] N²)")]
    NotPositiveDefinite {
        /// The step.
        index: usize,
        /// xx [N²].
        xx: f32,
        /// xy [N²].
        xy: f32,
        /// yy [N²].
        yy: f32,
    },
    /// `inference_time_ms` is negative, NaN or infinite.
    #[error("force prediction inference_time_ms {value} is not a finite non-negative number")]
    InvalidInferenceTime {
        /// The value found.
        value: f32,
    },
}

impl ForcePrediction {
    /// Checks the prediction is well formed: a positive horizon and `dt_s`,
    /// `force_x` and `force_y` exactly `horizon` long, each velocity series
    /// empty or `horizon` long, every value finite, `inference_time_ms`
    /// finite and non-negative.
    ///
    /// # Errors
    /// The first [`ForcePredictionError`] found.
    pub fn validate(&self) -> Result<(), ForcePredictionError> {
        let horizon = self.horizon;
        if horizon == 0 {
            return Err(ForcePredictionError::ZeroHorizon);
        }
        if !(self.dt_s.is_finite() && self.dt_s > 0.0) {
            return Err(ForcePredictionError::InvalidDt { dt_s: self.dt_s });
        }
        let expected = usize::try_from(horizon).unwrap_or(usize::MAX);
        for (field, series) in [("force_x", &self.force_x), ("force_y", &self.force_y)] {
            if series.len() != expected {
                return Err(ForcePredictionError::ForceLength { field, len: series.len(), horizon });
            }
        }
        for (field, series) in [("velocity_linear", &self.velocity_linear), ("velocity_angular", &self.velocity_angular)] {
            if !series.is_empty() && series.len() != expected {
                return Err(ForcePredictionError::VelocityLength { field, len: series.len(), horizon });
            }
        }
        for (field, series) in [
            ("force_x", &self.force_x),
            ("force_y", &self.force_y),
            ("velocity_linear", &self.velocity_linear),
            ("velocity_angular", &self.velocity_angular),
        ] {
            if let Some((index, &value)) = series.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                return Err(ForcePredictionError::NotFinite { field, index, value });
            }
        }
        if !(self.inference_time_ms.is_finite() && self.inference_time_ms >= 0.0) {
            return Err(ForcePredictionError::InvalidInferenceTime { value: self.inference_time_ms });
        }
        let lens = [self.covariance_xx.len(), self.covariance_xy.len(), self.covariance_yy.len()];
        if lens != [0; 3] && lens != [expected; 3] {
            let [xx, xy, yy] = lens;
            return Err(ForcePredictionError::CovarianceLength { xx, xy, yy, horizon });
        }
        for (index, ((&xx, &xy), &yy)) in self.covariance_xx.iter().zip(&self.covariance_xy).zip(&self.covariance_yy).enumerate()
        {
            let [a, b, c] = [xx, xy, yy].map(f64::from);
            if !(a > 0.0 && c > 0.0 && a * c - b * b > 0.0 && (a * c).is_finite() && b.is_finite()) {
                return Err(ForcePredictionError::NotPositiveDefinite { index, xx, xy, yy });
            }
        }
        Ok(())
    }

    /// The covariance per step as `[xx, xy, yy]` [N²], when it carries one (check
    /// [`ForcePrediction::validate`] first).
    pub fn covariance(&self) -> Option<Vec<[f32; 3]>> {
        (!self.covariance_xx.is_empty()).then(|| {
            (0..self.covariance_xx.len())
                .map(|k| {
                    let at = |v: &[f32]| v.get(k).copied().unwrap_or(f32::NAN);
                    [at(&self.covariance_xx), at(&self.covariance_xy), at(&self.covariance_yy)]
                })
                .collect()
        })
    }

    /// Whether the prediction carries velocities.
    pub fn has_velocities(&self) -> bool {
        !self.velocity_linear.is_empty() || !self.velocity_angular.is_empty()
    }
}

/// `pia_msgs/msg/IntentionRequest`: the robot asks the person what they intend
/// (what a display or a voice on the handle shows); the answer is a
/// [`ButtonCommand`] whose `in_reply_to` is this `id`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct IntentionRequest {
    /// Stamp: when the request was made.
    pub header: Header,
    /// Unique per robot and run, from 1 (0 is a press that answers nothing).
    pub id: u32,
    /// The question, for a person.
    pub question: String,
    /// The answers, each a [`Button`] name: the press of that button is that answer.
    pub options: Vec<String>,
    /// How long the robot waits for an answer [s].
    pub deadline_s: f32,
}

/// Why an [`IntentionRequest`] is not well formed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IntentionRequestError {
    /// `id` is 0, the id of an unsolicited press.
    #[error("intention request id 0 (ids start at 1; 0 marks an unsolicited press)")]
    ZeroId,
    /// Fewer than two options, or one repeated: there is nothing to choose.
    #[error("intention request {id} offers {options:?}: it needs two or more different answers")]
    TooFewOptions {
        /// The request.
        id: u32,
        /// Its options.
        options: Vec<String>,
    },
    /// An option that is not a button's name.
    #[error("intention request {id}: option {option:?} is not a button ({})", Button::ALL.map(Button::as_str).join(", "))]
    UnknownOption {
        /// The request.
        id: u32,
        /// The option.
        option: String,
    },
    /// `deadline_s` is not a finite positive number.
    #[error("intention request {id}: deadline_s {deadline_s} is not a finite positive number")]
    InvalidDeadline {
        /// The request.
        id: u32,
        /// The value found.
        deadline_s: f32,
    },
}

impl IntentionRequest {
    /// Checks the request: an id > 0, two or more different options that are each a
    /// button's name, a finite positive deadline.
    ///
    /// # Errors
    /// The first [`IntentionRequestError`] found.
    pub fn validate(&self) -> Result<(), IntentionRequestError> {
        let id = self.id;
        if id == 0 {
            return Err(IntentionRequestError::ZeroId);
        }
        let buttons = self.buttons().map_err(|option| IntentionRequestError::UnknownOption { id, option })?;
        let distinct: std::collections::BTreeSet<u8> = buttons.iter().map(|b| b.code()).collect();
        if distinct.len() < 2 || distinct.len() != buttons.len() {
            return Err(IntentionRequestError::TooFewOptions { id, options: self.options.clone() });
        }
        if !(self.deadline_s.is_finite() && self.deadline_s > 0.0) {
            return Err(IntentionRequestError::InvalidDeadline { id, deadline_s: self.deadline_s });
        }
        Ok(())
    }

    /// The options as buttons, or the first option that names none.
    pub fn buttons(&self) -> Result<Vec<Button>, String> {
        self.options.iter().map(|o| o.parse::<Button>().map_err(|_| o.clone())).collect()
    }
}

/// `pia_msgs/msg/RunInfo`: metadata of one experiment run.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct RunInfo {
    /// Stamp of this report.
    pub header: Header,
    /// Scenario name.
    pub scenario: String,
    /// Pseudonymous volunteer id.
    pub volunteer: String,
    /// Experimental condition.
    pub condition: String,
    /// Seed of the run's random number generators.
    pub seed: u64,
    /// Empty while running; [`RunInfo::OUTCOME_GOAL`],
    /// [`RunInfo::OUTCOME_COLLISION`] or [`RunInfo::OUTCOME_TIMEOUT`] at the end.
    pub outcome: String,
    /// Duration of the run so far, s.
    pub duration_s: f64,
    /// The run's full configuration, as JSON.
    pub config_json: String,
}

/// How a run ended, as [`RunInfo::outcome`], the simulator's results and a recording's
/// `pia_outcome` name it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// The robot reached the goal.
    Goal,
    /// The robot's base touched a wall.
    Collision,
    /// Time ran out.
    Timeout,
}

impl Outcome {
    /// Every outcome.
    pub const ALL: [Outcome; 3] = [Outcome::Goal, Outcome::Collision, Outcome::Timeout];

    /// The snake_case name on the wire.
    pub const fn as_str(&self) -> &'static str {
        match self {
            Outcome::Goal => "goal",
            Outcome::Collision => "collision",
            Outcome::Timeout => "timeout",
        }
    }

    /// The outcome of a name (`None` for a name that is none, such as a study's own).
    pub fn from_name(name: &str) -> Option<Outcome> {
        Outcome::ALL.into_iter().find(|o| o.as_str() == name)
    }
}

impl RunInfo {
    /// `outcome` of a run that reached its goal.
    pub const OUTCOME_GOAL: &'static str = Outcome::Goal.as_str();
    /// `outcome` of a run that ended in a collision.
    pub const OUTCOME_COLLISION: &'static str = Outcome::Collision.as_str();
    /// `outcome` of a run that ran out of time.
    pub const OUTCOME_TIMEOUT: &'static str = Outcome::Timeout.as_str();

    /// Whether the run has ended (its `outcome` is set).
    pub fn is_finished(&self) -> bool {
        !self.outcome.is_empty()
    }
}

ros_message!(ButtonCommand, "pia_msgs/msg/ButtonCommand", include_str!("../msg/ButtonCommand.msg"), [Header]);
ros_message!(ForcePrediction, "pia_msgs/msg/ForcePrediction", include_str!("../msg/ForcePrediction.msg"), [Header]);
ros_message!(IntentionRequest, "pia_msgs/msg/IntentionRequest", include_str!("../msg/IntentionRequest.msg"), [Header]);
ros_message!(RunInfo, "pia_msgs/msg/RunInfo", include_str!("../msg/RunInfo.msg"), [Header]);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::RosMessage;

    /// `(type, name, value)` of each constant line (`TYPE NAME=VALUE`) of a
    /// `.msg` text.
    fn constants(definition: &str) -> Vec<(String, String, String)> {
        definition
            .lines()
            .map(|l| l.split('#').next().unwrap_or_default().trim())
            .filter_map(|l| {
                let (ty, rest) = l.split_once(char::is_whitespace)?;
                let (name, value) = rest.split_once('=')?;
                Some((ty.into(), name.trim().into(), value.trim().into()))
            })
            .collect()
    }

    #[test]
    fn button_constants_match_the_msg_file() {
        let found = constants(ButtonCommand::DEFINITION);
        let expected: Vec<_> =
            Button::ALL.iter().map(|b| ("uint8".to_string(), b.as_str().to_ascii_uppercase(), b.code().to_string())).collect();
        assert_eq!(found, expected);
        assert_eq!(
            [
                ButtonCommand::TAKE_CONTROL,
                ButtonCommand::NOT_THIS_PATH,
                ButtonCommand::CHANGE_CONFIGURATION,
                ButtonCommand::LEFT,
                ButtonCommand::MIDDLE,
                ButtonCommand::RIGHT
            ],
            [0, 1, 2, 3, 4, 5]
        );
    }

    #[test]
    fn outcome_constants_match_the_msg_file() {
        let found = constants(RunInfo::DEFINITION);
        let expected: Vec<_> = [
            ("OUTCOME_GOAL", RunInfo::OUTCOME_GOAL),
            ("OUTCOME_COLLISION", RunInfo::OUTCOME_COLLISION),
            ("OUTCOME_TIMEOUT", RunInfo::OUTCOME_TIMEOUT),
        ]
        .iter()
        .map(|(n, v)| ("string".to_string(), n.to_string(), v.to_string()))
        .collect();
        assert_eq!(found, expected);
    }

    #[test]
    fn button_names_and_codes() {
        for b in Button::ALL {
            assert_eq!(b.as_str().parse::<Button>(), Ok(b));
            assert_eq!(b.as_str().to_uppercase().parse::<Button>(), Ok(b));
            assert_eq!(Button::try_from(b.code()), Ok(b));
            assert_eq!(u8::from(b), b.code());
            assert_eq!(b.to_string(), b.as_str());
        }
        assert_eq!(Button::ALL.map(Button::code), [0, 1, 2, 3, 4, 5]);
        assert_eq!("middle".parse::<Button>(), Ok(Button::Middle));
    }

    #[test]
    fn unknown_button_errors() {
        let err = "jump".parse::<Button>().unwrap_err();
        assert_eq!(err, ButtonError::UnknownName { name: "jump".into() });
        let text = err.to_string();
        assert!(text.contains("`jump`"), "{text}");
        for b in Button::ALL {
            assert!(text.contains(b.as_str()), "{text}");
        }
        assert_eq!(Button::try_from(6), Err(ButtonError::UnknownCode { code: 6 }));
        assert!(Button::try_from(255).unwrap_err().to_string().contains("255"));
    }

    #[test]
    fn button_command_round_trip() {
        let cmd = ButtonCommand::new(Header::default(), Button::NotThisPath, 2.0, "handle");
        assert_eq!(cmd.command, 1);
        assert_eq!(cmd.button(), Ok(Button::NotThisPath));
        assert_eq!(ButtonCommand::decode(&cmd.encode().unwrap()).unwrap(), cmd);
        let bad = ButtonCommand { command: 9, ..cmd };
        assert_eq!(bad.button(), Err(ButtonError::UnknownCode { code: 9 }));
    }

    fn prediction() -> ForcePrediction {
        ForcePrediction {
            header: Header::default(),
            dt_s: 0.1,
            horizon: 3,
            force_x: vec![1.0, 2.0, 3.0],
            force_y: vec![0.0, -1.0, 0.5],
            velocity_linear: vec![],
            velocity_angular: vec![],
            model_id: "pia-cycle-v1".into(),
            inference_time_ms: 0.3,
            ..Default::default()
        }
    }

    #[test]
    fn prediction_validate_accepts_good() {
        assert_eq!(prediction().validate(), Ok(()));
        let with_velocities = ForcePrediction { velocity_linear: vec![0.1; 3], velocity_angular: vec![0.0; 3], ..prediction() };
        assert_eq!(with_velocities.validate(), Ok(()));
        assert!(with_velocities.has_velocities());
        assert!(!prediction().has_velocities());
    }

    #[test]
    fn prediction_validate_rejects_bad() {
        use ForcePredictionError as E;
        let p = prediction();
        let cases = [
            (ForcePrediction { horizon: 0, ..p.clone() }, E::ZeroHorizon),
            (ForcePrediction { dt_s: 0.0, ..p.clone() }, E::InvalidDt { dt_s: 0.0 }),
            (ForcePrediction { horizon: 4, ..p.clone() }, E::ForceLength { field: "force_x", len: 3, horizon: 4 }),
            (ForcePrediction { force_y: vec![1.0], ..p.clone() }, E::ForceLength { field: "force_y", len: 1, horizon: 3 }),
            (
                ForcePrediction { velocity_angular: vec![1.0, 2.0], ..p.clone() },
                E::VelocityLength { field: "velocity_angular", len: 2, horizon: 3 },
            ),
            (
                ForcePrediction { force_y: vec![1.0, f32::INFINITY, 0.0], ..p.clone() },
                E::NotFinite { field: "force_y", index: 1, value: f32::INFINITY },
            ),
            (ForcePrediction { inference_time_ms: -1.0, ..p.clone() }, E::InvalidInferenceTime { value: -1.0 }),
        ];
        for (bad, expected) in cases {
            assert_eq!(bad.validate(), Err(expected));
        }
        let nan = ForcePrediction { velocity_linear: vec![0.0, 0.0, f32::NAN], velocity_angular: vec![0.0; 3], ..p.clone() };
        assert!(matches!(nan.validate(), Err(E::NotFinite { field: "velocity_linear", index: 2, .. })));
        assert!(matches!(ForcePrediction { dt_s: f32::NAN, ..p }.validate(), Err(E::InvalidDt { .. })));
    }

    #[test]
    fn run_info_outcome() {
        let mut info = RunInfo::default();
        assert!(!info.is_finished());
        info.outcome = RunInfo::OUTCOME_GOAL.into();
        assert!(info.is_finished());
    }
}
