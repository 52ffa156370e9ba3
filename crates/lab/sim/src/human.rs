//! A simulated volunteer: their own route intention, what they perceive (signs the
//! robot cannot read), a body that walks, the arm that holds the bar, and the buttons
//! they press.
//!
//! The human is a [`Body`] with walking limits (speed forward, sideways and backwards,
//! acceleration, smooth acceleration changes) that never enters a solid or the robot;
//! they plan their own footpath on the map when a solid stands between them and where
//! they want to be. Where they want to be is their *slot* at arm's reach beyond the
//! bar's end — beside the robot, or walked round behind it (a configuration change,
//! or as far as a wall demands) no faster than they walk sideways; the robot's arm
//! follows that swing.
//!
//! They express their intention by where they hold the bar: they lead it by a force
//! `g · m · (v_des − v_pair)` (saturated at their strength), with `v_des` towards a
//! point of their own route they look `t_a` ahead (1–2 s: they lead into a turn
//! before it), `v_pair` the pair's velocity as they saw it `τ` ago turned on by its
//! seen yaw rate (their internal model), and `m(t)` rising from 1 to 2 when the object
//! keeps going against them for longer than their patience; the lead changes
//! smoothly (`INTENT_S`). The force on the bar is the consequence: their arm is an
//! anisotropic spring–damper (stiffness `K` along the arm, `K/3` across; damping `D`)
//! from where their hand holds to the bar's end. The hand follows the bar's end as
//! they feel it (a reflex latency late) and regulates the felt elastic force to the
//! one they mean (people keep a carried object's internal force low); the body walks
//! with the bar's pull. What is left — the robot's motion they could not anticipate,
//! walls they are squeezed against, what their reach or walking cannot follow — is
//! felt and exerted. Tremor is added. They know nothing of the controller.

use std::collections::VecDeque;

use pia_forcemodel::{Button, Disk, Map, PlanRequest, PlanStatus, Planner, PlannerParams, Pose2, Vec2, saturate};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use crate::body::{Body, WalkLimits, away_from_solids};
use crate::cohort::Traits;
use crate::pair::{BETA_BEHIND, BETA_SIDE, Pair};
use pia_control::{ButtonSet, Scenario};
mod walk;

/// A press the human decided on, due at a time.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Pending {
    due_s: f64,
    button: Button,
    /// The request this press answers (0: unsolicited).
    reply_to: u32,
}

/// Hick–Hyman law: the time to choose among `n` equally likely answers grows by this
/// much per bit, `log2(n + 1)` bits (Hick 1952: about 150 ms per bit) [s].
const CHOICE_S_PER_BIT: f64 = 0.15;
/// Spread of a person's response times from one answer to the next: the log of the
/// time is normal with this deviation (response times are right-skewed; their
/// coefficient of variation is 0.2–0.4).
const RESPONSE_LOG_SD: f64 = 0.3;

/// What the human saw at one physics step.
#[derive(Debug, Clone, Copy)]
struct Seen {
    slot: Vec2,
    slot_v: Vec2,
    pair_v: Vec2,
    pair_w: f64,
    slot_beta: f64,
    hand: Vec2,
    hand_v: Vec2,
}

/// How far the body can squeeze against a wall or pillar (turning the shoulders: a
/// 0.22 m half-width becomes about 0.14 m side on) [m].
const SQUEEZE_M: f64 = 0.08;
/// How far the hand reaches from the body's centre [m].
const REACH_M: f64 = 0.55;
/// How fast the arm's posture follows where they want their hand [s].
pub const POSTURE_S: f64 = 0.3;
/// How much stiffer the arm is along itself than across.
const ARM_ANISOTROPY: f64 = 3.0;
/// How readily the body walks with the bar's pull: N per m/s.
const BODY_ADMITTANCE_NS_M: f64 = 60.0;
/// How much faster than their slot they walk to catch up with it [m/s].
const CATCH_UP_MPS: f64 = 0.6;
/// How hard they steer the object off a wall near them, per their speed at contact.
const AWAY_GAIN: f64 = 0.5;
/// Bandwidth of their force regulation [1/s].
pub const FORCE_RATE: f64 = 8.0;
/// Latency of feeling the bar's motion in the hand (long-latency reflex) [s].
pub const HAPTIC_DELAY_S: f64 = 0.06;
/// Time constant of their force intention's changes [s].
pub const INTENT_S: f64 = 0.2;

