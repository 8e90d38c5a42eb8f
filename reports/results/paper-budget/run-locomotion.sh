#!/usr/bin/env bash
# The paper's locomotion and maze2d results at its budgets (the paper preset: evaluation every
# 10k env steps over 10 episodes, 50k-update planners with checkpoints at 3k, 5k, 10k, 15k, 30k
# and 50k), one `afbench sweep` folder per row, in the order they run: the two headline pairs,
# then the rows whose planners are made already, then the rest:
#   folder                           task                      methods                 seeds  steps
#   halfcheetah-medium               halfcheetah-medium        SAC, AF-Guide           0-4    500k
#   walker2d-medium                  walker2d-medium           SAC, AF-Guide           0-4    1M
#   halfcheetah-medium-af-guide-sac  halfcheetah-medium        AF-Guide[SAC]           0-3    500k
#   walker2d-medium-af-guide-sac     walker2d-medium           AF-Guide[SAC]           0-3    1M
#   hopper-medium                    hopper-medium             SAC, AF-Guide           0-3    500k
#   maze2d-medium                    maze2d-medium             SAC, AF-Guide, [SAC]    0-3    500k
#   maze2d-large                     maze2d-large              SAC, AF-Guide, [Imi]    0-3    500k
#   halfcheetah-medium-replay        halfcheetah-medium-replay AF-Guide, AF-Guide[Imi] 0-3    500k
#   halfcheetah-medium-expert        halfcheetah-medium-expert AF-Guide                0-3    500k
#   walker2d-medium-replay           walker2d-medium-replay    AF-Guide, AF-Guide[Imi] 0-3    1M
# SAC does not read the dataset: the SAC cells of halfcheetah-medium and walker2d-medium serve
# every dataset of their env in the report. SAC cells run first (they need no planner), then
# each folder's pretraining (on PRETRAIN_THREADS) and its remaining cells; while those cells
# run, the next folder's planners pretrain in the background on the time they leave.
# Resumable: run it again after any stop; finished cells are kept, checkpointed ones resume
# (a stopped pretraining resumes from the state it saved, with a binary that saves one, from
# commit af182d6 on; with an older one, such as ce4dfaf, a stop restarts that planner).
# SIGTERM to this script's sweep stops its cells at a checkpoint (exit 3, "interrupted").
# Usage: reports/results/paper-budget/run-locomotion.sh AFBENCH_BINARY [JOBS [PRETRAIN_THREADS]]
#   AFBENCH_BINARY: a pinned copy, runs/bin/afbench-<commit>; JOBS cells at a time on one thread
#   each (default 2); PRETRAIN_THREADS for each planner (default JOBS)
set -euo pipefail
{ # read whole before it runs: editing this file cannot disturb a running study
here="$(cd "$(dirname "$0")" && pwd)"
# shellcheck source=common.sh
source "$here/common.sh"
afb="$(pinned_binary "$0 AFBENCH_BINARY [JOBS [PRETRAIN_THREADS]]" "${1:-${AFB:-}}")" || exit 2
jobs="${2:-2}"
pretrain_threads="${3:-$jobs}"
cd "$here/../../.."

# folder, task, methods, seeds, steps
rows=(
  "halfcheetah-medium halfcheetah-medium sac,af-guide 0-4 500000"
  "walker2d-medium walker2d-medium sac,af-guide 0-4 1000000"
  "halfcheetah-medium-af-guide-sac halfcheetah-medium af-guide-sac 0-3 500000"
  "walker2d-medium-af-guide-sac walker2d-medium af-guide-sac 0-3 1000000"
  "hopper-medium hopper-medium sac,af-guide 0-3 500000"
  "maze2d-medium maze2d-medium sac,af-guide,af-guide-sac 0-3 500000"
  "maze2d-large maze2d-large sac,af-guide,af-guide-imi 0-3 500000"
  "halfcheetah-medium-replay halfcheetah-medium-replay af-guide,af-guide-imi 0-3 500000"
  "halfcheetah-medium-expert halfcheetah-medium-expert af-guide 0-3 500000"
  "walker2d-medium-replay walker2d-medium-replay af-guide,af-guide-imi 0-3 1000000"
)

sweep() {  # folder task methods seeds steps [sweep flags...]
  local folder="$1" task="$2" methods="$3" seeds="$4" steps="$5"
  shift 5
  nice "$afb" sweep --preset paper --backend local --progress never --tasks "$task" \
    --methods "$methods" --seeds "$seeds" --steps "$steps" --out "$here/$folder" "$@"
}
# The cell indices of sweep.json whose method is (or is not) SAC, comma-separated.
cells() {  # folder sac|guided
  /usr/bin/python3 - "$here/$1/sweep.json" "$2" <<'EOF'
import json, sys
m = json.load(open(sys.argv[1]))
want_sac = sys.argv[2] == "sac"
print(",".join(str(c["index"]) for c in m["cells"] if (c["method"] == "sac") == want_sac))
EOF
}

for row in "${rows[@]}"; do  # every manifest written (or checked) first
  # shellcheck disable=SC2086
  sweep $row --dry-run >/dev/null
done
for row in "${rows[@]}"; do  # SAC: no dataset, no planner
  read -r folder _ <<<"$row"
  sac="$(cells "$folder" sac)"
  # shellcheck disable=SC2086
  [ -z "$sac" ] || sweep $row --jobs "$jobs" --threads 1 --cells "$sac"
done
jobs_of() { pretrain_jobs "$here/$1"; }  # folder: its pretraining jobs' count
# While a folder's cells run, the planners of the folders after it pretrain in the background,
# one at a time on one thread at the lowest priority: they take the time the cells leave (a
# folder's last cell alone, uneven cells). Before a folder's own pretraining the background one
# is stopped (SIGTERM: it keeps its training state) and the foreground one resumes it on
# PRETRAIN_THREADS; a planner found cached takes a second.
ahead=""  # the background pretraining's process group (its own session)
stop_ahead() {
  [ -n "$ahead" ] || return 0
  kill -TERM -- "-$ahead" 2>/dev/null || true
  while kill -0 -- "-$ahead" 2>/dev/null; do sleep 1; done
  ahead=""
}
trap stop_ahead EXIT
trap 'stop_ahead; exit 3' TERM INT
start_ahead() {  # index of the current row: the planners of the rows after it
  local i list=()
  for ((i = $1 + 1; i < ${#rows[@]}; ++i)); do
    read -r next _ <<<"${rows[$i]}"
    local n j
    n="$(jobs_of "$next")"
    for ((j = 0; j < n; ++j)); do list+=("$here/$next" "$j"); done
  done
  [ ${#list[@]} -gt 0 ] || return 0
  mkdir -p runs/logs
  # shellcheck disable=SC2016
  setsid bash -c 'afb="$1"; shift
    while [ $# -gt 0 ]; do
      nice -n 19 "$afb" sweep pretrain "$1" --index "$2" --threads 1 || exit 0
      shift 2
    done' _ "$afb" "${list[@]}" >>runs/logs/ahead-locomotion.log 2>&1 &
  ahead=$!
}
for ((r = 0; r < ${#rows[@]}; ++r)); do  # the planners, then the guided cells
  row="${rows[$r]}"
  read -r folder _ <<<"$row"
  stop_ahead
  n="$(jobs_of "$folder")"
  for ((j = 0; j < n; ++j)); do
    nice "$afb" sweep pretrain "$here/$folder" --index "$j" --threads "$pretrain_threads"
  done
  start_ahead "$r"
  guided="$(cells "$folder" guided)"
  # shellcheck disable=SC2086
  [ -z "$guided" ] || sweep $row --jobs "$jobs" --threads 1 --cells "$guided"
done
stop_ahead
exit
}
