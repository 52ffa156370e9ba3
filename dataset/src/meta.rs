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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn map_round_trip() {
        let meta = RunMetadata {
            scenario: "corridor".into(),
            volunteer: "v07".into(),
            condition: "pia".into(),
            seed: u64::MAX,
            extra: BTreeMap::from([("robot".to_string(), "tiago".to_string())]),
        };
        let map = meta.to_map();
        assert_eq!(map["seed"], "18446744073709551615");
        assert_eq!(map["robot"], "tiago");
        assert_eq!(map.len(), 5);
        assert_eq!(RunMetadata::from_map(&map), Some(meta));
    }

    #[test]
    fn malformed_maps_are_none() {
        let mut map = RunMetadata::default().to_map();
        assert_eq!(RunMetadata::from_map(&map), Some(RunMetadata::default()));
        map.insert("seed".into(), "-1".into());
        assert_eq!(RunMetadata::from_map(&map), None);
        map.remove("seed");
        assert_eq!(RunMetadata::from_map(&map), None);
    }

    #[test]
    fn reserved_extra_keys_are_found() {
        let mut meta = RunMetadata::default();
        assert_eq!(meta.reserved_extra_key(), None);
        meta.extra.insert("seed".into(), "3".into());
        assert_eq!(meta.reserved_extra_key(), Some("seed"));
        // The field wins in the map.
        assert_eq!(meta.to_map()["seed"], "0");
    }
}
