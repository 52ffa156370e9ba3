#!/usr/bin/env python3
"""Reference values for pia-experiments' statistics (tests/stats_reference.rs).

Provenance only: CI does not run this. Regenerate with
    pip install scipy statsmodels pingouin
    python3 experiments/tests/reference/make_reference.py
which rewrites reference.json beside this file. The datasets are fixed below (the random
ones come from a seeded generator and are rounded to 3 decimals, then stored in the JSON, so
the Rust side reads exactly the data scipy saw).
"""
import json
import pathlib
import platform

import numpy as np
import pandas as pd
import pingouin
import scipy
import statsmodels
from scipy import optimize, stats
from statsmodels.stats.anova import AnovaRM
from statsmodels.stats.power import FTestAnovaPower, TTestPower

rng = np.random.default_rng(20240611)


def r3(a):
    return [round(float(v), 3) for v in a]


# ---------------------------------------------------------------- datasets
independent = {
    # unequal sizes, continuous
    "unequal": {
        "baseline": r3(rng.normal(10.0, 2.0, 8)),
        "predictor": r3(rng.normal(12.5, 2.0, 10)),
        "buttons": r3(rng.normal(11.0, 2.5, 9)),
    },
    # Likert-like integers: many ties
    "ties": {
        "baseline": [3, 4, 4, 5, 3, 4, 2, 4, 5, 3],
        "predictor": [5, 5, 4, 6, 5, 4, 5, 6, 5, 4],
        "buttons": [4, 4, 3, 5, 4, 5, 4, 3, 4, 4],
        "both": [6, 5, 6, 7, 5, 6, 6, 5, 7, 6],
    },
    # tiny groups, n = 3
    "tiny": {"a": [1.2, 2.3, 1.9], "b": [2.8, 3.1, 3.9], "c": [1.0, 1.1, 2.6]},
    # no significant difference
    "null": {
        "a": r3(rng.normal(5.0, 1.0, 12)),
        "b": r3(rng.normal(5.0, 1.0, 12)),
        "c": r3(rng.normal(5.0, 1.0, 12)),
    },
}

conds = ["baseline", "predictor", "buttons", "both"]
n_subj = 12
subj_effect = rng.normal(0.0, 3.0, n_subj)
cond_effect = np.array([0.0, -1.5, -0.8, -2.0])
paired_matrix = np.round(30.0 + subj_effect[:, None] + cond_effect[None, :] + rng.normal(0, 1.2, (n_subj, 4)), 2)
# a second, skewed paired measure with ties (counts of collisions-like values)
paired_counts = np.array([
    [3, 2, 2, 1], [5, 3, 4, 2], [2, 2, 1, 1], [4, 4, 3, 2], [6, 3, 5, 3], [3, 1, 2, 1],
    [2, 2, 2, 0], [7, 4, 5, 2], [3, 3, 2, 2], [4, 2, 3, 1], [9, 5, 6, 4], [2, 1, 1, 1],
], dtype=float)
paired = {
    "time": {"subjects": [f"s{i + 1:02}" for i in range(n_subj)], "conditions": conds,
             "matrix": paired_matrix.tolist()},
    "counts": {"subjects": [f"s{i + 1:02}" for i in range(n_subj)], "conditions": conds,
               "matrix": paired_counts.tolist()},
}

shapiro_samples = {
    "n3": [1.0, 2.0, 4.0],
    "n3_near_extreme": [0.0, 0.05, 1.0],
    "n4": [2.1, 3.3, 3.4, 5.0],
    "n5": r3(rng.normal(0, 1, 5)),
    "n7_skewed": r3(rng.exponential(1.0, 7)),
    "n11": r3(rng.normal(3, 2, 11)),
    "n12": r3(rng.normal(3, 2, 12)),
    "n20_ties": [1, 2, 2, 3, 3, 3, 4, 4, 4, 4, 5, 5, 5, 6, 6, 7, 8, 9, 12, 15],
    "n50_lognormal": r3(rng.lognormal(0, 0.8, 50)),
    "n200_normal": r3(rng.normal(10, 3, 200)),
    "n1000_uniform": r3(rng.uniform(0, 1, 1000)),
}
for g, d in independent.items():
    for name, v in d.items():
        shapiro_samples[f"{g}/{name}"] = v

