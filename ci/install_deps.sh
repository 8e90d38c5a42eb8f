#!/usr/bin/env bash
# Installs the Debian packages afbench needs; skips what is installed.
set -euo pipefail
source "$(dirname "$0")/common.sh"
afb_install_deps
