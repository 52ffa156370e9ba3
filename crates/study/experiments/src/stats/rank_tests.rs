//! Rank tests: Mann–Whitney U (independent samples) and Wilcoxon signed-rank (paired).

use serde::{Deserialize, Serialize};

use super::{StatsError, check_finite, norm_sf, rank_average};

/// How a rank test's p-value was computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RankMethod {
    /// Exact null distribution of the statistic (no ties, no zeros).
    Exact,
    /// Exact distribution over all 2ⁿ sign flips of the tied / zero-containing ranks
    /// (scipy's permutation test, deterministic for n ≤ 13).
    ExactPermutation,
    /// Normal approximation (tie-corrected variance; continuity correction for Mann–Whitney only).
    Asymptotic,
}

/// Result of [`mann_whitney_u`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MannWhitneyResult {
    /// U of the first sample: R₁ − n₁(n₁ + 1)/2 (scipy's `statistic`).
    pub u: f64,
    /// Two-sided p-value.
    pub p: f64,
    /// How `p` was computed.
    pub method: RankMethod,
}

/// Two-sided Mann–Whitney U test of `a` against `b`, as `scipy.stats.mannwhitneyu` with its
/// defaults (`method='auto'`, `use_continuity=True`).
///
/// Exact when at least one sample has at most 8 values and there are no ties (p = 2 P(U ≥
/// max(U₁, U₂)), capped at 1); otherwise the normal approximation with the tie-corrected
/// variance and a continuity correction of 0.5. When every value is tied the variance is 0
/// and p = 1.
///
/// # Errors
/// An empty sample or a non-finite value.
pub fn mann_whitney_u(a: &[f64], b: &[f64]) -> Result<MannWhitneyResult, StatsError> {
    const WHAT: &str = "mann-whitney u";
    for (name, s) in [("a", a), ("b", b)] {
        if s.is_empty() {
            return Err(StatsError::TooFew { what: format!("{WHAT}: sample {name}"), need: 1, got: 0 });
        }
        check_finite(&format!("{WHAT}: sample {name}"), s)?;
    }
    let (n1, n2) = (a.len(), b.len());
    let all: Vec<f64> = a.iter().chain(b).copied().collect();
    let (ranks, ties) = rank_average(&all);
    let r1: f64 = ranks[..n1].iter().sum();
    let (n1f, n2f) = (n1 as f64, n2 as f64);
    let u1 = r1 - n1f * (n1f + 1.0) / 2.0;
    let u2 = n1f * n2f - u1;
    let u = u1.max(u2);
    let has_ties = ties.iter().any(|&t| t > 1);
    let exact = (n1 <= 8 || n2 <= 8) && !has_ties;
    let p = if exact {
        // P(U ≥ u) = P(U ≤ n1 n2 − u) by symmetry; u is an integer without ties.
        let pmf = mwu_pmf(n1.min(n2), n1.max(n2));
        let upto = (n1f * n2f - u).round() as usize;
        2.0 * pmf.iter().take(upto + 1).sum::<f64>()
    } else {
        let n = n1f + n2f;
        let tie_term: f64 = ties.iter().map(|&t| (t as f64).powi(3) - t as f64).sum();
        let s = (n1f * n2f / 12.0 * ((n + 1.0) - tie_term / (n * (n - 1.0)))).sqrt();
        if s > 0.0 { 2.0 * norm_sf((u - n1f * n2f / 2.0 - 0.5) / s) } else { 2.0 }
    };
    Ok(MannWhitneyResult { u: u1, p: p.clamp(0.0, 1.0), method: if exact { RankMethod::Exact } else { RankMethod::Asymptotic } })
}

/// Null distribution of U for sample sizes m ≤ n: the coefficients of the Gaussian binomial
/// [m + n choose m]_q = ∏ᵢ (1 − q^(n+i)) / (1 − q^i), normalised.
fn mwu_pmf(m: usize, n: usize) -> Vec<f64> {
    let len = m * n + 1;
    let mut c = vec![0.0; len];
    c[0] = 1.0;
    for i in 1..=m {
        // Multiply by (1 − q^(n+i)), from the top so the old coefficients are read.
        let s = n + i;
        for u in (s..len).rev() {
            c[u] -= c[u - s];
        }
        // Divide by (1 − q^i): b[u] = a[u] + b[u − i].
        for u in i..len {
            c[u] += c[u - i];
        }
    }
    let total: f64 = c.iter().sum();
    c.iter().map(|v| v / total).collect()
}

/// Result of [`wilcoxon_signed_rank`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WilcoxonResult {
    /// min(R⁺, R⁻) (scipy's two-sided `statistic`).
    pub w: f64,
    /// Two-sided p-value.
    pub p: f64,
    /// How `p` was computed.
    pub method: RankMethod,
    /// Non-zero differences used (zeros are dropped, `zero_method='wilcox'`).
    pub n_nonzero: usize,
}

