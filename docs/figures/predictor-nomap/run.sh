#!/bin/bash
# Does the map earn its place? (docs/predictor-ablation.md, "The network without the
# map"). The default cross-validation (docs/figures/predictor-select/: scenario 6,
# 24 × 3, seed 34; 6 folds × seeds 7, 8, 9; the epoch and λ picked by the validation
# volunteers) trained again with every grid read as empty (nomap.json: the model's
# `map_input` false, in training, validation and serving alike), on the same folds,
# validation volunteers and seeds; compare.py pairs the two per volunteer.
#   PIA=target/release/pia OUT=nomap docs/figures/predictor-nomap/run.sh
set -euo pipefail
PIA=${PIA:-target/release/pia}
OUT=${OUT:-nomap}
HERE=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$OUT" && cd "$OUT"
[ -d runs6 ] || "$PIA" simulate --scenario 6 --volunteers 24 --runs 3 --seed 34 --out runs6
[ -d win6 ] || "$PIA" dataset build --runs runs6 --out win6
"$PIA" cv --data win6 --out cv6-nomap --seeds 7,8,9 --config "$HERE/nomap.json"
cp cv6-nomap/cv.json cv6-nomap/cv.md cv6-nomap/skill_per_volunteer.png "$HERE/"
python3 "$HERE/../predictor-select/compare.py" "$HERE/../predictor-select/cv.json" cv6-nomap/cv.json \
  --labels map,nomap > "$HERE/compare.json"
