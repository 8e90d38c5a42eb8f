#!/usr/bin/env bash
# Runs that test the study's explanations of where it differs from the paper, beside its cells
# (same preset, budgets and seeds), one `afbench sweep` folder per row:
#   folder                              task                       methods        seeds  steps
#   halfcheetah-medium-af-guide-imi     halfcheetah-medium         AF-Guide[Imi]  0-3    500k
#   halfcheetah-medium-expert-rtg11900  halfcheetah-medium-expert  AF-Guide       0-3    500k
#   walker2d-medium-beta1               walker2d-medium            AF-Guide       0-3    1M
# - Claim 9 (AF-Guide[Imi] close to AF-Guide on halfcheetah) is contradicted on
#   halfcheetah-medium-replay, where the AF-Imitation planner follows the data's poor behavior
#   from poor states. The same method with a planner pretrained on halfcheetah-medium, whose
#   trajectories are all of one medium policy, tells whether the dataset's poor part is the
#   cause: near AF-Guide there, the data; as far below, the method.
# - On all three halfcheetah datasets AF-Guide ends at a return of about 5,200, just below the
#   paper's return-to-go target for halfcheetah (6,000), although half of medium-expert's
#   trajectories return more (up to 11,896). Started from that best return (`--set
#   rtg-target=11900`), a higher score says the target caps AF-Guide there.
# - On walker2d-medium AF-Guide falls short of SAC with short evaluation episodes (the walker
#   falls). With a third of the paper's guidance weight (`--set beta=1`, the paper's is 3), a
#   better score says the guide steers into the falls.
# The last two folders set a train setting, so they are left out of the study's report and have
# their own (`<folder>/report/`). `--set rtg-target` needs a binary from e98e1fc on (the study's
# f6f1caa has no such setting); at the paper's settings a23cd4f gives AF-Guide and AF-Guide[Imi]
# the same numbers as f6f1caa (every non-timing value of progress.csv over 20k env steps).
# Resumable like run-locomotion.sh: finished cells are kept, checkpointed ones resume, a stopped
# pretraining resumes from its saved state; a planner found cached takes a second.
# Usage: reports/results/paper-budget/run-diagnosis.sh AFBENCH_BINARY [JOBS [PRETRAIN_THREADS]]
set -euo pipefail
{ # read whole before it runs: editing this file cannot disturb a running study
here="$(cd "$(dirname "$0")" && pwd)"
# shellcheck source=common.sh
source "$here/common.sh"
afb="$(pinned_binary "$0 AFBENCH_BINARY [JOBS [PRETRAIN_THREADS]]" "${1:-}")" || exit 2
jobs="${2:-2}"
pretrain_threads="${3:-$jobs}"
cd "$here/../../.."

# folder, task, methods, seeds, steps, then sweep flags
rows=(
  "halfcheetah-medium-af-guide-imi halfcheetah-medium af-guide-imi 0-3 500000"
  "halfcheetah-medium-expert-rtg11900 halfcheetah-medium-expert af-guide 0-3 500000 --set rtg-target=11900"
  "walker2d-medium-beta1 walker2d-medium af-guide 0-3 1000000 --set beta=1"
)
for row in "${rows[@]}"; do
  read -r folder task methods seeds steps flags <<<"$row"
  common=(--preset paper --backend local --progress never --tasks "$task" --methods "$methods"
          --seeds "$seeds" --steps "$steps" --out "$here/$folder")
  # shellcheck disable=SC2086
  nice "$afb" sweep "${common[@]}" $flags --dry-run >/dev/null  # the manifest, written or checked
  n="$(pretrain_jobs "$here/$folder")"
  for ((j = 0; j < n; ++j)); do
    nice "$afb" sweep pretrain "$here/$folder" --index "$j" --threads "$pretrain_threads"
  done
  # shellcheck disable=SC2086
  nice "$afb" sweep "${common[@]}" $flags --jobs "$jobs" --threads 1
done
exit
}
