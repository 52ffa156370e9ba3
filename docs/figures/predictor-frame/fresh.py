#!/usr/bin/env python3
"""The targets' frame on a fresh cohort, scored once: two `pia evaluate --split all`
files of the same fresh windows (the targets at t), A the own-frame default model read
at t (its manifest's `target_frame` set to `at_t`, as `as_read.py` does) and B the
default model trained on the targets at t; per volunteer (each run weighted equally, as
`pia evaluate` reports them) the change of the network's and the ridge's error at 1 s,
B against A, with a 95 % bootstrap interval over volunteers (10,000 resamples), and
each file's own skills.

    fresh.py A_EVALUATION_JSON B_EVALUATION_JSON > fresh.json
"""
import json
import math
import os
import random
import sys

STEP = 9  # 1 s


def mean(xs):
    return sum(xs) / len(xs)


def boot(xs, seed=34, n=10000):
    rng = random.Random(seed)
    b = sorted(mean([rng.choice(xs) for _ in xs]) for _ in range(n))
    return b[int(0.025 * n)], b[int(0.975 * n) - 1]


def main():
    a_path, b_path = sys.argv[1:3]
    A = {v["volunteer"]: v for v in json.load(open(a_path))["per_volunteer"]}
    B = {v["volunteer"]: v for v in json.load(open(b_path))["per_volunteer"]}
    vols = sorted(set(A) & set(B))
    summary = {}
    for p in ("cnn_lstm", "linear"):
        xs = [math.log(B[v]["mae_n"][p][STEP] / A[v]["mae_n"][p][STEP]) for v in vols]
        lo, hi = boot(xs)
        pc = lambda x: round(100 * (math.exp(x) - 1), 2)
        summary[f"{p}_error_change_at_t_vs_own_read_at_t_pct"] = {
            "value": pc(mean(xs)), "ci95": [pc(lo), pc(hi)], "volunteers": len(xs),
            "volunteers_better_with_at_t": sum(1 for x in xs if x < 0)}
    skills = {}
    for lab, path in (("own_read_at_t", a_path), ("at_t", b_path)):
        ev = json.load(open(path))
        skills[lab] = {base: {k: ev["skill"]["cnn_lstm"][base][STEP][k] for k in ("value", "ci95")}
                       for base in ("linear", "persistence")}
    print(json.dumps({
        "what": "a fresh cohort scored once by two default models against the targets at t: the own-frame one "
                "read at t (A) and the one trained at t (B)",
        "command": "python3 docs/figures/predictor-frame/fresh.py A_EVALUATION_JSON B_EVALUATION_JSON",
        "machine": "this project's 2-core machine, no GPU",
        "date": os.environ.get("DATE", ""),
        "a": a_path, "b": b_path, "volunteers": len(vols),
        "summary": summary, "skill_1s": skills,
        "mae_1s_n": {v: {"own_read_at_t": A[v]["mae_n"]["cnn_lstm"][STEP], "at_t": B[v]["mae_n"]["cnn_lstm"][STEP],
                         "persistence": B[v]["mae_n"]["persistence"][STEP]} for v in vols},
    }, indent=1))


if __name__ == "__main__":
    main()
