#!/bin/bash
# Hopper SAC on MuJoCo 2.2's capsule inertias (exact) and on MuJoCo <= 2.1.1's (legacy: the
# dynamics of the gym-era SB3 curves and of D4RL's data), SB3 defaults otherwise
# (learning_starts 100, train_every 1), 100k env steps, 10 deterministic episodes every 5k
# steps. Two runs at a time, one thread each. Resumable: rerunning continues each run from its
# last checkpoint, and finished runs are skipped.
#   AFBENCH=<binary> CELLS="legacy:0 legacy:1 exact:0" \
#     reports/results/sac-learning/run_inertia_ab.sh
set -euo pipefail
cd "$(dirname "$0")/../../.."
export AFBENCH=${AFBENCH:-./afbench}
CELLS=${CELLS:-"legacy:0 legacy:1 legacy:2 exact:0 exact:1 exact:2"}
one() {
  local inertia=${1%%:*} seed=${1##*:}
  "$AFBENCH" train --env hopper --method sac --seed "$seed" --steps 100000 --train-every 1 \
    --capsule-inertia "$inertia" --eval-every 5000 --eval-episodes 10 --checkpoint-every 25000 \
    --threads 1 \
    --run-dir "reports/results/sac-learning/runs-inertia/$inertia/hopper/sac/seed-$seed" \
    --progress never
}
export -f one
printf '%s\n' $CELLS | xargs -P 2 -I{} bash -c 'one {}'
