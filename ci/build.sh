#!/usr/bin/env bash
# Usage: ci/build.sh [release|debug|asan]
set -euo pipefail
source "$(dirname "$0")/common.sh"
afb_install_deps
afb_build "${1:-release}"
