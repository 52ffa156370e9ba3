//! Statistics for the A/B comparison of conditions, one measure at a time.
//!
//! The tests follow scipy 1.17 / statsmodels 0.15 (the reference implementations the
//! committed reference values in `tests/reference/` were computed with):
//!
//! | function | test | reference |
//! |---|---|---|
//! | [`shapiro_wilk`] | Shapiro–Wilk W, Royston (1995) AS R94 | `scipy.stats.shapiro` |
//! | [`one_way_anova`] | one-way between-subjects ANOVA (as the paper reports it) | `scipy.stats.f_oneway` |
//! | [`repeated_measures_anova`] | one-way within-subjects ANOVA with Greenhouse–Geisser ε | `statsmodels AnovaRM`, numpy |
//! | [`tukey_hsd`] | Tukey–Kramer HSD over the studentized range | `scipy.stats.tukey_hsd` |
//! | [`studentized_range_cdf`], [`studentized_range_sf`] | studentized range distribution | `scipy.stats.studentized_range` |
//! | [`mann_whitney_u`] | Mann–Whitney U, two-sided | `scipy.stats.mannwhitneyu` |
//! | [`wilcoxon_signed_rank`] | Wilcoxon signed-rank, two-sided | `scipy.stats.wilcoxon` |
//! | [`min_detectable_effect_anova`], [`min_detectable_effect_paired`] | smallest effect at a given power | statsmodels `FTestAnovaPower`, `TTestPower` |
//!
//! [`analyse_measure`] applies the analysis policy to one measure and returns a
//! [`MeasureStats`], one entry of `stats.json`.
//!
//! ```
//! use pia_experiments::stats::{one_way_anova, tukey_hsd};
//! let a = [4.1, 5.0, 4.7, 5.3];
//! let b = [6.2, 5.9, 6.8, 6.1];
//! let c = [4.9, 5.2, 5.8, 5.0];
//! let groups = [("a", &a[..]), ("b", &b[..]), ("c", &c[..])];
//! let anova = one_way_anova(&groups)?;
//! assert!(anova.p < 0.05);
//! let pairs = tukey_hsd(&groups)?;
//! assert_eq!(pairs.len(), 3);
//! # Ok::<(), pia_experiments::stats::StatsError>(())
//! ```

mod anova;
mod measure;
mod power;
mod quad;
mod rank_tests;
mod shapiro;
mod tukey;

pub use anova::{AnovaResult, RmAnovaResult, one_way_anova, repeated_measures_anova};
pub use measure::{
    ALPHA, Describe, MannWhitneyPair, MeasureStats, MinDetectableEffect, NamedMap, POWER, TukeyRun, WilcoxonPair,
    analyse_measure, describe,
};
pub use power::{anova_power, min_detectable_effect_anova, min_detectable_effect_paired, noncentral_f_cdf, paired_t_power};
pub use rank_tests::{MannWhitneyResult, RankMethod, WilcoxonResult, mann_whitney_u, wilcoxon_signed_rank};
pub use shapiro::{ShapiroResult, shapiro_wilk};
pub use tukey::{TukeyPair, studentized_range_cdf, studentized_range_ppf, studentized_range_sf, tukey_hsd};

