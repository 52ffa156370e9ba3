#!/usr/bin/env python3
"""Pairs two `pia cv` campaigns fold by fold and seed by seed (same folds, same
validation volunteers, same seed: the runs differ only in the rule that keeps an
epoch) and prints, per fold, the held-out volunteers' skill at 1 s of each against
the tuned ridge and the ratio of the CNN-LSTM's error between the two rules.

    compare.py BEST_CV_JSON LAST_CV_JSON [--seeds 8] > compare.json
"""
import argparse
import json
import math
import random


def gmean_log(pv, name, step=9):
    return sum(math.log(v["mae_n"][name][step]) for v in pv) / len(pv)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("best")
    ap.add_argument("last")
    ap.add_argument("--seeds", default="8")
    a = ap.parse_args()
    seeds = [int(s) for s in a.seeds.split(",")]
    best = {(r["fold"], r["seed"]): r for r in json.load(open(a.best))["results"]}
    last = {(r["fold"], r["seed"]): r for r in json.load(open(a.last))["results"]}
    rows, logs = [], []  # logs: per held-out volunteer, ln(MAE_last / MAE_best) of the CNN-LSTM at 1 s
    for key in sorted(last):
        if key[1] not in seeds or key not in best:
            continue
        b, l = best[key], last[key]
        vb = {v["volunteer"]: v for v in b["per_volunteer"]}
        for v in l["per_volunteer"]:
            logs.append(math.log(v["mae_n"]["cnn_lstm"][9] / vb[v["volunteer"]]["mae_n"]["cnn_lstm"][9]))
        skill = lambda r: 100 * (1 - math.exp(gmean_log(r["per_volunteer"], "cnn_lstm") - gmean_log(r["per_volunteer"], "linear")))
        rows.append({
            "fold": key[0], "seed": key[1],
            "best": {"kept_epoch": b["best_epoch"], "epochs": b["epochs"], "steps": b["steps"], "ridge": b["ridge"],
                     "skill_vs_ridge_1s_pct": round(skill(b), 2)},
            "last": {"kept_epoch": l["best_epoch"], "epochs": l["epochs"], "steps": l["steps"], "ridge": l["ridge"],
                     "skill_vs_ridge_1s_pct": round(skill(l), 2)},
        })
    rng = random.Random(34)
    boot = sorted(sum(rng.choice(logs) for _ in logs) / len(logs) for _ in range(10000))
    change = lambda x: round(100 * (math.exp(x) - 1), 2)
    out = {
        "what": "per fold and seed: the CNN-LSTM's held-out skill at 1 s vs the tuned ridge with --keep best (early stop, patience 4) and --keep last (the whole budget)",
        "folds": rows,
        "cnn_lstm_error_change_last_vs_best_pct": {
            "value": change(sum(logs) / len(logs)),
            "ci95": [change(boot[249]), change(boot[9749])],
            "volunteers": len(logs),
            "volunteers_better_with_last": sum(1 for x in logs if x < 0),
        },
    }
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
