#!/usr/bin/env python3
"""The ablation table of docs/predictor-ablation.md ("Every row on one protocol"), made
from the committed `pia cv` campaigns: each row one campaign on the same window set
(scenario 6, 24 volunteers x 3 runs, seed 34), the same 6 folds and the same seeds, so
the rows differ by the one training choice named. Per row: the CNN-LSTM's skill vs the
tuned ridge at 0.1, 0.5 and 1 s (1 s with its 95 % interval by bootstrap over the 24
held-out volunteers, from cv.json as `pia cv` wrote it), vs persistence at 1 s, folds
won at 1 s, the spread of the per-seed skill at 1 s, the mean optimiser steps, the
parameters and the mean training time of a fold.

    rows.py > rows.json   (then rows.py --markdown for the table)
"""
import json
import os
import re
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROWS = [
    ("CNN-LSTM, the default (epoch and λ picked by the validation volunteers)", "predictor-mlp/cv.json", "cnn_lstm"),
    ("CNN-LSTM picked by the validation windows' MAE (the default before)", "predictor-cv/cv.json", "cnn_lstm"),
    ("CNN-LSTM without the map (every grid read as empty)", "predictor-nomap/cv.json", "cnn_lstm"),
    ("CNN-LSTM with a map encoder that keeps layout (pooled over 3 × 3 regions)", "predictor-pool/cv.json", "cnn_lstm"),
    ("MLP baseline: one hidden layer over the ridge's inputs, no map", "predictor-mlp/cv.json", "mlp"),
]
STEPS = {"0.1 s": 0, "0.5 s": 4, "1 s": 9}


def row(label, path, model):
    d = json.load(open(os.path.join(HERE, "..", path)))
    by = {(r["model"], r["base"]): r for r in d["rows"]}
    lin, per = by[(model, "linear")], by[(model, "persistence")]
    vs_mlp = by.get((model, "mlp"))
    res = d["results"]
    pct = lambda x: round(100 * x, 1)
    return {
        "row": label,
        "cv_json": "docs/figures/" + path,
        "seeds": d["cv"]["seeds"],
        "folds": d["cv"]["folds"],
        "trainings": len(res),
        "vs_ridge_pct": {k: pct(lin["skill"][i]["value"]) for k, i in STEPS.items()},
        "vs_ridge_1s_ci95_pct": [pct(x) for x in lin["skill"][9]["ci95"]],
        "vs_ridge_1s_wilcoxon_p": lin["skill"][9]["wilcoxon_p"],
        "volunteers_better_1s": lin["skill"][9]["better"],
        "vs_persistence_1s_pct": pct(per["skill"][9]["value"]),
        "vs_persistence_1s_ci95_pct": [pct(x) for x in per["skill"][9]["ci95"]],
        "folds_won_vs_ridge_1s": lin["folds_won"],
        "vs_mlp_1s_pct": pct(vs_mlp["skill"][9]["value"]) if vs_mlp else None,
        "vs_mlp_1s_ci95_pct": [pct(x) for x in vs_mlp["skill"][9]["ci95"]] if vs_mlp else None,
        "per_seed_vs_ridge_1s_pct": [pct(x) for x in lin["per_seed_1s"]],
        # The MLP: its epochs over the ~10,300 training windows in steps of 64; its
        # parameters from its sizes (120 hidden units); its fit is not timed.
        "mean_steps": round(sum(r["steps"] for r in res) / len(res)) if model == "cnn_lstm"
        else round(sum(r["mlp_epochs"][1] * -(-r["train_windows"] // 64) for r in res) / len(res)),
        "parameters": res[0]["parameters"] if model == "cnn_lstm" else 120 * (20 * 2 + 20 * 12 + 1) + 20 * 121,
        "mean_train_minutes": round(sum(r["train_seconds"] for r in res) / len(res) / 60, 1) if model == "cnn_lstm" else None,
    }


def markdown(rows):
    out = ["| row | vs ridge 0.1 / 0.5 / 1 s | 1 s interval | vs persistence 1 s | folds won | per seed at 1 s | vs the MLP at 1 s | steps | parameters | minutes per training |",
           "|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        v = r["vs_ridge_pct"]
        out.append(
            f"| {r['row']} | {v['0.1 s']:+.1f} / {v['0.5 s']:+.1f} / **{v['1 s']:+.1f} %** | "
            f"[{r['vs_ridge_1s_ci95_pct'][0]:+.1f}, {r['vs_ridge_1s_ci95_pct'][1]:+.1f}] | "
            f"{r['vs_persistence_1s_pct']:+.1f} % | {r['folds_won_vs_ridge_1s']} / {r['folds']} | "
            f"{min(r['per_seed_vs_ridge_1s_pct']):+.1f} to {max(r['per_seed_vs_ridge_1s_pct']):+.1f} % | "
            + (f"{r['vs_mlp_1s_pct']:+.1f} % [{r['vs_mlp_1s_ci95_pct'][0]:+.1f}, {r['vs_mlp_1s_ci95_pct'][1]:+.1f}] | " if r["vs_mlp_1s_pct"] is not None else "— | ")
            + f"{r['mean_steps']:,} | {r['parameters']:,} | {r['mean_train_minutes'] or '< 1 (not timed)'} |")
    # The page writes a negative number with the minus sign (U+2212), not a hyphen.
    return re.sub(r"-(?=\d)", "\u2212", "\n".join(out))


if __name__ == "__main__":
    rows = [row(label, path, model) for label, path, model in ROWS if os.path.exists(os.path.join(HERE, "..", path))]
    if "--markdown" in sys.argv:
        print(markdown(rows))
    else:
        print(json.dumps({"what": "the ablation rows of docs/predictor-ablation.md, one pia cv campaign each",
                          "command": "docs/figures/predictor-rows/rows.py > docs/figures/predictor-rows/rows.json",
                          "machine": "made from committed files (each campaign's machine in its cv.json's page)",
                          "date": "2026-12-25",
                          "rows": rows}, indent=1))
