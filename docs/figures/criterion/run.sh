#!/bin/bash
# The force model's and the simulated lab's criterion benchmarks, their raw estimates
# collected into docs/figures/criterion/criterion.json (docs/performance.md quotes it;
# tests/it/figures.rs checks the page against it). Run on an otherwise idle machine:
#   docs/figures/criterion/run.sh
set -euo pipefail
cd "$(dirname "$0")/../../.."
log=$(mktemp)
trap 'rm -f "$log"' EXIT
cargo bench -p pia-forcemodel --bench step 2>&1 | tee -a "$log"
cargo bench -p pia-sim --bench sim 2>&1 | tee -a "$log"
# Writing and reading a 600 s run through a file (an ignored test: a measurement).
cargo test -p pia-recordings --release --test it -- --ignored --nocapture throughput 2>&1 | tee -a "$log"
# The preliminary round through the CLI, MCAPs written, on both cores.
cargo build --release --bin pia
runs=$(mktemp -d)
start=$(date +%s.%N)
target/release/pia simulate --scenario 6 --volunteers 13 --runs 3 --out "$runs/round" > /dev/null
echo "pia simulate 13 x 3: $(echo "$(date +%s.%N) - $start" | bc) s wall, $(ls "$runs/round"/*.mcap | wc -l) runs" | tee -a "$log"
rm -rf "$runs"
python3 docs/figures/criterion/collect.py "$log" > docs/figures/criterion/criterion.json
