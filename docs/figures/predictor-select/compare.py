#!/usr/bin/env python3
"""Pairs two `pia cv` campaigns that differ in one training choice (same folds, same
validation volunteers, same seeds) and prints, per fold and seed, each campaign's kept
epoch, ridge λ and held-out skill at 1 s, then over the held-out volunteers (each
volunteer's log error ratio averaged over the seeds first) the change of the CNN-LSTM's
error, of the ridge's, and the skill of each campaign against persistence (which no
training choice touches), with 95 % intervals by bootstrap over volunteers.

Its skills average each volunteer's log ratio over the seeds, where `pia cv`'s cv.md
averages each volunteer's error over the seeds first: the two differ in the second
decimal. `fold_seed_pairs_won` counts the (fold, seed) trainings whose held-out skill
is positive.

    compare.py A_CV_JSON B_CV_JSON [--labels windows,volunteers] [--cross] > compare.json

`--cross` (campaigns that differ in the windows' inputs, so in the ridge and the MLP too)
adds B's network and B's MLP against A's ridge and A's MLP, and B's MLP against B's ridge.
"""
import argparse
import json
import math
import random
from collections import defaultdict

STEP = 9  # 1 s


def mean(xs):
    return sum(xs) / len(xs)


def skill(rows, model, base):
    return 100 * (1 - math.exp(mean([math.log(v["mae_n"][model][STEP] / v["mae_n"][base][STEP]) for v in rows])))


def boot(xs, seed=34, n=10000):
    rng = random.Random(seed)
    b = sorted(mean([rng.choice(xs) for _ in xs]) for _ in range(n))
    return b[int(0.025 * n)], b[int(0.975 * n) - 1]


def pct_change(x):
    return round(100 * (math.exp(x) - 1), 2)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--labels", default="windows,volunteers")
    ap.add_argument("--cross", action="store_true")
    args = ap.parse_args()
    la, lb = args.labels.split(",")
    A = {(r["fold"], r["seed"]): r for r in json.load(open(args.a))["results"]}
    B = {(r["fold"], r["seed"]): r for r in json.load(open(args.b))["results"]}
    keys = sorted(set(A) & set(B))
    rows = []
    # per volunteer, per seed: ln(B/A) for the network and the ridge; each campaign's ln(net/persistence)
    logs = defaultdict(lambda: defaultdict(list))
    for key in keys:
        a, b = A[key], B[key]
        va = {v["volunteer"]: v for v in a["per_volunteer"]}
        for v in b["per_volunteer"]:
            w = va[v["volunteer"]]
            m = lambda r, n: r["mae_n"][n][STEP]
            logs[v["volunteer"]]["cnn_lstm"].append(math.log(m(v, "cnn_lstm") / m(w, "cnn_lstm")))
            logs[v["volunteer"]]["linear"].append(math.log(m(v, "linear") / m(w, "linear")))
            logs[v["volunteer"]]["a_vs_persistence"].append(math.log(m(w, "cnn_lstm") / m(w, "persistence")))
            logs[v["volunteer"]]["b_vs_persistence"].append(math.log(m(v, "cnn_lstm") / m(v, "persistence")))
            logs[v["volunteer"]]["a_vs_linear"].append(math.log(m(w, "cnn_lstm") / m(w, "linear")))
            logs[v["volunteer"]]["b_vs_linear"].append(math.log(m(v, "cnn_lstm") / m(v, "linear")))
            if args.cross:
                for mb, ma in (("cnn_lstm", "linear"), ("mlp", "linear"), ("mlp", "mlp"), ("cnn_lstm", "mlp")):
                    logs[v["volunteer"]][f"cross:{lb} {mb} vs {la} {ma}"].append(math.log(m(v, mb) / m(w, ma)))
                logs[v["volunteer"]][f"cross:{lb} mlp vs {lb} linear"].append(math.log(m(v, "mlp") / m(v, "linear")))
        rows.append({
            "fold": key[0], "seed": key[1],
            **{lab: {"kept_epoch": r["best_epoch"], "epochs": r["epochs"], "steps": r["steps"], "ridge": r["ridge"],
                     "skill_vs_ridge_1s_pct": round(skill(r["per_volunteer"], "cnn_lstm", "linear"), 2),
                     "skill_vs_persistence_1s_pct": round(skill(r["per_volunteer"], "cnn_lstm", "persistence"), 2)}
               for lab, r in ((la, a), (lb, b))},
        })
    per_vol = {v: {k: mean(xs) for k, xs in d.items()} for v, d in logs.items()}
    summary = {}
    for k in ("cnn_lstm", "linear"):
        xs = [p[k] for p in per_vol.values()]
        lo, hi = boot(xs)
        summary[f"{k}_error_change_{lb}_vs_{la}_pct"] = {
            "value": pct_change(mean(xs)), "ci95": [pct_change(lo), pct_change(hi)],
            "volunteers": len(xs), f"volunteers_better_with_{lb}": sum(1 for x in xs if x < 0)}
    for side, lab in (("a", la), ("b", lb)):
        for base in ("persistence", "linear"):
            xs = [p[f"{side}_vs_{base}"] for p in per_vol.values()]
            lo, hi = boot(xs)
            summary[f"{lab}_skill_vs_{base}_1s_pct"] = {
                "value": round(100 * (1 - math.exp(mean(xs))), 2),
                "ci95": [round(100 * (1 - math.exp(hi)), 2), round(100 * (1 - math.exp(lo)), 2)],
                "fold_seed_pairs_won": sum(1 for r in rows if r[lab][f"skill_vs_{'ridge' if base == 'linear' else base}_1s_pct"] > 0),
                "of": len(rows)}
    for k in sorted({k for p in per_vol.values() for k in p if k.startswith("cross:")}):
        xs = [p[k] for p in per_vol.values()]
        lo, hi = boot(xs)
        summary[k[len("cross:"):].replace(" ", "_") + "_skill_1s_pct"] = {
            "value": round(100 * (1 - math.exp(mean(xs))), 2),
            "ci95": [round(100 * (1 - math.exp(hi)), 2), round(100 * (1 - math.exp(lo)), 2)],
            "volunteers": len(xs), "better": sum(1 for x in xs if x < 0)}
    out = {
        "what": f"the same folds, validation volunteers and seeds trained with two choices: {la} (A) and {lb} (B); "
                "per volunteer, the log ratios are averaged over the seeds first",
        "a": args.a, "b": args.b,
        "seeds": sorted({k[1] for k in keys}), "folds": len({k[0] for k in keys}),
        "summary": summary,
        "per_fold": rows,
    }
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
