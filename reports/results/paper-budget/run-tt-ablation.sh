#!/usr/bin/env bash
# The AF-Guide[TT] ablation, beside the study's AF-Guide and SAC cells (same preset, budgets and
# layout), at the search ../planner-quality/choose.py picked (choice.json: the cheapest whose
# offline plan quality is within 10% of the paper's), one `afbench sweep` folder per row:
#   folder                           task                methods       seeds  steps  search
#   hopper-medium-af-guide-tt        hopper-medium       AF-Guide[TT]  0-3    500k   chosen
#   halfcheetah-medium-af-guide-tt   halfcheetah-medium  AF-Guide[TT]  0-3    500k   chosen
#   walker2d-medium-af-guide-tt      walker2d-medium     AF-Guide[TT]  0-3    1M     chosen
#   hopper-medium-af-guide-tt-paper  hopper-medium       AF-Guide[TT]  0      500k   the paper's
# The last row is the anchor for the chosen search, one cell on JOBS threads; it is not run
# when the chosen search is the paper's, and report.sh leaves it out of the study's report (its
# sweep writes its own). The AFTT planners are run-tt-planners.sh's, found in the planner cache
# (a sweep pretrains one that is missing, on JOBS threads).
# Resumable like run-locomotion.sh. Exits 2 before choice.json exists.
# Usage: reports/results/paper-budget/run-tt-ablation.sh AFBENCH_BINARY [JOBS]
set -euo pipefail
{ # read whole before it runs: editing this file cannot disturb a running study
here="$(cd "$(dirname "$0")" && pwd)"
# shellcheck source=common.sh
source "$here/common.sh"
afb="$(pinned_binary "$0 AFBENCH_BINARY [JOBS]" "${1:-}")" || exit 2
jobs="${2:-2}"
choice="$here/../planner-quality/choice.json"
[ -f "$choice" ] || {
  echo "afbench: error: no search chosen yet: run ../planner-quality/choose.py ($choice)" >&2
  exit 2
}
read -r chosen flags < <(/usr/bin/python3 -c '
import json, sys
c = json.load(open(sys.argv[1]))
print(c["chosen"], c["flags"])' "$choice")
cd "$here/../../.."
echo "AF-Guide[TT] at $chosen (${flags:-the paper preset search})"

# folder, task, seeds, steps, cells at a time, threads per cell, then sweep flags
rows=(
  "hopper-medium-af-guide-tt hopper-medium 0-3 500000 $jobs 1 $flags"
  "halfcheetah-medium-af-guide-tt halfcheetah-medium 0-3 500000 $jobs 1 $flags"
  "walker2d-medium-af-guide-tt walker2d-medium 0-3 1000000 $jobs 1 $flags"
)
[ "$chosen" = "$(/usr/bin/python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["paper"])' "$choice")" ] ||
  rows+=("hopper-medium-af-guide-tt-paper hopper-medium 0 500000 1 $jobs")
for row in "${rows[@]}"; do
  read -r folder task seeds steps cells threads search <<<"$row"
  common=(--preset paper --backend local --progress never --tasks "$task" --methods af-guide-tt
          --seeds "$seeds" --steps "$steps" --out "$here/$folder")
  # shellcheck disable=SC2086
  nice "$afb" sweep "${common[@]}" $search --dry-run >/dev/null  # the manifest, written or checked
  nice "$afb" sweep pretrain "$here/$folder" --index 0 --threads "$jobs"
  # shellcheck disable=SC2086
  nice "$afb" sweep "${common[@]}" $search --jobs "$cells" --threads "$threads"
done
exit
}
