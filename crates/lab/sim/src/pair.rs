//! The pair: a differential-drive robot (TIAGo-like limits) holding one end of a
//! rigid 0.8 m bar, the human at the other end; kinematics and collisions.

use pia_forcemodel::{Map, Pose2, Vec2, point_segment};
use serde::{Deserialize, Serialize};

/// Geometry and dynamics of the pair.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PairConfig {
    /// Robot footprint radius [m] (TIAGo base: 0.27).
    pub robot_radius_m: f64,
    /// The wrist holding the bar when side by side, base frame [m].
    pub wrist_m: [f64; 2],
    /// The wrist when the human walks behind (the arm turned back), base frame [m].
    pub wrist_behind_m: [f64; 2],
    /// Bar length [m] (Sec. 5.1: 80 cm).
    pub bar_length_m: f64,
    /// From the bar's end to the human's centre at rest (the arm's reach) [m].
    pub arm_m: f64,
    /// Human body radius [m].
    pub human_radius_m: f64,
    /// Base velocity response time constant [s] (the robot's own wheel controller).
    pub tau_s: f64,
    /// Base acceleration limits [m/s², rad/s²].
    pub accel_limits: [f64; 2],
    /// Base velocity limits [m/s, rad/s] (TIAGo: 1.0, 1.05).
    pub velocity_limits: [f64; 2],
    /// No `cmd_vel` for this long → the base stops (its watchdog) [s].
    pub watchdog_s: f64,
    /// Mass of the bar the wrist carries [kg] (its weight reads on the sensor).
    pub object_mass_kg: f64,
    /// Stiffness of the arm's yaw about the wrist, holding the bar at its reference
    /// angle (the slot the human walks to) [N·m/rad].
    pub yaw_stiffness_nm_rad: f64,
    /// Damping of the arm's yaw [N·m·s/rad].
    pub yaw_damping_nms: f64,
}

impl Default for PairConfig {
    fn default() -> Self {
        Self {
            robot_radius_m: 0.27,
            wrist_m: [0.35, -0.25],
            wrist_behind_m: [-0.3, 0.0],
            bar_length_m: 0.8,
            arm_m: 0.25,
            human_radius_m: 0.22,
            tau_s: 0.15,
            accel_limits: [1.0, 2.0],
            velocity_limits: [1.0, 1.05],
            watchdog_s: 0.5,
            object_mass_kg: 0.75,
            yaw_stiffness_nm_rad: 80.0,
            yaw_damping_nms: 5.0,
        }
    }
}

/// The bar angle in the base frame when side by side (pointing right).
pub const BETA_SIDE: f64 = -std::f64::consts::FRAC_PI_2;
/// The bar angle when the human walks behind.
pub const BETA_BEHIND: f64 = -std::f64::consts::PI;
/// The clearance the human wants round themselves and the bar before walking round
/// behind (below it they brush past) [m].
pub const SWING_MARGIN_M: f64 = 0.12;
/// The fastest the arm's yaw joint turns [rad/s].
pub const MAX_BETA_RATE: f64 = 3.0;

/// The pair's state.
#[derive(Debug, Clone, PartialEq)]
pub struct Pair {
    /// Configuration.
    pub cfg: PairConfig,
    /// Robot pose, world frame.
    pub pose: Pose2,
    /// Robot velocity (linear, angular).
    pub velocity: [f64; 2],
    /// Robot acceleration along its heading [m/s²] (for the sensor's inertial term).
    pub accel: f64,
    /// The bar's angle in the base frame [rad], within `[BETA_BEHIND, BETA_SIDE]`.
    pub beta: f64,
    /// Its rate [rad/s].
    pub beta_rate: f64,
    /// Velocity of the bar's midpoint, world frame [m/s].
    pub mid_velocity: Vec2,
    /// Acceleration of the bar's midpoint, world frame [m/s²] (the sensor's inertial term).
    pub mid_accel: Vec2,
    /// Distance travelled by the robot [m].
    pub path_length_m: f64,
}

/// What touched what.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Contact {
    /// The robot's base touched a wall.
    Robot,
}

impl Pair {
    /// A pair at `pose`, the bar at the clearest angle from side-by-side.
    pub fn new(cfg: PairConfig, pose: Pose2, map: &Map) -> Self {
        let mut p = Self {
            cfg,
            pose,
            velocity: [0.0, 0.0],
            accel: 0.0,
            beta: BETA_SIDE,
            beta_rate: 0.0,
            mid_velocity: Vec2::zeros(),
            mid_accel: Vec2::zeros(),
            path_length_m: 0.0,
        };
        p.beta = p.clear_beta(map, false);
        p
    }

