//! Planar geometry shared by every stage: poses, rotations, angle wrapping.

use nalgebra::{Rotation2, Vector2};
use serde::{Deserialize, Serialize};

/// A 2-D vector in metres or newtons, depending on context.
pub type Vec2 = Vector2<f64>;

/// A planar pose: position in metres and heading (yaw) in radians, world frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct Pose2 {
    /// x in metres.
    pub x: f64,
    /// y in metres.
    pub y: f64,
    /// Heading in radians, counter-clockwise from the world x axis.
    pub yaw: f64,
}

impl Pose2 {
    /// A pose from its parts.
    pub fn new(x: f64, y: f64, yaw: f64) -> Self {
        Self { x, y, yaw }
    }

    /// The position as a vector.
    pub fn position(&self) -> Vec2 {
        Vec2::new(self.x, self.y)
    }

    /// Rotation from this pose's body frame to the world frame.
    pub fn rotation(&self) -> Rotation2<f64> {
        Rotation2::new(self.yaw)
    }

    /// A point given in this pose's body frame, expressed in the world frame.
    pub fn to_world(&self, p_body: Vec2) -> Vec2 {
        self.position() + self.rotation() * p_body
    }

    /// A world-frame vector (a force, a direction) expressed in the body frame.
    pub fn vector_to_body(&self, v_world: Vec2) -> Vec2 {
        self.rotation().inverse() * v_world
    }

    /// A body-frame vector expressed in the world frame.
    pub fn vector_to_world(&self, v_body: Vec2) -> Vec2 {
        self.rotation() * v_body
    }

    /// True if every component is finite.
    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.yaw.is_finite()
    }
}

/// Wraps an angle to (-π, π].
pub fn wrap_angle(a: f64) -> f64 {
    let two_pi = std::f64::consts::TAU;
    let mut r = a.rem_euclid(two_pi);
    if r > std::f64::consts::PI {
        r -= two_pi;
    }
    r
}

/// Signed angle from `a` to `b` in (-π, π], or `None` if either is (near) zero.
pub fn signed_angle(a: &Vec2, b: &Vec2) -> Option<f64> {
    if a.norm() < 1e-9 || b.norm() < 1e-9 {
        return None;
    }
    let cross = a.x * b.y - a.y * b.x;
    let dot = a.dot(b);
    Some(cross.atan2(dot))
}

/// Clamps a vector's magnitude to `max` (direction kept). A zero vector stays zero.
pub fn saturate(v: Vec2, max: f64) -> Vec2 {
    let n = v.norm();
    if n > max && n > 0.0 { v * (max / n) } else { v }
}

/// Distance from point `p` to segment `a`–`b`, and the closest point on it.
pub fn point_segment(p: &Vec2, a: &Vec2, b: &Vec2) -> (f64, Vec2) {
    let ab = b - a;
    let len2 = ab.norm_squared();
    let t = if len2 <= f64::EPSILON { 0.0 } else { ((p - a).dot(&ab) / len2).clamp(0.0, 1.0) };
    let c = a + ab * t;
    ((p - c).norm(), c)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn wrap_angle_maps_into_half_open_interval() {
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(0.5) - 0.5).abs() < 1e-12);
        assert!((wrap_angle(-0.5 - 2.0 * PI) + 0.5).abs() < 1e-12);
    }

    #[test]
    fn signed_angle_is_ccw_positive() {
        let a = Vec2::new(1.0, 0.0);
        assert!((signed_angle(&a, &Vec2::new(0.0, 2.0)).unwrap() - PI / 2.0).abs() < 1e-12);
        assert!((signed_angle(&a, &Vec2::new(0.0, -2.0)).unwrap() + PI / 2.0).abs() < 1e-12);
        assert!(signed_angle(&a, &Vec2::zeros()).is_none());
    }

    #[test]
    fn body_world_round_trip() {
        let p = Pose2::new(1.0, 2.0, PI / 2.0);
        // body x axis points along world y when yaw = 90°.
        let w = p.to_world(Vec2::new(1.0, 0.0));
        assert!((w - Vec2::new(1.0, 3.0)).norm() < 1e-12);
        let v = p.vector_to_body(Vec2::new(0.0, 1.0));
        assert!((v - Vec2::new(1.0, 0.0)).norm() < 1e-12);
    }

    #[test]
    fn point_segment_projects_and_clamps() {
        let (d, c) = point_segment(&Vec2::new(0.5, 1.0), &Vec2::zeros(), &Vec2::new(1.0, 0.0));
        assert!((d - 1.0).abs() < 1e-12 && (c - Vec2::new(0.5, 0.0)).norm() < 1e-12);
        let (d, _) = point_segment(&Vec2::new(2.0, 0.0), &Vec2::zeros(), &Vec2::new(1.0, 0.0));
        assert!((d - 1.0).abs() < 1e-12);
    }
}
