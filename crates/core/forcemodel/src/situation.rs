//! Situation awareness (Sec. 4.1.3): the human's contribution (eq. 13) and the
//! task force of each explicit intention (eq. 14) with its normalisation (eq. 15),
//! and the PD task controller (eq. 20).

use serde::Serialize;

use crate::geometry::Vec2;

/// Eq. 13: `F_H,C = f_h,C + i_im · f_h,C = (1 + i_im) · f_h,C`.
pub fn eq13_human_contribution(f_h_c: &Vec2, i_im: f64) -> Vec2 {
    f_h_c * (1.0 + i_im)
}

/// Eq. 14: `F_Task,Ce = w_E · F_E,Ce^norm + w_H · (1 + i_im) · f_h,C`.
pub fn eq14_task_force(f_e_norm: &Vec2, f_h_c: &Vec2, i_im: f64, w_e: f64, w_h: f64) -> Vec2 {
    w_e * f_e_norm + w_h * eq13_human_contribution(f_h_c, i_im)
}

/// Eq. 15: `F_Task,Ce^norm = F_Task,Ce / (w_E + w_H)`.
pub fn eq15_normalised_task_force(f_task: &Vec2, w_e: f64, w_h: f64) -> Vec2 {
    f_task / (w_e + w_h)
}

/// The task force of one explicit intention `e` (or of none), for diagnostics.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TaskForce {
    /// The intention (`none` for the unmodified environment).
    pub intention: String,
    /// `F_Task,Ce` [N], world frame.
    pub task_force: [f64; 2],
    /// `F_Task,Ce^norm` [N], world frame.
    pub task_force_norm: [f64; 2],
}

/// Eq. 20: the PD task controller with set-point 0 on the normalised task force.
///
/// Error `e = 0 − F̂` with `F̂ = F_Task,C^norm / f_max` in the robot frame;
/// `u = k_P·e + k_D·ė`. With the paper's `k_P = −2.0`, `k_D = −0.35`, a force
/// forward gives a positive (forward) command.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Pd {
    prev_error: Option<Vec2>,
}

impl Pd {
    /// One PD step: returns `(u_x, u_y)`, dimensionless, before gains and limits.
    pub fn step(&mut self, f_hat: &Vec2, kp: f64, kd: f64, dt: f64) -> Vec2 {
        let e = -f_hat;
        let de = match self.prev_error {
            Some(prev) if dt > 0.0 => (e - prev) / dt,
            _ => Vec2::zeros(),
        };
        self.prev_error = Some(e);
        kp * e + kd * de
    }

    /// Forgets the previous error (after a stop or a fault), so no derivative kick follows.
    pub fn reset(&mut self) {
        self.prev_error = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq13_to_15_by_hand() {
        // f_h = (2, 0), i_im = 0.5 → F_H = 1.5·(2, 0) = (3, 0)
        assert_eq!(eq13_human_contribution(&Vec2::new(2.0, 0.0), 0.5), Vec2::new(3.0, 0.0));
        // F_E^norm = (6, 3), w_E = 1, w_H = 1: F_Task = (6, 3) + (3, 0) = (9, 3); /2 = (4.5, 1.5)
        let t = eq14_task_force(&Vec2::new(6.0, 3.0), &Vec2::new(2.0, 0.0), 0.5, 1.0, 1.0);
        assert_eq!(t, Vec2::new(9.0, 3.0));
        assert_eq!(eq15_normalised_task_force(&t, 1.0, 1.0), Vec2::new(4.5, 1.5));
        // take control, w_H = 3: F_Task = (6, 3) + 3·(3, 0) = (15, 3); /4 = (3.75, 0.75)
        let t = eq14_task_force(&Vec2::new(6.0, 3.0), &Vec2::new(2.0, 0.0), 0.5, 1.0, 3.0);
        assert_eq!(eq15_normalised_task_force(&t, 1.0, 3.0), Vec2::new(3.75, 0.75));
    }

    #[test]
    fn eq20_pd_by_hand() {
        let mut pd = Pd::default();
        // first step: F̂ = (0.5, 0.1) → e = (−0.5, −0.1), no derivative:
        // u = −2·(−0.5, −0.1) = (1.0, 0.2)
        let u = pd.step(&Vec2::new(0.5, 0.1), -2.0, -0.35, 0.1);
        assert!((u - Vec2::new(1.0, 0.2)).norm() < 1e-12);
        // second: F̂ = (0.6, 0.1) → e = (−0.6, −0.1), ė = (−0.1/0.1, 0) = (−1, 0):
        // u = −2·(−0.6) + (−0.35)·(−1) = 1.2 + 0.35 = 1.55; u_y = 0.2
        let u = pd.step(&Vec2::new(0.6, 0.1), -2.0, -0.35, 0.1);
        assert!((u - Vec2::new(1.55, 0.2)).norm() < 1e-12, "{u}");
    }
}
