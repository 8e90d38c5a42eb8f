#!/bin/bash
# A/B of the matrix kernel (algos/nn/gemm.h) on the online loop: AF-Guide on halfcheetah-medium,
# 50k env steps at 2 threads, Eigen and oneDNN alternating, twice. Prints wall time and the
# loop's own time/* metrics per run (reports/bench/online-speed.md has the figures).
#   suite/bench/online_gemm_ab.sh [AFBENCH binary, default ./afbench]
set -euo pipefail
cd "$(dirname "$0")/../.."
AFBENCH=${1:-./afbench}
for kernel in eigen onednn; do  # each kernel's planner (the cache key names the kernel)
  AFB_GEMM=$kernel "$AFBENCH" pretrain --task halfcheetah-medium --planner afdt --updates 200 \
    --threads 1 --progress never > /dev/null
done
for rep in 1 2; do
  for kernel in eigen onednn; do
    dir=$(mktemp -d)
    start=$(date +%s.%N)
    AFB_GEMM=$kernel "$AFBENCH" train --task halfcheetah-medium --method af-guide --seed 0 \
      --steps 50000 --eval-every 50000 --threads 2 --planner-updates 200 --run-dir "$dir/run" \
      --progress never > /dev/null
    end=$(date +%s.%N)
    metrics=$(grep -E 'time/(update_ms|env_steps_per_s|planner_us)' "$dir/run/progress.csv" |
      awk -F, '{printf "%s=%s ", $5, $6}')
    echo "$kernel rep $rep: $(echo "$end - $start" | bc) s; $metrics"
    rm -rf "$dir"
  done
done
