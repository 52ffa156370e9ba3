//! The studentized range distribution and Tukey's HSD (Tukey–Kramer for unequal n).

use serde::{Deserialize, Serialize};

use super::{StatsError, brent, check_finite, mean_ss, norm_cdf, quad::integrate};

/// Absolute accuracy aimed at by the range integrals.
const TOL: f64 = 1e-13;

/// Density of the standard normal.
fn phi(z: f64) -> f64 {
    (-0.5 * z * z).exp() / (2.0 * std::f64::consts::PI).sqrt()
}

/// Distribution of the range of k standard normals: P(R ≤ w) = k ∫ φ(z) [Φ(z) − Φ(z − w)]^(k−1) dz,
/// returned as (cdf, sf) with the sf integrated directly where the cdf is near 1.
fn range_cdf_sf(w: f64, k: f64) -> (f64, f64) {
    if w <= 0.0 {
        return (0.0, 1.0);
    }
    // φ(z) < 1e-20 outside ±9.5; the integrand is smooth, a few panels suffice.
    let cdf = integrate(|z| phi(z) * (norm_cdf(z) - norm_cdf(z - w)).max(0.0).powf(k - 1.0), -9.5, 9.5, 8, TOL, 400);
    let cdf = (k * cdf).clamp(0.0, 1.0);
    (cdf, 1.0 - cdf)
}

/// Log density of s = √(χ²_ν/ν).
fn ln_s_density(s: f64, nu: f64) -> f64 {
    if s <= 0.0 {
        return f64::NEG_INFINITY;
    }
    let half = nu / 2.0;
    half * nu.ln() - statrs::function::gamma::ln_gamma(half) - (half - 1.0) * std::f64::consts::LN_2 + (nu - 1.0) * s.ln()
        - half * s * s
}

/// Interval of s outside which the density of s is below e^−50 of its mode.
fn s_support(nu: f64) -> (f64, f64) {
    let mode = if nu > 1.0 { ((nu - 1.0) / nu).sqrt() } else { 0.0 };
    let peak = ln_s_density(mode.max(1e-12), nu);
    let cut = peak - 50.0;
    let width = 1.0 / (2.0 * nu).sqrt().max(1.0);
    let mut hi = mode + width;
    while ln_s_density(hi, nu) > cut {
        hi += width;
    }
    let mut lo = mode;
    while lo > 0.0 && ln_s_density(lo, nu) > cut {
        lo = (lo - width).max(0.0);
    }
    (lo, hi)
}

fn check_args(q: f64, k: f64, df: f64) -> Result<(), StatsError> {
    if q.is_nan() || k.is_nan() || k < 2.0 || !k.is_finite() || df.is_nan() || df <= 0.0 {
        return Err(StatsError::InvalidArgument(format!(
            "studentized range needs q real, k ≥ 2, df > 0; got q={q}, k={k}, df={df}"
        )));
    }
    Ok(())
}

/// (cdf, sf) of the studentized range.
fn range_q(q: f64, k: f64, df: f64) -> (f64, f64) {
    if q <= 0.0 {
        return (0.0, 1.0);
    }
    if q.is_infinite() {
        return (1.0, 0.0);
    }
    if df.is_infinite() || df > 1e7 {
        return range_cdf_sf(q, k);
    }
    let (lo, hi) = s_support(df);
    let sf = integrate(|s| ln_s_density(s, df).exp() * range_cdf_sf(q * s, k).1, lo, hi, 12, TOL, 600).clamp(0.0, 1.0);
    (1.0 - sf, sf)
}

/// CDF of the studentized range distribution Q(k, df) at `q` (`scipy.stats.studentized_range.cdf`).
///
/// Computed by nested adaptive Gauss–Kronrod quadrature of
/// P(Q ≤ q) = ∫₀^∞ f_ν(s) P(R_k ≤ q s) ds, with f_ν the density of √(χ²_ν/ν); `df = ∞`
/// gives the range of k standard normals. Absolute accuracy about 1e-12.
///
/// # Errors
/// [`StatsError::InvalidArgument`] for k < 2, df ≤ 0 or NaN q.
pub fn studentized_range_cdf(q: f64, k: f64, df: f64) -> Result<f64, StatsError> {
    check_args(q, k, df)?;
    Ok(range_q(q, k, df).0)
}

/// Upper tail P(Q > q) of the studentized range distribution (the Tukey p-value).
///
/// # Errors
/// As [`studentized_range_cdf`].
pub fn studentized_range_sf(q: f64, k: f64, df: f64) -> Result<f64, StatsError> {
    check_args(q, k, df)?;
    Ok(range_q(q, k, df).1)
}

/// Quantile of the studentized range: the q with P(Q ≤ q) = `prob`.
///
/// # Errors
/// As [`studentized_range_cdf`], plus `prob` outside (0, 1).
pub fn studentized_range_ppf(prob: f64, k: f64, df: f64) -> Result<f64, StatsError> {
    check_args(1.0, k, df)?;
    if !(prob > 0.0 && prob < 1.0) {
        return Err(StatsError::InvalidArgument(format!("quantile needs 0 < prob < 1, got {prob}")));
    }
    let mut hi = 4.0;
    while range_q(hi, k, df).0 < prob {
        hi *= 2.0;
        if hi > 1e6 {
            return Err(StatsError::Numerical("studentized range quantile out of range".to_owned()));
        }
    }
    brent(|q| range_q(q, k, df).0 - prob, 0.0, hi, 1e-11)
}

