//! Where the paper leaves freedom, the choices that let a person walk with the robot
//! rather than against it: the human's force filtered before it is read, roles held
//! as states, and the lateral force read by where the partner holds the object.
//!
//! The paper specifies eq. 8–15 and a PD on the task force (eq. 20) at 10 Hz; it does
//! not say how the measured force is filtered, how often a role may change, or how a
//! lateral force maps to turning when the partner walks behind the robot. Each choice
//! below has a parameter in `[partnership]` of `params.toml`; [`PartnershipParams::paper`]
//! (`pia … --paper-strict`) turns every one of them off, which is the paper's
//! controller exactly. `docs/partnership.md` gives the loop, its stability analysis
//! and the measurements behind every default.

use serde::{Deserialize, Serialize};

use crate::geometry::{Vec2, signed_angle};
use crate::human::{ImplicitIntention, Role};
use crate::params::{HumanParams, RobotRole};

/// How the human's lateral force turns the robot while the partner walks behind it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum BehindSteering {
    /// As side by side (the paper): the robot turns toward the lateral force. With the
    /// grasp behind the axle this is a caster with negative trail: the robot's own
    /// turn swings its tail into the person, whose arm pushes back the same way.
    Paper,
    /// The robot steers itself along its plan; the partner behind sets the speed with
    /// the force along the robot and turns it only through the plan (buttons, routes).
    /// A towed trailer's hitch: the rear cannot steer the front.
    Trailer,
    /// The lateral force turns the robot as a torque about its axle would: with the grasp
    /// behind the axle, a push to the left turns the robot right (a caster with positive
    /// trail: the robot's nose follows the way its tail is pushed).
    #[default]
    Torque,
}

/// The choices the paper leaves open (see the module's documentation).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PartnershipParams {
    /// Time constant of a first-order low-pass on the human's force at C before it is
    /// read (role, eq. 11, eq. 13–15) [s]; 0 reads the raw force (the paper). Keemink
    /// et al. 2018: force filtering is the first lever on a coupled admittance's
    /// stability; it also keeps the PD's derivative off the tremor. pia default 1.0 s
    /// (with `linear_admittance_s`, the linearised loop's margin: docs/partnership.md).
    pub force_filter_s: f64,
    /// Below this filtered force [N] the angle says nothing about the role: the role
    /// held stays (a steady walk in step has no force to read). 0: the paper's
    /// `human.deadband_n` decides alone. pia default 3.0 N (interaction forces of a
    /// walking pair are 10–30 N; a light hand-contact walk stays under 3 N).
    pub role_force_n: f64,
    /// Hysteresis on the role thresholds [deg]: a collaborative human stays so up to
    /// `φ_collab + h`, an adversarial one until `φ_adver − h`. pia default 15°.
    pub role_hysteresis_deg: f64,
    /// A new role is taken once its evidence has lasted this long [s]; 0 switches at
    /// once (the paper). pia default 2.5 s, longer than the pair's slowest swing
    /// (0.3–0.5 Hz in the linearised loop).
    pub role_dwell_s: f64,
    /// The implicit intention's `k` (eq. 11) moves between 0 and 1 over this time [s]
    /// instead of jumping with the role, so a role change is no step in the force. 0:
    /// a step (the paper). pia default 1.0 s.
    pub role_blend_s: f64,
    /// How the partner behind steers (see [`BehindSteering`]).
    pub behind_steering: BehindSteering,
    /// Time constant of the admittance's virtual mass on the linear command [s]: the
    /// PD's command is reached with a first-order lag (`M = B·T`), so the robot does
    /// not answer within one tick what a stiff arm gives back in the next. 0: the PD's
    /// command at once (the paper). pia default 2.0 s: with the 1 s filter the
    /// linearised loop is stable over the cohort but for its slowest, most delayed
    /// partner when collaborating (docs/partnership.md); a virtual mass of 12–24 kg.
    pub linear_admittance_s: f64,
    /// The same for the angular command [s]. pia default 0.3 s.
    pub angular_admittance_s: f64,
    /// The robot's turn carries the partner round it on an arc: the angular command is
    /// kept so that they walk it at no more than this speed [m/s] (at their tracked
    /// distance, or the configuration's). A person's top sideways walking speed is
    /// 0.6–1.0 m/s (`TraitRanges`); a turn should ask no more than the slowest of them.
    /// 0: no such limit (the paper). pia default 0.6 m/s: with the governor's map walls,
    /// its turn to clear and the route yield, it keeps the person's stretch and
    /// acceleration within their bounds on every cohort measured (docs/partnership.md).
    pub partner_sweep_mps: f64,
    /// Once the person has opposed the route (the adversarial role) this long within
    /// `yield_radius_m` of a decision point, the robot takes the decision's option their
    /// force points to, as a route button would [s]; 0: never (the paper, whose robot
    /// gives in only when the push outweighs the goal). Force-negotiated role exchange
    /// (Kucukyilmaz et al. 2013). pia default 3.0 s: past the role's 2.5 s dwell, so
    /// only a lasting, deliberate push counts, and within the 1.5–5 s a volunteer waits
    /// before taking control (`TraitRanges::patience_s`).
    pub yield_route_after_s: f64,
    /// How near a decision point the route can be yielded [m]. pia default 3.0 m.
    pub yield_radius_m: f64,
}

