//! Several `pia serve` on one Zenoh network: which service serves which robot.
//!
//! Every service holds a liveliness token `pia/predictor/<name>/<zid>` (its Zenoh
//! identity, so two services started with the same options still differ) and
//! watches the others'. Each robot is served by the member of highest rendezvous
//! score `score(member, robot)` — every service computes the same owner from the
//! same members, a member that joins takes only its share, and one that leaves gives
//! its robots to the others without moving anyone else's.
//!
//! No robot gets two predictions for one tick: a member counts for the others a
//! settling time after they first see it (its window's span, [`SETTLE`] by default:
//! it keeps its robots' windows from the moment it joins, so they are full when it
//! starts), but for itself only [`MARGIN`] later, so a robot's old owner has stopped
//! before its new one starts (as long as a token reaches the others within
//! [`MARGIN`]). A member that leaves counts at once for nobody: it can no longer
//! publish. The core here is I/O-free; `serve` feeds it the liveliness events.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

/// How long a member must have been seen before it counts for the others, by
/// default: the default window's span (20 frames at 10 Hz).
pub const SETTLE: Duration = Duration::from_secs(2);

/// How much later a member counts for itself: the longest a token may take to reach
/// the others (on a LAN it takes milliseconds). A robot that moves to a new member
/// goes without predictions for at most this long.
pub const MARGIN: Duration = Duration::from_millis(300);

