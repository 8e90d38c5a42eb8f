#!/usr/bin/env bash
# Stages for commit what a study keeps of each finished cell: config.json, progress.csv,
# events.log, on maze tasks trajectories.csv, and for guided runs pretrain.json (never
# checkpoints), plus each sweep's sweep.json and its planners' first pretraining records. A cell is
# finished when its state file says done.
# Usage: reports/results/paper-budget/collect.sh   (then git commit)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
cd "$here"
for sweep in */sweep.json; do
  s="$(dirname "$sweep")"
  git add "$s/sweep.json"
  # each planner's pretraining record (updates, wall time, command), staged once: a later cell's
  # "already cached" call writes the record again with its own command, so a committed record
  # is put back to its committed text rather than staged again
  for p in "$s"/*/pretrain-[a-z]*.json; do
    [ -f "$p" ] || continue
    if git ls-files --error-unmatch -- "$p" > /dev/null 2>&1; then
      git diff --quiet -- "$p" || git checkout -- "$p"
    else
      git add -f "$p"
    fi
  done
  for st in "$s"/state/cell-*.json; do
    [ -f "$st" ] || continue
    grep -q '"state": *"done"' "$st" || continue
    i="${st##*/cell-}"; i="${i%.json}"
    dir="$(/usr/bin/python3 -c 'import json,sys; m=json.load(open(sys.argv[1])); print(m["cells"][int(sys.argv[2])]["dir"])' "$sweep" "$i")"
    for f in config.json progress.csv events.log trajectories.csv pretrain.json; do
      [ -f "$s/$dir/$f" ] && git add -f "$s/$dir/$f"
    done
  done
done
git status --short -- . | head -50
