//! The experimental condition of a run, written once: what the command line takes, what
//! a study's plan and tables name, and what the controller merges.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

/// A run's condition: the paper's round 2 (what the controller merges: the force model
/// alone, the predictor, the buttons, both, or both and asking), the robot's role of
/// round 1 (leader, follower), or `paper`, each scenario's own.
///
/// The controller merges by [`Condition::uses_predictor`], [`Condition::uses_buttons`]
/// and [`Condition::asks`]; `leader` and `follower` set the robot's role and merge as
/// `baseline`. `paper` names no mix until a scenario resolves it (the simulator's
/// `RunCondition::resolve`), so a controller refuses it.
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default, PartialOrd, Ord)]
#[serde(rename_all = "snake_case")]
pub enum Condition {
    /// The paper's condition for the scenario (Exp. 1–6).
    Paper,
    /// The force model alone: no predictor, no buttons (round 2's baseline).
    #[default]
    Baseline,
    /// The force model conditioned by the predictor's hint, no buttons.
    Predictor,
    /// The force model with explicit intentions from the buttons, no predictor.
    Buttons,
    /// Both: the predictor first, the explicit route choice overriding after a second.
    Both,
    /// Both, and the robot asks the person (a `pia_msgs/IntentionRequest`) near a
    /// decision point when the prediction cannot tell which route they want.
    Ask,
    /// The robot leads (Exp. 1): the force model alone, the robot's role leader.
    Leader,
    /// The robot follows (Exp. 2): the force model alone, the robot's role follower.
    Follower,
}

impl Condition {
    /// Every condition.
    pub const ALL: [Condition; 8] = [
        Condition::Paper,
        Condition::Baseline,
        Condition::Predictor,
        Condition::Buttons,
        Condition::Both,
        Condition::Ask,
        Condition::Leader,
        Condition::Follower,
    ];

    /// The paper's round 2, in its order: the mixes a controller merges.
    pub const ROUND2: [Condition; 5] =
        [Condition::Baseline, Condition::Predictor, Condition::Buttons, Condition::Both, Condition::Ask];

    /// True if the predictor's output is merged.
    pub fn uses_predictor(&self) -> bool {
        matches!(self, Condition::Predictor | Condition::Both | Condition::Ask)
    }

    /// True if button presses are merged.
    pub fn uses_buttons(&self) -> bool {
        matches!(self, Condition::Buttons | Condition::Both | Condition::Ask)
    }

    /// True if the robot asks when the prediction cannot tell the route.
    pub fn asks(&self) -> bool {
        matches!(self, Condition::Ask)
    }

    /// The snake_case name (a run's condition label, but for [`Condition::Paper`], whose
    /// label is its scenario's).
    pub const fn as_str(&self) -> &'static str {
        match self {
            Condition::Paper => "paper",
            Condition::Baseline => "baseline",
            Condition::Predictor => "predictor",
            Condition::Buttons => "buttons",
            Condition::Both => "both",
            Condition::Ask => "ask",
            Condition::Leader => "leader",
            Condition::Follower => "follower",
        }
    }
}

impl fmt::Display for Condition {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// An unknown condition name.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown condition {0:?}: expected paper, baseline, predictor, buttons, both, ask, leader or follower")]
pub struct UnknownCondition(pub String);

impl FromStr for Condition {
    type Err = UnknownCondition;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Condition::ALL.iter().copied().find(|c| c.as_str() == s).ok_or_else(|| UnknownCondition(s.into()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_through_text_and_serde() {
        for c in Condition::ALL {
            assert_eq!(c.as_str().parse::<Condition>(), Ok(c));
            assert_eq!(serde_json::to_string(&c).ok(), Some(format!("\"{c}\"")));
        }
        assert_eq!("Both".parse::<Condition>(), Err(UnknownCondition("Both".into())));
        assert!("".parse::<Condition>().is_err());
    }

    #[test]
    fn only_round_two_mixes_merge_anything() {
        let merging: Vec<Condition> = Condition::ALL.into_iter().filter(|c| c.uses_predictor() || c.uses_buttons()).collect();
        assert_eq!(merging, [Condition::Predictor, Condition::Buttons, Condition::Both, Condition::Ask]);
        assert_eq!(Condition::ALL.into_iter().filter(Condition::asks).collect::<Vec<_>>(), [Condition::Ask]);
        assert!(Condition::ROUND2.iter().all(|c| Condition::ALL.contains(c)));
    }
}
