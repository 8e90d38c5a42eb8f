# Shell functions CI and people run the same way. Source this file, or call ci/<step>.sh.
# shellcheck shell=bash

AFB_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"

# Debian packages the build, the tests and the h5py round trips need.
AFB_APT_PACKAGES=(
  build-essential cmake ninja-build pkg-config
  libmujoco-dev libqhull-dev
  libeigen3-dev libdnnl-dev
  libhdf5-dev hdf5-tools
  libgtest-dev libgmock-dev libbenchmark-dev
  libcli11-dev libfmt-dev nlohmann-json3-dev
  python3-h5py python3-numpy
)

# Debian packages of the one-machine Slurm cluster ci/slurm_smoke.sh starts (platform.md).
AFB_SLURM_PACKAGES=(slurmctld slurmd slurm-client munge)

afb_log() { printf '[afbench %s] %s\n' "$(date +%H:%M:%S)" "$*" >&2; }

# Installs the missing Debian packages (idempotent: installed ones are skipped).
afb_install_deps() {
  afb_install_packages "${AFB_APT_PACKAGES[@]}"
}

# Installs the given Debian packages that are missing.
afb_install_packages() {
  local missing=()
  local p
  for p in "$@"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if [ ${#missing[@]} -eq 0 ]; then
    return 0
  fi
  afb_log "installing Debian packages: ${missing[*]}"
  local sudo=()
  if [ "$(id -u)" -ne 0 ]; then
    command -v sudo >/dev/null || { afb_log "need root (or sudo) to install: ${missing[*]}"; return 1; }
    sudo=(sudo)
  fi
  "${sudo[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo[@]}" apt-get install -y -qq --no-install-recommends \
    "${missing[@]}" >/dev/null
}

# Configures and builds a preset (release, debug, asan); extra args go to cmake --build.
afb_build() {
  local preset="${1:-release}"
  shift || true
  cd "$AFB_ROOT" || return 1
  if [ ! -f "build/$preset/build.ninja" ]; then
    cmake --preset "$preset" >/dev/null || return 1
  fi
  cmake --build --preset "$preset" --parallel "$(nproc)" "$@"
}

# Runs the default test set (everything but label "long") of a preset.
afb_test() {
  local preset="${1:-release}"
  shift || true
  cd "$AFB_ROOT" || return 1
  ctest --preset "$preset" --parallel "$(nproc)" "$@"
}

# The checks with label "long" (AF-Guide[TT] end to end with the default-size AFTT model and the
# paper's beam search, `run --methods all`): about a minute and a half on 2 cores.
afb_test_long() {
  local preset="${1:-release}"
  shift || true
  cd "$AFB_ROOT" || return 1
  ctest --test-dir "build/$preset" --output-on-failure -L long --parallel "$(nproc)" "$@"
}
