#!/usr/bin/env bash
# antmaze at the paper's budget (the paper preset: 1M env steps, evaluation every 10k steps over
# 10 episodes, 50k-update planners with checkpoints at 3k, 5k, 10k, 15k, 30k and 50k):
#   antmaze-umaze          SAC and AF-Guide, seeds 0-4
#   antmaze-umaze-diverse  AF-Guide, seeds 0-4 (same env as antmaze-umaze: its SAC is shared)
# Two lanes of one thread each. The SAC cells need no planner, so they start at once in one lane
# while the other makes the antmaze-umaze dataset and planner and then runs the AF-Guide cells;
# the antmaze-umaze-diverse sweep follows on both lanes.
# Resumable: run it again after any stop; finished cells are kept, checkpointed ones resume
# (pretraining has no checkpoints: a stop during it restarts that planner; cached once made).
# Usage: reports/results/paper-budget/run-antmaze.sh AFBENCH_BINARY
#   (a pinned copy, runs/bin/afbench-<commit>)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
afb="${1:-${AFB:-}}"
[ -n "$afb" ] || { echo "usage: $0 AFBENCH_BINARY (a pinned copy, runs/bin/afbench-<commit>)" >&2; exit 2; }
afb="$(cd "$(dirname "$afb")" && pwd)/$(basename "$afb")"
cd "$here/../../.."
sweep() { nice "$afb" sweep --preset paper --backend local --threads 1 --progress never "$@"; }
umaze() { sweep --tasks antmaze-umaze --methods sac,af-guide --seeds 0-4 --out "$here/antmaze-umaze" "$@"; }
diverse() { sweep --tasks antmaze-umaze-diverse --methods af-guide --seeds 0-4 --out "$here/antmaze-umaze-diverse" "$@"; }

umaze --dry-run >/dev/null        # writes (or checks) the manifest: SAC even cells, AF-Guide odd
umaze --jobs 1 --cells 0,2,4,6,8 &  # lane 1: SAC
sac=$!
umaze --jobs 1 --cells 1,3,5,7,9    # lane 2: dataset, planner (one thread), AF-Guide
wait "$sac"
diverse --dry-run >/dev/null
nice "$afb" sweep pretrain "$here/antmaze-umaze-diverse" --index 0 --threads 2   # both cores
diverse --jobs 2
