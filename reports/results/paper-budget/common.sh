# shellcheck shell=bash
# Sourced by this folder's study scripts.
# pinned_binary USAGE ARG: the absolute path of the afbench binary ARG (a pinned copy,
# runs/bin/afbench-<commit>); without ARG the usage line, and exit 2, as for a file that is not
# an executable.
pinned_binary() {
  local usage="$1" afb="$2"
  [ -n "$afb" ] || { echo "usage: $usage" >&2; return 2; }
  [ -x "$afb" ] || { echo "afbench: error: not an executable afbench binary ($afb)" >&2; return 2; }
  echo "$(cd "$(dirname "$afb")" && pwd)/$(basename "$afb")"
}
# pretrain_jobs FOLDER: how many pretraining jobs the sweep folder's sweep.json holds.
pretrain_jobs() {
  /usr/bin/python3 -c 'import json,sys; print(len(json.load(open(sys.argv[1]))["pretrain"]))' \
    "$1/sweep.json"
}
