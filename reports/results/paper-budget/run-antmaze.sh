#!/usr/bin/env bash
# antmaze at the paper's budget (the paper preset: 1M env steps, evaluation every 10k steps over
# 10 episodes, 50k-update planners with checkpoints at 3k, 5k, 10k, 15k, 30k and 50k):
#   antmaze-umaze          SAC and AF-Guide, seeds 0-4
#   antmaze-umaze-diverse  AF-Guide, seeds 0-4 (same env as antmaze-umaze: its SAC is shared)
# Resumable: run it again after any stop; finished cells are kept, checkpointed ones resume.
# Usage: reports/results/paper-budget/run-antmaze.sh [AFBENCH_BINARY]
#   (default: runs/bin/afbench-<commit>, a pinned copy; two cells at a time, one thread each)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../../.." && pwd)"
afb="${1:-${AFB:-}}"
[ -n "$afb" ] || { echo "usage: $0 AFBENCH_BINARY (a pinned copy, runs/bin/afbench-<commit>)" >&2; exit 2; }
cd "$root"
# Each planner is trained on both cores just before its sweep (cached: a no-op once made);
# pretraining has no checkpoints, so a stop during it restarts that planner.
pretrain() { nice "$afb" pretrain --task "$1" --planner afdt --updates 50000 --threads 2 --progress never; }
pretrain antmaze-umaze
nice "$afb" sweep --tasks antmaze-umaze --methods sac,af-guide --seeds 0-4 --preset paper \
  --backend local --jobs 2 --progress never --out "$here/antmaze-umaze"
pretrain antmaze-umaze-diverse
nice "$afb" sweep --tasks antmaze-umaze-diverse --methods af-guide --seeds 0-4 --preset paper \
  --backend local --jobs 2 --progress never --out "$here/antmaze-umaze-diverse"
