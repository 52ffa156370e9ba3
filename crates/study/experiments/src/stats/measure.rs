//! One measure's analysis across conditions: the `stats.json` entry and the policy that fills it.

use std::collections::{BTreeSet, HashMap};
use std::fmt;
use std::marker::PhantomData;

use serde::de::{MapAccess, Visitor};
use serde::ser::SerializeMap;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use super::{
    AnovaResult, RankMethod, RmAnovaResult, ShapiroResult, StatsError, TukeyPair, check_finite, mann_whitney_u, mean_ss,
    min_detectable_effect_anova, min_detectable_effect_paired, one_way_anova, repeated_measures_anova, shapiro_wilk, tukey_hsd,
    wilcoxon_signed_rank,
};

/// Significance level of every decision in [`analyse_measure`].
pub const ALPHA: f64 = 0.05;
/// Power at which [`MeasureStats::min_detectable_effect`] is computed.
pub const POWER: f64 = 0.8;

/// A name → value map that keeps insertion order (conditions in plan order) and serialises
/// as a JSON object.
#[derive(Debug, Clone, PartialEq)]
pub struct NamedMap<V>(pub Vec<(String, V)>);

impl<V> NamedMap<V> {
    /// The value stored under `name`, if any.
    pub fn get(&self, name: &str) -> Option<&V> {
        self.0.iter().find(|(n, _)| n == name).map(|(_, v)| v)
    }
}

impl<V> Default for NamedMap<V> {
    fn default() -> Self {
        Self(Vec::new())
    }
}

impl<V: Serialize> Serialize for NamedMap<V> {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        let mut map = serializer.serialize_map(Some(self.0.len()))?;
        for (k, v) in &self.0 {
            map.serialize_entry(k, v)?;
        }
        map.end()
    }
}

impl<'de, V: Deserialize<'de>> Deserialize<'de> for NamedMap<V> {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        struct MapVisitor<V>(PhantomData<V>);
        impl<'de, V: Deserialize<'de>> Visitor<'de> for MapVisitor<V> {
            type Value = NamedMap<V>;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a map from names to values")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut access: A) -> Result<Self::Value, A::Error> {
                let mut out = Vec::new();
                while let Some((k, v)) = access.next_entry::<String, V>()? {
                    out.push((k, v));
                }
                Ok(NamedMap(out))
            }
        }
        deserializer.deserialize_map(MapVisitor(PhantomData))
    }
}

/// Size, mean and sample standard deviation of one group (`null` where undefined).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Describe {
    /// Number of values.
    pub n: usize,
    /// Mean; `null` for an empty group.
    pub mean: Option<f64>,
    /// Sample standard deviation (n − 1 denominator); `null` for n < 2.
    pub sd: Option<f64>,
}

/// [`Describe`] of `values` (assumed finite).
pub fn describe(values: &[f64]) -> Describe {
    if values.is_empty() {
        return Describe { n: 0, mean: None, sd: None };
    }
    let (mean, ss) = mean_ss(values);
    let sd = (values.len() >= 2).then(|| (ss / (values.len() - 1) as f64).sqrt());
    Describe { n: values.len(), mean: Some(mean), sd }
}

/// One Mann–Whitney pair of [`MeasureStats`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MannWhitneyPair {
    /// First group (its U is reported).
    pub a: String,
    /// Second group.
    pub b: String,
    /// U of `a`.
    pub u: f64,
    /// Two-sided p-value.
    pub p: f64,
    /// Exact or asymptotic.
    pub method: RankMethod,
}

/// One Wilcoxon signed-rank pair of [`MeasureStats`] (differences a − b per subject).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WilcoxonPair {
    /// First group.
    pub a: String,
    /// Second group.
    pub b: String,
    /// min(R⁺, R⁻).
    pub w: f64,
    /// Two-sided p-value.
    pub p: f64,
    /// Exact, exact over sign flips, or asymptotic.
    pub method: RankMethod,
    /// Subjects with a value in both groups.
    pub n_pairs: usize,
}

