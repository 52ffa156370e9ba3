//! The human's force and implicit intention (Sec. 4.1.2): the force at frame C
//! from the wrist sensor (eq. 8–10), the implicit intention coefficient (eq. 11)
//! and the five roles (Sec. 3.4).
//!
//! Frame C is attached to the robot's base (x forward, y left): the PD controller
//! turns its x component into linear and its y component into angular velocity.

use nalgebra::{Rotation3, Vector3};
use serde::Serialize;

pub use pia_msgs::Role;

use crate::geometry::{Vec2, saturate, signed_angle};
use crate::params::{HumanParams, RobotRole};

/// Standard gravity [m/s²].
pub const GRAVITY: f64 = 9.80665;

/// What the robot knows to turn a wrist reading into the human's force (eq. 8–10).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WrenchReading {
    /// Force measured by the sensor, sensor frame [N] (force the object exerts on the wrist).
    pub force_sensor: Vector3<f64>,
    /// The robot's acceleration at the grasp point, base frame [m/s²] (from odometry).
    pub robot_accel: Vec2,
}

/// Eq. 8–10: the human's force at frame C from a wrist reading.
///
/// `f_sen = f_human − f_robot` (eq. 8) with `f_robot = m·a` the force the robot
/// spends accelerating the object; the bias is removed, the reading is rotated to
/// the base frame (`R_sen,C`, eq. 10), the object's weight `(0, 0, −m g)` is
/// discounted, the result is projected on the floor plane and `f_robot` added back
/// (eq. 9's "eliminates the robot's force"). Returns the force before saturation.
pub fn eq10_human_force_at_c(reading: &WrenchReading, p: &HumanParams) -> Vec2 {
    let [r, pi, y] = p.sensor_rpy_deg.map(f64::to_radians);
    let r_sen_c = Rotation3::from_euler_angles(r, pi, y);
    let bias = Vector3::from(p.sensor_bias_n);
    let f_base = r_sen_c * (reading.force_sensor - bias);
    let weight = Vector3::new(0.0, 0.0, -p.object_mass_kg * GRAVITY);
    let f_no_weight = f_base - weight;
    let f_robot = reading.robot_accel * p.inertial_mass_kg;
    Vec2::new(f_no_weight.x, f_no_weight.y) + f_robot
}

/// The human's force saturated at `saturation_n` (Sec. 4: 12 N).
pub fn saturate_human_force(f: Vec2, p: &HumanParams) -> Vec2 {
    saturate(f, p.saturation_n)
}

/// The implicit intention of the human (eq. 11) and the role it implies.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ImplicitIntention {
    /// `φ_h,C;goal` [rad], signed, from the goal force to the human's; `None` when
    /// either force is too small to have a direction.
    pub phi: Option<f64>,
    /// `k` of eq. 11 (1 collaborative, 0 otherwise).
    pub k: f64,
    /// `i_im = k · cos φ` (eq. 11).
    pub i_im: f64,
    /// The role assigned.
    pub role: Role,
}

