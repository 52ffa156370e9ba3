//! One-way ANOVA, between subjects (as the paper reports it) and within subjects.

use serde::{Deserialize, Serialize};

use super::{StatsError, check_finite, f_sf, mean_ss};

/// Result of [`one_way_anova`]; the field names are the `stats.json` contract.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AnovaResult {
    /// F = MS_between / MS_within.
    pub f: f64,
    /// k − 1.
    pub df_between: f64,
    /// N − k.
    pub df_within: f64,
    /// P(F(df_between, df_within) > f).
    pub p: f64,
    /// η² = SS_between / SS_total.
    pub eta2: f64,
}

/// One-way between-subjects ANOVA over named groups (`scipy.stats.f_oneway`, plus η²).
///
/// # Errors
/// Fewer than two groups, an empty group, N − k < 1, non-finite values
/// ([`StatsError::TooFew`], [`StatsError::NonFinite`]); [`StatsError::NoVariability`] when
/// the within-group sum of squares is zero (scipy returns F = ∞ or NaN there).
pub fn one_way_anova(groups: &[(&str, &[f64])]) -> Result<AnovaResult, StatsError> {
    const WHAT: &str = "one-way anova";
    if groups.len() < 2 {
        return Err(StatsError::TooFew { what: format!("{WHAT}: groups"), need: 2, got: groups.len() });
    }
    let mut n_total = 0usize;
    for (name, values) in groups {
        if values.is_empty() {
            return Err(StatsError::TooFew { what: format!("{WHAT}: group '{name}'"), need: 1, got: 0 });
        }
        check_finite(&format!("{WHAT}: group '{name}'"), values)?;
        n_total += values.len();
    }
    let k = groups.len();
    if n_total <= k {
        return Err(StatsError::TooFew { what: format!("{WHAT}: observations (N − k ≥ 1)"), need: k + 1, got: n_total });
    }
    let all: Vec<f64> = groups.iter().flat_map(|(_, v)| v.iter().copied()).collect();
    let (grand, ss_total) = mean_ss(&all);
    let mut ss_between = 0.0;
    let mut ss_within = 0.0;
    for (_, values) in groups {
        let (m, ss) = mean_ss(values);
        ss_between += values.len() as f64 * (m - grand).powi(2);
        ss_within += ss;
    }
    if ss_within <= 0.0 || ss_total <= 0.0 {
        return Err(StatsError::NoVariability { what: WHAT.to_owned() });
    }
    let df_between = (k - 1) as f64;
    let df_within = (n_total - k) as f64;
    let f = (ss_between / df_between) / (ss_within / df_within);
    let p = f_sf(f, df_between, df_within)?;
    Ok(AnovaResult { f, df_between, df_within, p, eta2: ss_between / ss_total })
}

/// Result of [`repeated_measures_anova`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RmAnovaResult {
    /// F = MS_conditions / MS_error.
    pub f: f64,
    /// k − 1.
    pub df_conditions: f64,
    /// (n − 1)(k − 1).
    pub df_error: f64,
    /// Uncorrected p-value (sphericity assumed).
    pub p: f64,
    /// Partial η² = SS_conditions / (SS_conditions + SS_error).
    pub partial_eta2: f64,
    /// Greenhouse–Geisser ε, in [1/(k − 1), 1] (1 for k = 2).
    pub gg_epsilon: f64,
    /// P-value with both df multiplied by ε (Greenhouse–Geisser correction).
    pub p_gg: f64,
    /// Subjects used (complete cases).
    pub n_subjects: usize,
    /// Subjects dropped because they lacked a value in some condition (set by the caller
    /// that assembled the matrix; 0 from [`repeated_measures_anova`] itself).
    pub n_dropped: usize,
}