mwu_pairs = {
    "exact_5_7": ([1.1, 2.4, 3.0, 4.7, 5.2], [2.0, 3.5, 6.1, 6.3, 7.7, 8.0, 9.4]),
    "exact_3_3": ([1.0, 2.0, 3.0], [4.0, 5.0, 6.0]),
    "exact_8_30": (r3(rng.normal(0, 1, 8)), r3(rng.normal(0.8, 1, 30))),
    "exact_1_4": ([2.5], [1.0, 3.0, 4.0, 5.0]),
    "asym_ties_small": ([1, 2, 2, 3], [2, 3, 3, 4, 5]),
    "asym_20_25": (r3(rng.normal(0, 1, 20)), r3(rng.normal(0.5, 1, 25))),
    "asym_ties_likert": (independent["ties"]["baseline"], independent["ties"]["both"]),
}

wilcoxon_diffs = {
    "exact_n10": r3(rng.normal(0.5, 1, 10)),
    "exact_n6_all_positive": [0.5, 1.2, 2.2, 3.1, 0.7, 1.9],
    "exact_n25": r3(rng.normal(0.3, 1, 25)),
    "perm_zeros_n10": [0.0, 1.5, -0.5, 2.0, 0.0, 1.0, 3.5, -1.0, 2.5, 0.8],
    "perm_ties_n13": [1, -1, 2, 2, 3, -2, 1, 4, 1, 2, -3, 5, 2],
    "asym_ties_n20": [1, -1, 2, 2, 3, -2, 1, 4, 1, 2, -3, 5, 2, 0, 1, 3, -1, 2, 6, 1],
    "asym_n60": r3(rng.normal(0.2, 1, 60)),
}

ptukey_points = [(3.5, 3, 10), (1.0, 2, 5), (4.2, 4, 20), (0.5, 5, 2), (6.0, 10, 1000), (2.5, 3, 1),
                 (5.0, 6, 30), (3.0, 4, 11), (8.0, 3, 24), (2.0, 2, 99999), (4.5, 8, 3)]
# (scipy switches to the df = inf limit from df = 100000 on; pia integrates any finite df.)
ptukey_ppf = [(0.95, 3, 10), (0.95, 4, 44), (0.95, 2, 6), (0.99, 5, 20), (0.95, 3, 24)]

power_anova = [(4, 12), (4, 16), (3, 10), (2, 20), (4, 30)]
power_paired = [12, 16, 24, 40]
power_values = [("anova", 0.25, 4, 12), ("anova", 0.5, 3, 10), ("paired", 0.5, 12, None), ("paired", 0.8, 16, None)]

# ---------------------------------------------------------------- references
out = {
    "generator": {"python": platform.python_version(), "scipy": scipy.__version__, "statsmodels": statsmodels.__version__,
                  "pingouin": pingouin.__version__, "numpy": np.__version__},
    "shapiro": [], "anova": [], "tukey": [], "mann_whitney": [], "wilcoxon": [], "ptukey": [],
    "ptukey_ppf": [], "rm_anova": [], "power": {"anova_mde": [], "paired_mde": [], "power": []},
    "independent": independent, "paired": paired,
}

for name, x in shapiro_samples.items():
    r = stats.shapiro(np.array(x, dtype=float))
    out["shapiro"].append({"name": name, "x": x, "w": float(r.statistic), "p": float(r.pvalue)})

