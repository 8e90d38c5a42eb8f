#!/usr/bin/env bash
# The test command: installs dependencies, checks the formatting (ci/format.sh) and the README's
# headline table (ci/headline.py --check) and the study READMEs' claims tables
# (ci/claims_table.py), builds, runs clang-tidy (ci/tidy.sh), the default
# tests (label "long" excluded), then the long tests (AFB_SKIP_LONG=1 skips them), then the Slurm
# smoke sweep on a one-machine cluster (ci/slurm_smoke.sh; AFB_SKIP_SLURM=1 skips it).
# Usage: ci/test.sh [release|debug|asan] [extra ctest args]
set -euo pipefail
source "$(dirname "$0")/common.sh"
preset="${1:-release}"
shift || true
afb_install_deps
"$AFB_ROOT/ci/format.sh"
/usr/bin/python3 "$AFB_ROOT/ci/headline.py" --check
/usr/bin/python3 "$AFB_ROOT/ci/claims_table.py"
afb_build "$preset"
"$AFB_ROOT/ci/tidy.sh" "$preset"
afb_test "$preset" "$@"
if [ "${AFB_SKIP_LONG:-0}" != 1 ]; then
  long_start=$SECONDS
  afb_test_long "$preset"
  afb_log "long tests took $((SECONDS - long_start)) s"
fi
if [ "${AFB_SKIP_SLURM:-0}" != 1 ]; then
  slurm_start=$SECONDS
  "$AFB_ROOT/ci/slurm_smoke.sh" "$AFB_ROOT/build/$preset/suite/afbench"
  afb_log "ci/slurm_smoke.sh took $((SECONDS - slurm_start)) s"
fi