/// Why a statistic could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StatsError {
    /// A sample (or the number of groups) is smaller than the test needs.
    #[error("{what}: needs at least {need}, got {got}")]
    TooFew {
        /// Which sample or test.
        what: String,
        /// The minimum the test needs.
        need: usize,
        /// What was given.
        got: usize,
    },
    /// A sample is larger than the method supports (Shapiro–Wilk: 5000).
    #[error("{what}: supports at most {max} values, got {got}")]
    TooMany {
        /// Which sample or test.
        what: String,
        /// The maximum the method supports.
        max: usize,
        /// What was given.
        got: usize,
    },
    /// A value is NaN or infinite.
    #[error("{what}: value {index} is not finite")]
    NonFinite {
        /// Which sample.
        what: String,
        /// Index of the first bad value.
        index: usize,
    },
    /// All values are equal (or, for ANOVA/Tukey, there is no variance within groups), so the
    /// statistic is undefined.
    #[error("{what}: no variability (all values equal)")]
    NoVariability {
        /// Which sample or test.
        what: String,
    },
    /// An argument is outside its domain (for example a negative degree of freedom).
    #[error("invalid argument: {0}")]
    InvalidArgument(String),
    /// The within-subject design is malformed (length mismatch, duplicated subject).
    #[error("design: {0}")]
    Design(String),
    /// A numerical routine did not converge.
    #[error("numerical failure: {0}")]
    Numerical(String),
    /// The regularised incomplete beta function refused its arguments.
    #[error("incomplete beta function")]
    Beta(#[from] statrs::function::beta::BetaFuncError),
}

/// Checks that every value is finite.
pub(crate) fn check_finite(what: &str, values: &[f64]) -> Result<(), StatsError> {
    match values.iter().position(|v| !v.is_finite()) {
        Some(index) => Err(StatsError::NonFinite { what: what.to_owned(), index }),
        None => Ok(()),
    }
}

/// Standard normal lower tail Φ(z).
pub(crate) fn norm_cdf(z: f64) -> f64 {
    0.5 * libm::erfc(-z / std::f64::consts::SQRT_2)
}

/// Standard normal upper tail 1 − Φ(z), accurate in the far tail.
pub(crate) fn norm_sf(z: f64) -> f64 {
    0.5 * libm::erfc(z / std::f64::consts::SQRT_2)
}

/// Standard normal quantile Φ⁻¹(p) for 0 < p < 1: statrs's estimate polished by two Newton
/// steps on the accurate Φ.
pub(crate) fn norm_ppf(p: f64) -> f64 {
    let mut x = -std::f64::consts::SQRT_2 * statrs::function::erf::erfc_inv(2.0 * p);
    for _ in 0..2 {
        let density = (-0.5 * x * x).exp() / (2.0 * std::f64::consts::PI).sqrt();
        if !x.is_finite() || density <= 0.0 {
            break;
        }
        // Work on the smaller tail for precision.
        let err = if x < 0.0 { norm_cdf(x) - p } else { (1.0 - p) - norm_sf(x) };
        x -= err / density;
    }
    x
}

/// Upper tail of the central F distribution, P(F > f).
/// P(F(df1, df2) > f): the F distribution's survival function.
pub fn f_sf(f: f64, df1: f64, df2: f64) -> Result<f64, StatsError> {
    if !(df1 > 0.0 && df2 > 0.0) {
        return Err(StatsError::InvalidArgument(format!("F distribution needs positive df, got ({df1}, {df2})")));
    }
    if f.is_nan() {
        return Err(StatsError::InvalidArgument("F statistic is NaN".to_owned()));
    }
    if f <= 0.0 {
        return Ok(1.0);
    }
    if f.is_infinite() {
        return Ok(0.0);
    }
    let x = df2 / (df2 + df1 * f);
    Ok(statrs::function::beta::checked_beta_reg(df2 / 2.0, df1 / 2.0, x)?)
}

/// Mean and sum of squared deviations (two-pass).
pub(crate) fn mean_ss(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let ss = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>();
    (mean, ss)
}

/// Average ranks (1-based, ties get the mean rank) and the sizes of the tie groups.
pub(crate) fn rank_average(values: &[f64]) -> (Vec<f64>, Vec<usize>) {
    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_by(|&i, &j| values[i].total_cmp(&values[j]));
    let mut ranks = vec![0.0; values.len()];
    let mut ties = Vec::new();
    let mut start = 0;
    while start < order.len() {
        let mut end = start + 1;
        while end < order.len() && values[order[end]] == values[order[start]] {
            end += 1;
        }
        // Positions start..end (0-based) share the mean of ranks start+1..=end.
        let rank = (start + 1 + end) as f64 / 2.0;
        for &i in &order[start..end] {
            ranks[i] = rank;
        }
        ties.push(end - start);
        start = end;
    }
    (ranks, ties)
}

