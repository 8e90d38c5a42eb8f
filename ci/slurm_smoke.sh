#!/usr/bin/env bash
# The Slurm backend end to end on a one-machine cluster (issue 9, CI part):
#   1. installs slurmctld, slurmd, slurm-client and munge if missing; starts them in a private
#      mktemp folder (ci/slurm.sh), non-default ports
#   2. an unreachable controller is one clear error line
#   3. a smoke sweep through sbatch: 2 tasks x 2 methods x 2 seeds (maze2d datasets are made by
#      the pretraining jobs when missing)
#   4. one cell is cancelled (scancel) once it has a checkpoint: `sweep status` shows it not done
#   5. `sweep resubmit --wait` runs only that cell; it resumes from its checkpoint; the report
#      covers all 8 cells
#   6. a one-cell sweep whose --out folder and --name hold a space, a quote, `#`, `$` and `%`:
#      sbatch reads the scripts' #SBATCH lines whole (the cell log is where --output says)
# Everything is stopped by PID on exit (trap) and the folder removed.
# Usage: ci/slurm_smoke.sh [path to afbench] (default build/release/suite/afbench)
set -euo pipefail
source "$(dirname "$0")/common.sh"
source "$(dirname "$0")/slurm.sh"
start_s=$SECONDS
AFB="${1:-$AFB_ROOT/build/release/suite/afbench}"
[ -x "$AFB" ] || { afb_log "no afbench binary at $AFB (build first: ci/build.sh)"; exit 1; }
# slurmctld and slurmd run as root here (SlurmUser=root, platform.md)
[ "$(id -u)" -eq 0 ] || { afb_log "ci/slurm_smoke.sh runs the Slurm daemons as root; run it as root (or AFB_SKIP_SLURM=1 ci/test.sh)"; exit 1; }

afb_install_packages "${AFB_SLURM_PACKAGES[@]}"
work="$(mktemp -d /tmp/afb-slurm-smoke.XXXXXX)"
cleanup() {
  local code=$?
  afb_slurm_stop || true
  rm -rf "$work"
  afb_log "slurm smoke: $([ $code -eq 0 ] && echo passed || echo FAILED) in $((SECONDS - start_s)) s"
  exit $code
}
trap cleanup EXIT
fail() {
  afb_log "slurm smoke FAILED: $*"
  exit 1
}

# Private dataset and planner caches: the datasets are made here, as on a fresh CI machine.
export AFBENCH_DATA="$work/data" AFBENCH_CACHE="$work/cache" D4RL_DATASET_DIR="$work/d4rl"

# --- 1. the cluster ---
afb_slurm_start "$work/cluster"

# --- 2. an unreachable controller: sbatch's own error line, nothing submitted ---
sed "s/^SlurmctldPort=.*/SlurmctldPort=$(afb_free_port 7300)/; s/^MessageTimeout=.*//" \
  "$SLURM_CONF" >"$work/unreachable.conf"
echo "MessageTimeout=2" >>"$work/unreachable.conf"
if out="$(SLURM_CONF="$work/unreachable.conf" "$AFB" sweep --backend slurm --tasks maze2d-umaze \
  --methods sac --seeds 0 --preset smoke --out "$work/unreachable" 2>&1)"; then
  fail "a sweep with an unreachable controller succeeded: $out"
fi
echo "$out"
[ "$(echo "$out" | grep -c .)" -le 2 ] || fail "more than a line for an unreachable controller"
echo "$out" | grep -q "sbatch .* failed" || fail "no sbatch error line"

# --- 3. the smoke sweep ---
sweep="$work/sweep"
"$AFB" sweep --backend slurm --tasks maze2d-medium,maze2d-large --methods sac,af-guide \
  --seeds 0-1 --preset smoke --out "$sweep" --name smoke

# submitted cells that wait in the queue are not submitted twice
out="$("$AFB" sweep resubmit "$sweep")"
echo "$out" | grep -q ", 0 to run" || { echo "$out"; fail "a resubmit while queued submitted again"; }

