//! Shapiro–Wilk W test of normality: Royston (1995), Algorithm AS R94, as in
//! `scipy.stats.shapiro` and R's `shapiro.test` (double precision, no censoring).

use serde::{Deserialize, Serialize};

use super::{StatsError, check_finite, norm_ppf, norm_sf};

/// Result of [`shapiro_wilk`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ShapiroResult {
    /// The W statistic, in (0, 1].
    pub w: f64,
    /// P-value under normality (Royston's approximation; exact for n = 3).
    pub p: f64,
}

/// Largest sample the approximation is validated for.
const MAX_N: usize = 5000;

/// Polynomial `c[0] + c[1] x + c[2] x² + …` (AS 181.2 `poly`).
fn poly(c: &[f64], x: f64) -> f64 {
    c.iter().rev().fold(0.0, |acc, &ci| acc * x + ci)
}

/// Shapiro–Wilk test of normality of `x` (any order).
///
/// Follows AS R94 exactly (coefficients from Royston's polynomial approximations; the
/// W statistic computed as 1 − W to keep precision near 1; the p-value exact for n = 3,
/// from the n ≤ 11 and n ≥ 12 normalising transforms otherwise).
///
/// # Errors
/// [`StatsError::TooFew`] for n < 3, [`StatsError::TooMany`] for n > 5000,
/// [`StatsError::NonFinite`] for NaN/∞, [`StatsError::NoVariability`] when all values are
/// equal (scipy only warns and returns W = 1, p = 1 there; W is undefined).
pub fn shapiro_wilk(x: &[f64]) -> Result<ShapiroResult, StatsError> {
    const WHAT: &str = "shapiro-wilk";
    let n = x.len();
    if n < 3 {
        return Err(StatsError::TooFew { what: WHAT.to_owned(), need: 3, got: n });
    }
    if n > MAX_N {
        return Err(StatsError::TooMany { what: WHAT.to_owned(), max: MAX_N, got: n });
    }
    check_finite(WHAT, x)?;
    let mut sorted = x.to_vec();
    sorted.sort_by(f64::total_cmp);
    let range = sorted[n - 1] - sorted[0];
    if range <= 0.0 {
        return Err(StatsError::NoVariability { what: WHAT.to_owned() });
    }
    // Centre on the median before scaling, as scipy does (gh-15777); W is invariant.
    let centre = sorted[n / 2];
    let y: Vec<f64> = sorted.iter().map(|v| (v - centre) / range).collect();

    let coeffs = coefficients(n);
    // Full antisymmetric coefficient vector: a_full[i] = −a[i] (lower half), a_full[n−1−i] = a[i].
    let half = n / 2;
    let mut a_full = vec![0.0; n];
    for (i, &ai) in coeffs.iter().enumerate().take(half) {
        a_full[i] = -ai;
        a_full[n - 1 - i] = ai;
    }
    let nf = n as f64;
    let sa = a_full.iter().sum::<f64>() / nf;
    let sx = y.iter().sum::<f64>() / nf;
    let (mut ssa, mut ssx, mut sax) = (0.0, 0.0, 0.0);
    for (&ai, &yi) in a_full.iter().zip(&y) {
        let asa = ai - sa;
        let xsx = yi - sx;
        ssa += asa * asa;
        ssx += xsx * xsx;
        sax += asa * xsx;
    }
    let ssassx = (ssa * ssx).sqrt();
    // w1 = 1 − W, computed as (1 − r)(1 + r) to avoid rounding for W near 1.
    let w1 = (ssassx - sax) * (ssassx + sax) / (ssa * ssx);
    let w = 1.0 - w1;
    Ok(ShapiroResult { w, p: p_value(n, w, w1) })
}