/// The smallest effects detectable at [`POWER`] and [`ALPHA`] for this cohort.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MinDetectableEffect {
    /// Significance level.
    pub alpha: f64,
    /// Power.
    pub power: f64,
    /// Groups (conditions) in the omnibus test.
    pub k: usize,
    /// Group size used: the smallest group (conservative for unequal sizes).
    pub n_per_group: usize,
    /// Cohen's f for the one-way ANOVA with `k` groups of `n_per_group`.
    pub anova_f: Option<f64>,
    /// Complete subjects, for the paired design.
    pub n_pairs: Option<usize>,
    /// Cohen's d_z of a two-sided paired t-test with `n_pairs`.
    pub paired_dz: Option<f64>,
}

/// Whether Tukey's HSD was run, and why.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TukeyRun {
    /// The omnibus ANOVA had p < [`ALPHA`].
    Performed,
    /// The omnibus ANOVA had p ≥ [`ALPHA`].
    NotSignificant,
    /// No omnibus ANOVA could be computed.
    NoAnova,
    /// The HSD itself failed (see the notes).
    Failed,
}

/// One measure's entry in `stats.json`.
///
/// The keys `measure`, `groups`, `shapiro`, `anova`, `tukey`, `mann_whitney` and
/// `repeated_measures` are the contract; the others are extras. Undefined values are `null`,
/// never NaN.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MeasureStats {
    /// The measure's name.
    pub measure: String,
    /// n, mean, sd per condition, in input order.
    pub groups: NamedMap<Describe>,
    /// Shapiro–Wilk per condition; `null` where it cannot be computed (n < 3, constant).
    pub shapiro: NamedMap<Option<ShapiroResult>>,
    /// One-way between-subjects ANOVA, as the paper reports it.
    pub anova: Option<AnovaResult>,
    /// Tukey HSD pairs, only when the ANOVA has p < [`ALPHA`] (see `tukey_run`).
    pub tukey: Vec<TukeyPair>,
    /// Mann–Whitney U for every pair involving a group that failed (or could not take) the
    /// normality test.
    pub mann_whitney: Vec<MannWhitneyPair>,
    /// Repeated-measures ANOVA over complete subjects, for the within-subject design.
    pub repeated_measures: Option<RmAnovaResult>,
    /// Significance level used for every decision.
    pub alpha: f64,
    /// Whether Tukey's HSD was run.
    pub tukey_run: TukeyRun,
    /// Wilcoxon signed-rank for the same pairs as `mann_whitney`, when the data are paired.
    pub wilcoxon: Vec<WilcoxonPair>,
    /// Smallest detectable effects for this cohort.
    pub min_detectable_effect: Option<MinDetectableEffect>,
    /// What each key holds, in words.
    pub tests_named: NamedMap<String>,
    /// Everything skipped or degenerate, and why.
    pub notes: Vec<String>,
}

/// Normality verdict of one group.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Normality {
    Normal,
    NotNormal,
    Untestable,
}