/// Eq. 11 and the role classification, given the human's force at C, the goal's
/// attractive force, the robot's role for the run and whether the human has taken
/// control by button.
pub fn eq11_implicit_intention(
    f_h_c: &Vec2,
    f_goal: &Vec2,
    p: &HumanParams,
    robot_role: RobotRole,
    take_control: bool,
) -> ImplicitIntention {
    let phi = if f_h_c.norm() < p.deadband_n { None } else { signed_angle(f_goal, f_h_c) };
    let collab = p.phi_collab_deg.to_radians();
    let adver = p.phi_adver_deg.to_radians();
    let by_angle = match phi {
        None => Role::Neutral,
        Some(a) if a.abs() <= collab => Role::Collaborative,
        Some(a) if a.abs() >= adver => Role::Adversarial,
        Some(_) => Role::Neutral,
    };
    let role = if take_control {
        Role::Leader
    } else {
        match robot_role {
            RobotRole::Collaborative => by_angle,
            RobotRole::Follower => Role::Leader,
            RobotRole::Leader => {
                if by_angle == Role::Adversarial {
                    Role::Adversarial
                } else {
                    Role::Follower
                }
            }
        }
    };
    // k = 1 only for a collaborating human; leader/follower runs force i_im = 0 (Sec. 5.2).
    let k = if role == Role::Collaborative { 1.0 } else { 0.0 };
    let i_im = match phi {
        Some(a) => k * a.cos(),
        None => 0.0,
    };
    ImplicitIntention { phi, k, i_im, role }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn hp() -> HumanParams {
        HumanParams { object_mass_kg: 0.0, inertial_mass_kg: 0.0, ..HumanParams::default() }
    }

    #[test]
    fn eq10_rotates_sensor_frame_to_c() {
        // Sensor yawed +90° in the base: a reading along sensor x is base +y.
        let p = HumanParams { sensor_rpy_deg: [0.0, 0.0, 90.0], ..hp() };
        let r = WrenchReading { force_sensor: Vector3::new(5.0, 0.0, 0.0), robot_accel: Vec2::zeros() };
        let f = eq10_human_force_at_c(&r, &p);
        assert!((f - Vec2::new(0.0, 5.0)).norm() < 1e-9, "{f}");
    }

    #[test]
    fn eq10_discounts_weight_of_tilted_sensor_bias_and_acceleration() {
        // Sensor pitched 90°: its x axis points down (−z of the base). The weight
        // m g = 1 kg · 9.80665 reads as +9.80665 along sensor x. Discounting it leaves
        // only the human's horizontal 3 N along sensor z → base x.
        let p = HumanParams { sensor_rpy_deg: [0.0, 90.0, 0.0], object_mass_kg: 1.0, ..hp() };
        let rot = Rotation3::from_euler_angles(0.0, 90f64.to_radians(), 0.0);
        let weight_in_sensor = rot.inverse() * Vector3::new(0.0, 0.0, -GRAVITY);
        let human_in_sensor = rot.inverse() * Vector3::new(3.0, 0.0, 0.0);
        let r = WrenchReading { force_sensor: weight_in_sensor + human_in_sensor, robot_accel: Vec2::zeros() };
        let f = eq10_human_force_at_c(&r, &p);
        assert!((f - Vec2::new(3.0, 0.0)).norm() < 1e-9, "{f}");

        // Bias 1 N on x removed; robot accelerating 2 m/s² forward with 0.5 kg reads
        // −1 N at the sensor (eq. 8); f_human = −1 + 1 (bias) − 1 + 0.5·2 → 0 net + human 4 N.
        let p = HumanParams { sensor_bias_n: [1.0, 0.0, 0.0], inertial_mass_kg: 0.5, ..hp() };
        let r = WrenchReading { force_sensor: Vector3::new(4.0 + 1.0 - 1.0, 0.0, 0.0), robot_accel: Vec2::new(2.0, 0.0) };
        let f = eq10_human_force_at_c(&r, &p);
        // (4 + 1 − 1) − 1 (bias) = 3, + 0.5·2 = 4 N
        assert!((f - Vec2::new(4.0, 0.0)).norm() < 1e-9, "{f}");
    }

    #[test]
    fn saturation_at_12n() {
        let f = saturate_human_force(Vec2::new(30.0, 40.0), &HumanParams::default());
        assert!((f.norm() - 12.0).abs() < 1e-12);
        assert!((f - Vec2::new(7.2, 9.6)).norm() < 1e-12);
    }

    #[test]
    fn eq11_by_hand_and_roles() {
        let p = HumanParams::default();
        let goal = Vec2::new(12.0, 0.0);
        // 30° off the goal: collaborative, i_im = cos 30° = 0.8660254
        let f = Vec2::new(30f64.to_radians().cos(), 30f64.to_radians().sin()) * 5.0;
        let i = eq11_implicit_intention(&f, &goal, &p, RobotRole::Collaborative, false);
        assert_eq!(i.role, Role::Collaborative);
        assert!((i.i_im - 0.866_025_403_784_438_6).abs() < 1e-12);
        assert!((i.phi.unwrap() - 30f64.to_radians()).abs() < 1e-12);
        // 90°: neutral, k = 0
        let i = eq11_implicit_intention(&Vec2::new(0.0, 5.0), &goal, &p, RobotRole::Collaborative, false);
        assert_eq!((i.role, i.i_im), (Role::Neutral, 0.0));
        // 150°: adversarial, k = 0
        let f = Vec2::new(150f64.to_radians().cos(), 150f64.to_radians().sin()) * 5.0;
        let i = eq11_implicit_intention(&f, &goal, &p, RobotRole::Collaborative, false);
        assert_eq!((i.role, i.i_im), (Role::Adversarial, 0.0));
        // exactly on the thresholds: 45° collaborative, 120° adversarial
        let at = |deg: f64| Vec2::new(deg.to_radians().cos(), deg.to_radians().sin()) * 5.0;
        assert_eq!(eq11_implicit_intention(&at(44.999), &goal, &p, RobotRole::Collaborative, false).role, Role::Collaborative);
        assert_eq!(eq11_implicit_intention(&at(-120.001), &goal, &p, RobotRole::Collaborative, false).role, Role::Adversarial);
        // below the dead band: neutral, no angle
        let i = eq11_implicit_intention(&Vec2::new(0.5, 0.0), &goal, &p, RobotRole::Collaborative, false);
        assert_eq!((i.role, i.phi), (Role::Neutral, None));
        // take control → leader; robot follower → human leader; robot leader → human follower
        assert_eq!(eq11_implicit_intention(&at(10.0), &goal, &p, RobotRole::Collaborative, true).role, Role::Leader);
        assert_eq!(eq11_implicit_intention(&at(10.0), &goal, &p, RobotRole::Follower, false).role, Role::Leader);
        let i = eq11_implicit_intention(&at(10.0), &goal, &p, RobotRole::Leader, false);
        assert_eq!((i.role, i.i_im), (Role::Follower, 0.0));
        assert_eq!(eq11_implicit_intention(&at(170.0), &goal, &p, RobotRole::Leader, false).role, Role::Adversarial);
    }
}