for name, d in independent.items():
    gs = [np.array(v, dtype=float) for v in d.values()]
    r = stats.f_oneway(*gs)
    allv = np.concatenate(gs)
    ss_t = ((allv - allv.mean()) ** 2).sum()
    ss_b = sum(len(g) * (g.mean() - allv.mean()) ** 2 for g in gs)
    out["anova"].append({"dataset": name, "f": float(r.statistic), "p": float(r.pvalue), "df_between": len(gs) - 1,
                         "df_within": len(allv) - len(gs), "eta2": float(ss_b / ss_t)})
    t = stats.tukey_hsd(*gs)
    ci = t.confidence_interval(0.95)
    names = list(d.keys())
    pairs = []
    for i in range(len(gs)):
        for j in range(i + 1, len(gs)):
            pairs.append({"a": names[i], "b": names[j], "diff": float(t.statistic[i, j]), "p": float(t.pvalue[i, j]),
                          "ci_low": float(ci.low[i, j]), "ci_high": float(ci.high[i, j])})
    out["tukey"].append({"dataset": name, "pairs": pairs})

for name, (a, b) in mwu_pairs.items():
    a, b = np.array(a, dtype=float), np.array(b, dtype=float)
    r = stats.mannwhitneyu(a, b)  # method='auto', use_continuity=True, two-sided
    has_ties = len(np.unique(np.concatenate([a, b]))) < len(a) + len(b)
    method = "exact" if (min(len(a), len(b)) <= 8 and not has_ties) else "asymptotic"
    out["mann_whitney"].append({"name": name, "a": a.tolist(), "b": b.tolist(), "u": float(r.statistic),
                                "p": float(r.pvalue), "method": method})

for name, d in wilcoxon_diffs.items():
    d = np.array(d, dtype=float)
    r = stats.wilcoxon(d)  # zero_method='wilcox', correction=False, method='auto'
    nz = d[d != 0]
    ties = len(np.unique(np.abs(nz))) < len(nz)
    zeros = (d == 0).any()
    if len(d) > 50:
        method = "asymptotic"
    elif not ties and not zeros:
        method = "exact"
    elif len(d) <= 13:
        method = "exact_permutation"
    else:
        method = "asymptotic"
    out["wilcoxon"].append({"name": name, "d": d.tolist(), "w": float(r.statistic), "p": float(r.pvalue),
                            "method": method})

for q, k, df in ptukey_points:
    out["ptukey"].append({"q": q, "k": k, "df": df, "cdf": float(stats.studentized_range.cdf(q, k, df)),
                          "sf": float(stats.studentized_range.sf(q, k, df))})
for p, k, df in ptukey_ppf:
    out["ptukey_ppf"].append({"prob": p, "k": k, "df": df, "q": float(stats.studentized_range.ppf(p, k, df))})


def rm_by_hand(y):
    """One-way RM-ANOVA and Greenhouse–Geisser epsilon, in numpy."""
    n, k = y.shape
    gm = y.mean()
    ss_c = n * ((y.mean(axis=0) - gm) ** 2).sum()
    ss_s = k * ((y.mean(axis=1) - gm) ** 2).sum()
    ss_e = ((y - gm) ** 2).sum() - ss_c - ss_s
    df_c, df_e = k - 1, (n - 1) * (k - 1)
    f = (ss_c / df_c) / (ss_e / df_e)
    s = np.cov(y, rowvar=False)
    c = s - s.mean(axis=0)[None, :] - s.mean(axis=1)[:, None] + s.mean()
    eps = np.trace(c) ** 2 / ((k - 1) * (c ** 2).sum())
    return {"f": f, "df_conditions": df_c, "df_error": df_e, "p": stats.f.sf(f, df_c, df_e),
            "partial_eta2": ss_c / (ss_c + ss_e), "gg_epsilon": eps, "p_gg": stats.f.sf(f, eps * df_c, eps * df_e)}


