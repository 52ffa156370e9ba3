#!/usr/bin/env bash
# The live view measured from an independent client: `pia sim --live --view` in lock-step
# with `pia serve` (docs/models/exp6) and `pia control --view`, the Foxglove project's npm
# client (tests/node/view_client.mjs) on each view, 30 simulated seconds held to real time.
# Writes latency.json: per topic, the messages, the rate and the latency from the message
# handed to the view to its arrival at the client (p50, p99, max), with the machine.
# usage: docs/figures/view/run.sh [PIA binary]   (run from the repository's root; npm ci in tests/node first)
. "$(dirname "$0")/lib.sh"
Z=$(port); V1=$(port); V2=$(port)
$PIA sim --live --scenario 6 --condition predictor --wait-for-predictor --timeout-s 30 \
  --listen tcp/127.0.0.1:$Z --view 127.0.0.1:$V1 --out "$W/run" > "$W/sim.log" 2>&1 &
SIM=$!
sleep 1
$PIA serve --model docs/models/exp6 --connect tcp/127.0.0.1:$Z > "$W/serve.log" 2>&1 &
$PIA control --scenario 6 --condition predictor --sim-time --connect tcp/127.0.0.1:$Z \
  --view 127.0.0.1:$V2 --report "$W/control.json" > "$W/control.log" 2>&1 &
CTL=$!
sleep 1
node tests/node/view_client.mjs ws://127.0.0.1:$V1 "$W/lab.json" 120 read &
node tests/node/view_client.mjs ws://127.0.0.1:$V2 "$W/controller.json" 120 read &
wait $SIM
kill -INT $CTL; sleep 2; kill -INT $(jobs -p) 2>/dev/null || true; sleep 1
python3 - "$W" "$OUT/latency.json" "$PIA" <<'PY'
import json, sys, platform, os, datetime, subprocess
w, out, pia = sys.argv[1:]
def q(xs, p):
    xs = sorted(xs); return xs[min(len(xs) - 1, int(p * len(xs)))]
res = {"command": "docs/figures/view/run.sh " + pia, "date": datetime.date.today().isoformat(),
       "machine": {"cpus": os.cpu_count(), "cpu": subprocess.run(["sh", "-c", "grep -m1 'model name' /proc/cpuinfo | cut -d: -f2"], capture_output=True, text=True).stdout.strip(),
                   "kernel": platform.release()},
       "sim": json.load(open(f"{w}/run/result.json"))["view"], "control": json.load(open(f"{w}/control.json"))["view"], "views": {}}
for name in ["lab", "controller"]:
    v = json.load(open(f"{w}/{name}.json"))
    rows = {}
    for t, s in v["topics"].items():
        r = s["recvMs"]; inner = [x for x in r if r[0] + 1000 <= x <= r[-1] - 1000]
        hz = (len(inner) - 1) / ((inner[-1] - inner[0]) / 1000) if len(inner) > 2 else None
        rows[t] = {"messages": s["count"], "decode_errors": s["decodeErrors"], "rate_hz": hz,
                   "latency_ms_p50": q(s["latencyMs"], 0.5), "latency_ms_p99": q(s["latencyMs"], 0.99), "latency_ms_max": max(s["latencyMs"])}
    all_lat = [x for s in v["topics"].values() for x in s["latencyMs"]]
    res["views"][name] = {"reason": v["reason"], "errors": v["errors"], "all_topics_latency_ms_p99": q(all_lat, 0.99), "topics": rows}
json.dump(res, open(out, "w"), indent=1)
print(json.dumps({k: (v["all_topics_latency_ms_p99"], v["reason"]) for k, v in res["views"].items()}))
PY
