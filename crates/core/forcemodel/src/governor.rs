//! The approach governor (`controller.approach_governor`): the linear command is kept
//! so that the base can stop before its footprint meets anything perceived on the arc
//! it is commanded — walls, and the partner's body (the bar the pair carries is left
//! out). The paper has none; Nav2's collision monitor's approach zone does this job.

use crate::controller::{Command, Inputs};
use crate::geometry::{Pose2, Vec2};
use crate::intention::Configuration;
use crate::map::Map;
use crate::params::{ControllerParams, PartnerParams};

/// The partner's body as the approach governor keeps clear of it: a disc round their
/// centre [m] (a walking adult's half-width with clothing, as the simulator's 0.22 m).
const PARTNER_BODY_RADIUS_M: f64 = 0.22;

/// Side clearance the governor's swept disc keeps beyond the footprint [m]: the scan's
/// noise and a tick of the base's own lag.
const SWEEP_MARGIN_M: f64 = 0.02;

/// How far the base can travel along the arc it is commanded, `cmd` (the circle of
/// curvature ω/v, forward or back as v says), before a disc of `radius` closes on one
/// of `points` (base frame), less `margin` [m]; infinite when none is met within
/// `horizon_m`, or when the base only turns (a round base sweeps nothing). A point the
/// disc already touches and moves away from never limits (the base may leave a wall).
pub fn free_travel(points: &[Vec2], radius: f64, margin: f64, cmd: Command, horizon_m: f64) -> f64 {
    free_travel_to(points, radius, margin, cmd, horizon_m).0
}

/// [`free_travel`] and the index of the point that limits it.
fn free_travel_to(points: &[Vec2], radius: f64, margin: f64, cmd: Command, horizon_m: f64) -> (f64, Option<usize>) {
    const STEP_M: f64 = 0.02;
    let v = cmd.linear;
    if v.abs() < 1e-3 || !v.is_finite() || !cmd.angular.is_finite() || horizon_m.is_nan() || horizon_m <= 0.0 {
        return (f64::INFINITY, None);
    }
    let kappa = cmd.angular / v;
    let dir = v.signum();
    let along = |s: f64| {
        let s = dir * s;
        if kappa.abs() < 1e-6 {
            Vec2::new(s, 0.0)
        } else {
            Vec2::new((kappa * s).sin() / kappa, (1.0 - (kappa * s).cos()) / kappa)
        }
    };
    let r2 = radius * radius;
    // Only points within reach of the swept path matter.
    let reach2 = (horizon_m + radius) * (horizon_m + radius);
    let steps = (horizon_m / STEP_M).ceil() as usize;
    let mut gap = f64::INFINITY;
    let mut limiting = None;
    // The swept band: within `radius` of the path's line or circle (centre (0, 1/κ)).
    let in_band = |p: &Vec2| {
        if kappa.abs() < 1e-6 {
            p.y.abs() <= radius
        } else {
            let rho = 1.0 / kappa;
            ((p - Vec2::new(0.0, rho)).norm() - rho.abs()).abs() <= radius
        }
    };
    // The path's samples once (sin and cos per sample, not per sample and point).
    let path: Vec<Vec2> = (1..=steps).map(|k| along(k as f64 * STEP_M)).collect();
    for (i, p) in points.iter().enumerate().filter(|(_, p)| p.norm_squared() <= reach2 && in_band(p)) {
        let d0 = p.norm_squared();
        for (k, q) in (1..=steps).zip(&path) {
            let s = k as f64 * STEP_M;
            if s - STEP_M >= gap {
                break;
            }
            let d = (q - p).norm_squared();
            // (Nearer than the nearest so far: the loop stops at `gap`.)
            if d <= r2 && d < d0 - 1e-12 {
                gap = s - STEP_M;
                limiting = Some(i);
                break;
            }
        }
    }
    (if gap.is_finite() { (gap - margin).max(0.0) } else { gap }, limiting)
}

/// The partner's position in the base frame: tracked, or where the configuration puts them.
pub(crate) fn partner_in_base(inputs: &Inputs, configuration: Configuration, pp: &PartnerParams) -> Vec2 {
    inputs.human_position.map(|h| inputs.pose.vector_to_body(h - inputs.pose.position())).unwrap_or_else(|| {
        Vec2::from(match configuration {
            Configuration::SideBySide => pp.human_side_by_side_m,
            Configuration::HumanBehind => pp.human_behind_m,
        })
    })
}