/// The simulated volunteer during one run.
#[derive(Debug, Clone)]
pub struct Human {
    traits: Traits,
    buttons: ButtonSet,
    planner: Planner,
    /// Plans the body's own footpath when a solid stands between them and their slot.
    foot_planner: Planner,
    /// The next point of that footpath, while there is one.
    footpath: Option<Vec2>,
    clearance_side: f64,
    clearance_behind: f64,
    /// Chosen option per decision point.
    chosen: Vec<String>,
    /// Options known to be blocked (seen signs), per decision.
    blocked: Vec<Vec<String>>,
    /// Decision points already passed.
    passed: Vec<bool>,
    /// Round-2 route button already pressed for this decision.
    pressed_route: Vec<bool>,
    /// A route press made (or decided and on its way) for this decision, unasked or
    /// as an answer.
    said_route: Vec<bool>,
    /// Signs still standing (the assistant removes the others' once a route is chosen).
    sign_standing: Vec<bool>,
    /// Signs seen.
    sign_seen: Vec<bool>,
    behind: bool,
    config_pressed: bool,
    pending: Vec<Pending>,
    /// What they saw, per physics step: (slot point, its velocity, the pair's velocity,
    /// the bar's end, its velocity).
    history: VecDeque<Seen>,
    /// Where the hand holds, world frame (the arm's posture).
    hand_anchor: Vec2,
    /// The arm's elastic force, per physics step, over the reflex latency.
    felt: VecDeque<Vec2>,
    /// How far they lead the bar's end now (smoothed intention) [m].
    lead: Vec2,
    /// The body.
    body: Body,
    /// Their slot's angle about the wrist (where they walk to) and its rate.
    slot_beta: f64,
    slot_rate: f64,
    /// The slot they are heading for (chosen at each tick).
    slot_target: f64,
    /// True while the body is held off a solid (brushing it).
    brushing: bool,
    /// Since when a slot nearer the side has been clear.
    clear_since_s: Option<f64>,
    against_s: f64,
    last_take_control_s: f64,
    noise_state: Vec2,
    /// The force applied now, world frame [N].
    pub force: Vec2,
    /// The desired velocity of the object now, world frame [m/s].
    pub desired_velocity: Vec2,
    /// Presses made.
    pub presses: u32,
}

fn option_names(scn: &Scenario, d: usize) -> Vec<String> {
    scn.map.decisions.get(d).map(|x| x.options.keys().cloned().collect()).unwrap_or_default()
}

