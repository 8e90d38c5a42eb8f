// Process-wide settings every afbench binary applies first thing in main() (threads created
// afterwards inherit the floating-point mode).
#pragma once

#include <malloc.h>
#include <xmmintrin.h>

namespace afb {

// Keeps freed memory in the process: large per-call buffers (Eigen GEMM packing, batches) stop
// paying first-touch page faults on every call (platform.md, measured performance traps).
inline void ConfigureMalloc() {
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  mallopt(M_TOP_PAD, 256 << 20);
}

// Flush-to-zero and denormals-are-zero: Adam's second moments and dead-ReLU gradients decay
// into subnormal floats during long runs, and every operation on a subnormal costs ~100 cycles.
// Measured on hopper SAC (100k steps): Adam alone took 19% of an update without this.
// Deterministic either way; only values below 1.2e-38 (float) / 2.2e-308 (double) change.
inline void ConfigureFloatingPoint() { _mm_setcsr(_mm_getcsr() | 0x8040); }

// Both, for main().
inline void ConfigureProcess() {
  ConfigureMalloc();
  ConfigureFloatingPoint();
}

}  // namespace afb
