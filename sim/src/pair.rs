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
    /// From the bar's end to the human's centre [m].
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
    /// How fast the human swings the bar around the wrist [rad/s].
    pub swing_rate_rad_s: f64,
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
            swing_rate_rad_s: std::f64::consts::PI,
        }
    }
}

/// The bar angle in the base frame when side by side (pointing right).
pub const BETA_SIDE: f64 = -std::f64::consts::FRAC_PI_2;
/// The bar angle when the human walks behind.
pub const BETA_BEHIND: f64 = -std::f64::consts::PI;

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
    /// The bar's angle in the base frame [rad].
    pub beta: f64,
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
        let mut p = Self { cfg, pose, velocity: [0.0, 0.0], accel: 0.0, beta: BETA_SIDE, path_length_m: 0.0 };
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

    /// The human's centre, world frame, for a bar angle.
    pub fn human_at(&self, beta: f64) -> Vec2 {
        self.wrist_at(beta) + self.dir(beta) * (self.cfg.bar_length_m + self.cfg.arm_m)
    }

    /// The human's centre now.
    pub fn human(&self) -> Vec2 {
        self.human_at(self.beta)
    }

    /// The velocity of the hand, world frame.
    pub fn hand_velocity(&self) -> Vec2 {
        self.point_velocity(&self.hand())
    }

    /// The velocity of the bar's midpoint (what the human judges the object's motion by), world frame.
    pub fn object_velocity(&self) -> Vec2 {
        self.point_velocity(&((self.wrist() + self.hand()) / 2.0))
    }

    fn point_velocity(&self, p: &Vec2) -> Vec2 {
        let v = self.pose.vector_to_world(Vec2::new(self.velocity[0], 0.0));
        let r = p - self.pose.position();
        v + Vec2::new(-r.y, r.x) * self.velocity[1]
    }

    fn clear_at(&self, map: &Map, beta: f64, margin: f64) -> bool {
        let w = self.wrist_at(beta);
        let h = self.human_at(beta);
        if map.distance_to_solid(&h) < self.cfg.human_radius_m + margin {
            return false;
        }
        let hand = w + self.dir(beta) * self.cfg.bar_length_m;
        (1..=4).all(|k| map.distance_to_solid(&(w + (hand - w) * (k as f64 / 4.0))) > margin * 0.5)
    }

    /// The bar angle the human wants: as far behind as is clear if `behind`, else the
    /// smallest swing from side-by-side towards behind that keeps them and the bar
    /// clear of walls, now and where the pair will be in half a second.
    pub fn clear_beta(&self, map: &Map, behind: bool) -> f64 {
        let mut ahead = self.clone();
        let (v, w) = (self.velocity[0], self.velocity[1]);
        ahead.pose.x += v * self.pose.yaw.cos() * 0.5;
        ahead.pose.y += v * self.pose.yaw.sin() * 0.5;
        ahead.pose.yaw += w * 0.5;
        let steps = 18;
        let angle = |k: usize| BETA_SIDE + (BETA_BEHIND - BETA_SIDE) * k as f64 / steps as f64;
        let ok = |b: f64| self.clear_at(map, b, 0.12) && ahead.clear_at(map, b, 0.12);
        if behind {
            return (0..=steps).rev().map(angle).find(|b| ok(*b)).unwrap_or(self.beta);
        }
        (0..=steps).map(angle).find(|b| ok(*b)).unwrap_or(BETA_BEHIND)
    }

    /// Advances the robot by `dt` towards the commanded velocity (first-order response,
    /// acceleration and velocity limits), and the bar towards `beta_target`.
    pub fn integrate(&mut self, cmd: [f64; 2], beta_target: f64, dt: f64) {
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
        let step = c.swing_rate_rad_s * dt;
        self.beta += (beta_target - self.beta).clamp(-step, step);
    }

    /// True if the human's body touches a wall (they squeeze past: counted, not a collision).
    pub fn human_contact(&self, map: &Map) -> bool {
        map.distance_to_solid(&self.human()) < self.cfg.human_radius_m * 0.8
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
        assert!((p.human() - Vec2::new(5.35, 3.7)).norm() < 1e-12);
        assert!((p.hand() - Vec2::new(5.35, 3.95)).norm() < 1e-12);
    }

    #[test]
    fn velocity_response_respects_limits() {
        let m = open();
        let mut p = Pair::new(PairConfig::default(), Pose2::new(5.0, 5.0, 0.0), &m);
        for _ in 0..1 {
            p.integrate([5.0, 0.0], p.beta, 0.01);
        }
        // 1 m/s² · 0.01 s at most
        assert!(p.velocity[0] <= 0.01 + 1e-12);
        for _ in 0..1000 {
            p.integrate([5.0, 0.0], p.beta, 0.01);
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
}