/// The first ⌊n/2⌋ coefficients aᵢ (positive, for the largest order statistics).
fn coefficients(n: usize) -> Vec<f64> {
    const C1: [f64; 6] = [0.0, 0.221157, -0.147981, -2.07119, 4.434685, -2.706056];
    const C2: [f64; 6] = [0.0, 0.042981, -0.293762, -1.752461, 5.682633, -3.582633];
    let half = n / 2;
    if n == 3 {
        return vec![std::f64::consts::FRAC_1_SQRT_2];
    }
    let an25 = n as f64 + 0.25;
    // m[i] = Φ⁻¹((i + 1 − 0.375)/(n + 0.25)), negative for the lower half.
    let m: Vec<f64> = (0..half).map(|i| norm_ppf((i as f64 + 1.0 - 0.375) / an25)).collect();
    let summ2 = 2.0 * m.iter().map(|v| v * v).sum::<f64>();
    let ssumm2 = summ2.sqrt();
    let rsn = 1.0 / (n as f64).sqrt();
    let a1 = poly(&C1, rsn) - m[0] / ssumm2;
    let mut a = vec![0.0; half];
    let (first, fac) = if n > 5 {
        let a2 = -m[1] / ssumm2 + poly(&C2, rsn);
        let fac = ((summ2 - 2.0 * m[0] * m[0] - 2.0 * m[1] * m[1]) / (1.0 - 2.0 * a1 * a1 - 2.0 * a2 * a2)).sqrt();
        a[1] = a2;
        (2, fac)
    } else {
        let fac = ((summ2 - 2.0 * m[0] * m[0]) / (1.0 - 2.0 * a1 * a1)).sqrt();
        (1, fac)
    };
    a[0] = a1;
    for i in first..half {
        a[i] = -m[i] / fac;
    }
    a
}

/// Royston's p-value for W (`w1` = 1 − W).
fn p_value(n: usize, w: f64, w1: f64) -> f64 {
    const G: [f64; 2] = [-2.273, 0.459];
    const C3: [f64; 4] = [0.544, -0.39978, 0.025054, -6.714e-4];
    const C4: [f64; 4] = [1.3822, -0.77857, 0.062767, -0.0020322];
    const C5: [f64; 4] = [-1.5861, -0.31082, -0.083751, 0.0038915];
    const C6: [f64; 3] = [-0.4803, -0.082676, 0.0030302];
    if n == 3 {
        // Exact: P = (6/π)(asin √W − asin √(3/4)).
        const PI6: f64 = 6.0 / std::f64::consts::PI;
        const STQR: f64 = std::f64::consts::FRAC_PI_3;
        return (PI6 * (w.sqrt().asin() - STQR)).clamp(0.0, 1.0);
    }
    let an = n as f64;
    let mut y = w1.ln();
    let (m, s) = if n <= 11 {
        let gamma = poly(&G, an);
        if y >= gamma {
            return 1e-99;
        }
        y = -(gamma - y).ln();
        (poly(&C3, an), poly(&C4, an).exp())
    } else {
        let xx = an.ln();
        (poly(&C5, xx), poly(&C6, xx).exp())
    };
    norm_sf((y - m) / s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors() {
        assert!(matches!(shapiro_wilk(&[1.0, 2.0]), Err(StatsError::TooFew { need: 3, got: 2, .. })));
        assert!(matches!(shapiro_wilk(&[1.0, f64::NAN, 2.0]), Err(StatsError::NonFinite { index: 1, .. })));
        assert!(matches!(shapiro_wilk(&[2.0; 5]), Err(StatsError::NoVariability { .. })));
        assert!(matches!(shapiro_wilk(&vec![0.5; 5001]), Err(StatsError::TooMany { .. })));
    }

    #[test]
    fn n3_is_exact_and_bounded() {
        // Equally spaced triple: W = 1, p = 1.
        let r = shapiro_wilk(&[1.0, 2.0, 3.0]).unwrap();
        assert!((r.w - 1.0).abs() < 1e-12 && (r.p - 1.0).abs() < 1e-9);
        // Most extreme triple: W → 0.75, p → 0.
        let r = shapiro_wilk(&[0.0, 0.0, 1.0]).unwrap();
        assert!((r.w - 0.75).abs() < 1e-9 && r.p < 1e-6);
    }

    #[test]
    fn location_scale_invariant() {
        let x = [2.1, 3.4, 1.9, 5.6, 4.4, 3.3, 2.8, 3.9];
        let y: Vec<f64> = x.iter().map(|v| 1000.0 + 3.0 * v).collect();
        let (a, b) = (shapiro_wilk(&x).unwrap(), shapiro_wilk(&y).unwrap());
        assert!((a.w - b.w).abs() < 1e-12 && (a.p - b.p).abs() < 1e-10);
    }
}
