#!/bin/bash
# Hopper SAC with rl-zoo's learning_starts 10000 (SB3 defaults otherwise, train_every 1), 100k env
# steps, the same evaluation as runs/ (10 deterministic episodes every 5k steps). Two runs at a
# time, one thread each. Resumable: rerunning continues each run from its last checkpoint, and
# finished runs are skipped. Seeds 0-2 were run first (build bdd4102), seeds 3-7 later (b45ea71).
#   AFBENCH=<binary> SEEDS="3 4 5 6 7" reports/results/sac-learning/run_ls10k.sh
set -euo pipefail
cd "$(dirname "$0")/../../.."
export AFBENCH=${AFBENCH:-./afbench}
SEEDS=${SEEDS:-"0 1 2"}
one() {
  "$AFBENCH" train --env hopper --method sac --seed "$1" --steps 100000 --learning-starts 10000 \
    --train-every 1 --eval-every 5000 --eval-episodes 10 --checkpoint-every 25000 --threads 1 \
    --run-dir "reports/results/sac-learning/runs-ls10k/hopper/sac/seed-$1" --progress never
}
export -f one
printf '%s\n' $SEEDS | xargs -P 2 -I{} bash -c 'one {}'