impl Human {
    /// A volunteer with `traits` starting a run of `scn` with `buttons` on the handle,
    /// standing at their slot of `pair`.
    pub fn new(
        traits: &Traits,
        scn: &Scenario,
        map: &Map,
        pair: &Pair,
        buttons: ButtonSet,
        planner: &PlannerParams,
        rng: &mut ChaCha8Rng,
    ) -> Self {
        let n = scn.map.decisions.len();
        let mut h = Self {
            traits: traits.clone(),
            buttons,
            planner: Planner::new(Some(map), planner),
            foot_planner: Planner::new(
                Some(map),
                &PlannerParams { replan_period_s: 0.5, waypoint_reached_m: 0.15, ..planner.clone() },
            ),
            footpath: None,
            clearance_side: planner.clearance_side_by_side_m,
            clearance_behind: planner.clearance_behind_m,
            chosen: vec![String::new(); n],
            blocked: vec![Vec::new(); n],
            passed: vec![false; n],
            pressed_route: vec![false; n],
            said_route: vec![false; n],
            sign_standing: vec![true; scn.signs.len()],
            sign_seen: vec![false; scn.signs.len()],
            behind: false,
            config_pressed: false,
            pending: Vec::new(),
            history: VecDeque::new(),
            hand_anchor: pair.hand(),
            felt: VecDeque::new(),
            lead: Vec2::zeros(),
            body: Body::new(pair.slot_at(pair.beta), pair.pose.yaw, pair.cfg.human_radius_m, SQUEEZE_M),
            slot_beta: pair.beta,
            slot_rate: 0.0,
            slot_target: pair.beta,
            brushing: false,
            clear_since_s: None,
            against_s: 0.0,
            last_take_control_s: f64::NEG_INFINITY,
            noise_state: Vec2::zeros(),
            force: Vec2::zeros(),
            desired_velocity: Vec2::zeros(),
            presses: 0,
        };
        let start = scn.start().position();
        for d in 0..n {
            // Will they use "change configuration" if a route needs it? Decided once.
            let will_reconfigure = buttons == ButtonSet::Round1 && rng.random::<f64>() < traits.button_readiness;
            h.chosen[d] = h.choose(scn, map, d, &start, will_reconfigure);
        }
        h
    }

    /// Picks an option at decision `d`: feasible ones (side by side, or behind if they
    /// will reconfigure), weighted by `exp(−bias · extra length)`, drawn with their
    /// preference number for that decision.
    fn choose(&self, scn: &Scenario, map: &Map, d: usize, from: &Vec2, can_go_behind: bool) -> String {
        let Some(dec) = scn.map.decisions.get(d) else { return String::new() };
        let next = scn.map.decisions.get(d + 1).map_or(scn.goal(), |n| Vec2::from(n.at));
        let mut cands: Vec<(String, f64)> = Vec::new();
        for (name, vias) in &dec.options {
            if self.blocked[d].contains(name) {
                continue;
            }
            let clear_needed = if can_go_behind { self.clearance_behind } else { self.clearance_side };
            if vias.iter().any(|v| map.distance_to_solid(&Vec2::from(*v)) < clear_needed) {
                continue;
            }
            let mut len = 0.0;
            let mut prev = *from;
            for v in vias {
                let v = Vec2::from(*v);
                len += (v - prev).norm();
                prev = v;
            }
            len += (next - prev).norm();
            cands.push((name.clone(), len));
        }
        if cands.is_empty() {
            // Everything known is blocked or too narrow: keep the least bad, the first option.
            return option_names(scn, d).into_iter().find(|o| !self.blocked[d].contains(o)).unwrap_or_default();
        }
        let lmin = cands.iter().map(|c| c.1).fold(f64::INFINITY, f64::min);
        let w: Vec<f64> = cands.iter().map(|c| (-self.traits.shortest_bias * (c.1 - lmin)).exp()).collect();
        let total: f64 = w.iter().sum();
        let u = self.traits.route_draws.get(d).copied().unwrap_or(0.5) * total;
        let mut acc = 0.0;
        for (c, wi) in cands.iter().zip(&w) {
            acc += wi;
            if u <= acc {
                return c.0.clone();
            }
        }
        cands.last().map(|c| c.0.clone()).unwrap_or_default()
    }

    /// True if the human walks behind the robot.
    pub fn behind(&self) -> bool {
        self.behind
    }

    /// The chosen option at each decision point.
    pub fn chosen(&self) -> &[String] {
        &self.chosen
    }

    /// True once a sign made them change route.
    pub fn rerouted(&self) -> bool {
        self.blocked.iter().any(|b| !b.is_empty())
    }

    /// Which signs still stand.
    pub fn signs_standing(&self) -> &[bool] {
        &self.sign_standing
    }