/// Analyses one measure across conditions.
///
/// `groups` are (condition, values) in plan order. `subjects`, when given, names the subject
/// of every value (`subjects[g][i]` for `groups[g].1[i]`): the design is then within
/// subjects, and a repeated-measures ANOVA (complete subjects only) and Wilcoxon signed-rank
/// tests are added.
///
/// The policy, at [`ALPHA`]: Shapiro–Wilk per group; the one-way ANOVA over the non-empty
/// groups; Tukey HSD only when that ANOVA is significant; for every pair involving a group
/// that fails Shapiro–Wilk, or cannot be tested (n < 3, constant values), Mann–Whitney U
/// (and, when paired, Wilcoxon on the per-subject differences a − b); the smallest effect
/// detectable at [`POWER`] (ANOVA: k groups of the smallest group's n; paired t-test: the
/// complete subjects). A test that cannot be computed becomes `null` (or is left out of a
/// list) with a line in `notes`.
///
/// # Errors
/// Only for malformed input: a non-finite value, duplicate condition names, `subjects`
/// whose shape does not match `groups`, or a subject listed twice in one condition.
///
/// Why it is long: one measure's whole analysis as the paper reports it: descriptives,
/// normality, the omnibus test and its post-hoc tests, and for a within-subjects design
/// the paired ones on complete subjects.
pub fn analyse_measure(
    measure: &str,
    groups: &[(String, Vec<f64>)],
    subjects: Option<&[Vec<String>]>,
) -> Result<MeasureStats, StatsError> {
    validate(groups, subjects)?;
    let mut notes = Vec::new();
    let describe_map = NamedMap(groups.iter().map(|(n, v)| (n.clone(), describe(v))).collect());

    let mut normality = Vec::with_capacity(groups.len());
    let mut shapiro = Vec::with_capacity(groups.len());
    for (name, values) in groups {
        match shapiro_wilk(values) {
            Ok(r) => {
                normality.push(if r.p < ALPHA { Normality::NotNormal } else { Normality::Normal });
                shapiro.push((name.clone(), Some(r)));
            }
            Err(e) => {
                notes.push(format!("shapiro-wilk not computed for '{name}': {e}"));
                normality.push(Normality::Untestable);
                shapiro.push((name.clone(), None));
            }
        }
    }

    let used: Vec<(&str, &[f64])> =
        groups.iter().filter(|(_, v)| !v.is_empty()).map(|(n, v)| (n.as_str(), v.as_slice())).collect();
    if used.len() < groups.len() {
        notes.push(format!("{} empty condition(s) left out of the ANOVA and Tukey HSD", groups.len() - used.len()));
    }
    let anova = match one_way_anova(&used) {
        Ok(a) => Some(a),
        Err(e) => {
            notes.push(format!("one-way anova not computed: {e}"));
            None
        }
    };
    let (tukey, tukey_run) = match anova {
        Some(a) if a.p < ALPHA => match tukey_hsd(&used) {
            Ok(pairs) => (pairs, TukeyRun::Performed),
            Err(e) => {
                notes.push(format!("tukey hsd failed: {e}"));
                (Vec::new(), TukeyRun::Failed)
            }
        },
        Some(a) => {
            notes.push(format!("tukey hsd not run: anova p = {:.4} ≥ {ALPHA}", a.p));
            (Vec::new(), TukeyRun::NotSignificant)
        }
        None => (Vec::new(), TukeyRun::NoAnova),
    };

    // Subject → value, per group, for the paired analyses.
    let by_subject: Option<Vec<HashMap<&str, f64>>> = subjects.map(|subj| {
        subj.iter()
            .zip(groups)
            .map(|(ids, (_, vals))| ids.iter().map(String::as_str).zip(vals.iter().copied()).collect())
            .collect()
    });

    let mut mann_whitney = Vec::new();
    let mut wilcoxon = Vec::new();
    for i in 0..groups.len() {
        for j in (i + 1)..groups.len() {
            if normality[i] == Normality::Normal && normality[j] == Normality::Normal {
                continue;
            }
            let (a, b) = (&groups[i], &groups[j]);
            match mann_whitney_u(&a.1, &b.1) {
                Ok(r) => mann_whitney.push(MannWhitneyPair { a: a.0.clone(), b: b.0.clone(), u: r.u, p: r.p, method: r.method }),
                Err(e) => notes.push(format!("mann-whitney '{}' vs '{}' not computed: {e}", a.0, b.0)),
            }
            if let (Some(maps), Some(subj)) = (&by_subject, subjects) {
                let diffs: Vec<f64> =
                    subj[i].iter().filter_map(|s| Some(maps[i].get(s.as_str())? - maps[j].get(s.as_str())?)).collect();
                match wilcoxon_signed_rank(&diffs) {
                    Ok(r) => wilcoxon.push(WilcoxonPair {
                        a: a.0.clone(),
                        b: b.0.clone(),
                        w: r.w,
                        p: r.p,
                        method: r.method,
                        n_pairs: diffs.len(),
                    }),
                    Err(e) => notes.push(format!("wilcoxon '{}' vs '{}' not computed: {e}", a.0, b.0)),
                }
            }
        }
    }

    let mut repeated_measures = None;
    let mut n_complete = None;
    if let (Some(maps), Some(subj)) = (&by_subject, subjects) {
        let all: BTreeSet<&str> = subj.iter().flatten().map(String::as_str).collect();
        // Complete subjects, in the order they appear in the first condition.
        let complete: Vec<&str> = subj
            .first()
            .map(|first| first.iter().map(String::as_str).filter(|s| maps.iter().all(|m| m.contains_key(s))).collect())
            .unwrap_or_default();
        let dropped = all.len() - complete.len();
        if dropped > 0 {
            notes.push(format!("repeated-measures anova: {dropped} subject(s) without a value in every condition dropped"));
        }
        n_complete = Some(complete.len());
        let rows: Vec<Vec<f64>> = complete.iter().map(|s| maps.iter().filter_map(|m| m.get(s).copied()).collect()).collect();
        match repeated_measures_anova(&rows) {
            Ok(mut r) => {
                r.n_dropped = dropped;
                repeated_measures = Some(r);
            }
            Err(e) => notes.push(format!("repeated-measures anova not computed: {e}")),
        }
    }

    let min_detectable_effect = min_effect(&used, n_complete, &mut notes);
    let tests_named = tests_named(subjects.is_some());
    Ok(MeasureStats {
        measure: measure.to_owned(),
        groups: describe_map,
        shapiro: NamedMap(shapiro),
        anova,
        tukey,
        mann_whitney,
        repeated_measures,
        alpha: ALPHA,
        tukey_run,
        wilcoxon,
        min_detectable_effect,
        tests_named,
        notes,
    })
}