    /// The wrist in the world frame (it moves from the side to the back as the bar swings).
    pub fn wrist(&self) -> Vec2 {
        self.wrist_at(self.beta)
    }

    fn wrist_at(&self, beta: f64) -> Vec2 {
        let s = ((beta - BETA_SIDE) / (BETA_BEHIND - BETA_SIDE)).clamp(0.0, 1.0);
        let w = Vec2::from(self.cfg.wrist_m) * (1.0 - s) + Vec2::from(self.cfg.wrist_behind_m) * s;
        self.pose.to_world(w)
    }

    fn dir(&self, beta: f64) -> Vec2 {
        self.pose.vector_to_world(Vec2::new(beta.cos(), beta.sin()))
    }

    /// The human's hand (the bar's far end), world frame.
    pub fn hand(&self) -> Vec2 {
        self.wrist() + self.dir(self.beta) * self.cfg.bar_length_m
    }

    /// Where the human's centre rests for a bar angle: at arm's reach beyond the bar's end.
    pub fn slot_at(&self, beta: f64) -> Vec2 {
        self.wrist_at(beta) + self.dir(beta) * (self.cfg.bar_length_m + self.cfg.arm_m)
    }

    /// The bar's end for a bar angle, world frame.
    pub fn hand_at(&self, beta: f64) -> Vec2 {
        self.wrist_at(beta) + self.dir(beta) * self.cfg.bar_length_m
    }

    /// The velocity of a point fixed to the base frame now at `p` plus `rate` times the
    /// point's change per radian of bar angle, world frame.
    fn velocity_of(&self, at: impl Fn(&Self, f64) -> Vec2, rate: f64) -> Vec2 {
        let p = at(self, self.beta);
        let v = self.pose.vector_to_world(Vec2::new(self.velocity[0], 0.0));
        let r = p - self.pose.position();
        let eps = 1e-4;
        let dp_dbeta = (at(self, self.beta + eps) - at(self, self.beta - eps)) / (2.0 * eps);
        v + Vec2::new(-r.y, r.x) * self.velocity[1] + dp_dbeta * rate
    }

    /// The velocity of the bar's end (the human's hand), world frame.
    pub fn hand_velocity(&self) -> Vec2 {
        self.velocity_of(Self::hand_at, self.beta_rate)
    }

    /// The velocity of a point moving with the bar at `slot_rate` about the wrist
    /// (the human's slot), world frame.
    pub fn slot_velocity(&self, beta: f64, slot_rate: f64) -> Vec2 {
        let mut at = self.clone();
        at.beta = beta;
        at.velocity_of(Self::slot_at, slot_rate)
    }

    /// The velocity of the bar's midpoint, world frame.
    pub fn object_velocity(&self) -> Vec2 {
        self.velocity_of(|p, b| (p.wrist_at(b) + p.hand_at(b)) / 2.0, self.beta_rate)
    }

    /// The bar's unit direction from the wrist to the hand, world frame.
    pub fn bar_direction(&self) -> Vec2 {
        self.dir(self.beta)
    }

    fn clear_at(&self, map: &Map, beta: f64, margin: f64) -> bool {
        let w = self.wrist_at(beta);
        let h = self.slot_at(beta);
        if map.distance_to_solid(&h) < self.cfg.human_radius_m + margin {
            return false;
        }
        let hand = w + self.dir(beta) * self.cfg.bar_length_m;
        (1..=4).all(|k| map.distance_to_solid(&(w + (hand - w) * (k as f64 / 4.0))) > margin * 0.5)
    }

    /// True if the human at their slot for `beta`, and the bar, are clear of walls now.
    pub fn clear_now(&self, map: &Map, beta: f64) -> bool {
        self.clear_at(map, beta, 0.05)
    }

    /// The bar angle the human wants: as far behind as is clear if `behind`, else the
    /// smallest swing from side-by-side towards behind that keeps them and the bar
    /// clear of walls, now and where the pair will be in 0.5, 1 and 1.5 s (they look
    /// ahead: walking around takes them a couple of seconds).
    pub fn clear_beta(&self, map: &Map, behind: bool) -> f64 {
        let (v, w) = (self.velocity[0], self.velocity[1]);
        let aheads: Vec<Pair> = [0.5, 1.0]
            .iter()
            .map(|&h| {
                let mut a = self.clone();
                let mid = self.pose.yaw + 0.5 * w * h;
                a.pose.x += v * mid.cos() * h;
                a.pose.y += v * mid.sin() * h;
                a.pose.yaw += w * h;
                a
            })
            .collect();
        let steps = 18;
        let angle = |k: usize| BETA_SIDE + (BETA_BEHIND - BETA_SIDE) * k as f64 / steps as f64;
        let ok = |b: f64| self.clear_at(map, b, SWING_MARGIN_M) && aheads.iter().all(|a| a.clear_at(map, b, SWING_MARGIN_M));
        if behind {
            return (0..=steps).rev().map(angle).find(|b| ok(*b)).unwrap_or(self.beta);
        }
        (0..=steps).map(angle).find(|b| ok(*b)).unwrap_or(BETA_BEHIND)
    }

