#!/usr/bin/env bash
# The clang-tidy check: every non-test C++ source of a configured build (its
# compile_commands.json) against the checks of .clang-tidy (Debian's clang-tidy 14), one
# process per core; any finding fails it and is printed. Not checked: algos/nn/packed_matrix.cc
# (its fp16 weights use _Float16, which clang 14 does not take on x86-64; GCC 12 does).
# Usage: ci/tidy.sh [release|debug|asan]   (after afb_build of that preset)
set -euo pipefail
source "$(dirname "$0")/common.sh"
cd "$AFB_ROOT"
afb_install_packages clang-tidy
preset="${1:-release}"
db="build/$preset/compile_commands.json"
[ -f "$db" ] || { afb_log "no $db: build the $preset preset first"; exit 1; }
mapfile -t files < <(/usr/bin/python3 - "$db" "$AFB_ROOT" <<'PY'
import json, os, sys
root = sys.argv[2]
for e in json.load(open(sys.argv[1])):
    rel = os.path.relpath(os.path.join(e["directory"], e["file"]), root)
    if not rel.startswith(("tests/", "build/", "..")) and rel != "algos/nn/packed_matrix.cc":
        print(rel)
PY
)
out="$(mktemp)"
trap 'rm -f "$out"' EXIT
start=$SECONDS
if ! printf '%s\n' "${files[@]}" |
  xargs -P "$(nproc)" -n 1 clang-tidy -p "build/$preset" --quiet >"$out" 2>/dev/null; then
  grep -E 'warning:|error:' "$out" | sort -u >&2 || cat "$out" >&2
  afb_log "clang-tidy: findings in ${#files[@]} sources (.clang-tidy lists the checks)"
  exit 1
fi
afb_log "clang-tidy: ${#files[@]} sources clean in $((SECONDS - start)) s"
