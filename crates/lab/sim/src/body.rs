//! The volunteer's body: a 0.22 m disc that walks.
//!
//! Its state (position, velocity, acceleration, heading) is integrated at the physics
//! rate under walking limits: a top speed forward, slower sideways and backwards, an
//! acceleration limit, and an acceleration that changes smoothly (a first-order lag on
//! the acceleration, so the jerk is bounded — gait starts and stops are
//! minimum-jerk-like rather than steps). The body never enters a solid: it is kept
//! outside walls, pillars and the robot's base, squeezing (turning the shoulders) by at
//! most `squeeze_m` when it has to brush past.

use pia_forcemodel::{Map, Vec2, wrap_angle};

/// How far the body may press against the robot's base [m].
const ROBOT_TOUCH_M: f64 = 0.03;

/// A body's walking limits (from the volunteer's traits).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WalkLimits {
    /// Top speed walking forward [m/s].
    pub forward_mps: f64,
    /// Top speed sideways [m/s].
    pub sideways_mps: f64,
    /// Top speed backwards [m/s].
    pub backward_mps: f64,
    /// Acceleration limit [m/s²].
    pub accel_mps2: f64,
    /// Time constant of the acceleration's response [s] (bounds the jerk).
    pub accel_lag_s: f64,
    /// Time to close a velocity error [s].
    pub velocity_lag_s: f64,
    /// Turning rate limit [rad/s].
    pub turn_rate_rad_s: f64,
}

/// The body's state.
#[derive(Debug, Clone, PartialEq)]
pub struct Body {
    /// Centre, world frame [m].
    pub position: Vec2,
    /// Velocity, world frame [m/s].
    pub velocity: Vec2,
    /// Acceleration, world frame [m/s²].
    pub accel: Vec2,
    /// Facing direction, world frame [rad].
    pub heading: f64,
    /// Radius of the disc [m].
    pub radius: f64,
    /// How far the disc may be squeezed against a solid [m].
    pub squeeze_m: f64,
}

/// The outward normal of the distance field at `p` (central differences), if defined.
pub fn away_from_solids(map: &Map, p: &Vec2) -> Option<Vec2> {
    let h = 0.02;
    let g = Vec2::new(
        map.distance_to_solid(&(p + Vec2::new(h, 0.0))) - map.distance_to_solid(&(p - Vec2::new(h, 0.0))),
        map.distance_to_solid(&(p + Vec2::new(0.0, h))) - map.distance_to_solid(&(p - Vec2::new(0.0, h))),
    );
    g.try_normalize(1e-9)
}

impl Body {
    /// A body standing at `position`, facing `heading`.
    pub fn new(position: Vec2, heading: f64, radius: f64, squeeze_m: f64) -> Self {
        Self { position, velocity: Vec2::zeros(), accel: Vec2::zeros(), heading, radius, squeeze_m }
    }

    /// The velocity command clamped to the walking limits in the body's own frame.
    fn limit(&self, v: Vec2, lim: &WalkLimits) -> Vec2 {
        let (c, s) = (self.heading.cos(), self.heading.sin());
        let fwd = v.x * c + v.y * s;
        let lat = -v.x * s + v.y * c;
        let fwd = fwd.clamp(-lim.backward_mps, lim.forward_mps);
        let lat = lat.clamp(-lim.sideways_mps, lim.sideways_mps);
        Vec2::new(fwd * c - lat * s, fwd * s + lat * c)
    }

    /// One physics step: the body walks towards `v_cmd` within `lim`, turns towards
    /// `face` and stays out of every solid and of the disc `(robot, robot_radius)`.
    /// Returns true if it had to be held off a solid (it brushes one).
    pub fn step(&mut self, v_cmd: Vec2, face: f64, lim: &WalkLimits, dt: f64, map: &Map, robot: (Vec2, f64)) -> bool {
        let v_cmd = if v_cmd.x.is_finite() && v_cmd.y.is_finite() { v_cmd } else { Vec2::zeros() };
        let mut v_target = self.limit(v_cmd, lim);
        // They see a wall or the robot coming and slow down in time: towards a surface
        // `gap` away, no faster than they can stop within it.
        let min_d = (self.radius - self.squeeze_m).max(0.0);
        let (c, r) = robot;
        let to_robot = self.position - c;
        let nearest = [
            away_from_solids(map, &self.position).map(|n| (n, map.distance_to_solid(&self.position) - min_d)),
            to_robot.try_normalize(1e-9).map(|n| (n, to_robot.norm() - r - (self.radius - ROBOT_TOUCH_M).max(0.0))),
        ];
        for (n, gap) in nearest.into_iter().flatten() {
            let stop = (2.0 * lim.accel_mps2 * 0.8 * (gap - 0.01).max(0.0)).sqrt();
            let into = -v_target.dot(&n);
            if into > stop {
                v_target += n * (into - stop);
            }
        }
        let mut a_des = (v_target - self.velocity) / lim.velocity_lag_s.max(dt);
        if a_des.norm() > lim.accel_mps2 {
            a_des *= lim.accel_mps2 / a_des.norm();
        }
        self.accel += (a_des - self.accel) * (dt / lim.accel_lag_s.max(dt)).min(1.0);
        self.velocity += self.accel * dt;
        // (The direction limits shape the target; the velocity itself changes only
        // through the acceleration, so a turn of the body never snaps it.)
        let top = lim.forward_mps.max(lim.sideways_mps);
        if self.velocity.norm() > top {
            self.velocity *= top / self.velocity.norm();
        }
        self.position += self.velocity * dt;
        let turn = wrap_angle(face - self.heading);
        let step = lim.turn_rate_rad_s * dt;
        self.heading = wrap_angle(self.heading + turn.clamp(-step, step));
        self.constrain(map, robot)
    }

