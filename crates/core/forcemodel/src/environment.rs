//! Environment forces (Sec. 4.1.1 and 4.2.2): obstacle repulsion (eq. 3), goal
//! attraction (eq. 4), the normalisation of the repulsive terms (eq. 16–19), their
//! weighted sum `F_E,C` (eq. 5) and its normalisation `F_E,C^norm` (eq. 7).

use serde::Serialize;

use crate::geometry::Vec2;
use crate::params::EnvironmentParams;

/// Magnitude of the repulsion of one obstacle at distance `d` (eq. 3):
///
/// ```text
/// f_a,obs = f_rep,max                                      d < d_min
///         = 0                                              d > d_max
///         = f_rep,max · 10^(−α (d − d_min)/(d_max − d_min))  otherwise,  α = −log10(f_rep,min / f_rep,max)
/// ```
///
/// The paper prints the exponent as `+α·…`; with `α > 0` that would grow with
/// distance, against the text ("decreasing with the distance from a maximum
/// f_rep,max"). The decaying form used here equals `f_rep,max` at `d_min` and
/// `f_rep,min` at `d_max`.
pub fn eq3_obstacle_repulsion(d: f64, p: &EnvironmentParams) -> f64 {
    let f_rep_max = p.f_rep_max();
    if d < p.d_min_m {
        f_rep_max
    } else if d > p.d_max_m {
        0.0
    } else {
        f_rep_max * 10f64.powf(-p.alpha() * (d - p.d_min_m) / (p.d_max_m - p.d_min_m))
    }
}

/// Magnitude of the goal attraction at distance `d` from the task's goal (eq. 4):
/// `f_att,max` beyond `d_goal`, `f_att,max · d / d_goal` within it.
pub fn eq4_goal_attraction(d: f64, p: &EnvironmentParams) -> f64 {
    let f_att_max = p.f_att_max();
    if d > p.d_goal_m { f_att_max } else { f_att_max * d.max(0.0) / p.d_goal_m }
}

/// The normalisation coefficient of eq. 16–17:
/// `R̄ = (1/N) Σ ‖f_i‖`, `w_obs = max(R̄ / F_max · N, 1)`.
/// Returns 1 for no obstacles.
pub fn eq17_normalisation_weight(forces: &[Vec2], f_max: f64) -> f64 {
    if forces.is_empty() {
        return 1.0;
    }
    let n = forces.len() as f64;
    let r_bar = forces.iter().map(|f| f.norm()).sum::<f64>() / n; // eq. 16
    (r_bar / f_max * n).max(1.0) // eq. 17
}

/// The normalised repulsive terms of eq. 18, `f_i^norm = f_i / w_obs`, written
/// in place; returns `w_obs`. Their sum is bounded by `F_max` (eq. 19).
pub fn eq18_normalise_repulsion(forces: &mut [Vec2], f_max: f64) -> f64 {
    let w_obs = eq17_normalisation_weight(forces, f_max);
    for f in forces.iter_mut() {
        *f /= w_obs;
    }
    w_obs
}

/// One obstacle's contribution, for diagnostics.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ObstacleForce {
    /// The obstacle's nearest point, world frame [m].
    pub point: [f64; 2],
    /// Its distance from the robot [m].
    pub distance_m: f64,
    /// Its repulsion before normalisation (eq. 3), world frame [N].
    pub force: [f64; 2],
    /// True for a virtual obstacle of an explicit intention.
    pub is_virtual: bool,
}

/// The environment's forces at frame C (eq. 5–7) and their parts.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EnvironmentForce {
    /// `Σ f_C,obs^norm` (eq. 18–19), world frame [N]; bounded by `F_max`.
    pub repulsive: Vec2,
    /// `f_C,goal` (eq. 4) towards the current waypoint, world frame [N].
    pub attractive: Vec2,
    /// `w_obs` of eq. 17.
    pub w_obs: f64,
    /// `F_E,C` (eq. 5) [N].
    pub total: Vec2,
    /// `F_E,C^norm` (eq. 7) [N].
    pub normalised: Vec2,
}

