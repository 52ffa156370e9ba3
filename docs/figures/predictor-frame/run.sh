#!/bin/bash
# The targets' frame (docs/predictor-ablation.md, "The target's frame"): the verdict's
# cohort (scenario 6, 24 volunteers x 3 runs, seed 34) windowed again with
# `target_frame = "at_t"` (the same 13,991 windows; every future force in the base frame
# of the window's last tick), cross-validated with the default training on the verdict's
# folds, validation rotations and seeds; the verdict's own-frame networks scored against
# the same at-t targets (as_read.py: what the controller reads); then paired by
# predictor-select/compare.py.
#   PIA=target/release/pia SELECT=select OUT=frame docs/figures/predictor-frame/run.sh
# SELECT is the OUT of docs/figures/predictor-select/run.sh (its runs6, win6 and the
# campaign cv6-vol with its fold models).
set -euo pipefail
PIA=${PIA:-target/release/pia}
SELECT=${SELECT:-select}
OUT=${OUT:-frame}
SEEDS=${SEEDS:-7,8,9}
HERE=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$OUT"
printf 'target_frame = "at_t"\n' > "$OUT/at_t.toml"
[ -d "$OUT/win6at" ] || "$PIA" dataset build --runs "$SELECT/runs6" --out "$OUT/win6at" --config "$OUT/at_t.toml"
"$PIA" cv --data "$OUT/win6at" --out "$OUT/cv6at" --seeds "$SEEDS" --select-by volunteers
cp "$OUT/cv6at/cv.json" "$OUT/cv6at/cv.md" "$OUT/cv6at/skill_per_volunteer.png" "$HERE/"
DATE=$(date +%F) python3 "$HERE/as_read.py" "$PIA" "$SELECT/cv6-vol" "$SELECT/win6" "$OUT/win6at" > "$HERE/as_read.json"
C="$HERE/../predictor-select/compare.py"
python3 "$C" "$HERE/../predictor-select/cv.json" "$HERE/as_read.json" --labels own,own_as_read > "$HERE/compare_as_read.json"
python3 "$C" "$HERE/as_read.json" "$HERE/cv.json" --labels own_as_read,at_t > "$HERE/compare.json"
python3 "$C" "$HERE/../predictor-select/cv.json" "$HERE/cv.json" --labels own,at_t > "$HERE/compare_own_targets.json"
# The fresh cohort (seed 3403), scored once by each default model against its targets at t.
[ -d "$OUT/fresh6c" ] || "$PIA" simulate --scenario 6 --volunteers 40 --runs 3 --seed 3403 --out "$OUT/fresh6c"
[ -d "$OUT/winfresh6c_at" ] || "$PIA" dataset build --runs "$OUT/fresh6c" --out "$OUT/winfresh6c_at" --config "$OUT/at_t.toml"
[ -d "$OUT/default-model-at" ] || "$PIA" train --data "$OUT/win6at" --out "$OUT/default-model-at"
rm -rf "$OUT/own-read" && cp -r "$SELECT/default-model-v" "$OUT/own-read"
python3 -c "import json,sys; p=sys.argv[1]; d=json.load(open(p)); d['config']['target_frame']='at_t'; json.dump(d,open(p,'w'))" "$OUT/own-read/dataset_manifest.json"
"$PIA" evaluate --model "$OUT/own-read" --data "$OUT/winfresh6c_at" --split all --out "$OUT/eval-own-read"
"$PIA" evaluate --model "$OUT/default-model-at" --data "$OUT/winfresh6c_at" --split all --out "$OUT/eval-at"
DATE=$(date +%F) python3 "$HERE/fresh.py" "$OUT/eval-own-read/evaluation.json" "$OUT/eval-at/evaluation.json" > "$HERE/fresh.json"
