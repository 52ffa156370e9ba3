#!/bin/bash
# A budget twice as long (docs/predictor-ablation.md, "A budget that converges with the
# inputs"): the windows of predictor-inputs-net (the verdict's cohort with the partner and
# the plan, the targets in their own frames as that campaign had them), cross-validated with
# that campaign's training config and `epochs = 24` (early stopping as before), one seed (7,
# in the first place: the same validation rotation as that campaign's seed 7), then paired
# fold by fold with it by predictor-select/compare.py --cross.
#   PIA=target/release/pia WIN=inputs-net/win6in OUT=budget docs/figures/predictor-budget/run.sh
set -euo pipefail
PIA=${PIA:-target/release/pia}
WIN=${WIN:-inputs-net/win6in}
OUT=${OUT:-budget}
SEEDS=${SEEDS:-7}
HERE=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$OUT"
python3 - "$HERE/../predictor-inputs-net/cv.json" "$OUT/long.json" <<'PY'
import json, sys
t = json.load(open(sys.argv[1]))["train"]
t["epochs"] = 24
json.dump(t, open(sys.argv[2], "w"), indent=1)
PY
"$PIA" cv --data "$WIN" --out "$OUT/cv" --seeds "$SEEDS" --select-by volunteers --config "$OUT/long.json"
cp "$OUT/cv/cv.json" "$OUT/cv/cv.md" "$HERE/"
python3 "$HERE/../predictor-select/compare.py" "$HERE/../predictor-inputs-net/cv.json" "$OUT/cv/cv.json" --labels inputs,epochs24 --cross > "$HERE/compare.json"