/// The partner is not in the map's blind-sector fill, nor always in the LiDAR's view
/// (behind the robot): their body, as a ring of points round `partner` `clearance`
/// beyond its radius, is kept clear of too.
pub(crate) fn push_partner_body(partner: Vec2, clearance: f64, points: &mut Vec<Vec2>) {
    for k in 0..12 {
        let a = f64::from(k) * std::f64::consts::TAU / 12.0;
        points.push(partner + Vec2::new(a.cos(), a.sin()) * (PARTNER_BODY_RADIUS_M + clearance));
    }
}

/// Spacing of the map's wall points the governor keeps clear of [m]: a 0.29 m disc
/// reaches at most 0.4 mm between two of them.
const MAP_WALL_SPACING_M: f64 = 0.03;

/// How far ahead the governor looks [m]: the stopping distance at full speed, and room to spare.
fn horizon(c: &ControllerParams, dt: f64) -> f64 {
    c.v_lin_max.max(c.v_lin_back_max) * (dt + c.v_lin_max / (2.0 * c.a_lin_max)) + 0.5
}

/// The known map's walls within the governor's reach of the base at `pose`, as points in
/// the base frame (`controller.governor_map_walls`): the walls beside the bar, which the
/// scan's partner filter removes as the bar, and those the LiDARs do not see.
pub(crate) fn push_map_walls(map: &Map, pose: &Pose2, c: &ControllerParams, dt: f64, points: &mut Vec<Vec2>) {
    let from = points.len();
    let centre = pose.position();
    map.outline_points_near(&centre, horizon(c, dt) + c.footprint_radius_m + SWEEP_MARGIN_M, MAP_WALL_SPACING_M, points);
    let (cos, sin) = (pose.yaw.cos(), pose.yaw.sin());
    for q in &mut points[from..] {
        *q = rotated_back(cos, sin, *q - centre);
    }
}

/// `v` turned by −θ, given cos θ and sin θ: a vector into a frame turned by θ (the trig
/// once for many points, where `Pose2::vector_to_body` computes it per call).
fn rotated_back(cos: f64, sin: f64, v: Vec2) -> Vec2 {
    Vec2::new(cos * v.x + sin * v.y, -sin * v.x + cos * v.y)
}

/// Below this limit [m/s] the governor holds the base: it may then turn it clear
/// (`controller.governor_steers`).
pub(crate) const HELD_MPS: f64 = 0.05;

/// The speed [m/s] at which a turn to clear may carry the partner round the base, at
/// their distance: half a person's slowest top sideways walking speed (0.6–1.0 m/s,
/// `TraitRanges`), so the person side-steps rather than is swung.
const CLEAR_SWEEP_MPS: f64 = 0.3;

/// How much more free travel [m] a turned heading must give to be turned to.
const CLEARER_BY_M: f64 = 0.05;

/// The headings the base looks round to, each way, for a clearer one [rad]: 30°, 60°
/// and 90°, nearest first (a round base turns in place without sweeping anything).
const LOOK_ROUND_RAD: [f64; 3] = [std::f64::consts::FRAC_PI_6, std::f64::consts::FRAC_PI_3, std::f64::consts::FRAC_PI_2];

/// With the base held on the arc `cmd` commands, the angular command one tick's angular
/// acceleration from `prev_angular` toward the side of the nearest heading (30°, 60°,
/// 90° left or right) from which the same command would travel farther by
/// [`CLEARER_BY_M`], and no faster than carries the partner, `partner_m` away, round
/// at [`CLEAR_SWEEP_MPS`]; `None` when none would. Every arc leaves along the heading, so near a point no arc of the
/// same direction escapes it: the base turns (in place, as it is held) toward a heading
/// that does, like a local planner's rotate-to-clear. A base squeezed at a corridor's
/// mouth by a push along its axis, which can turn nothing, turns into the corridor.
pub(crate) fn clearer_turn(
    points: &[Vec2],
    cmd: Command,
    c: &ControllerParams,
    dt: f64,
    prev_angular: f64,
    partner_m: f64,
) -> Option<f64> {
    if !prev_angular.is_finite() {
        return None;
    }
    let horizon = horizon(c, dt);
    let radius = c.footprint_radius_m + SWEEP_MARGIN_M;
    let from = |turn: f64| {
        // The points as the base would see them after turning by `turn`.
        let (cos, sin) = (turn.cos(), turn.sin());
        let turned: Vec<Vec2> = points.iter().map(|p| rotated_back(cos, sin, *p)).collect();
        free_travel(&turned, radius, c.stop_margin_m, cmd, horizon)
    };
    let here = free_travel(points, radius, c.stop_margin_m, cmd, horizon);
    let side = LOOK_ROUND_RAD.iter().find_map(|&a| {
        let (left, right) = (from(a), from(-a));
        let (side, best) = if left >= right { (1.0, left) } else { (-1.0, right) };
        (best > here + CLEARER_BY_M).then_some(side)
    })?;
    // As fast toward the side as the partner's sweep allows, within one tick's acceleration.
    let target = side * c.v_ang_max.min(CLEAR_SWEEP_MPS / partner_m.max(0.5));
    let step = c.a_ang_max * dt;
    Some(target.clamp(prev_angular - step, prev_angular + step))
}

