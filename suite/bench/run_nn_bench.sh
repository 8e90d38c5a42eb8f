#!/usr/bin/env bash
# Runs nn_bench and its PyTorch peer the same way and writes their JSON into reports/bench/.
# Usage: suite/bench/run_nn_bench.sh [build dir]   (default build/release)
# Needs python3-torch and libopenblas0-openmp from Debian for the peer (skipped without them).
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
build="${1:-$root/build/release}"
out="$root/reports/bench"
mkdir -p "$out"
# The same malloc settings afb::ConfigureMalloc() sets in nn_bench (platform.md).
export MALLOC_MMAP_THRESHOLD_=33554432 MALLOC_TRIM_THRESHOLD_=17179869184 MALLOC_TOP_PAD_=268435456
echo "load before: $(cat /proc/loadavg)" >&2
"$build/suite/bench/nn_bench" --benchmark_repetitions=5 --benchmark_min_time=1 \
  --benchmark_out="$out/nn_bench.json" --benchmark_out_format=json
if /usr/bin/python3 -c "import torch" 2>/dev/null; then
  : > "$out/sac_update_torch.jsonl"
  for rep in 1 2 3; do
    for threads in 1 2; do
      for guided in "" --guided; do
        OMP_NUM_THREADS=$threads /usr/bin/python3 "$root/suite/bench/sac_update_torch.py" \
          --threads "$threads" $guided | tee -a "$out/sac_update_torch.jsonl"
      done
    done
  done
else
  echo "python3-torch not installed: PyTorch peer skipped" >&2
fi
echo "load after: $(cat /proc/loadavg)" >&2
