#!/usr/bin/env bash
# antmaze at the paper's budget (the paper preset: 1M env steps, evaluation every 10k steps over
# 10 episodes, 50k-update planners with checkpoints at 3k, 5k, 10k, 15k, 30k and 50k):
#   antmaze-umaze          SAC and AF-Guide, seeds 0-4
#   antmaze-umaze-diverse  AF-Guide, seeds 0-4 (same env as antmaze-umaze: its SAC is shared)
# Two lanes of one thread each: the SAC cells need no planner, so they start at once in one lane
# while the other makes the antmaze-umaze dataset and planner, then runs the AF-Guide cells.
# The antmaze-umaze-diverse sweep follows on both lanes.
# Resumable: run it again after any stop; finished cells are kept, checkpointed ones resume
# (pretraining has no checkpoints: a stop during it restarts that planner; cached once made).
# Usage: reports/results/paper-budget/run-antmaze.sh AFBENCH_BINARY
#   (a pinned copy, runs/bin/afbench-<commit>)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../../.." && pwd)"
afb="${1:-${AFB:-}}"
[ -n "$afb" ] || { echo "usage: $0 AFBENCH_BINARY (a pinned copy, runs/bin/afbench-<commit>)" >&2; exit 2; }
cd "$root"
data() { "$afb" dataset info --task "$1" >/dev/null 2>&1 || nice "$afb" dataset make --task "$1" --threads "$2"; }
pretrain() { nice "$afb" pretrain --task "$1" --planner afdt --updates 50000 --threads "$2" --progress never; }
umaze() {
  nice "$afb" sweep --tasks antmaze-umaze --methods sac,af-guide --seeds 0-4 --preset paper \
    --backend local --jobs 1 --threads 1 --progress never --out "$here/antmaze-umaze" "$@"
}
umaze --dry-run >/dev/null   # writes (or checks) the manifest: cells 0-4 SAC, 5-9 AF-Guide
umaze --cells 0-4 &          # lane 1
sac=$!
data antmaze-umaze 1         # lane 2
pretrain antmaze-umaze 1
umaze --cells 5-9
wait "$sac"
data antmaze-umaze-diverse 2
pretrain antmaze-umaze-diverse 2
nice "$afb" sweep --tasks antmaze-umaze-diverse --methods af-guide --seeds 0-4 --preset paper \
  --backend local --jobs 2 --threads 1 --progress never --out "$here/antmaze-umaze-diverse"
