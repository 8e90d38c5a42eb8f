#!/usr/bin/env bash
# Every study of this folder still to run, in order, each resumable, so that one command started
# again after any stop continues where the machine was:
#   1. run-locomotion.sh   the locomotion and maze2d cells and their planners   STUDY_BINARY
#   2. run-diagnosis.sh    the runs that test why we differ from the paper      TT_BINARY
#   3. run-tt-planners.sh  the AF-Imitation and AFTT planners of the TT ablation TT_BINARY
#   4. ../planner-quality/run.sh  the offline plan-quality rows of every planner made TT_BINARY
#   5. ../planner-quality/choose.py  the AF-Guide[TT] search: the cheapest within 10% of the paper's
#   6. run-tt-ablation.sh  AF-Guide[TT] at that search, and the anchor at the paper's   TT_BINARY
# (run-antmaze.sh is done.) A step that fails stops the chain; committing finished cells
# (collect.sh) and the reports (report.sh) stay by hand.
# Usage: reports/results/paper-budget/run-all.sh STUDY_BINARY TT_BINARY [JOBS]
#   STUDY_BINARY: the study's pinned copy (runs/bin/afbench-f6f1caa); TT_BINARY: the pinned copy
#   for the rest (runs/bin/afbench-a23cd4f: it has `--set rtg-target` and the faster AFTT
#   training, and gives AF-Guide the study binary's numbers); JOBS: cells at a time on one thread
#   each, and threads per pretraining (default 2)
set -euo pipefail
{ # read whole before it runs: editing this file cannot disturb a running study
here="$(cd "$(dirname "$0")" && pwd)"
# shellcheck source=common.sh
source "$here/common.sh"
usage="$0 STUDY_BINARY TT_BINARY [JOBS]"
study="$(pinned_binary "$usage" "${1:-}")" || exit 2
tt="$(pinned_binary "$usage" "${2:-}")" || exit 2
jobs="${3:-2}"
step() { echo "== $* ($(date -u +%FT%TZ))"; "$@"; }
step "$here/run-locomotion.sh" "$study" "$jobs" "$jobs"
step "$here/run-diagnosis.sh" "$tt" "$jobs" "$jobs"
step "$here/run-tt-planners.sh" "$tt" "$jobs"
step "$here/../planner-quality/run.sh" "$tt"
step /usr/bin/python3 "$here/../planner-quality/choose.py"
step "$here/run-tt-ablation.sh" "$tt" "$jobs"
echo "== done ($(date -u +%FT%TZ))"
exit
}
