#!/usr/bin/env bash
# Plan quality of the paper-budget planners, offline: `afbench planner eval` of every 50k-update
# planner in the cache for halfcheetah-medium, hopper-medium and walker2d-medium, on the
# trajectories its pretraining held out. AFDT with the exact and the sliding KV cache,
# AF-Imitation, and AFTT at the paper's search and at each cheaper setting below. A planner not
# in the cache is skipped with a line saying how to make it (nothing is pretrained here).
# One JSON per (task, setting) in this folder; table.py makes the README's table from them.
# Usage: reports/results/planner-quality/run.sh AFBENCH_BINARY
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
afb="${1:?usage: $0 AFBENCH_BINARY}"
afb="$(cd "$(dirname "$afb")" && pwd)/$(basename "$afb")"

# name, then the planner eval flags
settings=(
  "afdt --planner afdt"
  "afdt-sliding --planner afdt --sliding-cache"
  "imi --planner imi"
  "tt-paper --planner tt"
  "tt-b8x2-h3 --planner tt --tt-beam 8 --tt-expansion 2 --tt-horizon 3"
  "tt-b8x2-h3-r3 --planner tt --tt-beam 8 --tt-expansion 2 --tt-horizon 3 --tt-replan-every 3"
  "tt-quick --planner tt --tt-beam 4 --tt-expansion 1 --tt-horizon 2 --tt-context 2 --tt-replan-every 2 --tt-weight-bits 16"
)
for task in halfcheetah-medium hopper-medium walker2d-medium; do
  for s in "${settings[@]}"; do
    read -r name flags <<<"$s"
    out="$here/$task-$name.json"
    if [ -f "$out" ]; then echo "$task $name: kept ($out)"; continue; fi
    # shellcheck disable=SC2086
    if ! "$afb" planner eval --task "$task" $flags --threads 1 --out "$out.tmp" 2>"$here/.err"; then
      echo "$task $name: skipped: $(tail -n 1 "$here/.err")"
      rm -f "$out.tmp"
      continue
    fi
    mv "$out.tmp" "$out"
  done
done
rm -f "$here/.err"
