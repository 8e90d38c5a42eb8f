#!/usr/bin/env bash
# The studies' report (`afbench report` into report/), made from the runs git holds of this
# folder only: cells still running have folders here too, and they are left out.
# Usage: reports/results/paper-budget/report.sh [AFBENCH_BINARY]   (default: the release build)
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../../.." && pwd)"
afb="${1:-$root/build/release/suite/afbench}"
afb="$(cd "$(dirname "$afb")" && pwd)/$(basename "$afb")"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
cd "$root"
# the paper's settings only: a sweep folder whose sweep.json sets a train setting (`--set`, such
# as maze2d-large-rtg33's return-to-go target) has its own report, made by its sweep, and so has
# the AF-Guide[TT] anchor at the paper's search (run-tt-ablation.sh), whose method the chosen
# search's folders report
set_folders="$(/usr/bin/python3 -c '
import glob, json, os, sys
own = {"hopper-medium-af-guide-tt-paper"}
for m in sorted(glob.glob(os.path.join(sys.argv[1], "*", "sweep.json"))):
    if json.load(open(m)).get("set") or os.path.basename(os.path.dirname(m)) in own:
        print("reports/results/paper-budget/" + os.path.basename(os.path.dirname(m)) + "/")
' "$here")"
git ls-files -z -- reports/results/paper-budget | grep -z '/seed-[0-9]*/' |
  grep -z -v -F "${set_folders:-/nothing-set/}" |
  xargs -0 cp --parents -t "$tmp"
cd "$tmp"
# reasons.json: why rows differ from the paper, as this study measured it (or guesses, marked)
"$afb" report reports/results/paper-budget --out "$here/report" --reasons "$here/reasons.json" \
  --title "afbench at the paper's budgets" --command "reports/results/paper-budget/report.sh"
