//! pia's own protocol messages, JSON in a `std_msgs/String`: the lab's synchronisation
//! (lock-step) and a stopping predictor service's farewell.
//!
//! The lab's synchronisation protocol: how `pia sim --live`, `pia control` and
//! `pia serve` agree on who is there before the first tick, and on when a tick is
//! complete, so a lock-step live run computes exactly what the in-process run does
//! whatever the machine's load, the start-up order or the network's topology.
//!
//! Three keys per robot, each a `std_msgs/String` carrying JSON (readable with any
//! ROS 2 or Zenoh tool):
//!
//! - `<robot>/pia/sync` ([`SyncHello`], lab → peers): the lab's pacing. Sent until
//!   every peer the run needs has answered, and again when a peer appears.
//! - `<robot>/pia/sync_ack` ([`SyncAck`], peers → lab): a controller or a
//!   predictor service answers a hello. A controller lists the predictor services
//!   it sees serving the robot, so the lab knows the controller ↔ service link is up too.
//! - `<robot>/pia/prediction_status` ([`TickStatus`], service → lab and controller):
//!   for every tick of a lock-step robot, whether the service predicted it
//!   (sent after the prediction itself). The lab and the controller wait for it,
//!   so the prediction of tick *k* is in the controller before tick *k* + 1.
//!
//! Why: Zenoh peers deliver in order per pair of sessions, but not across
//! sessions; and peers in `peer_to_peer` mode do not route for each other, so a
//! link between two processes exists only once gossip has made it. Waiting for
//! answers, not for wall time, makes the run independent of both.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use crate::{RosMessage, StringMsg};

/// How the lab paces its ticks.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Pacing {
    /// Each tick waits for the controller's command and the predictor's answer.
    #[default]
    Lockstep,
    /// Ticks follow the wall clock (times a rate); nobody waits.
    Realtime,
}

/// The lab's hello on `<robot>/pia/sync`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SyncHello {
    /// Counts the hellos of this run from 1.
    pub seq: u64,
    /// The pacing of the run.
    pub pacing: Pacing,
    /// The real-time factor (0 in lock-step).
    #[serde(default)]
    pub rate: f64,
    /// The run's id, unique per lab process: a new id under a known robot name is a
    /// new run, whose stamps start again from 0.
    pub run: String,
}

/// Who answers a hello.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PeerRole {
    /// `pia control`.
    Controller,
    /// `pia serve`.
    Predictor,
}

/// A peer's answer on `<robot>/pia/sync_ack`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SyncAck {
    /// The hello answered.
    pub seq: u64,
    /// Who answers.
    pub role: PeerRole,
    /// The controller's robot, or the service's name (its token is `pia/predictor/<name>/<zid>`).
    pub name: String,
    /// A controller's: the services it sees serving this robot (answered a hello, token alive).
    #[serde(default)]
    pub predictors: Vec<String>,
}

/// The service's answer to one tick of a lock-step robot, on `<robot>/pia/prediction_status`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TickStatus {
    /// The tick (the stamp of the controller's environment force) [ns].
    pub stamp_ns: u64,
    /// A prediction stamped `stamp_ns` was published just before this status.
    pub predicted: bool,
    /// Why not, when not (window still filling, a gap, a refused input).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    /// The service's name.
    pub service: String,
}

/// Stamps closer than this belong to the same tick (they differ by rounding at most; ticks are 100 ms apart).
pub const SAME_TICK_NS: u64 = 1_000_000;

/// True if `status` (the newest tick answer) answers the tick at `tick_ns`, and the
/// prediction it announces is in (`newest_prediction_ns`): what the lab and the
/// controller both wait for.
pub fn tick_answered(status: Option<&TickStatus>, newest_prediction_ns: Option<u64>, tick_ns: u64) -> bool {
    match status {
        Some(s) if s.stamp_ns + SAME_TICK_NS >= tick_ns => {
            !s.predicted || newest_prediction_ns.is_some_and(|p| p + SAME_TICK_NS >= s.stamp_ns)
        }
        _ => false,
    }
}

/// Why a protocol message was refused.
#[derive(Debug, thiserror::Error)]
pub enum SyncError {
    /// Not a `std_msgs/String`.
    #[error("not a std_msgs/String: {0}")]
    Cdr(#[from] crate::CdrError),
    /// Not the message's JSON.
    #[error("not a {what}: {source}")]
    Json {
        /// The message expected.
        what: &'static str,
        /// The parser's reason.
        source: serde_json::Error,
    },
}

/// Encodes a protocol message as `std_msgs/String` CDR.
///
/// # Errors
/// [`SyncError`] if the message cannot be written (never for these types).
pub fn encode<T: Serialize>(msg: &T) -> Result<Vec<u8>, SyncError> {
    let data = serde_json::to_string(msg).map_err(|source| SyncError::Json { what: "protocol message", source })?;
    Ok(StringMsg { data }.encode()?)
}

/// Decodes a protocol message from `std_msgs/String` CDR.
///
/// # Errors
/// [`SyncError`] for a payload that is not the message.
pub fn decode<T: for<'de> Deserialize<'de>>(bytes: &[u8], what: &'static str) -> Result<T, SyncError> {
    let s = StringMsg::decode(bytes)?;
    serde_json::from_str(&s.data).map_err(|source| SyncError::Json { what, source })
}

/// What a service that stops says on its way out, after its last prediction and
/// before its token goes (`pia/farewell/<name>/<zid>`, JSON): the newest tick it
/// answered of each robot it served. Its runner-ups answer the newer ticks they framed
/// (`pia_live::fleet::Handover`).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Farewell {
    /// Robot → the stamp [ns] of the newest tick it answered.
    pub last_answered: BTreeMap<String, u64>,
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn messages_round_trip_as_json_strings() {
        let h = SyncHello { seq: 3, pacing: Pacing::Lockstep, rate: 0.0, run: "r1".into() };
        let b = encode(&h).unwrap();
        assert_eq!(StringMsg::decode(&b).unwrap().data, r#"{"seq":3,"pacing":"lockstep","rate":0.0,"run":"r1"}"#);
        assert_eq!(decode::<SyncHello>(&b, "hello").unwrap(), h);
        let r = SyncHello { seq: 1, pacing: Pacing::Realtime, rate: 4.0, run: "r2".into() };
        assert_eq!(decode::<SyncHello>(&encode(&r).unwrap(), "hello").unwrap(), r);
        let a = SyncAck { seq: 2, role: PeerRole::Controller, name: "tiago".into(), predictors: vec!["default".into()] };
        assert_eq!(decode::<SyncAck>(&encode(&a).unwrap(), "ack").unwrap(), a);
        let s = TickStatus { stamp_ns: 100_000_000, predicted: false, reason: Some("window 3/20".into()), service: "x".into() };
        assert_eq!(decode::<TickStatus>(&encode(&s).unwrap(), "status").unwrap(), s);
    }

    #[test]
    fn garbage_is_an_error_not_a_panic() {
        assert!(matches!(decode::<SyncHello>(b"\x00\x01", "hello"), Err(SyncError::Cdr(_))));
        let wrong = StringMsg { data: r#"{"seq":"x"}"#.into() }.encode().unwrap();
        let e = decode::<SyncHello>(&wrong, "hello").unwrap_err();
        assert!(e.to_string().starts_with("not a hello"), "{e}");
        let extra = StringMsg { data: r#"{"seq":1,"pacing":"lockstep","run":"x","evil":1}"#.into() }.encode().unwrap();
        assert!(decode::<SyncHello>(&extra, "hello").is_err());
    }
}