fn validate(groups: &[(String, Vec<f64>)], subjects: Option<&[Vec<String>]>) -> Result<(), StatsError> {
    let mut names = BTreeSet::new();
    for (name, values) in groups {
        if !names.insert(name.as_str()) {
            return Err(StatsError::Design(format!("condition '{name}' given twice")));
        }
        check_finite(&format!("condition '{name}'"), values)?;
    }
    if let Some(subj) = subjects {
        if subj.len() != groups.len() {
            return Err(StatsError::Design(format!("{} subject lists for {} conditions", subj.len(), groups.len())));
        }
        for ((name, values), ids) in groups.iter().zip(subj) {
            if ids.len() != values.len() {
                return Err(StatsError::Design(format!(
                    "condition '{name}': {} subject ids for {} values",
                    ids.len(),
                    values.len()
                )));
            }
            let mut seen = BTreeSet::new();
            if let Some(dup) = ids.iter().find(|s| !seen.insert(s.as_str())) {
                return Err(StatsError::Design(format!("condition '{name}': subject '{dup}' listed twice")));
            }
        }
    }
    Ok(())
}

fn min_effect(used: &[(&str, &[f64])], n_pairs: Option<usize>, notes: &mut Vec<String>) -> Option<MinDetectableEffect> {
    let k = used.len();
    let n_per_group = used.iter().map(|(_, v)| v.len()).min()?;
    let anova_f = match min_detectable_effect_anova(k, n_per_group, ALPHA, POWER) {
        Ok(f) => Some(f),
        Err(e) => {
            notes.push(format!("minimum detectable effect (anova) not computed: {e}"));
            None
        }
    };
    let paired_dz = n_pairs.and_then(|n| match min_detectable_effect_paired(n, ALPHA, POWER) {
        Ok(d) => Some(d),
        Err(e) => {
            notes.push(format!("minimum detectable effect (paired) not computed: {e}"));
            None
        }
    });
    Some(MinDetectableEffect { alpha: ALPHA, power: POWER, k, n_per_group, anova_f, n_pairs, paired_dz })
}