impl Default for PartnershipParams {
    fn default() -> Self {
        Self {
            force_filter_s: 1.0,
            role_force_n: 3.0,
            role_hysteresis_deg: 15.0,
            role_dwell_s: 2.5,
            role_blend_s: 1.0,
            behind_steering: BehindSteering::Torque,
            linear_admittance_s: 2.0,
            angular_admittance_s: 0.3,
            partner_sweep_mps: 0.6,
            yield_route_after_s: 3.0,
            yield_radius_m: 3.0,
        }
    }
}

impl PartnershipParams {
    /// The paper's controller exactly: no filter, roles by the angle at every tick, `k`
    /// a step, the lateral force read the same in every configuration.
    pub fn paper() -> Self {
        Self {
            force_filter_s: 0.0,
            role_force_n: 0.0,
            role_hysteresis_deg: 0.0,
            role_dwell_s: 0.0,
            role_blend_s: 0.0,
            behind_steering: BehindSteering::Paper,
            linear_admittance_s: 0.0,
            angular_admittance_s: 0.0,
            partner_sweep_mps: 0.0,
            yield_route_after_s: 0.0,
            yield_radius_m: 3.0,
        }
    }

    /// True when every choice is the paper's.
    pub fn is_paper(&self) -> bool {
        *self == Self::paper()
    }
}

/// A first-order low-pass on a planar force, exact for any step (`α = 1 − e^(−dt/τ)`);
/// the first sample passes through.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ForceFilter {
    state: Option<Vec2>,
}

impl ForceFilter {
    /// Filters `f` over a step of `dt` with time constant `tau_s` (0 passes it through).
    pub fn step(&mut self, f: Vec2, tau_s: f64, dt: f64) -> Vec2 {
        let out = match self.state {
            Some(s) if tau_s > 0.0 && dt > 0.0 => s + (f - s) * (1.0 - (-dt / tau_s).exp()),
            _ => f,
        };
        self.state = Some(out);
        out
    }

    /// Forgets the state (after a fault: the next reading passes through).
    pub fn reset(&mut self) {
        self.state = None;
    }
}

/// The role as a state of the collaboration (Sec. 3.4): the paper's angle thresholds
/// with hysteresis, a force below which the angle says nothing, a dwell before a new
/// role is taken, and `k` of eq. 11 blended rather than switched.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoleTracker {
    /// The role held (by the angle; leader and follower are decided by the run).
    held: Role,
    /// The role the evidence points to, and since when.
    candidate: Option<(Role, f64)>,
    /// `k` of eq. 11 now (0..1).
    k: f64,
    /// False until a role has been read: a fresh tracker has nothing to hold, so it
    /// takes the first evidence at once (one step of a fresh controller is the paper's).
    settled: bool,
}

impl Default for RoleTracker {
    fn default() -> Self {
        Self { held: Role::Neutral, candidate: None, k: 0.0, settled: false }
    }
}

impl RoleTracker {
    /// The role held now (by the angle).
    pub fn held(&self) -> Role {
        self.held
    }

    /// Forgets the history (a stop or a fault): neutral, `k = 0`.
    pub fn reset(&mut self) {
        *self = Self::default();
    }

