#!/bin/bash
# What picks the kept epoch (docs/predictor-ablation.md, "Which validation figure picks
# the model"). The committed cross-validation (docs/figures/predictor-cv/, the epoch and
# the ridge's λ picked by the validation MAE over windows) trained again with
# --select-by volunteers (each validation run's MAE at 1 s, a volunteer's runs averaged,
# the geometric mean over volunteers: the verdict's own statistic), on the same folds,
# validation volunteers and seeds; compare.py pairs the two. Then the default `pia
# train` (volunteers, since this campaign) and the second fresh cohort (seed 3402, 40 ×
# 3, never used while choosing), scored once.
#   PIA=target/release/pia OUT=select docs/figures/predictor-select/run.sh
set -euo pipefail
PIA=${PIA:-target/release/pia}
OUT=${OUT:-select}
HERE=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$OUT" && cd "$OUT"
[ -d runs6 ] || "$PIA" simulate --scenario 6 --volunteers 24 --runs 3 --seed 34 --out runs6
[ -d win6 ] || "$PIA" dataset build --runs runs6 --out win6
"$PIA" cv --data win6 --out cv6-vol --seeds 7,8,9 --select-by volunteers
cp cv6-vol/cv.json cv6-vol/cv.md cv6-vol/skill_per_volunteer.png "$HERE/"
python3 "$HERE/compare.py" "$HERE/../predictor-cv/cv.json" cv6-vol/cv.json > "$HERE/compare.json"
[ -f default-model-v/training.json ] || "$PIA" train --data win6 --out default-model-v 2>&1 | tee "$HERE/default_training.log"
cp default-model-v/training.json "$HERE/default_training.json"
[ -d fresh6b ] || "$PIA" simulate --scenario 6 --volunteers 40 --runs 3 --seed 3402 --out fresh6b
[ -d winfresh6b ] || "$PIA" dataset build --runs fresh6b --out winfresh6b
"$PIA" evaluate --model default-model-v --data winfresh6b --split all --out fresh6b-eval
cp fresh6b-eval/evaluation.json "$HERE/fresh6b_evaluation.json"
cp fresh6b-eval/error_vs_horizon.png "$HERE/fresh6b_error_vs_horizon.png"
