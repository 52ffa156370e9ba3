//! A run's metadata: the `pia_run` MCAP metadata record.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// Name of the MCAP metadata record that holds a run's [`RunMetadata`].
pub const RUN_METADATA: &str = "pia_run";

/// Name of the MCAP metadata record a recorder writes at the end of a run
/// with its outcome (by convention; see [`Recorder::add_metadata`](crate::Recorder::add_metadata)).
pub const OUTCOME_METADATA: &str = "pia_outcome";

/// The keys of the `pia_run` record that [`RunMetadata`]'s own fields use;
/// [`RunMetadata::extra`] may not use them.
pub const RESERVED_KEYS: [&str; 4] = ["scenario", "volunteer", "condition", "seed"];

/// Who and what a run was: written once per run file as the `pia_run`
/// metadata record, with keys `scenario`, `volunteer`, `condition`, `seed`
/// (decimal) and every entry of `extra`.
#[derive(Debug, Clone, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct RunMetadata {
    /// Scenario name, e.g. `corridor_door`.
    pub scenario: String,
    /// Pseudonymous volunteer id.
    pub volunteer: String,
    /// Experimental condition, e.g. `pia` or `baseline`.
    pub condition: String,
    /// Seed of the run's random number generators.
    pub seed: u64,
    /// Further key/value pairs (not the four reserved keys).
    pub extra: BTreeMap<String, String>,
}

impl RunMetadata {
    /// The record's key/value map: the four fixed keys, then `extra`. A key
    /// of `extra` that is one of [`RESERVED_KEYS`] is overwritten by the field.
    pub fn to_map(&self) -> BTreeMap<String, String> {
        let mut map = self.extra.clone();
        map.insert("scenario".into(), self.scenario.clone());
        map.insert("volunteer".into(), self.volunteer.clone());
        map.insert("condition".into(), self.condition.clone());
        map.insert("seed".into(), self.seed.to_string());
        map
    }

    /// Reads a `pia_run` map back: `None` when a fixed key is missing or
    /// `seed` is not a decimal `u64`.
    pub fn from_map(map: &BTreeMap<String, String>) -> Option<RunMetadata> {
        let seed = map.get("seed")?.parse().ok()?;
        let extra =
            map.iter().filter(|(k, _)| !RESERVED_KEYS.contains(&k.as_str())).map(|(k, v)| (k.clone(), v.clone())).collect();
        Some(RunMetadata {
            scenario: map.get("scenario")?.clone(),
            volunteer: map.get("volunteer")?.clone(),
            condition: map.get("condition")?.clone(),
            seed,
            extra,
        })
    }

    /// The first key of `extra` that is reserved, if any.
    pub(crate) fn reserved_extra_key(&self) -> Option<&str> {
        self.extra.keys().map(String::as_str).find(|k| RESERVED_KEYS.contains(k))
    }
}

/// How a run ended: the `pia_outcome` metadata record ([`OUTCOME_METADATA`]) that
/// an [`EpisodeRecorder`](crate::EpisodeRecorder) writes when it finishes a run.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct RunOutcome {
    /// `goal`, `collision`, `timeout`, ... (the simulator's outcome names).
    pub outcome: String,
    /// Duration of the run \[s\] (written to the millisecond).
    pub duration_s: f64,
    /// Mean force the human exerted \[N\] (written to 0.1 mN).
    pub mean_force_n: f64,
    /// Button presses during the run.
    pub button_presses: usize,
}

impl RunOutcome {
    /// The record's key/value map.
    pub fn to_map(&self) -> BTreeMap<String, String> {
        BTreeMap::from([
            ("outcome".to_string(), self.outcome.clone()),
            ("duration_s".to_string(), format!("{:.3}", self.duration_s)),
            ("mean_force_n".to_string(), format!("{:.4}", self.mean_force_n)),
            ("button_presses".to_string(), self.button_presses.to_string()),
        ])
    }

    /// Reads a `pia_outcome` map back: `None` without `outcome`; a number that is
    /// missing or unreadable (a recording by an older pia had no `button_presses`)
    /// reads as 0 or NaN, never as a plausible value.
    pub fn from_map(map: &BTreeMap<String, String>) -> Option<RunOutcome> {
        let num = |k: &str| map.get(k).and_then(|v| v.parse::<f64>().ok()).unwrap_or(f64::NAN);
        Some(RunOutcome {
            outcome: map.get("outcome")?.clone(),
            duration_s: num("duration_s"),
            mean_force_n: num("mean_force_n"),
            button_presses: map.get("button_presses").and_then(|v| v.parse().ok()).unwrap_or(0),
        })
    }
}