    /// Advances the robot by `dt` towards the commanded velocity (first-order response,
    /// acceleration and velocity limits), and the bar's yaw: the arm holds it at
    /// `beta_ref` (where the human walks to: the robot's arm accepts the manoeuvre the
    /// human leads) through its yaw stiffness and damping, against the torque
    /// `yaw_torque_nm` the human's force makes about the wrist. `hand_damping_ns_m` is
    /// the damping of what holds the bar's end (the human's arm): the part of that
    /// torque due to the bar's own swing, `−D·L²·β̇`, is solved implicitly with the
    /// arm's damping (explicitly, a stiff arm would make the swing unstable).
    pub fn integrate(&mut self, cmd: [f64; 2], yaw_torque_nm: f64, hand_damping_ns_m: f64, beta_ref: f64, dt: f64) {
        let c = &self.cfg;
        let mut new_v = [0.0; 2];
        for i in 0..2 {
            let target = cmd[i].clamp(-c.velocity_limits[i], c.velocity_limits[i]);
            let dv =
                ((target - self.velocity[i]) * (dt / c.tau_s).min(1.0)).clamp(-c.accel_limits[i] * dt, c.accel_limits[i] * dt);
            new_v[i] = self.velocity[i] + dv;
        }
        self.accel = (new_v[0] - self.velocity[0]) / dt;
        self.velocity = new_v;
        let (v, w) = (self.velocity[0], self.velocity[1]);
        let mid = self.pose.yaw + 0.5 * w * dt;
        self.pose.x += v * mid.cos() * dt;
        self.pose.y += v * mid.sin() * dt;
        self.pose.yaw = pia_forcemodel::wrap_angle(self.pose.yaw + w * dt);
        self.path_length_m += v.abs() * dt;
        let tau = if yaw_torque_nm.is_finite() { yaw_torque_nm } else { 0.0 };
        let d_rot = if hand_damping_ns_m.is_finite() { hand_damping_ns_m.max(0.0) } else { 0.0 } * c.bar_length_m.powi(2);
        // The torque given was computed with the last rate: take its damping part out.
        let tau_static = tau + d_rot * self.beta_rate;
        let reference = if beta_ref.is_finite() { beta_ref.clamp(BETA_BEHIND, BETA_SIDE) } else { self.beta };
        self.beta_rate = ((tau_static - c.yaw_stiffness_nm_rad * (self.beta - reference))
            / (c.yaw_damping_nms.max(1e-6) + d_rot))
            .clamp(-MAX_BETA_RATE, MAX_BETA_RATE);
        self.beta += self.beta_rate * dt;
        // The joint's range: from side by side (BETA_SIDE) to behind (BETA_BEHIND).
        if self.beta > BETA_SIDE {
            self.beta = BETA_SIDE;
            self.beta_rate = self.beta_rate.min(0.0);
        } else if self.beta < BETA_BEHIND {
            self.beta = BETA_BEHIND;
            self.beta_rate = self.beta_rate.max(0.0);
        }
        let mid_v = self.object_velocity();
        self.mid_accel = (mid_v - self.mid_velocity) / dt;
        self.mid_velocity = mid_v;
    }

    /// The torque about the wrist's vertical axis of a force applied at the bar's end [N·m].
    pub fn yaw_torque(&self, force_at_hand: &Vec2) -> f64 {
        let r = self.hand() - self.wrist();
        r.x * force_at_hand.y - r.y * force_at_hand.x
    }

    /// True if the bar touches a wall (the human holding its end lifts or slides it:
    /// counted, not a collision).
    pub fn bar_contact(&self, map: &Map) -> bool {
        let (w, h) = (self.wrist(), self.hand());
        (0..=4).any(|k| map.distance_to_solid(&(w + (h - w) * (k as f64 / 4.0))) < 0.01)
    }

    /// A collision of the robot's base with a wall, which ends a run.
    pub fn contact(&self, map: &Map) -> Option<Contact> {
        (map.distance_to_solid(&self.pose.position()) < self.cfg.robot_radius_m).then_some(Contact::Robot)
    }