/// The speed limit [m/s] for `cmd` among `points` (base frame): the base stops within
/// the free path at `a_lin_max` after one tick at that speed; `None` when nothing is in
/// its path.
#[cfg(test)]
pub(crate) fn approach_limit(points: &[Vec2], cmd: Command, c: &ControllerParams, dt: f64) -> Option<f64> {
    approach_limit_at(points, cmd, c, dt).map(|(v, _)| v)
}

/// [`approach_limit`] and the point that sets it (base frame).
pub(crate) fn approach_limit_at(points: &[Vec2], cmd: Command, c: &ControllerParams, dt: f64) -> Option<(f64, Vec2)> {
    let horizon = horizon(c, dt);
    let (gap, at) = free_travel_to(points, c.footprint_radius_m + SWEEP_MARGIN_M, c.stop_margin_m, cmd, horizon);
    let point = at.and_then(|i| points.get(i).copied())?;
    gap.is_finite().then(|| {
        let ad = c.a_lin_max * dt;
        ((-ad + (ad * ad + 2.0 * c.a_lin_max * gap.max(0.0)).sqrt()).max(0.0), point)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A base backing toward a post behind it, a little to its right: held, it turns
    /// the way from which backing is clearer (its tail away from the post), one tick's
    /// angular acceleration at a time; with a wall across its whole back nothing is
    /// clearer and it does not turn.
    #[test]
    fn a_held_base_turns_toward_the_clearer_heading_and_only_then() {
        let c = ControllerParams::default();
        let dt = 0.1;
        let back = Command { linear: -0.3, angular: 0.0 };
        let post = vec![Vec2::new(-0.33, -0.1)];
        assert!(approach_limit(&post, back, &c, dt).is_some_and(|v| v < HELD_MPS));
        // The partner 0.5 m away: swept at 0.3 m/s by up to 0.6 rad/s.
        let w = clearer_turn(&post, back, &c, dt, 0.0, 0.5).expect("a clearer heading");
        // Turning left (ω > 0) swings the tail right, onto the post: it turns right.
        assert!((w + c.a_ang_max * dt).abs() < 1e-12, "{w}");
        // From a turn already under way, one more tick of it, within the partner's sweep.
        let w2 = clearer_turn(&post, back, &c, dt, -0.5, 0.5).unwrap();
        assert!((w2 + 0.6).abs() < 1e-12, "{w2}");
        // The partner 1.5 m away: at most 0.2 rad/s; a faster turn under way slows to it.
        let w3 = clearer_turn(&post, back, &c, dt, -0.5, 1.5).unwrap();
        assert!((w3 + 0.3).abs() < 1e-12, "{w3}");
        assert!((clearer_turn(&post, back, &c, dt, 0.0, 1.5).unwrap() + 0.2).abs() < 1e-12);
        // A wall across the whole back, wider than the base turns to see past: none is clearer.
        let mut wall: Vec<Vec2> = (-40..=40).map(|k| Vec2::new(-0.34, 0.03 * f64::from(k))).collect();
        // …and along both sides: the base is in a dead end's end.
        wall.extend(
            (0..30).flat_map(|k| [Vec2::new(-0.34 + 0.03 * f64::from(k), 0.34), Vec2::new(-0.34 + 0.03 * f64::from(k), -0.34)]),
        );
        assert!(approach_limit(&wall, back, &c, dt).is_some_and(|v| v < HELD_MPS));
        assert_eq!(clearer_turn(&wall, back, &c, dt, 0.0, 0.5), None);
        assert_eq!(clearer_turn(&post, back, &c, dt, f64::NAN, 0.5), None);
    }
}
