#!/bin/bash
# The fleet table of docs/fleet.md: `pia bench fleet` for 2x100, 3x150, 2x200 and 2x300
# robots (the first service stopped half-way), one JSON list of the four reports.
#   PIA=target/release/pia docs/figures/bench_fleet.sh > docs/figures/bench_fleet.json
set -euo pipefail
PIA=${PIA:-target/release/pia}
echo "["
first=1
for case in "2 100" "3 150" "2 200" "2 300"; do
  set -- $case
  [ $first = 1 ] || echo ","
  first=0
  "$PIA" bench fleet --services "$1" --robots "$2" --seconds 10 --stop-after 5
done
echo "]"
