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
# the paper's settings only: a folder that changes a train setting (maze2d-large-rtg33: AFDT's
# return-to-go target) has its own report, made by its sweep
git ls-files -z -- reports/results/paper-budget | grep -z '/seed-[0-9]*/' |
  grep -z -v '^reports/results/paper-budget/maze2d-large-rtg33/' |
  xargs -0 cp --parents -t "$tmp"
cd "$tmp"
"$afb" report reports/results/paper-budget --out "$here/report" \
  --title "afbench at the paper's budgets" --command "reports/results/paper-budget/report.sh"
