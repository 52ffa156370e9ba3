#!/bin/bash
# Which epoch the default `pia train` keeps (docs/predictor-ablation.md, "Which epoch is
# the model"): seed 8 of the cross-validation (the seed whose folds stopped early on
# their validation volunteers) rerun with --keep last, paired fold by fold with the
# committed --keep best campaign; then the default `pia train` (--keep last after the
# choice) scored once on a second fresh cohort (seed 3402, never used before).
#   PIA=target/release/pia OUT=keep docs/figures/predictor-keep/run.sh
set -euo pipefail
PIA=${PIA:-target/release/pia}
OUT=${OUT:-keep}
HERE=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$OUT" && cd "$OUT"
[ -d runs6 ] || "$PIA" simulate --scenario 6 --volunteers 24 --runs 3 --seed 34 --out runs6
[ -d win6 ] || "$PIA" dataset build --runs runs6 --out win6
"$PIA" cv --data win6 --out cv6-last --seeds 8 --keep last
python3 "$HERE/compare.py" "$HERE/../predictor-cv/cv.json" cv6-last/cv.json --seeds 8 > compare.json
[ -d fresh6b ] || "$PIA" simulate --scenario 6 --volunteers 40 --runs 3 --seed 3402 --out fresh6b
[ -d winfresh6b ] || "$PIA" dataset build --runs fresh6b --out winfresh6b
[ -f default-model/training.json ] || "$PIA" train --data win6 --out default-model
"$PIA" evaluate --model default-model --data winfresh6b --split all --out fresh-eval
