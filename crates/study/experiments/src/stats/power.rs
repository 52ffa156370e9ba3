//! Power of the omnibus ANOVA and of the paired t-test, and the smallest effects they detect.

use super::{StatsError, brent, f_sf};

/// P(F > x) for the central F, as a function of x for root finding.
fn f_isf(alpha: f64, df1: f64, df2: f64) -> Result<f64, StatsError> {
    let mut hi = 10.0;
    while f_sf(hi, df1, df2)? > alpha {
        hi *= 4.0;
        if hi > 1e12 {
            return Err(StatsError::Numerical("F critical value out of range".to_owned()));
        }
    }
    let mut err = None;
    let root = brent(
        |x| match f_sf(x, df1, df2) {
            Ok(p) => p - alpha,
            Err(e) => {
                err = Some(e);
                f64::NAN
            }
        },
        0.0,
        hi,
        1e-13,
    );
    match err {
        Some(e) => Err(e),
        None => root,
    }
}

/// CDF of the noncentral F distribution F'(df1, df2, λ) at `x`, by the Poisson mixture
/// Σⱼ Pois(j; λ/2) I_y(df1/2 + j, df2/2), y = df1 x / (df1 x + df2), summed over all j whose
/// Poisson weight exceeds 1e-17 around the mode.
///
/// # Errors
/// [`StatsError::InvalidArgument`] for df ≤ 0, λ < 0 or non-finite inputs.
pub fn noncentral_f_cdf(x: f64, df1: f64, df2: f64, lambda: f64) -> Result<f64, StatsError> {
    if !(df1 > 0.0 && df2 > 0.0 && lambda >= 0.0 && lambda.is_finite() && df1.is_finite() && df2.is_finite()) || x.is_nan() {
        return Err(StatsError::InvalidArgument(format!("noncentral F needs df > 0, λ ≥ 0; got ({df1}, {df2}, {lambda})")));
    }
    if x <= 0.0 {
        return Ok(0.0);
    }
    if x.is_infinite() {
        return Ok(1.0);
    }
    let y = df1 * x / (df1 * x + df2);
    let mu = lambda / 2.0;
    let spread = 12.0 * mu.sqrt() + 40.0;
    let j_lo = (mu - spread).max(0.0).floor() as usize;
    let j_hi = (mu + spread).ceil() as usize;
    let mut sum = 0.0;
    for j in j_lo..=j_hi {
        let jf = j as f64;
        let ln_w = if mu > 0.0 {
            -mu + jf * mu.ln() - statrs::function::gamma::ln_gamma(jf + 1.0)
        } else if j == 0 {
            0.0
        } else {
            break;
        };
        let w = ln_w.exp();
        if w < 1e-17 && jf > mu {
            break;
        }
        if w < 1e-300 {
            continue;
        }
        let ib = statrs::function::beta::checked_beta_reg(df1 / 2.0 + jf, df2 / 2.0, y)?;
        sum += w * ib;
    }
    Ok(sum.clamp(0.0, 1.0))
}

fn check_alpha_power(alpha: f64, power: f64) -> Result<(), StatsError> {
    if !(alpha > 0.0 && alpha < 1.0 && power > alpha && power < 1.0) {
        return Err(StatsError::InvalidArgument(format!("need 0 < alpha < power < 1, got alpha={alpha}, power={power}")));
    }
    Ok(())
}

/// Power of the one-way ANOVA F test with `k` groups of `n_per_group` for Cohen's f:
/// P(F'(k − 1, N − k, λ = f² N) > F_crit(α)), N = k n (statsmodels `FTestAnovaPower`).
///
/// # Errors
/// k < 2, N − k < 1, f < 0, or alpha outside (0, 1).
pub fn anova_power(f: f64, k: usize, n_per_group: usize, alpha: f64) -> Result<f64, StatsError> {
    if k < 2 {
        return Err(StatsError::TooFew { what: "anova power: groups".to_owned(), need: 2, got: k });
    }
    let n_total = k * n_per_group;
    if n_total <= k {
        return Err(StatsError::TooFew { what: "anova power: observations".to_owned(), need: k + 1, got: n_total });
    }
    if !(alpha > 0.0 && alpha < 1.0 && f >= 0.0) {
        return Err(StatsError::InvalidArgument(format!("anova power: alpha={alpha}, f={f}")));
    }
    let (df1, df2) = ((k - 1) as f64, (n_total - k) as f64);
    let crit = f_isf(alpha, df1, df2)?;
    Ok(1.0 - noncentral_f_cdf(crit, df1, df2, f * f * n_total as f64)?)
}

