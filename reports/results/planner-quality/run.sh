#!/usr/bin/env bash
# Plan quality of the paper-budget planners, offline: `afbench planner eval` of every 50k-update
# planner in the cache for halfcheetah-medium, hopper-medium and walker2d-medium, on the
# trajectories its pretraining held out. AFDT with the exact and the sliding KV cache,
# AF-Imitation, and AFTT at the paper's search and at each cheaper setting below. A planner not
# in the cache is skipped with a line saying how to make it (nothing is pretrained here).
# One JSON per (task, setting) in this folder; table.py makes the README's table from them.
# Evaluations run JOBS at a time (default 2), each on one thread, the costliest first.
# Usage: reports/results/planner-quality/run.sh AFBENCH_BINARY [JOBS]
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
afb="${1:?usage: $0 AFBENCH_BINARY [JOBS]}"
afb="$(cd "$(dirname "$afb")" && pwd)/$(basename "$afb")"
jobs="${2:-2}"

# The AFTT rows plan along a subset of the held-out trajectories: the paper's search costs about
# 0.1 s per planned step on one thread, 3 hours for all of hopper-medium's 105k steps. The subset
# is 30 whole trajectories at evenly spaced ranks of their return (16k to 30k planned steps, 28
# to 53 minutes at the paper's search). The AFDT and AF-Imitation planners are scored on it too,
# so every planner has a row on the same steps; for AFDT it gives the full set's errors within
# 4% (error on all: 0.324 against 0.328 on hopper-medium, 0.718 against 0.707 on
# walker2d-medium, 0.575 against 0.575 on halfcheetah-medium).
subset="--trajectories 30"
# name, then the planner eval flags
settings=(
  "afdt --planner afdt"
  "afdt-sliding --planner afdt --sliding-cache"
  "imi --planner imi"
  "afdt-subset --planner afdt $subset"
  "imi-subset --planner imi $subset"
)
while read -r name flags; do  # the AFTT searches (tt-searches.txt)
  settings+=("$name --planner tt $flags $subset")
done < <(grep -v '^#' "$here/tt-searches.txt")
evaluate() {  # task name flags...: one row, kept when its JSON is there
  local task="$1" name="$2" out="$here/$1-$2.json" err="$here/.err-$1-$2"
  shift 2
  if [ -f "$out" ]; then echo "$task $name: kept ($out)"; return 0; fi
  if ! "$afb" planner eval --task "$task" "$@" --threads 1 --out "$out.tmp" 2>"$err"; then
    echo "$task $name: skipped: $(tail -n 1 "$err")"
    rm -f "$out.tmp" "$err"
    return 0
  fi
  mv "$out.tmp" "$out"
  rm -f "$err"
}
# the AFTT searches first (the paper's the costliest), then the rest; JOBS at a time
order=()
for s in "${settings[@]}"; do [[ "$s" == tt-* ]] && order+=("$s"); done
for s in "${settings[@]}"; do [[ "$s" == tt-* ]] || order+=("$s"); done
for s in "${order[@]}"; do
  for task in halfcheetah-medium hopper-medium walker2d-medium; do
    read -r name flags <<<"$s"
    while [ "$(jobs -rp | wc -l)" -ge "$jobs" ]; do wait -n || true; done
    # shellcheck disable=SC2086
    evaluate "$task" "$name" $flags &
  done
done
wait