for name, d in paired.items():
    y = np.array(d["matrix"])
    mine = rm_by_hand(y)
    long = pd.DataFrame([(s, c, y[i, j]) for i, s in enumerate(d["subjects"]) for j, c in enumerate(d["conditions"])],
                        columns=["subject", "condition", "value"])
    sm = AnovaRM(long, "value", "subject", within=["condition"]).fit().anova_table
    pg = pingouin.rm_anova(data=long, dv="value", within="condition", subject="subject", correction=True, detailed=True)
    # cross-check the three implementations before writing anything
    assert abs(sm["F Value"].iloc[0] - mine["f"]) < 1e-9 * mine["f"]
    assert abs(sm["Pr > F"].iloc[0] - mine["p"]) < 1e-12
    assert abs(pg["eps"].iloc[0] - mine["gg_epsilon"]) < 1e-9
    assert abs(pg["p_GG_corr"].iloc[0] - mine["p_gg"]) < 1e-12
    assert abs(pg["ng2"].iloc[0]) >= 0  # (generalised eta² is not reported by pia)
    entry = {"dataset": name, **{k: float(v) for k, v in mine.items()},
             "statsmodels_f": float(sm["F Value"].iloc[0]), "statsmodels_p": float(sm["Pr > F"].iloc[0]),
             "pingouin_eps": float(pg["eps"].iloc[0]), "pingouin_p_gg": float(pg["p_GG_corr"].iloc[0])}
    # pairwise paired tests, for the end-to-end check
    pairs = []
    for i in range(4):
        for j in range(i + 1, 4):
            w = stats.wilcoxon(y[:, i] - y[:, j])
            u = stats.mannwhitneyu(y[:, i], y[:, j])
            pairs.append({"a": conds[i], "b": conds[j], "wilcoxon_w": float(w.statistic), "wilcoxon_p": float(w.pvalue),
                          "mwu_u": float(u.statistic), "mwu_p": float(u.pvalue)})
    entry["pairs"] = pairs
    entry["shapiro"] = {c: {"w": float(stats.shapiro(y[:, j]).statistic), "p": float(stats.shapiro(y[:, j]).pvalue)}
                        for j, c in enumerate(conds)}
    anova = stats.f_oneway(*[y[:, j] for j in range(4)])
    entry["between_anova"] = {"f": float(anova.statistic), "p": float(anova.pvalue)}
    out["rm_anova"].append(entry)

# RM-ANOVA with an incomplete subject: subject s12 lacks 'both' -> 11 complete subjects.
y = np.array(paired["time"]["matrix"])[:11]
mine = rm_by_hand(y)
out["rm_anova_dropped"] = {"dataset": "time", "drop_subject": "s12", "drop_condition": "both",
                           **{k: float(v) for k, v in mine.items()}}

for k, n in power_anova:
    es = FTestAnovaPower().solve_power(effect_size=None, nobs=k * n, alpha=0.05, power=0.8, k_groups=k)
    crit = stats.f.isf(0.05, k - 1, k * n - k)
    exact = optimize.brentq(lambda f: stats.ncf.sf(crit, k - 1, k * n - k, f * f * k * n) - 0.8, 1e-6, 5, xtol=1e-15)
    out["power"]["anova_mde"].append({"k": k, "n_per_group": n, "statsmodels_f": float(es), "brentq_f": float(exact)})
for n in power_paired:
    es = TTestPower().solve_power(effect_size=None, nobs=n, alpha=0.05, power=0.8)
    crit = stats.t.isf(0.025, n - 1)

    def pw(d):
        lower = stats.nct.cdf(-crit, n - 1, d * np.sqrt(n))  # NaN far in the tail in scipy 1.17
        return stats.nct.sf(crit, n - 1, d * np.sqrt(n)) + (lower if np.isfinite(lower) else 0.0)

    exact = optimize.brentq(lambda d: pw(d) - 0.8, 0.05, 2, xtol=1e-15)
    out["power"]["paired_mde"].append({"n_pairs": n, "statsmodels_dz": float(es), "brentq_dz": float(exact)})
for kind, es, a, b in power_values:
    if kind == "anova":
        p = FTestAnovaPower().power(effect_size=es, nobs=a * b, alpha=0.05, k_groups=a)
        out["power"]["power"].append({"kind": kind, "effect": es, "k": a, "n_per_group": b, "power": float(p)})
    else:
        p = TTestPower().power(effect_size=es, nobs=a, alpha=0.05)
        out["power"]["power"].append({"kind": kind, "effect": es, "n_pairs": a, "power": float(p)})

path = pathlib.Path(__file__).with_name("reference.json")
path.write_text(json.dumps(out, indent=1) + "\n")
print(f"wrote {path}")
