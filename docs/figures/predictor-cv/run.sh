#!/bin/bash
# The cross-validation of docs/predictor-ablation.md on the runs of pia's partnership
# controller as of 2026-12-24: scenario 6, 24 volunteers × 3 runs (seed 34), 6 folds ×
# seeds 7, 8 and 9 (a rerun resumes the campaign: finished folds are kept), then the
# default `pia train` model scored once on a fresh cohort (seed 3401). `--select-by windows`:
# the default when this was made (since, `volunteers`: docs/figures/predictor-select/).
#   PIA=target/release/pia OUT=cv docs/figures/predictor-cv/run.sh
set -euo pipefail
PIA=${PIA:-target/release/pia}
OUT=${OUT:-cv}
SEEDS=${SEEDS:-7,8,9}
mkdir -p "$OUT" && cd "$OUT"
[ -d runs6 ] || "$PIA" simulate --scenario 6 --volunteers 24 --runs 3 --seed 34 --out runs6
[ -d win6 ] || "$PIA" dataset build --runs runs6 --out win6
"$PIA" cv --data win6 --out cv6 --seeds "$SEEDS" --select-by windows
[ -d fresh6 ] || "$PIA" simulate --scenario 6 --volunteers 40 --runs 3 --seed 3401 --out fresh6
[ -d winfresh ] || "$PIA" dataset build --runs fresh6 --out winfresh
[ -f default-model/training.json ] || "$PIA" train --data win6 --out default-model --select-by windows
"$PIA" evaluate --model default-model --data winfresh --split all --out fresh-eval
