#!/bin/bash
# The MLP baseline on the default cross-validation (docs/predictor-ablation.md, "A small
# MLP over the same inputs"). The campaign of docs/figures/predictor-select/ (scenario 6,
# 24 x 3, seed 34; 6 folds x seeds 7, 8, 9; --select-by volunteers) copied, then `pia cv`
# run again over the copy: every fold's saved model is kept (the same training), and each
# fold is scored again with the MLP fitted on its training volunteers, its epoch kept by
# its validation volunteers, seeded by the fold's seed (pia_training::fit_mlp). The
# CNN-LSTM's, the ridge's, drift's and persistence's figures come out as they were.
#   PIA=target/release/pia SELECT=select OUT=mlp docs/figures/predictor-mlp/run.sh
set -euo pipefail
PIA=${PIA:-target/release/pia}
SELECT=${SELECT:-select}   # the OUT of docs/figures/predictor-select/run.sh
OUT=${OUT:-mlp}
HERE=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$OUT"
[ -d "$OUT/cv6-vol-mlp" ] || cp -r "$SELECT/cv6-vol" "$OUT/cv6-vol-mlp"
"$PIA" cv --data "$SELECT/win6" --out "$OUT/cv6-vol-mlp" --seeds 7,8,9 --select-by volunteers
cp "$OUT/cv6-vol-mlp/cv.json" "$OUT/cv6-vol-mlp/cv.md" "$OUT/cv6-vol-mlp/skill_per_volunteer.png" "$HERE/"
