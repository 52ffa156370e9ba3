#!/bin/bash
# Does a map encoder that keeps layout earn its place? (docs/predictor-ablation.md,
# "Every row on one protocol"). The default cross-validation (docs/figures/predictor-select/:
# scenario 6, 24 × 3, seed 34; 6 folds × seeds 7, 8, 9; the epoch and λ picked by the
# validation volunteers) trained again with the encoder's output average-pooled into
# 3 × 3 regions of the robot-centred grid (pool.json: the model's `map_pool` 3; ahead,
# beside, behind × left, centre, right; 288 map features a step instead of 32), on the
# same folds, validation volunteers and seeds; compare.py pairs the two per volunteer.
#   PIA=target/release/pia OUT=pool docs/figures/predictor-pool/run.sh
set -euo pipefail
PIA=${PIA:-target/release/pia}
OUT=${OUT:-pool}
HERE=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$OUT" && cd "$OUT"
[ -d runs6 ] || "$PIA" simulate --scenario 6 --volunteers 24 --runs 3 --seed 34 --out runs6
[ -d win6 ] || "$PIA" dataset build --runs runs6 --out win6
"$PIA" cv --data win6 --out cv6-pool --seeds 7,8,9 --config "$HERE/pool.json"
cp cv6-pool/cv.json cv6-pool/cv.md cv6-pool/skill_per_volunteer.png "$HERE/"
python3 "$HERE/../predictor-select/compare.py" "$HERE/../predictor-select/cv.json" cv6-pool/cv.json \
  --labels global,pool3 > "$HERE/compare.json"
