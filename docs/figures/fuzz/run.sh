#!/usr/bin/env bash
# A mutational fuzz campaign of every target (the stable driver, release build), written
# with the machine, the date and the command to docs/figures/fuzz/campaign-<date>.json.
# usage: docs/figures/fuzz/run.sh EXECS SECONDS [TARGET...]   (run from the repository's root)
# OUT=FILE names the log (default: campaign-<date>.json, replaced if it exists).
set -euo pipefail
EXECS=${1:-1000000}; SECONDS_CAP=${2:-600}; shift 2 || true
OUT=${OUT:-docs/figures/fuzz/campaign-$(date -u +%F).json}
TARGETS=(); for t in "$@"; do TARGETS+=(--target "$t"); done
cargo build --release -p pia-fuzz
W=$(mktemp); trap 'rm -f "$W"' EXIT
status=0
nice target/release/pia-fuzz --execs "$EXECS" --seconds "$SECONDS_CAP" --json "$W" "${TARGETS[@]}" || status=$?
python3 - "$W" "$OUT" "$EXECS $SECONDS_CAP $*" <<'PY'
import json, sys, platform, os, datetime, subprocess
w, out, args = sys.argv[1:]
doc = json.load(open(w))
cpu = subprocess.run(["sh", "-c", "grep -m1 'model name' /proc/cpuinfo | cut -d: -f2"], capture_output=True, text=True).stdout.strip()
doc = {"command": "docs/figures/fuzz/run.sh " + args.strip(), "date": datetime.date.today().isoformat(),
       "machine": {"cpus": os.cpu_count(), "cpu": cpu, "kernel": platform.release()}, **doc}
json.dump(doc, open(out, "w"), indent=1)
print(out)
PY
exit $status