    /// What the angle says with the held role's hysteresis; `None` when the force is
    /// too small for its angle to say anything.
    fn evidence(&self, phi: Option<f64>, magnitude: f64, human: &HumanParams, p: &PartnershipParams) -> Option<Role> {
        if magnitude < p.role_force_n.max(human.deadband_n) {
            return None;
        }
        let a = phi?.abs().to_degrees();
        let h = p.role_hysteresis_deg;
        let collab = if self.held == Role::Collaborative { human.phi_collab_deg + h } else { human.phi_collab_deg };
        let adver = if self.held == Role::Adversarial { human.phi_adver_deg - h } else { human.phi_adver_deg };
        Some(if a <= collab {
            Role::Collaborative
        } else if a >= adver {
            Role::Adversarial
        } else {
            Role::Neutral
        })
    }

    /// One tick at `t` [s] of `dt` [s]: the (filtered) human force at C and the goal
    /// force give the implicit intention. With [`PartnershipParams::paper`] this is
    /// eq. 11 and the paper's roles exactly.
    #[allow(clippy::too_many_arguments)]
    pub fn update(
        &mut self,
        f_h_c: &Vec2,
        f_goal: &Vec2,
        human: &HumanParams,
        p: &PartnershipParams,
        robot_role: RobotRole,
        take_control: bool,
        t: f64,
        dt: f64,
    ) -> ImplicitIntention {
        if p.is_paper() {
            return crate::human::eq11_implicit_intention(f_h_c, f_goal, human, robot_role, take_control);
        }
        let magnitude = f_h_c.norm();
        let phi = if magnitude < human.deadband_n { None } else { signed_angle(f_goal, f_h_c) };
        let first = !self.settled;
        match self.evidence(phi, magnitude, human, p) {
            // No evidence, or evidence for the role held: the candidate lapses.
            None => self.candidate = None,
            Some(r) if first => {
                self.held = r;
                self.candidate = None;
                self.settled = true;
            }
            Some(r) if r == self.held => self.candidate = None,
            Some(r) => {
                let since = match self.candidate {
                    Some((c, s)) if c == r => s,
                    _ => t,
                };
                self.candidate = Some((r, since));
                // Each tick stands for `dt` of evidence.
                if t - since + dt >= p.role_dwell_s - 1e-9 {
                    self.held = r;
                    self.candidate = None;
                }
            }
        }
        let role = if take_control {
            Role::Leader
        } else {
            match robot_role {
                RobotRole::Collaborative => self.held,
                RobotRole::Follower => Role::Leader,
                RobotRole::Leader if self.held == Role::Adversarial => Role::Adversarial,
                RobotRole::Leader => Role::Follower,
            }
        };
        let k_target = if role == Role::Collaborative { 1.0 } else { 0.0 };
        self.k = if p.role_blend_s > 0.0 && dt > 0.0 && !first {
            let step = dt / p.role_blend_s;
            self.k + (k_target - self.k).clamp(-step, step)
        } else {
            k_target
        };
        // Leader and follower runs keep i_im = 0 (Sec. 5.2) at once.
        if matches!(role, Role::Leader | Role::Follower) {
            self.k = 0.0;
        }
        // While collaborative the force's angle is within φ_collab + h, so cos φ > 0;
        // a fading k keeps the last direction's weight, never a negative one.
        let i_im = match phi {
            Some(a) => self.k * a.cos().max(0.0),
            None => 0.0,
        };
        ImplicitIntention { phi, k: self.k, i_im, role }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(deg: f64, n: f64) -> Vec2 {
        Vec2::new(deg.to_radians().cos(), deg.to_radians().sin()) * n
    }

    #[test]
    fn the_filter_is_a_first_order_lag_exact_for_any_step() {
        let mut f = ForceFilter::default();
        assert_eq!(f.step(Vec2::new(2.0, 0.0), 0.5, 0.1), Vec2::new(2.0, 0.0));
        // A step from 2 to 0: after τ it is at 2/e whatever the step size.
        let (mut a, mut b) = (f, f);
        let mut ya = Vec2::zeros();
        for _ in 0..5 {
            ya = a.step(Vec2::zeros(), 0.5, 0.1);
        }
        let yb = b.step(Vec2::zeros(), 0.5, 0.5);
        assert!((ya.x - 2.0 / std::f64::consts::E).abs() < 1e-12 && (yb.x - ya.x).abs() < 1e-12);
        // τ = 0 passes the input through; a reset forgets.
        assert_eq!(a.step(Vec2::new(7.0, 1.0), 0.0, 0.1), Vec2::new(7.0, 1.0));
        a.reset();
        assert_eq!(a.step(Vec2::new(-3.0, 0.0), 0.5, 0.1), Vec2::new(-3.0, 0.0));
    }

    #[test]
    fn paper_parameters_are_eq11_exactly() {
        let h = HumanParams::default();
        let p = PartnershipParams::paper();
        let goal = Vec2::new(12.0, 0.0);
        let mut r = RoleTracker::default();
        for (k, deg) in [10.0, 50.0, 130.0, 20.0, 179.0, -44.0].iter().enumerate() {
            let f = at(*deg, 5.0);
            let got = r.update(&f, &goal, &h, &p, RobotRole::Collaborative, false, k as f64 * 0.1, 0.1);
            assert_eq!(got, crate::human::eq11_implicit_intention(&f, &goal, &h, RobotRole::Collaborative, false));
        }
    }

    #[test]
    fn a_role_is_taken_after_its_dwell_and_kept_within_the_hysteresis() {
        let h = HumanParams::default();
        let p = PartnershipParams { role_dwell_s: 1.5, ..PartnershipParams::default() };
        let goal = Vec2::new(12.0, 0.0);
        let mut r = RoleTracker::default();
        let mut t = 0.0;
        // A fresh tracker takes its first evidence at once (here: neutral, at 100°), k too.
        let i = r.update(&at(100.0, 6.0), &goal, &h, &p, RobotRole::Collaborative, false, t, 0.1);
        assert_eq!((i.role, i.k), (Role::Neutral, 0.0));
        t += 0.1;
        let run = |r: &mut RoleTracker, deg: f64, n: f64, secs: f64, t: &mut f64| {
            let mut last = None;
            for _ in 0..(secs / 0.1).round() as usize {
                last = Some(r.update(&at(deg, n), &goal, &h, &p, RobotRole::Collaborative, false, *t, 0.1));
                *t += 0.1;
            }
            last.unwrap()
        };
        // 1.4 s of a collaborating force is not yet a role; 1.5 s is.
        assert_eq!(run(&mut r, 10.0, 6.0, 1.4, &mut t).role, Role::Neutral);
        let i = run(&mut r, 10.0, 6.0, 0.1, &mut t);
        assert_eq!(i.role, Role::Collaborative);
        // k then rises over role_blend_s, not at once.
        assert!(i.k > 0.0 && i.k <= 0.1 + 1e-12, "{i:?}");
        let i = run(&mut r, 10.0, 6.0, 1.0, &mut t);
        assert!((i.k - 1.0).abs() < 1e-9 && (i.i_im - 10f64.to_radians().cos()).abs() < 1e-9, "{i:?}");
        // 55° is past φ_collab but within its hysteresis: still collaborative, for ever.
        assert_eq!(run(&mut r, 55.0, 6.0, 5.0, &mut t).role, Role::Collaborative);
        // A weak force (below role_force_n) says nothing, even against the goal.
        assert_eq!(run(&mut r, 180.0, 2.5, 5.0, &mut t).role, Role::Collaborative);
        // Short flips of opposition (1 s each, between agreeing spells) never become a role.
        for _ in 0..5 {
            assert_eq!(run(&mut r, 170.0, 6.0, 1.0, &mut t).role, Role::Collaborative);
            assert_eq!(run(&mut r, 0.0, 6.0, 0.3, &mut t).role, Role::Collaborative);
        }
        // Lasting opposition does, and it is then held until below φ_adver − h.
        assert_eq!(run(&mut r, 170.0, 6.0, 1.5, &mut t).role, Role::Adversarial);
        assert_eq!(run(&mut r, 110.0, 6.0, 5.0, &mut t).role, Role::Adversarial);
        assert_eq!(run(&mut r, 100.0, 6.0, 1.5, &mut t).role, Role::Neutral);
        // k fell to 0 while adversarial: nothing is amplified.
        assert_eq!(run(&mut r, 100.0, 6.0, 0.1, &mut t).i_im, 0.0);
        // The run's robot role still decides leader and follower, at once.
        let i = r.update(&at(0.0, 6.0), &goal, &h, &p, RobotRole::Follower, false, t, 0.1);
        assert_eq!((i.role, i.i_im), (Role::Leader, 0.0));
        let i = r.update(&at(0.0, 6.0), &goal, &h, &p, RobotRole::Collaborative, true, t, 0.1);
        assert_eq!((i.role, i.i_im), (Role::Leader, 0.0));
    }
}
