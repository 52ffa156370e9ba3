//! Does the pair walk together? Measures of a run's logged commands, roles and
//! wrist force: how often the role the controller assigns changes, the time in each
//! role, the fraction of time the human's force opposes the robot's motion, and how
//! steady the commanded speed is (the share of its variance above 0.5 Hz and its mean
//! change per 0.1 s).
//!
//! Like [`crate::RunPlausibility`], everything is computed from logged samples alone
//! — `/cmd_vel` (or odometry), the roles of `/pia/diagnostics` where present, the
//! wrist force — so a lab's recording is measured exactly as a simulated run.
//! Each measure is taken per run and a cohort's figure is the mean over its runs
//! (every run weighted equally, however long).

use std::collections::BTreeMap;

use pia_forcemodel::{Role, Vec2};
use serde::{Deserialize, Serialize};

/// One commanded (or measured) velocity of the base [m/s, rad/s].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedSample {
    /// Time [s].
    pub t: f64,
    /// Linear speed [m/s], forward positive.
    pub linear: f64,
}

/// The role the controller assigned at a tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoleSample {
    /// Time [s].
    pub t: f64,
    /// The role.
    pub role: Role,
}

/// The human's force at the wrist in the robot's base frame (x forward) [N].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaseForceSample {
    /// Time [s].
    pub t: f64,
    /// Horizontal force, base frame [N].
    pub force: Vec2,
}

/// The speed below which the robot is taken as standing: its motion has no
/// direction to oppose [m/s].
pub const MOVING_MPS: f64 = 0.05;
/// A force along the motion below minus this opposes it [N] (the 1 N, above
/// the sensor's noise of 0.15 N and a steady dyadic force of a few newtons' share).
pub const OPPOSING_N: f64 = 1.0;
/// The cut between a walking pair's drift in speed and an oscillation [Hz].
pub const SPEED_CUT_HZ: f64 = 0.5;

/// The measures of one run (NaN where a measure could not be taken).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RunPartnership {
    /// From the first to the last speed sample [s].
    pub duration_s: f64,
    /// Role changes per minute (NaN without roles).
    pub role_changes_per_min: f64,
    /// Of those, the changes the force implies: between collaborative, neutral and
    /// adversarial (not to or from leader or follower, which buttons and the run set).
    pub implicit_role_changes_per_min: f64,
    /// Fraction of the role samples in each role, in [`Role::ALL`]'s order (NaN without roles).
    pub role_fraction: [f64; 5],
    /// Fraction of the run's force samples in which the human's force along the
    /// robot's motion is below −[`OPPOSING_N`] while the robot moves.
    pub opposing_fraction: f64,
    /// Fraction of the commanded linear speed's variance above [`SPEED_CUT_HZ`].
    pub speed_variance_above_cut: f64,
    /// Mean change of the commanded linear speed per 0.1 s [m/s].
    pub speed_change_mps: f64,
}

/// Keeps samples in strictly increasing, finite time (a stamp out of order or a
/// value not finite is skipped).
pub(crate) fn in_order<T: Copy>(v: &[T], t: impl Fn(&T) -> f64, ok: impl Fn(&T) -> bool) -> Vec<T> {
    let mut out: Vec<T> = Vec::with_capacity(v.len());
    for s in v {
        if t(s).is_finite() && ok(s) && out.last().is_none_or(|l| t(s) > t(l)) {
            out.push(*s);
        }
    }
    out
}

/// The fraction of a series' variance above `cut_hz` (mean removed), resampled to
/// its mean period; NaN for fewer than 4 samples or a constant series.
fn variance_above(x: &[f64], dt: f64, cut_hz: f64) -> f64 {
    let n = x.len();
    if n < 4 || dt.is_nan() || dt <= 0.0 {
        return f64::NAN;
    }
    let (low, total) = crate::plausibility::spectrum_split(x, dt, cut_hz);
    if total > 1e-12 { (total - low).max(0.0) / total } else { 0.0 }
}