    fn vias(&self, scn: &Scenario) -> Vec<Vec2> {
        let mut v = Vec::new();
        for (d, dec) in scn.map.decisions.iter().enumerate() {
            if self.passed[d] {
                continue;
            }
            if let Some(o) = dec.options.get(&self.chosen[d]) {
                v.extend(o.iter().map(|p| Vec2::from(*p)));
            }
        }
        v
    }

    fn press(&mut self, now: f64, button: Button, rng: &mut ChaCha8Rng) {
        let wrong = rng.random::<f64>() < self.traits.wrong_button_rate;
        let set: &[Button] = match self.buttons {
            ButtonSet::None => return,
            ButtonSet::Round1 => &[Button::TakeControl, Button::NotThisPath, Button::ChangeConfiguration],
            ButtonSet::Round2 => &[Button::Left, Button::Middle, Button::Right],
        };
        let b = if wrong {
            let others: Vec<Button> = set.iter().copied().filter(|b| *b != button).collect();
            others.get(rng.random_range(0..others.len().max(1))).copied().unwrap_or(button)
        } else {
            button
        };
        self.pending.push(Pending { due_s: now + self.traits.button_delay_s, button: b, reply_to: 0 });
    }

    /// The robot asks which way (request `id`, answers `options`, route buttons): with
    /// probability `button_readiness` they answer with the route they have chosen at
    /// the decision point nearest in front of the robot, not yet passed (if it is
    /// among the options; else they do not), a
    /// wrong option with probability `wrong_button_rate`, after their own
    /// `button_delay_s` plus the Hick–Hyman time to choose among the options, the
    /// whole varying from answer to answer ([`RESPONSE_LOG_SD`]); late when that is
    /// past the robot's deadline. Having answered, they do not also press for that
    /// decision unasked; having pressed for it already (or decided to), they do not
    /// answer.
    pub fn hear(&mut self, now: f64, id: u32, options: &[Button], scn: &Scenario, robot: Pose2, rng: &mut ChaCha8Rng) {
        if self.buttons != ButtonSet::Round2 || options.is_empty() || rng.random::<f64>() >= self.traits.button_readiness {
            return;
        }
        // The question is about the choice the pair is nearing: the nearest decision
        // point in front of the robot, not yet passed.
        let heading = Vec2::new(robot.yaw.cos(), robot.yaw.sin());
        let Some(d) = (0..scn.map.decisions.len())
            .filter(|d| !self.passed[*d] && (Vec2::from(scn.map.decisions[*d].at) - robot.position()).dot(&heading) > 0.0)
            .min_by(|a, b| {
                let dist = |d: usize| (Vec2::from(scn.map.decisions[d].at) - robot.position()).norm();
                dist(*a).total_cmp(&dist(*b))
            })
        else {
            return;
        };
        // Already said (or about to: a press decided and on its way): nothing to add.
        if self.said_route[d] {
            return;
        }
        let Some(&want) = options.iter().find(|b| b.as_str() == self.chosen[d]) else { return };
        let others: Vec<Button> = options.iter().copied().filter(|b| *b != want).collect();
        let button = if !others.is_empty() && rng.random::<f64>() < self.traits.wrong_button_rate {
            others[rng.random_range(0..others.len())]
        } else {
            want
        };
        let choose = CHOICE_S_PER_BIT * ((options.len() + 1) as f64).log2();
        let spread = Normal::new(0.0, RESPONSE_LOG_SD).map_or(1.0, |n| n.sample(rng).exp());
        self.pressed_route[d] = true;
        self.said_route[d] = true;
        self.pending.push(Pending { due_s: now + (self.traits.button_delay_s + choose) * spread, button, reply_to: id });
    }