# --- 4. cancel cell 7 (maze2d-large AF-Guide seed 1) once it has a checkpoint, before its end ---
victim=7
latest="$sweep/maze2d-large/af-guide/seed-1/checkpoint/LATEST"
at=0
for ((i = 0; i < 6000; i++)); do  # up to 5 minutes
  if [ -s "$latest" ]; then
    at="$(cat "$latest")"
    [ "$at" -gt 0 ] && break
  fi
  sleep 0.05
done
[ "$at" -gt 0 ] || fail "cell $victim never wrote a checkpoint"
job="$(sed -n 's/.*"job_id": "\([0-9_]*\)".*/\1/p' "$sweep/state/cell-$victim.json")"
[ -n "$job" ] || fail "cell $victim has no job id in its state file"
scancel "$job"
afb_log "cancelled cell $victim (job $job) at checkpoint step $at"
# the rest of the first submission (report job included) runs out
report_job="$(sed -n 's/.*"report_job": "\([0-9]*\)".*/\1/p' "$sweep/slurm/jobs.json" | tail -1)"
for ((i = 0; i < 600; i++)); do
  [ -z "$(squeue -h -j "$report_job" -o %A 2>/dev/null)" ] && break
  sleep 0.5
done
status="$("$AFB" sweep status "$sweep")"
echo "$status"
echo "$status" | grep -Eq "^ +$victim +maze2d-large +AF-Guide +1 +(interrupted|failed) " ||
  fail "status does not show cell $victim as interrupted"
echo "$status" | grep -q "^8 cells: 7 done" || fail "the other 7 cells are not done"
resumed_at="$(cat "$latest")"
[ "$resumed_at" -lt 2000 ] || fail "cell $victim finished before it was cancelled"

# --- 5. resubmit: only cell 7 runs, from its checkpoint; the report covers all 8 cells ---
out="$("$AFB" sweep resubmit "$sweep" --wait)" || { echo "$out"; fail "resubmit did not finish every cell"; }
echo "$out"
echo "$out" | grep -q "7 done (kept), 0 running, 1 to run" || fail "resubmit did not run only the unfinished cell"
echo "$out" | grep -q "^8 cells: 8 done" || fail "not every cell is done after resubmit"
events="$sweep/maze2d-large/af-guide/seed-1/events.log"
grep -q "^resume step=$resumed_at " "$events" || fail "cell $victim did not resume from step $resumed_at"
[ "$(grep -c '^start ' "$events")" -eq 1 ] || fail "cell $victim started over from step 0"
grep -q "resuming at step $resumed_at" "$sweep/logs/cell-$victim.out" || fail "no resume line in the cell log"
summary="$sweep/report/summary.md"
runs="$(grep -Ec '^\| maze2d-(medium|large) \| (SAC|AF-Guide) \| [01] \| 2000 \| 2000 \| yes \|' "$summary")"
[ "$runs" -eq 8 ] || fail "the report lists $runs finished runs, not 8"
afb_log "slurm smoke: report covers all 8 cells; cell $victim resumed at step $resumed_at"

# --- 6. a sweep folder and name that sbatch's and bash's parsers must both keep whole ---
odd="$work/odd sweep #1 \$HOME it's 50%a"
out="$("$AFB" sweep --backend slurm --tasks maze2d-umaze --methods sac --seeds 0 --preset smoke \
  --steps 1000 --name "odd #1 \$name" --out "$odd" --wait 2>&1)" ||
  { echo "$out"; fail "the sweep in '$odd' did not finish"; }
echo "$out"
echo "$out" | grep -q "^1 cells: 1 done" || fail "the cell of the sweep in '$odd' is not done"
grep -q "cell 0 (maze2d-umaze SAC seed 0): done" "$odd/logs/cell-0.out" ||
  fail "no cell log at '$odd/logs/cell-0.out' (sbatch did not read the --output path whole)"
[ -s "$odd/report/summary.md" ] || fail "no report in '$odd'"
afb_log "slurm smoke: a sweep in '$odd' ran through sbatch"
