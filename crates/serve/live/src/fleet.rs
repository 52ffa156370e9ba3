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
//!
//! A hand-over loses no tick ([`Handover`]): the runner-up frames every tick of the
//! robots it keeps and leaves it to their server; when the server stops, its
//! [`Farewell`] says what it answered last, and the newest tick it did not is
//! predicted at once.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

pub use pia_msgs::protocol::Farewell;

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

/// How long a hand-over waits, by default, for a leaving member's farewell after its
/// token went: the farewell is data and the token's withdrawal travels at Zenoh's
/// control priority, ahead of data queued at the router, so it can arrive first
/// (milliseconds on a LAN; a fifth of a period here). Over a WAN or several routers,
/// set more ([`crate::ServeOptions::handover_grace_s`]).
pub const HANDOVER_GRACE: Duration = Duration::from_millis(20);

/// Robots a [`Handover`] keeps at most, left ticks and farewell entries alike (a peer
/// that invents robot names adds nothing beyond it).
pub const MAX_HANDOVER_ROBOTS: usize = 10_000;

/// The ticks a runner-up framed and left to their server, so that when a server stops
/// the robots handed to this service get their newest tick predicted at once if the
/// server had not answered it (the tick between the server's last answer and the
/// moment its token's withdrawal arrives would otherwise go unanswered). Which ticks
/// the server answered it says in its [`Farewell`]; a server that dies without one
/// (killed, cut off, hung) leaves nothing answered here, so no tick is predicted twice.
/// I/O-free: `serve` feeds it what it frames, the farewells and the members that leave.
#[derive(Debug, Clone)]
pub struct Handover {
    grace: Duration,
    /// Per robot: the newest tick [ns] this service framed and left to its server, when,
    /// and that server.
    left: BTreeMap<String, Left>,
    /// Farewells received, by member.
    farewells: BTreeMap<String, Farewell>,
    /// Members whose token went, and until when their farewell is awaited.
    departed: BTreeMap<String, Instant>,
    /// The newest tick this service answered of each robot it served (its own farewell).
    mine: BTreeMap<String, u64>,
}

#[derive(Debug, Clone)]
struct Left {
    stamp_ns: u64,
    at: Instant,
    server: String,
}

impl Default for Handover {
    fn default() -> Self {
        Self::with_grace(HANDOVER_GRACE)
    }
}

impl Handover {
    /// A hand-over that waits `grace` for a leaving member's farewell.
    pub fn with_grace(grace: Duration) -> Self {
        Handover { grace, left: BTreeMap::new(), farewells: BTreeMap::new(), departed: BTreeMap::new(), mine: BTreeMap::new() }
    }

    /// This service framed `robot`'s tick `stamp_ns` at `now` and left it to `server`.
    pub fn left_to_server(&mut self, robot: &str, stamp_ns: u64, server: &str, now: Instant) {
        let full = self.left.len() >= MAX_HANDOVER_ROBOTS;
        match self.left.get_mut(robot) {
            Some(l) => {
                (l.stamp_ns, l.at) = (stamp_ns, now);
                // The same server tick after tick: its name is not copied again.
                if l.server != server {
                    l.server = server.to_owned();
                }
            }
            None if !full => {
                self.left.insert(robot.to_owned(), Left { stamp_ns, at: now, server: server.to_owned() });
            }
            None => {}
        }
    }

    /// `member`'s farewell arrived (before or after its token went). Only the robots
    /// left to it are kept; a second farewell replaces the first.
    pub fn farewell(&mut self, member: &str, mut f: Farewell) {
        f.last_answered.retain(|r, _| self.left.get(r).is_some_and(|l| l.server == member));
        if self.farewells.len() < MAX_HANDOVER_ROBOTS || self.farewells.contains_key(member) {
            self.farewells.insert(member.to_owned(), f);
        }
    }

    /// `member`'s token went at `now`: its farewell is awaited a grace longer.
    pub fn member_left(&mut self, member: &str, now: Instant) {
        if self.departed.len() < MAX_HANDOVER_ROBOTS {
            self.departed.insert(member.to_owned(), now + self.grace);
        }
    }

    /// How long until a departure is settled, by its farewell or its grace (`None`:
    /// none is waiting).
    pub fn wait(&self, now: Instant) -> Option<Duration> {
        if self.departed.keys().any(|m| self.farewells.contains_key(m)) {
            return Some(Duration::ZERO);
        }
        self.departed.values().min().map(|d| d.saturating_duration_since(now))
    }

    /// The robots whose newest tick is to be predicted now. For each departed member
    /// whose farewell is here: every robot left to it that this service now `owns`,
    /// whose left tick is newer than the farewell's last answer, is still the robot's
    /// `newest` frame (a window that moved on predicts its own next tick) and was framed
    /// less than `max_age` ago (an older one would come too late to matter). A departed
    /// member without a farewell once its grace is over (it died) hands nothing here.
    /// Either way its robots are no longer left to anyone.
    pub fn take_due(
        &mut self,
        now: Instant,
        max_age: Duration,
        owns: impl Fn(&str) -> bool,
        newest: impl Fn(&str) -> Option<u64>,
    ) -> Vec<String> {
        let settled: Vec<String> = self
            .departed
            .iter()
            .filter(|(m, until)| self.farewells.contains_key(*m) || **until <= now)
            .map(|(m, _)| m.clone())
            .collect();
        let mut due = Vec::new();
        for member in settled {
            self.departed.remove(&member);
            let farewell = self.farewells.remove(&member);
            let robots: Vec<String> = self.left.iter().filter(|(_, l)| l.server == member).map(|(r, _)| r.clone()).collect();
            for robot in robots {
                let Some(l) = self.left.remove(&robot) else { continue };
                let Some(f) = &farewell else { continue };
                let unanswered = f.last_answered.get(&robot).is_none_or(|a| *a < l.stamp_ns);
                let fresh = now.saturating_duration_since(l.at) < max_age;
                if unanswered && fresh && owns(&robot) && newest(&robot) == Some(l.stamp_ns) {
                    due.push(robot);
                }
            }
        }
        due
    }