/// Power of the two-sided paired (one-sample) t-test with `n_pairs` for Cohen's d_z:
/// P(|t'(n − 1, d_z √n)| > t_crit(α/2)), evaluated exactly as P(F'(1, n − 1, n d_z²) > t_crit²)
/// (statsmodels `TTestPower`).
///
/// # Errors
/// n < 2, d_z < 0, or alpha outside (0, 1).
pub fn paired_t_power(dz: f64, n_pairs: usize, alpha: f64) -> Result<f64, StatsError> {
    if n_pairs < 2 {
        return Err(StatsError::TooFew { what: "paired t power: pairs".to_owned(), need: 2, got: n_pairs });
    }
    if !(alpha > 0.0 && alpha < 1.0 && dz >= 0.0) {
        return Err(StatsError::InvalidArgument(format!("paired t power: alpha={alpha}, dz={dz}")));
    }
    let df2 = (n_pairs - 1) as f64;
    let crit = f_isf(alpha, 1.0, df2)?;
    Ok(1.0 - noncentral_f_cdf(crit, 1.0, df2, dz * dz * n_pairs as f64)?)
}

/// Solves `power(effect) = target` for the effect, power increasing in the effect.
fn solve_effect(mut power: impl FnMut(f64) -> Result<f64, StatsError>, target: f64) -> Result<f64, StatsError> {
    let mut hi = 1.0;
    while power(hi)? < target {
        hi *= 2.0;
        if hi > 1e4 {
            return Err(StatsError::Numerical("effect size for the requested power out of range".to_owned()));
        }
    }
    let mut err = None;
    let root = brent(
        |e| match power(e) {
            Ok(p) => p - target,
            Err(x) => {
                err = Some(x);
                f64::NAN
            }
        },
        0.0,
        hi,
        1e-12,
    );
    match err {
        Some(e) => Err(e),
        None => root,
    }
}

/// Smallest Cohen's f the one-way ANOVA detects with probability `power` at level `alpha`,
/// with `k` groups of `n_per_group` (statsmodels `FTestAnovaPower().solve_power(nobs = k n)`).
///
/// # Errors
/// As [`anova_power`], plus power outside (alpha, 1).
pub fn min_detectable_effect_anova(k: usize, n_per_group: usize, alpha: f64, power: f64) -> Result<f64, StatsError> {
    check_alpha_power(alpha, power)?;
    anova_power(0.0, k, n_per_group, alpha)?;
    solve_effect(|f| anova_power(f, k, n_per_group, alpha), power)
}

/// Smallest Cohen's d_z the two-sided paired t-test detects with probability `power` at
/// level `alpha` with `n_pairs` (statsmodels `TTestPower().solve_power`).
///
/// # Errors
/// As [`paired_t_power`], plus power outside (alpha, 1).
pub fn min_detectable_effect_paired(n_pairs: usize, alpha: f64, power: f64) -> Result<f64, StatsError> {
    check_alpha_power(alpha, power)?;
    paired_t_power(0.0, n_pairs, alpha)?;
    solve_effect(|d| paired_t_power(d, n_pairs, alpha), power)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zero_effect_has_power_alpha() {
        assert!((anova_power(0.0, 4, 10, 0.05).unwrap() - 0.05).abs() < 1e-10);
        assert!((paired_t_power(0.0, 12, 0.05).unwrap() - 0.05).abs() < 1e-10);
    }

    #[test]
    fn central_limit_of_noncentral_f() {
        let c = noncentral_f_cdf(2.5, 3.0, 20.0, 0.0).unwrap();
        assert!((c - (1.0 - f_sf(2.5, 3.0, 20.0).unwrap())).abs() < 1e-14);
    }

    #[test]
    fn errors() {
        assert!(anova_power(0.3, 1, 10, 0.05).is_err());
        assert!(anova_power(0.3, 3, 1, 0.05).is_err());
        assert!(paired_t_power(0.3, 1, 0.05).is_err());
        assert!(min_detectable_effect_paired(10, 0.05, 0.01).is_err());
        assert!(noncentral_f_cdf(1.0, 0.0, 3.0, 1.0).is_err());
    }
}
