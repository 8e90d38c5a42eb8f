#!/usr/bin/env bash
# antmaze at the paper's budget (the paper preset: 1M env steps, evaluation every 10k steps over
# 10 episodes, 50k-update planners with checkpoints at 3k, 5k, 10k, 15k, 30k and 50k):
#   antmaze-umaze          SAC and AF-Guide, seeds 0-4
#   antmaze-umaze-diverse  AF-Guide, seeds 0-4 (same env as antmaze-umaze: its SAC is shared)
# and the AF-Imitation planners of both files (50k updates), for the planner pictures.
# Two lanes of one thread each:
#   lane 1: the SAC cells (no planner), then the antmaze-umaze-diverse dataset and planner, then
#           diverse cells 0, 2, 4, 3
#   lane 2: the antmaze-umaze dataset and planner, the AF-Guide cells, then (once lane 1's
#           diverse planner is made) diverse cell 1
# then whatever is left of the diverse sweep on both lanes, and the AF-Imitation planners.
# Resumable: run it again after any stop; finished cells are kept, checkpointed ones resume
# (a stopped pretraining resumes from its state file; a planner is cached once made).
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
diverse_planner_done() { grep -qs '"state": *"done"' "$here/antmaze-umaze-diverse/state/pretrain-0.json"; }
imi() {  # an AF-Imitation planner at the paper's budget; its table kept beside the sweep's
  mkdir -p "$here/planners"
  nice "$afb" pretrain --task "$1" --planner imi --updates 50000 --threads 1 --progress never \
    > "$here/planners/$1-imi.txt.tmp"
  mv "$here/planners/$1-imi.txt.tmp" "$here/planners/$1-imi.txt"
}

umaze --dry-run >/dev/null        # writes (or checks) the manifest: SAC even cells, AF-Guide odd
diverse --dry-run >/dev/null
(
  umaze --jobs 1 --cells 0,2,4,6,8
  diverse_planner_done || nice "$afb" sweep pretrain "$here/antmaze-umaze-diverse" --index 0 --threads 1
  diverse --jobs 1 --cells 0,2,4,3
) &
lane1=$!
umaze --jobs 1 --cells 1,3,5,7,9
until diverse_planner_done; do sleep 60; done
diverse --jobs 1 --cells 1
wait "$lane1"
diverse --jobs 2                  # anything a stop left over
imi antmaze-umaze &
imi antmaze-umaze-diverse
wait