/// Repulsion vectors (eq. 3) of obstacles given as nearest points, pointing from
/// each obstacle towards the robot at `robot` — written into `out`.
pub fn repulsion_vectors(robot: &Vec2, points: &[Vec2], p: &EnvironmentParams, out: &mut Vec<Vec2>) {
    out.clear();
    for q in points {
        let r = robot - q; // from the obstacle to the robot
        let d = r.norm();
        let mag = eq3_obstacle_repulsion(d, p);
        if mag <= 0.0 {
            out.push(Vec2::zeros());
            continue;
        }
        match r.try_normalize(1e-9) {
            Some(u) => out.push(u * mag),
            // An obstacle exactly at the robot's centre has no direction: no push.
            None => out.push(Vec2::zeros()),
        }
    }
}

/// Eq. 5 and 7: `F_E,C = w_Rep · Σ f_obs^norm + w_Att · f_goal`, `F_E,C^norm = F_E,C / (w_Rep + w_Att)`.
/// `repulsion` holds the raw eq. 3 vectors; they are normalised in place (eq. 18).
pub fn eq5_environment_force(repulsion: &mut [Vec2], attractive: Vec2, w_rep: f64, w_att: f64, f_max: f64) -> EnvironmentForce {
    let w_obs = eq18_normalise_repulsion(repulsion, f_max);
    let repulsive: Vec2 = repulsion.iter().fold(Vec2::zeros(), |a, f| a + f);
    let total = w_rep * repulsive + w_att * attractive;
    let normalised = total / (w_rep + w_att);
    EnvironmentForce { repulsive, attractive, w_obs, total, normalised }
}

