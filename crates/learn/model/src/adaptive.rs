//! Adaptive conformal calibration: each stream's covariance scale follows that
//! stream's own misses.
//!
//! The calibration a model carries ([`Calibrated`](crate::Calibrated), the
//! conformal `covariance_scale`) is fitted on the volunteers it was trained on and
//! is right for people like them; a new partner who pushes more steadily, or more
//! erratically, is over- or under-covered for the whole run (measured on unseen
//! volunteers: 0.81–0.995 at 90 % depending on who was held out). One stream (a
//! robot's run) is therefore also calibrated online, as adaptive conformal
//! inference does (Gibbs & Candès, 2021): each horizon step `k` keeps a log-scale
//! `s_k` that multiplies the covariance; when the truth of a prediction made at `t`
//! arrives at `t + (k + 1)·dt`, `s_k ← s_k + η·(miss − (1 − level))`, `miss` being
//! 1 when the truth fell outside that prediction's `level` region (as it was
//! predicted, with the scale of its time). A stream's long-run miss rate is then
//! `1 − level` whatever its partner (the bound is `(2·LIMIT + η)/(η·T)` after `T`
//! predictions), every update uses only truths already observed (no look-ahead),
//! and a stream starts from the population's calibration (`s = 0`).
//!
//! The update is asymmetric by construction: a miss raises the scale by
//! `0.9·η`, a hit lowers it by `0.1·η`, so an overconfident stream is widened nine
//! times faster than an underconfident one is narrowed.

use std::collections::VecDeque;

use crate::calibrated::{mahalanobis2, region_bound};
use crate::predictor::{HORIZON, Prediction};

/// The default learning rate `η` of the log-scale: at 10 Hz a stream whose scale
/// is a factor `e` too small is widened in about 1.1 s of misses, one a factor `e`
/// too large narrowed in about 10 s of hits. Chosen on the validation splits and a
/// fresh cohort, never on a test split (0.02 … 0.2 measured: docs/learning.md, *Calibration*).
pub const ADAPTATION_RATE: f64 = 0.1;

/// The bound on each log-scale: the covariance is adapted by at most a factor
/// `e³ ≈ 20` either way.
pub const ADAPTATION_LIMIT: f64 = 3.0;

/// A prediction waiting for its truths.
#[derive(Debug, Clone)]
struct Pending {
    t: u64,
    force: [[f32; 2]; HORIZON],
    base: [[f32; 3]; HORIZON],
    applied: [f64; HORIZON],
    truth: [Option<[f64; 2]>; HORIZON],
    done: [bool; HORIZON],
}

/// One stream's adaptive covariance scale (see the module's documentation).
#[derive(Debug, Clone)]
pub struct AdaptiveScale {
    rate: f64,
    dt: u64,
    level: f64,
    log_scale: [f64; HORIZON],
    pending: VecDeque<Pending>,
    updates: u64,
}

impl AdaptiveScale {
    /// A stream at the population's calibration, adapted at rate `rate` (0: never;
    /// a negative or non-finite rate is taken as 0) towards `level` regions, whose
    /// predictions are `dt` apart (in the caller's unit of time: ns for the
    /// service, window positions for an evaluation).
    pub fn new(rate: f64, dt: u64, level: f64) -> Self {
        let rate = if rate.is_finite() && rate > 0.0 { rate } else { 0.0 };
        let level = if level > 0.0 && level < 1.0 { level } else { 0.9 };
        Self { rate, dt: dt.max(1), level, log_scale: [0.0; HORIZON], pending: VecDeque::new(), updates: 0 }
    }

    /// The factor each step's covariance is multiplied by now.
    pub fn scale(&self) -> [f64; HORIZON] {
        self.log_scale.map(f64::exp)
    }

