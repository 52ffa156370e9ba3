#!/bin/bash
# The network with the inputs a robot has (docs/predictor-ablation.md, "The network with
# the partner and the plan"): the verdict's cohort (scenario 6, 24 volunteers x 3 runs,
# seed 34) windowed again with `inputs = ["partner", "plan"]` (the same 13,991 windows:
# the frames without a plan are the frames without an environment force), cross-validated
# with the default training on the verdict's folds, validation rotations and seeds, then
# paired fold by fold with the verdict's campaign with its MLP (docs/figures/predictor-mlp/cv.json)
# by predictor-select/compare.py.
#   PIA=target/release/pia OUT=inputs-net docs/figures/predictor-inputs-net/run.sh
set -euo pipefail
PIA=${PIA:-target/release/pia}
OUT=${OUT:-inputs-net}
SEEDS=${SEEDS:-7,8,9}
HERE=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$OUT" && cd "$OUT"
[ -d runs6 ] || "$PIA" simulate --scenario 6 --volunteers 24 --runs 3 --seed 34 --out runs6
printf 'inputs = ["partner", "plan"]\n' > inputs.toml
[ -d win6in ] || "$PIA" dataset build --runs runs6 --out win6in --config inputs.toml
"$PIA" cv --data win6in --out cv6in --seeds "$SEEDS" --select-by volunteers
cp cv6in/cv.json cv6in/cv.md cv6in/skill_per_volunteer.png "$HERE/"
python3 "$HERE/../predictor-select/compare.py" "$HERE/../predictor-mlp/cv.json" cv6in/cv.json --labels plain,inputs --cross > "$HERE/compare.json"