/// The attractive vector: eq. 4's magnitude, evaluated at `dist_to_goal` (the
/// remaining path length to the task's goal), pointing to `waypoint`.
pub fn attraction_vector(robot: &Vec2, waypoint: &Vec2, dist_to_goal: f64, p: &EnvironmentParams) -> Vec2 {
    let mag = eq4_goal_attraction(dist_to_goal, p);
    match (waypoint - robot).try_normalize(1e-9) {
        Some(u) => u * mag,
        None => Vec2::zeros(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn p() -> EnvironmentParams {
        EnvironmentParams::default()
    }

    #[test]
    fn eq3_by_hand() {
        let p = p();
        // d < d_min = 0.4: f_rep,max = 12 / 1 = 12 N
        assert_eq!(eq3_obstacle_repulsion(0.1, &p), 12.0);
        // d > d_max = 2.0: 0
        assert_eq!(eq3_obstacle_repulsion(2.5, &p), 0.0);
        // d = d_max: 12 · 10^(−log10(20)) = 12 / 20 = 0.6 N = f_rep,min
        assert!((eq3_obstacle_repulsion(2.0, &p) - 0.6).abs() < 1e-12);
        // d = 1.2, halfway: 12 · 10^(−0.5·log10 20) = 12 / √20 = 2.683281573 N
        assert!((eq3_obstacle_repulsion(1.2, &p) - 12.0 / 20f64.sqrt()).abs() < 1e-12);
        // d = d_min exactly: 12 · 10^0 = 12
        assert!((eq3_obstacle_repulsion(0.4, &p) - 12.0).abs() < 1e-12);
    }

    #[test]
    fn eq4_by_hand() {
        let p = p();
        // beyond d_goal = 1 m: f_att,max = 12 N
        assert_eq!(eq4_goal_attraction(3.0, &p), 12.0);
        // at 0.25 m: 12 · 0.25 / 1 = 3 N
        assert!((eq4_goal_attraction(0.25, &p) - 3.0).abs() < 1e-12);
        assert_eq!(eq4_goal_attraction(0.0, &p), 0.0);
    }

    #[test]
    fn eq6_common_maximum() {
        let mut p = p();
        p.w_r = 2.0;
        p.w_a = 0.5;
        // f_rep,max = 12/2 = 6, f_att,max = 12/0.5 = 24; w_r·f_rep,max = w_a·f_att,max = f_max = 12
        assert_eq!(p.f_rep_max(), 6.0);
        assert_eq!(p.f_att_max(), 24.0);
        assert_eq!(p.w_r * p.f_rep_max(), p.w_a * p.f_att_max());
    }

    #[test]
    fn eq16_to_19_by_hand() {
        // three obstacles of 12, 6, 6 N: R̄ = 24/3 = 8, w_obs = max(8/12·3, 1) = 2
        let mut f = vec![Vec2::new(12.0, 0.0), Vec2::new(0.0, 6.0), Vec2::new(0.0, -6.0)];
        let w = eq18_normalise_repulsion(&mut f, 12.0);
        assert!((w - 2.0).abs() < 1e-12);
        assert!((f[0] - Vec2::new(6.0, 0.0)).norm() < 1e-12);
        assert!((f[1] - Vec2::new(0.0, 3.0)).norm() < 1e-12);
        // one weak obstacle of 3 N: w_obs = max(3/12, 1) = 1, unchanged
        let mut g = vec![Vec2::new(3.0, 0.0)];
        assert_eq!(eq18_normalise_repulsion(&mut g, 12.0), 1.0);
        assert_eq!(g[0], Vec2::new(3.0, 0.0));
    }

    #[test]
    fn eq5_and_7_by_hand() {
        // repulsion 6 N along +y (one obstacle, w_obs = 1), attraction 12 N along +x
        let mut rep = vec![Vec2::new(0.0, 6.0)];
        let e = eq5_environment_force(&mut rep, Vec2::new(12.0, 0.0), 0.99, 1.01, 12.0);
        // F_E = 0.99·(0, 6) + 1.01·(12, 0) = (12.12, 5.94); /(0.99+1.01 = 2) = (6.06, 2.97)
        assert!((e.total - Vec2::new(12.12, 5.94)).norm() < 1e-12);
        assert!((e.normalised - Vec2::new(6.06, 2.97)).norm() < 1e-12);
    }

    #[test]
    fn repulsion_points_away_from_obstacle() {
        let mut out = Vec::new();
        repulsion_vectors(&Vec2::zeros(), &[Vec2::new(1.0, 0.0), Vec2::zeros()], &p(), &mut out);
        assert!(out[0].x < 0.0 && out[0].y.abs() < 1e-12);
        assert_eq!(out[1], Vec2::zeros());
    }

    proptest! {
        /// Eq. 19: after normalisation the total repulsion never exceeds F_max,
        /// whatever the number and size of the obstacles' forces.
        #[test]
        fn eq19_total_repulsion_bounded(
            forces in prop::collection::vec((-50.0f64..50.0, -50.0f64..50.0), 0..200),
            f_max in 0.5f64..50.0,
        ) {
            let mut v: Vec<Vec2> = forces.iter().map(|(x, y)| Vec2::new(*x, *y)).collect();
            eq18_normalise_repulsion(&mut v, f_max);
            let sum = v.iter().fold(Vec2::zeros(), |a, f| a + f);
            prop_assert!(sum.norm() <= f_max * (1.0 + 1e-9));
            let sum_of_norms: f64 = v.iter().map(|f| f.norm()).sum();
            prop_assert!(sum_of_norms <= f_max * (1.0 + 1e-9) || v.is_empty());
        }

        /// Every obstacle's eq. 3 force lies in [0, f_rep,max] and decreases with distance.
        #[test]
        fn eq3_bounded_and_monotone(d1 in 0.0f64..5.0, d2 in 0.0f64..5.0) {
            let p = EnvironmentParams::default();
            let (a, b) = (eq3_obstacle_repulsion(d1, &p), eq3_obstacle_repulsion(d2, &p));
            prop_assert!((0.0..=p.f_rep_max()).contains(&a));
            if d1 <= d2 { prop_assert!(a >= b); }
        }

        /// F_E,C^norm is bounded by f_max whenever f_rep,max, f_att,max ≤ f_max.
        #[test]
        fn eq7_environment_bounded(
            obs in prop::collection::vec((-3.0f64..3.0, -3.0f64..3.0), 0..50),
            wx in -5.0f64..5.0, wy in -5.0f64..5.0, dist in 0.0f64..10.0,
        ) {
            let p = EnvironmentParams::default();
            let pts: Vec<Vec2> = obs.iter().map(|(x, y)| Vec2::new(*x, *y)).collect();
            let mut rep = Vec::new();
            repulsion_vectors(&Vec2::zeros(), &pts, &p, &mut rep);
            let att = attraction_vector(&Vec2::zeros(), &Vec2::new(wx, wy), dist, &p);
            let e = eq5_environment_force(&mut rep, att, p.w_rep, p.w_att, p.f_max_n);
            prop_assert!(e.normalised.norm() <= p.f_max_n * (1.0 + 1e-9));
        }
    }
}
