#!/usr/bin/env bash
# Writes the window loader's seed with optional inputs, window/one_run_inputs.bin: a 4.1 s
# run of scenario 6 windowed with the partner's position and the plan, packed as the
# `window` target reads a set with inputs: [manifest length: u32 LE][manifest.json]
# [windows.bin length: u32 LE][windows.bin][inputs.bin].
#   crates/tools/fuzz/corpus/make_window_seeds.sh [PIA]   (from the repository's root)
set -euo pipefail
PIA=${1:-target/release/pia}
T=$(mktemp -d); trap 'rm -rf "$T"' EXIT
"$PIA" sim --scenario 6 --timeout-s 4.1 --out "$T/runs" > /dev/null
printf 'inputs = ["partner", "plan"]\ntrain_fraction = 1.0\nval_fraction = 0.0\ntest_fraction = 0.0\n' > "$T/in.toml"
"$PIA" dataset build --runs "$T/runs" --out "$T/w" --config "$T/in.toml" > /dev/null
python3 - "$T/w" crates/tools/fuzz/corpus/window/one_run_inputs.bin <<'PY'
import struct, sys
from pathlib import Path
w, out = Path(sys.argv[1]), sys.argv[2]
m, b, i = (w / "manifest.json").read_bytes(), (w / "windows.bin").read_bytes(), (w / "inputs.bin").read_bytes()
Path(out).write_bytes(struct.pack("<I", len(m)) + m + struct.pack("<I", len(b)) + b + i)
print(out, 8 + len(m) + len(b) + len(i), "bytes")
PY
