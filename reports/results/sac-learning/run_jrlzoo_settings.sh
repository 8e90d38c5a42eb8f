#!/bin/bash
# Hopper SAC with the settings of the published jrlzoo curves that afbench can reproduce:
# 10k random steps, target entropy -|A|/2 = -1.5, orthogonal init (zero biases; gains sqrt 2,
# 5/3 for the mean head, 1 for the log_std head and the critic output); SB3 defaults otherwise
# (train_every 1, the actor's loss on the updated critics), 100k env steps, 10 deterministic
# episodes every 5k steps. Two runs at a time, one thread each. Resumable.
#   AFBENCH=<binary> SEEDS="0 1 2 3 4" reports/results/sac-learning/run_jrlzoo_settings.sh
set -euo pipefail
cd "$(dirname "$0")/../../.."
export AFBENCH=${AFBENCH:-./afbench}
SEEDS=${SEEDS:-"0 1 2 3 4"}
one() {
  "$AFBENCH" train --env hopper --method sac --seed "$1" --steps 100000 --learning-starts 10000 \
    --target-entropy -1.5 --init orthogonal --train-every 1 --eval-every 5000 --eval-episodes 10 \
    --checkpoint-every 25000 --threads 1 \
    --run-dir "reports/results/sac-learning/runs-te/ls10k-te1.5-orth/hopper/sac/seed-$1" \
    --progress never
}
export -f one
printf '%s\n' $SEEDS | xargs -P 2 -I{} bash -c 'one {}'