impl RunPartnership {
    /// Measures one run from its speeds (the commanded `/cmd_vel`, or odometry), the
    /// controller's roles (empty for a recording without diagnostics) and the wrist
    /// force in the base frame. Samples must be in time order; one out of order or not
    /// finite is skipped.
    pub fn measure(speeds: &[SpeedSample], roles: &[RoleSample], force: &[BaseForceSample]) -> Self {
        let speeds = in_order(speeds, |s| s.t, |s| s.linear.is_finite());
        let roles = in_order(roles, |s| s.t, |_| true);
        let force = in_order(force, |s| s.t, |s| s.force.x.is_finite() && s.force.y.is_finite());
        let duration_s = match (speeds.first(), speeds.last()) {
            (Some(a), Some(b)) => b.t - a.t,
            _ => f64::NAN,
        };
        // Roles: changes per minute of the roles' own span, and the time in each.
        let (mut role_changes_per_min, mut implicit_role_changes_per_min, mut role_fraction) =
            (f64::NAN, f64::NAN, [f64::NAN; 5]);
        if roles.len() >= 2 {
            let changes = roles.windows(2).filter(|w| w[0].role != w[1].role).count() as f64;
            let implicit = |r: Role| matches!(r, Role::Collaborative | Role::Neutral | Role::Adversarial);
            let implicit_changes =
                roles.windows(2).filter(|w| w[0].role != w[1].role && implicit(w[0].role) && implicit(w[1].role)).count() as f64;
            let span = roles[roles.len() - 1].t - roles[0].t;
            // Each sample stands for one tick, so the span is one tick longer than first → last.
            let tick = span / (roles.len() - 1) as f64;
            role_changes_per_min = changes / ((span + tick) / 60.0);
            implicit_role_changes_per_min = implicit_changes / ((span + tick) / 60.0);
            for (i, r) in Role::ALL.iter().enumerate() {
                role_fraction[i] = roles.iter().filter(|s| s.role == *r).count() as f64 / roles.len() as f64;
            }
        }
        // Opposition: the force sample against the newest speed at or before it.
        let mut opposing_fraction = f64::NAN;
        if !force.is_empty() && !speeds.is_empty() {
            let (mut k, mut against) = (0usize, 0usize);
            for f in &force {
                while k + 1 < speeds.len() && speeds[k + 1].t <= f.t {
                    k += 1;
                }
                let v = speeds[k].linear;
                if v.abs() >= MOVING_MPS && f.force.x * v.signum() < -OPPOSING_N {
                    against += 1;
                }
            }
            opposing_fraction = against as f64 / force.len() as f64;
        }
        // The commanded speed's steadiness.
        let (mut speed_variance_above_cut, mut speed_change_mps) = (f64::NAN, f64::NAN);
        if speeds.len() >= 2 {
            let dt = duration_s / (speeds.len() - 1) as f64;
            let x: Vec<f64> = speeds.iter().map(|s| s.linear).collect();
            speed_variance_above_cut = variance_above(&x, dt, SPEED_CUT_HZ);
            let sum: f64 = speeds.windows(2).map(|w| (w[1].linear - w[0].linear).abs() * 0.1 / (w[1].t - w[0].t)).sum();
            speed_change_mps = sum / (speeds.len() - 1) as f64;
        }
        RunPartnership {
            duration_s,
            role_changes_per_min,
            implicit_role_changes_per_min,
            role_fraction,
            opposing_fraction,
            speed_variance_above_cut,
            speed_change_mps,
        }
    }
}

/// A cohort's partnership: each measure the mean over the runs that have it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PartnershipSummary {
    /// Runs pooled.
    pub runs: u64,
    /// Role changes per minute, mean over runs.
    #[serde(deserialize_with = "crate::plausibility::nan_if_null")]
    pub role_changes_per_min: f64,
    /// Implicit role changes per minute (between collaborative, neutral and
    /// adversarial), mean over runs.
    #[serde(deserialize_with = "crate::plausibility::nan_if_null")]
    pub implicit_role_changes_per_min: f64,
    /// Role changes per minute, the run with the most.
    #[serde(deserialize_with = "crate::plausibility::nan_if_null")]
    pub role_changes_per_min_max: f64,
    /// The time in each role, mean over the runs with roles (snake_case role names;
    /// empty without roles).
    pub role_fraction: BTreeMap<String, f64>,
    /// Fraction of the time the human's force opposes the robot's motion by more than 1 N.
    #[serde(deserialize_with = "crate::plausibility::nan_if_null")]
    pub opposing_fraction: f64,
    /// Fraction of the commanded linear speed's variance above 0.5 Hz.
    #[serde(deserialize_with = "crate::plausibility::nan_if_null")]
    pub speed_variance_above_0_5hz: f64,
    /// Mean change of the commanded linear speed per 0.1 s [m/s].
    #[serde(deserialize_with = "crate::plausibility::nan_if_null")]
    pub speed_change_mps: f64,
}