    /// Perception and decisions at a control tick: the assistant's sign removal, signs
    /// seen, route changes, and button presses decided. Returns the presses due now,
    /// each with the request it answers (0: unsolicited).
    ///
    /// Why it is long: a volunteer's perception and decisions at one tick, in the order
    /// they happen to a person (signs removed and seen, route changes, the buttons of
    /// round 1 and round 2, answers to the robot's questions), each reading what the
    /// ones before decided.
    pub fn tick(&mut self, now: f64, scn: &Scenario, map: &Map, pair: &Pair, rng: &mut ChaCha8Rng) -> Vec<(Button, u32)> {
        let robot = pair.pose.position();
        let eye = self.body.position;
        for (d, dec) in scn.map.decisions.iter().enumerate() {
            if self.passed[d] {
                continue;
            }
            let Some(vias) = dec.options.get(&self.chosen[d]) else { continue };
            let (Some(first), Some(last)) = (vias.first(), vias.last()) else { continue };
            // The assistant removes the signs of the other options once the pair commits.
            if (Vec2::from(*first) - robot).norm() < scn.commit_radius_m {
                for (i, s) in scn.signs.iter().enumerate() {
                    if s.decision == d && s.option != self.chosen[d] {
                        self.sign_standing[i] = false;
                    }
                }
            }
            if (Vec2::from(*last) - robot).norm() < 0.8 {
                self.passed[d] = true;
            }
            // Round 2: announce the route when approaching the decision point.
            if self.buttons == ButtonSet::Round2
                && !self.pressed_route[d]
                && (Vec2::from(dec.at) - robot).norm() < 2.0
                && d == self.passed.iter().position(|p| !p).unwrap_or(usize::MAX)
            {
                self.pressed_route[d] = true;
                if rng.random::<f64>() < self.traits.button_readiness {
                    let b = match self.chosen[d].as_str() {
                        "left" => Some(Button::Left),
                        "middle" => Some(Button::Middle),
                        "right" => Some(Button::Right),
                        _ => None,
                    };
                    if let Some(b) = b {
                        self.said_route[d] = true;
                        self.press(now, b, rng);
                    }
                }
            }
            // Round 1: a route that needs the human behind → "change configuration".
            if self.buttons == ButtonSet::Round1 && !self.config_pressed {
                let needs = vias.iter().any(|v| map.distance_to_solid(&Vec2::from(*v)) < self.clearance_side);
                if needs && (Vec2::from(dec.at) - robot).norm() < 4.0 {
                    self.config_pressed = true;
                    self.behind = true;
                    self.press(now, Button::ChangeConfiguration, rng);
                }
            }
        }
        // A removed sign no longer blocks its option (they see it gone).
        for (d, blocked) in self.blocked.iter_mut().enumerate() {
            blocked.retain(|o| {
                scn.signs.iter().enumerate().any(|(i, s)| s.decision == d && s.option == *o && self.sign_standing[i])
            });
        }
        // Signs: seen within sight range with a clear line of sight.
        for (i, s) in scn.signs.iter().enumerate() {
            if !self.sign_standing[i] || self.sign_seen[i] {
                continue;
            }
            let p = Vec2::from(s.position);
            let d = (p - eye).norm();
            let angle = (p - eye).y.atan2((p - eye).x);
            let visible = d <= self.traits.sight_range_m && map.raycast(&eye, angle, d).is_none_or(|r| r >= d - 0.05);
            if !visible {
                continue;
            }
            self.sign_seen[i] = true;
            if self.chosen.get(s.decision) == Some(&s.option) && !self.passed[s.decision] {
                self.blocked[s.decision].push(s.option.clone());
                let alt = self.choose(scn, map, s.decision, &robot, self.behind);
                self.chosen[s.decision] = alt;
                if self.buttons == ButtonSet::Round1 && rng.random::<f64>() < self.traits.button_readiness {
                    self.press(now, Button::NotThisPath, rng);
                }
            }
        }
        // Round 1: losing patience → take control (at most every 10 s).
        if self.buttons == ButtonSet::Round1
            && self.against_s > self.traits.patience_s + 2.0
            && now - self.last_take_control_s > 10.0
            && rng.random::<f64>() < 0.5 * self.traits.button_readiness
        {
            self.last_take_control_s = now;
            self.press(now, Button::TakeControl, rng);
        }
        // The human's own plan, from where the object is.
        let vias = self.vias(scn);
        let mut virt: Vec<Disk> = Vec::new();
        for (i, s) in scn.signs.iter().enumerate() {
            if self.sign_standing[i] && self.sign_seen[i] {
                virt.push(Disk { center: Vec2::from(s.position), radius: s.radius_m });
            }
        }
        let out = self.planner.update(&PlanRequest {
            position: robot,
            goal: scn.goal(),
            vias: &vias,
            clearance_m: if self.behind { self.clearance_behind } else { self.clearance_side },
            virtual_obstacles: &virt,
            time_s: now,
        });
        let speed = self.traits.preferred_speed_mps;
        // They look ahead along their route by anticipation × speed, so they lead the
        // object into a turn before reaching it.
        // A point they can lead towards in a straight line: not one round a corner.
        let reach = (speed * self.traits.anticipation_s).max(0.3);
        let clear = pair.cfg.robot_radius_m + 0.1;
        let ahead = [1.0, 0.75, 0.5, 0.25]
            .iter()
            .filter_map(|f| self.planner.point_ahead(&robot, reach * f))
            .find(|p| !segment_blocked(map, &robot, p, clear));
        let along = match (out.status, ahead.or(out.waypoint)) {
            (PlanStatus::Ok, Some(w)) => {
                let s = speed * (out.remaining_m / 1.0).min(1.0);
                (w - robot).try_normalize(1e-9).map_or(Vec2::zeros(), |u| u * s)
            }
            _ => Vec2::zeros(),
        };
        // Nobody walks into a wall: side by side, steer the object away from a wall close
        // to oneself or to the bar. (Walking behind, they follow in the robot's track.)
        let keep = 0.6;
        let mut away = Vec2::zeros();
        let near: &[Vec2] = if self.behind { &[] } else { &[eye, pair.hand()] };
        for &p in near {
            let d = map.distance_to_solid(&p);
            if d < keep {
                let h = 0.05;
                let grad = Vec2::new(
                    map.distance_to_solid(&(p + Vec2::new(h, 0.0))) - map.distance_to_solid(&(p - Vec2::new(h, 0.0))),
                    map.distance_to_solid(&(p + Vec2::new(0.0, h))) - map.distance_to_solid(&(p - Vec2::new(0.0, h))),
                );
                away += grad.try_normalize(1e-9).map_or(Vec2::zeros(), |u| u * speed * AWAY_GAIN * (keep - d) / keep);
            }
        }
        self.desired_velocity = along + away;
        // Their own footpath: straight to their slot when nothing solid is in between,
        // else round it on the map.
        let slot_now = pair.slot_at(self.slot_beta);
        let min_clear = self.body.radius - self.body.squeeze_m + 0.02;
        if segment_blocked(map, &self.body.position, &slot_now, min_clear) {
            let out = self.foot_planner.update(&PlanRequest {
                position: self.body.position,
                goal: slot_now,
                vias: &[],
                clearance_m: min_clear,
                virtual_obstacles: &[],
                time_s: now,
            });
            self.footpath = match out.status {
                PlanStatus::Ok => self.foot_planner.point_ahead(&self.body.position, 0.4).or(out.waypoint),
                _ => None,
            };
        } else {
            self.footpath = None;
        }
        // Where they will walk to: beside the robot, or as far behind as is clear. A
        // manoeuvre is committed to: they move further behind as soon as they see the
        // need, but come back towards the side only once it has stayed clear for 1.5 s.
        let want = pair.clear_beta(map, self.behind);
        if want < self.slot_target - 0.25 || (want < self.slot_target - 0.05 && !pair.clear_now(map, self.slot_target)) {
            self.slot_target = want;
            self.clear_since_s = None;
        } else if want > self.slot_target + 0.05 {
            let since = *self.clear_since_s.get_or_insert(now);
            if now - since >= 1.5 {
                self.slot_target = want;
                self.clear_since_s = None;
            }
        } else {
            self.clear_since_s = None;
        }
        let (due, later): (Vec<Pending>, Vec<Pending>) = self.pending.iter().partition(|p| p.due_s <= now);
        self.pending = later;
        self.presses += due.len() as u32;
        due.into_iter().map(|p| (p.button, p.reply_to)).collect()
    }

