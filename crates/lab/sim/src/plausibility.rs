//! Is the simulated volunteer a person? Measures of a run's logged motion and force —
//! the human's body speed and acceleration (from `/pia/human_pose`), contact with
//! solids, the partner distance (to `/pia/robot_pose`), and how smooth the wrist
//! force is (`/wrist_right_ft`): the fraction of its variance below 2 Hz and its mean
//! change per 0.1 s. `pia inspect` reports them for a run and `pia simulate` for a
//! cohort; the tests assert their physical bounds.
//!
//! Everything is computed from the logged samples alone (and the lab's map for
//! contact), so a recording from elsewhere is measured the same way.

use pia_forcemodel::{Map, Vec2};
use serde::{Deserialize, Serialize};

/// One 10 Hz sample of a run's log.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionSample {
    /// Time [s].
    pub t: f64,
    /// The human's centre (motion capture), world frame [m].
    pub human: Vec2,
    /// The robot's base (motion capture), world frame [m].
    pub robot: Vec2,
}

/// One wrist force sample (horizontal components, sensor frame) [N].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceSample {
    /// Time [s].
    pub t: f64,
    /// Horizontal force [N].
    pub force: Vec2,
}

/// The raw measures of one or more runs, pooled by [`RunPlausibility::merge`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RunPlausibility {
    speeds: Vec<f64>,
    accels: Vec<f64>,
    samples: u64,
    contact_samples: u64,
    deep_samples: u64,
    inside_samples: u64,
    contact_s: f64,
    distance_min: f64,
    distance_max: f64,
    force_low: f64,
    force_total: f64,
    force_change_sum: f64,
    force_changes: u64,
    runs: u64,
}

/// A measure that could not be taken is NaN in memory and `null` in JSON.
pub(crate) fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// What `pia inspect` and `pia simulate` print (a measure that could not be taken —
/// no samples — is NaN, `null` in JSON).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlausibilitySummary {
    /// Runs pooled.
    pub runs: u64,
    /// Body speed, 99th percentile [m/s].
    #[serde(deserialize_with = "nan_if_null")]
    pub speed_p99_mps: f64,
    /// Body speed, maximum [m/s].
    #[serde(deserialize_with = "nan_if_null")]
    pub speed_max_mps: f64,
    /// Body acceleration, 99th percentile [m/s²].
    #[serde(deserialize_with = "nan_if_null")]
    pub accel_p99_mps2: f64,
    /// Time the body touched a solid [s].
    #[serde(deserialize_with = "nan_if_null")]
    pub contact_s: f64,
    /// Fraction of samples with the body more than 10 cm inside a solid.
    #[serde(deserialize_with = "nan_if_null")]
    pub deep_fraction: f64,
    /// Samples with the body's centre inside a solid.
    pub centre_inside: u64,
    /// Partner distance (human centre to robot base), smallest [m].
    #[serde(deserialize_with = "nan_if_null")]
    pub partner_min_m: f64,
    /// Partner distance, largest [m].
    #[serde(deserialize_with = "nan_if_null")]
    pub partner_max_m: f64,
    /// Fraction of the wrist force's variance below 2 Hz.
    #[serde(deserialize_with = "nan_if_null")]
    pub force_below_2hz: f64,
    /// Mean change of the wrist force per 0.1 s [N].
    #[serde(deserialize_with = "nan_if_null")]
    pub force_change_n: f64,
}

/// The `q`-quantile (0..1) of `v` by the nearest rank; NaN for an empty slice.
pub fn quantile(v: &[f64], q: f64) -> f64 {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| x.is_finite()).collect();
    if s.is_empty() {
        return f64::NAN;
    }
    s.sort_by(f64::total_cmp);
    let k = ((q.clamp(0.0, 1.0) * s.len() as f64).ceil() as usize).clamp(1, s.len());
    s[k - 1]
}