/// The mean of the finite values (NaN if none).
fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let (mut s, mut n) = (0.0, 0u32);
    for x in v.filter(|x| x.is_finite()) {
        s += x;
        n += 1;
    }
    if n > 0 { s / f64::from(n) } else { f64::NAN }
}

impl PartnershipSummary {
    /// The summary of `runs`, each weighted equally.
    pub fn of(runs: &[RunPartnership]) -> Self {
        let mut role_fraction = BTreeMap::new();
        for (i, r) in Role::ALL.iter().enumerate() {
            let m = mean(runs.iter().map(|p| p.role_fraction[i]));
            if m.is_finite() {
                role_fraction.insert(r.as_str().to_string(), m);
            }
        }
        PartnershipSummary {
            runs: runs.len() as u64,
            role_changes_per_min: mean(runs.iter().map(|p| p.role_changes_per_min)),
            implicit_role_changes_per_min: mean(runs.iter().map(|p| p.implicit_role_changes_per_min)),
            role_changes_per_min_max: runs
                .iter()
                .map(|p| p.role_changes_per_min)
                .filter(|x| x.is_finite())
                .fold(f64::NAN, f64::max),
            role_fraction,
            opposing_fraction: mean(runs.iter().map(|p| p.opposing_fraction)),
            speed_variance_above_0_5hz: mean(runs.iter().map(|p| p.speed_variance_above_cut)),
            speed_change_mps: mean(runs.iter().map(|p| p.speed_change_mps)),
        }
    }