    /// The body now.
    pub fn body(&self) -> &Body {
        &self.body
    }

    /// The angle about the wrist the human walks to (the arm's reference).
    pub fn slot_beta(&self) -> f64 {
        self.slot_beta
    }

    /// The damping of their arm across it, which the bar's swing meets [N·s/m].
    pub fn arm_damping(&self) -> f64 {
        // The bar's swing moves the hand across the arm.
        self.traits.arm_damping_ns_m / ARM_ANISOTROPY
    }

    /// True while the body brushes a solid (held off it).
    pub fn brushing(&self) -> bool {
        self.brushing
    }

    /// The elastic force their lead means, with the arm's anisotropy.
    fn intended_force(&self, pair: &Pair, k: f64) -> Vec2 {
        let along = pair.bar_direction();
        let across = Vec2::new(-along.y, along.x);
        along * (k * self.lead.dot(&along)) + across * (k * self.lead.dot(&across) / ARM_ANISOTROPY)
    }

    fn limits(&self) -> WalkLimits {
        WalkLimits {
            forward_mps: self.traits.walk_speed_mps,
            sideways_mps: self.traits.sideways_speed_mps,
            backward_mps: self.traits.sideways_speed_mps,
            accel_mps2: self.traits.walk_accel_mps2,
            accel_lag_s: 0.1,
            velocity_lag_s: 0.2,
            turn_rate_rad_s: 2.5,
        }
    }
}

