#!/usr/bin/env python3
"""The own-frame networks of the verdict's campaign, read as the controller reads them.

The controller averages a prediction's ten steps and turns the mean by its heading now
(pia-control's node, `ask.rs`'s `horizon_mean`): it reads every step in the base frame
at the tick the prediction is made, the frame at t. A network trained on the own-frame
targets (each future force in its own tick's frame) is scored here against the targets
in the frame at t, so its error is the one the controller meets.

For every (fold, seed) model of the campaign (`pia cv` keeps them under
`CV_DIR/fold*/seed*/model`), a copy whose `dataset_manifest.json` says
`target_frame = "at_t"` (its weights, normalisation and ridge untouched) is scored with
`pia evaluate --split all` on the windows of the same runs built with `target_frame =
"at_t"`, and on the own-frame windows as a replication check (they must give the
campaign's own figures). Each fold keeps its held-out volunteers. The output is a
cv.json-shaped file (`results` per fold and seed) that
`docs/figures/predictor-select/compare.py` pairs with the campaign trained on the frame
at t.

    as_read.py PIA CV_DIR WINDOWS_OWN WINDOWS_AT_T > as_read.json
"""
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile


def evaluate(pia, model, windows, out):
    subprocess.run([pia, "evaluate", "--model", model, "--data", windows, "--split", "all", "--out", out],
                   check=True, stdout=subprocess.DEVNULL)
    with open(os.path.join(out, "evaluation.json")) as f:
        return {v["volunteer"]: v for v in json.load(f)["per_volunteer"]}


def main():
    pia, cv_dir, own, at_t = sys.argv[1:5]
    with open(os.path.join(cv_dir, "cv.json")) as f:
        cv = json.load(f)
    results, worst = [], 0.0
    with tempfile.TemporaryDirectory() as tmp:
        for r in cv["results"]:
            src = os.path.join(cv_dir, f"fold{r['fold']}", f"seed{r['seed']}", "model")
            model = os.path.join(tmp, "model")
            shutil.rmtree(model, ignore_errors=True)
            shutil.copytree(src, model, ignore=shutil.ignore_patterns("checkpoint"))
            held = [v["volunteer"] for v in r["per_volunteer"]]
            # The replication: the copy as it is, on the own-frame windows, gives the campaign's figures.
            mine = evaluate(pia, model, own, os.path.join(tmp, "own"))
            for v in r["per_volunteer"]:
                for p in ("cnn_lstm", "linear", "persistence"):
                    a, b = v["mae_n"][p][9], mine[v["volunteer"]]["mae_n"][p][9]
                    worst = max(worst, abs(a / b - 1))
            manifest = os.path.join(model, "dataset_manifest.json")
            with open(manifest) as f:
                m = json.load(f)
            m["config"]["target_frame"] = "at_t"
            with open(manifest, "w") as f:
                json.dump(m, f)
            read = evaluate(pia, model, at_t, os.path.join(tmp, "at_t"))
            results.append({**{k: r[k] for k in ("fold", "seed", "best_epoch", "epochs", "steps", "ridge")},
                            "per_volunteer": [read[v] for v in held]})
            print(f"fold {r['fold']} seed {r['seed']}: {len(held)} volunteers", file=sys.stderr)
    print(json.dumps({
        "what": "the own-frame networks of CV_DIR, each scored on its held-out volunteers against the targets in "
                "the frame at t (the frame the controller reads a prediction in)",
        "command": "python3 docs/figures/predictor-frame/as_read.py target/release/pia CV_DIR WINDOWS_OWN WINDOWS_AT_T",
        "machine": "this project's 2-core machine, no GPU",
        "date": os.environ.get("DATE", ""),
        "cv": cv_dir, "windows_own": own, "windows_at_t": at_t,
        "replication_max_rel_diff_1s": worst,
        "results": results,
    }, indent=1))


if __name__ == "__main__":
    main()
