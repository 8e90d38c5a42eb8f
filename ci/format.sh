#!/usr/bin/env bash
# The formatting check: every tracked C++ source and header as .clang-format has it (Debian's
# clang-format 14). Lists the files that differ and fails; `ci/format.sh --fix` rewrites them.
set -euo pipefail
source "$(dirname "$0")/common.sh"
cd "$AFB_ROOT"
afb_install_packages clang-format
mapfile -t files < <(git ls-files '*.cc' '*.h')
if [ "${1:-}" = --fix ]; then
  clang-format -i "${files[@]}"
  exit 0
fi
bad=()
for f in "${files[@]}"; do
  clang-format --dry-run --Werror "$f" >/dev/null 2>&1 || bad+=("$f")
done
if [ ${#bad[@]} -gt 0 ]; then
  afb_log "${#bad[@]} file(s) differ from .clang-format (ci/format.sh --fix rewrites them):"
  printf '  %s\n' "${bad[@]}" >&2
  exit 1
fi
afb_log "clang-format: ${#files[@]} files as .clang-format has them"
