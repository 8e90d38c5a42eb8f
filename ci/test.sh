#!/usr/bin/env bash
# The test command: installs dependencies, builds, runs the default tests (label "long" excluded).
# Usage: ci/test.sh [release|debug|asan] [extra ctest args]
set -euo pipefail
source "$(dirname "$0")/common.sh"
preset="${1:-release}"
shift || true
afb_install_deps
afb_build "$preset"
afb_test "$preset" "$@"
