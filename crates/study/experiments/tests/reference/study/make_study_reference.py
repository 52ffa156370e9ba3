#!/usr/bin/env python3
"""Seeded answers for tests/study.rs and scipy's statistics of them.

Provenance only: CI does not run this. Regenerate with
    pip install scipy==1.17.0 statsmodels==0.15.0 pandas numpy
    python3 experiments/tests/reference/study/make_study_reference.py
It reads schedule.csv beside it (what `pia ab schedule --plan plan.toml` writes;
the test checks pia still writes exactly that), draws answers for every
(volunteer, condition) from a seeded generator, and writes questionnaire.csv,
final.csv and study_reference.json (the statistics pia's `ab analyze` must
reproduce).
"""
import csv
import json
import pathlib
import platform

import numpy as np
import pandas as pd
import scipy
import statsmodels
from scipy import stats
from statsmodels.stats.anova import AnovaRM

here = pathlib.Path(__file__).parent
rng = np.random.default_rng(20261218)
LIKERT = [f"q{i}" for i in range(1, 11)]
PREFS = ["pref_safer", "pref_easier", "pref_agile", "pref_fluid", "pref_natural", "pref_two_humans"]
FINAL = ["final_complex", "final_misunderstandings", "final_communication", "final_trust", "final_safety"]
# How much each condition shifts an answer (a study's effect, made up for the test).
SHIFT = {"baseline": -1.0, "predictor": 0.0, "buttons": 0.5, "both": 1.0}
CONDITIONS = ["baseline", "predictor", "buttons", "both"]

rows = list(csv.DictReader(open(here / "schedule.csv")))
sessions = {}
for r in sorted(rows, key=lambda r: (r["volunteer"], int(r["order"]))):
    s = sessions.setdefault(r["volunteer"], [])
    if r["condition"] not in s:
        s.append(r["condition"])

answers = []  # (volunteer, condition, {item: value}, pref_vs, {pref: value})
for v, conds in sessions.items():
    base = rng.normal(4.0, 0.6)
    for i, c in enumerate(conds):
        likert = {}
        for k in LIKERT:
            likert[k] = int(np.clip(np.rint(base + SHIFT[c] + rng.normal(0, 1.0)), 1, 7))
        vs = conds[i - 1] if i > 0 else ""
        prefs = {}
        if vs:
            for k in PREFS:
                prefs[k] = int(np.clip(np.rint(SHIFT[c] - SHIFT[vs] + rng.normal(0, 1.2)), -3, 3))
        answers.append((v, c, likert, vs, prefs))
finals = {v: {k: int(np.clip(np.rint(rng.normal(5.3, 1.1)), 1, 7)) for k in FINAL} for v in sessions}

with open(here / "questionnaire.csv", "w", newline="") as f:
    w = csv.writer(f, lineterminator="\n")
    w.writerow(["volunteer", "condition", *LIKERT, "pref_vs", *PREFS])
    for v, c, likert, vs, prefs in answers:
        w.writerow([v, c, *[likert[k] for k in LIKERT], vs, *[prefs.get(k, "") for k in PREFS]])
with open(here / "final.csv", "w", newline="") as f:
    w = csv.writer(f, lineterminator="\n")
    w.writerow(["volunteer", *FINAL])
    for v, items in finals.items():
        w.writerow([v, *[items[k] for k in FINAL]])


def against(x, value):
    x = np.asarray(x, float)
    t = stats.ttest_1samp(x, value)
    f = stats.f_oneway(x, x - x.mean() + value)
    d = x - value
    out = {"n": len(x), "mean": float(x.mean()), "sd": float(x.std(ddof=1)),
           "t": float(t.statistic), "t_p": float(t.pvalue), "f": float(f.statistic), "f_p": float(f.pvalue)}
    if np.any(d != 0):
        wx = stats.wilcoxon(d)
        out.update({"w": float(wx.statistic), "w_p": float(wx.pvalue)})
    return out


ref = {"generator": {"python": platform.python_version(), "scipy": scipy.__version__,
                     "statsmodels": statsmodels.__version__, "numpy": np.__version__},
       "items": {}, "neutral": {}, "final": {}, "preferences": {}}
for k in LIKERT:
    groups = {c: [a[2][k] for a in answers if a[1] == c] for c in CONDITIONS}
    f = stats.f_oneway(*groups.values())
    entry = {"anova_f": float(f.statistic), "anova_p": float(f.pvalue),
             "shapiro": {c: [float(s.statistic), float(s.pvalue)] for c, g in groups.items()
                         for s in [stats.shapiro(g)] if np.ptp(g) > 0}}
    df = pd.DataFrame([(a[0], a[1], a[2][k]) for a in answers], columns=["v", "c", "y"])
    rm = AnovaRM(df, "y", "v", within=["c"]).fit().anova_table
    entry["rm_f"] = float(rm["F Value"].iloc[0])
    entry["rm_p"] = float(rm["Pr > F"].iloc[0])
    if f.pvalue < 0.05:
        tk = stats.tukey_hsd(*groups.values())
        entry["tukey"] = {f"{CONDITIONS[i]}-{CONDITIONS[j]}": float(tk.pvalue[i, j])
                          for i in range(4) for j in range(i + 1, 4)}
    ref["items"][k] = entry
    ref["neutral"][k] = {c: against(g, 4.0) for c, g in groups.items()}
for k in FINAL:
    ref["final"][k] = against([finals[v][k] for v in finals], 4.0)
for i, a in enumerate(CONDITIONS):
    for b in CONDITIONS[i + 1:]:
        for k in PREFS:
            vals = []
            for (_, c, _, vs, prefs) in answers:
                if k in prefs and vs == a and c == b:
                    vals.append(prefs[k])
                elif k in prefs and vs == b and c == a:
                    vals.append(-prefs[k])
            if len(vals) >= 2 and np.ptp(vals) > 0:
                ref["preferences"].setdefault(f"{a}_vs_{b}", {})[k] = against(vals, 0.0)
(here / "study_reference.json").write_text(json.dumps(ref, indent=1) + "\n")
print("wrote questionnaire.csv, final.csv, study_reference.json")