/// Energy below `cut_hz` and total (mean removed) of a uniformly sampled series, by DFT.
pub(crate) fn spectrum_split(x: &[f64], dt: f64, cut_hz: f64) -> (f64, f64) {
    let n = x.len();
    if n < 4 || dt <= 0.0 {
        return (0.0, 0.0);
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    let y: Vec<f64> = x.iter().map(|v| v - mean).collect();
    // Parseval: over the positive frequencies (each counted twice but Nyquist) the
    // energy is n·Σy² (the mean removed, the zero frequency holds none).
    let total = n as f64 * y.iter().map(|v| v * v).sum::<f64>();
    let mut low = 0.0;
    // Only the bins below the cut are summed; each by rotating a unit phasor (no trig per
    // sample). A bin at the cut itself (k = cut·n·dt, up to the stamps' rounding) counts
    // as above it, so a run measured from its log's stamps splits as from its ticks.
    let last_below = cut_hz * n as f64 * dt - 1e-6;
    for k in (1..=n / 2).take_while(|k| (*k as f64) < last_below) {
        let w = -2.0 * std::f64::consts::PI * k as f64 / n as f64;
        let (step_re, step_im) = (w.cos(), w.sin());
        let (mut c, mut sn) = (1.0f64, 0.0f64);
        let (mut re, mut im) = (0.0, 0.0);
        for v in &y {
            re += v * c;
            im += v * sn;
            (c, sn) = (c * step_re - sn * step_im, c * step_im + sn * step_re);
        }
        low += (re * re + im * im) * if 2 * k == n { 1.0 } else { 2.0 };
    }
    (low, total)
}

impl RunPlausibility {
    /// Measures one run from its 10 Hz motion and force samples (in time order; a
    /// sample out of order or not finite is skipped). `map` gives contact with
    /// solids (none: contact is not measured); `body_radius_m` is the human's disc.
    pub fn measure(motion: &[MotionSample], force: &[ForceSample], map: Option<&Map>, body_radius_m: f64) -> Self {
        let ok = |v: &Vec2| v.x.is_finite() && v.y.is_finite();
        let motion = crate::partnership::in_order(motion, |m| m.t, |m| ok(&m.human) && ok(&m.robot));
        let mut r = RunPlausibility { distance_min: f64::INFINITY, distance_max: 0.0, runs: 1, ..Default::default() };
        let mut vel: Vec<(f64, Vec2)> = Vec::with_capacity(motion.len());
        for w in motion.windows(2) {
            let dt = w[1].t - w[0].t;
            let v = (w[1].human - w[0].human) / dt;
            r.speeds.push(v.norm());
            vel.push(((w[0].t + w[1].t) / 2.0, v));
        }
        for w in vel.windows(2) {
            r.accels.push(((w[1].1 - w[0].1) / (w[1].0 - w[0].0)).norm());
        }
        for (i, m) in motion.iter().enumerate() {
            r.samples += 1;
            let d = (m.human - m.robot).norm();
            r.distance_min = r.distance_min.min(d);
            r.distance_max = r.distance_max.max(d);
            if let Some(map) = map {
                let clear = map.distance_to_solid(&m.human);
                if clear < body_radius_m {
                    r.contact_samples += 1;
                    let dt = motion.get(i + 1).map_or(0.1, |n| (n.t - m.t).min(0.5));
                    r.contact_s += dt;
                }
                if clear < body_radius_m - 0.10 {
                    r.deep_samples += 1;
                }
                if clear <= 0.0 {
                    r.inside_samples += 1;
                }
            }
        }
        let force = crate::partnership::in_order(force, |f| f.t, |f| ok(&f.force));
        for w in force.windows(2) {
            r.force_change_sum += (w[1].force - w[0].force).norm();
            r.force_changes += 1;
        }
        if force.len() >= 4 {
            let dt = (force[force.len() - 1].t - force[0].t) / (force.len() - 1) as f64;
            for c in 0..2 {
                let x: Vec<f64> = force.iter().map(|f| f.force[c]).collect();
                let (l, t) = spectrum_split(&x, dt, 2.0);
                r.force_low += l;
                r.force_total += t;
            }
        }
        r
    }

    /// Pools another run's measures into these.
    pub fn merge(&mut self, o: &RunPlausibility) {
        if o.runs == 0 {
            return;
        }
        if self.runs == 0 {
            *self = o.clone();
            return;
        }
        self.speeds.extend_from_slice(&o.speeds);
        self.accels.extend_from_slice(&o.accels);
        self.samples += o.samples;
        self.contact_samples += o.contact_samples;
        self.deep_samples += o.deep_samples;
        self.inside_samples += o.inside_samples;
        self.contact_s += o.contact_s;
        self.distance_min = self.distance_min.min(o.distance_min);
        self.distance_max = self.distance_max.max(o.distance_max);
        self.force_low += o.force_low;
        self.force_total += o.force_total;
        self.force_change_sum += o.force_change_sum;
        self.force_changes += o.force_changes;
        self.runs += o.runs;
    }

    /// The summary of the pooled runs.
    pub fn summary(&self) -> PlausibilitySummary {
        PlausibilitySummary {
            runs: self.runs,
            speed_p99_mps: quantile(&self.speeds, 0.99),
            speed_max_mps: self.speeds.iter().copied().fold(f64::NAN, f64::max),
            accel_p99_mps2: quantile(&self.accels, 0.99),
            contact_s: self.contact_s,
            deep_fraction: if self.samples > 0 { self.deep_samples as f64 / self.samples as f64 } else { f64::NAN },
            centre_inside: self.inside_samples,
            partner_min_m: if self.samples > 0 { self.distance_min } else { f64::NAN },
            partner_max_m: if self.samples > 0 { self.distance_max } else { f64::NAN },
            force_below_2hz: if self.force_total > 0.0 { self.force_low / self.force_total } else { f64::NAN },
            force_change_n: if self.force_changes > 0 { self.force_change_sum / self.force_changes as f64 } else { f64::NAN },
        }
    }
}

impl PlausibilitySummary {
    /// The summary as lines of text.
    pub fn render(&self) -> String {
        format!(
            "human speed      p99 {:.2} m/s, max {:.2} m/s\n\
             human accel      p99 {:.2} m/s²\n\
             contact          {:.1} s touching solids, {:.2} % of samples >10 cm inside, {} with the centre inside\n\
             partner distance {:.2}–{:.2} m\n\
             wrist force      {:.1} % of variance below 2 Hz, mean change {:.2} N per 0.1 s\n",
            self.speed_p99_mps,
            self.speed_max_mps,
            self.accel_p99_mps2,
            self.contact_s,
            100.0 * self.deep_fraction,
            self.centre_inside,
            self.partner_min_m,
            self.partner_max_m,
            100.0 * self.force_below_2hz,
            self.force_change_n,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_summary_without_samples_reads_back_from_json() {
        let s = RunPlausibility::measure(&[], &[], None, 0.22).summary();
        assert!(s.speed_p99_mps.is_nan() && s.force_below_2hz.is_nan());
        let text = serde_json::to_string(&s).unwrap();
        assert!(text.contains("null"), "{text}");
        let back: PlausibilitySummary = serde_json::from_str(&text).unwrap();
        assert!(back.speed_p99_mps.is_nan());
        assert_eq!(back.runs, 1);
    }

    #[test]
    fn a_sine_below_and_above_2_hz() {
        let dt = 0.1;
        let slow: Vec<f64> = (0..200).map(|i| (2.0 * std::f64::consts::PI * 0.5 * i as f64 * dt).sin()).collect();
        let fast: Vec<f64> = (0..200).map(|i| (2.0 * std::f64::consts::PI * 3.0 * i as f64 * dt).sin()).collect();
        let (l, t) = spectrum_split(&slow, dt, 2.0);
        assert!(l / t > 0.99, "{}", l / t);
        let (l, t) = spectrum_split(&fast, dt, 2.0);
        assert!(l / t < 0.01, "{}", l / t);
    }

    #[test]
    fn walking_in_a_line_at_one_metre_per_second() {
        let motion: Vec<MotionSample> = (0..50)
            .map(|i| {
                let t = i as f64 * 0.1;
                MotionSample { t, human: Vec2::new(t, 1.0), robot: Vec2::new(t, 0.0) }
            })
            .collect();
        let force: Vec<ForceSample> = (0..50)
            .map(|i| ForceSample { t: i as f64 * 0.1, force: Vec2::new(if i % 2 == 0 { 1.0 } else { -1.0 }, 0.0) })
            .collect();
        let r = RunPlausibility::measure(&motion, &force, None, 0.22).summary();
        assert!((r.speed_p99_mps - 1.0).abs() < 1e-9 && (r.speed_max_mps - 1.0).abs() < 1e-9);
        assert!(r.accel_p99_mps2.abs() < 1e-9);
        assert!((r.partner_min_m - 1.0).abs() < 1e-12 && (r.partner_max_m - 1.0).abs() < 1e-12);
        // ±1 N alternating: 2 N change each step, all of it at 5 Hz.
        assert!((r.force_change_n - 2.0).abs() < 1e-12);
        assert!(r.force_below_2hz < 1e-9);
    }

    #[test]
    fn contact_is_counted_from_the_map_and_bad_samples_are_skipped() {
        let map = Map::from_toml_str("[map]\nwidth_m = 10.0\nheight_m = 10.0\nwalls = [[0.0, 5.0, 10.0, 5.0]]\n").unwrap();
        let mut motion = vec![
            MotionSample { t: 0.0, human: Vec2::new(1.0, 4.9), robot: Vec2::new(1.0, 3.0) },
            MotionSample { t: 0.1, human: Vec2::new(1.0, 5.0), robot: Vec2::new(1.0, 3.0) },
            MotionSample { t: 0.2, human: Vec2::new(1.0, 3.0), robot: Vec2::new(1.0, 2.0) },
        ];
        motion.push(MotionSample { t: f64::NAN, human: Vec2::new(1.0, 1.0), robot: Vec2::zeros() });
        motion.push(MotionSample { t: 0.1, human: Vec2::new(9.0, 9.0), robot: Vec2::zeros() });
        let r = RunPlausibility::measure(&motion, &[], Some(&map), 0.22);
        let s = r.summary();
        assert_eq!(s.centre_inside, 1);
        assert!((s.deep_fraction - 2.0 / 3.0).abs() < 1e-12);
        assert!((s.contact_s - 0.2).abs() < 1e-9);
        assert!(s.force_change_n.is_nan());
        let mut pooled = r.clone();
        pooled.merge(&r);
        assert_eq!(pooled.summary().runs, 2);
        assert_eq!(pooled.summary().centre_inside, 2);
    }
}
