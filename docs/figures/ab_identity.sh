#!/bin/bash
# Behaviour unchanged? The committed A/B tables of round 1 and round 2 made again by this
# build, compared byte for byte (docs/ab_round1/results.csv, docs/ab_round2/results.csv).
#   cargo build --release --bin pia && docs/figures/ab_identity.sh
set -euo pipefail
PIA=${PIA:-target/release/pia}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
"$PIA" ab --plan round1 --out "$out/round1" > /dev/null
"$PIA" ab --plan round2 --model docs/models/exp6 --out "$out/round2" > /dev/null
status=0
for r in round1 round2; do
  if cmp -s "$out/$r/results.csv" "docs/ab_$r/results.csv"; then
    echo "$r: results.csv byte-identical to docs/ab_$r/results.csv"
  else
    echo "$r: results.csv DIFFERS from docs/ab_$r/results.csv" >&2
    status=1
  fi
done
exit $status