/// True if a disc keeping `clear` from solids cannot walk straight from `a` to `b`.
fn segment_blocked(map: &Map, a: &Vec2, b: &Vec2, clear: f64) -> bool {
    let n = ((b - a).norm() / 0.08).ceil().max(1.0) as usize;
    (1..n).any(|k| map.distance_to_solid(&(a + (b - a) * (k as f64 / n as f64))) < clear)
}

/// The next point towards `target` for a walker at `from` who must keep `clear` from
/// `centre`: the target itself if the straight line keeps clear, else a point a
/// little round the circle of radius `clear` (or more) on the shorter side.
fn detour_around(centre: Vec2, clear: f64, from: Vec2, target: Vec2) -> Vec2 {
    let (d, _) = pia_forcemodel::point_segment(&centre, &from, &target);
    if d >= clear {
        return target;
    }
    let a = from - centre;
    let b = target - centre;
    let ang_a = a.y.atan2(a.x);
    let turn = pia_forcemodel::wrap_angle(b.y.atan2(b.x) - ang_a);
    let step = turn.clamp(-0.5, 0.5);
    let r = a.norm().max(clear).max(b.norm().min(clear * 1.3));
    let ang = ang_a + step;
    centre + Vec2::new(ang.cos(), ang.sin()) * r
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_way_round_the_robot_keeps_clear_of_it() {
        let c = Vec2::new(0.0, 0.0);
        // Straight across would pass the robot's centre: go round.
        let from = Vec2::new(-1.0, 0.05);
        let to = Vec2::new(1.0, 0.0);
        let mut p = from;
        for _ in 0..200 {
            let next = detour_around(c, 0.6, p, to);
            let step = next - p;
            p += step * (0.05 / step.norm().max(0.05));
            assert!(p.norm() >= 0.6 - 0.06, "{p:?}");
        }
        assert!((p - to).norm() < 0.06, "{p:?}");
        // A clear line is walked straight.
        assert_eq!(detour_around(c, 0.6, Vec2::new(-1.0, 1.0), Vec2::new(1.0, 1.0)), Vec2::new(1.0, 1.0));
    }
}
