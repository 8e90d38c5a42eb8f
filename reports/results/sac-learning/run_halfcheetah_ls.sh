#!/bin/bash
# HalfCheetah SAC, SB3 defaults (train_every 1) with learning_starts 100 (SB3's default) or
# 10000 (rl-zoo's, and the 10k random steps of the published jrlzoo curves in published/),
# 100k env steps, 10 deterministic episodes every 5k steps. Two runs at a time, one thread each.
# Resumable: rerunning continues each run from its last checkpoint; finished runs are skipped.
#   AFBENCH=<binary> CELLS="100:3 10000:0" reports/results/sac-learning/run_halfcheetah_ls.sh
set -euo pipefail
cd "$(dirname "$0")/../../.."
export AFBENCH=${AFBENCH:-./afbench}
CELLS=${CELLS:-"10000:0 10000:1 10000:2 10000:3 10000:4 100:3 100:4"}
one() {
  local ls=${1%%:*} seed=${1##*:}
  "$AFBENCH" train --env halfcheetah --method sac --seed "$seed" --steps 100000 --train-every 1 \
    --learning-starts "$ls" --eval-every 5000 --eval-episodes 10 --checkpoint-every 25000 \
    --threads 1 --run-dir "reports/results/sac-learning/runs-hc/ls$ls/halfcheetah/sac/seed-$seed" \
    --progress never
}
export -f one
printf '%s\n' $CELLS | xargs -P 2 -I{} bash -c 'one {}'
