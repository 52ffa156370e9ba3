#!/usr/bin/env bash
# Issue 34, item 8: a model trained on all six scenarios, scored per scenario on held-out volunteers.
set -euo pipefail
B=${PIA:-target/release/pia}; W=${OUT:-six}
rm -rf $W/data $W/all $W/win_* $W/model_all $W/eval_*
for k in 1 2 3 4 5 6; do
  $B simulate --scenario $k --volunteers 24 --runs 2 --seed 71 --out $W/data/exp$k --jobs 1 > $W/sim_exp$k.log 2>&1
done
mkdir -p $W/all
for k in 1 2 3 4 5 6; do ln -s $W/data/exp$k/*.mcap $W/all/; done
$B dataset build --runs $W/all --out $W/win_all > $W/build_all.log 2>&1
for k in 1 2 3 4 5 6; do $B dataset build --runs $W/data/exp$k --out $W/win_exp$k > $W/build_exp$k.log 2>&1; done
( time $B train --data $W/win_all --out $W/model_all --select-by windows ) > $W/train.log 2>&1
for k in 1 2 3 4 5 6; do $B evaluate --model $W/model_all --data $W/win_exp$k --split test --out $W/eval_exp$k > $W/eval_exp$k.log 2>&1; done
echo done > $W/done
