#!/usr/bin/env bash
# The planners the AF-Guide[TT] ablation and the offline plan-quality table need beyond the
# locomotion study's: AF-Imitation and AFTT on halfcheetah-medium, hopper-medium and
# walker2d-medium, 50k updates each (the paper's), into the planner cache, where the later
# AF-Guide[TT] sweeps and `reports/results/planner-quality/run.sh` find them. The AF-Imitation
# ones come first (about half an hour each on 2 threads), then AFTT, hopper-medium first (the
# task of the paper-search anchor run).
# Resumable: a stopped pretraining keeps its training state and the next call resumes it; a made
# planner is found cached. Each call appends what it did (cached or trained, the update it
# resumed at, its seconds) as one JSON line to planners/<task>-<kind>.jsonl: a planner's
# training time is the sum of its lines' seconds.
# Usage: reports/results/paper-budget/run-tt-planners.sh AFBENCH_BINARY [THREADS]
#   AFBENCH_BINARY: a pinned copy, runs/bin/afbench-<commit>; THREADS per pretraining (default 2)
set -euo pipefail
{ # read whole before it runs: editing this file cannot disturb a running pretraining
here="$(cd "$(dirname "$0")" && pwd)"
# shellcheck source=common.sh
source "$here/common.sh"
afb="$(pinned_binary "$0 AFBENCH_BINARY [THREADS]" "${1:-}")" || exit 2
threads="${2:-2}"
cd "$here/../../.."
mkdir -p "$here/planners"
for job in imi:halfcheetah-medium imi:hopper-medium imi:walker2d-medium \
           tt:hopper-medium tt:halfcheetah-medium tt:walker2d-medium; do
  kind="${job%%:*}" task="${job#*:}"
  call="$(mktemp)"
  echo "pretrain $task $kind ($(date -u +%FT%TZ))"
  nice "$afb" pretrain --task "$task" --planner "$kind" --updates 50000 --seed 0 \
    --threads "$threads" --progress never --record "$call"
  { tr -d '\n' < "$call"; echo; } >> "$here/planners/$task-$kind.jsonl"
  rm -f "$call"
done
exit 0
}