/// Two-sided Wilcoxon signed-rank test of paired differences `d` (= x − y), as
/// `scipy.stats.wilcoxon(d)` with its defaults (`zero_method='wilcox'`, `correction=False`,
/// `method='auto'`).
///
/// Zeros are dropped and the rest ranked by |d| (average ranks for ties). The method follows
/// scipy's `auto`: with n ≤ 50 (counting zeros) and neither ties nor zeros, the exact
/// distribution of R⁺, p = 2 min(P(R⁺ ≤ r), P(R⁺ ≥ r)); with ties or zeros and n ≤ 13, the
/// exact sign-flip distribution of the tied ranks (scipy's deterministic permutation test);
/// otherwise the normal approximation with tie-corrected variance and no continuity
/// correction.
///
/// # Errors
/// An empty input, a non-finite value, or [`StatsError::NoVariability`] when every
/// difference is zero (scipy returns NaN).
pub fn wilcoxon_signed_rank(d: &[f64]) -> Result<WilcoxonResult, StatsError> {
    const WHAT: &str = "wilcoxon signed-rank";
    if d.is_empty() {
        return Err(StatsError::TooFew { what: WHAT.to_owned(), need: 1, got: 0 });
    }
    check_finite(WHAT, d)?;
    let nonzero: Vec<f64> = d.iter().copied().filter(|&v| v != 0.0).collect();
    if nonzero.is_empty() {
        return Err(StatsError::NoVariability { what: format!("{WHAT}: all differences are zero") });
    }
    let n_zero = d.len() - nonzero.len();
    let abs: Vec<f64> = nonzero.iter().map(|v| v.abs()).collect();
    let (ranks, ties) = rank_average(&abs);
    // fold from +0.0: an empty float sum is −0.0.
    let r_plus = nonzero.iter().zip(&ranks).filter(|(v, _)| **v > 0.0).fold(0.0, |acc, (_, r)| acc + r);
    let r_minus = nonzero.iter().zip(&ranks).filter(|(v, _)| **v < 0.0).fold(0.0, |acc, (_, r)| acc + r);
    let n = nonzero.len();
    let has_ties = ties.iter().any(|&t| t > 1);
    let method = if d.len() > 50 {
        RankMethod::Asymptotic
    } else if !has_ties && n_zero == 0 {
        RankMethod::Exact
    } else if d.len() <= 13 {
        RankMethod::ExactPermutation
    } else {
        RankMethod::Asymptotic
    };
    let p = match method {
        RankMethod::Exact | RankMethod::ExactPermutation => {
            // Ranks are multiples of 1/2: work with doubled ranks as integers.
            let doubled: Vec<usize> = ranks.iter().map(|r| (2.0 * r).round() as usize).collect();
            let pmf = signed_rank_pmf(&doubled);
            let obs = (2.0 * r_plus).round() as usize;
            let lower: f64 = pmf.iter().take(obs + 1).sum();
            let upper: f64 = pmf.iter().skip(obs).sum();
            2.0 * lower.min(upper)
        }
        RankMethod::Asymptotic => {
            let nf = n as f64;
            let mean = nf * (nf + 1.0) / 4.0;
            let tie_term: f64 = ties.iter().map(|&t| (t as f64).powi(3) - t as f64).sum();
            let se = ((nf * (nf + 1.0) * (2.0 * nf + 1.0) - tie_term / 2.0) / 24.0).sqrt();
            2.0 * norm_sf(((r_plus - mean) / se).abs())
        }
    };
    Ok(WilcoxonResult { w: r_plus.min(r_minus), p: p.clamp(0.0, 1.0), method, n_nonzero: n })
}

/// Distribution of Σ sᵢ wᵢ over independent fair sᵢ ∈ {0, 1} (subset sums of the weights).
fn signed_rank_pmf(weights: &[usize]) -> Vec<f64> {
    let total: usize = weights.iter().sum();
    let mut c = vec![0.0; total + 1];
    c[0] = 1.0;
    let mut reach = 0;
    for &w in weights {
        reach += w;
        for s in (w..=reach).rev() {
            c[s] = 0.5 * c[s] + 0.5 * c[s - w];
        }
        for v in c.iter_mut().take(w.min(reach + 1)) {
            *v *= 0.5;
        }
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mwu_pmf_small_case() {
        // m = n = 2: U ∈ {0..4} with counts 1,1,2,1,1 over C(4,2) = 6.
        let p = mwu_pmf(2, 2);
        let expect = [1.0, 1.0, 2.0, 1.0, 1.0].map(|c| c / 6.0);
        for (a, b) in p.iter().zip(expect) {
            assert!((a - b).abs() < 1e-15);
        }
    }

    #[test]
    fn signed_rank_pmf_n3() {
        // Ranks 1, 2, 3: sums 0,1,2,3,3,4,5,6 → pmf 1,1,1,2,1,1,1 / 8.
        let p = signed_rank_pmf(&[1, 2, 3]);
        let expect = [1.0, 1.0, 1.0, 2.0, 1.0, 1.0, 1.0].map(|c| c / 8.0);
        assert_eq!(p.len(), 7);
        for (a, b) in p.iter().zip(expect) {
            assert!((a - b).abs() < 1e-15);
        }
    }

    #[test]
    fn errors() {
        assert!(matches!(mann_whitney_u(&[], &[1.0]), Err(StatsError::TooFew { .. })));
        assert!(matches!(mann_whitney_u(&[1.0], &[f64::INFINITY]), Err(StatsError::NonFinite { .. })));
        assert!(matches!(wilcoxon_signed_rank(&[]), Err(StatsError::TooFew { .. })));
        assert!(matches!(wilcoxon_signed_rank(&[0.0, 0.0]), Err(StatsError::NoVariability { .. })));
        assert!(matches!(wilcoxon_signed_rank(&[1.0, f64::NAN]), Err(StatsError::NonFinite { index: 1, .. })));
    }

    #[test]
    fn one_sided_signs_give_positive_zero() {
        let r = wilcoxon_signed_rank(&[1.0, 2.0, 3.0]).unwrap();
        assert!(r.w == 0.0 && r.w.is_sign_positive());
        assert_eq!(r.p, 0.25);
    }

    #[test]
    fn all_tied_mwu_gives_one() {
        let r = mann_whitney_u(&[2.0; 10], &[2.0; 10]).unwrap();
        assert_eq!(r.p, 1.0);
        assert_eq!(r.u, 50.0);
    }
}