/// One pair of [`tukey_hsd`]; `a`, `b`, `diff`, `p` are the `stats.json` contract.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TukeyPair {
    /// First group.
    pub a: String,
    /// Second group.
    pub b: String,
    /// mean(a) − mean(b).
    pub diff: f64,
    /// Adjusted p-value, P(Q > |diff| / SE).
    pub p: f64,
    /// Lower end of the 95 % simultaneous confidence interval of `diff`.
    pub ci_low: f64,
    /// Upper end of the 95 % simultaneous confidence interval of `diff`.
    pub ci_high: f64,
}

/// Tukey's honestly significant difference test for all pairs of groups, in input order
/// (a before b), as `scipy.stats.tukey_hsd`.
///
/// Uses the pooled within-group variance (MSE on N − k df) and the Tukey–Kramer standard
/// error SE = √(MSE/2 · (1/nₐ + 1/n_b)); p = P(Q(k, N − k) > |diff|/SE). The 95 %
/// intervals are diff ± q₀.₉₅ · SE.
///
/// # Errors
/// As [`super::one_way_anova`] (fewer than two groups, empty groups, N − k < 1, non-finite
/// values, zero within-group variance).
pub fn tukey_hsd(groups: &[(&str, &[f64])]) -> Result<Vec<TukeyPair>, StatsError> {
    const WHAT: &str = "tukey hsd";
    if groups.len() < 2 {
        return Err(StatsError::TooFew { what: format!("{WHAT}: groups"), need: 2, got: groups.len() });
    }
    let mut stats = Vec::with_capacity(groups.len());
    let mut n_total = 0usize;
    let mut ss_within = 0.0;
    for (name, values) in groups {
        if values.is_empty() {
            return Err(StatsError::TooFew { what: format!("{WHAT}: group '{name}'"), need: 1, got: 0 });
        }
        check_finite(&format!("{WHAT}: group '{name}'"), values)?;
        let (m, ss) = mean_ss(values);
        ss_within += ss;
        n_total += values.len();
        stats.push((m, values.len() as f64));
    }
    let k = groups.len();
    if n_total <= k {
        return Err(StatsError::TooFew { what: format!("{WHAT}: observations (N − k ≥ 1)"), need: k + 1, got: n_total });
    }
    if ss_within <= 0.0 {
        return Err(StatsError::NoVariability { what: WHAT.to_owned() });
    }
    let df = (n_total - k) as f64;
    let mse = ss_within / df;
    let kf = k as f64;
    let q_crit = studentized_range_ppf(0.95, kf, df)?;
    let mut pairs = Vec::with_capacity(k * (k - 1) / 2);
    for i in 0..k {
        for j in (i + 1)..k {
            let diff = stats[i].0 - stats[j].0;
            let se = (mse / 2.0 * (1.0 / stats[i].1 + 1.0 / stats[j].1)).sqrt();
            let p = range_q(diff.abs() / se, kf, df).1;
            pairs.push(TukeyPair {
                a: groups[i].0.to_owned(),
                b: groups[j].0.to_owned(),
                diff,
                p,
                ci_low: diff - q_crit * se,
                ci_high: diff + q_crit * se,
            });
        }
    }
    Ok(pairs)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn k2_infinite_df_is_normal_difference() {
        // Range of two standard normals = |Z1 − Z2| ~ √2 |Z|: P(R ≤ w) = 2Φ(w/√2) − 1.
        let w = 1.7;
        let p = studentized_range_cdf(w, 2.0, f64::INFINITY).unwrap();
        let expect = 2.0 * norm_cdf(w / std::f64::consts::SQRT_2) - 1.0;
        assert!((p - expect).abs() < 1e-12, "{p} vs {expect}");
    }

    #[test]
    fn k2_finite_df_is_t() {
        // Q(2, ν) = √2 |t_ν|: P(Q ≤ q) = 1 − 2 P(t_ν > q/√2); t₄ tail in closed form.
        let q: f64 = 3.0;
        let t = q / std::f64::consts::SQRT_2;
        // For ν = 4: P(T > t) = 1/2 − (t/(2√(4+t²)))·(1 + 2/(4+t²)).
        let tail = 0.5 - t / (2.0 * (4.0 + t * t).sqrt()) * (1.0 + 2.0 / (4.0 + t * t));
        let p = studentized_range_cdf(q, 2.0, 4.0).unwrap();
        assert!((p - (1.0 - 2.0 * tail)).abs() < 1e-11, "{p}");
        let ppf = studentized_range_ppf(p, 2.0, 4.0).unwrap();
        assert!((ppf - q).abs() < 1e-8);
    }

    #[test]
    fn errors() {
        assert!(studentized_range_cdf(1.0, 1.0, 5.0).is_err());
        assert!(studentized_range_cdf(1.0, 3.0, 0.0).is_err());
        assert!(studentized_range_cdf(f64::NAN, 3.0, 5.0).is_err());
        assert!(studentized_range_ppf(1.0, 3.0, 5.0).is_err());
        let a = [1.0, 2.0];
        assert!(tukey_hsd(&[("a", &a[..])]).is_err());
        let c = [1.0, 1.0];
        assert!(matches!(tukey_hsd(&[("a", &c[..]), ("b", &c[..])]), Err(StatsError::NoVariability { .. })));
    }
}
