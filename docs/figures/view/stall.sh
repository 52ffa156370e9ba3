#!/usr/bin/env bash
# A viewer that stops reading for the whole of a 45 s run, beside one that reads:
# `pia sim --live --view` held to real time in lock-step with `pia control`, the
# Foxglove project's npm client (tests/node/view_client.mjs) twice on the lab's view,
# one in `stall` mode (it subscribes, then pauses its socket until the run ends).
# Writes stall.json: the lab's tick counters (what the stall cost the robot), the view's
# counters (the stalled client's drops), the reading client's rates and latency.
# usage: docs/figures/view/stall.sh [PIA binary]   (from the repository's root; npm ci in tests/node first)
. "$(dirname "$0")/lib.sh"
Z=$(port); V=$(port)
$PIA sim --live --scenario 3 --condition baseline --timeout-s 45 \
  --listen tcp/127.0.0.1:$Z --view 127.0.0.1:$V --out "$W/run" > "$W/sim.log" 2>&1 &
SIM=$!
sleep 1
node tests/node/view_client.mjs ws://127.0.0.1:$V "$W/reader.json" 120 read &
node tests/node/view_client.mjs ws://127.0.0.1:$V "$W/staller.json" 120 stall &
STALLER=$!
while [ ! -e "$W/reader.json.ready" ] || [ ! -e "$W/staller.json.ready" ]; do sleep 0.1; done
$PIA control --scenario 3 --condition baseline --sim-time --connect tcp/127.0.0.1:$Z \
  --report "$W/control.json" > "$W/control.log" 2>&1 &
CTL=$!
wait $SIM
kill -INT $CTL; sleep 2; kill $STALLER 2>/dev/null || true; sleep 1; kill -INT $(jobs -p) 2>/dev/null || true; sleep 1
python3 - "$W" "$OUT/stall.json" "$PIA" <<'PY'
import json, sys, platform, os, datetime, subprocess
w, out, pia = sys.argv[1:]
def q(xs, p):
    xs = sorted(xs); return xs[min(len(xs) - 1, int(p * len(xs)))]
r = json.load(open(f"{w}/run/result.json"))
v = json.load(open(f"{w}/reader.json"))
rows = {}
for t, s in v["topics"].items():
    x = s["recvMs"]; inner = [y for y in x if x[0] + 1000 <= y <= x[-1] - 1000]
    hz = (len(inner) - 1) / ((inner[-1] - inner[0]) / 1000) if len(inner) > 2 else None
    rows[t] = {"messages": s["count"], "rate_hz": hz, "latency_ms_p99": q(s["latencyMs"], 0.99)}
all_lat = [x for s in v["topics"].values() for x in s["latencyMs"]]
cpu = subprocess.run(["sh", "-c", "grep -m1 'model name' /proc/cpuinfo | cut -d: -f2"], capture_output=True, text=True).stdout.strip()
res = {"command": "docs/figures/view/stall.sh " + pia, "date": datetime.date.today().isoformat(),
       "machine": {"cpus": os.cpu_count(), "cpu": cpu, "kernel": platform.release()},
       "stalled_for_s": "the whole run (45 simulated s held to real time)",
       "lab": {k: r["live"].get(k) for k in ["ticks", "command_timeouts", "prediction_timeouts", "bad_commands", "bad_protocol"]},
       "view": r["view"], "reader": {"reason": v["reason"], "errors": v["errors"], "all_topics_latency_ms_p99": q(all_lat, 0.99), "topics": rows}}
json.dump(res, open(out, "w"), indent=1)
print(json.dumps({"lab": res["lab"], "client_dropped": r["view"]["client_dropped"], "dropped": r["view"]["dropped"], "reader_p99": res["reader"]["all_topics_latency_ms_p99"]}))
PY