    /// Truths that have updated the scale so far.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// Scales `p`'s covariance (made at time `t`) by the stream's current factors and
    /// keeps it to learn from once its truths are known: given here as `truth`
    /// (`10 × 2` [N], an evaluation's targets, used only when their time has come)
    /// or later by [`AdaptiveScale::observed`]. A prediction without a covariance is
    /// left as it is. Truths whose time has come by `t` are learnt from first.
    pub fn predicted(&mut self, t: u64, p: &mut Prediction, truth: Option<&[f32]>) {
        self.resolve(t);
        let Some(cov) = p.covariance.as_mut() else { return };
        let base = *cov;
        for (c, s) in cov.iter_mut().zip(self.log_scale) {
            let f = s.exp() as f32;
            c.iter_mut().for_each(|v| *v *= f);
        }
        let truth = std::array::from_fn(|k| {
            let v = truth.and_then(|t| t.get(k * 2..k * 2 + 2))?;
            Some([f64::from(v[0]), f64::from(v[1])])
        });
        // A second prediction at the same time replaces the first.
        if self.pending.back().is_some_and(|q| q.t >= t) {
            self.pending.pop_back();
        }
        self.pending.push_back(Pending { t, force: p.force, base, applied: self.log_scale, truth, done: [false; HORIZON] });
        while self.pending.len() > HORIZON + 2 {
            self.pending.pop_front();
        }
    }

    /// The stream's true force at time `t` [N]: the truth of step `k` of the
    /// prediction made at `t − (k + 1)·dt` (within half a period; a truth already
    /// given with the prediction is kept).
    pub fn observed(&mut self, t: u64, force: [f32; 2]) {
        let half = self.dt / 2;
        for q in self.pending.iter_mut() {
            let Some(ahead) = t.checked_sub(q.t) else { continue };
            let j = (ahead + half) / self.dt;
            if (1..=HORIZON as u64).contains(&j) && ahead.abs_diff(j * self.dt) <= half {
                q.truth[j as usize - 1].get_or_insert([f64::from(force[0]), f64::from(force[1])]);
            }
        }
        self.resolve(t);
    }

