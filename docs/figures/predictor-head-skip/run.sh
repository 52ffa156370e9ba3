#!/bin/bash
# The head that reads the newest frame (docs/predictor-ablation.md, "A head that reads the
# newest frame"): the windows of predictor-inputs-net (the verdict's cohort with the
# partner and the plan, the targets in their own frames as that campaign had them),
# cross-validated with that campaign's training config and `model.head_skip = true`, one
# seed (7, in the first place: the same validation rotation as that campaign's seed 7),
# then paired fold by fold with it by predictor-select/compare.py --cross.
#   PIA=target/release/pia WIN=inputs-net/win6in OUT=head-skip docs/figures/predictor-head-skip/run.sh
set -euo pipefail
PIA=${PIA:-target/release/pia}
WIN=${WIN:-inputs-net/win6in}
OUT=${OUT:-head-skip}
SEEDS=${SEEDS:-7}
HERE=$(cd "$(dirname "$0")" && pwd)
mkdir -p "$OUT"
python3 - "$HERE/../predictor-inputs-net/cv.json" "$OUT/skip.json" <<'PY'
import json, sys
t = json.load(open(sys.argv[1]))["train"]
t["model"]["head_skip"] = True
json.dump(t, open(sys.argv[2], "w"), indent=1)
PY
"$PIA" cv --data "$WIN" --out "$OUT/cv" --seeds "$SEEDS" --select-by volunteers --config "$OUT/skip.json"
cp "$OUT/cv/cv.json" "$OUT/cv/cv.md" "$HERE/"
python3 "$HERE/../predictor-select/compare.py" "$HERE/../predictor-inputs-net/cv.json" "$OUT/cv/cv.json" --labels inputs,head_skip --cross > "$HERE/compare.json"