    /// The summary as lines of text.
    pub fn render(&self) -> String {
        let roles: Vec<String> = Role::ALL
            .iter()
            .filter_map(|r| {
                let f = self.role_fraction.get(r.as_str()).copied().unwrap_or(f64::NAN);
                (f.is_finite() && f > 0.0).then(|| format!("{} {:.0} %", r.as_str(), 100.0 * f))
            })
            .collect();
        let roles = if roles.is_empty() { "(no roles logged)".to_string() } else { roles.join(", ") };
        format!(
            "roles            {:.1} changes per minute ({:.1} implied by the force, most {:.1}); {roles}\n\
             opposition       {:.1} % of the time the force opposes the motion by > 1 N\n\
             commanded speed  {:.1} % of variance above 0.5 Hz, mean change {:.3} m/s per 0.1 s\n",
            self.role_changes_per_min,
            self.implicit_role_changes_per_min,
            self.role_changes_per_min_max,
            100.0 * self.opposing_fraction,
            100.0 * self.speed_variance_above_0_5hz,
            self.speed_change_mps,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn speeds(f: impl Fn(f64) -> f64, n: usize) -> Vec<SpeedSample> {
        (0..n).map(|k| SpeedSample { t: k as f64 * 0.1, linear: f(k as f64 * 0.1) }).collect()
    }

    #[test]
    fn a_steady_walk_is_steady_and_a_swing_is_not() {
        // A ramp to 0.4 m/s over 4 s, then steady for 56 s: its variance is slow but for
        // the kink's harmonics (8 % above 0.5 Hz), far below a swing's.
        let ramp = RunPartnership::measure(&speeds(|t| (t / 10.0).min(0.4), 600), &[], &[]);
        assert!(ramp.speed_variance_above_cut < 0.1, "{ramp:?}");
        assert!((ramp.speed_change_mps - 0.4 / 599.0).abs() < 1e-9, "{ramp:?}");
        // A 1 Hz swing between 0.05 and 0.5 m/s (the tug of war).
        let swing = RunPartnership::measure(&speeds(|t| 0.275 + 0.225 * (2.0 * std::f64::consts::PI * t).sin(), 600), &[], &[]);
        assert!(swing.speed_variance_above_cut > 0.95, "{swing:?}");
        // Mean |Δ| of A sin(2π t) sampled at 10 Hz: ≈ 4A·f·0.1·(π/10)/sin… ≈ 0.09 m/s.
        assert!(swing.speed_change_mps > 0.08 && swing.speed_change_mps < 0.1, "{swing:?}");
        assert!(swing.role_changes_per_min.is_nan() && swing.role_fraction[0].is_nan());
    }

    #[test]
    fn roles_are_counted_per_minute_of_ticks() {
        // 600 ticks (60 s): collaborative, with 3 visits to neutral → 6 changes per minute.
        let roles: Vec<RoleSample> = (0..600)
            .map(|k| RoleSample {
                t: k as f64 * 0.1,
                role: if [100, 300, 500].contains(&(k / 10 * 10)) && k % 100 < 10 { Role::Neutral } else { Role::Collaborative },
            })
            .collect();
        let r = RunPartnership::measure(&speeds(|_| 0.3, 600), &roles, &[]);
        assert!((r.role_changes_per_min - 6.0).abs() < 1e-9, "{r:?}");
        assert!((r.implicit_role_changes_per_min - 6.0).abs() < 1e-9, "{r:?}");
        assert!((r.role_fraction[1] - 30.0 / 600.0).abs() < 1e-12);
        assert!((r.role_fraction[0] - 570.0 / 600.0).abs() < 1e-12);
        // A button's leader spell is two changes, neither implied by the force.
        let mut led = roles.clone();
        for s in &mut led[200..250] {
            s.role = Role::Leader;
        }
        let r = RunPartnership::measure(&speeds(|_| 0.3, 600), &led, &[]);
        assert!((r.role_changes_per_min - 8.0).abs() < 1e-9 && (r.implicit_role_changes_per_min - 6.0).abs() < 1e-9, "{r:?}");
    }

    #[test]
    fn opposition_needs_motion_and_more_than_a_newton_against_it() {
        let v = speeds(
            |t| {
                if t < 3.0 {
                    0.0
                } else if t < 6.0 {
                    0.3
                } else {
                    -0.2
                }
            },
            90,
        );
        let f: Vec<BaseForceSample> = (0..90)
            .map(|k| BaseForceSample { t: k as f64 * 0.1, force: Vec2::new(if k % 2 == 0 { -1.5 } else { 1.5 }, 9.0) })
            .collect();
        let r = RunPartnership::measure(&v, &[], &f);
        // Standing (0–3 s): nothing opposes. Forward: the −1.5 N half opposes; backward: the +1.5 N half.
        assert!((r.opposing_fraction - 30.0 / 90.0).abs() < 1e-12, "{r:?}");
        // 1 N exactly does not oppose by more than 1 N; the sideways force never does.
        let f1: Vec<BaseForceSample> =
            (0..90).map(|k| BaseForceSample { t: k as f64 * 0.1, force: Vec2::new(-1.0, -9.0) }).collect();
        assert_eq!(RunPartnership::measure(&v, &[], &f1).opposing_fraction, 0.0);
    }

    #[test]
    fn bad_samples_are_skipped_and_a_cohort_weights_runs_equally() {
        let mut v = speeds(|_| 0.3, 100);
        v.insert(50, SpeedSample { t: 1.0, linear: 5.0 }); // out of order
        v.insert(60, SpeedSample { t: 5.95, linear: f64::NAN });
        let r = RunPartnership::measure(&v, &[], &[]);
        assert_eq!(r.speed_change_mps, 0.0);
        let empty = RunPartnership::measure(&[], &[], &[]);
        assert!(empty.duration_s.is_nan() && empty.speed_change_mps.is_nan() && empty.opposing_fraction.is_nan());
        let a = RunPartnership { speed_change_mps: 0.01, ..r };
        let b = RunPartnership { speed_change_mps: 0.03, ..r };
        let s = PartnershipSummary::of(&[a, b, empty]);
        assert_eq!(s.runs, 3);
        assert!((s.speed_change_mps - 0.02).abs() < 1e-12);
        let json = serde_json::to_string(&s).unwrap();
        let back: PartnershipSummary = serde_json::from_str(&json).unwrap();
        assert_eq!(back.runs, 3);
        assert!(back.role_changes_per_min.is_nan());
    }
}