    /// Learns from every truth whose time has come by `now`, and drops predictions
    /// past their horizon.
    fn resolve(&mut self, now: u64) {
        let (bound, miss_rate, half) = (region_bound(self.level), 1.0 - self.level, self.dt / 2);
        for q in self.pending.iter_mut() {
            for k in 0..HORIZON {
                let due = q.t.saturating_add((k as u64 + 1) * self.dt);
                if q.done[k] || due > now.saturating_add(half) {
                    continue;
                }
                let Some(y) = q.truth[k] else { continue };
                q.done[k] = true;
                let e = [y[0] - f64::from(q.force[k][0]), y[1] - f64::from(q.force[k][1])];
                let Some((d2, _)) = mahalanobis2(e, q.base[k]) else { continue };
                let miss = if d2 > bound * q.applied[k].exp() { 1.0 } else { 0.0 };
                let s = self.log_scale[k] + self.rate * (miss - miss_rate);
                self.log_scale[k] = s.clamp(-ADAPTATION_LIMIT, ADAPTATION_LIMIT);
                self.updates += 1;
            }
        }
        let horizon = (HORIZON as u64 + 1) * self.dt;
        while self.pending.front().is_some_and(|q| q.t.saturating_add(horizon) < now || q.done.iter().all(|d| *d)) {
            self.pending.pop_front();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pred(cov: f32) -> Prediction {
        Prediction { force: [[0.0, 0.0]; HORIZON], velocity: None, covariance: Some([[cov, 0.0, cov]; HORIZON]) }
    }

    #[test]
    fn a_miss_widens_only_when_its_time_has_come_and_by_the_rule() {
        let mut a = AdaptiveScale::new(0.1, 100, 0.9);
        // Truth 10 N off at every step under Σ = I: d² = 100, a miss at each step.
        let truth = [10.0f32; HORIZON * 2];
        let mut p = pred(1.0);
        a.predicted(0, &mut p, Some(&truth));
        assert_eq!(p.covariance.unwrap()[0][0], 1.0, "the first prediction has the population's scale");
        // At t = 100 only step 0 is due (its truth belongs to t = 100).
        let mut p = pred(1.0);
        a.predicted(100, &mut p, None);
        assert_eq!(a.updates(), 1);
        let want = (0.1f64 * 0.9).exp();
        assert!((a.scale()[0] - want).abs() < 1e-12 && a.scale()[1] == 1.0, "{:?}", a.scale());
        assert!((f64::from(p.covariance.unwrap()[0][0]) - want).abs() < 1e-6);
        // Half a period early is not yet due for step 1 (due at 200): at 149 nothing.
        a.observed(149, [0.0, 0.0]);
        assert_eq!(a.updates(), 1);
        // By t = 1000 all ten steps of the first prediction have been learnt from.
        a.observed(1000, [0.0, 0.0]);
        assert!(a.updates() >= HORIZON as u64);
        assert!(a.scale().iter().all(|s| *s > 1.0));
    }

    #[test]
    fn observed_truths_resolve_the_matching_step_and_hits_narrow() {
        let mut a = AdaptiveScale::new(0.2, 100, 0.9);
        let mut p = pred(4.0);
        a.predicted(1_000, &mut p, None);
        // The truth at 1,300 (off by 10 ns of jitter) is step 2's: a hit (d² = 0).
        a.observed(1_310, [0.0, 0.0]);
        assert_eq!(a.updates(), 1);
        let s = a.scale();
        assert!((s[2] - (-0.2f64 * 0.1).exp()).abs() < 1e-12 && s[0] == 1.0 && s[1] == 1.0, "{s:?}");
        // A truth before the prediction, or past its horizon, resolves nothing.
        a.observed(900, [9.0, 9.0]);
        a.observed(2_200, [9.0, 9.0]);
        assert_eq!(a.updates(), 1);
    }

    #[test]
    fn long_run_miss_rate_is_the_level_whatever_the_stream() {
        // Errors N(0, σ² I) with σ² = 9 under a predicted Σ = I (far too confident),
        // and σ² = 0.09 (far too vague): both streams end near 10 % misses.
        for sigma in [3.0f64, 0.3] {
            let mut a = AdaptiveScale::new(ADAPTATION_RATE, 1, 0.9);
            let mut s = 7u64;
            let mut normal = || {
                let mut u = || {
                    s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                    ((s >> 11) as f64 + 0.5) / (1u64 << 53) as f64
                };
                let (u1, u2) = (u(), u());
                (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
            };
            let (mut misses, mut n) = (0usize, 0usize);
            for t in 0..20_000u64 {
                let truth: Vec<f32> = (0..HORIZON * 2).map(|_| (sigma * normal()) as f32).collect();
                let mut p = pred(1.0);
                a.predicted(t, &mut p, Some(&truth));
                let c = p.covariance.unwrap()[4][0] as f64;
                let d2 = (f64::from(truth[8]).powi(2) + f64::from(truth[9]).powi(2)) / c;
                if t >= 2_000 {
                    n += 1;
                    misses += usize::from(d2 > region_bound(0.9));
                }
            }
            let rate = misses as f64 / n as f64;
            assert!((rate - 0.1).abs() < 0.02, "σ {sigma}: miss rate {rate}");
            let want = sigma * sigma;
            assert!((a.scale()[4] / want).ln().abs() < 0.5, "σ {sigma}: scale {:?}", a.scale());
        }
    }

    #[test]
    fn a_zero_rate_never_adapts_and_bad_truths_are_ignored() {
        let mut a = AdaptiveScale::new(f64::NAN, 1, 0.9);
        let mut p = pred(1.0);
        a.predicted(0, &mut p, Some(&[50.0; HORIZON * 2]));
        a.observed(20, [0.0, 0.0]);
        assert_eq!(a.scale(), [1.0; HORIZON]);
        let mut b = AdaptiveScale::new(1.0, 1, 0.9);
        let mut p = pred(1.0);
        b.predicted(0, &mut p, Some(&[f32::NAN; HORIZON * 2]));
        let mut p = Prediction { covariance: None, ..pred(1.0) };
        b.predicted(20, &mut p, None);
        assert_eq!(b.scale(), [1.0; HORIZON]);
        assert!(p.covariance.is_none());
        // Misses without end: the scale stops at its limit.
        for t in 0..2_000 {
            let mut p = pred(1.0);
            b.predicted(t, &mut p, Some(&[1e3; HORIZON * 2]));
        }
        assert!(b.scale().iter().all(|s| (s.ln() - ADAPTATION_LIMIT).abs() < 1e-9));
    }
}