/// The rendezvous score of `robot` on `member`: FNV-1a over both (a separator
/// between), then SplitMix64's finaliser — a fixed function, so that services built
/// apart agree.
pub fn score(member: &str, robot: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in member.bytes().chain(std::iter::once(0xff)).chain(robot.bytes()) {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h ^= h >> 30;
    h = h.wrapping_mul(0xbf58_476d_1ce4_e5b9);
    h ^= h >> 27;
    h = h.wrapping_mul(0x94d0_49bb_1331_11eb);
    h ^ (h >> 31)
}

/// The fleet as one service sees it.
#[derive(Debug, Clone)]
pub struct Membership {
    me: String,
    settle: Duration,
    joined: Option<Instant>,
    others: BTreeMap<String, Instant>,
}

impl Membership {
    /// A service called `me` (`<name>/<zid>`), not yet joined, settling for [`SETTLE`].
    pub fn new(me: impl Into<String>) -> Self {
        Self { me: me.into(), settle: SETTLE, joined: None, others: BTreeMap::new() }
    }

    /// Settling for `settle` instead (a model whose window spans longer; every service
    /// of a fleet should use the same).
    pub fn with_settle(mut self, settle: Duration) -> Self {
        self.settle = settle;
        self
    }

    /// Its own member name.
    pub fn me(&self) -> &str {
        &self.me
    }

    /// Its token was declared at `now`.
    pub fn join(&mut self, now: Instant) {
        self.joined = Some(now);
    }

    /// Its token was withdrawn (it hung, or is stopping): it serves nobody.
    pub fn withdraw(&mut self) {
        self.joined = None;
    }

    /// Whether its own token is declared.
    pub fn is_joined(&self) -> bool {
        self.joined.is_some()
    }

    /// Another member's token appeared (first sight kept) or disappeared.
    pub fn saw(&mut self, member: &str, alive: bool, now: Instant) {
        if member == self.me {
            return;
        }
        if alive {
            self.others.entry(member.to_owned()).or_insert(now);
        } else {
            self.others.remove(member);
        }
    }

    /// The members that count at `now` (itself included once settled).
    pub fn members(&self, now: Instant) -> Vec<&str> {
        self.counted(now, false).collect()
    }

    /// The others seen at least the settling time ago, then itself: once settled
    /// (`eager` false: [`MARGIN`] later), or from the moment it joined (`eager`).
    fn counted(&self, now: Instant, eager: bool) -> impl Iterator<Item = &str> {
        let me_counts = self.joined.is_some_and(|j| eager || now.saturating_duration_since(j) >= self.settle + MARGIN);
        let settle = self.settle;
        self.others
            .iter()
            .filter(move |(_, since)| now.saturating_duration_since(**since) >= settle)
            .map(|(m, _)| m.as_str())
            .chain(me_counts.then_some(self.me.as_str()))
    }

    /// The member that serves `robot` at `now`, if any counts.
    pub fn owner(&self, robot: &str, now: Instant) -> Option<&str> {
        self.counted(now, false).max_by_key(|m| (score(m, robot), *m))
    }

    /// Whether this service serves `robot` at `now`.
    pub fn owns(&self, robot: &str, now: Instant) -> bool {
        self.owner(robot, now) == Some(self.me.as_str())
    }

    /// Whether this service keeps `robot`'s window: it serves it, would serve it were
    /// its server gone (the runner-up of the same ranking, so a hand-over finds the
    /// window full), or will once settled (itself counted from the moment it joined).
    /// With two services each keeps every robot's window; with `n`, about `2 / n`.
    /// Allocation-free: it runs for every input message.
    pub fn keeps(&self, robot: &str, now: Instant) -> bool {
        if self.joined.is_none() {
            return false;
        }
        let mine = (score(&self.me, robot), self.me.as_str());
        // Kept unless two others rank above it.
        self.counted(now, true).filter(|m| (score(m, robot), *m) > mine).take(2).count() < 2
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn robots(n: usize) -> Vec<String> {
        (0..n).map(|i| format!("r{i:03}")).collect()
    }

    #[test]
    fn every_robot_has_one_owner_and_a_new_member_takes_only_its_share() {
        let t0 = Instant::now();
        let later = t0 + 10 * SETTLE;
        let names = ["serve/a", "serve/b", "serve/c"];
        let views: Vec<Membership> = names
            .iter()
            .map(|me| {
                let mut m = Membership::new(*me);
                m.join(t0);
                for o in names {
                    m.saw(o, true, t0);
                }
                m
            })
            .collect();
        let rs = robots(600);
        let mut share = [0usize; 3];
        for r in &rs {
            let owners: Vec<bool> = views.iter().map(|v| v.owns(r, later)).collect();
            assert_eq!(owners.iter().filter(|o| **o).count(), 1, "{r}: exactly one owner");
            share[owners.iter().position(|o| *o).unwrap()] += 1;
            // Every service agrees on who it is.
            assert!(views.iter().all(|v| v.owner(r, later) == views[0].owner(r, later)));
        }
        assert!(share.iter().all(|s| (150..250).contains(s)), "{share:?}: about a third each");
        // Each robot's window is kept by two of the three: its server and its runner-up.
        for r in &rs {
            assert_eq!(views.iter().filter(|v| v.keeps(r, later)).count(), 2, "{r}");
        }
        // c leaves: a and b keep their robots and share c's.
        let mut two: Vec<Membership> = views[..2].to_vec();
        for v in &mut two {
            v.saw("serve/c", false, later);
        }
        for r in &rs {
            let before = views[0].owner(r, later).unwrap().to_owned();
            let after = two[0].owner(r, later).unwrap();
            if before != "serve/c" {
                assert_eq!(after, before, "{r} moved though its owner stayed");
            }
            assert_eq!(two.iter().filter(|v| v.owns(r, later)).count(), 1);
        }
    }

    #[test]
    fn a_joining_member_starts_after_the_old_owner_stops() {
        let t0 = Instant::now();
        let mut old = Membership::new("serve/old");
        old.join(t0);
        let late = t0 + 10 * SETTLE;
        let mut new = Membership::new("serve/new");
        new.join(late);
        new.saw("serve/old", true, late);
        // The old one hears of the new one 50 ms after it joined.
        old.saw("serve/new", true, late + Duration::from_millis(50));
        let moving: Vec<String> = robots(200).into_iter().filter(|r| score("serve/new", r) > score("serve/old", r)).collect();
        assert!(!moving.is_empty());
        for r in &moving {
            let mut t = late;
            while t < late + 4 * SETTLE {
                assert!(!(old.owns(r, t) && new.owns(r, t)), "{r} served twice at {:?}", t - late);
                t += Duration::from_millis(10);
            }
            assert!(new.owns(r, late + 3 * SETTLE) && !old.owns(r, late + 3 * SETTLE));
        }
        // The runner-up keeps the window, so it can take over at once.
        for r in robots(50) {
            assert!(old.keeps(&r, late + 3 * SETTLE) && new.keeps(&r, late + 3 * SETTLE), "two services: both keep {r}");
        }
        // Its own name never counts twice, and a withdrawn member serves nobody.
        new.saw("serve/new", true, late);
        assert_eq!(new.members(late + 3 * SETTLE).len(), 2);
        new.withdraw();
        assert!(moving.iter().all(|r| !new.owns(r, late + 10 * SETTLE) && !new.keeps(r, late + 10 * SETTLE)));
    }

    #[test]
    fn the_score_is_fixed() {
        // The same numbers on every build: services built apart must agree.
        assert_eq!(score("a", "r1"), score("a", "r1"));
        assert_ne!(score("a", "r1"), score("r1", "a"));
        assert_ne!(score("ab", "c"), score("a", "bc"), "the separator keeps the parts apart");
        // Values from an independent implementation (Python, the same definition).
        assert_eq!(score("serve/x", "tiago"), 0xbd24_c2f5_b2d0_9fa9);
        assert_eq!(score("a", "r1"), 0xff2b_c72c_301c_446e);
    }
}
