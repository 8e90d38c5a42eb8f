#!/bin/bash
# Reproduces the quick-preset comparison in reports/results/paper-comparison/README.md:
# SAC, AF-Guide, AF-Guide[SAC], AF-Guide[Imi], 3 seeds, quick preset, on the four tasks below.
# Resumable: rerun the same command after an interruption and it continues every unfinished run
# from its last checkpoint (finished runs are kept). Afterwards the per-task reports are in
# $OUT/<task>/report/ and the combined one in $OUT/report/, copied to reports/results/paper-comparison/.
# A partial set (some cells still running or not started) can be reported at any time with
#   afbench report runs/quick/<task> ... --out runs/quick/report
#
#   reports/results/paper-comparison/run.sh    # everything, about 6 h on a busy 2-core machine
#   TASKS=maze2d-medium reports/results/paper-comparison/run.sh
set -euo pipefail
cd "$(dirname "$0")/../../.."
AFBENCH=${AFBENCH:-./afbench}
OUT=${OUT:-runs/quick}
JOBS=${JOBS:-2}
TASKS=${TASKS:-"maze2d-medium halfcheetah-medium hopper-medium antmaze-umaze"}
# METHODS=af-guide-tt adds AF-Guide[TT] to the same folders (its planner pretrains first, about
# an hour per task at the quick preset's 3000 updates; its runs take 2.10x AF-Guide's,
# reports/results/tt-online/README.md).
METHODS=${METHODS:-sac,af-guide,af-guide-sac,af-guide-imi}
for task in $TASKS; do
  "$AFBENCH" run --task "$task" --preset quick --methods "$METHODS" \
    --seeds 0-2 --jobs "$JOBS" --out "$OUT" --resume --progress never
done
dirs=()
for task in $TASKS; do dirs+=("$OUT/$task"); done
"$AFBENCH" report "${dirs[@]}" --out "$OUT/report" --title "afbench quick-preset comparison" \
  --command "reports/results/paper-comparison/run.sh (afbench run --preset quick --seeds 0-2 per task)"
# The committed copy (the run folders themselves stay out of git; the report is computed from them)
cp "$OUT"/report/*.md "$OUT"/report/*.svg reports/results/paper-comparison/