/// One-way repeated-measures ANOVA on a subjects × conditions matrix (`rows[i][j]` is
/// subject i in condition j; every row must be complete).
///
/// SS_total splits into conditions, subjects and error; F = MS_cond / MS_error on
/// (k − 1, (n − 1)(k − 1)) df. The Greenhouse–Geisser ε is computed from the double-centred
/// sample covariance matrix of the conditions, ε = tr(S*)² / ((k − 1) Σ S*ᵢⱼ²).
///
/// # Errors
/// Fewer than 2 subjects or 2 conditions, ragged rows, non-finite values, or no residual
/// variance ([`StatsError::NoVariability`]).
pub fn repeated_measures_anova(rows: &[Vec<f64>]) -> Result<RmAnovaResult, StatsError> {
    const WHAT: &str = "repeated-measures anova";
    let n = rows.len();
    if n < 2 {
        return Err(StatsError::TooFew { what: format!("{WHAT}: subjects"), need: 2, got: n });
    }
    let k = rows[0].len();
    if k < 2 {
        return Err(StatsError::TooFew { what: format!("{WHAT}: conditions"), need: 2, got: k });
    }
    for (i, row) in rows.iter().enumerate() {
        if row.len() != k {
            return Err(StatsError::Design(format!("{WHAT}: subject {i} has {} values, expected {k}", row.len())));
        }
        check_finite(&format!("{WHAT}: subject {i}"), row)?;
    }
    let (nf, kf) = (n as f64, k as f64);
    let all: Vec<f64> = rows.iter().flatten().copied().collect();
    let (grand, ss_total) = mean_ss(&all);
    let cond_means: Vec<f64> = (0..k).map(|j| rows.iter().map(|r| r[j]).sum::<f64>() / nf).collect();
    let ss_cond = nf * cond_means.iter().map(|m| (m - grand).powi(2)).sum::<f64>();
    // Residual computed directly (not by subtraction) for precision.
    let mut ss_error = 0.0;
    for r in rows {
        let sm = r.iter().sum::<f64>() / kf;
        for (j, &v) in r.iter().enumerate() {
            ss_error += (v - sm - cond_means[j] + grand).powi(2);
        }
    }
    if ss_error <= f64::EPSILON * ss_total.max(f64::MIN_POSITIVE) * 16.0 {
        return Err(StatsError::NoVariability { what: format!("{WHAT}: residual") });
    }
    let df_c = kf - 1.0;
    let df_e = (nf - 1.0) * (kf - 1.0);
    let f = (ss_cond / df_c) / (ss_error / df_e);
    let p = f_sf(f, df_c, df_e)?;

    // Greenhouse–Geisser ε from the double-centred covariance matrix.
    let mut cov = vec![vec![0.0; k]; k];
    for (a, row) in cov.iter_mut().enumerate() {
        for (b, cell) in row.iter_mut().enumerate() {
            *cell = rows.iter().map(|r| (r[a] - cond_means[a]) * (r[b] - cond_means[b])).sum::<f64>() / (nf - 1.0);
        }
    }
    let row_means: Vec<f64> = cov.iter().map(|r| r.iter().sum::<f64>() / kf).collect();
    let total_mean = row_means.iter().sum::<f64>() / kf;
    let mut trace = 0.0;
    let mut sum_sq = 0.0;
    for a in 0..k {
        for b in 0..k {
            let c = cov[a][b] - row_means[a] - row_means[b] + total_mean;
            if a == b {
                trace += c;
            }
            sum_sq += c * c;
        }
    }
    let gg = if k == 2 || sum_sq <= 0.0 { 1.0 } else { (trace * trace / (df_c * sum_sq)).clamp(1.0 / df_c, 1.0) };
    let p_gg = f_sf(f, gg * df_c, gg * df_e)?;
    Ok(RmAnovaResult {
        f,
        df_conditions: df_c,
        df_error: df_e,
        p,
        partial_eta2: ss_cond / (ss_cond + ss_error),
        gg_epsilon: gg,
        p_gg,
        n_subjects: n,
        n_dropped: 0,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn anova_errors() {
        let a = [1.0, 2.0];
        let e: [f64; 0] = [];
        assert!(matches!(one_way_anova(&[("a", &a[..])]), Err(StatsError::TooFew { .. })));
        assert!(matches!(one_way_anova(&[("a", &a[..]), ("b", &e[..])]), Err(StatsError::TooFew { .. })));
        let nan = [1.0, f64::NAN];
        assert!(matches!(one_way_anova(&[("a", &a[..]), ("b", &nan[..])]), Err(StatsError::NonFinite { index: 1, .. })));
        let c1 = [1.0, 1.0];
        let c2 = [2.0, 2.0];
        assert!(matches!(one_way_anova(&[("a", &c1[..]), ("b", &c2[..])]), Err(StatsError::NoVariability { .. })));
        let one = [1.0];
        assert!(matches!(one_way_anova(&[("a", &one[..]), ("b", &one[..])]), Err(StatsError::TooFew { .. })));
    }

    #[test]
    fn anova_two_groups_is_t_squared() {
        // Two groups: F equals the pooled t statistic squared.
        let a = [1.0, 2.0, 3.0, 4.0];
        let b = [3.0, 4.0, 5.0, 6.0];
        let r = one_way_anova(&[("a", &a[..]), ("b", &b[..])]).unwrap();
        // t = 2 / sqrt(5/3 * (1/4 + 1/4)) → t² = 4.8.
        assert!((r.f - 4.8).abs() < 1e-12);
        assert_eq!((r.df_between, r.df_within), (1.0, 6.0));
    }

    #[test]
    fn rm_errors() {
        assert!(matches!(repeated_measures_anova(&[vec![1.0, 2.0]]), Err(StatsError::TooFew { .. })));
        assert!(matches!(repeated_measures_anova(&[vec![1.0, 2.0], vec![1.0]]), Err(StatsError::Design(_))));
        assert!(matches!(repeated_measures_anova(&[vec![1.0], vec![1.0]]), Err(StatsError::TooFew { .. })));
        // Purely additive data: no residual.
        assert!(matches!(
            repeated_measures_anova(&[vec![1.0, 2.0, 3.0], vec![2.0, 3.0, 4.0]]),
            Err(StatsError::NoVariability { .. })
        ));
    }
}
