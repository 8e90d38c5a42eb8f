#!/bin/bash
# Hopper SAC with the entropy target of the published jrlzoo curves (-|A|/2 = -1.5, Dopamine's
# setting) instead of SB3's -|A| = -3, and jrlzoo's 10k random steps; SB3 defaults otherwise
# (train_every 1), 100k env steps, 10 deterministic episodes every 5k steps. Two runs at a time,
# one thread each. Resumable: rerunning continues each run from its last checkpoint.
#   AFBENCH=<binary> SEEDS="0 1 2 3 4" reports/results/sac-learning/run_target_entropy.sh
set -euo pipefail
cd "$(dirname "$0")/../../.."
export AFBENCH=${AFBENCH:-./afbench}
SEEDS=${SEEDS:-"0 1 2 3 4"}
one() {
  "$AFBENCH" train --env hopper --method sac --seed "$1" --steps 100000 --learning-starts 10000 \
    --target-entropy -1.5 --train-every 1 --eval-every 5000 --eval-episodes 10 \
    --checkpoint-every 25000 --threads 1 \
    --run-dir "reports/results/sac-learning/runs-te/ls10k-te1.5/hopper/sac/seed-$1" --progress never
}
export -f one
printf '%s\n' $SEEDS | xargs -P 2 -I{} bash -c 'one {}'