    /// This service answered `robot`'s tick `stamp_ns`.
    pub fn answered_here(&mut self, robot: &str, stamp_ns: u64) {
        if let Some(s) = self.mine.get_mut(robot) {
            *s = stamp_ns;
        } else if self.mine.len() < MAX_HANDOVER_ROBOTS {
            self.mine.insert(robot.to_owned(), stamp_ns);
        }
    }

    /// This service's farewell: the newest tick it answered of each robot.
    pub fn own_farewell(&self) -> Farewell {
        Farewell { last_answered: self.mine.clone() }
    }

    /// Keeps only the robots `keep` says this service still has (the others were
    /// forgotten or evicted).
    pub fn retain(&mut self, keep: impl Fn(&str) -> bool) {
        self.left.retain(|r, _| keep(r));
        self.mine.retain(|r, _| keep(r));
    }

    /// Robots with a tick left to their server.
    pub fn len(&self) -> usize {
        self.left.len()
    }

    /// Whether no tick is left to a server.
    pub fn is_empty(&self) -> bool {
        self.left.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn farewell(last: &[(&str, u64)]) -> Farewell {
        Farewell { last_answered: last.iter().map(|(r, s)| ((*r).to_owned(), *s)).collect() }
    }

    #[test]
    fn a_farewell_hands_over_the_newest_ticks_its_server_did_not_answer() {
        let t0 = Instant::now();
        let age = Duration::from_millis(100);
        let mut h = Handover::default();
        for r in ["a", "b", "c", "d", "e", "f"] {
            h.left_to_server(r, 200, "A", t0);
        }
        h.left_to_server("x", 200, "X", t0); // another server's robot
        assert!(h.take_due(t0, age, |_| true, |_| Some(200)).is_empty(), "nothing before a member leaves");
        // b answered, c only an older tick; a and f not at all; x is not A's to speak for.
        h.farewell("A", farewell(&[("b", 200), ("c", 100), ("x", 100), ("zz", 1)]));
        assert_eq!(h.wait(t0), None, "a farewell alone: the member still counts");
        h.member_left("A", t0);
        assert_eq!(h.wait(t0), Some(Duration::ZERO), "farewell and token both in: due at once");
        let owns = |r: &str| r != "e"; // e goes to a third service
        let newest = |r: &str| Some(if r == "d" { 300 } else { 200 }); // d's window moved on
        assert_eq!(h.take_due(t0, age, owns, newest), ["a", "c", "f"]);
        assert_eq!(h.wait(t0), None, "settled once");
        assert_eq!(h.len(), 1, "only x is still left to its server");
    }

    #[test]
    fn a_server_that_dies_without_a_farewell_hands_nothing_and_a_stale_tick_is_not_answered() {
        let t0 = Instant::now();
        let age = Duration::from_millis(100);
        let mut h = Handover::with_grace(Duration::from_millis(50));
        h.left_to_server("a", 200, "A", t0);
        h.left_to_server("old", 500, "B", t0);
        h.member_left("A", t0);
        assert_eq!(h.wait(t0), Some(Duration::from_millis(50)));
        assert!(h.take_due(t0 + Duration::from_millis(49), age, |_| true, |_| Some(200)).is_empty(), "within the grace");
        assert!(h.take_due(t0 + Duration::from_millis(50), age, |_| true, |_| Some(200)).is_empty(), "no farewell: it died");
        assert_eq!(h.len(), 1, "its robots are no longer left");
        // B says goodbye 120 ms after its robot's tick was framed: too late to matter.
        h.farewell("B", Farewell::default());
        h.member_left("B", t0 + Duration::from_millis(120));
        assert!(h.take_due(t0 + Duration::from_millis(120), age, |_| true, |_| Some(500)).is_empty());
        assert!(h.is_empty());
    }

    #[test]
    fn the_maps_are_bounded() {
        let t0 = Instant::now();
        let mut h = Handover::default();
        for i in 0..MAX_HANDOVER_ROBOTS + 10 {
            h.left_to_server(&format!("r{i}"), 1, "A", t0);
            h.member_left(&format!("m{i}"), t0);
            h.farewell(&format!("m{i}"), Farewell::default());
        }
        assert_eq!(
            (h.len(), h.departed.len(), h.farewells.len()),
            (MAX_HANDOVER_ROBOTS, MAX_HANDOVER_ROBOTS, MAX_HANDOVER_ROBOTS)
        );
        h.retain(|r| r == "r1");
        assert_eq!(h.len(), 1);
    }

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