fn tests_named(paired: bool) -> NamedMap<String> {
    let mut t = vec![
        ("shapiro", "Shapiro–Wilk W per condition (Royston 1995, AS R94)".to_owned()),
        (
            "anova",
            if paired {
                "one-way between-subjects ANOVA, as the paper reports it (it treats the within-subject conditions as independent groups; see repeated_measures)"
            } else {
                "one-way between-subjects ANOVA"
            }
            .to_owned(),
        ),
        ("tukey", format!("Tukey HSD (Tukey–Kramer SE), run only when the ANOVA p < {ALPHA}")),
        (
            "mann_whitney",
            format!("two-sided Mann–Whitney U for pairs with a condition that fails Shapiro–Wilk (p < {ALPHA}) or cannot be tested"),
        ),
        ("min_detectable_effect", format!("smallest Cohen's f (ANOVA) and d_z (paired t) with power {POWER} at alpha {ALPHA}")),
    ];
    if paired {
        t.push((
            "repeated_measures",
            "one-way repeated-measures ANOVA over complete subjects, Greenhouse–Geisser corrected p_gg".to_owned(),
        ));
        t.push((
            "wilcoxon",
            "two-sided Wilcoxon signed-rank of per-subject differences a − b, same pairs as mann_whitney".to_owned(),
        ));
    }
    NamedMap(t.into_iter().map(|(k, v)| (k.to_owned(), v)).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn g(name: &str, v: &[f64]) -> (String, Vec<f64>) {
        (name.to_owned(), v.to_vec())
    }

    #[test]
    fn tiny_and_constant_groups_give_nulls_not_nan() {
        let groups = vec![
            g("baseline", &[1.0, 2.0]),
            g("predictor", &[3.0, 3.0, 3.0]),
            g("both", &[]),
            g("buttons", &[2.0, 2.5, 4.0, 1.0]),
        ];
        let s = analyse_measure("m", &groups, None).unwrap();
        assert!(s.shapiro.get("baseline").unwrap().is_none());
        assert!(s.shapiro.get("predictor").unwrap().is_none());
        assert!(s.shapiro.get("both").unwrap().is_none());
        assert_eq!(s.groups.get("both").unwrap().mean, None);
        assert_eq!(s.groups.get("predictor").unwrap().sd, Some(0.0));
        let json = serde_json::to_string(&s).unwrap();
        assert!(!json.contains("NaN"));
        let back: MeasureStats = serde_json::from_str(&json).unwrap();
        assert_eq!(back.groups, s.groups);
        assert_eq!(back.notes, s.notes);
        assert!(!s.notes.is_empty());
    }

    #[test]
    fn all_constant_measure_does_not_fail() {
        let groups = vec![g("a", &[1.0; 4]), g("b", &[1.0; 4])];
        let s = analyse_measure("m", &groups, None).unwrap();
        assert!(s.anova.is_none());
        assert_eq!(s.tukey_run, TukeyRun::NoAnova);
        assert_eq!(s.mann_whitney.len(), 1);
        assert_eq!(s.mann_whitney[0].p, 1.0);
        serde_json::to_string(&s).unwrap();
    }

    #[test]
    fn malformed_input_is_an_error() {
        let groups = vec![g("a", &[1.0, f64::NAN]), g("b", &[1.0])];
        assert!(matches!(analyse_measure("m", &groups, None), Err(StatsError::NonFinite { .. })));
        let groups = vec![g("a", &[1.0]), g("a", &[1.0])];
        assert!(matches!(analyse_measure("m", &groups, None), Err(StatsError::Design(_))));
        let groups = vec![g("a", &[1.0, 2.0]), g("b", &[1.0, 2.0])];
        let subj = vec![vec!["s1".to_owned(), "s2".to_owned()], vec!["s1".to_owned()]];
        assert!(matches!(analyse_measure("m", &groups, Some(&subj)), Err(StatsError::Design(_))));
        let subj = vec![vec!["s1".to_owned(), "s1".to_owned()], vec!["s1".to_owned(), "s2".to_owned()]];
        assert!(matches!(analyse_measure("m", &groups, Some(&subj)), Err(StatsError::Design(_))));
    }

    #[test]
    fn contract_keys_present() {
        let groups = vec![g("a", &[1.0, 2.0, 3.5, 2.2]), g("b", &[4.0, 5.0, 6.1, 5.5]), g("c", &[1.5, 2.5, 2.0, 3.0])];
        let v = serde_json::to_value(analyse_measure("time", &groups, None).unwrap()).unwrap();
        for key in ["measure", "groups", "shapiro", "anova", "tukey", "mann_whitney", "repeated_measures"] {
            assert!(v.get(key).is_some(), "{key}");
        }
        for key in ["n", "mean", "sd"] {
            assert!(v["groups"]["a"].get(key).is_some());
        }
        for key in ["f", "df_between", "df_within", "p", "eta2"] {
            assert!(v["anova"].get(key).is_some());
        }
        for key in ["a", "b", "diff", "p"] {
            assert!(v["tukey"][0].get(key).is_some());
        }
        // Group order follows the input.
        let names: Vec<&String> = v["groups"].as_object().unwrap().keys().collect();
        assert_eq!(names.len(), 3);
    }
}
