#!/bin/bash
# Which epoch the default `pia train` keeps (docs/predictor-ablation.md, "Which epoch is
# the model"). Seed 8 of the committed cross-validation (docs/figures/predictor-cv/,
# --keep best) stopped early in 5 of 6 folds on its validation volunteers; here seed 8 is
# trained again with --keep last, on the same folds, the same validation volunteers and
# the same seed, so the two differ only in the rule that keeps an epoch. `pia cv` deals
# the validation block by the seed's place in --seeds, so seed 8 must come second: seed
# 7's finished folds are copied in from the committed cv.json (resumed, not retrained).
# Then `pia train --keep last` with the default split, and a second fresh cohort (seed
# 3402) simulated and built but not scored: it is kept for the choice still to make.
#   PIA=target/release/pia OUT=keep docs/figures/predictor-keep/run.sh
set -euo pipefail
PIA=${PIA:-target/release/pia}
OUT=${OUT:-keep}
HERE=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$OUT" && cd "$OUT"
[ -d runs6 ] || "$PIA" simulate --scenario 6 --volunteers 24 --runs 3 --seed 34 --out runs6
[ -d win6 ] || "$PIA" dataset build --runs runs6 --out win6
python3 - "$HERE/../predictor-cv/cv.json" <<'PY'
import json, os, sys
for r in json.load(open(sys.argv[1]))["results"]:
    if r["seed"] == 7:
        d = f"cv6-last/fold{r['fold']}/seed7"
        os.makedirs(d, exist_ok=True)
        json.dump(r, open(f"{d}/result.json", "w"))
PY
"$PIA" cv --data win6 --out cv6-last --seeds 7,8 --keep last --select-by windows
python3 "$HERE/compare.py" "$HERE/../predictor-cv/cv.json" cv6-last/cv.json --seeds 8 > compare.json
cp cv6-last/cv.json cv_seed8_last.json && cp cv6-last/cv.md cv_seed8_last.md
# Seed 8 alone (the first place in --seeds: seed 7's validation block), for the record.
"$PIA" cv --data win6 --out cv6-last-block0 --seeds 8 --keep last --select-by windows && cp cv6-last-block0/cv.json cv_seed8_last_block0.json
[ -f default-model-last/training.json ] || "$PIA" train --data win6 --out default-model-last --keep last --select-by windows
cp default-model-last/training.json default_train_last.json
[ -d fresh6b ] || "$PIA" simulate --scenario 6 --volunteers 40 --runs 3 --seed 3402 --out fresh6b
[ -d winfresh6b ] || "$PIA" dataset build --runs fresh6b --out winfresh6b
