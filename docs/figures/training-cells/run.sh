#!/bin/bash
# Training's grids straight from the packed bits (no dense grid) against the build before
# it: interleaved runs of `pia train --epochs 2` on a small window set (scenario 6,
# 6 volunteers × 1 run, seed 5), each epoch's validation MAE and windows/s to ab.json.
#   OLD=path/to/pia-before NEW=target/release/pia docs/figures/training-cells/run.sh
set -euo pipefail
OLD=${OLD:?the build before}; NEW=${NEW:-target/release/pia}
out=$(cd "$(dirname "$0")" && pwd)
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
"$NEW" simulate --scenario 6 --volunteers 6 --runs 1 --seed 5 --out "$work/runs" > /dev/null
"$NEW" dataset build --runs "$work/runs" --out "$work/win" > /dev/null
for i in 1 2 3; do
  for b in old new; do
    bin=$OLD; [ $b = new ] && bin=$NEW
    "$bin" train --data "$work/win" --out "$work/$b-$i" --epochs 2 > /dev/null 2>&1
  done
done
python3 - "$work" "$out/ab.json" <<'PY'
import json, sys
work, dst = sys.argv[1], sys.argv[2]
runs = []
for i in (1, 2, 3):
    for b in ("old", "new"):
        t = json.load(open(f"{work}/{b}-{i}/training.json"))
        runs.append({"build": b, "run": i, "epochs": [{"epoch": e["epoch"], "val_mae_n": e["val_mae_n"], "windows_per_s": e["windows_per_s"]} for e in t["epochs"]]})
import datetime, platform, os
json.dump({"command": "docs/figures/training-cells/run.sh", "date": datetime.date.today().isoformat(), "machine": f"{os.cpu_count()} cores, {platform.machine()}", "what": "pia train --epochs 2, interleaved old/new, scenario 6 6x1 seed 5", "runs": runs}, open(dst, "w"), indent=1)
PY
echo "$out/ab.json"
