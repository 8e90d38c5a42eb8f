#!/usr/bin/env bash
# Stages for commit what a study keeps of each finished cell: config.json, progress.csv,
# events.log and, on maze tasks, trajectories.csv (never checkpoints), plus each sweep's
# sweep.json. A cell is finished when its state file says done.
# Usage: reports/results/paper-budget/collect.sh   (then git commit)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
cd "$here"
for sweep in */sweep.json; do
  s="$(dirname "$sweep")"
  git add "$s/sweep.json"
  for st in "$s"/state/cell-*.json; do
    [ -f "$st" ] || continue
    grep -q '"state": *"done"' "$st" || continue
    i="${st##*/cell-}"; i="${i%.json}"
    dir="$(/usr/bin/python3 -c 'import json,sys; m=json.load(open(sys.argv[1])); print(m["cells"][int(sys.argv[2])]["dir"])' "$sweep" "$i")"
    for f in config.json progress.csv events.log trajectories.csv; do
      [ -f "$s/$dir/$f" ] && git add -f "$s/$dir/$f"
    done
  done
done
git status --short -- . | head -50