    /// Keeps the disc out of solids (by at most `squeeze_m` inside a solid's surface)
    /// and off the robot's base, removing the velocity into them.
    pub fn constrain(&mut self, map: &Map, robot: (Vec2, f64)) -> bool {
        let min_d = (self.radius - self.squeeze_m).max(0.0);
        let mut held = false;
        for _ in 0..3 {
            let d = map.distance_to_solid(&self.position);
            if d >= min_d {
                break;
            }
            let Some(n) = away_from_solids(map, &self.position) else { break };
            self.position += n * (min_d - d + 1e-4);
            let into = self.velocity.dot(&n);
            if into < 0.0 {
                self.velocity -= n * into;
                let ai = self.accel.dot(&n);
                if ai < 0.0 {
                    self.accel -= n * ai;
                }
            }
            held = true;
        }
        // Against the robot's base they keep their full width but for a light touch.
        let (c, r) = robot;
        let off = self.position - c;
        let need = r + (self.radius - ROBOT_TOUCH_M).max(0.0);
        if off.norm() < need {
            let n = off.try_normalize(1e-9).unwrap_or_else(|| Vec2::new(1.0, 0.0));
            self.position = c + n * need;
            let into = self.velocity.dot(&n);
            if into < 0.0 {
                self.velocity -= n * into;
            }
            held = true;
        }
        held
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lim() -> WalkLimits {
        WalkLimits {
            forward_mps: 1.3,
            sideways_mps: 0.6,
            backward_mps: 0.6,
            accel_mps2: 2.0,
            accel_lag_s: 0.12,
            velocity_lag_s: 0.3,
            turn_rate_rad_s: 2.5,
        }
    }

    #[test]
    fn walking_respects_speed_and_acceleration() {
        let m = Map::from_toml_str("[map]\nwidth_m = 100.0\nheight_m = 10.0\n").unwrap();
        let mut b = Body::new(Vec2::new(5.0, 5.0), 0.0, 0.22, 0.1);
        let far = (Vec2::new(-50.0, -50.0), 0.1);
        let mut prev = b.velocity;
        for k in 0..400 {
            let cmd = if k < 200 { Vec2::new(10.0, 0.0) } else { Vec2::new(0.0, 10.0) };
            b.step(cmd, 0.0, &lim(), 0.01, &m, far);
            assert!(((b.velocity - prev) / 0.01).norm() <= 2.0 + 1e-9);
            prev = b.velocity;
        }
        // forward 1.3 m/s at most, then sideways 0.6 m/s at most
        assert!(b.velocity.y <= 0.6 + 0.01 && b.velocity.y > 0.55, "{:?}", b.velocity);
        assert!(b.velocity.x.abs() < 0.05);
    }

    #[test]
    fn never_inside_a_wall() {
        let m = Map::from_toml_str("[map]\nwidth_m = 10.0\nheight_m = 10.0\nwalls = [[0.0, 6.0, 10.0, 6.0]]\n").unwrap();
        let mut b = Body::new(Vec2::new(5.0, 5.0), 0.0, 0.22, 0.1);
        let far = (Vec2::new(-50.0, -50.0), 0.1);
        for _ in 0..500 {
            b.step(Vec2::new(0.3, 5.0), 0.0, &lim(), 0.01, &m, far);
            assert!(m.distance_to_solid(&b.position) >= 0.12 - 1e-3);
        }
        // it slides along the wall
        assert!(b.position.x > 5.5);
    }
}
