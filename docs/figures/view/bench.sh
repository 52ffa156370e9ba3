#!/usr/bin/env bash
# What the live view costs the control loop, against the control step itself, measured
# interleaved (this machine's speed drifts): ROUNDS × (the view's bench, then the
# controller's step bench), criterion's mean and 95 % interval of each round kept.
# Writes docs/figures/view/bench.json. Needs Node.js and `npm ci` in tests/node (the
# one-client cases use the Foxglove project's own client).
# usage: docs/figures/view/bench.sh [ROUNDS]   (from the repository's root)
set -euo pipefail
ROUNDS=${1:-3}
OUT=docs/figures/view/bench.json
TMP=$(mktemp -d)
for r in $(seq 1 "$ROUNDS"); do
  cargo bench -q -p pia-view --bench view > "$TMP/view-$r.log" 2>&1
  cp -r target/criterion/view "$TMP/view-$r"
  cargo bench -q -p pia-forcemodel --bench step -- controller_step_666_beams_planner_cached > "$TMP/step-$r.log" 2>&1
  cp -r target/criterion/controller_step_666_beams_planner_cached "$TMP/step-$r"
done
python3 - "$TMP" "$ROUNDS" "$OUT" <<'PY'
import datetime, glob, json, os, platform, subprocess, sys
tmp, rounds, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
def est(d):
    e = json.load(open(os.path.join(d, "new", "estimates.json")))
    m = e["mean"]
    return {"mean_us": m["point_estimate"] / 1e3,
            "ci95_us": [m["confidence_interval"]["lower_bound"] / 1e3, m["confidence_interval"]["upper_bound"] / 1e3],
            "median_us": e["median"]["point_estimate"] / 1e3}
res = {"command": f"docs/figures/view/bench.sh {rounds}", "date": datetime.date.today().isoformat(),
       "machine": {"cpus": os.cpu_count(),
                   "cpu": subprocess.run(["sh", "-c", "grep -m1 'model name' /proc/cpuinfo | cut -d: -f2"], capture_output=True, text=True).stdout.strip(),
                   "kernel": platform.release()},
       "what": "per round, interleaved: the time the control loop spends handing one recorded exp6 tick (about 10 messages, the 666-beam scan included) to View::send, each tick followed by 2 ms for the publishing thread to drain (untimed) — handed_over: the message moved in (pia control, done with it), cloned: a copy sent (the lab, which still records it) — and the control step itself (pia-forcemodel's controller_step_666_beams_planner_cached); criterion mean, its 95 % interval and median [us]; share = view mean / step mean of the same round",
       "rounds": []}
for r in range(1, rounds + 1):
    cases = {os.path.basename(d): est(d) for d in sorted(glob.glob(f"{tmp}/view-{r}/send_one_tick_*"))}
    step = est(f"{tmp}/step-{r}")
    res["rounds"].append({"round": r, "view": cases, "controller_step": step,
                          "share_of_step_pct": {k: round(100 * v["mean_us"] / step["mean_us"], 2) for k, v in cases.items()}})
if os.path.exists(out):
    res["earlier"] = json.load(open(out))  # the previous file, kept whole
json.dump(res, open(out, "w"), indent=1)
print(json.dumps({r["round"]: r["share_of_step_pct"] for r in res["rounds"]}, indent=1))
PY