/// Brent–Dekker root of `f` on `[lo, hi]` (signs must differ), to `tol` in x.
pub(crate) fn brent(mut f: impl FnMut(f64) -> f64, lo: f64, hi: f64, tol: f64) -> Result<f64, StatsError> {
    let (mut a, mut b) = (lo, hi);
    let (mut fa, mut fb) = (f(a), f(b));
    if fa.is_nan() || fb.is_nan() || fa * fb > 0.0 {
        return Err(StatsError::Numerical(format!("root not bracketed in [{lo}, {hi}]")));
    }
    if fa == 0.0 {
        return Ok(a);
    }
    if fb == 0.0 {
        return Ok(b);
    }
    let (mut c, mut fc) = (a, fa);
    let mut d = b - a;
    let mut e = d;
    for _ in 0..200 {
        if fb * fc > 0.0 {
            c = a;
            fc = fa;
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            a = b;
            b = c;
            c = a;
            fa = fb;
            fb = fc;
            fc = fa;
        }
        let tol1 = 2.0 * f64::EPSILON * b.abs() + 0.5 * tol;
        let xm = 0.5 * (c - b);
        if xm.abs() <= tol1 || fb == 0.0 {
            return Ok(b);
        }
        if e.abs() >= tol1 && fa.abs() > fb.abs() {
            let s = fb / fa;
            let (mut p, mut q);
            if a == c {
                p = 2.0 * xm * s;
                q = 1.0 - s;
            } else {
                let qq = fa / fc;
                let r = fb / fc;
                p = s * (2.0 * xm * qq * (qq - r) - (b - a) * (r - 1.0));
                q = (qq - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if p > 0.0 {
                q = -q;
            }
            p = p.abs();
            if 2.0 * p < (3.0 * xm * q - (tol1 * q).abs()).min((e * q).abs()) {
                e = d;
                d = p / q;
            } else {
                d = xm;
                e = d;
            }
        } else {
            d = xm;
            e = d;
        }
        a = b;
        fa = fb;
        b += if d.abs() > tol1 { d } else { tol1.copysign(xm) };
        fb = f(b);
        if fb.is_nan() {
            return Err(StatsError::Numerical("function returned NaN during root finding".to_owned()));
        }
    }
    Err(StatsError::Numerical("root finding did not converge".to_owned()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranks_with_ties() {
        let (r, t) = rank_average(&[3.0, 1.0, 3.0, 2.0, 3.0]);
        assert_eq!(r, vec![4.0, 1.0, 4.0, 2.0, 4.0]);
        assert_eq!(t, vec![1, 1, 3]);
    }

    #[test]
    fn brent_finds_sqrt2() {
        let r = brent(|x| x * x - 2.0, 0.0, 2.0, 1e-14).unwrap();
        assert!((r - 2f64.sqrt()).abs() < 1e-13);
        assert!(brent(|x| x * x + 1.0, 0.0, 2.0, 1e-14).is_err());
    }

    #[test]
    fn normal_helpers() {
        assert!((norm_cdf(1.96) - 0.975_002_104_851_779_5).abs() < 1e-15);
        assert!((norm_ppf(0.975) - 1.959_963_984_540_054).abs() < 1e-14);
        assert!((norm_sf(8.0) - 6.220_960_574_271_74e-16).abs() < 1e-28);
    }

    #[test]
    fn f_sf_matches_known_value() {
        // P(F(2, 10) > 3) = (1 + 2·3/10)^-5 = 1.6^-5 exactly.
        let p = f_sf(3.0, 2.0, 10.0).unwrap();
        assert!((p - 1.6f64.powi(-5)).abs() < 1e-15, "{p}");
        assert!(f_sf(1.0, 0.0, 3.0).is_err());
    }
}