    /// Distance from a point to the bar segment.
    pub fn bar_distance(&self, p: &Vec2) -> f64 {
        point_segment(p, &self.wrist(), &self.hand()).0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn open() -> Map {
        Map::from_toml_str("[map]\nwidth_m = 10.0\nheight_m = 10.0\n").unwrap()
    }

    #[test]
    fn geometry_side_by_side() {
        let m = open();
        let p = Pair::new(PairConfig::default(), Pose2::new(5.0, 5.0, 0.0), &m);
        assert!((p.beta - BETA_SIDE).abs() < 1e-12);
        // wrist (0.35, −0.25) + 1.05 along −y → human at (5.35, 3.7)
        assert!((p.slot_at(p.beta) - Vec2::new(5.35, 3.7)).norm() < 1e-12);
        assert!((p.hand() - Vec2::new(5.35, 3.95)).norm() < 1e-12);
    }

    #[test]
    fn velocity_response_respects_limits() {
        let m = open();
        let mut p = Pair::new(PairConfig::default(), Pose2::new(5.0, 5.0, 0.0), &m);
        for _ in 0..1 {
            p.integrate([5.0, 0.0], 0.0, 0.0, p.beta, 0.01);
        }
        // 1 m/s² · 0.01 s at most
        assert!(p.velocity[0] <= 0.01 + 1e-12);
        for _ in 0..1000 {
            p.integrate([5.0, 0.0], 0.0, 0.0, p.beta, 0.01);
        }
        assert!((p.velocity[0] - 1.0).abs() < 1e-9, "saturates at 1 m/s");
        assert!((p.path_length_m - (p.pose.x - 5.0)).abs() < 1e-9);
    }

    #[test]
    fn the_human_swings_behind_near_a_wall() {
        // Wall 1.0 m to the robot's right: side by side the human (1.3 m right) would be in it.
        let m = Map::from_toml_str("[map]\nwidth_m = 10.0\nheight_m = 10.0\nwalls = [[0.0, 4.0, 10.0, 4.0]]\n").unwrap();
        let p = Pair::new(PairConfig::default(), Pose2::new(5.0, 5.0, 0.0), &m);
        assert!(p.beta < BETA_SIDE - 0.1, "{}", p.beta);
        assert!(p.contact(&m).is_none());
        assert_eq!(p.clear_beta(&m, true), BETA_BEHIND);
        // With a wall right behind the robot, "behind" goes only as far as is clear.
        let m2 = Map::from_toml_str("[map]\nwidth_m = 10.0\nheight_m = 10.0\nwalls = [[4.2, 0.0, 4.2, 10.0]]\n").unwrap();
        let p2 = Pair::new(PairConfig::default(), Pose2::new(5.0, 5.0, 0.0), &m2);
        let b = p2.clear_beta(&m2, true);
        assert!(b > BETA_BEHIND + 0.1, "{b}");
    }

    #[test]
    fn the_arm_holds_the_bar_at_its_reference_against_the_human() {
        let m = open();
        let mut p = Pair::new(PairConfig::default(), Pose2::new(5.0, 5.0, 0.0), &m);
        // A backward pull at the bar's end, side by side: torque −0.8 m × 8 N = −6.4 N·m.
        let pull = Vec2::new(-8.0, 0.0);
        assert!((p.yaw_torque(&pull) + 6.4).abs() < 1e-9);
        for _ in 0..200 {
            let tau = p.yaw_torque(&pull);
            p.integrate([0.0, 0.0], tau, 0.0, BETA_SIDE, 0.01);
        }
        // deflected by about 6.4 / 80 rad, and still
        assert!((p.beta - (BETA_SIDE - 6.4 / 80.0)).abs() < 2e-3, "{}", p.beta);
        assert!(p.beta_rate.abs() < 1e-3);
        // The reference moves behind (the human walks round): the bar follows, within the joint's range.
        for k in 0..400 {
            let r = BETA_SIDE + (BETA_BEHIND - BETA_SIDE) * (k as f64 / 300.0).min(1.0);
            p.integrate([0.0, 0.0], 0.0, 0.0, r, 0.01);
            assert!((BETA_BEHIND..=BETA_SIDE).contains(&p.beta));
        }
        assert!((p.beta - BETA_BEHIND).abs() < 1e-6, "{}", p.beta);
        // Pushing forward side by side presses on the joint's stop: it stays at the side.
        let mut q = Pair::new(PairConfig::default(), Pose2::new(5.0, 5.0, 0.0), &m);
        for _ in 0..100 {
            let tau = q.yaw_torque(&Vec2::new(20.0, 0.0));
            q.integrate([0.0, 0.0], tau, 0.0, BETA_SIDE, 0.01);
        }
        assert_eq!(q.beta, BETA_SIDE);
    }
}
