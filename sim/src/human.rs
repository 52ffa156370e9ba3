//! A simulated volunteer: their own route intention, what they perceive (signs the
//! robot cannot read), the force they exert through the bar and the buttons they press.
//!
//! The human's force comes from their own intention and the bar's motion only:
//! `f = g · m(t) · (v_des(t − τ) − v_pair(t − τ)) + noise`, saturated at their strength,
//! with `v_des` along their own planned route at their preferred speed, `τ` their
//! reaction delay and `m(t)` rising from 1 to 2 when the object keeps going against
//! them for longer than their patience. They know nothing of the controller.

use std::collections::VecDeque;

use pia_forcemodel::{Button, Disk, Map, PlanRequest, PlanStatus, Planner, PlannerParams, Vec2, saturate};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use crate::cohort::Traits;
use crate::pair::Pair;
use crate::scenario::{ButtonSet, Scenario};

/// A press the human decided on, due at a time.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Pending {
    due_s: f64,
    button: Button,
}

/// The simulated volunteer during one run.
#[derive(Debug, Clone)]
pub struct Human {
    traits: Traits,
    buttons: ButtonSet,
    planner: Planner,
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
    /// Signs still standing (the assistant removes the others' once a route is chosen).
    sign_standing: Vec<bool>,
    /// Signs seen.
    sign_seen: Vec<bool>,
    behind: bool,
    config_pressed: bool,
    pending: Vec<Pending>,
    history: VecDeque<Vec2>,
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
    /// A volunteer with `traits` starting a run of `scn` with `buttons` on the handle.
    pub fn new(
        traits: &Traits,
        scn: &Scenario,
        map: &Map,
        buttons: ButtonSet,
        planner: &PlannerParams,
        rng: &mut ChaCha8Rng,
    ) -> Self {
        let n = scn.map.decisions.len();
        let mut h = Self {
            traits: traits.clone(),
            buttons,
            planner: Planner::new(Some(map), planner),
            clearance_side: planner.clearance_side_by_side_m,
            clearance_behind: planner.clearance_behind_m,
            chosen: vec![String::new(); n],
            blocked: vec![Vec::new(); n],
            passed: vec![false; n],
            pressed_route: vec![false; n],
            sign_standing: vec![true; scn.signs.len()],
            sign_seen: vec![false; scn.signs.len()],
            behind: false,
            config_pressed: false,
            pending: Vec::new(),
            history: VecDeque::new(),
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
        self.pending.push(Pending { due_s: now + self.traits.button_delay_s, button: b });
    }

    /// Perception and decisions at a control tick: the assistant's sign removal, signs
    /// seen, route changes, and button presses decided. Returns the presses due now.
    pub fn tick(&mut self, now: f64, scn: &Scenario, map: &Map, pair: &Pair, rng: &mut ChaCha8Rng) -> Vec<Button> {
        let robot = pair.pose.position();
        let eye = pair.human();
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
        let along = match (out.status, out.waypoint) {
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
                away += grad.try_normalize(1e-9).map_or(Vec2::zeros(), |u| u * speed * 1.5 * (keep - d) / keep);
            }
        }
        self.desired_velocity = along + away;
        let (due, later): (Vec<Pending>, Vec<Pending>) = self.pending.iter().partition(|p| p.due_s <= now);
        self.pending = later;
        self.presses += due.len() as u32;
        due.into_iter().map(|p| p.button).collect()
    }

    /// Updates the force at the physics rate from the bar's motion.
    pub fn update_force(&mut self, pair: &Pair, dt: f64, rng: &mut ChaCha8Rng) {
        // They judge the object's motion by where the pair goes (the robot's base), so the
        // bar's swing in a turn is not taken for a wrong direction.
        let e = self.desired_velocity - pair.pose.vector_to_world(Vec2::new(pair.velocity[0], 0.0));
        self.history.push_back(e);
        let delay = (self.traits.reaction_delay_s / dt).round() as usize;
        while self.history.len() > delay + 1 {
            self.history.pop_front();
        }
        let e_d = self.history.front().copied().unwrap_or_else(Vec2::zeros);
        let speed = self.traits.preferred_speed_mps;
        if e_d.norm() > 0.5 * speed {
            self.against_s += dt;
        } else {
            self.against_s = (self.against_s - dt).max(0.0);
        }
        let m = 1.0 + ((self.against_s - self.traits.patience_s) / 3.0).clamp(0.0, 1.0);
        // Tremor: first-order filtered Gaussian noise with σ = force_noise_n.
        let n = Normal::new(0.0, 1.0).ok();
        let mut g = || n.map_or(0.0, |n| n.sample(rng));
        let alpha = (dt / 0.2).min(1.0);
        let white = Vec2::new(g(), g()) * self.traits.force_noise_n * (2.0 / alpha).sqrt();
        self.noise_state += (white - self.noise_state) * alpha;
        self.force = saturate(e_d * self.traits.force_gain * m + self.noise_state, self.traits.strength_n);
    }
}
